//! `sensitivity.target_halfwidth`: a Sobol' study that runs until its leading indices are known
//! well enough. After each analysis the `target_top` largest total indices of one output and
//! case (the noise-corrected ones when there are replicates, as the report leads with) are
//! read from `sensitivity.json`; while any of their interval half-widths (SALib's `ST_conf`)
//! exceeds the target, N doubles — the Sobol' points are nested, so every computed point is
//! reused and only the new ones run — up to `max_samples`. The study copy in the results
//! directory is rewritten with the N reached, so `wlppm merge`, `--resume` and a reader of the
//! directory see the design that was analysed.

use std::path::Path;

use super::factors::{Checks, SensitivitySpec};
use crate::{Error, Result};

/// Total indices watched when `target_top` is not set.
pub const DEFAULT_TOP: usize = 3;
/// `max_samples` when not set: this many times `samples` (at most the design's largest N).
pub const DEFAULT_GROWTH: usize = 16;

/// Checks the target fields of `[sensitivity]` (the case is checked with the plans).
pub(super) fn check_spec(c: &mut Checks<'_>, spec: &SensitivitySpec, sobol: bool) {
    let set = spec.target_output.is_some()
        || spec.target_case.is_some()
        || spec.target_top.is_some()
        || spec.max_samples.is_some();
    let Some(h) = spec.target_halfwidth else {
        if set {
            c.bad(
                "sensitivity.target_halfwidth",
                "is required by target_output, target_case, target_top and max_samples",
                Some("add target_halfwidth = 0.1, or remove those fields".into()),
            );
        }
        return;
    };
    if !sobol {
        c.bad(
            "sensitivity.target_halfwidth",
            "doubling the sample size needs the sobol design",
            Some("remove target_halfwidth, or use design = \"sobol\"".into()),
        );
        return;
    }
    if !(h.is_finite() && h > 0.0 && h < 1.0) {
        c.bad(
            "sensitivity.target_halfwidth",
            format!("must be an interval half-width between 0 and 1, got {h}"),
            Some("use target_halfwidth = 0.1".into()),
        );
    }
    if let Some(o) = &spec.target_output {
        let listed = spec.outputs.as_ref().is_none_or(|outs| outs.contains(o))
            && (spec.outputs.is_some() || super::qoi::QOIS.iter().any(|q| q.0 == o));
        if !listed {
            c.bad(
                "sensitivity.target_output",
                format!("{o:?} is not one of sensitivity.outputs"),
                Some("name one of sensitivity.outputs, e.g. target_output = \"failure_rmst_passes\"".into()),
            );
        }
    }
    if spec.target_top == Some(0) {
        c.bad("sensitivity.target_top", "must be at least 1", Some(format!("use target_top = {DEFAULT_TOP}")));
    }
    let n = spec.samples.unwrap_or(0);
    if let Some(m) = spec.max_samples {
        if !m.is_power_of_two() || m < n || m > super::design::SOBOL_MAX_N {
            c.bad(
                "sensitivity.max_samples",
                format!("must be a power of two from samples ({n}) to {}, got {m}", super::design::SOBOL_MAX_N),
                Some(format!("use max_samples = {}", max_samples_default(n))),
            );
        }
    }
}

fn max_samples_default(n: usize) -> usize {
    n.saturating_mul(DEFAULT_GROWTH).clamp(n, super::design::SOBOL_MAX_N)
}

/// What a study's target watches, its defaults applied: the analysis (sensitivity.json's
/// `target` record) and the run loop (whether to double) read it from here.
#[derive(Debug, Clone, PartialEq)]
pub struct Watch {
    /// `target_halfwidth`.
    pub halfwidth: f64,
    /// `target_output` (default: the first of `outputs`).
    pub output: String,
    /// `target_case` (default: the reference case).
    pub case: String,
    /// `target_top` (default [`DEFAULT_TOP`]).
    pub top: usize,
    /// The N analysed (`samples`).
    pub samples: usize,
}

impl Watch {
    /// The watch of `spec` (`None` without `target_halfwidth`).
    pub fn of(spec: &SensitivitySpec, reference_case: &str) -> Option<Watch> {
        let output = spec
            .target_output
            .clone()
            .or_else(|| spec.outputs.as_ref().and_then(|o| o.first().cloned()))
            .unwrap_or_else(|| super::qoi::QOIS[0].0.to_owned());
        Some(Watch {
            halfwidth: spec.target_halfwidth?,
            output,
            case: spec.target_case.clone().unwrap_or_else(|| reference_case.to_owned()),
            top: spec.target_top.unwrap_or(DEFAULT_TOP),
            samples: spec.samples.unwrap_or(0),
        })
    }

    /// [`status`] in a `sensitivity.json` document.
    pub fn status(&self, doc: &serde_json::Value) -> Option<Status> {
        status(doc, &self.output, &self.case, self.top, self.halfwidth)
    }

    /// [`Self::status`] of the `sensitivity.json` in `dir`.
    pub fn status_in(&self, dir: &Path) -> Result<Option<Status>> {
        let path = dir.join(super::study::MARKER);
        let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
        let doc: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| Error::numerical(path.display().to_string(), e.to_string()))?;
        Ok(self.status(&doc))
    }

    /// One line for the terminal and the report.
    pub fn describe(&self, status: Option<&Status>) -> String {
        match status {
            Some(st) => st.describe(self.halfwidth, &self.output, &self.case),
            None => format!("{} in case {} has no Sobol' indices", self.output, self.case),
        }
    }
}

/// The N a target asks for after a run at `spec.samples`: the next power of two, or `None`
/// at `max_samples`.
pub fn next_samples(spec: &SensitivitySpec) -> Option<usize> {
    let n = spec.samples?;
    let cap = spec.max_samples.unwrap_or_else(|| max_samples_default(n));
    (2 * n <= cap).then_some(2 * n)
}

/// One watched index.
#[derive(Debug, Clone, PartialEq)]
pub struct Watched {
    /// Factor (or group) name.
    pub name: String,
    /// The total index.
    pub st: f64,
    /// Its interval half-width (NaN where the bootstrap had nothing to resample).
    pub halfwidth: f64,
}

/// What a target found in an analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct Status {
    /// The largest total indices, largest first.
    pub top: Vec<Watched>,
    /// Whether every one of them is at most the target (a NaN half-width is not).
    pub met: bool,
    /// "corrected" or "plain": which indices were read.
    pub which: &'static str,
}

impl Status {
    /// One line for the terminal and the report.
    pub fn describe(&self, target: f64, output: &str, case: &str) -> String {
        let list: Vec<String> =
            self.top.iter().map(|w| format!("{} {:.3} ± {:.3}", w.name, w.st, w.halfwidth)).collect();
        format!(
            "{output} in case {case}: the {} largest {} total indices {} — {} ≤ {target}",
            self.top.len(),
            self.which,
            list.join(", "),
            if self.met { "every half-width" } else { "not every half-width" }
        )
    }
}

/// The target's status from a `sensitivity.json` document: the `top` largest total indices of
/// `output` in `case` and whether their half-widths are at most `target`.
pub fn status(doc: &serde_json::Value, output: &str, case: &str, top: usize, target: f64) -> Option<Status> {
    let rec = doc["results"].as_array()?.iter().find(|r| r["case"] == case && r["output"] == output)?;
    let (set, which) = match rec.get("corrected") {
        Some(c) if c.is_object() => (c, "corrected"),
        _ => (rec, "plain"),
    };
    let names = rec["names"].as_array()?;
    let num = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    let st = set["ST"].as_array()?;
    let conf = set["ST_conf"].as_array()?;
    let mut all: Vec<Watched> = names
        .iter()
        .zip(st.iter().zip(conf))
        .map(|(n, (s, h))| Watched { name: n.as_str().unwrap_or("?").to_owned(), st: num(s), halfwidth: num(h) })
        .collect();
    // Largest first; an undefined index last.
    all.sort_by(|a, b| b.st.partial_cmp(&a.st).unwrap_or_else(|| a.st.is_nan().cmp(&b.st.is_nan())));
    all.truncate(top);
    let met = !all.is_empty() && all.iter().all(|w| w.halfwidth <= target);
    Some(Status { top: all, met, which })
}

/// The study file `text` with `sensitivity.samples` set to `n`: the one `samples = …` line of
/// the `[sensitivity]` table rewritten in place (comments and layout kept) for TOML, the field
/// set for JSON. The result is parsed back and must say `n`.
pub fn with_samples(text: &str, path: &Path, n: usize) -> Result<String> {
    let json = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let out = if json {
        let mut v: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| Error::input(path.display().to_string(), "sensitivity.samples", e.to_string(), None))?;
        v["sensitivity"]["samples"] = serde_json::json!(n);
        serde_json::to_string_pretty(&v).map_err(|e| Error::numerical("study copy", e.to_string()))? + "\n"
    } else {
        rewrite_toml_samples(text, n).ok_or_else(|| {
            Error::input(
                path.display().to_string(),
                "sensitivity.samples",
                "target_halfwidth needs `samples = N` on a line of its own in [sensitivity] to record the N reached",
                Some("write samples = 64 on its own line under [sensitivity]"),
            )
        })?
    };
    let tree = crate::study::spec::parse_tree(&out, path)?;
    let got = tree.get("sensitivity").and_then(|s| s.get("samples")).and_then(|s| s.as_integer());
    if got != Some(n as i64) {
        return Err(Error::numerical("study copy", format!("samples was rewritten to {got:?}, not {n}")));
    }
    Ok(out)
}

fn rewrite_toml_samples(text: &str, n: usize) -> Option<String> {
    let mut inside = false;
    let mut done = false;
    let mut lines = Vec::new();
    for line in text.split_inclusive('\n') {
        let t = line.trim_start();
        if t.starts_with('[') {
            inside = t.starts_with("[sensitivity]");
        }
        let key = t.split('=').next().map(str::trim);
        if inside && !done && key == Some("samples") {
            let end = if line.ends_with('\n') { "\n" } else { "" };
            let comment = line.find('#').map_or(String::new(), |i| format!("  {}", line[i..].trim_end()));
            let indent = &line[..line.len() - t.len()];
            lines.push(format!("{indent}samples = {n}{comment}{end}"));
            done = true;
        } else {
            lines.push(line.to_owned());
        }
    }
    done.then(|| lines.concat())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn doc(st: &[f64], conf: &[f64], corrected: bool) -> serde_json::Value {
        let set = serde_json::json!({"ST": st, "ST_conf": conf});
        let mut rec = serde_json::json!({"case": "3", "output": "failure_rmst_passes",
            "names": ["a", "b", "c", "d"], "ST": [0.0, 0.0, 0.0, 0.0], "ST_conf": [9.0, 9.0, 9.0, 9.0]});
        if corrected {
            rec["corrected"] = set;
        } else {
            rec["ST"] = set["ST"].clone();
            rec["ST_conf"] = set["ST_conf"].clone();
        }
        serde_json::json!({"results": [{"case": "0", "output": "failure_rmst_passes"}, rec]})
    }

    #[test]
    fn the_largest_total_indices_are_watched_and_the_corrected_ones_preferred() {
        // d is the smallest index but the widest: it is not among the top 3.
        let d = doc(&[0.5, 0.1, 0.3, 0.05], &[0.08, 0.02, 0.09, 0.5], true);
        let s = status(&d, "failure_rmst_passes", "3", 3, 0.1).unwrap();
        assert_eq!(s.which, "corrected");
        assert_eq!(s.top.iter().map(|w| w.name.as_str()).collect::<Vec<_>>(), ["a", "c", "b"]);
        assert!(s.met);
        assert!(!status(&d, "failure_rmst_passes", "3", 4, 0.1).unwrap().met);
        assert!(!status(&d, "failure_rmst_passes", "3", 3, 0.085).unwrap().met);
        let plain = doc(&[0.5, 0.1, 0.3, 0.05], &[0.2, 0.02, 0.09, 0.5], false);
        let s = status(&plain, "failure_rmst_passes", "3", 2, 0.1).unwrap();
        assert_eq!((s.which, s.met), ("plain", false));
        assert!(status(&d, "failure_rmst_passes", "2", 3, 0.1).is_none());
    }

    #[test]
    fn an_undefined_half_width_never_meets_the_target() {
        let d = doc(&[0.5, 0.1, f64::NAN, 0.05], &[f64::NAN, 0.02, 0.01, 0.01], true);
        let s = status(&d, "failure_rmst_passes", "3", 1, 0.1).unwrap();
        assert_eq!(s.top[0].name, "a");
        assert!(!s.met);
        // The NaN index sorts last.
        let s = status(&d, "failure_rmst_passes", "3", 4, 0.1).unwrap();
        assert_eq!(s.top[3].name, "c");
    }

    #[test]
    fn samples_double_up_to_the_cap() {
        let spec = |n, m| SensitivitySpec { samples: Some(n), max_samples: m, ..blank() };
        assert_eq!(next_samples(&spec(64, Some(256))), Some(128));
        assert_eq!(next_samples(&spec(256, Some(256))), None);
        assert_eq!(next_samples(&spec(64, None)), Some(128));
        assert_eq!(next_samples(&spec(1024, None)), Some(2048));
        assert_eq!(next_samples(&spec(64 * 16, Some(1024))), None);
    }

    fn blank() -> SensitivitySpec {
        toml::from_str::<SensitivitySpec>("").unwrap()
    }

    #[test]
    fn the_study_copy_records_the_n_reached_and_keeps_everything_else() {
        let text = "[study]\nsamples = 3 # not this one\n\n[sensitivity]\ndesign = \"sobol\"\n  samples = 16   # start\nseed = 2\n\n[[sensitivity.factors]]\nsamples = 7\n";
        let out = with_samples(text, Path::new("s.toml"), 64).unwrap();
        assert_eq!(out, text.replace("  samples = 16   # start", "  samples = 64  # start"));
        let none = "[sensitivity]\ndesign = \"sobol\"\n";
        assert!(with_samples(none, Path::new("s.toml"), 64).is_err());
        let j = r#"{"sensitivity": {"design": "sobol", "samples": 16}}"#;
        let out = with_samples(j, Path::new("s.json"), 32).unwrap();
        assert_eq!(serde_json::from_str::<serde_json::Value>(&out).unwrap()["sensitivity"]["samples"], 32);
    }
}
