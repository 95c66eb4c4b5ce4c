//! `sonotrack-edge`: the edge runtime on the probe holder's board.
//!
//! Today it inspects recordings (what the edge wrote, or the simulator): topics, rates, the frames
//! each device lost, and how much of a damaged file is still readable. Tracking, the live runtime
//! and the links grow here next (see the open issues).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use sonotrack_shared::session::summary::summarize;
use sonotrack_shared::session::Session;

#[derive(Parser)]
#[command(name = "sonotrack-edge", version, about = "sonotrack edge runtime")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Summarise a session recording: per topic the message count, rate, first and last log
    /// time and dropped frames; a damaged file is read up to its last complete chunk.
    Inspect {
        /// The session (.mcap).
        session: PathBuf,
    },
}

fn inspect(path: &std::path::Path) -> Result<bool, String> {
    let report = Session::open_recovering(path).map_err(|e| e.to_string())?;
    let s = &report.session;
    println!(
        "{}: profile {:?}, {} messages on {} topics, {} attachments",
        path.display(),
        s.profile,
        s.messages.len(),
        s.channels.len(),
        s.attachments.len()
    );
    println!("{:<34} {:<44} {:>8} {:>9} {:>8} {:>10}", "topic", "schema", "messages", "rate Hz", "dropped", "span s");
    for t in summarize(s) {
        let span = (t.last_log_time - t.first_log_time) as f64 * 1e-9;
        println!("{:<34} {:<44} {:>8} {:>9.2} {:>8} {:>10.3}", t.topic, t.schema, t.messages, t.rate_hz, t.sequence_gaps, span);
    }
    for a in &s.attachments {
        println!("attachment {} ({}, {} bytes)", a.name, a.media_type, a.data.len());
    }
    match &report.damage {
        Some(e) => {
            eprintln!("damaged: {e}; the {} messages before it were read", s.messages.len());
            Ok(false)
        }
        None => Ok(true),
    }
}

fn main() -> ExitCode {
    tracing_subscriber::fmt().with_env_filter(tracing_subscriber::EnvFilter::from_default_env()).with_writer(std::io::stderr).init();
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Inspect { session } => inspect(session),
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(2),
        Err(e) => {
            eprintln!("sonotrack-edge: {e}");
            ExitCode::FAILURE
        }
    }
}
