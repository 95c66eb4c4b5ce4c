//! PLUS device sets: a holder's calibration written for PLUS and read back unchanged; the export
//! read by the host's PLUS reader and reconstructed from, each pixel landing where sonotrack puts
//! it; the grabber's pixels related to the output image as the edge's resize relates them; real
//! PLUS calibrations read; bad input refused by name.

use std::path::PathBuf;

use nalgebra::{Isometry3, Matrix4, Point3, Translation3, UnitQuaternion, Vector3, Vector4};
use opencv::core::{Mat, Size};
use opencv::prelude::*;
use sonotrack_calibration::plus_device_set::{
    apply_device_set, apply_image_to_probe, export_device_set, image_to_probe_matrix, import_image_to_probe, plus_date, write_device_set,
    CoordinateDefinitions, DeviceSetOptions, PlusImage,
};
use sonotrack_hil_tests::rig::{true_calibration, DeviceTiming};
use sonotrack_hil_tests::sweeps::perturbed_holder;
use sonotrack_host::plus::{resolve, PlusConfig, TrackedSequence};
use sonotrack_shared::calibration::{Calibration, TransformEntry};

const IMAGES: [PlusImage; 3] = [PlusImage::Output, PlusImage::Grabber, PlusImage::GrabberClipped];

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../testdata/plus").join(name)
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("plus_device_set");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The true holder and one built to tolerance (spacing off, plane and mounts nudged).
fn calibrations() -> Vec<(&'static str, Calibration)> {
    let truth = true_calibration(&DeviceTiming::default());
    vec![("true holder", truth.clone()), ("holder built to tolerance", perturbed_holder(&truth, 11))]
}

fn options(image: PlusImage) -> DeviceSetOptions {
    let mut o = DeviceSetOptions::new(plus_date(std::time::UNIX_EPOCH + std::time::Duration::from_secs(1_734_000_000)));
    o.image = image;
    o.errors_mm.insert("ImageToProbe".into(), 0.42);
    o.errors_mm.insert("LeftCameraToProbe".into(), 0.7);
    o
}

/// Where sonotrack puts output pixel (u, v) on the probe.
fn sonotrack_point(cal: &Calibration, u: f64, v: f64) -> Point3<f64> {
    let [sx, sy] = cal.ultrasound.pixel_spacing_mm;
    cal.ultrasound.t_probe_image.to_pose() * Point3::new(u * sx, v * sy, 0.0)
}

/// The grabber pixel-centre coordinates (column, row) of output pixel (u, v), as the edge's
/// centre-aligned resize places it.
fn grabber_of_output(cal: &Calibration, u: f64, v: f64) -> (f64, f64) {
    let us = &cal.ultrasound;
    let kx = us.crop.width as f64 / us.output_width as f64;
    let ky = us.crop.height as f64 / us.output_height as f64;
    (us.crop.x as f64 + (u + 0.5) * kx - 0.5, us.crop.y as f64 + (v + 0.5) * ky - 0.5)
}

/// PLUS's pixel of `image` showing output pixel (u, v).
fn plus_pixel(cal: &Calibration, image: PlusImage, u: f64, v: f64) -> (f64, f64) {
    let (gx, gy) = grabber_of_output(cal, u, v);
    match image {
        PlusImage::Output => (u, v),
        PlusImage::Grabber => (gx, gy),
        PlusImage::GrabberClipped => (gx - cal.ultrasound.crop.x as f64, gy - cal.ultrasound.crop.y as f64),
    }
}

fn apply(m: &Matrix4<f64>, x: f64, y: f64) -> Point3<f64> {
    Point3::from((m * Vector4::new(x, y, 0.0, 1.0)).xyz())
}

/// Corners and centre of the output image (pixel centres).
fn probe_pixels(cal: &Calibration) -> Vec<(f64, f64)> {
    let (w, h) = ((cal.ultrasound.output_width - 1) as f64, (cal.ultrasound.output_height - 1) as f64);
    vec![(0.0, 0.0), (w, 0.0), (0.0, h), (w, h), (w / 2.0, h / 2.0), (17.0, 203.0)]
}

fn pose_difference(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    (a.to_homogeneous() - b.to_homogeneous()).abs().max()
}

#[test]
fn a_calibration_comes_back_from_its_device_set_unchanged() {
    for (what, cal) in calibrations() {
        for image in IMAGES {
            let xml = export_device_set(&cal, &options(image)).unwrap();
            let defs = CoordinateDefinitions::parse(&xml, "exported.xml").unwrap();
            // Start from a calibration whose transforms are all wrong.
            let mut back = cal.clone();
            back.ultrasound.pixel_spacing_mm = [1.0, 2.0];
            back.ultrasound.t_probe_image = TransformEntry::from_pose(&Isometry3::identity());
            for c in back.cameras.values_mut() {
                c.t_probe_cam = TransformEntry::from_pose(&Isometry3::identity());
            }
            let applied = apply_device_set(&mut back, &defs, image).unwrap();
            let plane = pose_difference(&back.ultrasound.t_probe_image.to_pose(), &cal.ultrasound.t_probe_image.to_pose());
            let spacing =
                (0..2).map(|k| (back.ultrasound.pixel_spacing_mm[k] - cal.ultrasound.pixel_spacing_mm[k]).abs()).fold(0.0, f64::max);
            let cameras = ["left", "right"]
                .iter()
                .map(|n| pose_difference(&back.cameras[*n].t_probe_cam.to_pose(), &cal.cameras[*n].t_probe_cam.to_pose()))
                .fold(0.0, f64::max);
            println!(
                "{what}, {image:?}: T_probe_image {plane:.1e}, spacing {spacing:.1e} mm, T_probe_cam {cameras:.1e}; shear {:.1e} deg, deviation {:.1e} mm",
                applied.plane.shear_deg, applied.max_deviation_mm
            );
            assert!(plane < 1e-9 && cameras < 1e-9 && spacing < 1e-12, "{what} {image:?}: {plane:e} {cameras:e} {spacing:e}");
            assert!(applied.plane.shear_deg.abs() < 1e-9 && applied.max_deviation_mm < 1e-9, "{applied:?}");
            // Everything else is as it was.
            let mut expected = cal.clone();
            expected.ultrasound.pixel_spacing_mm = back.ultrasound.pixel_spacing_mm;
            expected.ultrasound.t_probe_image = back.ultrasound.t_probe_image.clone();
            for n in ["left", "right"] {
                expected.cameras.get_mut(n).unwrap().t_probe_cam = back.cameras[n].t_probe_cam.clone();
            }
            assert_eq!(back, expected);
            // PLUS's attributes, as written.
            let i2p = defs.image_to_probe("Image", "Probe").unwrap();
            assert_eq!((i2p.error_mm, i2p.date.as_deref()), (Some(0.42), Some("2024.12.12 10:40:00")));
            let left = defs.transforms.iter().find(|d| d.from == "LeftCamera").unwrap();
            let right = defs.transforms.iter().find(|d| d.from == "RightCamera").unwrap();
            assert_eq!((left.to.as_str(), left.error_mm, right.error_mm), ("Probe", Some(0.7), None));
        }
    }
}

#[test]
fn the_hosts_plus_reader_maps_each_pixel_where_sonotrack_does() {
    for (what, cal) in calibrations() {
        for image in IMAGES {
            let path = scratch(&format!("exported_{image:?}.xml"));
            write_device_set(&cal, &options(image), &path).unwrap();
            let config = PlusConfig::read(&path).unwrap();
            let m = resolve("Image", "Probe", &config.transforms, &Default::default()).unwrap();
            let mut worst: f64 = 0.0;
            for (u, v) in probe_pixels(&cal) {
                let (i, j) = plus_pixel(&cal, image, u, v);
                worst = worst.max((apply(&m, i, j) - sonotrack_point(&cal, u, v)).norm());
            }
            println!("{what}, {image:?}: PLUS's ImageToProbe against sonotrack's plane, worst {worst:.1e} mm");
            assert!(worst < 1e-9, "{what} {image:?}: {worst:e} mm");
            // The cameras, through the host's chain: a camera's origin in the image plane's frame.
            let t = resolve("LeftCamera", "Probe", &config.transforms, &Default::default()).unwrap();
            assert!((t - cal.cameras["left"].t_probe_cam.to_pose().to_homogeneous()).abs().max() < 1e-12);
            let r = &config.reconstruction;
            let us = &cal.ultrasound;
            let (origin, size) = match image {
                PlusImage::Output => ([0, 0], [us.output_width as i64, us.output_height as i64]),
                PlusImage::Grabber => ([us.crop.x as i64, us.crop.y as i64], [us.crop.width as i64, us.crop.height as i64]),
                PlusImage::GrabberClipped => ([0, 0], [us.crop.width as i64, us.crop.height as i64]),
            };
            assert_eq!((r.clip_origin, r.clip_size, r.spacing_mm), (origin, size, [0.5; 3]));
            assert_eq!((r.image_frame.as_str(), r.reference_frame.as_str()), ("Image", "Reference"));
        }
    }
}

#[test]
fn grabber_pixels_are_placed_as_the_edges_resize_samples_them() {
    // The edge brings the crop to the output size with INTER_AREA (nodes/capture.rs): a ramp
    // holding each grabber pixel's own column (row) comes out holding, at each output pixel, the
    // grabber position its value is the mean of. Area averaging over whole source pixels wobbles
    // that position about the centre-aligned map, by a few hundredths of a grabber pixel that
    // change from pixel to pixel (no offset, no scale: those would be a convention).
    let cal = true_calibration(&DeviceTiming::default());
    let us = &cal.ultrasound;
    let (cw, ch) = (us.crop.width as usize, us.crop.height as usize);
    let (ow, oh) = (us.output_width as usize, us.output_height as usize);
    let ramp = |f: &dyn Fn(usize, usize) -> f64| -> Mat {
        let values: Vec<f64> = (0..cw * ch).map(|k| f(k % cw, k / cw)).collect();
        let src = Mat::new_rows_cols_with_data(ch as i32, cw as i32, &values).unwrap();
        let mut dst = Mat::default();
        opencv::imgproc::resize(&src, &mut dst, Size::new(ow as i32, oh as i32), 0.0, 0.0, opencv::imgproc::INTER_AREA).unwrap();
        dst
    };
    let columns = ramp(&|x, _| (us.crop.x as usize + x) as f64);
    let rows = ramp(&|_, y| (us.crop.y as usize + y) as f64);
    let m = image_to_probe_matrix(&cal, PlusImage::Grabber);
    let (mut wobble, mut bias, mut mm): (f64, [f64; 2], f64) = (0.0, [0.0; 2], 0.0);
    for v in 0..oh {
        for u in 0..ow {
            let gx = *columns.at_2d::<f64>(v as i32, u as i32).unwrap();
            let gy = *rows.at_2d::<f64>(v as i32, u as i32).unwrap();
            let (ex, ey) = grabber_of_output(&cal, u as f64, v as f64);
            wobble = wobble.max((gx - ex).abs()).max((gy - ey).abs());
            bias[0] += (gx - ex) / (ow * oh) as f64;
            bias[1] += (gy - ey) / (ow * oh) as f64;
            mm = mm.max((apply(&m, gx, gy) - sonotrack_point(&cal, u as f64, v as f64)).norm());
        }
    }
    println!(
        "INTER_AREA about the centre-aligned map: wobble up to {wobble:.4} grabber px, mean {:.1e} / {:.1e} px; {mm:.4} mm through PLUS's ImageToProbe",
        bias[0], bias[1]
    );
    assert!(wobble < 0.05 && bias[0].abs() < 2e-3 && bias[1].abs() < 2e-3, "{wobble} {bias:?}");
    // A map off by half an output pixel (1.6 grabber pixels here) would be seen.
    assert!(0.5 * us.crop.width as f64 / ow as f64 > 20.0 * wobble);
    assert!(mm < 0.01, "{mm} mm");
}

/// A PLUS tracked sequence of output-sized frames, one for each `ProbeToReference` pose, each
/// showing a bright square centred on output pixel `spot`.
fn write_sequence(cal: &Calibration, spot: (usize, usize), poses: &[Isometry3<f64>]) -> PathBuf {
    let (w, h) = (cal.ultrasound.output_width as usize, cal.ultrasound.output_height as usize);
    let mut header = format!(
        "ObjectType = Image\nNDims = 3\nDimSize = {w} {h} {}\nElementType = MET_UCHAR\nBinaryData = True\nBinaryDataByteOrderMSB = False\nCompressedData = False\nElementSpacing = 1 1 1\nOffset = 0 0 0\nTransformMatrix = 1 0 0 0 1 0 0 0 1\nUltrasoundImageOrientation = MF\n",
        poses.len()
    );
    for (k, p) in poses.iter().enumerate() {
        let m = p.to_homogeneous();
        let numbers: Vec<String> = (0..16).map(|i| format!("{}", m[(i / 4, i % 4)])).collect();
        header += &format!(
            "Seq_Frame{k:04}_ProbeToReferenceTransform = {}\nSeq_Frame{k:04}_ProbeToReferenceTransformStatus = OK\nSeq_Frame{k:04}_Timestamp = {}\nSeq_Frame{k:04}_ImageStatus = OK\n",
            numbers.join(" "),
            k as f64 / 30.0
        );
    }
    header += "ElementDataFile = LOCAL\n";
    let mut bytes = header.into_bytes();
    for _ in poses {
        let mut frame = vec![0u8; w * h];
        for y in spot.1 - 8..=spot.1 + 8 {
            frame[y * w + spot.0 - 8..=y * w + spot.0 + 8].fill(255);
        }
        bytes.extend_from_slice(&frame);
    }
    let path = scratch("sequence.igs.mha");
    std::fs::write(&path, bytes).unwrap();
    path
}

#[test]
fn the_host_reconstructs_a_plus_sequence_with_the_export_where_sonotrack_puts_the_pixels() {
    let (_, cal) = calibrations().remove(1);
    let config_path = scratch("exported_for_sequence.xml");
    std::fs::write(&config_path, export_device_set(&cal, &DeviceSetOptions::new("2024.12.12 10:40:00")).unwrap()).unwrap();
    let poses: Vec<Isometry3<f64>> = (0..4)
        .map(|k| {
            let r = UnitQuaternion::from_euler_angles(0.3, -0.2 + 0.02 * k as f64, 1.1);
            Isometry3::from_parts(Translation3::from(Vector3::new(40.0, -25.0, 90.0) + r * Vector3::new(0.0, 2.0 * k as f64, 0.0)), r)
        })
        .collect();
    let spot = (100, 150);
    let seq = TrackedSequence::read(&write_sequence(&cal, spot, &poses)).unwrap();
    let config = PlusConfig::read(&config_path).unwrap();
    let mut worst: f64 = 0.0;
    for (k, f) in seq.frames.iter().enumerate() {
        let m = resolve("Image", "Reference", &config.transforms, &f.transforms).unwrap();
        for (u, v) in probe_pixels(&cal) {
            worst = worst.max((apply(&m, u, v) - poses[k] * sonotrack_point(&cal, u, v)).norm());
        }
    }
    println!("ImageToReference of the sequence's frames against sonotrack's chain: worst {worst:.1e} mm");
    assert!(worst < 1e-9, "{worst:e} mm");
    let r = sonotrack_host::reconstruct::reconstruct(&seq, &config, 2).unwrap();
    assert_eq!((r.frames_used, r.frames_skipped), (4, 0));
    // Each frame's spot is in the voxel nearest where sonotrack puts it (the square, 2.5 mm
    // wide, is wider than the reach of the trilinear paste around that voxel).
    let g = r.grid;
    for p in &poses {
        let at = p * sonotrack_point(&cal, spot.0 as f64, spot.1 as f64);
        let index: Vec<usize> = (0..3).map(|a| ((at[a] - g.origin[a]) / g.spacing[a]).round() as usize).collect();
        let value = r.values[index[0] + g.dims[0] * (index[1] + g.dims[1] * index[2])];
        assert_eq!(value, 255, "spot at {at:?}: voxel {index:?} holds {value}");
    }
    let lit = r.values.iter().filter(|v| **v > 0).count();
    println!("reconstructed: {:?} voxels, {} reached, {lit} lit", g.dims, r.voxels_hit);
}

#[test]
fn a_real_plus_calibration_is_read_and_applied() {
    // PLUS's bone-imaging test configuration (fCal, L14 linear probe, 820x616 images).
    let path = fixture("BoneUltrasound_L14_config.xml");
    let i2p = import_image_to_probe(&std::fs::read_to_string(&path).unwrap(), "BoneUltrasound_L14_config.xml").unwrap();
    let p = &i2p.plane;
    println!(
        "BoneUltrasound_L14: spacing {:?} mm, shear {:.2e} deg, Error {:?}, Date {:?}, line {:?}",
        p.pixel_spacing_mm, p.shear_deg, i2p.error_mm, i2p.date, i2p.line
    );
    assert!((p.pixel_spacing_mm[0] - 0.085435).abs() < 2e-6 && (p.pixel_spacing_mm[1] - 0.085436).abs() < 2e-6, "{:?}", p.pixel_spacing_mm);
    assert!(p.shear_deg.abs() < 0.01, "{}", p.shear_deg);
    assert_eq!((i2p.error_mm, i2p.date.as_deref(), i2p.line), (Some(0.582721), Some("2012.02.06 17:57:00"), Some(15)));
    // Applied to a holder whose output image is that probe's.
    let mut cal = true_calibration(&DeviceTiming::default());
    let us = &mut cal.ultrasound;
    (us.output_width, us.output_height) = (820, 616);
    us.crop = sonotrack_shared::calibration::Rect { x: 100, y: 50, width: 820, height: 616 };
    let applied = apply_image_to_probe(&mut cal, &i2p, PlusImage::Output).unwrap();
    assert_eq!(cal.ultrasound.pixel_spacing_mm, p.pixel_spacing_mm);
    let mut worst: f64 = 0.0;
    for (u, v) in probe_pixels(&cal) {
        worst = worst.max((apply(&i2p.matrix, u, v) - sonotrack_point(&cal, u, v)).norm());
    }
    println!("  applied: worst {worst:.2e} mm off PLUS's matrix at the corners (deviation {:.2e} mm)", applied.max_deviation_mm);
    assert!(worst <= applied.max_deviation_mm + 1e-12 && applied.max_deviation_mm < 0.05, "{worst} {}", applied.max_deviation_mm);

    // The spine phantom's calibration is sheared more and its pixels are not square.
    let defs = CoordinateDefinitions::read(&fixture("PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml")).unwrap();
    let spine = defs.image_to_probe("Image", "Probe").unwrap();
    let mut cal = true_calibration(&DeviceTiming::default());
    let us = &mut cal.ultrasound;
    (us.output_width, us.output_height) = (820, 616);
    us.crop = sonotrack_shared::calibration::Rect { x: 0, y: 0, width: 820, height: 616 };
    let applied = apply_image_to_probe(&mut cal, &spine, PlusImage::Output).unwrap();
    println!(
        "SpinePhantom: spacing {:?} mm, shear {:.3} deg, {:.3} mm off at the worst corner, Error {:?}",
        spine.plane.pixel_spacing_mm, spine.plane.shear_deg, applied.max_deviation_mm, spine.error_mm
    );
    assert!((spine.plane.pixel_spacing_mm[0] - 0.08545).abs() < 1e-4 && (spine.plane.pixel_spacing_mm[1] - 0.07906).abs() < 1e-4);
    assert!(spine.plane.shear_deg.abs() > 0.5 && applied.max_deviation_mm > 0.1, "{} {}", spine.plane.shear_deg, applied.max_deviation_mm);
    let mut worst: f64 = 0.0;
    for (u, v) in probe_pixels(&cal) {
        worst = worst.max((apply(&spine.matrix, u, v) - sonotrack_point(&cal, u, v)).norm());
    }
    assert!(worst <= applied.max_deviation_mm + 1e-12, "{worst} {}", applied.max_deviation_mm);
    // The origin pixel is kept exactly.
    assert!((apply(&spine.matrix, 0.0, 0.0) - sonotrack_point(&cal, 0.0, 0.0)).norm() < 1e-12);
}

#[test]
fn bad_input_is_refused_by_name() {
    let good = std::fs::read_to_string(fixture("BoneUltrasound_L14_config.xml")).unwrap();
    let err = |text: &str| import_image_to_probe(text, "probe7.xml").unwrap_err().to_string();
    let expect = |text: String, words: &[&str]| {
        let e = err(&text);
        assert!(e.starts_with("probe7.xml: ") && words.iter().all(|w| e.contains(w)), "{e}");
        println!("{e}");
    };
    expect(good.replacen("0.000796231\t", "", 1), &["line 15", "From=\"Image\" To=\"Probe\"", "15 numbers, expected 16"]);
    expect(good.replacen("0.000796231", "0.00079623l", 1), &["line 15", "not a finite number"]);
    expect(
        good.replacen("From=\"Image\"", "From=\"Transducer\"", 1),
        &["no transform from Image to Probe", "it defines: TransducerToProbe"],
    );
    let zero_x = good.replacen("0.000796231", "0", 1).replacen("-0.0853999", "0", 1).replacen("0.00232863", "0", 1);
    expect(zero_x, &["line 15", "ImageToProbe", "singular matrix", "x column is zero"]);
    // y = 2 x.
    let parallel =
        good.replacen("0.0854272", "0.001592462", 1).replacen("0.000772721", "-0.1707998", 1).replacen("-0.000871617", "0.00465726", 1);
    expect(parallel, &["ImageToProbe", "singular matrix", "parallel"]);
    expect(good.replacen("0\t0\t0\t1\"", "0\t0\t1\t1\"", 1), &["bottom row", "expected 0 0 0 1"]);
    expect(good.replacen("Error=\"0.582721\"", "Error=\"small\"", 1), &["line 15", "Error=\"small\"", "expected a number"]);
    expect(good.replace("CoordinateDefinitions", "CoordinateDefinition"), &["no CoordinateDefinitions element"]);
    expect(good.replace("PlusConfiguration", "SomethingElse"), &["root element <SomethingElse>", "expected <PlusConfiguration>"]);
    expect(good.replacen("<Transform", "<Transform>", 1), &["not XML"]);
    let twice = good.replacen(
        "  </CoordinateDefinitions>",
        "<Transform From=\"Image\" To=\"Probe\" Matrix=\"1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\"/>\n  </CoordinateDefinitions>",
        1,
    );
    expect(twice, &["ImageToProbe more than once", "lines 15 and"]);

    // A camera's transform must be a pose.
    let cal = true_calibration(&DeviceTiming::default());
    let xml = export_device_set(&cal, &options(PlusImage::Output)).unwrap();
    let defs = CoordinateDefinitions::parse(&xml, "exported.xml").unwrap();
    let left = defs.transforms.iter().find(|d| d.from == "LeftCamera").unwrap();
    let at = xml.find("From=\"LeftCamera\"").unwrap();
    let first = format!("\n        {} ", left.matrix[(0, 0)]);
    let scaled = format!("{}{}", &xml[..at], xml[at..].replacen(&first, &format!("\n        {} ", left.matrix[(0, 0)] * 1.1), 1));
    assert_ne!(scaled, xml);
    let defs = CoordinateDefinitions::parse(&scaled, "exported.xml").unwrap();
    let e = apply_device_set(&mut cal.clone(), &defs, PlusImage::Output).unwrap_err().to_string();
    assert!(e.starts_with("exported.xml: ") && e.contains("LeftCameraToProbe") && e.contains("not a rigid transform"), "{e}");
    println!("{e}");
    // An ImageToProbe that puts the image 20 m away is no calibration.
    let far = good.replacen("\t12.74", "\t20000", 1);
    let e = apply_image_to_probe(&mut cal.clone(), &import_image_to_probe(&far, "far.xml").unwrap(), PlusImage::Output)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("far.xml: line 15: ImageToProbe") && e.contains("T_probe_image") && e.contains("within 10 m"), "{e}");
    println!("{e}");
    // Options that cannot be written.
    let mut o = options(PlusImage::Output);
    o.errors_mm.insert("ImageToTracker".into(), 1.0);
    let e = export_device_set(&cal, &o).unwrap_err().to_string();
    assert!(e.contains("ImageToTracker") && e.contains("not written"), "{e}");
    let e = export_device_set(&cal, &DeviceSetOptions::new(" ")).unwrap_err().to_string();
    assert!(e.contains("date"), "{e}");
}
