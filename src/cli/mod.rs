//! Command-line front end (docs/model.md §5). Each subcommand lives in its own file and returns an
//! exit code; errors are printed here as one line and mapped to exit code 2.

use clap::{Parser, Subcommand};

mod interrupt;
mod iri;
mod matching;
mod numbers;
mod profile;
mod progress;
mod regress;
mod report;
mod response;
mod sensitivity;
mod simulate;
mod study;
mod vehicle;

/// Exit code: success.
pub const EXIT_OK: i32 = 0;
/// Exit code: a check failed (e.g. `regress` found drift).
pub const EXIT_CHECK_FAILED: i32 = 1;
/// Exit code: bad input or runtime error.
pub const EXIT_ERROR: i32 = 2;

/// Whole-Life Pavement Performance Model: flexible-pavement damage under dynamic truck loads,
/// run as seeded, parallel Monte-Carlo parameter studies.
#[derive(Debug, Parser)]
#[command(name = "wlppm", version, about, long_about = None)]
pub struct Cli {
    /// Print only errors.
    #[arg(long, short, global = true, conflicts_with = "verbose", help_heading = "Global options")]
    pub quiet: bool,
    /// Print more detail about what is being done.
    #[arg(long, short, global = true, help_heading = "Global options")]
    pub verbose: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    Response(response::Args),
    Iri(iri::Args),
    Profile(profile::Args),
    Simulate(simulate::Args),
    Plan(study::PlanArgs),
    Run(study::RunArgs),
    Merge(study::MergeArgs),
    Report(report::Args),
    Regress(regress::Args),
    Vehicle(vehicle::Args),
}

/// How chatty the commands should be.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verbosity {
    /// Errors only.
    Quiet,
    /// Normal output.
    Normal,
    /// Extra detail on stderr.
    Verbose,
}

/// Parses the command line, runs the subcommand and returns the process exit code.
pub fn run() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { EXIT_ERROR } else { EXIT_OK };
            let _ = e.print();
            return code;
        }
    };
    let verbosity = if cli.quiet {
        Verbosity::Quiet
    } else if cli.verbose {
        Verbosity::Verbose
    } else {
        Verbosity::Normal
    };
    let result = match cli.command {
        Command::Response(a) => response::run(a, verbosity),
        Command::Iri(a) => iri::run(a, verbosity),
        Command::Profile(a) => profile::run(a, verbosity),
        Command::Simulate(a) => simulate::run(a, verbosity),
        Command::Plan(a) => study::plan(a, verbosity),
        Command::Run(a) => study::run(a, verbosity),
        Command::Merge(a) => study::merge(a, verbosity),
        Command::Report(a) => report::run(a, verbosity),
        Command::Regress(a) => regress::run(a, verbosity),
        Command::Vehicle(a) => vehicle::run(a, verbosity),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            // One line on stderr; chains are joined so the root cause is visible, skipping a
            // cause whose text the message already contains (I/O errors repeat their source).
            let mut msg = String::new();
            for part in e.chain().map(|c| c.to_string()) {
                if !msg.contains(&part) {
                    if !msg.is_empty() {
                        msg.push_str(": ");
                    }
                    msg.push_str(&part);
                }
            }
            eprintln!("error: {}", msg.replace('\n', " "));
            EXIT_ERROR
        }
    }
}
