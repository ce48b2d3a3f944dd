//! Helpers shared by the integration tests.

use isobridge_env::*;

/// Step four episodes built from `params` alone and as one lane group, with the same actions
/// (`amp sin(0.37 k)` at step `k`), until one finishes: every step's rewards and states must agree
/// bit for bit, and so must the metrics at the end. Returns the number of steps taken.
pub fn group_matches_alone(params: &[BridgeParams; 4], m: &GroundMotion, c: Controller, amp: f64) -> u32 {
    let make = |p: &BridgeParams| Episode::new(p.clone(), m.clone(), c, EpisodeConfig::default(), 0).unwrap();
    let mut alone: Vec<Episode> = params.iter().map(make).collect();
    let mut group: Vec<Episode> = params.iter().map(make).collect();
    let mut k = 0u32;
    while !alone.iter().any(|e| e.is_done()) {
        let a = amp * (f64::from(k) * 0.37).sin();
        let single: Vec<StepResult> = alone.iter_mut().map(|e| e.step(a).unwrap()).collect();
        let [g0, g1, g2, g3] = &mut group[..] else { unreachable!() };
        let together = batch::step_group([g0, g1, g2, g3], [a; 4]);
        for i in 0..4 {
            assert_eq!(single[i].reward.to_bits(), together[i].reward.to_bits(), "row {i} step {k}");
            assert_eq!(alone[i].state(), group[i].state(), "row {i} step {k}");
        }
        k += 1;
    }
    for i in 0..4 {
        assert_eq!(alone[i].metrics(), group[i].metrics(), "row {i}");
    }
    k
}
