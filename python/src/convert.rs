//! Conversions between Python's values and the core's types: parameters, configs and controllers cross
//! as JSON (serde on the Rust side, so unknown or bad fields are named in the error), records as
//! NumPy arrays, errors as `ValueError`.

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use isobridge_env as core;
use isobridge_env::{BridgeParams, Controller, EpisodeConfig, GroundMotion};

/// Physics substeps between two checks for Ctrl-C in a long call (about 0.1 s of one core).
pub(crate) const SIGNAL_CHUNK_SUBSTEPS: u64 = 1_000_000;

pub(crate) fn value_err(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

pub(crate) fn params_from(json: &str) -> PyResult<BridgeParams> {
    BridgeParams::from_json(json).map_err(value_err)
}

pub(crate) fn motion_from(name: &str, dt: f64, accel: PyReadonlyArray1<'_, f64>) -> PyResult<GroundMotion> {
    let a = accel.as_slice().map_err(value_err)?.to_vec();
    GroundMotion::new(name, dt, a).map_err(value_err)
}

pub(crate) fn config_from(json: &str) -> PyResult<EpisodeConfig> {
    let c: EpisodeConfig = serde_json::from_str(json).map_err(|e| value_err(format!("episode config: {e}")))?;
    c.validate().map_err(value_err)?;
    Ok(c)
}

/// The in-loop controller, as its serde enum in JSON: `{"kind": "passive"}` or
/// `{"kind": "accel_feedback", "gain_kg": ...}` (see `paper_controller_json`).
pub(crate) fn controller_from(json: &str) -> PyResult<Controller> {
    let c: Controller = serde_json::from_str(json).map_err(|e| value_err(format!("controller: {e}")))?;
    c.validate().map_err(value_err)?;
    Ok(c)
}

pub(crate) fn to_json<T: serde::Serialize>(v: &T) -> PyResult<String> {
    serde_json::to_string(v).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

pub(crate) fn motion_tuple<'py>(py: Python<'py>, m: GroundMotion) -> (Bound<'py, PyArray1<f64>>, f64, String) {
    (PyArray1::from_vec(py, m.accel), m.dt, m.name)
}

pub(crate) fn history_dict<'py>(py: Python<'py>, h: &core::History) -> PyResult<Bound<'py, PyDict>> {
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
