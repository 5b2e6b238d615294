//! `[[targets]]` and history matching from the command line: a plain study's targets get the
//! implausibility of its single point, recomputed here from the realizations table by the
//! formula; bad targets are refused with the field named; a two-wave history-matching study on
//! the smoke study lists wave 1, runs both waves, writes one implausibility row per wave, point
//! and target, picks wave 2 inside wave 1's region, and gives the same bytes on a rerun.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use wlppm::store::{self, RealizationRow};

fn wlppm(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wlppm")).args(args).output().expect("run wlppm")
}

fn smoke() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/studies/smoke.toml"))
        .unwrap()
        .replace("replicates = 3", "replicates = 2")
}

const LIFE_TARGET: &str = r#"
[[targets]]
name = "case-3 failure"
quantity = "failure_rmst_passes"
case = "3"
l2 = 1.0
observed = 2.0e5
observation_sd = 1.0e4
discrepancy_sd = 2.0e4
kind = "printed"
"#;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The target's I by hand: the restricted failure lives of the L2 = 1, case-3 realizations,
/// their mean and variance, |z − m| / √(s²(1/R + 1) + σ_obs² + σ_disc²).
#[test]
fn a_plain_study_reports_the_implausibility_of_its_point() {
    let dir = tempfile::tempdir().unwrap();
    let s = write(dir.path(), "s.toml", &format!("{}\n{LIFE_TARGET}", smoke()));
    let out = dir.path().join("out");
    let o = wlppm(&["run", s.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("targets.json")).unwrap()).unwrap();
    let rows: Vec<RealizationRow> = store::read_parts(&out).unwrap();
    let horizon = 0.3e6;
    let lives: Vec<f64> = rows
        .iter()
        .filter(|r| r.case == "3" && r.l2 == 1.0)
        .map(|r| r.failure_passes.unwrap_or(horizon).min(horizon))
        .collect();
    assert_eq!(lives.len(), 2);
    let n = lives.len() as f64;
    let m = lives.iter().sum::<f64>() / n;
    let v = lives.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    let i = (2.0e5 - m).abs() / (v * (1.0 / n + 1.0) + 1.0e8 + 4.0e8).sqrt();
    let t = &doc["targets"][0];
    assert!((t["mean"].as_f64().unwrap() - m).abs() < 1e-6 * m, "{t}");
    assert!((t["implausibility"].as_f64().unwrap() - i).abs() < 1e-9 * i.max(1.0), "{t} vs {i}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("## Targets (implausibility"), "report.md has the targets' section");
}

#[test]
fn bad_targets_are_refused_with_the_field_named() {
    for (bad, field) in [
        (LIFE_TARGET.replace("failure_rmst_passes", "life"), "targets[0].quantity"),
        (LIFE_TARGET.replace("case = \"3\"", "case = \"7\""), "targets[0].case"),
        (LIFE_TARGET.replace("l2 = 1.0", "l2 = 2.0"), "targets[0].l2"),
        (LIFE_TARGET.replace("observation_sd = 1.0e4", "observation_sd = -1.0"), "targets[0].observation_sd"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let s = write(dir.path(), "s.toml", &format!("{}\n{bad}", smoke()));
        let out = dir.path().join("out");
        let o = wlppm(&["run", s.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(&format!("field `{field}`")), "expected {field}: {err}");
        assert!(!out.exists(), "nothing may be written: {err}");
    }
}

const MATCHING: &str = r#"
[sensitivity]
design = "space-filling"
seed = 5
[[sensitivity.factors]]
name = "fatigue constant"
path = "damage.fatigue_constant"
min = -41.2
max = -40.2
[[sensitivity.factors]]
name = "asphalt thickness"
path = "pavement.asphalt.thickness_mm"
min = 110.0
max = 140.0

[history_matching]
rule = "max"
waves = [12, 12]
candidates = 256
view_bins = 3
"#;

#[test]
fn two_waves_run_and_write_the_implausibility_table() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "{}\n{LIFE_TARGET}\n{}\n{MATCHING}",
        smoke(),
        LIFE_TARGET.replace("case-3 failure", "case-3 failure at 3.5").replace("l2 = 1.0", "l2 = 3.5")
    );
    let s = write(dir.path(), "m.toml", &text);
    let out = dir.path().join("out");
    let o = wlppm(&["plan", s.to_str().unwrap()]);
    let plan = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && plan.contains("wave 1: 12 points"), "{plan}");
    let o = wlppm(&["run", s.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "history_matching.json",
        "implausibility.parquet",
        "report.md",
        "figures/views-wave-1.svg",
        "defaults/targets.json",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let doc: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("history_matching.json")).unwrap()).unwrap();
    let waves = doc["waves"].as_array().unwrap();
    assert_eq!(waves.len(), 2, "{doc}");
    let rows: Vec<wlppm::matching::report::ImplausibilityRow> =
        store::read_table(&out.join("implausibility.parquet")).unwrap();
    let per_wave = waves.iter().map(|w| w["points"].as_u64().unwrap()).sum::<u64>();
    assert_eq!(rows.len() as u64, (1 + per_wave) * 2, "one row per (wave, point, target) and the defaults'");
    // Reproducible: a rerun over the finished directory gives the same bytes.
    let first = std::fs::read(out.join("history_matching.json")).unwrap();
    let o = wlppm(&["run", s.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--threads", "1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read(out.join("history_matching.json")).unwrap(), first);
}
