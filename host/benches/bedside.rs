//! The bedside view's latency and cost: a simulated scan replayed at its own pace (30 frames/s)
//! by the edge's whole graph (`sonotrack-edge run --replay`), compounded by `sonotrack-host live
//! --web`, and drawn by a real page in headless chromium (`hil_tests/tools/bedside_browser.py
//! --hold`). Frame-to-screen latency is from a frame's arrival at the host to the page saying it
//! has drawn the slices holding it; it is quoted beside the frame interval measured in the same
//! run. The view's CPU (slicing, PNG, JSON on the loop's thread, and the server's threads) is
//! quoted as a share of one core and beside the compounding's in the same run. Several runs,
//! their medians, and a histogram of every latency (bench_out/bedside_latency.png).
//!
//! `cargo bench -p sonotrack-host --bench bedside -- [--duration-s 30] [--runs 3] [--seed 401]`
//!
//! Goals (issue 22): p50 <= 100 ms, p99 <= 250 ms, view CPU <= 20 % of one core.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use clap::Parser;
use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;
use sonotrack_shared::stats::median;

#[derive(Parser)]
#[command(about = "The bedside view's frame-to-screen latency and CPU on a replayed scan in headless chromium")]
struct Args {
    /// Seconds of scan per run.
    #[arg(long, default_value_t = 30.0)]
    duration_s: f64,
    #[arg(long, default_value_t = 3)]
    runs: usize,
    /// The scan's seed (the bench's own: 401 onwards, one per run; nothing is tuned on them).
    #[arg(long, default_value_t = 401)]
    seed: u64,
    #[arg(long, hide = true)]
    bench: bool,
}

/// The binaries beside this benchmark's (the workspace's release build).
fn binary(name: &str) -> PathBuf {
    let me = std::env::current_exe().unwrap();
    let p = me.parent().unwrap().parent().unwrap().join(name);
    assert!(p.exists(), "{} is missing: cargo build --release --workspace", p.display());
    p
}

fn line_with(from: &mut impl BufRead, what: &str) -> String {
    let mut line = String::new();
    loop {
        line.clear();
        assert!(from.read_line(&mut line).unwrap() > 0, "no line with {what:?}");
        if line.contains(what) {
            return line;
        }
    }
}

/// The number just before `what` in `line`.
fn number_before(line: &str, what: &str) -> f64 {
    let at = line.find(what).unwrap_or_else(|| panic!("{what:?} in {line}"));
    line[..at].split_whitespace().last().unwrap().trim_start_matches('(').parse().unwrap()
}

struct Run {
    /// Every slices message's frame-to-screen latency, ms.
    latencies_ms: Vec<f64>,
    p50_ms: f64,
    p99_ms: f64,
    interval_ms: f64,
    view_cpu: f64,
    compounding_cpu: f64,
    slices: f64,
}

fn run(session: &Path, dir: &Path) -> Run {
    let mut edge = Command::new(binary("sonotrack-edge"))
        .args(["run", "--replay"])
        .arg(session)
        .args(["--igtl-port", "0", "--igtl-wait-clients", "1", "--speed", "1.0", "--run-dir"])
        .arg(dir.join("nodes"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut edge_err = BufReader::new(edge.stderr.take().unwrap());
    let igtl = line_with(&mut edge_err, "OpenIGTLink on").split_whitespace().nth(2).unwrap().trim_end_matches(':').to_string();
    std::thread::spawn(move || std::io::copy(&mut edge_err, &mut std::io::sink()));
    let mut live = Command::new(binary("sonotrack-host"))
        .args(["live", "--connect", &igtl, "--web", "127.0.0.1:0", "--out"])
        .arg(dir.join("live"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut live_err = BufReader::new(live.stderr.take().unwrap());
    let url = line_with(&mut live_err, "bedside view on").split_whitespace().last().unwrap().to_string();
    std::thread::spawn(move || std::io::copy(&mut live_err, &mut std::io::sink()));
    let driver = Path::new(env!("CARGO_MANIFEST_DIR")).join("../hil_tests/tools/bedside_browser.py");
    let page = Command::new("python3").arg(driver).arg(&url).arg("--hold").output().unwrap();
    assert!(page.status.success(), "the page: {}{}", String::from_utf8_lossy(&page.stdout), String::from_utf8_lossy(&page.stderr));
    assert!(edge.wait().unwrap().success(), "run --replay failed");
    let out = live.wait_with_output().unwrap();
    assert!(out.status.success(), "live failed");
    let printed = String::from_utf8_lossy(&out.stdout).to_string();
    let line = printed.lines().find(|l| l.starts_with("bedside view:")).unwrap_or_else(|| panic!("{printed}")).to_string();
    let log = dir.join("live/view-latency-ms.txt");
    let latencies_ms = std::fs::read_to_string(&log).unwrap().lines().map(|l| l.parse().unwrap()).collect();
    Run {
        latencies_ms,
        p50_ms: number_before(&line, " ms, p99"),
        p99_ms: number_before(&line, " ms over"),
        slices: number_before(&line, " slices (frames"),
        interval_ms: number_before(&line, " ms); view CPU"),
        view_cpu: number_before(&line, " % of one core"),
        compounding_cpu: number_before(&line, " %; "),
    }
}

fn main() {
    let args = Args::parse();
    let dir = std::env::temp_dir().join(format!("sonotrack-bench-bedside-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bar = indicatif::ProgressBar::new(args.runs as u64);
    bar.set_style(indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}").unwrap());
    let mut runs = Vec::new();
    for k in 0..args.runs {
        let seed = args.seed + k as u64;
        bar.set_message(format!("simulating {} s of C-sweep, seed {seed}", args.duration_s));
        let session = dir.join(format!("c_{seed}.mcap"));
        simulate(&SimConfig::new(Pattern::C, seed, args.duration_s), &session, None).unwrap();
        bar.set_message(format!("replaying seed {seed} at 30 frames/s to a page in chromium"));
        let r = run(&session, &dir.join(format!("run{k}")));
        bar.suspend(|| {
            println!(
                "seed {seed}: arrival to screen p50 {:.1} ms, p99 {:.1} ms over {} slices; frame interval {:.1} ms; view CPU {:.1} %, compounding {:.1} %",
                r.p50_ms, r.p99_ms, r.slices, r.interval_ms, r.view_cpu, r.compounding_cpu
            )
        });
        runs.push(r);
        bar.inc(1);
    }
    bar.finish_and_clear();
    let m = |f: fn(&Run) -> f64| median(&runs.iter().map(f).collect::<Vec<_>>());
    let (p50, p99, interval, view, compounding) =
        (m(|r| r.p50_ms), m(|r| r.p99_ms), m(|r| r.interval_ms), m(|r| r.view_cpu), m(|r| r.compounding_cpu));
    println!("bedside view, {} runs of {} s at 30 frames/s, one page in headless chromium (medians):", runs.len(), args.duration_s);
    println!(
        "  frame to screen: p50 {p50:.1} ms = {:.2} frame intervals, p99 {p99:.1} ms = {:.2} (frame interval {interval:.1} ms, this run); goal p50 <= 100 ms, p99 <= 250 ms",
        p50 / interval,
        p99 / interval
    );
    println!(
        "  view CPU: {view:.1} % of one core = {:.2}x the compounding's {compounding:.1} % (this run); goal <= 20 %",
        view / compounding
    );
    let picture = Path::new(env!("CARGO_MANIFEST_DIR")).join("../bench_out/bedside_latency.png");
    histogram(&picture, &runs, interval).unwrap();
    println!("  histogram of every run's latencies: {}", picture.display());
    std::fs::remove_dir_all(&dir).ok();
}

/// The frame-to-screen latencies of every run, 5 ms bins, with the goals and the frame interval.
fn histogram(path: &Path, runs: &[Run], interval_ms: f64) -> Result<(), String> {
    use plotters::prelude::*;
    let err = |e: &dyn std::fmt::Display| e.to_string();
    std::fs::create_dir_all(path.parent().unwrap()).map_err(|e| err(&e))?;
    let all: Vec<f64> = runs.iter().flat_map(|r| r.latencies_ms.iter().copied()).collect();
    let top_ms = all.iter().copied().fold(260.0, f64::max).min(1000.0);
    let bins = (top_ms / 5.0).ceil() as usize;
    let mut counts = vec![0u32; bins + 1];
    for v in &all {
        counts[((v / 5.0) as usize).min(bins)] += 1;
    }
    let root = BitMapBackend::new(path, (800, 400)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let peak = *counts.iter().max().unwrap_or(&1) as f64 * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("bedside view: frame to screen, {} slice updates over {} runs", all.len(), runs.len()), ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(52)
        .build_cartesian_2d(0.0..top_ms, 0.0..peak)
        .map_err(|e| err(&e))?;
    chart.configure_mesh().x_desc("latency, ms").y_desc("slice updates").draw().map_err(|e| err(&e))?;
    chart
        .draw_series(
            counts
                .iter()
                .enumerate()
                .map(|(k, &n)| Rectangle::new([(k as f64 * 5.0, 0.0), ((k + 1) as f64 * 5.0, n as f64)], BLUE.mix(0.6).filled())),
        )
        .map_err(|e| err(&e))?;
    for (x, label, colour) in [(interval_ms, "frame interval", BLACK), (100.0, "goal p50", GREEN), (250.0, "goal p99", RED)] {
        chart
            .draw_series(LineSeries::new([(x, 0.0), (x, peak)], colour.stroke_width(2)))
            .map_err(|e| err(&e))?
            .label(label)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2)));
    }
    chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw().map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))
}
