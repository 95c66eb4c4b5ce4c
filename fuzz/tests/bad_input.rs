//! Each input that once crashed, hung or misled a decoder, as the hardening issue found them:
//! each is now a typed error naming the file, field or peer and what was expected.

use std::path::{Path, PathBuf};

use sonotrack_shared::calibration::Calibration;
use sonotrack_shared::igtl;
use sonotrack_shared::session::msgs::{Header, Image, RosMessage};
use sonotrack_shared::session::{topics, Session, SessionWriter};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sonotrack-bad-input-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn zlib(data: &[u8]) -> Vec<u8> {
    use std::io::Write;
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    z.write_all(data).unwrap();
    z.finish().unwrap()
}

fn mha(path: &Path, fields: &str, data: &[u8]) {
    std::fs::write(
        path,
        [format!("ObjectType = Image\nNDims = 3\n{fields}ElementType = MET_UCHAR\nElementDataFile = LOCAL\n").into_bytes(), data.to_vec()]
            .concat(),
    )
    .unwrap();
}

#[test]
fn a_metaimage_claiming_more_voxels_than_it_holds_is_refused_before_any_allocation() {
    let d = dir("mha");
    let read = |name: &str| sonotrack_host::metaimage::MetaImage::read(&d.join(name)).unwrap_err().to_string();
    // The 400-byte file: DimSize of 10^13 voxels, compressed.
    mha(&d.join("huge.mha"), "DimSize = 100000 100000 1000\nCompressedData = True\n", &zlib(&[7u8; 300]));
    let e = read("huge.mha");
    assert!(e.contains("huge.mha") && e.contains("DimSize") && e.contains("voxels"), "{e}");
    // A product that wraps to 0 in 64 bits.
    mha(&d.join("wraps.mha"), "DimSize = 4294967296 4294967296 1\n", &[]);
    let e = read("wraps.mha");
    assert!(e.contains("wraps.mha") && e.contains("DimSize"), "{e}");
    // A data file that is a device: refused, not read forever.
    std::fs::write(
        d.join("zero.mhd"),
        "ObjectType = Image\nNDims = 3\nDimSize = 4 4 4\nElementType = MET_UCHAR\nElementDataFile = /dev/zero\n",
    )
    .unwrap();
    let e = read("zero.mhd");
    assert!(e.contains("zero.mhd") && e.contains("ElementDataFile") && e.contains("not a regular file"), "{e}");
    // A data file that is missing: the header's file and field are named.
    std::fs::write(
        d.join("gone.mhd"),
        "ObjectType = Image\nNDims = 3\nDimSize = 4 4 4\nElementType = MET_UCHAR\nElementDataFile = gone.raw\n",
    )
    .unwrap();
    let e = read("gone.mhd");
    assert!(e.contains("gone.mhd") && e.contains("ElementDataFile") && e.contains("gone.raw"), "{e}");
    // The same through `reconstruct`: an error, not an abort.
    let seq = d.join("huge.igs.mha");
    std::fs::copy(d.join("huge.mha"), &seq).unwrap();
    let e = match sonotrack_host::plus::TrackedSequence::read(&seq) {
        Ok(_) => panic!("huge.igs.mha was read"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("huge.igs.mha") && e.contains("DimSize"), "{e}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_metaimage_origin_is_taken_without_an_offset() {
    let d = dir("origin");
    for key in ["Offset", "Origin", "Position"] {
        let p = d.join(format!("{key}.mha"));
        mha(&p, &format!("DimSize = 2 2 1\n{key} = 1.5 -2 3\n"), &[1, 2, 3, 4]);
        assert_eq!(sonotrack_host::metaimage::MetaImage::read(&p).unwrap().offset, [1.5, -2.0, 3.0], "{key}");
    }
    let p = d.join("nan.mha");
    mha(&p, "DimSize = 2 2 1\nOrigin = nan 0 0\n", &[1, 2, 3, 4]);
    let e = sonotrack_host::metaimage::MetaImage::read(&p).unwrap_err().to_string();
    assert!(e.contains("nan.mha") && e.contains("Origin") && e.contains("finite"), "{e}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_nrrd_sequence_of_empty_frames_is_refused() {
    let d = dir("nrrd");
    let p = d.join("empty.seq.nrrd");
    std::fs::write(&p, "NRRD0004\ntype: unsigned char\ndimension: 3\nsizes: 0 6 2\nkinds: domain domain list\nencoding: raw\n\n").unwrap();
    let e = match sonotrack_host::plus::TrackedSequence::read(&p) {
        Ok(_) => panic!("empty.seq.nrrd was read"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("empty.seq.nrrd") && e.contains("sizes"), "{e}");
    std::fs::remove_dir_all(&d).ok();
}

/// An OpenIGTLink header of `kind` claiming `size` bytes of body (version 2).
fn igtl_header(kind: &str, size: u64) -> [u8; igtl::HEADER_SIZE] {
    let mut h = [0u8; igtl::HEADER_SIZE];
    h[..2].copy_from_slice(&2u16.to_be_bytes());
    h[2..2 + kind.len()].copy_from_slice(kind.as_bytes());
    h[42..50].copy_from_slice(&size.to_be_bytes());
    h
}

#[test]
fn an_openigtlink_peer_cannot_make_the_client_allocate_what_it_claims_or_place_nan() {
    let e = igtl::checked_body_size(&igtl_header("IMAGE", 1 << 40)).unwrap_err().to_string();
    assert!(e.contains("1099511627776") && e.contains("body"), "{e}");
    assert_eq!(igtl::checked_body_size(&igtl_header("IMAGE", 1000)), Ok(1000));
    // An IMAGE whose matrix holds NaN, or a coordinate of 10^30 mm.
    let pixels = vec![9u8; 4 * 3];
    let frame = igtl::ImageFrame { width: 4, height: 3, pixels: &pixels, spacing_mm: [0.5, 0.5] };
    let message = igtl::image("Image", 1, 1, &frame, &nalgebra::Isometry3::identity());
    let header: [u8; igtl::HEADER_SIZE] = message[..igtl::HEADER_SIZE].try_into().unwrap();
    let body = &message[igtl::HEADER_SIZE..];
    assert!(igtl::parse_image(&header, body).is_ok());
    // The image header's matrix: 12 f32 after the 12-byte extended header and 12 bytes of sizes.
    for (value, expected) in [(f32::NAN, "NaN"), (1e30, "1000000015047466200000000000000")] {
        let mut bad = body.to_vec();
        bad[12 + 12 + 36..12 + 12 + 40].copy_from_slice(&value.to_be_bytes());
        let e = igtl::parse_image(&header, &bad).unwrap_err().to_string();
        assert!(e.contains("IMAGE matrix") && e.contains(expected), "{e}");
    }
}

#[test]
fn a_us_image_whose_rows_are_shorter_than_its_width_is_an_error_naming_the_field() {
    let mut image = Image::mono8(Header::new(1, "us_image"), 16, 8, vec![0; 128]);
    (image.step, image.data) = (8, vec![0; 64]);
    let e = Image::decode(&image.encode()).unwrap_err().to_string();
    assert!(e.contains("step"), "{e}");
    // In a session: the error names the file, the topic and the message.
    let d = dir("step");
    let p = d.join("short_rows.mcap");
    let mut w = SessionWriter::create(&p).unwrap();
    w.write_encoded::<Image>(topics::US_IMAGE, &image.encode(), 5, 5, None).unwrap();
    w.finish().unwrap();
    let e = Session::open(&p).unwrap().decode::<Image>(topics::US_IMAGE).unwrap_err().to_string();
    assert!(e.contains("short_rows.mcap") && e.contains(topics::US_IMAGE) && e.contains("step"), "{e}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn crop_values_that_would_wrap_are_refused() {
    let mut cal = sonotrack_hil_tests::rig::true_calibration(&Default::default());
    cal.ultrasound.crop.x = u32::MAX;
    cal.ultrasound.crop.width = 2;
    let e = Calibration::from_toml_str(&cal.to_toml_string().unwrap(), "wrapping.toml").unwrap_err().to_string();
    assert!(e.contains("wrapping.toml") && e.contains("ultrasound.crop"), "{e}");
    let mut cal = sonotrack_hil_tests::rig::true_calibration(&Default::default());
    cal.cameras.get_mut("left").unwrap().line_time_ns = i64::MAX / 2;
    let e = Calibration::from_toml_str(&cal.to_toml_string().unwrap(), "readout.toml").unwrap_err().to_string();
    assert!(e.contains("readout.toml") && e.contains("line_time_ns"), "{e}");
}

#[test]
fn an_npy_shape_that_overflows_is_refused() {
    let d = dir("npy");
    let p = d.join("huge.npy");
    let header = "{'descr': '<f4', 'fortran_order': False, 'shape': (4611686018427387904, 4), }";
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend((header.len() as u16).to_le_bytes());
    bytes.extend(header.as_bytes());
    std::fs::write(&p, bytes).unwrap();
    let e = sonotrack_edge::refine::dataset::read_npy_f32(&p).unwrap_err();
    assert!(e.contains("huge.npy") && e.contains("shape"), "{e}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_session_chunk_that_claims_what_it_does_not_hold_is_refused_without_reserving_it() {
    // A whole session, its first chunk's `uncompressed_size` then set to 2^62.
    let d = dir("chunk");
    let p = d.join("whole.mcap");
    let mut w = SessionWriter::create(&p).unwrap();
    let image = Image::mono8(Header::new(1, "us_image"), 16, 8, vec![3; 128]);
    w.write(topics::US_IMAGE, &image, 1, 1, None).unwrap();
    w.finish().unwrap();
    let mut bytes = std::fs::read(&p).unwrap();
    let chunk = (8..bytes.len()).find(|&i| bytes[i] == 0x06 && bytes[i + 1..i + 9].iter().rev().take(4).all(|&b| b == 0)).unwrap();
    bytes[chunk + 9 + 16..chunk + 9 + 24].copy_from_slice(&(1u64 << 62).to_le_bytes());
    let report = Session::read_recovering(&bytes, "claims.mcap");
    let e = report.damage.expect("refused").to_string();
    assert!(e.contains("claims.mcap") && e.contains("chunk") && e.contains("4611686018427387904"), "{e}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn the_edge_refuses_a_frame_rate_of_zero() {
    // The edge's binary beside this test's (both in the target folder).
    let exe = std::env::current_exe().unwrap();
    let bin = exe.parent().and_then(Path::parent).map(|d| d.join("sonotrack-edge")).unwrap();
    if !bin.exists() {
        panic!("{} not built: run the workspace's tests (cargo test --workspace)", bin.display());
    }
    for fps in ["0", "-30", "nan", "inf"] {
        let out =
            std::process::Command::new(&bin).args(["process", "x.mcap", "--out", "y.mcap", &format!("--us-fps={fps}")]).output().unwrap();
        let e = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{fps}: {e}");
        assert!(e.contains("--us-fps") && e.contains("frame"), "{fps}: {e}");
    }
}
