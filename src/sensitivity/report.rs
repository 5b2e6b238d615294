//! The sensitivity study's report.md and figures (plain SVG, written deterministically: the
//! same indices give the same bytes).

use std::fmt::Write as _;
use std::path::Path;

use crate::store;
use crate::Result;

use super::factors::{Dist, Target};
use super::study::{Layout, SensitivityStudy};
use super::tables::{PointSummaryRow, SensitivityRow};

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

fn g(x: f64) -> String {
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

/// Writes `report.md` and `figures/*.svg` of an analysed sensitivity study.
pub fn write(s: &SensitivityStudy, out: &Path, rows: &[SensitivityRow], summary: &[PointSummaryRow]) -> Result<()> {
    let figs = out.join("figures");
    std::fs::create_dir_all(&figs).map_err(|e| crate::Error::io(&figs, e))?;
    let design = s.spec.design.map_or("?", |d| d.name());
    let mut md = String::new();
    let _ = writeln!(md, "# {} — sensitivity study\n", s.name);
    let _ = writeln!(
        md,
        "Design **{design}**: {} points × {} replicates (common random numbers: replicate r has the same road and thickness at every point) = {} realizations; design seed {}.\n",
        s.points(),
        s.plans[0].replicates,
        s.realizations(),
        s.design_seed
    );
    match &s.layout {
        Layout::Morris(d) => {
            let _ = writeln!(md, "Morris: r = {} trajectories on p = {} levels (Δ = {}). μ* is the mean |output change| when a factor moves across its whole range; σ large against μ* means interactions or non-linearity. Intervals: 95 % bootstrap over trajectories.\n", d.r, d.p, g(d.delta));
        }
        Layout::Sobol(d) => {
            let _ = writeln!(md, "Sobol': N = {} base rows (Saltelli A/B/AB on an Owen-scrambled Sobol' sequence); S1 by Saltelli (2010), ST by Jansen; 95 % bootstrap intervals over base rows.\n", d.n);
        }
        Layout::OneAtATime { .. } => {
            let _ = writeln!(md, "One-at-a-time about the base point (point 0); oat_low / oat_high are the lowest and highest output change when the factor alone moves to its other levels.\n");
        }
        Layout::Grid => {
            let _ = writeln!(md, "Full factorial; main_effect_range is the spread of the factor's level means.\n");
        }
    }
    let _ = writeln!(md, "| factor | path | distribution / levels |\n|---|---|---|");
    for f in &s.factors {
        let path = match &f.target {
            Target::Field { path, scale: true, .. } => format!("`{path}` (scale)"),
            Target::Field { path, .. } => format!("`{path}`"),
            Target::PaperL2 => "L2 of Eq 15, L1 by the paper's rule".into(),
        };
        let _ = writeln!(md, "| {} | {} | {} |", f.name, path, describe(&f.dist));
    }
    let _ = writeln!(md);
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
            let share = triple(find(rows, case, output, "(replicate)", "replicate_share"));
            let any = rows.iter().any(|r| &r.case == case && &r.output == output && r.factor != "(replicate)");
            if !any {
                let defined: u32 =
                    summary.iter().filter(|r| &r.case == case && &r.output == output).map(|r| r.defined).sum();
                if defined > 0 {
                    let _ = writeln!(md, "### case {case}, {output}\n\nNot estimated: the output is undefined at some design points (every replicate).\n");
                }
                continue;
            }
            let _ = writeln!(md, "### case {case}, {output} ({})\n", if unit.is_empty() { "—" } else { unit });
            if share.0.is_finite() {
                let _ = writeln!(md, "Replicate randomness (road and thickness realization) is {} of the output variance over the design's (point, replicate) values.\n", ci(share));
            }
            let stem = format!(
                "{}_case{}_{}",
                design,
                case.replace(|c: char| !c.is_ascii_alphanumeric(), "-"),
                output.replace('@', "_at_")
            );
            match &s.layout {
                Layout::Morris(_) => {
                    let mut t: Vec<(String, Estimate, Estimate, Estimate)> = s
                        .factors
                        .iter()
                        .map(|f| {
                            (
                                f.name.clone(),
                                triple(find(rows, case, output, &f.name, "mu_star")),
                                triple(find(rows, case, output, &f.name, "mu")),
                                triple(find(rows, case, output, &f.name, "sigma")),
                            )
                        })
                        .collect();
                    t.sort_by(|a, b| b.1 .0.total_cmp(&a.1 .0));
                    let _ = writeln!(md, "| rank | factor | μ* [95 % CI] | μ | σ |\n|---|---|---|---|---|");
                    for (i, (n, ms, m, sg)) in t.iter().enumerate() {
                        let _ = writeln!(md, "| {} | {} | {} | {} | {} |", i + 1, n, ci(*ms), g(m.0), g(sg.0));
                    }
                    let pts: Vec<(String, f64, f64)> = t.iter().map(|(n, ms, _, sg)| (n.clone(), ms.0, sg.0)).collect();
                    let file = format!("{stem}.svg");
                    store::write_atomic(
                        &figs.join(&file),
                        scatter_svg(&format!("case {case}, {output}: Morris μ*–σ"), &pts).as_bytes(),
                    )?;
                    let _ = writeln!(md, "\n![](figures/{file})\n");
                }
                Layout::Sobol(_) => {
                    let mut t: Vec<(String, Estimate, Estimate)> = s
                        .factors
                        .iter()
                        .map(|f| {
                            (
                                f.name.clone(),
                                triple(find(rows, case, output, &f.name, "S1")),
                                triple(find(rows, case, output, &f.name, "ST")),
                            )
                        })
                        .collect();
                    t.sort_by(|a, b| b.2 .0.total_cmp(&a.2 .0));
                    let _ = writeln!(md, "| rank | factor | S1 [95 % CI] | ST [95 % CI] |\n|---|---|---|---|");
                    for (i, (n, a, b)) in t.iter().enumerate() {
                        let _ = writeln!(md, "| {} | {} | {} | {} |", i + 1, n, ci(*a), ci(*b));
                    }
                    let groups: Bars = t.iter().map(|(n, a, b)| (n.clone(), vec![*a, *b])).collect();
                    let file = format!("{stem}.svg");
                    store::write_atomic(
                        &figs.join(&file),
                        bar_svg(&format!("case {case}, {output}: Sobol' indices"), "index", &["S1", "ST"], &groups)
                            .as_bytes(),
                    )?;
                    let _ = writeln!(md, "\n![](figures/{file})\n");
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
            // Output against each factor: one panel per factor, one dot per design point.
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
    let _ = writeln!(md, "Tables: design.parquet (point, factor, value), point_summary.parquet (mean, median, sd over replicates per point), sensitivity.parquet (output, case, factor, index, value, CI). Each design point's own results are in points/pNNNNN/.");
    store::write_atomic(&out.join("report.md"), md.as_bytes())
}
