//! Pictures of a simulated session for a person to look at: the middle frame of each camera with
//! its true tag corners marked, a B-mode frame with its vessel mask outlined, and the probe's
//! path from above and from the side.

use std::path::{Path, PathBuf};

use opencv::core::{Mat, Point, Scalar, Vector};
use plotters::prelude::*;

use crate::schedule::Schedule;
use crate::session::{World, SESSION_T0_NS};
use crate::ultrasound::render_us;
use crate::NS;

#[derive(Debug, thiserror::Error)]
pub enum PreviewError {
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("OpenCV: {0}")]
    OpenCv(#[from] opencv::Error),
    #[error("plot {path}: {message}")]
    Plot { path: String, message: String },
}

fn write_png(path: &Path, img: &Mat) -> Result<(), PreviewError> {
    opencv::imgcodecs::imwrite_def(path, img)?;
    Ok(())
}

/// Writes the preview pictures into `dir`; returns their paths.
pub fn write_preview(world: &World, sched: &Schedule, dir: &Path) -> Result<Vec<PathBuf>, PreviewError> {
    std::fs::create_dir_all(dir).map_err(|source| PreviewError::Io { path: dir.display().to_string(), source })?;
    let mut written = Vec::new();
    let sensor = world.sensor();
    for (i, name) in ["cam_left", "cam_right"].iter().enumerate() {
        let mid = sched.cameras[i].len() / 2;
        let Some(e) = sched.cameras[i].iter().skip(mid).find(|e| !e.dropped) else { continue };
        let (frame, tags) = world.render_camera(e, &sensor)?;
        let grey = Mat::new_rows_cols_with_data(frame.height as i32, frame.width as i32, &frame.pixels)?;
        let mut bgr = Mat::default();
        opencv::imgproc::cvt_color_def(&grey, &mut bgr, opencv::imgproc::COLOR_GRAY2BGR)?;
        for t in &tags {
            for (k, &(u, v)) in t.corners.iter().enumerate() {
                let colour = if t.visible[k] { Scalar::new(0.0, 200.0, 0.0, 0.0) } else { Scalar::new(0.0, 0.0, 255.0, 0.0) };
                opencv::imgproc::circle(
                    &mut bgr,
                    Point::new(u.round() as i32, v.round() as i32),
                    2,
                    colour,
                    1,
                    opencv::imgproc::LINE_AA,
                    0,
                )?;
            }
        }
        let path = dir.join(format!("{name}.png"));
        write_png(&path, &bgr)?;
        written.push(path);
    }
    if let Some(e) = sched.us.iter().skip(sched.us.len() / 2).find(|e| !e.dropped) {
        let mut f = render_us(&world.us, &world.image_at(e.capture), &world.phantom, world.us_content(), 0);
        if let Some(a) = world.us_artefacts_at(e.capture) {
            crate::ultrasound::apply_artefacts(&mut f, &a, world.us.width, world.us.height, world.us.spacing, 0);
        }
        let (w, h) = (world.us.width as i32, world.us.height as i32);
        let grey = Mat::new_rows_cols_with_data(h, w, &f.pixels)?;
        let mask = Mat::new_rows_cols_with_data(h, w, &f.mask)?;
        let mut bgr = Mat::default();
        opencv::imgproc::cvt_color_def(&grey, &mut bgr, opencv::imgproc::COLOR_GRAY2BGR)?;
        let mut contours = Vector::<Vector<Point>>::new();
        opencv::imgproc::find_contours_def(&mask, &mut contours, opencv::imgproc::RETR_EXTERNAL, opencv::imgproc::CHAIN_APPROX_NONE)?;
        opencv::imgproc::draw_contours_def(&mut bgr, &contours, -1, Scalar::new(0.0, 0.0, 255.0, 0.0))?;
        let path = dir.join("us.png");
        write_png(&path, &bgr)?;
        written.push(path);
    }
    let path = dir.join("trajectory.png");
    plot_trajectory(world, &path).map_err(|message| PreviewError::Plot { path: path.display().to_string(), message })?;
    written.push(path);
    Ok(written)
}

fn plot_trajectory(world: &World, path: &Path) -> Result<(), String> {
    let n = (world.config.duration_s * 30.0) as usize;
    let pts: Vec<(f64, f64, f64)> = (0..n)
        .map(|k| {
            let p = world.probe_at(SESSION_T0_NS + (k as f64 / 30.0 * NS as f64) as i64).translation.vector;
            (p.x, p.y, p.z)
        })
        .collect();
    let root = BitMapBackend::new(path, (1000, 760)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (top, side) = root.split_vertically(420);
    let (x0, x1) = pts.iter().fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p.0), a.1.max(p.0)));
    let (y0, y1) = pts.iter().fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p.1), a.1.max(p.1)));
    let (z0, z1) = pts.iter().fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p.2), a.1.max(p.2)));
    let title = format!(
        "{} seed {}: probe path {:.0} mm at {:.1} mm/s (board frame)",
        world.config.pattern.name(),
        world.config.seed,
        world.trajectory.path_mm,
        world.trajectory.speed_mm_s
    );
    let mut c = ChartBuilder::on(&top)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(50)
        .build_cartesian_2d(x0 - 10.0..x1 + 10.0, y0 - 20.0..y1 + 20.0)
        .map_err(|e| e.to_string())?;
    c.configure_mesh().x_desc("x (mm, along the arm)").y_desc("y (mm)").draw().map_err(|e| e.to_string())?;
    c.draw_series(LineSeries::new(pts.iter().map(|p| (p.0, p.1)), &BLUE)).map_err(|e| e.to_string())?;
    for v in &world.phantom.vessels {
        let line: Vec<(f64, f64)> =
            (0..200).map(|k| x0 - 10.0 + (x1 - x0 + 20.0) * k as f64 / 199.0).map(|x| (x, v.centre(x).0[1])).collect();
        c.draw_series(LineSeries::new(line, &RED))
            .map_err(|e| e.to_string())?
            .label(v.name.clone())
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
    }
    c.configure_series_labels().border_style(BLACK).draw().map_err(|e| e.to_string())?;
    let mut s = ChartBuilder::on(&side)
        .caption("side view: probe face height (z into the board)", ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(50)
        .build_cartesian_2d(x0 - 10.0..x1 + 10.0, z0 - 3.0..z1 + 3.0)
        .map_err(|e| e.to_string())?;
    s.configure_mesh().x_desc("x (mm)").y_desc("z (mm)").draw().map_err(|e| e.to_string())?;
    s.draw_series(LineSeries::new(pts.iter().map(|p| (p.0, p.2)), &BLUE)).map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())?;
    Ok(())
}

/// Draws measured against predicted speckle correlation.
pub fn plot_speckle_curve(points: &[crate::checks::CorrelationPoint], path: &Path) -> Result<(), String> {
    let root = BitMapBackend::new(path, (800, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let dmax = points.iter().map(|p| p.elevation_mm).fold(0.0, f64::max);
    let mut c = ChartBuilder::on(&root)
        .caption("speckle intensity correlation vs elevational distance", ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..dmax, -0.1..1.05)
        .map_err(|e| e.to_string())?;
    c.configure_mesh().x_desc("elevational distance (mm)").y_desc("correlation").draw().map_err(|e| e.to_string())?;
    c.draw_series(LineSeries::new(points.iter().map(|p| (p.elevation_mm, p.predicted)), &BLUE))
        .map_err(|e| e.to_string())?
        .label("predicted exp(-d^2 / 2 sigma_e^2)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
    c.draw_series(points.iter().map(|p| Circle::new((p.elevation_mm, p.measured), 4, RED.filled())))
        .map_err(|e| e.to_string())?
        .label("measured")
        .legend(|(x, y)| Circle::new((x + 10, y), 4, RED.filled()));
    c.configure_series_labels().border_style(BLACK).draw().map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())?;
    Ok(())
}
