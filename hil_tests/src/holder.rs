//! A holder calibrated the way a clinic calibrates it: once, from its own calibration
//! recordings (a board sweep for intrinsics and hand-eye, a bead scan for image to probe, a
//! motion scan for latency), by the calibration toolkit run as a user runs it. Its result is
//! the `calibration.toml` every later scan with that holder carries.

use std::path::{Path, PathBuf};
use std::process::Command;

use indicatif::ProgressBar;
use sonotrack_shared::calibration::Calibration;

use crate::motion::Pattern;
use crate::realism::Realism;
use crate::schedule::SimConfig;
use crate::session::{simulate, SimError};

/// How wrong the holder's design latency offsets are in its motion scan (left, right, US,
/// tracker; ms): what the temporal calibration must find.
pub const LATENCY_ERROR_MS: [f64; 4] = [0.0, 12.5, -23.0, 31.0];

/// The three recordings of one holder.
#[derive(Clone, Debug)]
pub struct HolderPlan {
    pub holder_seed: u64,
    /// Seed of the board sweep; the bead scan and the motion scan take the next two.
    pub seed: u64,
    /// Lengths of the board sweep, the bead scan and the motion scan, s.
    pub board_s: f64,
    pub target_s: f64,
    pub motion_s: f64,
    pub realism: Realism,
}

impl HolderPlan {
    /// The recordings the calibration bench measures the toolkit on (42 s, 36 s, 30 s).
    pub fn clinic(holder_seed: u64, realism: Realism) -> Self {
        HolderPlan {
            holder_seed,
            seed: holder_seed.wrapping_mul(1000).wrapping_add(17),
            board_s: 42.0,
            target_s: 36.0,
            motion_s: 30.0,
            realism,
        }
    }

    /// The three sessions' configurations: board sweep, bead scan, motion scan. The sweeps run
    /// the cameras at 15 fps, as the toolkit's users do (still poses need no more).
    pub fn configs(&self) -> [(&'static str, SimConfig); 3] {
        let seed = self.seed;
        let mut board = SimConfig::new(Pattern::BoardSweep, seed, self.board_s);
        board.cam_fps = 15.0;
        let mut target = SimConfig::new(Pattern::TargetScan, seed + 1, self.target_s);
        target.cam_fps = 15.0;
        target.samples = 1;
        let mut motion = SimConfig::new(Pattern::Backforth, seed + 2, self.motion_s);
        motion.latency_error_ms = LATENCY_ERROR_MS;
        [("board_sweep", board), ("target_scan", target), ("motion", motion)].map(|(n, c)| {
            let mut c = c.with_realism(self.realism.clone());
            c.holder_seed = Some(self.holder_seed);
            (n, c)
        })
    }
}

#[derive(Debug, thiserror::Error)]
pub enum HolderError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("{bin} {args}: {output}")]
    Calib { bin: String, args: String, output: String },
    #[error("{0}")]
    Calibration(String),
}

fn run(bin: &Path, args: &[&str]) -> Result<String, HolderError> {
    let out = Command::new(bin).args(args).output().map_err(|source| HolderError::Io { path: bin.display().to_string(), source })?;
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    if !out.status.success() {
        return Err(HolderError::Calib { bin: bin.display().to_string(), args: args.join(" "), output: text });
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Records the holder's three calibration sessions into `dir` (kept where they exist, unless
/// `force`) and runs the four calibration commands of `calib_bin` in order, each from the last
/// one's file. Returns the final calibration, also written as `dir/calibration.toml`; what the
/// commands printed goes to `dir/calibration.log`.
pub fn calibrate_holder(
    plan: &HolderPlan,
    dir: &Path,
    calib_bin: &Path,
    force: bool,
    progress: Option<&ProgressBar>,
) -> Result<Calibration, HolderError> {
    let io = |path: &Path| {
        let path = path.display().to_string();
        move |source| HolderError::Io { path, source }
    };
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    // What the folder holds is one holder's: a folder of another holder (or other recordings)
    // is refused rather than silently reused.
    let stamp = dir.join("holder.toml");
    let mine = format!("holder_seed = {}\nseed = {}\nsources = {:?}\n", plan.holder_seed, plan.seed, plan.realism.sources());
    match std::fs::read_to_string(&stamp) {
        Ok(theirs) if theirs != mine && !force => {
            return Err(HolderError::Calibration(format!(
                "{}: the folder holds another holder's recordings ({}); expected {}: use another --out-dir or --force",
                dir.display(),
                theirs.trim().replace('\n', ", "),
                mine.trim().replace('\n', ", ")
            )))
        }
        Ok(_) => {}
        Err(_) if !force && (dir.join("calibration.toml").exists() || dir.join("board_sweep.mcap").exists()) => {
            return Err(HolderError::Calibration(format!(
                "{}: holds recordings of an unnamed holder (no holder.toml): use another --out-dir or --force",
                dir.display()
            )))
        }
        Err(_) => std::fs::write(&stamp, &mine).map_err(io(&stamp))?,
    }
    if force {
        std::fs::write(&stamp, &mine).map_err(io(&stamp))?;
    }
    let done = dir.join("calibration.toml");
    if done.exists() && !force {
        return Calibration::load(&done).map_err(|e| HolderError::Calibration(e.to_string()));
    }
    let mut paths: Vec<PathBuf> = Vec::new();
    for (name, cfg) in plan.configs() {
        let path = dir.join(format!("{name}.mcap"));
        if force || !path.exists() {
            let tmp = path.with_extension("mcap.partial");
            simulate(&cfg, &tmp, progress)?;
            std::fs::rename(&tmp, &path).map_err(io(&path))?;
        }
        paths.push(path);
    }
    let s = |p: &Path| p.to_string_lossy().into_owned();
    let f = |n: &str| s(&dir.join(n));
    let out = f("out");
    let (board, target, motion) = (s(&paths[0]), s(&paths[1]), s(&paths[2]));
    let mut log = String::new();
    log += &run(calib_bin, &["intrinsics", "--session", &board, "--write", &f("1_intrinsics.toml"), "--out-dir", &out])?;
    log += &run(
        calib_bin,
        &["hand-eye", "--session", &board, "--calibration", &f("1_intrinsics.toml"), "--write", &f("2_hand_eye.toml"), "--out-dir", &out],
    )?;
    log += &run(
        calib_bin,
        &["image-to-probe", "--session", &target, "--calibration", &f("2_hand_eye.toml"), "--write", &f("3_image.toml"), "--out-dir", &out],
    )?;
    log += &run(
        calib_bin,
        &["temporal", "--session", &motion, "--calibration", &f("3_image.toml"), "--write", &f("4_temporal.toml"), "--out-dir", &out],
    )?;
    std::fs::write(dir.join("calibration.log"), &log).map_err(io(&dir.join("calibration.log")))?;
    std::fs::copy(dir.join("4_temporal.toml"), &done).map_err(io(&done))?;
    Calibration::load(&done).map_err(|e| HolderError::Calibration(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_of_another_holder_is_refused_not_reused() {
        let dir = std::env::temp_dir().join(format!("sonotrack-holder-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let plan = |seed| HolderPlan::clinic(seed, Realism::ideal());
        // No calibration tool is needed to refuse: nothing is recorded or run.
        let bin = Path::new("/nonexistent/sonotrack-calib");
        std::fs::write(dir.join("calibration.toml"), "").unwrap();
        let e = calibrate_holder(&plan(71), &dir, bin, false, None).unwrap_err().to_string();
        assert!(e.contains("unnamed holder"), "{e}");
        std::fs::remove_file(dir.join("calibration.toml")).unwrap();
        std::fs::write(dir.join("holder.toml"), "holder_seed = 71\nseed = 71017\nsources = []\n").unwrap();
        let e = calibrate_holder(&plan(72), &dir, bin, false, None).unwrap_err().to_string();
        assert!(e.contains("holder_seed = 71") && e.contains("expected holder_seed = 72"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
