//! Accuracy and speed benchmarks over benchmark sets: the camera branch (`bench-tracking`) and
//! the learned refinement (`bench-refine`, tract against onnxruntime on the same inputs).

use std::path::Path;

use indicatif::{ProgressBar, ProgressStyle};
use sonotrack_edge::bench::{covariance_coverage, model_sigma_for_95, score_session, PoseError, SessionScore, METHODS};
use sonotrack_edge::refine::dataset::read_npy_f32;
use sonotrack_edge::refine::model::{Precision, RefineModel};
use sonotrack_shared::bench::BenchSet;
use sonotrack_shared::session::Session;
use sonotrack_shared::stats::median;

use crate::DetectorKind;

/// Median time (ms) of tract on the stored input vectors of one precision: the per-frame graphs
/// (encoder and frame context), the window model.
pub(crate) fn tract_timing(model: &mut RefineModel, vectors: &Path, repeat: usize) -> Result<(f64, f64), String> {
    let load = |n: &str| read_npy_f32(&vectors.join(format!("{n}.npy"))).map(|(_, v)| v);
    let us = load("us_encoder.us")?;
    let tokens3 = load("us_frame.tokens")?;
    let features = load("refine_window.us_features")?;
    let cam = |n: &str| -> Result<[f32; 96], String> {
        load(&format!("refine_window.{n}"))?.try_into().map_err(|_| format!("{n}: not [1, 16, 6]"))
    };
    let inputs = sonotrack_edge::refine::inputs::WindowInputs {
        cam_left: cam("cam_left")?,
        cam_right: cam("cam_right")?,
        cam_global: cam("cam_global")?,
    };
    let time = |f: &mut dyn FnMut() -> Result<(), String>| -> Result<f64, String> {
        for _ in 0..20 {
            f()?;
        }
        let mut t = Vec::with_capacity(repeat);
        for _ in 0..repeat {
            let begun = std::time::Instant::now();
            f()?;
            t.push(begun.elapsed().as_secs_f64() * 1e3);
        }
        Ok(median(&t))
    };
    let enc = time(&mut || model.encode(&us).map(|_| ()).map_err(|e| e.to_string()))?;
    let frame = time(&mut || model.frame_features(&tokens3).map(|_| ()).map_err(|e| e.to_string()))?;
    let win = time(&mut || model.window(&features, &inputs).map(|_| ()).map_err(|e| e.to_string()))?;
    Ok((enc + frame, win))
}

/// onnxruntime's median time (ms) on the same files and inputs, through its Python API.
pub(crate) fn ort_timing(models: &Path, precision: Precision, repeat: usize) -> Result<(f64, f64), String> {
    // The script ships beside the models in the checkout (`models/` and `hil_tests/` are siblings),
    // so a binary installed anywhere times the models it is given.
    let tool = "hil_tests/tools/onnxruntime_run.py";
    let script = models.join("..").join(tool);
    if !script.exists() {
        return Err(format!("onnxruntime timing needs {}: give --models from a sonotrack checkout", script.display()));
    }
    let vectors = models.join("testdata");
    let [enc, frame, win] = sonotrack_edge::refine::model::model_files(models, precision);
    let run = |model: &Path, inputs: &[&str], prefix: &str| -> Result<f64, String> {
        let mut cmd = std::process::Command::new("python3");
        cmd.arg(&script).arg("time").arg(model).arg(repeat.to_string());
        for i in inputs {
            cmd.arg(format!("{i}={}", vectors.join(format!("{prefix}.{i}.npy")).display()));
        }
        let out = cmd.output().map_err(|e| format!("python3: {e}"))?;
        if !out.status.success() {
            return Err(format!("onnxruntime on {}: {}", model.display(), String::from_utf8_lossy(&out.stderr).trim()));
        }
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).map_err(|e| format!("onnxruntime timing output: {e}"))?;
        v["median_ms"].as_f64().ok_or_else(|| "onnxruntime timing output without median_ms".to_string())
    };
    Ok((
        run(&enc, &["us"], "us_encoder")? + run(&frame, &["tokens"], "us_frame")?,
        run(&win, &["us_features", "cam_left", "cam_right", "cam_global"], "refine_window")?,
    ))
}

pub(crate) fn bench_refine(
    set_path: &Path,
    dir: Option<&Path>,
    models: &Path,
    limit: Option<usize>,
    repeat: usize,
    kind: DetectorKind,
) -> Result<bool, String> {
    use sonotrack_edge::bench::{score_refinement, RefineScore, REFINE_METHODS};
    let precisions = [Precision::F32, Precision::Int8];
    let mut loaded = Vec::new();
    for p in precisions {
        loaded.push(RefineModel::load(models, p).map_err(|e| e.to_string())?);
    }
    let (set, scores): (BenchSet, Vec<Vec<RefineScore>>) = for_each_bench_session(set_path, dir, limit, |_, session, cal| {
        let mut refs: Vec<&mut RefineModel> = loaded.iter_mut().collect();
        score_refinement(session, cal, kind.choice(), &mut refs).map_err(|e| e.to_string())
    })?;
    let n = scores.len() as f64;
    println!(
        "benchmark set {} ({} sessions, {} s each), models {}, image-centre pose against ground truth (means over sessions; every US frame with a Dual-Cam pose)",
        set.name,
        scores.len(),
        set.duration_s,
        models.display()
    );
    println!(
        "{:<26} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} | {:>6} {:>6} {:>6} {:>6} {:>6}",
        "method", "x mm", "y mm", "z mm", "roll", "pitch", "yaw", "FDR%", "ADR%", "MD", "AD", "HD"
    );
    let mut ad = vec![[0.0; 4]; precisions.len()];
    for (pi, p) in precisions.iter().enumerate() {
        for (k, method) in REFINE_METHODS.iter().enumerate() {
            if k == 0 && pi > 0 {
                continue;
            }
            let mean = |f: &dyn Fn(&sonotrack_shared::metrics::TrajectoryMetrics) -> f64| {
                scores.iter().map(|s| f(&s[pi].metrics[k])).sum::<f64>() / n
            };
            ad[pi][k] = mean(&|m| m.ad_mm);
            let label = if k == 0 { method.to_string() } else { format!("{method} {}", p.name()) };
            println!(
                "{:<26} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} | {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3}",
                label,
                mean(&|m| m.mae[0]),
                mean(&|m| m.mae[1]),
                mean(&|m| m.mae[2]),
                mean(&|m| m.mae[3]),
                mean(&|m| m.mae[4]),
                mean(&|m| m.mae[5]),
                mean(&|m| m.fdr_percent),
                mean(&|m| m.adr_percent),
                mean(&|m| m.md_mm),
                ad[pi][k],
                mean(&|m| m.hd_traj_mm)
            );
        }
    }
    ad[1][0] = ad[0][0];
    for (pi, p) in precisions.iter().enumerate() {
        let mean = |f: &dyn Fn(&RefineScore) -> f64| scores.iter().map(|s| f(&s[pi])).sum::<f64>() / n;
        let (d, r) = (mean(&|s| s.ad_first_true[0]), mean(&|s| s.ad_first_true[1]));
        println!(
            "{:<5} AD with each trajectory's first frame at its truth (the metrics align to it, so its error weighs on every later frame): Dual-Cam {d:.3}, US + Dual-Cam {r:.3} ({:.3}x)",
            p.name(),
            r / d
        );
    }
    for (pi, p) in precisions.iter().enumerate() {
        let mean = |f: &dyn Fn(&RefineScore) -> f64| scores.iter().map(|s| f(&s[pi])).sum::<f64>() / n;
        let (dt, rt) = (mean(&|s| s.per_frame_mm[0]), mean(&|s| s.per_frame_mm[1]));
        let (dr, rr) = (mean(&|s| s.per_frame_deg[0]), mean(&|s| s.per_frame_deg[1]));
        println!(
            "{:<5} per-frame image-centre error on the refined frames, not aligned: Dual-Cam {dt:.4} mm {dr:.4} deg, US + Dual-Cam {rt:.4} mm ({:.3}x) {rr:.4} deg ({:.3}x)",
            p.name(),
            rt / dt,
            rr / dr
        );
    }
    let refined: usize = scores.iter().map(|s| s[0].refined).sum();
    let passed: usize = scores.iter().map(|s| s[0].passed_through).sum();
    let filled: usize = scores.iter().map(|s| s[0].motions_filled).sum();
    println!("US frames refined {refined}, passed through with the camera pose {passed}; frame-to-frame motions no window gave (Dual-Cam motion in the local rows) {filled}");
    let vectors = models.join("testdata");
    let mut per_frame = Vec::new();
    for (pi, p) in precisions.iter().enumerate() {
        let m = &mut loaded[pi];
        let (te, tw) = tract_timing(m, &vectors, repeat)?;
        let run_enc = median(&scores.iter().map(|s| s[pi].frame_ms).collect::<Vec<_>>());
        let run_win = median(&scores.iter().map(|s| s[pi].window_ms).collect::<Vec<_>>());
        let ort = ort_timing(models, *p, repeat);
        let size_mb = m.size_bytes as f64 / 1e6;
        match ort {
            Ok((oe, ow)) => println!(
                "{:<5} model {size_mb:.2} MB; per frame, tract one thread: frame graphs {te:.3} + window {tw:.3} = {:.3} ms (in the set's runs {:.3} ms); onnxruntime one thread {oe:.3} + {ow:.3} = {:.3} ms; tract/onnxruntime {:.2}x",
                p.name(),
                te + tw,
                run_enc + run_win,
                oe + ow,
                (te + tw) / (oe + ow)
            ),
            Err(e) => println!("{:<5} model {size_mb:.2} MB; per frame, tract one thread: frame graphs {te:.3} + window {tw:.3} = {:.3} ms; onnxruntime: {e}", p.name(), te + tw),
        }
        per_frame.push(te + tw);
    }
    let goal = |ok: bool| if ok { "met" } else { "NOT met" };
    let r32 = ad[0][3] / ad[0][0];
    let r8 = ad[1][3] / ad[0][0];
    let d8 = ad[1][3] / ad[0][3] - 1.0;
    println!(
        "goal US + Dual-Cam AD <= 0.80x Dual-Cam (global): f32 {r32:.3}x ({}), int8 {r8:.3}x ({})",
        goal(r32 <= 0.80),
        goal(r8 <= 0.80)
    );
    println!("goal int8 AD within 5 % of f32: {:+.1} % ({})", d8 * 100.0, goal(d8.abs() <= 0.05));
    println!("goal default (f32) model <= 3 ms per frame with tract on one core: {:.3} ms ({})", per_frame[0], goal(per_frame[0] <= 3.0));
    Ok(true)
}

/// Opens each session of a benchmark set in turn (the first `limit`) with a progress bar, and
/// gives it and its calibration to `score`; a session not generated yet says how to make it.
pub(crate) fn for_each_bench_session<T>(
    set_path: &Path,
    dir: Option<&Path>,
    limit: Option<usize>,
    mut score: impl FnMut(&sonotrack_shared::bench::BenchSession, &Session, &sonotrack_shared::calibration::Calibration) -> Result<T, String>,
) -> Result<(BenchSet, Vec<T>), String> {
    let set = BenchSet::load(set_path).map_err(|e| e.to_string())?;
    let dir = dir.map_or_else(|| set.default_dir(set_path), Path::to_path_buf);
    let sessions: Vec<_> = set.sessions.iter().zip(set.paths(&dir)).take(limit.unwrap_or(usize::MAX)).collect();
    let pb = ProgressBar::new(sessions.len() as u64);
    pb.set_style(ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} sessions ({eta} left)").unwrap().progress_chars("=> "));
    let mut out = Vec::new();
    for (s, path) in sessions {
        pb.set_message(format!("{} {}", s.pattern, s.seed));
        if !path.exists() {
            return Err(format!(
                "{}: missing; generate the set first: sonotrack-sim generate-set --set {}",
                path.display(),
                set_path.display()
            ));
        }
        let session = Session::open(&path).map_err(|e| e.to_string())?;
        let cal = session.calibration().map_err(|e| e.to_string())?;
        out.push(score(s, &session, &cal)?);
        pb.inc(1);
    }
    pb.finish_and_clear();
    Ok((set, out))
}

pub(crate) fn bench_tracking(set_path: &Path, dir: Option<&Path>, limit: Option<usize>, kind: DetectorKind) -> Result<bool, String> {
    let (set, scores): (BenchSet, Vec<(String, SessionScore)>) = for_each_bench_session(set_path, dir, limit, |s, session, cal| {
        Ok((s.pattern.clone(), score_session(session, cal, kind.choice()).map_err(|e| e.to_string())?))
    })?;
    let name = match kind {
        DetectorKind::Ours => "ours (tracking)",
        DetectorKind::Opencv => "opencv",
        DetectorKind::Apriltag3 => "apriltag3 (decimate 2)",
        DetectorKind::Truth => "none: true corners",
    };
    let seconds: f64 = set.sessions.iter().take(scores.len()).map(|s| set.duration_of(s)).sum();
    println!(
        "benchmark set {} ({} sessions, {:.0} s in all), detector {name}, image-centre pose against ground truth",
        set.name,
        scores.len(),
        seconds
    );
    println!(
        "{:<10} {:<9} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} | {:>6} {:>6} {:>6} {:>6} {:>6}",
        "pattern", "method", "x mm", "y mm", "z mm", "roll", "pitch", "yaw", "FDR%", "ADR%", "MD", "AD", "HD"
    );
    // Each pattern once, in the set's order (a set may list a pattern again further down).
    let mut groups: Vec<String> = Vec::new();
    for (p, _) in &scores {
        if !groups.contains(p) {
            groups.push(p.clone());
        }
    }
    groups.push("overall".into());
    for g in &groups {
        let sel: Vec<&SessionScore> = scores.iter().filter(|(p, _)| g == "overall" || p == g).map(|(_, s)| s).collect();
        let n = sel.len() as f64;
        for (k, method) in METHODS.iter().enumerate() {
            let mean =
                |f: &dyn Fn(&sonotrack_shared::metrics::TrajectoryMetrics) -> f64| sel.iter().map(|s| f(&s.metrics[k])).sum::<f64>() / n;
            let mae: Vec<f64> = (0..6).map(|c| mean(&|m| m.mae[c])).collect();
            println!(
                "{:<10} {:<9} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} | {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3}",
                g,
                method,
                mae[0],
                mae[1],
                mae[2],
                mae[3],
                mae[4],
                mae[5],
                mean(&|m| m.fdr_percent),
                mean(&|m| m.adr_percent),
                mean(&|m| m.md_mm),
                mean(&|m| m.ad_mm),
                mean(&|m| m.hd_traj_mm)
            );
        }
        let achieved = (sel.iter().map(|s| s.achieved_rms_mm.powi(2)).sum::<f64>() / n).sqrt();
        let crlb = (sel.iter().map(|s| s.crlb_rms_mm.powi(2)).sum::<f64>() / n).sqrt();
        let sigma = sel.iter().map(|s| s.corner_sigma_px).sum::<f64>() / n;
        let det = sel.iter().map(|s| s.detect.median_ms).sum::<f64>() / n;
        let det90 = sel.iter().map(|s| s.detect.p90_ms).sum::<f64>() / n;
        let fuse = sel.iter().map(|s| s.fuse_ms).sum::<f64>() / n;
        let invalid: usize = sel.iter().map(|s| s.invalid_images).sum();
        let worst_md = sel.iter().map(|s| s.metrics[2].md_mm).fold(0.0, f64::max);
        let recall = sel.iter().map(|s| s.recall).sum::<f64>() / n;
        let corner_rms = (sel.iter().map(|s| s.corner_rms_px.powi(2)).sum::<f64>() / n).sqrt();
        let tracked: usize = sel.iter().map(|s| s.tracked_frames).sum();
        let searched: usize = sel.iter().map(|s| s.searched_frames).sum();
        println!("{:<10} detector: recall {:.3}, corner RMS {:.3} px, {tracked} of {searched} frames tracked", g, recall, corner_rms);
        println!(
            "{:<10} Dual-Cam worst session MD {:.3} mm; probe translation RMS {:.3} mm, CRLB {:.3} mm at corner noise {:.3} px: achieved/CRLB {:.2}; detection {:.2} ms median ({:.2} p90) per frame, joint solve {:.2} ms; {} US frames without a pose",
            g, worst_md, achieved, crlb, sigma, achieved / crlb, det, det90, fuse, invalid
        );
        let poses: Vec<PoseError> = sel.iter().flat_map(|s| s.pose_errors.iter().copied()).collect();
        let model = sonotrack_vision::fuse::FuseOptions::default().model_sigma;
        let [c6, ct, cr] = covariance_coverage(&poses, model);
        let [f6, ft, fr] = covariance_coverage(&poses, (0.0, 0.0));
        let tuned = model_sigma_for_95(&poses);
        println!(
            "{:<10} covariance: of {} fused poses, inside their reported 95 % ellipsoid: pose {:.3}, translation {:.3}, rotation {:.3} (goal 0.90-0.99: {}); the fit's alone: {:.3}, {:.3}, {:.3}; model error {:.3} mm, {:.3} deg (the edge's: {:.3} mm, {:.3} deg) would put 95 % of translations and of rotations inside",
            g,
            poses.len(),
            c6,
            ct,
            cr,
            if (0.90..=0.99).contains(&c6) { "met" } else { "NOT met" },
            f6,
            ft,
            fr,
            tuned.0,
            tuned.1.to_degrees(),
            model.0,
            model.1.to_degrees()
        );
    }
    Ok(true)
}
