//! Against the shared real records and the paper's numbers. Records are read from `../shared`
//! (override with ISOBRIDGE_SHARED); they are never copied into the project.

use std::path::PathBuf;

use isobridge_env::units::{G, INCH};
use isobridge_env::*;

fn shared() -> PathBuf {
    let p = std::env::var_os("ISOBRIDGE_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared"));
    assert!(p.join("ground_motions/MANIFEST.csv").exists(), "shared data not found at {} (set ISOBRIDGE_SHARED)", p.display());
    p
}

fn pacoima_050() -> GroundMotion {
    records::read_at2(&shared().join("ground_motions/RSN77_SFERN_PUL164.AT2"), records::DEFAULT_MAX_PGA_G).unwrap().scaled_to_pga(0.540).unwrap()
}

/// Split one CSV line, honouring double quotes.
fn csv_fields(line: &str) -> Vec<String> {
    let (mut out, mut cur, mut quoted) = (Vec::new(), String::new(), false);
    for ch in line.chars() {
        match ch {
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(std::mem::take(&mut cur)),
            c => cur.push(c),
        }
    }
    out.push(cur);
    out
}

#[test]
fn every_at2_matches_the_manifest() {
    let dir = shared().join("ground_motions");
    let text = std::fs::read_to_string(dir.join("MANIFEST.csv")).unwrap();
    let mut lines = text.lines();
    let head = csv_fields(lines.next().unwrap());
    let col = |name: &str| head.iter().position(|h| h == name).unwrap();
    let mut n = 0;
    for line in lines.filter(|l| !l.trim().is_empty()) {
        let f = csv_fields(line);
        let m = records::read_at2(&dir.join(&f[col("file")]), records::DEFAULT_MAX_PGA_G).unwrap();
        let npts: usize = f[col("npts")].parse().unwrap();
        let dt: f64 = f[col("dt_s")].parse().unwrap();
        let pga: f64 = f[col("pga_g")].parse().unwrap();
        let t_pga: f64 = f[col("t_pga_s")].parse().unwrap();
        assert_eq!(m.accel.len(), npts, "{}", f[0]);
        assert_eq!(m.dt, dt, "{}", f[0]);
        assert!((m.pga() / G - pga).abs() < 5e-5, "{}: pga {} vs {}", f[0], m.pga() / G, pga);
        let i = m.accel.iter().enumerate().max_by(|a, b| a.1.abs().total_cmp(&b.1.abs())).unwrap().0;
        // The manifest rounds t_pga to 0.01 s.
        assert!((i as f64 * m.dt - t_pga).abs() <= 0.005 + 1e-9, "{}: t_pga {} vs {}", f[0], i as f64 * m.dt, t_pga);
        n += 1;
    }
    assert_eq!(n, 11);
}

struct Row {
    accel_g: f64,
    disp_in: f64,
    force_over_weight: f64,
}

fn run(p: &BridgeParams, q22: f64) -> (Row, EpisodeMetrics) {
    let (r, _) = simulate(p, &pacoima_050(), Controller::paper(q22, 1.0, p.weight_n).unwrap(), 0, false).unwrap();
    (Row { accel_g: r.peak_abs_accel / G, disp_in: r.peak_rel_disp / INCH, force_over_weight: r.peak_force_over_weight }, r)
}

#[test]
fn table2_pacoima_analytical() {
    // The paper's analytical model: no delay. Table 2: hybrid 0.166 g / 0.965 in, passive 0.254 g.
    let p = BridgeParams::analytical();
    let (hybrid, hm) = run(&p, 100.62);
    let (passive, _) = run(&p, 0.0);
    let low = BridgeParams { fmax: 0.12, df: 0.11, ..p.clone() };
    let (lowf, _) = run(&low, 0.0);
    let near = |x: f64, paper: f64, tol: f64| (x / paper - 1.0).abs() < tol;
    assert!(near(hybrid.accel_g, 0.166, 0.10), "hybrid accel {} g vs 0.166", hybrid.accel_g);
    assert!(near(hybrid.disp_in, 0.965, 0.10), "hybrid disp {} in vs 0.965", hybrid.disp_in);
    assert!(near(passive.accel_g, 0.254, 0.10), "passive accel {} g vs 0.254", passive.accel_g);
    assert!(hybrid.accel_g < 0.7 * passive.accel_g, "hybrid must cut the passive peak by ~35%");
    // Low friction: about the hybrid's acceleration, at the price of more displacement.
    assert!(near(lowf.accel_g, hybrid.accel_g, 0.10), "low friction {} g vs hybrid {} g", lowf.accel_g, hybrid.accel_g);
    assert!(lowf.disp_in > 1.5 * hybrid.disp_in, "low friction disp {} in vs hybrid {} in", lowf.disp_in, hybrid.disp_in);
    // "The control force needed is within 12% of the weight."
    assert!(hybrid.force_over_weight < 0.12, "{}", hybrid.force_over_weight);
    assert!(!hm.diverged && hm.energy_balance_error < 0.01);
}

#[test]
fn delay_48ms_destabilizes_large_gains() {
    let p = BridgeParams::pure_delay();
    assert!((p.delay_s - 0.048).abs() < 1e-12);
    let (_, low) = run(&p, 100.62);
    let (_, high) = run(&p, 217.88);
    // 100.62 (alpha/m = 0.6 < 1): bounded, never reaches the limit. (It does sustain a bounded
    // stick-slip limit cycle of ~0.35 g under a pure 48 ms delay; see docs/MODEL.md.)
    assert_eq!(low.saturated_fraction, 0.0);
    assert!(low.peak_force_over_weight < 0.3);
    assert!(!low.diverged);
    // 217.88 (alpha/m = 1.3 > 1): delayed acceleration feedback of a neutral system, a growing
    // oscillation that only the force limit bounds: saturated most of the time, even in the tail.
    assert!(high.saturated_fraction > 0.5, "saturated {}", high.saturated_fraction);
    assert!(high.peak_force_over_weight > 1.0);
}

#[test]
fn delayed_acceleration_feedback_boundary_is_alpha_over_m_one() {
    // Friction off, the bridge is linear: m z'' + alpha z''(t - tau) = -k x - c v. This is a neutral
    // delay equation whose high-frequency roots have Re(s) -> ln(alpha/m) / tau: stable for
    // alpha/m < 1 at any delay, unstable above. The isolation mode is damped (zeta = 0.3) so that only
    // the delay can keep it going: after a short pulse and a 15 s tail, alpha/m = 0.6 and 0.95 have
    // died out and 1.3 has grown to the force limit.
    let p = BridgeParams { fmax: 0.0, df: 0.0, incline_deg: 0.0, damping_ratio: 0.3, tail_s: 15.0, stroke_limit_m: 10.0, ..BridgeParams::pure_delay() };
    let pulse = GroundMotion::new("pulse", 0.01, vec![0.0, 1.0, 0.0]).unwrap();
    let m = p.mass_kg();
    for (ratio, grows) in [(0.6, false), (0.95, false), (1.3, true)] {
        let c = Controller::AccelFeedback { gain_kg: ratio * m };
        let cfg = EpisodeConfig { record_history: true, stop_at_stroke: false, ..EpisodeConfig::default() };
        let mut ep = Episode::new(p.clone(), pulse.clone(), c, cfg, 0).unwrap();
        ep.run_to_end().unwrap();
        let h = ep.history().unwrap();
        let n = h.control_force.len();
        let early = h.control_force[..50].iter().fold(0.0f64, |a, u| a.max(u.abs()));
        let late = h.control_force[n - 100..].iter().fold(0.0f64, |a, u| a.max(u.abs()));
        if grows {
            assert!(ep.metrics().saturated_fraction > 0.5, "alpha/m = {ratio}: saturated {}", ep.metrics().saturated_fraction);
        } else {
            assert!(late < 1e-2 * early, "alpha/m = {ratio}: force {late} N late vs {early} N early");
        }
    }
}
