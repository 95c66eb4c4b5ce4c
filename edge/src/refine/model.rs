//! The shipped refinement models, run by tract-onnx on one thread.
//!
//! Three ONNX graphs (see `models/MODEL_CARD.md`). Once per frame: `us_encoder` maps a B-mode
//! frame `[1, 1, 64, 64]` to its patch tokens `[1, P, D]`, and `us_frame` the tokens of the frame
//! and its two predecessors `[1, 3, P, D]` to the frame's features `[1, K + 1, D]`. Once per
//! window: `refine_window` maps the features of 16 frames `[1, 16, K + 1, D]` and the camera inputs
//! `[1, 16, 6]` (left motion, right motion, Dual-Cam relative to the window's first frame) to the
//! residuals `[1, 16, 6]` and each branch's own motion estimate `[1, 15, 6]`. Normalisation lives inside the graphs: inputs and outputs are
//! millimetres and degrees.

use std::path::{Path, PathBuf};

use tract_onnx::prelude::*;
use tract_onnx::tract_core::ops::OpState;

use super::inputs::{WindowInputs, US_SIDE, WINDOW};
use super::merge::WindowOutputs;

/// Float or the int8 (QOperator) export of the same weights.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Precision {
    F32,
    Int8,
}

impl Precision {
    pub fn name(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::Int8 => "int8",
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum RefineError {
    #[error("{file}: cannot load the model: {what}")]
    Load { file: String, what: String },
    #[error("{file}: input {index} is {found}, expected {expected}")]
    Shape { file: String, index: usize, expected: String, found: String },
    #[error("{file}: inference failed: {what}")]
    Run { file: String, what: String },
}

/// One loaded graph, with the one state it runs in.
struct Graph {
    file: PathBuf,
    state: TypedSimpleState,
    /// The operators' states as a new state has them (the GRUs' zero hidden state): every run
    /// starts from these.
    fresh: Vec<Option<Box<dyn OpState>>>,
}

type TypedSimpleState = tract_onnx::tract_core::plan::SimpleState<TypedFact, Box<dyn TypedOp>>;

impl Graph {
    fn load(file: &Path, expected: &[&[usize]]) -> Result<(Self, Vec<Vec<usize>>), RefineError> {
        let name = file.display().to_string();
        let load = |what: String| RefineError::Load { file: name.clone(), what };
        if !file.exists() {
            return Err(load("no such file (train and export with training/train.sh, or pass --refine models/)".into()));
        }
        let model = tract_onnx::onnx().model_for_path(file).map_err(|e| load(format!("{e:#}")))?;
        let typed = model.into_optimized().map_err(|e| load(format!("{e:#}")))?;
        for (index, want) in expected.iter().enumerate() {
            let fact = typed.input_fact(index).map_err(|e| load(format!("{e:#}")))?;
            let found: Option<Vec<usize>> = fact.shape.as_concrete().map(|s| s.to_vec());
            if found.as_deref() != Some(*want) {
                return Err(RefineError::Shape {
                    file: name.clone(),
                    index,
                    expected: format!("{want:?} f32"),
                    found: format!("{:?}", fact.shape),
                });
            }
        }
        let outputs = (0..typed.output_outlets().map_err(|e| load(format!("{e:#}")))?.len())
            .map(|i| typed.output_fact(i).ok().and_then(|f| f.shape.as_concrete().map(|s| s.to_vec())).unwrap_or_default())
            .collect();
        let plan = typed.into_runnable().map_err(|e| load(format!("{e:#}")))?;
        let state = plan.spawn().map_err(|e| load(format!("{e:#}")))?;
        let fresh = state.op_states.clone();
        Ok((Graph { file: file.to_path_buf(), state, fresh }, outputs))
    }

    /// Runs the graph from a fresh state: a tract state keeps its operators' state between runs
    /// (the GRUs' hidden state, for streaming), and every window must start from zero as in
    /// training. The state itself is kept, with its operators' states put back as new: a new
    /// state per run (tract's `SimplePlan::run`) is a new session, whose matrix-product scratch
    /// buffers are allocated again and freed after every run.
    fn run(&mut self, inputs: TVec<TValue>) -> Result<TVec<TValue>, RefineError> {
        self.state.op_states.clone_from(&self.fresh);
        self.state.run(inputs).map_err(|e| RefineError::Run { file: self.file.display().to_string(), what: format!("{e:#}") })
    }
}

/// The refinement models in one folder.
pub struct RefineModel {
    encoder: Graph,
    frame: Graph,
    window: Graph,
    /// Patch tokens per frame and their width.
    pub tokens: usize,
    pub width: usize,
    /// Feature vectors per frame (K + 1).
    pub features: usize,
    pub precision: Precision,
    /// Bytes of both files.
    pub size_bytes: u64,
}

/// The file names in a models folder.
pub fn model_files(dir: &Path, precision: Precision) -> [PathBuf; 3] {
    ["us_encoder", "us_frame", "refine_window"].map(|g| dir.join(format!("{g}.{}.onnx", precision.name())))
}

impl RefineModel {
    pub fn load(dir: &Path, precision: Precision) -> Result<Self, RefineError> {
        let [enc, fr, win] = model_files(dir, precision);
        let (encoder, enc_out) = Graph::load(&enc, &[&[1, 1, US_SIDE, US_SIDE]])?;
        let [_, tokens, width] = enc_out.first().map(|s| s.as_slice()).unwrap_or(&[]) else {
            return Err(RefineError::Load { file: enc.display().to_string(), what: format!("output is {enc_out:?}, expected [1, P, D]") });
        };
        let (tokens, width) = (*tokens, *width);
        let (frame, fr_out) = Graph::load(&fr, &[&[1, 3, tokens, width]])?;
        let features = match fr_out.first().map(|s| s.as_slice()) {
            Some(&[1, k, d]) if d == width => k,
            _ => {
                return Err(RefineError::Load {
                    file: fr.display().to_string(),
                    what: format!("output is {fr_out:?}, expected [1, K + 1, {width}]"),
                })
            }
        };
        let (window, win_out) = Graph::load(&win, &[&[1, WINDOW, features, width], &[1, WINDOW, 6], &[1, WINDOW, 6], &[1, WINDOW, 6]])?;
        let want = [vec![1, WINDOW, 6], vec![1, WINDOW - 1, 6], vec![1, WINDOW - 1, 6]];
        if win_out != want {
            return Err(RefineError::Load {
                file: win.display().to_string(),
                what: format!("outputs are {win_out:?}, expected residual, cam_motion, us_motion {want:?}"),
            });
        }
        let size_bytes = [&enc, &fr, &win].iter().map(|f| std::fs::metadata(f).map_or(0, |m| m.len())).sum();
        Ok(RefineModel { encoder, frame, window, tokens, width, features, precision, size_bytes })
    }

    /// Floats per frame of encoder output.
    pub fn token_len(&self) -> usize {
        self.tokens * self.width
    }

    /// Floats per frame of frame features.
    pub fn feature_len(&self) -> usize {
        self.features * self.width
    }

    /// A frame's features from its tokens and its two predecessors', oldest first, concatenated.
    pub fn frame_features(&mut self, tokens3: &[f32]) -> Result<Vec<f32>, RefineError> {
        assert_eq!(tokens3.len(), 3 * self.token_len());
        let input = Tensor::from_shape(&[1, 3, self.tokens, self.width], tokens3).expect("shape matches length");
        let out = self.frame.run(tvec!(input.into()))?;
        let file = self.frame.file.display().to_string();
        Ok(out[0].to_plain_array_view::<f32>().map_err(|e| RefineError::Run { file, what: e.to_string() })?.iter().copied().collect())
    }

    /// One B-mode frame (from [`super::inputs::us_input`]) to its tokens.
    pub fn encode(&mut self, us: &[f32]) -> Result<Vec<f32>, RefineError> {
        assert_eq!(us.len(), US_SIDE * US_SIDE);
        let input = Tensor::from_shape(&[1, 1, US_SIDE, US_SIDE], us).expect("shape matches length");
        let out = self.encoder.run(tvec!(input.into()))?;
        Ok(out[0].to_plain_array_view::<f32>().map_err(|e| self.run_error(e))?.iter().copied().collect())
    }

    /// One window: the features of its 16 frames, concatenated, and its camera inputs.
    pub fn window(&mut self, features: &[f32], cam: &WindowInputs) -> Result<WindowOutputs, RefineError> {
        assert_eq!(features.len(), WINDOW * self.feature_len());
        let t = |shape: &[usize], data: &[f32]| -> TValue { Tensor::from_shape(shape, data).expect("shape matches length").into() };
        let inputs = tvec!(
            t(&[1, WINDOW, self.features, self.width], features),
            t(&[1, WINDOW, 6], &cam.cam_left),
            t(&[1, WINDOW, 6], &cam.cam_right),
            t(&[1, WINDOW, 6], &cam.cam_global),
        );
        let out = self.window.run(inputs)?;
        let mut w = WindowOutputs { residual: [[0.0; 6]; WINDOW], cam_motion: [[0.0; 6]; WINDOW - 1], us_motion: [[0.0; 6]; WINDOW - 1] };
        let rows = |v: &TValue, dst: &mut [[f32; 6]]| -> Result<(), String> {
            let s: Vec<f32> = v.to_plain_array_view::<f32>().map_err(|e| e.to_string())?.iter().copied().collect();
            if s.len() != dst.len() * 6 {
                return Err(format!("output of {} values, expected {}", s.len(), dst.len() * 6));
            }
            for (r, chunk) in dst.iter_mut().zip(s.chunks_exact(6)) {
                r.copy_from_slice(chunk);
            }
            Ok(())
        };
        let file = self.window.file.display().to_string();
        let err = |what: String| RefineError::Run { file: file.clone(), what };
        rows(&out[0], &mut w.residual).map_err(err)?;
        rows(&out[1], &mut w.cam_motion).map_err(err)?;
        rows(&out[2], &mut w.us_motion).map_err(err)?;
        Ok(w)
    }

    fn run_error(&self, e: impl std::fmt::Display) -> RefineError {
        RefineError::Run { file: self.encoder.file.display().to_string(), what: e.to_string() }
    }
}
