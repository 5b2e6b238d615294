//! The `wlppm` binary: parses the command line and hands over to [`cli::run`].

mod cli;

fn main() {
    // Rust ignores SIGPIPE, so printing into a closed pipe (`wlppm plan study.toml | head`)
    // would panic; a command-line tool should end quietly like any other filter.
    #[cfg(unix)]
    // SAFETY: called first thing in main, before any thread exists; SIG_DFL is a valid handler.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    std::process::exit(cli::run());
}
