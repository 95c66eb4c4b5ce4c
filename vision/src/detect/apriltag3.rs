//! AprilTag 3's C library (the crates.io `apriltag` crate, built from its bundled sources), the
//! detector the paper's numbers and ours are measured against.
//!
//! Its corners are moved to our convention: pixel centres at integers (AprilTag puts them at
//! 0.5) and the order top-left, top-right, bottom-right, bottom-left of the tag as OpenCV draws
//! it, which is how our board is printed. AprilTag lists them counter-clockwise on screen from
//! its own bottom-left, and its tag36h11 frame is OpenCV's turned half round (the ids agree),
//! so its first corner is our top-right (the test below pins this down on drawn tags).

use sonotrack_shared::image::GrayView;

use super::{DetectError, TagDetection, TagDetector};

pub struct AprilTag3Detector {
    detector: apriltag::Detector,
}

impl AprilTag3Detector {
    /// tag36h11, one thread, the given decimation (AprilTag's default is 2).
    pub fn tag36h11(decimate: f32) -> Result<Self, DetectError> {
        let mut detector = apriltag::Detector::builder()
            .add_family_bits(apriltag::Family::tag_36h11(), 1)
            .build()
            .map_err(|e| DetectError::Backend { detector: "apriltag3", message: format!("{e:?}") })?;
        detector.set_thread_number(1);
        detector.set_decimation(decimate);
        Ok(AprilTag3Detector { detector })
    }
}

impl TagDetector for AprilTag3Detector {
    fn name(&self) -> &'static str {
        "apriltag3"
    }

    fn detect(&mut self, image: &GrayView) -> Result<Vec<TagDetection>, DetectError> {
        let (w, h) = (image.width as usize, image.height as usize);
        let mut img = apriltag::Image::zeros_with_stride(w, h, w)
            .map_err(|e| DetectError::Backend { detector: "apriltag3", message: format!("{e:?}") })?;
        for y in 0..h {
            for (x, v) in image.row(y as u32).iter().enumerate() {
                img[(x, y)] = *v;
            }
        }
        Ok(self
            .detector
            .detect(&img)
            .iter()
            .map(|d| {
                let c = d.corners();
                let ours = [c[1], c[0], c[3], c[2]].map(|p| [p[0] - 0.5, p[1] - 0.5]);
                TagDetection { id: d.id() as u32, corners: ours, decision_margin: Some(d.decision_margin() as f64) }
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corners_come_in_our_order_and_convention() {
        let mut det = AprilTag3Detector::tag36h11(1.0).unwrap();
        for (id, rot) in [(7, 0), (42, 1), (100, 2), (586, 3)] {
            let (pixels, corners) = crate::detect::drawn_tag(id, rot);
            let found = det.detect(&GrayView::packed(480, 480, &pixels).unwrap()).unwrap();
            assert_eq!(found.len(), 1);
            assert_eq!(found[0].id, id);
            for (c, e) in found[0].corners.iter().zip(&corners) {
                assert!((c[0] - e[0]).hypot(c[1] - e[1]) < 0.5, "tag {id} turned {rot}: {c:?} vs {e:?}");
            }
        }
    }
}
