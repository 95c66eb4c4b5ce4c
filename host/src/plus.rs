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

/// A PLUS tracked sequence: frames of `width x height` 8-bit pixels, rows along y.
#[derive(Clone, Debug)]
pub struct TrackedSequence {
    pub file: String,
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<u8>,
    pub frames: Vec<TrackedFrame>,
}

impl TrackedSequence {
    pub fn frame_pixels(&self, k: usize) -> &[u8] {
        let n = self.width * self.height;
        &self.pixels[k * n..(k + 1) * n]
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
        for frame in image.data.chunks_exact_mut(w * h).filter(|_| flip_x || flip_y) {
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
        Ok(TrackedSequence { file, width: image.dims[0], height: image.dims[1], pixels: image.data, frames })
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
    /// `Optimization="FULL"` (PLUS's default): fixed-point pixel positions, as PLUS computes them.
    pub fixed_point: bool,
    /// PLUS's `SkipInterval`: every n-th frame of the sequence is pasted (the grid still holds
    /// them all).
    pub skip_interval: usize,
    /// Pixels darker than this are not pasted.
    pub pixel_rejection_threshold: Option<f64>,
    /// A curvilinear probe's sector (pixels).
    pub fan: Option<crate::compound::Fan>,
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
];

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
        let interpolation = match attr("Interpolation").unwrap_or("NEAREST_NEIGHBOR") {
            "NEAREST_NEIGHBOR" => Interpolation::NearestNeighbor,
            "LINEAR" => Interpolation::Linear,
            v => return Err(bad(format!("VolumeReconstruction Interpolation=\"{v}\": expected NEAREST_NEIGHBOR or LINEAR"))),
        };
        let compounding = match attr("CompoundingMode").or(attr("Calculation")).unwrap_or("MEAN") {
            "MEAN" | "WEIGHTED_AVERAGE" => Compounding::Mean,
            "MAXIMUM" => Compounding::Maximum,
            "LATEST" => Compounding::Latest,
            v => return Err(bad(format!("VolumeReconstruction CompoundingMode=\"{v}\": expected MEAN, MAXIMUM or LATEST"))),
        };
        let fixed_point = match attr("Optimization").unwrap_or("FULL") {
            "FULL" => true,
            "PARTIAL" | "NONE" => false,
            v => return Err(bad(format!("VolumeReconstruction Optimization=\"{v}\": expected FULL, PARTIAL or NONE"))),
        };
        let mut fill_holes = Vec::new();
        if attr("FillHoles").is_some_and(|v| v == "ON") {
            let hf = recon
                .children()
                .find(|n| n.has_tag_name("HoleFilling"))
                .ok_or_else(|| bad("FillHoles=\"ON\" without a HoleFilling element".into()))?;
            for e in hf.children().filter(|n| n.has_tag_name("HoleFillingElement")) {
                match e.attribute("Type") {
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
                        fill_holes.push(HoleFilling::Stick {
                            length_limit: int("StickLengthLimit", None)? as i32,
                            sticks_to_use: int("NumberOfSticksToUse", Some(1))?.max(1) as usize,
                        });
                    }
                    Some("GAUSSIAN") => {
                        for a in e.attributes() {
                            if !["Type", "Size", "Stdev", "MinimumKnownVoxelsRatio"].contains(&a.name()) {
                                return Err(bad(format!("HoleFillingElement Type=\"GAUSSIAN\": attribute {} is not supported", a.name())));
                            }
                        }
                        let num = |name: &str| -> Result<f64, PlusError> {
                            let v = e
                                .attribute(name)
                                .ok_or_else(|| bad(format!("HoleFillingElement Type=\"GAUSSIAN\": {name} is required")))?;
                            v.parse().map_err(|_| bad(format!("HoleFillingElement {name}=\"{v}\": not a number")))
                        };
                        let size = num("Size")?;
                        if size < 1.0 || size.fract() != 0.0 {
                            return Err(bad(format!("HoleFillingElement Size=\"{size}\": a positive whole number of voxels")));
                        }
                        fill_holes.push(HoleFilling::Gaussian {
                            size: size as i32,
                            stdev: num("Stdev")? as f32,
                            min_ratio: num("MinimumKnownVoxelsRatio")? as f32,
                        });
                    }
                    Some(t) => return Err(bad(format!("HoleFillingElement Type=\"{t}\" is not supported yet (STICK and GAUSSIAN are)"))),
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
            fixed_point,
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
                if attr("EnableFanAnglesAutoDetect").is_some_and(|v| !["FALSE", "OFF", "false", "0"].contains(&v)) {
                    return Err(bad("VolumeReconstruction EnableFanAnglesAutoDetect: detecting the fan angles from the images is not supported; give FanAnglesDeg".into()));
                }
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
        // Names are <From>To<To>: the first "To" after the first letter and before a capital.
        let split =
            name.match_indices("To").map(|(i, _)| i).find(|&i| i > 0 && name[i + 2..].starts_with(|c: char| c.is_ascii_uppercase()));
        if let Some(i) = split {
            edges.push((name[..i].to_string(), name[i + 2..].to_string(), *m));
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
