//! The error budget of the camera branch: Dual-Cam AD and MD on the same scans simulated with no
//! error source (the ideal floor), with each source of the realistic profile alone, and with all
//! of them, as a table and a bar chart. A tolerance analysis: which source costs how much.
//!
//! `cargo bench -p sonotrack-edge --bench error_budget -- [--holder-dir DIR] [--sessions 3] [--duration-s 15] [--out-dir DIR]`
//!
//! The calibration source attaches the holder's estimated calibration, made once by
//! `sonotrack-sim calibrate-holder` (default: bench v2's holder 71, calibrated first if missing);
//! every other row attaches the holder's truth. Seeds 3101, 3201, ... (100 apart) are the
//! budget's own: not v2's, not tuning's, not training's.

use std::path::{Path, PathBuf};

use clap::Parser;
use plotters::prelude::*;
use sonotrack_edge::bench::score_session;
use sonotrack_hil_tests::holder::{calibrate_holder, HolderPlan};
use sonotrack_hil_tests::motion::Pattern;
use sonotrack_hil_tests::realism::{Realism, Source};
use sonotrack_hil_tests::schedule::SimConfig;
use sonotrack_hil_tests::session::simulate;
use sonotrack_shared::session::Session;
use sonotrack_vision::recorded::DetectorChoice;

#[derive(Parser)]
#[command(about = "Dual-Cam AD/MD with each error source alone and all together")]
struct Args {
    /// A holder calibrated by `sonotrack-sim calibrate-holder` (its calibration.toml is
    /// reused; default: bench v2's folder of the holder, bench_out/v2/holders/hSEED).
    #[arg(long = "holder-dir")]
    holder_dir: Option<PathBuf>,
    /// The holder's seed (its build and its calibration recordings).
    #[arg(long = "holder-seed", default_value_t = 71)]
    holder_seed: u64,
    /// Scans per row (patterns linear, c, zigzag, s, backforth in that order).
    #[arg(long, default_value_t = 3)]
    sessions: usize,
    #[arg(long = "duration-s", default_value_t = 15.0)]
    duration_s: f64,
    /// Where the sessions, the table and the chart go (sessions already there are reused).
    #[arg(long = "out-dir", default_value = "bench_out/error_budget")]
    out_dir: PathBuf,
    /// The sonotrack-calib binary, to calibrate the holder if it has no calibration yet.
    #[arg(long = "calib-bin")]
    calib_bin: Option<PathBuf>,
    #[arg(long, hide = true)]
    bench: bool,
}

const PATTERNS: [Pattern; 5] = [Pattern::Linear, Pattern::C, Pattern::Zigzag, Pattern::S, Pattern::Backforth];

/// The budget's rows: a name and the sources on.
fn rows() -> Vec<(String, Vec<Source>)> {
    let mut rows = vec![("ideal (none)".to_string(), Vec::new())];
    rows.extend(Source::ALL.iter().map(|s| (format!("{} alone", s.name()), vec![*s])));
    rows.push(("all (realistic)".to_string(), Source::ALL.to_vec()));
    rows
}

/// The workspace root: benches run in their package's folder.
fn root() -> PathBuf {
    std::env::current_dir().ok().and_then(|d| d.parent().map(Path::to_path_buf)).unwrap_or_default()
}

fn absolute(p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        root().join(p)
    }
}

fn main() -> Result<(), String> {
    let args = Args::parse();
    let out = absolute(&args.out_dir);
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let holder_dir = absolute(&args.holder_dir.clone().unwrap_or_else(|| format!("bench_out/v2/holders/h{}", args.holder_seed).into()));
    // The binaries sit in the folder above a bench's executable (target/release/deps/..).
    let calib_bin = args.calib_bin.clone().unwrap_or_else(|| {
        std::env::current_exe().ok().and_then(|e| e.parent()?.parent().map(|d| d.join("sonotrack-calib"))).unwrap_or_default()
    });
    let mut realism = Realism::realistic();
    realism.turn_off(Source::Calibration);
    let estimated = calibrate_holder(&HolderPlan::clinic(args.holder_seed, realism), &holder_dir, &calib_bin, false, None)
        .map_err(|e| format!("holder {}: {e}", holder_dir.display()))?;
    println!(
        "error budget: {} scans of {} s per row, holder {} (calibration {}), detector ours",
        args.sessions,
        args.duration_s,
        args.holder_seed,
        holder_dir.join("calibration.toml").display()
    );
    println!("{:<22} {:>8} {:>8} {:>8} {:>8}", "sources", "AD mm", "MD mm", "HD mm", "x AD ideal");
    let mut table = Vec::new();
    for (name, sources) in rows() {
        let (mut ad, mut md, mut hd) = (Vec::new(), Vec::new(), Vec::new());
        for (k, pattern) in PATTERNS.iter().cycle().take(args.sessions).enumerate() {
            let seed = 3101 + 100 * k as u64;
            let mut cfg = SimConfig::new(*pattern, seed, args.duration_s).with_realism(Realism::only(&sources));
            cfg.holder_seed = Some(args.holder_seed);
            if sources.contains(&Source::Calibration) {
                cfg.attach_calibration = Some(estimated.clone());
            } else {
                cfg.attach_truth = true;
            }
            let tag: String =
                if sources.is_empty() { "ideal".into() } else { sources.iter().map(|s| s.name()).collect::<Vec<_>>().join("+") };
            let path = out.join(format!("{tag}_{}_{seed}.mcap", pattern.name()));
            if !path.exists() {
                let tmp = path.with_extension("mcap.partial");
                simulate(&cfg, &tmp, None).map_err(|e| e.to_string())?;
                std::fs::rename(&tmp, &path).map_err(|e| format!("{}: {e}", path.display()))?;
            }
            let session = Session::open(&path).map_err(|e| e.to_string())?;
            let cal = session.calibration().map_err(|e| e.to_string())?;
            let score = score_session(&session, &cal, DetectorChoice::Tracking).map_err(|e| e.to_string())?;
            let m = &score.metrics[2];
            ad.push(m.ad_mm);
            md.push(m.md_mm);
            hd.push(m.hd_traj_mm);
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        table.push((name, mean(&ad), mean(&md), mean(&hd)));
        let (n, a, m, h) = table.last().expect("pushed");
        println!("{n:<22} {a:>8.3} {m:>8.3} {h:>8.3} {:>8.1}", a / table[0].1);
    }
    let md_path = out.join("error_budget.md");
    let mut text = String::from("| sources | Dual-Cam AD mm | MD mm | HD mm | AD / ideal |\n|---|---|---|---|---|\n");
    for (n, a, m, h) in &table {
        text += &format!("| {n} | {a:.3} | {m:.3} | {h:.3} | {:.1} |\n", a / table[0].1);
    }
    std::fs::write(&md_path, text).map_err(|e| format!("{}: {e}", md_path.display()))?;
    let png = out.join("error_budget.png");
    chart(&table, &png).map_err(|e| format!("{}: {e}", png.display()))?;
    println!("table: {}\nchart: {}", md_path.display(), png.display());
    Ok(())
}

/// Dual-Cam AD and MD per row, one panel each.
fn chart(table: &[(String, f64, f64, f64)], path: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let root = BitMapBackend::new(path, (1100, 520)).into_drawing_area();
    root.fill(&WHITE)?;
    let (title, body) = root.split_vertically(40);
    title.titled("Dual-Cam error budget: each error source alone, and all together", ("sans-serif", 22))?;
    // The rows' short names: the source alone, "ideal" and "all".
    let names: Vec<String> = table.iter().map(|r| r.0.split_whitespace().next().unwrap_or_default().to_string()).collect();
    for (panel, (k, what, colour)) in body.split_evenly((1, 2)).iter().zip([(1, "AD mm", BLUE), (2, "MD mm", RED)]) {
        let value = |r: &(String, f64, f64, f64)| if k == 1 { r.1 } else { r.2 };
        let top = table.iter().map(value).fold(0.0, f64::max) * 1.15;
        let mut c = ChartBuilder::on(panel)
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d((0..table.len() as i32 - 1).into_segmented(), 0.0..top.max(1e-3))?;
        c.configure_mesh()
            .disable_x_mesh()
            .x_labels(table.len())
            .x_label_formatter(&|x| match x {
                SegmentValue::CenterOf(i) => names.get(*i as usize).cloned().unwrap_or_default(),
                _ => String::new(),
            })
            .y_desc(what)
            .draw()?;
        c.draw_series(
            Histogram::vertical(&c)
                .style(colour.mix(0.7).filled())
                .margin(12)
                .data(table.iter().enumerate().map(|(i, r)| (i as i32, value(r)))),
        )?;
    }
    root.present()?;
    Ok(())
}
