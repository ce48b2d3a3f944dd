//! Single-episode throughput of the physics core (no Python): physics substeps and env steps per
//! second for the passive system, the paper's law without and with the 48 ms delay.
//!
//!     cargo run --release -p isobridge-env --example bench_episode
//!
//! Prints one JSON object. Uses the paper's artificial motion (20 s + 10 s tail), best of 5 runs.

use std::time::Instant;

use isobridge_env::*;

fn main() {
    let motion = synthetic::generate(&SyntheticSpec::paper_artificial(), 0).expect("synthetic motion");
    let mut out = Vec::new();
    for (name, q22, delay) in [("passive", 0.0, 0.048), ("paper_no_delay", 100.62, 0.0), ("paper_48ms", 100.62, 0.048)] {
        let p = BridgeParams { delay_s: delay, ..BridgeParams::default() };
        let c = Controller::paper(q22, 1.0, p.weight_n).expect("gain");
        let mut best = f64::INFINITY;
        let mut steps = 0usize;
        for _ in 0..5 {
            let t = Instant::now();
            let (m, _) = simulate(&p, &motion, c, 0, false).expect("simulate");
            best = best.min(t.elapsed().as_secs_f64());
            steps = m.steps;
        }
        let substeps = (steps * p.substeps_per_control()) as f64;
        out.push(format!(
            "\"{name}\": {{\"ns_per_substep\": {:.1}, \"env_steps_per_s\": {:.0}, \"sim_s_per_wall_s\": {:.0}}}",
            best / substeps * 1e9,
            steps as f64 / best,
            steps as f64 * p.control_dt_s / best
        ));
    }
    println!("{{{}}}", out.join(", "));
}
