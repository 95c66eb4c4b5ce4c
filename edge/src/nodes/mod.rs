//! The edge's nodes: each a process on the shared-memory bus, started by `sonotrack-edge run`
//! (or alone, for a test or a look). A node reads its inputs where their sources wrote them,
//! runs the pure stages of this crate, publishes its outputs, and ends when its inputs end or
//! when it is told to stop (SIGINT, SIGTERM), reporting what it saw as one JSON object.
//!
//! - [`tracker`]: one camera's frames in, its view pose and detections out;
//! - [`fuser`]: both views and the US frames in, probe and US image poses out;
//! - [`refine`]: US frames and their camera poses in, the learned refinement's poses out;
//! - [`links`]: US frames and their poses out of the edge (OpenIGTLink, serial);
//! - [`recorder`]: everything into a session file, crash-safe;
//! - [`capture`]: a V4L2 device into its frame streams.

pub mod capture;
pub mod fuser;
pub mod links;
pub mod recorder;
pub mod refine;
pub mod tracker;

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use sonotrack_shared::calibration::Calibration;
use sonotrack_shared::session::SessionReader;

/// Set when the node was asked to stop.
#[derive(Clone)]
pub struct Stop(Arc<AtomicBool>);

impl Stop {
    /// Stops on SIGINT or SIGTERM.
    pub fn on_signals() -> Result<Stop, NodeError> {
        let flag = Arc::new(AtomicBool::new(false));
        for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            signal_hook::flag::register(sig, flag.clone()).map_err(|e| NodeError::Setup(format!("signal handler: {e}")))?;
        }
        Ok(Stop(flag))
    }

    pub fn never() -> Stop {
        Stop(Arc::new(AtomicBool::new(false)))
    }

    pub fn requested(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }

    pub fn request(&self) {
        self.0.store(true, Ordering::Relaxed)
    }
}

/// Why a node could not run.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error(transparent)]
    Bus(#[from] crate::bus::BusError),
    #[error("{0}")]
    Setup(String),
    #[error(transparent)]
    Session(#[from] sonotrack_shared::session::SessionError),
    #[error(transparent)]
    Calibration(#[from] sonotrack_shared::calibration::CalibrationError),
}

/// A calibration file, or the calibration attached to a session.
pub fn load_calibration(path: &Path) -> Result<Calibration, NodeError> {
    if path.extension().is_some_and(|e| e == "mcap") {
        Ok(SessionReader::open(path)?.calibration()?)
    } else {
        Ok(Calibration::load(path)?)
    }
}

/// The longest an idle node sleeps without news from its inputs (it wakes on every sample):
/// how soon it sees a stop request or an input that has gone silent.
pub const IDLE_WAKE: Duration = Duration::from_millis(50);

/// The calibration's geometry for a node that uses no camera timing (a tracker's rig, the
/// recorder's transforms, the image centre): its `camera_period_ns` is 0, so a stage that
/// needs the rate cannot be given it by mistake unnoticed (pairing and gap limits of zero pass
/// nothing). A node that needs the rate measures it ([`crate::capture::FrameRateMeter`]).
pub fn geometry_config(cal: &Calibration) -> sonotrack_vision::track::TrackingConfig {
    let mut cfg = sonotrack_vision::track::TrackingConfig::from_calibration(cal, 1.0);
    cfg.camera_period_ns = 0;
    cfg
}
