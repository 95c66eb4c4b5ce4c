//! `eval --report DIR`: an HTML page with the metric tables and figures drawn here (plotters):
//! the image centre's trajectory against the truth from above and from the side, the drift
//! against the path length, three orthogonal slices and a maximum-intensity projection of the
//! B-mode volume, and the histogram of surface distances.

use std::path::Path;

use plotters::prelude::*;

use crate::compound::Volume;
use crate::evaluate::Evaluation;

type Result<T> = std::result::Result<T, String>;

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

fn trajectory_view(path: &Path, ev: &Evaluation, axes: (usize, usize), title: &str) -> Result<()> {
    let root = BitMapBackend::new(path, (640, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let pts = |k: usize, which: usize| ev.centres.iter().map(move |c| if which == 0 { c.0[k] } else { c.1[k] });
    let range = |k: usize| {
        let (lo, hi) = pts(k, 0).chain(pts(k, 1)).fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
        let pad = ((hi - lo) * 0.05).max(1.0);
        (lo - pad)..(hi + pad)
    };
    let names = ["x mm", "y mm", "z mm"];
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(52)
        .build_cartesian_2d(range(axes.0), range(axes.1))
        .map_err(err)?;
    chart.configure_mesh().x_desc(names[axes.0]).y_desc(names[axes.1]).draw().map_err(err)?;
    chart
        .draw_series(LineSeries::new(ev.centres.iter().map(|c| (c.0[axes.0], c.0[axes.1])), BLACK.stroke_width(2)))
        .map_err(err)?
        .label("ground truth")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], BLACK));
    chart
        .draw_series(LineSeries::new(ev.centres.iter().map(|c| (c.1[axes.0], c.1[axes.1])), RED))
        .map_err(err)?
        .label("edge (cameras)")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], RED));
    chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw().map_err(err)?;
    root.present().map_err(err)
}

fn drift(path: &Path, ev: &Evaluation) -> Result<()> {
    // Both aligned to their first frames, as the metrics are: translation of the difference.
    let (g0, e0) = ev.centres[0];
    let mut walked = 0.0;
    let mut prev = g0;
    let mut series = Vec::new();
    for (g, e) in &ev.centres {
        walked += ((g[0] - prev[0]).powi(2) + (g[1] - prev[1]).powi(2) + (g[2] - prev[2]).powi(2)).sqrt();
        prev = *g;
        let d =
            ((e[0] - e0[0] - g[0] + g0[0]).powi(2) + (e[1] - e0[1] - g[1] + g0[1]).powi(2) + (e[2] - e0[2] - g[2] + g0[2]).powi(2)).sqrt();
        series.push((walked, d));
    }
    let root = BitMapBackend::new(path, (640, 360)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let top = series.iter().map(|s| s.1).fold(0.1, f64::max) * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption("drift of the image centre against path length", ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(52)
        .build_cartesian_2d(0.0..walked.max(1.0), 0.0..top)
        .map_err(err)?;
    chart.configure_mesh().x_desc("path length, mm").y_desc("drift, mm").draw().map_err(err)?;
    chart.draw_series(LineSeries::new(series, BLUE)).map_err(err)?;
    root.present().map_err(err)
}

/// Axial, coronal and sagittal slices through the middle, and a maximum-intensity projection.
fn slices(path: &Path, v: &Volume) -> Result<()> {
    let [nx, ny, nz] = v.grid.dims;
    let at = |i: usize, j: usize, k: usize| v.values[(k * ny + j) * nx + i];
    let views: [(usize, usize, Box<dyn Fn(usize, usize) -> u8>, &str); 4] = [
        (nx, ny, Box::new(|a, b| at(a, b, nz / 2)), "z = middle"),
        (nx, nz, Box::new(|a, b| at(a, ny / 2, b)), "y = middle"),
        (ny, nz, Box::new(|a, b| at(nx / 2, a, b)), "x = middle"),
        (nx, ny, Box::new(|a, b| (0..nz).map(|k| at(a, b, k)).max().unwrap_or(0)), "MIP along z"),
    ];
    let cell = 300u32;
    let root = BitMapBackend::new(path, (cell * 4, cell + 30)).into_drawing_area();
    root.fill(&BLACK).map_err(err)?;
    for (n, (w, h, value, name)) in views.iter().enumerate() {
        let area = root.clone().shrink(((n as u32) * cell, 0), (cell, cell + 30));
        area.draw(&Text::new(name.to_string(), (6, 6), ("sans-serif", 16).into_font().color(&WHITE))).map_err(err)?;
        let scale = (*w).max(*h) as f64 / (cell - 10) as f64;
        for py in 0..(cell - 10) as usize {
            for px in 0..(cell - 10) as usize {
                let (a, b) = ((px as f64 * scale) as usize, (py as f64 * scale) as usize);
                if a < *w && b < *h {
                    let g = value(a, b);
                    area.draw_pixel((px as i32 + 5, py as i32 + 28), &RGBColor(g, g, g)).map_err(err)?;
                }
            }
        }
    }
    root.present().map_err(err)
}

fn histogram(path: &Path, d: &[f64]) -> Result<()> {
    let root = BitMapBackend::new(path, (640, 360)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let top = d.iter().copied().fold(0.05, f64::max);
    let bins = 40;
    let mut counts = vec![0u32; bins];
    for &x in d {
        counts[((x / top * bins as f64) as usize).min(bins - 1)] += 1;
    }
    let most = *counts.iter().max().unwrap_or(&1);
    let mut chart = ChartBuilder::on(&root)
        .caption("distance of each edge-surface vertex to the true surface", ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..top, 0u32..most + most / 10 + 1)
        .map_err(err)?;
    chart.configure_mesh().x_desc("mm").y_desc("vertices").draw().map_err(err)?;
    chart
        .draw_series(counts.iter().enumerate().map(|(k, &c)| {
            let x0 = k as f64 * top / bins as f64;
            Rectangle::new([(x0, 0), (x0 + top / bins as f64, c)], BLUE.mix(0.6).filled())
        }))
        .map_err(err)?;
    root.present().map_err(err)
}

/// Writes the report into `dir`; returns the page's path.
pub fn write(dir: &Path, session: &str, ev: &Evaluation, bmode: &Volume) -> Result<std::path::PathBuf> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    trajectory_view(&dir.join("trajectory_top.png"), ev, (0, 1), "image centre from above (board x-y)")?;
    trajectory_view(&dir.join("trajectory_side.png"), ev, (0, 2), "image centre from the side (board x-z)")?;
    drift(&dir.join("drift.png"), ev)?;
    slices(&dir.join("slices.png"), bmode)?;
    histogram(&dir.join("surface_distances.png"), &ev.surface_distances)?;
    let t = &ev.trajectory;
    let r = &ev.reconstruction;
    let html = format!(
        "<!doctype html><html><head><meta charset=\"utf-8\"><title>sonotrack eval: {session}</title>\
<style>body{{font-family:sans-serif;max-width:1300px;margin:2em auto}}table{{border-collapse:collapse}}td,th{{border:1px solid #999;padding:4px 10px;text-align:right}}</style></head><body>\
<h1>{session}</h1><p>{} frames with true poses, {} with the edge's; grid {}x{}x{} at {} mm.</p>\
<h2>Trajectory of the US image centre</h2><table><tr><th>x mm</th><th>y mm</th><th>z mm</th><th>roll deg</th><th>pitch deg</th><th>yaw deg</th><th>FDR %</th><th>ADR %</th><th>MD mm</th><th>AD mm</th><th>HD<sub>traj</sub> mm</th></tr>\
<tr><td>{:.3}</td><td>{:.3}</td><td>{:.3}</td><td>{:.3}</td><td>{:.3}</td><td>{:.3}</td><td>{:.2}</td><td>{:.2}</td><td>{:.3}</td><td>{:.3}</td><td>{:.3}</td></tr></table>\
<p><img src=\"trajectory_top.png\"> <img src=\"trajectory_side.png\"></p><p><img src=\"drift.png\"></p>\
<h2>Vessels: edge poses against true poses</h2><table><tr><th>HD<sub>surf</sub> mm</th><th>Chamfer mm</th><th>Dice</th><th>Jaccard</th><th>voxels (edge)</th><th>voxels (truth)</th></tr>\
<tr><td>{:.3}</td><td>{:.3}</td><td>{:.4}</td><td>{:.4}</td><td>{}</td><td>{}</td></tr></table>\
<p><img src=\"surface_distances.png\"></p><h2>B-mode volume (edge poses)</h2><p><img src=\"slices.png\"></p></body></html>\n",
        ev.frames_true,
        ev.frames_edge,
        ev.grid.dims[0],
        ev.grid.dims[1],
        ev.grid.dims[2],
        ev.grid.spacing[0],
        t.mae[0],
        t.mae[1],
        t.mae[2],
        t.mae[3],
        t.mae[4],
        t.mae[5],
        t.fdr_percent,
        t.adr_percent,
        t.md_mm,
        t.ad_mm,
        t.hd_traj_mm,
        r.hd_surf_mm,
        r.chamfer_mm,
        r.dice,
        r.jaccard,
        r.voxels_predicted,
        r.voxels_reference
    );
    let page = dir.join("index.html");
    std::fs::write(&page, html).map_err(|e| format!("{}: {e}", page.display()))?;
    Ok(page)
}
