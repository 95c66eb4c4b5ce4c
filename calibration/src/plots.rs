//! Pictures of calibration results: the latency search's correlation curves, the distribution
//! of hand-eye corner residuals, where the intrinsics' views put the board in the image, the
//! two aligned signals of a PLUS temporal calibration, and a B-mode frame with the N-wire
//! crossings found in it.

use std::path::Path;

use plotters::prelude::*;

use crate::intrinsics::Coverage;
use crate::temporal::LagEstimate;

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

const COLOURS: [RGBColor; 4] = [BLUE, RED, RGBColor(0, 150, 0), RGBColor(200, 120, 0)];

/// Correlation against lag for each stream, its estimate marked.
pub fn lag_curves(path: &Path, curves: &[(&str, &LagEstimate)]) -> Result<(), String> {
    let root = BitMapBackend::new(path, (900, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let lo = curves.iter().flat_map(|c| c.1.curve.iter().map(|p| p.1)).filter(|v| v.is_finite()).fold(0.0, f64::min);
    let range = curves.iter().flat_map(|c| c.1.curve.iter().map(|p| p.0.abs())).fold(1.0, f64::max);
    let mut chart = ChartBuilder::on(&root)
        .caption("latency search: correlation of motion with the left camera's", ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(50)
        .build_cartesian_2d(-range..range, lo.min(-0.1)..1.05)
        .map_err(err)?;
    chart.configure_mesh().x_desc("lag of the stream's stamps (ms)").y_desc("correlation").draw().map_err(err)?;
    for (k, (name, e)) in curves.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        chart
            .draw_series(LineSeries::new(e.curve.iter().copied().filter(|p| p.1.is_finite()), colour))
            .map_err(err)?
            .label(format!("{name}: {:+.1} ms, r = {:.2}", e.lag_ns as f64 / 1e6, e.peak))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
        chart.draw_series(std::iter::once(Circle::new((e.lag_ns as f64 / 1e6, e.peak), 5, colour.filled()))).map_err(err)?;
    }
    chart.configure_series_labels().border_style(BLACK).background_style(WHITE).draw().map_err(err)?;
    root.present().map_err(err)
}

/// Histogram of corner residuals (px) per camera.
pub fn residual_histogram(path: &Path, title: &str, series: &[(&str, &[f64])]) -> Result<(), String> {
    let root = BitMapBackend::new(path, (900, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let top = series.iter().flat_map(|s| s.1.iter().copied()).fold(0.0, f64::max).max(0.1);
    let bins = 40usize;
    let width = top / bins as f64;
    let counts: Vec<Vec<f64>> = series
        .iter()
        .map(|s| {
            let mut c = vec![0.0; bins];
            for v in s.1 {
                c[((v / width) as usize).min(bins - 1)] += 1.0 / s.1.len().max(1) as f64;
            }
            c
        })
        .collect();
    let ymax = counts.iter().flatten().copied().fold(0.0, f64::max) * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..top, 0.0..ymax.max(1e-3))
        .map_err(err)?;
    chart.configure_mesh().x_desc("corner residual (px)").y_desc("fraction of corners").draw().map_err(err)?;
    for (k, ((name, _), c)) in series.iter().zip(&counts).enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        chart
            .draw_series(LineSeries::new(c.iter().enumerate().map(|(i, v)| ((i as f64 + 0.5) * width, *v)), colour.stroke_width(2)))
            .map_err(err)?
            .label(name.to_string())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
    }
    chart.configure_series_labels().border_style(BLACK).background_style(WHITE).draw().map_err(err)?;
    root.present().map_err(err)
}

/// The 4x4 image grid shaded by how many views put board corners in each cell.
pub fn coverage_grid(path: &Path, camera: &str, c: &Coverage) -> Result<(), String> {
    let root = BitMapBackend::new(path, (640, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (title, body) = root.split_vertically(40);
    title.titled(&format!("{camera}: views with board corners in each image region"), ("sans-serif", 18)).map_err(err)?;
    let cells = body.split_evenly((4, 4));
    let most = c.grid.iter().flatten().copied().max().unwrap_or(1).max(1);
    for (i, cell) in cells.iter().enumerate() {
        let n = c.grid[i / 4][i % 4];
        let shade = (255.0 * (1.0 - n as f64 / most as f64)) as u8;
        let colour = if n < 2 { RGBColor(255, 160, 160) } else { RGBColor(shade, shade, 255) };
        cell.fill(&colour).map_err(err)?;
        cell.draw_text(&format!("{n}"), &("sans-serif", 24).into_text_style(cell), (70, 50)).map_err(err)?;
    }
    root.present().map_err(err)
}

/// Signals against time on one chart (each a list of (s, value)), as PLUS plots a temporal
/// calibration: the video's line and the tracker's motion, both normalised, after alignment.
pub fn aligned_signals(path: &Path, title: &str, series: &[(&str, Vec<(f64, f64)>)]) -> Result<(), String> {
    let root = BitMapBackend::new(path, (1000, 450)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let points = || series.iter().flat_map(|s| s.1.iter().copied()).filter(|p| p.0.is_finite() && p.1.is_finite());
    let (t0, t1) = points().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.0), b.max(p.0)));
    let (v0, v1) = points().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.1), b.max(p.1)));
    if t0 >= t1 || v0 > v1 {
        return Err(format!("{}: nothing to plot", path.display()));
    }
    let pad = ((v1 - v0) * 0.05).max(1e-6);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(50)
        .build_cartesian_2d(t0..t1, (v0 - pad)..(v1 + pad))
        .map_err(err)?;
    chart.configure_mesh().x_desc("time (s)").y_desc("normalised position").draw().map_err(err)?;
    for (k, (name, values)) in series.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        chart
            .draw_series(LineSeries::new(values.iter().copied(), colour))
            .map_err(err)?
            .label(*name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
    }
    chart.configure_series_labels().border_style(BLACK).background_style(WHITE).draw().map_err(err)?;
    root.present().map_err(err)
}

/// A grey frame with points marked: every candidate dot as a small grey cross, and each
/// N-wire's three crossings circled in its own colour, joined.
pub fn frame_with_points(
    path: &Path,
    pixels: &[u8],
    width: usize,
    height: usize,
    wires: &[[[f64; 2]; 3]],
    candidates: &[[f64; 2]],
) -> Result<(), String> {
    if pixels.len() != width * height {
        return Err(format!("{}: {} pixels for a {width} x {height} frame", path.display(), pixels.len()));
    }
    let root = BitMapBackend::new(path, (width as u32, height as u32)).into_drawing_area();
    for (i, &v) in pixels.iter().enumerate() {
        root.draw_pixel(((i % width) as i32, (i / width) as i32), &RGBColor(v, v, v)).map_err(err)?;
    }
    let at = |p: &[f64; 2]| (p[0].round() as i32, p[1].round() as i32);
    for c in candidates {
        let (x, y) = at(c);
        root.draw(&PathElement::new(vec![(x - 3, y), (x + 3, y)], RGBColor(160, 160, 160))).map_err(err)?;
        root.draw(&PathElement::new(vec![(x, y - 3), (x, y + 3)], RGBColor(160, 160, 160))).map_err(err)?;
    }
    for (k, nwire) in wires.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        root.draw(&PathElement::new(nwire.iter().map(at).collect::<Vec<_>>(), colour)).map_err(err)?;
        for p in nwire {
            root.draw(&Circle::new(at(p), 5, colour.stroke_width(2))).map_err(err)?;
        }
    }
    root.present().map_err(err)
}
