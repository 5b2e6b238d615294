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
