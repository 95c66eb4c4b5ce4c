//! The core every sonotrack crate shares.
//!
//! The `no_std` part (always built) is what firmware on the probe holder may share with the edge:
//! SE(3) math on `nalgebra::Isometry3<f64>`, the AprilTag board model and the serial pose link's
//! wire format (COBS, CRC-32, fixed-size buffers). With the `std` feature
//! come the parts that need an allocator or files: the calibration file, trajectory metrics and
//! the session (MCAP) format and the OpenIGTLink messages. Order statistics ([`stats`]) are one
//! definition for every report.
//!
//! Conventions (DESIGN.md): millimetres, radians in code, degrees only in reports; time in integer
//! nanoseconds; `T_a_b` maps points in frame `b` to frame `a`.
#![cfg_attr(not(feature = "std"), no_std)]

pub mod board;
pub mod camera;
pub mod image;
pub mod se3;
pub mod stats;
pub mod wire;

#[cfg(feature = "std")]
pub mod bench;
#[cfg(feature = "std")]
pub mod calibration;
#[cfg(feature = "std")]
pub mod clock;
#[cfg(feature = "std")]
pub mod igtl;
#[cfg(feature = "std")]
pub mod logging;
#[cfg(feature = "std")]
pub mod metrics;
#[cfg(feature = "std")]
pub mod session;

/// Nanoseconds on the edge's CLOCK_MONOTONIC (or, where a field says so, a device's own clock).
pub type Nanos = i64;
