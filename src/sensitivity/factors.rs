//! Factors: a study-file field path with a distribution or a list of levels, and the
//! `[sensitivity]` table that lists them with the design.
//!
//! A factor maps a unit coordinate `u ∈ [0, 1]` (from [`super::design`]) to a value by its
//! quantile function — uniform, log-uniform, normal truncated to `[min, max]`, or discrete
//! values with optional weights (equal weights: "levels") — and writes it into the parsed study
//! tree at its path before the ordinary study-file validation runs, so every design point is
//! checked by the same code as a study file and a bad value is reported with its field path.
//!
//! Paths are the study file's dotted field paths (`pavement.asphalt.thickness_mm`,
//! `damage.cycle_counting`); array entries are `fleets[0]`, or `fleets[*]` for every entry. A
//! path into `fleets[…].vehicles` or `…articulated` expands a preset fleet into its vehicles first, so a factor
//! can reach a preset's suspension. With `scale = true` the factor's value multiplies the value
//! the file has there (a fleet-wide scale on, e.g., every vehicle's damping). The virtual
//! path [`PAPER_L2`] varies the subgrade exponent L2 with L1 from the paper's rule
//! ([`super::l1_rule`]).

use serde::Deserialize;

use crate::study::spec::{self, FieldKind, Tree};
use crate::vehicle::Fleet;
use crate::{Error, Result};

/// Virtual factor path: L2 of Eq 15 for every subgrade law, with L1 from the paper's rule.
pub const PAPER_L2: &str = "subgrade_laws[*].l2_with_paper_l1";

/// Virtual factor path (true / false): every subgrade law's L1 by the paper's rule for its own
/// L2 ([`super::l1_rule`]) instead of the L1 the file gives (the paper's printed pairs).
pub const PAPER_RULE_L1: &str = "subgrade_laws[*].l1_by_paper_rule";

/// The designs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DesignKind {
    /// Full factorial.
    Grid,
    /// Each factor alone about a base point (tornado plots).
    OneAtATime,
    /// Morris trajectories.
    Morris,
    /// Saltelli's A/B/AB scheme on a Sobol' sequence.
    Sobol,
    /// `samples` points of the scrambled Sobol' sequence (history matching's first wave; the
    /// only design that may run several subgrade laws per point).
    SpaceFilling,
}

impl DesignKind {
    /// The name in study files.
    pub fn name(self) -> &'static str {
        match self {
            DesignKind::Grid => "grid",
            DesignKind::OneAtATime => "one-at-a-time",
            DesignKind::Morris => "morris",
            DesignKind::Sobol => "sobol",
            DesignKind::SpaceFilling => "space-filling",
        }
    }
}

/// `[[sensitivity.factors]]` as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FactorSpec {
    /// Field path in the study file.
    pub path: String,
    /// Label in tables and figures (default: the path).
    #[serde(default)]
    pub name: Option<String>,
    /// "uniform" (default with min/max), "log-uniform", "normal" (truncated to [min, max]) or
    /// "discrete" (default with `values`).
    #[serde(default)]
    pub distribution: Option<String>,
    /// Lower bound.
    #[serde(default)]
    pub min: Option<f64>,
    /// Upper bound.
    #[serde(default)]
    pub max: Option<f64>,
    /// Mean of "normal".
    #[serde(default)]
    pub mean: Option<f64>,
    /// Standard deviation of "normal".
    #[serde(default)]
    pub sd: Option<f64>,
    /// Discrete values (numbers, strings or booleans as the field takes).
    #[serde(default)]
    pub values: Option<Vec<toml::Value>>,
    /// Probabilities of `values` (default equal).
    #[serde(default)]
    pub weights: Option<Vec<f64>>,
    /// Multiply the file's value(s) at `path` instead of replacing them.
    #[serde(default)]
    pub scale: bool,
    /// Base value of a one-at-a-time design (default: the file's value, else its default, else the
    /// first of `values`, else the median).
    #[serde(default)]
    pub base: Option<toml::Value>,
    /// Sobol' group: factors with the same group move together and get one index (a factor
    /// without a group is a group of its own).
    #[serde(default)]
    pub group: Option<String>,
}

/// `[sensitivity]` as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensitivitySpec {
    /// "grid", "one-at-a-time", "morris" or "sobol".
    #[serde(default)]
    pub design: Option<DesignKind>,
    /// Morris trajectories r (default 10).
    #[serde(default)]
    pub trajectories: Option<usize>,
    /// Morris grid levels p (default 4); grid levels of a continuous factor (default 3).
    #[serde(default)]
    pub levels: Option<usize>,
    /// Sobol' base sample N (a power of two ≥ [`SOBOL_MIN_N`]).
    #[serde(default)]
    pub samples: Option<usize>,
    /// Sobol': second-order indices too (Saltelli 2002; N·(2D + 2) points instead of N·(D + 2)).
    #[serde(default)]
    pub second_order: bool,
    /// Confidence level of the bootstrap intervals (default 0.95).
    #[serde(default)]
    pub confidence: Option<f64>,
    /// Design and bootstrap seed (default: the study seed).
    #[serde(default)]
    pub seed: Option<u64>,
    /// Bootstrap resamples (default 1000).
    #[serde(default)]
    pub bootstrap: Option<usize>,
    /// Quantities of interest (default: all of [`super::qoi::QOIS`]).
    #[serde(default)]
    pub outputs: Option<Vec<String>>,
    /// Cases whose quantities are analysed (default: every case run).
    #[serde(default)]
    pub cases: Option<Vec<String>>,
    /// Pass counts at which the 95th-percentile rut and fatigue are also outputs
    /// (`rut_p95_mm@N`, `fatigue_p95@N`), read from each realization's `series` rows.
    #[serde(default)]
    pub at_passes: Vec<f64>,
    /// Sobol': a run doubles `samples` (reusing every computed point) until the
    /// [`Self::target_top`] largest total indices of [`Self::target_output`] in
    /// [`Self::target_case`] have interval half-widths at most this ([`super::target`]).
    #[serde(default)]
    pub target_halfwidth: Option<f64>,
    /// The output whose indices `target_halfwidth` watches (default: the first of `outputs`).
    #[serde(default)]
    pub target_output: Option<String>,
    /// The case whose indices `target_halfwidth` watches (default: `criteria.reference_case`).
    #[serde(default)]
    pub target_case: Option<String>,
    /// How many of the largest total indices must be narrow enough (default 3).
    #[serde(default)]
    pub target_top: Option<usize>,
    /// The largest N `target_halfwidth` may double to (default 16 × samples, at most
    /// [`super::design::SOBOL_MAX_N`]).
    #[serde(default)]
    pub max_samples: Option<usize>,
}

/// A factor's distribution (or level list) over its range.
#[derive(Debug, Clone, PartialEq)]
pub enum Dist {
    /// Uniform on [min, max].
    Uniform(f64, f64),
    /// log-uniform on [min, max] (min > 0).
    LogUniform(f64, f64),
    /// Normal(mean, sd) truncated to [min, max].
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        sd: f64,
        /// Lower truncation.
        min: f64,
        /// Upper truncation.
        max: f64,
    },
    /// Discrete values with probabilities summing to 1.
    Discrete(Vec<toml::Value>, Vec<f64>),
}

/// What a factor sets.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// A field path (with its kind); `scale` multiplies the file's value.
    Field {
        /// Dotted path.
        path: String,
        /// Kind of the leaf.
        kind: FieldKind,
        /// Multiply instead of replace.
        scale: bool,
    },
    /// L2 of every subgrade law, L1 by the paper's rule.
    PaperL2,
    /// Every law's L1 by the paper's rule (true) or as the file gives it (false).
    PaperRuleL1,
}

/// Smallest Sobol' base sample. Fewer base rows give intervals that say nothing; the
/// convergence table (sizes N/8 … N of at least two rows) has all four sizes from N = 16.
pub const SOBOL_MIN_N: usize = 8;

/// Default confidence level of the intervals.
pub const DEFAULT_CONFIDENCE: f64 = 0.95;

/// A validated factor.
#[derive(Debug, Clone, PartialEq)]
pub struct Factor {
    /// Label.
    pub name: String,
    /// Sobol' group name, if any.
    pub group: Option<String>,
    /// Where it goes.
    pub target: Target,
    /// Its distribution.
    pub dist: Dist,
    /// Base value for one-at-a-time (as written in the file, or `None`: the median).
    pub base: Option<toml::Value>,
}

/// Inverse of the standard normal CDF (Wichura 1988, algorithm AS 241 PPND16; relative error
/// about 1e-16). The coefficients are the published ones, digit for digit (more digits than an
/// f64 holds; they round to the same numbers).
#[allow(clippy::excessive_precision)]
pub fn normal_quantile(p: f64) -> f64 {
    let q = p - 0.5;
    if q.abs() <= 0.425 {
        let r = 0.180625 - q * q;
        return q
            * (((((((2509.0809287301226727 * r + 33430.575583588128105) * r + 67265.770927008700853) * r
                + 45921.953931549871457)
                * r
                + 13731.693765509461125)
                * r
                + 1971.5909503065514427)
                * r
                + 133.14166789178437745)
                * r
                + 3.387132872796366608)
            / (((((((5226.495278852545925 * r + 28729.085735721942674) * r + 39307.89580009271061) * r
                + 21213.794301586595867)
                * r
                + 5394.1960214247511077)
                * r
                + 687.1870074920579083)
                * r
                + 42.313330701600911252)
                * r
                + 1.0);
    }
    let r0 = if q < 0.0 { p } else { 1.0 - p };
    if r0 <= 0.0 {
        return if q < 0.0 { f64::NEG_INFINITY } else { f64::INFINITY };
    }
    let mut r = (-r0.ln()).sqrt();
    let v = if r <= 5.0 {
        r -= 1.6;
        (((((((7.7454501427834140764e-4 * r + 0.0227238449892691845833) * r + 0.24178072517745061177) * r
            + 1.27045825245236838258)
            * r
            + 3.64784832476320460504)
            * r
            + 5.7694972214606914055)
            * r
            + 4.6303378461565452959)
            * r
            + 1.42343711074968357734)
            / (((((((1.05075007164441684324e-9 * r + 5.475938084995344946e-4) * r + 0.0151986665636164571966) * r
                + 0.14810397642748007459)
                * r
                + 0.68976733498510000455)
                * r
                + 1.6763848301838038494)
                * r
                + 2.05319162663775882187)
                * r
                + 1.0)
    } else {
        r -= 5.0;
        (((((((2.01033439929228813265e-7 * r + 2.71155556874348757815e-5) * r + 0.0012426609473880784386) * r
            + 0.026532189526576123093)
            * r
            + 0.29656057182850489123)
            * r
            + 1.7848265399172913358)
            * r
            + 5.4637849111641143699)
            * r
            + 6.6579046435011037772)
            / (((((((2.04426310338993978564e-15 * r + 1.4215117583164458887e-7) * r + 1.8463183175100546818e-5) * r
                + 7.868691311456132591e-4)
                * r
                + 0.0148753612908506148525)
                * r
                + 0.13692988092273580531)
                * r
                + 0.59983220655588793769)
                * r
                + 1.0)
    };
    if q < 0.0 {
        -v
    } else {
        v
    }
}

/// Standard normal CDF.
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
}

impl Dist {
    /// The value at unit coordinate `u` (the quantile function).
    pub fn quantile(&self, u: f64) -> toml::Value {
        let u = u.clamp(0.0, 1.0);
        match self {
            Dist::Uniform(a, b) => toml::Value::Float(a + u * (b - a)),
            Dist::LogUniform(a, b) => toml::Value::Float((a.ln() + u * (b.ln() - a.ln())).exp()),
            Dist::Normal { mean, sd, min, max } => {
                let (pa, pb) = (normal_cdf((min - mean) / sd), normal_cdf((max - mean) / sd));
                let x = mean + sd * normal_quantile(pa + u * (pb - pa));
                toml::Value::Float(x.clamp(*min, *max))
            }
            Dist::Discrete(values, w) => values[self.index(u, w)].clone(),
        }
    }

    fn index(&self, u: f64, w: &[f64]) -> usize {
        let mut cum = 0.0;
        for (i, wi) in w.iter().enumerate() {
            cum += wi;
            if u <= cum + 1e-12 && (u < cum || i + 1 == w.len() || u == 0.0) {
                return i;
            }
        }
        w.len() - 1
    }

    /// Unit levels of a grid: the centre of each value's probability band (discrete), else
    /// `n` equally spaced coordinates from 0 to 1.
    pub fn grid_levels(&self, n: usize) -> Vec<f64> {
        match self {
            Dist::Discrete(_, w) => {
                let mut cum = 0.0;
                w.iter()
                    .map(|wi| {
                        let c = cum + wi / 2.0;
                        cum += wi;
                        c
                    })
                    .collect()
            }
            _ => (0..n).map(|i| if n == 1 { 0.5 } else { i as f64 / (n - 1) as f64 }).collect(),
        }
    }
}

fn as_f64(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// A number for a field of `kind`: an integer field gets the nearest whole number.
pub fn typed_number(x: f64, kind: FieldKind) -> toml::Value {
    match kind {
        FieldKind::Integer { .. } => toml::Value::Integer(x.round() as i64),
        _ => toml::Value::Float(x),
    }
}

/// The problems found in `[sensitivity]`, reported together.
pub(super) struct Checks<'a> {
    src: &'a str,
    errs: Vec<Error>,
}

impl Checks<'_> {
    pub(super) fn bad(&mut self, field: impl Into<String>, problem: impl Into<String>, fix: Option<String>) {
        self.errs.push(Error::Input {
            source_name: self.src.to_owned(),
            field: field.into(),
            problem: problem.into(),
            fix,
        });
    }
}

/// Parses and checks `[sensitivity]` (its own fields, every factor's path, distribution and
/// values against the schema and the file). Reports every problem at once.
pub fn parse_sensitivity(table: &toml::Value, tree: &Tree, src: &str) -> Result<(SensitivitySpec, Vec<Factor>)> {
    let mut c = Checks { src, errs: Vec::new() };
    let mut t = match table {
        toml::Value::Table(t) => t.clone(),
        _ => {
            c.bad("sensitivity", "must be a table", Some("write it as [sensitivity]".into()));
            return Err(c.errs.pop().expect("one"));
        }
    };
    let raw_factors = t.remove("factors");
    let spec: SensitivitySpec = match SensitivitySpec::deserialize(toml::Value::Table(t)) {
        Ok(s) => s,
        Err(e) => {
            c.bad(
                "sensitivity",
                e.message().replace('\n', " "),
                Some("see the [sensitivity] reference in STUDY_FILE.md".into()),
            );
            return Err(c.errs.pop().expect("one"));
        }
    };
    let mut factors = Vec::new();
    match raw_factors {
        None => {}
        Some(toml::Value::Array(items)) => {
            for (i, item) in items.into_iter().enumerate() {
                let at = format!("sensitivity.factors[{i}]");
                match FactorSpec::deserialize(item) {
                    Ok(f) => {
                        if let Some(f) = check_factor(&mut c, &at, &f, tree) {
                            factors.push(f);
                        }
                    }
                    Err(e) => c.bad(&at, e.message().replace('\n', " "), None),
                }
            }
        }
        Some(_) => c.bad(
            "sensitivity.factors",
            "must be an array of tables",
            Some("write each factor as [[sensitivity.factors]]".into()),
        ),
    }
    let n = factors.len();
    match spec.design {
        None if n > 0 => c.bad(
            "sensitivity.design",
            "is required when factors are given",
            Some("add design = \"morris\" (or \"sobol\", \"grid\", \"one-at-a-time\") to [sensitivity]".into()),
        ),
        None => c.bad(
            "sensitivity.factors",
            "[sensitivity] has no factors",
            Some("add [[sensitivity.factors]] entries with a path, or remove [sensitivity]".into()),
        ),
        Some(_) if n == 0 && c.errs.is_empty() => c.bad(
            "sensitivity.factors",
            "a design needs at least one factor",
            Some("add [[sensitivity.factors]] entries with a path".into()),
        ),
        Some(DesignKind::SpaceFilling) => match spec.samples {
            Some(s) if (1..=1 << 15).contains(&s) && n <= 256 => {}
            _ => c.bad(
                "sensitivity.samples",
                format!(
                    "the space-filling design needs 1 ≤ samples ≤ 32768 and at most 256 factors, got {:?} and {n}",
                    spec.samples
                ),
                Some("add samples = 128 (history matching sets it from [history_matching] waves)".into()),
            ),
        },
        Some(DesignKind::Sobol) => match spec.samples {
            None => c.bad(
                "sensitivity.samples",
                "is required by the sobol design",
                Some("add samples = 256 (a power of two)".into()),
            ),
            Some(s) if !s.is_power_of_two() || !(SOBOL_MIN_N..=super::design::SOBOL_MAX_N).contains(&s) => c.bad(
                "sensitivity.samples",
                format!("must be a power of two from {SOBOL_MIN_N} to {}, got {s}", super::design::SOBOL_MAX_N),
                Some(format!(
                    "use {} (the Sobol' sequence is balanced only on powers of two)",
                    s.clamp(SOBOL_MIN_N, super::design::SOBOL_MAX_N).next_power_of_two()
                )),
            ),
            Some(_) if n > super::design::SOBOL_MAX_FACTORS => c.bad(
                "sensitivity.factors",
                format!("the sobol design supports at most {} factors, got {n}", super::design::SOBOL_MAX_FACTORS),
                None,
            ),
            _ => {}
        },
        Some(DesignKind::Morris) => {
            if spec.trajectories.is_some_and(|r| r < 2) {
                c.bad("sensitivity.trajectories", "must be ≥ 2 (σ needs two effects)", Some("use 10 or more".into()));
            }
            match spec.levels {
                Some(p) if p < 2 => c.bad("sensitivity.levels", "must be ≥ 2", Some("use levels = 4".into())),
                Some(p) if p % 2 == 1 => c.bad(
                    "sensitivity.levels",
                    format!(
                        "the Morris design needs an even number of levels, got {p}: its step Δ = p/(2(p − 1)) lands on the grid only for even p"
                    ),
                    Some(format!("use levels = {}", p + 1)),
                ),
                _ => {}
            }
        }
        Some(_) => {
            if spec.levels.is_some_and(|p| p < 2) {
                c.bad("sensitivity.levels", "must be ≥ 2", Some("use 3".into()));
            }
        }
    }
    let sobol = spec.design == Some(DesignKind::Sobol);
    if spec.second_order && !sobol {
        c.bad(
            "sensitivity.second_order",
            "second-order indices need the sobol design",
            Some("remove second_order, or use design = \"sobol\"".into()),
        );
    }
    if let Some(level) = spec.confidence {
        if !(level > 0.0 && level < 1.0) {
            c.bad(
                "sensitivity.confidence",
                format!("must be a level between 0 and 1, got {level}"),
                Some("use confidence = 0.95".into()),
            );
        }
    }
    for (i, f) in factors.iter().enumerate() {
        if f.group.is_some() && !sobol {
            c.bad(
                format!("sensitivity.factors[{i}].group"),
                "groups need the sobol design",
                Some("remove group, or use design = \"sobol\"".into()),
            );
        }
    }
    super::target::check_spec(&mut c, &spec, sobol);
    if spec.bootstrap.is_some_and(|b| b < 10) {
        c.bad("sensitivity.bootstrap", "must be ≥ 10 resamples", Some("use 1000".into()));
    }
    for (i, p) in spec.at_passes.iter().enumerate() {
        if !(p.is_finite() && *p > 0.0) {
            c.bad(
                format!("sensitivity.at_passes[{i}]"),
                format!("must be a positive pass count, got {p}"),
                Some("e.g. at_passes = [0.5e6, 1.0e6]".into()),
            );
        }
    }
    if let Some(outs) = &spec.outputs {
        for (i, o) in outs.iter().enumerate() {
            if !super::qoi::QOIS.iter().any(|q| q.0 == o) && !super::qoi::at_pass_names(&spec.at_passes).contains(o) {
                let names: Vec<&str> = super::qoi::QOIS.iter().map(|q| q.0).collect();
                c.bad(
                    format!("sensitivity.outputs[{i}]"),
                    format!("unknown output {o:?}"),
                    Some(format!("use some of {}", names.join(", "))),
                );
            }
        }
    }
    let mut names: Vec<&str> = Vec::new();
    for (i, f) in factors.iter().enumerate() {
        if names.contains(&f.name.as_str()) {
            c.bad(
                format!("sensitivity.factors[{i}].name"),
                format!("{:?} names two factors", f.name),
                Some("give each factor its own name".into()),
            );
        }
        names.push(&f.name);
    }
    for (i, f) in factors.iter().enumerate() {
        if let Some(g) = &f.group {
            if factors.iter().any(|o| o.group.is_none() && &o.name == g) {
                c.bad(
                    format!("sensitivity.factors[{i}].group"),
                    format!("group {g:?} has the name of an ungrouped factor (a factor without a group is a group of its own)"),
                    Some("give the group another name".into()),
                );
            }
        }
    }
    match c.errs.len() {
        0 => Ok((spec, factors)),
        1 => Err(c.errs.pop().expect("one")),
        _ => Err(Error::Inputs(c.errs)),
    }
}

/// The design's columns: each factor's group (numbered in order of first appearance; a factor
/// without a group is a group of its own) and the columns' names (group name, or the factor's).
pub fn columns(factors: &[Factor]) -> (Vec<usize>, Vec<String>) {
    let mut names: Vec<String> = Vec::new();
    let of = factors
        .iter()
        .map(|f| {
            let n = f.group.clone().unwrap_or_else(|| f.name.clone());
            names.iter().position(|x| *x == n).unwrap_or_else(|| {
                names.push(n);
                names.len() - 1
            })
        })
        .collect();
    (of, names)
}

/// The `[*]`-generalised form of a path (`fleets[0].x` → `fleets[*].x`).
pub fn generic_path(path: &str) -> String {
    let mut out = String::new();
    let mut in_idx = false;
    for ch in path.chars() {
        match ch {
            '[' => {
                in_idx = true;
                out.push_str("[*]");
            }
            ']' => in_idx = false,
            _ if in_idx => {}
            _ => out.push(ch),
        }
    }
    out
}

fn check_factor(c: &mut Checks<'_>, at: &str, f: &FactorSpec, tree: &Tree) -> Option<Factor> {
    let before = c.errs.len();
    let (target, kind) = if f.path == PAPER_L2 {
        (Target::PaperL2, FieldKind::Number)
    } else if f.path == PAPER_RULE_L1 {
        (Target::PaperRuleL1, FieldKind::Bool)
    } else {
        match spec::field_kind(&f.path) {
            None => {
                let g = generic_path(&f.path);
                let all = spec::leaf_fields();
                let near = all.iter().map(|(p, _, _)| p.as_str()).min_by_key(|p| edit(p, &g)).unwrap_or("");
                c.bad(
                    format!("{at}.path"),
                    format!("{:?} is not a field of the study file", f.path),
                    Some(format!("did you mean {near:?}? `wlppm plan --factors` lists every path")),
                );
                return None;
            }
            Some(FieldKind::Text) => {
                c.bad(
                    format!("{at}.path"),
                    format!("{:?} is a name or file path, which cannot be a factor", f.path),
                    Some("vary a number, a switch or a choice; `wlppm plan --factors` lists them".into()),
                );
                return None;
            }
            Some(k) => (Target::Field { path: f.path.clone(), kind: k, scale: f.scale }, k),
        }
    };
    if f.scale && !matches!(kind, FieldKind::Number) {
        c.bad(format!("{at}.scale"), "only a number field can be scaled", None);
    }
    if f.scale && matches!(target, Target::PaperL2 | Target::PaperRuleL1) {
        c.bad(format!("{at}.scale"), "the paper-rule L2 or L1 cannot be scaled", None);
    }
    if let Target::Field { path, .. } = &target {
        if let Err(e) = resolve(tree, path, true) {
            c.bad(format!("{at}.path"), e, Some("the study file must have the array entry the path names".into()));
        }
    }
    let name = f.name.clone().unwrap_or_else(|| f.path.clone());
    let dist_name =
        f.distribution.clone().unwrap_or_else(|| if f.values.is_some() { "discrete".into() } else { "uniform".into() });
    let numeric = matches!(kind, FieldKind::Number | FieldKind::Integer { .. });
    let range = |c: &mut Checks<'_>| -> Option<(f64, f64)> {
        match (f.min, f.max) {
            (Some(a), Some(b)) if a.is_finite() && b.is_finite() && a < b => Some((a, b)),
            (Some(a), Some(b)) => {
                c.bad(
                    format!("{at}.max"),
                    format!("must be a finite number above min, got min = {a}, max = {b}"),
                    None,
                );
                None
            }
            _ => {
                c.bad(
                    format!("{at}.min"),
                    format!("the {dist_name} distribution needs min and max"),
                    Some("add min = … and max = … (in the field's unit)".into()),
                );
                None
            }
        }
    };
    let dist = match dist_name.as_str() {
        "uniform" | "log-uniform" | "normal" if !numeric => {
            c.bad(
                format!("{at}.distribution"),
                format!("{} is not a number; give its values instead", f.path),
                Some(format!("write values = [ … ] ({})", describe_kind(kind))),
            );
            None
        }
        "uniform" => range(c).map(|(a, b)| Dist::Uniform(a, b)),
        "log-uniform" => match range(c) {
            Some((a, b)) if a > 0.0 => Some(Dist::LogUniform(a, b)),
            Some(_) => {
                c.bad(format!("{at}.min"), "log-uniform needs min > 0", None);
                None
            }
            None => None,
        },
        "normal" => match (range(c), f.mean, f.sd) {
            (Some((a, b)), Some(m), Some(s)) if s > 0.0 && m.is_finite() => {
                Some(Dist::Normal { mean: m, sd: s, min: a, max: b })
            }
            (Some(_), _, _) => {
                c.bad(
                    format!("{at}.sd"),
                    "normal needs a finite mean and sd > 0",
                    Some("add mean = … and sd = …".into()),
                );
                None
            }
            _ => None,
        },
        "discrete" => match &f.values {
            None => {
                c.bad(
                    format!("{at}.values"),
                    "the discrete distribution needs values",
                    Some("add values = [ … ]".into()),
                );
                None
            }
            Some(v) if v.len() < 2 => {
                c.bad(
                    format!("{at}.values"),
                    format!("a factor needs at least two values, got {}", v.len()),
                    Some(format!(
                        "add a second value, or remove the factor and set {} in the study file instead",
                        f.path
                    )),
                );
                None
            }
            Some(v) => {
                let mut vals = Vec::new();
                for (j, x) in v.iter().enumerate() {
                    match check_value(kind, x) {
                        Ok(x) => vals.push(x),
                        Err((problem, fix)) => {
                            c.bad(format!("{at}.values[{j}]"), format!("{problem} for {}", f.path), fix)
                        }
                    }
                }
                let w = match &f.weights {
                    None => vec![1.0 / v.len() as f64; v.len()],
                    Some(w) if w.len() == v.len() && w.iter().all(|x| *x > 0.0 && x.is_finite()) => {
                        let s: f64 = w.iter().sum();
                        w.iter().map(|x| x / s).collect()
                    }
                    Some(_) => {
                        c.bad(format!("{at}.weights"), "must be one positive number per value", None);
                        vec![]
                    }
                };
                Some(Dist::Discrete(vals, w))
            }
        },
        other => {
            c.bad(
                format!("{at}.distribution"),
                format!("unknown distribution {other:?}"),
                Some("use \"uniform\", \"log-uniform\", \"normal\" or \"discrete\"".into()),
            );
            None
        }
    };
    let base = match &f.base {
        None => None,
        Some(b) => match check_value(kind, b) {
            Ok(b) => Some(b),
            Err((problem, fix)) => {
                c.bad(format!("{at}.base"), problem, fix);
                None
            }
        },
    };
    if c.errs.len() > before {
        return None;
    }
    Some(Factor { name, group: f.group.clone(), target, dist: dist?, base })
}

fn describe_kind(kind: FieldKind) -> String {
    match kind {
        FieldKind::Bool => "true and/or false".into(),
        FieldKind::Choice(o) => {
            format!("some of {}", o.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", "))
        }
        _ => "numbers".into(),
    }
}

/// Checks one value for a field of `kind` (the type; ranges are the study validation's).
fn check_value(kind: FieldKind, x: &toml::Value) -> std::result::Result<toml::Value, (String, Option<String>)> {
    use toml::Value as V;
    match (kind, x) {
        (FieldKind::Number, V::Float(_) | V::Integer(_)) => Ok(x.clone()),
        (FieldKind::Integer { min, max }, V::Integer(i)) if (min..=max).contains(i) => Ok(x.clone()),
        (FieldKind::Integer { .. }, _) => Err((format!("must be a whole number, got {}", text(x)), None)),
        (FieldKind::Bool, V::Boolean(_)) => Ok(x.clone()),
        (FieldKind::Choice(o), V::String(s)) if o.contains(&s.as_str()) => Ok(x.clone()),
        (FieldKind::Choice(o), V::String(s)) => Err((
            format!("unknown value {s:?}"),
            Some(format!("use one of {}", o.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", "))),
        )),
        (k, _) => Err((format!("must be {}, got {}", describe_kind(k), text(x)), None)),
    }
}

fn edit(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1];
        for (j, cb) in b.iter().enumerate() {
            cur.push((prev[j] + usize::from(ca != *cb)).min(prev[j + 1] + 1).min(cur[j] + 1));
        }
        prev = cur;
    }
    prev[b.len()]
}

/// One path segment: a name and, for arrays, an index (`None` = every entry).
fn segments(path: &str) -> Vec<(String, Option<Option<usize>>)> {
    path.split('.')
        .map(|s| match s.split_once('[') {
            Some((n, rest)) => {
                let i = rest.trim_end_matches(']');
                (n.to_owned(), Some(if i == "*" { None } else { i.parse().ok() }))
            }
            None => (s.to_owned(), None),
        })
        .collect()
}

/// A preset fleet's vehicle lists as study-file tables: (`vehicles`, `articulated`), each
/// `None` when the preset has no vehicle of that kind.
fn preset_vehicles(name: &str) -> Option<(Option<toml::Value>, Option<toml::Value>)> {
    let fleet = Fleet::preset(name)?;
    let list = |v: serde_json::Value, empty: bool| if empty { Some(None) } else { json_to_toml(v).map(Some) };
    Some((
        list(serde_json::to_value(&fleet.vehicles).ok()?, fleet.vehicles.is_empty())?,
        list(serde_json::to_value(&fleet.articulated).ok()?, fleet.articulated.is_empty())?,
    ))
}

fn json_to_toml(v: serde_json::Value) -> Option<toml::Value> {
    use serde_json::Value as J;
    Some(match v {
        J::Null => return None,
        J::Bool(b) => toml::Value::Boolean(b),
        J::Number(n) => match n.as_i64() {
            Some(i) if !n.is_f64() => toml::Value::Integer(i),
            _ => toml::Value::Float(n.as_f64()?),
        },
        J::String(s) => toml::Value::String(s),
        J::Array(a) => toml::Value::Array(a.into_iter().filter_map(json_to_toml).collect()),
        J::Object(m) => {
            toml::Value::Table(m.into_iter().filter_map(|(k, v)| json_to_toml(v).map(|v| (k, v))).collect())
        }
    })
}

/// Checks that the arrays `path` indexes exist in `tree` (`dry`) or, otherwise, is only used
/// by [`set`]. Returns the problem.
fn resolve(tree: &Tree, path: &str, _dry: bool) -> std::result::Result<(), String> {
    let mut node: Option<&toml::Value> = None;
    let mut table = Some(tree);
    let segs = segments(path);
    for (name, idx) in &segs {
        let here = match (table, node) {
            (Some(t), _) => t.get(name),
            (None, Some(toml::Value::Table(t))) => t.get(name),
            _ => None,
        };
        table = None;
        match idx {
            None => node = here,
            Some(i) => {
                let arr = match here {
                    Some(toml::Value::Array(a)) => a,
                    _ if name == "vehicles" || name == "articulated" => return Ok(()),
                    _ => return Err(format!("the study file has no {name} entries for {path:?}")),
                };
                match i {
                    None if arr.is_empty() => return Err(format!("the study file has no {name} entries")),
                    None => node = arr.first(),
                    Some(i) if *i < arr.len() => node = arr.get(*i),
                    Some(i) => {
                        return Err(format!(
                            "the study file has {} {name} entries, so {name}[{i}] does not exist",
                            arr.len()
                        ))
                    }
                }
            }
        }
        if node.is_none() {
            return Ok(());
        }
    }
    Ok(())
}

/// Sets `value` (or multiplies by it, `scale`) at `path` in `tree`: tables on the way are
/// created, `[*]` reaches every entry, a preset fleet is expanded into its vehicles when the path
/// goes into them. With `scale`, a missing value is an error (nothing to scale).
pub fn set(tree: &mut Tree, path: &str, value: &toml::Value, scale: bool) -> std::result::Result<(), String> {
    let segs = segments(path);
    set_in(tree, &segs, value, scale, path)
}

fn set_in(
    t: &mut Tree,
    segs: &[(String, Option<Option<usize>>)],
    value: &toml::Value,
    scale: bool,
    path: &str,
) -> std::result::Result<(), String> {
    let (name, idx) = &segs[0];
    let rest = &segs[1..];
    // A path into a preset fleet's vehicles: expand the preset.
    if (name == "vehicles" || name == "articulated") && idx.is_some() && !t.contains_key(name.as_str()) {
        if let Some(toml::Value::String(p)) = t.get("preset").cloned() {
            let (v, a) = preset_vehicles(&p).ok_or_else(|| format!("unknown preset {p:?}"))?;
            t.remove("preset");
            for (key, list) in [("vehicles", v), ("articulated", a)] {
                if let Some(list) = list {
                    t.insert(key.into(), list);
                }
            }
        }
    }
    match idx {
        None if rest.is_empty() => {
            let new = if scale {
                let old =
                    t.get(name).and_then(as_f64).ok_or_else(|| format!("{path}: no value in the file to scale"))?;
                toml::Value::Float(old * as_f64(value).unwrap_or(f64::NAN))
            } else {
                value.clone()
            };
            t.insert(name.clone(), new);
            Ok(())
        }
        None => {
            let sub = t.entry(name.clone()).or_insert_with(|| toml::Value::Table(Tree::new()));
            match sub {
                toml::Value::Table(s) => set_in(s, rest, value, scale, path),
                _ => Err(format!("{path}: {name} is not a table")),
            }
        }
        Some(i) => {
            let arr = match t.get_mut(name) {
                Some(toml::Value::Array(a)) => a,
                _ => return Err(format!("{path}: the study file has no {name} entries")),
            };
            let n = arr.len();
            let pick: Vec<usize> = match i {
                None => (0..n).collect(),
                Some(i) if *i < n => vec![*i],
                Some(i) => return Err(format!("{path}: {name}[{i}] does not exist ({n} entries)")),
            };
            for k in pick {
                match &mut arr[k] {
                    toml::Value::Table(s) if !rest.is_empty() => set_in(s, rest, value, scale, path)?,
                    _ => return Err(format!("{path}: {name}[{k}] is not a table")),
                }
            }
            Ok(())
        }
    }
}

/// The value the file (or serde's default) has at `path`, for one-at-a-time base points.
pub fn file_value(tree: &Tree, path: &str) -> Option<toml::Value> {
    let segs = segments(path);
    let mut cur: &toml::Value = tree.get(&segs[0].0)?;
    if let Some(i) = segs[0].1 {
        cur = cur.as_array()?.get(i.unwrap_or(0))?;
    }
    for (name, idx) in &segs[1..] {
        cur = cur.as_table()?.get(name)?;
        if let Some(i) = idx {
            cur = cur.as_array()?.get(i.unwrap_or(0))?;
        }
    }
    Some(cur.clone())
}

/// The default of a path from the schema (serde's default), if it has one.
pub fn default_value(path: &str) -> Option<toml::Value> {
    let g = generic_path(path);
    spec::leaf_fields().into_iter().find(|(p, _, _)| *p == g).and_then(|(_, _, d)| d).and_then(json_to_toml)
}

/// A number from a value (for tables and estimators); booleans and strings have none.
pub fn number(v: &toml::Value) -> Option<f64> {
    as_f64(v)
}

/// A value as text for tables (strings without quotes).
pub fn text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Float(x) => format!("{x}"),
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Boolean(b) => b.to_string(),
        other => serde_json::to_string(other).unwrap_or_default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_quantile_inverts_the_cdf() {
        // Φ⁻¹(0.975) = 1.959963984540054 (tables), Φ⁻¹(0.5) = 0.
        assert!((normal_quantile(0.975) - 1.959963984540054).abs() < 1e-14);
        assert_eq!(normal_quantile(0.5), 0.0);
        for p in [1e-10, 1e-4, 0.02, 0.3, 0.7, 0.99, 1.0 - 1e-9] {
            assert!((normal_cdf(normal_quantile(p)) - p).abs() < 1e-12 * p.max(1e-3), "{p}");
        }
    }

    #[test]
    fn quantiles_of_each_distribution() {
        let f = |v: toml::Value| number(&v).unwrap();
        assert_eq!(f(Dist::Uniform(100.0, 150.0).quantile(0.5)), 125.0);
        assert!((f(Dist::LogUniform(1.0, 100.0).quantile(0.5)) - 10.0).abs() < 1e-12);
        let n = Dist::Normal { mean: 4.0, sd: 1.0, min: 2.0, max: 6.0 };
        assert!((f(n.quantile(0.5)) - 4.0).abs() < 1e-12);
        assert!((f(n.quantile(0.0)) - 2.0).abs() < 1e-12 && (f(n.quantile(1.0)) - 6.0).abs() < 1e-12);
        let d = Dist::Discrete(vec!["peak".into(), "rainflow".into()], vec![0.5, 0.5]);
        assert_eq!(d.quantile(0.0).as_str(), Some("peak"));
        assert_eq!(d.quantile(1.0 / 3.0).as_str(), Some("peak"));
        assert_eq!(d.quantile(2.0 / 3.0).as_str(), Some("rainflow"));
        assert_eq!(d.quantile(1.0).as_str(), Some("rainflow"));
        assert_eq!(d.grid_levels(3), vec![0.25, 0.75]);
    }

    #[test]
    fn set_reaches_tables_arrays_and_presets() {
        let mut t: Tree = toml::from_str("[damage]\n[[fleets]]\nname = \"a\"\npreset = \"minor-road\"\n").unwrap();
        set(&mut t, "damage.fatigue_constant", &toml::Value::Float(-41.0), false).unwrap();
        set(&mut t, "pavement.subgrade.cbr_percent", &toml::Value::Float(6.0), false).unwrap();
        assert_eq!(file_value(&t, "pavement.subgrade.cbr_percent"), Some(toml::Value::Float(6.0)));
        let before = Fleet::minor_road().vehicles[0].suspension.suspension_damping_ns_per_m;
        set(&mut t, "fleets[*].vehicles[*].suspension.suspension_damping_ns_per_m", &toml::Value::Float(2.0), true)
            .unwrap();
        let after = number(&file_value(&t, "fleets[0].vehicles[0].suspension.suspension_damping_ns_per_m").unwrap());
        assert_eq!(after, Some(2.0 * before));
        assert!(set(&mut t, "fleets[3].name", &toml::Value::String("x".into()), false).is_err());
    }
}
