//! The learned refinement with the shipped models (models/): tract's outputs on the stored input
//! vectors equal onnxruntime's for f32 and those of an exact numpy evaluation of the int8
//! arithmetic (hil_tests/tools/qlinear_reference.py) for int8, where onnxruntime itself is off on
//! some CPUs (its deviation is printed); `process --refine` on a
//! simulated session refines every frame it can (the first ones and those after a dropped frame
//! too), passes the others through flagged with the reason, declares its lag, and comes out closer to the truth than the camera poses (the small
//! version of `bench-refine`); a missing model is named.

use std::path::{Path, PathBuf};
use std::process::Command;

use sonotrack_edge::refine::dataset::read_npy_f32;
use sonotrack_edge::refine::inputs::WindowInputs;
use sonotrack_edge::refine::model::{model_files, Precision, RefineModel};
use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;
use sonotrack_shared::session::msgs::{PoseStamped, TrackingQuality};
use sonotrack_shared::session::{topics, Session};

fn models() -> PathBuf {
    std::env::current_dir().unwrap().join("../models")
}

fn vector(name: &str) -> Vec<f32> {
    read_npy_f32(&models().join("testdata").join(format!("{name}.npy"))).unwrap().1
}

/// What a model gives on stored inputs according to one of the Python tools, run now.
struct Expected {
    outputs: Vec<Vec<f32>>,
    /// Per value, how far a correct engine may be from it: the reference's bound for roundings
    /// too close to a tie to be decided in float32 (zero for onnxruntime).
    ambiguity: Vec<Vec<f32>>,
    /// The reference's JSON summary line (null for onnxruntime).
    summary: serde_json::Value,
}

/// `tool` is onnxruntime_run.py or qlinear_reference.py; both take `run MODEL OUT_DIR name=file.npy ...`.
fn expected(tool: &str, flags: &[&str], model: &Path, inputs: &[&str], outputs: &[&str], prefix: &str, out: &Path) -> Expected {
    let mut cmd = Command::new("python3");
    cmd.arg(std::env::current_dir().unwrap().join("../hil_tests/tools").join(tool)).arg("run").arg(model).arg(out).args(flags);
    for i in inputs {
        cmd.arg(format!("{i}={}", models().join("testdata").join(format!("{prefix}.{i}.npy")).display()));
    }
    let o = cmd.output().unwrap();
    assert!(o.status.success(), "{tool}: {}", String::from_utf8_lossy(&o.stderr));
    let read = |file: String| read_npy_f32(&out.join(file)).unwrap().1;
    let values: Vec<Vec<f32>> = outputs.iter().map(|n| read(format!("{n}.npy"))).collect();
    let ambiguity = outputs
        .iter()
        .zip(&values)
        .map(|(n, v)| if out.join(format!("{n}.ambiguity.npy")).exists() { read(format!("{n}.ambiguity.npy")) } else { vec![0.0; v.len()] })
        .collect();
    let summary = String::from_utf8_lossy(&o.stdout).lines().last().and_then(|l| serde_json::from_str(l).ok()).unwrap_or_default();
    Expected { outputs: values, ambiguity, summary }
}

/// Relative to the largest output value: the same arithmetic up to float32 summation order.
/// Measured 1.8e-7 at most, for tract against onnxruntime (f32) and against the numpy reference
/// (int8, where every quantized tensor inside tract equals the reference's), and for
/// onnxruntime with exact int8 products against the reference.
const TOLERANCE: f32 = 1e-4;

/// `got` against `want` with per-value slack `ambiguity`: the largest difference, the largest
/// magnitude in `want`, the largest slack, and how many values are off by more than they may be.
fn compare(got: &[f32], want: &[f32], ambiguity: &[f32]) -> (f32, f32, f32, usize) {
    assert_eq!(got.len(), want.len());
    let scale = want.iter().map(|x| x.abs()).fold(0.0, f32::max);
    let d = got.iter().zip(want).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max);
    let off = got.iter().zip(want).zip(ambiguity).filter(|((x, y), a)| (*x - *y).abs() > TOLERANCE * scale.max(1e-3) + 1e-6 + *a).count();
    (d, scale, ambiguity.iter().copied().fold(0.0, f32::max), off)
}

/// The CPU's SIMD features that decide which integer kernels onnxruntime runs.
fn cpu_class() -> String {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let field = |name: &str| info.lines().find(|l| l.starts_with(name)).and_then(|l| l.split_once(':')).map_or("", |(_, v)| v.trim());
    let flags: Vec<&str> = field("flags").split_whitespace().collect();
    let has: Vec<&str> = ["avx2", "avx512bw", "avx_vnni", "avx512_vnni", "amx_int8"].into_iter().filter(|f| flags.contains(f)).collect();
    format!("{} ({})", field("model name"), if has.is_empty() { "no avx2".to_string() } else { has.join(", ") })
}

#[test]
fn tract_equals_the_references_on_stored_vectors() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(400));
    let dir = std::env::temp_dir().join(format!("sonotrack-refine-ort-{}", std::process::id()));
    let us = vector("us_encoder.us");
    let tokens3 = vector("us_frame.tokens");
    let features = vector("refine_window.us_features");
    let cam = |n: &str| -> [f32; 96] { vector(&format!("refine_window.{n}")).try_into().unwrap() };
    let inputs = WindowInputs { cam_left: cam("cam_left"), cam_right: cam("cam_right"), cam_global: cam("cam_global") };
    println!("CPU: {}", cpu_class());
    for precision in [Precision::F32, Precision::Int8] {
        let mut model = RefineModel::load(&models(), precision).unwrap();
        let [enc, frame, win] = model_files(&models(), precision);
        let out = dir.join(precision.name());
        let p = precision.name();
        // f32: tract against onnxruntime. int8: against the exact reference, since onnxruntime's
        // u8 x s8 kernels on x86-64 without VNNI add pairs of products in saturating int16
        // (models/MODEL_CARD.md). Its results, default and with session.x64quantprecision (exact
        // on AVX2 without VNNI, measured; on other CPU classes only documented), are printed as
        // information: the engine the edge ships is tract, and the reference decides.
        let graph = |file: &Path, inputs: &[&str], outputs: &[&str], prefix: &str| -> Expected {
            let run =
                |tool: &str, flags: &[&str], sub: &str| expected(tool, flags, file, inputs, outputs, prefix, &out.join(prefix).join(sub));
            if precision == Precision::F32 {
                return run("onnxruntime_run.py", &[], "onnxruntime");
            }
            let reference = run("qlinear_reference.py", &[], "reference");
            println!("{p}: {prefix} reference {}", reference.summary);
            let u8s8 = reference.summary["u8s8_products"].as_u64().unwrap();
            for (flags, what) in [(&[][..], "onnxruntime"), (&["--x64quantprecision"][..], "onnxruntime --x64quantprecision")] {
                let ort = run("onnxruntime_run.py", flags, what);
                for (k, name) in outputs.iter().enumerate() {
                    let (d, scale, _, off) = compare(&ort.outputs[k], &reference.outputs[k], &reference.ambiguity[k]);
                    let n = reference.outputs[k].len();
                    println!("{p}: {prefix} {name} max |{what} - reference| {d:.2e}, {off} of {n} values off (values up to {scale:.3}; {u8s8} u8 x s8 products; information)");
                }
            }
            reference
        };
        let against = if precision == Precision::F32 { "onnxruntime" } else { "reference" };
        let check = |name: &str, got: &[f32], want: &Expected, k: usize| {
            let (d, scale, slack, off) = compare(got, &want.outputs[k], &want.ambiguity[k]);
            println!("{p}: {name} max |tract - {against}| {d:.2e} (values up to {scale:.3}, rounding slack up to {slack:.1e})");
            assert!(off == 0, "{p}: {name} differs from the {against} by {d} (values up to {scale}) at {off} values");
        };

        let want = graph(&enc, &["us"], &["tokens"], "us_encoder");
        check("us_encoder", &model.encode(&us).unwrap(), &want, 0);
        let want = graph(&frame, &["tokens"], &["features"], "us_frame");
        check("us_frame", &model.frame_features(&tokens3).unwrap(), &want, 0);
        let want =
            graph(&win, &["us_features", "cam_left", "cam_right", "cam_global"], &["residual", "cam_motion", "us_motion"], "refine_window");
        let flat = |rows: &[[f32; 6]]| rows.iter().flatten().copied().collect::<Vec<f32>>();
        // Twice, with another window between: each window starts from fresh recurrent state,
        // as in training, however many windows the model ran before it.
        let mut other = inputs.clone();
        other.cam_global.iter_mut().for_each(|v| *v *= -2.0);
        for run in ["first run", "after another window"] {
            let w = model.window(&features, &inputs).unwrap();
            check(&format!("residual, {run}"), &flat(&w.residual), &want, 0);
            check(&format!("cam_motion, {run}"), &flat(&w.cam_motion), &want, 1);
            check(&format!("us_motion, {run}"), &flat(&w.us_motion), &want, 2);
            model.window(&features, &other).unwrap();
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn process_refine_refines_flags_and_declares_its_lag() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(400));
    let dir = std::env::temp_dir().join(format!("sonotrack-refine-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("s.mcap");
    let output = dir.join("s_refined.mcap");
    let mut cfg = SimConfig::new(Pattern::Linear, 47, 6.0);
    cfg.drop_rate = 0.02;
    simulate(&cfg, &input, None).unwrap();
    let bin = env!("CARGO_BIN_EXE_sonotrack-edge");
    let out = Command::new(bin).arg("process").arg(&input).arg("--out").arg(&output).arg("--refine").arg(models()).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));
    println!("{text}");
    assert!(text.contains("refined (f32):"), "{text}");

    let check = Command::new("python3")
        .arg(std::env::current_dir().unwrap().join("../hil_tests/tools/check_session.py"))
        .arg(&output)
        .arg("--require")
        .args([topics::IMAGE_POSE, topics::CAMERA_IMAGE_POSE, topics::TRACKING_QUALITY])
        .output()
        .unwrap();
    assert!(check.status.success(), "{}", String::from_utf8_lossy(&check.stdout));

    let s = Session::open(&output).unwrap();
    let us = s.raw(topics::US_IMAGE).count();
    let quality = s.decode::<TrackingQuality>(topics::TRACKING_QUALITY).unwrap();
    let refine: Vec<&TrackingQuality> = quality.iter().filter(|(_, q)| q.source == "refine").map(|(_, q)| q).collect();
    assert_eq!(refine.len(), us, "one refine record per US frame");
    // The lag is as many frames as fit in 300 ms at the US rate measured on the recording (the
    // simulated grabber runs at 30 fps give or take its crystal's error).
    assert!(text.contains("US at 30.0") || text.contains("US at 29.9"), "{text}");
    assert!(
        refine.iter().all(|q| ["lag 8 frames (26", "lag 9 frames (29", "lag 9 frames (30"].iter().any(|l| q.reason.contains(l))),
        "{:?}",
        refine[0].reason
    );
    // Rested windows refine the first frames of the stream and those after a dropped frame; a
    // frame passed through says why.
    let sequences: Vec<u32> =
        s.decode::<sonotrack_shared::session::msgs::Image>(topics::US_IMAGE).unwrap().iter().map(|(m, _)| m.sequence).collect();
    let after_drop: Vec<usize> = (1..sequences.len()).filter(|&i| sequences[i] != sequences[i - 1] + 1).collect();
    assert!(!after_drop.is_empty(), "the session has dropped frames");
    for i in std::iter::once(0).chain(after_drop) {
        // (Unless it has no camera pose at all.)
        assert!(
            refine[i].valid || !refine[i].reason.starts_with("camera only"),
            "US frame {} after a gap: {}",
            sequences[i],
            refine[i].reason
        );
    }
    let refined = refine.iter().filter(|q| q.valid).count();
    let passed: Vec<&&TrackingQuality> = refine.iter().filter(|q| !q.valid).collect();
    assert!(passed.iter().all(|q| !q.reason.is_empty()), "{passed:?}");
    assert!(refined > us * 9 / 10, "{refined} of {us} refined");

    // Closer to the truth than the camera poses: the image centre's pose (what the model is
    // trained on and `bench-refine` scores) against /gt/image_pose, over the frames refined.
    // Measured 0.0649 -> 0.0500 mm here; over the benchmark set the shipped model gives 0.792x
    // per frame (`bench-refine`).
    let centre = sonotrack_vision::track::TrackingConfig::from_calibration(&s.calibration().unwrap(), 30.0).centre_offset();
    let by_stamp = |topic: &str| -> std::collections::HashMap<i64, nalgebra::Isometry3<f64>> {
        s.decode::<PoseStamped>(topic).unwrap().into_iter().map(|(_, p)| (p.header.stamp, p.pose * centre)).collect()
    };
    let (image, camera) = (by_stamp(topics::IMAGE_POSE), by_stamp(topics::CAMERA_IMAGE_POSE));
    assert_eq!(image.len(), camera.len(), "every frame with a camera pose has an image pose");
    let truth: std::collections::HashMap<u32, nalgebra::Isometry3<f64>> =
        s.decode::<PoseStamped>(topics::GT_IMAGE_POSE).unwrap().into_iter().map(|(m, p)| (m.sequence, p.pose * centre)).collect();
    let valid: std::collections::HashMap<i64, bool> = refine.iter().map(|q| (q.header.stamp, q.valid)).collect();
    let (mut e_cam, mut e_ref, mut n) = (0.0, 0.0, 0);
    for (m, i) in s.decode::<sonotrack_shared::session::msgs::Image>(topics::US_IMAGE).unwrap() {
        let stamp = i.header.stamp;
        let (Some(g), Some(c), Some(r), Some(true)) = (truth.get(&m.sequence), camera.get(&stamp), image.get(&stamp), valid.get(&stamp))
        else {
            continue;
        };
        e_cam += (c.translation.vector - g.translation.vector).norm();
        e_ref += (r.translation.vector - g.translation.vector).norm();
        n += 1;
    }
    let (e_cam, e_ref) = (e_cam / n as f64, e_ref / n as f64);
    println!("image centre error, mean over the {n} refined frames: camera {e_cam:.4} mm, refined {e_ref:.4} mm");
    assert!(e_ref < e_cam, "refined {e_ref} mm vs camera {e_cam} mm");

    // `process` streams; refining the whole tracked session at once gives the same poses.
    let input_session = Session::open(&input).unwrap();
    let cal = input_session.calibration().unwrap();
    let cfg = sonotrack_vision::track::TrackingConfig::from_calibration(&cal, 30.0);
    let detected =
        sonotrack_vision::recorded::detect_session(&input_session, &cal, sonotrack_vision::recorded::DetectorChoice::Tracking, None)
            .unwrap();
    let us = sonotrack_edge::recording::us_captures(&input_session).unwrap();
    let mut result = sonotrack_vision::track::track(&cfg, &detected.frames, &us);
    let mut model = RefineModel::load(&models(), Precision::F32).unwrap();
    sonotrack_edge::recording::refine_tracked(&input_session, &cfg, &mut result, &us, &mut model, 30.0).unwrap();
    let batch: Vec<(i64, nalgebra::Isometry3<f64>)> =
        result.images.iter().filter_map(|i| i.t_board_image.map(|p| (i.capture, p))).collect();
    let streamed: Vec<(i64, nalgebra::Isometry3<f64>)> =
        s.decode::<PoseStamped>(topics::IMAGE_POSE).unwrap().into_iter().map(|(_, p)| (p.header.stamp, p.pose)).collect();
    assert_eq!(streamed.len(), batch.len());
    let worst = streamed.iter().zip(&batch).map(|((ts, a), (tb, b))| {
        assert_eq!(ts, tb);
        (a.translation.vector - b.translation.vector).norm()
    });
    let worst = worst.fold(0.0f64, f64::max);
    assert!(worst < 1e-6, "streamed and whole-session refinement differ by {worst} mm");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_missing_model_is_named() {
    let _watchdog = sonotrack_hil_tests::watchdog::arm(std::time::Duration::from_secs(400));
    let dir = std::env::temp_dir().join(format!("sonotrack-refine-missing-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let Err(e) = RefineModel::load(&dir, Precision::Int8) else { panic!("loaded a model from an empty folder") };
    let text = e.to_string();
    assert!(text.contains("us_encoder.int8.onnx") && text.contains("no such file"), "{text}");
    std::fs::write(dir.join("us_encoder.f32.onnx"), b"not a model").unwrap();
    let Err(e) = RefineModel::load(&dir, Precision::F32) else { panic!("loaded garbage") };
    assert!(e.to_string().contains("us_encoder.f32.onnx: cannot load the model"), "{e}");
    // A real model where another belongs: the encoder in the frame graph's place.
    for g in ["us_encoder", "us_frame", "refine_window"] {
        std::fs::copy(models().join("us_encoder.f32.onnx"), dir.join(format!("{g}.f32.onnx"))).unwrap();
    }
    let Err(e) = RefineModel::load(&dir, Precision::F32) else { panic!("loaded an encoder as the frame graph") };
    assert!(e.to_string().contains("us_frame.f32.onnx: input 0 is") && e.to_string().contains("expected [1, 3, 16, 32]"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
