//! A PLUS tracked sequence reconstructed with a PLUS configuration: each frame's
//! `ImageToReference` resolved from the sequence's transforms and the configuration's fixed ones
//! (frames whose transforms are not OK are skipped and counted), the grid PLUS would choose, the
//! frames pasted, the holes filled.

use nalgebra::Matrix4;

use crate::compound::{
    compound_volume_with, detect_fan_angles, fill_holes, grid_around_with, working_bytes, Clip, Fan, Frame, Grid, PasteOptions, Positions,
    VoxelMask,
};
use crate::float::{compound_float, FloatFrame};
use crate::plus::{resolve, PlusConfig, PlusError, ReconstructionConfig, TrackedSequence};
use crate::plus::{Compounding, HoleFilling};

/// What a reconstruction made.
pub struct Reconstruction {
    pub grid: Grid,
    /// The 8-bit volume (empty for float frames).
    pub values: Vec<u8>,
    /// The float volume of a `MET_FLOAT` sequence, as PLUS makes it.
    pub float_values: Option<Vec<f32>>,
    /// Voxels a pixel reached.
    pub reached: VoxelMask,
    pub frames_used: usize,
    /// Frames left out: no valid `ImageToReference` (a transform whose status is not OK), or an
    /// image whose status is not OK.
    pub frames_skipped: usize,
    /// Voxels a pixel reached, and holes filled.
    pub voxels_hit: usize,
    pub holes_filled: usize,
}

/// The largest deviation of a matrix's rotation part from a rotation (`|R^T R - I|`).
fn rigidity_error(m: &Matrix4<f64>) -> f64 {
    let r = m.fixed_view::<3, 3>(0, 0);
    (r.transpose() * r - nalgebra::Matrix3::identity()).abs().max()
}

pub fn reconstruct(sequence: &TrackedSequence, config: &PlusConfig, threads: usize) -> Result<Reconstruction, PlusError> {
    let r = &config.reconstruction;
    let bad = |what: String| PlusError::Content { file: sequence.file.clone(), what };
    let mut matrices = Vec::new();
    let mut skipped = 0;
    for (k, f) in sequence.frames.iter().enumerate() {
        for (name, m) in &f.transforms {
            if rigidity_error(m) > 1e-3 {
                return Err(bad(format!("frame {k}: {name} is not rigid (|R^T R - I| = {:.2e})", rigidity_error(m))));
            }
        }
        match resolve(&r.image_frame, &r.reference_frame, &config.transforms, &f.transforms) {
            Some(m) if f.image_ok => matrices.push((k, m)),
            _ => skipped += 1,
        }
    }
    if matrices.is_empty() {
        return Err(bad(format!(
            "no frame has a valid {}To{} transform and image ({} frames; transforms and images not OK are skipped)",
            r.image_frame,
            r.reference_frame,
            sequence.frames.len()
        )));
    }
    // A float sequence's frames carry their placement here and their pixels beside.
    let bytes = |k: usize| if sequence.float_pixels.is_some() { &[][..] } else { sequence.frame_pixels(k) };
    let frames: Vec<Frame> = matrices
        .iter()
        .map(|(k, m)| Frame { pixels: bytes(*k), width: sequence.width, height: sequence.height, t_reference_pixel: *m })
        .collect();
    // As PLUS: the grid from every valid frame, then frames 0, n, 2n ... of the sequence pasted.
    let kept: Vec<usize> = (0..matrices.len()).filter(|&i| matrices[i].0 % r.skip_interval == 0).collect();
    if kept.is_empty() {
        return Err(bad(format!("SkipInterval {} leaves no valid frame to paste", r.skip_interval)));
    }
    let pasted: Vec<Frame> = kept.iter().map(|&i| frames[i]).collect();
    let floats: Option<Vec<FloatFrame>> = sequence.float_pixels.as_ref().map(|_| {
        kept.iter()
            .map(|&i| FloatFrame {
                pixels: sequence.frame_floats(matrices[i].0).expect("a float sequence"),
                width: sequence.width,
                height: sequence.height,
                t_reference_pixel: matrices[i].1,
            })
            .collect()
    });
    let mut out = compound_into(&frames, &pasted, floats.as_deref(), r, threads).map_err(bad)?;
    out.frames_skipped = skipped;
    Ok(out)
}

/// Compounds frames (all of one size) with the settings of a `VolumeReconstruction` element.
pub fn compound(frames: &[Frame], r: &ReconstructionConfig, threads: usize) -> Result<Reconstruction, String> {
    compound_into(frames, frames, None, r, threads)
}

/// Compounds `pasted` on the grid around `extent` (PLUS's grid from every frame); with `floats`
/// (the same frames' float pixels, in order) into a float volume.
fn compound_into(
    extent: &[Frame],
    pasted: &[Frame],
    floats: Option<&[FloatFrame]>,
    r: &ReconstructionConfig,
    threads: usize,
) -> Result<Reconstruction, String> {
    let Some(first) = extent.first() else { return Err("no frames to compound".into()) };
    let clip = Clip::from_rectangle(r.clip_origin, r.clip_size, first.width, first.height);
    let grid = grid_around_with(extent, &clip, r.spacing_mm, r.recompute_spacing).expect("frames");
    if r.output_origin.is_some() || r.output_extent.is_some() {
        // PLUS's offline reconstruction sets both from the frames, whatever the file says.
        tracing::info!("OutputOrigin and OutputExtent are for live reconstruction: the grid is the frames' bounds, as PLUS makes it");
    }
    let clip = match r.pixel_rejection_threshold {
        Some(t) => clip.rejecting_below(t),
        None => clip,
    };
    let clip = match r.fan {
        Some(f) => clip.with_fan(f),
        None => clip,
    };
    let mask = match &r.importance_mask {
        Some(path) => {
            let mask = read_importance_mask(path, first.width, first.height)?;
            if let Some(f) = pasted.iter().find(|f| f.width * f.height != mask.len()) {
                return Err(format!("ImportanceMaskFilename {}: the mask is {}x{}, a frame {}x{}", path.display(), first.width, first.height, f.width, f.height));
            }
            Some(mask)
        }
        None if r.compounding == Compounding::ImportanceMask => {
            return Err("CompoundingMode=\"IMPORTANCE_MASK\" needs ImportanceMaskFilename in the device set or --importance-mask-file (a PNG of the frames' size)".into())
        }
        None => None,
    };
    // PLUS's fan-angle detection: each frame's own sector; a frame with none is not pasted.
    let (kept, fans): (Vec<usize>, Option<Vec<Option<Fan>>>) = match (r.fan_detection, r.fan) {
        (Some(detection), Some(fan)) => {
            let found: Vec<(usize, Option<Fan>)> = (0..pasted.len())
                .filter_map(|i| {
                    let f = &pasted[i];
                    let angles = match floats {
                        Some(floats) => detect_fan_angles(floats[i].pixels, f.width, f.height, &fan, &detection),
                        None => detect_fan_angles(f.pixels, f.width, f.height, &fan, &detection),
                    }?;
                    Some((i, Some(Fan { angles_deg: angles, ..fan })))
                })
                .collect();
            let (kept, fans) = found.into_iter().unzip();
            (kept, Some(fans))
        }
        // Without FanAnglesDeg PLUS finds every frame empty.
        (Some(_), None) => (Vec::new(), None),
        (None, _) => ((0..pasted.len()).collect(), None),
    };
    let pasted: Vec<Frame> = kept.iter().map(|&i| pasted[i]).collect();
    let floats: Option<Vec<FloatFrame>> = floats.map(|f| kept.iter().map(|&i| f[i]).collect());
    let positions = r.positions;
    check_memory(&grid, r, positions, floats.is_some(), threads)?;
    let options = PasteOptions {
        fans: fans.as_deref(),
        mask: mask.as_deref(),
        keep_accumulation: r.fill_holes.iter().any(|k| matches!(k, HoleFilling::GaussianAccumulation { .. })),
    };
    if let Some(floats) = floats {
        let mut volume =
            compound_float(&grid, &floats, &clip, r.pixel_rejection_threshold, r.interpolation, r.compounding, positions, options);
        let voxels_hit = volume.hit.count();
        let holes_filled = if r.fill_holes.is_empty() { 0 } else { fill_holes(&mut volume, &r.fill_holes) };
        return Ok(Reconstruction {
            grid,
            values: Vec::new(),
            float_values: Some(volume.values),
            reached: volume.hit,
            frames_used: pasted.len(),
            frames_skipped: 0,
            voxels_hit,
            holes_filled,
        });
    }
    let mut volume = compound_volume_with(&grid, &pasted, &clip, r.interpolation, r.compounding, positions, options, threads);
    let voxels_hit = volume.hit.count();
    let holes_filled = if r.fill_holes.is_empty() { 0 } else { fill_holes(&mut volume, &r.fill_holes) };
    Ok(Reconstruction {
        grid,
        values: volume.values,
        float_values: None,
        reached: volume.hit,
        frames_used: pasted.len(),
        frames_skipped: 0,
        voxels_hit,
        holes_filled,
    })
}

/// PLUS's importance mask: an 8-bit grey PNG of the frames' size, its rows top to bottom as the
/// frames' (PLUS reads it and flips it so).
fn read_importance_mask(path: &std::path::Path, width: usize, height: usize) -> Result<Vec<u8>, String> {
    let name = path.display();
    let file = std::fs::File::open(path).map_err(|e| format!("ImportanceMaskFilename {name}: {e}"))?;
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    decoder.set_transformations(png::Transformations::IDENTITY);
    let mut reader = decoder.read_info().map_err(|e| format!("ImportanceMaskFilename {name}: not a PNG ({e})"))?;
    let info = reader.info();
    if info.color_type != png::ColorType::Grayscale || info.bit_depth != png::BitDepth::Eight {
        return Err(format!(
            "ImportanceMaskFilename {name}: {:?} at {:?} bits; expected 8-bit grey, one channel (PLUS pastes nothing with any other)",
            info.color_type, info.bit_depth
        ));
    }
    if (info.width as usize, info.height as usize) != (width, height) {
        return Err(format!("ImportanceMaskFilename {name}: {}x{} pixels; the frames are {width}x{height}", info.width, info.height));
    }
    let mut pixels = vec![0u8; reader.output_buffer_size()];
    let frame = reader.next_frame(&mut pixels).map_err(|e| format!("ImportanceMaskFilename {name}: {e}"))?;
    pixels.truncate(frame.buffer_size());
    Ok(pixels)
}

/// Refuses a grid the machine cannot hold: the 8-bit volume, its 1-bit mask and the threads'
/// accumulation buffers (for float frames: the float volume and one float voxel and weight for
/// every voxel of the grid, pasted at once).
fn check_memory(grid: &Grid, r: &ReconstructionConfig, positions: Positions, float: bool, threads: usize) -> Result<(), String> {
    let working = if float {
        grid.voxels().saturating_mul(4 + std::mem::size_of::<(f32, u16)>())
    } else {
        grid.voxels() + working_bytes(grid, r.interpolation, r.compounding, positions, threads)
    };
    let need = working.saturating_add(grid.voxels().div_ceil(8)) as u64;
    let available = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|m| m.lines().find(|l| l.starts_with("MemAvailable:")).and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok()))
        .map(|kib| kib * 1024);
    match available {
        Some(a) if need > a => Err(format!(
            "a {}x{}x{} grid at {:?} mm needs {:.1} GiB, {:.1} GiB are available: use a coarser OutputSpacing",
            grid.dims[0],
            grid.dims[1],
            grid.dims[2],
            grid.spacing,
            need as f64 / (1u64 << 30) as f64,
            a as f64 / (1u64 << 30) as f64
        )),
        _ => Ok(()),
    }
}
