//! Library error type.
//!
//! Every error that reaches a user names *what* was wrong (the file and the field path, or the
//! quantity), *why* (the violated constraint) and, where there is one, *the fix*. The binary maps
//! every [`Error`] to exit code 2; `anyhow` is used only at the binary's edge.

use std::path::PathBuf;

/// Result alias used throughout the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong in the library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A value supplied by the user (study file, JSON request, CSV, CLI flag) is invalid.
    #[error("{source_name}: field `{field}`: {problem}{}", fix_suffix(.fix))]
    Input {
        /// Where the value came from: a file path, `<stdin>` or `command line`.
        source_name: String,
        /// Dotted field path, e.g. `layers[1].thickness_m` or `pavement.asphalt.thickness_mm`.
        field: String,
        /// The violated constraint, e.g. "must be > 0, got -0.1".
        problem: String,
        /// How to fix it, if there is a useful hint.
        fix: Option<String>,
    },
    /// Several input problems found at once (validation reports all of them).
    #[error("{}", format_many(.0))]
    Inputs(Vec<Error>),
    /// A file could not be read or written.
    #[error("{}: {source}", .path.display())]
    Io {
        /// The file involved.
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A computation produced a non-finite or otherwise unusable value.
    #[error("numerical failure in {context}: {problem}")]
    Numerical {
        /// Which computation (e.g. "layered-elastic solve, m = 3.2 1/m").
        context: String,
        /// What went wrong.
        problem: String,
    },
}

fn fix_suffix(fix: &Option<String>) -> String {
    match fix {
        Some(f) => format!(" (fix: {f})"),
        None => String::new(),
    }
}

fn format_many(errors: &[Error]) -> String {
    let lines: Vec<String> = errors.iter().map(|e| e.to_string()).collect();
    format!("{} problems:\n  {}", errors.len(), lines.join("\n  "))
}

impl Error {
    /// Shorthand for an [`Error::Input`].
    pub fn input(
        source_name: impl Into<String>,
        field: impl Into<String>,
        problem: impl Into<String>,
        fix: Option<&str>,
    ) -> Self {
        Error::Input {
            source_name: source_name.into(),
            field: field.into(),
            problem: problem.into(),
            fix: fix.map(str::to_owned),
        }
    }

    /// Shorthand for an [`Error::Io`].
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), source }
    }

    /// Shorthand for an [`Error::Numerical`].
    pub fn numerical(context: impl Into<String>, problem: impl Into<String>) -> Self {
        Error::Numerical { context: context.into(), problem: problem.into() }
    }
}

/// A number for a message: at most six significant digits, trailing zeros dropped, so a spacing
/// computed as 0.3/3 prints as `0.1`, not `0.09999999999999999`.
pub fn show_num(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return format!("{x}");
    }
    let mag = x.abs().log10().floor() as i32;
    if !(-4..15).contains(&mag) {
        let s = format!("{x:.5e}");
        let (mantissa, exp) = s.split_once('e').unwrap_or((&s, "0"));
        return format!("{}e{exp}", mantissa.trim_end_matches('0').trim_end_matches('.'));
    }
    let decimals = (5 - mag).max(0) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::show_num;

    #[test]
    fn numbers_in_messages_are_rounded_to_six_significant_digits() {
        assert_eq!(show_num(0.3 / 3.0), "0.1");
        assert_eq!(show_num(0.11665694282380396), "0.116657");
        assert_eq!(show_num(0.3048), "0.3048");
        assert_eq!(show_num(125.0), "125");
        assert_eq!(show_num(-0.15), "-0.15");
        assert_eq!(show_num(1234567.0), "1234567");
        assert_eq!(show_num(0.0), "0");
        assert_eq!(show_num(1.5e-7), "1.5e-7");
    }
}
