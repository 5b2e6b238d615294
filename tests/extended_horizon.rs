//! `traffic.max_horizon_passes` (issue 26 item 3a): a horizon that extends on demand. The smoke
//! study at half its horizon (0.15 M passes) is run without an extension, with one to 0.3 M and
//! at the 0.3 M horizon itself. A realization whose lives are known by 0.15 M is unchanged bit
//! for bit; one whose lives are not has the lives and rows of the 0.3 M run (the oracle: that
//! run alone), while its values at the end of the run stay those at 0.15 M. PLRF and SE are then
//! those of the 0.3 M run, byte for byte, and defined for more replicates (without ageing, whose
//! tables reach the older asphalt of the extended horizon: see the second test); a sensitivity study
//! with the option has fewer censored lives and its report.md says where they are censored.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use wlppm::store::{self, RealizationRow, SeriesRow};

fn wlppm(args: &[&str]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_wlppm"));
    c.args(args).env_remove("WLPPM_INJECT_FAILURE");
    c.output().expect("run wlppm")
}

fn ok(o: &Output) {
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
}

fn smoke() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/studies/smoke.toml")).unwrap()
}

/// The smoke study with horizon `horizon` (a whole number of its monthly increments) and
/// `max` as `traffic.max_horizon_passes` (none when empty); one snapshot, at 0.15 M.
fn variant(horizon: &str, max: &str) -> String {
    let extra = if max.is_empty() { String::new() } else { format!("\nmax_horizon_passes = {max}") };
    let text = smoke()
        .replace("horizon_passes = 0.3e6", &format!("horizon_passes = {horizon}{extra}"))
        .replace("snapshot_passes = [0.15e6, 0.3e6]", "snapshot_passes = [0.15e6]");
    assert!(text.contains(&format!("horizon_passes = {horizon}")));
    text
}

/// [`variant`] without ageing (Eq 8): the asphalt's stiffness then does not depend on its age,
/// so the influence tables' modulus range, which must reach the oldest asphalt a run sees, is
/// the same for every horizon.
fn unaged(horizon: &str, max: &str) -> String {
    let text = variant(horizon, max)
        .replace("ageing = true  ", "ageing = false ")
        .replace("ageing_lambda_c2_per_h = 1.65e-3    # paper: Λ = 1.65e-3 °C²/h\n", "");
    assert!(text.contains("ageing = false") && !text.contains("ageing_lambda"));
    text
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn run(study: &Path, out: &Path, threads: &str) {
    ok(&wlppm(&[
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

fn rows(dir: &Path) -> BTreeMap<String, RealizationRow> {
    parts::<RealizationRow>(dir, "realizations").into_iter().map(|r| (r.key().id(), r)).collect()
}

fn series(dir: &Path) -> BTreeMap<String, Vec<SeriesRow>> {
    let mut out: BTreeMap<String, Vec<SeriesRow>> = BTreeMap::new();
    for r in parts::<SeriesRow>(dir, "series") {
        out.entry(r.key().id()).or_default().push(r);
    }
    out
}

/// Every file of a results directory but the manifest (which records times), by path.
fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().unwrap() != "manifest.json" {
                out.insert(p.strip_prefix(dir).unwrap().to_owned(), std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

#[test]
fn an_extended_horizon_gives_the_lives_plrf_and_se_of_the_longer_run_and_keeps_the_horizon_values() {
    // Both ways a realization may run: ended once its outputs are known (the default) and to
    // the horizon (full curves).
    for curves in ["to-outputs", "to-horizon"] {
        let with = |t: String| {
            assert!(t.contains("[output]\n") && !t.contains("curves ="));
            t.replace("[output]\n", &format!("[output]\ncurves = \"{curves}\"\n"))
        };
        check_extension(&|h, m| with(unaged(h, m)));
    }
}

/// The study `variant(horizon, max)` at 0.15 M, extended to 0.3 M, and at 0.3 M, compared.
fn check_extension(variant: &dyn Fn(&str, &str) -> String) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (short, ext, ext1, long) = (d.join("short"), d.join("ext"), d.join("ext1"), d.join("long"));
    run(&write(d, "short.toml", &variant("0.15e6", "")), &short, "2");
    let ext_study = write(d, "ext.toml", &variant("0.15e6", "0.3e6"));
    run(&ext_study, &ext, "2");
    run(&ext_study, &ext1, "1");
    run(&write(d, "long.toml", &variant("0.3e6", "")), &long, "2");

    // Deterministic: 1 and 2 threads give the same bytes, every file.
    assert!(files(&ext) == files(&ext1), "1 and 2 threads differ");

    let (rs, re, rl) = (rows(&short), rows(&ext), rows(&long));
    let (ss, se, sl) = (series(&short), series(&ext), series(&long));
    let (mut unchanged, mut ran_on, mut gained) = (0, 0, 0);
    for (id, s) in &rs {
        let (e, l) = (&re[id], &rl[id]);
        let end_of_run =
            |r: &RealizationRow| (r.rut_p95_mm, r.fatigue_p95, r.iri_mm_per_m, r.rut_mean_mm, r.liftoff_events);
        let (es, ls) = (&se[id], &sl[id]);
        // Its rows to the horizon are the unextended run's, and so are its end-of-run values.
        assert_eq!(format!("{:?}", &es[..ss[id].len()]), format!("{:?}", ss[id]), "{id}");
        assert_eq!(end_of_run(e), end_of_run(s), "{id}");
        if (s.critical_passes.is_some() && s.failure_passes.is_some()) || s.stopped_passes.is_some() {
            assert_eq!((e.critical_passes, e.failure_passes), (s.critical_passes, s.failure_passes), "{id}");
            if es.len() == ss[id].len() {
                // Lives known by the horizon: the realization is unchanged, bit for bit.
                assert_eq!(format!("{e:?}"), format!("{s:?}"), "{id}");
                unchanged += 1;
            } else {
                // Only SE (Eq 19) runs it on: to its replicate's reference failure past the
                // horizon (the deterministic case 0 serves every replicate: to the extension's end).
                let reference = id.replace(&format!("case={}/", s.case), "case=3/");
                let past = re[&reference].failure_passes.is_some_and(|n| n > 0.15e6);
                assert!(s.case == "0" || past, "{id} ran on with its lives known");
            }
            continue;
        }
        // Lives past the horizon: those of the run to 0.3 M, from its rows, bit for bit …
        assert_eq!(
            (e.critical_passes, e.failure_passes, &e.failure_mode, e.critical_rut_passes, e.failure_fatigue_passes),
            (l.critical_passes, l.failure_passes, &l.failure_mode, l.critical_rut_passes, l.failure_fatigue_passes),
            "{id}"
        );
        assert!(es.len() > ss[id].len(), "{id} ran on past the horizon");
        assert_eq!(format!("{es:?}"), format!("{:?}", &ls[..es.len()]), "{id}");
        // … where it ended: the first row past both lives (case 0 is deterministic and serves
        // every replicate, so it runs to the end of the extension), or the extended horizon.
        let end = match (l.critical_passes, l.failure_passes) {
            (Some(nc), Some(nf)) if s.case != "0" => {
                ls.iter().position(|r| r.passes > nc && r.passes > nf).unwrap() + 1
            }
            _ => ls.len(),
        };
        // A case whose own lives came first may run on to its reference's failure (SE).
        assert!(es.len() >= end, "{id}: {} rows, its lives known after {end}", es.len());
        assert_eq!(e.passes, Some(es.last().unwrap().passes), "{id}");
        ran_on += 1;
        gained += usize::from(e.critical_passes.is_some() && s.critical_passes.is_none());
        gained += usize::from(e.failure_passes.is_some() && s.failure_passes.is_none());
    }
    assert!(unchanged > 0 && ran_on > 0 && gained > 0, "unchanged {unchanged}, ran on {ran_on}, lives gained {gained}");
    // PLRF (Eq 18) and SE (Eq 19) per replicate: those of the run to 0.3 M, byte for byte.
    assert!(
        std::fs::read(ext.join("replicate_metrics.parquet")).unwrap()
            == std::fs::read(long.join("replicate_metrics.parquet")).unwrap()
    );
    // PLRF is defined for more replicates: the baseline's critical lives past the horizon.
    assert!(n_of(&ext, "plrf_percent") > n_of(&short, "plrf_percent"));
    assert!(n_of(&ext, "critical_passes") > n_of(&short, "critical_passes"));
}

fn n_of(dir: &Path, what: &str) -> u64 {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    v["groups"].as_array().unwrap().iter().map(|g| g[what]["n"].as_u64().unwrap()).sum()
}

/// With ageing (Eq 8, on in the smoke study) the asphalt at the extended horizon is stiffer
/// than at the horizon, so the influence tables' modulus range reaches further and their grid
/// moves: the rows to the horizon then differ from the unextended study's by the tables'
/// interpolation error only, while the lives, PLRF and SE are still those of the study whose
/// horizon is the extended one, byte for byte (the same tables).
#[test]
fn with_ageing_the_extended_tables_move_the_rows_to_the_horizon_by_their_interpolation_error_only() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (short, ext, long) = (d.join("short"), d.join("ext"), d.join("long"));
    run(&write(d, "short.toml", &variant("0.15e6", "")), &short, "2");
    run(&write(d, "ext.toml", &variant("0.15e6", "0.3e6")), &ext, "2");
    run(&write(d, "long.toml", &variant("0.3e6", "")), &long, "2");
    assert!(
        std::fs::read(ext.join("replicate_metrics.parquet")).unwrap()
            == std::fs::read(long.join("replicate_metrics.parquet")).unwrap()
    );
    // SE (Eq 19) is defined for more replicates: the reference case's failures past the horizon.
    assert!(n_of(&ext, "se_percent") > n_of(&short, "se_percent"));
    let (ss, se) = (series(&short), series(&ext));
    let mut worst = 0.0f64;
    for (id, s) in &ss {
        for (a, b) in s.iter().zip(&se[id]) {
            assert_eq!((a.increment, a.passes), (b.increment, b.passes), "{id}");
            for (x, y) in [(a.rut_p95_mm, b.rut_p95_mm), (a.fatigue_p95, b.fatigue_p95)] {
                worst = worst.max((x - y).abs() / x.abs().max(1e-12));
            }
        }
    }
    eprintln!("largest relative deviation of the rows to the horizon: {worst:.3e}");
    assert!(worst > 0.0 && worst < 1e-4, "{worst}");
}

#[test]
fn a_bad_max_horizon_is_refused_with_the_file_the_field_and_a_fix_that_is_accepted() {
    let dir = tempfile::tempdir().unwrap();
    for bad in ["0.1e6", "nan", "-1", "inf", "2e12"] {
        let s = write(dir.path(), "bad.toml", &variant("0.15e6", bad));
        let out = dir.path().join("out");
        let o = wlppm(&["run", s.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(2), "{bad}: {err}");
        assert!(err.contains("bad.toml") && err.contains("traffic.max_horizon_passes"), "{bad}: {err}");
        assert!(!out.exists(), "{bad}: nothing may be written");
        // The fix's example is itself accepted.
        let fix = err.split("(fix: e.g. ").nth(1).and_then(|f| f.split(" (").next()).expect("a fix with an example");
        let fixed = write(
            dir.path(),
            "fixed.toml",
            &variant("0.15e6", "").replace("horizon_passes = 0.15e6", &format!("horizon_passes = 0.15e6\n{fix}")),
        );
        ok(&wlppm(&["plan", fixed.to_str().unwrap()]));
    }
    // At the horizon itself: accepted (no extension).
    ok(&wlppm(&["plan", write(dir.path(), "same.toml", &variant("0.15e6", "0.15e6")).to_str().unwrap()]));
}

/// The smoke study cut to one law, cases 0 and 3 and 2 replicates, at horizon 0.15 M (with
/// `max` as the extension), and a one-factor Morris design.
fn sensitivity_study(dir: &Path, name: &str, max: &str) -> PathBuf {
    let text = variant("0.15e6", max);
    let i = text.find("[[subgrade_laws]]").unwrap();
    let j = text.find("[[fleets]]").unwrap();
    let text = format!("{}[[subgrade_laws]]\nl2 = 1.0\nl1_mm = 2.47e-3\n\n{}", &text[..i], &text[j..])
        .replace("replicates = 3", "replicates = 2")
        .replace(r#"run = ["0", "1", "2", "3"]"#, r#"run = ["0", "3"]"#);
    let table = "[sensitivity]\ndesign = \"morris\"\ntrajectories = 2\nlevels = 4\nseed = 3\nbootstrap = 20\n\
                 [[sensitivity.factors]]\npath = \"pavement.asphalt.thickness_mm\"\nmin = 120.0\nmax = 130.0\n";
    write(dir, name, &format!("{text}\n{table}"))
}

#[test]
fn a_sensitivity_study_with_an_extended_horizon_has_fewer_censored_lives_and_says_where() {
    let dir = tempfile::tempdir().unwrap();
    let censored = |name: &str, max: &str| -> (BTreeMap<String, u64>, String) {
        let s = sensitivity_study(dir.path(), &format!("{name}.toml"), max);
        let out = dir.path().join(name);
        ok(&wlppm(&["run", s.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
        let doc: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("sensitivity.json")).unwrap()).unwrap();
        let counts = doc["results"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| {
                (
                    format!("{}/{}", r["case"].as_str().unwrap(), r["output"].as_str().unwrap()),
                    r["counts"]["censored"].as_u64().unwrap(),
                )
            })
            .collect();
        (counts, std::fs::read_to_string(out.join("report.md")).unwrap())
    };
    let (at_horizon, md_h) = censored("h", "");
    let (extended, md_e) = censored("e", "0.3e6");
    let lives = ["3/critical_passes", "3/failure_passes"];
    let total = |c: &BTreeMap<String, u64>| lives.iter().map(|k| c[*k]).sum::<u64>();
    assert!(total(&extended) < total(&at_horizon), "censored lives: {extended:?} vs {at_horizon:?}");
    for (k, n) in &extended {
        assert!(*n <= at_horizon[k], "{k}: {n} censored extended, {} not", at_horizon[k]);
    }
    // report.md says how many values were censored, and at which bound.
    assert!(md_e.contains("The horizon extends on demand") && !md_h.contains("The horizon extends on demand"));
    if total(&extended) > 0 {
        assert!(md_e.contains("censored** at 300000 passes"), "{md_e}");
    }
    assert!(md_h.contains("censored** at 150000 passes"), "{md_h}");
}
