//! The bedside view's latency and cost: a simulated scan replayed at its own pace (30 frames/s)
//! by the edge's whole graph (`sonotrack-edge run --replay`), compounded by `sonotrack-host live
//! --web`, and drawn by a real page in headless chromium (`hil_tests/tools/bedside_browser.py
//! --hold`). Frame-to-screen latency is from a frame's arrival at the host to the page saying it
//! has drawn the slices holding it; it is quoted beside the frame interval measured in the same
//! run. The view's CPU (slicing, PNG, JSON on the loop's thread, and the server's threads) is
//! quoted as a share of one core and beside the compounding's in the same run. Several runs,
//! their medians.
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
    Run {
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
    std::fs::remove_dir_all(&dir).ok();
}
