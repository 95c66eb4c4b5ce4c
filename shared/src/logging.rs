//! Logging for every sonotrack binary: `tracing` to stderr, warnings shown (a damaged recording
//! read up to its damage, a pose link dropping poses, ...) unless `RUST_LOG` says otherwise.

/// Installs the one subscriber a binary has; call it first in `main`.
pub fn init() {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::builder()
                .with_default_directive(tracing_subscriber::filter::LevelFilter::WARN.into())
                .from_env_lossy(),
        )
        .with_writer(std::io::stderr)
        .init();
}
