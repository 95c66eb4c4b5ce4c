//! PLUS's inputs: a tracked sequence (`.igs.mha`, `.mhd`, or `.seq.nrrd` / `.nhdr`, with per-frame
//! `Seq_FrameNNNN_<From>To<To>Transform`, its `...TransformStatus`, `Timestamp` and image status)
//! and a device-set configuration (`CoordinateDefinitions` and the `VolumeReconstruction` element). Every attribute of the element we accept behaves as
//! in PLUS; one we do not support is an error naming it, never ignored.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::Matrix4;

use crate::metaimage::{read_sequence_nrrd, MetaImage, MetaImageError};

/// Why PLUS input could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum PlusError {
    #[error(transparent)]
    MetaImage(#[from] MetaImageError),
    #[error("{file}: {what}")]
    Content { file: String, what: String },
}

/// One frame of a tracked sequence.
#[derive(Clone, Debug)]
pub struct TrackedFrame {
    pub timestamp_s: f64,
    /// `FromToTo` name -> matrix, for the transforms whose status is OK.
    pub transforms: HashMap<String, Matrix4<f64>>,
    /// Transforms present but not OK.
    pub invalid: Vec<String>,
    /// False when the frame's image status (`ImageStatus` in MetaImage, `Status` in NRRD) is not
    /// OK: PLUS keeps no image for it.
    pub image_ok: bool,
}

/// A PLUS tracked sequence: frames of `width x height` pixels, rows along y, 8-bit in `pixels`
/// or, for a `MET_FLOAT` sequence, float in `float_pixels` (and `pixels` empty).
#[derive(Clone, Debug)]
pub struct TrackedSequence {
    pub file: String,
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<u8>,
    pub float_pixels: Option<Vec<f32>>,
    pub frames: Vec<TrackedFrame>,
    /// The reference frame's space where the sequence says it ([`REFERENCE_SPACE_FIELD`]: our
    /// recordings of a sonotrack stream, whose board is RAS); PLUS's own sequences do not, and
    /// their reference is taken as PLUS writes it, LPS.
    pub reference_space: Option<crate::metaimage::ReferenceSpace>,
}

/// The header field in which a sequence written by sonotrack names its reference frame's space
/// (`RAS` or `LPS`). PLUS keeps a field it does not know and reads the sequence the same.
pub const REFERENCE_SPACE_FIELD: &str = "SonotrackReferenceSpace";

/// Flips a frame of `w x h` pixels in place, rows and columns as asked.
fn flip<T>(frame: &mut [T], w: usize, h: usize, (flip_x, flip_y): (bool, bool)) {
    if flip_y {
        for y in 0..h / 2 {
            let (top, bottom) = frame.split_at_mut((h - 1 - y) * w);
            top[y * w..(y + 1) * w].swap_with_slice(&mut bottom[..w]);
        }
    }
    if flip_x {
        frame.chunks_exact_mut(w).for_each(|row| row.reverse());
    }
}

impl TrackedSequence {
    pub fn frame_pixels(&self, k: usize) -> &[u8] {
        let n = self.width * self.height;
        &self.pixels[k * n..(k + 1) * n]
    }

    /// Frame `k` of a float sequence.
    pub fn frame_floats(&self, k: usize) -> Option<&[f32]> {
        let n = self.width * self.height;
        self.float_pixels.as_ref().map(|p| &p[k * n..(k + 1) * n])
    }

    pub fn read(path: &Path) -> Result<TrackedSequence, PlusError> {
        let file = path.display().to_string();
        let name = path.file_name().map(|n| n.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
        let image = if name.ends_with(".nrrd") || name.ends_with(".nhdr") { read_sequence_nrrd(path)? } else { MetaImage::read(path)? };
        let bad = |what: String| PlusError::Content { file: file.clone(), what };
        // Frames are brought to PLUS's MF orientation, the one its ImageToProbe calibrations are
        // made for: M/U says whether the probe's marked side is at the image's left, F/N whether
        // the first row is near the transducer or far (a third letter, A or D, concerns 3-D
        // frames only). No field is MF, as PLUS takes it.
        let orientation = image.field("UltrasoundImageOrientation").unwrap_or("MF");
        let suffix_ok = matches!(orientation.get(2..), Some("" | "A" | "D"));
        let (flip_x, flip_y) = match orientation.get(..2) {
            Some("MF") if suffix_ok => (false, false),
            Some("UF") if suffix_ok => (true, false),
            Some("MN") if suffix_ok => (false, true),
            Some("UN") if suffix_ok => (true, true),
            _ => {
                return Err(bad(format!(
                    "UltrasoundImageOrientation {orientation:?}: expected MF, MN, UF or UN (A or D after it for 3-D frames)"
                )))
            }
        };
        let mut image = image;
        let (w, h) = (image.dims[0], image.dims[1]);
        let mut float_pixels = image.float_pixels();
        // A tracker buffer's frames have no pixels (0 x 0): nothing to flip.
        if w * h > 0 {
            if let Some(floats) = float_pixels.as_mut() {
                image.data = Vec::new();
                floats.chunks_exact_mut(w * h).for_each(|frame| flip(frame, w, h, (flip_x, flip_y)));
            }
            image.data.chunks_exact_mut(w * h).for_each(|frame| flip(frame, w, h, (flip_x, flip_y)));
        }
        let count = image.dims[2];
        let mut frames: Vec<TrackedFrame> = (0..count)
            .map(|_| TrackedFrame { timestamp_s: f64::NAN, transforms: HashMap::new(), invalid: Vec::new(), image_ok: true })
            .collect();
        let mut status: HashMap<(usize, String), bool> = HashMap::new();
        let mut matrices: Vec<(usize, String, Matrix4<f64>)> = Vec::new();
        for (k, v) in &image.fields {
            let Some(rest) = k.strip_prefix("Seq_Frame") else { continue };
            let Some((index, name)) = rest.split_once('_') else { continue };
            let Ok(index) = index.parse::<usize>() else { continue };
            if index >= count {
                return Err(bad(format!("{k}: frame {index} but DimSize has {count} frames")));
            }
            if name == "ImageStatus" || name == "Status" {
                frames[index].image_ok = v == "OK";
            } else if name == "Timestamp" {
                frames[index].timestamp_s = v.parse().map_err(|_| bad(format!("{k} = {v:?}: not a number")))?;
            } else if let Some(t) = name.strip_suffix("TransformStatus") {
                status.insert((index, t.to_string()), v == "OK");
            } else if let Some(t) = name.strip_suffix("Transform") {
                let m: Vec<f64> = v
                    .split_whitespace()
                    .map(|x| x.parse::<f64>())
                    .collect::<Result<_, _>>()
                    .map_err(|_| bad(format!("{k}: not 16 numbers")))?;
                if m.len() != 16 {
                    return Err(bad(format!("{k}: {} numbers, expected 16", m.len())));
                }
                matrices.push((index, t.to_string(), Matrix4::from_row_slice(&m)));
            }
        }
        for (index, name, m) in matrices {
            // A transform with no status is taken as valid, as PLUS does.
            if status.get(&(index, name.clone())).copied().unwrap_or(true) {
                frames[index].transforms.insert(name, m);
            } else {
                frames[index].invalid.push(name);
            }
        }
        let reference_space = match image.field(REFERENCE_SPACE_FIELD) {
            None => None,
            Some(v) if v.eq_ignore_ascii_case("RAS") => Some(crate::metaimage::ReferenceSpace::Ras),
            Some(v) if v.eq_ignore_ascii_case("LPS") => Some(crate::metaimage::ReferenceSpace::Lps),
            Some(v) => return Err(bad(format!("{REFERENCE_SPACE_FIELD} = {v}: expected RAS or LPS"))),
        };
        Ok(TrackedSequence { file, width: image.dims[0], height: image.dims[1], pixels: image.data, float_pixels, frames, reference_space })
    }
}

/// How pixels reach voxels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    NearestNeighbor,
    Linear,
}

/// How several pixels in one voxel combine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Compounding {
    Mean,
    Maximum,
    Latest,
    /// PLUS's IMPORTANCE_MASK: a mean where each pixel weighs as its mask byte says (0 leaves it
    /// out, 255 a whole pixel).
    ImportanceMask,
}

/// A hole-filling kernel, tried in order until one fills the hole.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HoleFilling {
    /// Up to 13 line directions through the hole; the best-scoring filled voxel pairs within
    /// `length_limit` are interpolated.
    Stick { length_limit: i32, sticks_to_use: usize },
    /// The known voxels of a `size`^3 cube around the hole, weighted by a Gaussian of `stdev`
    /// voxels; fills only when more than `min_ratio` of the cube is known.
    Gaussian { size: i32, stdev: f32, min_ratio: f32 },
    /// As `Gaussian`, each known voxel's weight multiplied by its accumulation (how much of
    /// the frames reached it).
    GaussianAccumulation { size: i32, stdev: f32, min_ratio: f32 },
    /// The known voxels of the cube weighted by the inverse of their distance to the hole.
    DistanceWeightInverse { size: i32, min_ratio: f32 },
    /// The mean of the known voxels in the smallest cube around the hole (of edge 3, 5 ... up to
    /// `size`) that holds any; fills only when they are more than `min_ratio` of the `size`^3 cube.
    NearestNeighbor { size: i32, min_ratio: f32 },
}

/// PLUS's `EnableFanAnglesAutoDetect`: each frame's fan found between `FanAnglesDeg` from its
/// bright pixels, on arcs at 15, 30, 50 and 70 % of the way from the start to the stop radius.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FanDetection {
    /// `FanAnglesAutoDetectBrightnessThreshold`: a pixel at least this bright is inside.
    pub brightness_threshold: f64,
    /// `FanAnglesAutoDetectFilterRadiusPixel`: half the run of samples an edge is judged over.
    pub filter_radius: i32,
}

/// The `VolumeReconstruction` element.
#[derive(Clone, Debug, PartialEq)]
pub struct ReconstructionConfig {
    pub spacing_mm: [f64; 3],
    /// Clip rectangle origin and size, pixels (size 0: no clipping).
    pub clip_origin: [i64; 2],
    pub clip_size: [i64; 2],
    pub interpolation: Interpolation,
    pub compounding: Compounding,
    pub fill_holes: Vec<HoleFilling>,
    /// PLUS's `Optimization`: FULL (its default, fixed point), PARTIAL or NONE (doubles), each
    /// computed as PLUS computes it; our own double arithmetic for sonotrack sessions.
    pub positions: crate::compound::Positions,
    /// PLUS's `SkipInterval`: every n-th frame of the sequence is pasted (the grid still holds
    /// them all).
    pub skip_interval: usize,
    /// Pixels darker than this are not pasted.
    pub pixel_rejection_threshold: Option<f64>,
    /// A curvilinear probe's sector (pixels).
    pub fan: Option<crate::compound::Fan>,
    /// The sector found in each frame instead, within `fan`'s angles.
    pub fan_detection: Option<FanDetection>,
    /// `RecomputeOutputSpacing`: the z spacing stretched so that whole voxels span the frames.
    pub recompute_spacing: bool,
    /// `ImportanceMaskFilename` (with `CompoundingMode="IMPORTANCE_MASK"`), as the
    /// configuration names it and resolved against the configuration's folder.
    pub importance_mask: Option<std::path::PathBuf>,
    /// `OutputOrigin` and `OutputExtent`: a fixed grid for live reconstruction; PLUS's offline
    /// reconstruction replaces both by the frames' bounds, and so does ours.
    pub output_origin: Option<[f64; 3]>,
    pub output_extent: Option<[i64; 6]>,
    pub image_frame: String,
    pub reference_frame: String,
}

/// A device set's coordinate definitions and reconstruction settings.
#[derive(Clone, Debug)]
pub struct PlusConfig {
    /// (from, to, matrix `T_to_from`).
    pub transforms: Vec<(String, String, Matrix4<f64>)>,
    pub reconstruction: ReconstructionConfig,
}

const ACCEPTED: &[&str] = &[
    "OutputSpacing",
    "ClipRectangleOrigin",
    "ClipRectangleSize",
    "Interpolation",
    "Optimization",
    "CompoundingMode",
    "Calculation",
    "FillHoles",
    "NumberOfThreads",
    "SkipInterval",
    "ImageCoordinateFrame",
    "ReferenceCoordinateFrame",
    "PixelRejectionThreshold",
    "FanAnglesDeg",
    "FanAngles",
    "FanOriginPixel",
    "FanOrigin",
    "FanRadiusStartPixel",
    "FanRadiusStopPixel",
    "FanDepth",
    "EnableFanAnglesAutoDetect",
    "FanAnglesAutoDetectBrightnessThreshold",
    "FanAnglesAutoDetectFilterRadiusPixel",
    "RecomputeOutputSpacing",
    "Compounding",
    "ImportanceMaskFilename",
    "OutputOrigin",
    "OutputExtent",
];

/// The largest hole-filling kernel or stick taken (voxels a side): far beyond any useful one, and
/// a kernel's table stays small.
const MAX_KERNEL: i64 = 101;

/// PLUS's reading of a boolean attribute (`XML_READ_BOOL_ATTRIBUTE`): TRUE or FALSE, in any case.
fn plus_bool(name: &str, v: &str) -> Result<bool, String> {
    match v.to_ascii_uppercase().as_str() {
        "TRUE" => Ok(true),
        "FALSE" => Ok(false),
        _ => Err(format!("VolumeReconstruction {name}=\"{v}\": expected TRUE or FALSE")),
    }
}

impl PlusConfig {
    pub fn read(path: &Path) -> Result<PlusConfig, PlusError> {
        let file = path.display().to_string();
        let bad = |what: String| PlusError::Content { file: file.clone(), what };
        let text = std::fs::read_to_string(path).map_err(|source| MetaImageError::Io { file: file.clone(), source })?;
        let doc = roxmltree::Document::parse(&text).map_err(|e| bad(format!("XML: {e}")))?;
        let root = doc.root_element();
        let mut transforms = Vec::new();
        for t in root
            .descendants()
            .filter(|n| n.has_tag_name("Transform") && n.parent().is_some_and(|p| p.has_tag_name("CoordinateDefinitions")))
        {
            let (Some(from), Some(to), Some(m)) = (t.attribute("From"), t.attribute("To"), t.attribute("Matrix")) else {
                return Err(bad("CoordinateDefinitions/Transform: needs From, To and Matrix".into()));
            };
            let v: Vec<f64> = m
                .split_whitespace()
                .map(|x| x.parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| bad(format!("Transform {from}To{to}: Matrix is not 16 numbers")))?;
            if v.len() != 16 {
                return Err(bad(format!("Transform {from}To{to}: Matrix has {} numbers, expected 16", v.len())));
            }
            transforms.push((from.to_string(), to.to_string(), Matrix4::from_row_slice(&v)));
        }
        let recon = root
            .descendants()
            .find(|n| n.has_tag_name("VolumeReconstruction"))
            .ok_or_else(|| bad("no VolumeReconstruction element".into()))?;
        for a in recon.attributes() {
            if !ACCEPTED.contains(&a.name()) {
                return Err(bad(format!(
                    "VolumeReconstruction: attribute {}=\"{}\" is not supported (supported: {})",
                    a.name(),
                    a.value(),
                    ACCEPTED.join(", ")
                )));
            }
        }
        let attr = |name: &str| recon.attribute(name);
        // PLUS reads its enumerations whatever their case ("Linear", "Importance_Mask").
        let upper = |name: &str| recon.attribute(name).map(|v| v.to_ascii_uppercase());
        let numbers = |name: &str, n: usize| -> Result<Option<Vec<f64>>, PlusError> {
            attr(name)
                .map(|v| {
                    let x: Vec<f64> = v
                        .split_whitespace()
                        .map(|x| x.parse::<f64>())
                        .collect::<Result<_, _>>()
                        .map_err(|_| bad(format!("VolumeReconstruction {name}=\"{v}\": not numbers")))?;
                    if x.len() != n {
                        return Err(bad(format!("VolumeReconstruction {name}=\"{v}\": expected {n} numbers")));
                    }
                    Ok(x)
                })
                .transpose()
        };
        let spacing = numbers("OutputSpacing", 3)?.ok_or_else(|| bad("VolumeReconstruction: OutputSpacing is required".into()))?;
        if spacing.iter().any(|&s| !(s > 0.0)) {
            return Err(bad(format!("VolumeReconstruction OutputSpacing {spacing:?}: must be positive")));
        }
        let clip_origin = numbers("ClipRectangleOrigin", 2)?.unwrap_or(vec![0.0, 0.0]);
        let clip_size = numbers("ClipRectangleSize", 2)?.unwrap_or(vec![0.0, 0.0]);
        let interpolation = match upper("Interpolation").as_deref().unwrap_or("NEAREST_NEIGHBOR") {
            "NEAREST_NEIGHBOR" => Interpolation::NearestNeighbor,
            "LINEAR" => Interpolation::Linear,
            v => return Err(bad(format!("VolumeReconstruction Interpolation=\"{v}\": expected NEAREST_NEIGHBOR or LINEAR"))),
        };
        // As PLUS resolves it: CompoundingMode; without it the deprecated Calculation="MAXIMUM",
        // then Compounding="OFF" (LATEST); else MEAN.
        let compounding = match upper("CompoundingMode").as_deref() {
            Some("MEAN") => Compounding::Mean,
            Some("MAXIMUM") => Compounding::Maximum,
            Some("LATEST") => Compounding::Latest,
            Some("IMPORTANCE_MASK") => Compounding::ImportanceMask,
            Some(v) => {
                return Err(bad(format!("VolumeReconstruction CompoundingMode=\"{v}\": expected MEAN, MAXIMUM, LATEST or IMPORTANCE_MASK")))
            }
            None => {
                let calculation = match upper("Calculation").as_deref() {
                    None | Some("WEIGHTED_AVERAGE") => Compounding::Mean,
                    Some("MAXIMUM") => Compounding::Maximum,
                    Some(v) => return Err(bad(format!("VolumeReconstruction Calculation=\"{v}\": expected WEIGHTED_AVERAGE or MAXIMUM"))),
                };
                let compounding_on = match upper("Compounding").as_deref() {
                    None | Some("ON") => true,
                    Some("OFF") => false,
                    Some(v) => return Err(bad(format!("VolumeReconstruction Compounding=\"{v}\": expected ON or OFF"))),
                };
                match (calculation, compounding_on) {
                    (Compounding::Maximum, _) => Compounding::Maximum,
                    (_, false) => Compounding::Latest,
                    _ => Compounding::Mean,
                }
            }
        };
        use crate::compound::Positions;
        let positions = match attr("Optimization").unwrap_or("FULL").to_ascii_uppercase().as_str() {
            "FULL" => Positions::Fixed14,
            "GPU_ACCELERATION_OPENCL" | "OPENCL" => {
                tracing::warn!("{file}: Optimization=\"{}\": there is no GPU here; computed as FULL", attr("Optimization").unwrap_or(""));
                Positions::Fixed14
            }
            "PARTIAL" => Positions::PlusPartial,
            "NONE" => Positions::PlusNone,
            _ => {
                return Err(bad(format!(
                    "VolumeReconstruction Optimization=\"{}\": expected FULL, PARTIAL, NONE or GPU_ACCELERATION_OPENCL",
                    attr("Optimization").unwrap_or("")
                )))
            }
        };
        let mut fill_holes = Vec::new();
        let fill = match upper("FillHoles").as_deref() {
            None | Some("OFF") => false,
            Some("ON") => true,
            Some(v) => return Err(bad(format!("VolumeReconstruction FillHoles=\"{v}\": expected ON or OFF"))),
        };
        if fill {
            let hf = recon
                .children()
                .find(|n| n.has_tag_name("HoleFilling"))
                .ok_or_else(|| bad("FillHoles=\"ON\" without a HoleFilling element".into()))?;
            for e in hf.children().filter(|n| n.has_tag_name("HoleFillingElement")) {
                match e.attribute("Type").map(|t| t.to_ascii_uppercase()).as_deref() {
                    Some("STICK") => {
                        let int = |name: &str, default: Option<i64>| -> Result<i64, PlusError> {
                            match (e.attribute(name), default) {
                                (Some(v), _) => v.parse().map_err(|_| bad(format!("HoleFillingElement {name}=\"{v}\": not an integer"))),
                                (None, Some(d)) => Ok(d),
                                (None, None) => Err(bad(format!("HoleFillingElement Type=\"STICK\": {name} is required"))),
                            }
                        };
                        for a in e.attributes() {
                            if !["Type", "StickLengthLimit", "NumberOfSticksToUse"].contains(&a.name()) {
                                return Err(bad(format!("HoleFillingElement Type=\"STICK\": attribute {} is not supported", a.name())));
                            }
                        }
                        // Both required, as PLUS reads them; no stick (0) fills nothing.
                        let (length_limit, sticks) = (int("StickLengthLimit", None)?, int("NumberOfSticksToUse", None)?);
                        if !(0..=MAX_KERNEL).contains(&length_limit) || !(0..=13).contains(&sticks) {
                            return Err(bad(format!(
                                "HoleFillingElement Type=\"STICK\": StickLengthLimit {length_limit} (0 to {MAX_KERNEL}) or NumberOfSticksToUse {sticks} (0 to 13) out of range"
                            )));
                        }
                        fill_holes.push(HoleFilling::Stick { length_limit: length_limit as i32, sticks_to_use: sticks as usize });
                    }
                    Some(kind @ ("GAUSSIAN" | "GAUSSIAN_ACCUMULATION" | "DISTANCE_WEIGHT_INVERSE" | "NEAREST_NEIGHBOR")) => {
                        let kind = kind.to_string();
                        let gaussian = kind.starts_with("GAUSSIAN");
                        let allowed: &[&str] =
                            if gaussian { &["Type", "Size", "Stdev", "MinimumKnownVoxelsRatio"] } else { &["Type", "Size", "MinimumKnownVoxelsRatio"] };
                        for a in e.attributes() {
                            if !allowed.contains(&a.name()) {
                                return Err(bad(format!("HoleFillingElement Type=\"{kind}\": attribute {} is not supported", a.name())));
                            }
                        }
                        let num = |name: &str| -> Result<f64, PlusError> {
                            let v =
                                e.attribute(name).ok_or_else(|| bad(format!("HoleFillingElement Type=\"{kind}\": {name} is required")))?;
                            v.parse().map_err(|_| bad(format!("HoleFillingElement {name}=\"{v}\": not a number")))
                        };
                        let size = num("Size")?;
                        if size < 1.0 || size.fract() != 0.0 || size > MAX_KERNEL as f64 {
                            return Err(bad(format!("HoleFillingElement Size=\"{size}\": a whole number of voxels, 1 to {MAX_KERNEL}")));
                        }
                        let (size, min_ratio) = (size as i32, num("MinimumKnownVoxelsRatio")? as f32);
                        fill_holes.push(match kind.as_str() {
                            "GAUSSIAN" => HoleFilling::Gaussian { size, stdev: num("Stdev")? as f32, min_ratio },
                            "GAUSSIAN_ACCUMULATION" => HoleFilling::GaussianAccumulation { size, stdev: num("Stdev")? as f32, min_ratio },
                            "DISTANCE_WEIGHT_INVERSE" => HoleFilling::DistanceWeightInverse { size, min_ratio },
                            _ => HoleFilling::NearestNeighbor { size, min_ratio },
                        });
                    }
                    // PLUS logs an unknown type and then fills with its default kernel,
                    // NEAREST_NEIGHBOR; a misspelt kernel is named here instead.
                    Some(t) => {
                        return Err(bad(format!(
                            "HoleFillingElement Type=\"{t}\": expected GAUSSIAN, GAUSSIAN_ACCUMULATION, DISTANCE_WEIGHT_INVERSE, NEAREST_NEIGHBOR or STICK"
                        )))
                    }
                    None => return Err(bad("HoleFillingElement without a Type".into())),
                }
            }
        }
        let skip_interval = match attr("SkipInterval") {
            None => 1,
            Some(v) => match v.trim().parse::<usize>() {
                Ok(n) if n >= 1 => n,
                _ => return Err(bad(format!("VolumeReconstruction SkipInterval=\"{v}\": a whole number of frames, at least 1"))),
            },
        };
        let reconstruction = ReconstructionConfig {
            skip_interval,
            spacing_mm: [spacing[0], spacing[1], spacing[2]],
            clip_origin: [clip_origin[0] as i64, clip_origin[1] as i64],
            clip_size: [clip_size[0] as i64, clip_size[1] as i64],
            interpolation,
            compounding,
            fill_holes,
            positions,
            fan: {
                // The older names PLUS still reads, under the newer ones. `FanAngles` is read
                // and then overwritten by `FanAnglesDeg` (0 0 when absent) for every frame: in
                // PLUS it never turns a fan on.
                let angles = numbers("FanAnglesDeg", 2)?;
                if numbers("FanAngles", 2)?.is_some() && angles.is_none() {
                    tracing::warn!("{file}: FanAngles has no effect in PLUS (only FanAnglesDeg sets the fan): no fan, as PLUS");
                }
                let origin = numbers("FanOriginPixel", 2)?.or(numbers("FanOrigin", 2)?).unwrap_or(vec![0.0, 0.0]);
                let radius = |names: &[&str], default: f64| -> Result<f64, PlusError> {
                    for n in names {
                        if let Some(v) = numbers(n, 1)? {
                            return Ok(v[0]);
                        }
                    }
                    Ok(default)
                };
                angles
                    .map(|a| -> Result<crate::compound::Fan, PlusError> {
                        Ok(crate::compound::Fan {
                            angles_deg: [a[0], a[1]],
                            origin: [origin[0], origin[1]],
                            radius_start: radius(&["FanRadiusStartPixel"], 0.0)?,
                            radius_stop: radius(&["FanRadiusStopPixel", "FanDepth"], 500.0)?,
                        })
                    })
                    .transpose()?
            },
            fan_detection: match attr("EnableFanAnglesAutoDetect")
                .map(|v| plus_bool("EnableFanAnglesAutoDetect", v))
                .transpose()
                .map_err(bad)?
            {
                Some(true) => Some(FanDetection {
                    brightness_threshold: numbers("FanAnglesAutoDetectBrightnessThreshold", 1)?.map_or(30.0, |v| v[0]),
                    filter_radius: match numbers("FanAnglesAutoDetectFilterRadiusPixel", 1)? {
                        None => 10,
                        Some(v) if v[0] >= 1.0 && v[0].fract() == 0.0 => v[0] as i32,
                        Some(v) => {
                            return Err(bad(format!(
                                "VolumeReconstruction FanAnglesAutoDetectFilterRadiusPixel=\"{}\": a whole number of pixels, at least 1",
                                v[0]
                            )))
                        }
                    },
                }),
                _ => None,
            },
            recompute_spacing: attr("RecomputeOutputSpacing")
                .map(|v| plus_bool("RecomputeOutputSpacing", v))
                .transpose()
                .map_err(bad)?
                .unwrap_or(false),
            // As PLUS: read, and used by IMPORTANCE_MASK only (which may also be given the mask
            // on the command line, as PLUS's tool is).
            importance_mask: match (compounding, attr("ImportanceMaskFilename")) {
                (Compounding::ImportanceMask, Some(name)) => Some(path.parent().unwrap_or(Path::new(".")).join(name)),
                _ => None,
            },
            output_origin: numbers("OutputOrigin", 3)?.map(|v| [v[0], v[1], v[2]]),
            output_extent: match numbers("OutputExtent", 6)? {
                None => None,
                Some(v) if v.iter().all(|x| x.fract() == 0.0) && v[0] <= v[1] && v[2] <= v[3] && v[4] <= v[5] => {
                    Some([v[0] as i64, v[1] as i64, v[2] as i64, v[3] as i64, v[4] as i64, v[5] as i64])
                }
                Some(v) => {
                    return Err(bad(format!(
                        "VolumeReconstruction OutputExtent {v:?}: six whole numbers, each minimum at most its maximum"
                    )))
                }
            },
            pixel_rejection_threshold: match attr("PixelRejectionThreshold") {
                None => None,
                Some(v) => {
                    Some(v.parse::<f64>().map_err(|_| bad(format!("VolumeReconstruction PixelRejectionThreshold=\"{v}\": not a number")))?)
                }
            },
            image_frame: attr("ImageCoordinateFrame").unwrap_or("Image").to_string(),
            reference_frame: attr("ReferenceCoordinateFrame").unwrap_or("Reference").to_string(),
        };
        Ok(PlusConfig { transforms, reconstruction })
    }
}

/// A PLUS transform name `<From>To<To>` split into its frames: at the first "To" after the first
/// letter that a capital follows (`ProbeToTracker`: Probe, Tracker).
pub fn split_transform_name(name: &str) -> Option<(&str, &str)> {
    name.match_indices("To")
        .map(|(i, _)| i)
        .find(|&i| i > 0 && name[i + 2..].starts_with(|c: char| c.is_ascii_uppercase()))
        .map(|i| (&name[..i], &name[i + 2..]))
}

/// `T_to_from` from a frame's transforms and the configuration's fixed ones, through any chain of
/// known transforms (each usable both ways); `None` when no chain joins the two frames.
pub fn resolve(
    from: &str,
    to: &str,
    fixed: &[(String, String, Matrix4<f64>)],
    frame: &HashMap<String, Matrix4<f64>>,
) -> Option<Matrix4<f64>> {
    let mut edges: Vec<(String, String, Matrix4<f64>)> = fixed.to_vec();
    for (name, m) in frame {
        if let Some((a, b)) = split_transform_name(name) {
            edges.push((a.to_string(), b.to_string(), *m));
        }
    }
    // Breadth-first over frames, carrying T_node_from.
    let mut seen: HashMap<String, Matrix4<f64>> = HashMap::from([(from.to_string(), Matrix4::identity())]);
    let mut queue = std::collections::VecDeque::from([from.to_string()]);
    while let Some(node) = queue.pop_front() {
        let t = seen[&node];
        if node == to {
            return Some(t);
        }
        for (a, b, m) in &edges {
            let next = if *a == node {
                Some((b.clone(), m * t))
            } else if *b == node {
                m.try_inverse().map(|inv| (a.clone(), inv * t))
            } else {
                None
            };
            if let Some((n, tn)) = next {
                if !seen.contains_key(&n) {
                    seen.insert(n.clone(), tn);
                    queue.push_back(n);
                }
            }
        }
    }
    None
}
