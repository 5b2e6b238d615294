//! `wlppm report DIR` — figures and report.md from a run's Parquet output (placeholder until the
//! front-end issue lands).

use std::path::{Path, PathBuf};

use super::{Verbosity, EXIT_OK};

/// Arguments of `wlppm report`.
#[derive(Debug, clap::Args)]
#[command(about = "Draw figures (PNG, SVG) and report.md from a results directory")]
pub struct Args {
    /// Results directory of `wlppm run` or `wlppm simulate`.
    pub dir: PathBuf,
}

/// Draws the figures and the report of `dir`.
pub fn render(_dir: &Path, _v: Verbosity) -> anyhow::Result<()> {
    Ok(())
}

/// Runs the subcommand.
pub fn run(args: Args, v: Verbosity) -> anyhow::Result<i32> {
    render(&args.dir, v)?;
    Ok(EXIT_OK)
}
