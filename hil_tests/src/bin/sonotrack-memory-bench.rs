//! `sonotrack-memory-bench`: the peak memory of every offline command on a short and a long
//! session, for the goal "memory of each offline command on a 10-minute session within 1.2x its
//! memory on a 30 s session" (issue "Hour-long sessions").
//!
//! The short session is simulated (ideal profile: error sources do not change what a command
//! holds in memory) and tracked by `sonotrack-edge process`; the long one is the short one
//! repeated (`sonotrack_hil_tests::repeat`), raw and tracked, since simulating ten minutes takes
//! half an hour. Each command runs as a child process and its peak resident set is the kernel's
//! `ru_maxrss` from `wait4`. Linux counts the parent's resident set at the fork in that figure,
//! so this process stays small: the simulation and the repetition run in children of their own
//! (this binary's hidden `simulate` and `repeat` subcommands), and the bench's own peak is printed
//! beside the table as the floor of every figure.

use std::fs::File;
use std::io::Write;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::repeat::{repeat, Repetitions};
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;

/// The memory benchmark's goal: long within this many times short.
const GOAL_RATIO: f64 = 1.2;

/// Peak memory (ru_maxrss) of every offline command of the edge and the host on a simulated
/// short session and on the same session repeated to a long one; prints the table, writes it as
/// JSON (memory.json) and a bar chart (memory.png) into --out-dir.
#[derive(Parser)]
#[command(name = "sonotrack-memory-bench", version, args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    helper: Option<Helper>,
    /// Length of the simulated short session, s
    #[arg(long, default_value_t = 30.0)]
    short_s: f64,
    /// Length of the long session, s: the short one repeated round(long / short) times
    #[arg(long, default_value_t = 600.0)]
    long_s: f64,
    /// Seed of the simulated session (the bench's own: not one used for tuning)
    #[arg(long, default_value_t = 911)]
    seed: u64,
    /// Scan pattern of the simulated session
    #[arg(long, value_enum, default_value = "s")]
    pattern: Pattern,
    /// Where the sessions, the logs of every run and the results go
    #[arg(long, required = false)]
    out_dir: Option<PathBuf>,
    /// Folder of sonotrack-edge and sonotrack-host (default: this binary's folder)
    #[arg(long)]
    bin_dir: Option<PathBuf>,
    /// Keep sessions already in --out-dir from an earlier run (same seed and lengths)
    #[arg(long)]
    reuse: bool,
    /// Only these commands (e.g. inspect,process); all by default
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
    /// A run still going after this many seconds is killed and reported as such
    #[arg(long, default_value_t = 3600)]
    limit_s: u64,
}

#[derive(Subcommand)]
enum Helper {
    /// (internal) Simulate the short session in a child process
    #[command(hide = true)]
    Simulate {
        #[arg(long)]
        out: PathBuf,
        #[arg(long)]
        seed: u64,
        #[arg(long)]
        duration_s: f64,
        #[arg(long, value_enum)]
        pattern: Pattern,
    },
    /// (internal) Repeat a session in a child process
    #[command(hide = true)]
    Repeat {
        input: PathBuf,
        #[arg(long)]
        times: u32,
        #[arg(long)]
        out: PathBuf,
    },
}

/// A benchmark step that failed.
#[derive(Debug, thiserror::Error)]
enum BenchError {
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("{what}: {why} (log: {log})")]
    Step { what: String, why: String, log: String },
    #[error("{0}")]
    Other(String),
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> BenchError + '_ {
    move |source| BenchError::Io { path: path.display().to_string(), source }
}

/// One child process's figures.
#[derive(Clone, Debug)]
struct Run {
    peak_kib: u64,
    wall_s: f64,
    /// `None` when it exited 0, else what went wrong.
    failure: Option<String>,
}

/// Runs `cmd` to its end with stdout and stderr into `log`; its peak resident set from `wait4`.
fn run_measured(cmd: &mut Command, log: &Path, limit: Duration) -> Result<Run, BenchError> {
    let f = File::create(log).map_err(io_err(log))?;
    let f2 = f.try_clone().map_err(io_err(log))?;
    cmd.stdout(f).stderr(f2).stdin(std::process::Stdio::null());
    tracing::info!("running {cmd:?}");
    let started = Instant::now();
    let child = cmd.spawn().map_err(|e| BenchError::Step {
        what: format!("{:?}", cmd.get_program()),
        why: format!("cannot start: {e}"),
        log: log.display().to_string(),
    })?;
    let pid = child.id() as libc::pid_t;
    let mut killed = false;
    loop {
        let mut status: libc::c_int = 0;
        // SAFETY: rusage is plain data the kernel fills in; status is an out parameter.
        let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
        let r = unsafe { libc::wait4(pid, &mut status, libc::WNOHANG, &mut usage) };
        if r == pid {
            let wall_s = started.elapsed().as_secs_f64();
            let failure = if killed {
                Some(format!("killed after the {} s limit", limit.as_secs()))
            } else if libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0 {
                None
            } else if libc::WIFEXITED(status) {
                Some(format!("exit status {}", libc::WEXITSTATUS(status)))
            } else {
                Some(format!("signal {}", libc::WTERMSIG(status)))
            };
            // ru_maxrss is in KiB on Linux.
            return Ok(Run { peak_kib: usage.ru_maxrss as u64, wall_s, failure });
        }
        if r < 0 {
            return Err(BenchError::Other(format!("wait4 on {pid}: {}", std::io::Error::last_os_error())));
        }
        if !killed && started.elapsed() > limit {
            // SAFETY: pid is our own child, not yet reaped.
            unsafe { libc::kill(pid, libc::SIGKILL) };
            killed = true;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// A pseudo-terminal standing in for the holder's serial port: `serial-replay` writes to its
/// slave end, a thread here drains the master end (and counts the bytes) until stopped.
struct Pty {
    slave: PathBuf,
    stop: Arc<AtomicBool>,
    drained: Arc<AtomicU64>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Pty {
    fn open() -> std::io::Result<Pty> {
        // SAFETY: plain libc calls on a descriptor we own; the name buffer is large enough and
        // ptsname_r writes a NUL-terminated path into it.
        let (master, slave) = unsafe {
            let fd = libc::posix_openpt(libc::O_RDWR | libc::O_NOCTTY);
            if fd < 0 {
                return Err(std::io::Error::last_os_error());
            }
            let master = OwnedFd::from_raw_fd(fd);
            if libc::grantpt(fd) != 0 || libc::unlockpt(fd) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            let mut name = [0 as libc::c_char; 128];
            if libc::ptsname_r(fd, name.as_mut_ptr(), name.len()) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            let slave = std::ffi::CStr::from_ptr(name.as_ptr()).to_string_lossy().into_owned();
            (master, PathBuf::from(slave))
        };
        let stop = Arc::new(AtomicBool::new(false));
        let drained = Arc::new(AtomicU64::new(0));
        let (s, d) = (stop.clone(), drained.clone());
        let thread = std::thread::spawn(move || {
            let mut buf = [0u8; 8192];
            let fd = master.as_raw_fd();
            while !s.load(Ordering::Relaxed) {
                let mut p = libc::pollfd { fd, events: libc::POLLIN, revents: 0 };
                // SAFETY: one pollfd, and a read into our own buffer.
                let ready = unsafe { libc::poll(&mut p, 1, 100) };
                if ready > 0 && p.revents & libc::POLLIN != 0 {
                    let n = unsafe { libc::read(fd, buf.as_mut_ptr().cast(), buf.len()) };
                    if n > 0 {
                        d.fetch_add(n as u64, Ordering::Relaxed);
                        continue;
                    }
                }
                // No one on the slave end (yet, or any more): a hang-up, not an end.
                if ready != 0 {
                    std::thread::sleep(Duration::from_millis(20));
                }
            }
        });
        Ok(Pty { slave, stop, drained, thread: Some(thread) })
    }

    fn close(mut self) -> u64 {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            t.join().ok();
        }
        self.drained.load(Ordering::Relaxed)
    }
}

/// The sessions every command reads.
struct Inputs {
    raw: PathBuf,
    tracked: PathBuf,
}

/// What each command reads and how it is called; `scratch` is a file it may write.
struct Case {
    name: &'static str,
    /// Reads the tracked session (else the raw, simulated one).
    tracked: bool,
    args: fn(input: &Path, scratch: &Path, pty: Option<&Path>) -> Vec<String>,
    binary: &'static str,
    needs_pty: bool,
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

const CASES: &[Case] = &[
    Case { name: "inspect", tracked: true, binary: "sonotrack-edge", needs_pty: false, args: |i, _, _| vec!["inspect".into(), s(i)] },
    Case {
        name: "process",
        tracked: false,
        binary: "sonotrack-edge",
        needs_pty: false,
        args: |i, o, _| vec!["process".into(), s(i), "--out".into(), s(o)],
    },
    Case { name: "recover", tracked: true, binary: "sonotrack-edge", needs_pty: false, args: |i, o, _| vec!["recover".into(), s(i), s(o)] },
    Case {
        name: "replay",
        tracked: false,
        binary: "sonotrack-edge",
        needs_pty: false,
        args: |i, _, _| vec!["replay".into(), s(i), "--speed".into(), "max".into()],
    },
    Case {
        name: "igtl-replay",
        tracked: true,
        binary: "sonotrack-edge",
        needs_pty: false,
        // Port 0: any free port; no client needed, the stream goes to nobody as fast as it can.
        args: |i, _, _| {
            vec![
                "igtl-replay".into(),
                s(i),
                "--port".into(),
                "0".into(),
                "--speed".into(),
                "max".into(),
                "--wait-clients".into(),
                "0".into(),
            ]
        },
    },
    Case {
        name: "serial-replay",
        tracked: true,
        binary: "sonotrack-edge",
        needs_pty: true,
        args: |i, _, p| vec!["serial-replay".into(), s(i), "--port".into(), s(p.expect("a pty")), "--speed".into(), "max".into()],
    },
    Case { name: "eval", tracked: true, binary: "sonotrack-host", needs_pty: false, args: |i, _, _| vec!["eval".into(), s(i)] },
    Case {
        name: "reconstruct",
        tracked: true,
        binary: "sonotrack-host",
        needs_pty: false,
        args: |i, o, _| {
            vec![
                "reconstruct".into(),
                "--session".into(),
                s(i),
                "--spacing".into(),
                "0.5".into(),
                "--out".into(),
                s(&o.with_extension("nrrd")),
            ]
        },
    },
];

/// One row of the table.
struct Row {
    command: &'static str,
    input: &'static str,
    short: Option<Run>,
    long: Option<Run>,
    skipped: Option<String>,
}

impl Row {
    fn ratio(&self) -> Option<f64> {
        match (&self.short, &self.long) {
            (Some(a), Some(b)) if a.failure.is_none() && b.failure.is_none() && a.peak_kib > 0 => {
                Some(b.peak_kib as f64 / a.peak_kib as f64)
            }
            _ => None,
        }
    }
    fn status(&self) -> String {
        if let Some(why) = &self.skipped {
            return format!("skipped: {why}");
        }
        let mut notes = Vec::new();
        for (which, r) in [("short", &self.short), ("long", &self.long)] {
            match r {
                Some(Run { failure: Some(f), .. }) => notes.push(format!("{which} failed: {f}")),
                None => notes.push(format!("{which} not run")),
                _ => {}
            }
        }
        match (notes.is_empty(), self.ratio()) {
            (true, Some(r)) if r <= GOAL_RATIO => "meets goal".into(),
            (true, Some(_)) => "over goal".into(),
            _ => notes.join("; "),
        }
    }
}

fn mib(kib: u64) -> f64 {
    kib as f64 / 1024.0
}

fn fmt_mib(r: &Option<Run>) -> String {
    match r {
        Some(r) => format!("{:.1}", mib(r.peak_kib)),
        None => "-".into(),
    }
}

fn fmt_wall(r: &Option<Run>) -> String {
    match r {
        Some(r) => format!("{:.1}", r.wall_s),
        None => "-".into(),
    }
}

fn table(rows: &[Row], short_s: f64, long_s: f64) -> String {
    let mut t = format!(
        "{:<14} {:<8} {:>14} {:>14} {:>8} {:>5} {:>10} {:>10}  {}\n",
        "command",
        "input",
        format!("peak {short_s:.0}s MiB"),
        format!("peak {long_s:.0}s MiB"),
        "long/sh",
        "goal",
        "wall sh s",
        "wall lg s",
        "status"
    );
    for r in rows {
        t.push_str(&format!(
            "{:<14} {:<8} {:>14} {:>14} {:>8} {:>5} {:>10} {:>10}  {}\n",
            r.command,
            r.input,
            fmt_mib(&r.short),
            fmt_mib(&r.long),
            r.ratio().map(|x| format!("{x:.2}")).unwrap_or_else(|| "-".into()),
            format!("{GOAL_RATIO}"),
            fmt_wall(&r.short),
            fmt_wall(&r.long),
            r.status()
        ));
    }
    t
}

fn json_str(s: &str) -> String {
    let mut o = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => o.push_str("\\\""),
            '\\' => o.push_str("\\\\"),
            c if (c as u32) < 0x20 => o.push_str(&format!("\\u{:04x}", c as u32)),
            c => o.push(c),
        }
    }
    o.push('"');
    o
}

fn json_run(r: &Option<Run>) -> String {
    match r {
        None => "null".into(),
        Some(r) => format!(
            "{{\"peak_rss_kib\": {}, \"peak_rss_mib\": {:.2}, \"wall_s\": {:.2}, \"failure\": {}}}",
            r.peak_kib,
            mib(r.peak_kib),
            r.wall_s,
            r.failure.as_deref().map(json_str).unwrap_or_else(|| "null".into())
        ),
    }
}

fn json(rows: &[Row], cli: &Cli, times: u32, bench_peak_kib: u64) -> String {
    let mut o = format!(
        "{{\n  \"goal_ratio\": {GOAL_RATIO},\n  \"short_s\": {},\n  \"long_s\": {},\n  \"repetitions\": {times},\n  \"seed\": {},\n  \"bench_own_peak_rss_kib\": {bench_peak_kib},\n  \"commands\": [\n",
        cli.short_s, cli.long_s, cli.seed
    );
    for (i, r) in rows.iter().enumerate() {
        o.push_str(&format!(
            "    {{\"command\": {}, \"input\": {}, \"short\": {}, \"long\": {}, \"ratio\": {}, \"status\": {}}}{}\n",
            json_str(r.command),
            json_str(r.input),
            json_run(&r.short),
            json_run(&r.long),
            r.ratio().map(|x| format!("{x:.3}")).unwrap_or_else(|| "null".into()),
            json_str(&r.status()),
            if i + 1 < rows.len() { "," } else { "" }
        ));
    }
    o.push_str("  ]\n}\n");
    o
}

/// Bars of peak memory per command, short beside long.
fn chart(rows: &[Row], path: &Path, short_s: f64, long_s: f64) -> Result<(), String> {
    use plotters::prelude::*;
    let shown: Vec<&Row> = rows.iter().filter(|r| r.short.is_some() || r.long.is_some()).collect();
    let peak = |r: &Option<Run>| r.as_ref().map(|r| mib(r.peak_kib)).unwrap_or(0.0);
    let ymax = shown.iter().map(|r| peak(&r.short).max(peak(&r.long))).fold(1.0, f64::max) * 1.15;
    let root = BitMapBackend::new(path, (1000, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let n = shown.len().max(1);
    let mut c = ChartBuilder::on(&root)
        .caption(format!("peak RSS per offline command: {short_s:.0} s vs {long_s:.0} s session"), ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..n as f64, 0.0..ymax)
        .map_err(|e| e.to_string())?;
    let names: Vec<&str> = shown.iter().map(|r| r.command).collect();
    c.configure_mesh()
        .disable_x_mesh()
        .x_labels(n * 2 + 1)
        .x_label_formatter(&|x| {
            let i = x.floor() as usize;
            if (x - i as f64 - 0.5).abs() < 1e-6 {
                names.get(i).map(|s| s.to_string()).unwrap_or_default()
            } else {
                String::new()
            }
        })
        .y_desc("peak RSS (MiB)")
        .draw()
        .map_err(|e| e.to_string())?;
    let bars = |long: bool| {
        shown.iter().enumerate().map(move |(i, r)| {
            let (x0, v, colour) =
                if long { (i as f64 + 0.5, peak(&r.long), RED.mix(0.8)) } else { (i as f64 + 0.12, peak(&r.short), BLUE.mix(0.8)) };
            Rectangle::new([(x0, 0.0), (x0 + 0.38, v)], colour.filled())
        })
    };
    c.draw_series(bars(false))
        .map_err(|e| e.to_string())?
        .label(format!("{short_s:.0} s session"))
        .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], BLUE.mix(0.8).filled()));
    c.draw_series(bars(true))
        .map_err(|e| e.to_string())?
        .label(format!("{long_s:.0} s session"))
        .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], RED.mix(0.8).filled()));
    c.configure_series_labels().border_style(BLACK).background_style(WHITE).draw().map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())?;
    Ok(())
}

/// This process's own peak resident set (KiB), from /proc: the floor under every child's figure.
fn own_peak_kib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|t| t.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| l.split_whitespace().nth(1)?.parse().ok()))
        .unwrap_or(0)
}

fn helper(h: &Helper) -> Result<(), String> {
    match h {
        Helper::Simulate { out, seed, duration_s, pattern } => {
            let cfg = SimConfig::new(*pattern, *seed, *duration_s);
            let s = simulate(&cfg, out, None).map_err(|e| e.to_string())?;
            println!("{}: simulated {s:?}", out.display());
            Ok(())
        }
        Helper::Repeat { input, times, out } => {
            let s = repeat(input, out, Repetitions::Times(*times), None).map_err(|e| e.to_string())?;
            println!("{}: {} repetitions, {} messages, {:?}", out.display(), s.times, s.messages_written, s.plan);
            Ok(())
        }
    }
}

fn bench(cli: &Cli) -> Result<(), BenchError> {
    let dir = cli.out_dir.as_ref().ok_or_else(|| BenchError::Other("--out-dir DIR: where the sessions and results go".into()))?;
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).map_err(io_err(&logs))?;
    let me = std::env::current_exe().map_err(|e| BenchError::Other(format!("this binary's path: {e}")))?;
    let bin_dir = cli.bin_dir.clone().unwrap_or_else(|| me.parent().expect("a binary lives in a folder").to_path_buf());
    for b in ["sonotrack-edge", "sonotrack-host"] {
        if !bin_dir.join(b).is_file() {
            return Err(BenchError::Other(format!(
                "{}: no {b} here (build it: cargo build --release --bin {b}; or give --bin-dir)",
                bin_dir.display()
            )));
        }
    }
    let times = (cli.long_s / cli.short_s).round().max(1.0) as u32;
    let cases: Vec<&Case> = CASES.iter().filter(|c| cli.only.is_empty() || cli.only.iter().any(|o| o == c.name)).collect();
    let limit = Duration::from_secs(cli.limit_s);
    let pb = ProgressBar::new((4 + 2 * cases.len()) as u64)
        .with_style(ProgressStyle::with_template("{msg:40} [{bar:30}] {pos}/{len} steps, {elapsed}").unwrap().progress_chars("=> "));
    let tag = format!("{}_{}", cli.pattern.name(), cli.seed);
    let short = Inputs {
        raw: dir.join(format!("{tag}_{:.0}s.mcap", cli.short_s)),
        tracked: dir.join(format!("{tag}_{:.0}s_tracked.mcap", cli.short_s)),
    };
    let long = Inputs {
        raw: dir.join(format!("{tag}_{:.0}s_x{times}.mcap", cli.short_s)),
        tracked: dir.join(format!("{tag}_{:.0}s_tracked_x{times}.mcap", cli.short_s)),
    };
    let step = |what: &str, cmd: &mut Command, log: &str| -> Result<Run, BenchError> {
        pb.set_message(what.to_string());
        let log = logs.join(log);
        let r = run_measured(cmd, &log, limit)?;
        if let Some(f) = &r.failure {
            return Err(BenchError::Step { what: what.into(), why: f.clone(), log: log.display().to_string() });
        }
        tracing::info!("{what}: {:.1} MiB, {:.1} s", mib(r.peak_kib), r.wall_s);
        pb.inc(1);
        Ok(r)
    };

    // (a) the short session, (b) tracked: that run is also process's short figure.
    if !(cli.reuse && short.raw.is_file()) {
        step(
            "simulating the short session",
            Command::new(&me).args(["simulate", "--out"]).arg(&short.raw).args([
                "--seed".to_string(),
                cli.seed.to_string(),
                "--duration-s".into(),
                cli.short_s.to_string(),
                "--pattern".into(),
                cli.pattern.name().to_string(),
            ]),
            "simulate.log",
        )?;
    } else {
        pb.inc(1);
    }
    let mut process_short = None;
    if !(cli.reuse && short.tracked.is_file()) {
        let r = step(
            "process short (tracking it)",
            Command::new(bin_dir.join("sonotrack-edge")).arg("process").arg(&short.raw).arg("--out").arg(&short.tracked),
            "process_short.log",
        )?;
        process_short = Some(r);
    } else {
        pb.inc(1);
    }
    // (c) the long sessions: the short ones repeated.
    for (input, out, what) in [(&short.raw, &long.raw, "raw"), (&short.tracked, &long.tracked, "tracked")] {
        if cli.reuse && out.is_file() {
            pb.inc(1);
            continue;
        }
        step(
            &format!("repeating the {what} session x{times}"),
            Command::new(&me).arg("repeat").arg(input).arg("--times").arg(times.to_string()).arg("--out").arg(out),
            &format!("repeat_{what}.log"),
        )?;
    }

    // (d) every command on both.
    let mut rows = Vec::new();
    for case in cases {
        let mut row =
            Row { command: case.name, input: if case.tracked { "tracked" } else { "raw" }, short: None, long: None, skipped: None };
        for (size, inputs) in [("short", &short), ("long", &long)] {
            pb.set_message(format!("{} {size}", case.name));
            if case.name == "process" && size == "short" && process_short.is_some() {
                row.short = process_short.clone();
                pb.inc(1);
                continue;
            }
            let input = if case.tracked { &inputs.tracked } else { &inputs.raw };
            let scratch = dir.join(format!("scratch_{}_{size}.mcap", case.name));
            let pty = if case.needs_pty {
                match Pty::open() {
                    Ok(p) => Some(p),
                    Err(e) => {
                        row.skipped = Some(format!("no pseudo-terminal: {e}"));
                        pb.inc(1);
                        continue;
                    }
                }
            } else {
                None
            };
            let args = (case.args)(input, &scratch, pty.as_ref().map(|p| p.slave.as_path()));
            let log = logs.join(format!("{}_{size}.log", case.name));
            let run = run_measured(Command::new(bin_dir.join(case.binary)).args(&args), &log, limit)?;
            if let Some(p) = pty {
                let bytes = p.close();
                tracing::info!("{} {size}: {bytes} bytes came out of the serial port", case.name);
            }
            if let Some(f) = &run.failure {
                tracing::warn!("{} {size}: {f} (log: {})", case.name, log.display());
            }
            // Outputs are not kept: a 10-minute tracked session is several GB.
            for p in [scratch.clone(), scratch.with_extension("nrrd")] {
                std::fs::remove_file(&p).ok();
            }
            match size {
                "short" => row.short = Some(run),
                _ => row.long = Some(run),
            }
            pb.inc(1);
        }
        rows.push(row);
    }
    pb.finish_and_clear();

    let bench_peak = own_peak_kib();
    let text = table(&rows, cli.short_s, cli.long_s);
    println!("{text}");
    println!(
        "long = the {:.0} s session repeated {times} times; the bench's own peak RSS {:.1} MiB (the floor of every figure); logs in {}",
        cli.short_s,
        mib(bench_peak),
        logs.display()
    );
    let json_path = dir.join("memory.json");
    std::fs::write(&json_path, json(&rows, cli, times, bench_peak)).map_err(io_err(&json_path))?;
    let png = dir.join("memory.png");
    if let Err(e) = chart(&rows, &png, cli.short_s, cli.long_s) {
        tracing::warn!("{}: chart not drawn: {e}", png.display());
    }
    let mut f = File::create(dir.join("memory.txt")).map_err(io_err(dir))?;
    f.write_all(text.as_bytes()).map_err(io_err(dir))?;
    println!("wrote {}, {} and memory.txt", json_path.display(), png.display());
    Ok(())
}

fn main() -> ExitCode {
    sonotrack_shared::logging::init();
    let cli = Cli::parse();
    let result = match &cli.helper {
        Some(h) => helper(h).map_err(|e| e.to_string()),
        None => bench(&cli).map_err(|e| e.to_string()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("sonotrack-memory-bench: {e}");
            ExitCode::FAILURE
        }
    }
}
