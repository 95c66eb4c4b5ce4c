//! 3D Slicer conventions (issue 20): a volume saved from a session and the OpenIGTLink stream of
//! the same scan overlay in Slicer's RAS. A simulated session is reconstructed by
//! `reconstruct --session` (its true poses) as `.mha` and `.nrrd`; its US frames are streamed
//! from a server in the test with `sonotrack_shared::igtl::image` (the encoder the edge streams
//! with), placed by the same poses, to `hil_tests/tools/slicer_overlay.py`, which reads the files
//! with SimpleITK and pynrrd and the stream with pyigtl, maps each into RAS as Slicer does, and
//! checks that the pixels land on voxels (within a voxel diagonal) holding the same tissue (Pearson
//! r of voxel against pixel values). The old convention (board coordinates declared LPS, a
//! mirrored volume in Slicer) fails the same check. A surface written by our STL and PLY writers
//! reads back, through its `SPACE=LPS` header, as the board coordinates it was made of.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;
use sonotrack_host::metaimage::{write_nrrd, MetaImage, ReferenceSpace};
use sonotrack_host::session::{session_frames, PoseSource, SessionFrames};
use sonotrack_host::surface::Mesh;
use sonotrack_shared::igtl;
use sonotrack_shared::session::Session;

fn checker() -> PathBuf {
    std::env::current_dir().unwrap().join("../hil_tests/tools/slicer_overlay.py")
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sonotrack-slicer-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `reconstruct` with `args`; its printed line.
fn reconstruct(args: &[&str], session: &Path, out: &Path) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_sonotrack-host"))
        .args(["reconstruct", "--session"])
        .arg(session)
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// Every `step`-th frame of `sf` served over OpenIGTLink as the edge serves a frame (STATUS,
/// TRANSFORM ImageToReference, IMAGE Image_Reference, placed by the frame's `T_board_image` with
/// the pixel spacing the reconstruction used) to the checker's `volumes` command on `volumes`.
/// Its exit status and what it printed.
fn overlay(sf: &SessionFrames, step: usize, volumes: &[&Path]) -> (bool, String) {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    let mut child = Command::new("python3")
        .arg(checker())
        .args(["volumes", "--connect", &format!("127.0.0.1:{port}")])
        .args(volumes)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The checker may die before it connects (a missing package): then say why, do not wait.
    listener.set_nonblocking(true).unwrap();
    let begun = Instant::now();
    let mut socket = loop {
        match listener.accept() {
            Ok((s, _)) => break s,
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                if child.try_wait().unwrap().is_some() {
                    let o = child.wait_with_output().unwrap();
                    panic!(
                        "the checker ended before it connected:\n{}{}",
                        String::from_utf8_lossy(&o.stdout),
                        String::from_utf8_lossy(&o.stderr)
                    );
                }
                assert!(begun.elapsed() < Duration::from_secs(60), "the checker never connected");
                std::thread::sleep(Duration::from_millis(10));
            }
            Err(e) => panic!("accept: {e}"),
        }
    };
    socket.set_nonblocking(false).unwrap();
    let mut id = 0;
    for k in (0..sf.pixels.len()).step_by(step) {
        let m = &sf.t_board_pixel[k];
        let spacing = [m.fixed_view::<3, 1>(0, 0).norm(), m.fixed_view::<3, 1>(0, 1).norm()];
        let frame = igtl::ImageFrame { width: sf.width as u16, height: sf.height as u16, pixels: &sf.pixels[k], spacing_mm: spacing };
        let (t, pose) = (k as i64 * 33_333_333, &sf.t_board_image[k]);
        socket.write_all(&igtl::status("Tracking", t, id, 1, "OK", "tracking")).unwrap();
        socket.write_all(&igtl::transform("ImageToReference", t, id + 1, pose)).unwrap();
        socket.write_all(&igtl::image("Image_Reference", t, id + 2, &frame, pose)).unwrap();
        id += 3;
    }
    drop(socket);
    let o = child.wait_with_output().unwrap();
    (o.status.success(), format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr)))
}

/// The figures of each volume line the checker printed: (line, r, pixel points within a voxel
/// diagonal, pixel points, passed).
fn verdicts(report: &str) -> Vec<(String, f64, usize, usize, bool)> {
    report
        .lines()
        .filter(|l| l.contains("Pearson r"))
        .map(|l| {
            let r = l.split("Pearson r ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap_or(f64::NAN);
            let within = l.split("), ").last().unwrap().split(' ').next().unwrap().parse().unwrap();
            let of = l.split(" of ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
            (l.to_string(), r, within, of, l.ends_with("PASS"))
        })
        .collect()
}

/// The checker's `surface` command: its JSON line (and whether it passed).
fn surface(file: &Path, inside: Option<&Path>) -> (bool, serde_json::Value) {
    let mut c = Command::new("python3");
    c.arg(checker()).arg("surface").arg(file);
    if let Some(v) = inside {
        c.arg("--inside").arg(v);
    }
    let o = c.output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    let json = serde_json::from_str(text.trim()).unwrap_or_else(|e| panic!("{e}: {text}{}", String::from_utf8_lossy(&o.stderr)));
    (o.status.success(), json)
}

#[test]
fn saved_volumes_and_surfaces_overlay_the_openigtlink_stream_in_slicer_ras() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(Duration::from_secs(300));
    let dir = temp_dir("overlay");
    let input = dir.join("s.mcap");
    simulate(&SimConfig::new(Pattern::Linear, 5, 2.0), &input, None).unwrap();
    // `reconstruct --session --poses gt` places the frames by /gt/image_pose with the true pixel
    // spacing: these, from the library's own reading of the session.
    let sf = session_frames(&Session::open(&input).unwrap(), PoseSource::GroundTruth).unwrap();
    assert!(sf.pixels.len() > 40, "{} frames", sf.pixels.len());
    let (mha, nrrd) = (dir.join("v.mha"), dir.join("v.nrrd"));
    let printed = reconstruct(&["--poses", "gt", "--spacing", "0.3", "--interpolation", "nn"], &input, &mha);
    println!("{printed}");
    println!("{}", reconstruct(&["--poses", "gt", "--spacing", "0.3", "--interpolation", "linear"], &input, &nrrd));

    // Both files, every reader: every pixel on its voxel, the same tissue there.
    let step = sf.pixels.len() / 8;
    let (ok, report) = overlay(&sf, step, &[&mha, &nrrd]);
    println!("{report}");
    assert!(ok, "{report}");
    let v = verdicts(&report);
    assert_eq!(v.len(), 3, "the .mha by SimpleITK, the .nrrd by SimpleITK and pynrrd: {report}");
    for (line, r, within, of, passed) in &v {
        assert!(*passed && *r > 0.8 && within == of && *of > 10_000, "{line}");
    }

    // Our own reader gets the board's origin back from the .mha (LPS physical in the file).
    let image = MetaImage::read(&mha).unwrap();
    let origin: Vec<f64> =
        printed.split("origin [").nth(1).unwrap().split(']').next().unwrap().split(", ").map(|x| x.parse().unwrap()).collect();
    assert_eq!(image.reference_space(), Some(ReferenceSpace::Ras));
    let board = image.origin().unwrap();
    assert!(board.iter().zip(&origin).all(|(a, b)| (a - b).abs() < 1e-3), "{board:?} against the printed {origin:?}");
    assert_eq!((image.offset[0], image.offset[1], image.offset[2]), (-board[0], -board[1], board[2]));

    // The old convention, board coordinates written as LPS (identity-direction MetaImage with the
    // board's offset; NRRD `left-posterior-superior`): mirrored in x and y in Slicer, and refused.
    let (old_mha, old_nrrd) = (dir.join("old.mha"), dir.join("old.nrrd"));
    MetaImage::write_volume(&old_mha, image.dims, image.spacing, board, &image.data).unwrap();
    write_nrrd(&old_nrrd, image.dims, image.spacing, board, ReferenceSpace::Lps, &image.data).unwrap();
    let (ok, report) = overlay(&sf, step, &[&old_mha, &old_nrrd]);
    println!("the old convention, mirrored:\n{report}");
    assert!(!ok, "{report}");
    let v = verdicts(&report);
    assert_eq!(v.len(), 3, "{report}");
    // No pixel point on the volume: every value looked up is 0 and r is undefined (nan).
    for (line, r, within, of, passed) in &v {
        assert!(!*passed && (r.is_nan() || r.abs() <= 0.3) && *within < of / 10, "{line}");
    }

    // Mirrored in place (the same RAS box, the voxels flipped in x and y about its centre): every
    // pixel still finds a voxel, but not its tissue; (b) alone refuses it.
    let [nx, ny, nz] = image.dims;
    let flipped: Vec<u8> = (0..nx * ny * nz)
        .map(|n| {
            let (i, j, k) = (n % nx, n / nx % ny, n / (nx * ny));
            image.data[(k * ny + ny - 1 - j) * nx + nx - 1 - i]
        })
        .collect();
    let in_place = dir.join("in_place.mha");
    MetaImage::write_volume_in(&in_place, image.dims, image.spacing, board, ReferenceSpace::Ras, &flipped).unwrap();
    let (ok, report) = overlay(&sf, step, &[&in_place]);
    println!("mirrored in place:\n{report}");
    let v = verdicts(&report);
    assert!(!ok && v.len() == 1 && !v[0].4 && v[0].1 < 0.5 && v[0].2 == v[0].3, "{report}");

    // Off by one voxel (the origin moved 0.3 mm in x and y, as a pixel-corner against pixel-centre
    // slip would): still inside, but the tissue no longer correlates enough, and it is refused.
    let shifted = dir.join("shifted.mha");
    let moved = [board[0] + image.spacing[0], board[1] + image.spacing[1], board[2]];
    MetaImage::write_volume_in(&shifted, image.dims, image.spacing, moved, ReferenceSpace::Ras, &image.data).unwrap();
    let (ok, report) = overlay(&sf, step, &[&shifted]);
    println!("shifted by a voxel:\n{report}");
    let r_shifted = verdicts(&report)[0].1;
    let r_placed = verdicts(&overlay(&sf, step, &[&mha]).1)[0].1;
    assert!(!ok && r_shifted < r_placed - 0.1, "r {r_shifted} shifted against {r_placed} in place: {report}");

    // The vessels' surface from the session's masks, in LPS with SPACE=LPS, lies in the label
    // volume in RAS; the same surface with the board's coordinates and no header (what Slicer
    // reads as LPS, as our old files were) does not.
    let (stl, ply, labels) = (dir.join("v.stl"), dir.join("v.ply"), dir.join("labels.nrrd"));
    reconstruct(&["--poses", "gt", "--spacing", "0.3", "--labels", "gt", "--surface", stl.to_str().unwrap()], &input, &labels);
    reconstruct(&["--poses", "gt", "--spacing", "0.3", "--labels", "gt", "--surface", ply.to_str().unwrap()], &input, &labels);
    for file in [&stl, &ply] {
        let (ok, json) = surface(file, Some(&labels));
        println!("{json}");
        assert!(ok && json["space"] == "LPS" && json["vertices"].as_u64().unwrap() > 1000, "{json}");
    }
    let mut old = std::fs::read(&stl).unwrap();
    old[..80].fill(0);
    for record in old[84..].chunks_exact_mut(50) {
        for at in [0, 4, 12, 16, 24, 28, 36, 40] {
            let x = -f32::from_le_bytes(record[at..at + 4].try_into().unwrap());
            record[at..at + 4].copy_from_slice(&x.to_le_bytes());
        }
    }
    let old_stl = dir.join("old.stl");
    std::fs::write(&old_stl, old).unwrap();
    let (ok, json) = surface(&old_stl, Some(&labels));
    println!("the old surface, mirrored: {json}");
    assert!(!ok && json["inside"] == 0, "{json}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_surface_vertex_reads_back_as_its_board_coordinate() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(Duration::from_secs(120));
    let dir = temp_dir("surface");
    let board = [[358.5f32, 352.25, -58.75], [359.5, 352.25, -58.75], [358.5, 353.5, -57.0]];
    let mesh = Mesh { triangles: vec![board] };
    let lps = Mesh { triangles: vec![board.map(|v| [-v[0], -v[1], v[2]])] };
    for (name, m, space) in
        [("ras.stl", &mesh, ReferenceSpace::Ras), ("ras.ply", &mesh, ReferenceSpace::Ras), ("lps.stl", &lps, ReferenceSpace::Lps)]
    {
        let p = dir.join(name);
        if name.ends_with(".stl") {
            m.write_stl(&p, space).unwrap();
        } else {
            m.write_ply(&p, space).unwrap();
        }
        let (ok, json) = surface(&p, None);
        println!("{json}");
        assert!(ok && json["space"] == "LPS", "{json}");
        let got: Vec<Vec<f64>> = serde_json::from_value(json["first_ras"].clone()).unwrap();
        let want: Vec<Vec<f64>> = board.iter().map(|v| v.iter().map(|&x| x as f64).collect()).collect();
        assert_eq!(got, want, "{name}: read back through its SPACE header, the board's coordinates");
    }
    std::fs::remove_dir_all(&dir).ok();
}
