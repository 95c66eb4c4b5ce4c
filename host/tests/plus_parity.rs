//! PLUS parity on PLUS's own test data (../shared/data/plus): the spine phantom's freehand
//! sequence reconstructed with PLUS's NN_MEAN device set matches PLUS's own output volume, checked
//! by SimpleITK (`compare_volumes.py`: same size and spacing, origin within 1e-3 mm, at least
//! 99.9 % of voxels within 2 grey levels); any thread count gives the very same volume.

use std::path::{Path, PathBuf};
use std::process::Command;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/plus").join(name)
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

#[test]
fn nn_mean_matches_plus_and_is_the_same_for_any_thread_count() {
    let config = data("PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml");
    let sequence = data("SpinePhantomFreehand.igs.mha");
    let (one, two) = (temp("nn_mean_1.mha"), temp("nn_mean_2.mha"));
    for (out, threads) in [(&one, 1), (&two, 2)] {
        let o = reconstruct(&config, &sequence, out, threads);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        println!("{}", String::from_utf8_lossy(&o.stdout));
    }
    assert!(std::fs::read(&one).unwrap() == std::fs::read(&two).unwrap(), "1 and 2 threads give the same bytes");
    let check = Command::new("python3")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/tools/compare_volumes.py"))
        .arg(&one)
        .arg(data("vtkVolumeReconstructorTestNNMEANvolumeRef.mha"))
        .output()
        .unwrap();
    let report = String::from_utf8_lossy(&check.stdout);
    println!("{report}");
    assert!(check.status.success(), "{report}{}", String::from_utf8_lossy(&check.stderr));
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
