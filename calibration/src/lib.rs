//! The calibration toolkit: everything `calibration.toml` holds, measured from recordings made
//! with the board a user already has.
//!
//! Algorithms are pure functions over plain data (detected views, poses, frames in; parameters
//! and their residuals out); [`input`] is the rim that reads sessions.
//! - [`corners`]: tag corners refined for calibration (near-corner edges, linearised intensity);
//! - [`views`]: board views (tag corners on the board and in the image) and the still ones;
//! - [`intrinsics`]: camera intrinsics by OpenCV's calibrateCamera, with coverage, view
//!   selection, outlier views and parameter uncertainties;
//! - [`handeye`]: camera to probe (AX = ZB, refined jointly for both cameras on reprojection
//!   error) and camera to camera;
//! - [`image_plane`]: the ultrasound image plane on the probe and its pixel spacing from a bead scan;
//! - [`nwire`]: image to probe with an N-wire phantom as PLUS's fCal does it (phantom
//!   definitions, the wires' crossings segmented in B-mode, the transform solved from them);
//! - [`temporal`]: each stream's latency by correlating motion signals;
//! - [`plus_temporal`]: the tracker's lag from PLUS buffers of a flat reflector moved along the beam;
//! - [`plus_device_set`]: calibrations read from and written as PLUS device sets;
//! - [`output`]: calibration.toml blocks and ROS camera_info YAML;
//! - [`solve`]: the small Levenberg-Marquardt the refinements share;
//! - [`plots`]: pictures of the results;
//! - [`accuracy`]: a calibration against the truth of a simulated holder.

pub mod accuracy;
pub mod corners;
pub mod handeye;
pub mod image_plane;
pub mod input;
pub mod intrinsics;
pub mod nwire;
pub mod output;
pub mod plots;
pub mod plus_device_set;
pub mod plus_temporal;
pub mod solve;
pub mod temporal;
pub mod views;

use sonotrack_shared::session::SessionError;

/// Why a calibration could not be made; each says what to record instead where that is the cure.
#[derive(Debug, thiserror::Error)]
pub enum CalibError {
    #[error(transparent)]
    Session(#[from] SessionError),
    #[error("{file}: {what}")]
    Input { file: String, what: String },
    #[error("{camera}: {found} usable still views of the board, at least {needed} needed: record a sweep that holds the probe still for about a second in each of {needed} or more poses, the board filling most of both cameras' views")]
    TooFewViews { camera: String, found: usize, needed: usize },
    #[error("{camera}: the views are all alike ({what}): record views with the holder tilted 20-30 degrees each way about both axes and at different heights")]
    ViewsAlike { camera: String, what: String },
    #[error("{stream}: {what}")]
    NoMotion { stream: String, what: String },
    #[error("{what}")]
    NoTarget { what: String },
    #[error("OpenCV: {0}")]
    OpenCv(#[from] opencv::Error),
    #[error("{0}")]
    Solve(String),
}
