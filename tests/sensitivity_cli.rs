//! `wlppm run` / `plan` on sensitivity studies: bad `[sensitivity]` input is refused before
//! anything is written (exit 2, the field named), and a small Morris study gives byte-identical
//! tables for any thread count and after a resume.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn wlppm(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wlppm")).args(args).output().expect("run wlppm")
}

/// The smoke study with one law, cases 0 and 3, 2 replicates, and `sensitivity` appended.
fn study(dir: &Path, sensitivity: &str) -> PathBuf {
    let smoke = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/studies/smoke.toml")).unwrap();
    let i = smoke.find("[[subgrade_laws]]").unwrap();
    let j = smoke.find("[[fleets]]").unwrap();
    let text = format!("{}[[subgrade_laws]]\nl2 = 3.5\nl1_mm = 4.63e6\n\n{}", &smoke[..i], &smoke[j..])
        .replace("replicates = 3", "replicates = 2")
        .replace(r#"run = ["0", "1", "2", "3"]"#, r#"run = ["0", "3"]"#);
    let p = dir.join("s.toml");
    std::fs::write(&p, format!("{text}\n{sensitivity}")).unwrap();
    p
}

const MORRIS: &str = r#"
[sensitivity]
design = "morris"
trajectories = 2
levels = 4
seed = 3
bootstrap = 50
[[sensitivity.factors]]
path = "pavement.asphalt.thickness_mm"
min = 115.0
max = 135.0
[[sensitivity.factors]]
path = "damage.cycle_counting"
values = ["peak", "rainflow"]
[[sensitivity.factors]]
path = "fleets[*].vehicles[*].suspension.suspension_damping_ns_per_m"
name = "damping scale"
scale = true
min = 0.8
max = 1.2
"#;

fn refused(sensitivity: &str, field: &str) {
    let dir = tempfile::tempdir().unwrap();
    let s = study(dir.path(), sensitivity);
    let out = dir.path().join("out");
    let o = wlppm(&["run", s.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(&format!("field `{field}`")), "expected field {field}: {err}");
    assert!(!out.exists(), "nothing may be written: {err}");
}

#[test]
fn bad_sensitivity_tables_are_refused_with_the_field_named_and_nothing_written() {
    refused(
        "[sensitivity]\n[[sensitivity.factors]]\npath = \"thickness.cov\"\nmin = 0.05\nmax = 0.08\n",
        "sensitivity.design",
    );
    refused(
        "[sensitivity]\ndesign = \"morris\"\n[[sensitivity.factors]]\npath = \"pavement.asphalt.thicknes_mm\"\nmin = 1.0\nmax = 2.0\n",
        "sensitivity.factors[0].path",
    );
    refused(
        "[sensitivity]\ndesign = \"morris\"\n[[sensitivity.factors]]\npath = \"damage.cycle_counting\"\nvalues = [\"peak\", \"rainflo\"]\n",
        "sensitivity.factors[0].values[1]",
    );
    refused(
        "[sensitivity]\ndesign = \"sobol\"\nsamples = 100\n[[sensitivity.factors]]\npath = \"thickness.cov\"\nmin = 0.05\nmax = 0.08\n",
        "sensitivity.samples",
    );
    // A 2000 × 2000 grid: 4·10^6 points × 4 realizations > the 10 000 000 cap (refused before
    // the grid is enumerated).
    refused(
        "[sensitivity]\ndesign = \"grid\"\nlevels = 2000\n[[sensitivity.factors]]\npath = \"thickness.cov\"\nmin = 0.05\nmax = 0.08\n[[sensitivity.factors]]\npath = \"surface.initial_iri_mm_per_m\"\nmin = 2.0\nmax = 4.0\n",
        "sensitivity",
    );
    // A factor value the study validation refuses names the field and the design point.
    refused(
        "[sensitivity]\ndesign = \"grid\"\n[[sensitivity.factors]]\npath = \"thickness.cov\"\nvalues = [0.05, -0.5]\n",
        "thickness.cov",
    );
}

/// `plan --estimate` counts the table builds a run will make: one per distinct structure (here
/// the distinct asphalt thicknesses of the design, read from `plan --json`), not one per point.
#[test]
fn estimate_counts_one_table_build_per_distinct_structure() {
    let dir = tempfile::tempdir().unwrap();
    let s = study(dir.path(), MORRIS);
    let o = wlppm(&["plan", s.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0));
    let lines = String::from_utf8_lossy(&o.stdout).into_owned();
    let points = lines.lines().count();
    let mut thicknesses: Vec<String> = lines
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            v["values"]["pavement.asphalt.thickness_mm"].to_string()
        })
        .collect();
    thicknesses.sort();
    thicknesses.dedup();
    assert!(thicknesses.len() > 1 && thicknesses.len() < points, "{lines}");
    let o = wlppm(&["plan", s.to_str().unwrap(), "--estimate", "--threads", "1"]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(text.contains(&format!("plus {} influence-table builds", thicknesses.len())), "{text}");
}

#[test]
fn plan_lists_factor_paths_with_unit_and_default() {
    let o = wlppm(&["plan", "--factors"]);
    assert_eq!(o.status.code(), Some(0));
    let text = String::from_utf8_lossy(&o.stdout);
    let line = |p: &str| {
        text.lines().find(|l| l.starts_with(&format!("{p} "))).unwrap_or_else(|| panic!("{p}: {text}")).to_owned()
    };
    assert!(line("damage.fatigue_constant").contains("-40.7"));
    assert!(line("pavement.subgrade.cbr_percent").contains('%') && line("pavement.subgrade.cbr_percent").contains('4'));
    assert!(line("damage.cycle_counting").contains("peak | rainflow"));
    assert!(line("fleets[*].vehicles[*].suspension.suspension_damping_ns_per_m").contains("N·s/m"));
}

#[test]
fn morris_study_is_byte_identical_for_any_thread_count_and_after_resume() {
    let dir = tempfile::tempdir().unwrap();
    let s = study(dir.path(), MORRIS);
    let a = dir.path().join("a");
    let b = dir.path().join("b");
    let o = wlppm(&["run", s.to_str().unwrap(), "--out", a.to_str().unwrap(), "--threads", "1", "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let o = wlppm(&["run", s.to_str().unwrap(), "--out", b.to_str().unwrap(), "--threads", "2", "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let files = ["design.parquet", "point_summary.parquet", "sensitivity.parquet", "sensitivity.json", "report.md"];
    for f in files {
        let (x, y) = (std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap());
        assert!(x == y, "{f} differs between 1 and 2 threads");
    }
    // 2 trajectories × (3 + 1) points.
    assert!(a.join("points/p00007/summary.json").exists() && !a.join("points/p00008").exists());
    let report = std::fs::read_to_string(a.join("report.md")).unwrap();
    assert!(report.contains("μ*") && report.contains("damping scale"), "{report}");
    // Resume after losing a point's aggregated tables: the same bytes.
    std::fs::remove_file(a.join("points/p00003/summary.json")).unwrap();
    let o = wlppm(&["run", s.to_str().unwrap(), "--out", a.to_str().unwrap(), "--threads", "2", "--resume", "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    for f in files {
        assert!(std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(), "{f} differs after resume");
    }
    // A plain rerun over the finished study (the up arrow) is staged beside it and replaces it
    // in one step: the same bytes, no staging directory left; a shard over it is refused.
    let o = wlppm(&["run", s.to_str().unwrap(), "--out", b.to_str().unwrap(), "--threads", "2"]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{e}");
    assert!(e.contains("stay in place until this run is complete"), "{e}");
    for f in files {
        assert!(std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(), "{f} differs after a rerun");
    }
    assert!(!dir.path().join(".b.wlppm-staging").exists());
    let o = wlppm(&["run", s.to_str().unwrap(), "--out", b.to_str().unwrap(), "--shard", "0/2", "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("finished sensitivity study"));
}

/// Two shards of a sensitivity study in one directory, then `wlppm merge`: the same tables as
/// a single run, byte for byte (with `sensitivity.at_passes` outputs read from the series parts).
#[test]
fn sharded_and_merged_sensitivity_study_equals_the_whole_run() {
    let dir = tempfile::tempdir().unwrap();
    let s = study(dir.path(), &MORRIS.replace("bootstrap = 50", "bootstrap = 50\nat_passes = [0.15e6]"));
    let whole = dir.path().join("whole");
    let sharded = dir.path().join("sharded");
    let ok = |o: Output| assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    ok(wlppm(&["run", s.to_str().unwrap(), "--out", whole.to_str().unwrap(), "--quiet"]));
    for shard in ["0/2", "1/2"] {
        ok(wlppm(&["run", s.to_str().unwrap(), "--out", sharded.to_str().unwrap(), "--shard", shard, "--quiet"]));
    }
    assert!(!sharded.join("sensitivity.parquet").exists(), "a shard does not analyse");
    ok(wlppm(&["merge", sharded.to_str().unwrap(), "--quiet"]));
    for f in ["design.parquet", "point_summary.parquet", "sensitivity.parquet", "sensitivity.json", "report.md"] {
        assert!(std::fs::read(whole.join(f)).unwrap() == std::fs::read(sharded.join(f)).unwrap(), "{f} differs");
    }
    let report = std::fs::read_to_string(whole.join("report.md")).unwrap();
    assert!(report.contains("rut_p95_mm@150000") && report.contains("_scatter.svg"), "{report}");
}

/// Each refusal names its field and suggests a fix, and the fix itself is accepted.
#[test]
fn sensitivity_refusals_suggest_fixes_that_are_accepted() {
    let cases: &[(&str, &str, &str, &str)] = &[
        // (table, field, fix text, the table with the fix applied)
        (
            "[sensitivity]\ndesign = \"morris\"\nlevels = 3\n[[sensitivity.factors]]\npath = \"thickness.cov\"\nmin = 0.05\nmax = 0.08\n",
            "sensitivity.levels",
            "use levels = 4",
            "[sensitivity]\ndesign = \"morris\"\nlevels = 4\n[[sensitivity.factors]]\npath = \"thickness.cov\"\nmin = 0.05\nmax = 0.08\n",
        ),
        (
            "[sensitivity]\ndesign = \"sobol\"\nsamples = 1\n[[sensitivity.factors]]\npath = \"thickness.cov\"\nmin = 0.05\nmax = 0.08\n",
            "sensitivity.samples",
            "use 8",
            "[sensitivity]\ndesign = \"sobol\"\nsamples = 8\n[[sensitivity.factors]]\npath = \"thickness.cov\"\nmin = 0.05\nmax = 0.08\n",
        ),
        (
            "[sensitivity]\ndesign = \"morris\"\n[[sensitivity.factors]]\npath = \"thickness.cov\"\nmin = 0.05\nmax = 0.08\n[[sensitivity.factors]]\npath = \"damage.cycle_counting\"\nvalues = [\"peak\"]\n",
            "sensitivity.factors[1].values",
            "add a second value",
            "[sensitivity]\ndesign = \"morris\"\n[[sensitivity.factors]]\npath = \"thickness.cov\"\nmin = 0.05\nmax = 0.08\n[[sensitivity.factors]]\npath = \"damage.cycle_counting\"\nvalues = [\"peak\", \"rainflow\"]\n",
        ),
        (
            "[sensitivity]\ndesign = \"morris\"\nsecond_order = true\n[[sensitivity.factors]]\npath = \"thickness.cov\"\nmin = 0.05\nmax = 0.08\n",
            "sensitivity.second_order",
            "use design = \"sobol\"",
            "[sensitivity]\ndesign = \"sobol\"\nsamples = 8\nsecond_order = true\n[[sensitivity.factors]]\npath = \"thickness.cov\"\nmin = 0.05\nmax = 0.08\n",
        ),
        (
            "[sensitivity]\ndesign = \"sobol\"\nsamples = 8\nconfidence = 95\n[[sensitivity.factors]]\npath = \"thickness.cov\"\nmin = 0.05\nmax = 0.08\n",
            "sensitivity.confidence",
            "use confidence = 0.95",
            "[sensitivity]\ndesign = \"sobol\"\nsamples = 8\nconfidence = 0.95\n[[sensitivity.factors]]\npath = \"thickness.cov\"\nmin = 0.05\nmax = 0.08\n",
        ),
        (
            "[sensitivity]\ndesign = \"sobol\"\nsamples = 8\ntarget_halfwidth = 0.1\nmax_samples = 12\n[[sensitivity.factors]]\npath = \"thickness.cov\"\nmin = 0.05\nmax = 0.08\n",
            "sensitivity.max_samples",
            "use max_samples = 128",
            "[sensitivity]\ndesign = \"sobol\"\nsamples = 8\ntarget_halfwidth = 0.1\nmax_samples = 128\n[[sensitivity.factors]]\npath = \"thickness.cov\"\nmin = 0.05\nmax = 0.08\n",
        ),
        (
            "[sensitivity]\ndesign = \"morris\"\ntarget_halfwidth = 0.1\n[[sensitivity.factors]]\npath = \"thickness.cov\"\nmin = 0.05\nmax = 0.08\n",
            "sensitivity.target_halfwidth",
            "use design = \"sobol\"",
            "[sensitivity]\ndesign = \"sobol\"\nsamples = 8\ntarget_halfwidth = 0.1\n[[sensitivity.factors]]\npath = \"thickness.cov\"\nmin = 0.05\nmax = 0.08\n",
        ),
        (
            "[sensitivity]\ndesign = \"sobol\"\nsamples = 8\ntarget_halfwidth = 0.1\ntarget_case = \"2\"\n[[sensitivity.factors]]\npath = \"thickness.cov\"\nmin = 0.05\nmax = 0.08\n",
            "sensitivity.target_case",
            "name one of 0, 3",
            "[sensitivity]\ndesign = \"sobol\"\nsamples = 8\ntarget_halfwidth = 0.1\ntarget_case = \"3\"\n[[sensitivity.factors]]\npath = \"thickness.cov\"\nmin = 0.05\nmax = 0.08\n",
        ),
    ];
    for (bad, field, fix, fixed) in cases {
        let dir = tempfile::tempdir().unwrap();
        let s = study(dir.path(), bad);
        let o = wlppm(&["plan", s.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(&format!("field `{field}`")) && err.contains(fix), "{field} / {fix}: {err}");
        let s = study(dir.path(), fixed);
        let o = wlppm(&["plan", s.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "the fix for {field}: {}", String::from_utf8_lossy(&o.stderr));
    }
}

/// The acceptance case of issue 26: a study whose only factor cannot change the IRI (the
/// critical rut depth: a criterion, read after the simulation) reports the IRI's realization
/// share as 1 (to 1e-9), and no share of any output leaves [0, 1]. sensitivity.json carries
/// the indices in SALib's layout.
#[test]
fn a_factor_that_cannot_change_an_output_leaves_it_all_to_the_realization() {
    let dir = tempfile::tempdir().unwrap();
    let table = "[sensitivity]\ndesign = \"morris\"\ntrajectories = 3\nseed = 3\nbootstrap = 50\n[[sensitivity.factors]]\npath = \"criteria.critical_rut_mm\"\nmin = 8.0\nmax = 12.0\n";
    let s = study(dir.path(), table);
    let out = dir.path().join("out");
    let o = wlppm(&["run", s.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("sensitivity.json")).unwrap()).unwrap();
    let results = doc["results"].as_array().unwrap();
    let find = |case: &str, output: &str| {
        results.iter().find(|r| r["case"] == case && r["output"] == output).unwrap_or_else(|| panic!("{case} {output}"))
    };
    let iri = find("3", "iri_mm_per_m");
    let total = iri["realization"]["total_share"].as_f64().unwrap();
    assert!((total - 1.0).abs() <= 1e-9, "{iri}");
    assert_eq!(iri["mu_star"][0].as_f64(), Some(0.0), "{iri}");
    assert_eq!(iri["names"][0], "criteria.critical_rut_mm");
    // The factor does move the critical life of case 3 (whose roads differ).
    assert!(find("3", "critical_rmst_passes")["mu_star"][0].as_f64().unwrap() > 0.0);
    for r in results {
        for k in ["main_share", "total_share", "design_main_share"] {
            if let Some(x) = r["realization"][k].as_f64() {
                assert!((0.0..=1.0).contains(&x), "{k} of {} {}: {x}", r["case"], r["output"]);
            }
        }
    }
}

/// A Sobol' study extended by raising `sensitivity.samples` and running with `--resume` runs
/// only the new points and ends byte-identical to a fresh run of the larger design (the
/// influence tables span the factors' corners, not the design's points). Its sensitivity.json
/// holds SALib's keys and the convergence over N/8 … N; sensitivity.csv is written.
#[test]
fn sobol_study_extended_with_resume_equals_a_fresh_run_of_the_larger_design() {
    let dir = tempfile::tempdir().unwrap();
    let table = |n: usize| {
        format!(
            "[sensitivity]\ndesign = \"sobol\"\nsamples = {n}\nseed = 3\nbootstrap = 40\nsecond_order = true\n\
             outputs = [\"failure_rmst_passes\", \"iri_mm_per_m\"]\ncases = [\"3\"]\n\
             [[sensitivity.factors]]\npath = \"thickness.cov\"\nmin = 0.04\nmax = 0.1\n\
             [[sensitivity.factors]]\npath = \"surface.initial_iri_mm_per_m\"\nmin = 2.0\nmax = 4.0\n"
        )
    };
    let small = study(dir.path(), &table(8));
    let ext = dir.path().join("ext");
    let fresh = dir.path().join("fresh");
    let run = |s: &Path, out: &Path, extra: &[&str]| {
        let mut args = vec!["run", s.to_str().unwrap(), "--out", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        let o = wlppm(&args);
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    run(&small, &ext, &["--quiet"]);
    let large = dir.path().join("large.toml");
    std::fs::write(&large, std::fs::read_to_string(&small).unwrap().replace("samples = 8", "samples = 16")).unwrap();
    // 8 new base rows × 6 points (second order: 2D + 2) × 2 replicates × cases 0 and 3.
    let said = run(&large, &ext, &["--resume"]);
    assert!(said.contains("(192 computed)"), "{said}");
    run(&large, &fresh, &["--quiet"]);
    for f in [
        "design.parquet",
        "point_summary.parquet",
        "sensitivity.parquet",
        "convergence.parquet",
        "sensitivity.csv",
        "sensitivity.json",
        "report.md",
    ] {
        assert!(std::fs::read(ext.join(f)).unwrap() == std::fs::read(fresh.join(f)).unwrap(), "{f} differs");
    }
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(ext.join("sensitivity.json")).unwrap()).unwrap();
    let r = &doc["results"][0];
    for k in ["names", "S1", "S1_conf", "ST", "ST_conf", "S2", "S2_conf", "corrected", "realization", "convergence"] {
        assert!(!r[k].is_null(), "{k} missing: {r}");
    }
    assert_eq!(r["convergence"]["samples"], serde_json::json!([2, 4, 8, 16]));
    assert_eq!(doc["confidence_level"], 0.95);
    let csv = std::fs::read_to_string(ext.join("sensitivity.csv")).unwrap();
    assert!(
        csv.starts_with("output,case,factor,index,value,ci_low,ci_high,conf,units\n") && csv.contains(",ST_corrected,")
    );
}

/// `sensitivity.target_halfwidth` doubles N until the watched total indices are narrow enough:
/// a target nobody can meet runs N = 8, then 16 (`max_samples`), says it was not reached, and
/// ends with the same tables as a run at N = 16 from the start, the study copy recording
/// N = 16; a target the indices meet at N = 16 stops there.
#[test]
fn target_halfwidth_doubles_the_design_until_met_or_capped() {
    let dir = tempfile::tempdir().unwrap();
    let table = |n: usize, h: f64| {
        format!(
            "[sensitivity]\ndesign = \"sobol\"\nsamples = {n}   # start here\nseed = 3\nbootstrap = 40\n\
             target_halfwidth = {h}\nmax_samples = 16\ntarget_top = 2\n\
             outputs = [\"failure_rmst_passes\"]\ncases = [\"3\"]\n\
             [[sensitivity.factors]]\npath = \"thickness.cov\"\nmin = 0.04\nmax = 0.1\n\
             [[sensitivity.factors]]\npath = \"surface.initial_iri_mm_per_m\"\nmin = 2.0\nmax = 4.0\n"
        )
    };
    let run = |s: &Path, out: &Path| {
        let o = wlppm(&["run", s.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let grown = dir.path().join("grown");
    let said = run(&study(dir.path(), &table(8, 1e-6)), &grown);
    assert!(said.contains("doubling to N = 16"), "{said}");
    assert!(said.contains("not reached at max_samples = 16"), "{said}");
    let copy = std::fs::read_to_string(grown.join("study.toml")).unwrap();
    assert!(copy.contains("samples = 16  # start here"), "{copy}");
    let doc: serde_json::Value =
        serde_json::from_slice(&std::fs::read(grown.join("sensitivity.json")).unwrap()).unwrap();
    assert_eq!(doc["target"]["samples"], 16);
    assert_eq!(doc["target"]["met"], false);
    assert_eq!(doc["target"]["ST_conf"].as_array().unwrap().len(), 2);
    let fresh_dir = tempfile::tempdir().unwrap();
    let fresh = fresh_dir.path().join("fresh");
    run(&study(fresh_dir.path(), &table(16, 1e-6)), &fresh);
    for f in
        ["design.parquet", "point_summary.parquet", "sensitivity.parquet", "convergence.parquet", "sensitivity.json"]
    {
        assert!(std::fs::read(grown.join(f)).unwrap() == std::fs::read(fresh.join(f)).unwrap(), "{f} differs");
    }
    let met = dir.path().join("met");
    let said = run(&study(dir.path(), &table(8, 0.99)), &met);
    // At N = 8 the two half-widths are ≈ 3, at 16 ≈ 0.6: it stops at 16, met.
    assert!(said.contains("doubling to N = 16") && said.contains("target reached at N = 16"), "{said}");
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(met.join("sensitivity.json")).unwrap()).unwrap();
    assert_eq!((doc["target"]["samples"].as_u64(), doc["target"]["met"].as_bool()), (Some(16), Some(true)));
    assert!(doc["target"]["ST_conf"].as_array().unwrap().iter().all(|h| h.as_f64().unwrap() <= 0.99));
}
