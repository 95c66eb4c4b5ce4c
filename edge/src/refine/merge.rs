//! Overlapping windows merged into one estimate per frame, at a fixed lag.
//!
//! Window `s` covers frames `s..s + 16` and exists once frame `s + 15` has arrived. Frame `t` is
//! emitted when frame `t + lag` arrives, from the windows complete by then, each weighted by the
//! triangular weight of `t`'s position in it (centre frames count most). A frame near a window's
//! start is at its edge, where the window saw no context before it; the lag is what lets a
//! window that has `t` nearer its centre be complete in time. At the end of a stream the last
//! frames are merged from the windows there are; that is the same rule, since no later window exists.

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

/// Merges frame `t` from the windows `window(s)` returns (complete, refinable windows only) that
/// are complete by frame `t + lag`. Residuals are averaged as vectors: they are corrections of a
/// fraction of a millimetre and degree, where SE(3) is flat.
pub fn merge_at<'a>(t: usize, lag: usize, window: impl Fn(usize) -> Option<&'a WindowOutputs>) -> Merged {
    let first = t.saturating_sub(WINDOW - 1);
    let in_time = |s: usize| s + WINDOW - 1 <= t + lag;
    let residuals: Vec<([f32; 6], f64)> = (first..=t)
        .filter(|&s| in_time(s))
        .filter_map(|s| window(s).map(|w| (w.residual[t - s], triangular_weight(t - s, WINDOW))))
        .collect();
    let motions = |pick: fn(&WindowOutputs) -> &[[f32; 6]; WINDOW - 1]| {
        if t == 0 {
            return None;
        }
        weighted(
            (t.saturating_sub(WINDOW - 1)..t)
                .filter(|&s| in_time(s))
                .filter_map(|s| window(s).map(|w| (pick(w)[t - 1 - s], triangular_weight(t - 1 - s, WINDOW - 1)))),
        )
    };
    Merged {
        windows: residuals.len(),
        residual: weighted(residuals.into_iter()),
        cam_motion: motions(|w| &w.cam_motion),
        us_motion: motions(|w| &w.us_motion),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn window(value: f32) -> WindowOutputs {
        WindowOutputs { residual: [[value; 6]; WINDOW], cam_motion: [[value; 6]; WINDOW - 1], us_motion: [[-value; 6]; WINDOW - 1] }
    }

    #[test]
    fn lag_fits_the_budget() {
        assert_eq!(lag_frames(33_333_333), 8);
        assert_eq!(lag_frames(100_000_000), 2);
        assert_eq!(lag_frames(1_000_000), WINDOW - 1);
    }

    #[test]
    fn only_windows_complete_within_the_lag_count() {
        let windows: Vec<WindowOutputs> = (0..40).map(|s| window(s as f32)).collect();
        let get = |s: usize| windows.get(s);
        // Frame 20 with lag 8: windows 5..=13 (13 + 15 = 28 = 20 + 8).
        let m = merge_at(20, 8, get);
        assert_eq!(m.windows, 9);
        let w: Vec<f64> = (5..=13).map(|s| triangular_weight(20 - s, WINDOW)).collect();
        let expect = (5..=13).zip(&w).map(|(s, w)| s as f64 * w).sum::<f64>() / w.iter().sum::<f64>();
        assert!((m.residual.unwrap()[0] - expect).abs() < 1e-9);
        assert_eq!(m.us_motion.unwrap()[0], -m.cam_motion.unwrap()[0]);
        // The first frames have no window in time.
        assert_eq!(merge_at(2, 8, get).windows, 0);
        assert!(merge_at(2, 8, get).residual.is_none());
        // A missing window is skipped, not zero.
        let m = merge_at(20, 8, |s| if s == 13 { None } else { windows.get(s) });
        assert_eq!(m.windows, 8);
    }
}
