//! The sensitivity study's report.md and figures (plain SVG, written deterministically: the
//! same indices give the same bytes).

use std::fmt::Write as _;
use std::path::Path;

use crate::store;
use crate::Result;

use super::analysis::Analysis;
use super::factors::{Dist, Target};
use super::study::{Layout, SensitivityStudy};
use super::tables::{ConvergenceRow, PointSummaryRow, SensitivityRow};

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// A number in four significant digits (— for none).
pub fn g(x: f64) -> String {
    if !x.is_finite() {
        return "—".into();
    }
    let a = x.abs();
    if a == 0.0 {
        return "0".into();
    }
    if !(1e-3..1e6).contains(&a) {
        return format!("{x:.3e}");
    }
    // Four significant digits.
    let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
    let t = format!("{x:.decimals$}");
    if t.contains('.') {
        t.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        t
    }
}

/// One bar group: label, then per series (value, lo, hi).
type Bars = Vec<(String, Vec<(f64, f64, f64)>)>;

/// Horizontal bars with interval whiskers; `series` names the bars of each group.
fn bar_svg(title: &str, xlabel: &str, series: &[&str], groups: &Bars) -> String {
    let colors = ["#1f77b4", "#ff7f0e", "#2ca02c"];
    let (w, left, right, top) = (760.0, 250.0, 30.0, 50.0);
    let row_h = 14.0 * series.len() as f64 + 10.0;
    let h = top + row_h * groups.len() as f64 + 60.0;
    let vals = groups.iter().flat_map(|(_, v)| v.iter().flat_map(|(a, b, c)| [*a, *b, *c])).filter(|x| x.is_finite());
    let (mut lo, mut hi) = vals.fold((0.0f64, 0.0f64), |(l, h), x| (l.min(x), h.max(x)));
    if hi - lo <= 0.0 {
        hi = lo + 1.0;
    }
    let pad = 0.05 * (hi - lo);
    lo -= if lo < 0.0 { pad } else { 0.0 };
    hi += pad;
    let sx = |x: f64| left + (x - lo) / (hi - lo) * (w - left - right);
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12"><rect width="100%" height="100%" fill="white"/><text x="{}" y="22" text-anchor="middle" font-size="14">{}</text>"#,
        w / 2.0,
        esc(title)
    );
    let axis_y = top + row_h * groups.len() as f64;
    let _ = write!(s, r#"<line x1="{0}" y1="{top}" x2="{0}" y2="{axis_y}" stroke="black"/>"#, sx(0.0));
    for t in 0..=4 {
        let x = lo + (hi - lo) * t as f64 / 4.0;
        let _ = write!(
            s,
            r#"<line x1="{0:.1}" y1="{axis_y}" x2="{0:.1}" y2="{1}" stroke="black"/><text x="{0:.1}" y="{2}" text-anchor="middle">{3}</text>"#,
            sx(x),
            axis_y + 5.0,
            axis_y + 18.0,
            g(x)
        );
    }
    let _ = write!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
        (left + w - right) / 2.0,
        axis_y + 38.0,
        esc(xlabel)
    );
    for (i, (label, vals)) in groups.iter().enumerate() {
        let y0 = top + row_h * i as f64 + 5.0;
        let _ =
            write!(s, r#"<text x="{}" y="{}" text-anchor="end">{}</text>"#, left - 6.0, y0 + row_h / 2.0, esc(label));
        for (j, (v, a, b)) in vals.iter().enumerate() {
            if !v.is_finite() {
                continue;
            }
            let y = y0 + 14.0 * j as f64;
            let (x0, x1) = (sx(0.0).min(sx(*v)), sx(0.0).max(sx(*v)));
            let _ = write!(
                s,
                r#"<rect x="{x0:.1}" y="{y:.1}" width="{:.1}" height="11" fill="{}"/>"#,
                (x1 - x0).max(0.5),
                colors[j % 3]
            );
            if a.is_finite() && b.is_finite() {
                let _ = write!(
                    s,
                    r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="black"/>"#,
                    sx(*a),
                    y + 5.5,
                    sx(*b),
                    y + 5.5
                );
            }
        }
    }
    for (j, name) in series.iter().enumerate() {
        let x = left + 120.0 * j as f64;
        let _ = write!(
            s,
            r#"<rect x="{x}" y="{0}" width="10" height="10" fill="{1}"/><text x="{2}" y="{3}">{4}</text>"#,
            h - 14.0,
            colors[j % 3],
            x + 14.0,
            h - 5.0,
            esc(name)
        );
    }
    s.push_str("</svg>\n");
    s
}

/// μ*–σ scatter with labels.
fn scatter_svg(title: &str, points: &[(String, f64, f64)]) -> String {
    let (w, h, m) = (640.0, 480.0, 60.0);
    let xmax = points.iter().map(|p| p.1).filter(|x| x.is_finite()).fold(0.0, f64::max).max(1e-300) * 1.1;
    let ymax = points.iter().map(|p| p.2).filter(|x| x.is_finite()).fold(0.0, f64::max).max(1e-300) * 1.1;
    let sx = |x: f64| m + x / xmax * (w - 2.0 * m);
    let sy = |y: f64| h - m - y / ymax * (h - 2.0 * m);
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12"><rect width="100%" height="100%" fill="white"/><text x="{}" y="22" text-anchor="middle" font-size="14">{}</text>"#,
        w / 2.0,
        esc(title)
    );
    let _ = write!(
        s,
        r#"<line x1="{m}" y1="{0}" x2="{1}" y2="{0}" stroke="black"/><line x1="{m}" y1="{m}" x2="{m}" y2="{0}" stroke="black"/>"#,
        h - m,
        w - m
    );
    for t in 0..=4 {
        let (x, y) = (xmax * t as f64 / 4.0, ymax * t as f64 / 4.0);
        let _ = write!(s, r#"<text x="{:.1}" y="{}" text-anchor="middle">{}</text>"#, sx(x), h - m + 16.0, g(x));
        let _ = write!(s, r#"<text x="{}" y="{:.1}" text-anchor="end">{}</text>"#, m - 4.0, sy(y) + 4.0, g(y));
    }
    let _ = write!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">μ* (mean |elementary effect|)</text>"#,
        w / 2.0,
        h - 18.0
    );
    let _ = write!(s, r#"<text x="16" y="{}" transform="rotate(-90 16 {0})" text-anchor="middle">σ</text>"#, h / 2.0);
    // The σ = μ* line: above it, effects are dominated by interactions or non-linearity.
    let d = xmax.min(ymax);
    let _ = write!(
        s,
        r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#999" stroke-dasharray="4"/>"##,
        sx(0.0),
        sy(0.0),
        sx(d),
        sy(d)
    );
    for (label, x, y) in points.iter().filter(|p| p.1.is_finite() && p.2.is_finite()) {
        let _ = write!(
            s,
            r##"<circle cx="{:.1}" cy="{:.1}" r="4" fill="#1f77b4"/><text x="{:.1}" y="{:.1}">{}</text>"##,
            sx(*x),
            sy(*y),
            sx(*x) + 6.0,
            sy(*y) - 4.0,
            esc(label)
        );
    }
    s.push_str("</svg>\n");
    s
}

/// One panel of the output-against-factor figure: x per point (numeric value, or the level's
/// index for a categorical factor, named by `labels`), y the point's output mean.
struct Panel {
    title: String,
    xs: Vec<f64>,
    labels: Option<Vec<String>>,
    ys: Vec<f64>,
}

/// The x coordinates of factor `k` at every point: its numeric value, or for text values the
/// index of the value among the distinct ones (in order of first appearance), with their names.
fn factor_axis(values: &[Vec<toml::Value>], k: usize) -> (Vec<f64>, Option<Vec<String>>) {
    let numeric = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
    if values.iter().all(|p| numeric(&p[k]).is_some()) {
        return (values.iter().map(|p| numeric(&p[k]).unwrap_or(f64::NAN)).collect(), None);
    }
    let mut names: Vec<String> = Vec::new();
    let xs = values
        .iter()
        .map(|p| {
            let t = super::factors::text(&p[k]);
            let i = names.iter().position(|n| *n == t).unwrap_or_else(|| {
                names.push(t);
                names.len() - 1
            });
            i as f64
        })
        .collect();
    (xs, Some(names))
}

/// Small multiples: one scatter panel per factor, sharing the y axis (the output).
fn panels_svg(title: &str, unit: &str, panels: &[Panel]) -> String {
    let cols = panels.len().clamp(1, 4);
    let rows = panels.len().div_ceil(cols).max(1);
    let (pw, ph, top) = (220.0, 170.0, 40.0);
    let (w, h) = (pw * cols as f64, top + ph * rows as f64);
    let ys = panels.iter().flat_map(|p| p.ys.iter().copied()).filter(|y| y.is_finite());
    let (ymin, ymax) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
    let (ymin, ymax) = if ymin.is_finite() && ymax > ymin { (ymin, ymax) } else { (ymin - 1.0, ymin + 1.0) };
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="11"><rect width="100%" height="100%" fill="white"/><text x="{}" y="20" text-anchor="middle" font-size="14">{}{}</text>"#,
        w / 2.0,
        esc(title),
        if unit.is_empty() { String::new() } else { format!(" ({})", esc(unit)) }
    );
    for (i, p) in panels.iter().enumerate() {
        let (ox, oy) = (pw * (i % cols) as f64, top + ph * (i / cols) as f64);
        let (l, r, t, b) = (ox + 48.0, ox + pw - 10.0, oy + 20.0, oy + ph - 34.0);
        let xs = p.xs.iter().copied().filter(|x| x.is_finite());
        let (xmin, xmax) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
        let (xmin, xmax) = if xmin.is_finite() && xmax > xmin { (xmin, xmax) } else { (xmin - 0.5, xmin + 0.5) };
        let pad = 0.05 * (xmax - xmin);
        let sx = |x: f64| l + (x - xmin + pad) / (xmax - xmin + 2.0 * pad) * (r - l);
        let sy = |y: f64| b - (y - ymin) / (ymax - ymin) * (b - t);
        let _ = write!(
            s,
            r##"<rect x="{l:.1}" y="{t:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="#888"/><text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"##,
            r - l,
            b - t,
            (l + r) / 2.0,
            oy + 14.0,
            esc(&p.title)
        );
        let _ = write!(s, r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#, l - 3.0, b, g(ymin));
        let _ = write!(s, r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#, l - 3.0, t + 8.0, g(ymax));
        match &p.labels {
            Some(names) => {
                for (j, n) in names.iter().enumerate() {
                    let _ = write!(
                        s,
                        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
                        sx(j as f64),
                        b + 13.0,
                        esc(n)
                    );
                }
            }
            None => {
                let _ = write!(s, r#"<text x="{:.1}" y="{:.1}" text-anchor="start">{}</text>"#, l, b + 13.0, g(xmin));
                let _ = write!(s, r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#, r, b + 13.0, g(xmax));
            }
        }
        for (x, y) in p.xs.iter().zip(&p.ys).filter(|(x, y)| x.is_finite() && y.is_finite()) {
            let _ = write!(
                s,
                r##"<circle cx="{:.1}" cy="{:.1}" r="2.5" fill="#1f77b4" fill-opacity="0.6"/>"##,
                sx(*x),
                sy(*y)
            );
        }
    }
    s.push_str("</svg>\n");
    s
}

fn find<'a>(
    rows: &'a [SensitivityRow],
    case: &str,
    output: &str,
    factor: &str,
    index: &str,
) -> Option<&'a SensitivityRow> {
    rows.iter().find(|r| r.case == case && r.output == output && r.factor == factor && r.index == index)
}

/// An estimate and its 95 % confidence bounds: (value, low, high); NaN where absent.
type Estimate = (f64, f64, f64);

fn triple(r: Option<&SensitivityRow>) -> Estimate {
    r.map_or((f64::NAN, f64::NAN, f64::NAN), |r| {
        (r.value.unwrap_or(f64::NAN), r.ci_low.unwrap_or(f64::NAN), r.ci_high.unwrap_or(f64::NAN))
    })
}

fn ci(t: Estimate) -> String {
    if t.1.is_finite() {
        format!("{} [{}, {}]", g(t.0), g(t.1), g(t.2))
    } else {
        g(t.0)
    }
}

fn describe(d: &Dist) -> String {
    match d {
        Dist::Uniform(a, b) => format!("uniform [{}, {}]", g(*a), g(*b)),
        Dist::LogUniform(a, b) => format!("log-uniform [{}, {}]", g(*a), g(*b)),
        Dist::Normal { mean, sd, min, max } => {
            format!("normal({}, {}) in [{}, {}]", g(*mean), g(*sd), g(*min), g(*max))
        }
        Dist::Discrete(v, w) => {
            let vals: Vec<String> = v.iter().map(super::factors::text).collect();
            if w.windows(2).all(|p| (p[0] - p[1]).abs() < 1e-12) {
                format!("levels {}", vals.join(", "))
            } else {
                format!(
                    "discrete {}",
                    vals.iter().zip(w).map(|(v, w)| format!("{v} ({:.2})", w)).collect::<Vec<_>>().join(", ")
                )
            }
        }
    }
}

/// One line of the convergence figure: its name and (N, value, low, high) per base sample size.
type Line = (String, Vec<(f64, f64, f64, f64)>);

/// Indices against the base sample size: one line per column, log2 axis, interval whiskers.
fn convergence_svg(title: &str, lines: &[Line]) -> String {
    let colors =
        ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"];
    let (w, h, l, r, t, b) = (760.0, 420.0, 60.0, 200.0, 40.0, 50.0);
    let pts = lines.iter().flat_map(|(_, v)| v.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64, 1.0f64);
    for &(n, v, lo, hi) in pts {
        x0 = x0.min(n.log2());
        x1 = x1.max(n.log2());
        for y in [v, lo, hi].into_iter().filter(|y| y.is_finite()) {
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    if !x1.is_finite() || x1 <= x0 {
        x0 -= 0.5;
        x1 += 0.5;
    }
    // An index lives in [0, 1]; the axis shows at most half a unit beyond, and clips the
    // whiskers of wider intervals (the table has their ends).
    let (y0, y1) = (y0.max(-0.5), y1.min(1.5));
    let sx = |x: f64| l + (x.log2() - x0) / (x1 - x0) * (w - l - r);
    let sy = |y: f64| h - b - (y.clamp(y0, y1) - y0) / (y1 - y0) * (h - t - b);
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12"><rect width="100%" height="100%" fill="white"/><text x="{}" y="22" text-anchor="middle" font-size="14">{}</text>"#,
        w / 2.0,
        esc(title)
    );
    let _ = write!(
        s,
        r#"<line x1="{l}" y1="{0}" x2="{1}" y2="{0}" stroke="black"/><line x1="{l}" y1="{t}" x2="{l}" y2="{0}" stroke="black"/>"#,
        h - b,
        w - r
    );
    for y in [0.0, 0.5, 1.0].into_iter().filter(|y| (y0..=y1).contains(y)) {
        let _ = write!(
            s,
            r##"<line x1="{l}" y1="{0:.1}" x2="{1}" y2="{0:.1}" stroke="#ccc"/><text x="{2}" y="{3:.1}" text-anchor="end">{4}</text>"##,
            sy(y),
            w - r,
            l - 4.0,
            sy(y) + 4.0,
            g(y)
        );
    }
    let mut ticks: Vec<f64> = lines.iter().flat_map(|(_, v)| v.iter().map(|p| p.0)).collect();
    ticks.sort_by(f64::total_cmp);
    ticks.dedup();
    for n in ticks {
        let _ = write!(s, r#"<text x="{:.1}" y="{}" text-anchor="middle">{}</text>"#, sx(n), h - b + 16.0, g(n));
    }
    let _ = write!(s, r#"<text x="{}" y="{}" text-anchor="middle">base rows N</text>"#, (l + w - r) / 2.0, h - 12.0);
    for (k, (name, v)) in lines.iter().enumerate() {
        let c = colors[k % colors.len()];
        let path: Vec<String> =
            v.iter().filter(|p| p.1.is_finite()).map(|p| format!("{:.1},{:.1}", sx(p.0), sy(p.1))).collect();
        let _ = write!(s, r#"<polyline points="{}" fill="none" stroke="{c}"/>"#, path.join(" "));
        for &(n, y, lo, hi) in v.iter().filter(|p| p.1.is_finite()) {
            let _ = write!(s, r#"<circle cx="{:.1}" cy="{:.1}" r="3" fill="{c}"/>"#, sx(n), sy(y));
            if lo.is_finite() && hi.is_finite() {
                let _ = write!(
                    s,
                    r#"<line x1="{0:.1}" y1="{1:.1}" x2="{0:.1}" y2="{2:.1}" stroke="{c}"/>"#,
                    sx(n) + 2.0 * k as f64 - lines.len() as f64,
                    sy(lo),
                    sy(hi)
                );
            }
        }
        let ly = t + 16.0 * k as f64;
        let _ = write!(
            s,
            r#"<rect x="{}" y="{ly}" width="10" height="10" fill="{c}"/><text x="{}" y="{}">{}</text>"#,
            w - r + 10.0,
            w - r + 24.0,
            ly + 9.0,
            esc(name)
        );
    }
    s.push_str("</svg>\n");
    s
}

fn count_line(a: &Analysis, case: &str, output: &str, replicates: u32) -> String {
    let Some(c) = a.counts.get(&(case.to_owned(), output.to_owned())) else { return String::new() };
    let pct = |n: usize| if c.values > 0 { 100.0 * n as f64 / c.values as f64 } else { 0.0 };
    // The pass counts the censored values are censored at (where they keep one).
    let at = match c.censored_at {
        Some((lo, hi)) if lo == hi => format!(" at {} passes", g(lo)),
        Some((lo, hi)) => format!(" at {} … {} passes", g(lo), g(hi)),
        None => String::new(),
    };
    format!(
        "Values: {} ({} points × {replicates} replicates): **{} censored**{at} ({:.0} %), {} missing; {} of {} points known at every replicate (the points the indices use).",
        c.values,
        c.points,
        c.censored,
        pct(c.censored),
        c.missing,
        c.usable,
        c.points
    )
}

/// Writes `report.md` and `figures/*.svg` of an analysed sensitivity study.
pub fn write(s: &SensitivityStudy, out: &Path, a: &Analysis, summary: &[PointSummaryRow]) -> Result<()> {
    let rows = &a.rows;
    let figs = out.join("figures");
    std::fs::create_dir_all(&figs).map_err(|e| crate::Error::io(&figs, e))?;
    let design = s.spec.design.map_or("?", |d| d.name());
    let level = s.spec.confidence.unwrap_or(super::factors::DEFAULT_CONFIDENCE);
    let pct = format!("{} %", g(100.0 * level));
    let replicates = s.plans[0].replicates;
    let mut md = String::new();
    let _ = writeln!(md, "# {} — sensitivity study\n", s.name);
    let _ = writeln!(
        md,
        "Design **{design}**: {} points × {replicates} replicates (common random numbers: replicate r has the same road and thickness at every point) = {} realizations; design seed {}.\n",
        s.points(),
        s.realizations(),
        s.design_seed
    );
    let _ = writeln!(md, "A point's value is the mean over all its replicates; a point where an output is censored (a life not reached by the pass count its realization ran to, or a PLRF/SE that needs one) or missing at some replicate is left out of that output's indices, never averaged over the other replicates. Lives are also given as restricted lives min(N, horizon) — their mean is the restricted mean life — and as the probabilities p_critical, p_failure of reaching them by the horizon, which no censoring affects. Intervals: {pct} bootstrap, the design's units (trajectories, base rows, points) and the replicates resampled together (Owen's pigeonhole bootstrap).\n");
    let traffic = &s.plans[0].base.traffic;
    if let Some(max) = traffic.max_horizon_passes {
        let _ = writeln!(md, "The horizon extends on demand (traffic.max_horizon_passes): a realization whose critical or failure life is not reached by the horizon, {} passes, runs on until both are, or to {} passes. Lives are therefore censored at {} passes (or where the model-validity stop ended a run), the restricted lives are min(N, {}) — restricted at the extended horizon — and p_critical, p_failure and the values at the end of the run stay those at the horizon, {} passes.\n", g(traffic.horizon_passes), g(max), g(max), g(max), g(traffic.horizon_passes));
    }
    match &s.layout {
        Layout::Morris(d) => {
            let _ = writeln!(md, "Morris: r = {} trajectories on p = {} levels (every step Δ = {}). μ* is the mean |output change| when a factor moves across its whole range; σ large against μ* means interactions or non-linearity.\n", d.r, d.p, g(d.delta));
        }
        Layout::Sobol(d) => {
            let _ = writeln!(md, "Sobol': N = {} base rows (Saltelli A/B/AB{} on an Owen-scrambled Sobol' sequence); S1 by Saltelli (2010), ST by Jansen{}. **Corrected** indices are those of the mean response E[Y | x], with the replicates' noise removed from every variance term (unbiased cross-replicate products; the plain indices of the {replicates}-replicate mean are inflated by that noise); the ranking uses them when there are two or more replicates.\n", d.n, if d.second_order { "/BA" } else { "" }, if d.second_order { ", S2 by Saltelli (2002)" } else { "" });
        }
        Layout::OneAtATime { .. } => {
            let _ = writeln!(md, "One-at-a-time about the base point (point 0); oat_low / oat_high are the lowest and highest output change when the factor alone moves to its other levels.\n");
        }
        Layout::Grid => {
            let _ = writeln!(md, "Full factorial; main_effect_range is the spread of the factor's level means.\n");
        }
        Layout::SpaceFilling => {
            let _ = writeln!(md, "Space-filling points (scrambled Sobol' sequence); no indices.\n");
        }
    }
    let grouped = s.factors.iter().any(|f| f.group.is_some());
    let _ = writeln!(
        md,
        "| factor | path | distribution / levels |{}\n|---|---|---|{}",
        if grouped { " group |" } else { "" },
        if grouped { "---|" } else { "" }
    );
    for f in &s.factors {
        let path = match &f.target {
            Target::Field { path, scale: true, .. } => format!("`{path}` (scale)"),
            Target::Field { path, .. } => format!("`{path}`"),
            Target::PaperL2 => "L2 of Eq 15, L1 by the paper's rule".into(),
            Target::PaperRuleL1 => "every law's L1 by the paper's rule (true) or as the file gives it".into(),
        };
        let group = if grouped { format!(" {} |", f.group.as_deref().unwrap_or("(own)")) } else { String::new() };
        let _ = writeln!(md, "| {} | {} | {} |{group}", f.name, path, describe(&f.dist));
    }
    let _ = writeln!(md);
    if !a.warnings.is_empty() {
        let _ = writeln!(md, "## Warnings\n");
        for w in &a.warnings {
            let _ = writeln!(md, "* {}", esc(w));
        }
        let _ = writeln!(md);
    }
    let names: Vec<String> = super::factors::columns(&s.factors).1;
    let mut cases: Vec<String> = Vec::new();
    let mut outputs: Vec<String> = Vec::new();
    for r in summary {
        if !cases.contains(&r.case) {
            cases.push(r.case.clone());
        }
        if !outputs.contains(&r.output) {
            outputs.push(r.output.clone());
        }
    }
    for case in &cases {
        for output in &outputs {
            let unit = super::qoi::unit_of(output);
            let counts = count_line(a, case, output, replicates);
            let any = rows.iter().any(|r| &r.case == case && &r.output == output && !r.factor.starts_with('('));
            let _ = writeln!(md, "### case {case}, {output} ({})\n", if unit.is_empty() { "—" } else { unit });
            let _ = writeln!(md, "{counts}\n");
            let main = triple(find(rows, case, output, "(realization)", "main_share"));
            let total = triple(find(rows, case, output, "(realization)", "total_share"));
            let design_share = triple(find(rows, case, output, "(design)", "main_share"));
            if total.0.is_finite() {
                let _ = writeln!(md, "Variance over the usable (point, replicate) values, crossed two-way ANOVA: the realization (road and thickness) **{}** alone and **{}** with its interactions with the factors; the design points alone {}.\n", ci(main), ci(total), ci(design_share));
            }
            if !any {
                let _ = writeln!(md, "Not estimated: too few usable points (every point of a trajectory step or base row must be known at every replicate).\n");
                continue;
            }
            let stem = format!(
                "{}_case{}_{}",
                design,
                case.replace(|c: char| !c.is_ascii_alphanumeric(), "-"),
                output.replace('@', "_at_")
            );
            match &s.layout {
                Layout::Morris(_) => {
                    let mut t: Vec<(String, Estimate, Estimate, Estimate, u32)> = s
                        .factors
                        .iter()
                        .map(|f| {
                            let ms = find(rows, case, output, &f.name, "mu_star");
                            (
                                f.name.clone(),
                                triple(ms),
                                triple(find(rows, case, output, &f.name, "mu")),
                                triple(find(rows, case, output, &f.name, "sigma")),
                                ms.map_or(0, |r| r.units),
                            )
                        })
                        .collect();
                    t.sort_by(|a, b| b.1 .0.total_cmp(&a.1 .0));
                    let _ =
                        writeln!(md, "| rank | factor | μ* [{pct} CI] | μ | σ | effects |\n|---|---|---|---|---|---|");
                    for (i, (n, ms, m, sg, e)) in t.iter().enumerate() {
                        let _ = writeln!(md, "| {} | {} | {} | {} | {} | {e} |", i + 1, n, ci(*ms), g(m.0), g(sg.0));
                    }
                    let pts: Vec<(String, f64, f64)> =
                        t.iter().map(|(n, ms, _, sg, _)| (n.clone(), ms.0, sg.0)).collect();
                    let file = format!("{stem}.svg");
                    store::write_atomic(
                        &figs.join(&file),
                        scatter_svg(&format!("case {case}, {output}: Morris μ*–σ"), &pts).as_bytes(),
                    )?;
                    let _ = writeln!(md, "\n![](figures/{file})\n");
                }
                Layout::Sobol(d) => {
                    let corrected =
                        rows.iter().any(|r| &r.case == case && &r.output == output && r.index == "ST_corrected");
                    let (i1, it) = if corrected { ("S1_corrected", "ST_corrected") } else { ("S1", "ST") };
                    let mut t: Vec<(String, Estimate, Estimate, Estimate, Estimate)> = names
                        .iter()
                        .map(|n| {
                            (
                                n.clone(),
                                triple(find(rows, case, output, n, i1)),
                                triple(find(rows, case, output, n, it)),
                                triple(find(rows, case, output, n, "S1")),
                                triple(find(rows, case, output, n, "ST")),
                            )
                        })
                        .collect();
                    t.sort_by(|a, b| b.2 .0.total_cmp(&a.2 .0));
                    let used = find(rows, case, output, "(sum)", "S1").map_or(0, |r| r.units);
                    let _ = writeln!(md, "Indices from {used} of {} base rows.\n", d.n);
                    if corrected {
                        let _ = writeln!(md, "| rank | factor | S1 corrected [{pct} CI] | ST corrected [{pct} CI] | S1 plain | ST plain |\n|---|---|---|---|---|---|");
                        for (i, (n, a1, at, p1, pt)) in t.iter().enumerate() {
                            let _ = writeln!(
                                md,
                                "| {} | {} | {} | {} | {} | {} |",
                                i + 1,
                                n,
                                ci(*a1),
                                ci(*at),
                                ci(*p1),
                                ci(*pt)
                            );
                        }
                    } else {
                        let _ = writeln!(md, "| rank | factor | S1 [{pct} CI] | ST [{pct} CI] |\n|---|---|---|---|");
                        for (i, (n, a1, at, _, _)) in t.iter().enumerate() {
                            let _ = writeln!(md, "| {} | {} | {} | {} |", i + 1, n, ci(*a1), ci(*at));
                        }
                    }
                    let sum = triple(find(rows, case, output, "(sum)", i1));
                    let _ = writeln!(md, "\nΣS1 = {}.\n", ci(sum));
                    let i2 = if corrected { "S2_corrected" } else { "S2" };
                    let mut s2: Vec<(String, Estimate)> = rows
                        .iter()
                        .filter(|r| &r.case == case && &r.output == output && r.index == i2)
                        .map(|r| (r.factor.clone(), triple(Some(r))))
                        .collect();
                    if !s2.is_empty() {
                        s2.sort_by(|a, b| b.1 .0.total_cmp(&a.1 .0));
                        let _ = writeln!(
                            md,
                            "| pair | S2{} [{pct} CI] |\n|---|---|",
                            if corrected { " corrected" } else { "" }
                        );
                        for (n, e) in s2.iter().take(10) {
                            let _ = writeln!(md, "| {n} | {} |", ci(*e));
                        }
                        let _ = writeln!(md);
                    }
                    let groups: Bars = t.iter().map(|(n, a1, at, _, _)| (n.clone(), vec![*a1, *at])).collect();
                    let file = format!("{stem}.svg");
                    store::write_atomic(
                        &figs.join(&file),
                        bar_svg(&format!("case {case}, {output}: Sobol' indices"), "index", &["S1", "ST"], &groups)
                            .as_bytes(),
                    )?;
                    let _ = writeln!(md, "![](figures/{file})\n");
                    write_convergence(
                        &mut md,
                        &figs,
                        &a.convergence,
                        case,
                        output,
                        it,
                        &t.iter().map(|x| x.0.clone()).collect::<Vec<_>>(),
                        &stem,
                        &pct,
                    )?;
                }
                Layout::OneAtATime { .. } => {
                    let mut t: Vec<(String, f64, f64)> = s
                        .factors
                        .iter()
                        .map(|f| {
                            (
                                f.name.clone(),
                                triple(find(rows, case, output, &f.name, "oat_low")).0,
                                triple(find(rows, case, output, &f.name, "oat_high")).0,
                            )
                        })
                        .collect();
                    t.sort_by(|a, b| (b.2 - b.1).total_cmp(&(a.2 - a.1)));
                    let _ = writeln!(md, "| factor | lowest change | highest change |\n|---|---|---|");
                    for (n, lo, hi) in &t {
                        let _ = writeln!(md, "| {n} | {} | {} |", g(*lo), g(*hi));
                    }
                    let groups: Bars = t
                        .iter()
                        .map(|(n, lo, hi)| (n.clone(), vec![(*lo, f64::NAN, f64::NAN), (*hi, f64::NAN, f64::NAN)]))
                        .collect();
                    let file = format!("{stem}.svg");
                    store::write_atomic(
                        &figs.join(&file),
                        bar_svg(
                            &format!("case {case}, {output}: tornado (change from the base)"),
                            unit,
                            &["lowest", "highest"],
                            &groups,
                        )
                        .as_bytes(),
                    )?;
                    let _ = writeln!(md, "\n![](figures/{file})\n");
                }
                Layout::SpaceFilling => {}
                Layout::Grid => {
                    let _ = writeln!(md, "| factor | main-effect range |\n|---|---|");
                    for f in &s.factors {
                        let _ = writeln!(
                            md,
                            "| {} | {} |",
                            f.name,
                            g(triple(find(rows, case, output, &f.name, "main_effect_range")).0)
                        );
                    }
                    let _ = writeln!(md);
                }
            }
            // Output against each factor: one panel per factor, one dot per usable design point.
            let means: Vec<f64> = (0..s.points())
                .map(|pt| {
                    summary
                        .iter()
                        .find(|r| r.point as usize == pt && &r.case == case && &r.output == output)
                        .and_then(|r| r.mean)
                        .unwrap_or(f64::NAN)
                })
                .collect();
            let panels: Vec<Panel> = s
                .factors
                .iter()
                .enumerate()
                .map(|(k, f)| {
                    let (xs, labels) = factor_axis(&s.values, k);
                    Panel { title: f.name.clone(), xs, labels, ys: means.clone() }
                })
                .collect();
            let file = format!("{stem}_scatter.svg");
            store::write_atomic(
                &figs.join(&file),
                panels_svg(&format!("case {case}, {output}: point mean against each factor"), unit, &panels).as_bytes(),
            )?;
            let _ = writeln!(md, "![](figures/{file})\n");
        }
    }
    let _ = writeln!(md, "Tables: design.parquet (point, factor, value), point_summary.parquet (per point: replicates known and censored, mean, median, sd over the replicates), sensitivity.parquet and sensitivity.csv (output, case, factor, index, value, interval, SALib half-width, units used){}, sensitivity.json (the indices per case and output in SALib's layout: names, S1, S1_conf, ST, ST_conf, S2, …; mu, mu_star, sigma, mu_star_conf). Each design point's own results are in points/pNNNNN/.", if matches!(s.layout, Layout::Sobol(_)) { ", convergence.parquet (the indices from the first N/8, N/4, N/2, N base rows)" } else { "" });
    store::write_atomic(&out.join("report.md"), md.as_bytes())
}

/// The convergence table and figure of one (case, output): `index` (ST or ST_corrected, and
/// its S1) at each base sample size, columns in `order`.
#[allow(clippy::too_many_arguments)]
fn write_convergence(
    md: &mut String,
    figs: &Path,
    conv: &[ConvergenceRow],
    case: &str,
    output: &str,
    index: &str,
    order: &[String],
    stem: &str,
    pct: &str,
) -> Result<()> {
    let mine: Vec<&ConvergenceRow> =
        conv.iter().filter(|r| r.case == case && r.output == output && r.index == index).collect();
    let mut sizes: Vec<(u32, u32)> = mine.iter().map(|r| (r.samples, r.rows)).collect();
    sizes.sort();
    sizes.dedup();
    if sizes.len() < 2 {
        return Ok(());
    }
    let cell = |name: &str, n: u32| -> Estimate {
        mine.iter().find(|r| r.factor == name && r.samples == n).map_or((f64::NAN, f64::NAN, f64::NAN), |r| {
            (r.value.unwrap_or(f64::NAN), r.ci_low.unwrap_or(f64::NAN), r.ci_high.unwrap_or(f64::NAN))
        })
    };
    let header: Vec<String> = sizes.iter().map(|(n, used)| format!("N = {n} ({used} rows)")).collect();
    let _ = writeln!(
        md,
        "Convergence of {index} [{pct} CI] (half-width) with the first N base rows:\n\n| factor | {} |\n|---|{}",
        header.join(" | "),
        "---|".repeat(sizes.len())
    );
    for name in order {
        let cells: Vec<String> = sizes
            .iter()
            .map(|&(n, _)| {
                let e = cell(name, n);
                if e.1.is_finite() {
                    format!("{} ({})", ci(e), g((e.2 - e.1) / 2.0))
                } else {
                    ci(e)
                }
            })
            .collect();
        let _ = writeln!(md, "| {name} | {} |", cells.join(" | "));
    }
    let lines: Vec<Line> = order
        .iter()
        .take(10)
        .map(|name| {
            (
                name.clone(),
                sizes
                    .iter()
                    .map(|&(n, _)| {
                        let e = cell(name, n);
                        (f64::from(n), e.0, e.1, e.2)
                    })
                    .collect(),
            )
        })
        .collect();
    let file = format!("{stem}_convergence.svg");
    store::write_atomic(
        &figs.join(&file),
        convergence_svg(&format!("case {case}, {output}: {index} against N"), &lines).as_bytes(),
    )?;
    let _ = writeln!(md, "\n![](figures/{file})\n");
    Ok(())
}
