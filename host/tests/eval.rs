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

/// A recording cut short (no summary: the reader's plain pass) is scored as far as it is intact,
/// with the figures the whole-file reading of the same cut file gives.
#[test]
fn a_session_cut_short_scores_as_its_whole_reading_does() {
    use sonotrack_host::session::{frames_of, PoseSource};
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300));
    let dir = std::env::temp_dir().join(format!("sonotrack-eval-cut-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (input, exact, cut) = (dir.join("s.mcap"), dir.join("exact.mcap"), dir.join("cut.mcap"));
    simulate(&SimConfig::new(Pattern::C, 7, 3.0), &input, None).unwrap();
    with_edge_poses_interleaved(&input, &exact, [0.3, 0.0, 0.0]);
    let bytes = std::fs::read(&exact).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    assert!(!sonotrack_shared::session::SessionReader::open(&cut).unwrap().has_summary());
    let got = eval(&cut);
    println!("{got}");
    // The whole-file reading, paired by sequence as eval pairs them.
    let s = Session::open_intact_part(&cut).unwrap();
    let truth = frames_of(&s, topics::GT_US_LABEL, PoseSource::GroundTruth).unwrap();
    let edge = frames_of(&s, topics::GT_US_LABEL, PoseSource::Edge).unwrap();
    assert_eq!(got["frames"]["truth"].as_u64(), Some(truth.pixels.len() as u64));
    assert_eq!(got["frames"]["edge"].as_u64(), Some(edge.pixels.len() as u64));
    assert!(edge.pixels.len() > 10 && edge.pixels.len() < 90, "a cut part of 90 frames: {}", edge.pixels.len());
    let centre_of = |cal: &sonotrack_shared::calibration::Calibration| {
        let u = &cal.ultrasound;
        let (x, y) =
            ((u.output_width as f64 - 1.0) / 2.0 * u.pixel_spacing_mm[0], (u.output_height as f64 - 1.0) / 2.0 * u.pixel_spacing_mm[1]);
        Isometry3::from_parts(Translation3::new(x, y, 0.0), Default::default())
    };
    let centre = centre_of(&s.calibration().unwrap());
    let true_centre = s.true_calibration().unwrap().map_or(centre, |t| centre_of(&t));
    let by_seq: HashMap<u32, Isometry3<f64>> = truth.sequences.iter().copied().zip(truth.t_board_image.iter().copied()).collect();
    let (reference, estimate): (Vec<_>, Vec<_>) =
        edge.sequences.iter().zip(&edge.t_board_image).filter_map(|(q, p)| by_seq.get(q).map(|t| (t * true_centre, p * centre))).unzip();
    let m = sonotrack_shared::metrics::trajectory_metrics(&reference, &estimate, sonotrack_shared::metrics::DEFAULT_TAU_MM).unwrap();
    let t = &got["trajectory"];
    let mae: Vec<f64> = t["mae"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    // Equal but for serde_json's parsing of the printed digits (within an ulp or two).
    let same = |a: f64, b: f64| (a - b).abs() <= 4.0 * f64::EPSILON * a.abs().max(b.abs());
    assert!(mae.iter().zip(&m.mae).all(|(a, b)| same(*a, *b)), "{t} against {:?}", m.mae);
    for (name, v) in [("md_mm", m.md_mm), ("ad_mm", m.ad_mm), ("hd_traj_mm", m.hd_traj_mm), ("fdr_percent", m.fdr_percent)] {
        assert!(same(t[name].as_f64().unwrap(), v), "{name}: {t} against {v}");
    }
    assert!(got["reconstruction"]["voxels_reference"].as_u64().unwrap() > 100, "{got}");
    std::fs::remove_dir_all(&dir).ok();
}

/// As [`with_edge_poses`], each pose written right after its US frame (as a recording has them),
/// so that a cut leaves frames with their poses.
fn with_edge_poses_interleaved(input: &Path, out: &Path, shift: [f64; 3]) {
    let s = Session::open(input).unwrap();
    let truth: HashMap<u32, Isometry3<f64>> =
        s.decode::<PoseStamped>(topics::GT_IMAGE_POSE).unwrap().into_iter().map(|(m, p)| (m.sequence, p.pose)).collect();
    let mut w = SessionWriter::create(out).unwrap();
    for a in &s.attachments {
        w.attach(&a.name, &a.media_type, &a.data, 0).unwrap();
    }
    let moved = Translation3::new(shift[0], shift[1], shift[2]);
    for m in &s.messages {
        let channel = &s.channels[&m.channel];
        w.write_raw(channel, m).unwrap();
        if channel.topic == topics::US_IMAGE {
            let stamp = <Image as sonotrack_shared::session::msgs::RosMessage>::decode(&m.data).unwrap().header.stamp;
            let p = PoseStamped {
                header: Header::new(stamp, "board"),
                pose: Isometry3::from_parts(moved, Default::default()) * truth[&m.sequence],
            };
            w.write(topics::IMAGE_POSE, &p, m.log_time, m.log_time, None).unwrap();
        }
    }
    w.finish().unwrap();
}
