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
        // Every voxel the same grey level as PLUS's (the issue's bar is 99.9 % within 2).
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
        (original.replace("FillHoles=\"ON\"", "FillHoles=\"ON\" EnableFanAnglesAutoDetect=\"maybe\""), "EnableFanAnglesAutoDetect"),
        (original.replace("Type=\"STICK\"", "Type=\"DISTANCE_WEIGHT_INVERSE_ACCUMULATION\""), "DISTANCE_WEIGHT_INVERSE_ACCUMULATION"),
        (original.replace("Type=\"STICK\"", "Type=\"NEAREST_NEIGHBOR\""), "attribute StickLengthLimit is not supported"),
        (original.replace("CompoundingMode=\"MEAN\"", "CompoundingMode=\"IMPORTANCE_MASK\""), "needs ImportanceMaskFilename"),
        (
            original.replace("CompoundingMode=\"MEAN\"", "CompoundingMode=\"IMPORTANCE_MASK\" ImportanceMaskFilename=\"no_such_mask.png\""),
            "no_such_mask.png",
        ),
        (original.replace("FillHoles=\"ON\"", "FillHoles=\"ON\" OutputExtent=\"0 10 0 10 5 1\""), "OutputExtent"),
        (original.replace("FillHoles=\"ON\"", "FillHoles=\"ON\" RecomputeOutputSpacing=\"yes\""), "RecomputeOutputSpacing"),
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

/// Reconstructs the spine sequence with `config`'s text, returns the volume read back and what
/// the command printed.
fn run_config(name: &str, xml: &str) -> (sonotrack_host::metaimage::MetaImage, String) {
    let config = temp(&format!("{name}.xml"));
    std::fs::write(&config, xml).unwrap();
    let out = temp(&format!("{name}.mha"));
    let o = reconstruct(&config, &data("SpinePhantomFreehand.igs.mha"), &out, 2);
    assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
    (sonotrack_host::metaimage::MetaImage::read(&out).unwrap(), String::from_utf8_lossy(&o.stdout).to_string())
}

#[test]
fn deprecated_and_grid_attributes_behave_as_in_plus() {
    let lnmaxi = std::fs::read_to_string(data("PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_LN_MAXI.xml")).unwrap();
    let (reference, _) = run_config("maxi", &lnmaxi);
    // Calculation="MAXIMUM" without a CompoundingMode is MAXIMUM; Compounding="OFF" is LATEST.
    let (calculation, _) = run_config("calculation", &lnmaxi.replace("CompoundingMode=\"MAXIMUM\"", "Calculation=\"MAXIMUM\""));
    assert!(calculation.data == reference.data);
    let (latest, _) = run_config("latest", &lnmaxi.replace("CompoundingMode=\"MAXIMUM\"", "CompoundingMode=\"LATEST\""));
    let (off, _) = run_config("off", &lnmaxi.replace("CompoundingMode=\"MAXIMUM\"", "Compounding=\"OFF\""));
    assert!(off.data == latest.data && latest.data != reference.data);
    // OutputOrigin and OutputExtent do not move PLUS's offline grid; FanAngles turns no fan on.
    let (fixed, _) = run_config(
        "origin",
        &lnmaxi.replace("FillHoles=\"OFF\"", "FillHoles=\"OFF\" OutputOrigin=\"1 2 3\" OutputExtent=\"0 9 0 9 0 9\" FanAngles=\"-20 20\""),
    );
    assert!(fixed.data == reference.data && fixed.offset == reference.offset && fixed.dims == reference.dims);
    // RecomputeOutputSpacing stretches z so that whole voxels span the frames.
    let (stretched, said) =
        run_config("recompute", &lnmaxi.replace("FillHoles=\"OFF\"", "FillHoles=\"OFF\" RecomputeOutputSpacing=\"TRUE\""));
    let range = (reference.dims[2] - 1) as f64 * 0.5;
    assert!(stretched.spacing[2] > 0.5 && stretched.spacing[2] < 0.5 + 0.5 / range, "{said}");
    let span = (stretched.dims[2] - 1) as f64 * stretched.spacing[2];
    assert!((span - range).abs() < 0.5 && stretched.dims[..2] == reference.dims[..2], "{said}");
}

#[test]
fn a_fan_found_in_each_frame_cuts_what_the_configured_fan_would_not() {
    let lnmean = std::fs::read_to_string(testdata("igsio/Config_VolumeReconstruction_SonixRP_TRUS_D70mm_LN_MEAN.xml")).unwrap();
    let no_fill = lnmean.replace("FillHoles=\"ON\"", "FillHoles=\"OFF\"");
    let (fixed, _) = run_config("fan_fixed", &no_fill);
    // A threshold no pixel reaches: every frame is empty and none is pasted (PLUS skips them).
    let (none, said) = run_config(
        "fan_dark",
        &no_fill.replace(
            "FillHoles=\"OFF\"",
            "FillHoles=\"OFF\" EnableFanAnglesAutoDetect=\"TRUE\" FanAnglesAutoDetectBrightnessThreshold=\"256\"",
        ),
    );
    assert!(none.data.iter().all(|&v| v == 0) && said.contains(": 0 frames"), "{said}");
    // Found from the images: a sector within the configured one, so fewer voxels, all of them
    // inside the fixed fan's volume.
    let (found, said) =
        run_config("fan_found", &no_fill.replace("FillHoles=\"OFF\"", "FillHoles=\"OFF\" EnableFanAnglesAutoDetect=\"TRUE\""));
    let count = |m: &sonotrack_host::metaimage::MetaImage| m.data.iter().filter(|&&v| v > 0).count();
    assert!(count(&found) > count(&fixed) / 4 && count(&found) <= count(&fixed), "{said}: {} of {}", count(&found), count(&fixed));
    // (A voxel's mean over fewer pixels can be bright where the fixed fan's darker pixels
    // brought it to 0, so a few may differ.)
    let outside = found.data.iter().zip(&fixed.data).filter(|(a, b)| **a > 0 && **b == 0).count();
    assert!(outside * 100 < count(&found), "{outside} voxels outside the fixed fan's volume");
}

#[test]
fn hole_filling_kernels_and_the_importance_mask_are_taken_from_the_device_set() {
    let nnmean = std::fs::read_to_string(data("PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml")).unwrap();
    let unfilled = nnmean.replace("FillHoles=\"ON\"", "FillHoles=\"OFF\"");
    let (holes, _) = run_config("unfilled", &unfilled);
    let element = |e: &str| {
        let start = nnmean.find("<HoleFillingElement").unwrap();
        let end = start + nnmean[start..].find("/>").unwrap() + 2;
        format!("{}{e}{}", &nnmean[..start], &nnmean[end..])
    };
    for kernel in [
        r#"<HoleFillingElement Type="NEAREST_NEIGHBOR" Size="3" MinimumKnownVoxelsRatio="0.1" />"#,
        r#"<HoleFillingElement Type="DISTANCE_WEIGHT_INVERSE" Size="5" MinimumKnownVoxelsRatio="0.2" />"#,
        r#"<HoleFillingElement Type="GAUSSIAN_ACCUMULATION" Size="5" Stdev="1.0" MinimumKnownVoxelsRatio="0.2" />"#,
    ] {
        let (filled, said) = run_config("kernel", &element(kernel));
        let filled_count: usize = said.split(" holes filled").next().unwrap().rsplit(' ').next().unwrap().parse().unwrap();
        assert!(filled_count > 10_000, "{kernel}: {said}");
        // Reached voxels keep their value; only holes change.
        assert!(holes.data.iter().zip(&filled.data).all(|(h, f)| *h == 0 || h == f), "{kernel}");
    }
    // An importance mask of 255 everywhere gives the plain mean (equal weights); one that is 0
    // on the left half of the frames leaves those pixels out.
    let mask = |name: &str, left: u8| {
        let path = temp(name);
        let (w, h) = (820usize, 616usize);
        let pixels: Vec<u8> = (0..w * h).map(|i| if i % w < w / 2 { left } else { 255 }).collect();
        let mut encoder = png::Encoder::new(std::fs::File::create(&path).unwrap(), w as u32, h as u32);
        encoder.set_color(png::ColorType::Grayscale);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.write_header().unwrap().write_image_data(&pixels).unwrap();
        path
    };
    let full = mask("full.png", 255);
    let half = mask("half.png", 0);
    let with_mask = |p: &Path| {
        unfilled
            .replace("CompoundingMode=\"MEAN\"", &format!("CompoundingMode=\"IMPORTANCE_MASK\" ImportanceMaskFilename=\"{}\"", p.display()))
    };
    let (weighted, _) = run_config("mask_full", &with_mask(&full));
    assert!(weighted.data == holes.data, "a uniform mask is the mean");
    let (halved, _) = run_config("mask_half", &with_mask(&half));
    let count = |m: &sonotrack_host::metaimage::MetaImage| m.data.iter().filter(|&&v| v > 0).count();
    assert!(count(&halved) < count(&holes) * 3 / 4 && count(&halved) > count(&holes) / 5, "{} of {}", count(&halved), count(&holes));
    // Trilinear (PLUS's arithmetic) with the half mask: fewer voxels than without it.
    let lnmaxi = std::fs::read_to_string(data("PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_LN_MAXI.xml")).unwrap();
    let linear = |compounding: &str| lnmaxi.replace("CompoundingMode=\"MAXIMUM\"", compounding);
    let (mean, _) = run_config("ln_mean", &linear("CompoundingMode=\"MEAN\""));
    let (masked, _) =
        run_config("ln_mask", &linear(&format!("CompoundingMode=\"IMPORTANCE_MASK\" ImportanceMaskFilename=\"{}\"", half.display())));
    assert!(count(&masked) < count(&mean) * 3 / 4 && count(&masked) > count(&mean) / 5);
    // A mask of another size is named.
    let small = temp("small.png");
    let mut encoder = png::Encoder::new(std::fs::File::create(&small).unwrap(), 10, 10);
    encoder.set_color(png::ColorType::Grayscale);
    encoder.write_header().unwrap().write_image_data(&[0u8; 100]).unwrap();
    let config = temp("small_mask.xml");
    std::fs::write(&config, with_mask(&small)).unwrap();
    let o = reconstruct(&config, &data("SpinePhantomFreehand.igs.mha"), &temp("never.mha"), 1);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("small.png") && err.contains("10x10"), "{err}");
    // Garbage, a cut PNG and an RGB one are named too.
    let whole = std::fs::read(&full).unwrap();
    let mut rgb_png = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut rgb_png, 820, 616);
        encoder.set_color(png::ColorType::Rgb);
        encoder.write_header().unwrap().write_image_data(&vec![0u8; 820 * 616 * 3]).unwrap();
    }
    for (name, bytes, expected) in [
        ("garbage.png", b"not a png at all".to_vec(), "not a PNG"),
        ("cut.png", whole[..whole.len() / 2].to_vec(), "cut.png"),
        ("rgb.png", rgb_png, "expected 8-bit grey"),
    ] {
        let path = temp(name);
        std::fs::write(&path, bytes).unwrap();
        std::fs::write(&config, with_mask(&path)).unwrap();
        let o = reconstruct(&config, &data("SpinePhantomFreehand.igs.mha"), &temp("never.mha"), 1);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(name) && err.contains(expected), "{name}: {err}");
    }
}

#[test]
fn partial_and_none_optimizations_compute_in_doubles_as_plus_does() {
    // PLUS's PARTIAL is the FULL paste in doubles: on LN_MAXI it leaves 0.94 % of the voxels
    // otherwise than FULL's fixed point (and, in trilinear MEAN with a fan and sticks, 5.7 %).
    let lnmaxi = std::fs::read_to_string(data("PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_LN_MAXI.xml")).unwrap();
    let (full, _) = run_config("full", &lnmaxi);
    let (partial, _) = run_config("partial", &lnmaxi.replace("Optimization=\"FULL\"", "Optimization=\"PARTIAL\""));
    let same = |a: &sonotrack_host::metaimage::MetaImage, b: &sonotrack_host::metaimage::MetaImage| {
        a.data.iter().zip(&b.data).filter(|(x, y)| x == y).count() as f64 / a.data.len() as f64
    };
    let s = same(&full, &partial);
    assert!((0.985..0.996).contains(&s), "PARTIAL against FULL: {s}");
    // And PARTIAL's voxels are, byte for byte, those of a C++ re-implementation of PLUS's double
    // path written from PLUS's source apart from ours (its volumes' FNV-1a hashes): LN_MAXI, and
    // LN_MEAN with its clip, fan and sticks.
    let fnv = |b: &[u8]| b.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &x| (h ^ x as u64).wrapping_mul(0x0000_0100_0000_01b3));
    assert_eq!((partial.data.len(), fnv(&partial.data)), (1_636_110, 0x6ec1_b045_a815_5a2c), "LN_MAXI, PARTIAL");
    let lnmean_partial = std::fs::read_to_string(testdata("igsio/Config_VolumeReconstruction_SonixRP_TRUS_D70mm_LN_MEAN.xml"))
        .unwrap()
        .replace("Optimization=\"FULL\"", "Optimization=\"PARTIAL\"");
    let (mean_partial, _) = run_config("mean_partial", &lnmean_partial);
    assert_eq!((mean_partial.data.len(), fnv(&mean_partial.data)), (729_120, 0x7527_5386_169b_6f19), "LN_MEAN, PARTIAL");
    // NONE without a fan: a matrix product per pixel, the same doubles to the last bits.
    let (none, _) = run_config("none", &lnmaxi.replace("Optimization=\"FULL\"", "Optimization=\"none\""));
    assert!(same(&none, &partial) > 0.9999, "NONE against PARTIAL: {}", same(&none, &partial));
    // With a fan NONE tests each pixel and keeps the sector's edge pixels that the others erode.
    let lnmean = std::fs::read_to_string(testdata("igsio/Config_VolumeReconstruction_SonixRP_TRUS_D70mm_LN_MEAN.xml")).unwrap();
    let no_fill = lnmean.replace("FillHoles=\"ON\"", "FillHoles=\"OFF\"");
    let (eroded, _) = run_config("fan_partial", &no_fill.replace("Optimization=\"FULL\"", "Optimization=\"PARTIAL\""));
    let (whole, _) = run_config("fan_none", &no_fill.replace("Optimization=\"FULL\"", "Optimization=\"NONE\""));
    let count = |m: &sonotrack_host::metaimage::MetaImage| m.data.iter().filter(|&&v| v > 0).count();
    assert!(count(&whole) > count(&eroded) && count(&whole) < count(&eroded) * 11 / 10, "{} against {}", count(&whole), count(&eroded));
}

#[test]
fn a_float_sequence_gives_a_float_volume_as_plus_makes_one() {
    // The spine sequence with its pixels as MET_FLOAT (whole grey levels still).
    let mha = sonotrack_host::metaimage::MetaImage::read(&data("SpinePhantomFreehand.igs.mha")).unwrap();
    let mut header = String::new();
    for (k, v) in &mha.fields {
        match k.as_str() {
            "ElementType" => header += "ElementType = MET_FLOAT\n",
            "CompressedData" => header += "CompressedData = False\n",
            "CompressedDataSize" => {}
            _ => header += &format!("{k} = {v}\n"),
        }
    }
    header += "ElementDataFile = LOCAL\n";
    let mut bytes = header.into_bytes();
    bytes.extend(mha.data.iter().flat_map(|&p| (p as f32).to_le_bytes()));
    let sequence = temp("SpineFloat.igs.mha");
    std::fs::write(&sequence, bytes).unwrap();
    // MAXIMUM takes whole pixels: PLUS's LN_MAXI volume, every voxel, now in float.
    let out = temp("float_maxi.mha");
    let o = reconstruct(&data("PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_LN_MAXI.xml"), &sequence, &out, 2);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let written = sonotrack_host::metaimage::MetaImage::read(&out).unwrap();
    assert_eq!(written.field("ElementType"), Some("MET_FLOAT"));
    match compare(&out, &testdata("plus/vtkVolumeReconstructorTestLNMAXIvolumeRef.mha"), 0.0, 1.0) {
        Ok(report) => println!("{report}"),
        Err(report) => panic!("float LN_MAXI:\n{report}"),
    }
    // A mean is not rounded to grey levels: near the 8-bit one, with fractions (PLUS rounds the
    // 8-bit mean at every pixel, and a voxel many small weights reach drifts by several levels:
    // 90.5 % of LN_MEAN's voxels within 2 here).
    let lnmean = testdata("igsio/Config_VolumeReconstruction_SonixRP_TRUS_D70mm_LN_MEAN.xml");
    let out = temp("float_mean.mha");
    let o = reconstruct(&lnmean, &sequence, &out, 1);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let floats = sonotrack_host::metaimage::MetaImage::read(&out).unwrap().float_pixels().unwrap();
    assert!(floats.iter().any(|v| v.fract() != 0.0));
    assert!(compare(&out, &testdata("igsio/VolumeReconstructorTestLNMEANvolumeRef.mha"), 2.0, 0.85).is_ok());
    // A float grid larger than the memory is refused before any work, saying how much.
    let huge = temp("float_huge.xml");
    let maxi = std::fs::read_to_string(data("PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_LN_MAXI.xml")).unwrap();
    std::fs::write(&huge, maxi.replace("OutputSpacing=\"0.5 0.5 0.5\"", "OutputSpacing=\"0.002 0.002 0.002\"")).unwrap();
    let o = reconstruct(&huge, &sequence, &temp("never_float.mha"), 1);
    assert!(
        !o.status.success() && String::from_utf8_lossy(&o.stderr).contains("GiB are available"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // NRRD is 8-bit here: a float volume asked as .nrrd is named.
    let o = reconstruct(&lnmean, &sequence, &temp("float.nrrd"), 1);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("float volume is written as .mha"));
}
