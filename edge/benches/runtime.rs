//! Runtime benchmark: a simulated session replayed at its recorded pace through `run`'s whole
//! node graph (replay standing in for the three V4L2 sources, two trackers, fuser, links,
//! recorder, each its own process), with an OpenIGTLink client on the socket. Prints, each beside
//! an anchor measured in the same run:
//! - capture-to-pose latency at the socket: from a US frame's write into shared memory to the
//!   moment its IMAGE (placed by its pose) is read whole by the client, p50 and p99; anchor: the
//!   same-size message sent over the same loopback socket kind with no pipeline behind it;
//! - CPU of all edge processes as a share of one core; anchor: the CPU `process` spends on the
//!   same session offline, per second of session;
//! - bytes copied per frame after the shared-memory write, and what is serialised into outputs;
//! - frames dropped per stream; the shared-memory footprint (/dev/shm, apparent and resident).
//!
//! With `--refine DIR` the learned refinement runs in the graph (`run --refine`): the latency then
//! includes its declared lag, and the latency goals are those without it plus the lag.
//!
//! `cargo bench -p sonotrack-edge --bench runtime -- [--session S.mcap] [--duration-s 30] [--refine models]`
//! (without --session, simulates an S-shaped scan, seed 3, into the target directory first).
//! Writes a latency plot to `--plot` (default out/bench/runtime_latency.png).

use std::io::{BufRead, BufReader, Read, Write};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use clap::Parser;
use plotters::prelude::*;
use sonotrack_edge::bus::monotonic_ns;
use sonotrack_edge::nodes::links::WRITTEN_NS_KEY;
use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_shared::igtl;
use sonotrack_shared::stats::quantile_in_place as quantile;

#[derive(Parser)]
struct Args {
    /// A session to replay (default: simulate one).
    #[arg(long)]
    session: Option<PathBuf>,
    /// Length of the simulated session.
    #[arg(long, default_value_t = 30.0)]
    duration_s: f64,
    #[arg(long, default_value = "out/bench/runtime_latency.png")]
    plot: PathBuf,
    /// Run the learned refinement in the graph with the models in DIR.
    #[arg(long, value_name = "DIR")]
    refine: Option<PathBuf>,
    #[arg(long, hide = true)]
    bench: bool,
}

fn read_message(s: &mut impl Read) -> Option<([u8; igtl::HEADER_SIZE], Vec<u8>)> {
    let mut header = [0u8; igtl::HEADER_SIZE];
    s.read_exact(&mut header).ok()?;
    let mut body = vec![0u8; igtl::checked_body_size(&header).ok()?];
    s.read_exact(&mut body).ok()?;
    Some((header, body))
}

/// One-way delivery of `bytes`-sized messages over a loopback TCP socket, ms (median).
fn loopback_floor_ms(bytes: usize) -> f64 {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let sender = std::thread::spawn(move || {
        let (mut s, _) = listener.accept().unwrap();
        s.set_nodelay(true).unwrap();
        let mut m = vec![7u8; bytes];
        for _ in 0..300 {
            m[..8].copy_from_slice(&monotonic_ns().to_le_bytes());
            s.write_all(&m).unwrap();
            std::thread::sleep(Duration::from_millis(3));
        }
    });
    let mut c = std::net::TcpStream::connect(addr).unwrap();
    let mut buf = vec![0u8; bytes];
    let mut ms = Vec::new();
    for _ in 0..300 {
        c.read_exact(&mut buf).unwrap();
        ms.push((monotonic_ns() - i64::from_le_bytes(buf[..8].try_into().unwrap())) as f64 / 1e6);
    }
    sender.join().unwrap();
    quantile(&mut ms, 0.5)
}

/// The edge's shared memory now: (apparent bytes, resident bytes) of iceoryx2's files.
fn shm_bytes() -> (u64, u64) {
    use std::os::unix::fs::MetadataExt;
    let mut total = (0, 0);
    for e in std::fs::read_dir("/dev/shm").into_iter().flatten().flatten() {
        if e.file_name().to_string_lossy().starts_with("iox2") {
            if let Ok(m) = e.metadata() {
                total.0 += m.len();
                total.1 += m.blocks() * 512;
            }
        }
    }
    total
}

fn main() {
    // Paths on the command line are the workspace's, as everywhere else.
    std::env::set_current_dir("..").unwrap();
    let args = Args::parse();
    let bin = env!("CARGO_BIN_EXE_sonotrack-edge");
    let work = std::env::temp_dir().join(format!("sonotrack-bench-runtime-{}", std::process::id()));
    std::fs::create_dir_all(&work).unwrap();
    let session = match &args.session {
        Some(s) => s.clone(),
        None => {
            let p = work.join("s.mcap");
            eprintln!("simulating a {} s session", args.duration_s);
            sonotrack_hil_tests::session::simulate(&SimConfig::new(Pattern::S, 3, args.duration_s), &p, None).unwrap();
            p
        }
    };
    let original = sonotrack_shared::session::Session::open(&session).unwrap();
    let session_s = {
        let t: Vec<i64> = original.messages.iter().map(|m| m.log_time).collect();
        (t.iter().max().unwrap() - t.iter().min().unwrap()) as f64 / 1e9
    };
    let us_frame = original.decode::<sonotrack_shared::session::msgs::Image>(sonotrack_shared::session::topics::US_IMAGE).unwrap();
    let frame_bytes = us_frame.first().map_or(65536, |(_, i)| i.data.len());
    drop(us_frame);

    // Anchors, in this run.
    let floor_ms = loopback_floor_ms(frame_bytes + 200);
    let cpu0 = sonotrack_edge::supervisor::cpu_seconds_with_children();
    // With the refinement, `process --refine`: the same work offline.
    let out = Command::new(bin)
        .arg("process")
        .arg(&session)
        .arg("--out")
        .arg(work.join("tracked.mcap"))
        .args(args.refine.iter().flat_map(|m| [std::ffi::OsStr::new("--refine"), m.as_os_str()]))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let process_cpu_per_s = (sonotrack_edge::supervisor::cpu_seconds_with_children() - cpu0) / session_s;

    // The run, with a client on its socket.
    let mut run = Command::new(bin)
        .args(["run", "--replay"])
        .arg(&session)
        .arg("--record")
        .arg(work.join("rec"))
        .args(["--speed", "1.0", "--igtl-port", "0", "--igtl-wait-clients", "1", "--run-dir"])
        .arg(work.join("nodes"))
        .args(args.refine.iter().flat_map(|m| [std::ffi::OsStr::new("--refine"), m.as_os_str()]))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(run.stderr.take().unwrap());
    let addr = loop {
        let mut line = String::new();
        assert!(stderr.read_line(&mut line).unwrap() > 0, "run ended before its OpenIGTLink server came up");
        if let Some(a) = line.trim().strip_prefix("OpenIGTLink on ") {
            break a.to_string();
        }
    };
    std::thread::spawn(move || std::io::copy(&mut stderr, &mut std::io::sink()));
    let mut client = std::net::TcpStream::connect(&addr).unwrap();
    let pb = indicatif::ProgressBar::new(
        original.decode::<sonotrack_shared::session::msgs::Image>(sonotrack_shared::session::topics::US_IMAGE).unwrap().len() as u64,
    );
    pb.set_style(indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} frames {elapsed}").unwrap());
    pb.set_message("replaying at recorded pace");
    let begun = Instant::now();
    let mut shm = (0, 0);
    let mut latencies: Vec<(f64, f64)> = Vec::new();
    while let Some((header, body)) = read_message(&mut client) {
        let now = monotonic_ns();
        let m = igtl::parse(&header, &body).expect("a well-formed message");
        if m.kind == "IMAGE" {
            if let Some((_, v)) = m.metadata.iter().find(|(k, _)| k == WRITTEN_NS_KEY) {
                latencies.push((begun.elapsed().as_secs_f64(), (now - v.parse::<i64>().unwrap()) as f64 / 1e6));
                pb.inc(1);
            }
        }
        if shm == (0, 0) && begun.elapsed() > Duration::from_secs(3) {
            shm = shm_bytes();
        }
    }
    pb.finish_and_clear();
    let out = run.wait_with_output().unwrap();
    assert!(out.status.success(), "run failed");
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let report = |node: &str| summary["reports"].as_array().unwrap().iter().find(|r| r[0] == node).map(|r| r[1].clone()).unwrap();
    let (replay, recorder, links, fuser) = (report("replay"), report("recorder"), report("links"), report("fuser"));
    let cpu = summary["cpu_share_of_one_core"].as_f64().unwrap();
    let mut ms: Vec<f64> = latencies.iter().map(|l| l.1).collect();
    let (p50, p99) = (quantile(&mut ms, 0.5), quantile(&mut ms, 0.99));

    println!("runtime benchmark: {} ({session_s:.1} s), replayed at the recorded pace through `run`", session.display());
    println!("| figure | value | anchor (same run) | ratio | goal |");
    println!("|---|---|---|---|---|");
    // With the refinement its declared lag comes on top of the goals.
    let lag_ms =
        summary["reports"].as_array().unwrap().iter().find(|r| r[0] == "refine").map_or(0.0, |r| r[1]["lag_ms"].as_f64().unwrap_or(0.0));
    let goal = |ms: f64| if lag_ms > 0.0 { format!("<= {ms} ms + the refinement's lag {lag_ms:.0} ms") } else { format!("<= {ms} ms") };
    println!(
        "| capture-to-pose latency at the socket, p50 | {p50:.2} ms | loopback delivery of a {frame_bytes} B message {floor_ms:.3} ms | {:.1} | {} |",
        p50 / floor_ms,
        goal(10.0)
    );
    println!("| capture-to-pose latency at the socket, p99 | {p99:.2} ms | | {:.1} | {} |", p99 / floor_ms, goal(25.0));
    println!(
        "| CPU, all edge processes | {:.1} % of one core | `process` offline: {:.1} % of one core per session second | {:.2} | <= 60 % |",
        100.0 * cpu,
        100.0 * process_cpu_per_s,
        cpu / process_cpu_per_s
    );
    let images = links["images_sent"].as_u64().unwrap_or(0).max(1);
    let recorded: u64 = recorder["frames"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).sum();
    println!(
        "| frame bytes copied after the shared-memory write | 0 B/frame (every node reads in place) | serialised into outputs: file {:.0} B/frame, OpenIGTLink {:.0} B/frame (one message for all clients) | | 0 |",
        recorder["bytes_serialised"].as_f64().unwrap() / recorded.max(1) as f64,
        links["bytes_serialised"].as_f64().unwrap() / images as f64
    );
    println!(
        "| shared memory (/dev/shm, iceoryx2) | {:.1} MiB apparent, {:.1} MiB resident | QoS bound {:.1} MiB | | |",
        shm.0 as f64 / 1048576.0,
        shm.1 as f64 / 1048576.0,
        summary["shared_memory_frame_bytes"].as_f64().unwrap() / 1048576.0
    );
    println!("frames published (left, right, US): {}; undecodable {}", replay["frames"], replay["undecodable"]);
    let mut dropped = 0;
    for r in summary["reports"].as_array().unwrap() {
        let (node, v) = (r[0].as_str().unwrap(), &r[1]);
        let missed = match node {
            "tracker-left" | "tracker-right" => v["missed"].clone(),
            "fuser" | "links" => v["us_missed"].clone(),
            "recorder" => v["missed"].clone(),
            _ => continue,
        };
        dropped += match &missed {
            serde_json::Value::Array(a) => a.iter().map(|x| x.as_u64().unwrap_or(0)).sum(),
            x => x.as_u64().unwrap_or(0),
        };
        println!("  {node}: missed {missed}");
    }
    let cpu_of: Vec<String> = summary["reports"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            format!(
                "{} {:.1} %",
                r[0].as_str().unwrap(),
                100.0 * r[1]["cpu_s"].as_f64().unwrap_or(f64::NAN) / summary["seconds"].as_f64().unwrap()
            )
        })
        .collect();
    println!("CPU per node, share of one core over the run: {}", cpu_of.join(", "));
    if let Some(line) = sonotrack_edge::bench::refine_stages_line(&summary, summary["seconds"].as_f64().unwrap()) {
        println!("{line}");
    }
    println!(
        "frames dropped on the bus: {dropped} (goal 0); fuser: {} US frames, {} posed, views missing {}",
        fuser["us_frames"], fuser["image_poses_valid"], fuser["views_missing"]
    );

    if let Some(dir) = args.plot.parent() {
        std::fs::create_dir_all(dir).unwrap();
    }
    let root = BitMapBackend::new(&args.plot, (900, 420)).into_drawing_area();
    root.fill(&WHITE).unwrap();
    let top = latencies.iter().map(|l| l.1).fold(1.0, f64::max) * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("capture-to-pose latency at the OpenIGTLink socket (p50 {p50:.2} ms, p99 {p99:.2} ms)"), ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d(0.0..latencies.last().map_or(1.0, |l| l.0), 0.0..top)
        .unwrap();
    chart.configure_mesh().x_desc("time into the replay, s").y_desc("ms").draw().unwrap();
    chart.draw_series(latencies.iter().map(|l| Circle::new(*l, 2, BLUE.filled()))).unwrap();
    println!("plot: {}", args.plot.display());
    std::fs::remove_dir_all(&work).ok();
}
