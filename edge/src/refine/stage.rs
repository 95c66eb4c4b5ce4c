//! The streaming refinement stage: US frames with their camera poses in, refined image-centre
//! poses out, each `lag` frames after it arrived. The `refine` node and `process --refine` run
//! this same stage, so a recording refines offline exactly as it would live.
//!
//! Every refinable frame (a Dual-Cam pose and a readable B-mode image) ends one window; the first
//! frames of a stream, and those after a dropped frame or a lost board, end rested windows
//! ([`super::inputs::rested_window`]). A frame that is not refinable passes through with its
//! Dual-Cam pose, flagged `refined: false` with the reason.

use std::collections::{BTreeMap, VecDeque};
use std::time::Instant;

use nalgebra::Isometry3;
use sonotrack_shared::Nanos;

use super::inputs::{from_net_vector, rested_window, window_inputs, RefineFrame, WINDOW};
use super::merge::{merge_at, RanWindow};
use super::model::{RefineError, RefineModel};
use crate::bus::thread_cpu_ns;

/// The stage's CPU by graph so far (the calling thread's CPU time), ns.
#[derive(Clone, Copy, Debug, Default)]
pub struct StageCpu {
    pub encoder_ns: i64,
    pub frame_ns: i64,
    /// A window's camera inputs and features gathered.
    pub window_inputs_ns: i64,
    pub window_ns: i64,
}

/// One refined US frame.
#[derive(Clone, Debug)]
pub struct RefinedSample {
    pub sequence: u32,
    pub capture: Nanos,
    /// The image-centre pose: refined, the Dual-Cam pose passed through, or none at all.
    pub t_board_centre: Option<Isometry3<f64>>,
    pub refined: bool,
    /// Why the pose was passed through or is missing.
    pub reason: String,
    /// Each branch's own merged motion from the previous frame (the Table 2 rows of the branches).
    pub cam_motion: Option<[f64; 6]>,
    pub us_motion: Option<[f64; 6]>,
}

struct Slot {
    frame: RefineFrame,
    tokens: Option<Vec<f32>>,
    /// The frame's features (from its tokens and its predecessors').
    features: Option<Vec<f32>>,
}

/// See the module docs. `push` in capture order, `finish` at the end of the stream.
pub struct RefineStage<'m> {
    model: &'m mut RefineModel,
    lag: usize,
    /// Frames from index `base` on.
    slots: VecDeque<Slot>,
    base: usize,
    next_emit: usize,
    /// Index of the first frame of the run of refinable frames the newest frame ends, if it is refinable.
    run_start: Option<usize>,
    /// By the frame each ends at.
    windows: BTreeMap<usize, RanWindow>,
    /// Windows run; frames that ended none (not refinable).
    pub refined_windows: usize,
    pub skipped_windows: usize,
    window_features: Vec<f32>,
    frame_ms: Vec<f64>,
    window_ms: Vec<f64>,
    pub cpu: StageCpu,
}

impl<'m> RefineStage<'m> {
    pub fn new(model: &'m mut RefineModel, lag: usize) -> Self {
        assert!(lag < WINDOW);
        RefineStage {
            model,
            lag,
            slots: VecDeque::new(),
            base: 0,
            next_emit: 0,
            run_start: None,
            windows: BTreeMap::new(),
            refined_windows: 0,
            skipped_windows: 0,
            window_features: Vec::new(),
            frame_ms: Vec::new(),
            window_ms: Vec::new(),
            cpu: StageCpu::default(),
        }
    }

    pub fn lag(&self) -> usize {
        self.lag
    }

    /// One US frame: its camera poses and its B-mode input (`None` if the image was unreadable).
    pub fn push(&mut self, frame: RefineFrame, us: Option<&[f32]>) -> Result<Vec<RefinedSample>, RefineError> {
        let begun = Instant::now();
        let t0 = thread_cpu_ns();
        let tokens = us.map(|u| self.model.encode(u)).transpose()?;
        let t1 = thread_cpu_ns();
        self.cpu.encoder_ns += t1 - t0;
        let features = match &tokens {
            Some(t) => {
                let f = self.model.frame_features(&self.with_predecessors(&frame, t))?;
                self.frame_ms.push(begun.elapsed().as_secs_f64() * 1e3);
                Some(f)
            }
            None => None,
        };
        self.cpu.frame_ns += thread_cpu_ns() - t1;
        let newest = self.base + self.slots.len();
        let follows = self.slots.back().is_some_and(|s| s.frame.sequence.wrapping_add(1) == frame.sequence);
        let refinable = frame.dual.is_some() && features.is_some();
        self.run_start = match (refinable, self.run_start) {
            (false, _) => None,
            (true, Some(a)) if follows => Some(a),
            (true, _) => Some(newest),
        };
        self.slots.push_back(Slot { frame, tokens, features });
        match self.run_start {
            Some(a) => self.run_window(newest, a)?,
            None => self.skipped_windows += 1,
        }
        let mut out = Vec::new();
        while self.next_emit + self.lag <= newest {
            out.push(self.emit(self.next_emit));
            self.next_emit += 1;
        }
        self.prune();
        Ok(out)
    }

    /// Time of each frame's graphs (encoder and frame context) and each window-model run so far, ms.
    pub fn timing(&self) -> (Vec<f64>, Vec<f64>) {
        (self.frame_ms.clone(), self.window_ms.clone())
    }

    /// The tokens of the two frames before `frame` and its own, oldest first. A predecessor that
    /// is not there (the start of the stream, a dropped or unreadable frame) repeats the frame
    /// after it, as in training.
    fn with_predecessors(&self, frame: &RefineFrame, tokens: &[f32]) -> Vec<f32> {
        let previous = |k: usize| self.slots.len().checked_sub(k).map(|i| &self.slots[i]);
        let p1 = previous(1).filter(|s| s.frame.sequence.wrapping_add(1) == frame.sequence).and_then(|s| s.tokens.as_deref());
        let p2 = p1.and(previous(2)).filter(|s| s.frame.sequence.wrapping_add(2) == frame.sequence).and_then(|s| s.tokens.as_deref());
        let p1 = p1.unwrap_or(tokens);
        let p2 = p2.unwrap_or(p1);
        [p2, p1, tokens].concat()
    }

    /// The frames still held back by the lag.
    pub fn finish(&mut self) -> Vec<RefinedSample> {
        let end = self.base + self.slots.len();
        let out = (self.next_emit..end).map(|t| self.emit(t)).collect();
        self.next_emit = end;
        out
    }

    fn slot(&self, index: usize) -> &Slot {
        &self.slots[index - self.base]
    }

    /// The window ending at frame `end`, in a run of refinable frames that began at `run_start`.
    fn run_window(&mut self, end: usize, run_start: usize) -> Result<(), RefineError> {
        let t0 = thread_cpu_ns();
        let first = run_start.max((end + 1).saturating_sub(WINDOW));
        let real: Vec<RefineFrame> = (first..=end).map(|i| self.slot(i).frame.clone()).collect();
        let inputs = window_inputs(&rested_window(&real)).expect("a run of refinable frames makes a window");
        self.window_features.clear();
        let features = |i: usize| self.slots[i - self.base].features.as_deref().expect("refinable frames have features");
        for _ in 0..WINDOW - real.len() {
            self.window_features.extend_from_slice(features(first));
        }
        for i in first..=end {
            self.window_features.extend_from_slice(features(i));
        }
        let begun = Instant::now();
        let t1 = thread_cpu_ns();
        self.cpu.window_inputs_ns += t1 - t0;
        let outputs = self.model.window(&self.window_features, &inputs)?;
        self.window_ms.push(begun.elapsed().as_secs_f64() * 1e3);
        self.cpu.window_ns += thread_cpu_ns() - t1;
        self.windows.insert(end, RanWindow { outputs, first });
        self.refined_windows += 1;
        Ok(())
    }

    fn emit(&self, t: usize) -> RefinedSample {
        let slot = self.slot(t);
        let f = &slot.frame;
        let m = merge_at(t, self.lag, |e| self.windows.get(&e));
        let mut sample = RefinedSample {
            sequence: f.sequence,
            capture: f.capture,
            t_board_centre: f.dual,
            refined: false,
            reason: String::new(),
            cam_motion: m.cam_motion,
            us_motion: m.us_motion,
        };
        match (f.dual, m.residual) {
            (None, _) => sample.reason = f.reason.clone(),
            (Some(cam), Some(res)) => {
                sample.t_board_centre = Some(cam * from_net_vector(&res));
                sample.refined = true;
            }
            (Some(_), None) if slot.features.is_none() => sample.reason = format!("camera only: US frame {} unreadable", f.sequence),
            (Some(_), None) => sample.reason = "camera only: no window holds the frame".to_string(),
        }
        sample
    }

    /// Keeps the frames later windows and emissions need, and the windows later frames merge.
    fn prune(&mut self) {
        let end = self.base + self.slots.len();
        let keep_from = self.next_emit.min(end.saturating_sub(WINDOW - 1));
        while self.base < keep_from {
            self.slots.pop_front();
            self.base += 1;
        }
        self.windows = self.windows.split_off(&self.next_emit);
    }
}
