//! The bedside view (`sonotrack-host live --web`) in a real browser on a replayed scan, as at
//! the bedside: the edge's whole graph replays a simulated session (`sonotrack-edge run
//! --replay`, its OpenIGTLink server), `live --web` compounds it and serves the page, and
//! `hil_tests/tools/bedside_browser.py` drives Debian's headless chromium through chromedriver
//! with the network to the outside blocked: the tracking status shows, the slices change several
//! times a second, Record and Stop make a recording on disk, Snapshot writes the volume, a second
//! tab comes and goes, the sweep warning shows when the sweep is too fast for the voxels, and the
//! region of interest fills. Meanwhile a WebSocket client that never reads stays connected: the scan
//! and the recording go on. The recording is then read back as a
//! PLUS sequence and compounded by `reconstruct`. Screenshots are kept under the target
//! directory's `bedside-artefacts/`.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;
use sonotrack_host::session::{session_frames, PoseSource};
use sonotrack_shared::session::Session;

fn host() -> &'static str {
    env!("CARGO_BIN_EXE_sonotrack-host")
}

/// The edge's binary, built beside ours by the workspace's build.
fn edge() -> PathBuf {
    let p = Path::new(host()).with_file_name("sonotrack-edge");
    assert!(p.exists(), "{} is missing: build the workspace (cargo build --release --workspace)", p.display());
    p
}

fn driver() -> PathBuf {
    std::env::current_dir().unwrap().join("../hil_tests/tools/bedside_browser.py")
}

/// Where screenshots are kept: beside the binaries, out of the temporary folder the test removes.
fn artefacts() -> PathBuf {
    let dir = Path::new(host()).parent().unwrap().join("bedside-artefacts");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The first line of `from` that holds `what`, read for at most `limit`.
fn line_with(from: &mut impl BufRead, what: &str, limit: Duration) -> String {
    let begun = Instant::now();
    let mut line = String::new();
    while begun.elapsed() < limit {
        line.clear();
        if from.read_line(&mut line).unwrap() == 0 {
            break;
        }
        if line.contains(what) {
            return line;
        }
    }
    panic!("no line with {what:?} within {limit:?}");
}

/// A WebSocket client that connects, is sent everything, and never reads it: a stalled tablet.
fn stalled_client(addr: &str) -> std::net::TcpStream {
    let mut s = std::net::TcpStream::connect(addr).unwrap();
    std::io::Write::write_all(
        &mut s,
        format!(
            "GET /ws HTTP/1.1\r\nHost: {addr}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n"
        )
        .as_bytes(),
    )
    .unwrap();
    let mut head = [0u8; 12];
    s.read_exact(&mut head).unwrap();
    assert_eq!(&head, b"HTTP/1.1 101", "the WebSocket upgrade");
    s
}

#[test]
fn the_bedside_view_follows_a_replayed_scan_in_a_real_browser() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(Duration::from_secs(300));
    let dir = std::env::temp_dir().join(format!("sonotrack-bedside-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("session.mcap");
    simulate(&SimConfig::new(Pattern::C, 11, 16.0), &input, None).unwrap();

    let mut run = Command::new(edge())
        .args(["run", "--replay"])
        .arg(&input)
        // The replay starts when a second client joins `live`: the test's, once the page is up.
        .args(["--igtl-port", "0", "--igtl-wait-clients", "2", "--speed", "1.0", "--run-dir"])
        .arg(dir.join("nodes"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut edge_err = BufReader::new(run.stderr.take().unwrap());
    let igtl = line_with(&mut edge_err, "OpenIGTLink on", Duration::from_secs(60));
    let igtl = igtl.split_whitespace().nth(2).unwrap().trim_end_matches(':').to_string();
    // The graph's other lines are drained, so it never blocks on a full pipe.
    std::thread::spawn(move || std::io::copy(&mut edge_err, &mut std::io::sink()));

    // The region of interest: where the scan's frames truly lie, 5 mm in from each side.
    let truth = session_frames(&Session::open(&input).unwrap(), PoseSource::GroundTruth).unwrap();
    let (mut lo, mut hi) = ([f64::MAX; 3], [f64::MIN; 3]);
    for t in &truth.t_board_pixel {
        for (c, r) in [(0, 0), (truth.width - 1, 0), (0, truth.height - 1), (truth.width - 1, truth.height - 1)] {
            let p = t * nalgebra::Vector4::new(c as f64, r as f64, 0.0, 1.0);
            for a in 0..3 {
                (lo[a], hi[a]) = (lo[a].min(p[a] + 5.0), hi[a].max(p[a] - 5.0));
            }
        }
    }
    let roi: Vec<String> = lo.iter().chain(&hi).map(|v| format!("{v:.1}")).collect();
    let out = dir.join("live");
    // Nearest-neighbour voxels bridge one voxel, so this scan's sweep (7 to 13 mm/s) is too
    // fast for 0.2 mm of them at 30 frames/s (6 mm/s): the page must warn.
    let mut live = Command::new(host())
        .args(["live", "--connect", &igtl, "--web", "127.0.0.1:0", "--interpolation", "nn", "--spacing", "0.2", "--roi"])
        .args(&roi)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut live_err = BufReader::new(live.stderr.take().unwrap());
    let url = line_with(&mut live_err, "bedside view on", Duration::from_secs(30));
    let url = url.split_whitespace().last().unwrap().to_string();
    std::thread::spawn(move || std::io::copy(&mut live_err, &mut std::io::sink()));
    let addr = url.trim_start_matches("http://").trim_end_matches('/').to_string();
    let _stalled = stalled_client(&addr);

    let shots = artefacts();
    let mut browser = Command::new("python3")
        .arg(driver())
        .arg(&url)
        .arg("--shots")
        .arg(&shots)
        .args(["--second-tab", "--expect-too-fast"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut page_out = BufReader::new(browser.stdout.take().unwrap());
    let mut first = String::new();
    page_out.read_line(&mut first).unwrap();
    // The page is up: the scan may begin (this second client never reads; the edge drops it).
    let _starter = std::net::TcpStream::connect(&igtl).unwrap();
    let mut saw = String::new();
    page_out.read_to_string(&mut saw).unwrap();
    let browser = browser.wait_with_output().unwrap();
    assert!(
        first.trim() == "page connected" && browser.status.success(),
        "the browser's checks: {first}{saw}{}",
        String::from_utf8_lossy(&browser.stderr)
    );
    let saw: serde_json::Value = serde_json::from_str(saw.trim()).unwrap();
    println!("the browser saw: {saw}");

    let edge_out = run.wait_with_output().unwrap();
    assert!(edge_out.status.success(), "run --replay failed");
    let live_out = live.wait_with_output().unwrap();
    assert!(live_out.status.success(), "live failed");
    let printed = String::from_utf8_lossy(&live_out.stdout).to_string();
    println!("{printed}");

    // The tracking status of the replay: both cameras' tags and the fused pose's uncertainty.
    let t = &saw["tracking"]["status"];
    assert_eq!(t["valid"], true);
    let tags: Vec<u64> = t["cameras"].as_array().unwrap().iter().map(|c| c["tags"].as_u64().unwrap()).collect();
    assert!(tags.len() == 2 && tags.iter().any(|&n| n >= 4), "tags per camera {tags:?}");
    assert!(t["sigma_mm"].as_f64().is_some_and(|s| s > 0.0 && s < 5.0), "{t}");
    assert!(saw["slices_per_s"].as_f64().unwrap() >= 5.0);
    // Coverage of the region the frames swept grows as they come (the last status's, at the end).
    let (first, reached) = (saw["coverage_first"]["roi_reached"].as_f64().unwrap_or(0.0), saw["coverage"]["roi_reached"].as_f64().unwrap());
    assert!(reached > first && reached > 0.2 && reached <= 1.0, "{first} then {reached} of the region of interest reached");
    // Nothing off the unit: the page and its WebSocket only.
    assert_eq!(saw["requests"], serde_json::json!([url, format!("ws://{addr}/ws")]));

    // The scan went on whatever the pages did (a stalled client, a tab closed): every frame
    // compounded, none skipped. (What a stalled page misses is counted: `web`'s unit tests.)
    let volume_line = printed.lines().find(|l| l.contains("frames compounded")).unwrap();
    assert!(volume_line.contains("(0 skipped), 0 messages dropped"), "{volume_line}");
    let view_line = printed.lines().find(|l| l.starts_with("bedside view:")).unwrap();
    let number_before = |what: &str| -> f64 {
        let at = view_line.find(what).unwrap_or_else(|| panic!("{what:?} in {view_line}"));
        view_line[..at].split_whitespace().last().unwrap().trim_start_matches('(').parse().unwrap()
    };
    // The browser's page, its second tab, the stalled client; the tab closed, the other two
    // still there at the end.
    assert!(number_before(" clients") >= 3.0 && number_before(" closed") >= 1.0, "{view_line}");
    assert_eq!(number_before(" connected at the end"), 2.0, "{view_line}");
    assert!(number_before(" ms, p99") < 250.0, "arrival to screen p50: {view_line}");

    // The recording: a PLUS sequence of the frames while Record was on, which `reconstruct`
    // compounds with the device set beside it.
    let header = PathBuf::from(saw["recording"]["path"].as_str().unwrap());
    assert!(view_line.contains(&header.display().to_string()), "{view_line}");
    let seq = sonotrack_host::plus::TrackedSequence::read(&header).unwrap();
    let frames = seq.frames.len();
    assert!(frames >= saw["recording"]["frames_seen"].as_u64().unwrap() as usize && frames <= 16 * 31, "{frames} frames recorded");
    let device_set = header.with_file_name(header.file_name().unwrap().to_str().unwrap().replace(".igs.mhd", ".xml"));
    let volume = dir.join("recorded.nrrd");
    let r = Command::new(host())
        .args(["reconstruct", "--plus-config"])
        .arg(&device_set)
        .arg("--sequence")
        .arg(&header)
        .arg("--out")
        .arg(&volume)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(String::from_utf8_lossy(&r.stdout).contains(&format!("{frames} frames")), "{}", String::from_utf8_lossy(&r.stdout));
    // In the stream's space (the board, RAS), so that it overlays the stream in 3D Slicer.
    let head = std::fs::read(&volume).unwrap();
    assert!(String::from_utf8_lossy(&head[..400]).contains("space: right-anterior-superior"), "{}", String::from_utf8_lossy(&head[..400]));
    // The snapshot, as `live` writes its volumes.
    let snapshot = PathBuf::from(saw["snapshot"].as_str().unwrap());
    assert!(std::fs::metadata(&snapshot).unwrap().len() > 1000 && snapshot.starts_with(std::fs::canonicalize(&out).unwrap()));
    for shot in ["bedside-tracking.png", "bedside-recording.png", "bedside-end.png"] {
        assert!(std::fs::metadata(shots.join(shot)).unwrap().len() > 10_000, "{shot}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_address_the_view_cannot_bind_is_named() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    let out = std::env::temp_dir().join(format!("sonotrack-bedside-bind-{}", std::process::id()));
    for (web, says) in [
        (addr.as_str(), format!("web view on {addr}: ")),
        ("localhost", "--web localhost: ".to_string()),
        ("192.0.2.1:8080", "web view on 192.0.2.1:8080: ".to_string()),
    ] {
        let o = Command::new(host()).args(["live", "--connect", "127.0.0.1:1", "--web", web, "--out"]).arg(&out).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(&says), "--web {web}: {err}");
    }
    let o = Command::new(host())
        .args(["live", "--connect", "127.0.0.1:1", "--roi", "0", "0", "0", "1", "1", "1", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&o.stderr).contains("give --web too"));
    let o = Command::new(host())
        .args(["live", "--connect", "127.0.0.1:1", "--web", "127.0.0.1:0", "--roi", "0", "0", "0", "1", "1e9", "1", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&o.stderr).contains("within 10 m of the board"), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::remove_dir_all(&out).ok();
}
