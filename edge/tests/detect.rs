//! Detection on the real photo from AprilTag 3's test suite, through the library and the CLI.

use std::path::PathBuf;
use std::process::Command;

use sonotrack_shared::image::GrayView;
use sonotrack_vision::detect::opencv_aruco::OpenCvArucoDetector;
use sonotrack_vision::detect::TagDetector;

fn photo() -> PathBuf {
    std::env::current_dir().unwrap().join("../testdata/apriltag/34139872896_defdb2f8d9_c.jpg")
}

/// AprilTag 3's detections of the photo, moved to our pixel convention (centres at integers).
fn reference() -> Vec<[[f64; 2]; 4]> {
    let text = std::fs::read_to_string(photo().with_extension("txt")).unwrap();
    text.lines()
        .map(|l| {
            let nums: Vec<f64> = l
                .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
                .filter(|s| !s.is_empty())
                .map(|s| s.parse().unwrap())
                .collect();
            assert_eq!(nums.len(), 9, "{l}");
            let mut c = [[0.0; 2]; 4];
            for k in 0..4 {
                c[k] = [nums[1 + 2 * k] - 0.5, nums[2 + 2 * k] - 0.5];
            }
            c
        })
        .collect()
}

fn centre(c: &[[f64; 2]; 4]) -> [f64; 2] {
    [c.iter().map(|p| p[0]).sum::<f64>() / 4.0, c.iter().map(|p| p[1]).sum::<f64>() / 4.0]
}

#[test]
fn opencv_finds_most_of_the_real_photos_tags_where_apriltag_3_does() {
    let img = opencv::imgcodecs::imread(&photo(), opencv::imgcodecs::IMREAD_GRAYSCALE).unwrap();
    use opencv::prelude::*;
    let view = GrayView::packed(img.cols() as u32, img.rows() as u32, img.data_bytes().unwrap()).unwrap();
    let found = OpenCvArucoDetector::tag36h11().unwrap().detect(&view).unwrap();
    let reference = reference();
    assert_eq!(reference.len(), 10);
    let mut matched = 0;
    let mut errors = Vec::new();
    for r in &reference {
        let rc = centre(r);
        let Some(d) = found.iter().find(|d| {
            let c = centre(&d.corners);
            (c[0] - rc[0]).hypot(c[1] - rc[1]) < 5.0
        }) else {
            continue;
        };
        assert_eq!(d.id, 0);
        matched += 1;
        // AprilTag lists corners the other way round: compare each with its nearest.
        for p in r {
            errors.push(d.corners.iter().map(|q| (q[0] - p[0]).hypot(q[1] - p[1])).fold(f64::MAX, f64::min));
        }
    }
    // Measured: OpenCV 4.6 finds 6 of AprilTag 3's 10 (plus one it alone reports).
    assert!(matched >= 6, "{matched} of 10");
    errors.sort_by(|a, b| a.total_cmp(b));
    assert!(errors[errors.len() / 2] < 1.0, "median corner distance {} px", errors[errors.len() / 2]);
}

/// The detections the command line prints for the photo.
fn cli_detections(detector: &str) -> Vec<[[f64; 2]; 4]> {
    let bin = env!("CARGO_BIN_EXE_sonotrack-edge");
    let out = Command::new(bin).arg("detect").arg(photo()).args(["--json", "--detector", detector]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["detector"], detector);
    v["detections"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| {
            assert_eq!(d["id"], 0);
            let c = d["corners"].as_array().unwrap();
            std::array::from_fn(|k| [c[k][0].as_f64().unwrap(), c[k][1].as_f64().unwrap()])
        })
        .collect()
}

/// How many of the recorded tags were found, and every corner's distance from its recorded one.
fn against_reference(found: &[[[f64; 2]; 4]]) -> (usize, Vec<f64>) {
    let mut matched = 0;
    let mut errors = Vec::new();
    for r in reference() {
        let rc = centre(&r);
        let Some(d) = found.iter().find(|d| (centre(d)[0] - rc[0]).hypot(centre(d)[1] - rc[1]) < 5.0) else { continue };
        matched += 1;
        for p in &r {
            errors.push(d.iter().map(|q| (q[0] - p[0]).hypot(q[1] - p[1])).fold(f64::MAX, f64::min));
        }
    }
    errors.sort_by(|a, b| a.total_cmp(b));
    (matched, errors)
}

#[test]
fn our_full_frame_mode_finds_apriltag_3s_ten_tags_with_its_corners() {
    let ours = cli_detections("ours");
    let (matched, errors) = against_reference(&ours);
    assert_eq!((matched, ours.len()), (10, 10), "every recorded tag and nothing else");
    // The same library run here (a later AprilTag 3, at full resolution) is as far from the
    // recorded corners as we are: on the three tags seen almost edge-on, corners where two sides
    // meet at 15 degrees move along the sides with the slightest change of a line.
    let (at3_matched, at3_errors) = against_reference(&cli_detections("apriltag3"));
    assert_eq!(at3_matched, 10);
    let q = |e: &[f64], p: f64| e[((e.len() - 1) as f64 * p).round() as usize];
    println!(
        "corner distance from the recorded corners, median / 90th percentile / worst: ours {:.3} / {:.3} / {:.3} px, AprilTag 3 here {:.3} / {:.3} / {:.3} px",
        q(&errors, 0.5),
        q(&errors, 0.9),
        q(&errors, 1.0),
        q(&at3_errors, 0.5),
        q(&at3_errors, 0.9),
        q(&at3_errors, 1.0)
    );
    // Measured: 0.257 / 0.465 / 0.729 px (AprilTag 3 here: 0.257 / 0.617 / 2.348).
    assert!(q(&errors, 0.5) < 0.3 && q(&errors, 0.9) <= 0.5, "{errors:?}");
    assert!(q(&errors, 1.0) < 0.8 && q(&errors, 1.0) < q(&at3_errors, 1.0), "{errors:?}");
}

#[test]
fn the_command_line_prints_detections_and_names_bad_files() {
    let bin = env!("CARGO_BIN_EXE_sonotrack-edge");
    let out = Command::new(bin).arg("detect").arg(photo()).args(["--json", "--detector", "opencv"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["width"], 799);
    assert_eq!(v["detector"], "opencv");
    let dets = v["detections"].as_array().unwrap();
    assert!(dets.len() >= 6);
    assert_eq!(dets[0]["corners"].as_array().unwrap().len(), 4);

    let out = Command::new(bin).args(["detect", "/no/such/image.png"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/no/such/image.png"));
    let not_image = std::env::temp_dir().join(format!("sonotrack-not-an-image-{}.png", std::process::id()));
    std::fs::write(&not_image, b"this is text").unwrap();
    let out = Command::new(bin).arg("detect").arg(&not_image).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("not an image"));
    std::fs::remove_file(&not_image).ok();
}

/// More real photos of tag36h11 tags: the other two NASA photos of AprilTag 3's test suite (799x533
/// JPEG, every tag id 0, many seen almost edge-on on the sides of cubes) and two 640x480 frames
/// from a Duckietown robot's camera (ids 22 to 387, some tags lying flat at a grazing angle).
fn more_photos() -> Vec<PathBuf> {
    let dir = std::env::current_dir().unwrap().join("../testdata");
    [
        "apriltag/33369213973_9d9bb4cc96_c.jpg",
        "apriltag/34085369442_304b6bafd9_c.jpg",
        "duckietown/test_image.png",
        "duckietown/test_image_multiple_01.png",
    ]
    .iter()
    .map(|p| dir.join(p))
    .collect()
}

/// Tags ours finds that AprilTag 3 (the version linked here) does not, each checked by eye to be
/// a real tag with that id: photo, id, centre. The one below is the front face of a cube, 20 px
/// wide, read with a low margin (1.0), which AprilTag 3's own recorded detections upstream list
/// too.
const CHECKED_EXTRAS: [(&str, u32, [f64; 2]); 1] = [("34085369442_304b6bafd9_c.jpg", 0, [65.5, 385.2])];

/// Every tag AprilTag 3 finds in each photo, ours finds too, with the same id and its corners
/// close to AprilTag 3's, run on the image as OpenCV decodes it.
#[test]
fn our_full_frame_mode_finds_every_tag_apriltag_3_finds_on_more_real_photos() {
    use opencv::prelude::*;
    use sonotrack_vision::detect::apriltag3::AprilTag3Detector;
    use sonotrack_vision::detect::quad::QuadDetector;
    use sonotrack_vision::detect::TagDetection;
    // As `sonotrack-edge detect --detector ours` runs it: full frame, full resolution.
    let mut ours = QuadDetector::full_resolution().unwrap();
    let mut at3 = AprilTag3Detector::tag36h11(1.0).unwrap();
    let centre_of = |d: &TagDetection| centre(&d.corners);
    let near = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]) < 5.0;
    let side = |c: &[[f64; 2]; 4], k: usize| (c[k][0] - c[(k + 1) % 4][0]).hypot(c[k][1] - c[(k + 1) % 4][1]);
    let mut missed = Vec::new();
    let mut unchecked = Vec::new();
    let mut all_errors = Vec::new();
    for path in more_photos() {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let img = opencv::imgcodecs::imread(&path, opencv::imgcodecs::IMREAD_GRAYSCALE).unwrap();
        assert!(!img.empty(), "{}", path.display());
        let stride = img.mat_step().first().copied().unwrap() as u32;
        let view = GrayView::new(img.cols() as u32, img.rows() as u32, stride, img.data_bytes().unwrap()).unwrap();
        let reference = at3.detect(&view).unwrap();
        let found = ours.detect(&view).unwrap();
        let mut used = vec![false; found.len()];
        let mut errors = Vec::new();
        for r in &reference {
            let hit = found.iter().enumerate().find(|(_, d)| d.id == r.id && near(centre_of(d), centre_of(r)));
            let Some((k, d)) = hit else {
                let rc = centre_of(r);
                let sides: Vec<String> = (0..4).map(|k| format!("{:.1}", side(&r.corners, k))).collect();
                missed.push(format!(
                    "{name}: id {} at ({:.0}, {:.0}), sides {} px, AprilTag 3 margin {:.1}",
                    r.id,
                    rc[0],
                    rc[1],
                    sides.join("/"),
                    r.decision_margin.unwrap_or(f64::NAN)
                ));
                continue;
            };
            used[k] = true;
            // Both in our order and convention: corner k against corner k.
            errors.extend(r.corners.iter().zip(&d.corners).map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1])));
        }
        errors.sort_by(|a, b| a.total_cmp(b));
        println!(
            "{name}: AprilTag 3 finds {}, ours {} ({} of AprilTag 3's); corner distance median {:.3} px, worst {:.3} px",
            reference.len(),
            found.len(),
            errors.len() / 4,
            errors.get(errors.len() / 2).copied().unwrap_or(f64::NAN),
            errors.last().copied().unwrap_or(f64::NAN)
        );
        for (d, _) in found.iter().zip(&used).filter(|(_, u)| !**u) {
            let c = centre_of(d);
            let margin = d.decision_margin.unwrap_or(f64::NAN);
            println!("  {name}: ours alone: id {} at ({:.1}, {:.1}), margin {margin:.1}", d.id, c[0], c[1]);
            if !CHECKED_EXTRAS.iter().any(|(n, id, at)| *n == name && *id == d.id && near(*at, c)) {
                unchecked.push(format!("{name}: id {} at ({:.1}, {:.1})", d.id, c[0], c[1]));
            }
        }
        all_errors.extend(errors);
    }
    for m in &missed {
        println!("  missed: {m}");
    }
    all_errors.sort_by(|a, b| a.total_cmp(b));
    let (median, worst) = (all_errors[all_errors.len() / 2], all_errors[all_errors.len() - 1]);
    println!("all photos: corner distance median {median:.3} px, worst {worst:.3} px");
    // Measured on the tags both find: median 0.094 px, worst 0.247 px (0.096 / 0.293 px with the
    // six small tags below found too). The limits leave about twice that.
    assert!(median < 0.2 && worst < 0.5, "median {median:.3} px, worst {worst:.3} px");
    assert!(
        unchecked.is_empty(),
        "tags only ours finds, not checked by eye (add them to CHECKED_EXTRAS once checked):\n{}",
        unchecked.join("\n")
    );
    // Every one of AprilTag 3's 46 tags is found. Before `full_resolution` searched quads down to
    // 8 px a side, ours missed 6 (2 of 12, 3 of 23, 0 of 5, 1 of 6), each seen at a slant with a
    // shortest side of 9.9 to 12.3 px: the 12 px limit is checked on the quad fitted to the
    // thresholded boundary, before its edges are refined, and that quad is smaller.
    assert!(missed.is_empty(), "ours misses {} of AprilTag 3's tags:\n{}", missed.len(), missed.join("\n"));
}
