//! The forearm phantom, in the board frame: an elliptic cylinder of tissue lying along the board's
//! x axis (skin, subcutaneous fat, fibrous muscle), two bones that cast acoustic shadows, and two
//! arteries as gently curving tubes of radius 1.2-1.6 mm. Everything is a closed-form function of
//! 3-D position, so every image of the same place shows the same anatomy.

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use crate::rng::{mix, unit, Rng};

/// What lies at a point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tissue {
    /// Above the skin: gel and air, no echo.
    Outside,
    Skin,
    Fat,
    Muscle,
    /// The bright cortical surface (top 0.6 mm of a bone).
    BoneSurface,
    BoneInterior,
    VesselWall,
    /// Blood: anechoic. Index of the vessel.
    Lumen(u8),
}

/// An artery: centreline `y(x) = y0 + ay sin(2 pi x / ly + py)`, `z(x)` likewise, radius `r`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Vessel {
    pub name: String,
    pub radius_mm: f64,
    pub y0: f64,
    pub ay: f64,
    pub ly: f64,
    pub py: f64,
    pub z0: f64,
    pub az: f64,
    pub lz: f64,
    pub pz: f64,
}

impl Vessel {
    /// Centreline point at `x`, and its derivative (dy/dx, dz/dx).
    pub fn centre(&self, x: f64) -> ([f64; 3], [f64; 2]) {
        let wy = std::f64::consts::TAU / self.ly;
        let wz = std::f64::consts::TAU / self.lz;
        (
            [x, self.y0 + self.ay * (wy * x + self.py).sin(), self.z0 + self.az * (wz * x + self.pz).sin()],
            [self.ay * wy * (wy * x + self.py).cos(), self.az * wz * (wz * x + self.pz).cos()],
        )
    }

    /// Steepest slope of the centreline against x (bounds how far the nearest point can be from x = p.x).
    fn max_slope(&self) -> f64 {
        let t = std::f64::consts::TAU;
        ((self.ay * t / self.ly).powi(2) + (self.az * t / self.lz).powi(2)).sqrt()
    }

    /// False when `p` is certainly further than `reach` from the centreline: the distance within
    /// the cross-section at x = p.x shrinks at most by 1/sqrt(1 + slope^2) to the true distance.
    pub fn may_reach(&self, p: &Point3<f64>, reach: f64) -> bool {
        let (c, _) = self.centre(p.x);
        let d2 = (p.y - c[1]).powi(2) + (p.z - c[2]).powi(2);
        d2 <= reach * reach * (1.0 + self.max_slope().powi(2)) * 1.0001
    }

    /// Distance from `p` to the centreline (Newton on the squared distance, from x = p.x).
    pub fn distance(&self, p: &Point3<f64>) -> f64 {
        let mut x = p.x;
        for _ in 0..3 {
            let (c, d) = self.centre(x);
            let g = -(p.x - c[0]) - (p.y - c[1]) * d[0] - (p.z - c[2]) * d[1];
            let h = 1.0 + d[0] * d[0] + d[1] * d[1];
            x -= g / h;
        }
        let (c, _) = self.centre(x);
        ((p.x - c[0]).powi(2) + (p.y - c[1]).powi(2) + (p.z - c[2]).powi(2)).sqrt()
    }
}

/// A bone: an elliptic cylinder along x.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bone {
    pub name: String,
    pub y: f64,
    pub z: f64,
    pub half_width_mm: f64,
    pub half_height_mm: f64,
}

/// The whole phantom, as written to `/gt/phantom`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Phantom {
    /// Middle of the arm along x, its axis' y and z (board frame, mm).
    pub arm_centre: [f64; 3],
    /// Extent along x.
    pub arm_x_range: [f64; 2],
    /// Half-axes of the skin's elliptic cross-section (y, z), mm.
    pub arm_half_width_mm: f64,
    pub arm_half_height_mm: f64,
    pub skin_mm: f64,
    pub fat_mm: f64,
    pub bones: Vec<Bone>,
    pub vessels: Vec<Vessel>,
    /// Seed of the tissue texture.
    pub texture_seed: u64,
}

impl Phantom {
    pub fn new(seed: u64) -> Self {
        let mut r = Rng::new(seed, 0x5048_414e);
        let (y0, z0) = (370.0, -32.0);
        let (a, b) = (r.range(32.0, 36.0), r.range(28.0, 31.0));
        let top = z0 - b;
        let mut vessel = |name: &str, side: f64| Vessel {
            name: name.into(),
            radius_mm: r.range(1.2, 1.6),
            y0: y0 + side * r.range(4.0, 9.0),
            ay: r.range(1.0, 3.0),
            ly: r.range(70.0, 140.0),
            py: r.range(0.0, std::f64::consts::TAU),
            z0: top + r.range(8.0, 15.0),
            az: r.range(0.5, 2.0),
            lz: r.range(80.0, 160.0),
            pz: r.range(0.0, std::f64::consts::TAU),
        };
        let vessels = vec![vessel("radial_artery", -1.0), vessel("ulnar_artery", 1.0)];
        let bones = vec![
            Bone { name: "radius".into(), y: y0 - 11.0, z: z0 + 7.0, half_width_mm: 7.5, half_height_mm: 6.0 },
            Bone { name: "ulna".into(), y: y0 + 11.0, z: z0 + 8.0, half_width_mm: 6.5, half_height_mm: 5.5 },
        ];
        Phantom {
            arm_centre: [385.0, y0, z0],
            arm_x_range: [80.0, 690.0],
            arm_half_width_mm: a,
            arm_half_height_mm: b,
            skin_mm: 1.5,
            fat_mm: r.range(3.0, 5.0),
            bones,
            vessels,
            texture_seed: r.next_u64() >> 12,
        }
    }

    /// Height of the skin's top surface at `y` (z is into the board, so the top is the minimum).
    pub fn skin_z(&self, y: f64) -> f64 {
        let u = ((y - self.arm_centre[1]) / self.arm_half_width_mm).clamp(-0.999, 0.999);
        self.arm_centre[2] - self.arm_half_height_mm * (1.0 - u * u).sqrt()
    }

    /// `(z, dz/dy)` of the skin's top surface at `y`.
    pub fn skin_slope(&self, y: f64) -> (f64, f64) {
        let h = 1e-3;
        (self.skin_z(y), (self.skin_z(y + h) - self.skin_z(y - h)) / (2.0 * h))
    }

    /// Normalised elliptic radius of the arm cross-section at `p` (1 on the skin).
    fn arm_radius(&self, p: &Point3<f64>) -> f64 {
        let dy = (p.y - self.arm_centre[1]) / self.arm_half_width_mm;
        let dz = (p.z - self.arm_centre[2]) / self.arm_half_height_mm;
        (dy * dy + dz * dz).sqrt()
    }

    /// Whether a point is inside the arm (for the cameras: the arm hides the board under it).
    pub fn inside_arm(&self, p: &Point3<f64>) -> bool {
        p.x >= self.arm_x_range[0] && p.x <= self.arm_x_range[1] && self.arm_radius(p) <= 1.0
    }

    pub fn tissue(&self, p: &Point3<f64>) -> Tissue {
        if !self.inside_arm(p) {
            return Tissue::Outside;
        }
        for (i, v) in self.vessels.iter().enumerate() {
            if !v.may_reach(p, v.radius_mm + 0.35) {
                continue;
            }
            let d = v.distance(p);
            if d < v.radius_mm {
                return Tissue::Lumen(i as u8);
            }
            if d < v.radius_mm + 0.35 {
                return Tissue::VesselWall;
            }
        }
        for b in &self.bones {
            let dy = (p.y - b.y) / b.half_width_mm;
            let dz = (p.z - b.z) / b.half_height_mm;
            let rho = (dy * dy + dz * dz).sqrt();
            if rho <= 1.0 {
                let depth_in = (1.0 - rho) * b.half_height_mm;
                return if depth_in < 0.6 { Tissue::BoneSurface } else { Tissue::BoneInterior };
            }
        }
        let depth = (1.0 - self.arm_radius(p)) * self.arm_half_height_mm;
        if depth < self.skin_mm {
            Tissue::Skin
        } else if depth < self.skin_mm + self.fat_mm {
            Tissue::Fat
        } else {
            Tissue::Muscle
        }
    }

    /// Mean backscatter amplitude at `p` (before speckle), with the fibrous texture of muscle
    /// (fibres run along the arm, so the texture varies slowly in x) and fat lobules.
    pub fn echogenicity(&self, p: &Point3<f64>, tissue: Tissue) -> f64 {
        match tissue {
            Tissue::Outside => 0.0,
            Tissue::Skin => 1.5,
            Tissue::Fat => 0.35 * (0.7 + 0.6 * value_noise(self.texture_seed ^ 1, p.x / 6.0, p.y / 1.5, p.z / 1.5)),
            Tissue::Muscle => {
                let fibres = value_noise(self.texture_seed, p.x / 25.0, p.y / 0.9, p.z / 0.5);
                0.55 * (0.55 + 0.9 * fibres)
            }
            Tissue::BoneSurface => 3.0,
            Tissue::BoneInterior => 0.05,
            Tissue::VesselWall => 1.6,
            Tissue::Lumen(_) => 0.02,
        }
    }

    /// The description written to `/gt/phantom`.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("phantom serialises")
    }
}

/// Smooth value noise in [0, 1] on the integer lattice of `(x, y, z)`.
pub fn value_noise(seed: u64, x: f64, y: f64, z: f64) -> f64 {
    let (xi, yi, zi) = (x.floor(), y.floor(), z.floor());
    let (fx, fy, fz) = (x - xi, y - yi, z - zi);
    let s = |t: f64| t * t * (3.0 - 2.0 * t);
    let (sx, sy, sz) = (s(fx), s(fy), s(fz));
    // One mixing round per lattice point: texture needs no more than that.
    let corner = |dx: i64, dy: i64, dz: i64| {
        let key = seed
            ^ ((xi as i64 + dx) as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)
            ^ ((yi as i64 + dy) as u64).wrapping_mul(0xc2b2_ae3d_27d4_eb4f)
            ^ ((zi as i64 + dz) as u64).wrapping_mul(0x1656_67b1_9e37_79f9);
        unit(mix(key))
    };
    let lerp = |a: f64, b: f64, t: f64| a + (b - a) * t;
    let x00 = lerp(corner(0, 0, 0), corner(1, 0, 0), sx);
    let x10 = lerp(corner(0, 1, 0), corner(1, 1, 0), sx);
    let x01 = lerp(corner(0, 0, 1), corner(1, 0, 1), sx);
    let x11 = lerp(corner(0, 1, 1), corner(1, 1, 1), sx);
    lerp(lerp(x00, x10, sy), lerp(x01, x11, sy), sz)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layers_from_the_skin_down() {
        let ph = Phantom::new(5);
        let y = ph.arm_centre[1];
        let top = ph.skin_z(y);
        let at = |depth: f64| ph.tissue(&Point3::new(ph.arm_centre[0], y, top + depth));
        assert_eq!(at(-1.0), Tissue::Outside);
        assert_eq!(at(0.5), Tissue::Skin);
        assert_eq!(at(ph.skin_mm + 1.0), Tissue::Fat);
        assert!(matches!(at(ph.skin_mm + ph.fat_mm + 1.0), Tissue::Muscle | Tissue::Lumen(_) | Tissue::VesselWall));
    }

    #[test]
    fn vessel_distance_is_the_true_distance_to_the_curve() {
        let ph = Phantom::new(2);
        for v in &ph.vessels {
            assert!((1.2..1.6).contains(&v.radius_mm));
            let (c, _) = v.centre(300.0);
            // Points offset in the cross-section plane: brute-force distance over the curve.
            let p = Point3::new(c[0] + 0.3, c[1] + 1.0, c[2] - 0.5);
            let brute = (0..20001)
                .map(|i| {
                    let (q, _) = v.centre(290.0 + i as f64 * 0.001);
                    ((p.x - q[0]).powi(2) + (p.y - q[1]).powi(2) + (p.z - q[2]).powi(2)).sqrt()
                })
                .fold(f64::MAX, f64::min);
            assert!((v.distance(&p) - brute).abs() < 1e-4, "{} vs {brute}", v.distance(&p));
            assert!(matches!(ph.tissue(&Point3::new(c[0], c[1], c[2])), Tissue::Lumen(_)));
        }
    }

    #[test]
    fn description_round_trips() {
        let ph = Phantom::new(11);
        let back: Phantom = toml::from_str(&ph.to_toml()).unwrap();
        assert_eq!(back, ph);
    }
}
