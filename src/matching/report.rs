//! The results of a history-matching run: `implausibility.parquet`, `history_matching.json`,
//! `report.md` and the views (`figures/views-wave-N.svg`).
//!
//! What binds: a target **binds** at a point with some score ≥ c (ruled out by the maximum rule)
//! when it has that point's largest score;
//! the table counts, per target, how often it binds, how often it alone exceeds the cut-off, and
//! its smallest score over every evaluated point (a target no point meets is irreconcilable with
//! these inputs' ranges by itself). Two targets are **never met together** when no evaluated
//! point has both scores below the cut-off while each is met somewhere.

use std::fmt::Write as _;
use std::path::Path;

use serde_json::json;

use super::implausibility::{kth_largest, TargetFit};
use super::study::{MatchingStudy, Wave};
use super::waves::view;
use crate::sensitivity::factors;
use crate::store::column::table;
use crate::store::{self, TableMeta};
use crate::{Error, Result};

table! {
    /// `implausibility`: per wave (0 = the study's own settings), point and target, the
    /// target's fit.
    ImplausibilityRow = "implausibility" {
        /// Wave (1-based; 0 = the base study as written, `defaults/`).
        wave: u32 [""],
        /// Point of the wave (`wave-N/points/pNNNNN`).
        point: u32 [""],
        /// Target name.
        target: String [""],
        /// Its quantity.
        quantity: String [""],
        /// Case.
        case: String [""],
        /// Subgrade law L2.
        l2: f64 [""],
        /// "printed" or "implied".
        kind: String [""],
        /// Observed value z.
        observed: f64 [""],
        /// Replicate mean (censored values at their bounds).
        mean: Option<f64> [""],
        /// Replicate variance (R − 1).
        variance: Option<f64> [""],
        /// Implausibility I (a lower bound when censored; 0 when undecided).
        implausibility: Option<f64> [""],
        /// I scaled to the cut-off's tail at its degrees of freedom (what the rule compares).
        score: Option<f64> [""],
        /// Welch–Satterthwaite degrees of freedom (null: infinite).
        dof: Option<f64> [""],
        /// Replicates used.
        used: u32 [""],
        /// Replicates censored.
        censored: u32 [""],
        /// 1 when the target could not be judged at this point.
        undecided: u32 [""],
        /// 1 when the point is not ruled out by the study's rule.
        kept: u32 [""],
    }
}

fn fin(x: f64) -> Option<f64> {
    Some(x).filter(|x| x.is_finite())
}

fn g(x: f64) -> String {
    if !x.is_finite() {
        "—".into()
    } else if x.abs() >= 1e4 {
        format!("{x:.3e}")
    } else {
        format!("{x:.3}")
    }
}

fn rows(m: &MatchingStudy, wave: u32, point: u32, fits: &[TargetFit], kept: bool) -> Vec<ImplausibilityRow> {
    m.targets
        .iter()
        .zip(fits)
        .map(|(t, f)| ImplausibilityRow {
            wave,
            point,
            target: t.name.clone(),
            quantity: t.quantity.clone(),
            case: t.case.clone(),
            l2: t.l2,
            kind: t.kind.clone(),
            observed: t.observed,
            mean: fin(f.mean),
            variance: fin(f.variance),
            implausibility: fin(f.implausibility),
            score: fin(f.score),
            dof: fin(f.dof),
            used: f.used,
            censored: f.censored,
            undecided: u32::from(f.undecided),
            kept: u32::from(kept),
        })
        .collect()
}

/// Per-target binding statistics over every evaluated point.
struct Binding {
    binds: usize,
    above: usize,
    alone: usize,
    min_score: f64,
}

/// Writes the tables, JSON, report and figures of a finished run.
pub fn write(m: &MatchingStudy, out: &Path, waves: &[Wave], shares: &[f64], defaults: &[TargetFit]) -> Result<()> {
    let c = m.spec.cutoff;
    let rule = m.spec.rule();
    let nt = m.targets.len();
    let def_scores: Vec<f64> = defaults.iter().map(|f| f.score).collect();
    let def_kept = super::implausibility::not_ruled_out(&def_scores, rule, c);
    let mut table = rows(m, 0, 0, defaults, def_kept);
    for (w, wave) in waves.iter().enumerate() {
        for (p, f) in wave.fits.iter().enumerate() {
            table.extend(rows(m, w as u32 + 1, p as u32, f, wave.kept[p]));
        }
    }
    let meta = TableMeta { study: m.wave1.name.clone(), seed: m.wave1.seed };
    store::write_whole(out, &table, &meta)?;

    // Binding targets, pairs, best points (over every wave's points).
    let all: Vec<Vec<f64>> = waves.iter().flat_map(|w| (0..w.fits.len()).map(|p| w.scores(p))).collect();
    let mut bind: Vec<Binding> =
        (0..nt).map(|_| Binding { binds: 0, above: 0, alone: 0, min_score: f64::INFINITY }).collect();
    let mut met_together = vec![vec![0usize; nt]; nt];
    for s in &all {
        let top = (0..nt).max_by(|&a, &b| s[a].total_cmp(&s[b]));
        let n_above = s.iter().filter(|&&x| x >= c).count();
        for t in 0..nt {
            bind[t].min_score = bind[t].min_score.min(s[t]);
            if s[t] >= c {
                bind[t].above += 1;
                if n_above == 1 {
                    bind[t].alone += 1;
                }
            }
            for u in 0..nt {
                if s[t] < c && s[u] < c {
                    met_together[t][u] += 1;
                }
            }
        }
        if let (Some(t), true) = (top, s.iter().any(|&x| x >= c)) {
            bind[t].binds += 1;
        }
    }
    let never: Vec<(usize, usize)> = (0..nt)
        .flat_map(|a| (a + 1..nt).map(move |b| (a, b)))
        .filter(|&(a, b)| met_together[a][b] == 0 && met_together[a][a] > 0 && met_together[b][b] > 0)
        .collect();
    let best = |k: usize| -> Option<(usize, usize, f64)> {
        let mut b: Option<(usize, usize, f64)> = None;
        for (w, wave) in waves.iter().enumerate() {
            for p in 0..wave.fits.len() {
                let v = kth_largest(&wave.scores(p), k);
                if b.is_none_or(|(_, _, x)| v < x) {
                    b = Some((w, p, v));
                }
            }
        }
        b
    };
    let values_of = |w: usize, p: usize| -> serde_json::Map<String, serde_json::Value> {
        let s = &waves[w].study;
        s.factors.iter().zip(&s.values[p]).map(|(f, v)| (f.name.clone(), json!(factors::text(v)))).collect()
    };
    let all_met = all.iter().filter(|s| s.iter().all(|&x| x < c)).count();

    let wave_docs: Vec<serde_json::Value> = waves
        .iter()
        .enumerate()
        .map(|(w, wave)| {
            let n = wave.fits.len();
            let k = wave.kept.iter().filter(|&&k| k).count();
            let minmax = (0..n).map(|p| kth_largest(&wave.scores(p), 1)).fold(f64::INFINITY, f64::min);
            let min2 = (0..n).map(|p| kth_largest(&wave.scores(p), 2)).fold(f64::INFINITY, f64::min);
            json!({
                "wave": w + 1, "points": n, "not_ruled_out": k, "not_ruled_out_fraction": k as f64 / n.max(1) as f64,
                "emulated_region_fraction": shares.get(w).copied(),
                "min_max_score": fin(minmax), "min_second_max_score": fin(min2),
                "realizations": wave.study.realizations(),
            })
        })
        .collect();
    let target_docs: Vec<serde_json::Value> = m
        .targets
        .iter()
        .enumerate()
        .map(|(t, spec_t)| {
            json!({"target": spec_t.name, "kind": spec_t.kind, "quantity": spec_t.quantity, "case": spec_t.case,
                   "l2": spec_t.l2, "observed": spec_t.observed, "observation_sd": spec_t.observation_sd,
                   "discrepancy_sd": spec_t.discrepancy_sd, "source": spec_t.source,
                   "binds": bind[t].binds, "above_cutoff": bind[t].above, "alone_above_cutoff": bind[t].alone,
                   "min_score": fin(bind[t].min_score), "defaults_score": fin(defaults[t].score),
                   "defaults_mean": fin(defaults[t].mean)})
        })
        .collect();
    let best_doc = |k: usize| {
        best(k).map(|(w, p, v)| json!({"wave": w + 1, "point": p, "score": fin(v), "values": values_of(w, p)}))
    };
    let doc = json!({
        "study": m.wave1.name, "cutoff": c, "rule": m.spec.rule, "waves": wave_docs,
        "points_meeting_every_target": all_met,
        "best_by_max": best_doc(1), "best_by_second_max": best_doc(2),
        "defaults": {"max_score": fin(kth_largest(&def_scores, 1)), "second_max_score": fin(kth_largest(&def_scores, 2)),
                     "not_ruled_out": def_kept},
        "targets": target_docs,
        "never_met_together": never.iter().map(|&(a, b)| json!([m.targets[a].name, m.targets[b].name])).collect::<Vec<_>>(),
        "factors": m.wave1.factors.iter().map(|f| f.name.clone()).collect::<Vec<_>>(),
    });
    let text = serde_json::to_string_pretty(&doc).map_err(|e| Error::numerical(super::study::MARKER, e.to_string()))?;

    // Figures: per wave, the views of every pair of factors.
    let fig_dir = out.join("figures");
    std::fs::create_dir_all(&fig_dir).map_err(|e| Error::io(&fig_dir, e))?;
    for (w, wave) in waves.iter().enumerate() {
        let stat: Vec<f64> = (0..wave.fits.len()).map(|p| kth_largest(&wave.scores(p), rule.order())).collect();
        let svg = views_svg(m, wave, &stat, &format!("wave {} — {} points", w + 1, wave.fits.len()));
        store::write_atomic(&fig_dir.join(format!("views-wave-{}.svg", w + 1)), svg.as_bytes())?;
    }

    // report.md
    let mut md = String::new();
    let _ = writeln!(md, "# History matching: {}\n", m.wave1.name);
    let _ = writeln!(
        md,
        "{} targets, {} factors, rule: the {} score against the cut-off {c} (a point is ruled out when it is ≥ {c}); \
         {} replicates per point. Every number below is in `history_matching.json` and `implausibility.parquet`.\n",
        nt,
        m.wave1.factors.len(),
        m.spec.rule,
        m.wave1.plans[0].replicates
    );
    let _ = writeln!(md, "| wave | points | not ruled out | fraction | emulated region after it | min max score | min 2nd-max score |\n|---|---|---|---|---|---|---|");
    for d in &wave_docs {
        let f = |k: &str| d[k].as_f64().map_or("—".into(), g);
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} |",
            d["wave"],
            d["points"],
            d["not_ruled_out"],
            f("not_ruled_out_fraction"),
            f("emulated_region_fraction"),
            f("min_max_score"),
            f("min_second_max_score")
        );
    }
    let _ = writeln!(
        md,
        "\nPoints meeting every target (max score < {c}): {all_met} of {}. The study's own settings (`defaults/`): \
         max score {}, second-max {} — {} by the rule.\n",
        all.len(),
        g(kth_largest(&def_scores, 1)),
        g(kth_largest(&def_scores, 2)),
        if def_kept { "not ruled out" } else { "ruled out" }
    );
    for (k, label) in [(1usize, "maximum"), (2, "second maximum")] {
        if let Some((w, p, v)) = best(k) {
            let vals: Vec<String> =
                values_of(w, p).iter().map(|(n, v)| format!("{n} = {}", v.as_str().unwrap_or(""))).collect();
            let _ =
                writeln!(md, "Smallest {label} score: {} at wave {} point {p} ({}).\n", g(v), w + 1, vals.join(", "));
        }
    }
    let _ = writeln!(md, "## Which targets bind\n\nbinds: points with a score ≥ {c} (ruled out by the maximum rule) where the target has the largest score; above: points where its score is ≥ {c}; alone: points where it is the only one above; min score: its smallest score over every evaluated point.\n");
    let _ = writeln!(md, "| target | kind | observed | defaults' mean | defaults' score | binds | above | alone | min score |\n|---|---|---|---|---|---|---|---|---|");
    let mut order: Vec<usize> = (0..nt).collect();
    order.sort_by(|&a, &b| bind[b].binds.cmp(&bind[a].binds).then(a.cmp(&b)));
    for t in order {
        let s = &m.targets[t];
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            s.name,
            s.kind,
            g(s.observed),
            g(defaults[t].mean),
            g(defaults[t].score),
            bind[t].binds,
            bind[t].above,
            bind[t].alone,
            g(bind[t].min_score)
        );
    }
    if never.is_empty() {
        let _ = writeln!(md, "\nEvery pair of targets met somewhere is met together at some point.\n");
    } else {
        let _ = writeln!(md, "\nPairs never met together (each is met at some point, never both at one):\n");
        for (a, b) in &never {
            let _ = writeln!(md, "- {} & {}", m.targets[*a].name, m.targets[*b].name);
        }
        let _ = writeln!(md);
    }
    let _ = writeln!(md, "## Views\n\nFor each pair of factors the unit square is cut into {b} × {b} cells: below the diagonal the smallest rule score over the points in the cell (minimum implausibility; dark = low), above it the share of those points not ruled out (optical depth; dark = high).\n", b = m.spec.view_bins);
    for w in 0..waves.len() {
        let _ = writeln!(md, "![](figures/views-wave-{}.svg)\n", w + 1);
    }
    let _ = writeln!(md, "## Factors\n\n| factor | range / values |\n|---|---|");
    for f in &m.wave1.factors {
        let r = match &f.dist {
            factors::Dist::Uniform(a, b) => format!("uniform {} … {}", g(*a), g(*b)),
            factors::Dist::LogUniform(a, b) => format!("log-uniform {} … {}", g(*a), g(*b)),
            factors::Dist::Normal { mean, sd, min, max } => format!("normal {mean} ± {sd} in [{min}, {max}]"),
            factors::Dist::Discrete(v, _) => v.iter().map(factors::text).collect::<Vec<_>>().join(", "),
        };
        let _ = writeln!(md, "| {} | {r} |", f.name);
    }
    store::write_atomic(&out.join("report.md"), md.as_bytes())?;
    store::write_atomic(&out.join(super::study::MARKER), (text + "\n").as_bytes())?;
    Ok(())
}

/// The views of every factor pair of one wave as one SVG matrix (cell colour: grey scale).
fn views_svg(m: &MatchingStudy, wave: &Wave, stat: &[f64], title: &str) -> String {
    let k = m.wave1.factors.len();
    let bins = m.spec.view_bins;
    let c = m.spec.cutoff;
    let cell = 8.0;
    let panel = cell * bins as f64 + 6.0;
    let left = 150.0;
    let top = 40.0;
    let size = left + panel * k as f64 + 20.0;
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{size}\" height=\"{}\" font-family=\"sans-serif\" font-size=\"10\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n<text x=\"10\" y=\"18\" font-size=\"13\">{title}: minimum implausibility (below the diagonal; black = 0, white ≥ {}) and optical depth (above; black = all kept)</text>\n",
        size + 10.0,
        2.0 * c
    );
    let kept = &wave.kept;
    for i in 0..k {
        let name = &m.wave1.factors[i].name;
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}</text>",
            left - 4.0,
            top + panel * i as f64 + panel / 2.0,
            name.replace('&', "&amp;").replace('<', "&lt;")
        );
        for j in 0..k {
            if i == j {
                continue;
            }
            // Rows i (y), columns j (x).
            let cells = view(&wave.study.unit, stat, kept, j, i, bins);
            let (x0, y0) = (left + panel * j as f64, top + panel * i as f64);
            for a in 0..bins {
                for b in 0..bins {
                    let cl = cells[a * bins + b];
                    let shade = if cl.points == 0 {
                        None
                    } else if i > j {
                        Some((cl.min_implausibility / (2.0 * c)).clamp(0.0, 1.0))
                    } else {
                        Some(1.0 - cl.optical_depth)
                    };
                    let fill = match shade {
                        None => "#f0d0d0".to_owned(),
                        Some(v) => {
                            let q = (v * 255.0).round() as u8;
                            format!("#{q:02x}{q:02x}{q:02x}")
                        }
                    };
                    // Factor j along x (a), factor i up (b).
                    let _ = writeln!(
                        s,
                        "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{cell}\" height=\"{cell}\" fill=\"{fill}\"/>",
                        x0 + cell * a as f64,
                        y0 + cell * (bins - 1 - b) as f64
                    );
                }
            }
        }
    }
    s.push_str("</svg>\n");
    s
}
