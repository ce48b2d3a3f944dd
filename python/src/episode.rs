//! `Record` (a ground motion's samples, shared by every episode on it) and `Episode` (one running
//! episode, stepped one control period at a time).

use numpy::{PyArray1, PyReadonlyArray1, PyReadwriteArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Arc;

use isobridge_env as core;
use isobridge_env::MotionView;

use crate::convert::{config_from, controller_from, history_dict, motion_from, params_from, to_json, value_err};

pub(crate) fn build_episode(params_json: &str, record: &Record, controller_json: &str, config_json: &str, seed: u64) -> PyResult<core::Episode> {
    core::Episode::new(params_from(params_json)?, record.inner.clone(), controller_from(controller_json)?, config_from(config_json)?, seed).map_err(value_err)
}

/// A ground motion as the core reads it: the samples of a record, held once and shared by every
/// episode built on it or on a view of it (a window, scaled), never copied per episode.
#[pyclass(module = "isobridge._core", frozen)]
pub(crate) struct Record {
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
pub(crate) struct Episode {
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
