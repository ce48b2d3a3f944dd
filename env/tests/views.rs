//! Motion views: an episode on a scaled window of a shared record is the episode on the scaled copy.

use std::sync::Arc;

use isobridge_env::{BridgeParams, Controller, Episode, EpisodeConfig, GroundMotion, MotionView};

fn record() -> Arc<GroundMotion> {
    let a: Vec<f64> = (0..3000).map(|i| (i as f64 * 0.037).sin() * 3.1 + (i as f64 * 0.0041).cos() * 1.7).collect();
    Arc::new(GroundMotion::new("rec", 0.01, a).unwrap())
}

fn run(ep: &mut Episode) -> String {
    let mut k = 0u32;
    while !ep.is_done() {
        k += 1;
        ep.step(((k as f64) * 0.13).sin() * 0.4).unwrap();
    }
    serde_json::to_string(&ep.metrics()).unwrap()
}

#[test]
fn an_episode_on_a_view_equals_the_episode_on_the_scaled_copy() {
    let src = record();
    let params = BridgeParams { tail_s: 0.5, ..BridgeParams::default() };
    let ctrl = Controller::paper(100.62, 1.0, params.weight_n).unwrap();
    for (scale, start, len) in [(1.0, 0, 3000), (0.37, 0, 3000), (-1.9, 250, 1200), (2.5, 2999, 1)] {
        let view = MotionView::new(src.clone(), scale, start, len, "view").unwrap();
        let copy = view.to_motion();
        assert_eq!(copy.accel.len(), len);
        let expect: Vec<f64> = src.accel[start..start + len].iter().map(|a| a * scale).collect();
        assert_eq!(copy.accel, expect);
        assert_eq!(view.pga(), copy.pga());
        let mut a = Episode::new(params.clone(), view, ctrl, EpisodeConfig::default(), 3).unwrap();
        let mut b = Episode::new(params.clone(), copy, ctrl, EpisodeConfig::default(), 3).unwrap();
        // The episode reads the shared record (no copy of its own).
        assert_eq!(Arc::strong_count(&src), 2);
        assert_eq!(run(&mut a), run(&mut b), "scale {scale}, window {start}+{len}");
    }
}

#[test]
fn bad_views_and_bad_records_are_refused_naming_the_problem() {
    let src = record();
    let e = MotionView::new(src.clone(), 1.0, 2990, 20, "late").unwrap_err().to_string();
    assert!(e.contains("window of 20 samples from sample 2990 is not within the record's 3000 samples"), "{e}");
    let e = MotionView::new(src.clone(), f64::NAN, 0, 10, "nan").unwrap_err().to_string();
    assert!(e.contains("scale factor NaN must be finite"), "{e}");
    let e = MotionView::new(src.clone(), 1e308, 0, 3000, "huge").unwrap_err().to_string();
    assert!(e.contains("makes the peak"), "{e}");
    assert!(MotionView::new(src, 1.0, 0, 0, "empty").is_err());
    // A record built field by field (bypassing GroundMotion::new) is checked where an episode uses it.
    let raw = GroundMotion { name: "raw".into(), dt: 0.01, accel: vec![0.0, f64::NAN, 1.0] };
    let e = Episode::new(BridgeParams::default(), raw, Controller::Passive, EpisodeConfig::default(), 0).unwrap_err();
    assert!(e.contains("raw: sample 1 is not a finite number"), "{e}");
}
