//! The sensitivity study's report.md and figures (plain SVG, written deterministically: the
//! same indices give the same bytes).

use std::fmt::Write as _;
use std::path::Path;

use crate::store;
use crate::Result;

use super::factors::{Dist, Target};
use super::qoi::QOIS;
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

fn find<'a>(
    rows: &'a [SensitivityRow],
    case: &str,
    output: &str,
    factor: &str,
    index: &str,
) -> Option<&'a SensitivityRow> {
    rows.iter().find(|r| r.case == case && r.output == output && r.factor == factor && r.index == index)
}

fn triple(r: Option<&SensitivityRow>) -> (f64, f64, f64) {
    r.map_or((f64::NAN, f64::NAN, f64::NAN), |r| {
        (r.value.unwrap_or(f64::NAN), r.ci_low.unwrap_or(f64::NAN), r.ci_high.unwrap_or(f64::NAN))
    })
}

fn ci(t: (f64, f64, f64)) -> String {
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
            let unit = QOIS.iter().find(|q| q.0 == output).map_or("", |q| q.1);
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
            let stem = format!("{}_case{}_{}", design, case.replace(|c: char| !c.is_ascii_alphanumeric(), "-"), output);
            match &s.layout {
                Layout::Morris(_) => {
                    let mut t: Vec<(String, (f64, f64, f64), (f64, f64, f64), (f64, f64, f64))> = s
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
                    let mut t: Vec<(String, (f64, f64, f64), (f64, f64, f64))> = s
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
        }
    }
    let _ = writeln!(md, "Tables: design.parquet (point, factor, value), point_summary.parquet (mean, median, sd over replicates per point), sensitivity.parquet (output, case, factor, index, value, CI). Each design point's own results are in points/pNNNNN/.");
    store::write_atomic(&out.join("report.md"), md.as_bytes())
}
