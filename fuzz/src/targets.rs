//! The decoders, one [`Target`] each, with their seeds. File decoders are given their input as a
//! file in the worker's scratch folder, named as a user's would be, so that the whole path from
//! disk is tried (data files beside a header included).

use std::io::Cursor;
use std::path::Path;

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use sonotrack_shared::calibration::Calibration;
use sonotrack_shared::session::msgs::*;
use sonotrack_shared::session::{topics, Session, SessionWriter, CALIBRATION_ATTACHMENT, TRUE_CALIBRATION_ATTACHMENT};
use sonotrack_shared::{igtl, wire};

use crate::{assert_names, Scratch, Target};

pub static ALL: &[Target] = &[
    Target {
        name: "session",
        what: "an MCAP session (sonotrack_shared::session), every topic decoded, its calibrations",
        seeds: session_seeds,
        run: session,
    },
    Target { name: "cdr", what: "a CDR message as each of the session's message types", seeds: cdr_seeds, run: cdr },
    Target {
        name: "igtl",
        what: "an OpenIGTLink message as the host's client reads it: header, body size, IMAGE, TRANSFORM, STRING (the bedside view's TrackingState)",
        seeds: igtl_seeds,
        run: igtl_message,
    },
    Target { name: "wire", what: "the serial pose link's byte stream (COBS frames, CRC-32)", seeds: wire_seeds, run: wire_stream },
    Target { name: "metaimage", what: "a MetaImage volume (.mha), raw or zlib", seeds: metaimage_seeds, run: metaimage },
    Target {
        name: "plus-sequence",
        what: "a PLUS tracked sequence (.igs.mha) with its frame transforms",
        seeds: plus_sequence_seeds,
        run: plus_sequence,
    },
    Target { name: "plus-nrrd", what: "a PLUS tracked sequence in NRRD (.seq.nrrd), raw or gzip", seeds: plus_nrrd_seeds, run: plus_nrrd },
    Target {
        name: "plus-config",
        what: "a PLUS device set (XML): coordinate definitions and volume reconstruction",
        seeds: plus_config_seeds,
        run: plus_config,
    },
    Target {
        name: "plus-calibration",
        what: "a PLUS device set's calibration: its ImageToProbe and cameras taken into calibration.toml",
        seeds: plus_calibration_seeds,
        run: plus_calibration,
    },
    Target {
        name: "nwire-phantom",
        what: "an N-wire phantom's device set (PhantomDefinition, Segmentation), then a frame segmented with it",
        seeds: nwire_phantom_seeds,
        run: nwire_phantom,
    },
    Target { name: "calibration", what: "calibration.toml", seeds: calibration_seeds, run: calibration },
    Target { name: "edge-toml", what: "the edge's edge.toml", seeds: edge_toml_seeds, run: edge_toml },
    Target { name: "bench-set", what: "a benchmark set (hil_tests/bench/*.toml)", seeds: bench_set_seeds, run: bench_set },
    Target { name: "npy", what: "a NumPy .npy vector (the refinement's stored vectors)", seeds: npy_seeds, run: npy },
    Target {
        name: "jpeg",
        what: "a camera's MJPEG frame: our header reader, then OpenCV's decoder into the frame's size",
        seeds: jpeg_seeds,
        run: jpeg,
    },
];

fn read(root: &Path, rel: &str) -> Vec<u8> {
    let p = root.join(rel);
    std::fs::read(&p).unwrap_or_else(|e| panic!("seed {}: {e}", p.display()))
}

fn pose(k: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(10.0 + k, -4.0, 120.0), UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3 + k * 0.01))
}

fn true_calibration() -> Calibration {
    sonotrack_hil_tests::rig::true_calibration(&Default::default())
}

/// A tiny JPEG of a gradient, as a camera sends (64x48).
fn small_jpeg() -> Vec<u8> {
    use opencv::core::{Mat, Vector};
    use opencv::prelude::*;
    let pixels: Vec<u8> = (0..64 * 48).map(|i| (((i % 64) * 4) ^ ((i / 64) * 5)) as u8).collect();
    let m = Mat::new_rows_cols_with_data(48, 64, &pixels).expect("a 64x48 image").try_clone().expect("a copy");
    let mut out = Vector::<u8>::new();
    opencv::imgcodecs::imencode(".jpg", &m, &mut out, &Vector::new()).expect("OpenCV encodes a JPEG");
    out.to_vec()
}

fn messages(k: i64) -> (PoseStamped, Image, CompressedImage, CameraInfo, TfMessage, TagCorners, TrackingQuality, TextDocument) {
    let t = 1_000_000_000 + k * 33_333_333;
    let h = |frame: &str| Header::new(t, frame);
    let cal = true_calibration();
    (
        PoseStamped { header: h("board"), pose: pose(k as f64) },
        Image::mono8(h("us_image"), 16, 8, (0..128).map(|i| (i * 3 + k) as u8).collect()),
        CompressedImage { header: h("cam_left"), format: "jpeg".into(), data: small_jpeg() },
        CameraInfo::from_calibration(&cal.cameras["left"], "cam_left", t),
        TfMessage { transforms: vec![TransformStamped { header: h("probe"), child_frame_id: "cam_left".into(), transform: pose(1.0) }] },
        TagCorners { header: h("cam_left"), ids: vec![0, 7], corners: (0..16).map(|i| i as f32 * 3.5).collect(), visible: vec![1; 8] },
        TrackingQuality {
            header: h("board"),
            source: "dual".into(),
            valid: k % 2 == 0,
            reason: if k % 2 == 0 { String::new() } else { "too few tags".into() },
            tags_left: 9,
            tags_right: 4,
            reprojection_rms_px: 0.4,
            covariance_trace: 0.02,
            crlb_translation_mm: 0.1,
        },
        TextDocument { header: h("board"), format: "json".into(), text: "{\"pattern\": \"s\"}".into() },
    )
}

/// A session as the recorder writes one: every message type, the calibration attached, three
/// chunks.
fn session_seeds(root: &Path) -> Vec<Vec<u8>> {
    let mut w = SessionWriter::new(Cursor::new(Vec::new()), "seed.mcap").expect("a session writer");
    let cal = true_calibration().to_toml_string().expect("the calibration as TOML");
    w.attach(CALIBRATION_ATTACHMENT, "application/toml", cal.as_bytes(), 0).expect("attached");
    w.attach(TRUE_CALIBRATION_ATTACHMENT, "application/toml", cal.as_bytes(), 0).expect("attached");
    for k in 0..3 {
        let t = 1_000_000_000 + k * 33_333_333;
        let (p, i, c, info, tf, corners, q, doc) = messages(k);
        w.write(topics::GT_PROBE_POSE, &p, t, t, None).unwrap();
        w.write(topics::US_IMAGE, &i, t, t, Some(k as u32)).unwrap();
        w.write(topics::CAM_LEFT_COMPRESSED, &c, t, t, Some(k as u32)).unwrap();
        w.write(topics::CAM_LEFT_INFO, &info, t, t, None).unwrap();
        w.write(topics::TF_STATIC, &tf, t, t, None).unwrap();
        w.write(topics::GT_CAM_LEFT_CORNERS, &corners, t, t, None).unwrap();
        w.write(topics::TRACKING_QUALITY, &q, t, t, None).unwrap();
        w.write(topics::GT_PHANTOM, &doc, t, t, None).unwrap();
        w.close_chunk().unwrap();
    }
    vec![w.finish().expect("a finished session").into_inner(), read(root, "testdata/rosbag2/talker.mcap")]
}

fn session(input: &[u8], _: &Scratch) {
    let report = Session::read_recovering(input, "fuzz.mcap");
    if let Some(e) = &report.damage {
        assert_names(e, Path::new("fuzz.mcap"));
    }
    let s = report.session;
    let topics: Vec<String> = s.channels.values().map(|c| c.topic.clone()).collect();
    for topic in &topics {
        let named = |r: Result<(), sonotrack_shared::session::SessionError>| {
            if let Err(e) = r {
                assert_names(&e, Path::new("fuzz.mcap"));
            }
        };
        named(s.decode::<PoseStamped>(topic).map(drop));
        named(s.decode::<PoseWithCovarianceStamped>(topic).map(drop));
        named(s.decode::<Image>(topic).map(drop));
        named(s.decode::<CompressedImage>(topic).map(drop));
        named(s.decode::<CameraInfo>(topic).map(drop));
        named(s.decode::<TfMessage>(topic).map(drop));
        named(s.decode::<TagCorners>(topic).map(drop));
        named(s.decode::<TrackingQuality>(topic).map(drop));
        named(s.decode::<TextDocument>(topic).map(drop));
    }
    for r in [s.calibration().map(drop), s.true_calibration().map(drop)] {
        if let Err(e) = r {
            assert_names(&e, Path::new("fuzz.mcap"));
        }
    }
}

fn cdr_seeds(_: &Path) -> Vec<Vec<u8>> {
    let (p, i, c, info, tf, corners, q, doc) = messages(1);
    let covariance =
        PoseWithCovarianceStamped { header: p.header.clone(), pose: p.pose, covariance: std::array::from_fn(|k| k as f64 * 0.01) };
    let mut c = c;
    c.data.truncate(64);
    vec![p.encode(), covariance.encode(), i.encode(), c.encode(), info.encode(), tf.encode(), corners.encode(), q.encode(), doc.encode()]
}

fn cdr(input: &[u8], _: &Scratch) {
    let _ = PoseStamped::decode(input);
    let _ = PoseWithCovarianceStamped::decode(input);
    let _ = Image::decode(input);
    let _ = CompressedImage::decode(input);
    let _ = CameraInfo::decode(input);
    let _ = TfMessage::decode(input);
    let _ = TagCorners::decode(input);
    let _ = TrackingQuality::decode(input);
    let _ = TextDocument::decode(input);
}

fn igtl_seeds(_: &Path) -> Vec<Vec<u8>> {
    let pixels: Vec<u8> = (0..32 * 24).map(|i| (i % 251) as u8).collect();
    let frame = igtl::ImageFrame { width: 32, height: 24, pixels: &pixels, spacing_mm: [0.2, 0.2] };
    vec![
        igtl::image_with_metadata("Image_Reference", 1_000_000_000, 7, &frame, &pose(0.0), &[("written_ns", "123456789")]),
        igtl::transform("ImageToReference", 1_000_000_000, 8, &pose(2.0)),
        igtl::status("Holder", 1_000_000_000, 9, 1, "", "ok"),
        igtl::string(
            "TrackingState",
            1_000_000_000,
            10,
            r#"{"valid":true,"reason":null,"tags":[12,9],"sigma_mm":0.3,"us_received":3,"us_dropped":0,"images_without_pose":0}"#,
        ),
    ]
}

/// The host's client: the fixed header, the body its size says (refused past the maximum), then
/// the message as what its type says.
fn igtl_message(input: &[u8], _: &Scratch) {
    let Some(header) = input.get(..igtl::HEADER_SIZE) else { return };
    let header: &[u8; igtl::HEADER_SIZE] = header.try_into().expect("the header's size");
    let Ok(size) = igtl::checked_body_size(header) else { return };
    // As a socket would: only as much as the header claims, and at most what came.
    let body = &input[igtl::HEADER_SIZE..(igtl::HEADER_SIZE + size).min(input.len())];
    if igtl::parse(header, body).is_err() {
        return;
    }
    if let Ok(image) = igtl::parse_image(header, body) {
        assert_eq!(image.pixels.len(), image.width * image.height);
        assert!(image.t_reference_pixel.iter().flatten().all(|v| v.is_finite()));
    }
    if let Ok(m) = igtl::parse_transform(header, body) {
        assert!(m.iter().flatten().all(|v| v.is_finite()));
    }
    // The bedside view reads the edge's TrackingState from a STRING.
    if let Ok(text) = igtl::parse_string(header, body) {
        let _ = sonotrack_host::bedside::TrackingState::parse(&text);
    }
}

fn wire_seeds(_: &Path) -> Vec<Vec<u8>> {
    let poses = (0..3).flat_map(|k| {
        let valid = k != 1;
        wire::encode(&wire::Message::ImagePose(wire::ImagePose::new(k, k as i64 * 33_333_333, valid.then(|| pose(k as f64)).as_ref())))
    });
    let event = wire::encode(&wire::Message::HolderEvent(wire::HolderEvent { sequence: 4, kind: wire::EventKind::RecordButton }));
    let restarted = wire::encode(&wire::Message::NodeRestarted(wire::NodeRestarted::new("tracker-left", 2)));
    vec![poses.chain(event.iter().copied()).chain(restarted.iter().copied()).collect()]
}

fn wire_stream(input: &[u8], _: &Scratch) {
    let mut decoder = wire::FrameDecoder::new();
    for &b in input {
        match decoder.push(b) {
            // A pose that decodes is a rigid transform or none.
            Some(Ok(wire::Message::ImagePose(p))) => {
                if let Some(t) = p.t_board_image() {
                    assert!(t.translation.vector.iter().all(|v| v.is_finite()));
                }
            }
            Some(Ok(wire::Message::NodeRestarted(r))) => {
                let _ = r.node_name();
            }
            _ => {}
        }
    }
}

/// A `.mha` header of `fields`, `ElementDataFile = LOCAL`, then `data`.
fn mha(fields: &str, data: &[u8]) -> Vec<u8> {
    [format!("{fields}ElementDataFile = LOCAL\n").into_bytes(), data.to_vec()].concat()
}

fn zlib(data: &[u8]) -> Vec<u8> {
    use std::io::Write;
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    z.write_all(data).expect("zlib in memory");
    z.finish().expect("zlib in memory")
}

fn metaimage_seeds(root: &Path) -> Vec<Vec<u8>> {
    let data: Vec<u8> = (0..4 * 3 * 2).map(|i| i as u8 * 9).collect();
    let fields = "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\nTransformMatrix = 1 0 0 0 1 0 0 0 1\nOffset = 1.5 -2 3\nElementSpacing = 0.5 0.5 1\nDimSize = 4 3 2\nElementType = MET_UCHAR\n";
    // PLUS's reference volume's own header, over a small extent.
    let reference = read(root, "testdata/plus/vtkVolumeReconstructorTestNNMEANvolumeRef.mha");
    let end = reference.windows(15).position(|w| w == b"ElementDataFile").expect("a MetaImage header");
    let header = String::from_utf8_lossy(&reference[..end]).lines().filter(|l| !l.starts_with("DimSize")).collect::<Vec<_>>().join("\n");
    vec![
        mha(&format!("{fields}CompressedData = False\n"), &data),
        mha(&format!("{fields}CompressedData = True\n"), &zlib(&data)),
        mha(&format!("{header}\nDimSize = 4 3 2\n"), &data),
    ]
}

fn metaimage(input: &[u8], scratch: &Scratch) {
    let p = scratch.file("volume.mha", input);
    if let Err(e) = sonotrack_host::metaimage::MetaImage::read(&p) {
        assert_names(&e, &p);
    }
}

/// The spine phantom's sequence header (every frame's transforms and statuses) over its first two
/// frames, cut to 16x12 pixels.
fn plus_sequence_seeds(root: &Path) -> Vec<Vec<u8>> {
    let seq = read(root, "testdata/plus/SpinePhantomFreehand.igs.mha");
    let end = seq.windows(15).position(|w| w == b"ElementDataFile").expect("a MetaImage header");
    let mut lines = Vec::new();
    for line in String::from_utf8_lossy(&seq[..end]).lines() {
        let frame: Option<usize> = line.strip_prefix("Seq_Frame").and_then(|r| r.get(..4)).and_then(|n| n.parse().ok());
        if frame.is_some_and(|f| f >= 2) {
            continue;
        }
        lines.push(if line.starts_with("DimSize") { "DimSize = 16 12 2".to_string() } else { line.to_string() });
    }
    let pixels: Vec<u8> = (0..16 * 12 * 2).map(|i| (i * 7) as u8).collect();
    let plain = mha(&format!("{}\n", lines.join("\n").replace("CompressedData = True", "CompressedData = False")), &pixels);
    let mut flipped = String::from_utf8_lossy(&plain[..plain.len() - pixels.len()]).into_owned();
    flipped = flipped.replace("ElementDataFile", "UltrasoundImageOrientation = UN\nElementDataFile");
    // A tracker buffer: frames without images (DimSize 0 0 N), their fields only.
    let tracker =
        String::from_utf8_lossy(&plain[..plain.len() - pixels.len()]).replace("DimSize = 16 12 2", "DimSize = 0 0 2").into_bytes();
    vec![plain, [flipped.into_bytes(), pixels].concat(), [tracker, vec![0, 0]].concat()]
}

/// A PLUS sequence read from `name` (its extension chooses the container): every frame whole,
/// or an error naming the file.
fn tracked_sequence(input: &[u8], scratch: &Scratch, name: &str) {
    let p = scratch.file(name, input);
    match sonotrack_host::plus::TrackedSequence::read(&p) {
        Ok(seq) => {
            for k in 0..seq.frames.len() {
                assert_eq!(seq.frame_pixels(k).len(), seq.width * seq.height);
            }
        }
        Err(e) => assert_names(&e, &p),
    }
}

fn plus_sequence(input: &[u8], scratch: &Scratch) {
    tracked_sequence(input, scratch, "sequence.igs.mha")
}

fn plus_nrrd_seeds(_: &Path) -> Vec<Vec<u8>> {
    let header = |encoding: &str| {
        format!(
            "NRRD0004\n# PLUS sequence\ntype: unsigned char\ndimension: 3\nspace dimension: 3\nsizes: 8 6 2\nkinds: domain domain list\nendian: little\nencoding: {encoding}\nultrasound image orientation:=MF\nSeq_Frame0000_ImageStatus:=OK\nSeq_Frame0000_ImageToReferenceTransform:=1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\nSeq_Frame0000_ImageToReferenceTransformStatus:=OK\nSeq_Frame0000_Timestamp:=0.5\nSeq_Frame0001_ImageStatus:=OK\nSeq_Frame0001_ImageToReferenceTransform:=1 0 0 1 0 1 0 0 0 0 1 0.5 0 0 0 1\nSeq_Frame0001_ImageToReferenceTransformStatus:=OK\nSeq_Frame0001_Timestamp:=0.55\n\n"
        )
    };
    let pixels: Vec<u8> = (0..8 * 6 * 2).map(|i| (i * 5) as u8).collect();
    let gz = {
        use std::io::Write;
        let mut z = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
        z.write_all(&pixels).expect("gzip in memory");
        z.finish().expect("gzip in memory")
    };
    vec![[header("raw").into_bytes(), pixels].concat(), [header("gzip").into_bytes(), gz].concat()]
}

fn plus_nrrd(input: &[u8], scratch: &Scratch) {
    tracked_sequence(input, scratch, "sequence.seq.nrrd")
}

fn plus_config_seeds(root: &Path) -> Vec<Vec<u8>> {
    vec![read(root, "testdata/plus/PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml")]
}

fn plus_config(input: &[u8], scratch: &Scratch) {
    let p = scratch.file("device_set.xml", input);
    if let Err(e) = sonotrack_host::plus::PlusConfig::read(&p) {
        assert_names(&e, &p);
    }
}

fn plus_calibration_seeds(root: &Path) -> Vec<Vec<u8>> {
    let exported = sonotrack_calibration::plus_device_set::export_device_set(
        &true_calibration(),
        &sonotrack_calibration::plus_device_set::DeviceSetOptions::new("2026.12.20 00:00:00"),
    )
    .expect("the true calibration as a device set");
    vec![read(root, "testdata/plus/BoneUltrasound_L14_config.xml"), exported.into_bytes()]
}

/// Imports a device set's calibration as `import-plus` does: the cameras when both are there,
/// else the ImageToProbe alone.
fn plus_calibration(input: &[u8], scratch: &Scratch) {
    use sonotrack_calibration::plus_device_set::{apply_device_set, apply_image_to_probe, CoordinateDefinitions, PlusImage};
    let p = scratch.file("device_set.xml", input);
    let defs = match CoordinateDefinitions::read(&p) {
        Ok(d) => d,
        Err(e) => return assert_names(&e, &p),
    };
    let mut cal = true_calibration();
    for image in [PlusImage::Output, PlusImage::Grabber, PlusImage::GrabberClipped] {
        let both = ["left", "right"].iter().all(|c| defs.camera_to_probe(c).is_ok());
        let applied = if both {
            apply_device_set(&mut cal, &defs, image)
        } else {
            defs.image_to_probe("Image", "Probe").and_then(|plus| apply_image_to_probe(&mut cal, &plus, image))
        };
        match applied {
            Ok(_) => cal.validate("device_set.xml").expect("an applied calibration is a valid one"),
            Err(e) => assert_names(&e, &p),
        }
    }
}

fn nwire_phantom_seeds(root: &Path) -> Vec<Vec<u8>> {
    vec![
        read(root, "calibration/phantoms/sonotrack-n3.xml"),
        read(root, "testdata/plus/PlusDeviceSet_iCal_CalibrationOnly_VLCUS_FrameGrabber.xml"),
    ]
}

/// A phantom read as `--phantom FILE` reads it, then a small frame with three rows of dots
/// segmented with its settings.
fn nwire_phantom(input: &[u8], scratch: &Scratch) {
    use sonotrack_calibration::nwire::{phantom::PhantomSetup, segment::Segmenter};
    let p = scratch.file("phantom.xml", input);
    let setup = match PhantomSetup::read(&p) {
        Ok(s) => s,
        Err(e) => return assert_names(&e, &p),
    };
    let (w, h) = (96, 80);
    let frame: Vec<u8> =
        (0..w * h).map(|i| if (i % w) % 24 < 3 && (i / w) % 20 < 3 && i / w > 8 { 230 } else { ((i * 37) % 11) as u8 }).collect();
    let found = Segmenter::new(&setup).segment(&frame, w, h);
    if let Ok(pattern) = found.pattern {
        assert_eq!(pattern.wires.len(), setup.phantom.patterns.len());
    }
}

fn calibration_seeds(_: &Path) -> Vec<Vec<u8>> {
    vec![true_calibration().to_toml_string().expect("the calibration as TOML").into_bytes()]
}

fn calibration(input: &[u8], _: &Scratch) {
    let text = String::from_utf8_lossy(input);
    if let Err(e) = Calibration::from_toml_str(&text, "fuzz-calibration.toml") {
        assert_names(&e, Path::new("fuzz-calibration.toml"));
    }
}

fn edge_toml_seeds(root: &Path) -> Vec<Vec<u8>> {
    let shipped = read(root, "packaging/edge/edge.toml");
    // The shipped file with its commented-out sections switched on.
    let all = String::from_utf8_lossy(&shipped)
        .lines()
        .map(|l| l.strip_prefix("# ").filter(|r| r.starts_with('[') || r.contains(" = ")).unwrap_or(l))
        .collect::<Vec<_>>()
        .join("\n");
    vec![shipped, all.into_bytes()]
}

fn edge_toml(input: &[u8], scratch: &Scratch) {
    let p = scratch.file("edge.toml", input);
    if let Err(e) = sonotrack_edge::supervisor::EdgeConfig::load(&p) {
        assert_names(&e, &p);
    }
}

fn bench_set_seeds(root: &Path) -> Vec<Vec<u8>> {
    ["hil_tests/bench/v1.toml", "hil_tests/bench/v2.toml", "hil_tests/bench/tune.toml"].iter().map(|f| read(root, f)).collect()
}

fn bench_set(input: &[u8], scratch: &Scratch) {
    let p = scratch.file("set.toml", input);
    if let Err(e) = sonotrack_shared::bench::BenchSet::load(&p) {
        assert_names(&e, &p);
    }
}

fn npy_seeds(root: &Path) -> Vec<Vec<u8>> {
    ["models/testdata/refine_window.cam_left.npy", "models/testdata/us_encoder.us.npy"]
        .iter()
        .map(|f| {
            let mut b = read(root, f);
            // The header and the first values: the values' count is what the shape must match.
            if b.len() > 4096 {
                b.truncate(4096);
            }
            b
        })
        .collect()
}

fn npy(input: &[u8], scratch: &Scratch) {
    let p = scratch.file("vector.npy", input);
    match sonotrack_edge::refine::dataset::read_npy_f32(&p) {
        Ok((shape, values)) => assert_eq!(shape.iter().product::<usize>(), values.len()),
        Err(e) => assert_names(&e, &p),
    }
}

fn jpeg_seeds(_: &Path) -> Vec<Vec<u8>> {
    vec![small_jpeg()]
}

/// As the replay and capture nodes do: the size from the header, then the luma decoded into a
/// buffer of that size (frames past 4096x4096 are refused, as the bus's samples are).
fn jpeg(input: &[u8], _: &Scratch) {
    let Ok((w, h)) = sonotrack_edge::jpeg::dimensions(input) else { return };
    if w == 0 || h == 0 || w > 4096 || h > 4096 {
        return;
    }
    let mut out = vec![0u8; (w * h) as usize];
    let _ = sonotrack_edge::jpeg::decode_luma_into(input, w, h, &mut out);
}
