//! What the calibrations write: blocks of `calibration.toml` (the rest of the file kept as it
//! was) and ROS camera_info YAML for other tools.

use nalgebra::Isometry3;
use sonotrack_shared::calibration::{Calibration, TransformEntry};

use sonotrack_shared::camera::PinholeCamera;

use crate::CalibError;

/// Puts fitted intrinsics into the camera block `name` of `cal`. Only plumb_bob fits the file.
pub fn set_intrinsics(cal: &mut Calibration, name: &str, k: &PinholeCamera) -> Result<(), CalibError> {
    if k.rational.is_some() {
        return Err(CalibError::Solve(format!(
            "cameras.{name}: calibration.toml holds plumb_bob intrinsics only (the edge's camera model); the rational fit is written as camera_info YAML alone"
        )));
    }
    let c = cal.cameras.get_mut(name).ok_or_else(|| CalibError::Solve(format!("the base calibration has no camera `{name}`")))?;
    if (c.width, c.height) != (k.width, k.height) {
        return Err(CalibError::Solve(format!(
            "cameras.{name}: the base calibration is for {}x{} frames, the recording's are {}x{}",
            c.width, c.height, k.width, k.height
        )));
    }
    (c.fx, c.fy, c.cx, c.cy) = (k.fx, k.fy, k.cx, k.cy);
    c.distortion_model = "plumb_bob".into();
    c.distortion = k.d;
    Ok(())
}

pub fn set_t_probe_cam(cal: &mut Calibration, name: &str, t: &Isometry3<f64>) {
    if let Some(c) = cal.cameras.get_mut(name) {
        c.t_probe_cam = TransformEntry::from_pose(t);
    }
}

fn row(values: &[f64]) -> String {
    values.iter().map(|v| format!("{v:.10}")).collect::<Vec<_>>().join(", ")
}

/// ROS camera_info YAML (the camera_calibration_parsers layout).
pub fn camera_info_yaml(camera_name: &str, k: &PinholeCamera) -> String {
    let (coefficients, n) = k.coefficients();
    format!(
        "image_width: {w}\nimage_height: {h}\ncamera_name: {camera_name}\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [{km}]\ndistortion_model: {model}\ndistortion_coefficients:\n  rows: 1\n  cols: {n}\n  data: [{d}]\nrectification_matrix:\n  rows: 3\n  cols: 3\n  data: [{r}]\nprojection_matrix:\n  rows: 3\n  cols: 4\n  data: [{p}]\n",
        w = k.width,
        h = k.height,
        km = row(&[k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0]),
        model = k.distortion_model(),
        d = row(&coefficients[..n]),
        r = row(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]),
        p = row(&[k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0]),
    )
}

/// Writes a calibration file, validated first.
pub fn write_calibration(cal: &Calibration, path: &std::path::Path) -> Result<(), CalibError> {
    let file = path.display().to_string();
    cal.validate(&file).map_err(|e| CalibError::Solve(e.to_string()))?;
    let text = cal.to_toml_string().map_err(|e| CalibError::Solve(e.to_string()))?;
    std::fs::write(path, text).map_err(|e| CalibError::Input { file, what: format!("cannot write: {e}") })
}
