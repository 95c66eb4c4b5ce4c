//! `eval`: a tracked simulated session reconstructed twice, with the edge's poses and with the
//! true ones, scored with the paper's metrics: the trajectory's (MAE, FDR, ADR, MD, AD, HD_traj of
//! the US image centre, frames paired by sequence) and the reconstruction's (HD_surf, Chamfer,
//! Dice, Jaccard of the vessel volumes compounded from the simulator's masks on one grid, surfaces
//! at the mask's half level where the frames reached).

use nalgebra::{Isometry3, Translation3};
use sonotrack_shared::metrics::{trajectory_metrics, TrajectoryMetrics, DEFAULT_TAU_MM};
use sonotrack_shared::session::{topics, Session};

use crate::compound::{compound_volume, grid_around, Clip, Grid, Positions, Volume};
use crate::plus::{Compounding, Interpolation};
use crate::session::{frames_of, PoseSource, SessionFrames};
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

fn label_volume(grid: &Grid, sf: &SessionFrames, threads: usize) -> (Volume, Mesh) {
    let fr = sf.frames();
    let clip = Clip::from_rectangle([0, 0], [0, 0], sf.width, sf.height);
    let volume = compound_volume(grid, &fr, &clip, Interpolation::Linear, Compounding::Mean, Positions::Double, threads);
    let values: Vec<f32> = volume.values.iter().map(|&v| v as f32).collect();
    let mesh = isosurface(grid, &values, 127.5, Some(&volume.hit));
    (volume, mesh)
}

pub fn evaluate(session: &Session, spacing_mm: f64, threads: usize) -> Result<Evaluation, String> {
    let e = |x: sonotrack_shared::session::SessionError| x.to_string();
    let truth = frames_of(session, topics::GT_US_LABEL, PoseSource::GroundTruth).map_err(e)?;
    let edge = frames_of(session, topics::GT_US_LABEL, PoseSource::Edge).map_err(e)?;
    if truth.pixels.is_empty() || edge.pixels.is_empty() {
        return Err(format!("{}: no US frame has both a vessel mask and a pose", session.file));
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
    let by_seq: std::collections::HashMap<u32, Isometry3<f64>> =
        truth.sequences.iter().copied().zip(truth.t_board_image.iter().copied()).collect();
    let (reference, estimate): (Vec<_>, Vec<_>) =
        edge.sequences.iter().zip(&edge.t_board_image).filter_map(|(s, p)| by_seq.get(s).map(|t| (t * true_centre, p * centre))).unzip();
    let trajectory = trajectory_metrics(&reference, &estimate, DEFAULT_TAU_MM).map_err(|x| format!("{}: {x}", session.file))?;
    let xyz = |p: &Isometry3<f64>| [p.translation.x, p.translation.y, p.translation.z];
    let centres = reference.iter().zip(&estimate).map(|(r, e)| (xyz(r), xyz(e))).collect();
    // One grid for both: around the true frames, with room.
    let clip = Clip::from_rectangle([0, 0], [0, 0], truth.width, truth.height);
    let mut grid = grid_around(&truth.frames(), &clip, [spacing_mm; 3]).expect("frames");
    let pad = (PAD_MM / spacing_mm).ceil() as usize;
    for a in 0..3 {
        grid.origin[a] -= pad as f64 * spacing_mm;
        grid.dims[a] += 2 * pad;
    }
    let t = label_volume(&grid, &truth, threads);
    let p = label_volume(&grid, &edge, threads);
    let inside = |v: &Volume| v.values.iter().map(|&x| x > 127).collect::<Vec<bool>>();
    let reconstruction = reconstruction_metrics(&p.1, &t.1, &inside(&p.0), &inside(&t.0));
    let tree = crate::surface::KdTree::new(t.1.vertices());
    let surface_distances = p.1.vertices().iter().map(|v| tree.nearest(v)).collect();
    Ok(Evaluation {
        trajectory,
        reconstruction,
        grid,
        frames_true: truth.pixels.len(),
        frames_edge: edge.pixels.len(),
        edge: p,
        truth: t,
        centres,
        surface_distances,
    })
}

/// The B-mode volume with the edge's poses on the evaluation's grid (for the report's slices).
pub fn bmode_volume(session: &Session, grid: &Grid, threads: usize) -> Result<Volume, String> {
    let sf = frames_of(session, topics::US_IMAGE, PoseSource::Edge).map_err(|e| e.to_string())?;
    let clip = Clip::from_rectangle([0, 0], [0, 0], sf.width, sf.height);
    Ok(compound_volume(grid, &sf.frames(), &clip, Interpolation::Linear, Compounding::Mean, Positions::Double, threads))
}
