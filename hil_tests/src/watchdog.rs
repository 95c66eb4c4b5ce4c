//! A time limit for a test that drives other processes (the node graph, readers, clients).
//!
//! Such a test can wait forever when a child does: a node that subscribed after its stream ended,
//! a pipe nobody drains. `cargo test` has no time limit of its own, so one stuck test would hold
//! the whole suite (and CI) until CI's own limit. A test arms a [`Watchdog`] first; if it is still
//! running when the limit passes, every process the test binary started (children and theirs) is
//! killed, the stuck test is named on stderr, and the test binary exits with a failure, so the
//! rest of the suite runs and the summary counts it. The test's captured output dies with its
//! binary, so a test can name log files (its nodes' stderr) to be shown when the limit passes.
//! The watchdog writes to the process's stderr itself, past libtest's capture, which a thread
//! spawned by a test inherits and which `exit` would throw away with the watchdog's words.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

/// The line a watchdog prints when it ends a test binary; `scripts/test.sh` counts them.
pub const EXPIRED: &str = "watchdog: test";

/// Disarmed when dropped, i.e. when the test returns or panics.
pub struct Watchdog {
    done: Arc<(Mutex<bool>, Condvar)>,
    logs: Arc<Mutex<Vec<PathBuf>>>,
    kill_on_failure: bool,
}

/// Arms a limit for the test that calls it, named as libtest names it (the name of the thread
/// libtest runs each test on). Choose the limit several times what the test takes on a slow
/// machine: it is there to end a hang, not to time the test.
pub fn arm(limit: Duration) -> Watchdog {
    let name = std::thread::current().name().unwrap_or("(a test on an unnamed thread)").to_string();
    let done = Arc::new((Mutex::new(false), Condvar::new()));
    let logs: Arc<Mutex<Vec<PathBuf>>> = Arc::default();
    let (watched, shown) = (done.clone(), logs.clone());
    std::thread::spawn(move || {
        let (lock, cvar) = &*watched;
        let until = Instant::now() + limit;
        let mut finished = lock.lock().unwrap_or_else(|e| e.into_inner());
        while !*finished {
            let left = until.saturating_duration_since(Instant::now());
            if left.is_zero() {
                let killed = kill_below(std::process::id() as i32);
                let mut report = format!(
                    "{EXPIRED} {name} still running after {} s: killed the {killed} processes it started; ending the test binary\n",
                    limit.as_secs()
                );
                for log in shown.lock().unwrap_or_else(|e| e.into_inner()).iter() {
                    let text = std::fs::read_to_string(log).unwrap_or_else(|e| format!("(unreadable: {e})"));
                    let tail: Vec<&str> = text.lines().rev().take(40).collect();
                    report += &format!("--- last {} lines of {}:\n", tail.len(), log.display());
                    tail.iter().rev().for_each(|l| report += &format!("  {l}\n"));
                }
                say(&report);
                std::process::exit(101);
            }
            finished = cvar.wait_timeout(finished, left).unwrap_or_else(|e| e.into_inner()).0;
        }
    });
    Watchdog { done, logs, kill_on_failure: false }
}

impl Watchdog {
    /// A test that fails also kills every process the test binary started, so that nodes left
    /// running cannot hold the machine-wide bus for the tests after it. Only for tests that run
    /// one at a time (the bus tests): the processes of a test running beside it would go too.
    pub fn kills_on_failure(mut self) -> Self {
        self.kill_on_failure = true;
        self
    }

    /// Shows the end of this file on stderr if the limit passes.
    pub fn show_on_expiry(&self, log: &Path) {
        self.logs.lock().unwrap_or_else(|e| e.into_inner()).push(log.to_path_buf());
    }
}

impl Drop for Watchdog {
    fn drop(&mut self) {
        if self.kill_on_failure && std::thread::panicking() {
            let killed = kill_below(std::process::id() as i32);
            if killed > 0 {
                say(&format!("watchdog: the failed test's {killed} processes killed\n"));
            }
        }
        let (lock, cvar) = &*self.done;
        *lock.lock().unwrap_or_else(|e| e.into_inner()) = true;
        cvar.notify_all();
    }
}

/// Straight to the process's stderr, not through the test's capture.
fn say(text: &str) {
    use std::io::Write;
    let mut err = std::io::stderr().lock();
    let _ = err.write_all(text.as_bytes()).and_then(|()| err.flush());
}

/// Stops, then SIGKILLs, every process below `root` (read from /proc); returns how many.
/// Stopped first, and /proc read again until no new one appears, so that a supervisor cannot
/// start a node between the reading and the killing.
fn kill_below(root: i32) -> usize {
    let mut stopped: Vec<i32> = Vec::new();
    loop {
        let new: Vec<i32> = processes_below(root).into_iter().filter(|p| !stopped.contains(p)).collect();
        if new.is_empty() {
            break;
        }
        for &pid in &new {
            // SAFETY: kill only sends a signal; every pid is one this process started (or theirs).
            unsafe { libc::kill(pid, libc::SIGSTOP) };
        }
        stopped.extend(new);
    }
    for &pid in &stopped {
        // SAFETY: as above.
        unsafe { libc::kill(pid, libc::SIGKILL) };
    }
    stopped.len()
}

/// The processes below `root`, children and theirs, from /proc.
fn processes_below(root: i32) -> Vec<i32> {
    let mut children: HashMap<i32, Vec<i32>> = HashMap::new();
    for entry in std::fs::read_dir("/proc").into_iter().flatten().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<i32>() else { continue };
        let Ok(stat) = std::fs::read_to_string(entry.path().join("stat")) else { continue };
        // The command name (field 2) is in parentheses and may hold spaces: the parent pid is
        // the second field after the last ')'.
        let Some(ppid) = stat.rsplit_once(')').and_then(|(_, rest)| rest.split_whitespace().nth(1)?.parse::<i32>().ok()) else {
            continue;
        };
        children.entry(ppid).or_default().push(pid);
    }
    let mut below = Vec::new();
    let mut todo = vec![root];
    while let Some(p) = todo.pop() {
        for &c in children.get(&p).into_iter().flatten() {
            below.push(c);
            todo.push(c);
        }
    }
    below
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    /// Killed: gone, or a zombie until whoever adopted it reaps it (waits up to 5 s for it).
    fn dies(pid: i32) -> bool {
        let alive = || {
            std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|s| !s.rsplit_once(')').unwrap().1.trim_start().starts_with('Z'))
        };
        let gone = Instant::now() + Duration::from_secs(5);
        while alive() && Instant::now() < gone {
            std::thread::sleep(Duration::from_millis(20));
        }
        !alive()
    }

    #[test]
    fn finds_and_kills_the_processes_below_a_process() {
        // Below this test's own process only through the shell: the other tests' children are
        // not touched.
        let mut shell = std::process::Command::new("sh").args(["-c", "sleep 30 & wait $!"]).spawn().unwrap();
        let started = Instant::now();
        let mut killed = 0;
        while killed == 0 && started.elapsed() < Duration::from_secs(5) {
            std::thread::sleep(Duration::from_millis(20));
            killed = kill_below(shell.id() as i32);
        }
        assert_eq!(killed, 1);
        // The shell's `wait` returns with its child's signal: 128 + SIGKILL.
        assert_eq!(shell.wait().unwrap().code(), Some(128 + libc::SIGKILL));
    }

    #[test]
    fn a_disarmed_watchdog_lets_the_test_binary_go_on() {
        drop(arm(Duration::from_millis(50)));
        std::thread::sleep(Duration::from_millis(150));
    }

    /// Run only by the test below, in a test binary of its own.
    #[test]
    #[ignore]
    // Never waited for: the watchdog kills it and the binary ends, as in the case it stands for.
    #[allow(clippy::zombie_processes)]
    fn stuck() {
        let w = arm(Duration::from_secs(1));
        let log = std::env::temp_dir().join(format!("sonotrack-watchdog-{}.log", std::process::id()));
        std::fs::write(&log, "first\nlast words\n").unwrap();
        w.show_on_expiry(&log);
        let child = std::process::Command::new("sleep").arg("60").spawn().unwrap();
        // Past the capture, as the watchdog writes: the parent test reads it.
        writeln!(std::io::stdout(), "child {}", child.id()).unwrap();
        std::thread::sleep(Duration::from_secs(60));
    }

    #[test]
    fn a_stuck_test_is_named_its_processes_killed_and_its_binary_ended() {
        let started = Instant::now();
        let out = std::process::Command::new(std::env::current_exe().unwrap())
            .args(["--ignored", "--exact", "watchdog::tests::stuck"])
            .output()
            .unwrap();
        assert!(started.elapsed() < Duration::from_secs(30));
        assert_eq!(out.status.code(), Some(101));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains("watchdog: test watchdog::tests::stuck still running after 1 s: killed the 1 processes"), "{stderr}");
        assert!(stderr.contains("--- last 2 lines of") && stderr.contains("  last words"), "{stderr}");
        let log = stderr.split("--- last 2 lines of ").nth(1).unwrap().split(':').next().unwrap();
        std::fs::remove_file(log).unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        let pid: i32 = stdout.lines().find_map(|l| l.strip_prefix("child ")).unwrap().parse().unwrap();
        assert!(dies(pid), "sleep {pid} outlived its test");
    }

    /// Run only by the test below, in a test binary of its own.
    #[test]
    #[ignore]
    // Never waited for: the failing test's watchdog kills it.
    #[allow(clippy::zombie_processes)]
    fn fails_with_a_child() {
        let _w = arm(Duration::from_secs(60)).kills_on_failure();
        let child = std::process::Command::new("sleep").arg("60").spawn().unwrap();
        // Past the capture, as the watchdog writes: the parent test reads it.
        writeln!(std::io::stdout(), "child {}", child.id()).unwrap();
        panic!("failed");
    }

    #[test]
    fn a_failed_test_takes_its_processes_with_it() {
        let out = std::process::Command::new(std::env::current_exe().unwrap())
            .args(["--ignored", "--exact", "watchdog::tests::fails_with_a_child"])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(101));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains("watchdog: the failed test's 1 processes killed"), "{stderr}");
        let stdout = String::from_utf8_lossy(&out.stdout);
        let pid: i32 = stdout.lines().find_map(|l| l.strip_prefix("child ")).unwrap().parse().unwrap();
        assert!(dies(pid), "sleep {pid} outlived its failed test");
    }
}
