//! The raw Rust batch loop, no Python: env-steps/s of `Batch::step` over N rows.
//!
//!     cargo run --release -p isobridge-env --example bench_batch -- N SECONDS [--params=JSON] RECORD.AT2 [RECORD.AT2 ...]
//!
//! Rows cycle through the records, each scaled to PGA 0.4 g, with default parameters (updated by
//! `--params`, e.g. `--params={"wen_map":1,"physics_dt_s":0.002}`) and zero
//! actions; a finished row is reset to a fresh episode (a clone made before timing), as an autoreset
//! would. Threads: RAYON_NUM_THREADS. Prints one JSON object.

use std::path::Path;
use std::time::Instant;

use isobridge_env::*;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 4 {
        eprintln!("usage: bench_batch N SECONDS RECORD.AT2 [RECORD.AT2 ...]");
        std::process::exit(2);
    }
    let n: usize = args[1].parse().expect("N must be a whole number");
    let seconds: f64 = args[2].parse().expect("SECONDS must be a number");
    let (params, files) = match args[3].strip_prefix("--params=") {
        Some(json) => {
            let mut v = serde_json::to_value(BridgeParams::default()).expect("params");
            let over: serde_json::Value = serde_json::from_str(json).unwrap_or_else(|e| panic!("--params: {e}"));
            for (k, x) in over.as_object().expect("--params must be a JSON object") {
                v[k] = x.clone();
            }
            (serde_json::from_value::<BridgeParams>(v).unwrap_or_else(|e| panic!("--params: {e}")), &args[4..])
        }
        None => (BridgeParams::default(), &args[3..]),
    };
    let motions: Vec<GroundMotion> = files
        .iter()
        .map(|p| ground::read_at2(Path::new(p), ground::DEFAULT_MAX_PGA_G).and_then(|m| m.scaled_to_pga(0.4)).unwrap_or_else(|e| panic!("{e}")))
        .collect();
    let config = EpisodeConfig { obs: ObsConfig { n_pending: 6, ..ObsConfig::default() }, ..EpisodeConfig::default() };
    let fresh: Vec<Episode> = (0..n)
        .map(|i| Episode::new(params.clone(), motions[i % motions.len()].clone(), Controller::Passive, config, i as u64).expect("episode"))
        .collect();
    let d = config.obs.size();
    let mut batch = Batch::new(n, d);
    for (i, ep) in fresh.iter().enumerate() {
        batch.set(i, ep.clone()).expect("set");
    }
    let (mut obs, mut rew) = (vec![0.0f32; n * d], vec![0.0; n]);
    let mut signals = vec![0.0; n * episode::N_SIGNALS];
    let (mut term, mut trunc, mut div, mut stroke) = (vec![false; n], vec![false; n], vec![false; n], vec![false; n]);
    let actions = vec![0.0; n];
    let mut skip = vec![false; n];
    let mut steps = 0u64;
    let start = Instant::now();
    while start.elapsed().as_secs_f64() < seconds {
        let bufs = StepBuffers { obs: &mut obs, signals: &mut signals, rewards: &mut rew, terminated: &mut term, truncated: &mut trunc, diverged: &mut div, stroke_exceeded: &mut stroke };
        batch.step(&actions, &skip, bufs).expect("step");
        for i in 0..n {
            skip[i] = term[i] || trunc[i];
            if skip[i] {
                batch.set(i, fresh[i].clone()).expect("reset");
            }
        }
        steps += 1;
    }
    let wall = start.elapsed().as_secs_f64();
    println!(
        "{{\"n\": {n}, \"threads\": {}, \"env_steps_per_s\": {:.1}, \"wall_s\": {wall:.3}, \"batch_steps\": {steps}}}",
        rayon::current_num_threads(),
        (steps as f64 * n as f64) / wall
    );
}
