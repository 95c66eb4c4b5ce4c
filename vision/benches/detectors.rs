//! Detector benchmark: on the same recorded frames, single thread, each detector's time per
//! frame (median, p90), recall and corner RMS against the simulator's true corners, each as a
//! ratio to AprilTag 3 (the C library, decimate 2) measured in the same run.
//!
//! `cargo bench -p sonotrack-vision --bench detectors -- --set hil_tests/bench/v1.toml [--sessions 2] [--frames 150]`

use std::path::PathBuf;
use std::time::Instant;

use clap::Parser;
use opencv::core::Vector;
use opencv::prelude::*;
use sonotrack_shared::bench::BenchSet;
use sonotrack_shared::image::GrayView;
use sonotrack_shared::session::msgs::{CompressedImage, TagCorners};
use sonotrack_shared::session::{topics, Session};
use sonotrack_vision::detect::opencv_aruco::OpenCvArucoDetector;
use sonotrack_vision::detect::tracking::{PosePredictor, TrackingDetector};
use sonotrack_vision::detect::{TagDetection, TagDetector};
use sonotrack_vision::pose::{solve_view, ViewPoseOptions};

#[derive(Parser)]
struct Args {
    #[arg(long, default_value = "hil_tests/bench/v2.toml")]
    set: PathBuf,
    /// Sessions of the set to read frames from.
    #[arg(long, default_value_t = 2)]
    sessions: usize,
    /// Frames per camera per session.
    #[arg(long, default_value_t = 150)]
    frames: usize,
    #[arg(long, hide = true)]
    bench: bool,
}

#[derive(Default)]
struct Score {
    ms: Vec<f64>,
    visible: usize,
    found: usize,
    sq: f64,
    corners: usize,
}

impl Score {
    fn add(&mut self, ms: f64, dets: &[[[f64; 2]; 4]], truth: &TagCorners) {
        self.ms.push(ms);
        for (k, _) in truth.ids.iter().enumerate() {
            let g: Vec<(f64, f64)> =
                (0..4).map(|j| (truth.corners[8 * k + 2 * j] as f64, truth.corners[8 * k + 2 * j + 1] as f64)).collect();
            let side = (0..4).map(|j| (g[j].0 - g[(j + 1) % 4].0).hypot(g[j].1 - g[(j + 1) % 4].1)).fold(f64::MAX, f64::min);
            if truth.visible[4 * k..4 * k + 4].contains(&0) || side / 8.0 < 3.0 {
                continue;
            }
            self.visible += 1;
            let centre = g.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0 / 4.0, a.1 + p.1 / 4.0));
            let Some(d) = dets.iter().find(|d| {
                let c = d.iter().fold((0.0, 0.0), |a, p| (a.0 + p[0] / 4.0, a.1 + p[1] / 4.0));
                (c.0 - centre.0).hypot(c.1 - centre.1) < 0.3 * side
            }) else {
                continue;
            };
            self.found += 1;
            for p in &g {
                let e = d.iter().map(|q| (q[0] - p.0).hypot(q[1] - p.1)).fold(f64::MAX, f64::min);
                self.sq += e * e;
                self.corners += 1;
            }
        }
    }
    fn quantile(&self, q: f64) -> f64 {
        sonotrack_shared::stats::quantile(&self.ms, q)
    }
    fn recall(&self) -> f64 {
        self.found as f64 / self.visible.max(1) as f64
    }
    fn rms(&self) -> f64 {
        (self.sq / self.corners.max(1) as f64).sqrt()
    }
}

fn corners_of(d: &[TagDetection]) -> Vec<[[f64; 2]; 4]> {
    d.iter().map(|t| t.corners).collect()
}

fn main() {
    let args = Args::parse();
    let root = std::env::current_dir().unwrap().join("..");
    let set_path = if args.set.is_absolute() { args.set.clone() } else { root.join(&args.set) };
    let set = BenchSet::load(&set_path).unwrap_or_else(|e| panic!("{e}"));
    let dir = set.default_dir(&set_path);
    let names = ["ours (tracking)", "ours (full frame)", "OpenCV 4.6 aruco", "AprilTag 3 (decimate 2)", "AprilTag 3 (decimate 1)"];
    let mut scores: Vec<Score> = (0..names.len()).map(|_| Score::default()).collect();
    let mut opencv = OpenCvArucoDetector::tag36h11().unwrap();
    let at = |decimate: f32| {
        let mut d = apriltag::Detector::builder().add_family_bits(apriltag::Family::tag_36h11(), 1).build().unwrap();
        d.set_thread_number(1);
        d.set_decimation(decimate);
        d
    };
    let (mut at2, mut at1) = (at(2.0), at(1.0));
    for path in set.paths(&dir).into_iter().take(args.sessions) {
        let s = Session::open(&path).unwrap_or_else(|e| panic!("{e}; generate the set with sonotrack-sim generate-set"));
        let cal = s.calibration().unwrap();
        for (cam, (img_topic, gt_topic)) in
            [(topics::CAM_LEFT_COMPRESSED, topics::GT_CAM_LEFT_CORNERS), (topics::CAM_RIGHT_COMPRESSED, topics::GT_CAM_RIGHT_CORNERS)]
                .iter()
                .enumerate()
        {
            let name = ["left", "right"][cam];
            let model = cal.cameras[name].pinhole();
            let truth: std::collections::HashMap<u32, TagCorners> =
                s.decode::<TagCorners>(gt_topic).unwrap().into_iter().map(|(m, t)| (m.sequence, t)).collect();
            let mut tracker = TrackingDetector::new(cal.board(), model.clone()).unwrap();
            let mut predictor = PosePredictor::default();
            for (m, jpg) in s.decode::<CompressedImage>(img_topic).unwrap().into_iter().take(args.frames) {
                let Some(gt) = truth.get(&m.sequence) else { continue };
                let mat = opencv::imgcodecs::imdecode(&Vector::from_slice(&jpg.data), opencv::imgcodecs::IMREAD_GRAYSCALE).unwrap();
                let view = GrayView::packed(mat.cols() as u32, mat.rows() as u32, mat.data_bytes().unwrap()).unwrap();
                let t = jpg.header.stamp;
                let prediction = predictor.predict(t);
                let begun = Instant::now();
                let (tracked, _) = tracker.detect_tracked(&view, prediction.as_ref()).unwrap();
                scores[0].add(begun.elapsed().as_secs_f64() * 1e3, &corners_of(&tracked), gt);
                predictor.update(t, solve_view(&tracked, &cal.board(), &model, &ViewPoseOptions::default()).ok().map(|v| v.t_board_cam));
                let begun = Instant::now();
                let (full, _) = tracker.detect_tracked(&view, None).unwrap();
                scores[1].add(begun.elapsed().as_secs_f64() * 1e3, &corners_of(&full), gt);
                let begun = Instant::now();
                let cv = opencv.detect(&view).unwrap();
                scores[2].add(begun.elapsed().as_secs_f64() * 1e3, &corners_of(&cv), gt);
                let mut img = apriltag::Image::zeros_with_stride(view.width as usize, view.height as usize, view.width as usize).unwrap();
                for y in 0..view.height as usize {
                    for x in 0..view.width as usize {
                        img[(x, y)] = view.at(x as u32, y as u32);
                    }
                }
                for (k, det) in [(3, &mut at2), (4, &mut at1)] {
                    let begun = Instant::now();
                    let found = det.detect(&img);
                    let ms = begun.elapsed().as_secs_f64() * 1e3;
                    // AprilTag puts pixel centres at 0.5; ours are at integers.
                    let c: Vec<[[f64; 2]; 4]> = found.iter().map(|d| d.corners().map(|p| [p[0] - 0.5, p[1] - 0.5])).collect();
                    scores[k].add(ms, &c, gt);
                }
            }
        }
    }
    let base = &scores[3];
    let frames = base.ms.len();
    println!(
        "{} frames (640x480, {} sessions of {}), one thread each; ratios to AprilTag 3 at decimate 2 in this run",
        frames, args.sessions, set.name
    );
    println!(
        "{:<26} {:>9} {:>9} {:>8} {:>10} {:>9} {:>9} {:>9}",
        "detector", "median ms", "p90 ms", "recall", "corner px", "time/AT3", "recall/AT3", "rms/AT3"
    );
    for (name, s) in names.iter().zip(&scores) {
        println!(
            "{:<26} {:>9.2} {:>9.2} {:>8.3} {:>10.3} {:>9.2} {:>9.3} {:>9.2}",
            name,
            s.quantile(0.5),
            s.quantile(0.9),
            s.recall(),
            s.rms(),
            s.quantile(0.5) / base.quantile(0.5),
            s.recall() / base.recall(),
            s.rms() / base.rms()
        );
    }
}
