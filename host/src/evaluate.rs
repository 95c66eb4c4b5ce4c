//! `eval`: a tracked simulated session reconstructed twice, with the edge's poses and with the
//! true ones, scored with the paper's metrics: the trajectory's (MAE, FDR, ADR, MD, AD, HD_traj of
//! the US image centre, frames paired by sequence) and the reconstruction's (HD_surf, Chamfer,
//! Dice, Jaccard of the vessel volumes compounded from the simulator's masks on one grid, surfaces
//! at the mask's half level where the frames reached). The session is read as a stream (see
//! [`evaluate`]): what is kept grows with the grid, and by 48 bytes a paired frame.

use nalgebra::{Isometry3, Translation3};
use sonotrack_shared::metrics::{MetricsError, TrajectoryMetrics, DEFAULT_TAU_MM};
use sonotrack_shared::se3::to_report_vector;
use sonotrack_shared::session::{topics, SessionReader};

use crate::compound::{Grid, Volume};
use crate::plus::Interpolation;
use crate::session::{FrameBounds, FrameStream, PoseSource, StreamCompounder};
use crate::surface::{isosurface, reconstruction_metrics, Mesh, ReconstructionMetrics};

/// What `eval` found.
pub struct Evaluation {
    pub trajectory: TrajectoryMetrics,
    pub reconstruction: ReconstructionMetrics,
    pub grid: Grid,
    pub frames_true: usize,
    pub frames_edge: usize,
    pub edge: (Volume, Mesh),
    pub truth: (Volume, Mesh),
    /// Per paired frame: the image centre, true and the edge's (board frame, mm).
    pub centres: Vec<([f64; 3], [f64; 3])>,
    /// Each edge-surface vertex's distance to the true surface, mm.
    pub surface_distances: Vec<f64>,
}

/// Room around the true frames for the edge's, which may stray a little.
const PAD_MM: f64 = 2.0;

fn label_volume(volume: Volume) -> (Volume, Mesh) {
    let values: Vec<f32> = volume.values.iter().map(|&v| v as f32).collect();
    let mesh = isosurface(&volume.grid, &values, 127.5, Some(&volume.hit));
    (volume, mesh)
}

/// Scores a session read as a stream, in two passes over its masks and poses: the true frames'
/// extent (the grid), then both vessel volumes pasted a frame at a time and the trajectory's
/// pairs. Memory: the two volumes' sums and 48 bytes a paired frame, whatever the session's length.
pub fn evaluate(session: &SessionReader, spacing_mm: f64, threads: usize) -> Result<Evaluation, String> {
    let e = |x: sonotrack_shared::session::SessionError| x.to_string();
    let sources = [PoseSource::GroundTruth, PoseSource::Edge];
    // The first pass: which frames have poses, and the true ones' bounds.
    let (mut bounds, mut frames_edge) = (FrameBounds::default(), 0);
    for f in FrameStream::new(session, topics::GT_US_LABEL, &sources, "eval: the frames' extent").map_err(e)? {
        let f = f.map_err(e)?;
        if let Some((_, m)) = &f.poses[0] {
            bounds.add(f.width, f.height, m);
        }
        frames_edge += f.poses[1].is_some() as usize;
    }
    if bounds.frames() == 0 || frames_edge == 0 {
        return Err(format!("{}: no US frame has both a vessel mask and a pose", session.file()));
    }
    // The trajectory of the image centre, frames paired by sequence: the same pixel, which each
    // side places by its own pixel spacing (a holder calibrated as estimated has it slightly off).
    let centre_of = |cal: &sonotrack_shared::calibration::Calibration| {
        let u = &cal.ultrasound;
        Isometry3::from_parts(
            Translation3::new(
                (u.output_width as f64 - 1.0) / 2.0 * u.pixel_spacing_mm[0],
                (u.output_height as f64 - 1.0) / 2.0 * u.pixel_spacing_mm[1],
                0.0,
            ),
            Default::default(),
        )
    };
    let cal = session.calibration().map_err(e)?;
    let centre = centre_of(&cal);
    let true_centre = session.true_calibration().map_err(e)?.map_or(centre, |t| centre_of(&t));
    // One grid for both: around the true frames, with room.
    let mut grid = bounds.grid([spacing_mm; 3]).expect("frames");
    let pad = (PAD_MM / spacing_mm).ceil() as usize;
    for a in 0..3 {
        grid.origin[a] -= pad as f64 * spacing_mm;
        grid.dims[a] += 2 * pad;
    }
    // The second pass: both volumes, and the pairs.
    let mut truth = StreamCompounder::new(grid, Interpolation::Linear, threads)?;
    let mut edge = StreamCompounder::new(grid, Interpolation::Linear, threads)?;
    let mut pairs = TrajectoryPairs::default();
    for f in FrameStream::new(session, topics::GT_US_LABEL, &sources, "eval: the vessel volumes").map_err(e)? {
        let f = f.map_err(e)?;
        if let Some((_, m)) = &f.poses[0] {
            truth.add(&f.pixels, f.width, f.height, *m);
        }
        if let Some((_, m)) = &f.poses[1] {
            edge.add(&f.pixels, f.width, f.height, *m);
        }
        if let (Some((t, _)), Some((p, _))) = (&f.poses[0], &f.poses[1]) {
            pairs.push(&(t * true_centre), &(p * centre));
        }
    }
    let trajectory = pairs.metrics(DEFAULT_TAU_MM).map_err(|x| format!("{}: {x}", session.file()))?;
    let (frames_true, frames_edge) = (truth.frames(), edge.frames());
    let t = label_volume(truth.finish());
    let p = label_volume(edge.finish());
    let inside = |v: &Volume| v.values.iter().map(|&x| x > 127).collect::<Vec<bool>>();
    let reconstruction = reconstruction_metrics(&p.1, &t.1, &inside(&p.0), &inside(&t.0));
    let tree = crate::surface::KdTree::new(t.1.vertices());
    let surface_distances = p.1.vertices().iter().map(|v| tree.nearest(v)).collect();
    Ok(Evaluation {
        trajectory,
        reconstruction,
        grid,
        frames_true,
        frames_edge,
        edge: p,
        truth: t,
        centres: pairs.centres,
        surface_distances,
    })
}

/// The B-mode volume with the edge's poses on the evaluation's grid (for the report's slices):
/// one more pass, the US frames pasted as they come.
pub fn bmode_volume(session: &SessionReader, grid: &Grid, threads: usize) -> Result<Volume, String> {
    let mut v = StreamCompounder::new(*grid, Interpolation::Linear, threads)?;
    for f in FrameStream::new(session, topics::US_IMAGE, &[PoseSource::Edge], "report: the B-mode volume").map_err(|e| e.to_string())? {
        let f = f.map_err(|e| e.to_string())?;
        if let Some((_, m)) = &f.poses[0] {
            v.add(&f.pixels, f.width, f.height, *m);
        }
    }
    Ok(v.finish())
}

/// The paper's trajectory metrics gathered a frame pair at a time: the same figures as
/// [`sonotrack_shared::metrics::trajectory_metrics`] over the whole sequences, bit for bit, keeping of each pair only its two
/// positions (48 bytes a frame; the report draws them). The alignment to the first frame moves a
/// position by the first pose alone, so the aligned positions are made again from these at the end.
#[derive(Default)]
pub struct TrajectoryPairs {
    /// The first reference and estimate, inverted: the alignment.
    first: Option<(Isometry3<f64>, Isometry3<f64>)>,
    mae: [f64; 6],
    /// Per pair, the reference's position and the estimate's (board frame, mm).
    pub centres: Vec<([f64; 3], [f64; 3])>,
}

fn wrap_degrees(d: f64) -> f64 {
    let w = (d + 180.0).rem_euclid(360.0) - 180.0;
    if w == -180.0 {
        180.0
    } else {
        w
    }
}

impl TrajectoryPairs {
    /// One frame: the reference pose and the estimate's.
    pub fn push(&mut self, reference: &Isometry3<f64>, estimate: &Isometry3<f64>) {
        let (r0, e0) = *self.first.get_or_insert_with(|| (reference.inverse(), estimate.inverse()));
        let (va, vb) = (to_report_vector(&(r0 * reference)), to_report_vector(&(e0 * estimate)));
        for k in 0..6 {
            let d = vb[k] - va[k];
            self.mae[k] += if k < 3 { d.abs() } else { wrap_degrees(d).abs() };
        }
        let xyz = |p: &Isometry3<f64>| [p.translation.x, p.translation.y, p.translation.z];
        self.centres.push((xyz(reference), xyz(estimate)));
    }

    pub fn len(&self) -> usize {
        self.centres.len()
    }

    pub fn is_empty(&self) -> bool {
        self.centres.is_empty()
    }

    /// The metrics, as [`sonotrack_shared::metrics::trajectory_metrics`] computes them.
    pub fn metrics(&self, tau_mm: f64) -> Result<TrajectoryMetrics, MetricsError> {
        let Some((r0, e0)) = self.first else { return Err(MetricsError::Empty) };
        let n = self.centres.len();
        let mut mae = self.mae;
        for m in &mut mae {
            *m /= n as f64;
        }
        // (T_0^-1 T_i)'s translation: T_0^-1's plus its rotation of T_i's translation.
        let aligned =
            |first: &Isometry3<f64>, t: [f64; 3]| first.translation.vector + first.rotation.transform_vector(&nalgebra::Vector3::from(t));
        let p: Vec<_> = self.centres.iter().map(|c| aligned(&r0, c.0)).collect();
        let q: Vec<_> = self.centres.iter().map(|c| aligned(&e0, c.1)).collect();
        Ok(sonotrack_shared::metrics::position_metrics(mae, &p, &q, tau_mm))
    }
}
