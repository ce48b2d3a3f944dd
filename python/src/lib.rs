//! `isobridge._core`: pyo3 bindings for `isobridge-env`. This crate only converts types; the physics,
//! readers and episode logic live in the Rust core. Parameters and configs cross as JSON (serde on the
//! Rust side, so unknown or bad fields are named in the error).

use numpy::PyArray1;
use pyo3::prelude::*;

use isobridge_env as core;

mod batch;
mod convert;
mod episode;
mod functions;

use batch::Batch;
use episode::{Episode, Record};
use functions::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // Load NumPy's C API now: loaded lazily, it would run an import at the first array, and a
    // Ctrl-C pending at that moment made rust-numpy panic.
    let _ = PyArray1::<f64>::zeros(m.py(), 1, false);
    m.add_function(wrap_pyfunction!(default_params_json, m)?)?;
    m.add_function(wrap_pyfunction!(actuator_presets_json, m)?)?;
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
