//! The text of `DIR/report.md`: study facts, group tables, the comparison with the paper,
//! the figures (relative links) with a line on how to read each, and the failed realizations.
//! Deterministic: only values from DIR's files, formatted with fixed precision; no timestamps,
//! paths or thread counts.

use std::fmt::Write as _;

use super::data::{DirKind, ReportData};
use super::paper::{self, PaperStudy};
use super::{
    case_label, fmt_l2, fmt_m, fmt_median_iqr, fmt_passes, fmt_pct, fmt_spread, fmt_stats, FigureEntry, FIGURES_DIR,
};
use crate::aggregate::SummaryStats;
use crate::study::spec::{ProfileKind, ThicknessKind};
use crate::vehicle::LoadMode;

/// Escapes `|` so a value cannot break a Markdown table.
fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

fn row(out: &mut String, cells: &[String]) {
    let cells: Vec<String> = cells.iter().map(|c| cell(c)).collect();
    let _ = writeln!(out, "| {} |", cells.join(" | "));
}

fn header(out: &mut String, cells: &[&str]) {
    let _ = writeln!(out, "| {} |", cells.join(" | "));
    let _ = writeln!(out, "|{}|", cells.iter().map(|_| "---").collect::<Vec<_>>().join("|"));
}

fn plural(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// The cells mean [CI], median [IQR], p05 – p95 and n of one statistic; with n = 0 the first
/// cell says why it is blank (`why`) instead of leaving a bare dash.
fn stat_cells(st: &SummaryStats, f: &dyn Fn(f64) -> String, why: &str) -> [String; 4] {
    if st.n == 0 {
        return [format!("– ({why})"), "–".to_owned(), "–".to_owned(), "0".to_owned()];
    }
    [fmt_stats(st, f, ""), fmt_median_iqr(st, f, ""), fmt_spread(st, f, ""), st.n.to_string()]
}

/// The whole report.md text.
pub fn render(data: &ReportData, paper: Option<PaperStudy>, figs: &[FigureEntry], notes: &[String]) -> String {
    let mut o = String::new();
    let s = &data.study;
    let _ = writeln!(o, "# wlppm report — study `{}`\n", s.name);
    let panels = super::panel_keys(data);
    let laws = {
        let mut v: Vec<(u64, u64)> = panels.iter().map(|p| (p.l2.to_bits(), p.l1_mm.to_bits())).collect();
        v.dedup();
        v.len()
    };
    let fleets = {
        let mut v: Vec<&String> = Vec::new();
        for p in &panels {
            if !v.contains(&&p.fleet) {
                v.push(&p.fleet);
            }
        }
        v.len()
    };
    match data.kind {
        DirKind::Run => {
            let reps = data.groups.iter().map(|g| g.replicates + g.failed_realizations).max().unwrap_or(0);
            let _ = writeln!(
                o,
                "Results of `wlppm run`: study **{}**, seed {}, {} = {} × {} × {} × {}.",
                s.name,
                s.seed,
                plural(s.realizations as usize, "realization", "realizations"),
                plural(laws, "subgrade law", "subgrade laws"),
                plural(fleets, "fleet", "fleets"),
                plural(s.cases.len(), "case", "cases"),
                plural(reps as usize, "replicate", "replicates"),
            );
        }
        DirKind::Instance => {
            let g = &data.groups[0];
            let _ = writeln!(
                o,
                "One realization from `wlppm simulate`: study **{}**, seed {}, {}, L2 = {} (L1 = {:e} mm), fleet {}, \
                 after {} M passes.",
                s.name,
                s.seed,
                case_label(&g.case),
                fmt_l2(g.l2),
                g.l1_mm,
                g.fleet,
                data.finals[0].as_ref().and_then(|f| f.passes.mean).map(fmt_m).unwrap_or_else(|| "?".to_owned()),
            );
        }
    }
    if let Some(d) = &s.description {
        let _ = writeln!(o, "\n> {}", d.replace('\n', " "));
    }
    let c = &s.criteria;
    let metrics = match data.kind {
        DirKind::Run => format!(
            " PLRF (Eq 18) is relative to {}, SE (Eq 19) to {}.",
            case_label(&c.baseline_case),
            case_label(&c.reference_case)
        ),
        DirKind::Instance => String::new(),
    };
    let _ = writeln!(
        o,
        "\nCriteria ({}): critical when rut95 ≥ {} mm or fatigue95 ≥ {}; failure at {} mm or {}.{metrics} \
         rut95 and fatigue95 are {}th percentiles over the section's points; passes are cumulative passes of \
         the whole fleet (M = million).{}",
        match &s.criteria_source {
            Some(f) => format!("from `{f}`"),
            None => "thresholds drawn in the figures are the paper's defaults: DIR has no study copy".to_owned(),
        },
        c.critical_rut_mm,
        c.critical_fatigue,
        c.failure_rut_mm,
        c.failure_fatigue,
        c.percentile,
        if s.criteria_source.is_none() && data.kind == DirKind::Instance {
            " The lives in the table below are those `wlppm simulate` computed with the study's own criteria."
        } else {
            ""
        }
    );
    let _ =
        writeln!(o, "\nRead from: {}.", data.sources.iter().map(|x| format!("`{x}`")).collect::<Vec<_>>().join(", "));
    for w in &data.warnings {
        let _ = writeln!(o, "\n**Warning recorded by the run:** {}", w.replace('\n', " "));
    }

    // Cases.
    let _ = writeln!(o, "\n## Cases\n");
    // The profile-feedback column only where a study switches it (damage.profile_feedback).
    let study_profile_feedback = s.file.as_ref().map(|f| f.damage.profile_feedback);
    let show_profile_feedback = study_profile_feedback == Some(false)
        || s.cases.iter().any(|c| c.def.as_ref().is_some_and(|d| d.profile_feedback.is_some()));
    let mut columns = vec!["case", "initial profile", "asphalt thickness", "loads", "modulus feedback"];
    if show_profile_feedback {
        columns.push("profile feedback");
    }
    header(&mut o, &columns);
    for ci in &s.cases {
        match &ci.def {
            Some(d) => row(
                &mut o,
                &[
                    case_label(&ci.name),
                    match d.profile {
                        ProfileKind::Smooth => "smooth (flat)".to_owned(),
                        ProfileKind::Random => "random".to_owned(),
                    },
                    match d.thickness {
                        ThicknessKind::Uniform => "uniform".to_owned(),
                        ThicknessKind::Random => "random (Eq 17)".to_owned(),
                    },
                    match d.loads {
                        LoadMode::Static => "static".to_owned(),
                        LoadMode::Dynamic => "dynamic".to_owned(),
                    },
                    match d.modulus_feedback {
                        Some(true) => "on".to_owned(),
                        Some(false) => "off".to_owned(),
                        None => {
                            s.file
                                .as_ref()
                                .map(|f| {
                                    if f.damage.modulus_feedback {
                                        "on (study default)"
                                    } else {
                                        "off (study default)"
                                    }
                                })
                                .unwrap_or("study default")
                                .to_owned()
                        }
                    },
                ]
                .into_iter()
                .chain(show_profile_feedback.then(|| match (d.profile_feedback, study_profile_feedback) {
                    (Some(true), _) => "on".to_owned(),
                    (Some(false), _) => "off".to_owned(),
                    (None, Some(false)) => "off (study default)".to_owned(),
                    (None, _) => "on (study default)".to_owned(),
                }))
                .collect::<Vec<String>>(),
            ),
            None => {
                let unknown = "not recorded (no study copy in DIR)".to_owned();
                let cells: Vec<String> = std::iter::once(case_label(&ci.name))
                    .chain(std::iter::repeat_n(unknown, columns.len() - 1))
                    .collect();
                row(&mut o, &cells)
            }
        }
    }

    if let Some((h, max)) =
        s.file.as_ref().and_then(|f| f.traffic.max_horizon_passes.map(|m| (f.traffic.horizon_passes, m)))
    {
        let _ = writeln!(
            o,
            "\n**Horizon extended on demand** (`traffic.max_horizon_passes`): a realization whose critical or \
             failure life was not reached by the horizon, {} passes, ran on with the same increments until both \
             were (and, for SE, its replicate's reference case had failed), or to {} passes. \"Within the \
             horizon\" below means within {} passes: lives, n, PLRF and SE count what was reached by then. \
             The state at the end of the run is that at the horizon; the curves run past it only where \
             every replicate of the group did.",
            fmt_passes(h),
            fmt_passes(max),
            fmt_passes(max)
        );
    }

    // Lives.
    let _ = writeln!(o, "\n## Lives per group\n");
    let _ = writeln!(
        o,
        "Passes to critical and failure conditions over replicates: mean [95 % CI of the mean], median \
         [interquartile range q25 – q75], 5–95 % spread, and n = replicates that reached the condition \
         within the horizon (out of those with a history). Lives near the horizon are censored (a \
         replicate that has not reached the condition by then is not in n), so the median and the \
         quartiles say more than the mean."
    );
    for p in &panels {
        let _ = writeln!(o, "\n### {} (L1 = {:e} mm)\n", p.text, p.l1_mm);
        header(
            &mut o,
            &[
                "case",
                "replicates",
                "failure mode",
                "critical passes (M): mean [CI]",
                "median [IQR]",
                "p05 – p95",
                "n",
                "failure passes (M): mean [CI]",
                "median [IQR]",
                "p05 – p95",
                "n",
            ],
        );
        for g in data.groups.iter().filter(|g| {
            g.l2.to_bits() == p.l2.to_bits() && g.l1_mm.to_bits() == p.l1_mm.to_bits() && g.fleet == p.fleet
        }) {
            let failed =
                if g.failed_realizations > 0 { format!(" (+{} failed)", g.failed_realizations) } else { String::new() };
            let why = if g.replicates == 0 { "no replicate finished" } else { "not reached within the horizon" };
            let mut cells = vec![
                case_label(&g.case),
                format!("{}{failed}", g.replicates),
                g.failure_mode.map(|m| m.as_str().to_owned()).unwrap_or_else(|| "–".to_owned()),
            ];
            cells.extend(stat_cells(&g.critical_passes, &fmt_m, why));
            cells.extend(stat_cells(&g.failure_passes, &fmt_m, why));
            row(&mut o, &cells);
        }
    }

    // PLRF and SE.
    if data.kind == DirKind::Run {
        let _ = writeln!(o, "\n## PLRF and SE per group\n");
        let _ = writeln!(
            o,
            "Computed per replicate (the cases of a replicate share its road and thickness), then summarised: \
             mean [95 % CI of the mean], median [interquartile range q25 – q75], 5–95 % spread, n = \
             replicates where the value is defined. PLRF (Eq 18) needs both this case and the baseline \
             case to reach critical conditions within the horizon, SE (Eq 19) needs the reference case to \
             fail within it; a blank cell says which is missing. SE has a heavy tail (a replicate whose \
             reference case barely fails makes it very negative), so read its median and IQR before its mean."
        );
        for p in &panels {
            let _ = writeln!(o, "\n### {}\n", p.text);
            header(
                &mut o,
                &[
                    "case",
                    "PLRF (%): mean [CI]",
                    "median [IQR]",
                    "p05 – p95",
                    "n",
                    "SE (%): mean [CI]",
                    "median [IQR]",
                    "p05 – p95",
                    "n",
                ],
            );
            for g in data.groups.iter().filter(|g| {
                g.l2.to_bits() == p.l2.to_bits() && g.l1_mm.to_bits() == p.l1_mm.to_bits() && g.fleet == p.fleet
            }) {
                let mut cells = vec![case_label(&g.case)];
                cells.extend(stat_cells(&g.plrf_percent, &fmt_pct, &paper::undefined_because(data, g, true)));
                cells.extend(stat_cells(&g.se_percent, &fmt_pct, &paper::undefined_because(data, g, false)));
                row(&mut o, &cells);
            }
        }
    }

    // Comparison with the paper.
    if let Some(which) = paper {
        let rows = paper::comparisons(data, which);
        let name = match which {
            PaperStudy::MinorRoad => "minor-road parameter study (Figs 8–10)",
            PaperStudy::SimplifiedCase => "simplified case study (Figs 5–7)",
        };
        let _ = writeln!(o, "\n## Comparison with the paper\n");
        let reps = data.groups.iter().map(|g| g.replicates).max().unwrap_or(0);
        let ours = if reps >= 2 {
            "**this study** gives the mean [95 % CI], the median [interquartile range] and the 5–95 % spread \
             over replicates. The paper ran one realization, one draw of the distribution the replicates \
             sample: its value **matches** when it lies inside the interquartile range (where half the \
             replicates fall) and the median is within 25 % of it; **inside a wide IQR only** when the IQR \
             holds it but the median is far off (a heavy tail widens the IQR); **inside the 5–95 % spread \
             only** means a replicate like the paper's is \
             possible but untypical; **outside** means fewer than 5 % of the replicates lie that far on the \
             paper's side. The ratio is to the median, which a heavy tail does not drag."
        } else {
            "**this study** has one realization per case, as the paper did, so the verdict is the ratio of the \
             two values (no spread to compare against)."
        };
        let _ = writeln!(
            o,
            "This study is recognised as the paper's {name}. **Paper** values are those printed in \"Modelling \
             Whole-Life Pavement Performance\" (one realization each); {ours}"
        );
        let caveats = paper::caveats(data, which);
        if !caveats.is_empty() {
            let _ = writeln!(o, "\n**Set-up differs from the paper's, so the comparison is indicative only:**\n");
            for c in &caveats {
                let _ = writeln!(o, "- {c}");
            }
        }
        if rows.is_empty() {
            let _ = writeln!(o, "\nNo quantity of the paper's could be computed from this directory.");
        } else {
            let _ = writeln!(o);
            header(&mut o, &["setting", "quantity", "paper", "this study", "median [IQR]", "5–95 % spread", "verdict"]);
            for r in &rows {
                row(
                    &mut o,
                    &[
                        r.setting.clone(),
                        r.quantity.clone(),
                        r.paper.clone(),
                        r.ours.clone(),
                        r.middle.clone(),
                        r.spread.clone(),
                        r.verdict.clone(),
                    ],
                );
            }
        }
    }

    // Figures.
    let _ = writeln!(o, "\n## Figures\n");
    let _ = writeln!(
        o,
        "Each figure is a PNG (embedded) and an SVG with the same content, in `{FIGURES_DIR}/`. Colours mark \
         the cases and are the same in every figure."
    );
    for n in notes {
        let _ = writeln!(o, "\n*{n}*");
    }
    for f in figs {
        let _ = writeln!(o, "\n### {}\n", f.heading);
        let _ = writeln!(o, "![{}]({FIGURES_DIR}/{}.png)\n", cell(&f.heading), f.stem);
        let _ = writeln!(o, "*How to read:* {} ([SVG]({FIGURES_DIR}/{}.svg))", f.how_to_read, f.stem);
    }

    // Model-validity stop (criteria.stop_rut_mm).
    if data.stopped > 0 {
        let _ = writeln!(o, "\n## Model-validity stop\n");
        let early: usize = data.finals.iter().flatten().map(|f| f.stopped_before_failure).sum();
        let _ = writeln!(
            o,
            "{} realizations reached the model-validity stop (`criteria.stop_rut_mm`, see STUDY_FILE.md) \
             and stopped accumulating damage there; their later history rows hold that state, so the rut \
             and fatigue curves flatten after failure. {}",
            data.stopped,
            if early == 0 {
                "Each stopped after its failure life, so no critical or failure life is affected.".to_owned()
            } else {
                format!(
                    "{early} of them stopped before their failure life (one point's rut ran away to 500 mm while \
                     the 95th percentile was still below the failure depth): they have no failure life and are \
                     not in its n."
                )
            }
        );
    }

    // Spatial repeatability (dynamic cases).
    let rep: Vec<(&crate::aggregate::GroupSummary, &crate::report::data::FinalState)> = data
        .groups
        .iter()
        .zip(&data.finals)
        .filter_map(|(g, f)| f.as_ref().filter(|f| f.force_concentration.n > 0).map(|f| (g, f)))
        .collect();
    if !rep.is_empty() {
        let _ = writeln!(o, "\n## Spatial repeatability of the fleet's tyre forces\n");
        let _ = writeln!(
            o,
            "Per realization, on the initial road (`realizations.force_correlation`, `force_concentration`): \
             the share-weighted mean correlation of the force histories along the section of corresponding \
             axles of different vehicle types (Cole and Cebon's spatial repeatability; 1: every vehicle loads \
             the same spots alike), and the 95th percentile of the fleet-normalised aggregate force \
             Σ w·F⁴ / mean along the section (1: every spot loaded alike; `force_concentration_fatigue`, \
             `_subgrade` and `aggregate_p95_static*` in the table hold the damage laws' exponents). \
             Mean [95 % CI of the mean], median [IQR], 5–95 % spread over replicates.\n"
        );
        header(
            &mut o,
            &[
                "L2",
                "fleet",
                "case",
                "force correlation",
                "median [IQR]",
                "p05 – p95",
                "n",
                "force concentration",
                "median [IQR]",
                "p05 – p95",
                "n",
            ],
        );
        let f3 = |x: f64| format!("{x:.3}");
        for (g, f) in rep {
            let mut cells = vec![format!("{}", g.l2), cell(&g.fleet), case_label(&g.case)];
            cells.extend(stat_cells(&f.force_correlation, &f3, "one vehicle type"));
            cells.extend(stat_cells(&f.force_concentration, &f3, "static loads"));
            row(&mut o, &cells);
        }
    }

    // Failed realizations.
    let _ = writeln!(o, "\n## Failed realizations\n");
    if data.failed.is_empty() {
        let _ = writeln!(o, "None.");
    } else {
        let _ = writeln!(o, "{} realizations ended in an error (recorded with status \"error\"):\n", data.failed.len());
        header(&mut o, &["realization", "error"]);
        for f in &data.failed {
            row(&mut o, &[format!("`{}`", f.id), f.message.clone()]);
        }
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::paper::tests_support::data_for_keys;

    #[test]
    fn model_validity_stop_section_appears_only_when_a_realization_stopped() {
        let mut data = data_for_keys(&[(1.0, 0.0, "minor")]);
        let none = render(&data, None, &[], &[]);
        assert!(!none.contains("## Model-validity stop"));
        data.stopped = 7;
        let some = render(&data, None, &[], &[]);
        let at = some.find("## Model-validity stop").expect("section present");
        assert!(at < some.find("## Failed realizations").unwrap(), "stop section precedes the failures");
        assert!(some.contains("7 realizations reached the model-validity stop"));
    }
}
