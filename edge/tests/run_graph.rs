//! `sonotrack-edge run --replay`: the whole node graph as separate processes on the shared-memory
//! bus, fed by a recording. Its poses are the ones `process` computes on the same file; its
//! recording is a valid session (the Python readers) with the cameras' MJPEG passed through byte
//! for byte; a pyigtl client receives the frames with their poses; a tracker or the recorder
//! killed with SIGKILL is back within a second while capture and recording go on; with the
//! refinement in the graph the links send the poses `process --refine` computes.

use std::collections::HashMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStderr, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;
use sonotrack_shared::session::msgs::{CompressedImage, Image, PoseStamped, PoseWithCovarianceStamped};
use sonotrack_shared::session::{topics, Session};

/// The bus's services are machine-wide: one graph at a time.
static BUS: Mutex<()> = Mutex::new(());

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_sonotrack-edge")
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sonotrack-run-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Reads the run's stderr on a thread: every line with the instant it came.
fn lines(stderr: ChildStderr) -> std::sync::mpsc::Receiver<(Instant, String)> {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            eprintln!("  run: {line}");
            if tx.send((Instant::now(), line)).is_err() {
                break;
            }
        }
    });
    rx
}

fn wait_for(rx: &std::sync::mpsc::Receiver<(Instant, String)>, seen: &mut Vec<(Instant, String)>, what: &str) -> (Instant, String) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while Instant::now() < deadline {
        if let Ok((t, l)) = rx.recv_timeout(Duration::from_millis(100)) {
            seen.push((t, l.clone()));
            if l.contains(what) {
                return (t, l);
            }
        }
    }
    panic!("no line with {what:?}; saw {seen:?}");
}

/// `run --replay INPUT --record REC` with the test's other arguments, its nodes' reports under
/// DIR/nodes, stdout and stderr piped.
fn start_run(input: &Path, rec: &Path, dir: &Path, args: &[&str]) -> Child {
    Command::new(bin())
        .args(["run", "--replay"])
        .arg(input)
        .arg("--record")
        .arg(rec)
        .args(args)
        .arg("--run-dir")
        .arg(dir.join("nodes"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn pid_of(line: &str) -> i32 {
    line.rsplit("pid ").next().unwrap().trim_end_matches(')').parse().unwrap()
}

fn finish(child: Child) -> serde_json::Value {
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "run failed: {}", String::from_utf8_lossy(&out.stdout));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn reports<'a>(summary: &'a serde_json::Value, node: &str) -> Vec<&'a serde_json::Value> {
    summary["reports"].as_array().unwrap().iter().filter(|r| r[0] == node).map(|r| &r[1]).collect()
}

fn restarts(summary: &serde_json::Value, node: &str) -> u64 {
    summary["restarts"].as_array().unwrap().iter().find(|r| r[0] == node).unwrap()[1].as_u64().unwrap()
}

fn poses(s: &Session, topic: &str) -> HashMap<i64, nalgebra::Isometry3<f64>> {
    if topic == topics::IMAGE_POSE || topic == topics::CAMERA_IMAGE_POSE {
        s.decode::<PoseStamped>(topic).unwrap().into_iter().map(|(_, p)| (p.header.stamp, p.pose)).collect()
    } else {
        s.decode::<PoseWithCovarianceStamped>(topic).unwrap().into_iter().map(|(_, p)| (p.header.stamp, p.pose)).collect()
    }
}

/// A simulated session in `dir` and `process` run on it with `args`: (input, tracked, recording folder).
fn simulated_and_processed(dir: &Path, config: SimConfig, args: &[&str]) -> (PathBuf, PathBuf, PathBuf) {
    let (input, tracked, rec) = (dir.join("input.mcap"), dir.join("tracked.mcap"), dir.join("rec"));
    simulate(&config, &input, None).unwrap();
    let out = Command::new(bin()).arg("process").arg(&input).arg("--out").arg(&tracked).args(args).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    (input, tracked, rec)
}

/// The holder's end of the serial link: decodes every image pose until the links node has reported
/// (it does when it has sent everything) and the line is quiet, or 40 s. `each` sees the line and
/// the poses so far after every read.
fn holder_poses(
    holder: &mut serialport::TTYPort,
    rx: &std::sync::mpsc::Receiver<(Instant, String)>,
    mut each: impl FnMut(&mut serialport::TTYPort, usize),
) -> Vec<sonotrack_shared::wire::ImagePose> {
    use sonotrack_shared::wire::{FrameDecoder, Message};
    let (mut decoder, mut received, mut buf) = (FrameDecoder::new(), Vec::new(), [0u8; 1024]);
    let begun = Instant::now();
    let mut links_done = false;
    while begun.elapsed() < Duration::from_secs(40) {
        match std::io::Read::read(holder, &mut buf) {
            Ok(n) if n > 0 => {
                for &b in &buf[..n] {
                    if let Some(Ok(Message::ImagePose(p))) = decoder.push(b) {
                        received.push(p);
                    }
                }
            }
            _ if links_done => break,
            _ => links_done = rx.try_iter().any(|(_, l)| l.contains("serial_poses_sent")),
        }
        each(holder, received.len());
    }
    received
}

#[test]
fn run_replay_gives_process_poses_records_the_session_and_serves_pyigtl() {
    let _bus = BUS.lock().unwrap_or_else(|e| e.into_inner());
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300)).kills_on_failure();
    let dir = temp_dir("same");
    let (input, tracked, rec) = simulated_and_processed(&dir, SimConfig::new(Pattern::Zigzag, 21, 3.0), &[]);

    let mut run = start_run(&input, &rec, &dir, &["--igtl-port", "0", "--igtl-wait-clients", "1", "--speed", "1.0"]);
    let rx = lines(run.stderr.take().unwrap());
    let mut seen = Vec::new();
    let (_, line) = wait_for(&rx, &mut seen, "OpenIGTLink on ");
    let port = line.rsplit(':').next().unwrap().to_string();
    let script = std::env::current_dir().unwrap().join("tests/support/igtl_client.py");
    let client = Command::new("python3").arg(script).args(["raw", "127.0.0.1", &port]).stdout(Stdio::piped()).spawn().unwrap();
    let summary = finish(run);
    let client = client.wait_with_output().unwrap();
    assert!(client.status.success());
    assert!(summary["failed"].as_array().unwrap().is_empty(), "{summary}");
    for node in ["recorder", "fuser", "links", "tracker-left", "tracker-right"] {
        assert_eq!(restarts(&summary, node), 0, "{node}");
    }
    let fuser = reports(&summary, "fuser")[0];
    assert_eq!(fuser["views_missing"], serde_json::json!([0, 0]), "{fuser}");

    // The poses are the ones process computed.
    let recorded = Session::open(&rec.join("session-000.mcap")).unwrap();
    let processed = Session::open(&tracked).unwrap();
    for topic in [topics::IMAGE_POSE, topics::PROBE_POSE, topics::VIEW_POSE_LEFT, topics::VIEW_POSE_RIGHT] {
        let (a, b) = (poses(&recorded, topic), poses(&processed, topic));
        assert_eq!(a.len(), b.len(), "{topic}: as many poses");
        assert!(a.len() > 50, "{topic}");
        for (t, p) in &a {
            let q = b.get(t).unwrap_or_else(|| panic!("{topic}: no pose at {t} from process"));
            // The file stores metres: a rounding of 1e-12 mm at most.
            assert!((p.translation.vector - q.translation.vector).norm() < 1e-9, "{topic} at {t}");
            assert!(p.rotation.angle_to(&q.rotation) < 1e-9, "{topic} at {t}");
        }
    }
    // The recording: the cameras' MJPEG byte for byte, the US frames, the calibration, and a file
    // the Python readers take.
    let original = Session::open(&input).unwrap();
    for topic in [topics::CAM_LEFT_COMPRESSED, topics::CAM_RIGHT_COMPRESSED] {
        let a: Vec<Vec<u8>> = recorded.decode::<CompressedImage>(topic).unwrap().into_iter().map(|(_, c)| c.data).collect();
        let b: Vec<Vec<u8>> = original.decode::<CompressedImage>(topic).unwrap().into_iter().map(|(_, c)| c.data).collect();
        assert!(a == b, "{topic}: passed through unchanged");
    }
    let us = |s: &Session| -> Vec<(i64, Vec<u8>)> {
        s.decode::<Image>(topics::US_IMAGE).unwrap().into_iter().map(|(_, i)| (i.header.stamp, i.data)).collect()
    };
    assert!(us(&recorded) == us(&original), "US frames and their stamps");
    assert_eq!(recorded.calibration().unwrap(), original.calibration().unwrap());
    let check = Command::new("python3")
        .arg(std::env::current_dir().unwrap().join("../hil_tests/tools/check_session.py"))
        .arg(rec.join("session-000.mcap"))
        .output()
        .unwrap();
    assert!(check.status.success(), "{}{}", String::from_utf8_lossy(&check.stdout), String::from_utf8_lossy(&check.stderr));

    // pyigtl saw every posed frame, placed by its pose, with the frame's pixels.
    let messages: Vec<serde_json::Value> =
        String::from_utf8_lossy(&client.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert!(messages.iter().all(|m| m["crc_ok"] == true));
    let images: Vec<&serde_json::Value> = messages.iter().filter(|m| m["type"] == "IMAGE").collect();
    let image_poses = poses(&processed, topics::IMAGE_POSE);
    assert_eq!(images.len(), image_poses.len());
    let frames: HashMap<i64, Vec<u8>> = us(&original).into_iter().collect();
    let spacing = original.calibration().unwrap().ultrasound.pixel_spacing_mm;
    for img in images {
        let t = (img["timestamp"].as_f64().unwrap() * 1e9).round() as i64;
        let (&stamp, pose) = image_poses.iter().min_by_key(|(s, _)| (**s - t).abs()).unwrap();
        assert!((stamp - t).abs() < 1_000, "an IMAGE at {t} with no pose");
        let sum: i64 = frames[&stamp].iter().map(|&v| v as i64).sum();
        assert_eq!(img["pixel_sum"].as_i64(), Some(sum));
        let r = pose.rotation.to_rotation_matrix();
        for i in 0..3 {
            assert!((img["ijk_to_world"][i][0].as_f64().unwrap() - r[(i, 0)] * spacing[0]).abs() < 1e-5);
            assert!((img["ijk_to_world"][i][3].as_f64().unwrap() - pose.translation.vector[i]).abs() < 2e-3);
        }
    }
    // After every US frame's pose, a TrackingState STRING as pyigtl decodes it: valid exactly for
    // the frames sent, with each camera's tags and an uncertainty once the cameras have a pose.
    let states: Vec<serde_json::Value> = messages
        .iter()
        .filter(|m| m["type"] == "STRING" && m["device"] == "TrackingState")
        .map(|m| serde_json::from_str(m["string"].as_str().unwrap()).unwrap())
        .collect();
    let us_frames = us(&original).len();
    assert!(states.len() >= image_poses.len() && states.len() <= us_frames, "{} states, {us_frames} US frames", states.len());
    assert_eq!(states.iter().filter(|s| s["valid"] == true).count(), image_poses.len());
    let last = states.last().unwrap();
    assert!(last["tags"].as_array().unwrap().iter().all(|n| n.as_u64().unwrap() > 0), "{last}");
    assert!(last["sigma_mm"].as_f64().is_some_and(|s| s > 0.0) && last["us_received"].as_u64().unwrap() > 50, "{last}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_killed_tracker_or_recorder_is_back_within_a_second_and_nothing_else_stops() {
    let _bus = BUS.lock().unwrap_or_else(|e| e.into_inner());
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300)).kills_on_failure();
    let dir = temp_dir("kill");
    let (input, rec) = (dir.join("c.mcap"), dir.join("rec"));
    simulate(&SimConfig::new(Pattern::C, 22, 6.0), &input, None).unwrap();
    let original = Session::open(&input).unwrap();
    let us_total = original.decode::<Image>(topics::US_IMAGE).unwrap().len() as u64;

    let mut run = start_run(&input, &rec, &dir, &["--igtl-port", "0", "--speed", "1.0"]);
    let rx = lines(run.stderr.take().unwrap());
    let mut seen = Vec::new();
    let tracker = pid_of(&wait_for(&rx, &mut seen, "started tracker-left").1);
    let recorder = seen.iter().find(|(_, l)| l.contains("started recorder")).map(|(_, l)| pid_of(l)).unwrap();
    wait_for(&rx, &mut seen, "OpenIGTLink on ");
    std::thread::sleep(Duration::from_secs(2));
    let killed = Instant::now();
    // SAFETY: kill only signals the process the run started.
    unsafe { libc::kill(tracker, libc::SIGKILL) };
    let (back, _) = wait_for(&rx, &mut seen, "started tracker-left");
    assert!(back - killed < Duration::from_secs(1), "tracker back after {:?}", back - killed);
    std::thread::sleep(Duration::from_millis(1500));
    let killed = Instant::now();
    unsafe { libc::kill(recorder, libc::SIGKILL) };
    let (back, _) = wait_for(&rx, &mut seen, "started recorder");
    assert!(back - killed < Duration::from_secs(1), "recorder back after {:?}", back - killed);
    let summary = finish(run);
    assert!(summary["failed"].as_array().unwrap().is_empty(), "{summary}");
    assert_eq!(restarts(&summary, "tracker-left"), 1);
    assert_eq!(restarts(&summary, "recorder"), 1);
    // Told while the graph ran: the status file the links read, and the links' own count.
    let status = sonotrack_edge::supervisor::GraphStatus::read(&dir.join("nodes/graph_status.json")).unwrap();
    assert_eq!(status.restarts.get("tracker-left"), Some(&1), "{status:?}");
    assert!(status.last_death["recorder"].contains("SIGKILL"), "{status:?}");
    let links = reports(&summary, "links")[0];
    assert_eq!(links["node_restarts_reported"].as_u64(), Some(2), "{links}");

    // Capture went on: every frame was published, and the other nodes missed none.
    let replay = reports(&summary, "replay")[0];
    assert_eq!(replay["frames"][2].as_u64(), Some(us_total), "{replay}");
    let fuser = reports(&summary, "fuser")[0];
    assert_eq!(fuser["us_frames"].as_u64(), Some(us_total), "{fuser}");
    let right = reports(&summary, "tracker-right")[0];
    assert_eq!(right["missed"].as_u64(), Some(0), "{right}");
    let missing_left = fuser["views_missing"][0].as_u64().unwrap();
    assert!(missing_left <= 30, "the left view was gone for {missing_left} frames");
    let second_life = reports(&summary, "tracker-left");
    assert_eq!(second_life.len(), 1, "the killed tracker wrote no report; its successor did");
    assert!(second_life[0]["valid_views"].as_u64().unwrap() > 60, "{:?}", second_life[0]);

    // The killed recording reads up to its last closed chunk; the new one is complete.
    let first = Session::open_recovering(&rec.join("session-000.mcap")).unwrap();
    let second = Session::open(&rec.join("session-001.mcap")).unwrap();
    let n = |s: &Session| s.decode::<Image>(topics::US_IMAGE).unwrap().len() as u64;
    let (n0, n1) = (n(&first.session), n(&second));
    assert!(n0 >= 60, "the killed recording kept {n0} US frames");
    // At most the last second before the kill and the restart itself are lost.
    assert!(n0 + n1 + 45 >= us_total, "{n0} + {n1} of {us_total} US frames recorded");
    assert!(second.calibration().is_ok());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn run_names_what_it_cannot_start() {
    let _bus = BUS.lock().unwrap_or_else(|e| e.into_inner());
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300)).kills_on_failure();
    let out = Command::new(bin()).args(["run"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("--replay"), "{err}");
    let dir = temp_dir("bad");
    let cfg = dir.join("edge.toml");
    std::fs::write(&cfg, "calibration = \"nowhere.toml\"\n[devices]\ncam_left = \"/dev/video-none-0\"\n").unwrap();
    let out = Command::new(bin()).arg("run").arg("--config").arg(&cfg).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("edge.toml") && err.contains("cam_right"), "{err}");
    // Refinement models that are not there: named before any node starts.
    let input = dir.join("x.mcap");
    simulate(&SimConfig::new(Pattern::Linear, 3, 0.5), &input, None).unwrap();
    let out = Command::new(bin()).arg("run").arg("--replay").arg(&input).args(["--refine", "/nonexistent-models"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("/nonexistent-models"), "{err}");
    // A recording folder that cannot be written stops the recorder loudly, naming it.
    let out = Command::new(bin()).args(["recorder", "--dir", "/proc/sonotrack-rec", "--calibration"]).arg(&input).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("/proc/sonotrack-rec"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn run_streams_poses_over_the_serial_link_and_the_record_button_splits_the_recording() {
    use serialport::SerialPort;
    use sonotrack_shared::wire::{encode, EventKind, HolderEvent, Message};
    let _bus = BUS.lock().unwrap_or_else(|e| e.into_inner());
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300)).kills_on_failure();
    let dir = temp_dir("serial");
    let (input, tracked, rec) = simulated_and_processed(&dir, SimConfig::new(Pattern::Linear, 23, 4.0), &[]);
    let (mut holder, slave) = serialport::TTYPort::pair().expect("a pseudo-terminal pair");
    holder.set_timeout(Duration::from_millis(20)).unwrap();
    let port = slave.name().expect("the pty's path");

    let mut run = start_run(&input, &rec, &dir, &["--igtl-port", "0", "--speed", "1.0", "--serial", &port]);
    let rx = lines(run.stderr.take().unwrap());
    // The holder presses the button after 30 poses (recording stops) and after 60 (a new
    // recording starts); a burst of line noise in between.
    let mut pressed = 0;
    let received = holder_poses(&mut holder, &rx, |line, poses| {
        if pressed < 2 && poses > 30 * (pressed + 1) {
            pressed += 1;
            let e = Message::HolderEvent(HolderEvent { sequence: pressed as u32, kind: EventKind::RecordButton });
            std::io::Write::write_all(line, &encode(&e)).unwrap();
            if pressed == 1 {
                std::io::Write::write_all(line, &[0x13, 0x37, 0x00, 0x99]).unwrap();
            }
        }
    });
    let summary = finish(run);
    let links = reports(&summary, "links")[0];
    assert_eq!(links["holder_events"].as_u64(), Some(2), "{links}");
    assert!(links["serial_damaged_frames"].as_u64().unwrap() >= 1, "the noise is counted: {links}");
    // Every US frame's pose came over the line, the valid ones as process gives them.
    let processed = Session::open(&tracked).unwrap();
    let image_poses = poses(&processed, topics::IMAGE_POSE);
    let us_total = processed.decode::<Image>(topics::US_IMAGE).unwrap().len();
    assert_eq!(received.len(), us_total);
    let valid: Vec<_> = received.iter().filter(|p| p.valid).collect();
    assert_eq!(valid.len(), image_poses.len());
    for p in valid {
        let q = image_poses[&p.capture_ns];
        assert!((p.t_board_image().unwrap().translation.vector - q.translation.vector).norm() < 1e-3);
    }
    // The button stopped the first recording and started a second: both complete files.
    let recorder = reports(&summary, "recorder")[0];
    assert_eq!(recorder["files"].as_array().unwrap().len(), 2, "{recorder}");
    let n = |k: usize| Session::open(&rec.join(format!("session-{k:03}.mcap"))).unwrap().decode::<Image>(topics::US_IMAGE).unwrap().len();
    let (first, second) = (n(0), n(1));
    assert!(first >= 25 && second >= 25 && first + second + 20 < us_total, "{first} + {second} of {us_total}: a pause between");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn sigterm_stops_every_node_and_the_recording_is_closed_whole() {
    let _bus = BUS.lock().unwrap_or_else(|e| e.into_inner());
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300)).kills_on_failure();
    let dir = temp_dir("term");
    let (input, rec) = (dir.join("b.mcap"), dir.join("rec"));
    simulate(&SimConfig::new(Pattern::Backforth, 24, 3.0), &input, None).unwrap();
    let mut run = start_run(&input, &rec, &dir, &["--igtl-port", "0", "--speed", "0.5"]);
    let rx = lines(run.stderr.take().unwrap());
    let mut seen = Vec::new();
    wait_for(&rx, &mut seen, "OpenIGTLink on ");
    std::thread::sleep(Duration::from_secs(2));
    let pids: Vec<i32> = seen.iter().filter(|(_, l)| l.starts_with("started ")).map(|(_, l)| pid_of(l)).collect();
    assert_eq!(pids.len(), 6, "{seen:?}");
    let asked = Instant::now();
    // SAFETY: kill only signals the process this test started.
    unsafe { libc::kill(run.id() as i32, libc::SIGTERM) };
    let summary = finish(run);
    assert!(asked.elapsed() < Duration::from_secs(6), "stopped after {:?}", asked.elapsed());
    for pid in pids {
        // SAFETY: signal 0 only asks whether the process exists.
        assert!(unsafe { libc::kill(pid, 0) } != 0, "node {pid} still running");
    }
    assert!(reports(&summary, "recorder").len() == 1, "the recorder ended cleanly and reported: {summary}");
    let s = Session::open(&rec.join("session-000.mcap")).expect("a whole file: the recorder finished it");
    assert!(s.decode::<Image>(topics::US_IMAGE).unwrap().len() > 20);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn run_with_the_refinement_sends_the_poses_process_refine_gives() {
    let _bus = BUS.lock().unwrap_or_else(|e| e.into_inner());
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300)).kills_on_failure();
    let dir = temp_dir("refine");
    let models = std::env::current_dir().unwrap().join("../models").display().to_string();
    let (input, refined, rec) = simulated_and_processed(&dir, SimConfig::new(Pattern::C, 47, 3.0), &["--refine", &models]);
    let (mut holder, slave) = serialport::TTYPort::pair().expect("a pseudo-terminal pair");
    serialport::SerialPort::set_timeout(&mut holder, Duration::from_millis(20)).unwrap();
    let port = serialport::SerialPort::name(&slave).expect("the pty's path");
    let mut run = start_run(&input, &rec, &dir, &["--igtl-port", "0", "--speed", "1.0", "--serial", &port, "--refine", &models]);
    let rx = lines(run.stderr.take().unwrap());
    let received = holder_poses(&mut holder, &rx, |_, _| {});
    let summary = finish(run);
    let refine = reports(&summary, "refine")[0];
    let links = reports(&summary, "links")[0];
    println!("refine {refine}\nlinks {links}");
    assert!(refine["refined"].as_u64().unwrap() > 50 && refine["lag_frames"].as_u64() == Some(8), "{refine}");
    // Every US frame's pose came over the line: the refined ones, as process --refine gives them.
    let processed = Session::open(&refined).unwrap();
    let image_poses = poses(&processed, topics::IMAGE_POSE);
    let camera_poses = poses(&processed, topics::CAMERA_IMAGE_POSE);
    assert_eq!(received.len(), processed.decode::<Image>(topics::US_IMAGE).unwrap().len());
    let valid: Vec<_> = received.iter().filter(|p| p.valid).collect();
    assert_eq!(valid.len(), image_poses.len());
    let mut moved = 0;
    for p in valid {
        let (q, cam) = (image_poses[&p.capture_ns], camera_poses[&p.capture_ns]);
        let t = p.t_board_image().unwrap().translation.vector;
        assert!((t - q.translation.vector).norm() < 1e-3, "frame at {}: {t:?} against {:?}", p.capture_ns, q.translation.vector);
        moved += usize::from((t - cam.translation.vector).norm() > 1e-3);
    }
    assert!(moved > 50, "the refined poses are not the camera's: {moved} differ");
    // Every US frame was held until its refined pose came: only those without a valid one (no
    // Dual-Cam pose to refine) are not sent.
    let sent = refine["refined"].as_u64().unwrap() + refine["passed_through"].as_u64().unwrap();
    assert_eq!(links["images_sent"].as_u64(), Some(sent), "{links}");
    assert_eq!(links["images_without_pose"], refine["invalid"], "{links}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_node_that_cannot_be_restarted_stops_the_whole_graph_and_leaves_no_node_behind() {
    let _bus = BUS.lock().unwrap_or_else(|e| e.into_inner());
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300)).kills_on_failure();
    let dir = temp_dir("gone");
    let (input, rec) = (dir.join("c.mcap"), dir.join("rec"));
    simulate(&SimConfig::new(Pattern::C, 23, 8.0), &input, None).unwrap();
    // The run from a copy of the binary, which then goes away (as in an upgrade gone wrong):
    // the killed tracker cannot be started again.
    let copy = dir.join("sonotrack-edge");
    std::fs::copy(bin(), &copy).unwrap();
    let mut run = Command::new(&copy)
        .args(["run", "--replay"])
        .arg(&input)
        .arg("--record")
        .arg(&rec)
        .args(["--igtl-port", "0", "--speed", "1.0", "--run-dir"])
        .arg(dir.join("nodes"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let rx = lines(run.stderr.take().unwrap());
    let mut seen = Vec::new();
    wait_for(&rx, &mut seen, "OpenIGTLink on ");
    let pids: Vec<i32> = seen.iter().filter(|(_, l)| l.starts_with("started ")).map(|(_, l)| pid_of(l)).collect();
    assert_eq!(pids.len(), 6, "{seen:?}");
    let tracker = seen.iter().find(|(_, l)| l.starts_with("started tracker-left")).map(|(_, l)| pid_of(l)).unwrap();
    // Once the recorder has begun its file: a graph stopped before then has nothing to keep.
    let recording = || std::fs::read_dir(&rec).ok()?.filter_map(|e| e.ok()).find(|e| e.path().extension().is_some_and(|x| x == "mcap"));
    let begun = Instant::now() + Duration::from_secs(60);
    while recording().is_none() {
        assert!(Instant::now() < begun, "the recorder began no file in 60 s: {seen:?}");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::fs::remove_file(&copy).unwrap();
    // SAFETY: kill only signals the process the run started.
    unsafe { libc::kill(tracker, libc::SIGKILL) };
    let stopped = Instant::now();
    let out = run.wait_with_output().unwrap();
    assert!(!out.status.success(), "the run fails");
    assert!(stopped.elapsed() < Duration::from_secs(15), "the graph took {:?} to stop", stopped.elapsed());
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let failed = summary["failed"].to_string();
    assert!(failed.contains("tracker-left: cannot be started"), "{summary}");
    wait_for(&rx, &mut seen, "stopping the graph");
    // No node outlives the run.
    for pid in pids {
        let alive = std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|s| !s.contains(") Z "));
        assert!(!alive, "node pid {pid} outlived the run");
    }
    // The recording it made up to then is whole.
    Session::open(&recording().unwrap().path()).unwrap();
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_links_node_tells_both_sides_of_every_node_restart() {
    use serialport::SerialPort;
    use sonotrack_edge::supervisor::GraphStatus;
    use sonotrack_shared::wire::{FrameDecoder, Message};
    let _bus = BUS.lock().unwrap_or_else(|e| e.into_inner());
    let _watchdog = sonotrack_hil_tests::watchdog::arm(Duration::from_secs(300)).kills_on_failure();
    let dir = temp_dir("restarts");
    let input = dir.join("c.mcap");
    simulate(&SimConfig::new(Pattern::Linear, 24, 1.0), &input, None).unwrap();
    let status_file = dir.join("graph_status.json");
    let mut status = GraphStatus::default();
    status.write(&status_file).unwrap();
    let (mut holder, slave) = serialport::TTYPort::pair().expect("a pseudo-terminal pair");
    holder.set_timeout(Duration::from_millis(20)).unwrap();
    let port = slave.name().expect("the pty's path");
    // The links node as `run` starts it, without the rest of the graph: the test is the supervisor.
    let mut links = Command::new(bin())
        .args(["links", "--igtl-port", "0", "--igtl-wait-clients", "1", "--serial", &port, "--graph-status"])
        .arg(&status_file)
        .arg("--calibration")
        .arg(&input)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let rx = lines(links.stderr.take().unwrap());
    let mut seen = Vec::new();
    let (_, line) = wait_for(&rx, &mut seen, "OpenIGTLink on ");
    let igtl_port = line.rsplit(':').next().unwrap().trim().to_string();
    let script = std::env::current_dir().unwrap().join("tests/support/igtl_client.py");
    let client = Command::new("python3").arg(script).args(["raw", "127.0.0.1", &igtl_port]).stdout(Stdio::piped()).spawn().unwrap();

    // The holder's side: every node-restarted message, until `n` have come (or 20 s).
    let mut decoder = FrameDecoder::new();
    let mut told: Vec<(String, u32)> = Vec::new();
    let mut read_until = |holder: &mut serialport::TTYPort, n: usize| {
        let begun = Instant::now();
        let mut buf = [0u8; 256];
        while told.len() < n && begun.elapsed() < Duration::from_secs(20) {
            if let Ok(k) = std::io::Read::read(holder, &mut buf) {
                for &b in &buf[..k] {
                    if let Some(Ok(Message::NodeRestarted(r))) = decoder.push(b) {
                        told.push((r.node_name().unwrap().to_string(), r.restarts));
                    }
                }
            }
        }
        told.clone()
    };
    status.restarts.insert("tracker-left".into(), 1);
    status.last_death.insert("tracker-left".into(), "signal: 9 (SIGKILL)".into());
    status.write(&status_file).unwrap();
    assert_eq!(read_until(&mut holder, 1), [("tracker-left".to_string(), 1)]);
    // Twice more for the tracker, once for the recorder, between two looks: each node's latest count.
    status.restarts.insert("tracker-left".into(), 3);
    status.restarts.insert("recorder".into(), 1);
    status.last_death.insert("recorder".into(), "exit status: 1".into());
    status.write(&status_file).unwrap();
    let serial = read_until(&mut holder, 3);
    assert_eq!(serial, [("tracker-left".to_string(), 1), ("recorder".to_string(), 1), ("tracker-left".to_string(), 3)]);

    // SAFETY: kill only signals the process this test started.
    unsafe { libc::kill(links.id() as i32, libc::SIGTERM) };
    assert!(links.wait().unwrap().success());
    let out = client.wait_with_output().unwrap();
    let statuses: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|m| m["type"] == "STATUS" && m["device"] == "Graph")
        .collect();
    let igtl: Vec<(String, u64)> = statuses
        .iter()
        .map(|m| (m["text"].as_str().unwrap().split(' ').next().unwrap().to_string(), m["subcode"].as_u64().unwrap()))
        .collect();
    assert_eq!(igtl, [("tracker-left".to_string(), 1), ("recorder".to_string(), 1), ("tracker-left".to_string(), 3)], "{statuses:?}");
    assert!(statuses.iter().all(|m| m["crc_ok"] == true && m["code"] == 2 && m["name"] == "NodeRestarted"), "{statuses:?}");
    assert!(statuses[1]["text"].as_str().unwrap().contains("(exit status: 1)"), "{statuses:?}");
    let (_, report) = wait_for(&rx, &mut seen, "node_restarts_reported");
    let report: serde_json::Value = serde_json::from_str(&report).unwrap();
    assert_eq!(report["node_restarts_reported"].as_u64(), Some(3), "{report}");
    std::fs::remove_dir_all(&dir).ok();
}
