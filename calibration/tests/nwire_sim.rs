//! The N-wire chain against the truth: a holder built to tolerance scans sonotrack's own N-wire
//! phantom (`calibration/phantoms/sonotrack-n3.xml`, rendered in B-mode by the simulator) in the
//! realistic profile, its registration to the tracker off by what a stylus leaves; `sonotrack-calib
//! nwire-segment` and `image-to-probe --nwire` run as a user runs them, and the estimate is judged
//! by `accuracy` against the holder's true image plane (goal: point error <= 0.5 mm mean).

use std::path::Path;
use std::process::Command;

use nalgebra::Point3;
use sonotrack_calibration::accuracy::compare;
use sonotrack_calibration::nwire::phantom::PhantomSetup;
use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::realism::Realism;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::{simulate, TRUE_CALIBRATION_ATTACHMENT};
use sonotrack_hil_tests::sweeps::NWIRE_PHANTOM_WIRES;
use sonotrack_shared::calibration::Calibration;
use sonotrack_shared::session::Session;

fn run(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_sonotrack-calib")).args(args).output().unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "sonotrack-calib {}: {text}", args.join(" "));
    text
}

#[test]
fn the_simulator_renders_the_phantom_the_definition_describes() {
    let setup = PhantomSetup::named_or_file("sonotrack-n3").unwrap();
    let wires: Vec<_> = setup.phantom.patterns.iter().flat_map(|n| n.wires.iter()).collect();
    assert_eq!(wires.len(), NWIRE_PHANTOM_WIRES.len());
    for (w, [front, back]) in wires.iter().zip(NWIRE_PHANTOM_WIRES) {
        assert_eq!((w.front, w.back), (Point3::from(front), Point3::from(back)), "{}", w.name);
    }
}

#[test]
fn an_nwire_scan_calibrates_a_holder_built_to_tolerance() {
    let dir = std::env::temp_dir().join(format!("sonotrack-nwire-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scan = dir.join("nwire_scan.mcap");
    let mut cfg = SimConfig::new(Pattern::NwireScan, 4301, 14.0).with_realism(Realism::realistic());
    cfg.holder_seed = Some(43);
    simulate(&cfg, &scan, None).unwrap();
    let session = Session::open(&scan).unwrap();
    let text = String::from_utf8(session.attachment(TRUE_CALIBRATION_ATTACHMENT).unwrap().data.clone()).unwrap();
    let truth = Calibration::from_toml_str(&text, TRUE_CALIBRATION_ATTACHMENT).unwrap();
    let design = session.calibration().unwrap();

    let out = dir.join("out");
    let s = scan.to_str().unwrap();
    let segmented = run(&["nwire-segment", s, "--phantom", "sonotrack-n3", "--out-dir", out.to_str().unwrap()]);
    println!("{segmented}");
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("nwire_segmentation.json")).unwrap()).unwrap();
    let frames = json["frames"].as_array().unwrap();
    let found = frames.iter().filter(|f| f["found"] == true).count();
    println!("pattern in {found} of {} frames", frames.len());
    // The probe moves between views a third of the time, when the dots smear or leave the image.
    assert!(found * 10 >= frames.len() * 6, "{found} of {}", frames.len());
    assert!(out.join("nwire_frame.png").exists());

    let estimate = dir.join("calibration.toml");
    let calibrated = run(&["image-to-probe", "--nwire", "sonotrack-n3", "--session", s, "--write", estimate.to_str().unwrap()]);
    println!("{calibrated}");
    let est = Calibration::load(&estimate).unwrap();
    let a = compare(&est, &truth);
    let before = compare(&design, &truth);
    println!(
        "image to probe from the N-wire scan: point error mean {:.3} mm, max {:.3} mm (the design's: {:.3} / {:.3})",
        a.image_plane_mean_mm, a.image_plane_max_mm, before.image_plane_mean_mm, before.image_plane_max_mm
    );
    // Measured 0.286 mm on this seed; the goal is 0.5 mm, and the design is 1.9 mm off.
    assert!(a.image_plane_mean_mm <= 0.45, "{a:?}");
    assert!(before.image_plane_mean_mm > 1.0, "{before:?}");

    // The bead method, given the wires, refuses them rather than calibrating on them.
    let bead = Command::new(env!("CARGO_BIN_EXE_sonotrack-calib")).args(["image-to-probe", "--session", s]).output().unwrap();
    let err = String::from_utf8_lossy(&bead.stderr);
    assert!(!bead.status.success() && err.contains("--nwire"), "{err}");

    // Without a registration the calibration is refused, naming what is missing.
    let bare = Command::new(env!("CARGO_BIN_EXE_sonotrack-calib"))
        .args(["image-to-probe", "--nwire", "sonotrack-n3", "--session", s, "--phantom-registration"])
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("phantoms/fcal2.xml"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&bare.stderr);
    assert!(!bare.status.success() && err.contains("fcal2.xml") && err.contains("registration"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// The commands' rim: garbage, a recording cut short, a buffer with no images and a device set
/// that is not one are refused, each error naming its file.
#[test]
fn bad_recordings_and_device_sets_are_named() {
    let dir = std::env::temp_dir().join(format!("sonotrack-nwire-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let plus = Path::new(env!("CARGO_MANIFEST_DIR")).join("../testdata/plus");
    let vlcus = std::fs::read(plus.join("SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha")).unwrap();
    let garbage = dir.join("garbage.igs.mha");
    std::fs::write(&garbage, b"\x89PNG\r\n not a sequence").unwrap();
    let cut = dir.join("cut.igs.mha");
    std::fs::write(&cut, &vlcus[..vlcus.len() / 2]).unwrap();
    let not_a_device_set = dir.join("notes.xml");
    std::fs::write(&not_a_device_set, "<html><body>a phantom</body></html>").unwrap();
    let fail = |args: &[&str], names: &str, what: &str| {
        let out = Command::new(env!("CARGO_BIN_EXE_sonotrack-calib")).args(args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(names) && err.contains(what), "{}: {err}", args.join(" "));
    };
    let p = |f: &Path| f.to_str().unwrap().to_string();
    let vlcus_config = p(&plus.join("PlusDeviceSet_iCal_CalibrationOnly_VLCUS_FrameGrabber.xml"));
    fail(&["nwire-segment", &p(&garbage), "--phantom", &vlcus_config], "garbage.igs.mha", "");
    fail(&["nwire-segment", &p(&cut), "--phantom", &vlcus_config], "cut.igs.mha", "");
    fail(&["nwire-segment", &p(&plus.join("WaterTankBottomTranslationTrackerBuffer.igs.mha"))], "TrackerBuffer", "without images");
    fail(&["nwire-segment", &p(&cut), "--phantom", &p(&not_a_device_set)], "notes.xml", "PhantomDefinition");
    let calibration = dir.join("calibration.toml");
    std::fs::write(&calibration, sonotrack_hil_tests::rig::true_calibration(&Default::default()).to_toml_string().unwrap()).unwrap();
    fail(&["import-plus", "--plus-config", &p(&not_a_device_set), "--calibration", &p(&calibration)], "notes.xml", "PlusConfiguration");
    // A device set with no ImageToProbe (the VLCUS phantom's) names what it lacks.
    fail(
        &["import-plus", "--plus-config", &vlcus_config, "--calibration", &p(&calibration)],
        "VLCUS_FrameGrabber.xml",
        "from Image to Probe",
    );
    fail(
        &["temporal", "--plus-video", &p(&cut), "--plus-tracker", &p(&plus.join("WaterTankBottomTranslationTrackerBuffer.igs.mha"))],
        "cut.igs.mha",
        "",
    );
    std::fs::remove_dir_all(&dir).ok();
}
