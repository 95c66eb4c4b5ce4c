//! `sonotrack-edge run`: the node graph as separate processes. The supervisor cleans up what dead
//! nodes left in shared memory, starts every node (the same binary, one subcommand each), restarts
//! a node that dies (at once the first time, then with a growing pause if it keeps dying), and on
//! SIGINT or SIGTERM asks every node to stop, then kills what has not stopped after five seconds.
//! A replay source is not restarted (it would replay from the start): if it fails, the graph is
//! stopped and the run fails, as it is when a node cannot be started or restarted at all. Each
//! node writes a JSON report when it ends; the run's summary gathers them with the restarts and
//! the CPU time of all its processes. While the graph runs, the restarts so far are in
//! RUN_DIR/graph_status.json, which the links node reads to tell the operator's side (OpenIGTLink
//! STATUS, the serial link) that a node keeps dying.

use std::collections::BTreeMap;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use crate::nodes::recorder::RecorderLimits;
use crate::nodes::{NodeError, Stop};

/// One node of the graph: its name and the subcommand that runs it.
#[derive(Clone, Debug)]
pub struct NodeSpec {
    pub name: String,
    pub args: Vec<OsString>,
    /// The graph's source of a replay: never restarted, its failure stops the run.
    pub is_replay_source: bool,
    /// Started with `--graph-status FILE`: the node reports the restarts the file holds.
    pub reports_restarts: bool,
}

/// The graph status file's name in the run folder.
pub const GRAPH_STATUS_FILE: &str = "graph_status.json";

/// What the supervisor tells the nodes about the graph while it runs.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GraphStatus {
    /// Restarts of every node since the graph started.
    pub restarts: BTreeMap<String, u32>,
    /// How each node that died last ended (its exit status or signal).
    pub last_death: BTreeMap<String, String>,
}

/// Why the graph status file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum GraphStatusError {
    #[error("graph status {}: {source}", path.display())]
    Unreadable { path: PathBuf, source: std::io::Error },
    #[error(
        "graph status {}: not a graph status ({source}); expected JSON {{\"restarts\": {{NODE: COUNT}}, \"last_death\": {{NODE: TEXT}}}}",
        path.display()
    )]
    NotAGraphStatus { path: PathBuf, source: serde_json::Error },
}

impl GraphStatus {
    /// Written whole or not at all (a reader never sees half a file): a new file renamed over
    /// the old one.
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        let tmp = path.with_extension("json.tmp");
        std::fs::write(&tmp, serde_json::to_vec(self).map_err(std::io::Error::other)?)?;
        std::fs::rename(&tmp, path)
    }

    pub fn read(path: &Path) -> Result<Self, GraphStatusError> {
        let bytes = std::fs::read(path).map_err(|source| GraphStatusError::Unreadable { path: path.to_path_buf(), source })?;
        serde_json::from_slice(&bytes).map_err(|source| GraphStatusError::NotAGraphStatus { path: path.to_path_buf(), source })
    }

    /// The restarts in `self` that `seen` has not had, as (node, restarts, how it last died);
    /// `seen` is brought up to date.
    pub fn new_restarts(&self, seen: &mut BTreeMap<String, u32>) -> Vec<(String, u32, String)> {
        let mut out = Vec::new();
        for (node, &n) in &self.restarts {
            let before = seen.entry(node.clone()).or_insert(0);
            if n > *before {
                *before = n;
                out.push((node.clone(), n, self.last_death.get(node).cloned().unwrap_or_default()));
            }
        }
        out
    }
}

struct Running {
    spec: NodeSpec,
    child: Option<Child>,
    started: Instant,
    restarts: u32,
    pause: Duration,
    restart_at: Option<Instant>,
    done: Option<ExitStatus>,
    reports: Vec<PathBuf>,
}

/// The run's summary.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct RunSummary {
    pub seconds: f64,
    /// User plus system CPU time of the supervisor and every node, over the run's wall time:
    /// the share of one core the edge used.
    pub cpu_share_of_one_core: f64,
    pub restarts: Vec<(String, u32)>,
    pub failed: Vec<String>,
    /// Every node's report, in the order written (a restarted node has one per life).
    pub reports: Vec<(String, serde_json::Value)>,
}

/// CPU seconds (user and system) of this process alone.
pub fn cpu_seconds() -> f64 {
    proc_stat_seconds(11..13)
}

/// CPU seconds of this process and of its children already waited for (/proc/self/stat
/// utime, stime, cutime, cstime).
pub fn cpu_seconds_with_children() -> f64 {
    proc_stat_seconds(11..15)
}

fn proc_stat_seconds(fields_after_state: std::ops::Range<usize>) -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the command name, which is in parentheses and may hold spaces.
    let rest = stat.rsplit_once(')').map(|(_, r)| r).unwrap_or("");
    let fields: Vec<f64> = rest.split_whitespace().map(|f| f.parse().unwrap_or(0.0)).collect();
    // SAFETY: sysconf only reads a constant.
    let ticks = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64;
    // utime is field 14 of the whole line: index 11 counting from the state (field 3).
    fields.get(fields_after_state).map_or(0.0, |f| f.iter().sum::<f64>() / ticks.max(1.0))
}

fn signal(child: &Child, sig: i32) {
    // SAFETY: kill only sends a signal to the process we started.
    unsafe { libc::kill(child.id() as i32, sig) };
}

/// Runs the graph until it ends by itself (a replay reached its end and every node finished)
/// or `stop`.
pub fn supervise(nodes: Vec<NodeSpec>, run_dir: &Path, stop: &Stop) -> Result<RunSummary, NodeError> {
    std::fs::create_dir_all(run_dir).map_err(|e| NodeError::Setup(format!("{}: {e}", run_dir.display())))?;
    let exe = std::env::current_exe().map_err(|e| NodeError::Setup(format!("own executable: {e}")))?;
    let begun = Instant::now();
    let cpu_before = cpu_seconds_with_children();
    let status_path = run_dir.join(GRAPH_STATUS_FILE);
    let mut status = GraphStatus::default();
    let write_status = |status: &GraphStatus| {
        if let Err(e) = status.write(&status_path) {
            tracing::warn!("{}: {e}; node restarts are not reported over the links", status_path.display());
        }
    };
    write_status(&status);
    let spawn = |r: &mut Running| -> Result<(), NodeError> {
        let report = run_dir.join(format!("{}-{}.json", r.spec.name, r.reports.len()));
        let mut command = Command::new(&exe);
        command.args(&r.spec.args);
        if r.spec.reports_restarts {
            command.arg("--graph-status").arg(&status_path);
        }
        let child = command
            .arg("--report")
            .arg(&report)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .spawn()
            .map_err(|e| NodeError::Setup(format!("starting {}: {e}", r.spec.name)))?;
        eprintln!("started {} (pid {})", r.spec.name, child.id());
        r.reports.push(report);
        r.child = Some(child);
        r.started = Instant::now();
        Ok(())
    };
    let mut running: Vec<Running> = nodes
        .into_iter()
        .map(|spec| Running {
            spec,
            child: None,
            started: Instant::now(),
            restarts: 0,
            pause: Duration::ZERO,
            restart_at: None,
            done: None,
            reports: Vec::new(),
        })
        .collect();
    let mut failed: Vec<String> = Vec::new();
    // A node that cannot be started (or restarted: the binary gone in an upgrade, no process
    // left to fork) stops the whole graph the way a signal does: a graph without it would run
    // on, missing a part, with no one told.
    let cannot_start = |r: &Running, e: NodeError, failed: &mut Vec<String>| {
        eprintln!("{e}; stopping the graph");
        failed.push(format!("{}: cannot be started: {e}", r.spec.name));
        stop.request();
    };
    for r in &mut running {
        if let Err(e) = spawn(r) {
            cannot_start(r, e, &mut failed);
            break;
        }
    }
    let mut stopping: Option<Instant> = None;
    loop {
        if stopping.is_none() && stop.requested() {
            eprintln!("stopping every node");
            stopping = Some(Instant::now());
            for c in running.iter().filter_map(|r| r.child.as_ref()) {
                signal(c, libc::SIGTERM);
            }
        }
        if let Some(t) = stopping {
            if t.elapsed() > Duration::from_secs(5) {
                for r in running.iter_mut() {
                    if let Some(c) = r.child.as_mut() {
                        eprintln!("{} did not stop: killed", r.spec.name);
                        let _ = c.kill();
                    }
                }
            }
        }
        for r in running.iter_mut() {
            if let Some(at) = r.restart_at {
                if stopping.is_none() && Instant::now() >= at {
                    // The dead process's ports still hold their places in the services.
                    let cleaned = crate::bus::clean_up_dead_nodes();
                    tracing::info!(node = %r.spec.name, cleaned, "restarting");
                    r.restart_at = None;
                    match spawn(r) {
                        Ok(()) => {
                            r.restarts += 1;
                            status.restarts.insert(r.spec.name.clone(), r.restarts);
                            write_status(&status);
                        }
                        Err(e) => cannot_start(r, e, &mut failed),
                    }
                }
                continue;
            }
            let Some(c) = r.child.as_mut() else { continue };
            let Ok(Some(exit)) = c.try_wait() else { continue };
            let pid = c.id();
            r.child = None;
            if exit.success() || stopping.is_some() {
                r.done = Some(exit);
                continue;
            }
            eprintln!("{} (pid {pid}) died: {exit}", r.spec.name);
            status.last_death.insert(r.spec.name.clone(), exit.to_string());
            if r.spec.is_replay_source {
                failed.push(format!("{}: {exit}", r.spec.name));
                r.done = Some(exit);
                stop.request();
                continue;
            }
            // At once the first time; a node that keeps dying young is paused longer each time.
            r.pause = if r.started.elapsed() < Duration::from_secs(2) {
                (r.pause * 2).clamp(Duration::from_millis(100), Duration::from_secs(5))
            } else {
                Duration::ZERO
            };
            r.restart_at = Some(Instant::now() + r.pause);
        }
        if running.iter().all(|r| r.child.is_none() && r.restart_at.is_none()) {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    // What nodes killed or dead left in shared memory goes with them.
    let cleaned = crate::bus::clean_up_dead_nodes();
    if cleaned > 0 {
        tracing::info!(cleaned, "dead nodes' shared memory cleaned up");
    }
    let seconds = begun.elapsed().as_secs_f64();
    let cpu = cpu_seconds_with_children() - cpu_before;
    let mut summary = RunSummary { seconds, cpu_share_of_one_core: cpu / seconds.max(1e-9), failed, ..Default::default() };
    for r in &running {
        summary.restarts.push((r.spec.name.clone(), r.restarts));
        if let Some(s) = r.done.filter(|s| !s.success()) {
            if stopping.is_none() {
                summary.failed.push(format!("{}: {s}", r.spec.name));
            }
        }
        for p in &r.reports {
            if let Some(v) = std::fs::read_to_string(p).ok().and_then(|t| serde_json::from_str(&t).ok()) {
                summary.reports.push((r.spec.name.clone(), v));
            }
        }
    }
    Ok(summary)
}

/// `edge.toml`: what the live graph runs on.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EdgeConfig {
    /// calibration.toml, relative to the config file.
    pub calibration: Option<PathBuf>,
    pub devices: Option<DevicesConfig>,
    #[serde(default)]
    pub igtl: IgtlConfig,
    pub serial: Option<SerialConfig>,
    pub record: Option<RecordConfig>,
    /// `[record]`'s rotation and free-disk limits, kept apart from its folder so that
    /// `run --record DIR` (a new `record`) keeps them.
    #[serde(skip)]
    pub record_limits: RecorderLimits,
    pub refine: Option<RefineConfig>,
}

/// The V4L2 devices, by path or by stable id (/dev/v4l/by-id/...).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DevicesConfig {
    pub cam_left: PathBuf,
    pub cam_right: PathBuf,
    pub us: PathBuf,
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IgtlConfig {
    /// false: no OpenIGTLink server.
    #[serde(default = "yes")]
    pub enabled: bool,
    /// Loopback unless the stream is meant for other machines.
    #[serde(default = "loopback")]
    pub bind: std::net::IpAddr,
    #[serde(default = "igtl_port")]
    pub port: u16,
    /// Take no frames until this many clients are connected (for a replay into a viewer).
    #[serde(default)]
    pub wait_clients: usize,
}

fn yes() -> bool {
    true
}
fn loopback() -> std::net::IpAddr {
    std::net::Ipv4Addr::LOCALHOST.into()
}
fn igtl_port() -> u16 {
    sonotrack_shared::igtl::DEFAULT_PORT
}

impl Default for IgtlConfig {
    fn default() -> Self {
        IgtlConfig { enabled: true, bind: loopback(), port: igtl_port(), wait_clients: 0 }
    }
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SerialConfig {
    pub port: PathBuf,
    #[serde(default = "baud")]
    pub baud: u32,
}

fn baud() -> u32 {
    115_200
}

/// The learned refinement in the graph: the refine node, and the links sending its poses.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RefineConfig {
    /// Folder of the models (us_encoder.<precision>.onnx, ...), relative to the config file.
    pub models: PathBuf,
    #[serde(default = "f32_precision")]
    pub precision: String,
    /// The scanner's nominal US frame rate (sets the lag).
    #[serde(default = "us_fps")]
    pub us_fps: f64,
}

fn f32_precision() -> String {
    "f32".into()
}
fn us_fps() -> f64 {
    30.0
}

impl Default for RefineConfig {
    fn default() -> Self {
        RefineConfig { models: PathBuf::from("models"), precision: f32_precision(), us_fps: us_fps() }
    }
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(from = "RecordSection")]
pub struct RecordConfig {
    /// Folder for session-NNN.mcap, relative to the config file.
    pub dir: PathBuf,
}

/// `[record]` as written: the folder and the recorder's limits ([`RecorderLimits`]; absent
/// keys take its defaults), which [`EdgeConfig::load`] puts in `record_limits`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RecordSection {
    dir: PathBuf,
    max_file_bytes: Option<u64>,
    max_file_seconds: Option<f64>,
    min_free_bytes: Option<u64>,
}

impl From<RecordSection> for RecordConfig {
    fn from(s: RecordSection) -> Self {
        RecordConfig { dir: s.dir }
    }
}

impl RecordSection {
    fn limits(&self) -> RecorderLimits {
        let d = RecorderLimits::default();
        RecorderLimits {
            max_file_bytes: self.max_file_bytes.unwrap_or(d.max_file_bytes),
            max_file_seconds: self.max_file_seconds.unwrap_or(d.max_file_seconds),
            min_free_bytes: self.min_free_bytes.unwrap_or(d.min_free_bytes),
        }
    }
}

/// The `[record]` section alone (every other key is [`EdgeConfig`]'s to check).
#[derive(Deserialize)]
struct RecordOnly {
    record: Option<RecordSection>,
}

impl EdgeConfig {
    /// Reads `edge.toml`; relative paths in it are taken from the file's folder.
    pub fn load(path: &Path) -> Result<EdgeConfig, NodeError> {
        let text = std::fs::read_to_string(path).map_err(|e| NodeError::Setup(format!("{}: {e}", path.display())))?;
        let mut c: EdgeConfig = toml::from_str(&text).map_err(|e| NodeError::Setup(format!("{}: {e}", path.display())))?;
        let base = path.parent().unwrap_or(Path::new("."));
        let rebase = |p: &mut PathBuf| {
            if p.is_relative() {
                *p = base.join(&*p)
            }
        };
        if let Some(p) = c.calibration.as_mut() {
            rebase(p)
        }
        if let Some(r) = c.record.as_mut() {
            rebase(&mut r.dir)
        }
        // Parsed once more for the limits, which `RecordConfig` does not hold.
        let section = toml::from_str::<RecordOnly>(&text).map_err(|e| NodeError::Setup(format!("{}: {e}", path.display())))?.record;
        c.record_limits = section
            .map_or_else(RecorderLimits::default, |s| s.limits())
            .validated()
            .map_err(|e| NodeError::Setup(format!("{}: [record] {e}", path.display())))?;
        if let Some(r) = c.refine.as_mut() {
            rebase(&mut r.models);
            if !["f32", "int8"].contains(&r.precision.as_str()) {
                return Err(NodeError::Setup(format!(
                    "{}: [refine] precision {:?}: expected \"f32\" or \"int8\"",
                    path.display(),
                    r.precision
                )));
            }
            if !(r.us_fps > 0.0 && r.us_fps <= 1000.0) {
                return Err(NodeError::Setup(format!(
                    "{}: [refine] us_fps {}: expected a frame rate above 0 and at most 1000",
                    path.display(),
                    r.us_fps
                )));
            }
        }
        Ok(c)
    }
}

/// The source a graph runs on.
pub enum Source<'a> {
    Replay { session: &'a Path, speed: &'a str },
    Devices(&'a DevicesConfig),
}

/// The node graph: recorder (when recording), fuser, links, refine (with the refinement), one
/// tracker per camera, then the source (a replay waits until every stream's readers are subscribed).
pub fn graph(source: Source, calibration: &Path, config: &EdgeConfig) -> Vec<NodeSpec> {
    let os = |v: &[&str]| v.iter().map(OsString::from).collect::<Vec<_>>();
    let cal = calibration.as_os_str().to_owned();
    let mut nodes = Vec::new();
    let mut subscriptions = 0;
    if let Some(r) = &config.record {
        let mut args = os(&["recorder", "--calibration"]);
        args.extend([cal.clone(), "--dir".into(), r.dir.as_os_str().to_owned()]);
        let l = &config.record_limits;
        args.extend(os(&[
            "--max-file-bytes",
            &l.max_file_bytes.to_string(),
            "--max-file-seconds",
            &l.max_file_seconds.to_string(),
            "--min-free-bytes",
            &l.min_free_bytes.to_string(),
        ]));
        nodes.push(NodeSpec { name: "recorder".into(), args, is_replay_source: false, reports_restarts: false });
        // Both cameras' MJPEG and the US frames.
        subscriptions += 3;
    }
    let mut args = os(&["fuser", "--calibration"]);
    args.push(cal.clone());
    nodes.push(NodeSpec { name: "fuser".into(), args, is_replay_source: false, reports_restarts: false });
    subscriptions += 1;
    let mut args = os(&["links", "--calibration"]);
    args.push(cal.clone());
    if config.igtl.enabled {
        let c = &config.igtl;
        args.extend(os(&[
            "--igtl-bind",
            &c.bind.to_string(),
            "--igtl-port",
            &c.port.to_string(),
            "--igtl-wait-clients",
            &c.wait_clients.to_string(),
        ]));
    } else {
        args.push("--no-igtl".into());
    }
    if let Some(s) = &config.serial {
        args.extend(["--serial".into(), s.port.as_os_str().to_owned(), "--baud".into(), s.baud.to_string().into()]);
    }
    if config.refine.is_some() {
        args.push("--refined".into());
    }
    nodes.push(NodeSpec { name: "links".into(), args, is_replay_source: false, reports_restarts: true });
    subscriptions += 1;
    if let Some(r) = &config.refine {
        let mut args = os(&["refine", "--calibration"]);
        args.extend([cal.clone(), "--models".into(), r.models.as_os_str().to_owned()]);
        args.extend(os(&["--precision", &r.precision, "--us-fps", &r.us_fps.to_string()]));
        nodes.push(NodeSpec { name: "refine".into(), args, is_replay_source: false, reports_restarts: false });
        // The US frames.
        subscriptions += 1;
    }
    for cam in ["left", "right"] {
        let mut args = os(&["tracker", "--camera", cam, "--calibration"]);
        args.push(cal.clone());
        nodes.push(NodeSpec { name: format!("tracker-{cam}"), args, is_replay_source: false, reports_restarts: false });
        subscriptions += 1;
    }
    match source {
        Source::Replay { session, speed } => {
            let mut args = os(&["replay"]);
            args.push(session.as_os_str().to_owned());
            args.extend(os(&["--speed", speed, "--wait-subscribers", &subscriptions.to_string()]));
            nodes.push(NodeSpec { name: "replay".into(), args, is_replay_source: true, reports_restarts: false });
        }
        Source::Devices(d) => {
            for (name, device) in [("cam_left", &d.cam_left), ("cam_right", &d.cam_right), ("us", &d.us)] {
                let mut args = os(&["capture", "--stream", name, "--device"]);
                args.extend([device.as_os_str().to_owned(), "--calibration".into(), cal.clone()]);
                nodes.push(NodeSpec { name: format!("capture-{name}"), args, is_replay_source: false, reports_restarts: false });
            }
        }
    }
    nodes
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_graph_status_round_trips_and_bad_files_are_named() {
        let dir = std::env::temp_dir().join(format!("sonotrack-graph-status-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(GRAPH_STATUS_FILE);
        let mut status = GraphStatus::default();
        status.restarts.insert("tracker-left".into(), 2);
        status.last_death.insert("tracker-left".into(), "signal: 9 (SIGKILL)".into());
        status.write(&path).unwrap();
        assert_eq!(GraphStatus::read(&path).unwrap(), status);
        let mut seen = BTreeMap::from([("tracker-left".to_string(), 1)]);
        assert_eq!(status.new_restarts(&mut seen), vec![("tracker-left".into(), 2, "signal: 9 (SIGKILL)".into())]);
        assert!(status.new_restarts(&mut seen).is_empty(), "each restart once");

        let whole = std::fs::read(&path).unwrap();
        let bad: [(&str, &[u8]); 4] = [
            ("garbage", b"\x89PNG\r\n\x1a\n not json"),
            ("truncated", &whole[..whole.len() / 2]),
            ("a count that is no count", br#"{"restarts": {"tracker-left": "two"}, "last_death": {}}"#),
            ("a negative count", br#"{"restarts": {"tracker-left": -1}, "last_death": {}}"#),
        ];
        for (what, bytes) in bad {
            std::fs::write(&path, bytes).unwrap();
            let e = GraphStatus::read(&path).unwrap_err();
            assert!(matches!(e, GraphStatusError::NotAGraphStatus { .. }), "{what}: {e:?}");
            let text = e.to_string();
            assert!(text.contains(&path.display().to_string()) && text.contains("not a graph status"), "{what}: {text}");
        }
        let missing = dir.join("none.json");
        let e = GraphStatus::read(&missing).unwrap_err();
        assert!(matches!(e, GraphStatusError::Unreadable { .. }) && e.to_string().contains("none.json"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn the_packaged_edge_toml_loads_and_runs_the_whole_graph_on_the_udev_names() {
        // What the Debian package installs as /etc/sonotrack/edge.toml; cargo runs tests in edge/.
        let path = Path::new("../packaging/edge/edge.toml");
        let c = EdgeConfig::load(path).unwrap();
        assert_eq!(c.calibration.as_deref(), Some(Path::new("/etc/sonotrack/calibration.toml")));
        let d = c.devices.as_ref().unwrap();
        assert!([&d.cam_left, &d.cam_right, &d.us].iter().all(|p| p.starts_with("/dev/sonotrack")), "{d:?}");
        assert_eq!(c.record.as_ref().unwrap().dir, Path::new("/var/lib/sonotrack/recordings"));
        assert_eq!(c.record_limits, RecorderLimits::default(), "the documented limits are the defaults");
        assert!(c.igtl.enabled);
        let nodes = graph(Source::Devices(d), c.calibration.as_deref().unwrap(), &c);
        assert_eq!(nodes.len(), 8, "recorder, fuser, links, two trackers, three captures");
        // Its commented-out sections are valid too once a user turns them on.
        let text = std::fs::read_to_string(path).unwrap();
        // A section turned off is a "# [name]" line and its "# key = value" lines up to a blank line.
        let mut off = false;
        let all_on: String = text
            .lines()
            .map(|l| {
                off = l.starts_with("# [") || (off && !l.is_empty());
                if off {
                    &l[2..]
                } else {
                    l
                }
            })
            .collect::<Vec<_>>()
            .join("\n");
        let dir = std::env::temp_dir().join(format!("sonotrack-packaged-toml-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("edge.toml"), all_on).unwrap();
        let c = EdgeConfig::load(&dir.join("edge.toml")).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(c.serial.is_some() && c.refine.is_some());
    }

    #[test]
    fn edge_toml_paths_are_relative_to_the_file_and_unknown_keys_are_refused() {
        let dir = std::env::temp_dir().join(format!("sonotrack-edge-toml-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("edge.toml");
        std::fs::write(
            &path,
            "calibration = \"cal.toml\"\n[devices]\ncam_left = \"/dev/v4l/by-id/a\"\ncam_right = \"/dev/video2\"\nus = \"/dev/video4\"\n[record]\ndir = \"rec\"\n",
        )
        .unwrap();
        let c = EdgeConfig::load(&path).unwrap();
        assert_eq!(c.calibration.as_deref(), Some(dir.join("cal.toml").as_path()));
        assert_eq!(c.record.as_ref().unwrap().dir, dir.join("rec"));
        assert_eq!(c.igtl, IgtlConfig::default());
        let nodes = graph(Source::Devices(c.devices.as_ref().unwrap()), &dir.join("cal.toml"), &c);
        let names: Vec<&str> = nodes.iter().map(|n| n.name.as_str()).collect();
        assert_eq!(
            names,
            ["recorder", "fuser", "links", "tracker-left", "tracker-right", "capture-cam_left", "capture-cam_right", "capture-us"]
        );
        assert_eq!(c.record_limits, RecorderLimits::default());
        // The recorder's limits: passed to its node, kept when --record replaces the folder,
        // a limit that cannot work or a misspelt one refused by name.
        std::fs::write(&path, "[record]\ndir = \"rec\"\nmax_file_bytes = 4194304\nmax_file_seconds = 30\nmin_free_bytes = 0\n").unwrap();
        let mut c = EdgeConfig::load(&path).unwrap();
        assert_eq!(c.record_limits, RecorderLimits { max_file_bytes: 4 << 20, max_file_seconds: 30.0, min_free_bytes: 0 });
        c.record = Some(RecordConfig { dir: "elsewhere".into() });
        let nodes = graph(Source::Replay { session: Path::new("s.mcap"), speed: "1.0" }, Path::new("s.mcap"), &c);
        let recorder: Vec<String> = nodes[0].args.iter().map(|a| a.to_string_lossy().into_owned()).collect();
        assert!(
            recorder.ends_with(
                &["--dir", "elsewhere", "--max-file-bytes", "4194304", "--max-file-seconds", "30", "--min-free-bytes", "0"]
                    .map(String::from)
            ),
            "{recorder:?}"
        );
        for (bad, field) in [("max_file_bytes = 1000", "max_file_bytes"), ("max_file_secs = 30", "max_file_secs")] {
            std::fs::write(&path, format!("[record]\ndir = \"rec\"\n{bad}\n")).unwrap();
            let e = EdgeConfig::load(&path).unwrap_err().to_string();
            assert!(e.contains("edge.toml") && e.contains(field), "{e}");
        }
        std::fs::write(&path, "[igtl]\nprot = 1\n").unwrap();
        let e = EdgeConfig::load(&path).unwrap_err().to_string();
        assert!(e.contains("edge.toml") && e.contains("prot"), "{e}");
        // The refinement: its node in the graph, the links sending its poses.
        std::fs::write(&path, "[refine]\nmodels = \"m\"\nprecision = \"int8\"\n").unwrap();
        let c = EdgeConfig::load(&path).unwrap();
        assert_eq!(c.refine.as_ref().unwrap().models, dir.join("m"));
        let nodes = graph(Source::Replay { session: Path::new("s.mcap"), speed: "1.0" }, Path::new("s.mcap"), &c);
        let args = |name: &str| -> Vec<String> {
            nodes.iter().find(|n| n.name == name).unwrap().args.iter().map(|a| a.to_string_lossy().into_owned()).collect()
        };
        assert!(args("links").contains(&"--refined".to_string()));
        let m = dir.join("m").display().to_string();
        assert_eq!(args("refine"), ["refine", "--calibration", "s.mcap", "--models", m.as_str(), "--precision", "int8", "--us-fps", "30"]);
        // Fuser 1, links 1, refine 1, trackers 2.
        assert!(args("replay").ends_with(&["--wait-subscribers".to_string(), "5".to_string()]));
        std::fs::write(&path, "[refine]\nmodels = \"m\"\nprecision = \"f16\"\n").unwrap();
        let e = EdgeConfig::load(&path).unwrap_err().to_string();
        assert!(e.contains("edge.toml") && e.contains("precision") && e.contains("f16"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_replay_waits_for_every_reader() {
        let c = EdgeConfig { record: Some(RecordConfig { dir: "r".into() }), ..Default::default() };
        let nodes = graph(Source::Replay { session: Path::new("s.mcap"), speed: "1.0" }, Path::new("s.mcap"), &c);
        let replay = nodes.last().unwrap();
        assert!(replay.is_replay_source);
        let args: Vec<String> = replay.args.iter().map(|a| a.to_string_lossy().into_owned()).collect();
        // Recorder 3, fuser 1, links 1, trackers 2.
        assert_eq!(args, ["replay", "s.mcap", "--speed", "1.0", "--wait-subscribers", "7"]);
    }
}
