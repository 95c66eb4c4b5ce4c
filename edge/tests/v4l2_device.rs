//! Against a real V4L2 device when this machine has one (`/dev/video*`); reported as skipped
//! otherwise. The negotiation itself is unit-tested on what drivers report (`capture` module).

use sonotrack_edge::capture::{check_applied, choose_mode, video_devices, Role, V4l2Device};

#[test]
fn real_devices_list_their_modes_and_take_the_chosen_one() {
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
