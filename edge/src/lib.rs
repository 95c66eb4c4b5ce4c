//! The edge: what runs on the probe holder's board.
//!
//! Algorithms here are pure functions over plain data (frames, calibration in; detections and
//! poses out); devices, the bus and files stay in the binary's adapters.
//! - [`detect`]: the `TagDetector` seam and its implementations;
//! - [`pose`]: one view's board pose by PnP (homography start, Huber-weighted LM, covariance).

pub mod detect;
pub mod pose;
