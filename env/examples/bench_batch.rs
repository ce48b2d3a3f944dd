//! The raw Rust batch loop, no Python: env-steps/s of `Batch::step` over N rows.
//!
//!     cargo run --release -p isobridge-env --example bench_batch -- N SECONDS [--same-rows] [--params=JSON] [--steps=K] RECORD.AT2 [RECORD.AT2 ...]
//!
//! Runs for SECONDS of wall time, or with `--steps=K` exactly K batch steps (SECONDS then unread):
//! the same simulated work for every build, where a timed run lets a faster build reach further
//! into its records, whose phases (a deck stuck at the start, sliding in the strong motion) cost
//! differently per step. Compare two builds with `--steps`.
//!
//! Rows cycle through the records (shared, as the vector env's rows share theirs), with default
//! parameters (updated by `--params`, e.g. `--params={"wen_map":1,"physics_dt_s":0.002}`) and zero
//! actions; a finished row is reset to a fresh episode (a clone made before timing), as an autoreset
//! would. Threads: RAYON_NUM_THREADS. Prints one JSON object.
//!
//! Row `i`'s record is scaled to a PGA of `0.2 + 0.4 frac(i / phi)` g (phi the golden ratio: spread
//! evenly over the vector env's default PGA range, 0.2-0.6 g, mean 0.4 g), so
//! that no two rows run the same trajectory, as under `gymnasium.make_vec`'s randomized draws. With
//! `--same-rows` every row is at 0.4 g: rows `i` and `i + R` (R records) are then the same episode in
//! lock-step, and the exact Wen map's retakes of one chunk come in identical sets that fill its
//! retake groups; at 2 ms that measured 22-28 % faster than distinct rows at the same mean PGA (3
//! pairs, one thread; not what a user's batch does).

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use isobridge_env::*;

const USAGE: &str = "usage: bench_batch N SECONDS [--same-rows] [--params=JSON] [--steps=K] RECORD.AT2 [RECORD.AT2 ...]";

/// The usage and `why`, on stderr; exit code 2.
fn refuse(why: &str) -> ! {
    eprintln!("{USAGE}: {why}");
    std::process::exit(2);
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 4 {
        refuse("too few arguments");
    }
    let n: usize = args[1].parse().unwrap_or_else(|_| refuse(&format!("N must be a whole number, not {:?}", args[1])));
    let seconds: f64 = args[2].parse().unwrap_or_else(|_| refuse(&format!("SECONDS must be a number, not {:?}", args[2])));
    let (mut same_rows, mut params, mut fixed_steps) = (false, BridgeParams::default(), None);
    let mut rest = 3;
    while let Some(flag) = args.get(rest).filter(|a| a.starts_with("--")) {
        if flag == "--same-rows" {
            same_rows = true;
        } else if let Some(json) = flag.strip_prefix("--params=") {
            let mut v = serde_json::to_value(BridgeParams::default()).expect("params");
            let over: serde_json::Value = serde_json::from_str(json).unwrap_or_else(|e| refuse(&format!("--params: {e}")));
            for (k, x) in over.as_object().unwrap_or_else(|| refuse("--params must be a JSON object")) {
                v[k] = x.clone();
            }
            params = BridgeParams::from_json(&v.to_string()).unwrap_or_else(|e| refuse(&format!("--params: {e}")));
        } else if let Some(k) = flag.strip_prefix("--steps=") {
            fixed_steps = Some(k.parse::<u64>().ok().filter(|k| *k > 0).unwrap_or_else(|| refuse(&format!("--steps must be a whole number above 0, not {k:?}"))));
        } else {
            refuse(&format!("unknown option {flag:?}"));
        }
        rest += 1;
    }
    let files = &args[rest..];
    if files.is_empty() {
        refuse("no record given");
    }
    let records: Vec<Arc<GroundMotion>> = files.iter().map(|p| Arc::new(records::read_at2(Path::new(p), records::DEFAULT_MAX_PGA_G).unwrap_or_else(|e| refuse(&e.to_string())))).collect();
    let golden = 0.5 * (1.0 + 5f64.sqrt());
    let view = |i: usize| {
        let r = &records[i % records.len()];
        let pga_g = if same_rows { 0.4 } else { 0.2 + 0.4 * (i as f64 / golden).fract() };
        MotionView::new(r.clone(), pga_g * units::G / r.pga(), 0, r.accel.len(), r.name.clone()).unwrap_or_else(|e| panic!("{e}"))
    };
    let config = EpisodeConfig { obs: ObsConfig { n_pending: 6, ..ObsConfig::default() }, ..EpisodeConfig::default() };
    let fresh: Vec<Episode> = (0..n)
        .map(|i| Episode::new(params.clone(), view(i), Controller::Passive, config, i as u64).expect("episode"))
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
    let more = |steps: u64| match fixed_steps {
        Some(k) => steps < k,
        None => start.elapsed().as_secs_f64() < seconds,
    };
    while more(steps) {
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
