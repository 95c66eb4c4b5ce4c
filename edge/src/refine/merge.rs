//! Overlapping windows merged into one estimate per frame, at a fixed lag.
//!
//! Every refinable frame `e` ends one window, frames `e - 15..=e`; where the stream (or a run of
//! refinable frames after a gap) began fewer than 16 frames before, its first frame stands in
//! for the frames before it ([`super::inputs::rested_window`]). Frame `t` is emitted when frame
//! `t + lag` arrives, from the windows ending by then that hold it as a real frame, each weighted
//! by the triangular weight of `t`'s position in it (centre frames count most). A frame near a
//! window's end is where the window saw nothing after it; the lag is what lets windows that have
//! `t` nearer their centre be complete in time. At the end of a stream the last frames are merged
//! from the windows there are; that is the same rule, since no later window exists.
//!
//! A run's first frame also takes the outputs of its rested copies: in a rested window every
//! position up to the first real frame is that frame, and training asks the same residual of
//! each. Their mean is the better estimate, and this frame's error is the one the trajectory
//! metrics carry to every later frame (they align the trajectories at it).

use sonotrack_shared::Nanos;

use super::inputs::WINDOW;

/// The longest lag the refinement may add to a pose (the 300 ms).
pub const MAX_LAG_NS: Nanos = 300_000_000;

/// What the window model gives for one window.
#[derive(Clone, Debug, PartialEq)]
pub struct WindowOutputs {
    /// Per frame, the residual `T_res` as a network 6-vector.
    pub residual: [[f32; 6]; WINDOW],
    /// The camera branch alone: frame-to-frame motion of the image centre.
    pub cam_motion: [[f32; 6]; WINDOW - 1],
    /// The US branch alone: frame-to-frame motion of the image centre.
    pub us_motion: [[f32; 6]; WINDOW - 1],
}

/// The triangular weight of position `j` among `n`: 1 at both ends, largest in the middle.
pub fn triangular_weight(j: usize, n: usize) -> f64 {
    (j + 1).min(n - j) as f64
}

/// The lag in frames for a nominal US frame period: as many frames as fit in [`MAX_LAG_NS`] at a
/// period 2 % longer (a grabber's frames come a little late, never early), at most 15.
pub fn lag_frames(frame_period_ns: Nanos) -> usize {
    ((MAX_LAG_NS * 50 / (frame_period_ns.max(1) * 51)) as usize).min(WINDOW - 1)
}

/// A window the stage ran, keyed by the frame it ends at.
#[derive(Clone, Debug, PartialEq)]
pub struct RanWindow {
    pub outputs: WindowOutputs,
    /// Index of its first real frame (later than `end - 15` in a rested window).
    pub first: usize,
}

/// One frame's merged estimates; `None` where no window gave one.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Merged {
    pub residual: Option<[f64; 6]>,
    /// Motion from frame `t - 1` to `t`.
    pub cam_motion: Option<[f64; 6]>,
    pub us_motion: Option<[f64; 6]>,
    /// Windows that contributed to the residual.
    pub windows: usize,
}

fn weighted(items: impl Iterator<Item = ([f32; 6], f64)>) -> Option<[f64; 6]> {
    let (mut sum, mut total) = ([0.0; 6], 0.0);
    for (v, w) in items {
        for k in 0..6 {
            sum[k] += v[k] as f64 * w;
        }
        total += w;
    }
    (total > 0.0).then(|| sum.map(|s| s / total))
}

/// Merges frame `t` from the windows `window(end)` returns that end by frame `t + lag`. Residuals
/// are averaged as vectors: they are corrections of a fraction of a millimetre and degree, where
/// SE(3) is flat. A motion counts only between two real frames of a window.
pub fn merge_at<'a>(t: usize, lag: usize, window: impl Fn(usize) -> Option<&'a RanWindow>) -> Merged {
    let window = &window;
    // The windows ending within the lag that hold frame `min_first` as a real frame, by their end.
    let holding = move |min_first: usize| {
        (t..=t + lag.min(WINDOW - 1)).filter_map(move |e| window(e).filter(|w| w.first <= min_first).map(|w| (e, w)))
    };
    let holders: Vec<(usize, &RanWindow)> = holding(t).collect();
    let residuals = holders.iter().flat_map(|&(e, w)| {
        let j = t + WINDOW - 1 - e;
        // Positions before `j` in a window whose first real frame is `t` are rested copies of it.
        let from = if w.first == t { 0 } else { j };
        (from..=j).map(move |i| (w.outputs.residual[i], triangular_weight(i, WINDOW)))
    });
    let motions = |pick: fn(&WindowOutputs) -> &[[f32; 6]; WINDOW - 1]| {
        let previous = t.checked_sub(1)?;
        weighted(holding(previous).filter(|&(e, _)| e < t + WINDOW - 1).map(|(e, w)| {
            let j = t + WINDOW - 1 - e;
            (pick(&w.outputs)[j - 1], triangular_weight(j - 1, WINDOW - 1))
        }))
    };
    Merged {
        windows: holders.len(),
        residual: weighted(residuals),
        cam_motion: motions(|w| &w.cam_motion),
        us_motion: motions(|w| &w.us_motion),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn window(value: f32, first: usize) -> RanWindow {
        RanWindow {
            outputs: WindowOutputs {
                residual: [[value; 6]; WINDOW],
                cam_motion: [[value; 6]; WINDOW - 1],
                us_motion: [[-value; 6]; WINDOW - 1],
            },
            first,
        }
    }

    #[test]
    fn lag_fits_the_budget() {
        assert_eq!(lag_frames(33_333_333), 8);
        assert_eq!(lag_frames(100_000_000), 2);
        assert_eq!(lag_frames(1_000_000), WINDOW - 1);
    }

    #[test]
    fn only_windows_ending_within_the_lag_count() {
        // Window e ends at frame e; the stream began at frame 0.
        let windows: Vec<RanWindow> = (0..40usize).map(|e| window(e as f32, e.saturating_sub(WINDOW - 1))).collect();
        let get = |e: usize| windows.get(e);
        // Frame 20 with lag 8: windows ending at 20..=28.
        let m = merge_at(20, 8, get);
        assert_eq!(m.windows, 9);
        let w: Vec<f64> = (20..=28).map(|e| triangular_weight(20 + 15 - e, WINDOW)).collect();
        let expect = (20..=28).zip(&w).map(|(e, w)| e as f64 * w).sum::<f64>() / w.iter().sum::<f64>();
        assert!((m.residual.unwrap()[0] - expect).abs() < 1e-9);
        assert_eq!(m.us_motion.unwrap()[0], -m.cam_motion.unwrap()[0]);
        // The first frames are refined by rested windows, and have no motion into frame 0.
        assert_eq!(merge_at(0, 8, get).windows, 9);
        // Frame 0 also takes its rested copies: window e holds it at positions 0..=15 - e.
        let rested = |value: fn(usize) -> f32| {
            let windows: Vec<RanWindow> = (0..20usize)
                .map(|e| {
                    let mut w = window(0.0, e.saturating_sub(WINDOW - 1));
                    for (i, r) in w.outputs.residual.iter_mut().enumerate() {
                        *r = [value(i); 6];
                    }
                    w
                })
                .collect();
            merge_at(0, 8, |e| windows.get(e)).residual.unwrap()[0]
        };
        let (sum, total) = (0..=8usize)
            .flat_map(|e| (0..=15 - e).map(|i| (i as f64 * triangular_weight(i, WINDOW), triangular_weight(i, WINDOW))))
            .fold((0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
        assert!((rested(|i| i as f32) - sum / total).abs() < 1e-9);
        // Frame 1 is no run's first frame: only its own position in each window counts.
        let m = merge_at(1, 8, get);
        let w: Vec<f64> = (1..=9).map(|e| triangular_weight(1 + 15 - e, WINDOW)).collect();
        let expect = (1..=9usize).zip(&w).map(|(e, w)| e as f64 * w).sum::<f64>() / w.iter().sum::<f64>();
        assert!((m.residual.unwrap()[0] - expect).abs() < 1e-9);
        assert!(merge_at(0, 8, get).cam_motion.is_none());
        assert!(merge_at(1, 8, get).cam_motion.is_some());
        // A missing window is skipped, not zero.
        let m = merge_at(20, 8, |e| if e == 28 { None } else { windows.get(e) });
        assert_eq!(m.windows, 8);
    }

    #[test]
    fn a_window_counts_only_for_its_real_frames() {
        // A gap before frame 30: windows ending at 30.. begin there (rested), earlier ones end by 29.
        let windows: Vec<RanWindow> =
            (0..60usize).map(|e| window(e as f32, if e >= 30 { (e.saturating_sub(15)).max(30) } else { e.saturating_sub(15) })).collect();
        let get = |e: usize| windows.get(e);
        // Frame 27 ends no window after 29: those ending at 30..=35 hold frame 30 on.
        assert_eq!(merge_at(27, 8, get).windows, 3);
        // Frame 30 is refined by the rested windows 30..=38; no motion reaches it across the gap.
        let m = merge_at(30, 8, get);
        assert_eq!(m.windows, 9);
        assert!(m.cam_motion.is_none());
        assert!(merge_at(31, 8, get).cam_motion.is_some());
    }
}
