//! PLUS's reconstruction of float frames (`ElementType = MET_FLOAT` sequences): a float volume
//! out, as PLUS makes one. The pixels take the same places, cells and weights as 8-bit ones
//! ([`crate::splat`]'s pixel walks, fixed point or doubles by `Optimization`), the accumulation is
//! the same 16-bit buffer; only the value differs: never rounded to a whole grey level, blended
//! in single precision where PLUS's fixed-point path does so. Pure, one thread (a frame sequence
//! of floats is a small thing; every voxel still sees its pixels in PLUS's order).

use crate::compound::{Clip, Frame, Grid, PasteOptions, Positions, Slab, Volume, VoxelMask};
use crate::plus::{Compounding, Interpolation};
use crate::splat::{cell, fixed14_quotient, plus_round, visit_linear_plus, visit_nearest, Rows, Spot, VoxelStore};

/// One float frame: `width x height` pixels, rows packed, placed by `t_reference_pixel` as a
/// [`Frame`] is.
#[derive(Clone, Copy, Debug)]
pub struct FloatFrame<'a> {
    pub pixels: &'a [f32],
    pub width: usize,
    pub height: usize,
    pub t_reference_pixel: nalgebra::Matrix4<f64>,
}

/// A float voxel while it is pasted: the value so far and PLUS's 16-bit accumulation.
type FloatVoxel = (f32, u16);

/// Compounds float frames into `grid` as PLUS does for a float sequence; pixels below
/// `rejection` (PLUS's `PixelRejectionThreshold`) are left out. Reached means a non-zero
/// accumulation, as in PLUS.
#[allow(clippy::too_many_arguments)]
pub fn compound_float(
    grid: &Grid,
    frames: &[FloatFrame],
    clip: &Clip,
    rejection: Option<f64>,
    interpolation: Interpolation,
    compounding: Compounding,
    positions: Positions,
    options: PasteOptions,
) -> Volume<f32> {
    let mut voxels = vec![FloatVoxel::default(); grid.voxels()];
    let mut slab = Slab::new(grid, &mut voxels, 0, grid.dims[2]);
    for (i, f) in frames.iter().enumerate() {
        let clip = options.fans.map_or(*clip, |fans| fans[i].map_or(Clip { fan: None, ..*clip }, |fan| clip.with_fan(fan)));
        // The rows need only the frame's placement.
        let placed = Frame { pixels: &[], width: f.width, height: f.height, t_reference_pixel: f.t_reference_pixel };
        let rows = Rows::new(grid.origin, grid.spacing, &placed);
        let at = |x: usize, y: usize| y * f.width + x;
        let bright = |x: usize, y: usize| rejection.is_none_or(|t| f.pixels[at(x, y)] as f64 >= t);
        let importance = |x: usize, y: usize| options.mask.map_or(255, |m| m[at(x, y)]);
        match interpolation {
            Interpolation::NearestNeighbor => {
                let bright = |v: f32| rejection.is_none_or(|t| v as f64 >= t);
                visit_nearest(&rows, f.pixels, (f.width, f.height), &clip, positions, slab.planes(), bright, |x, y, v, index| {
                    if let Some(voxel) = slab.voxel(index) {
                        nearest_update(voxel, v, importance(x, y), compounding, positions);
                    }
                })
            }
            Interpolation::Linear => {
                let place = (positions, slab.planes(), grid.dims);
                visit_linear_plus(&rows, (f.width, f.height), &clip, place, bright, |x, y, spot| {
                    let (v, k) = (f.pixels[at(x, y)], importance(x, y));
                    match spot {
                        Spot::Fixed(b, w) => cell(&mut slab, b, |voxel, c| {
                            if w[c] != 0 {
                                fixed_update(voxel, w[c], v, k, compounding);
                            }
                        }),
                        Spot::Double(b, w) => cell(&mut slab, b, |voxel, c| {
                            if w[c] != 0.0 {
                                double_update(voxel, w[c], v, k, compounding);
                            }
                        }),
                    }
                })
            }
        }
    }
    let hit = VoxelMask::from_fn(voxels.len(), |i| voxels[i].1 != 0);
    let accumulation = options.keep_accumulation.then(|| voxels.iter().map(|v| v.1).collect());
    Volume { grid: *grid, values: voxels.iter().map(|v| v.0).collect(), hit, accumulation }
}

/// PLUS's nearest-neighbour update of a float voxel: the running mean in single precision (256
/// a pixel, or the mask byte, in the accumulation; past 65279 filtered with 255/256 and 1/256),
/// the maximum, or the latest. `NONE` adds 256 a pixel for MAXIMUM and LATEST where the
/// optimised paths set it.
fn nearest_update(voxel: &mut FloatVoxel, v: f32, importance: u8, compounding: Compounding, positions: Positions) {
    let (out, acc) = *voxel;
    let counted = |acc: u16| if positions == Positions::PlusNone { (acc as u32 + 256).min(65535) as u16 } else { 256 };
    match compounding {
        Compounding::Mean | Compounding::ImportanceMask => {
            let k = if compounding == Compounding::Mean { 256 } else { importance as u32 };
            if acc > 65279 {
                voxel.0 = (v as f64 * (1.0 / 256.0) + out as f64 * (255.0 / 256.0)) as f32;
            } else if k > 0 {
                let total = acc as u32 + k;
                voxel.0 = (v * k as f32 + out * acc as f32) / total as f32;
                voxel.1 = total.min(65535) as u16;
            }
        }
        Compounding::Maximum => {
            if v > out {
                voxel.0 = v;
            }
            voxel.1 = counted(acc);
        }
        Compounding::Latest => {
            voxel.0 = v;
            voxel.1 = counted(acc);
        }
    }
}

/// PLUS's fixed-point (`FULL`) trilinear update of a float voxel: the weight `w` in 14-bit raw
/// units, the blend in single precision with the weights turned to floats (exactly), no rounding
/// of the value; under IMPORTANCE_MASK PLUS's result goes through its fixed point on the way.
fn fixed_update(voxel: &mut FloatVoxel, w: i64, v: f32, importance: u8, compounding: Compounding) {
    let (out, acc) = (voxel.0, voxel.1 as i64);
    let real = |raw: i64| (raw as f64 / 16384.0) as f32;
    let weight = match compounding {
        Compounding::Mean => {
            let total = w + acc * 64;
            voxel.0 = (real(w) * v + real(acc * 64) * out) / real(total);
            total * 256
        }
        Compounding::Maximum if w >= 2048 && v > out => {
            voxel.0 = v;
            w * 256
        }
        Compounding::Latest if w >= 2048 => {
            voxel.0 = v;
            w * 256
        }
        Compounding::ImportanceMask if importance > 0 => {
            let k = importance as i64;
            let total = k * w + (acc << 14);
            let new = v * importance as f32 * real(w) / real(total);
            let old = real(fixed14_quotient((acc << 14) as f64 / total as f64)) * out;
            voxel.0 = real(((new + old) as f64 * 16384.0).round_ties_even() as i64);
            total
        }
        Compounding::Maximum | Compounding::Latest | Compounding::ImportanceMask => acc << 14,
    };
    voxel.1 = if weight < 65535 << 14 { ((weight + 8192) >> 14) as u16 } else { 65535 };
}

/// PLUS's double (`PARTIAL`, `NONE`) trilinear update of a float voxel: as the 8-bit one, the
/// blend kept as it comes (stored as a float) instead of rounded.
fn double_update(voxel: &mut FloatVoxel, w: f64, v: f32, importance: u8, compounding: Compounding) {
    let (out, acc, value) = (voxel.0 as f64, voxel.1 as f64, v as f64);
    let weight = match compounding {
        Compounding::Mean => {
            let old = acc / 256.0;
            let total = w + old;
            voxel.0 = ((w * value + old * out) / total) as f32;
            total * 256.0
        }
        Compounding::Maximum if w >= 0.125 && value > out => {
            voxel.0 = v;
            w * 256.0
        }
        Compounding::Latest if w >= 0.125 => {
            voxel.0 = v;
            w * 256.0
        }
        Compounding::ImportanceMask if importance > 0 => {
            let k = importance as f64;
            let total = k * w + acc;
            voxel.0 = ((value * k * w + out * acc) / total) as f32;
            total
        }
        Compounding::Maximum | Compounding::Latest | Compounding::ImportanceMask => acc,
    };
    voxel.1 = if weight < 65535.0 { plus_round(weight) as u16 } else { 65535 };
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compound::{compound_volume_with, grid_around};

    /// A few tilted frames of whole grey levels, as 8-bit frames and as float frames.
    fn frames() -> (Vec<u8>, Vec<f32>, Vec<nalgebra::Matrix4<f64>>) {
        let pixels: Vec<u8> = (0..50 * 40).map(|i| (i * 13 % 256) as u8).collect();
        let floats = pixels.iter().map(|&p| p as f32).collect();
        let poses = (0..6)
            .map(|k| {
                let r = nalgebra::Rotation3::from_euler_angles(0.3, 0.12 * k as f64, 0.2).to_homogeneous();
                let mut m = r * nalgebra::Matrix4::new_nonuniform_scaling(&nalgebra::Vector3::new(0.2, 0.2, 1.0));
                m[(0, 3)] = 0.3 * k as f64;
                m[(2, 3)] = 0.2 * k as f64;
                m
            })
            .collect();
        (pixels, floats, poses)
    }

    #[test]
    fn float_frames_of_whole_grey_levels_give_the_8_bit_volume_where_nothing_is_rounded() {
        let (pixels, floats, poses) = frames();
        let u8_frames: Vec<Frame> = poses.iter().map(|m| Frame { pixels: &pixels, width: 50, height: 40, t_reference_pixel: *m }).collect();
        let f_frames: Vec<FloatFrame> =
            poses.iter().map(|m| FloatFrame { pixels: &floats, width: 50, height: 40, t_reference_pixel: *m }).collect();
        let clip = Clip::from_rectangle([0, 0], [0, 0], 50, 40);
        let grid = grid_around(&u8_frames, &clip, [0.5; 3]).unwrap();
        for positions in [Positions::Fixed14, Positions::PlusPartial, Positions::PlusNone] {
            for interpolation in [Interpolation::NearestNeighbor, Interpolation::Linear] {
                for compounding in [Compounding::Maximum, Compounding::Latest, Compounding::Mean] {
                    let options = PasteOptions::default();
                    let bytes = compound_volume_with(&grid, &u8_frames, &clip, interpolation, compounding, positions, options, 1);
                    let float = compound_float(&grid, &f_frames, &clip, None, interpolation, compounding, positions, options);
                    let case = format!("{positions:?} {interpolation:?} {compounding:?}");
                    assert!(bytes.hit == float.hit, "{case}: the same voxels reached");
                    let worst = bytes.values.iter().zip(&float.values).map(|(a, b)| (*a as f32 - b).abs()).fold(0.0, f32::max);
                    if compounding == Compounding::Mean && interpolation == Interpolation::NearestNeighbor {
                        // PLUS truncates an 8-bit nearest-neighbour mean at every pixel, and the
                        // losses add up (by about a quarter of a level a pixel); a float mean has none.
                        assert!(worst > 1.0, "{case}: {worst}");
                        assert!(
                            bytes.values.iter().zip(&float.values).all(|(a, b)| *a as f32 <= b + 1e-3),
                            "{case}: truncation only lowers"
                        );
                    } else if compounding == Compounding::Mean {
                        // A trilinear mean is rounded at every pixel (half up): unbiased, but a voxel
                        // that many pixels of tiny weight reach takes as many roundings.
                        let reached = bytes.hit.count() as f32;
                        let mean = bytes.values.iter().zip(&float.values).map(|(a, b)| (*a as f32 - b).abs()).sum::<f32>() / reached;
                        assert!(mean < 1.0 && worst > 0.0 && worst < 10.0, "{case}: mean {mean}, worst {worst}");
                        assert!(float.values.iter().any(|v| v.fract() != 0.0), "{case}: a float mean has fractions");
                    } else {
                        assert_eq!(worst, 0.0, "{case}: maximum and latest take whole pixels");
                    }
                }
            }
        }
        // Pixels under the rejection threshold are left out.
        let dark = compound_float(
            &grid,
            &f_frames,
            &clip,
            Some(128.0),
            Interpolation::Linear,
            Compounding::Maximum,
            Positions::Fixed14,
            PasteOptions::default(),
        );
        assert!(dark.values.iter().all(|&v| v == 0.0 || v >= 128.0));
    }
}
