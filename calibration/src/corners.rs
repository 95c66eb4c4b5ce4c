//! Tag corners refined for calibration: each corner as the intersection of its two edges fitted
//! only near it, on linearised intensities.
//!
//! The tracker's corners come from lines fitted along whole tag edges in the camera's
//! gamma-encoded pixels. Two things bias them at the tenth-of-a-pixel level that calibration
//! cares about: a wide-angle lens bends a long edge (so whole-edge lines miss the corner), and the
//! gamma curve moves an edge's steepest intensity step towards its dark side (so every tag looks
//! smaller). Here each corner's two edges are located along their normals over a short stretch
//! next to the corner, where the lens bends them little, after undoing the gamma curve.

use sonotrack_shared::image::GrayView;
use sonotrack_vision::detect::TagDetection;

/// Tuning of the refinement.
#[derive(Clone, Copy, Debug)]
pub struct CornerOptions {
    /// Pixel value = linear^(1/gamma); 1 leaves intensities as they are.
    pub gamma: f64,
    /// Tags with an edge shorter than this (px) are left out.
    pub min_edge_px: f64,
    /// How far along each edge from the corner its samples reach, as a fraction of the edge.
    pub reach_fraction: f64,
    /// A refined corner further than this from the detector's (px) drops its tag.
    pub max_move_px: f64,
}

impl Default for CornerOptions {
    fn default() -> Self {
        CornerOptions { gamma: 2.2, min_edge_px: 16.0, reach_fraction: 0.4, max_move_px: 1.5 }
    }
}

fn sample(img: &GrayView, lut: &[f64; 256], x: f64, y: f64) -> Option<f64> {
    let (x0, y0) = (x.floor(), y.floor());
    if x0 < 0.0 || y0 < 0.0 || x0 + 1.0 >= img.width as f64 || y0 + 1.0 >= img.height as f64 {
        return None;
    }
    let (fx, fy) = (x - x0, y - y0);
    let (c, r) = (x0 as usize, y0 as usize);
    let p = |cc: usize, rr: usize| lut[img.data[rr * img.stride as usize + cc] as usize];
    Some((p(c, r) * (1.0 - fx) + p(c + 1, r) * fx) * (1.0 - fy) + (p(c, r + 1) * (1.0 - fx) + p(c + 1, r + 1) * fx) * fy)
}

/// Where the step lies along the normal through `p` (`±reach` px): the centroid of the
/// derivative, as an offset along `n`. In linear intensity that is where the step is whatever
/// the blur, and unlike the squared derivative it does not lean towards whichever pixel the
/// edge happens to cross most steeply.
fn step_offset(img: &GrayView, lut: &[f64; 256], p: [f64; 2], n: [f64; 2], reach: f64) -> Option<f64> {
    const STEP: f64 = 0.25;
    let k = (reach / STEP) as i64;
    let vals: Vec<f64> =
        (-k - 1..=k + 1).map(|i| sample(img, lut, p[0] + n[0] * i as f64 * STEP, p[1] + n[1] * i as f64 * STEP)).collect::<Option<_>>()?;
    let (mut sw, mut st) = (0.0, 0.0);
    for i in 1..vals.len() - 1 {
        let d = (vals[i + 1] - vals[i - 1]) / (2.0 * STEP);
        sw += d;
        st += d * (i as f64 - k as f64 - 1.0) * STEP;
    }
    // A step needs a contrast of a few per cent of full scale to be located at all.
    (sw.abs() * 2.0 * reach > 0.02).then(|| st / sw)
}

/// A line through edge points: centroid and unit direction (total least squares).
fn fit_line(pts: &[[f64; 2]]) -> Option<([f64; 2], [f64; 2])> {
    if pts.len() < 3 {
        return None;
    }
    let n = pts.len() as f64;
    let c = pts.iter().fold([0.0, 0.0], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n]);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    Some((c, [angle.cos(), angle.sin()]))
}

fn intersect(a: ([f64; 2], [f64; 2]), b: ([f64; 2], [f64; 2])) -> Option<[f64; 2]> {
    let den = a.1[0] * b.1[1] - a.1[1] * b.1[0];
    if den.abs() < 0.2 {
        return None;
    }
    let t = ((b.0[0] - a.0[0]) * b.1[1] - (b.0[1] - a.0[1]) * b.1[0]) / den;
    Some([a.0[0] + t * a.1[0], a.0[1] + t * a.1[1]])
}

/// The edge from corner `from` towards `to`, located near `from`.
fn local_edge(img: &GrayView, lut: &[f64; 256], from: [f64; 2], to: [f64; 2], opts: &CornerOptions) -> Option<([f64; 2], [f64; 2])> {
    let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
    let len = dx.hypot(dy);
    let (ux, uy) = (dx / len, dy / len);
    let n = [-uy, ux];
    // Inside the black border, one code cell (an eighth of the edge) in, the data bits begin:
    // the search must not reach their edges.
    let reach = (0.4 * len / 8.0).min(2.5);
    // Start clear of the other edge's blur at the corner itself.
    let s0 = reach + 1.5;
    let s1 = opts.reach_fraction * len;
    let count = ((s1 - s0) / 0.75).floor() as usize;
    let pts: Vec<[f64; 2]> = (0..=count)
        .filter_map(|i| {
            let s = s0 + i as f64 * 0.75;
            let p = [from[0] + ux * s, from[1] + uy * s];
            step_offset(img, lut, p, n, reach).map(|o| [p[0] + n[0] * o, p[1] + n[1] * o])
        })
        .collect();
    (pts.len() * 2 > count).then(|| fit_line(&pts)).flatten()
}

/// Refines every detection's corners; tags too small or whose refinement fails are left out.
pub fn refine_corners(img: &GrayView, detections: &[TagDetection], opts: &CornerOptions) -> Vec<TagDetection> {
    let mut lut = [0.0; 256];
    for (i, v) in lut.iter_mut().enumerate() {
        *v = (i as f64 / 255.0).powf(opts.gamma);
    }
    detections
        .iter()
        .filter_map(|d| {
            let c = d.corners;
            if (0..4).any(|k| (c[k][0] - c[(k + 1) % 4][0]).hypot(c[k][1] - c[(k + 1) % 4][1]) < opts.min_edge_px) {
                return None;
            }
            let mut out = c;
            for k in 0..4 {
                let next = local_edge(img, &lut, c[k], c[(k + 1) % 4], opts)?;
                let prev = local_edge(img, &lut, c[k], c[(k + 3) % 4], opts)?;
                let p = intersect(next, prev)?;
                if (p[0] - c[k][0]).hypot(p[1] - c[k][1]) > opts.max_move_px {
                    return None;
                }
                out[k] = p;
            }
            Some(TagDetection { corners: out, ..d.clone() })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dark square on white, blurred in linear light and gamma-encoded like a webcam.
    fn square(corners: [[f64; 2]; 4], size: usize) -> Vec<u8> {
        let inside = |x: f64, y: f64| {
            (0..4).all(|k| {
                let (a, b) = (corners[k], corners[(k + 1) % 4]);
                (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0]) >= 0.0
            })
        };
        let mut px = vec![0u8; size * size];
        let ss = 8;
        for r in 0..size {
            for c in 0..size {
                // Box-filtered area coverage: the pixel's footprint, linear light.
                let mut lin = 0.0;
                for i in 0..ss {
                    for j in 0..ss {
                        let (x, y) = (c as f64 - 0.5 + (i as f64 + 0.5) / ss as f64, r as f64 - 0.5 + (j as f64 + 0.5) / ss as f64);
                        lin += if inside(x, y) { 0.05 } else { 0.9 };
                    }
                }
                lin /= (ss * ss) as f64;
                px[r * size + c] = (255.0 * lin.powf(1.0 / 2.2)).round() as u8;
            }
        }
        px
    }

    #[test]
    fn corners_of_a_gamma_encoded_square_land_on_its_geometry() {
        let truth = [[20.3, 18.7], [70.9, 22.1], [67.4, 71.6], [17.2, 66.8]];
        let img = square(truth, 96);
        let view = GrayView::packed(96, 96, &img).unwrap();
        let rough = truth.map(|p| [p[0] + 0.4, p[1] - 0.3]);
        let d = TagDetection { id: 3, corners: rough, decision_margin: None };
        let out = refine_corners(&view, &[d], &CornerOptions::default());
        assert_eq!(out.len(), 1);
        for (p, t) in out[0].corners.iter().zip(&truth) {
            let e = (p[0] - t[0]).hypot(p[1] - t[1]);
            assert!(e < 0.05, "{p:?} vs {t:?}: {e}");
        }
    }
}
