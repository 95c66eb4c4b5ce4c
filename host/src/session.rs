//! A sonotrack session as frames to compound: every US frame (`/us/image_raw`) with the pose of
//! its image origin in the board, from the edge (`/sonotrack/image_pose`, written by `process` or
//! the recorder; matched by stamp) or from the simulator's ground truth (`/gt/image_pose`, matched
//! by the frame's sequence number), and the calibration's pixel spacing (the true one for the
//! truth's frames, where the simulator attached it). A frame without a pose is left out and
//! counted.
//!
//! Two ways: [`frames_of`] takes a session read whole (the tests' and benches' small sessions);
//! [`FrameStream`] reads one from a [`SessionReader`] a frame at a time, the poses alongside from
//! their own streams, and [`StreamCompounder`] pastes each frame as it comes, so that the offline
//! commands' memory is the volume's, not the session's.

use std::collections::BTreeMap;
use std::ops::Bound::{Excluded, Unbounded};

use nalgebra::{Isometry3, Matrix4};
use rayon::prelude::*;
use sonotrack_shared::session::msgs::{Image, PoseStamped, RosMessage};
use sonotrack_shared::session::{topics, RawMessage, Session, SessionError, SessionReader};

use crate::compound::{Clip, Frame, Grid, Positions, Slab, Volume, VoxelMask};
use crate::plus::{Compounding, Interpolation};
use crate::splat::{linear_value, nearest_value, paste_linear, paste_nearest, LinearVoxel, NearestVoxel, Rows};

/// Where the poses come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PoseSource {
    /// The edge's: `/sonotrack/image_pose`.
    Edge,
    /// The simulator's ground truth: `/gt/image_pose`.
    GroundTruth,
}

impl PoseSource {
    pub fn topic(self) -> &'static str {
        match self {
            PoseSource::Edge => topics::IMAGE_POSE,
            PoseSource::GroundTruth => topics::GT_IMAGE_POSE,
        }
    }
}

/// US frames with their `T_board_pixel` (pixel column, row, 0 to board millimetres).
pub struct SessionFrames {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<Vec<u8>>,
    pub t_board_pixel: Vec<Matrix4<f64>>,
    /// Each frame's sequence number and `T_board_image`.
    pub sequences: Vec<u32>,
    pub t_board_image: Vec<nalgebra::Isometry3<f64>>,
    pub without_pose: usize,
}

impl SessionFrames {
    /// The frames as the compounding takes them.
    pub fn frames(&self) -> Vec<crate::compound::Frame<'_>> {
        self.pixels
            .iter()
            .zip(&self.t_board_pixel)
            .map(|(p, m)| crate::compound::Frame { pixels: p, width: self.width, height: self.height, t_reference_pixel: *m })
            .collect()
    }
}

pub fn session_frames(session: &Session, poses: PoseSource) -> Result<SessionFrames, SessionError> {
    frames_of(session, topics::US_IMAGE, poses)
}

/// The frames of any per-US-frame image topic (`/us/image_raw`, the simulator's vessel masks on
/// `/gt/us_label`) with their poses.
pub fn frames_of(session: &Session, image_topic: &str, poses: PoseSource) -> Result<SessionFrames, SessionError> {
    let bad = |topic: &str, what: String| SessionError::Topic { file: session.file.clone(), topic: topic.into(), what };
    // The truth's frames are placed by the true pixel spacing where the session carries it: a
    // holder calibrated as estimated has its spacing slightly off, and the truth must not be.
    let cal = match poses {
        PoseSource::GroundTruth => session.true_calibration()?.map_or_else(|| session.calibration(), Ok)?,
        PoseSource::Edge => session.calibration()?,
    };
    let [sx, sy] = cal.ultrasound.pixel_spacing_mm;
    if session.channel_by_topic(poses.topic()).is_none() {
        return Err(bad(
            poses.topic(),
            format!(
                "missing: {}",
                match poses {
                    PoseSource::Edge => "track it first (sonotrack-edge process), or use --poses gt",
                    PoseSource::GroundTruth => "not a simulated session; use --poses edge",
                }
            ),
        ));
    }
    // The edge stamps a frame's pose with the frame's own stamp; the simulator's truth is at the
    // frame's true capture time, so it is found by the frame's sequence number instead.
    let key = |sequence: u32, stamp: i64| match poses {
        PoseSource::Edge => stamp,
        PoseSource::GroundTruth => sequence as i64,
    };
    let by_key: std::collections::HashMap<i64, nalgebra::Isometry3<f64>> =
        session.decode::<PoseStamped>(poses.topic())?.into_iter().map(|(m, p)| (key(m.sequence, p.header.stamp), p.pose)).collect();
    let scale = Matrix4::new_nonuniform_scaling(&nalgebra::Vector3::new(sx, sy, 1.0));
    let mut out = SessionFrames {
        width: 0,
        height: 0,
        pixels: Vec::new(),
        t_board_pixel: Vec::new(),
        sequences: Vec::new(),
        t_board_image: Vec::new(),
        without_pose: 0,
    };
    if session.channel_by_topic(image_topic).is_none() {
        return Err(bad(image_topic, "missing".into()));
    }
    for (m, image) in session.decode::<Image>(image_topic)? {
        if image.encoding != "mono8" || image.step != image.width {
            return Err(bad(image_topic, format!("{} with step {}, expected packed mono8", image.encoding, image.step)));
        }
        if out.pixels.is_empty() {
            (out.width, out.height) = (image.width as usize, image.height as usize);
        } else if (out.width, out.height) != (image.width as usize, image.height as usize) {
            return Err(bad(image_topic, format!("frames change size to {}x{}", image.width, image.height)));
        }
        match by_key.get(&key(m.sequence, image.header.stamp)) {
            Some(p) => {
                out.t_board_pixel.push(p.to_homogeneous() * scale);
                out.pixels.push(image.data);
                out.sequences.push(m.sequence);
                out.t_board_image.push(*p);
            }
            None => out.without_pose += 1,
        }
    }
    Ok(out)
}

/// Why user-supplied masks could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum MaskError {
    #[error("{file}: {what}")]
    Mask { file: String, what: String },
}

/// Puts each frame's mask in place of its pixels: `dir/NNNNNN.png` (the frame's sequence number,
/// six digits), 8-bit grey, the frame's size, 255 inside. Frames without a mask are left out and
/// counted; returns how many.
pub fn use_masks(sf: &mut SessionFrames, dir: &std::path::Path) -> Result<usize, MaskError> {
    let mut kept = 0;
    let mut missing = 0;
    for k in 0..sf.pixels.len() {
        let path = dir.join(format!("{:06}.png", sf.sequences[k]));
        let file = path.display().to_string();
        let Ok(f) = std::fs::File::open(&path) else {
            missing += 1;
            continue;
        };
        let buf = read_png_mask(f, &file, sf.width, sf.height)?;
        sf.pixels[kept] = buf;
        sf.t_board_pixel[kept] = sf.t_board_pixel[k];
        sf.sequences[kept] = sf.sequences[k];
        sf.t_board_image[kept] = sf.t_board_image[k];
        kept += 1;
    }
    sf.pixels.truncate(kept);
    sf.t_board_pixel.truncate(kept);
    sf.sequences.truncate(kept);
    sf.t_board_image.truncate(kept);
    sf.without_pose += missing;
    Ok(missing)
}

/// A mask file as [`use_masks`] takes it: `None` when there is none (a frame left out).
pub fn read_mask(path: &std::path::Path, width: usize, height: usize) -> Result<Option<Vec<u8>>, MaskError> {
    let Ok(f) = std::fs::File::open(path) else { return Ok(None) };
    read_png_mask(f, &path.display().to_string(), width, height).map(Some)
}

fn read_png_mask(f: std::fs::File, file: &str, width: usize, height: usize) -> Result<Vec<u8>, MaskError> {
    let bad = |what: String| MaskError::Mask { file: file.to_string(), what };
    let mut decoder = png::Decoder::new(std::io::BufReader::new(f));
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().map_err(|e| bad(format!("PNG: {e}")))?;
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).map_err(|e| bad(format!("PNG: {e}")))?;
    if info.color_type != png::ColorType::Grayscale || info.bit_depth != png::BitDepth::Eight {
        return Err(bad(format!("{:?} {:?}: expected an 8-bit grey mask", info.color_type, info.bit_depth)));
    }
    if (info.width as usize, info.height as usize) != (width, height) {
        return Err(bad(format!("{}x{}: the US frames are {}x{}", info.width, info.height, width, height)));
    }
    buf.truncate(width * height);
    Ok(buf)
}

// ---- Streaming: a session read one chunk at a time (what the offline commands use) ----

/// Poses read past the frame being matched before a pose is taken as missing: the edge's poses
/// may come a few frames out of stamp order.
const LOOKAHEAD: usize = 8;

/// Poses kept behind the frame being matched, for frames a little out of order.
const KEEP_BEHIND: usize = 1024;

impl PoseSource {
    /// What a frame and its pose are matched by (see [`frames_of`]).
    fn key(self, sequence: u32, stamp: i64) -> i64 {
        match self {
            PoseSource::Edge => stamp,
            PoseSource::GroundTruth => sequence as i64,
        }
    }
}

/// One topic's messages decoded as `M`, read as far as the recording is intact (damage ends the
/// stream with a warning, as [`Session::open_intact_part`] reads it).
pub fn intact_messages<M: RosMessage>(
    reader: &SessionReader,
    topic: &str,
) -> Result<impl Iterator<Item = Result<(RawMessage, M), SessionError>>, SessionError> {
    reader.expect_type::<M>(topic)?;
    let (file, name) = (reader.file().to_string(), topic.to_string());
    // Every topic asked for, this one first, and only its messages kept: a stream that steps over
    // the chunks without its messages may step over the one that declares its channel (the mcap
    // writer declares a channel in the chunk open when it is added), and then meets "a message on
    // an unknown channel". To drop once the reader seeds its streams with the summary's channels.
    let mut all: Vec<&str> = vec![topic];
    all.extend(reader.channels().values().map(|c| c.topic.as_str()).filter(|t| *t != topic));
    let only = reader.messages(&all)?.intact().filter(|r| !matches!(r, Ok((k, _)) if *k != 0));
    Ok(only.enumerate().map(move |(index, r)| {
        let (_, raw) = r?;
        match M::decode(&raw.data) {
            Ok(m) => Ok((raw, m)),
            Err(source) => Err(SessionError::Decode { file: file.clone(), topic: name.clone(), index, ty: M::TYPE, source }),
        }
    }))
}

/// A pose topic read alongside a frame topic: the poses around the frame being matched, never
/// the whole topic (the streams advance together, both in time order).
struct PoseWindow {
    source: PoseSource,
    poses: Box<dyn Iterator<Item = Result<(RawMessage, PoseStamped), SessionError>>>,
    held: BTreeMap<i64, Isometry3<f64>>,
    done: bool,
}

impl PoseWindow {
    fn new(reader: &SessionReader, source: PoseSource) -> Result<PoseWindow, SessionError> {
        let poses = Box::new(intact_messages::<PoseStamped>(reader, source.topic())?);
        Ok(PoseWindow { source, poses, held: BTreeMap::new(), done: false })
    }

    /// The pose of the frame with `key`. Keys asked for grow (roughly): poses far behind are let go.
    fn get(&mut self, key: i64) -> Result<Option<Isometry3<f64>>, SessionError> {
        while !self.done && self.held.range((Excluded(key), Unbounded)).count() < LOOKAHEAD {
            match self.poses.next() {
                None => self.done = true,
                // As a map of the whole topic would: a later pose of the same key replaces one.
                Some(r) => {
                    let (m, p) = r?;
                    self.held.insert(self.source.key(m.sequence, p.header.stamp), p.pose);
                }
            }
        }
        let found = self.held.get(&key).copied();
        while self.held.len() > KEEP_BEHIND + LOOKAHEAD && self.held.first_key_value().is_some_and(|(k, _)| *k < key) {
            self.held.pop_first();
        }
        Ok(found)
    }
}

/// A US frame (or mask) read from a stream, with its poses from each source asked for (in the
/// order asked), `T_board_pixel` for each.
pub struct StreamedFrame {
    pub sequence: u32,
    pub stamp: i64,
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<u8>,
    /// Per source asked for: `T_board_image` and `T_board_pixel`, `None` without a pose.
    pub poses: Vec<Option<(Isometry3<f64>, Matrix4<f64>)>>,
}

/// The frames of an image topic in file order, one in memory at a time, each with its poses from
/// `sources` (see [`frames_of`] for how they are matched, and the pixel spacing each places by).
/// A progress bar counts the frames (hidden when stderr is not a terminal).
pub struct FrameStream {
    file: String,
    topic: String,
    images: Box<dyn Iterator<Item = Result<(RawMessage, Image), SessionError>>>,
    windows: Vec<(PoseWindow, Matrix4<f64>)>,
    size: Option<(usize, usize)>,
    bar: indicatif::ProgressBar,
}

/// A progress bar over `len` items of a pass (hidden when stderr is not a terminal).
pub fn pass_bar(len: u64, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:32}] {pos}/{len} ({eta})").expect("a valid template").progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

/// The scale from pixel (column, row) to image millimetres of frames placed by `source`: the true
/// pixel spacing for the truth's, where the session carries it.
fn pixel_scale(reader: &SessionReader, source: PoseSource) -> Result<Matrix4<f64>, SessionError> {
    let cal = match source {
        PoseSource::GroundTruth => reader.true_calibration()?.map_or_else(|| reader.calibration(), Ok)?,
        PoseSource::Edge => reader.calibration()?,
    };
    let [sx, sy] = cal.ultrasound.pixel_spacing_mm;
    Ok(Matrix4::new_nonuniform_scaling(&nalgebra::Vector3::new(sx, sy, 1.0)))
}

/// That `source`'s topic is in the session, or the error [`frames_of`] gives.
fn has_poses(reader: &SessionReader, source: PoseSource) -> Result<(), SessionError> {
    if reader.channel_by_topic(source.topic()).is_some() {
        return Ok(());
    }
    Err(SessionError::Topic {
        file: reader.file().into(),
        topic: source.topic().into(),
        what: format!(
            "missing: {}",
            match source {
                PoseSource::Edge => "track it first (sonotrack-edge process), or use --poses gt",
                PoseSource::GroundTruth => "not a simulated session; use --poses edge",
            }
        ),
    })
}

impl FrameStream {
    /// Opens the pass; `what` names it on the progress bar.
    pub fn new(reader: &SessionReader, image_topic: &str, sources: &[PoseSource], what: &str) -> Result<FrameStream, SessionError> {
        let mut windows = Vec::new();
        for &source in sources {
            let scale = pixel_scale(reader, source)?;
            has_poses(reader, source)?;
            windows.push((PoseWindow::new(reader, source)?, scale));
        }
        if reader.channel_by_topic(image_topic).is_none() {
            return Err(SessionError::Topic { file: reader.file().into(), topic: image_topic.into(), what: "missing".into() });
        }
        Ok(FrameStream {
            file: reader.file().into(),
            topic: image_topic.into(),
            images: Box::new(intact_messages::<Image>(reader, image_topic)?),
            windows,
            size: None,
            bar: pass_bar(reader.count(image_topic), what),
        })
    }
}

impl Iterator for FrameStream {
    type Item = Result<StreamedFrame, SessionError>;

    fn next(&mut self) -> Option<Self::Item> {
        let bad = |what: String| SessionError::Topic { file: self.file.clone(), topic: self.topic.clone(), what };
        let (m, image) = match self.images.next() {
            None => {
                self.bar.finish_and_clear();
                return None;
            }
            Some(Err(e)) => return Some(Err(e)),
            Some(Ok(x)) => x,
        };
        self.bar.inc(1);
        if image.encoding != "mono8" || image.step != image.width {
            return Some(Err(bad(format!("{} with step {}, expected packed mono8", image.encoding, image.step))));
        }
        let size = (image.width as usize, image.height as usize);
        match self.size {
            None => self.size = Some(size),
            Some(s) if s != size => return Some(Err(bad(format!("frames change size to {}x{}", image.width, image.height)))),
            Some(_) => {}
        }
        let mut poses = Vec::with_capacity(self.windows.len());
        for (window, scale) in &mut self.windows {
            match window.get(window.source.key(m.sequence, image.header.stamp)) {
                Ok(p) => poses.push(p.map(|p| (p, p.to_homogeneous() * *scale))),
                Err(e) => return Some(Err(e)),
            }
        }
        Some(Ok(StreamedFrame {
            sequence: m.sequence,
            stamp: image.header.stamp,
            width: size.0,
            height: size.1,
            pixels: image.data,
            poses,
        }))
    }
}

/// The grid [`crate::compound::grid_around`] chooses, gathered a frame at a time: the bounds of
/// every frame's corners (the whole frame: no clip).
#[derive(Clone, Copy, Debug)]
pub struct FrameBounds {
    lo: [f64; 3],
    hi: [f64; 3],
    frames: usize,
}

impl Default for FrameBounds {
    fn default() -> Self {
        FrameBounds { lo: [f64::INFINITY; 3], hi: [f64::NEG_INFINITY; 3], frames: 0 }
    }
}

impl FrameBounds {
    pub fn add(&mut self, width: usize, height: usize, t_reference_pixel: &Matrix4<f64>) {
        let clip = Clip::from_rectangle([0, 0], [0, 0], width, height);
        for (x, y) in [(clip.x0, clip.y0), (clip.x0, clip.y1), (clip.x1, clip.y0), (clip.x1, clip.y1)] {
            let p = t_reference_pixel * nalgebra::Vector4::new(x as f64, y as f64, 0.0, 1.0);
            for a in 0..3 {
                self.lo[a] = self.lo[a].min(p[a]);
                self.hi[a] = self.hi[a].max(p[a]);
            }
        }
        self.frames += 1;
    }

    pub fn frames(&self) -> usize {
        self.frames
    }

    /// The grid around the frames added (`None` without any), as `grid_around` makes it.
    pub fn grid(&self, spacing: [f64; 3]) -> Option<Grid> {
        (self.frames > 0).then(|| Grid {
            origin: self.lo,
            spacing,
            dims: std::array::from_fn(|a| ((self.hi[a] - self.lo[a]) / spacing[a]).round() as usize + 1),
        })
    }
}

/// The accumulation of a whole grid, that frames are pasted into one at a time as a stream
/// gives them: the same sums in the same order as [`crate::compound::compound_volume`] (MEAN,
/// double positions, the whole frame), so the same volume, without holding the frames. The
/// price: the grid's sums (8 bytes a voxel trilinear, 2 nearest) for the whole pass.
pub struct StreamCompounder {
    grid: Grid,
    store: Store,
    pool: rayon::ThreadPool,
    frames: usize,
}

enum Store {
    Linear(Vec<LinearVoxel>),
    Nearest(Vec<NearestVoxel>),
}

impl StreamCompounder {
    pub fn new(grid: Grid, interpolation: Interpolation, threads: usize) -> Result<StreamCompounder, String> {
        let store = match interpolation {
            Interpolation::Linear => Store::Linear(vec![LinearVoxel::default(); grid.voxels()]),
            Interpolation::NearestNeighbor => Store::Nearest(vec![NearestVoxel::default(); grid.voxels()]),
        };
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.max(1)).build().map_err(|e| format!("threads: {e}"))?;
        Ok(StreamCompounder { grid, store, pool, frames: 0 })
    }

    /// Pixels per slab a thread pastes: a few slabs a thread, so a sweep crowding some keeps all busy.
    fn planes_per_slab(&self) -> usize {
        self.grid.dims[2].div_ceil(self.pool.current_num_threads() * 3).max(1)
    }

    /// Pastes one frame (`width x height` packed pixels placed by `T_reference_pixel`).
    pub fn add(&mut self, pixels: &[u8], width: usize, height: usize, t_reference_pixel: Matrix4<f64>) {
        let f = Frame { pixels, width, height, t_reference_pixel };
        let clip = Clip::from_rectangle([0, 0], [0, 0], width, height);
        let rows = Rows::new(self.grid.origin, self.grid.spacing, &f);
        let (grid, per) = (self.grid, self.planes_per_slab());
        let plane = grid.dims[0] * grid.dims[1];
        // Each slab is a thread's alone, and sees the frames in order: the sums of one pass over
        // all the frames, whatever the slabs.
        fn paste_all<V: Send>(
            pool: &rayon::ThreadPool,
            voxels: &mut [V],
            grid: Grid,
            per: usize,
            plane: usize,
            paste: impl Fn(&mut Slab<V>) + Sync,
        ) {
            pool.install(|| {
                voxels.par_chunks_mut(per * plane).enumerate().for_each(|(k, v)| {
                    let z0 = k * per;
                    let z1 = z0 + v.len() / plane;
                    paste(&mut Slab::new(&grid, v, z0, z1));
                })
            });
        }
        match &mut self.store {
            Store::Linear(v) => paste_all(&self.pool, v, grid, per, plane, |slab| {
                paste_linear(&rows, &f, &clip, Compounding::Mean, slab.planes(), None, slab)
            }),
            Store::Nearest(v) => paste_all(&self.pool, v, grid, per, plane, |slab| {
                paste_nearest(&rows, &f, &clip, Compounding::Mean, Positions::Double, slab.planes(), slab)
            }),
        }
        self.frames += 1;
    }

    pub fn frames(&self) -> usize {
        self.frames
    }

    /// The volume: each voxel's value and whether a pixel reached it.
    pub fn finish(self) -> Volume {
        let (values, hit): (Vec<u8>, VoxelMask) = match &self.store {
            Store::Linear(v) => (
                v.iter().map(|x| linear_value(Compounding::Mean, x).0).collect(),
                VoxelMask::from_fn(v.len(), |i| linear_value(Compounding::Mean, &v[i]).1),
            ),
            Store::Nearest(v) => (v.iter().map(|x| nearest_value(x).0).collect(), VoxelMask::from_fn(v.len(), |i| nearest_value(&v[i]).1)),
        };
        Volume { grid: self.grid, values, hit, accumulation: None }
    }
}
