//! `wlppm profile` (placeholder until its issue lands).

use super::Verbosity;

/// Arguments of `wlppm profile`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs the subcommand.
pub fn run(_args: Args, _v: Verbosity) -> anyhow::Result<i32> {
    anyhow::bail!("`wlppm profile` is not implemented yet")
}
