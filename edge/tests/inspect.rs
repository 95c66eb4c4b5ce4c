//! `sonotrack-edge inspect` on a whole session and on one cut short by a crash; `recover` and
//! `process` on the cut one.

use std::process::Command;

use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;

#[test]
fn inspect_reports_topics_drops_and_damage() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300));
    let dir = std::env::temp_dir().join(format!("sonotrack-edge-inspect-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("linear.mcap");
    let mut cfg = SimConfig::new(Pattern::Linear, 12, 2.5);
    cfg.drop_rate = 0.05;
    let summary = simulate(&cfg, &path, None).unwrap();
    let bin = env!("CARGO_BIN_EXE_sonotrack-edge");

    let out = Command::new(bin).arg("inspect").arg(&path).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    let us_line = text.lines().find(|l| l.starts_with("/us/image_raw ")).expect("US topic listed");
    let dropped: u64 = us_line.split_whitespace().nth(4).unwrap().parse().unwrap();
    // Drops before the first or after the last recorded frame leave no gap to count.
    assert!(dropped <= summary.dropped[2] as u64 && dropped + 2 >= summary.dropped[2] as u64, "{us_line} vs {:?}", summary.dropped);
    assert!(text.contains("attachment calibration.toml"));

    // A recording cut short: what came before is listed, the damage is named with its offset.
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let out = Command::new(bin).arg("inspect").arg(&cut).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cut.mcap") && err.contains("truncated at offset"), "{err}");
    assert!(String::from_utf8_lossy(&out.stdout).contains("/cam_left/image_raw/compressed"));

    // `recover` writes what the cut file still holds as a whole, indexed recording: every
    // message of its complete chunks, which the reference readers take front to back and
    // through the index alike.
    let intact = sonotrack_shared::session::Session::open_recovering(&cut).unwrap().session;
    let recovered = dir.join("recovered.mcap");
    let out = Command::new(bin).arg("recover").arg(&cut).arg(&recovered).output().unwrap();
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && said.contains("truncated at offset"), "{said}{}", String::from_utf8_lossy(&out.stderr));
    let back = sonotrack_shared::session::Session::open(&recovered).unwrap();
    assert_eq!((back.messages.len(), back.attachments.len()), (intact.messages.len(), intact.attachments.len()));
    assert!(back.messages.iter().zip(&intact.messages).all(|(a, b)| a.data == b.data && a.log_time == b.log_time));
    let check = Command::new("python3")
        .arg(std::env::current_dir().unwrap().join("../hil_tests/tools/check_session.py"))
        .arg(&recovered)
        .args(["--require", "/us/image_raw", "/cam_left/image_raw/compressed"])
        .output()
        .unwrap();
    let checked = String::from_utf8_lossy(&check.stdout);
    assert!(check.status.success(), "{checked}");
    assert!(checked.contains(&format!("{} messages", intact.messages.len())), "{checked}");
    // Nothing to recover from garbage or a missing file, or into the input itself: named errors.
    let garbage = dir.join("garbage.mcap");
    std::fs::write(&garbage, b"not a recording at all").unwrap();
    for (from, to, what) in [
        (&garbage, dir.join("g.mcap"), "garbage.mcap"),
        (&dir.join("missing.mcap"), dir.join("m.mcap"), "missing.mcap"),
        (&cut, cut.clone(), "another file"),
    ] {
        let out = Command::new(bin).arg("recover").arg(from).arg(&to).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(what), "{what}: {err}");
    }
    assert!(!dir.join("g.mcap").exists(), "no file written from garbage");
    // `process` takes the cut recording up to its damage, with a warning naming the offset.
    let out = Command::new(bin).arg("process").arg(&cut).arg("--out").arg(dir.join("cut_tracked.mcap")).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && err.contains("damaged recording") && err.contains("offset"), "{err}");

    let out = Command::new(bin).arg("inspect").arg(dir.join("missing.mcap")).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.mcap"));
    std::fs::remove_dir_all(&dir).ok();
}
