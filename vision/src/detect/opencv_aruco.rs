//! OpenCV's aruco module (Debian's 4.6) with its `DICT_APRILTAG_36h11` dictionary, corners
//! refined to sub-pixel by `cornerSubPix`: the reference detector our own is measured against.

use opencv::core::{Mat, Point2f, Ptr, Vector};
use opencv::prelude::*;
use sonotrack_shared::image::GrayView;

use super::{DetectError, TagDetection, TagDetector};

pub struct OpenCvArucoDetector {
    dictionary: Ptr<opencv::aruco::Dictionary>,
    params: Ptr<opencv::aruco::DetectorParameters>,
}

fn backend(e: opencv::Error) -> DetectError {
    DetectError::Backend { detector: "opencv", message: e.to_string() }
}

impl OpenCvArucoDetector {
    /// tag36h11, with sub-pixel corner refinement.
    pub fn tag36h11() -> Result<Self, DetectError> {
        let dictionary =
            opencv::aruco::get_predefined_dictionary(opencv::aruco::PREDEFINED_DICTIONARY_NAME::DICT_APRILTAG_36h11).map_err(backend)?;
        let mut params = opencv::aruco::DetectorParameters::create().map_err(backend)?;
        params.set_corner_refinement_method(opencv::aruco::CORNER_REFINE_SUBPIX);
        Ok(OpenCvArucoDetector { dictionary, params })
    }
}

impl TagDetector for OpenCvArucoDetector {
    fn name(&self) -> &'static str {
        "opencv"
    }

    fn detect(&mut self, image: &GrayView) -> Result<Vec<TagDetection>, DetectError> {
        // A Mat header over the caller's bytes (no copy), unless the last row is cut short of
        // the stride, which OpenCV's constructor cannot express.
        let full = (image.stride * image.height) as usize;
        let packed: Vec<u8>;
        let (bytes, stride) = if image.data.len() >= full {
            (&image.data[..full], image.stride)
        } else {
            packed = (0..image.height).flat_map(|y| image.row(y).iter().copied()).collect();
            (&packed[..], image.width)
        };
        let mat = Mat::new_rows_cols_with_data(image.height as i32, stride as i32, bytes).map_err(backend)?;
        let roi = Mat::roi(&mat, opencv::core::Rect::new(0, 0, image.width as i32, image.height as i32)).map_err(backend)?;
        let mut corners = Vector::<Vector<Point2f>>::new();
        let mut rejected = Vector::<Vector<Point2f>>::new();
        let mut ids = Vector::<i32>::new();
        opencv::aruco::detect_markers(&roi, &self.dictionary, &mut corners, &mut ids, &self.params, &mut rejected).map_err(backend)?;
        Ok(ids
            .iter()
            .zip(corners.iter())
            .map(|(id, c)| {
                let mut out = [[0.0; 2]; 4];
                for (k, p) in c.iter().take(4).enumerate() {
                    out[k] = [p.x as f64, p.y as f64];
                }
                TagDetection { id: id as u32, corners: out, decision_margin: None }
            })
            .collect())
    }
}
