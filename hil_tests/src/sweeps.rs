//! Calibration sweeps: what a user records to calibrate a probe holder, as still poses.
//!
//! A careful user holds the probe still for each view (a stand, or a resting hand) and moves it
//! between views; the calibration toolkit uses the still frames. The board sweep lifts the probe
//! over the board in many heights, positions and tilts, so both cameras see the board from many
//! angles while the optical tracker follows. The target scan images a bead in a water bath from
//! many directions, the bead held in the image plane at a different image position each time.
//! The N-wire scan images sonotrack's N-wire phantom (`calibration/phantoms/sonotrack-n3.xml`) in
//! a water bath across its wires, each view at another place along them and turned a little
//! about both axes, as a user calibrates with PLUS's fCal.
//! They also define the imperfect holder: [`perturbed_holder`] is a holder built to tolerance,
//! whose true calibration the toolkit must find from the design values.

use std::f64::consts::TAU;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use sonotrack_shared::calibration::{Calibration, TransformEntry};

use crate::motion::Keyframes;
use crate::phantom::Phantom;
use crate::rng::Rng;

/// How long each view is held and how long the move to the next takes, s.
pub const HOLD_S: f64 = 0.7;
pub const MOVE_S: f64 = 0.5;

fn views_in(duration_s: f64) -> usize {
    ((duration_s + MOVE_S) / (HOLD_S + MOVE_S)).floor().max(1.0) as usize
}

/// The probe's orientation: yaw about the board's normal, then tilt about the array (probe x)
/// and rocking about probe y, as in the scans (probe z into the board).
fn orientation(yaw: f64, tilt: f64, rock: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), tilt)
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), rock)
}

/// How many of the board's tag centres a camera at `t_board_cam` sees in its image.
fn tags_seen(cal: &Calibration, name: &str, t_board_cam: &Isometry3<f64>) -> usize {
    let board = cal.board();
    let cam = cal.cameras[name].pinhole();
    let t_cam_board = t_board_cam.inverse();
    (0..board.tag_count())
        .filter_map(|id| board.tag_corners(id))
        .filter(|c| {
            let centre = Point3::from((c[0].coords + c[2].coords) / 2.0);
            let p = t_cam_board * centre;
            p.z > 50.0
                && cam.project(&p).is_some_and(|(u, v)| u > 10.0 && v > 10.0 && u < cam.width as f64 - 10.0 && v < cam.height as f64 - 10.0)
        })
        .count()
}

/// The board sweep: `T_board_probe` of every view. The probe face is 60-170 mm above the board,
/// within 130 mm of its centre, turned any way about the vertical and tilted up to 30 degrees
/// each way; every view shows both cameras at least 25 tags. `tilt_deg` bounds the tilt (a sweep
/// without tilt is the classic mistake the toolkit must refuse).
pub fn board_sweep(seed: u64, duration_s: f64, cal: &Calibration, tilt_deg: f64) -> Keyframes {
    let mut r = Rng::new(seed, 0x4341_4c42);
    let (ex, ey) = cal.board().extent_mm();
    let tilt = tilt_deg.to_radians();
    let mut poses = Vec::new();
    while poses.len() < views_in(duration_s) {
        let h = r.range(60.0, 170.0);
        let pos = Vector3::new(ex / 2.0 + r.range(-130.0, 130.0), ey / 2.0 + r.range(-130.0, 130.0), -h);
        let q = orientation(r.range(0.0, TAU), r.range(-tilt, tilt), r.range(-tilt, tilt));
        let t_board_probe = Isometry3::from_parts(Translation3::from(pos), q);
        let ok = ["left", "right"].iter().all(|n| tags_seen(cal, n, &(t_board_probe * cal.cameras[*n].t_probe_cam.to_pose())) >= 25);
        if ok {
            poses.push(t_board_probe);
        }
    }
    Keyframes { poses, hold_s: HOLD_S, move_s: MOVE_S }
}

/// Where the target scan's bead is: in a water bath on the board beside the arm (board frame, mm).
pub fn target_position(phantom: &Phantom) -> [f64; 3] {
    [phantom.arm_centre[0], phantom.arm_centre[1] + 130.0, -25.0]
}

/// The target scan: every view puts the bead at a different image position (within 24 px of
/// the edges), the probe turned any way about the vertical and tilted up to 25 degrees each way,
/// the bead within 0.3 mm of the image plane (a user keeps it at its brightest).
pub fn target_scan(seed: u64, duration_s: f64, cal: &Calibration, target: [f64; 3]) -> Keyframes {
    let mut r = Rng::new(seed, 0x5441_5247);
    let u = &cal.ultrasound;
    let t_probe_image = u.t_probe_image.to_pose();
    let [sx, sy] = u.pixel_spacing_mm;
    let bead = Vector3::from(target);
    let limit = 25f64.to_radians();
    let poses = (0..views_in(duration_s))
        .map(|_| {
            let px = Point3::new(r.range(24.0, u.output_width as f64 - 24.0) * sx, r.range(24.0, u.output_height as f64 - 24.0) * sy, 0.0);
            let q = orientation(r.range(0.0, TAU), r.range(-limit, limit), r.range(-limit, limit));
            let in_probe = t_probe_image * px;
            let normal = q * (t_probe_image.rotation * Vector3::z());
            let at = bead + normal * r.range(-0.3, 0.3);
            Isometry3::from_parts(Translation3::from(at - q * in_probe.coords), q)
        })
        .collect();
    Keyframes { poses, hold_s: HOLD_S, move_s: MOVE_S }
}

/// The wires of sonotrack's N-wire phantom, front and back end points in the phantom's frame (mm):
/// the definition in `calibration/phantoms/sonotrack-n3.xml`, which the calibration crate's tests
/// hold this copy to.
pub const NWIRE_PHANTOM_WIRES: [[[f64; 3]; 2]; 9] = [
    [[0.0, 0.0, 10.0], [0.0, 30.0, 10.0]],
    [[4.0, 0.0, 10.0], [20.0, 30.0, 10.0]],
    [[24.0, 0.0, 10.0], [24.0, 30.0, 10.0]],
    [[0.0, 0.0, 20.0], [0.0, 30.0, 20.0]],
    [[20.0, 0.0, 20.0], [4.0, 30.0, 20.0]],
    [[24.0, 0.0, 20.0], [24.0, 30.0, 20.0]],
    [[0.0, 0.0, 30.0], [0.0, 30.0, 30.0]],
    [[4.0, 0.0, 30.0], [20.0, 30.0, 30.0]],
    [[24.0, 0.0, 30.0], [24.0, 30.0, 30.0]],
];

/// Where the N-wire phantom stands (`T_board_phantom`): in the water bath beside the arm, its
/// axes the board's, its top 45 mm above the board (its z runs down into the bath, as the
/// board's does).
pub fn nwire_phantom_pose(phantom: &Phantom) -> Isometry3<f64> {
    Isometry3::translation(phantom.arm_centre[0] - 12.0, phantom.arm_centre[1] + 115.0, -45.0)
}

/// The N-wire scan: `T_board_probe` of every view. The image plane crosses the wires 4-26 mm
/// along them, turned up to 12 degrees about the vertical and tilted up to 12 degrees, the
/// phantom's middle 15-23 mm across the image and its top 3-7 mm below the probe face, so all
/// nine crossings are in the image.
pub fn nwire_scan(seed: u64, duration_s: f64, cal: &Calibration, t_board_phantom: &Isometry3<f64>) -> Keyframes {
    let mut r = Rng::new(seed, 0x4e57_4952);
    let t_probe_image = cal.ultrasound.t_probe_image.to_pose();
    let limit = 12f64.to_radians();
    // Image rows down into the bath (phantom z) and image x across the wires against phantom x:
    // PLUS numbers each N-wire's wires from the image's right, so wire 1 (x = 0) is imaged
    // there, the probe's marked side toward the phantom's far (x = 24 mm) wires.
    let across = UnitQuaternion::from_basis_unchecked(&[-Vector3::x(), Vector3::z(), Vector3::y()]);
    let poses = (0..views_in(duration_s))
        .map(|_| {
            let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), r.range(-limit, limit))
                * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), r.range(-limit, limit))
                * across;
            let anchor_image = Vector3::new(r.range(15.0, 23.0), r.range(3.0, 7.0), 0.0);
            let anchor_phantom = Vector3::new(12.0, r.range(4.0, 26.0), 0.0);
            let t_phantom_image = Isometry3::from_parts(Translation3::from(anchor_phantom - q * anchor_image), q);
            t_board_phantom * t_phantom_image * t_probe_image.inverse()
        })
        .collect();
    Keyframes { poses, hold_s: HOLD_S, move_s: MOVE_S }
}

/// The session attachment holding the N-wire phantom's registration to the optical tracker.
pub const PHANTOM_REGISTRATION_ATTACHMENT: &str = "phantom_registration.xml";

/// The N-wire phantom's registration to the optical tracker, as a PLUS device set
/// (`CoordinateDefinitions` with `Phantom` to `Tracker`), the way a user gets it by touching the
/// phantom's landmarks with a tracked stylus. In the realistic profile it is off the truth by
/// what such a registration leaves: 0.15 mm per axis and 0.1 degree per axis (1 sigma), about
/// PLUS's own landmark registration of its fCal phantom (0.40 mm fiducial error over 8 landmarks,
/// the `Error` of its `PhantomToReference` in PLUS's fCal device sets).
pub fn phantom_registration(
    t_tracker_board: &Isometry3<f64>,
    t_board_phantom: &Isometry3<f64>,
    config: &crate::schedule::SimConfig,
) -> String {
    let mut truth = t_tracker_board * t_board_phantom;
    let realistic = config.realism.profile == crate::realism::Profile::Realistic;
    let mut error_mm = 0.0;
    if realistic {
        let mut r = Rng::new(config.seed, 0x5048_5245);
        let dt = Vector3::new(r.normal(), r.normal(), r.normal()) * 0.15;
        let dr = Vector3::new(r.normal(), r.normal(), r.normal()) * 0.1f64.to_radians();
        truth *= Isometry3::from_parts(Translation3::from(dt), UnitQuaternion::from_scaled_axis(dr));
        error_mm = 0.40;
    }
    let m = truth.to_homogeneous();
    let numbers: Vec<String> = (0..4).flat_map(|i| (0..4).map(move |j| (i, j))).map(|(i, j)| format!("{}", m[(i, j)])).collect();
    format!(
        "<PlusConfiguration version=\"2.1\">\n  <CoordinateDefinitions>\n    <Transform From=\"Phantom\" To=\"Tracker\" Matrix=\"{}\" Error=\"{error_mm}\" />\n  </CoordinateDefinitions>\n</PlusConfiguration>\n",
        numbers.join(" ")
    )
}

/// A holder built to tolerance: intrinsics, camera mounts, the image plane and its pixel spacing
/// off the design by what cheap cameras and a 3-D print give (focal lengths a few per cent, the
/// principal point ten pixels, mounts a few millimetres and degrees).
pub fn perturbed_holder(design: &Calibration, seed: u64) -> Calibration {
    let mut r = Rng::new(seed, 0x484f_4c44);
    let mut cal = design.clone();
    let nudge = |t: &Isometry3<f64>, mm: f64, deg: f64, r: &mut Rng| {
        let dt = Vector3::new(r.range(-mm, mm), r.range(-mm, mm), r.range(-mm, mm));
        let dr = Vector3::new(r.range(-1.0, 1.0), r.range(-1.0, 1.0), r.range(-1.0, 1.0)).normalize() * deg.to_radians();
        Isometry3::from_parts(Translation3::from(dt), UnitQuaternion::from_scaled_axis(dr)) * t
    };
    for c in cal.cameras.values_mut() {
        let f = 1.0 + r.range(-0.04, 0.04);
        c.fx *= f;
        c.fy *= f * (1.0 + r.range(-0.003, 0.003));
        c.cx += r.range(-10.0, 10.0);
        c.cy += r.range(-10.0, 10.0);
        c.distortion[0] += r.range(-0.02, 0.02);
        c.distortion[1] += r.range(-0.01, 0.01);
        c.t_probe_cam = TransformEntry::from_pose(&nudge(&c.t_probe_cam.to_pose(), 4.0, 2.5, &mut r));
    }
    let u = &mut cal.ultrasound;
    u.t_probe_image = TransformEntry::from_pose(&nudge(&u.t_probe_image.to_pose(), 1.5, 1.5, &mut r));
    let s = 1.0 + r.range(-0.03, 0.03);
    u.pixel_spacing_mm = [u.pixel_spacing_mm[0] * s, u.pixel_spacing_mm[1] * s * (1.0 + r.range(-0.01, 0.01))];
    cal
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::{true_calibration, DeviceTiming};

    #[test]
    fn target_scan_puts_the_bead_in_the_image_plane() {
        let cal = true_calibration(&DeviceTiming::default());
        let target = [385.0, 500.0, -25.0];
        let keys = target_scan(3, 12.0, &cal, target);
        assert_eq!(keys.poses.len(), 10);
        let t_probe_image = cal.ultrasound.t_probe_image.to_pose();
        let [sx, sy] = cal.ultrasound.pixel_spacing_mm;
        for p in &keys.poses {
            let q = (p * t_probe_image).inverse() * Point3::from(target);
            assert!(q.z.abs() <= 0.3 + 1e-9, "{q:?}");
            let (u, v) = (q.x / sx, q.y / sy);
            assert!((24.0..232.0).contains(&u) && (24.0..232.0).contains(&v), "{u} {v}");
        }
    }

    #[test]
    fn board_sweep_views_show_both_cameras_the_board() {
        let cal = true_calibration(&DeviceTiming::default());
        let keys = board_sweep(4, 6.0, &cal, 30.0);
        assert_eq!(keys.poses.len(), 5);
        let held = keys.pose_at(2.0 * (HOLD_S + MOVE_S) + 0.3);
        assert_eq!(held, keys.poses[2]);
        let moving = keys.pose_at(2.0 * (HOLD_S + MOVE_S) + HOLD_S + MOVE_S / 2.0);
        assert!(moving != keys.poses[2] && moving != keys.poses[3]);
    }
}
