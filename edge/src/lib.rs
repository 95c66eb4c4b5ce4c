//! The edge: what runs on the probe holder's board.
//!
//! Algorithms here are pure functions over plain data (frames, calibration in; detections and
//! poses out); devices, the bus and files stay in the binary's adapters.
//! - [`detect`]: the `TagDetector` seam and its implementations;
//! - [`bench`]: accuracy of the camera branch on recordings with ground truth;
//! - [`bus`]: the iceoryx2 shared-memory services the frames travel on;
//! - [`capture`]: V4L2 sources (mode negotiation, buffer stamps, drops) and their device adapter;
//! - [`pose`]: one view's board pose by PnP (homography start, Huber-weighted LM, covariance);
//! - [`fuse`]: both views in one least-squares problem over a constant-twist piece of trajectory;
//! - [`track`]: a whole recording: view poses, fused poses, every ultrasound frame's pose;
//! - [`recording`]: the adapter between session files and tracking (decode, detect, write back);
//! - [`refine`]: the learned refinement of the Dual-Cam poses from the B-mode sequence (tract);
//! - [`replay`]: a recording published into the bus in place of the devices;
//! - [`jpeg`]: MJPEG to luma, decoded straight into a shared-memory sample;
//! - [`nodes`]: the processes of the live graph (tracker, fuser, links, recorder, capture) and their supervisor;
//! - [`supervisor`]: `run`, the node graph as supervised processes;
//! - [`links`]: the adapters that carry poses off the edge (OpenIGTLink server, serial pose link).

pub mod bench;
pub mod bus;
pub mod capture;
pub mod detect;
pub mod fuse;
pub mod jpeg;
pub mod links;
pub mod nodes;
pub mod pose;
pub mod recording;
pub mod refine;
pub mod replay;
pub mod supervisor;
pub mod track;
