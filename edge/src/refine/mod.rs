//! Learned global-to-local refinement (the paper's US + Dual-Cam fusion) on the edge.
//!
//! The camera branch's poses are globally anchored but jittery; the B-mode sequence carries the
//! local motion. A model trained in `training/` predicts, for each 16-frame window, a residual
//! per frame that is applied in SE(3) on the right of the Dual-Cam pose of the image centre:
//! `T_board_centre = T_board_centre_cam * T_res`. Split like the rest of the edge:
//! - [`inputs`]: what the models see, built from tracking results and B-mode frames (pure);
//! - [`merge`]: overlapping windows merged with triangular weights at a fixed lag (pure);
//! - [`model`]: the shipped ONNX models run by tract (two per-frame graphs, the window model);
//! - [`stage`]: the streaming stage the `refine` node and `process --refine` both run;
//! - [`dataset`]: a session's windows written as NumPy arrays for `training/`.

pub mod dataset;
pub mod inputs;
pub mod merge;
pub mod model;
pub mod stage;
