//! `Batch`: N episodes stepped together on the core's batch engine, into caller-owned arrays or (for
//! stable-baselines3) the batch's own buffers.

use numpy::{PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyReadonlyArray1, PyReadwriteArray1, PyReadwriteArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict};

use isobridge_env as core;

use crate::convert::{history_dict, to_json, value_err};
use crate::episode::{build_episode, Record};

/// N episodes stepped together, in parallel over all cores: `step` writes into caller-owned arrays,
/// `step_sb3` into the batch's own buffers and fresh arrays it returns.
#[pyclass(module = "isobridge._core")]
pub(crate) struct Batch {
    inner: core::Batch,
    /// Episode steps after which a row is truncated (gymnasium's TimeLimit); None: no limit.
    max_steps: Option<usize>,
    /// `step_sb3`'s own buffers, reused: the actions as float64, the rewards, the (4, rows) flags,
    /// the signals, and a skip mask of all false (SAME_STEP never skips a row).
    actions: Vec<f64>,
    rewards: Vec<f64>,
    flags: Vec<bool>,
    signals: Vec<f64>,
    no_skip: Vec<bool>,
}

/// A NumPy shape as Python prints it: `(3,)`, `(16, 2)`.
fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!("({})", shape.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")),
    }
}

/// `actions` (a float32 or float64 array of any shape and memory order, or anything `numpy.asarray`
/// takes) as `n` float64 values into `out`, in row-major (C) order as `reshape(n)` reads them;
/// refused with the vector env's texts when their count is not `n` or one is not finite.
fn read_actions(py: Python<'_>, actions: &Bound<'_, PyAny>, n: usize, out: &mut Vec<f64>) -> PyResult<()> {
    out.clear();
    let read = if let Ok(a) = actions.cast::<PyArrayDyn<f32>>() {
        read_typed(a, out)?
    } else if let Ok(a) = actions.cast::<PyArrayDyn<f64>>() {
        read_typed(a, out)?
    } else {
        return read_converted(py, "asarray", actions, n, out);
    };
    let Some(shape) = read else {
        // Data not aligned to its type (e.g. `numpy.frombuffer` at an odd offset): an aligned copy.
        return read_converted(py, "array", actions, n, out);
    };
    if out.len() != n {
        return Err(value_err(format!("actions must hold one value per environment ({n}), got shape {}", shape_text(&shape))));
    }
    if let Some(i) = out.iter().position(|a| !a.is_finite()) {
        let a = out[i];
        let text = if a.is_nan() { "nan".to_string() } else { a.to_string() };
        return Err(value_err(format!("action of environment {i} ({text}) is not a finite number")));
    }
    Ok(())
}

/// `a`'s values as float64 into `out` in C order, and its shape; None (nothing read) when its data
/// is not aligned to its type, where a Rust slice of it would be undefined behaviour.
fn read_typed<T: numpy::Element + Copy + Into<f64>>(a: &Bound<'_, PyArrayDyn<T>>, out: &mut Vec<f64>) -> PyResult<Option<Vec<usize>>> {
    if !(a.data() as usize).is_multiple_of(std::mem::align_of::<T>()) {
        return Ok(None);
    }
    let a = a.try_readonly().map_err(value_err)?;
    // A slice is memory order, which is C order only for a C-contiguous array (as_slice also takes
    // a Fortran-ordered one); any other layout is read element by element, in C order.
    match a.as_slice() {
        Ok(s) if a.is_c_contiguous() => out.extend(s.iter().map(|&x| x.into())),
        _ => out.extend(a.as_array().iter().map(|&x| x.into())),
    }
    Ok(Some(a.shape().to_vec()))
}

/// [`read_actions`] of `numpy.<function>(actions, "float64")`: `asarray` for what is not a float32
/// or float64 array, `array` (a new, aligned copy) for one whose data is not aligned.
fn read_converted(py: Python<'_>, function: &str, actions: &Bound<'_, PyAny>, n: usize, out: &mut Vec<f64>) -> PyResult<()> {
    let a = py.import("numpy")?.call_method1(function, (actions, "float64"))?;
    read_actions(py, &a, n, out)
}

/// Step `batch`'s rows not in `sk` with `a` into the given buffers, with the GIL released; `f` is
/// the (4, rows) flags as one slice. A stepped row whose episode reached `max_steps` steps is
/// truncated, as gymnasium's TimeLimit truncates it.
#[allow(clippy::too_many_arguments)] // the output buffers
fn step_rows(
    py: Python<'_>,
    batch: &mut core::Batch,
    max_steps: Option<usize>,
    a: &[f64],
    sk: &[bool],
    obs: &mut [f32],
    rewards: &mut [f64],
    f: &mut [bool],
    signals: &mut [f64],
) -> PyResult<()> {
    let n = batch.len();
    if f.len() != 4 * n {
        return Err(value_err(format!("flags has {} entries, expected 4 x {n}", f.len())));
    }
    let (terminated, rest) = f.split_at_mut(n);
    let (truncated, rest) = rest.split_at_mut(n);
    let (diverged, stroke_exceeded) = rest.split_at_mut(n);
    let bufs = core::StepBuffers { obs, signals, rewards, terminated, truncated, diverged, stroke_exceeded };
    py.detach(|| batch.step(a, sk, bufs)).map_err(value_err)?;
    if let Some(m) = max_steps {
        for (i, t) in f[n..2 * n].iter_mut().enumerate() {
            // Every row is set here: the step refuses a batch with a row never reset.
            if !sk[i] && batch.get(i).is_some_and(|ep| ep.step_index() >= m) {
                *t = true;
            }
        }
    }
    Ok(())
}

fn slice_mut<'a, T: numpy::Element>(a: &'a mut PyReadwriteArray1<'_, T>, what: &str) -> PyResult<&'a mut [T]> {
    a.as_slice_mut().map_err(|e| value_err(format!("{what}: {e}")))
}

#[pymethods]
impl Batch {
    #[new]
    fn new(n: usize, obs_size: usize) -> Self {
        Batch {
            inner: core::Batch::new(n, obs_size),
            max_steps: None,
            actions: Vec::with_capacity(n),
            rewards: vec![0.0; n],
            flags: vec![false; 4 * n],
            signals: vec![0.0; n * core::episode::N_SIGNALS],
            no_skip: vec![false; n],
        }
    }

    /// Episode steps after which `step` and `step_sb3` truncate a row, as gymnasium's TimeLimit
    /// does (None, the default: no limit); counted from the row's last `set`. A truncated row is not
    /// finished: stepped on, it is truncated again on every step until it is `set` anew.
    #[getter]
    fn get_max_steps(&self) -> Option<usize> {
        self.max_steps
    }

    #[setter]
    fn set_max_steps(&mut self, value: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let refuse = |v: &Bound<'_, PyAny>| value_err(format!("max_steps must be a whole number >= 1 or None, got {v}"));
        self.max_steps = match value {
            None => None,
            Some(v) if v.is_instance_of::<PyBool>() => return Err(refuse(v)),
            Some(v) => match v.extract::<i64>() {
                Ok(m) if m >= 1 => Some(m as usize),
                _ => return Err(refuse(v)),
            },
        };
        Ok(())
    }

    #[getter]
    fn num_rows(&self) -> usize {
        self.inner.len()
    }

    /// Reset row `i` to a new episode (same arguments as `Episode`).
    #[pyo3(signature = (i, params_json, record, controller_json, config_json, seed))]
    fn set(&mut self, i: usize, params_json: &str, record: PyRef<'_, Record>, controller_json: &str, config_json: &str, seed: u64) -> PyResult<()> {
        let ep = build_episode(params_json, &record, controller_json, config_json, seed)?;
        self.inner.set(i, ep).map_err(value_err)
    }

    /// Write every row's observation into `obs` (rows x obs_size, float32, C-contiguous).
    fn observe(&self, mut obs: PyReadwriteArray2<'_, f32>) -> PyResult<()> {
        let o = obs.as_slice_mut().map_err(value_err)?;
        self.inner.observe(o).map_err(value_err)
    }

    /// Step all rows not in `skip`; results go into the given arrays in place. The GIL is released.
    /// `flags` is (4, rows) bool: terminated, truncated, diverged, stroke_exceeded; `signals` is
    /// (rows, N_SIGNALS) float64 (see SIGNALS). A row that reached `max_steps` is truncated.
    #[pyo3(signature = (actions, skip, obs, rewards, flags, signals))]
    #[allow(clippy::too_many_arguments)] // the caller-owned output arrays
    fn step(
        &mut self,
        py: Python<'_>,
        actions: PyReadonlyArray1<'_, f64>,
        skip: PyReadonlyArray1<'_, bool>,
        mut obs: PyReadwriteArray2<'_, f32>,
        mut rewards: PyReadwriteArray1<'_, f64>,
        mut flags: PyReadwriteArray2<'_, bool>,
        mut signals: PyReadwriteArray2<'_, f64>,
    ) -> PyResult<()> {
        let a = actions.as_slice().map_err(|e| value_err(format!("actions: {e}")))?;
        let sk = skip.as_slice().map_err(|e| value_err(format!("skip: {e}")))?;
        let f = flags.as_slice_mut().map_err(|e| value_err(format!("flags: {e}")))?;
        let o = obs.as_slice_mut().map_err(|e| value_err(format!("obs: {e}")))?;
        let sig = signals.as_slice_mut().map_err(|e| value_err(format!("signals: {e}")))?;
        step_rows(py, &mut self.inner, self.max_steps, a, sk, o, slice_mut(&mut rewards, "rewards")?, f, sig)
    }

    /// `actions` (float32 or float64, one per row, any shape, or anything NumPy converts) as a new
    /// float64 array of one value per row, checked as `step_sb3` checks them: a wrong count, or an
    /// action that is not finite, is refused with the row named.
    fn check_actions<'py>(&mut self, py: Python<'py>, actions: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        read_actions(py, actions, self.inner.len(), &mut self.actions)?;
        Ok(PyArray1::from_slice(py, &self.actions))
    }

    /// The vector env's SAME_STEP step for stable-baselines3 in one call, on the batch's own
    /// buffers: read and check `actions` (float32 or float64, one per row, any shape), step every
    /// row, and truncate a row at `max_steps`. Returns fresh arrays (observations float32, rewards
    /// float32, dones: terminated or truncated) and the rows that ended, each as (row, truncated and
    /// not terminated). On error nothing has moved.
    #[allow(clippy::type_complexity)] // the returned tuple
    fn step_sb3<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray2<f32>>, Bound<'py, PyArray1<f32>>, Bound<'py, PyArray1<bool>>, Vec<(usize, bool)>)> {
        let n = self.inner.len();
        read_actions(py, actions, n, &mut self.actions)?;
        let (obs, rewards, dones) = (PyArray2::<f32>::zeros(py, [n, self.inner.obs_size()], false), PyArray1::<f32>::zeros(py, [n], false), PyArray1::<bool>::zeros(py, [n], false));
        // SAFETY: the three arrays were just made (initialized to zeros, C-contiguous) and only these
        // local handles refer to them, so these slices are their only references; no Python code
        // can reach them while the step runs with the GIL released.
        let (o, rw, dn) = unsafe { (obs.as_slice_mut().map_err(value_err)?, rewards.as_slice_mut().map_err(value_err)?, dones.as_slice_mut().map_err(value_err)?) };
        step_rows(py, &mut self.inner, self.max_steps, &self.actions, &self.no_skip, o, &mut self.rewards, &mut self.flags, &mut self.signals)?;
        for (out, r) in rw.iter_mut().zip(&self.rewards) {
            *out = *r as f32;
        }
        let mut ended = Vec::new();
        let (terminated, truncated) = (&self.flags[..n], &self.flags[n..2 * n]);
        for (i, out) in dn.iter_mut().enumerate() {
            *out = terminated[i] || truncated[i];
            if *out {
                ended.push((i, truncated[i] && !terminated[i]));
            }
        }
        Ok((obs, rewards, dones, ended))
    }

    /// Physical signals of every row into `out` (rows x N_SIGNALS, float64, SI; see SIGNALS).
    fn signals(&self, mut out: PyReadwriteArray2<'_, f64>) -> PyResult<()> {
        let o = out.as_slice_mut().map_err(value_err)?;
        let n = core::episode::N_SIGNALS;
        if o.len() != self.inner.len() * n {
            return Err(value_err(format!("signals buffer has {} entries, expected {}", o.len(), self.inner.len() * n)));
        }
        for (i, chunk) in o.chunks_mut(n).enumerate() {
            let ep = self.inner.get(i).ok_or_else(|| value_err(format!("row {i} was never reset")))?;
            chunk.copy_from_slice(&ep.signals());
        }
        Ok(())
    }

    /// Episode metrics of row `i` so far, as JSON.
    fn metrics_json(&self, i: usize) -> PyResult<String> {
        let ep = self.inner.get(i).ok_or_else(|| value_err(format!("row {i} was never reset")))?;
        to_json(&ep.metrics())
    }

    /// Time histories of row `i` (when its config asked for them), else None.
    fn history<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Option<Bound<'py, PyDict>>> {
        let ep = self.inner.get(i).ok_or_else(|| value_err(format!("row {i} was never reset")))?;
        match ep.history() {
            Some(h) => Ok(Some(history_dict(py, h)?)),
            None => Ok(None),
        }
    }
}
