//! The module's functions: parameter and config defaults and checks, the paper's law, the actuator's
//! response, the record readers, the synthetic motion and a whole simulated episode.

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use isobridge_env as core;
use isobridge_env::{BridgeParams, Controller, EpisodeConfig, SyntheticSpec};

use crate::convert::{config_from, controller_from, history_dict, motion_from, motion_tuple, params_from, to_json, value_err, SIGNAL_CHUNK_SUBSTEPS};

/// Default bridge parameters as a JSON object (SI units).
#[pyfunction]
pub(crate) fn default_params_json() -> PyResult<String> {
    to_json(&BridgeParams::default())
}

/// The named actuators as JSON: a list of `{"name", "summary", "fields": {field: value}}`, the
/// default first (the core's `presets`).
#[pyfunction]
pub(crate) fn actuator_presets_json() -> PyResult<String> {
    let list: Vec<serde_json::Value> = core::presets::ACTUATOR_PRESETS
        .iter()
        .map(|p| {
            let fields: serde_json::Map<String, serde_json::Value> = p.fields.iter().map(|(k, v)| (k.to_string(), serde_json::Value::from(*v))).collect();
            serde_json::json!({"name": p.name, "summary": p.summary, "fields": fields})
        })
        .collect();
    to_json(&list)
}

/// Validate parameters given as JSON; returns the complete, normalized JSON.
#[pyfunction]
pub(crate) fn validate_params_json(params_json: &str) -> PyResult<String> {
    to_json(&params_from(params_json)?)
}

/// Validate an episode config given as JSON; returns the complete, normalized JSON.
#[pyfunction]
pub(crate) fn validate_config_json(config_json: &str) -> PyResult<String> {
    to_json(&config_from(config_json)?)
}

/// Default episode config (observation scaling, reward weights) as JSON.
#[pyfunction]
pub(crate) fn default_config_json() -> PyResult<String> {
    to_json(&EpisodeConfig::default())
}

/// The paper's law, eq. (14), as the in-loop controller's JSON, for Q(2,2) and R in the paper's units
/// (lb, in, s) and the deck weight in N; Q22 = 0 is the passive controller.
#[pyfunction]
pub(crate) fn paper_controller_json(q22: f64, r: f64, weight_n: f64) -> PyResult<String> {
    to_json(&Controller::paper(q22, r, weight_n).map_err(value_err)?)
}

/// The passive in-loop controller's JSON.
#[pyfunction]
pub(crate) fn passive_controller_json() -> PyResult<String> {
    to_json(&Controller::Passive)
}

/// Gain of the paper's law, eq. (14), in kg, for Q(2,2) and R in the paper's units (lb, in, s).
#[pyfunction]
pub(crate) fn paper_gain_kg(q22: f64, r: f64, weight_n: f64) -> PyResult<f64> {
    core::paper_gain_kg(q22, r, weight_n).map_err(value_err)
}

/// Equivalent delay of the actuator chain for parameters given as JSON, s: the phase slope of the
/// command-to-force response over 0.5-5 Hz, with the control period's hold (what a white-noise
/// identification measures).
#[pyfunction]
pub(crate) fn equivalent_delay_s(params_json: &str) -> PyResult<f64> {
    Ok(core::actuator::equivalent_delay_s(&params_from(params_json)?))
}

/// Command-to-force frequency response at `freq_hz` (Hz) for parameters given as JSON: (gain,
/// phase in radians, continuous), the control period's hold included.
#[pyfunction]
pub(crate) fn actuator_response(params_json: &str, freq_hz: f64) -> PyResult<(f64, f64)> {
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
pub(crate) fn read_at2<'py>(py: Python<'py>, path: &str, max_pga_g: f64) -> PyResult<(Bound<'py, PyArray1<f64>>, f64, String)> {
    let m = py.detach(|| core::records::read_at2(std::path::Path::new(path), max_pga_g)).map_err(value_err)?;
    py.check_signals()?; // a Ctrl-C during the read: KeyboardInterrupt here, cleanly
    Ok(motion_tuple(py, m))
}

/// Read a CSV / text record: `time,accel` lines, or one column with `dt`. `unit_m_s2` converts the
/// file's acceleration unit (9.80665 for g); a peak above `max_pga_g` is refused.
#[pyfunction]
#[pyo3(signature = (path, dt=None, unit_m_s2=9.80665, max_pga_g=5.0))]
pub(crate) fn read_table<'py>(py: Python<'py>, path: &str, dt: Option<f64>, unit_m_s2: f64, max_pga_g: f64) -> PyResult<(Bound<'py, PyArray1<f64>>, f64, String)> {
    let m = py.detach(|| core::records::read_table(std::path::Path::new(path), dt, unit_m_s2, max_pga_g)).map_err(value_err)?;
    py.check_signals()?;
    Ok(motion_tuple(py, m))
}

/// Default synthetic spec (the paper's artificial motion) as JSON.
#[pyfunction]
pub(crate) fn default_synthetic_json() -> PyResult<String> {
    to_json(&SyntheticSpec::default())
}

/// Generate a seeded Clough-Penzien motion from a JSON spec: (accel m/s^2, dt s, name).
#[pyfunction]
pub(crate) fn synthetic<'py>(py: Python<'py>, spec_json: &str, seed: u64) -> PyResult<(Bound<'py, PyArray1<f64>>, f64, String)> {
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
pub(crate) fn simulate<'py>(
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
