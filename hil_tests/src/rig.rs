//! The simulated probe holder: two wide-angle rolling-shutter webcams on arms above a linear
//! probe, the ultrasound image plane, and the devices' true timing. Its calibration is the truth
//! the simulator renders with; the same values are attached to every session as
//! `calibration.toml`, as if the holder had been calibrated perfectly.

use std::collections::BTreeMap;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use sonotrack_shared::board::Board;
use sonotrack_shared::calibration::{Calibration, CameraCalibration, LatencyEntry, Rect, TransformEntry, UltrasoundCalibration};

/// Image plane of the linear probe: width and depth, mm; output pixels.
pub const US_WIDTH_MM: f64 = 38.0;
pub const US_DEPTH_MM: f64 = 40.0;
pub const US_PIXELS: u32 = 256;

/// The true timing of the devices (what a temporal calibration should find).
#[derive(Clone, Debug, serde::Serialize)]
pub struct DeviceTiming {
    /// Camera V4L2 stamp minus true start of exposure of row 0, ns.
    pub cam_stamp_offset_ns: [i64; 2],
    /// Spread (1 sigma) of the camera stamps, ns.
    pub cam_stamp_jitter_ns: i64,
    /// End of readout to arrival at the recorder, ns (plus jitter).
    pub cam_delivery_ns: i64,
    /// Frame-grabber arrival minus true B-mode capture, ns.
    pub us_latency_ns: i64,
    pub us_jitter_ns: i64,
    /// The tracker's own clock: `tracker = (t - t0) * (1 + drift) + tracker_at_t0`.
    pub tracker_at_t0_ns: i64,
    pub tracker_drift_ppm: f64,
    pub tracker_delivery_ns: i64,
}

impl Default for DeviceTiming {
    fn default() -> Self {
        DeviceTiming {
            cam_stamp_offset_ns: [1_300_000, 2_100_000],
            cam_stamp_jitter_ns: 150_000,
            cam_delivery_ns: 6_000_000,
            us_latency_ns: 83_000_000,
            us_jitter_ns: 800_000,
            tracker_at_t0_ns: 5_000_000_000,
            tracker_drift_ppm: 25.0,
            tracker_delivery_ns: 4_000_000,
        }
    }
}

/// Rotation about the probe's y, then x, then the camera's own optical axis.
fn mount(pos: [f64; 3], out_deg: f64, fwd_deg: f64, roll_deg: f64) -> Isometry3<f64> {
    let r = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), out_deg.to_radians())
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), fwd_deg.to_radians())
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll_deg.to_radians());
    Isometry3::from_parts(Translation3::new(pos[0], pos[1], pos[2]), r)
}

/// The image frame on the probe: image x along the array (probe x), image y down the beam
/// (probe z), origin at the centre of pixel (0,0); with the small misalignment of a real build.
pub fn true_t_probe_image() -> Isometry3<f64> {
    let sx = US_WIDTH_MM / US_PIXELS as f64;
    let sy = US_DEPTH_MM / US_PIXELS as f64;
    let nominal = UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::new(
        1.0, 0.0, 0.0, //
        0.0, 0.0, -1.0, //
        0.0, 1.0, 0.0,
    )));
    let misalign = UnitQuaternion::from_scaled_axis(Vector3::new(0.4, -0.9, 0.6) * 1.2f64.to_radians());
    Isometry3::from_parts(Translation3::new(-US_WIDTH_MM / 2.0 + sx / 2.0 + 0.6, -0.8, sy / 2.0 + 1.5), misalign * nominal)
}

fn camera(fx: f64, fy: f64, cx: f64, cy: f64, d: [f64; 5], t: Isometry3<f64>) -> CameraCalibration {
    CameraCalibration {
        width: 640,
        height: 480,
        fx,
        fy,
        cx,
        cy,
        distortion_model: "plumb_bob".into(),
        distortion: d,
        line_time_ns: 52_000,
        exposure_ns: 10_000_000,
        t_probe_cam: TransformEntry::from_pose(&t),
    }
}

/// The true calibration of the simulated holder.
pub fn true_calibration(timing: &DeviceTiming) -> Calibration {
    // fx about 440 px with k1 = -0.3 gives the cameras' 83 deg horizontal field of view.
    let left =
        camera(441.7, 440.9, 322.4, 238.1, [-0.300, 0.100, 0.0006, -0.0004, -0.0100], mount([-70.0, 35.0, -150.0], -14.0, -8.0, 5.0));
    let right =
        camera(438.2, 438.6, 317.3, 242.6, [-0.295, 0.097, -0.0003, 0.0005, -0.0095], mount([72.0, -30.0, -140.0], 15.0, 8.0, 185.0));
    let mut cameras = BTreeMap::new();
    cameras.insert("left".to_string(), left);
    cameras.insert("right".to_string(), right);
    Calibration {
        board: Board::default().into(),
        cameras,
        ultrasound: UltrasoundCalibration {
            grabber_width: 1920,
            grabber_height: 1080,
            crop: Rect { x: 560, y: 140, width: 800, height: 842 },
            output_width: US_PIXELS,
            output_height: US_PIXELS,
            pixel_spacing_mm: [US_WIDTH_MM / US_PIXELS as f64, US_DEPTH_MM / US_PIXELS as f64],
            t_probe_image: TransformEntry::from_pose(&true_t_probe_image()),
        },
        latency_ns: LatencyEntry {
            cam_left: timing.cam_stamp_offset_ns[0],
            cam_right: timing.cam_stamp_offset_ns[1],
            us: timing.us_latency_ns,
            tracker: timing.tracker_at_t0_ns - crate::session::SESSION_T0_NS,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_true_calibration_is_valid_and_round_trips() {
        let cal = true_calibration(&DeviceTiming::default());
        cal.validate("rig").unwrap();
        let text = cal.to_toml_string().unwrap();
        assert_eq!(Calibration::from_toml_str(&text, "rig").unwrap(), cal);
    }

    #[test]
    fn cameras_look_down_at_the_board_from_150_to_300_mm() {
        let cal = true_calibration(&DeviceTiming::default());
        // Probe face about 62 mm above the board, probe z pointing into the board.
        let t_board_probe = Isometry3::from_parts(
            Translation3::new(370.0, 370.0, -62.0),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2),
        );
        for name in ["left", "right"] {
            let t_board_cam = t_board_probe * cal.cameras[name].t_probe_cam.to_pose();
            let height = -t_board_cam.translation.z;
            assert!((150.0..300.0).contains(&height), "{name}: {height}");
            let axis = t_board_cam.rotation * Vector3::z();
            assert!(axis.z > 0.8, "{name} looks down: {axis:?}");
        }
    }

    #[test]
    fn image_frame_axes() {
        let t = true_t_probe_image();
        // Image y (rows, depth) runs along probe z, image x along probe x.
        assert!((t.rotation * Vector3::y() - Vector3::z()).norm() < 0.05);
        assert!((t.rotation * Vector3::x() - Vector3::x()).norm() < 0.05);
    }
}
