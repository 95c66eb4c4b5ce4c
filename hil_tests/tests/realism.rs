//! The realistic profile's error sources are really in the renders: the same scan rendered
//! ideal and realistic, measured on the outputs (corner truth, edge sharpness, lost frames,
//! B-mode levels), not through the settings.

use sonotrack_hil_tests::camera::SensorOptions;
use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::realism::{Realism, Source};
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::{schedule, World};
use sonotrack_hil_tests::ultrasound::{apply_artefacts, render_us};

fn world(realism: Realism) -> World {
    world_of(realism, 20.0)
}

fn world_of(realism: Realism, duration_s: f64) -> World {
    let mut cfg = SimConfig::new(Pattern::C, 11, duration_s).with_realism(realism);
    cfg.attach_truth = true;
    World::new(&cfg).unwrap()
}

/// The 99th percentile of the horizontal gradient: an edge's steepness.
fn sharpness(pixels: &[u8], width: usize) -> f64 {
    let mut g: Vec<i32> = pixels.chunks(width).flat_map(|row| row.windows(2).map(|w| (w[1] as i32 - w[0] as i32).abs())).collect();
    g.sort_unstable();
    g[g.len() * 99 / 100] as f64
}

#[test]
fn a_realistic_camera_frame_is_blurred_and_its_board_is_not_the_nominal_one() {
    let ideal = world(Realism::ideal());
    let e = schedule(&ideal).cameras[0].iter().skip(200).find(|e| !e.dropped).unwrap().clone();
    let (fi, ti) = ideal.render_camera(&e, &SensorOptions::clean()).unwrap();
    // Optics alone: the same instant, the same exposure window, softer edges.
    let optics = world(Realism::only(&[Source::Optics]));
    let (fo, _) = optics.render_camera(&e, &SensorOptions::clean()).unwrap();
    let (a, b) = (sharpness(&fi.pixels, 640), sharpness(&fo.pixels, 640));
    println!("edge steepness (p99 gradient): ideal {a}, realistic optics {b}");
    assert!(b < 0.8 * a, "defocus must soften edges: {a} -> {b}");
    // The board alone: the same tags' true corners moved by the print and the warp.
    let board = world(Realism::only(&[Source::Board]));
    let (_, tb) = board.render_camera(&e, &SensorOptions::clean()).unwrap();
    let mut moved = Vec::new();
    for t in &tb {
        if let Some(u) = ti.iter().find(|u| u.id == t.id) {
            for (p, q) in t.corners.iter().zip(&u.corners) {
                moved.push((p.0 - q.0).hypot(p.1 - q.1));
            }
        }
    }
    moved.sort_by(|x, y| x.total_cmp(y));
    let median = moved[moved.len() / 2];
    println!("true corners moved by the printed, warped board: median {median:.3} px over {}", moved.len());
    assert!(median > 0.05 && median < 5.0, "{median}");
}

#[test]
fn realistic_clocks_lose_frames_in_bursts() {
    // Two minutes: about four bursts per stream at two a minute.
    let runs = |w: &World| {
        let s = schedule(w);
        let streams = [s.cameras[0].iter().map(|e| e.dropped).collect::<Vec<_>>(), s.us.iter().map(|e| e.dropped).collect()];
        streams.iter().map(|d| d.windows(3).filter(|w| w.iter().all(|x| *x)).count()).sum::<usize>()
    };
    assert_eq!(runs(&world_of(Realism::ideal(), 120.0)), 0, "the ideal profile drops single frames only");
    let n = runs(&world_of(Realism::only(&[Source::Clocks]), 120.0));
    println!("three frames lost in a row: {n} times in 2 min of two streams");
    assert!(n > 0, "bursts drop three frames in a row");
}

#[test]
fn realistic_ultrasound_loses_contact() {
    let w = world(Realism::only(&[Source::Ultrasound]));
    let tl = w.us_artefacts.as_ref().unwrap();
    let (start, end, first, share) = tl.contact_losses[0];
    let t = sonotrack_hil_tests::session::SESSION_T0_NS + ((start + end) / 2.0 * 1e9) as i64;
    let a = w.us_artefacts_at(t).unwrap();
    assert_eq!(a.contact_lost, Some((first, share)));
    let pose = w.image_at(t);
    let clean = render_us(&w.us, &pose, &w.phantom, w.us_content(), 3);
    let mut lost = render_us(&w.us, &pose, &w.phantom, w.us_content(), 3);
    apply_artefacts(&mut lost, &a, w.us.width, w.us.height, w.us.spacing, 3);
    // The columns off the skin go dark below the face.
    let n = ((share * 0.8 * w.us.width as f64) as usize).max(1);
    let cols: Vec<usize> = if first { (0..n).collect() } else { (w.us.width - n..w.us.width).collect() };
    let mean = |f: &[u8]| {
        let v: Vec<f64> = (w.us.height / 4..w.us.height).flat_map(|r| cols.iter().map(move |c| f[r * w.us.width + c] as f64)).collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let (m0, m1) = (mean(&clean.pixels), mean(&lost.pixels));
    println!("lost contact: mean level {m0:.1} -> {m1:.1}");
    assert!(m1 < 0.3 * m0, "{share}: {m0} -> {m1}");
}
