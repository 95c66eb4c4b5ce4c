//! The binary's commands, one module per group; `main.rs` holds the command line and
//! dispatches. Each command is an adapter: it opens files, devices or the bus, calls the
//! libraries' pure functions, and prints or writes what they return.

pub(crate) mod bench;
pub(crate) mod live;
pub(crate) mod nodes;
pub(crate) mod offline;

use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use crate::ReportArg;

/// Prints a node's report and writes it where asked.
pub(crate) fn finish_node<T: Serialize>(report: &ReportArg, what: &T) -> Result<bool, String> {
    let mut value = serde_json::to_value(what).map_err(|e| e.to_string())?;
    value["cpu_s"] = sonotrack_edge::supervisor::cpu_seconds().into();
    let json = value.to_string();
    eprintln!("{json}");
    if let Some(p) = &report.report {
        std::fs::write(p, &json).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    Ok(true)
}

pub(crate) fn bar(what: &str) -> ProgressBar {
    let pb = ProgressBar::new(0);
    pb.set_style(ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} frames ({eta} left)").unwrap().progress_chars("=> "));
    pb.set_message(what.to_string());
    pb
}

/// `--speed`: a factor on the recorded pace, or `None` for as fast as possible.
pub(crate) fn parse_speed(speed: &str) -> Result<Option<f64>, String> {
    match speed {
        "max" => Ok(None),
        s => match s.parse::<f64>() {
            Ok(v) if v > 0.0 && v.is_finite() => Ok(Some(v)),
            _ => Err(format!("--speed {s}: expected a positive number or max")),
        },
    }
}
