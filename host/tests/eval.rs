//! `eval` on a simulated session whose "edge" poses are written by the test: the true poses give
//! a perfect score, and the true poses moved by 0.5 mm give surfaces about 0.5 mm apart and a
//! Dice below 1, while the trajectory metrics (aligned to the first frame, as the paper defines
//! them) see no drift.

use std::collections::HashMap;
use std::path::Path;
use std::process::Command;

use nalgebra::{Isometry3, Translation3};
use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;
use sonotrack_shared::session::msgs::{Header, Image, PoseStamped};
use sonotrack_shared::session::{topics, Session, SessionWriter};

/// The session with `/sonotrack/image_pose` = the true image pose moved by `shift` (board frame).
fn with_edge_poses(input: &Path, out: &Path, shift: [f64; 3]) {
    let s = Session::open(input).unwrap();
    let truth: HashMap<u32, Isometry3<f64>> =
        s.decode::<PoseStamped>(topics::GT_IMAGE_POSE).unwrap().into_iter().map(|(m, p)| (m.sequence, p.pose)).collect();
    let stamps: Vec<(u32, i64, i64)> =
        s.decode::<Image>(topics::US_IMAGE).unwrap().into_iter().map(|(m, i)| (m.sequence, i.header.stamp, m.log_time)).collect();
    let mut w = SessionWriter::create(out).unwrap();
    for a in &s.attachments {
        w.attach(&a.name, &a.media_type, &a.data, 0).unwrap();
    }
    for m in &s.messages {
        w.write_raw(&s.channels[&m.channel], m).unwrap();
    }
    let moved = Translation3::new(shift[0], shift[1], shift[2]);
    for (seq, stamp, log) in stamps {
        let p = PoseStamped { header: Header::new(stamp, "board"), pose: Isometry3::from_parts(moved, Default::default()) * truth[&seq] };
        w.write(topics::IMAGE_POSE, &p, log, log, None).unwrap();
    }
    w.finish().unwrap();
}

fn eval(session: &Path) -> serde_json::Value {
    let o =
        Command::new(env!("CARGO_BIN_EXE_sonotrack-host")).arg("eval").arg(session).args(["--spacing", "0.2", "--json"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn eval_scores_known_pose_errors_as_they_are() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300));
    let dir = std::env::temp_dir().join(format!("sonotrack-eval-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("s.mcap");
    simulate(&SimConfig::new(Pattern::S, 6, 3.0), &input, None).unwrap();
    let (exact, shifted) = (dir.join("exact.mcap"), dir.join("shifted.mcap"));
    with_edge_poses(&input, &exact, [0.0; 3]);
    with_edge_poses(&input, &shifted, [0.5, 0.0, 0.0]);
    let e = eval(&exact);
    println!("{e}");
    assert_eq!(e["reconstruction"]["dice"].as_f64(), Some(1.0), "{e}");
    assert_eq!(e["reconstruction"]["hd_surf_mm"].as_f64(), Some(0.0), "{e}");
    assert!(e["trajectory"]["md_mm"].as_f64().unwrap() < 1e-9);
    assert!(e["reconstruction"]["voxels_reference"].as_u64().unwrap() > 1000, "the vessels are in the sweep: {e}");
    let s = eval(&shifted);
    println!("{s}");
    let r = &s["reconstruction"];
    let hd = r["hd_surf_mm"].as_f64().unwrap();
    assert!((0.45..0.75).contains(&hd), "a 0.5 mm shift: HD_surf {hd}");
    assert!(r["dice"].as_f64().unwrap() < 0.95 && r["dice"].as_f64().unwrap() > 0.5, "{r}");
    // Both at once: each, then the summary with the goals counted.
    let o = Command::new(env!("CARGO_BIN_EXE_sonotrack-host"))
        .arg("eval")
        .arg(&exact)
        .arg(&shifted)
        .args(["--spacing", "0.2"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && text.contains("over 2 sessions") && text.contains("Dice >= 0.90 in 1 of 2"), "{text}");
    // The report: the page with the tables and every figure it shows, drawn as PNG.
    let report = dir.join("report");
    let o = Command::new(env!("CARGO_BIN_EXE_sonotrack-host"))
        .arg("eval")
        .arg(&shifted)
        .args(["--spacing", "0.2", "--report"])
        .arg(&report)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let page = std::fs::read_to_string(report.join("index.html")).unwrap();
    assert!(page.contains(&format!("{:.4}", r["dice"].as_f64().unwrap())), "the page shows the Dice printed");
    for img in page.split("<img src=\"").skip(1).map(|s| s.split('"').next().unwrap()) {
        let png = std::fs::read(report.join(img)).unwrap();
        assert_eq!(&png[1..4], b"PNG", "{img}");
    }
    assert_eq!(page.matches("<img ").count(), 5);
    // The paper's trajectory metrics align both trajectories to their first frames: a constant
    // shift is no trajectory error at all, only the reconstruction shows it.
    assert!(s["trajectory"]["md_mm"].as_f64().unwrap() < 1e-9, "{s}");
    std::fs::remove_dir_all(&dir).ok();
}
