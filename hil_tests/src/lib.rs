//! Hardware-in-the-loop support: the physically faithful session simulator, the fixed benchmark
//! sets every accuracy benchmark reads, and the checks that hold the simulator to its physics.
//!
//! The simulator writes exactly the recordings the edge will write (DESIGN.md's session layout)
//! with ground truth beside them under `/gt/`. It is split like the system it stands in for:
//! - [`rig`]: the probe holder, its two cameras and the ultrasound plane (the true calibration);
//! - [`motion`]: the five scan patterns with tremor, tilt and rocking, as `T_board_probe(t)`;
//! - [`tags`], [`camera`]: the board's real tag36h11 bitmaps rendered through each distorted,
//!   rolling-shutter camera with motion blur, noise, vignetting and occlusion;
//! - [`phantom`], [`ultrasound`]: a forearm phantom imaged as B-mode with 3-D-consistent speckle;
//! - [`schedule`]: when every device captures, stamps, drops and delivers its frames;
//! - [`session`]: all of it rendered in parallel and written as one MCAP session;
//! - [`realism`]: the error sources of a real scan (board print, webcam optics, clocks,
//!   scanner and grabber), off in the ideal profile and on in the realistic one;
//! - [`sweeps`]: the calibration sweeps (board views, a bead scan) and a holder built to tolerance;
//! - [`holder`]: a holder calibrated once from its own simulated calibration recordings;
//! - [`checks`]: measurements of the renders that do not reuse the renderer's own code;
//! - [`bench`]: benchmark-set files (`hil_tests/bench/v1.toml`);
//! - [`watchdog`]: a time limit for tests that drive other processes.

pub mod bench;
pub mod camera;
pub mod checks;
pub mod holder;
pub mod motion;
pub mod phantom;
pub mod preview;
pub mod realism;
pub mod repeat;
pub mod rig;
pub mod rng;
pub mod schedule;
pub mod session;
pub mod sweeps;
pub mod tags;
pub mod ultrasound;
pub mod watchdog;

/// Nanoseconds per second, for readability of time arithmetic.
pub const NS: i64 = 1_000_000_000;
