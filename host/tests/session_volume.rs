//! A simulated session compounded with its true poses: the NRRD opens in SimpleITK (the reader
//! 3D Slicer's Python uses) with the grid the command printed and tissue in it; a session without
//! the edge's poses is refused, naming the topic.

use std::process::Command;

use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;

#[test]
fn a_session_with_true_poses_becomes_a_volume_simpleitk_reads() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300));
    let dir = std::env::temp_dir().join(format!("sonotrack-session-volume-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("l.mcap");
    simulate(&SimConfig::new(Pattern::Linear, 5, 2.0), &input, None).unwrap();
    let bin = env!("CARGO_BIN_EXE_sonotrack-host");
    let out = dir.join("v.nrrd");
    let o = Command::new(bin)
        .args(["reconstruct", "--session"])
        .arg(&input)
        .args(["--poses", "gt", "--spacing", "0.3", "--fill-holes", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let printed = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    println!("{printed}");
    let dims: Vec<u64> =
        printed.split(" voxels at").next().unwrap().rsplit(", ").next().unwrap().split('x').map(|v| v.parse().unwrap()).collect();
    let script = format!(
        "import SimpleITK as s; i = s.ReadImage('{}'); a = s.GetArrayFromImage(i); \
         print(*i.GetSize(), *i.GetSpacing(), float((a > 0).mean()), int(a.max()))",
        out.display()
    );
    let py = Command::new("python3").args(["-c", &script]).output().unwrap();
    assert!(py.status.success(), "{}", String::from_utf8_lossy(&py.stderr));
    let line = String::from_utf8_lossy(&py.stdout).to_string();
    let f: Vec<f64> = line.split_whitespace().map(|v| v.parse().unwrap()).collect();
    assert_eq!(f[..3].iter().map(|&v| v as u64).collect::<Vec<_>>(), dims, "SimpleITK's size is the printed grid");
    assert_eq!(&f[3..6], &[0.3, 0.3, 0.3]);
    // A linear sweep fills a good part of its bounding box, with tissue brighter than black.
    assert!(f[6] > 0.2 && f[7] > 100.0, "{line}");
    // The edge's poses are not in a raw simulated session: named, not guessed.
    let o = Command::new(bin)
        .args(["reconstruct", "--session"])
        .arg(&input)
        .args(["--spacing", "0.3", "--out"])
        .arg(dir.join("x.nrrd"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("/sonotrack/image_pose"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn user_masks_in_png_become_a_label_volume_and_a_surface() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300));
    use sonotrack_shared::session::msgs::Image;
    use sonotrack_shared::session::{topics, Session};
    let dir = std::env::temp_dir().join(format!("sonotrack-masks-{}", std::process::id()));
    let masks = dir.join("masks");
    std::fs::create_dir_all(&masks).unwrap();
    let input = dir.join("c.mcap");
    simulate(&SimConfig::new(Pattern::C, 8, 2.0), &input, None).unwrap();
    // The simulator's masks as a user would hand them over: one PNG per frame, every other frame.
    let s = Session::open(&input).unwrap();
    let labels = s.decode::<Image>(topics::GT_US_LABEL).unwrap();
    for (m, img) in labels.iter().step_by(2) {
        let f = std::fs::File::create(masks.join(format!("{:06}.png", m.sequence))).unwrap();
        let mut e = png::Encoder::new(std::io::BufWriter::new(f), img.width, img.height);
        e.set_color(png::ColorType::Grayscale);
        e.set_depth(png::BitDepth::Eight);
        e.write_header().unwrap().write_image_data(&img.data).unwrap();
    }
    let bin = env!("CARGO_BIN_EXE_sonotrack-host");
    let run = |labels: &str, out: &str, surface: &str| {
        Command::new(bin)
            .args(["reconstruct", "--session"])
            .arg(&input)
            .args(["--poses", "gt", "--spacing", "0.3", "--labels", labels, "--surface"])
            .arg(dir.join(surface))
            .arg("--out")
            .arg(dir.join(out))
            .output()
            .unwrap()
    };
    let o = run(masks.to_str().unwrap(), "user.nrrd", "user.ply");
    let (out, err) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "{err}");
    let n = labels.len();
    assert!(err.contains(&format!("masks for {} frames, {} frames without one left out", n.div_ceil(2), n / 2)), "{err}");
    let triangles = |text: &str| -> u64 {
        text.lines().find(|l| l.contains("triangles")).unwrap().rsplit(": ").next().unwrap().split(' ').next().unwrap().parse().unwrap()
    };
    assert!(triangles(&out) > 1000, "{out}");
    let ply = std::fs::read(dir.join("user.ply")).unwrap();
    assert!(ply.starts_with(b"ply\nformat binary_little_endian 1.0\n"));
    let o = run("gt", "gt.nrrd", "gt.stl");
    assert!(o.status.success());
    assert!(triangles(&String::from_utf8_lossy(&o.stdout)) > 1000);
    // A mask of the wrong size is named.
    let first = labels[0].0.sequence;
    let f = std::fs::File::create(masks.join(format!("{first:06}.png"))).unwrap();
    let mut e = png::Encoder::new(std::io::BufWriter::new(f), 4, 4);
    e.set_color(png::ColorType::Grayscale);
    e.write_header().unwrap().write_image_data(&[0; 16]).unwrap();
    let o = run(masks.to_str().unwrap(), "bad.nrrd", "bad.stl");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains(&format!("{first:06}.png")) && err.contains("4x4"), "{err}");
    // Garbage, a PNG cut short and a colour PNG are named too, never read as masks.
    let good = std::fs::read(masks.join(format!("{:06}.png", labels[2].0.sequence))).unwrap();
    let (w, h) = (labels[0].1.width, labels[0].1.height);
    let mut rgb = Vec::new();
    {
        let mut e = png::Encoder::new(&mut rgb, w, h);
        e.set_color(png::ColorType::Rgb);
        e.write_header().unwrap().write_image_data(&vec![0; (3 * w * h) as usize]).unwrap();
    }
    for (bytes, expected) in [(b"not a png at all".to_vec(), "PNG"), (good[..good.len() / 2].to_vec(), "PNG"), (rgb, "8-bit grey")] {
        std::fs::write(masks.join(format!("{first:06}.png")), &bytes).unwrap();
        let o = run(masks.to_str().unwrap(), "bad.nrrd", "bad.stl");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(&format!("{first:06}.png")) && err.contains(expected), "{err}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
