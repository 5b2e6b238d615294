//! `wlppm report DIR`: figures (PNG and SVG, drawn with plotters) and `DIR/report.md` from the
//! files of a results directory — the Parquet tables, summary.json and the study copy, never a
//! run's in-memory state (docs/model.md §5; the tables are documented in [`crate::store`]).
//!
//! Figures, in `DIR/figures/` (one PNG and one SVG each; `<panel>` is `l2-<L2>`, with
//! `_l1-<L1>` when two laws share an L2 and `_<fleet>` when the study has several fleets):
//!
//! | file stem | content | paper |
//! |---|---|---|
//! | `fig05_thickness` | sub-section asphalt thickness and its quantised levels vs distance, one realization (replicate 0 of the SE reference case, else a random-thickness case) | Fig 5 |
//! | `fig06_07_profiles_<panel>` | surface displacement (elevation change since the initial profile, mm) vs distance at each snapshot pass count of the `profiles` table, one panel per pass count, one line per case (lowest replicate); the initial elevation in a top panel when a case starts from a random road | Figs 6–7 |
//! | `fig08_rut95_<panel>` | 95th-percentile rut depth (mm) vs passes: median over replicates per case with the 5–95 % band; critical and failure depths dashed | Figs 8–9 |
//! | `fig10_fatigue95_<panel>` | the same for the 95th-percentile Miner fatigue damage | Fig 10 |
//! | `fig_plrf_se_<panel>` | PLRF (Eq 18) and SE (Eq 19) per case: median bar, interquartile box, 5–95 % whisker and mean of the replicates; the paper's values as diamonds in the case's colour beside its bar (run directories only) | the paper's text |
//!
//! For a `simulate` directory (one realization) the history figures show the single history
//! (plus its mean and asphalt mean rut) without bands, and the PLRF/SE figure is skipped. A study
//! without profile snapshots gets no profile figure; report.md says what was skipped and why.
//!
//! `report.md` holds the study facts, the group tables (lives, PLRF, SE: mean [95 % CI],
//! p05–p95, n), the comparison with the paper's values where the study is recognisably the
//! paper's ([`paper::recognise`]), every figure embedded by relative link with a line on how to
//! read it, and the failed realizations. Its content is deterministic (no timestamps or paths),
//! so identical runs give byte-identical reports; so are the SVG and PNG files.

pub mod data;
pub mod figures;
pub mod glyphs;
pub mod markdown;
pub mod paper;

use std::path::{Path, PathBuf};

use crate::aggregate::SummaryStats;
use crate::Result;

use data::{DirKind, ReportData};
use figures::{
    case_colour, Figure, HistoryFigure, HistoryLine, MetricBar, MetricPanel, MetricsFigure, PaperPoint, ProfileLine,
    ProfilePanel, ProfilesFigure, StopMark, ThicknessFigure, Threshold,
};
use paper::PaperStudy;

/// Sub-folder of DIR holding the figures.
pub const FIGURES_DIR: &str = "figures";
/// The report's file name in DIR.
pub const REPORT_FILE: &str = "report.md";

/// L2 as written in file names and text: Rust's shortest round-trip form (3.5, 1, 4).
pub fn fmt_l2(l2: f64) -> String {
    format!("{l2}")
}

/// Passes in millions, as a number (up to 4 significant digits, trailing zeros trimmed).
pub fn fmt_m(passes: f64) -> String {
    let m = passes / 1e6;
    let s = if m.abs() >= 10.0 { format!("{m:.2}") } else { format!("{m:.3}") };
    trim_zeros(s)
}

/// Passes in millions with the unit, e.g. "0.48 M".
pub fn fmt_passes(passes: f64) -> String {
    format!("{} M", fmt_m(passes))
}

/// A depth in mm: 2 decimals below 10 mm, 1 above.
pub fn fmt_mm(v: f64) -> String {
    if v.abs() >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

/// A percentage with 1 decimal.
pub fn fmt_pct(v: f64) -> String {
    format!("{v:.1}")
}

fn trim_zeros(mut s: String) -> String {
    if s.contains('.') {
        while s.ends_with('0') {
            s.pop();
        }
        if s.ends_with('.') {
            s.pop();
        }
    }
    s
}

/// "mean [lo, hi]unit" (95 % CI), "meanunit" without a CI, "–" when undefined.
pub fn fmt_stats(s: &SummaryStats, f: &dyn Fn(f64) -> String, unit: &str) -> String {
    match (s.mean, s.ci95) {
        (Some(m), Some([lo, hi])) => format!("{} [{}, {}]{unit}", f(m), f(lo), f(hi)),
        (Some(m), None) => format!("{}{unit}", f(m)),
        _ => "–".to_owned(),
    }
}

/// "median [q25 – q75]unit" over replicates (the median and the interquartile range), the median
/// alone for one value, "–" when undefined.
pub fn fmt_median_iqr(s: &SummaryStats, f: &dyn Fn(f64) -> String, unit: &str) -> String {
    match (s.median, s.q25, s.q75) {
        (Some(m), Some(a), Some(b)) if s.n >= 2 => format!("{} [{} – {}]{unit}", f(m), f(a), f(b)),
        (Some(m), _, _) => format!("{}{unit}", f(m)),
        _ => "–".to_owned(),
    }
}

/// "p05 – p95unit" over replicates, "–" with fewer than two values.
pub fn fmt_spread(s: &SummaryStats, f: &dyn Fn(f64) -> String, unit: &str) -> String {
    match (s.p05, s.p95) {
        (Some(lo), Some(hi)) if s.n >= 2 => format!("{} – {}{unit}", f(lo), f(hi)),
        _ => "–".to_owned(),
    }
}

/// How a case is called in legends and tables: "case 3" for a numbered case, else its name.
pub fn case_label(case: &str) -> String {
    if !case.is_empty() && case.chars().all(|c| c.is_ascii_digit()) {
        format!("case {case}")
    } else {
        case.to_owned()
    }
}

/// One (L2 law, fleet) combination: the unit of the per-panel figures.
#[derive(Debug, Clone, PartialEq)]
pub struct PanelKey {
    /// Subgrade rut exponent L2.
    pub l2: f64,
    /// Subgrade rut constant L1 (mm).
    pub l1_mm: f64,
    /// Fleet name.
    pub fleet: String,
    /// File-name suffix, e.g. `l2-3.5`.
    pub suffix: String,
    /// Human-readable, e.g. "L2 = 3.5, fleet minor-road".
    pub text: String,
}

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits()
}

fn slug(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '.' { c } else { '_' }).collect()
}

/// The (law, fleet) combinations of the groups, in study order, with unique file suffixes.
pub fn panel_keys(data: &ReportData) -> Vec<PanelKey> {
    let mut raw: Vec<(f64, f64, String)> = Vec::new();
    for g in &data.groups {
        if !raw.iter().any(|(l2, l1, f)| same(*l2, g.l2) && same(*l1, g.l1_mm) && *f == g.fleet) {
            raw.push((g.l2, g.l1_mm, g.fleet.clone()));
        }
    }
    let fleets: Vec<&String> = {
        let mut v: Vec<&String> = Vec::new();
        for (_, _, f) in &raw {
            if !v.contains(&f) {
                v.push(f);
            }
        }
        v
    };
    raw.iter()
        .map(|(l2, l1, fleet)| {
            let shared_l2 = raw.iter().filter(|(a, b, _)| same(*a, *l2) && !same(*b, *l1)).count() > 0;
            let mut suffix = format!("l2-{}", fmt_l2(*l2));
            if shared_l2 {
                suffix.push_str(&format!("_l1-{l1:e}"));
            }
            if fleets.len() > 1 {
                suffix.push('_');
                suffix.push_str(&slug(fleet));
            }
            PanelKey {
                l2: *l2,
                l1_mm: *l1,
                fleet: fleet.clone(),
                suffix,
                text: format!("L2 = {}, fleet {fleet}", fmt_l2(*l2)),
            }
        })
        .collect()
}

/// What a figure shows, for report.md's headings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FigureKind {
    /// Fig 5.
    Thickness,
    /// Figs 6–7.
    Profiles,
    /// Figs 8–9.
    Rut,
    /// Fig 10.
    Fatigue,
    /// PLRF/SE bars.
    Metrics,
}

/// A figure to write, with its report.md text.
#[derive(Debug, Clone, PartialEq)]
pub struct FigureEntry {
    /// File stem in `figures/` (`.png` and `.svg` are added).
    pub stem: String,
    /// What it shows.
    pub kind: FigureKind,
    /// Heading in report.md.
    pub heading: String,
    /// One line on how to read it.
    pub how_to_read: String,
    /// The drawing.
    pub figure: Figure,
}

fn case_colour_of(data: &ReportData, case: &str) -> plotters::style::RGBColor {
    case_colour(data.study.case_index(case))
}

fn thickness_figure(data: &ReportData, notes: &mut Vec<String>) -> Option<FigureEntry> {
    let Some(pick) = &data.thickness else {
        notes.push("Fig 5 (thickness field) skipped: the thickness table has no rows.".to_owned());
        return None;
    };
    let mut rows = pick.rows.clone();
    rows.sort_by(|a, b| a.x_m.total_cmp(&b.x_m));
    let x_m: Vec<f64> = rows.iter().map(|r| r.x_m).collect();
    let sub_m = if x_m.len() > 1 { (x_m[x_m.len() - 1] - x_m[0]) / (x_m.len() - 1) as f64 } else { 0.5 };
    let mut levels: Vec<f64> = rows.iter().map(|r| r.level_thickness_m * 1e3).collect();
    levels.sort_by(f64::total_cmp);
    levels.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    let case = rows.first().map(|r| r.case.clone()).unwrap_or_default();
    let uniform = levels.len() <= 1;
    Some(FigureEntry {
        stem: "fig05_thickness".to_owned(),
        kind: FigureKind::Thickness,
        heading: "Fig 5 — asphalt thickness field and its quantised levels".to_owned(),
        how_to_read: format!(
            "{}: the thin grey steps are each {} m sub-section's mean of the random thickness profile (Eq 17), \
             the thick steps the level it is quantised to and that the model uses{}. Thin spots are where \
             the subgrade strain, hence rutting and fatigue, is largest.{}",
            capitalise(&pick.which),
            fmt_tick_m(sub_m),
            if uniform { " (this case has a uniform thickness: one level)" } else { "" },
            match data.study.file.as_ref().map(|f| f.pavement.asphalt.thickness_mm) {
                Some(d) => format!(
                    " The black line is the design thickness ({} mm, `pavement.asphalt.thickness_mm`): the field \
                     varies about it from replicate to replicate, so one replicate's section may lie above or \
                     below it throughout.",
                    fmt_tick_m(d)
                ),
                None => String::new(),
            }
        ),
        figure: Figure::Thickness(ThicknessFigure {
            title: format!("Asphalt thickness — {}", pick.which),
            mean_mm: rows.iter().map(|r| r.thickness_m * 1e3).collect(),
            level_mm: rows.iter().map(|r| r.level_thickness_m * 1e3).collect(),
            x_m,
            levels_mm: levels,
            sub_m,
            colour: case_colour_of(data, &case),
            design_mm: data.study.file.as_ref().map(|f| f.pavement.asphalt.thickness_mm),
        }),
    })
}

fn fmt_tick_m(v: f64) -> String {
    figures::fmt_tick(v)
}

fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().collect::<String>() + c.as_str(),
        None => String::new(),
    }
}

fn profile_figures(data: &ReportData, panels: &[PanelKey], notes: &mut Vec<String>) -> Vec<FigureEntry> {
    if data.profiles.is_empty() {
        notes.push(
            "Figs 6–7 (surface profiles) skipped: the profiles table has no rows (the study lists no \
             `output.snapshot_passes`)."
                .to_owned(),
        );
        return Vec::new();
    }
    let replicate = data.profiles[0].replicate;
    let mut out = Vec::new();
    for p in panels {
        let rows: Vec<_> =
            data.profiles.iter().filter(|r| same(r.l2, p.l2) && same(r.l1_mm, p.l1_mm) && r.fleet == p.fleet).collect();
        if rows.is_empty() {
            continue;
        }
        let mut passes: Vec<f64> = rows.iter().map(|r| r.passes).collect();
        passes.sort_by(f64::total_cmp);
        passes.dedup();
        let mut cases: Vec<String> = Vec::new();
        for r in &rows {
            if !cases.contains(&r.case) {
                cases.push(r.case.clone());
            }
        }
        cases.sort_by_key(|c| data.study.case_index(c));
        let line = |c: &String, n: f64, initial: bool| -> Option<ProfileLine> {
            let mut pts: Vec<_> = rows.iter().filter(|r| r.case == *c && r.passes == n).collect();
            if pts.is_empty() {
                return None;
            }
            pts.sort_by(|a, b| a.x_m.total_cmp(&b.x_m));
            Some(ProfileLine {
                label: case_label(c),
                colour: case_colour_of(data, c),
                x_m: pts.iter().map(|r| r.x_m).collect(),
                elevation_mm: pts.iter().map(|r| if initial { r.elevation_m * 1e3 } else { -r.rut_mm }).collect(),
            })
        };
        let mut panels_out: Vec<ProfilePanel> = Vec::new();
        // The initial elevation gets its own panel when some case starts from a random road.
        let rough_start = rows.iter().any(|r| r.passes == 0.0 && r.elevation_m.abs() > 1e-9);
        if rough_start {
            panels_out.push(ProfilePanel {
                caption: "initial surface profile (0 passes)".to_owned(),
                y_desc: "Elevation (mm)".to_owned(),
                scale_group: 0,
                lines: cases.iter().filter_map(|c| line(c, 0.0, true)).collect(),
                stop_depth_mm: None,
            });
        }
        for &n in passes.iter().filter(|&&n| n > 0.0) {
            // A realization that reached the model-validity stop keeps its state: say so, since
            // its later profiles are the frozen state, not the road after n passes.
            let frozen: Vec<String> = cases
                .iter()
                .filter_map(|c| {
                    data.stopped_at
                        .iter()
                        .find(|s| {
                            same(s.0, p.l2) && same(s.1, p.l1_mm) && s.2 == p.fleet && &s.3 == c && s.4 == replicate
                        })
                        .filter(|s| s.5 <= n)
                        .map(|s| format!("{} at {}", case_label(c), fmt_passes(s.5)))
                })
                .collect();
            let caption = if frozen.is_empty() {
                format!("after {} passes", fmt_passes(n))
            } else {
                format!("after {} passes (model-validity stop: {})", fmt_passes(n), frozen.join(", "))
            };
            panels_out.push(ProfilePanel {
                caption,
                y_desc: "Displacement (mm)".to_owned(),
                scale_group: 1,
                lines: cases.iter().filter_map(|c| line(c, n, false)).collect(),
                stop_depth_mm: Some(data.study.criteria.stop_rut_mm),
            });
        }
        if panels_out.is_empty() {
            continue;
        }
        let snaps: Vec<String> = passes.iter().filter(|&&n| n > 0.0).map(|&n| fmt_m(n)).collect();
        out.push(FigureEntry {
            stem: format!("fig06_07_profiles_{}", p.suffix),
            kind: FigureKind::Profiles,
            heading: format!("Figs 6–7 — surface profiles, {}", p.text),
            how_to_read: format!(
                "{}Surface displacement (change of elevation since the initial profile, i.e. minus the rut; \
                 for a flat initial profile this is the elevation itself, as in the paper) along the section of \
                 replicate {replicate} after {} million passes: one panel per pass count, one colour per case, \
                 the same vertical scale in every displacement panel. The surface sinks as the rut grows; local \
                 depressions show where dynamic loads or thin asphalt concentrate the damage. A case that \
                 reached the model-validity stop (`criteria.stop_rut_mm`) keeps its state from then on (the \
                 panel caption says since when); the red dotted line at minus that depth marks where a local \
                 rut exceeds it — such points are past what the model describes (a rut deeper than the \
                 asphalt layer is not physical), shown as computed rather than cut off.",
                if rough_start { "Top panel: the initial surface elevation of the random road. " } else { "" },
                snaps.join(", ")
            ),
            figure: Figure::Profiles(ProfilesFigure {
                title: format!("Surface displacement profiles — {}, replicate {replicate}", p.text),
                panels: panels_out,
            }),
        });
    }
    out
}

/// The paper's points on a history figure (only for a recognised study and matching law).
fn paper_points(data: &ReportData, paper: Option<PaperStudy>, p: &PanelKey, rut: bool) -> Vec<PaperPoint> {
    use paper::{minor_road as m, simplified as s};
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs());
    let has = |case: &str| data.curves.iter().any(|c| same(c.l2, p.l2) && c.fleet == p.fleet && c.case == case);
    let mut out = Vec::new();
    match paper {
        Some(PaperStudy::MinorRoad) if has("3") => {
            if close(p.l2, m::L2_BROWN) && close(p.l1_mm, m::L1_BROWN_MM) && rut {
                out.push(PaperPoint {
                    label: "paper: case 3 fails by rut\nat ≈ 0.48 M passes".to_owned(),
                    case: case_label("3"),
                    colour: case_colour_of(data, "3"),
                    x: m::BROWN_CASE3_FAILURE_PASSES / 1e6,
                    y: data.study.criteria.failure_rut_mm,
                });
            }
            if close(p.l2, m::L2_LINEAR) && close(p.l1_mm, m::L1_LINEAR_MM) {
                out.push(if rut {
                    PaperPoint {
                        label: "paper: case-3 rut95 ≈ 1.5 mm at\nits fatigue failure (≈ 0.55 M)".to_owned(),
                        case: case_label("3"),
                        colour: case_colour_of(data, "3"),
                        x: m::LINEAR_CASE3_FAILURE_PASSES / 1e6,
                        y: m::LINEAR_CASE3_RUT95_AT_FAILURE_MM,
                    }
                } else {
                    PaperPoint {
                        label: "paper: case 3 fails by fatigue\nat ≈ 0.55 M passes".to_owned(),
                        case: case_label("3"),
                        colour: case_colour_of(data, "3"),
                        x: m::LINEAR_CASE3_FAILURE_PASSES / 1e6,
                        y: data.study.criteria.failure_fatigue,
                    }
                });
            }
        }
        Some(PaperStudy::SimplifiedCase) if rut && has("0") => out.push(PaperPoint {
            label: "paper: case 0 mean rut ≈ 20 mm\nafter 20.75 M passes".to_owned(),
            case: case_label("0"),
            colour: case_colour_of(data, "0"),
            x: s::PASSES / 1e6,
            y: s::CASE0_MEAN_RUT_MM,
        }),
        _ => {}
    }
    out
}

fn history_figures(data: &ReportData, panels: &[PanelKey], paper: Option<PaperStudy>) -> Vec<FigureEntry> {
    let c = &data.study.criteria;
    let mut out = Vec::new();
    for rut in [true, false] {
        for p in panels {
            let curves: Vec<_> = data
                .curves
                .iter()
                .filter(|k| same(k.l2, p.l2) && same(k.l1_mm, p.l1_mm) && k.fleet == p.fleet)
                .collect();
            if curves.is_empty() {
                continue;
            }
            let banded = curves.iter().any(|k| k.replicates > 1);
            let lines = curves
                .iter()
                .map(|k| {
                    let b = if rut { &k.rut_p95_mm } else { &k.fatigue_p95 };
                    let extras = match (&k.rut_mean_mm, rut) {
                        (Some((mean, asphalt)), true) => vec![
                            ("mean rut (all points)".to_owned(), mean.clone(), 12, 6),
                            ("mean asphalt rut".to_owned(), asphalt.clone(), 3, 4),
                        ],
                        _ => Vec::new(),
                    };
                    let label = if data.kind == DirKind::Instance {
                        format!("{}: 95th percentile\nover the points", case_label(&k.case))
                    } else {
                        format!("{} (n = {})", case_label(&k.case), k.replicates)
                    };
                    HistoryLine {
                        label,
                        colour: case_colour_of(data, &k.case),
                        x: k.passes.iter().map(|x| x / 1e6).collect(),
                        y: b.median.clone(),
                        band: (k.replicates > 1).then(|| (b.p05.clone(), b.p95.clone())),
                        extras,
                        stop_x: k.stop_half_passes.map(|x| x / 1e6),
                    }
                })
                .collect();
            let (what, unit_desc, crit, fail, crit_l, fail_l) = if rut {
                (
                    "95th-percentile rut depth",
                    if data.kind == DirKind::Instance { "Rut depth (mm)" } else { "95th-percentile rut depth (mm)" }
                        .to_owned(),
                    c.critical_rut_mm,
                    c.failure_rut_mm,
                    format!("critical: {} mm", figures::fmt_tick(c.critical_rut_mm)),
                    format!("failure: {} mm", figures::fmt_tick(c.failure_rut_mm)),
                )
            } else {
                (
                    "95th-percentile fatigue damage",
                    "95th-percentile fatigue damage (Miner sum, log scale)".to_owned(),
                    c.critical_fatigue,
                    c.failure_fatigue,
                    format!("critical: {}", figures::fmt_tick(c.critical_fatigue)),
                    format!("failure: {}", figures::fmt_tick(c.failure_fatigue)),
                )
            };
            // Curves that end before the others: realizations that ended once their outputs
            // were known (`output.curves = "to-outputs"`).
            let last = |c: &data::CurveSeries| c.passes.last().copied().unwrap_or(0.0);
            let longest = data.curves.iter().map(last).fold(0.0, f64::max);
            let cut = if data.curves.iter().any(|c| last(c) < longest) {
                " Curves that end early: the study ran with `output.curves = \"to-outputs\"`, so each realization \
                 ended once its lives (and the pass counts its outputs need) were known; a case's median and band \
                 are drawn up to where its first replicate ended, so every point shown is over all its replicates, \
                 and the lives, PLRF and SE are those of the run to the horizon."
            } else {
                ""
            };
            let how = if data.kind == DirKind::Instance {
                format!(
                    "The {what} over the section's points after each increment of this one realization{}; \
                     the dashed horizontal lines are the critical and failure thresholds — the pass count where \
                     the curve crosses them is the critical / failure life.",
                    if rut { " (dashed: mean rut and its asphalt part)" } else { "" }
                )
            } else {
                format!(
                    "Per case, the line is the median over replicates of the {what} over the section's points and \
                     the shading the 5–95 % range of replicates; where a line crosses the dashed thresholds is the \
                     typical critical / failure life. Diamonds mark the paper's single-realization values. \
                     Red dotted: the model-validity stop (`criteria.stop_rut_mm` = {} mm rut95, or a local rut \
                     of {} mm): a realization stops there, well past failure, and keeps its state, so a plateau at that rut — and the \
                     fatigue plateau it causes, from the case's dotted vertical on (half its replicates \
                     stopped) — is where the model ends, not physics.",
                    figures::fmt_tick(c.stop_rut_mm),
                    figures::fmt_tick(crate::aggregate::STOP_RUT_MAX_MM)
                ) + cut
            };
            let (stem, heading) = if rut {
                (format!("fig08_rut95_{}", p.suffix), format!("Figs 8–9 — 95th-percentile rut vs passes, {}", p.text))
            } else {
                (
                    format!("fig10_fatigue95_{}", p.suffix),
                    format!("Fig 10 — 95th-percentile fatigue damage vs passes, {}", p.text),
                )
            };
            out.push(FigureEntry {
                stem,
                kind: if rut { FigureKind::Rut } else { FigureKind::Fatigue },
                heading,
                how_to_read: how,
                figure: Figure::History(HistoryFigure {
                    title: format!("{} vs passes — {}", capitalise(what), p.text),
                    y_desc: unit_desc,
                    lines,
                    thresholds: vec![
                        Threshold { label: crit_l, value: crit, failure: false },
                        Threshold { label: fail_l, value: fail, failure: true },
                    ],
                    paper: paper_points(data, paper, p, rut),
                    banded,
                    log_y: !rut,
                    stop: Some(StopMark {
                        label: format!(
                            "model-validity stop: rut95 ≥ {} mm\n(criteria.stop_rut_mm) or a\nlocal rut ≥ {} mm",
                            figures::fmt_tick(c.stop_rut_mm),
                            figures::fmt_tick(crate::aggregate::STOP_RUT_MAX_MM)
                        ),
                        value: rut.then_some(c.stop_rut_mm),
                    }),
                }),
            });
        }
    }
    out
}

fn metrics_figures(
    data: &ReportData,
    panels: &[PanelKey],
    paper: Option<PaperStudy>,
    notes: &mut Vec<String>,
) -> Vec<FigureEntry> {
    if data.kind == DirKind::Instance {
        notes.push(
            "The PLRF/SE figure is skipped: PLRF (Eq 18) and SE (Eq 19) compare cases of one replicate, and a \
             `wlppm simulate` directory holds one realization of one case."
                .to_owned(),
        );
        return Vec::new();
    }
    use paper::minor_road as m;
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs());
    let c = &data.study.criteria;
    let mut out = Vec::new();
    for p in panels {
        let groups: Vec<_> =
            data.groups.iter().filter(|g| same(g.l2, p.l2) && same(g.l1_mm, p.l1_mm) && g.fleet == p.fleet).collect();
        let is_mr = paper == Some(PaperStudy::MinorRoad);
        let brown = is_mr && close(p.l2, m::L2_BROWN) && close(p.l1_mm, m::L1_BROWN_MM);
        let linear = is_mr && close(p.l2, m::L2_LINEAR) && close(p.l1_mm, m::L1_LINEAR_MM);
        let lookup = |table: &[(&str, f64)], case: &str| table.iter().find(|(k, _)| *k == case).map(|(_, v)| *v);
        let bars = |plrf: bool| -> Vec<MetricBar> {
            groups
                .iter()
                .map(|g| {
                    let s = if plrf { &g.plrf_percent } else { &g.se_percent };
                    let paper_v = match (plrf, brown, linear) {
                        (true, true, _) => lookup(&m::BROWN_PLRF, &g.case),
                        (false, true, _) => lookup(&m::BROWN_SE, &g.case),
                        (false, _, true) => lookup(&m::LINEAR_SE, &g.case),
                        _ => None,
                    };
                    MetricBar {
                        label: case_label(&g.case),
                        colour: case_colour_of(data, &g.case),
                        median: s.median,
                        iqr: s.q25.zip(s.q75).map(|(a, b)| [a, b]),
                        spread: s.p05.zip(s.p95).map(|(a, b)| [a, b]),
                        mean: s.mean,
                        paper: paper_v,
                        n: s.n,
                        none_text: if plrf && g.case == c.baseline_case {
                            "baseline case".to_owned()
                        } else if !plrf && g.case == c.reference_case {
                            "reference case".to_owned()
                        } else {
                            "undefined".to_owned()
                        },
                    }
                })
                .collect()
        };
        out.push(FigureEntry {
            stem: format!("fig_plrf_se_{}", p.suffix),
            kind: FigureKind::Metrics,
            heading: format!("PLRF and SE per case, {}", p.text),
            how_to_read: format!(
                "Bars are the median over replicates of the value computed per replicate (common random numbers), \
                 as the report's tables read first; the white box is the interquartile range, the whisker the \
                 5–95 % spread of the replicates, the circle their mean; the paper's value (one realization) is the \
                 diamond in the case's colour to the right of its bar, with its number. PLRF (Eq 18) is \
                 the life lost relative to case {} (critical lives); SE (Eq 19) how much case i underestimates \
                 case {}'s failure measure at case {}'s failure life. \"undefined\" means no replicate reached \
                 the criterion within the horizon.",
                c.baseline_case, c.reference_case, c.reference_case
            ),
            figure: Figure::Metrics(MetricsFigure {
                title: format!("PLRF and SE per case — {}", p.text),
                panels: vec![
                    MetricPanel {
                        caption: format!("PLRF (Eq 18): life reduction relative to {}", case_label(&c.baseline_case)),
                        y_desc: "PLRF (%)".to_owned(),
                        bars: bars(true),
                    },
                    MetricPanel {
                        caption: format!("SE (Eq 19): simulation error relative to {}", case_label(&c.reference_case)),
                        y_desc: "SE (%)".to_owned(),
                        bars: bars(false),
                    },
                ],
            }),
        });
    }
    out
}

/// Every figure of the report for `data`, in report order, and notes on what was skipped.
pub fn plan_figures(data: &ReportData, paper: Option<PaperStudy>) -> (Vec<FigureEntry>, Vec<String>) {
    let panels = panel_keys(data);
    let mut notes = Vec::new();
    let mut figs = Vec::new();
    figs.extend(thickness_figure(data, &mut notes));
    figs.extend(profile_figures(data, &panels, &mut notes));
    figs.extend(history_figures(data, &panels, paper));
    figs.extend(metrics_figures(data, &panels, paper, &mut notes));
    (figs, notes)
}

/// What [`write_report`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportOutput {
    /// `DIR/report.md`.
    pub report: PathBuf,
    /// Every figure file written (PNG and SVG), in report order.
    pub figures: Vec<PathBuf>,
    /// Notes on skipped figures (also in report.md).
    pub notes: Vec<String>,
}

/// Reads DIR's files, draws every figure into `DIR/figures/` and writes `DIR/report.md`.
/// Figure files of an earlier report that this one does not produce are removed.
pub fn write_report(dir: &Path) -> Result<ReportOutput> {
    let data = data::load(dir)?;
    let paper = paper::recognise(&data);
    let (figs, notes) = plan_figures(&data, paper);
    let fig_dir = dir.join(FIGURES_DIR);
    let mut written = Vec::new();
    for f in &figs {
        written.extend(figures::save(&f.figure, &fig_dir, &f.stem)?);
    }
    remove_stale(&fig_dir, &figs)?;
    let text = markdown::render(&data, paper, &figs, &notes);
    let report = dir.join(REPORT_FILE);
    crate::store::write_atomic(&report, text.as_bytes())?;
    Ok(ReportOutput { report, figures: written, notes })
}

fn remove_stale(fig_dir: &Path, figs: &[FigureEntry]) -> Result<()> {
    let entries = std::fs::read_dir(fig_dir).map_err(|e| crate::Error::io(fig_dir, e))?;
    for entry in entries {
        let entry = entry.map_err(|e| crate::Error::io(fig_dir, e))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some((stem, ext)) = name.rsplit_once('.') else { continue };
        if stem.starts_with("fig") && (ext == "png" || ext == "svg") && !figs.iter().any(|f| f.stem == stem) {
            let path = entry.path();
            std::fs::remove_file(&path).map_err(|e| crate::Error::io(&path, e))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn number_formats_are_fixed_and_trimmed() {
        assert_eq!(fmt_m(0.48e6), "0.48");
        assert_eq!(fmt_m(20.75e6), "20.75");
        assert_eq!(fmt_m(241_678.8), "0.242");
        assert_eq!(fmt_passes(1.5e6), "1.5 M");
        assert_eq!(fmt_l2(3.5), "3.5");
        assert_eq!(fmt_l2(1.0), "1");
        assert_eq!(fmt_mm(1.5), "1.50");
        assert_eq!(fmt_mm(20.0), "20.0");
        assert_eq!(case_label("3"), "case 3");
        assert_eq!(case_label("weak-spots"), "weak-spots");
        let s = SummaryStats::from_values(&[1.0, 3.0]).unwrap();
        let text = fmt_stats(&s, &fmt_pct, " %");
        assert!(text.starts_with("2.0 [") && text.ends_with("] %"), "{text}");
        assert_eq!(fmt_spread(&s, &fmt_pct, ""), format!("{} – {}", fmt_pct(s.p05.unwrap()), fmt_pct(s.p95.unwrap())));
        assert_eq!(fmt_stats(&SummaryStats::from_options([None]).unwrap(), &fmt_pct, " %"), "–");
    }

    fn groups(keys: &[(f64, f64, &str)]) -> data::ReportData {
        let mut d = paper::tests_support::data_for_keys(keys);
        d.study.name = "x".into();
        d
    }

    #[test]
    fn panel_suffixes_are_unique_and_only_as_long_as_needed() {
        let one = panel_keys(&groups(&[(3.5, 4.63e6, "minor-road"), (1.0, 2.47e-3, "minor-road")]));
        assert_eq!(one.iter().map(|p| p.suffix.as_str()).collect::<Vec<_>>(), ["l2-3.5", "l2-1"]);
        let shared = panel_keys(&groups(&[(3.5, 4.63e6, "a b"), (3.5, 1.0, "a b"), (3.5, 1.0, "c")]));
        let s: Vec<&str> = shared.iter().map(|p| p.suffix.as_str()).collect();
        assert_eq!(s, ["l2-3.5_l1-4.63e6_a_b", "l2-3.5_l1-1e0_a_b", "l2-3.5_l1-1e0_c"]);
    }
}
