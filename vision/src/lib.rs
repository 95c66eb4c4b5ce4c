//! The camera branch of sonotrack: from camera frames to the probe's pose, as pure functions
//! over plain data (frames, board, calibration in; detections and poses out), and one adapter,
//! [`recorded`], that feeds them a session file's frames.
//!
//! Both the edge (live and offline tracking) and the calibration toolkit use it, so the toolkit
//! links no bus, no V4L2 and no inference engine.
//! - [`detect`]: the `TagDetector` seam and its implementations (ours, OpenCV's aruco, AprilTag 3);
//! - [`pose`]: one view's board pose by PnP (homography start, Huber-weighted LM, covariance);
//! - [`fuse`]: both views in one least-squares problem over a constant-twist piece of trajectory;
//! - [`track`]: a whole recording: view poses, fused poses, every ultrasound frame's pose;
//! - [`recorded`]: every camera frame of a recorded session decoded and detected.

pub mod detect;
pub mod fuse;
pub mod pose;
pub mod recorded;
pub mod track;
