//! SE(3) on `nalgebra::Isometry3<f64>`: the exponential and logarithm maps, interpolation of a
//! trajectory at a timestamp, the report 6-vector, the geodesic rotation angle, and the one
//! decoding of a stored quaternion (`x y z w`) into a rotation, with its check.
//!
//! Twists are ordered `[rho; omega]` (translation part first, mm then rad), the convention of
//! most SE(3) texts, so `exp(log(T)) == T`.

use libm::{atan2, cos, sin, sqrt};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3, Vector6};

/// A rigid transform; `T_a_b` maps points in frame `b` into frame `a`.
pub type Pose = Isometry3<f64>;

/// How far from 1 the norm of a stored quaternion may be. Loose enough for a quaternion that went
/// through f32 (the serial link) or was typed with four decimals, tight enough that a missing or
/// swapped component is caught: those are off by far more.
pub const UNIT_QUATERNION_TOLERANCE: f64 = 1e-3;

/// Four numbers that are not a rotation: their norm is not 1 (or not finite).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NotAUnitQuaternion {
    pub norm: f64,
}

impl core::fmt::Display for NotAUnitQuaternion {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "quaternion norm {} is not 1", self.norm)
    }
}

impl core::error::Error for NotAUnitQuaternion {}

/// A rotation from a stored quaternion in ROS's order `x y z w`: checked to be of unit norm
/// within [`UNIT_QUATERNION_TOLERANCE`], then normalised. Every file, message and sample a pose
/// is read from decodes its rotation here.
pub fn rotation_from_xyzw(xyzw: [f64; 4]) -> Result<UnitQuaternion<f64>, NotAUnitQuaternion> {
    let [x, y, z, w] = xyzw;
    let q = nalgebra::Quaternion::new(w, x, y, z);
    let norm = sqrt(q.norm_squared());
    if !norm.is_finite() || libm::fabs(norm - 1.0) > UNIT_QUATERNION_TOLERANCE {
        return Err(NotAUnitQuaternion { norm });
    }
    Ok(UnitQuaternion::new_normalize(q))
}

/// A pose from a translation (mm) and a stored quaternion `x y z w` ([`rotation_from_xyzw`]).
pub fn pose_from_xyzw(translation_mm: [f64; 3], xyzw: [f64; 4]) -> Result<Pose, NotAUnitQuaternion> {
    let [tx, ty, tz] = translation_mm;
    Ok(Isometry3::from_parts(Translation3::new(tx, ty, tz), rotation_from_xyzw(xyzw)?))
}

/// A rotation's quaternion in ROS's storage order `x y z w`.
pub fn xyzw(rotation: &UnitQuaternion<f64>) -> [f64; 4] {
    let q = rotation.quaternion();
    [q.i, q.j, q.k, q.w]
}

fn hat(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// The exponential map se(3) -> SE(3) of the twist `[rho; omega]`.
pub fn exp(xi: &Vector6<f64>) -> Pose {
    let rho = Vector3::new(xi[0], xi[1], xi[2]);
    let omega = Vector3::new(xi[3], xi[4], xi[5]);
    let theta2 = omega.norm_squared();
    let theta = sqrt(theta2);
    let w = hat(&omega);
    // Below 1e-6 rad the series to second order is exact to double precision.
    let (a, b) = if theta < 1e-6 {
        (0.5 - theta2 / 24.0, 1.0 / 6.0 - theta2 / 120.0)
    } else {
        ((1.0 - cos(theta)) / theta2, (theta - sin(theta)) / (theta2 * theta))
    };
    let v = Matrix3::identity() + w * a + w * w * b;
    let rotation = UnitQuaternion::from_scaled_axis(omega);
    Isometry3::from_parts(Translation3::from(v * rho), rotation)
}

/// The logarithm map SE(3) -> se(3), the inverse of [`exp`] for rotations below pi.
pub fn log(t: &Pose) -> Vector6<f64> {
    let omega = t.rotation.scaled_axis();
    let theta2 = omega.norm_squared();
    let theta = sqrt(theta2);
    let w = hat(&omega);
    let c = if theta < 1e-6 { 1.0 / 12.0 + theta2 / 720.0 } else { (1.0 - theta * sin(theta) / (2.0 * (1.0 - cos(theta)))) / theta2 };
    let v_inv = Matrix3::identity() - w * 0.5 + w * w * c;
    let rho = v_inv * t.translation.vector;
    Vector6::new(rho.x, rho.y, rho.z, omega.x, omega.y, omega.z)
}

/// Interpolates between `a` (at time `t_a`) and `b` (at `t_b`) at time `t`: translation linearly,
/// rotation by slerp. `t` outside `[t_a, t_b]` extrapolates along the same path; callers that
/// must not extrapolate check the bounds themselves.
pub fn interpolate(a: &Pose, t_a: i64, b: &Pose, t_b: i64, t: i64) -> Pose {
    if t_b == t_a {
        return *a;
    }
    let s = (t - t_a) as f64 / (t_b - t_a) as f64;
    interpolate_fraction(a, b, s)
}

/// The pose a fraction `s` of the way from `a` to `b` (0 gives `a`, 1 gives `b`).
pub fn interpolate_fraction(a: &Pose, b: &Pose, s: f64) -> Pose {
    let translation = a.translation.vector.lerp(&b.translation.vector, s);
    let rotation = a.rotation.try_slerp(&b.rotation, s, 1e-12).unwrap_or(a.rotation);
    Isometry3::from_parts(Translation3::from(translation), rotation)
}

/// The report 6-vector `[x, y, z (mm), roll, pitch, yaw (deg)]` with `R = Rz(yaw) Ry(pitch) Rx(roll)`.
pub fn to_report_vector(t: &Pose) -> [f64; 6] {
    let (roll, pitch, yaw) = t.rotation.euler_angles();
    let p = t.translation.vector;
    [p.x, p.y, p.z, roll.to_degrees(), pitch.to_degrees(), yaw.to_degrees()]
}

/// The inverse of [`to_report_vector`].
pub fn from_report_vector(v: &[f64; 6]) -> Pose {
    let rotation = UnitQuaternion::from_euler_angles(v[3].to_radians(), v[4].to_radians(), v[5].to_radians());
    Isometry3::from_parts(Translation3::new(v[0], v[1], v[2]), rotation)
}

/// The mean of poses close to one another: translations averaged, rotations by the normalised
/// sum of their quaternions (all on the first one's side). `poses` must not be empty.
pub fn mean_pose(poses: &[Pose]) -> Pose {
    let q0 = poses[0].rotation.into_inner();
    let mut q = nalgebra::Quaternion::new(0.0, 0.0, 0.0, 0.0);
    let mut t = Vector3::zeros();
    for p in poses {
        let qi = p.rotation.into_inner();
        q += if qi.dot(&q0) < 0.0 { -qi } else { qi };
        t += p.translation.vector;
    }
    Isometry3::from_parts(Translation3::from(t / poses.len() as f64), UnitQuaternion::new_normalize(q))
}

/// The geodesic angle (rad) of the rotation taking `a` to `b`:
/// `atan2(|vee(Re - Re^T)| / 2, (tr Re - 1) / 2)` with `Re = a^T b`, stable near 0 and pi.
pub fn rotation_angle(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    let re: Rotation3<f64> = (a.inverse() * b).to_rotation_matrix();
    let m = re.matrix();
    let vee = Vector3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)]);
    atan2(vee.norm() / 2.0, (m.trace() - 1.0) / 2.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    #[test]
    fn a_stored_quaternion_is_a_rotation_only_near_unit_norm() {
        let q = rotation_from_xyzw([0.0, 0.0, 0.0, 1.0005]).unwrap();
        assert!((q.quaternion().norm() - 1.0).abs() < 1e-15 && q.angle() < 1e-12, "normalised");
        let half = core::f64::consts::FRAC_1_SQRT_2;
        let p = pose_from_xyzw([1.0, 2.0, 3.0], [0.0, 0.0, half, half]).unwrap();
        assert!((p.rotation.angle() - PI / 2.0).abs() < 1e-12 && p.translation.vector.y == 2.0);
        assert_eq!(xyzw(&p.rotation), [0.0, 0.0, half, half]);
        for bad in [[0.0, 0.0, 0.0, 1.01], [0.0; 4], [f64::NAN, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, f64::INFINITY]] {
            assert!(rotation_from_xyzw(bad).is_err(), "{bad:?}");
        }
    }

    fn sample_pose() -> Pose {
        from_report_vector(&[12.0, -3.5, 250.0, 10.0, -25.0, 140.0])
    }

    #[test]
    fn exp_log_round_trip() {
        for xi in [
            Vector6::new(1.0, 2.0, 3.0, 0.1, -0.2, 0.3),
            Vector6::new(-50.0, 0.0, 7.0, 0.0, 0.0, 0.0),
            Vector6::new(0.0, 0.0, 0.0, 1e-9, 0.0, -2e-9),
            Vector6::new(5.0, 5.0, -5.0, 2.0, 1.0, -0.5),
        ] {
            let back = log(&exp(&xi));
            assert!((back - xi).norm() < 1e-9, "{xi:?} -> {back:?}");
        }
        let t = sample_pose();
        let again = exp(&log(&t));
        assert!((again.to_homogeneous() - t.to_homogeneous()).norm() < 1e-9);
    }

    #[test]
    fn exp_of_pure_rotation_about_axis_moves_points_on_a_circle() {
        // A screw with omega = (0,0,pi/2) and rho = (r*pi/2, 0, 0) is a quarter turn about the
        // z axis through (0, r, 0) ... checked on the origin, which goes to (r, r, 0).
        let r = 10.0;
        let xi = Vector6::new(r * PI / 2.0, 0.0, 0.0, 0.0, 0.0, PI / 2.0);
        let p = exp(&xi) * nalgebra::Point3::origin();
        assert!((p - nalgebra::Point3::new(r, r, 0.0)).norm() < 1e-9, "{p:?}");
    }

    #[test]
    fn report_vector_round_trip_and_order() {
        let v = [1.0, 2.0, 3.0, 30.0, 20.0, 10.0];
        let t = from_report_vector(&v);
        let back = to_report_vector(&t);
        for k in 0..6 {
            assert!((back[k] - v[k]).abs() < 1e-9);
        }
        // R = Rz(yaw) Ry(pitch) Rx(roll), built by hand.
        let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), 10f64.to_radians());
        let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), 20f64.to_radians());
        let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), 30f64.to_radians());
        let r = rz * ry * rx;
        assert!((r.matrix() - t.rotation.to_rotation_matrix().matrix()).norm() < 1e-12);
    }

    #[test]
    fn interpolation_is_linear_in_translation_and_geodesic_in_rotation() {
        let a = from_report_vector(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let b = from_report_vector(&[10.0, 20.0, -30.0, 0.0, 0.0, 90.0]);
        let m = interpolate(&a, 1_000, &b, 3_000, 1_500);
        let v = to_report_vector(&m);
        assert!((v[0] - 2.5).abs() < 1e-12 && (v[1] - 5.0).abs() < 1e-12 && (v[2] + 7.5).abs() < 1e-12);
        assert!((v[5] - 22.5).abs() < 1e-9);
        assert!(v[3].abs() < 1e-9 && v[4].abs() < 1e-9);
        let end = interpolate(&a, 1_000, &b, 3_000, 3_000);
        assert!((end.to_homogeneous() - b.to_homogeneous()).norm() < 1e-12);
    }

    #[test]
    fn geodesic_angle() {
        let a = UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3);
        let d = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.7);
        assert!((rotation_angle(&a, &(a * d)) - 0.7).abs() < 1e-12);
        let near_pi = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI - 1e-7);
        assert!((rotation_angle(&UnitQuaternion::identity(), &near_pi) - (PI - 1e-7)).abs() < 1e-9);
        assert!(rotation_angle(&a, &a) < 1e-15);
    }
}
