//! Against a real V4L2 device when this machine has one (`/dev/video*`); reported as skipped
//! otherwise. The negotiation itself is unit-tested on what drivers report (`capture` module).

use sonotrack_edge::capture::{check_applied, choose_mode, video_devices, Role, V4l2Device};

#[test]
fn real_devices_list_their_modes_and_take_the_chosen_one() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(120));
    let devices = video_devices();
    if devices.is_empty() {
        println!("skipped: no /dev/video* device on this machine");
        return;
    }
    for path in devices {
        let name = path.display().to_string();
        // Metadata nodes of UVC cameras open but capture nothing: they offer no modes.
        let Ok(device) = V4l2Device::open(&path) else { continue };
        let modes = device.modes().unwrap_or_default();
        println!("{name}: {} modes", modes.len());
        for role in [Role::Camera, Role::Grabber] {
            if let Ok(mode) = choose_mode(&name, role, &modes) {
                let applied = device.apply(&mode).expect("the driver takes a mode it offers");
                check_applied(&name, &mode, &applied, None).expect("applied as asked");
            }
        }
    }
}

#[test]
fn a_real_camera_streams_into_the_bus_through_the_capture_node() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(120));
    let Some(camera) = video_devices()
        .into_iter()
        .find(|p| V4l2Device::open(p).and_then(|d| d.modes()).is_ok_and(|m| choose_mode("", Role::Camera, &m).is_ok()))
    else {
        println!("skipped: no /dev/video* device that streams 640x480 at 30 fps");
        return;
    };
    let dir = std::env::temp_dir().join(format!("sonotrack-v4l2-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let calibration = dir.join("calibration.toml");
    std::fs::write(&calibration, sonotrack_hil_tests::rig::true_calibration(&Default::default()).to_toml_string().unwrap()).unwrap();
    let report = dir.join("capture.json");
    let bin = env!("CARGO_BIN_EXE_sonotrack-edge");
    let child = std::process::Command::new(bin)
        .args(["capture", "--stream", "cam_left", "--device"])
        .arg(&camera)
        .arg("--calibration")
        .arg(&calibration)
        .arg("--report")
        .arg(&report)
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_secs(3));
    // SAFETY: kill only signals the process this test started.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    assert!(child.wait_with_output().unwrap().status.success());
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    println!("{}: {r}", camera.display());
    assert!(r["frames"].as_u64().unwrap() > 30, "{r}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_missing_device_is_named_and_retried_with_backoff_never_a_crash() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(120));
    let dir = std::env::temp_dir().join(format!("sonotrack-v4l2-missing-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let calibration = dir.join("calibration.toml");
    std::fs::write(&calibration, sonotrack_hil_tests::rig::true_calibration(&Default::default()).to_toml_string().unwrap()).unwrap();
    let report = dir.join("capture.json");
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_sonotrack-edge"))
        .args(["capture", "--stream", "us", "--device", "/dev/video-unplugged", "--calibration"])
        .arg(&calibration)
        .arg("--report")
        .arg(&report)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1200));
    // SAFETY: kill only signals the process this test started.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("/dev/video-unplugged") && err.contains("reopening"), "{err}");
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    // Tried at once, after 250 ms, after 500 ms more: the pause grows.
    let tries = r["reopened"].as_u64().unwrap();
    assert!((2..=4).contains(&tries), "{r}");
    assert_eq!(r["frames"].as_u64(), Some(0));
    std::fs::remove_dir_all(&dir).ok();
}
