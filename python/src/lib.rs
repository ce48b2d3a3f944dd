//! `isobridge._core`: pyo3 bindings for `isobridge-env`. This crate only converts types; the physics,
//! readers and episode logic live in the Rust core. Parameters and configs cross as JSON (serde on the
//! Rust side, so unknown or bad fields are named in the error).

use numpy::{PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyReadonlyArray1, PyReadwriteArray1, PyReadwriteArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict};

use isobridge_env as core;
use std::sync::Arc;

use isobridge_env::{BridgeParams, Controller, EpisodeConfig, GroundMotion, MotionView, SyntheticSpec};

/// Physics substeps between two checks for Ctrl-C in a long call (about 0.1 s of one core).
const SIGNAL_CHUNK_SUBSTEPS: u64 = 1_000_000;

fn value_err(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn params_from(json: &str) -> PyResult<BridgeParams> {
    BridgeParams::from_json(json).map_err(value_err)
}

fn motion_from(name: &str, dt: f64, accel: PyReadonlyArray1<'_, f64>) -> PyResult<GroundMotion> {
    let a = accel.as_slice().map_err(value_err)?.to_vec();
    GroundMotion::new(name, dt, a).map_err(value_err)
}

fn config_from(json: &str) -> PyResult<EpisodeConfig> {
    let c: EpisodeConfig = serde_json::from_str(json).map_err(|e| value_err(format!("episode config: {e}")))?;
    c.validate().map_err(value_err)?;
    Ok(c)
}

/// The in-loop controller, as its serde enum in JSON: `{"kind": "passive"}` or
/// `{"kind": "accel_feedback", "gain_kg": ...}` (see `paper_controller_json`).
fn controller_from(json: &str) -> PyResult<Controller> {
    let c: Controller = serde_json::from_str(json).map_err(|e| value_err(format!("controller: {e}")))?;
    c.validate().map_err(value_err)?;
    Ok(c)
}

fn to_json<T: serde::Serialize>(v: &T) -> PyResult<String> {
    serde_json::to_string(v).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

fn motion_tuple<'py>(py: Python<'py>, m: GroundMotion) -> (Bound<'py, PyArray1<f64>>, f64, String) {
    (PyArray1::from_vec(py, m.accel), m.dt, m.name)
}

fn history_dict<'py>(py: Python<'py>, h: &core::History) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in [
        ("time", &h.time),
        ("ground_accel", &h.ground_accel),
        ("abs_accel", &h.abs_accel),
        ("abs_accel_measured", &h.abs_accel_measured),
        ("rel_disp", &h.rel_disp),
        ("rel_vel", &h.rel_vel),
        ("control_force", &h.control_force),
        ("wen_y", &h.wen_y),
    ] {
        d.set_item(k, PyArray1::from_slice(py, v))?;
    }
    Ok(d)
}

/// Default bridge parameters as a JSON object (SI units).
#[pyfunction]
fn default_params_json() -> PyResult<String> {
    to_json(&BridgeParams::default())
}

/// Validate parameters given as JSON; returns the complete, normalized JSON.
#[pyfunction]
fn validate_params_json(params_json: &str) -> PyResult<String> {
    to_json(&params_from(params_json)?)
}

/// Validate an episode config given as JSON; returns the complete, normalized JSON.
#[pyfunction]
fn validate_config_json(config_json: &str) -> PyResult<String> {
    to_json(&config_from(config_json)?)
}

/// Default episode config (observation scaling, reward weights) as JSON.
#[pyfunction]
fn default_config_json() -> PyResult<String> {
    to_json(&EpisodeConfig::default())
}

/// The paper's law, eq. (14), as the in-loop controller's JSON, for Q(2,2) and R in the paper's units
/// (lb, in, s) and the deck weight in N; Q22 = 0 is the passive controller.
#[pyfunction]
fn paper_controller_json(q22: f64, r: f64, weight_n: f64) -> PyResult<String> {
    to_json(&Controller::paper(q22, r, weight_n).map_err(value_err)?)
}

/// The passive in-loop controller's JSON.
#[pyfunction]
fn passive_controller_json() -> PyResult<String> {
    to_json(&Controller::Passive)
}

/// Gain of the paper's law, eq. (14), in kg, for Q(2,2) and R in the paper's units (lb, in, s).
#[pyfunction]
fn paper_gain_kg(q22: f64, r: f64, weight_n: f64) -> PyResult<f64> {
    core::paper_gain_kg(q22, r, weight_n).map_err(value_err)
}

/// Equivalent delay of the actuator chain for parameters given as JSON, s: the phase slope of the
/// command-to-force response over 0.5-5 Hz, with the control period's hold (what a white-noise
/// identification measures).
#[pyfunction]
fn equivalent_delay_s(params_json: &str) -> PyResult<f64> {
    Ok(core::actuator::equivalent_delay_s(&params_from(params_json)?))
}

/// Command-to-force frequency response at `freq_hz` (Hz) for parameters given as JSON: (gain,
/// phase in radians, continuous), the control period's hold included.
#[pyfunction]
fn actuator_response(params_json: &str, freq_hz: f64) -> PyResult<(f64, f64)> {
    if !(freq_hz.is_finite() && freq_hz >= 0.0) {
        return Err(value_err(format!("freq_hz = {freq_hz} must be a finite number >= 0")));
    }
    let p = params_from(params_json)?;
    let w = 2.0 * std::f64::consts::PI * freq_hz;
    Ok((core::actuator::gain(&p, w), core::actuator::phase_rad(&p, w)))
}

/// Read a PEER AT2 file in the units its header states: (accel m/s^2, dt s, name). A peak above
/// `max_pga_g` is refused (inf: no bound). Errors name the file and line.
#[pyfunction]
#[pyo3(signature = (path, max_pga_g=5.0))]
fn read_at2<'py>(py: Python<'py>, path: &str, max_pga_g: f64) -> PyResult<(Bound<'py, PyArray1<f64>>, f64, String)> {
    let m = py.detach(|| core::ground::read_at2(std::path::Path::new(path), max_pga_g)).map_err(value_err)?;
    py.check_signals()?; // a Ctrl-C during the read: KeyboardInterrupt here, cleanly
    Ok(motion_tuple(py, m))
}

/// Read a CSV / text record: `time,accel` lines, or one column with `dt`. `unit_m_s2` converts the
/// file's acceleration unit (9.80665 for g); a peak above `max_pga_g` is refused.
#[pyfunction]
#[pyo3(signature = (path, dt=None, unit_m_s2=9.80665, max_pga_g=5.0))]
fn read_table<'py>(py: Python<'py>, path: &str, dt: Option<f64>, unit_m_s2: f64, max_pga_g: f64) -> PyResult<(Bound<'py, PyArray1<f64>>, f64, String)> {
    let m = py.detach(|| core::ground::read_table(std::path::Path::new(path), dt, unit_m_s2, max_pga_g)).map_err(value_err)?;
    py.check_signals()?;
    Ok(motion_tuple(py, m))
}

/// Default synthetic spec (the paper's artificial motion) as JSON.
#[pyfunction]
fn default_synthetic_json() -> PyResult<String> {
    to_json(&SyntheticSpec::default())
}

/// Generate a seeded Clough-Penzien motion from a JSON spec: (accel m/s^2, dt s, name).
#[pyfunction]
fn synthetic<'py>(py: Python<'py>, spec_json: &str, seed: u64) -> PyResult<(Bound<'py, PyArray1<f64>>, f64, String)> {
    let spec: SyntheticSpec = serde_json::from_str(spec_json).map_err(|e| value_err(format!("synthetic spec: {e}")))?;
    let mut g = core::synthetic::Generator::new(&spec, seed).map_err(value_err)?;
    // In chunks, with a check for Ctrl-C between them (a 1e7-sample record takes seconds).
    while !py.detach(|| g.advance(SIGNAL_CHUNK_SUBSTEPS as usize / 4)) {
        py.check_signals()?;
    }
    let m = g.finish().map_err(value_err)?;
    Ok(motion_tuple(py, m))
}

/// Run a whole episode with the in-loop controller (gain on the absolute acceleration, kg; 0 =
/// passive). Returns (metrics JSON, history dict or None).
#[pyfunction]
#[pyo3(signature = (params_json, name, dt, accel, controller_json, seed=0, history=false))]
#[allow(clippy::too_many_arguments)] // mirrors the Python signature
fn simulate<'py>(
    py: Python<'py>,
    params_json: &str,
    name: &str,
    dt: f64,
    accel: PyReadonlyArray1<'py, f64>,
    controller_json: &str,
    seed: u64,
    history: bool,
) -> PyResult<(String, Option<Bound<'py, PyDict>>)> {
    let p = params_from(params_json)?;
    let m = motion_from(name, dt, accel)?;
    let c = controller_from(controller_json)?;
    let mut ep = core::episode::simulation(&p, &m, c, seed, history).map_err(value_err)?;
    // In chunks of about 0.1 s of compute, with the GIL released; between them Python's signal
    // handlers run, so Ctrl-C stops a long episode promptly (KeyboardInterrupt).
    loop {
        let done = py.detach(|| ep.run_for(SIGNAL_CHUNK_SUBSTEPS)).map_err(value_err)?;
        if done {
            break;
        }
        py.check_signals()?;
    }
    let (metrics, h) = ep.into_results();
    let h = match h {
        Some(h) => Some(history_dict(py, &h)?),
        None => None,
    };
    Ok((to_json(&metrics)?, h))
}

fn build_episode(params_json: &str, record: &Record, controller_json: &str, config_json: &str, seed: u64) -> PyResult<core::Episode> {
    core::Episode::new(params_from(params_json)?, record.inner.clone(), controller_from(controller_json)?, config_from(config_json)?, seed).map_err(value_err)
}

/// A ground motion as the core reads it: the samples of a record, held once and shared by every
/// episode built on it or on a view of it (a window, scaled), never copied per episode.
#[pyclass(module = "isobridge._core", frozen)]
struct Record {
    inner: MotionView,
}

#[pymethods]
impl Record {
    /// The samples `accel` (m/s^2, at `dt` s), checked and copied once.
    #[new]
    fn new(name: &str, dt: f64, accel: PyReadonlyArray1<'_, f64>) -> PyResult<Self> {
        Ok(Record { inner: MotionView::whole(Arc::new(motion_from(name, dt, accel)?)) })
    }

    /// The source record's samples `start..stop` times `scale`, named `name`, sharing this record's
    /// samples: each reads as the same float as the element of ``accel[start:stop] * scale``.
    fn view(&self, scale: f64, start: usize, stop: usize, name: &str) -> PyResult<Record> {
        let len = stop.checked_sub(start).ok_or_else(|| value_err(format!("record view: stop {stop} < start {start}")))?;
        let inner = MotionView::new(self.inner.source().clone(), scale, start, len, name).map_err(value_err)?;
        Ok(Record { inner })
    }

    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt()
    }
    /// Peak absolute acceleration, m/s^2.
    #[getter]
    fn pga(&self) -> f64 {
        self.inner.pga()
    }
    fn __len__(&self) -> usize {
        self.inner.len()
    }
    /// The samples read, m/s^2 (a new array).
    fn accel<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.inner.to_motion().accel)
    }
}

/// One running episode, stepped one control period at a time.
#[pyclass(module = "isobridge._core")]
struct Episode {
    inner: core::Episode,
}

#[pymethods]
impl Episode {
    #[new]
    #[pyo3(signature = (params_json, record, controller_json, config_json, seed))]
    fn new(params_json: &str, record: PyRef<'_, Record>, controller_json: &str, config_json: &str, seed: u64) -> PyResult<Self> {
        Ok(Episode { inner: build_episode(params_json, &record, controller_json, config_json, seed)? })
    }

    /// Advance one control period; returns (reward, terminated, truncated, diverged, stroke_exceeded).
    fn step(&mut self, py: Python<'_>, action: f64) -> PyResult<(f64, bool, bool, bool, bool)> {
        let ep = &mut self.inner;
        let r = py.detach(|| ep.step(action)).map_err(value_err)?;
        Ok((r.reward, r.terminated, r.truncated, r.diverged, r.stroke_exceeded))
    }

    /// Write the observation into a float32 array of length `obs_size`, in place.
    fn observe(&self, mut out: PyReadwriteArray1<'_, f32>) -> PyResult<()> {
        let s = out.as_slice_mut().map_err(value_err)?;
        self.inner.observe(s).map_err(value_err)
    }

    #[getter]
    fn obs_size(&self) -> usize {
        self.inner.config().obs.size()
    }
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time()
    }
    #[getter]
    fn step_index(&self) -> usize {
        self.inner.step_index()
    }
    #[getter]
    fn n_steps(&self) -> usize {
        self.inner.n_steps()
    }
    #[getter]
    fn done(&self) -> bool {
        self.inner.is_done()
    }

    /// Sensor readings (with noise) and the true state at the current instant, SI.
    fn signals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let s = self.inner.sensors();
        let st = self.inner.state();
        let out = self.inner.true_outputs();
        d.set_item("measured_abs_accel", s.abs_accel)?;
        d.set_item("measured_rel_disp", s.rel_disp)?;
        d.set_item("measured_rel_vel", s.rel_vel)?;
        d.set_item("ground_accel", s.ground_accel)?;
        d.set_item("abs_accel", out.abs_accel)?;
        d.set_item("rel_disp", st.rel_disp)?;
        d.set_item("rel_vel", st.rel_vel)?;
        d.set_item("wen_y", st.wen_y)?;
        d.set_item("control_force", out.control_force)?;
        d.set_item("friction_force", out.friction_force)?;
        d.set_item("time", self.inner.time())?;
        Ok(d)
    }

    /// Episode metrics so far, as JSON.
    fn metrics_json(&self) -> PyResult<String> {
        to_json(&self.inner.metrics())
    }

    /// Time histories (only when the config asked for them), else None.
    fn history<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        match self.inner.history() {
            Some(h) => Ok(Some(history_dict(py, h)?)),
            None => Ok(None),
        }
    }
}

/// N episodes stepped together, in parallel over all cores: `step` writes into caller-owned arrays,
/// `step_sb3` into the batch's own buffers and fresh arrays it returns.
#[pyclass(module = "isobridge._core")]
struct Batch {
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

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // Load NumPy's C API now: loaded lazily, it would run an import at the first array, and a
    // Ctrl-C pending at that moment made rust-numpy panic.
    let _ = PyArray1::<f64>::zeros(m.py(), 1, false);
    m.add_function(wrap_pyfunction!(default_params_json, m)?)?;
    m.add_function(wrap_pyfunction!(validate_params_json, m)?)?;
    m.add_function(wrap_pyfunction!(default_config_json, m)?)?;
    m.add_function(wrap_pyfunction!(validate_config_json, m)?)?;
    m.add_function(wrap_pyfunction!(paper_gain_kg, m)?)?;
    m.add_function(wrap_pyfunction!(paper_controller_json, m)?)?;
    m.add_function(wrap_pyfunction!(passive_controller_json, m)?)?;
    m.add_function(wrap_pyfunction!(equivalent_delay_s, m)?)?;
    m.add_function(wrap_pyfunction!(actuator_response, m)?)?;
    m.add_function(wrap_pyfunction!(read_at2, m)?)?;
    m.add_function(wrap_pyfunction!(read_table, m)?)?;
    m.add_function(wrap_pyfunction!(default_synthetic_json, m)?)?;
    m.add_function(wrap_pyfunction!(synthetic, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_class::<Record>()?;
    m.add_class::<Episode>()?;
    m.add_class::<Batch>()?;
    m.add("N_SIGNALS", core::episode::N_SIGNALS)?;
    m.add("SIGNALS", core::episode::SIGNALS.to_vec())?;
    m.add("OBS_HIGH", core::episode::OBS_HIGH.to_vec())?;
    m.add("OBS_MEASURED", core::episode::OBS_MEASURED)?;
    m.add("MAX_PENDING", core::observation::MAX_PENDING)?;
    m.add("OBS_FIELDS", core::episode::OBS_FIELDS.to_vec())?;
    m.add("PAPER_Q22", core::controller::PAPER_Q22.to_vec())?;
    m.add("PAPER_Q22_DEFAULT", core::controller::PAPER_Q22_DEFAULT)?;
    m.add("G", core::units::G)?;
    m.add("INCH", core::units::INCH)?;
    m.add("LBF", core::units::LBF)?;
    Ok(())
}
