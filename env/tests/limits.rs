//! Bounds on work and memory: an episode that would run for hours, or a history that would not fit,
//! is refused up front with a message naming the cause; a long episode runs in chunks (so a caller
//! can check for an interrupt between them) to the same result as in one go.

use isobridge_env::episode::{simulation, MAX_EPISODE_SUBSTEPS, MAX_HISTORY_STEPS};
use isobridge_env::*;

fn motion(n: usize, dt: f64) -> GroundMotion {
    GroundMotion::new("m", dt, (0..n).map(|i| (i as f64 * 0.05).sin()).collect()).unwrap()
}

#[test]
fn too_many_substeps_are_refused_naming_the_cause() {
    // A day-long record at the finest physics step: ~1e11 substeps.
    let p = BridgeParams { physics_dt_s: 1.0e-6, control_dt_s: 1.0e-3, ..BridgeParams::default() };
    let m = motion(86_400, 1.0);
    let Err(e) = simulation(&p, &m, Controller::Passive, 0, false) else { panic!("accepted") };
    assert!(e.contains("physics steps") && e.contains("physics_dt_s") && e.contains(&format!("{MAX_EPISODE_SUBSTEPS:.0e}")), "{e}");
}

#[test]
fn a_history_too_large_for_memory_is_refused_and_none_is_reserved_up_front() {
    let p = BridgeParams { physics_dt_s: 1.0e-6, control_dt_s: 1.0e-6, tail_s: 0.0, ..BridgeParams::default() };
    let m = motion(40_000, 1.0e-3); // 40 s at 1 us control steps: 4e7 steps of history
    let Err(e) = simulation(&p, &m, Controller::Passive, 0, true) else { panic!("accepted") };
    assert!(e.contains("history") && e.contains("GB") && e.contains(&format!("{MAX_HISTORY_STEPS:.0e}")), "{e}");
    // Without history the same episode is accepted (it is within the substep bound).
    assert!(simulation(&p, &m, Controller::Passive, 0, false).is_ok());
}

#[test]
fn chunked_run_equals_one_go() {
    let p = BridgeParams::default();
    let m = motion(500, 0.01);
    let (whole, h1) = simulate(&p, &m, Controller::Passive, 3, true).unwrap();
    let mut ep = simulation(&p, &m, Controller::Passive, 3, true).unwrap();
    let mut chunks = 0;
    while !ep.run_for(1_000).unwrap() {
        chunks += 1;
    }
    let (chunked, h2) = ep.into_results();
    assert!(chunks > 10);
    assert_eq!(serde_json::to_string(&whole).unwrap(), serde_json::to_string(&chunked).unwrap());
    assert_eq!(h1.unwrap().abs_accel, h2.unwrap().abs_accel);
}

#[test]
fn one_control_step_is_bounded_in_work() {
    // 1e5 substeps per control step would make one batch step of 1024 rows take seconds.
    let p = BridgeParams { physics_dt_s: 1.0e-5, control_dt_s: 1.0, ..BridgeParams::default() };
    let e = p.validate().unwrap_err().to_string();
    assert!(e.contains("control_dt_s") && e.contains("1e4 physics steps"), "{e}");
    assert!(BridgeParams { physics_dt_s: 1.0e-4, control_dt_s: 1.0, ..BridgeParams::default() }.validate().is_ok());
}
