//! `wlppm iri` (placeholder until its issue lands).

use super::Verbosity;

/// Arguments of `wlppm iri`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs the subcommand.
pub fn run(_args: Args, _v: Verbosity) -> anyhow::Result<i32> {
    anyhow::bail!("`wlppm iri` is not implemented yet")
}
