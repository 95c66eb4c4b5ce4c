//! PLUS parity on PLUS's own test data (copied into testdata/plus and testdata/igsio): the spine
//! phantom's freehand sequence reconstructed with each of PLUS's regression device sets that it
//! serves (nearest neighbour and trilinear; mean, maximum and latest; a fan, a clip rectangle,
//! stick hole filling) gives PLUS's own output volume voxel for voxel, checked by SimpleITK
//! (`hil_tests/tools/compare_volumes.py`: same size, spacing and direction, origin within 1e-3 mm,
//! every voxel the same grey level); any thread count gives the very same volume.

use std::path::{Path, PathBuf};
use std::process::Command;

fn data(name: &str) -> PathBuf {
    std::env::current_dir().unwrap().join("../testdata/plus").join(name)
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sonotrack-plus-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn reconstruct(config: &Path, sequence: &Path, out: &Path, threads: usize) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sonotrack-host"))
        .arg("reconstruct")
        .arg("--plus-config")
        .arg(config)
        .arg("--sequence")
        .arg(sequence)
        .arg("--out")
        .arg(out)
        .args(["--threads", &threads.to_string()])
        .output()
        .unwrap()
}

/// A volume against a PLUS reference through SimpleITK: `tolerance` grey levels, on at least
/// `fraction` of the voxels.
fn compare(test: &Path, reference: &Path, tolerance: f64, fraction: f64) -> Result<String, String> {
    let check = Command::new("python3")
        .arg(std::env::current_dir().unwrap().join("../hil_tests/tools/compare_volumes.py"))
        .arg(test)
        .arg(reference)
        .args(["--tolerance", &tolerance.to_string(), "--min-fraction", &fraction.to_string()])
        .output()
        .unwrap();
    let report = format!("{}{}", String::from_utf8_lossy(&check.stdout), String::from_utf8_lossy(&check.stderr));
    if check.status.success() {
        Ok(report)
    } else {
        Err(report)
    }
}

/// PLUS's regression configurations on the spine phantom's sequence, each with PLUS's own output:
/// (device set, reference volume). NN_MEAN and LN_MAXI are PLUS Toolkit's (testdata/plus); LN_MEAN
/// (a fan, a clip rectangle and stick hole filling on a trilinear mean) and NN_LATE (the same fan,
/// nearest neighbour, latest) are IGSIO's, the library PLUS runs its reconstruction in
/// (testdata/igsio).
const REFERENCES: [(&str, &str); 4] = [
    ("plus/PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml", "plus/vtkVolumeReconstructorTestNNMEANvolumeRef.mha"),
    ("plus/PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_LN_MAXI.xml", "plus/vtkVolumeReconstructorTestLNMAXIvolumeRef.mha"),
    ("igsio/Config_VolumeReconstruction_SonixRP_TRUS_D70mm_LN_MEAN.xml", "igsio/VolumeReconstructorTestLNMEANvolumeRef.mha"),
    ("igsio/Config_VolumeReconstruction_SonixRP_TRUS_D70mm_NN_LATE.xml", "igsio/VolumeReconstructorTestNNLATEvolumeRef.mha"),
];

fn testdata(name: &str) -> PathBuf {
    std::env::current_dir().unwrap().join("../testdata").join(name)
}

#[test]
fn every_plus_reference_is_matched_voxel_for_voxel_on_any_thread_count() {
    let sequence = data("SpinePhantomFreehand.igs.mha");
    for (k, (config, reference)) in REFERENCES.iter().enumerate() {
        let (one, two) = (temp(&format!("ref{k}_1.mha")), temp(&format!("ref{k}_2.mha")));
        for (out, threads) in [(&one, 1), (&two, 2)] {
            let o = reconstruct(&testdata(config), &sequence, out, threads);
            assert!(o.status.success(), "{config}: {}", String::from_utf8_lossy(&o.stderr));
            println!("{}", String::from_utf8_lossy(&o.stdout));
        }
        assert!(std::fs::read(&one).unwrap() == std::fs::read(&two).unwrap(), "{config}: 1 and 2 threads give the same bytes");
        // Every voxel the same grey level as PLUS's (the bar is 99.9 % within 2).
        match compare(&one, &testdata(reference), 0.0, 1.0) {
            Ok(report) => println!("{config}\n{report}"),
            Err(report) => panic!("{config} against {reference}:\n{report}"),
        }
    }
}

#[test]
fn the_parity_check_fails_on_a_volume_one_grey_level_off() {
    // The comparison above must be able to fail: the LN_MAXI reference with one voxel in a
    // thousand raised by a grey level is refused at tolerance 0 and passed within 2.
    let reference = testdata("plus/vtkVolumeReconstructorTestLNMAXIvolumeRef.mha");
    let mut image = sonotrack_host::metaimage::MetaImage::read(&reference).unwrap();
    for v in image.data.iter_mut().step_by(1000) {
        *v = v.saturating_add(1);
    }
    let edited = temp("lnmaxi_edited.mha");
    sonotrack_host::metaimage::MetaImage::write_volume(&edited, image.dims, image.spacing, image.offset, &image.data).unwrap();
    assert!(compare(&edited, &reference, 0.0, 1.0).is_err());
    assert!(compare(&edited, &reference, 2.0, 0.999).is_ok());
}

#[test]
fn what_cannot_be_reconstructed_is_named_before_any_work() {
    let sequence = data("SpinePhantomFreehand.igs.mha");
    let original = std::fs::read_to_string(data("PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml")).unwrap();
    let out = temp("never.mha");
    let cases = [
        (original.replace("FillHoles=\"ON\"", "FillHoles=\"ON\" FanAnglesDeg=\"-30\""), "FanAnglesDeg"),
        (original.replace("FillHoles=\"ON\"", "FillHoles=\"ON\" EnableFanAnglesAutoDetect=\"TRUE\""), "EnableFanAnglesAutoDetect"),
        (original.replace("FillHoles=\"ON\"", "FillHoles=\"ON\" PixelRejectionThreshold=\"dark\""), "PixelRejectionThreshold"),
        (original.replace("Type=\"STICK\"", "Type=\"DISTANCE_WEIGHT_INVERSE\""), "DISTANCE_WEIGHT_INVERSE"),
        (original.replace("Type=\"STICK\"", "Type=\"GAUSSIAN\""), "attribute StickLengthLimit is not supported"),
        (original.replace("Interpolation=\"NEAREST_NEIGHBOR\"", "Interpolation=\"CUBIC\""), "CUBIC"),
        (original.replace("FillHoles=\"ON\"", "FillHoles=\"ON\" SkipInterval=\"0\""), "SkipInterval"),
        (original.replace("OutputSpacing=\"0.5 0.5 0.5\"", "OutputSpacing=\"0.5 0.5\""), "OutputSpacing"),
        // A grid that needs more memory than the machine has: refused before any work, saying how much.
        (original.replace("OutputSpacing=\"0.5 0.5 0.5\"", "OutputSpacing=\"0.002 0.002 0.002\""), "GiB are available"),
        // No chain of transforms from Image to this frame.
        (original.replace("<VolumeReconstruction ", "<VolumeReconstruction ReferenceCoordinateFrame=\"Nowhere\" "), "ImageToNowhere"),
    ];
    for (k, (xml, expected)) in cases.iter().enumerate() {
        let config = temp(&format!("bad_{k}.xml"));
        std::fs::write(&config, xml).unwrap();
        let o = reconstruct(&config, &sequence, &out, 1);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(expected), "case {k}: {err}");
        assert!(!out.exists());
    }
    // A truncated sequence.
    let bytes = std::fs::read(&sequence).unwrap();
    let cut = temp("cut.igs.mha");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let o = reconstruct(&data("PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml"), &cut, &out, 1);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("cut.igs.mha") && err.contains("truncated"), "{err}");
    // Every frame's probe transform invalid, and a transform that is not rigid.
    let text = String::from_utf8_lossy(&bytes[..bytes.len().min(200_000)]).to_string();
    let header_end = text.find("ElementDataFile = LOCAL\n").unwrap() + "ElementDataFile = LOCAL\n".len();
    let header = &text[..header_end];
    for (k, (edited, expected)) in [
        (
            header.replace("ProbeToTrackerTransformStatus = OK", "ProbeToTrackerTransformStatus = INVALID"),
            "no frame has a valid ImageToReference",
        ),
        (header.replace("Seq_Frame0003_ProbeToTrackerTransform = 0.", "Seq_Frame0003_ProbeToTrackerTransform = 2."), "not rigid"),
    ]
    .into_iter()
    .enumerate()
    {
        let p = temp(&format!("edited_{k}.igs.mha"));
        let mut b = edited.into_bytes();
        b.extend_from_slice(&bytes[header_end..]);
        std::fs::write(&p, b).unwrap();
        let o = reconstruct(&data("PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml"), &p, &out, 1);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(expected), "edit {k}: {err}");
    }
}

/// The spine phantom's sequence laid out as PLUS's NRRD sequence writer does (`key:=value` frame
/// fields, image status as `Status`, gzip appended frame by frame, so several gzip members), or
/// as a `.nhdr` header beside its raw data file; its frames flipped into `orientation` (the file
/// is MFA).
fn write_seq_nrrd(header_path: &Path, invalid_frame: Option<usize>, detached: bool, orientation: &str) {
    use std::io::Write;
    let mut mha = sonotrack_host::metaimage::MetaImage::read(&data("SpinePhantomFreehand.igs.mha")).unwrap();
    let [w, h, n] = mha.dims;
    for frame in mha.data.chunks_exact_mut(w * h) {
        let copy = frame.to_vec();
        for (i, p) in frame.iter_mut().enumerate() {
            let (mut x, mut y) = (i % w, i / w);
            if orientation.starts_with('U') {
                x = w - 1 - x;
            }
            if orientation.as_bytes()[1] == b'N' {
                y = h - 1 - y;
            }
            *p = copy[y * w + x];
        }
    }
    let mut header = format!(
        "NRRD0004\n# Complete NRRD file format specification at:\n# http://teem.sourceforge.net/nrrd/format.html\n\
         dimension: 3\nencoding: {}\nendian: little\nkinds: domain domain list\nsizes: {w} {h} {n}\n\
         space dimension: 2\nspace directions: (1,0) (0,1) none\nspace origin: (0,0)\ntype: unsigned char\n",
        if detached { "raw" } else { "gz" }
    );
    if detached {
        header += "data file: pixels.raw\n";
    }
    header += &format!("ultrasound image orientation:={orientation}\nultrasound image type:=BRIGHTNESS\n");
    for (k, v) in mha.fields.iter().filter(|(k, _)| k.starts_with("Seq_Frame")) {
        let k = k.replace("_ImageStatus", "_Status");
        let v = match invalid_frame {
            Some(f) if k == format!("Seq_Frame{f:04}_Status") => "INVALID",
            _ => v.as_str(),
        };
        header += &format!("{k}:={v}\n");
    }
    let mut bytes = header.into_bytes();
    if detached {
        std::fs::write(header_path.with_file_name("pixels.raw"), &mha.data).unwrap();
    } else {
        bytes.push(b'\n');
        let frame = w * h;
        for part in [&mha.data[..10 * frame], &mha.data[10 * frame..]] {
            let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
            gz.write_all(part).unwrap();
            bytes.extend(gz.finish().unwrap());
        }
    }
    std::fs::write(header_path, bytes).unwrap();
}

#[test]
fn a_seq_nrrd_sequence_reconstructs_as_its_mha_does() {
    let config = data("PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml");
    let from_mha = temp("from_mha.mha");
    let o = reconstruct(&config, &data("SpinePhantomFreehand.igs.mha"), &from_mha, 2);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let dir = temp("nrrd");
    std::fs::create_dir_all(&dir).unwrap();
    for (k, detached) in [false, true].into_iter().enumerate() {
        let seq = dir.join(if detached { "spine.seq.nhdr" } else { "spine.seq.nrrd" });
        write_seq_nrrd(&seq, None, detached, "MF");
        let out = temp(&format!("from_nrrd_{k}.mha"));
        let o = reconstruct(&config, &seq, &out, 2);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(std::fs::read(&out).unwrap() == std::fs::read(&from_mha).unwrap(), "{}: the .mha's volume", seq.display());
    }
    // Frames stored in another orientation are brought to MF first.
    for orientation in ["UF", "MN", "UNA"] {
        let seq = dir.join(format!("{orientation}.seq.nrrd"));
        write_seq_nrrd(&seq, None, false, orientation);
        let out = temp(&format!("from_{orientation}.mha"));
        let o = reconstruct(&config, &seq, &out, 2);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(std::fs::read(&out).unwrap() == std::fs::read(&from_mha).unwrap(), "{orientation}: the MF volume");
    }
    let seq = dir.join("XY.seq.nrrd");
    write_seq_nrrd(&seq, None, false, "MF");
    let text = String::from_utf8_lossy(&std::fs::read(&seq).unwrap()).replace("orientation:=MF", "orientation:=FM").into_bytes();
    let header_end = text.windows(2).position(|w| w == b"\n\n").unwrap();
    let mut edited = text[..header_end].to_vec();
    edited.extend_from_slice(&std::fs::read(&seq).unwrap()[header_end..]);
    std::fs::write(&seq, edited).unwrap();
    let err = String::from_utf8_lossy(&reconstruct(&config, &seq, &temp("never.mha"), 1).stderr).to_string();
    assert!(err.contains("XY.seq.nrrd") && err.contains("UltrasoundImageOrientation \"FM\""), "{err}");
    // A frame whose image status is not OK is left out and counted.
    let seq = dir.join("invalid.seq.nrrd");
    write_seq_nrrd(&seq, Some(4), false, "MF");
    let o = reconstruct(&config, &seq, &temp("invalid.mha"), 2);
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && said.contains("20 frames (1 left out"), "{said}");
    // A truncated file, and frames that are not the last axis: errors naming the file and field.
    let bytes = std::fs::read(dir.join("spine.seq.nrrd")).unwrap();
    let cut = dir.join("cut.seq.nrrd");
    std::fs::write(&cut, &bytes[..bytes.len() - 100_000]).unwrap();
    let o = reconstruct(&config, &cut, &temp("never.mha"), 1);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("cut.seq.nrrd") && err.contains("truncated"), "{err}");
    let text = String::from_utf8_lossy(&bytes).replace("kinds: domain domain list", "kinds: list domain domain");
    let bad = dir.join("bad.seq.nrrd");
    std::fs::write(&bad, text.as_bytes()).unwrap();
    let err = String::from_utf8_lossy(&reconstruct(&config, &bad, &temp("never.mha"), 1).stderr).to_string();
    assert!(err.contains("bad.seq.nrrd") && err.contains("kinds"), "{err}");
}

#[test]
fn skip_interval_pastes_every_nth_frame_on_the_grid_of_all() {
    let original = std::fs::read_to_string(data("PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml")).unwrap();
    let config = temp("skip3.xml");
    std::fs::write(&config, original.replace("FillHoles=\"ON\"", "FillHoles=\"OFF\" SkipInterval=\"3\"")).unwrap();
    let out = temp("skip3.mha");
    let o = reconstruct(&config, &data("SpinePhantomFreehand.igs.mha"), &out, 2);
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Frames 0, 3, ..., 18 of 21, on PLUS's grid of all of them.
    assert!(said.contains(": 7 frames (0 left out") && said.contains("147x106x105 voxels"), "{said}");
    let all = temp("skip1.xml");
    std::fs::write(&all, original.replace("FillHoles=\"ON\"", "FillHoles=\"OFF\"")).unwrap();
    let o = reconstruct(&all, &data("SpinePhantomFreehand.igs.mha"), &temp("skip1.mha"), 2);
    let reached = |s: &str| -> usize { s.split(" voxels reached").next().unwrap().rsplit(' ').next().unwrap().parse().unwrap() };
    let every = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(reached(&said) < reached(&every) * 3 / 4, "{said} against {every}");
}
