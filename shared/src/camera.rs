//! The camera intrinsics every crate shares: a pinhole with OpenCV's plumb_bob distortion (k1 k2
//! p1 p2 k3), or its rational model (k4 k5 k6 on top, which only the calibration toolkit fits),
//! pixel centres at integer coordinates (OpenCV's convention). `no_std`: firmware and the edge's
//! trackers project with the same code the simulator renders with and the toolkit fits.

use libm::fabs;
use nalgebra::Point3;

/// A pinhole with plumb_bob (or rational) distortion; pixel centres at integer coordinates
/// (OpenCV's convention).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "std", derive(serde::Serialize))]
pub struct PinholeCamera {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// k1 k2 p1 p2 k3.
    pub d: [f64; 5],
    /// The rational model's k4 k5 k6 (the radial factor's denominator); `None` for plumb_bob,
    /// the only model `calibration.toml` and the edge take.
    #[cfg_attr(feature = "std", serde(skip_serializing_if = "Option::is_none"))]
    pub rational: Option<[f64; 3]>,
}

impl PinholeCamera {
    /// An undistorted camera of the given size (focal length 1 px; only for images whose
    /// intrinsics are unknown, where nothing is undistorted).
    pub fn ideal(width: u32, height: u32) -> Self {
        PinholeCamera { width, height, fx: 1.0, fy: 1.0, cx: 0.0, cy: 0.0, d: [0.0; 5], rational: None }
    }

    /// ROS's name of the distortion model (`camera_info`'s `distortion_model`).
    pub fn distortion_model(&self) -> &'static str {
        if self.rational.is_some() {
            "rational_polynomial"
        } else {
            "plumb_bob"
        }
    }

    /// The distortion coefficients in OpenCV's order: k1 k2 p1 p2 k3, then k4 k5 k6 for the
    /// rational model (5 or 8 of them; the rest of the array is zero).
    pub fn coefficients(&self) -> ([f64; 8], usize) {
        let mut c = [0.0; 8];
        c[..5].copy_from_slice(&self.d);
        match self.rational {
            Some(k) => {
                c[5..].copy_from_slice(&k);
                (c, 8)
            }
            None => (c, 5),
        }
    }

    /// Normalised image coordinates to pixels.
    pub fn distort(&self, x: f64, y: f64) -> (f64, f64) {
        let [k1, k2, p1, p2, k3] = self.d;
        let r2 = x * x + y * y;
        let mut radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        if let Some([k4, k5, k6]) = self.rational {
            radial /= 1.0 + r2 * (k4 + r2 * (k5 + r2 * k6));
        }
        let xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
        (self.fx * xd + self.cx, self.fy * yd + self.cy)
    }

    /// Pixels to normalised coordinates (Newton on the distortion, converged to 1e-12).
    pub fn undistort(&self, u: f64, v: f64) -> (f64, f64) {
        let (xd, yd) = ((u - self.cx) / self.fx, (v - self.cy) / self.fy);
        let (mut x, mut y) = (xd, yd);
        for _ in 0..30 {
            let (pu, pv) = self.distort(x, y);
            let (ex, ey) = ((pu - self.cx) / self.fx - xd, (pv - self.cy) / self.fy - yd);
            if fabs(ex) < 1e-13 && fabs(ey) < 1e-13 {
                break;
            }
            // Numerical Jacobian of the distortion in normalised units.
            let h = 1e-7;
            let (a, b) = self.distort(x + h, y);
            let (c, d) = self.distort(x, y + h);
            let j = [[(a - pu) / self.fx / h, (c - pu) / self.fx / h], [(b - pv) / self.fy / h, (d - pv) / self.fy / h]];
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            x -= (j[1][1] * ex - j[0][1] * ey) / det;
            y -= (-j[1][0] * ex + j[0][0] * ey) / det;
        }
        (x, y)
    }

    /// Projects a point in the camera frame; `None` behind the camera.
    pub fn project(&self, p: &Point3<f64>) -> Option<(f64, f64)> {
        (p.z > 1e-6).then(|| self.distort(p.x / p.z, p.y / p.z))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> PinholeCamera {
        PinholeCamera {
            width: 640,
            height: 480,
            fx: 441.7,
            fy: 440.9,
            cx: 322.4,
            cy: 238.1,
            d: [-0.3, 0.1, 0.0006, -0.0004, -0.01],
            rational: None,
        }
    }

    #[test]
    fn undistort_inverts_distort_over_the_whole_image() {
        let c = cam();
        for (u, v) in [(0.0, 0.0), (639.0, 479.0), (320.0, 240.0), (10.0, 400.0), (-0.5, -0.5)] {
            let (x, y) = c.undistort(u, v);
            let (u2, v2) = c.distort(x, y);
            assert!((u - u2).abs() < 1e-8 && (v - v2).abs() < 1e-8, "({u},{v}) -> ({u2},{v2})");
        }
    }

    #[test]
    fn horizontal_field_of_view_is_83_degrees() {
        let c = cam();
        let (xl, _) = c.undistort(-0.5, c.cy);
        let (xr, _) = c.undistort(639.5, c.cy);
        let fov = (xr.atan() - xl.atan()).to_degrees();
        assert!((fov - 83.0).abs() < 1.5, "{fov}");
    }
}
