//! Tag detection: the [`TagDetector`] seam every tracker calls, and what a detection is.
//!
//! Corners follow OpenCV's conventions: pixel centres at integer coordinates (AprilTag's own C
//! library puts them at 0.5, so its corners are ours plus half a pixel), listed top-left,
//! top-right, bottom-right, bottom-left in the tag's own frame, which is the order of
//! [`sonotrack_shared::board::Board::tag_corners`].

pub mod apriltag3;
pub mod opencv_aruco;
pub mod quad;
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

/// A 480x480 image of tag36h11 `id` drawn by OpenCV, seen at an angle and turned `quarters`
/// quarter turns on the page, with its corners in our convention and order.
#[cfg(test)]
pub(crate) fn drawn_tag(id: u32, quarters: usize) -> (Vec<u8>, [[f64; 2]; 4]) {
    use opencv::core::{Mat, Point2f, Scalar, Size, Vector};
    use opencv::prelude::*;
    let dict = opencv::aruco::get_predefined_dictionary(opencv::aruco::PREDEFINED_DICTIONARY_NAME::DICT_APRILTAG_36h11).unwrap();
    let mut tag = Mat::default();
    opencv::aruco::draw_marker(&dict, id as i32, 80, &mut tag, 1).unwrap();
    // The tag's outer corners are the edges of its first and last pixels, half a pixel outside
    // their centres.
    let src: Vector<Point2f> = [(-0.5, -0.5), (79.5, -0.5), (79.5, 79.5), (-0.5, 79.5)].iter().map(|&(x, y)| Point2f::new(x, y)).collect();
    let mut quad = [[150.0, 120.0], [330.0, 140.0], [310.0, 330.0], [140.0, 300.0]];
    quad.rotate_left(quarters);
    let dst: Vector<Point2f> = quad.iter().map(|p| Point2f::new(p[0] as f32, p[1] as f32)).collect();
    let m = opencv::imgproc::get_perspective_transform(&src, &dst, opencv::core::DECOMP_LU).unwrap();
    let mut img = Mat::default();
    opencv::imgproc::warp_perspective(
        &tag,
        &mut img,
        &m,
        Size::new(480, 480),
        opencv::imgproc::INTER_LINEAR,
        opencv::core::BORDER_CONSTANT,
        Scalar::all(255.0),
    )
    .unwrap();
    (img.data_bytes().unwrap().to_vec(), quad)
}
