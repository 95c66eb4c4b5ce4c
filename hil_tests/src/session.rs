//! Renders a whole session in parallel and writes it in the session layout, with ground truth.
//!
//! Frames are rendered in batches across all cores (each from its own seed, so the file does not
//! depend on the thread count) and written in arrival order; ground truth is logged at the true
//! capture instant it describes.

use std::path::Path;
use std::time::Instant;

use indicatif::ProgressBar;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;
use serde::Serialize;
use sonotrack_shared::calibration::Calibration;
use sonotrack_shared::se3::from_report_vector;
use sonotrack_shared::session::msgs::*;
use sonotrack_shared::session::{topics, SessionError, SessionWriter, CALIBRATION_ATTACHMENT};

use crate::camera::{project_tags, render_frame, Exposure, Hand, Lens, Light, ProjectedTag, RayMap, Scene, SensorOptions};
use crate::motion::{Pattern, Trajectory};
use crate::phantom::Phantom;
use crate::realism::{event_times, grabber_scale_of, level_at, prism_of, stepped_level, PrintedBoard, UsRealism};
use crate::rig::{true_calibration, DeviceTiming};
use crate::rng::{hash, normal_from};
use crate::schedule::{plan, CameraEvent, Schedule, SimConfig, TrackerEvent, UsEvent};
use crate::sweeps;
use crate::tags::{TagBitmaps, TagError};
use crate::ultrasound::{apply_artefacts, render_us, Content, UsArtefacts, UsModel};
use crate::NS;
use sonotrack_shared::camera::PinholeCamera;

pub use sonotrack_shared::session::TRUE_CALIBRATION_ATTACHMENT;

/// Monotonic time of every session's start: 1000 s after the edge booted.
pub const SESSION_T0_NS: i64 = 1_000 * NS;

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Session(#[from] SessionError),
    #[error(transparent)]
    Tags(#[from] TagError),
    #[error("OpenCV: {0}")]
    OpenCv(#[from] opencv::Error),
    #[error("invalid simulation: {0}")]
    Config(String),
}

/// Everything the simulator knows, shared by all renders of one session.
pub struct World {
    pub config: SimConfig,
    pub timing: DeviceTiming,
    /// The holder's true calibration: what the scene is rendered with.
    pub calibration: Calibration,
    /// The calibration attached to the session and used for its stamps: the design's (the truth
    /// for the design holder), a holder's estimate (`attach_calibration`) or its truth
    /// (`attach_truth`), with the latency errors the config asks for.
    pub attached: Calibration,
    /// The target scan's bead (board frame, mm).
    pub target: Option<[f64; 3]>,
    /// The N-wire scan's phantom (`T_board_phantom`).
    pub nwire_phantom: Option<Isometry3<f64>>,
    pub phantom: Phantom,
    pub trajectory: Trajectory,
    pub tags: TagBitmaps,
    pub cameras: [PinholeCamera; 2],
    pub t_probe_cam: [Isometry3<f64>; 2],
    pub t_probe_image: Isometry3<f64>,
    pub rays: [RayMap; 2],
    pub us: UsModel,
    /// Where the optical tracker stands.
    pub t_tracker_board: Isometry3<f64>,
    /// The board as printed and laid down (exact in the ideal profile).
    pub printed: PrintedBoard,
    /// The room's lamp (realistic optics only).
    pub light: Option<Light>,
    /// The scanner's and grabber's artefacts over the session (realistic ultrasound only).
    pub us_artefacts: Option<UsTimeline>,
}

/// When the realistic scanner's artefacts happen in one session.
pub struct UsTimeline {
    pub settings: UsRealism,
    /// Contact losses: start, end (s since the session start), side, share of the array.
    pub contact_losses: Vec<(f64, f64, bool, f64)>,
    /// The operator's gain steps (level 1 at the start; `gain_change_db` per unit of 0.5).
    pub gain_steps: Vec<(f64, f64)>,
    /// The probe's pressure: two slow waves (period s, phase).
    pub pressure: [(f64, f64); 2],
    pub grabber_scale: (f64, f64),
}

impl World {
    pub fn new(config: &SimConfig) -> Result<Self, SimError> {
        if !(config.duration_s > 0.0 && config.duration_s <= 3600.0) {
            return Err(SimError::Config(format!("duration {} s: expected 0 < duration <= 3600 s", config.duration_s)));
        }
        if ![1, 4, 16, 64].contains(&config.samples) {
            return Err(SimError::Config(format!("samples {}: expected 1, 4, 16 or 64", config.samples)));
        }
        let rate = |r: f64| r > 0.0 && r.is_finite();
        if !(rate(config.us_fps) && rate(config.cam_fps) && rate(config.tracker_hz) && (0.0..1.0).contains(&config.drop_rate)) {
            return Err(SimError::Config("rates must be positive and finite and the drop rate in [0, 1)".into()));
        }
        let timing = DeviceTiming::default();
        let design = true_calibration(&timing);
        let calibration = config.holder_seed.map_or_else(|| design.clone(), |s| sweeps::perturbed_holder(&design, s));
        let mut attached = match (&config.attach_calibration, config.attach_truth) {
            (Some(c), _) => c.clone(),
            (None, true) => calibration.clone(),
            (None, false) => design,
        };
        let late = config.latency_error_ms.map(|ms| (ms * 1e6).round() as i64);
        let l = &mut attached.latency_ns;
        (l.cam_left, l.cam_right, l.us, l.tracker) = (l.cam_left - late[0], l.cam_right - late[1], l.us - late[2], l.tracker - late[3]);
        let phantom = Phantom::new(config.seed);
        let target = (config.pattern == Pattern::TargetScan).then(|| sweeps::target_position(&phantom));
        let nwire_phantom = (config.pattern == Pattern::NwireScan).then(|| sweeps::nwire_phantom_pose(&phantom));
        let trajectory = match config.pattern {
            Pattern::BoardSweep => Trajectory::keyframed(
                config.pattern,
                config.seed,
                &phantom,
                sweeps::board_sweep(config.seed, config.duration_s, &calibration, config.sweep_tilt_deg),
            ),
            Pattern::TargetScan => Trajectory::keyframed(
                config.pattern,
                config.seed,
                &phantom,
                sweeps::target_scan(config.seed, config.duration_s, &calibration, target.expect("set for target scans")),
            ),
            Pattern::NwireScan => Trajectory::keyframed(
                config.pattern,
                config.seed,
                &phantom,
                sweeps::nwire_scan(config.seed, config.duration_s, &calibration, nwire_phantom.as_ref().expect("set for N-wire scans")),
            ),
            _ => Trajectory::new(config.pattern, config.seed, &phantom),
        };
        let tags = TagBitmaps::for_board(&calibration.board())?;
        let cam = |n: &str| calibration.cameras[n].pinhole();
        let cameras = [cam("left"), cam("right")];
        let t_probe_cam = ["left", "right"].map(|n| calibration.cameras[n].t_probe_cam.to_pose());
        let realism = &config.realism;
        // What belongs to the clinic (the holder, its board, its grabber) is drawn from the
        // holder's seed; how the sheet lies today and the room, from the session's.
        let clinic_seed = config.holder_seed.unwrap_or(config.seed);
        let lenses = [0, 1].map(|i| {
            realism.optics.as_ref().map_or_else(Lens::default, |o| Lens {
                prism: prism_of(clinic_seed, i, o.prism),
                focus_mm: o.focus_mm,
                aperture_mm: o.aperture_mm,
                blur_px: o.lens_blur_px,
            })
        });
        let (rays_l, rays_r) =
            rayon::join(|| RayMap::new(&cameras[0], config.samples, &lenses[0]), || RayMap::new(&cameras[1], config.samples, &lenses[1]));
        let printed = realism.board.as_ref().map_or_else(
            || PrintedBoard::exact(calibration.board()),
            |p| PrintedBoard::new(calibration.board(), p, clinic_seed, config.seed),
        );
        let light = realism.optics.as_ref().map(|o| {
            let mut r = crate::rng::Rng::new(config.seed, 0x4c41_4d50);
            let (ex, ey) = calibration.board().extent_mm();
            Light {
                position: nalgebra::Point3::new(
                    ex / 2.0 + r.range(-250.0, 250.0),
                    ey / 2.0 + r.range(-250.0, 250.0),
                    -r.range(1200.0, 1800.0),
                ),
                glare: o.glare,
                lobe_rad: o.glare_lobe_deg.to_radians(),
                shadow: o.shadow,
                penumbra_mm: 12.0,
            }
        });
        let us_artefacts = realism.ultrasound.as_ref().map(|u| {
            let mut r = crate::rng::Rng::new(config.seed, 0x5553_4152);
            let contact_losses = event_times(config.seed, 0x434f_4e54, u.contact_loss_s, config.duration_s)
                .into_iter()
                .map(|t| (t, t + r.range(0.4, 1.5), r.uniform() < 0.5, r.range(0.3, 1.0) * u.contact_loss_width))
                .collect();
            UsTimeline {
                settings: u.clone(),
                contact_losses,
                gain_steps: stepped_level(config.seed, 0x4741_494e, u.gain_change_s, 0.5, config.duration_s),
                pressure: [
                    (r.range(5.0, 9.0), r.range(0.0, std::f64::consts::TAU)),
                    (r.range(1.5, 3.0), r.range(0.0, std::f64::consts::TAU)),
                ],
                grabber_scale: grabber_scale_of(clinic_seed, u.grabber_scale),
            }
        });
        let u = &calibration.ultrasound;
        let us = UsModel::new(u.output_width as usize, u.output_height as usize, u.pixel_spacing_mm, phantom.texture_seed ^ 0x5553);
        Ok(World {
            config: config.clone(),
            t_probe_image: calibration.ultrasound.t_probe_image.to_pose(),
            timing,
            calibration,
            attached,
            target,
            nwire_phantom,
            phantom,
            trajectory,
            tags,
            cameras,
            t_probe_cam,
            rays: [rays_l, rays_r],
            us,
            t_tracker_board: from_report_vector(&[150.0, -420.0, 1650.0, 165.0, 12.0, 35.0]),
            printed,
            light,
            us_artefacts,
        })
    }

    /// `T_board_probe` at monotonic time `t` (ns).
    pub fn probe_at(&self, t: i64) -> Isometry3<f64> {
        self.trajectory.pose_at((t - SESSION_T0_NS) as f64 / NS as f64)
    }

    pub fn scene(&self) -> Scene<'_> {
        Scene {
            board: &self.printed,
            tags: &self.tags,
            phantom: &self.phantom,
            hand: self.config.hand.then(Hand::default),
            light: self.light.clone(),
        }
    }

    /// The sensor as this session's light leaves it.
    pub fn sensor(&self) -> SensorOptions {
        let light = self.config.realism.optics.as_ref().map_or(1.0, |o| o.light);
        SensorOptions { noise: self.config.sensor_noise, light, ..Default::default() }
    }

    /// The scanner's and grabber's artefacts on the B-mode frame captured at `t` (monotonic ns);
    /// `None` in the ideal profile. A water bath has no tissue to press, no skin to lose nor a
    /// reason to change gain: only the grabber's own (scale, interlace) apply there.
    pub fn us_artefacts_at(&self, t: i64) -> Option<UsArtefacts> {
        let tl = self.us_artefacts.as_ref()?;
        let s = (t - SESSION_T0_NS) as f64 / NS as f64;
        let interlace_shift_px = tl.settings.interlace.then(|| {
            // Where the tissue at the odd field's image centre lies in the even field's image
            // (in-plane part): the fields are 1/60 s apart, centred on the capture time.
            let [sx, sy] = self.us.spacing;
            let centre = nalgebra::Point3::new(self.us.width as f64 * sx / 2.0, self.us.height as f64 * sy / 2.0, 0.0);
            let (odd, even) = (self.image_at(t - NS / 120), self.image_at(t + NS / 120));
            let q = even.inverse() * (odd * centre);
            ((q.x - centre.x) / sx, (q.y - centre.y) / sy)
        });
        let mut a = UsArtefacts { scale: tl.grabber_scale, interlace_shift_px, ..Default::default() };
        if self.us_content() == Content::Anatomy {
            let p = tl.pressure.iter().map(|(period, phase)| (std::f64::consts::TAU * s / period + phase).sin()).sum::<f64>();
            a.compression = tl.settings.compression * (0.5 + 0.25 * p).clamp(0.0, 1.0);
            a.contact_lost = tl.contact_losses.iter().find(|c| c.0 <= s && s < c.1).map(|c| (c.2, c.3));
            a.gain_db = tl.settings.gain_change_db * (level_at(&tl.gain_steps, s) - 1.0) / 0.5;
        }
        Some(a)
    }

    fn exposure(&self, e: &CameraEvent) -> Exposure {
        Exposure {
            start_s: (e.exposure_start - SESSION_T0_NS) as f64 / NS as f64,
            line_time_s: self.calibration.cameras[cam_name(e.camera)].line_time_ns as f64 / NS as f64,
            exposure_s: e.exposure_ns as f64 / NS as f64,
            gain: e.gain,
        }
    }

    /// Renders one camera frame (grey, before compression) and its true tag corners.
    pub fn render_camera(
        &self,
        e: &CameraEvent,
        sensor: &SensorOptions,
    ) -> Result<(crate::camera::Frame, Vec<ProjectedTag>), opencv::Error> {
        let i = e.camera;
        let probe = |t: f64| self.trajectory.pose_at(t);
        let scene = self.scene();
        let exposure = self.exposure(e);
        let seed = hash(&[self.config.seed, 0xca, i as u64, e.sequence as u64]);
        let frame = render_frame(&self.cameras[i], &self.rays[i], &self.t_probe_cam[i], &probe, &scene, &exposure, sensor, seed)?;
        let tags = project_tags(&self.cameras[i], &self.rays[i].lens, &self.t_probe_cam[i], &probe, &scene, &exposure);
        Ok((frame, tags))
    }

    /// What the probe images: the arm in a scan, the water bath (and bead) in a calibration sweep.
    pub fn us_content(&self) -> Content {
        match self.config.pattern {
            Pattern::BoardSweep | Pattern::TargetScan => Content::Water { bead: self.target },
            Pattern::NwireScan => Content::Wires { t_board_phantom: self.nwire_phantom.expect("set for N-wire scans") },
            _ => Content::Anatomy,
        }
    }

    /// Image pose `T_board_image` at monotonic time `t`.
    pub fn image_at(&self, t: i64) -> Isometry3<f64> {
        self.probe_at(t) * self.t_probe_image
    }
}

fn cam_name(i: usize) -> &'static str {
    ["left", "right"][i]
}

/// JPEG as a UVC camera sends it (YCbCr 4:2:0 at a typical webcam quality).
pub fn encode_jpeg(pixels: &[u8], width: u32, height: u32, quality: i32) -> Result<Vec<u8>, opencv::Error> {
    use opencv::core::{Mat, Vector};
    let grey = Mat::new_rows_cols_with_data(height as i32, width as i32, pixels)?;
    let mut bgr = Mat::default();
    opencv::imgproc::cvt_color_def(&grey, &mut bgr, opencv::imgproc::COLOR_GRAY2BGR)?;
    let mut buf = Vector::<u8>::new();
    let params = Vector::from_slice(&[opencv::imgcodecs::IMWRITE_JPEG_QUALITY, quality]);
    opencv::imgcodecs::imencode(".jpg", &bgr, &mut buf, &params)?;
    Ok(buf.as_slice().to_vec())
}

/// One message to write.
enum Out {
    Pose { topic: &'static str, msg: PoseStamped },
    Compressed { topic: &'static str, msg: CompressedImage },
    Info { topic: &'static str, msg: CameraInfo },
    Corners { topic: &'static str, msg: TagCorners },
    Image { topic: &'static str, msg: Image },
}

struct Timed {
    log_time: i64,
    publish_time: i64,
    sequence: Option<u32>,
    out: Out,
}

/// The dense true trajectory: a pose every millisecond, rendered 100 at a time.
const TRAJECTORY_STEP_NS: i64 = 1_000_000;
const TRAJECTORY_BATCH: i64 = 100;

enum Job<'a> {
    Cam(&'a CameraEvent),
    Us(&'a UsEvent),
    Tracker(&'a TrackerEvent),
    /// The dense true trajectory over the 100 ms from this time.
    Trajectory(i64),
}

impl Job<'_> {
    fn log_time(&self) -> i64 {
        match self {
            Job::Cam(e) => e.log_time,
            Job::Us(e) => e.log_time,
            Job::Tracker(e) => e.log_time,
            Job::Trajectory(t) => *t,
        }
    }
}

/// What a finished simulation reports.
#[derive(Clone, Debug, Serialize)]
pub struct SimSummary {
    pub camera_frames: [usize; 2],
    pub us_frames: usize,
    pub tracker_samples: usize,
    /// Frames each device lost: left, right, ultrasound, tracker.
    pub dropped: [usize; 4],
    pub wall_seconds: f64,
    pub file_bytes: u64,
}

/// Ground-truth parameters attached to the session (`ground_truth.toml`).
#[derive(Serialize)]
struct GroundTruthDoc<'a> {
    config: &'a SimConfig,
    timing: &'a DeviceTiming,
    path_mm: f64,
    speed_mm_s: f64,
    t_tracker_board: sonotrack_shared::calibration::TransformEntry,
    session_t0_ns: i64,
    dropped: [usize; 4],
    phantom: &'a Phantom,
    /// The target scan's bead, board frame (mm).
    target_board_mm: Option<[f64; 3]>,
}

fn camera_info(cal: &Calibration, cam: usize, stamp: i64) -> CameraInfo {
    CameraInfo::from_calibration(&cal.cameras[cam_name(cam)], frame_of(cam), stamp)
}

fn frame_of(cam: usize) -> &'static str {
    ["cam_left", "cam_right"][cam]
}

const CAM_TOPICS: [[&str; 4]; 2] = [
    [topics::CAM_LEFT_COMPRESSED, topics::CAM_LEFT_INFO, topics::GT_CAM_LEFT_CORNERS, topics::GT_CAM_LEFT_POSE],
    [topics::CAM_RIGHT_COMPRESSED, topics::CAM_RIGHT_INFO, topics::GT_CAM_RIGHT_CORNERS, topics::GT_CAM_RIGHT_POSE],
];

fn render_job(w: &World, job: &Job, sensor: &SensorOptions) -> Result<Vec<Timed>, SimError> {
    // Stamps are corrected, and camera info published, with what the holder believes.
    let cal = &w.attached;
    Ok(match job {
        Job::Cam(e) => {
            let (frame, tags) = w.render_camera(e, sensor)?;
            let jpeg = encode_jpeg(&frame.pixels, frame.width, frame.height, w.config.jpeg_quality)?;
            let offset = [cal.latency_ns.cam_left, cal.latency_ns.cam_right][e.camera];
            let stamp = e.stamp - offset;
            let [t_img, t_info, t_corners, t_pose] = CAM_TOPICS[e.camera];
            let header = Header::new(stamp, frame_of(e.camera));
            let seq = Some(e.sequence);
            let at = |out| Timed { log_time: e.log_time, publish_time: e.stamp, sequence: seq, out };
            let corners = TagCorners {
                header: header.clone(),
                ids: tags.iter().map(|t| t.id as u16).collect(),
                corners: tags.iter().flat_map(|t| t.corners.iter().flat_map(|&(u, v)| [u as f32, v as f32])).collect(),
                visible: tags.iter().flat_map(|t| t.visible.map(u8::from)).collect(),
            };
            let probe = w.probe_at(e.exposure_start);
            let truth = |topic, pose| Timed {
                log_time: e.exposure_start,
                publish_time: e.exposure_start,
                sequence: seq,
                out: Out::Pose { topic, msg: PoseStamped { header: Header::new(e.exposure_start, "board"), pose } },
            };
            vec![
                at(Out::Compressed { topic: t_img, msg: CompressedImage { header, format: "jpeg".into(), data: jpeg } }),
                at(Out::Info { topic: t_info, msg: camera_info(cal, e.camera, stamp) }),
                at(Out::Corners { topic: t_corners, msg: corners }),
                truth(t_pose, probe * w.t_probe_cam[e.camera]),
                truth(topics::GT_PROBE_POSE, probe),
            ]
        }
        Job::Us(e) => {
            let t_board_image = w.image_at(e.capture);
            let seed = hash(&[w.config.seed, 0x05, e.sequence as u64]);
            let mut f = render_us(&w.us, &t_board_image, &w.phantom, w.us_content(), seed);
            if let Some(a) = w.us_artefacts_at(e.capture) {
                apply_artefacts(&mut f, &a, w.us.width, w.us.height, w.us.spacing, seed);
            }
            let stamp = e.stamp - cal.latency_ns.us;
            let (width, height) = (w.us.width as u32, w.us.height as u32);
            let at = |out| Timed { log_time: e.log_time, publish_time: e.stamp, sequence: Some(e.sequence), out };
            let truth = |topic, pose| Timed {
                log_time: e.capture,
                publish_time: e.capture,
                sequence: Some(e.sequence),
                out: Out::Pose { topic, msg: PoseStamped { header: Header::new(e.capture, "board"), pose } },
            };
            vec![
                at(Out::Image { topic: topics::US_IMAGE, msg: Image::mono8(Header::new(stamp, "us_image"), width, height, f.pixels) }),
                at(Out::Image { topic: topics::GT_US_LABEL, msg: Image::mono8(Header::new(stamp, "us_image"), width, height, f.mask) }),
                truth(topics::GT_IMAGE_POSE, t_board_image),
                truth(topics::GT_PROBE_POSE, w.probe_at(e.capture)),
            ]
        }
        Job::Tracker(e) => {
            let truth = w.t_tracker_board * w.probe_at(e.capture);
            let h = hash(&[w.config.seed, 0x7a, e.sequence as u64]);
            let n = |k: u64| normal_from(h ^ k.wrapping_mul(0x9e37_79b9));
            let s = w.config.tracker_noise_mm;
            // Position jitter of the triangulated marker (tracker axes), orientation jitter
            // about the marker itself.
            let jitter_t = Translation3::new(s * n(1), s * n(2), s * n(3));
            let jitter_r = UnitQuaternion::from_scaled_axis(Vector3::new(n(4), n(5), n(6)) * 0.05f64.to_radians());
            let stamp = e.device_stamp - cal.latency_ns.tracker;
            vec![Timed {
                log_time: e.log_time,
                publish_time: e.device_stamp,
                sequence: Some(e.sequence),
                out: Out::Pose {
                    topic: topics::TRACKER_PROBE_POSE,
                    msg: PoseStamped { header: Header::new(stamp, "tracker"), pose: jitter_t * truth * jitter_r },
                },
            }]
        }
        Job::Trajectory(t0) => (0..TRAJECTORY_BATCH)
            .map(|k| t0 + k * TRAJECTORY_STEP_NS)
            .map(|t| Timed {
                log_time: t,
                publish_time: t,
                sequence: None,
                out: Out::Pose {
                    topic: topics::GT_PROBE_TRAJECTORY,
                    msg: PoseStamped { header: Header::new(t, "board"), pose: w.probe_at(t) },
                },
            })
            .collect(),
    })
}

fn write_out<W: std::io::Write + std::io::Seek>(wr: &mut SessionWriter<W>, t: Timed) -> Result<(), SessionError> {
    let (l, p, s) = (t.log_time, t.publish_time, t.sequence);
    match t.out {
        Out::Pose { topic, msg } => wr.write(topic, &msg, l, p, s),
        Out::Compressed { topic, msg } => wr.write(topic, &msg, l, p, s),
        Out::Info { topic, msg } => wr.write(topic, &msg, l, p, s),
        Out::Corners { topic, msg } => wr.write(topic, &msg, l, p, s),
        Out::Image { topic, msg } => wr.write(topic, &msg, l, p, s),
    }
}

/// Plans the session's frames.
pub fn schedule(w: &World) -> Schedule {
    let c = &w.calibration.cameras["left"];
    plan(&w.config, &w.timing, SESSION_T0_NS, c.line_time_ns, c.height)
}

/// Simulates one session into `out`.
pub fn simulate(config: &SimConfig, out: &Path, progress: Option<&ProgressBar>) -> Result<SimSummary, SimError> {
    let started = Instant::now();
    let world = World::new(config)?;
    let sched = schedule(&world);
    let dropped = [
        sched.cameras[0].iter().filter(|e| e.dropped).count(),
        sched.cameras[1].iter().filter(|e| e.dropped).count(),
        sched.us.iter().filter(|e| e.dropped).count(),
        sched.tracker.iter().filter(|e| e.dropped).count(),
    ];
    let mut jobs: Vec<Job> = Vec::new();
    jobs.extend(sched.cameras.iter().flatten().filter(|e| !e.dropped).map(Job::Cam));
    jobs.extend(sched.us.iter().filter(|e| !e.dropped).map(Job::Us));
    jobs.extend(sched.tracker.iter().filter(|e| !e.dropped).map(Job::Tracker));
    let end = SESSION_T0_NS + (config.duration_s * 1e9) as i64;
    jobs.extend((SESSION_T0_NS..end).step_by((TRAJECTORY_BATCH * TRAJECTORY_STEP_NS) as usize).map(Job::Trajectory));
    jobs.sort_by_key(|j| j.log_time());
    if let Some(pb) = progress {
        pb.set_length(jobs.len() as u64);
    }

    let mut wr = SessionWriter::create(out)?;
    let cal_text = world.attached.to_toml_string().map_err(|e| SimError::Config(e.to_string()))?;
    wr.attach(CALIBRATION_ATTACHMENT, "application/toml", cal_text.as_bytes(), SESSION_T0_NS)?;
    let true_text = world.calibration.to_toml_string().map_err(|e| SimError::Config(e.to_string()))?;
    wr.attach(TRUE_CALIBRATION_ATTACHMENT, "application/toml", true_text.as_bytes(), SESSION_T0_NS)?;
    let gt = GroundTruthDoc {
        config,
        timing: &world.timing,
        path_mm: world.trajectory.path_mm,
        speed_mm_s: world.trajectory.speed_mm_s,
        t_tracker_board: sonotrack_shared::calibration::TransformEntry::from_pose(&world.t_tracker_board),
        session_t0_ns: SESSION_T0_NS,
        dropped,
        phantom: &world.phantom,
        target_board_mm: world.target,
    };
    let gt_text = toml::to_string(&gt).map_err(|e| SimError::Config(e.to_string()))?;
    wr.attach("ground_truth.toml", "application/toml", gt_text.as_bytes(), SESSION_T0_NS)?;
    if let Some(t_board_phantom) = world.nwire_phantom {
        let registration = sweeps::phantom_registration(&world.t_tracker_board, &t_board_phantom, config);
        wr.attach(sweeps::PHANTOM_REGISTRATION_ATTACHMENT, "application/xml", registration.as_bytes(), SESSION_T0_NS)?;
    }
    let a = &world.attached;
    let tf = TfMessage {
        transforms: [
            ("cam_left", a.cameras["left"].t_probe_cam.to_pose()),
            ("cam_right", a.cameras["right"].t_probe_cam.to_pose()),
            ("us_image", a.ultrasound.t_probe_image.to_pose()),
        ]
        .map(|(child, t)| TransformStamped { header: Header::new(SESSION_T0_NS, "probe"), child_frame_id: child.into(), transform: t })
        .to_vec(),
    };
    wr.write(topics::TF_STATIC, &tf, SESSION_T0_NS, SESSION_T0_NS, None)?;
    let phantom_doc = TextDocument { header: Header::new(SESSION_T0_NS, "board"), format: "toml".into(), text: world.phantom.to_toml() };
    wr.write(topics::GT_PHANTOM, &phantom_doc, SESSION_T0_NS, SESSION_T0_NS, None)?;

    let sensor = world.sensor();
    // Ground truth is logged up to ~150 ms before the frame it belongs to arrives; hold written
    // messages back that long so the file stays in log-time order.
    const LEAD_NS: i64 = 200_000_000;
    // Writing (CDR, zstd) runs on its own thread while the next batch renders.
    let batch = 2 * rayon::current_num_threads().max(1) * 4;
    std::thread::scope(|scope| -> Result<(), SimError> {
        let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<Timed>>(2);
        let writer = scope.spawn(move || -> Result<(), SessionError> {
            for ready in rx {
                for t in ready {
                    write_out(&mut wr, t)?;
                }
            }
            wr.finish().map(|_| ())
        });
        let mut pending: Vec<Timed> = Vec::new();
        let mut failed = None;
        for (b, chunk) in jobs.chunks(batch).enumerate() {
            let rendered: Vec<Result<Vec<Timed>, SimError>> = chunk.par_iter().map(|j| render_job(&world, j, &sensor)).collect();
            for r in rendered {
                match r {
                    Ok(v) => pending.extend(v),
                    Err(e) => failed = Some(e),
                }
            }
            if failed.is_some() {
                break;
            }
            let watermark = jobs.get((b + 1) * batch).map_or(i64::MAX, |j| j.log_time() - LEAD_NS);
            pending.sort_by_key(|t| t.log_time);
            let ready = pending.partition_point(|t| t.log_time < watermark);
            if tx.send(pending.drain(..ready).collect()).is_err() {
                break; // the writer failed; its error is reported below
            }
            if let Some(pb) = progress {
                pb.inc(chunk.len() as u64);
            }
        }
        drop(tx);
        writer.join().expect("writer thread")?;
        failed.map_or(Ok(()), Err)
    })?;
    let file_bytes = std::fs::metadata(out).map(|m| m.len()).unwrap_or(0);
    Ok(SimSummary {
        camera_frames: [0, 1].map(|c| sched.cameras[c].len() - dropped[c]),
        us_frames: sched.us.len() - dropped[2],
        tracker_samples: sched.tracker.len() - dropped[3],
        dropped,
        wall_seconds: started.elapsed().as_secs_f64(),
        file_bytes,
    })
}
