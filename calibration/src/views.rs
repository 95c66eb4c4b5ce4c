//! Board views: one camera frame's tag corners paired with their places on the board, and the
//! still views calibration rests on.
//!
//! A calibration recording holds the probe still for a moment in each pose. Frames taken while it
//! moves carry motion blur and rolling-shutter shear, so only the middle frame of each run of
//! frames in which the board stays put in the image becomes a calibration view; the run's time
//! span is what the other streams (the tracker) are averaged over.

use nalgebra::Point3;
use sonotrack_shared::board::Board;
use sonotrack_shared::Nanos;
use sonotrack_vision::track::CameraFrame;

/// One frame's tags: corners on the board (z = 0) and in the image (pixel centres at integers).
#[derive(Clone, Debug)]
pub struct BoardView {
    pub sequence: u32,
    /// The view's instant: mid-exposure of the mean row of its corners (ns, latency-corrected):
    /// under a rolling shutter the board's pose belongs to the rows it was seen in.
    pub time: Nanos,
    pub tag_ids: Vec<u32>,
    /// Four per tag, in the order of `tag_ids`.
    pub board_points: Vec<Point3<f64>>,
    pub image_points: Vec<[f64; 2]>,
}

impl BoardView {
    pub fn corner_count(&self) -> usize {
        self.image_points.len()
    }

    /// The view with only the tags at these positions (of `tag_ids`).
    pub fn keep_tags(&self, keep: &[usize]) -> BoardView {
        BoardView {
            tag_ids: keep.iter().map(|&t| self.tag_ids[t]).collect(),
            board_points: keep.iter().flat_map(|&t| self.board_points[4 * t..4 * t + 4].iter().copied()).collect(),
            image_points: keep.iter().flat_map(|&t| self.image_points[4 * t..4 * t + 4].iter().copied()).collect(),
            ..self.clone()
        }
    }
}

/// A camera's readout: a frame's stamp is the start of row 0's exposure; row `r` starts
/// `r * line_time_ns` later and is exposed for `exposure_ns`.
#[derive(Clone, Copy, Debug, Default)]
pub struct Readout {
    pub line_time_ns: Nanos,
    pub exposure_ns: Nanos,
}

/// The board views of one camera's frames (time order); frames without a board tag are left out.
pub fn board_views(frames: &[CameraFrame], board: &Board, readout: Readout) -> Vec<BoardView> {
    frames
        .iter()
        .filter(|f| f.error.is_none())
        .filter_map(|f| {
            let mut view = BoardView { sequence: f.sequence, time: f.start, tag_ids: vec![], board_points: vec![], image_points: vec![] };
            for d in &f.detections {
                if view.tag_ids.contains(&d.id) {
                    continue;
                }
                if let Some(c) = board.tag_corners(d.id) {
                    view.tag_ids.push(d.id);
                    view.board_points.extend(c);
                    view.image_points.extend(d.corners);
                }
            }
            if view.tag_ids.is_empty() {
                return None;
            }
            let mean_row = view.image_points.iter().map(|p| p[1]).sum::<f64>() / view.image_points.len() as f64;
            view.time += readout.exposure_ns / 2 + (readout.line_time_ns as f64 * mean_row.max(0.0)).round() as Nanos;
            Some(view)
        })
        .collect()
}

/// Consecutive frames over which the board did not move in the image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StillRun {
    /// Indices into the views: first, last and the middle one (the calibration view).
    pub first: usize,
    pub last: usize,
    pub middle: usize,
    /// Instants of the first and last frames (ns).
    pub start: Nanos,
    pub end: Nanos,
}

/// Median displacement (px) of the corners two views share, or `None` when they share fewer
/// than half of either's tags.
fn shift_px(a: &BoardView, b: &BoardView) -> Option<f64> {
    let mut d: Vec<f64> = Vec::new();
    for (i, id) in a.tag_ids.iter().enumerate() {
        if let Some(j) = b.tag_ids.iter().position(|x| x == id) {
            for k in 0..4 {
                let (p, q) = (a.image_points[4 * i + k], b.image_points[4 * j + k]);
                d.push((p[0] - q[0]).hypot(p[1] - q[1]));
            }
        }
    }
    if d.len() * 2 < 4 * a.tag_ids.len().max(b.tag_ids.len()) {
        return None;
    }
    Some(sonotrack_shared::stats::median_in_place(&mut d))
}

/// Runs of at least `min_frames` consecutive frames (a dropped frame or two allowed) in which
/// the board moved less than `max_shift_px` from frame to frame.
pub fn still_runs(views: &[BoardView], max_shift_px: f64, min_frames: usize) -> Vec<StillRun> {
    let mut runs = Vec::new();
    let mut first = 0;
    for i in 1..=views.len() {
        let continues = i < views.len()
            && views[i].sequence.wrapping_sub(views[i - 1].sequence) <= 3
            && shift_px(&views[i - 1], &views[i]).is_some_and(|s| s < max_shift_px);
        if !continues {
            let last = i - 1;
            if last + 1 - first >= min_frames {
                runs.push(StillRun { first, last, middle: (first + last) / 2, start: views[first].time, end: views[last].time });
            }
            first = i;
        }
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view(seq: u32, dx: f64) -> BoardView {
        BoardView {
            sequence: seq,
            time: seq as i64 * 33_000_000,
            tag_ids: vec![1, 2],
            board_points: vec![Point3::origin(); 8],
            image_points: (0..8).map(|k| [10.0 * k as f64 + dx, 5.0]).collect(),
        }
    }

    #[test]
    fn still_runs_are_split_by_motion_and_gaps() {
        let mut v: Vec<BoardView> = (0..6).map(|s| view(s, 0.01 * s as f64)).collect();
        v.extend((6..9).map(|s| view(s, 5.0 * s as f64)));
        v.extend((9..14).map(|s| view(s, 100.0)));
        v.extend((20..25).map(|s| view(s, 100.0)));
        let runs = still_runs(&v, 0.5, 4);
        assert_eq!(runs.iter().map(|r| (r.first, r.last)).collect::<Vec<_>>(), vec![(0, 5), (9, 13), (14, 18)]);
        assert_eq!(runs[0].middle, 2);
    }
}
