//! The recorder on hour-long sessions, in the real graph (`sonotrack-edge run --replay` with an
//! edge.toml `[record]` section): files split by size, each whole and standing alone, together
//! every frame the replay sent, once each and in order; and a recording onto a small tmpfs that
//! stops before the disk is full with the named error, its last file whole, while tracking and
//! OpenIGTLink streaming go on to the last frame.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::Mutex;

use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;
use sonotrack_shared::session::msgs::{CameraInfo, CompressedImage, Image};
use sonotrack_shared::session::{topics, Session};

/// The bus's services are machine-wide: one graph at a time.
static BUS: Mutex<()> = Mutex::new(());

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_sonotrack-edge")
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sonotrack-rotation-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `run --config DIR/edge.toml --replay INPUT` at the recorded pace with `args`; the reports under
/// DIR/nodes.
fn start_run(dir: &Path, edge_toml: &str, input: &Path, args: &[&str]) -> Child {
    std::fs::write(dir.join("edge.toml"), edge_toml).unwrap();
    Command::new(bin())
        .arg("run")
        .arg("--config")
        .arg(dir.join("edge.toml"))
        .arg("--replay")
        .arg(input)
        .args(["--igtl-port", "0", "--speed", "1.0"])
        .args(args)
        .arg("--run-dir")
        .arg(dir.join("nodes"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// The run's stderr on a thread, echoed, every line sent on.
fn lines(child: &mut Child) -> std::sync::mpsc::Receiver<String> {
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            eprintln!("  run: {line}");
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    rx
}

fn summary_of(out: Output) -> serde_json::Value {
    assert!(out.status.success(), "run failed: {}", String::from_utf8_lossy(&out.stdout));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(summary["failed"].as_array().unwrap().is_empty(), "{summary}");
    for r in summary["restarts"].as_array().unwrap() {
        assert_eq!(r[1].as_u64(), Some(0), "no node restarted: {summary}");
    }
    summary
}

fn report<'a>(summary: &'a serde_json::Value, node: &str) -> &'a serde_json::Value {
    let all: Vec<_> = summary["reports"].as_array().unwrap().iter().filter(|r| r[0] == node).map(|r| &r[1]).collect();
    assert_eq!(all.len(), 1, "{node}: one life, one report: {summary}");
    all[0]
}

fn us(s: &Session) -> Vec<(i64, Vec<u8>)> {
    s.decode::<Image>(topics::US_IMAGE).map(|v| v.into_iter().map(|(_, i)| (i.header.stamp, i.data)).collect()).unwrap_or_default()
}

fn mjpeg(s: &Session, topic: &str) -> Vec<Vec<u8>> {
    s.decode::<CompressedImage>(topic).map(|v| v.into_iter().map(|(_, c)| c.data).collect()).unwrap_or_default()
}

fn files_of(recorder: &serde_json::Value) -> Vec<PathBuf> {
    recorder["files"].as_array().unwrap().iter().map(|f| PathBuf::from(f.as_str().unwrap())).collect()
}

#[test]
fn a_recording_split_by_size_holds_every_frame_once_in_files_that_each_stand_alone() {
    let _bus = BUS.lock().unwrap_or_else(|e| e.into_inner());
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300)).kills_on_failure();
    let dir = temp_dir("size");
    let input = dir.join("input.mcap");
    simulate(&SimConfig::new(Pattern::Zigzag, 31, 4.0), &input, None).unwrap();
    // About five parts; at least the two chunks a file needs.
    let input_bytes = std::fs::metadata(&input).unwrap().len();
    let max_file_bytes = (input_bytes / 5).max(2 << 20);
    let run = start_run(&dir, &format!("[record]\ndir = \"rec\"\nmax_file_bytes = {max_file_bytes}\n"), &input, &[]);
    let summary = summary_of(run.wait_with_output().unwrap());
    let recorder = report(&summary, "recorder");
    eprintln!("input {input_bytes} bytes, max_file_bytes {max_file_bytes}; recorder: {recorder}");
    assert!(recorder["stopped"].is_null(), "{recorder}");
    assert_eq!(recorder["missed"], serde_json::json!([0, 0, 0]), "{recorder}");
    let files = files_of(recorder);
    assert!(files.len() >= 3, "several files: {recorder}");
    assert_eq!(recorder["rotations"].as_u64(), Some(files.len() as u64 - 1), "{recorder}");

    let original = Session::open(&input).unwrap();
    let calibration = original.calibration().unwrap();
    let (mut all_us, mut all_left, mut all_right) = (Vec::new(), Vec::new(), Vec::new());
    let mut last_log = [i64::MIN; 3];
    let first_name = files[0].file_name().unwrap().to_string_lossy().into_owned();
    for (part, file) in files.iter().enumerate() {
        assert_eq!(file.parent().unwrap(), dir.join("rec"), "every part in the recording folder");
        let s = Session::open(file).unwrap_or_else(|e| panic!("part {part} reads whole: {e}"));
        assert_eq!(s.calibration().unwrap(), calibration, "{}: its own calibration.toml", file.display());
        let meta: toml::Table =
            toml::from_str(std::str::from_utf8(&s.attachment("session.toml").expect("session.toml attached").data).unwrap()).unwrap();
        assert_eq!(meta["session"].as_str(), Some(first_name.as_str()), "{meta}");
        assert_eq!(meta["part"].as_integer(), Some(part as i64), "{meta}");
        let previous = part.checked_sub(1).map(|p| files[p].file_name().unwrap().to_string_lossy().into_owned());
        assert_eq!(meta.get("previous").and_then(|p| p.as_str()).map(String::from), previous, "{meta}");
        // Standing alone: the static transforms, and each camera frame with its CameraInfo.
        assert_eq!(s.topic_counts().get(topics::TF_STATIC), Some(&1), "{}", file.display());
        for (image, info) in [(topics::CAM_LEFT_COMPRESSED, topics::CAM_LEFT_INFO), (topics::CAM_RIGHT_COMPRESSED, topics::CAM_RIGHT_INFO)]
        {
            let frames = s.decode::<CompressedImage>(image).unwrap();
            let infos = s.decode::<CameraInfo>(info).unwrap();
            assert!(!frames.is_empty() && frames.len() == infos.len(), "{}: {image}", file.display());
            assert!(frames.iter().zip(&infos).all(|((_, f), (_, i))| f.header.stamp == i.header.stamp));
        }
        let size = std::fs::metadata(file).unwrap().len();
        if part + 1 < files.len() {
            // It ends before its next chunk would pass the limit; a chunk larger than any before
            // (1 MiB of frames and a frame, compressed) may pass it.
            assert!(size <= max_file_bytes + (3 << 19), "{}: {size} bytes, limit {max_file_bytes}", file.display());
            assert!(size >= max_file_bytes / 2, "{}: {size} bytes, ended early (limit {max_file_bytes})", file.display());
        }
        // Each stream's frames follow on from the part before: none twice across the boundary.
        for (k, topic) in [topics::CAM_LEFT_COMPRESSED, topics::CAM_RIGHT_COMPRESSED, topics::US_IMAGE].into_iter().enumerate() {
            let logs: Vec<i64> = s.raw(topic).map(|m| m.log_time).collect();
            assert!(logs.windows(2).all(|w| w[0] <= w[1]) && logs[0] > last_log[k], "{}: {topic} in order", file.display());
            last_log[k] = *logs.last().unwrap();
        }
        all_us.extend(us(&s));
        all_left.extend(mjpeg(&s, topics::CAM_LEFT_COMPRESSED));
        all_right.extend(mjpeg(&s, topics::CAM_RIGHT_COMPRESSED));
    }
    let sent = us(&original);
    let replay = report(&summary, "replay");
    assert_eq!(replay["frames"][2].as_u64(), Some(sent.len() as u64), "{replay}");
    assert_eq!(all_us.len(), sent.len(), "as many US frames as the replay sent");
    assert!(all_us == sent, "every US frame, byte for byte, in order, none twice");
    assert!(all_left == mjpeg(&original, topics::CAM_LEFT_COMPRESSED), "every left camera frame once");
    assert!(all_right == mjpeg(&original, topics::CAM_RIGHT_COMPRESSED), "every right camera frame once");
    std::fs::remove_dir_all(&dir).ok();
}

/// A tmpfs mounted for the test, unmounted when it ends (passed or not).
struct Tmpfs(PathBuf);

impl Tmpfs {
    /// `None` (said why) when the machine lets no test mount and SONOTRACK_NO_MOUNT=1 says so.
    fn mount(dir: &Path, size: &str) -> Option<Tmpfs> {
        std::fs::create_dir_all(dir).unwrap();
        let out = Command::new("mount").args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"]).arg(dir).output().unwrap();
        if out.status.success() {
            return Some(Tmpfs(dir.to_path_buf()));
        }
        let why = format!(
            "mount -t tmpfs -o size={size} tmpfs {} failed ({}): {}; the free-disk test needs a small file system (root, or CAP_SYS_ADMIN)",
            dir.display(),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        );
        if std::env::var("SONOTRACK_NO_MOUNT").as_deref() == Ok("1") {
            eprintln!("{why}; not tested, as SONOTRACK_NO_MOUNT=1 asks");
            return None;
        }
        panic!("{why}; set SONOTRACK_NO_MOUNT=1 to run without this test");
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let out = Command::new("umount").arg(&self.0).output();
        if !out.as_ref().is_ok_and(|o| o.status.success()) {
            eprintln!("umount {}: {out:?}", self.0.display());
        }
    }
}

#[test]
fn a_recording_onto_a_small_disk_stops_before_it_is_full_and_the_graph_streams_to_the_end() {
    let _bus = BUS.lock().unwrap_or_else(|e| e.into_inner());
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(300)).kills_on_failure();
    let dir = temp_dir("full");
    let input = dir.join("input.mcap");
    simulate(&SimConfig::new(Pattern::C, 32, 3.0), &input, None).unwrap();
    assert!(std::fs::metadata(&input).unwrap().len() > 12 << 20, "a session twice the disk");
    let Some(disk) = Tmpfs::mount(&dir.join("disk"), "6m") else { return };
    let rec = disk.0.clone();
    let edge_toml = format!("[record]\ndir = {:?}\nmin_free_bytes = 1048576\n", rec.display().to_string());
    let mut run = start_run(&dir, &edge_toml, &input, &["--igtl-wait-clients", "1"]);
    let rx = lines(&mut run);
    let port = loop {
        let line = rx.recv_timeout(std::time::Duration::from_secs(60)).expect("the OpenIGTLink port");
        if let Some(rest) = line.split("OpenIGTLink on ").nth(1) {
            break rest.rsplit(':').next().unwrap().trim().to_string();
        }
    };
    let script = std::env::current_dir().unwrap().join("tests/support/igtl_client.py");
    let client = Command::new("python3").arg(script).args(["raw", "127.0.0.1", &port]).stdout(Stdio::piped()).spawn().unwrap();
    let summary = summary_of(run.wait_with_output().unwrap());
    let log: Vec<String> = rx.try_iter().collect();
    let client = client.wait_with_output().unwrap();
    assert!(client.status.success());

    // Stopped with the named error, in the recorder's report and in the log.
    let recorder = report(&summary, "recorder");
    eprintln!("recorder: {recorder}");
    let stopped = recorder["stopped"].as_str().unwrap_or_else(|| panic!("recording stopped: {recorder}"));
    for part in ["the disk is nearly full", &rec.display().to_string(), "bytes free, below the reserve of", "finished whole"] {
        assert!(stopped.contains(part), "{part:?} in {stopped:?}");
    }
    assert!(log.iter().any(|l| l.contains("ERROR") && l.contains("the disk is nearly full")), "the error logged");
    // The files: whole, the calibration in each, every frame the recorder took.
    let files = files_of(recorder);
    let recorded: usize = files
        .iter()
        .map(|f| {
            let s = Session::open(f).unwrap_or_else(|e| panic!("a whole file (footer and all): {e}"));
            assert!(s.calibration().is_ok());
            us(&s).len()
        })
        .sum();
    let us_total = us(&Session::open(&input).unwrap()).len() as u64;
    let us_recorded = recorder["frames"][2].as_u64().unwrap();
    assert_eq!(recorded as u64, us_recorded, "{recorder}");
    assert!(us_recorded > 5 && us_recorded < us_total, "{us_recorded} of {us_total} US frames recorded before the stop");
    assert_eq!(us_recorded + recorder["not_recorded"][2].as_u64().unwrap(), us_total, "the rest drained: {recorder}");
    let free = sonotrack_edge::nodes::recorder::free_bytes(&rec).unwrap();
    assert!(free >= 1 << 20, "{free} bytes left free on the disk");

    // Tracking and streaming went on to the last frame.
    let fuser = report(&summary, "fuser");
    assert_eq!(fuser["us_frames"].as_u64(), Some(us_total), "{fuser}");
    let links = report(&summary, "links");
    let sent = links["images_sent"].as_u64().unwrap();
    assert_eq!(sent + links["images_without_pose"].as_u64().unwrap(), us_total, "{links}");
    assert!(sent > us_recorded + 10, "images streamed after the recording stopped: {links}");
    let images = String::from_utf8_lossy(&client.stdout)
        .lines()
        .filter(|l| serde_json::from_str::<serde_json::Value>(l).is_ok_and(|m| m["type"] == "IMAGE"))
        .count() as u64;
    assert_eq!(images, sent, "the OpenIGTLink client got every image the links sent");
    drop(disk);
    std::fs::remove_dir_all(&dir).ok();
}
