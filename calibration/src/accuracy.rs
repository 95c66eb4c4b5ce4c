//! How close a calibration is to the truth (the simulator's `true_calibration.toml`): the
//! figures the toolkit's accuracy goals are stated in.

use sonotrack_shared::calibration::Calibration;

use crate::handeye::pose_error;
use crate::image_plane::plane_error;

/// One camera's errors.
#[derive(Clone, Debug, serde::Serialize)]
pub struct CameraErrors {
    /// Focal lengths, per cent of the truth.
    pub fx_pct: f64,
    pub fy_pct: f64,
    /// Principal point, px.
    pub cx_px: f64,
    pub cy_px: f64,
    /// `T_probe_cam`: rotation (degrees) and translation (mm).
    pub hand_eye_deg: f64,
    pub hand_eye_mm: f64,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct Accuracy {
    pub cameras: Vec<(String, CameraErrors)>,
    /// Image points placed by `T_probe_image` and the spacing: mean and largest error over the
    /// image, mm.
    pub image_plane_mean_mm: f64,
    pub image_plane_max_mm: f64,
    /// Latency offsets relative to the left camera's (what a temporal calibration can know):
    /// right camera, ultrasound, tracker; ms.
    pub latency_ms: [f64; 3],
}

/// Compares `est` with `truth`.
pub fn compare(est: &Calibration, truth: &Calibration) -> Accuracy {
    let cameras = est
        .cameras
        .iter()
        .map(|(name, e)| {
            let t = &truth.cameras[name];
            let (deg, mm) = pose_error(&e.t_probe_cam.to_pose(), &t.t_probe_cam.to_pose());
            (
                name.clone(),
                CameraErrors {
                    fx_pct: 100.0 * (e.fx - t.fx) / t.fx,
                    fy_pct: 100.0 * (e.fy - t.fy) / t.fy,
                    cx_px: e.cx - t.cx,
                    cy_px: e.cy - t.cy,
                    hand_eye_deg: deg,
                    hand_eye_mm: mm,
                },
            )
        })
        .collect();
    let (u, v) = (&est.ultrasound, &truth.ultrasound);
    let (mean, max) = plane_error(
        (&u.t_probe_image.to_pose(), u.pixel_spacing_mm),
        (&v.t_probe_image.to_pose(), v.pixel_spacing_mm),
        v.output_width as usize,
        v.output_height as usize,
    );
    let (l, t) = (&est.latency_ns, &truth.latency_ns);
    let rel = |a: i64, b: i64| ((a - l.cam_left) - (b - t.cam_left)) as f64 / 1e6;
    Accuracy {
        cameras,
        image_plane_mean_mm: mean,
        image_plane_max_mm: max,
        latency_ms: [rel(l.cam_right, t.cam_right), rel(l.us, t.us), rel(l.tracker, t.tracker)],
    }
}
