//! Per-view PnP on simulated camera frames (MJPEG, noise, blur, rolling shutter, occlusion)
//! against the simulator's ground-truth camera poses.

use opencv::core::Vector;
use opencv::prelude::*;
use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;
use sonotrack_shared::image::GrayView;
use sonotrack_shared::se3::rotation_angle;
use sonotrack_shared::session::msgs::{CompressedImage, PoseStamped};
use sonotrack_shared::session::{topics, Session};
use sonotrack_vision::detect::opencv_aruco::OpenCvArucoDetector;
use sonotrack_vision::detect::TagDetector;
use sonotrack_vision::pose::{solve_view, ViewPoseOptions};

#[test]
fn view_poses_match_ground_truth_on_simulated_frames() {
    let dir = std::env::temp_dir().join(format!("sonotrack-view-pose-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("s.mcap");
    simulate(&SimConfig::new(Pattern::S, 31, 1.0), &path, None).unwrap();
    let s = Session::open(&path).unwrap();
    let cal = s.calibration().unwrap();
    let mut detector = OpenCvArucoDetector::tag36h11().unwrap();
    for (name, img_topic, gt_topic) in [
        ("left", topics::CAM_LEFT_COMPRESSED, topics::GT_CAM_LEFT_POSE),
        ("right", topics::CAM_RIGHT_COMPRESSED, topics::GT_CAM_RIGHT_POSE),
    ] {
        let cam = cal.cameras[name].pinhole();
        let gt = s.decode::<PoseStamped>(gt_topic).unwrap();
        let frames = s.decode::<CompressedImage>(img_topic).unwrap();
        let mut worst = (0.0f64, 0.0f64);
        for (m, jpg) in frames.iter().step_by(5) {
            let img = opencv::imgcodecs::imdecode(&Vector::from_slice(&jpg.data), opencv::imgcodecs::IMREAD_GRAYSCALE).unwrap();
            let view = GrayView::packed(img.cols() as u32, img.rows() as u32, img.data_bytes().unwrap()).unwrap();
            let dets = detector.detect(&view).unwrap();
            let v = solve_view(&dets, &cal.board(), &cam, &ViewPoseOptions::default()).unwrap();
            let truth = gt.iter().find(|(g, _)| g.sequence == m.sequence).unwrap().1.pose;
            let dt = (v.t_board_cam.translation.vector - truth.translation.vector).norm();
            let dr = rotation_angle(&v.t_board_cam.rotation, &truth.rotation).to_degrees();
            worst = (worst.0.max(dt), worst.1.max(dr));
            assert!(v.tags_used >= 10 && v.reprojection_rms_px < 1.0, "{name} seq {}: {v:?}", m.sequence);
        }
        println!("{name}: worst {:.3} mm, {:.3} deg over {} frames", worst.0, worst.1, frames.len().div_ceil(5));
        // The rolling shutter spreads a frame over ~35 ms; ground truth is at the start of
        // exposure, so a single-instant pose is off by the motion in between.
        assert!(worst.0 < 2.0 && worst.1 < 0.5, "{name}: worst {:.3} mm, {:.3} deg", worst.0, worst.1);
    }
    std::fs::remove_dir_all(&dir).ok();
}
