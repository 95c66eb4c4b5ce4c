//! The optical tracker's clock in a simulated session: drifting at 25 ppm and re-plugged, its
//! capture times come back within 1 ms of the true ones from the clock fitted over the recording
//! (publish time = the tracker's stamp, log time = arrival), where the recorder's constant offset
//! does not.

use std::collections::HashMap;

use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::schedule::{SimConfig, TRACKER_REPLUG_NS};
use sonotrack_hil_tests::session::{schedule, simulate, World, SESSION_T0_NS};
use sonotrack_shared::clock::recorded_capture_times;
use sonotrack_shared::session::msgs::PoseStamped;
use sonotrack_shared::session::{topics, Session};

const MS: i64 = 1_000_000;

#[test]
fn a_drifting_replugged_tracker_is_stamped_within_a_millisecond() {
    // 90 s (25 ppm: 2.25 ms by the end), re-plugged at 60 s; the cameras and the scanner slow and
    // plain, since only the tracker's stamps are looked at.
    let mut cfg = SimConfig::new(Pattern::Linear, 11, 90.0);
    (cfg.cam_fps, cfg.us_fps, cfg.samples, cfg.sensor_noise, cfg.hand) = (2.0, 2.0, 1, false, false);
    cfg.tracker_clock_step_at_s = Some(60.0);
    let dir = std::env::temp_dir().join(format!("sonotrack-clock-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("replugged.mcap");
    simulate(&cfg, &path, None).unwrap();

    // The truth: each tracker sample's capture instant on the edge's clock, by sequence number.
    let truth: HashMap<u32, i64> = schedule(&World::new(&cfg).unwrap()).tracker.iter().map(|e| (e.sequence, e.capture)).collect();
    let s = Session::open(&path).unwrap();
    let msgs = s.decode::<PoseStamped>(topics::TRACKER_PROBE_POSE).unwrap();
    let samples: Vec<_> = msgs.iter().map(|(m, p)| (m.publish_time, m.log_time, p.header.stamp)).collect();
    let fixed = recorded_capture_times(topics::TRACKER_PROBE_POSE, &samples).unwrap();
    assert_eq!(fixed.clock.steps(), 1, "{:?}", fixed.clock.segments);
    let step_at = SESSION_T0_NS + 60_000 * MS;
    let first_after = msgs.iter().position(|(m, _)| truth[&m.sequence] >= step_at).unwrap();
    assert_eq!(fixed.clock.segments[1].first_sample, first_after);
    assert!(truth[&msgs[first_after].0.sequence] >= step_at + TRACKER_REPLUG_NS, "the tracker is away while re-plugged");

    let (mut worst_fit, mut worst_constant_before, mut worst_constant_after) = (0i64, 0i64, 0i64);
    for ((m, p), fitted) in msgs.iter().zip(&fixed.capture) {
        let t = truth[&m.sequence];
        worst_fit = worst_fit.max((fitted - t).abs());
        let constant = (p.header.stamp - t).abs();
        if t < step_at {
            worst_constant_before = worst_constant_before.max(constant);
        } else {
            worst_constant_after = worst_constant_after.max(constant);
        }
    }
    eprintln!(
        "tracker stamps against the truth: fitted clock {:.1} us worst; constant offset {:.3} ms before the re-plug, {:.1} s after",
        worst_fit as f64 / 1e3,
        worst_constant_before as f64 / 1e6,
        worst_constant_after as f64 / 1e9
    );
    assert!(worst_fit < MS, "fitted clock: {:.3} ms", worst_fit as f64 / 1e6);
    // The recorder's constant offset drifts past 1 ms within the minute, and is a minute off
    // after the re-plug.
    assert!(worst_constant_before > 1_400_000, "{worst_constant_before} ns");
    assert!(worst_constant_after > 60_000 * MS, "{worst_constant_after} ns");
    std::fs::remove_dir_all(&dir).ok();
}
