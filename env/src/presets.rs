//! The named actuators: each a set of the actuator chain's parameters and the computer's period,
//! applied over the other parameters (single fields can still be set on top).
//!
//! - `table`: the default (`isobridge/SlidingBridge-v1`), the reconciled shake-table actuator: a fast linear force loop (100 Hz, damping 0.7)
//!   behind 0.5 ms, the load cells read through a 6 Hz low-pass (what makes the white-noise test
//!   identify 48 ms), the computer at 5 ms; calibrated to Table 1, the 48 ms and Fig. 6 at once
//!   (`experiments/paper/calibrate_actuator.py`, docs/MODEL.md);
//! - `slow-loop`: the default of `isobridge/SlidingBridge-v0`, a slow linear servo loop (8 Hz,
//!   damping 0.9) behind 8.8 ms, the computer at 10 ms;
//! - `pure-delay`: the bare 48 ms transport delay, no loop, a physical spring, the computer at 10 ms;
//! - `ideal`: the paper's analytical actuator (no delay, no loop, a physical spring), the computer at
//!   10 ms (Table 2's model; a law sampled at 10 ms then has the hold's 5 ms as its only delay).

use crate::params::{
    BridgeParams, MAP_PHYSICS_DT_S, SLOW_LOOP_DELAY_S, SLOW_LOOP_SERVO_DAMPING, SLOW_LOOP_SERVO_FREQ_HZ, TABLE_CONTROL_DT_S, TABLE_DELAY_S,
    TABLE_LOAD_CELL_FILTER_HZ, TABLE_PHYSICS_DT_S, TABLE_SERVO_DAMPING, TABLE_SERVO_FREQ_HZ,
};

/// A named actuator: its name, one line on what it is, and its fields (every field any preset
/// sets, so switching presets leaves nothing of the previous one behind).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActuatorPreset {
    pub name: &'static str,
    pub summary: &'static str,
    pub fields: [(&'static str, f64); 12],
}

#[allow(clippy::too_many_arguments)]
const fn preset(name: &'static str, summary: &'static str, delay: f64, servo: f64, damping: f64, overlap: f64, leak: f64, load_cell: f64, spring: f64, control: f64, physics: f64) -> ActuatorPreset {
    ActuatorPreset {
        name,
        summary,
        fields: [
            ("delay_s", delay),
            ("servo_freq_hz", servo),
            ("servo_damping_ratio", damping),
            ("actuator_lag_s", 0.0),
            ("valve_overlap_n", overlap),
            ("valve_leak_ratio", leak),
            ("load_cell_filter_hz", load_cell),
            ("spring_through_actuator", spring),
            ("accel_filter_hz", 0.0),
            ("control_dt_s", control),
            ("physics_dt_s", physics),
            ("wen_map", 1.0),
        ],
    }
}

/// Every preset, the default first.
pub const ACTUATOR_PRESETS: [ActuatorPreset; 4] = [
    preset("table", "the reconciled shake-table actuator: a fast force loop (100 Hz) behind 0.5 ms, the load cells read through 6 Hz, the computer at 5 ms",
           TABLE_DELAY_S, TABLE_SERVO_FREQ_HZ, TABLE_SERVO_DAMPING, 0.0, 1.0, TABLE_LOAD_CELL_FILTER_HZ, 1.0,
           TABLE_CONTROL_DT_S, TABLE_PHYSICS_DT_S),
    preset("slow-loop", "a slow servo loop (8 Hz, damping 0.9) behind 8.8 ms, the computer at 10 ms",
           SLOW_LOOP_DELAY_S, SLOW_LOOP_SERVO_FREQ_HZ, SLOW_LOOP_SERVO_DAMPING, 0.0, 1.0, 0.0, 1.0, 0.01, MAP_PHYSICS_DT_S),
    preset("pure-delay", "the bare 48 ms transport delay: no loop, a physical spring, the computer at 10 ms",
           0.048, 0.0, SLOW_LOOP_SERVO_DAMPING, 0.0, 1.0, 0.0, 0.0, 0.01, MAP_PHYSICS_DT_S),
    preset("ideal", "the paper's analytical actuator (Table 2's model): no delay, no loop, a physical spring, the computer at 10 ms",
           0.0, 0.0, SLOW_LOOP_SERVO_DAMPING, 0.0, 1.0, 0.0, 0.0, 0.01, MAP_PHYSICS_DT_S),
];

/// The preset called `name`, or an error listing the names.
pub fn actuator_preset(name: &str) -> Result<&'static ActuatorPreset, String> {
    ACTUATOR_PRESETS.iter().find(|p| p.name == name).ok_or_else(|| {
        let names: Vec<&str> = ACTUATOR_PRESETS.iter().map(|p| p.name).collect();
        format!("unknown actuator {name:?}: the presets are {}", names.join(", "))
    })
}

impl BridgeParams {
    /// The default physics with the ideal actuator of the paper's analytical model (Table 2): no
    /// delay, no servo loop, no lag, a physical spring, unfiltered sensors (the `ideal` preset).
    pub fn analytical() -> Self {
        BridgeParams::default().with_actuator("ideal").expect("a preset")
    }

    /// The default physics with the `slow-loop` actuator (the default of `isobridge/SlidingBridge-v0`).
    pub fn slow_loop() -> Self {
        BridgeParams::default().with_actuator("slow-loop").expect("a preset")
    }

    /// The pure 48 ms transport delay and nothing else (no servo loop, no lag, a physical spring,
    /// unfiltered sensors): the `pure-delay` preset.
    pub fn pure_delay() -> Self {
        BridgeParams::default().with_actuator("pure-delay").expect("a preset")
    }

    /// These parameters with the actuator preset `name`'s fields.
    pub fn with_actuator(self, name: &str) -> Result<BridgeParams, String> {
        let preset = actuator_preset(name)?;
        let mut value = serde_json::to_value(self).map_err(|e| e.to_string())?;
        let map = value.as_object_mut().ok_or("bridge parameters are not an object")?;
        for (field, v) in preset.fields {
            // Every preset field is a field of BridgeParams (tested), so this only overwrites.
            map.insert(field.to_string(), serde_json::Value::from(v));
        }
        serde_json::from_value(value).map_err(|e| e.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_is_valid_and_names_only_known_fields() {
        let known: Vec<&str> = BridgeParams::default().fields().iter().map(|(n, _)| *n).collect();
        for p in ACTUATOR_PRESETS {
            for (f, _) in p.fields {
                assert!(known.contains(&f), "{}: {f}", p.name);
            }
            let params = BridgeParams::default().with_actuator(p.name).unwrap();
            params.validate().unwrap_or_else(|e| panic!("{}: {e}", p.name));
            for (f, v) in p.fields {
                let got = params.fields().iter().find(|(n, _)| *n == f).unwrap().1;
                assert_eq!(got, v, "{}: {f}", p.name);
            }
        }
        // The first is the default's actuator.
        assert_eq!(BridgeParams::default().with_actuator(ACTUATOR_PRESETS[0].name).unwrap(), BridgeParams::default());
        let e = BridgeParams::default().with_actuator("fast").unwrap_err();
        assert!(e.contains("fast") && e.contains("pure-delay"), "{e}");
    }

    #[test]
    fn presets_leave_the_other_fields_alone() {
        let base = BridgeParams { fmax: 0.15, tail_s: 3.0, ..BridgeParams::default() };
        let p = base.clone().with_actuator("pure-delay").unwrap();
        assert_eq!((p.fmax, p.tail_s, p.weight_n), (0.15, 3.0, base.weight_n));
        assert_eq!(p.delay_s, 0.048);
    }
}
