//! `wlppm regress` end to end (issue 8), through the binary: an unchanged model passes and
//! reproduces every number; a small real change of the physics (L1 × 1.1, fatigue constant
//! −40.7 → −40.6) is detected and the table names the moved statistics; a change of seed alone
//! passes; a missing or damaged baseline, another study or other factors exit 2.
//!
//! The CLI tests use the smoke study (30 m, 0.3 M passes) with 8 replicates, written to a temp
//! dir, and share one baseline blessed once. With 8 replicates the stochastic tests cannot
//! reject after the Holm correction except for gross changes (the smallest exact KS p of 8 vs 8
//! is 1/C(16, 8) ≈ 7.8e-5, times ~100 tests), so the seed-change test has a false-alarm
//! probability far below 1e-3; physics changes are caught by the exact comparison of the
//! deterministic case 0. The calibrated false-alarm rate and the detection power of the nightly
//! study are measured by the `#[ignore]` test `power_and_false_alarm_rate_of_the_nightly_study`
//! (tests/nightly/power.sh).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use wlppm::regress::{self, Config, Correction, Sample};
use wlppm::study::spec;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_wlppm")
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Replaces the one line starting with `prefix` by `with`; panics if there is not exactly one.
fn replace_line(text: &str, prefix: &str, with: &str) -> String {
    let n = text.lines().filter(|l| l.starts_with(prefix)).count();
    assert_eq!(n, 1, "expected one line starting with {prefix:?}");
    text.lines()
        .map(|l| if l.starts_with(prefix) { with.to_owned() } else { l.to_owned() })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

/// The smoke study with 8 replicates.
fn tiny_study() -> String {
    let text = std::fs::read_to_string(root().join("studies/smoke.toml")).unwrap();
    replace_line(&text, "replicates = ", "replicates = 8")
}

fn l1_times_1_1(text: &str) -> String {
    let t = replace_line(text, "l1_mm = 4.63e6", "l1_mm = 5.093e6");
    replace_line(&t, "l1_mm = 2.47e-3", "l1_mm = 2.717e-3")
}

fn fatigue_plus_0_1(text: &str) -> String {
    replace_line(text, "fatigue_constant = -40.7", "fatigue_constant = -40.6")
}

/// Smaller changes, for the power table only: L1 × 1.03 and log10 k1 + 0.02 (Nf × 0.955).
fn l1_times_1_03(text: &str) -> String {
    let t = replace_line(text, "l1_mm = 4.63e6", "l1_mm = 4.7689e6");
    replace_line(&t, "l1_mm = 2.47e-3", "l1_mm = 2.5441e-3")
}

fn fatigue_plus_0_02(text: &str) -> String {
    replace_line(text, "fatigue_constant = -40.7", "fatigue_constant = -40.68")
}

struct Shared {
    _dir: tempfile::TempDir,
    path: PathBuf,
}

impl Shared {
    fn baseline(&self) -> PathBuf {
        self.path.join("baseline")
    }
    fn write_study(&self, name: &str, text: &str) -> PathBuf {
        let p = self.path.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }
}

/// One baseline of the tiny study, blessed once through the CLI.
fn shared() -> &'static Shared {
    static S: OnceLock<Shared> = OnceLock::new();
    S.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().to_path_buf();
        let s = Shared { _dir: dir, path };
        let study = s.write_study("tiny.toml", &tiny_study());
        let out = wlppm(&[
            study.to_str().unwrap(),
            "--baseline",
            s.baseline().to_str().unwrap(),
            "--bless",
            "--out",
            s.path.join("bless-run").to_str().unwrap(),
        ]);
        assert_eq!(out.0, 0, "bless failed: {}", out.2);
        s
    })
}

/// Runs `wlppm regress ARGS`; returns (exit code, stdout, stderr).
fn wlppm(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(bin()).arg("regress").args(args).output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn regress_cli(study: &Path, baseline: &Path, out: &str, extra: &[&str]) -> (i32, String, String) {
    let s = shared();
    let out = s.path.join(out);
    let mut args =
        vec![study.to_str().unwrap(), "--baseline", baseline.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    wlppm(&args)
}

/// Rows of the drift table: (statistic, L2, case, change %, test).
fn table_rows(stdout: &str) -> Vec<(String, String, String, Option<f64>, String)> {
    let mut rows = Vec::new();
    let mut in_table = false;
    for line in stdout.lines() {
        if line.starts_with("statistic ") {
            in_table = true;
            continue;
        }
        if in_table {
            let f: Vec<&str> = line.split_whitespace().collect();
            if f.len() >= 9 {
                rows.push((f[0].to_owned(), f[1].to_owned(), f[2].to_owned(), f[6].parse().ok(), f[7].to_owned()));
            }
        }
    }
    rows
}

#[test]
fn unchanged_model_is_consistent_and_reproduces_every_number() {
    let s = shared();
    let study = s.write_study("unchanged.toml", &tiny_study());
    let json = s.path.join("unchanged.json");
    let (code, out, err) = regress_cli(&study, &s.baseline(), "run-unchanged", &["--json", json.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(out.contains("exact check: identical"), "{out}");
    assert!(out.contains("consistent:"), "{out}");
    let c: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(c["drift"], false);
    assert_eq!(c["exact"]["identical"], true);
    // Same seed, same model: every test statistic is 0 and every p-value 1.
    for r in c["rows"].as_array().unwrap() {
        assert!(r["p"].as_f64().unwrap() >= 1.0 - 1e-12, "{r}");
    }
}

#[test]
fn l1_times_1_1_is_detected_and_the_table_names_the_moved_statistics() {
    let s = shared();
    let study = s.write_study("l1.toml", &l1_times_1_1(&tiny_study()));
    let (code, out, err) = regress_cli(&study, &s.baseline(), "run-l1", &[]);
    assert_eq!(code, 1, "{out}\n{err}");
    assert!(out.contains("DRIFT"), "{out}");
    assert!(out.contains("L1 is 5093000 mm in the study, 4630000 mm in the baseline"), "{out}");
    let rows = table_rows(&out);
    // Case 0's rut at every pass point and both L2 values moves, by less than the 10 % of L1
    // (part of the rut is asphalt rut, which L1 does not touch) and more than half of it at
    // L2 = 3.5, where the subgrade dominates.
    for l2 in ["3.5", "1"] {
        for p in ["75000", "150000", "300000"] {
            let name = format!("rut_p95_mm@{p}");
            let r = rows
                .iter()
                .find(|r| r.0 == name && r.1 == l2 && r.2 == "0")
                .unwrap_or_else(|| panic!("{name} L2 {l2}: {out}"));
            let change = r.3.unwrap();
            assert!(change > 0.0 && change < 10.0, "{r:?}");
            if l2 == "3.5" {
                assert!(change > 5.0, "{r:?}");
            }
            assert_eq!(r.4, "exact");
        }
    }
}

#[test]
fn fatigue_constant_change_is_detected() {
    let s = shared();
    let study = s.write_study("fatigue.toml", &fatigue_plus_0_1(&tiny_study()));
    let (code, out, err) = regress_cli(&study, &s.baseline(), "run-fatigue", &[]);
    assert_eq!(code, 1, "{out}\n{err}");
    let rows = table_rows(&out);
    // A larger fatigue constant means longer fatigue lives: case 0's damage drops.
    let moved: Vec<_> = rows.iter().filter(|r| r.0.starts_with("fatigue_p95@") && r.2 == "0").collect();
    assert_eq!(moved.len(), 6, "3 pass points × 2 L2 values: {out}");
    assert!(moved.iter().all(|r| r.3.unwrap() < -5.0), "{out}");
}

#[test]
fn a_change_of_seed_alone_passes() {
    let s = shared();
    let study = s.write_study("seed.toml", &tiny_study());
    let (code, out, err) = regress_cli(&study, &s.baseline(), "run-seed", &["--seed", "987654321"]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(out.contains("rerun seed 987654321 (fresh seed"), "{out}");
    assert!(out.contains("exact check: not applicable"), "{out}");
    // The deterministic case-0 statistics were compared exactly, not skipped.
    assert!(out.contains("deterministic statistics compared exactly") && !out.contains(" 0 deterministic"), "{out}");
}

#[test]
fn missing_baseline_exits_2_naming_the_file() {
    let s = shared();
    let study = s.write_study("missing.toml", &tiny_study());
    let (code, out, err) = regress_cli(&study, &s.path.join("no-such-baseline"), "run-missing", &[]);
    assert_eq!(code, 2, "{out}\n{err}");
    assert!(err.contains("no-such-baseline/baseline.json") && err.lines().count() == 1, "{err}");
}

#[test]
fn other_factors_or_study_exit_2_naming_the_field() {
    let s = shared();
    let fewer_cases = replace_line(&tiny_study(), "run = ", "run = [\"0\", \"1\", \"3\"]");
    let study = s.write_study("cases.toml", &fewer_cases);
    let (code, _, err) = regress_cli(&study, &s.baseline(), "run-cases", &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("baseline.json: field `cases`"), "{err}");
    let renamed = replace_line(&tiny_study(), "name = \"smoke\"", "name = \"other\"");
    let study = s.write_study("renamed.toml", &renamed);
    let (code, _, err) = regress_cli(&study, &s.baseline(), "run-renamed", &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("baseline.json: field `study`"), "{err}");
    // --bless refuses to overwrite another study's baseline.
    let (code, _, err) = regress_cli(&study, &s.baseline(), "run-renamed", &["--bless"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("holds the baseline of study \"smoke\""), "{err}");
}

#[test]
fn damaged_baseline_exits_2_naming_the_file() {
    let s = shared();
    let copy = s.path.join("damaged");
    std::fs::create_dir_all(&copy).unwrap();
    for e in std::fs::read_dir(s.baseline()).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), copy.join(e.file_name())).unwrap();
    }
    let f = copy.join("curve_points.parquet");
    let bytes = std::fs::read(&f).unwrap();
    std::fs::write(&f, &bytes[..bytes.len() / 2]).unwrap();
    let study = s.write_study("damaged.toml", &tiny_study());
    let (code, _, err) = regress_cli(&study, &copy, "run-damaged", &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("curve_points.parquet"), "{err}");
    // A baseline.json of an unknown format.
    std::fs::write(copy.join("baseline.json"), "{\"format\": 99}").unwrap();
    let (code, _, err) = regress_cli(&study, &copy, "run-damaged", &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("field `format`"), "{err}");
}

#[test]
fn rerun_into_the_baseline_directory_is_refused() {
    let s = shared();
    let study = s.write_study("same-out.toml", &tiny_study());
    let b = s.baseline();
    for extra in [&[][..], &["--bless"][..]] {
        let mut args = vec![study.to_str().unwrap(), "--baseline", b.to_str().unwrap(), "--out", b.to_str().unwrap()];
        args.extend_from_slice(extra);
        let (code, _, err) = wlppm(&args);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("field `--out`"), "{err}");
    }
    assert!(regress::read_baseline(&b).is_ok(), "the baseline is untouched");
}

/// The committed baseline belongs to the committed nightly study: same study-file bytes, intact
/// files, small. (Fails when studies/nightly.toml is edited without re-blessing.)
#[test]
fn committed_baseline_matches_the_nightly_study() {
    let dir = root().join("results/baseline");
    let b = regress::read_baseline(&dir).expect("results/baseline is a readable baseline");
    let bytes = std::fs::read(root().join("studies/nightly.toml")).unwrap();
    assert_eq!(b.meta.study, "nightly");
    assert_eq!(
        b.meta.study_file_fnv1a64,
        wlppm::store::fnv1a64_hex(wlppm::store::fnv1a64(&bytes)),
        "studies/nightly.toml changed since results/baseline was blessed: run tests/nightly/bless.sh"
    );
    assert_eq!(std::fs::read(dir.join("study.toml")).unwrap(), bytes);
    let plan = spec::load(&root().join("studies/nightly.toml")).unwrap();
    assert_eq!(b.meta.seed, plan.seed);
    assert_eq!(b.meta.replicates, plan.replicates);
    let size: u64 = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().metadata().unwrap().len()).sum();
    assert!(size < 1_000_000, "baseline is {size} bytes");
    // Both L2 values and all four cases are covered, and case 0's critical life at L2 = 3.5
    // (the most sensitive detector) lies inside the horizon.
    let crit = b
        .sample
        .stats
        .iter()
        .find(|s| s.id.statistic == "critical_passes" && s.id.l2 == 3.5 && s.id.case == "0")
        .unwrap();
    assert!(crit.values.iter().all(Option::is_some));
    for l2 in [3.5, 1.0] {
        for case in ["0", "1", "2", "3"] {
            assert!(b.sample.stats.iter().any(|s| s.id.l2 == l2 && s.id.case == case));
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Power and false-alarm rate (long: tests/nightly/power.sh)
// ---------------------------------------------------------------------------------------------

fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

/// Runs (or reuses from the cache) the nightly study in variant `variant` at `seed`.
fn nightly_sample(cache: &Path, variant: &str, text: &str, seed: u64) -> Sample {
    let dir = cache.join(format!("{variant}-{seed}"));
    let study = cache.join(format!("{variant}.toml"));
    std::fs::write(&study, text).unwrap();
    let bytes = text.as_bytes();
    let hash = wlppm::store::fnv1a64_hex(wlppm::store::fnv1a64(bytes));
    if let Ok(b) = regress::read_baseline(&dir) {
        if b.meta.study_file_fnv1a64 == hash && b.meta.seed == seed {
            return b.sample;
        }
    }
    let mut plan = spec::load(&study).unwrap();
    plan.seed = seed;
    let t0 = std::time::Instant::now();
    let run_dir = cache.join("run");
    let sample = regress::run_sample(&plan, bytes, &run_dir, None, regress::default_pass_points(&plan)).unwrap();
    regress::write_baseline(&dir, &plan, bytes, &sample).unwrap();
    eprintln!("  ran {variant} seed {seed} in {:.1} s", t0.elapsed().as_secs_f64());
    sample
}

#[derive(Default, Debug, Clone, Copy)]
struct Tally {
    n: usize,
    holm: usize,
    bh: usize,
    exact: usize,
    holm_stochastic: usize,
    bh_stochastic: usize,
}

impl Tally {
    fn add(&mut self, base: &Sample, new: &Sample) -> (regress::Comparison, regress::Comparison) {
        let h = regress::compare(base, new, &Config::default());
        let b = regress::compare(base, new, &Config { correction: Correction::Bh, ..Config::default() });
        self.n += 1;
        self.holm += h.drift as usize;
        self.bh += b.drift as usize;
        self.exact += h.exact_drift() as usize;
        self.holm_stochastic += h.stochastic_drift() as usize;
        self.bh_stochastic += b.stochastic_drift() as usize;
        (h, b)
    }
    fn line(&self, what: &str) -> String {
        format!(
            "{what:<44} n={:<4} any drift: Holm {:>4} BH {:>4} | exact(case 0) {:>4} | stochastic tests only: Holm {:>4} BH {:>4}",
            self.n, self.holm, self.bh, self.exact, self.holm_stochastic, self.bh_stochastic
        )
    }
}

/// Measures, on the nightly study, the false-alarm rate of a change of seed alone (independent
/// replicates of the unchanged model, disjoint seed pairs and all pairs), the calibration of
/// the raw p-values under H₀, and the detection rate of L1 × 1.1 and of the fatigue constant
/// −40.7 → −40.6 (both must be caught), and of L1 × 1.03 and −40.7 → −40.68 (measured), in the
/// same-seed mode (the nightly's) and the fresh-seed mode. Runs 2·PAIRS + 4·SEEDS studies
/// (WLPPM_POWER_PAIRS, default 20; WLPPM_POWER_SEEDS, default 8), cached in WLPPM_POWER_DIR
/// (default target/regress-power) so a rerun only re-analyses.
#[test]
#[ignore = "long: ≈ 72 runs of the nightly study, ≈ 25 min on 2 idle cores; run tests/nightly/power.sh"]
fn power_and_false_alarm_rate_of_the_nightly_study() {
    let pairs = env_usize("WLPPM_POWER_PAIRS", 20);
    let seeds = env_usize("WLPPM_POWER_SEEDS", 8).min(2 * pairs);
    let cache =
        std::env::var("WLPPM_POWER_DIR").map(PathBuf::from).unwrap_or_else(|_| root().join("target/regress-power"));
    std::fs::create_dir_all(&cache).unwrap();
    let text = std::fs::read_to_string(root().join("studies/nightly.toml")).unwrap();
    let seed = |k: usize| 1000 + k as u64;
    let unchanged: Vec<Sample> = (0..2 * pairs).map(|k| nightly_sample(&cache, "unchanged", &text, seed(k))).collect();
    let l1: Vec<Sample> = (0..seeds).map(|k| nightly_sample(&cache, "l1x1.1", &l1_times_1_1(&text), seed(k))).collect();
    let fat: Vec<Sample> =
        (0..seeds).map(|k| nightly_sample(&cache, "fatigue+0.1", &fatigue_plus_0_1(&text), seed(k))).collect();
    let l1_small: Vec<Sample> =
        (0..seeds).map(|k| nightly_sample(&cache, "l1x1.03", &l1_times_1_03(&text), seed(k))).collect();
    let fat_small: Vec<Sample> =
        (0..seeds).map(|k| nightly_sample(&cache, "fatigue+0.02", &fatigue_plus_0_02(&text), seed(k))).collect();

    let mut report = vec![format!(
        "nightly study, {} replicates, alpha = 0.01; {} disjoint seed pairs, {} changed-physics seeds",
        unchanged[0].replicates, pairs, seeds
    )];
    // False alarms: disjoint pairs (independent), then every pair (dependent, more precise).
    let mut disjoint = Tally::default();
    let (mut p_welch, mut p_ks, mut p_fisher) = (Vec::new(), Vec::new(), Vec::new());
    let mut family = 0;
    for i in 0..pairs {
        let (h, _) = disjoint.add(&unchanged[2 * i], &unchanged[2 * i + 1]);
        family = family.max(h.family);
        for r in &h.rows {
            match r.test.as_str() {
                "welch" => p_welch.push(r.p),
                "ks" => p_ks.push(r.p),
                "fisher" => p_fisher.push(r.p),
                _ => {}
            }
        }
        if h.drift {
            report.push(format!("  false alarm (seeds {} vs {}):\n{}", seed(2 * i), seed(2 * i + 1), h.render(false)));
        }
    }
    let mut all_pairs = Tally::default();
    for i in 0..2 * pairs {
        for j in i + 1..2 * pairs {
            all_pairs.add(&unchanged[i], &unchanged[j]);
        }
    }
    report.push(disjoint.line("seed change, disjoint pairs (independent)"));
    report.push(all_pairs.line("seed change, all pairs (dependent)"));
    let frac = |p: &[f64], a: f64| p.iter().filter(|&&x| x <= a).count() as f64 / p.len().max(1) as f64;
    for (name, p) in [("welch", &p_welch), ("ks", &p_ks), ("fisher", &p_fisher)] {
        report.push(format!(
            "  raw p under H0, {name:<6}: {:>5} p-values, P(p<=0.05) = {:.4}, P(p<=0.01) = {:.4}, P(p<=0.001) = {:.4}",
            p.len(),
            frac(p, 0.05),
            frac(p, 0.01),
            frac(p, 0.001)
        ));
    }
    report.push(format!("  family size (tests per comparison): {family}"));
    // Detection.
    let mut tallies = Vec::new();
    for (name, changed) in [
        ("L1 x 1.1", &l1),
        ("fatigue constant -40.7 -> -40.6", &fat),
        ("L1 x 1.03", &l1_small),
        ("fatigue constant -40.7 -> -40.68", &fat_small),
    ] {
        let (mut same, mut fresh) = (Tally::default(), Tally::default());
        let mut moved_stochastic = 0usize;
        for (k, c) in changed.iter().enumerate() {
            same.add(&unchanged[k], c);
            let (h, _) = fresh.add(&unchanged[2 * pairs - 1 - k], c);
            moved_stochastic += h.rows.iter().filter(|r| r.drift && r.p_adjusted.is_some()).count();
        }
        report.push(same.line(&format!("{name}, same seed")));
        report.push(fresh.line(&format!("{name}, fresh seed")));
        report.push(format!(
            "  mean stochastic tests drifting per fresh-seed comparison (Holm): {:.1}",
            moved_stochastic as f64 / changed.len() as f64
        ));
        tallies.push((same, fresh));
    }
    let text = report.join("\n");
    println!("{text}");
    std::fs::write(cache.join("power.txt"), format!("{text}\n")).unwrap();

    // Acceptance. With a true family-wise rate ≤ 0.01, P(≥ 3 false alarms in 20 independent
    // pairs) < 0.001. The 10 % changes must always be caught; the small ones are measured only.
    assert!(disjoint.holm * 20 <= 2 * pairs, "{text}");
    for (same, fresh) in &tallies[..2] {
        assert_eq!(same.holm, same.n, "{text}");
        assert_eq!(fresh.holm, fresh.n, "{text}");
    }
}
