//! The paper's reported values (docs/model.md §3, from "Modelling Whole-Life Pavement Performance",
//! sections "Simplified case study" and "Parameter study", Figs 6–10) and the side-by-side
//! comparison with a study's results.
//!
//! The paper's values are shown only where the study is recognisably the paper's:
//! by name (`minor_road`, its miniature `smoke`, `simplified_case`) or by its factors (the
//! minor road: cases "0"–"3" with a paper subgrade law (L2, L1) = (3.5, 4.63e6 mm) or
//! (1, 2.47e-3 mm) and a fleet named "minor-road"; the simplified case: a "weak-spots" case or the
//! law (4, 3.31e8 mm) with the "steel-22.5" fleet). Where the study's set-up differs from the
//! paper's (section length, horizon), the report says so next to the comparison.
//!
//! The paper used one realization; the study reports the distribution over replicates. Following
//! docs/model.md §3 the paper's value is one draw of the distribution the replicates sample: it
//! matches when it lies inside the replicates' interquartile range, is "inside the 5–95 % spread
//! only" when plausible but untypical, and the ratio is to the median (robust to the heavy tails
//! of SE and of lives near the horizon); the table shows mean, median, IQR and spread so the
//! reader can judge.

use super::data::{band_at, ReportData};
use super::{fmt_l2, fmt_m, fmt_median_iqr, fmt_mm, fmt_passes, fmt_pct, fmt_spread, fmt_stats};
use crate::aggregate::SummaryStats;

/// Which of the paper's studies a results directory reproduces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PaperStudy {
    /// The minor-road parameter study (Figs 8–10).
    MinorRoad,
    /// The simplified case study (Figs 5–7).
    SimplifiedCase,
}

/// The paper's minor-road values.
pub mod minor_road {
    /// L2 = 3.5 (with L1 = 4.63e6 mm): case 3 fails by rutting after ≈ 0.48 M passes.
    pub const L2_BROWN: f64 = 3.5;
    /// L1 (mm) paired with L2 = 3.5.
    pub const L1_BROWN_MM: f64 = 4.63e6;
    /// Passes to failure of case 3 at L2 = 3.5.
    pub const BROWN_CASE3_FAILURE_PASSES: f64 = 0.48e6;
    /// PLRF (%) of cases 1, 2, 3 at L2 = 3.5.
    pub const BROWN_PLRF: [(&str, f64); 3] = [("1", 48.0), ("2", 58.7), ("3", 66.7)];
    /// SE (%) of cases 0, 1, 2 at L2 = 3.5.
    pub const BROWN_SE: [(&str, f64); 3] = [("0", 63.1), ("1", 28.2), ("2", 16.5)];
    /// L2 = 1 (with L1 = 2.47e-3 mm): case 3 fails by fatigue after ≈ 0.55 M passes.
    pub const L2_LINEAR: f64 = 1.0;
    /// L1 (mm) paired with L2 = 1.
    pub const L1_LINEAR_MM: f64 = 2.47e-3;
    /// Passes to failure of case 3 at L2 = 1.
    pub const LINEAR_CASE3_FAILURE_PASSES: f64 = 0.55e6;
    /// 95th-percentile rut (mm) of case 3 when it fails at L2 = 1.
    pub const LINEAR_CASE3_RUT95_AT_FAILURE_MM: f64 = 1.5;
    /// SE (%) of cases 0, 1, 2 at L2 = 1.
    pub const LINEAR_SE: [(&str, f64); 3] = [("0", 90.6), ("1", 69.4), ("2", 70.9)];
    /// The paper's section length (m) and the horizon needed to see case 3 fail at both laws.
    pub const SECTION_M: f64 = 100.0;
}

/// The paper's simplified-case values.
pub mod simplified {
    /// Mean rut (mm) of the static, uniform, flat case after 20.75 M passes — stated of the
    /// runs without modulus degradation (Fig 7, solid line), hence checked on the study's
    /// `0-no-feedback` case when it has one, and on case 0 (with feedback) as well.
    pub const CASE0_MEAN_RUT_MM: f64 = 20.0;
    /// Share of that rut in the asphalt.
    pub const CASE0_ASPHALT_SHARE: f64 = 0.5;
    /// The pass count of the paper's last profile.
    pub const PASSES: f64 = 20.75e6;
    /// L2 of Fig 7, where the local depression appears.
    pub const L2_DEPRESSION: f64 = 4.0;
    /// L1 (mm) paired with L2 = 4.
    pub const L1_DEPRESSION_MM: f64 = 3.31e8;
    /// Depth of the local depression (mm below the original surface).
    pub const DEPRESSION_DEPTH_MM: f64 = 40.0;
    /// Length of the local depression (m).
    pub const DEPRESSION_LENGTH_M: f64 = 4.0;
    /// The paper's section length (m).
    pub const SECTION_M: f64 = 100.0;
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-30)
}

/// Recognises the paper's studies by name, else by factors (see the module doc).
pub fn recognise(data: &ReportData) -> Option<PaperStudy> {
    match data.study.name.as_str() {
        "minor_road" | "smoke" => return Some(PaperStudy::MinorRoad),
        "simplified_case" => return Some(PaperStudy::SimplifiedCase),
        _ => {}
    }
    let has_case = |c: &str| data.groups.iter().any(|g| g.case == c);
    let has_fleet = |f: &str| data.groups.iter().any(|g| g.fleet == f);
    let has_law = |l2: f64, l1: f64| data.groups.iter().any(|g| close(g.l2, l2) && close(g.l1_mm, l1));
    use minor_road as m;
    if ["0", "1", "2", "3"].iter().all(|c| has_case(c))
        && has_fleet("minor-road")
        && (has_law(m::L2_BROWN, m::L1_BROWN_MM) || has_law(m::L2_LINEAR, m::L1_LINEAR_MM))
    {
        return Some(PaperStudy::MinorRoad);
    }
    if has_case("weak-spots")
        || (has_fleet("steel-22.5") && has_law(simplified::L2_DEPRESSION, simplified::L1_DEPRESSION_MM))
    {
        return Some(PaperStudy::SimplifiedCase);
    }
    None
}

/// One row of the comparison table.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// Which part of the study (e.g. "minor road, L2 = 3.5").
    pub setting: String,
    /// The quantity compared.
    pub quantity: String,
    /// The paper's value as text.
    pub paper: String,
    /// This study's value as text (mean [95 % CI], or the single value).
    pub ours: String,
    /// This study's median and interquartile range over replicates ("median [q25 – q75]"), or
    /// "–".
    pub middle: String,
    /// This study's 5–95 % spread over replicates, or "–".
    pub spread: String,
    /// Verdict: "matches (inside the IQR)", "inside the 5–95 % spread only", "outside the 5–95 %
    /// spread" (each with median / paper), "agrees", "differs", or "not reached".
    pub verdict: String,
}

/// Differences between the study's set-up and the paper's that make the comparison indicative
/// only (empty when the set-ups agree or the study copy is absent).
pub fn caveats(data: &ReportData, which: PaperStudy) -> Vec<String> {
    let mut out = Vec::new();
    let Some(f) = &data.study.file else { return out };
    let (section, name) = match which {
        PaperStudy::MinorRoad => (minor_road::SECTION_M, "minor road"),
        PaperStudy::SimplifiedCase => (simplified::SECTION_M, "simplified case"),
    };
    if !close(f.section.length_m, section) {
        out.push(format!("section {} m long (the paper's {name}: {} m)", f.section.length_m, section));
    }
    {
        let h = f.traffic.horizon_passes;
        if which == PaperStudy::MinorRoad && h < minor_road::LINEAR_CASE3_FAILURE_PASSES {
            out.push(format!(
                "horizon {} passes, shorter than the paper's case-3 lives (0.48 M and 0.55 M): lives beyond it are not reached",
                fmt_passes(h)
            ));
        }
        if which == PaperStudy::SimplifiedCase && h < simplified::PASSES * (1.0 - 1e-9) {
            out.push(format!("horizon {} passes (the paper: 20.75 M)", fmt_passes(h)));
        }
    }
    out
}

/// How far the median may be from the paper's value for a "matches" verdict (a fraction of the
/// paper's value). A reading tolerance for the report's wording, not a model parameter: a
/// heavy-tailed statistic (SE) can have an interquartile range hundreds of points wide, which
/// holds the paper's value while a typical replicate is twice it.
pub const MEDIAN_MATCH_TOLERANCE: f64 = 0.25;

/// The verdict on one statistic against the paper's single value. The paper ran one
/// realization, so its value is one draw of the distribution the replicates sample: it
/// "matches" when it lies inside the interquartile range (where half the replicates fall) and
/// the median is within [`MEDIAN_MATCH_TOLERANCE`] of it; "inside a wide IQR only" when the
/// IQR holds it but the median is far off; "inside the 5–95 % spread only" when it is a
/// plausible but untypical draw; "outside" otherwise. The ratio is taken to the median, which a
/// heavy tail (one replicate whose reference case barely fails gives SE −900 %) does not drag
/// the way it drags the mean.
fn verdict_stats(s: &SummaryStats, paper: f64) -> String {
    let inside = |lo: f64, hi: f64| paper >= lo && paper <= hi;
    match (s.p05, s.p95, s.median) {
        (Some(lo), Some(hi), Some(m)) if s.n >= 2 => {
            let near = (m / paper - 1.0).abs() <= MEDIAN_MATCH_TOLERANCE;
            let side = match (s.q25, s.q75) {
                (Some(a), Some(b)) if inside(a, b) && near => "matches (inside the IQR, median within 25 %)",
                (Some(a), Some(b)) if inside(a, b) => "inside a wide IQR only, the median is far off",
                (Some(_), Some(_)) if inside(lo, hi) => "inside the 5–95 % spread only",
                // A summary written before the quartiles existed.
                _ if inside(lo, hi) => "inside the 5–95 % spread",
                _ => "outside the 5–95 % spread",
            };
            format!("{side}; median / paper = {:.2}", m / paper)
        }
        (_, _, Some(m)) => format!("ours / paper = {:.2}", m / paper),
        _ => "not reached".to_owned(),
    }
}

/// Why a group's PLRF (Eq 18) or SE (Eq 19) is undefined in every replicate.
pub fn undefined_because(data: &ReportData, g: &crate::aggregate::GroupSummary, plrf: bool) -> String {
    let c = &data.study.criteria;
    let same_panel = |o: &&crate::aggregate::GroupSummary| {
        o.l2.to_bits() == g.l2.to_bits() && o.l1_mm.to_bits() == g.l1_mm.to_bits() && o.fleet == g.fleet
    };
    let other = |name: &str| data.groups.iter().filter(same_panel).find(|o| o.case == name);
    if g.replicates == 0 {
        return "no replicate finished".to_owned();
    }
    if plrf {
        let base = &c.baseline_case;
        if &g.case == base {
            return "the baseline case itself: Eq 18 compares the others with it".to_owned();
        }
        match other(base) {
            None => format!("baseline {} is not in this study", super::case_label(base)),
            Some(b) if b.critical_passes.n == 0 => {
                format!("{} never reaches critical within the horizon", super::case_label(base))
            }
            _ if g.critical_passes.n == 0 => "never reaches critical within the horizon".to_owned(),
            _ => "no replicate reaches critical in both cases".to_owned(),
        }
    } else {
        let reference = &c.reference_case;
        if &g.case == reference {
            return "the reference case itself: Eq 19 compares the others with it".to_owned();
        }
        match other(reference) {
            None => format!("reference {} is not in this study", super::case_label(reference)),
            Some(r) if r.failure_passes.n == 0 => {
                format!("{} never fails within the horizon", super::case_label(reference))
            }
            _ => "undefined in every replicate".to_owned(),
        }
    }
}

/// The comparison rows for a recognised study (see [`recognise`]).
pub fn comparisons(data: &ReportData, which: PaperStudy) -> Vec<Comparison> {
    match which {
        PaperStudy::MinorRoad => minor_road_rows(data),
        PaperStudy::SimplifiedCase => simplified_rows(data),
    }
}

fn group<'a>(
    data: &'a ReportData,
    l2: f64,
    l1: f64,
    case: &str,
) -> Option<(usize, &'a crate::aggregate::GroupSummary)> {
    data.groups.iter().enumerate().find(|(_, g)| close(g.l2, l2) && close(g.l1_mm, l1) && g.case == case)
}

fn minor_road_rows(data: &ReportData) -> Vec<Comparison> {
    use minor_road as m;
    let mut rows = Vec::new();
    let laws = [(m::L2_BROWN, m::L1_BROWN_MM), (m::L2_LINEAR, m::L1_LINEAR_MM)];
    for (l2, l1) in laws {
        let setting = format!("minor road, L2 = {}", fmt_l2(l2));
        let brown = close(l2, m::L2_BROWN);
        if let Some((_, g)) = group(data, l2, l1, "3") {
            let (mode, passes) = if brown {
                ("rut", m::BROWN_CASE3_FAILURE_PASSES)
            } else {
                ("fatigue", m::LINEAR_CASE3_FAILURE_PASSES)
            };
            let ours_mode = g.failure_mode.map(|f| f.as_str()).unwrap_or("none within the horizon");
            rows.push(Comparison {
                setting: setting.clone(),
                quantity: "case 3: failure mode (most replicates)".to_owned(),
                paper: mode.to_owned(),
                ours: format!(
                    "{ours_mode} ({} of {} replicates failed within the horizon)",
                    g.failure_passes.n, g.replicates
                ),
                middle: "–".to_owned(),
                spread: "–".to_owned(),
                verdict: if ours_mode == mode { "agrees" } else { "differs" }.to_owned(),
            });
            rows.push(Comparison {
                setting: setting.clone(),
                quantity: "case 3: passes to failure".to_owned(),
                paper: format!("≈ {}", fmt_passes(passes)),
                ours: fmt_stats(&g.failure_passes, &fmt_m, " M"),
                middle: fmt_median_iqr(&g.failure_passes, &fmt_m, " M"),
                spread: fmt_spread(&g.failure_passes, &fmt_m, " M"),
                verdict: verdict_stats(&g.failure_passes, passes),
            });
            if !brown {
                let curve = data
                    .curves
                    .iter()
                    .find(|c| close(c.l2, l2) && close(c.l1_mm, l1) && c.case == "3" && c.fleet == g.fleet);
                let at = g.failure_passes.mean;
                let value = curve.zip(at).and_then(|(c, at)| band_at(&c.passes, &c.rut_p95_mm, at));
                let paper = m::LINEAR_CASE3_RUT95_AT_FAILURE_MM;
                rows.push(Comparison {
                    setting: setting.clone(),
                    quantity: "case 3: rut95 at its mean failure life (median of the replicate band)".to_owned(),
                    paper: format!("≈ {} mm", fmt_mm(paper)),
                    ours: value.map(|v| format!("{} mm", fmt_mm(v.0))).unwrap_or_else(|| "not reached".to_owned()),
                    middle: "–".to_owned(),
                    spread: value
                        .filter(|_| curve.is_some_and(|c| c.replicates >= 2))
                        .map(|v| format!("{} – {} mm", fmt_mm(v.1), fmt_mm(v.2)))
                        .unwrap_or_else(|| "–".to_owned()),
                    verdict: match value {
                        Some((med, lo, hi)) if curve.is_some_and(|c| c.replicates >= 2) => {
                            let side = if paper >= lo && paper <= hi {
                                "inside the 5–95 % band"
                            } else {
                                "outside the 5–95 % band"
                            };
                            format!("{side}; median / paper = {:.2}", med / paper)
                        }
                        Some((med, _, _)) => format!("ours / paper = {:.2}", med / paper),
                        None => "not reached".to_owned(),
                    },
                });
            }
        }
        if brown {
            for (case, paper) in m::BROWN_PLRF {
                if let Some((_, g)) = group(data, l2, l1, case) {
                    let why = undefined_because(data, g, true);
                    rows.push(metric_row(
                        &setting,
                        &format!("case {case}: PLRF (Eq 18)"),
                        &g.plrf_percent,
                        paper,
                        &why,
                    ));
                }
            }
        }
        let se = if brown { m::BROWN_SE } else { m::LINEAR_SE };
        for (case, paper) in se {
            if let Some((_, g)) = group(data, l2, l1, case) {
                let why = undefined_because(data, g, false);
                rows.push(metric_row(&setting, &format!("case {case}: SE (Eq 19)"), &g.se_percent, paper, &why));
            }
        }
    }
    rows
}

fn metric_row(setting: &str, quantity: &str, s: &SummaryStats, paper: f64, why: &str) -> Comparison {
    Comparison {
        setting: setting.to_owned(),
        quantity: quantity.to_owned(),
        paper: format!("{} %", fmt_pct(paper)),
        ours: fmt_stats(s, &fmt_pct, " %"),
        middle: fmt_median_iqr(s, &fmt_pct, " %"),
        spread: fmt_spread(s, &fmt_pct, " %"),
        verdict: if s.n == 0 { format!("not reached ({why})") } else { verdict_stats(s, paper) },
    }
}

/// The local depression of a final profile: the deepest point, its extent and its thickness.
#[derive(Debug, Clone, PartialEq)]
pub struct Depression {
    /// Pass count of the profile.
    pub passes: f64,
    /// Largest rut depth (mm below the original surface).
    pub depth_mm: f64,
    /// Median rut over the section (the "static" rut, mm).
    pub median_rut_mm: f64,
    /// Where the deepest point is (m).
    pub x_m: f64,
    /// Length (m) of the contiguous stretch around the deepest point that is deeper than half-way
    /// between the median rut and the deepest point (full width at half the excess depth).
    pub length_m: f64,
    /// Asphalt thickness (mm) at the deepest point.
    pub thickness_mm: f64,
    /// Thinnest asphalt (mm) anywhere in the section.
    pub thinnest_mm: f64,
    /// Rank of the deepest point's thickness among the distinct thickness levels (0 = thinnest).
    pub level_rank: usize,
    /// Number of distinct thickness levels in the section.
    pub levels: usize,
}

/// The depression of (`l2`, `case`)'s last profile snapshot in `data.profiles`.
pub fn depression(data: &ReportData, l2: f64, l1: f64, case: &str) -> Option<Depression> {
    let rows: Vec<_> =
        data.profiles.iter().filter(|r| close(r.l2, l2) && close(r.l1_mm, l1) && r.case == case).collect();
    let last = rows.iter().map(|r| r.passes).fold(f64::NAN, f64::max);
    if !last.is_finite() {
        return None;
    }
    let mut pts: Vec<_> = rows.into_iter().filter(|r| r.passes == last).collect();
    pts.sort_by(|a, b| a.x_m.total_cmp(&b.x_m));
    if pts.len() < 3 {
        return None;
    }
    let ruts: Vec<f64> = pts.iter().map(|r| r.rut_mm).collect();
    let median = crate::aggregate::percentile(&ruts, 50.0).ok().flatten()?;
    let (imax, &depth) = ruts.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    let half = median + 0.5 * (depth - median);
    let (mut lo, mut hi) = (imax, imax);
    while lo > 0 && ruts[lo - 1] >= half {
        lo -= 1;
    }
    while hi + 1 < ruts.len() && ruts[hi + 1] >= half {
        hi += 1;
    }
    let dx = if pts.len() > 1 { (pts[pts.len() - 1].x_m - pts[0].x_m) / (pts.len() - 1) as f64 } else { 0.0 };
    let mut levels: Vec<f64> = pts.iter().map(|r| r.thickness_m).collect();
    levels.sort_by(f64::total_cmp);
    levels.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    let t = pts[imax].thickness_m;
    let rank = levels.iter().position(|&l| (l - t).abs() < 1e-9).unwrap_or(0);
    Some(Depression {
        passes: last,
        depth_mm: depth,
        median_rut_mm: median,
        x_m: pts[imax].x_m,
        length_m: (hi - lo + 1) as f64 * dx,
        thickness_mm: t * 1e3,
        thinnest_mm: levels.first().copied().unwrap_or(t) * 1e3,
        level_rank: rank,
        levels: levels.len(),
    })
}

fn simplified_rows(data: &ReportData) -> Vec<Comparison> {
    use simplified as s;
    let mut rows = Vec::new();
    let mut laws: Vec<(f64, f64)> = Vec::new();
    for g in &data.groups {
        if !laws.iter().any(|&(a, b)| close(a, g.l2) && close(b, g.l1_mm)) {
            laws.push((g.l2, g.l1_mm));
        }
    }
    for &(l2, l1) in &laws {
        let setting = format!("simplified case, L2 = {}", fmt_l2(l2));
        for (case, label) in [
            ("0-no-feedback", "case 0 without modulus feedback (static, uniform, flat)"),
            ("0", "case 0 with modulus feedback (static, uniform, flat)"),
        ] {
            let Some((i, _)) = group(data, l2, l1, case) else { continue };
            if let Some(f) = &data.finals[i] {
                let at = f.passes.mean.map(fmt_passes).unwrap_or_default();
                rows.push(Comparison {
                    setting: setting.clone(),
                    quantity: format!("{label}: mean rut after {at} passes"),
                    paper: format!("≈ {} mm after 20.75 M", fmt_mm(s::CASE0_MEAN_RUT_MM)),
                    ours: fmt_stats(&f.rut_mean_mm, &fmt_mm, " mm"),
                    middle: fmt_median_iqr(&f.rut_mean_mm, &fmt_mm, " mm"),
                    spread: fmt_spread(&f.rut_mean_mm, &fmt_mm, " mm"),
                    verdict: verdict_stats(&f.rut_mean_mm, s::CASE0_MEAN_RUT_MM),
                });
                if let (Some(a), Some(t)) = (f.rut_asphalt_mean_mm.mean, f.rut_mean_mm.mean) {
                    if t > 0.0 {
                        rows.push(Comparison {
                            setting: setting.clone(),
                            quantity: format!("{label}: share of the mean rut in the asphalt"),
                            paper: "≈ half".to_owned(),
                            ours: format!("{} % ({} of {} mm)", fmt_pct(100.0 * a / t), fmt_mm(a), fmt_mm(t)),
                            middle: "–".to_owned(),
                            spread: "–".to_owned(),
                            verdict: format!("ours / paper = {:.2}", (a / t) / s::CASE0_ASPHALT_SHARE),
                        });
                    }
                }
            }
        }
        if close(l2, s::L2_DEPRESSION) {
            for case in ["weak-spots-no-feedback", "weak-spots"] {
                let Some(d) = depression(data, l2, l1, case) else { continue };
                let q = format!("{case} after {} passes: local depression", fmt_passes(d.passes));
                rows.push(Comparison {
                    setting: setting.clone(),
                    quantity: format!("{q}: depth (largest rut)"),
                    paper: format!("≈ {} mm", fmt_mm(s::DEPRESSION_DEPTH_MM)),
                    ours: format!(
                        "{} mm at x = {:.1} m (median rut {} mm)",
                        fmt_mm(d.depth_mm),
                        d.x_m,
                        fmt_mm(d.median_rut_mm)
                    ),
                    middle: "–".to_owned(),
                    spread: "–".to_owned(),
                    verdict: format!("ours / paper = {:.2}", d.depth_mm / s::DEPRESSION_DEPTH_MM),
                });
                rows.push(Comparison {
                    setting: setting.clone(),
                    quantity: format!("{q}: length (width at half its depth below the median rut)"),
                    paper: format!("≈ {} m", s::DEPRESSION_LENGTH_M),
                    ours: format!("{:.1} m", d.length_m),
                    middle: "–".to_owned(),
                    spread: "–".to_owned(),
                    verdict: format!("ours / paper = {:.2}", d.length_m / s::DEPRESSION_LENGTH_M),
                });
                rows.push(Comparison {
                    setting: setting.clone(),
                    quantity: format!("{q}: asphalt thickness at its deepest point"),
                    paper: "where the asphalt is thinnest".to_owned(),
                    ours: format!(
                        "{:.1} mm, level {} of {} from the thinnest (thinnest {:.1} mm)",
                        d.thickness_mm,
                        d.level_rank + 1,
                        d.levels,
                        d.thinnest_mm
                    ),
                    middle: "–".to_owned(),
                    spread: "–".to_owned(),
                    verdict: if d.level_rank == 0 { "agrees" } else { "differs" }.to_owned(),
                });
            }
        }
        if close(l2, 1.0) {
            let a = group(data, l2, l1, "weak-spots").and_then(|(i, _)| data.finals[i].as_ref());
            let b = group(data, l2, l1, "weak-spots-no-feedback").and_then(|(i, _)| data.finals[i].as_ref());
            if let (Some(a), Some(b)) = (a, b) {
                if let (Some(with), Some(without)) = (a.rut_p95_mm.mean, b.rut_p95_mm.mean) {
                    let rel = if without.abs() > 0.0 { 100.0 * (with - without) / without } else { 0.0 };
                    rows.push(Comparison {
                        setting: setting.clone(),
                        quantity: "effect of modulus feedback: final rut95, weak-spots vs weak-spots-no-feedback"
                            .to_owned(),
                        paper: "virtually no effect".to_owned(),
                        ours: format!("{} vs {} mm ({:+.1} %)", fmt_mm(with), fmt_mm(without), rel),
                        middle: "–".to_owned(),
                        spread: "–".to_owned(),
                        verdict: if rel.abs() < 5.0 { "agrees (< 5 %)" } else { "differs (≥ 5 %)" }.to_owned(),
                    });
                }
            }
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aggregate::{GroupSummary, SummaryStats};
    use crate::store::ProfileRow;

    fn empty() -> SummaryStats {
        SummaryStats::from_options([None]).unwrap()
    }

    fn group(case: &str, l2: f64, l1: f64, fleet: &str) -> GroupSummary {
        GroupSummary {
            l2,
            l1_mm: l1,
            fleet: fleet.into(),
            case: case.into(),
            replicates: 1,
            failed_realizations: 0,
            validity_stops: 0,
            failure_mode: None,
            critical_passes: empty(),
            failure_passes: empty(),
            plrf_percent: empty(),
            se_percent: empty(),
        }
    }

    fn data(name: &str, groups: Vec<GroupSummary>, profiles: Vec<ProfileRow>) -> ReportData {
        let mut d = tests_support::data_for_keys(&[]);
        d.study.name = name.into();
        d.finals = vec![None; groups.len()];
        d.groups = groups;
        d.profiles = profiles;
        d
    }

    #[test]
    fn recognises_the_paper_studies_by_name_and_by_factors() {
        let mr = |fleet: &str, l2: f64, l1: f64| {
            ["0", "1", "2", "3"].iter().map(|c| group(c, l2, l1, fleet)).collect::<Vec<_>>()
        };
        assert_eq!(recognise(&data("smoke", vec![], vec![])), Some(PaperStudy::MinorRoad));
        assert_eq!(recognise(&data("simplified_case", vec![], vec![])), Some(PaperStudy::SimplifiedCase));
        assert_eq!(recognise(&data("mine", mr("minor-road", 3.5, 4.63e6), vec![])), Some(PaperStudy::MinorRoad));
        assert_eq!(recognise(&data("mine", mr("minor-road", 1.0, 2.47e-3), vec![])), Some(PaperStudy::MinorRoad));
        // Another fleet or another subgrade law is not the paper's study.
        assert_eq!(recognise(&data("mine", mr("air", 3.5, 4.63e6), vec![])), None);
        assert_eq!(recognise(&data("mine", mr("minor-road", 2.0, 1.0), vec![])), None);
        let ws = vec![group("weak-spots", 2.0, 1.0, "x")];
        assert_eq!(recognise(&data("mine", ws, vec![])), Some(PaperStudy::SimplifiedCase));
        assert!(comparisons(&data("mine", vec![], vec![]), PaperStudy::MinorRoad).is_empty());
    }

    fn point(x: f64, rut: f64, thickness: f64) -> ProfileRow {
        ProfileRow {
            case: "weak-spots".into(),
            l2: 4.0,
            l1_mm: 3.31e8,
            fleet: "steel-22.5".into(),
            replicate: 0,
            passes: 20.75e6,
            x_m: x,
            elevation_m: -rut * 1e-3,
            rut_mm: rut,
            rut_asphalt_mm: rut / 2.0,
            rut_subgrade_mm: rut / 2.0,
            fatigue: 0.0,
            thickness_m: thickness,
            modulus_ratio: 1.0,
        }
    }

    #[test]
    fn depression_of_a_triangular_dip_has_its_closed_form_depth_and_width() {
        // 20 mm everywhere, a triangular dip 20 mm deeper over 48–52 m where the asphalt is
        // thinnest: depth 40 mm at x = 50 m; the rut exceeds 20 + 10 mm over |x − 50| ≤ 1 m, i.e.
        // 2 m wide (21 points at 0.1 m: the discrete measure adds one spacing).
        let rows: Vec<ProfileRow> = (0..=1000)
            .map(|i| {
                let x = i as f64 * 0.1;
                let dip = (20.0 * (1.0 - (x - 50.0).abs() / 2.0)).max(0.0);
                let t = if (x - 50.0).abs() <= 2.0 {
                    0.24
                } else if x < 30.0 {
                    0.25
                } else {
                    0.26
                };
                point(x, 20.0 + dip, t)
            })
            .collect();
        let d = depression(&data("simplified_case", vec![], rows), 4.0, 3.31e8, "weak-spots").unwrap();
        assert!((d.depth_mm - 40.0).abs() < 1e-9, "{d:?}");
        assert!((d.x_m - 50.0).abs() < 1e-9);
        assert!((d.median_rut_mm - 20.0).abs() < 1e-9);
        assert!((d.length_m - 2.0).abs() <= 0.1 + 1e-9, "{}", d.length_m);
        assert_eq!((d.level_rank, d.levels), (0, 3));
        assert!((d.thickness_mm - 240.0).abs() < 1e-9 && (d.thinnest_mm - 240.0).abs() < 1e-9);
        assert!(depression(&data("s", vec![], vec![]), 4.0, 3.31e8, "weak-spots").is_none());
    }

    #[test]
    fn verdicts_report_the_spread_and_the_ratio() {
        let s = SummaryStats::from_values(&[40.0, 50.0, 60.0, 70.0]).unwrap();
        // Type 7 on 40, 50, 60, 70: p05 41.5, q25 47.5, median 55, q75 62.5, p95 68.5.
        assert_eq!(verdict_stats(&s, 50.0), "matches (inside the IQR, median within 25 %); median / paper = 1.10");
        // Inside the IQR of a heavy-tailed statistic, with the median 2.3× the paper's value
        // (SE case 1 of the minor road: IQR −107 … 78 %, median 65 %, paper 28.2 %): not a match.
        let wide = SummaryStats::from_values(&[-900.0, -107.0, 64.7, 64.7, 77.8, 85.0]).unwrap();
        assert!(wide.q25.unwrap() < 28.2 && 28.2 < wide.q75.unwrap(), "{wide:?}");
        assert_eq!(verdict_stats(&wide, 28.2), "inside a wide IQR only, the median is far off; median / paper = 2.29");
        assert_eq!(verdict_stats(&s, 45.0), "inside the 5–95 % spread only; median / paper = 1.22");
        assert_eq!(verdict_stats(&s, 90.0), "outside the 5–95 % spread; median / paper = 0.61");
        // A heavy tail: the paper's 28.2 % sits inside the 5–95 % spread of these SEs but far
        // above their quartiles, which is not a match.
        let mut tail = vec![-900.0, -880.0, 35.0, 40.0];
        tail.extend((0..16).map(|i| -15.0 + i as f64));
        let t = SummaryStats::from_values(&tail).unwrap();
        assert!(t.p05.unwrap() < 28.2 && 28.2 < t.p95.unwrap() && t.q75.unwrap() < 0.0, "{t:?}");
        assert_eq!(verdict_stats(&t, 28.2), "inside the 5–95 % spread only; median / paper = -0.27");
        // A summary without quartiles (written before they existed) keeps the spread rule.
        let old = SummaryStats { q25: None, q75: None, ..s };
        assert_eq!(verdict_stats(&old, 45.0), "inside the 5–95 % spread; median / paper = 1.22");
        let one = SummaryStats::from_values(&[30.0]).unwrap();
        assert_eq!(verdict_stats(&one, 40.0), "ours / paper = 0.75");
        assert_eq!(verdict_stats(&empty(), 40.0), "not reached");
    }
}

/// Test helpers shared with the module tests of [`super`].
#[cfg(test)]
pub(crate) mod tests_support {
    use crate::aggregate::{Criteria, GroupSummary, SummaryStats};
    use crate::report::data::{DirKind, ReportData, StudyInfo};

    /// A run's data with one group per (L2, L1, fleet) key, case "0", and nothing else.
    pub(crate) fn data_for_keys(keys: &[(f64, f64, &str)]) -> ReportData {
        let empty = SummaryStats::from_options([None]).unwrap();
        let groups: Vec<GroupSummary> = keys
            .iter()
            .map(|&(l2, l1_mm, fleet)| GroupSummary {
                l2,
                l1_mm,
                fleet: fleet.into(),
                case: "0".into(),
                replicates: 1,
                failed_realizations: 0,
                validity_stops: 0,
                failure_mode: None,
                critical_passes: empty,
                failure_passes: empty,
                plrf_percent: empty,
                se_percent: empty,
            })
            .collect();
        ReportData {
            dir: "DIR".into(),
            kind: DirKind::Run,
            study: StudyInfo {
                name: "test".into(),
                seed: 1,
                realizations: groups.len() as u64,
                description: None,
                criteria: Criteria::default(),
                criteria_source: None,
                cases: Vec::new(),
                file: None,
            },
            finals: vec![None; groups.len()],
            groups,
            curves: Vec::new(),
            profiles: Vec::new(),
            thickness: None,
            failed: Vec::new(),
            stopped: 0,
            stopped_at: Vec::new(),
            warnings: Vec::new(),
            sources: Vec::new(),
        }
    }
}
