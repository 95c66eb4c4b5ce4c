//! The shared-memory bus across processes: `sonotrack-edge replay` publishes a recording into
//! the iceoryx2 services while `sonotrack-edge bus-monitor`, another process, reads every frame
//! in place; at the recorded pace nothing is missed, the device's own drops are counted apart,
//! and the bytes read are the bytes of the recording (the monitor's checksum of every pixel).

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

use opencv::core::Vector;
use opencv::prelude::*;
use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;
use sonotrack_shared::session::msgs::{CompressedImage, Image};
use sonotrack_shared::session::{topics, Session};

fn fnv(bytes: impl Iterator<Item = u8>, mut h: u64) -> u64 {
    for b in bytes {
        h = (h ^ b as u64).wrapping_mul(0x100_0000_01b3);
    }
    h
}

#[test]
fn replay_reaches_another_process_whole_at_the_recorded_pace() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300)).kills_on_failure();
    let dir = std::env::temp_dir().join(format!("sonotrack-bus-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("c.mcap");
    let mut cfg = SimConfig::new(Pattern::C, 8, 2.0);
    cfg.drop_rate = 0.1;
    simulate(&cfg, &input, None).unwrap();

    let bin = env!("CARGO_BIN_EXE_sonotrack-edge");
    let mut monitor = Command::new(bin)
        .args(["bus-monitor", "--json", "--timeout-s", "30"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = BufReader::new(monitor.stderr.take().unwrap());
    let mut line = String::new();
    while !line.starts_with("listening") {
        line.clear();
        assert!(err.read_line(&mut line).unwrap() > 0, "bus-monitor ended before listening");
    }
    let replay = Command::new(bin).arg("replay").arg(&input).args(["--wait-subscribers", "3"]).output().unwrap();
    assert!(replay.status.success(), "{}", String::from_utf8_lossy(&replay.stderr));
    let out = monitor.wait_with_output().unwrap();
    assert!(out.status.success(), "every stream ended");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();

    // What the recording holds, decoded the way a V4L2 source decodes MJPEG (luma only).
    let s = Session::open(&input).unwrap();
    let mut expected = Vec::new();
    for topic in [topics::CAM_LEFT_COMPRESSED, topics::CAM_RIGHT_COMPRESSED] {
        let mut frames = s.decode::<CompressedImage>(topic).unwrap();
        frames.sort_by_key(|(m, _)| m.log_time);
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        for (_, c) in &frames {
            let grey = opencv::imgcodecs::imdecode(&Vector::from_slice(&c.data), opencv::imgcodecs::IMREAD_GRAYSCALE).unwrap();
            h = fnv(grey.data_bytes().unwrap().iter().copied(), h);
        }
        let seqs: Vec<u64> = frames.iter().map(|(m, _)| m.sequence as u64).collect();
        expected.push((frames.len() as u64, h, seqs.windows(2).map(|w| w[1] - w[0] - 1).sum::<u64>()));
    }
    let mut us = s.decode::<Image>(topics::US_IMAGE).unwrap();
    us.sort_by_key(|(m, _)| m.log_time);
    let h = us.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, (_, i)| fnv(i.data.iter().copied(), h));
    let seqs: Vec<u64> = us.iter().map(|(m, _)| m.sequence as u64).collect();
    expected.push((us.len() as u64, h, seqs.windows(2).map(|w| w[1] - w[0] - 1).sum::<u64>()));

    for (stream, (frames, checksum, dropped)) in report.as_array().unwrap().iter().zip(expected) {
        println!("{stream}");
        assert_eq!(stream["received"].as_u64(), Some(frames), "{stream}");
        assert_eq!(stream["missed"].as_u64(), Some(0), "{stream}");
        assert_eq!(stream["device_dropped"].as_u64(), Some(dropped), "{stream}");
        assert_eq!(stream["checksum"].as_str().unwrap(), format!("{checksum:016x}"), "{stream}");
        assert_eq!(stream["ended"], true);
    }
    assert!(
        report[0]["device_dropped"].as_u64().unwrap()
            + report[1]["device_dropped"].as_u64().unwrap()
            + report[2]["device_dropped"].as_u64().unwrap()
            > 0,
        "the session has device drops to count"
    );

    // A recording cut short replays up to its damage and says where it is; garbage is refused
    // with the file named.
    let bytes = std::fs::read(&input).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let out = Command::new(bin).arg("replay").arg(&cut).args(["--speed", "max"]).output().unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("damaged recording: ") && stderr.contains("cut.mcap") && stderr.contains("offset"), "{stderr}");
    let left: u64 = stdout.split("published ").nth(1).and_then(|t| t.split(' ').next()).and_then(|n| n.parse().ok()).expect(&stdout);
    assert!(left > 0 && left < report[0]["received"].as_u64().unwrap(), "{stdout}");
    let garbage = dir.join("garbage.mcap");
    std::fs::write(&garbage, b"not a recording at all").unwrap();
    let out = Command::new(bin).arg("replay").arg(&garbage).output().unwrap();
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("garbage.mcap"));
    std::fs::remove_dir_all(&dir).ok();
}
