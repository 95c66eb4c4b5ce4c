//! Tag detection: the [`TagDetector`] seam every tracker calls, and what a detection is.
//!
//! Corners follow OpenCV's conventions: pixel centres at integer coordinates (AprilTag's own C
//! library puts them at 0.5, so its corners are ours plus half a pixel), listed top-left,
//! top-right, bottom-right, bottom-left in the tag's own frame, which is the order of
//! [`sonotrack_shared::board::Board::tag_corners`].

pub mod opencv_aruco;
pub mod tracking;

use serde::Serialize;
use sonotrack_shared::image::{GrayView, ImageError};

/// One tag found in an image.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TagDetection {
    pub id: u32,
    /// `[x, y]` pixels, pixel centres at integers; order top-left, top-right, bottom-right,
    /// bottom-left of the tag.
    pub corners: [[f64; 2]; 4],
    /// How clearly the code was read (larger is better); `None` where the detector does not say.
    pub decision_margin: Option<f64>,
}

/// Why an image could not be searched.
#[derive(Debug, thiserror::Error)]
pub enum DetectError {
    #[error(transparent)]
    Image(#[from] ImageError),
    #[error("{detector}: {message}")]
    Backend { detector: &'static str, message: String },
}

/// Finds tags in a grey image.
pub trait TagDetector {
    /// A short name for reports (`opencv`, `ours`, `apriltag3`).
    fn name(&self) -> &'static str;
    fn detect(&mut self, image: &GrayView) -> Result<Vec<TagDetection>, DetectError>;
}
