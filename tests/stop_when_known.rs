//! `output.curves = "to-outputs"` (issue 30 item 1): every realization ends after the first
//! increment at which the study's outputs are known, and the study's lives, PLRF (Eq 18), SE
//! (Eq 19), summaries and sensitivity outputs are byte-identical to the run to the horizon.
//! The oracle of where a realization ends is read from the run to the horizon alone.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use wlppm::store::{self, CurveRow, GroupSummaryRow, RealizationRow, SeriesRow};

fn wlppm(args: &[&str]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_wlppm"));
    c.args(args).env_remove("WLPPM_INJECT_FAILURE");
    c.output().expect("run wlppm")
}

fn ok(o: Output) {
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
}

fn smoke() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/studies/smoke.toml")).unwrap()
}

/// The smoke study with `curves` set (its snapshots, at 0.15 M and the 0.3 M horizon, keep
/// replicate 0 running to the horizon; the others end early).
fn study(dir: &Path, name: &str, curves: &str, variant: &dyn Fn(String) -> String) -> PathBuf {
    let text = variant(smoke()).replace(
        "snapshot_passes = [0.15e6, 0.3e6]",
        &format!("snapshot_passes = [0.15e6, 0.3e6]\ncurves = \"{curves}\""),
    );
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn run(study: &Path, out: &Path, threads: &str) {
    ok(wlppm(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--no-report",
        "--quiet",
        "--threads",
        threads,
    ]));
}

fn parts<T: store::Table>(dir: &Path, table: &str) -> Vec<T> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join(table)).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    files.iter().flat_map(|f| store::read_table::<T>(f).unwrap()).collect()
}

/// Series by realization id, rows in increment order.
fn series(dir: &Path) -> BTreeMap<String, Vec<SeriesRow>> {
    let mut out: BTreeMap<String, Vec<SeriesRow>> = BTreeMap::new();
    for r in parts::<SeriesRow>(dir, "series") {
        out.entry(r.key().id()).or_default().push(r);
    }
    out
}

#[test]
fn to_outputs_gives_the_lives_plrf_se_and_summaries_of_the_run_to_the_horizon_for_less_work() {
    // The smoke study as it is (case 3 fails first: SE asks nothing more of the others), and a
    // copy whose Eq 19 reference is case 1, listed after case 3, with earlier fatigue criteria:
    // case 3 then fails before the reference and must run on to the reference's failure.
    check_against_the_horizon(&|t| t, "3", 0);
    let reference_1 = |t: String| {
        t.replace(r#"run = ["0", "1", "2", "3"]"#, r#"run = ["0", "3", "1", "2"]"#)
            .replace(r#"reference_case = "3""#, r#"reference_case = "1""#)
            .replace("critical_fatigue = 0.5 ", "critical_fatigue = 0.25")
            .replace("failure_fatigue = 1.0 ", "failure_fatigue = 0.5 ")
    };
    check_against_the_horizon(&reference_1, "1", 1);
}

/// Runs the smoke study `variant` to the horizon and to the outputs (1 and 2 threads) and
/// compares; `reference` is its Eq 19 reference case, `extended` the least number of
/// realizations that the reference's failure must keep running past their own lives.
fn check_against_the_horizon(variant: &dyn Fn(String) -> String, reference: &str, extended: usize) {
    let dir = tempfile::tempdir().unwrap();
    let (horizon, outputs, outputs2) = (dir.path().join("h"), dir.path().join("o"), dir.path().join("o2"));
    run(&study(dir.path(), "h.toml", "to-horizon", variant), &horizon, "2");
    let s = study(dir.path(), "o.toml", "to-outputs", variant);
    run(&s, &outputs, "1");
    run(&s, &outputs2, "2");

    // Determinism: any thread count, the same bytes.
    for f in ["summary.json", "replicate_metrics.parquet", "group_summary.parquet", "curves.parquet"] {
        assert!(std::fs::read(outputs.join(f)).unwrap() == std::fs::read(outputs2.join(f)).unwrap(), "{f}: threads");
    }
    // Lives, PLRF, SE and their summaries: the same as the run to the horizon, bit for bit —
    // all but the count of model-validity stops, which only the increments computed can reach
    // (a realization that failed long before them ends first).
    assert!(
        std::fs::read(horizon.join("replicate_metrics.parquet")).unwrap()
            == std::fs::read(outputs.join("replicate_metrics.parquet")).unwrap()
    );
    let summary = |d: &Path| -> serde_json::Value {
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
        v["groups"].as_array_mut().unwrap().iter_mut().for_each(|g| g["validity_stops"] = 0.into());
        v
    };
    let (sh, so) = (summary(&horizon), summary(&outputs));
    assert_eq!(serde_json::to_string(&sh).unwrap(), serde_json::to_string(&so).unwrap());
    let groups = |d: &Path| -> Vec<String> {
        parts_whole::<GroupSummaryRow>(d, "group_summary")
            .into_iter()
            .map(|g| format!("{:?}", GroupSummaryRow { validity_stops: 0, ..g }))
            .collect()
    };
    assert_eq!(groups(&horizon), groups(&outputs));

    let full = series(&horizon);
    let cut = series(&outputs);
    let rows_h: BTreeMap<String, RealizationRow> =
        parts::<RealizationRow>(&horizon, "realizations").into_iter().map(|r| (r.key().id(), r)).collect();
    let rows_o: BTreeMap<String, RealizationRow> =
        parts::<RealizationRow>(&outputs, "realizations").into_iter().map(|r| (r.key().id(), r)).collect();
    let last_h = |id: &str| full[id].last().unwrap().passes;
    let (mut ended_early, mut rows_saved, mut ran_on) = (0, 0, 0);
    for (id, h) in &rows_h {
        let o = &rows_o[id];
        assert_eq!(
            (o.critical_passes, o.failure_passes, &o.failure_mode),
            (h.critical_passes, h.failure_passes, &h.failure_mode),
            "{id}"
        );
        // The computed rows are the run to the horizon's, bit for bit.
        let (f, c) = (&full[id], &cut[id]);
        assert_eq!(format!("{:?}", c), format!("{:?}", &f[..c.len()]), "{id}");
        // Where it ended, from the run to the horizon alone: the first row after both lives,
        // at or past the reference case's failure (for SE), at or past the snapshots
        // (replicate 0) — the deterministic case 0 serves every replicate and runs to the horizon.
        let reference_id = id.replace(&format!("case={}/", h.case), &format!("case={reference}/"));
        let mut at_least = if h.case == reference { 0.0 } else { rows_h[&reference_id].failure_passes.unwrap_or(0.0) };
        if h.replicate == 0 || h.case == "0" {
            at_least = f64::INFINITY;
        }
        let end = |at_least: f64| {
            match (h.critical_passes, h.failure_passes) {
                (Some(nc), Some(nf)) => f.iter().position(|r| r.passes > nc && r.passes > nf && r.passes >= at_least),
                _ => None,
            }
            .map_or(f.len(), |k| k + 1)
        };
        let want = end(at_least);
        if want > end(0.0) && h.replicate != 0 && h.case != "0" {
            ran_on += 1;
        }
        assert_eq!(c.len(), want, "{id}: rows computed");
        if c.len() < f.len() {
            ended_early += 1;
            rows_saved += f.len() - c.len();
            assert_eq!(o.passes, Some(c.last().unwrap().passes));
            assert!(o.passes.unwrap() < last_h(id));
            // The end-of-run values are not the horizon's: null.
            assert!(o.rut_p95_mm.is_none() && o.fatigue_p95.is_none() && o.iri_mm_per_m.is_none());
        } else {
            assert_eq!(format!("{o:?}"), format!("{h:?}"), "{id}: ran to the horizon");
        }
    }
    assert!(ended_early >= 4 && rows_saved >= 50, "{ended_early} realizations ended early, {rows_saved} rows saved");
    assert!(ran_on >= extended, "{ran_on} realizations ran on to the reference's failure");

    // The curves end where a group's first replicate ended; every point drawn is the run to the
    // horizon's.
    let curves_h = parts_whole::<CurveRow>(&horizon, "curves");
    let curves_o = parts_whole::<CurveRow>(&outputs, "curves");
    assert!(curves_o.len() < curves_h.len());
    for o in &curves_o {
        let h = curves_h.iter().find(|h| h.case == o.case && h.l2 == o.l2 && h.increment == o.increment).unwrap();
        assert_eq!(format!("{o:?}"), format!("{h:?}"));
    }
}

/// The smoke study with its L2 = 3.5 law only (a sensitivity study runs one law per point).
fn one_law_smoke() -> String {
    let smoke = smoke();
    let i = smoke.find("[[subgrade_laws]]").unwrap();
    let j = smoke.find("[[fleets]]").unwrap();
    format!("{}[[subgrade_laws]]\nl2 = 3.5\nl1_mm = 4.63e6\n\n{}", &smoke[..i], &smoke[j..])
}

fn parts_whole<T: store::Table>(dir: &Path, table: &str) -> Vec<T> {
    store::read_table::<T>(&store::whole_path(dir, table)).unwrap()
}

/// A small Morris study around the smoke study: every index and output value is the same with
/// the realizations ended once their outputs are known (the default of a sensitivity study
/// without end-of-run outputs) as with every realization run to the horizon.
#[test]
fn a_sensitivity_study_gives_the_same_indices_and_values_to_the_outputs_as_to_the_horizon() {
    let dir = tempfile::tempdir().unwrap();
    let base = one_law_smoke()
        .replace("replicates = 3", "replicates = 2")
        .replace(r#"run = ["0", "1", "2", "3"]"#, r#"run = ["0", "1", "3"]"#)
        .replace("snapshot_passes = [0.15e6, 0.3e6]", "")
        // Earlier failures, so that most realizations can end before the horizon.
        .replace("critical_fatigue = 0.5 ", "critical_fatigue = 0.2 ")
        .replace("failure_fatigue = 1.0 ", "failure_fatigue = 0.4 ");
    let sensitivity = r#"
[sensitivity]
design = "morris"
trajectories = 2
levels = 4
seed = 3
bootstrap = 50
outputs = ["failure_rmst_passes", "critical_rmst_passes", "p_failure", "p_critical", "failure_passes", "critical_passes", "plrf_percent", "se_percent", "fatigue_failure_share"]
at_passes = [0.1e6, 0.2e6]
[[sensitivity.factors]]
path = "pavement.asphalt.thickness_mm"
min = 105.0
max = 125.0
[[sensitivity.factors]]
path = "traffic.passes_per_year"
min = 60000.0
max = 90000.0
"#;
    let default = dir.path().join("d.toml");
    std::fs::write(&default, format!("{base}\n{sensitivity}")).unwrap();
    let horizon = dir.path().join("h.toml");
    std::fs::write(&horizon, format!("{}\ncurves = \"to-horizon\"\n{sensitivity}", base)).unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    ok(wlppm(&["run", default.to_str().unwrap(), "--out", a.to_str().unwrap(), "--quiet"]));
    ok(wlppm(&["run", horizon.to_str().unwrap(), "--out", b.to_str().unwrap(), "--quiet"]));
    for f in ["design.parquet", "point_summary.parquet", "sensitivity.parquet", "sensitivity.csv", "sensitivity.json"] {
        assert!(std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(), "{f} differs");
    }
    // The default ended realizations early (and says so in each point's study file).
    let point = std::fs::read_to_string(a.join("points/p00000/study.json")).unwrap();
    assert!(point.contains("to-outputs"), "{point}");
    let (mut early, mut total) = (0, 0);
    for p in 0..6 {
        let d = a.join(format!("points/p{p:05}"));
        let rows = parts::<RealizationRow>(&d, "realizations");
        let horizon_passes =
            series(&b.join(format!("points/p{p:05}"))).values().map(|s| s.last().unwrap().passes).fold(0.0, f64::max);
        total += rows.len();
        early += rows.iter().filter(|r| r.passes.unwrap() < horizon_passes).count();
    }
    // Case 0 (smooth, uniform, static: a third of them) never fails and serves every replicate.
    assert!(early * 2 >= total, "{early} of {total} realizations ended early");
}

/// A sensitivity study that asks for an end-of-run output (all outputs, by default) and for
/// `to-outputs` is refused, naming the field and a fix; the fix is accepted.
#[test]
fn to_outputs_with_an_end_of_run_output_is_refused_with_a_fix_that_is_accepted() {
    let dir = tempfile::tempdir().unwrap();
    let factors = "[[sensitivity.factors]]\npath = \"thickness.cov\"\nmin = 0.05\nmax = 0.08\n";
    let plan = |curves: &str| {
        let text = one_law_smoke().replace(
            "snapshot_passes = [0.15e6, 0.3e6]",
            &format!("snapshot_passes = [0.15e6, 0.3e6]\ncurves = \"{curves}\""),
        );
        let p = dir.path().join(format!("{curves}.toml"));
        std::fs::write(&p, format!("{text}\n[sensitivity]\ndesign = \"morris\"\n{factors}")).unwrap();
        wlppm(&["plan", p.to_str().unwrap()])
    };
    let o = plan("to-outputs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("field `output.curves`") && err.contains("rut_p95_mm, fatigue_p95, iri_mm_per_m"), "{err}");
    assert!(err.contains("output.curves = \"to-horizon\""), "{err}");
    ok(plan("to-horizon"));
}
