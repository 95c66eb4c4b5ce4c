//! Each node of the live graph run alone (`tracker`, `fuser`, `refine`, `links`, `recorder`,
//! `capture`), as `run` starts them: the node's loop from the library, its report on exit.

use std::path::Path;

use sonotrack_edge::nodes::links::LinksConfig;
use sonotrack_edge::refine::model::Precision;

use crate::commands::finish_node;
use crate::ReportArg;

pub(crate) fn tracker_node(camera: &str, calibration: &Path, json: bool, report: &ReportArg) -> Result<bool, String> {
    use sonotrack_edge::nodes::{load_calibration, tracker, Stop};
    let cal = load_calibration(calibration).map_err(|e| e.to_string())?;
    let stop = Stop::on_signals().map_err(|e| e.to_string())?;
    let k = if camera == "left" { 0 } else { 1 };
    eprintln!("listening on {}", [sonotrack_edge::bus::Stream::CamLeft, sonotrack_edge::bus::Stream::CamRight][k].service_name());
    let r = tracker::run(k, &cal, &sonotrack_edge::bus::BusQos::default(), &stop, |s| {
        if json {
            println!(
                "{}",
                serde_json::json!({"sequence": s.device_sequence, "t": s.t_ns, "valid": s.valid == 1, "tags": s.tags_used, "translation_mm": s.translation_mm, "rotation_xyzw": s.rotation_xyzw})
            );
        }
    })
    .map_err(|e| e.to_string())?;
    eprintln!(
        "{}: {} frames, {} missed, {} dropped by the device",
        [sonotrack_edge::bus::Stream::CamLeft, sonotrack_edge::bus::Stream::CamRight][k].service_name(),
        r.frames,
        r.missed,
        r.device_dropped
    );
    finish_node(report, &r)
}

pub(crate) fn fuser_node(calibration: &Path, report: &ReportArg) -> Result<bool, String> {
    use sonotrack_edge::nodes::{fuser, load_calibration, Stop};
    let cal = load_calibration(calibration).map_err(|e| e.to_string())?;
    let stop = Stop::on_signals().map_err(|e| e.to_string())?;
    let r = fuser::run(&cal, &sonotrack_edge::bus::BusQos::default(), &stop).map_err(|e| e.to_string())?;
    finish_node(report, &r)
}

pub(crate) fn refine_node(
    calibration: &Path,
    models: &Path,
    precision: Precision,
    us_fps: f64,
    json: bool,
    report: &ReportArg,
) -> Result<bool, String> {
    use sonotrack_edge::nodes::{load_calibration, refine, Stop};
    let cal = load_calibration(calibration).map_err(|e| e.to_string())?;
    let stop = Stop::on_signals().map_err(|e| e.to_string())?;
    let centre_back = sonotrack_edge::nodes::geometry_config(&cal).centre_offset().inverse();
    let r = refine::run(&cal, models, precision, us_fps, &sonotrack_edge::bus::BusQos::default(), &stop, |s| {
        if json {
            let pose = s.t_board_centre.map(|p| {
                let p = p * centre_back;
                let q = p.rotation.coords;
                [p.translation.x, p.translation.y, p.translation.z, q.x, q.y, q.z, q.w]
            });
            println!("{}", serde_json::json!({"sequence": s.sequence, "capture_ns": s.capture, "refined": s.refined, "t_board_image": pose, "reason": s.reason}));
        }
    })
    .map_err(|e| e.to_string())?;
    finish_node(report, &r)
}

pub(crate) fn links_node(calibration: &Path, config: LinksConfig, report: &ReportArg) -> Result<bool, String> {
    use sonotrack_edge::nodes::links;
    use sonotrack_edge::nodes::{load_calibration, Stop};
    let cal = load_calibration(calibration).map_err(|e| e.to_string())?;
    let stop = Stop::on_signals().map_err(|e| e.to_string())?;
    let r = links::run(&cal, &config, &sonotrack_edge::bus::BusQos::default(), &stop).map_err(|e| e.to_string())?;
    finish_node(report, &r)
}

pub(crate) fn recorder_node(
    calibration: &Path,
    dir: &Path,
    limits: sonotrack_edge::nodes::recorder::RecorderLimits,
    report: &ReportArg,
) -> Result<bool, String> {
    use sonotrack_edge::nodes::{load_calibration, recorder, Stop};
    let cal = load_calibration(calibration).map_err(|e| e.to_string())?;
    let limits = limits.validated()?;
    let stop = Stop::on_signals().map_err(|e| e.to_string())?;
    let r = recorder::run(&cal, dir, limits, &sonotrack_edge::bus::BusQos::default(), &stop).map_err(|e| e.to_string())?;
    finish_node(report, &r)
}

pub(crate) fn capture_node(device: &Path, stream: &str, calibration: &Path, report: &ReportArg) -> Result<bool, String> {
    use sonotrack_edge::bus::Stream;
    use sonotrack_edge::nodes::capture::{self, CaptureConfig};
    use sonotrack_edge::nodes::{load_calibration, Stop};
    let cal = load_calibration(calibration).map_err(|e| e.to_string())?;
    let stop = Stop::on_signals().map_err(|e| e.to_string())?;
    let stream = match stream {
        "cam_left" => Stream::CamLeft,
        "cam_right" => Stream::CamRight,
        _ => Stream::Us,
    };
    let config = CaptureConfig { device: device.to_path_buf(), stream };
    let r = capture::run(&config, &cal, &sonotrack_edge::bus::BusQos::default(), &stop).map_err(|e| e.to_string())?;
    finish_node(report, &r)
}
