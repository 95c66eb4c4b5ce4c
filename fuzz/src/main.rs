//! `sonotrack-fuzz`: runs every decoder on inputs mutated from real files and reports, per
//! decoder, executions, panics, aborts, time-outs and peak memory. Each decoder runs in a worker
//! process this program watches: a panic is caught and counted in the worker; an abort (an
//! allocation past the memory limit, a stack overflow) or a hang ends the worker, is counted
//! here with the input that caused it, and a new worker goes on from the next input. Inputs that
//! broke a decoder are written to the findings folder, to be kept in `fuzz/regressions/`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::collections::BTreeMap;
use std::io::Read;
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use clap::{Parser, Subcommand};
use serde::{Deserialize, Serialize};
use sonotrack_fuzz::{find_repo, mutate, target, targets, Scratch, Target};

/// The system allocator, counting the bytes held and their peak, and refusing (so the worker
/// aborts, as it would on a machine out of memory) what would take it past the limit.
struct Counting;

static HELD: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
static LIMIT: AtomicUsize = AtomicUsize::new(usize::MAX);

fn grow(size: usize) -> bool {
    let now = HELD.fetch_add(size, Ordering::Relaxed) + size;
    if now > LIMIT.load(Ordering::Relaxed) {
        HELD.fetch_sub(size, Ordering::Relaxed);
        return false;
    }
    PEAK.fetch_max(now, Ordering::Relaxed);
    true
}

// SAFETY: every call goes to the system allocator unchanged, or returns null (allowed: the
// caller then reports the allocation failure); only the counters are added.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if !grow(layout.size()) {
            return std::ptr::null_mut();
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if !grow(layout.size()) {
            return std::ptr::null_mut();
        }
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        HELD.fetch_sub(layout.size(), Ordering::Relaxed);
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > layout.size() && !grow(new_size - layout.size()) {
            return std::ptr::null_mut();
        }
        let out = unsafe { System.realloc(ptr, layout, new_size) };
        if out.is_null() && new_size > layout.size() {
            HELD.fetch_sub(new_size - layout.size(), Ordering::Relaxed);
        } else if new_size < layout.size() {
            HELD.fetch_sub(layout.size() - new_size, Ordering::Relaxed);
        }
        out
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

#[derive(Parser)]
#[command(
    about = "Fuzz sonotrack's decoders of outside bytes on stable Rust: executions, panics, aborts, time-outs and peak memory per decoder"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Runs decoders on mutated inputs and prints a table (the benchmark: `--execs 1000000`).
    Run(RunArgs),
    /// The decoders and what each decodes.
    List,
    /// Runs files through a decoder in this process, as the regression test does.
    Replay {
        #[arg(long)]
        target: String,
        /// Heap this process may hold (MiB), as a worker's limit.
        #[arg(long)]
        memory_limit_mib: Option<usize>,
        files: Vec<PathBuf>,
    },
    /// Writes a decoder's seeds (the real files its inputs are made from) into a folder.
    Seeds {
        #[arg(long)]
        target: String,
        #[arg(long)]
        out: PathBuf,
        /// The repository (default: found from the working directory up).
        #[arg(long)]
        repo: Option<PathBuf>,
    },
    #[command(hide = true)]
    Worker(WorkerArgs),
}

#[derive(clap::Args)]
struct RunArgs {
    /// Executions per decoder.
    #[arg(long, default_value_t = 1_000_000)]
    execs: u64,
    /// Decoders to run (default: all; see `list`).
    #[arg(long = "target")]
    targets: Vec<String>,
    /// The run's seed: input k of a decoder is a function of it and k.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// An input that runs longer is a hang (ms).
    #[arg(long, default_value_t = 10_000)]
    timeout_ms: u64,
    /// Heap a worker may hold (MiB); an allocation past it aborts the worker and is counted.
    #[arg(long, default_value_t = 1024)]
    memory_limit_mib: usize,
    /// Where inputs that broke a decoder are written.
    #[arg(long, default_value = "fuzz-findings")]
    findings: PathBuf,
    /// Decoders run at once (default: the CPUs).
    #[arg(long)]
    jobs: Option<usize>,
    /// The repository (its fixtures are the seeds); default: found from the working directory up.
    #[arg(long)]
    repo: Option<PathBuf>,
    /// Also write the results as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
}

#[derive(clap::Args, Clone)]
struct WorkerArgs {
    #[arg(long)]
    target: String,
    #[arg(long)]
    from: u64,
    #[arg(long)]
    to: u64,
    #[arg(long)]
    seed: u64,
    #[arg(long)]
    state: PathBuf,
    #[arg(long)]
    scratch: PathBuf,
    #[arg(long)]
    repo: PathBuf,
    #[arg(long)]
    findings: PathBuf,
    #[arg(long)]
    memory_limit_mib: usize,
}

/// What a worker did over its inputs.
#[derive(Default, Serialize, Deserialize, Clone)]
struct WorkerStats {
    execs: u64,
    panics: u64,
    /// The heap's largest peak above its level before an input, and that input's size.
    peak_bytes: usize,
    peak_input_bytes: usize,
    /// The largest of (peak - input size) over the inputs.
    peak_over_input_bytes: usize,
    /// Each distinct panic message (its first line) and how often.
    panic_messages: BTreeMap<String, u64>,
}

/// A decoder's whole run, workers and their ends together.
#[derive(Default, Serialize)]
struct Outcome {
    target: String,
    seconds: f64,
    stats: WorkerStats,
    aborts: u64,
    timeouts: u64,
    /// What ended the workers that did not finish (the end of their error output).
    aborted_with: BTreeMap<String, u64>,
}

impl Outcome {
    fn failures(&self) -> u64 {
        self.stats.panics + self.aborts + self.timeouts
    }
}

fn main() -> ExitCode {
    sonotrack_shared::logging::init();
    match Cli::parse().command {
        Cmd::List => {
            for t in targets::ALL {
                println!("{:<14} {}", t.name, t.what);
            }
            ExitCode::SUCCESS
        }
        Cmd::Replay { target: name, memory_limit_mib, files } => match replay(&name, memory_limit_mib, &files) {
            Ok(true) => ExitCode::SUCCESS,
            Ok(false) => ExitCode::from(1),
            Err(e) => {
                eprintln!("sonotrack-fuzz: {e}");
                ExitCode::from(2)
            }
        },
        Cmd::Worker(args) => worker(&args),
        Cmd::Seeds { target: name, out, repo } => match write_seeds(&name, &out, repo) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("sonotrack-fuzz: {e}");
                ExitCode::from(2)
            }
        },
        Cmd::Run(args) => match run(&args) {
            Ok(true) => ExitCode::SUCCESS,
            Ok(false) => ExitCode::from(1),
            Err(e) => {
                eprintln!("sonotrack-fuzz: {e}");
                ExitCode::from(2)
            }
        },
    }
}

fn named(name: &str) -> Result<&'static Target, String> {
    let names: Vec<&str> = targets::ALL.iter().map(|t| t.name).collect();
    target(name).ok_or_else(|| format!("no decoder {name:?}: expected one of {}", names.join(", ")))
}

fn repo_or_here(repo: Option<PathBuf>) -> Result<PathBuf, String> {
    match repo {
        Some(r) => Ok(r),
        None => {
            let here = std::env::current_dir().map_err(|e| e.to_string())?;
            find_repo(&here).ok_or_else(|| "no repository here (no testdata/README.md from the working directory up): give --repo".into())
        }
    }
}

fn write_seeds(name: &str, out: &Path, repo: Option<PathBuf>) -> Result<(), String> {
    let t = named(name)?;
    let seeds = (t.seeds)(&repo_or_here(repo)?);
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    for (i, s) in seeds.iter().enumerate() {
        let p = out.join(format!("{name}-{i}.bin"));
        std::fs::write(&p, s).map_err(|e| format!("{}: {e}", p.display()))?;
        println!("{} ({} bytes)", p.display(), s.len());
    }
    Ok(())
}

fn replay(name: &str, memory_limit_mib: Option<usize>, files: &[PathBuf]) -> Result<bool, String> {
    let t = named(name)?;
    if let Some(m) = memory_limit_mib {
        LIMIT.store(m << 20, Ordering::Relaxed);
    }
    let scratch = Scratch::new(std::env::temp_dir().join(format!("sonotrack-fuzz-replay-{}", std::process::id())))
        .map_err(|e| format!("scratch folder: {e}"))?;
    let mut clean = true;
    for f in files {
        let input = std::fs::read(f).map_err(|e| format!("{}: {e}", f.display()))?;
        match std::panic::catch_unwind(AssertUnwindSafe(|| (t.run)(&input, &scratch))) {
            Ok(()) => println!("{}: ok", f.display()),
            Err(_) => {
                println!("{}: panicked", f.display());
                clean = false;
            }
        }
    }
    std::fs::remove_dir_all(&scratch.dir).ok();
    Ok(clean)
}

/// The message of the panic being unwound, kept by the hook for the worker's count.
static LAST_PANIC: std::sync::Mutex<String> = std::sync::Mutex::new(String::new());

fn worker(args: &WorkerArgs) -> ExitCode {
    let Ok(t) = named(&args.target) else { return ExitCode::from(2) };
    let seeds = (t.seeds)(&args.repo);
    let scratch = Scratch::new(args.scratch.clone()).expect("the worker's scratch folder");
    let state = std::fs::OpenOptions::new().read(true).write(true).open(&args.state).expect("the worker's state file");
    // SAFETY: the file is ours and the parent's, who only reads it; it stays mapped for the run.
    let mut map = unsafe { memmap2::MmapMut::map_mut(&state) }.expect("the state file mapped");
    // SAFETY: a page-aligned mapping of at least 8 bytes holds one u64.
    let index = unsafe { &*(map.as_mut_ptr() as *const AtomicU64) };
    std::panic::set_hook(Box::new(|info| {
        let message =
            info.payload().downcast_ref::<String>().cloned().or_else(|| info.payload().downcast_ref::<&str>().map(|s| s.to_string()));
        let at = info.location().map(|l| format!(" at {}:{}", l.file(), l.line())).unwrap_or_default();
        *LAST_PANIC.lock().unwrap_or_else(|e| e.into_inner()) = format!("{}{at}", message.unwrap_or_default().lines().next().unwrap_or(""));
    }));
    LIMIT.store(args.memory_limit_mib << 20, Ordering::Relaxed);
    let mut stats = WorkerStats::default();
    for k in args.from..args.to {
        index.store(k, Ordering::Release);
        let input = mutate::input(args.seed, k, &seeds);
        let before = HELD.load(Ordering::Relaxed);
        PEAK.store(before, Ordering::Relaxed);
        let result = std::panic::catch_unwind(AssertUnwindSafe(|| (t.run)(&input, &scratch)));
        let peak = PEAK.load(Ordering::Relaxed).saturating_sub(before);
        if peak > stats.peak_bytes {
            (stats.peak_bytes, stats.peak_input_bytes) = (peak, input.len());
        }
        stats.peak_over_input_bytes = stats.peak_over_input_bytes.max(peak.saturating_sub(input.len()));
        stats.execs += 1;
        if result.is_err() {
            stats.panics += 1;
            let message = LAST_PANIC.lock().unwrap_or_else(|e| e.into_inner()).clone();
            let count = stats.panic_messages.entry(message).or_insert(0);
            *count += 1;
            if *count == 1 {
                keep(&args.findings, t.name, "panic", k, &input);
            }
        }
        // What is printed survives the worker: a worker that later aborts loses nothing counted.
        if result.is_err() || stats.execs % 10_000 == 0 {
            println!("{}", serde_json::to_string(&stats).expect("stats as JSON"));
        }
    }
    index.store(args.to, Ordering::Release);
    println!("{}", serde_json::to_string(&stats).expect("stats as JSON"));
    std::fs::remove_dir_all(&scratch.dir).ok();
    ExitCode::SUCCESS
}

/// Writes an input that broke a decoder as `findings/<target>-<kind>-<k>.bin`.
fn keep(findings: &Path, target: &str, kind: &str, k: u64, input: &[u8]) {
    let path = findings.join(format!("{target}-{kind}-{k}.bin"));
    if let Err(e) = std::fs::create_dir_all(findings).and_then(|_| std::fs::write(&path, input)) {
        eprintln!("cannot keep {}: {e}", path.display());
    }
}

fn run(args: &RunArgs) -> Result<bool, String> {
    let repo = repo_or_here(args.repo.clone())?;
    let chosen: Vec<&'static Target> = if args.targets.is_empty() {
        targets::ALL.iter().collect()
    } else {
        args.targets.iter().map(|n| named(n)).collect::<Result<_, _>>()?
    };
    let exe = std::env::current_exe().map_err(|e| format!("this program's path: {e}"))?;
    let bars = indicatif::MultiProgress::new();
    let style = indicatif::ProgressStyle::with_template("{prefix:>14} {bar:30} {pos}/{len} {per_sec} {msg}").expect("a template");
    let jobs = args.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())).max(1);
    let queue = std::sync::Mutex::new(chosen.iter().copied().enumerate().collect::<Vec<_>>().into_iter());
    let outcomes = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..jobs.min(chosen.len()) {
            scope.spawn(|| loop {
                let Some((i, t)) = queue.lock().expect("the queue").next() else { return };
                let bar = bars.add(indicatif::ProgressBar::new(args.execs).with_style(style.clone()).with_prefix(t.name));
                let outcome = supervise(t, args, &repo, &exe, &bar);
                bar.finish_with_message(format!("{} failures", outcome.as_ref().map_or(0, Outcome::failures)));
                outcomes.lock().expect("the outcomes").push((i, outcome));
            });
        }
    });
    let mut outcomes = outcomes.into_inner().expect("the outcomes");
    outcomes.sort_by_key(|(i, _)| *i);
    let outcomes: Vec<Outcome> = outcomes.into_iter().map(|(_, o)| o).collect::<Result<_, _>>()?;
    let mib = |b: usize| b as f64 / 1048576.0;
    println!(
        "\n| decoder | executions | exec/s | panics | aborts | time-outs | peak heap MiB (its input KiB) | peak heap - input, max MiB |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for o in &outcomes {
        println!(
            "| {} | {} | {:.0} | {} | {} | {} | {:.2} ({:.1}) | {:.2} |",
            o.target,
            o.stats.execs,
            o.stats.execs as f64 / o.seconds,
            o.stats.panics,
            o.aborts,
            o.timeouts,
            mib(o.stats.peak_bytes),
            o.stats.peak_input_bytes as f64 / 1024.0,
            mib(o.stats.peak_over_input_bytes)
        );
    }
    for o in outcomes.iter().filter(|o| o.failures() > 0) {
        println!("\n{}:", o.target);
        for (m, n) in
            o.stats.panic_messages.iter().map(|(m, n)| (format!("panic: {m}"), n)).chain(o.aborted_with.iter().map(|(m, n)| (m.clone(), n)))
        {
            println!("  {n} x {m}");
        }
    }
    if let Some(j) = &args.json {
        std::fs::write(j, serde_json::to_string_pretty(&outcomes).expect("JSON")).map_err(|e| format!("{}: {e}", j.display()))?;
    }
    let failures: u64 = outcomes.iter().map(Outcome::failures).sum();
    if failures > 0 {
        println!("\n{failures} failures; their inputs are in {}", args.findings.display());
    }
    Ok(failures == 0)
}

/// Runs one decoder's inputs through workers until all are done: a worker that dies or hangs is
/// counted, its input kept, and a new one starts after it.
fn supervise(t: &Target, args: &RunArgs, repo: &Path, exe: &Path, bar: &indicatif::ProgressBar) -> Result<Outcome, String> {
    let seeds = (t.seeds)(repo);
    let dir = std::env::temp_dir().join(format!("sonotrack-fuzz-{}-{}", std::process::id(), t.name));
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let state_path = dir.join("state");
    std::fs::write(&state_path, [0u8; 8]).map_err(|e| format!("{}: {e}", state_path.display()))?;
    let state = std::fs::File::open(&state_path).map_err(|e| format!("{}: {e}", state_path.display()))?;
    // SAFETY: the worker writes the file through its own mapping; this one only reads.
    let map = unsafe { memmap2::Mmap::map(&state) }.map_err(|e| format!("{}: {e}", state_path.display()))?;
    // SAFETY: a page-aligned mapping of 8 bytes holds one u64.
    let index = unsafe { &*(map.as_ptr() as *const AtomicU64) };
    let mut outcome = Outcome { target: t.name.to_string(), ..Default::default() };
    let begun = Instant::now();
    let mut from = 0;
    while from < args.execs {
        // A worker that dies before its first input is counted on input `from`.
        std::fs::write(&state_path, from.to_le_bytes()).map_err(|e| format!("{}: {e}", state_path.display()))?;
        let mut child = Command::new(exe)
            .args(["worker", "--target", t.name])
            .args(["--from", &from.to_string(), "--to", &args.execs.to_string(), "--seed", &args.seed.to_string()])
            .arg("--state")
            .arg(&state_path)
            .arg("--scratch")
            .arg(dir.join("scratch"))
            .arg("--repo")
            .arg(repo)
            .arg("--findings")
            .arg(&args.findings)
            .args(["--memory-limit-mib", &args.memory_limit_mib.to_string()])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| format!("a worker for {}: {e}", t.name))?;
        let mut stderr = child.stderr.take().expect("piped");
        let tail = std::thread::spawn(move || {
            let mut all = Vec::new();
            let _ = stderr.read_to_end(&mut all);
            String::from_utf8_lossy(&all[all.len().saturating_sub(2048)..]).into_owned()
        });
        let mut stdout = child.stdout.take().expect("piped");
        let report = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = stdout.read_to_string(&mut s);
            s
        });
        let (mut seen, mut moved) = (u64::MAX, Instant::now());
        let hung = loop {
            if child.try_wait().map_err(|e| e.to_string())?.is_some() {
                break false;
            }
            let now = index.load(Ordering::Acquire);
            if now != seen {
                (seen, moved) = (now, Instant::now());
                bar.set_position(now);
            } else if moved.elapsed() > Duration::from_millis(args.timeout_ms) {
                let _ = child.kill();
                break true;
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let status = child.wait().map_err(|e| e.to_string())?;
        let (said, printed) = (tail.join().unwrap_or_default(), report.join().unwrap_or_default());
        let at = index.load(Ordering::Acquire);
        let last: WorkerStats = printed.lines().rev().find_map(|l| serde_json::from_str(l).ok()).unwrap_or_default();
        let reported = last.execs;
        merge(&mut outcome.stats, last);
        if !hung && status.success() && reported == args.execs - from {
            break;
        }
        // The worker ended on input `at`: counted, kept, and the next worker starts after it.
        let input = mutate::input(args.seed, at, &seeds);
        let kind = if hung { "timeout" } else { "abort" };
        keep(&args.findings, t.name, kind, at, &input);
        if hung {
            outcome.timeouts += 1;
            *outcome.aborted_with.entry(format!("time-out: past {} ms", args.timeout_ms)).or_insert(0) += 1;
        } else {
            outcome.aborts += 1;
            // The runtime's own line says why (the backtrace notes after it do not).
            let lines: Vec<&str> = said.lines().filter(|l| !l.trim().is_empty()).collect();
            let why = ["memory allocation of", "has overflowed its stack", "panicked"]
                .iter()
                .find_map(|k| lines.iter().rev().find(|l| l.contains(k)));
            let last = why.or(lines.last()).map_or(String::new(), |l| l.to_string());
            *outcome.aborted_with.entry(format!("abort ({status}): {last}")).or_insert(0) += 1;
        }
        // The inputs the dead worker ran after its last report, `at` included, count as executed.
        outcome.stats.execs += (at + 1 - from).saturating_sub(reported);
        from = at + 1;
    }
    outcome.seconds = begun.elapsed().as_secs_f64();
    bar.set_position(args.execs);
    std::fs::remove_dir_all(&dir).ok();
    Ok(outcome)
}

fn merge(into: &mut WorkerStats, from: WorkerStats) {
    into.execs += from.execs;
    into.panics += from.panics;
    if from.peak_bytes > into.peak_bytes {
        (into.peak_bytes, into.peak_input_bytes) = (from.peak_bytes, from.peak_input_bytes);
    }
    into.peak_over_input_bytes = into.peak_over_input_bytes.max(from.peak_over_input_bytes);
    for (m, n) in from.panic_messages {
        *into.panic_messages.entry(m).or_insert(0) += n;
    }
}
