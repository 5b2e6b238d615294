//! Reliability of the study engine through the binary (issue 7): crash safety and resume after
//! `kill -9`, detection of damaged parts, failing realizations, sharding and merging, scheduler
//! indices, and validation that writes nothing. Every comparison of results is byte for byte
//! against an uninterrupted single-process run of the same study (docs/model.md §4; the house style
//! "all paths agree").

use std::collections::BTreeMap;
use std::os::unix::fs::MetadataExt as _;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use wlppm::store::{self, RealizationRow};

const FAILING_ID: &str = "case=3/l2=3.5/fleet=minor-road/rep=0001";

fn smoke() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/smoke.toml")
}

fn cmd(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_wlppm"));
    c.args(args);
    // Never inherit a scheduler index or the failure hook from the test's environment.
    for k in ["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX", "SLURM_CPUS_PER_TASK", "WLPPM_INJECT_FAILURE"] {
        c.env_remove(k);
    }
    c
}

fn wlppm(args: &[&str]) -> Output {
    cmd(args).output().expect("run wlppm")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `wlppm run STUDY --out DIR --no-report EXTRA…`, asserting exit code 0.
fn run_ok(study: &Path, dir: &Path, extra: &[&str]) -> String {
    let mut args = vec!["run", s(study), "--out", s(dir), "--no-report"];
    args.extend_from_slice(extra);
    let o = wlppm(&args);
    assert_eq!(o.status.code(), Some(0), "wlppm {args:?}: {}", stderr(&o));
    stderr(&o)
}

/// Every result file of a directory: all `*.parquet` (parts and aggregated tables) and
/// summary.json, by relative path. Manifests and the study copy are not results.
fn results(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, d: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(root).unwrap().to_string_lossy().into_owned();
            if p.is_dir() {
                walk(root, &p, out);
            } else if rel.ends_with(".parquet") || rel == "summary.json" {
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// Asserts byte equality of two result sets, naming the first differing file.
fn assert_same_results(reference: &BTreeMap<String, Vec<u8>>, got: &BTreeMap<String, Vec<u8>>, what: &str) {
    assert_eq!(reference.keys().collect::<Vec<_>>(), got.keys().collect::<Vec<_>>(), "{what}: different files");
    for (name, bytes) in reference {
        assert!(got[name] == *bytes, "{what}: {name} differs from the uninterrupted run");
    }
    assert!(reference.contains_key("summary.json") && reference.keys().any(|k| k.starts_with("histories/")));
}

/// Temporary files of interrupted writes anywhere under `dir`.
fn temporaries(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    for e in walkdir(dir) {
        if e.to_string_lossy().contains(".tmp-") {
            out.push(e.to_string_lossy().into_owned());
        }
    }
    out
}

fn walkdir(d: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(d).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walkdir(&p));
        } else {
            out.push(p);
        }
    }
    out
}

/// FNV-1a 64 (offset basis 0xcbf29ce484222325, prime 0x100000001b3), written out here so the
/// manifest's hashes are checked independently of the library.
fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3))
}

#[test]
fn fnv1a64_matches_the_published_test_vectors() {
    // From the FNV reference test suite (Landon Curt Noll): "" and "a" and "foobar".
    assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
    assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
    assert_eq!(fnv1a64(b"foobar"), 0x85944171f73967e8);
}

/// The manifest (if any, and readable) as JSON.
fn manifest(dir: &Path, name: &str) -> Option<serde_json::Value> {
    let text = std::fs::read_to_string(dir.join(name)).ok()?;
    Some(serde_json::from_str(&text).expect("a manifest on disk is always complete JSON (atomic writes)"))
}

/// The chunks the manifest lists, each checked to be intact on disk (size and hash): a manifest
/// never lists a chunk whose files are not all in place. Returns chunk → (file → inode).
fn listed_chunks_are_intact(dir: &Path) -> BTreeMap<u64, BTreeMap<String, u64>> {
    let mut out = BTreeMap::new();
    let Some(m) = manifest(dir, "manifest.json") else { return out };
    for c in m["chunks"].as_array().unwrap() {
        let chunk = c["chunk"].as_u64().unwrap();
        let mut files = BTreeMap::new();
        for f in c["files"].as_array().unwrap() {
            let rel = f["path"].as_str().unwrap();
            let p = dir.join(rel);
            let bytes = std::fs::read(&p).unwrap_or_else(|e| panic!("manifest lists {rel} but it is unreadable: {e}"));
            assert_eq!(bytes.len() as u64, f["bytes"].as_u64().unwrap(), "{rel}: size");
            assert_eq!(format!("{:016x}", fnv1a64(&bytes)), f["fnv1a64"].as_str().unwrap(), "{rel}: hash");
            files.insert(rel.to_owned(), std::fs::metadata(&p).unwrap().ino());
        }
        out.insert(chunk, files);
    }
    out
}

fn chunk_count(dir: &Path) -> usize {
    manifest(dir, "manifest.json").map_or(0, |m| m["chunks"].as_array().unwrap().len())
}

/// A slower variant of the smoke study (10 replicates × 2 laws = 20 groups), so kills land
/// mid-run; written to `dir/slow.toml`.
fn slow_study(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(smoke()).unwrap().replace("replicates = 3 ", "replicates = 10 ");
    assert!(text.contains("replicates = 10"));
    let p = dir.join("slow.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn spawn_run(study: &Path, dir: &Path, resume: bool) -> Child {
    let mut args = vec!["run", s(study), "--out", s(dir), "--no-report", "--threads", "1"];
    if resume {
        args.push("--resume");
    }
    cmd(&args).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap()
}

/// Finished chunks must never be recomputed: their files keep their inodes (an atomic rewrite
/// would create a new one) through every later resume.
fn assert_not_rewritten(dir: &Path, kept: &BTreeMap<u64, BTreeMap<String, u64>>) {
    for (chunk, files) in kept {
        for (rel, ino) in files {
            let now = std::fs::metadata(dir.join(rel)).unwrap().ino();
            assert_eq!(now, *ino, "chunk {chunk} ({rel}) was finished before a kill but recomputed by a resume");
        }
    }
}

/// Kill -9 at chosen moments — before the first chunk, right after the k-th chunk reached the
/// manifest (so during the next chunk's computation or write), and once all chunks are listed
/// (during aggregation) — resuming after each; then at pseudo-random times. The final tables
/// and summary.json equal an uninterrupted run byte for byte; finished chunks are never
/// recomputed; no temporary file is left.
#[test]
fn kill_9_at_any_moment_then_resume_gives_the_uninterrupted_bytes() {
    let tmp = tempfile::tempdir().unwrap();
    let study = slow_study(tmp.path());
    let reference_dir = tmp.path().join("reference");
    run_ok(&study, &reference_dir, &["--threads", "1"]);
    let reference = results(&reference_dir);
    let groups = 20usize;
    assert_eq!(reference.keys().filter(|k| k.starts_with("realizations/")).count(), groups);

    // 1. Kills at chosen progress points.
    let dir = tmp.path().join("killed");
    let mut kept: BTreeMap<u64, BTreeMap<String, u64>> = BTreeMap::new();
    let mut partial_kills = 0;
    let targets: [Option<usize>; 5] = [None, Some(1), Some(6), Some(13), Some(groups)];
    for (i, target) in targets.iter().enumerate() {
        let mut child = spawn_run(&study, &dir, i > 0);
        let t0 = Instant::now();
        match target {
            None => std::thread::sleep(Duration::from_millis(60)),
            Some(k) => {
                while chunk_count(&dir) < *k && child.try_wait().unwrap().is_none() {
                    assert!(t0.elapsed() < Duration::from_secs(120), "no progress");
                    std::thread::sleep(Duration::from_millis(1));
                }
                // A few milliseconds into the next chunk (or the aggregation).
                std::thread::sleep(Duration::from_millis(3 * i as u64));
            }
        }
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        let listed = listed_chunks_are_intact(&dir);
        if !listed.is_empty() && listed.len() < groups {
            partial_kills += 1;
        }
        for (c, files) in listed {
            kept.entry(c).or_insert(files);
        }
        assert_not_rewritten(&dir, &kept);
    }
    assert!(partial_kills >= 2, "only {partial_kills} kills landed mid-run");
    let log = run_ok(&study, &dir, &["--threads", "2", "--resume"]);
    assert_not_rewritten(&dir, &kept);
    assert_same_results(&reference, &results(&dir), "after targeted kills");
    assert!(temporaries(&dir).is_empty(), "{:?}", temporaries(&dir));
    let reused = kept.len() * 4;
    assert!(log.contains(&format!("{} computed, {reused} reused", groups * 4 - reused)), "{log}");

    // 2. Kills at pseudo-random times (fixed LCG, so a failure reproduces), resumed each time.
    let dir = tmp.path().join("random");
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut kept = BTreeMap::new();
    for i in 0..6 {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let delay_ms = 150 + (state >> 33) % 1200;
        let mut child = spawn_run(&study, &dir, i > 0);
        std::thread::sleep(Duration::from_millis(delay_ms));
        let _ = child.kill();
        let _ = child.wait();
        for (c, files) in listed_chunks_are_intact(&dir) {
            kept.entry(c).or_insert(files);
        }
        assert_not_rewritten(&dir, &kept);
    }
    run_ok(&study, &dir, &["--resume"]);
    assert_not_rewritten(&dir, &kept);
    assert_same_results(&reference, &results(&dir), "after random kills");
    assert!(temporaries(&dir).is_empty(), "{:?}", temporaries(&dir));
}

#[test]
fn resume_of_a_complete_run_recomputes_nothing_and_changes_no_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    run_ok(&smoke(), &dir, &[]);
    let before = results(&dir);
    let inodes = listed_chunks_are_intact(&dir);
    assert_eq!(inodes.len(), 6);
    let log = run_ok(&smoke(), &dir, &["--resume", "--threads", "1"]);
    assert!(log.contains("(0 computed, 24 reused)"), "{log}");
    assert_not_rewritten(&dir, &inodes);
    assert_same_results(&before, &results(&dir), "resume of a complete run");
}

/// A part that cannot be written (here its name is taken by a directory) stops the run with exit
/// code 2 and an error naming the file; the chunks written stay listed and intact, no temporary
/// file is left, and once the obstacle is gone `--resume` gives the uninterrupted bytes. The
/// parts are written by one writer thread beside the workers (src/study/run.rs), so this is
/// the path on which its error reaches the command.
#[test]
fn a_part_that_cannot_be_written_stops_the_run_naming_it_and_resume_finishes() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    run_ok(&smoke(), &dir, &[]);
    let reference = results(&dir);
    let blocked = dir.join("series/part-000001.parquet");
    std::fs::remove_file(&blocked).unwrap();
    std::fs::create_dir(&blocked).unwrap();
    for threads in ["1", "2"] {
        let o = wlppm(&["run", s(&smoke()), "--out", s(&dir), "--no-report", "--resume", "--threads", threads]);
        assert_eq!(o.status.code(), Some(2), "threads {threads}: {}", stderr(&o));
        assert!(stderr(&o).contains("series/part-000001.parquet"), "threads {threads}: {}", stderr(&o));
        assert!(temporaries(&dir).is_empty(), "threads {threads}: {:?}", temporaries(&dir));
        let listed = listed_chunks_are_intact(&dir);
        assert!(!listed.contains_key(&1) && listed.len() == 5, "threads {threads}: {:?}", listed.keys());
    }
    std::fs::remove_dir(&blocked).unwrap();
    run_ok(&smoke(), &dir, &["--resume"]);
    assert_same_results(&reference, &results(&dir), "resume after a failed write");
}

fn truncate(p: &Path) {
    let bytes = std::fs::read(p).unwrap();
    std::fs::write(p, &bytes[..bytes.len() / 2]).unwrap();
}

fn flip_byte(p: &Path) {
    let mut bytes = std::fs::read(p).unwrap();
    let i = bytes.len() / 2;
    bytes[i] ^= 0x55;
    std::fs::write(p, &bytes).unwrap();
}

/// Damaged parts — truncated, a byte flipped (same size), deleted, and truncated but no longer
/// listed (a kill between the part and the manifest update) — are refused by `merge`, never
/// aggregated, and recomputed (only they) by `--resume`.
#[test]
fn damaged_parts_are_refused_by_merge_and_recomputed_by_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    run_ok(&smoke(), &dir, &[]);
    let reference = results(&dir);
    let mut intact = listed_chunks_are_intact(&dir);

    truncate(&dir.join("histories/part-000001.parquet"));
    let o = wlppm(&["merge", s(&dir), "--no-report"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("histories/part-000001.parquet") && e.contains("chunk 1") && e.contains("--resume"), "{e}");
    // The aggregated outputs were not rewritten from the damaged part.
    assert_eq!(std::fs::read(dir.join("summary.json")).unwrap(), reference["summary.json"]);

    flip_byte(&dir.join("realizations/part-000003.parquet"));
    std::fs::remove_file(dir.join("thickness/part-000004.parquet")).unwrap();
    // Chunk 5: drop it from the manifest (as if killed before the update) and truncate a part.
    let mpath = dir.join("manifest.json");
    let mut m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&mpath).unwrap()).unwrap();
    m["chunks"].as_array_mut().unwrap().retain(|c| c["chunk"] != 5);
    m["complete"] = serde_json::Value::Bool(false);
    std::fs::write(&mpath, serde_json::to_string_pretty(&m).unwrap()).unwrap();
    truncate(&dir.join("profiles/part-000005.parquet"));
    for c in [1, 3, 4, 5] {
        intact.remove(&c);
    }

    let o = wlppm(&["merge", s(&dir), "--no-report"]);
    assert_eq!(o.status.code(), Some(2), "merge must refuse: {}", stderr(&o));
    let log = run_ok(&smoke(), &dir, &["--resume"]);
    assert!(log.contains("(16 computed, 8 reused)"), "exactly the 4 damaged groups are recomputed: {log}");
    assert_not_rewritten(&dir, &intact);
    assert_same_results(&reference, &results(&dir), "after repairing damaged parts");
    let o = wlppm(&["merge", s(&dir), "--no-report"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_same_results(&reference, &results(&dir), "merge of the repaired run");
}

/// A realization that panics is recorded with its key and message, the others finish with
/// exactly the rows of a clean run, the summary counts it, the exit code is 2; a resume without
/// the fault retries that group only and gives the clean run's bytes.
#[test]
fn failing_realization_is_recorded_and_the_run_goes_on() {
    let tmp = tempfile::tempdir().unwrap();
    let clean = tmp.path().join("clean");
    run_ok(&smoke(), &clean, &[]);
    let dir = tmp.path().join("failing");
    let o = cmd(&["run", s(&smoke()), "--out", s(&dir), "--no-report"])
        .env("WLPPM_INJECT_FAILURE", FAILING_ID)
        .output()
        .unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains(&format!("realization {FAILING_ID} failed")) && e.contains("failure injected"), "{e}");
    assert!(e.contains("1 of 24 realizations failed"), "{e}");

    let rows: Vec<RealizationRow> = store::read_parts(&dir).unwrap();
    let clean_rows: Vec<RealizationRow> = store::read_parts(&clean).unwrap();
    assert_eq!(rows.len(), 24);
    let failed: Vec<&RealizationRow> = rows.iter().filter(|r| !r.is_ok()).collect();
    assert_eq!(failed.len(), 1);
    assert_eq!(failed[0].key().id(), FAILING_ID);
    assert_eq!(failed[0].status, "error");
    assert!(failed[0].error.as_deref().unwrap().contains("failure injected"), "{:?}", failed[0].error);
    for (a, b) in rows.iter().zip(&clean_rows) {
        if a.key().id() != FAILING_ID {
            assert_eq!(a, b, "a failure must not change the other realizations");
        }
    }
    let hist: Vec<store::HistoryRow> = store::read_parts(&dir).unwrap();
    let clean_hist: Vec<store::HistoryRow> = store::read_parts(&clean).unwrap();
    let others: Vec<&store::HistoryRow> = clean_hist.iter().filter(|h| h.key().id() != FAILING_ID).collect();
    assert_eq!(
        hist.iter().collect::<Vec<_>>(),
        others,
        "the failed realization has no history rows, the others are unchanged"
    );

    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    for g in summary["groups"].as_array().unwrap() {
        let expect = u64::from(g["case"] == "3" && g["l2"] == 3.5);
        assert_eq!(g["failed_realizations"].as_u64(), Some(expect), "{g}");
    }

    let log = run_ok(&smoke(), &dir, &["--resume"]);
    assert!(log.contains("(4 computed, 20 reused)"), "only the group with the failure is retried: {log}");
    assert_same_results(&results(&clean), &results(&dir), "after retrying the failed group");
}

/// Shards i/n for n = 1…4 and n = 7 (more shards than the 6 groups: one shard is empty), run
/// concurrently into one directory and merged, give the whole run's bytes; so does a whole-run
/// `--resume` over the shards' chunks (nothing recomputed).
#[test]
fn sharded_and_merged_equals_the_whole_run_for_every_split() {
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    run_ok(&smoke(), &whole, &["--threads", "1"]);
    let reference = results(&whole);
    for n in [1u32, 2, 3, 4, 7] {
        let dir = tmp.path().join(format!("n{n}"));
        let children: Vec<(u32, Child)> = (0..n)
            .map(|i| {
                let shard = format!("{i}/{n}");
                let c =
                    cmd(&["run", s(&smoke()), "--out", s(&dir), "--no-report", "--threads", "1", "--shard", &shard])
                        .stdout(Stdio::null())
                        .stderr(Stdio::piped())
                        .spawn()
                        .unwrap();
                (i, c)
            })
            .collect();
        for (i, c) in children {
            let o = c.wait_with_output().unwrap();
            assert_eq!(o.status.code(), Some(0), "shard {i}/{n}: {}", stderr(&o));
        }
        for i in 0..n {
            let m = manifest(&dir, &format!("manifest-shard-{i:04}-of-{n:04}.json")).expect("shard manifest");
            assert_eq!(m["complete"], true);
            let chunks: Vec<u64> =
                m["chunks"].as_array().unwrap().iter().map(|c| c["chunk"].as_u64().unwrap()).collect();
            let expect: Vec<u64> = (0..6).filter(|g| g % u64::from(n) == u64::from(i)).collect();
            assert_eq!(chunks, expect, "shard {i}/{n} runs the groups g ≡ i (mod n)");
        }
        assert!(!dir.join("summary.json").exists(), "shards do not aggregate");
        if n == 3 {
            // A whole-run resume takes the shards' finished chunks.
            let log = run_ok(&smoke(), &dir, &["--resume"]);
            assert!(log.contains("(0 computed, 24 reused)"), "{log}");
            assert_same_results(&reference, &results(&dir), "whole-run resume over shards");
            continue;
        }
        let o = wlppm(&["merge", s(&dir), "--no-report"]);
        assert_eq!(o.status.code(), Some(0), "merge n = {n}: {}", stderr(&o));
        assert_same_results(&reference, &results(&dir), &format!("{n} shards merged"));
    }
}

#[test]
fn merge_refuses_missing_shards_and_names_them() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    run_ok(&smoke(), &dir, &["--shard", "0/3"]);
    run_ok(&smoke(), &dir, &["--shard", "2/3"]);
    let o = wlppm(&["merge", s(&dir), "--no-report"]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("2 of 6 chunks are not finished") && e.contains("[0, 2] of 3"), "{e}");
    assert!(!dir.join("summary.json").exists());
}

/// `--shard n` takes the index from SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX; without them,
/// or with an index out of range, it is an error that writes nothing.
#[test]
fn shard_index_comes_from_the_scheduler_environment() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    for (var, index) in [("SLURM_ARRAY_TASK_ID", 2), ("JOB_COMPLETION_INDEX", 3)] {
        let o = cmd(&["run", s(&smoke()), "--out", s(&dir), "--no-report", "--shard", "4"])
            .env(var, index.to_string())
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let m = manifest(&dir, &format!("manifest-shard-{index:04}-of-0004.json"))
            .expect("manifest of the shard from {var}");
        assert_eq!(m["shard"]["index"], index);
    }
    let nothing = tmp.path().join("nothing");
    for (env, needle) in [
        (None, "SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX"),
        (Some(("SLURM_ARRAY_TASK_ID", "4")), "shard 4/4 does not exist"),
        (Some(("JOB_COMPLETION_INDEX", "x")), "is not an index"),
    ] {
        let mut c = cmd(&["run", s(&smoke()), "--out", s(&nothing), "--no-report", "--shard", "4"]);
        if let Some((k, v)) = env {
            c.env(k, v);
        }
        let o = c.output().unwrap();
        assert_eq!(o.status.code(), Some(2));
        assert!(stderr(&o).contains(needle), "{}", stderr(&o));
        assert!(!nothing.exists());
    }
}

/// One broken study file per kind of problem, each must exit 2 with a message naming the file
/// and the field path, and write nothing.
fn broken_studies(dir: &Path) -> Vec<(String, String, &'static str)> {
    let good = std::fs::read_to_string(smoke()).unwrap();
    let r = |from: &str, to: &str| {
        assert!(good.contains(from), "{from:?} not in smoke.toml");
        good.replacen(from, to, 1)
    };
    // A measured profile long enough for the section (lead-in 200 + 30 + lead-out 10 m).
    let profile = |n: usize, dx: f64, bad: Option<&str>| {
        let mut t = String::from("distance_m,elevation_m\n");
        for i in 0..n {
            let y = if i == n / 2 { bad.unwrap_or("0.001").to_owned() } else { format!("{}", 1e-3 * ((i % 7) as f64)) };
            t.push_str(&format!("{:.2},{y}\n", i as f64 * dx));
        }
        t
    };
    let thick = |n: usize, dx: f64, v: &str| {
        let mut t = String::from("distance_m,thickness_m\n");
        for i in 0..n {
            t.push_str(&format!("{:.2},{}\n", i as f64 * dx, if i == 5 { v } else { "0.125" }));
        }
        t
    };
    let files: [(&str, String); 8] = [
        ("nan.csv", profile(2500, 0.1, Some("NaN"))),
        ("short.csv", profile(1000, 0.1, None)),
        ("coarse.csv", profile(2500, 0.2, None)),
        ("header.csv", profile(2500, 0.1, None).replacen("distance_m,elevation_m", "x,y", 1)),
        ("uneven.csv", profile(2500, 0.1, None).replacen("\n1.00,", "\n1.03,", 1)),
        ("t_nan.csv", thick(400, 0.1, "nan")),
        ("t_mm.csv", thick(400, 0.1, "125")),
        ("t_short.csv", thick(100, 0.1, "0.125")),
    ];
    for (name, text) in &files {
        std::fs::write(dir.join(name), text).unwrap();
    }
    let surface = |file: &str| r("initial_iri_mm_per_m = 3.0 ", &format!("profile_file = \"{file}\" "));
    // A fleet of one explicit two-axle rigid truck (valid as written), broken by `edits`.
    let truck = |edits: &[(&str, &str)]| {
        let mut fleet = String::from(
            "name = \"trucks\"\n[[fleets.articulated]]\nname = \"truck\"\nspeed_m_per_s = 22.0\nshare = 1.0\n\
             [fleets.articulated.model]\n[[fleets.articulated.model.bodies]]\nname = \"truck\"\nmass_kg = 8000\n\
             pitch_inertia_kg_m2 = 4e4\ncg_m = 0.65\nfront_m = -1.0\nrear_m = 7.0\n\
             [[fleets.articulated.model.axle_groups]]\nname = \"axles\"\nbody = \"truck\"\narrangement = \"independent\"\n\
             positions_m = [0.0, 1.3]\nunsprung_mass_kg = 500\nsuspension_stiffness_n_per_m = 1.6e6\n\
             suspension_damping_ns_per_m = 15e3\ntyre_stiffness_n_per_m = 3.5e6\n",
        );
        for (from, to) in edits {
            assert!(fleet.contains(from), "{from:?}");
            fleet = fleet.replacen(from, to, 1);
        }
        let start = good.find("[[fleets]]").unwrap() + "[[fleets]]\n".len();
        let end = good.find("[cases]").unwrap();
        format!("{}{fleet}\n{}", &good[..start], &good[end..])
    };
    // The unbroken truck fleet is valid (so each case below tests one problem).
    let ok = truck(&[]);
    std::fs::write(dir.join("truck-ok.toml"), &ok).unwrap();
    let thickness = |file: &str| r("cov = 0.067 ", &format!("thickness_file = \"{file}\" "));
    vec![
        ("unknown top-level table", r("[section]", "[sections]"), "sections"),
        ("unknown field", r("dx_m = 0.1 ", "dx = 0.1 "), "section.dx"),
        (
            "unknown field in an array of tables",
            r("preset = \"minor-road\"", "preset = \"minor-road\"\ncolour = 1"),
            "fleets[0].colour",
        ),
        ("number as a string", r("length_m = 30.0 ", "length_m = \"30\" "), "section.length_m"),
        ("count as a float", r("replicates = 3 ", "replicates = 3.5 "), "study.replicates"),
        // Decidable from the file alone: the section IRI needs 11.3 m at dx = 0.1 m, so every
        // realization would fail at run time; validation refuses it before anything is written.
        ("section too short for the IRI", r("length_m = 30.0 ", "length_m = 5 "), "section.length_m"),
        ("zero replicates", r("replicates = 3 ", "replicates = 0 "), "study.replicates"),
        ("negative count", r("replicates = 3 ", "replicates = -3 "), "study.replicates"),
        ("boolean as a string", r("ageing = true ", "ageing = \"yes\" "), "pavement.asphalt.ageing"),
        ("string as a number", r("name = \"smoke\"", "name = 5"), "study.name"),
        ("unknown enum value", r("cycle_counting = \"peak\"", "cycle_counting = \"peaks\""), "damage.cycle_counting"),
        ("table as a value", r("[climate]", "climate = 3\n[xclimate]"), "climate"),
        ("array of tables as a table", r("[[fleets]]", "[fleets]"), "fleets"),
        ("array as a scalar", r("run = [\"0\", \"1\", \"2\", \"3\"]", "run = \"0\""), "cases.run"),
        ("missing required field", r("horizon_passes = 0.3e6 ", ""), "traffic.horizon_passes"),
        ("missing required table", r("[pavement.asphalt]", "[pavement.asphaltx]"), "pavement.asphalt"),
        ("out of range", r("poisson = 0.3 ", "poisson = 0.7 "), "pavement.granular.poisson"),
        ("NaN value", r("cbr_percent = 4.0 ", "cbr_percent = nan "), "pavement.subgrade.cbr_percent"),
        (
            "metres for millimetres",
            r("thickness_mm = 125.0 ", "thickness_mm = 0.125 "),
            "pavement.asphalt.thickness_mm",
        ),
        ("percent for a fraction", r("cov = 0.067 ", "cov = 6.7 "), "thickness.cov"),
        (
            "both increment kinds",
            r("increment_months = 1 ", "increment_months = 1\nincrements = 4 "),
            "traffic.increment_months",
        ),
        ("criteria case not run", r("baseline_case = \"0\"", "baseline_case = \"7\""), "criteria.baseline_case"),
        ("unknown case", r("run = [\"0\", \"1\", \"2\", \"3\"]", "run = [\"0\", \"4\"]"), "cases.run[1]"),
        ("duplicate law", r("l2 = 1.0", "l2 = 3.5"), "subgrade_laws[1].l2"),
        (
            "snapshot beyond the horizon",
            r("snapshot_passes = [0.15e6, 0.3e6]", "snapshot_passes = [0.15e6, 3e6]"),
            "output.snapshot_passes[1]",
        ),
        ("profile with NaN", surface("nan.csv"), "surface.profile_file"),
        ("profile too short", surface("short.csv"), "surface.profile_file"),
        ("profile spacing ≠ dx", surface("coarse.csv"), "surface.profile_file"),
        ("profile header", surface("header.csv"), "surface.profile_file"),
        ("profile unequal spacing", surface("uneven.csv"), "surface.profile_file"),
        ("missing profile file", surface("none.csv"), "surface.profile_file"),
        ("thickness with NaN", thickness("t_nan.csv"), "thickness.thickness_file"),
        ("thickness in mm", thickness("t_mm.csv"), "thickness.thickness_file"),
        ("thickness too short", thickness("t_short.csv"), "thickness.thickness_file"),
        ("TOML syntax", r("[study]", "[study"), "line "),
        (
            "vehicle: negative mass",
            truck(&[("mass_kg = 8000", "mass_kg = -8000")]),
            "fleets[0].articulated[0].model.bodies[0].mass_kg",
        ),
        (
            "vehicle: axle outside the body",
            truck(&[("positions_m = [0.0, 1.3]", "positions_m = [0.0, 9.5]")]),
            "fleets[0].articulated[0].model.axle_groups[0].positions_m[1]",
        ),
        ("vehicle: shares not summing to 1", truck(&[("share = 1.0", "share = 0.6")]), "fleets[0].articulated[].share"),
        (
            "vehicle: no axles",
            truck(&[("[[fleets.articulated.model.axle_groups]]", "axle_groups = []\n[xaxles]")]),
            "fleets[0].articulated[0].model.axle_groups",
        ),
        (
            "vehicle: preset and model",
            truck(&[("share = 1.0", "share = 1.0\npreset = \"tractor-semitrailer-air\"")]),
            "fleets[0].articulated[0]",
        ),
        (
            "vehicle: negative leaf friction",
            truck(&[(
                "tyre_stiffness_n_per_m = 3.5e6\n",
                "tyre_stiffness_n_per_m = 3.5e6\nfriction = { coulomb_force_n = -2e3, deflection_m = 1e-3 }\n",
            )]),
            "fleets[0].articulated[0].model.axle_groups[0].friction.coulomb_force_n",
        ),
        ("vehicle: unknown preset", r("preset = \"minor-road\"", "preset = \"lorry\""), "fleets[0].preset"),
        (
            "vehicle: lead-out shorter than the axles",
            truck(&[("positions_m = [0.0, 1.3]", "positions_m = [0.0, 6.0]")]),
            "section.lead_out_m",
        ),
    ]
    .into_iter()
    .map(|(what, text, field)| (what.to_owned(), text, field))
    .collect()
}

#[test]
fn every_kind_of_broken_study_is_rejected_with_its_field_path_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let broken = broken_studies(tmp.path());
    assert!(broken.len() >= 30);
    let ok = wlppm(&["plan", s(&tmp.path().join("truck-ok.toml"))]);
    assert_eq!(ok.status.code(), Some(0), "the unbroken truck fleet must be valid: {}", stderr(&ok));
    // All at once: every problem of every kind in one file would be long; instead the paths of
    // two unrelated problems (one structural, one semantic) must both be reported.
    for (i, (what, text, field)) in broken.iter().enumerate() {
        let study = tmp.path().join(format!("broken-{i}.toml"));
        std::fs::write(&study, text).unwrap();
        let out = tmp.path().join(format!("out-{i}"));
        for args in [vec!["plan", s(&study)], vec!["run", s(&study), "--out", s(&out), "--no-report"]] {
            let o = wlppm(&args);
            let e = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{what}: {args:?} must fail: {e}");
            assert!(e.contains(s(&study)), "{what}: the message names the file: {e}");
            let needle = if field.starts_with("line") { "field `line ".to_owned() } else { format!("field `{field}`") };
            assert!(e.contains(&needle), "{what}: expected {needle} in: {e}");
            assert!(!e.contains("panicked"), "{what}: {e}");
        }
        assert!(!out.exists(), "{what}: nothing may be written");
    }
    // Several problems in one file are all reported, each on its own line.
    let good = std::fs::read_to_string(smoke()).unwrap();
    let many = good
        .replacen("dx_m = 0.1 ", "dx = 0.1 ", 1)
        .replacen("poisson = 0.3 ", "poisson = 0.7 ", 1)
        .replacen("replicates = 3 ", "replicates = \"3\" ", 1)
        .replacen("cycle_counting = \"peak\"", "cycle_counting = \"peaks\"", 1);
    let study = tmp.path().join("many.toml");
    std::fs::write(&study, many).unwrap();
    let o = wlppm(&["run", s(&study), "--out", s(&tmp.path().join("many-out")), "--no-report"]);
    let e = stderr(&o);
    for field in ["section.dx", "pavement.granular.poisson", "study.replicates", "damage.cycle_counting"] {
        assert!(e.lines().any(|l| l.starts_with("error: ") && l.contains(&format!("field `{field}`"))), "{field}: {e}");
    }
    assert!(e.contains("4 problems in"), "{e}");
    assert!(!tmp.path().join("many-out").exists());
}

#[test]
fn a_missing_study_file_is_named_with_where_studies_are_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let study = tmp.path().join("no-such-study.toml");
    let out = tmp.path().join("out");
    for args in [
        vec!["plan", s(&study)],
        vec!["run", s(&study), "--out", s(&out), "--no-report"],
        vec!["simulate", s(&study), "--out", s(&out)],
        vec!["regress", s(&study), "--baseline", s(tmp.path())],
    ] {
        let o = wlppm(&args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains(s(&study)) && e.contains("no such study file"), "{args:?}: {e}");
        assert!(e.contains("studies/minor_road.toml"), "{args:?}: the fix names a shipped study: {e}");
        assert!(!out.exists(), "{args:?} wrote something");
    }
}

#[test]
fn bad_flags_and_foreign_directories_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let study = smoke();
    for (flags, needle) in [
        (vec!["--shard", "4/4"], "--shard"),
        (vec!["--shard", "1/0"], "--shard"),
        (vec!["--shard", "a/b"], "--shard"),
        (vec!["--threads", "0"], "--threads"),
    ] {
        let mut args = vec!["run", s(&study), "--out", s(&out), "--no-report"];
        args.extend(flags.iter().copied());
        let o = wlppm(&args);
        assert_eq!(o.status.code(), Some(2), "{flags:?}");
        assert!(stderr(&o).contains(needle), "{}", stderr(&o));
        assert!(!out.exists(), "{flags:?} wrote something");
    }
    let o = wlppm(&["simulate", s(&study), "--out", s(&out), "--threads", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--threads"), "{}", stderr(&o));
    assert!(!out.exists(), "simulate --threads 0 wrote something");
    // A directory that is not a results directory is refused and left alone.
    let mine = tmp.path().join("mine");
    std::fs::create_dir_all(mine.join("profiles")).unwrap();
    std::fs::write(mine.join("notes.txt"), "keep me").unwrap();
    let o = wlppm(&["run", s(&smoke()), "--out", s(&mine), "--no-report"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no wlppm manifest"), "{}", stderr(&o));
    assert!(mine.join("profiles").is_dir() && mine.join("notes.txt").exists());
    assert_eq!(std::fs::read_dir(&mine).unwrap().count(), 2);
}

/// `simulate --threads N` builds the tables on N threads and writes the same bytes.
#[test]
fn simulate_output_does_not_depend_on_its_threads() {
    let tmp = tempfile::tempdir().unwrap();
    let files = |threads: &str| -> BTreeMap<PathBuf, Vec<u8>> {
        let out = tmp.path().join(format!("t{threads}"));
        let o = wlppm(&["simulate", s(&smoke()), "--case", "3", "--out", s(&out), "--threads", threads, "-q"]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        walkdir(&out)
            .into_iter()
            .map(|p| (p.strip_prefix(&out).unwrap().to_owned(), std::fs::read(&p).unwrap()))
            .collect()
    };
    let (one, two) = (files("1"), files("2"));
    assert!(one.len() >= 4, "{:?}", one.keys());
    assert_eq!(one, two);
}

/// A results directory is protected: another study is refused, and `--resume` with a changed
/// study file is refused; neither touches a byte of it (not even the study copy).
#[test]
fn results_of_another_study_or_study_file_are_never_touched() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    run_ok(&smoke(), &dir, &[]);
    let snapshot = |d: &Path| -> BTreeMap<PathBuf, Vec<u8>> {
        walkdir(d).into_iter().map(|p| (p.clone(), std::fs::read(&p).unwrap())).collect()
    };
    let before = snapshot(&dir);
    let good = std::fs::read_to_string(smoke()).unwrap();
    let other = tmp.path().join("other.toml");
    std::fs::write(&other, good.replacen("name = \"smoke\"", "name = \"other\"", 1)).unwrap();
    let o = wlppm(&["run", s(&other), "--out", s(&dir), "--no-report"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("holds results of study \"smoke\""), "{}", stderr(&o));
    let changed = tmp.path().join("changed.toml");
    std::fs::write(&changed, good.replacen("seed = 20261213", "seed = 20261214", 1)).unwrap();
    let o = wlppm(&["run", s(&changed), "--out", s(&dir), "--no-report", "--resume"]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("field `--resume`") && e.contains("very same file") && e.contains(s(&changed)), "{e}");
    assert_eq!(snapshot(&dir), before);
    // Without --resume the same study's results are replaced: rerunning the very same file says
    // nothing, a different file of the same study name is named on stderr before anything is
    // written.
    let e = run_ok(&smoke(), &dir, &[]);
    assert!(!e.contains("warning"), "{e}");
    let e = run_ok(&changed, &dir, &[]);
    assert!(e.lines().next().is_some_and(|l| l.starts_with("warning: ") && l.contains("different study file")), "{e}");
}

/// Measured inputs: a measured thickness far outside the random field's range (60 and 200 mm on
/// a 125 mm pavement) with random roads, then a measured road with random thickness. Every
/// replicate shares the measured input (cases that only use it have identical histories in every
/// replicate, the others differ), the `thickness` table holds the measured levels, and no
/// realization fails on the influence tables' range.
#[test]
fn measured_profile_and_thickness_are_shared_by_every_replicate() {
    let tmp = tempfile::tempdir().unwrap();
    let mut profile = String::from("distance_m,elevation_m\n");
    for i in 0..2500 {
        let x = i as f64 * 0.1;
        profile.push_str(&format!("{x:.1},{:e}\n", 2e-3 * (x / 3.1).sin() + 1e-3 * (x / 0.7).cos()));
    }
    std::fs::write(tmp.path().join("road.csv"), profile).unwrap();
    let mut thickness = String::from("distance_m,thickness_m\n");
    for i in 0..300 {
        thickness.push_str(&format!("{:.1},{}\n", i as f64 * 0.1, if i < 150 { 0.060 } else { 0.200 }));
    }
    std::fs::write(tmp.path().join("asphalt.csv"), thickness).unwrap();
    let smoke_text = std::fs::read_to_string(smoke()).unwrap();

    let run = |name: &str, text: String| -> (Vec<RealizationRow>, Vec<store::ThicknessRow>, Vec<store::HistoryRow>) {
        let study = tmp.path().join(format!("{name}.toml"));
        std::fs::write(&study, text).unwrap();
        let dir = tmp.path().join(name);
        run_ok(&study, &dir, &[]);
        (store::read_parts(&dir).unwrap(), store::read_parts(&dir).unwrap(), store::read_parts(&dir).unwrap())
    };
    let of = |hist: &[store::HistoryRow], case: &str, rep: u32| -> Vec<(u64, u64)> {
        hist.iter()
            .filter(|h| h.case == case && h.l2 == 3.5 && h.replicate == rep)
            .map(|h| (h.passes.to_bits(), h.rut_p95_mm.to_bits()))
            .collect()
    };

    // Measured thickness, random roads.
    let (rows, th, hist) = run(
        "thickness",
        smoke_text.replacen("cov = 0.067 ", "thickness_file = \"asphalt.csv\" ", 1).replacen(
            "levels = 6 ",
            "levels = 2 ",
            1,
        ),
    );
    assert_eq!(rows.len(), 24);
    assert!(rows.iter().all(|r| r.is_ok()), "{:?}", rows.iter().find(|r| !r.is_ok()).map(|r| r.error.clone()));
    let measured: Vec<&store::ThicknessRow> = th.iter().filter(|t| t.case == "3" || t.case == "2").collect();
    assert_eq!(measured.len(), 2 * 2 * 3 * 60, "60 sub-sections of 0.5 m × cases 2, 3 × 2 laws × 3 replicates");
    for t in measured {
        let expect = if t.x_m < 15.0 { 0.060 } else { 0.200 };
        assert!((t.level_thickness_m - expect).abs() < 1e-12, "{t:?}");
    }
    // Identical inputs give identical histories as far as both ran: with the default
    // `output.curves = "to-outputs"` replicate 0 runs on to its snapshots, the others end once
    // their lives are known.
    let common = |a: Vec<(u64, u64)>, b: Vec<(u64, u64)>| {
        let n = a.len().min(b.len());
        assert!(n > 5, "{} and {} rows", a.len(), b.len());
        (a[..n].to_vec(), b[..n].to_vec())
    };
    let (a, b) = common(of(&hist, "2", 0), of(&hist, "2", 1));
    assert_eq!(a, b, "case 2 (smooth, measured thickness) is the same in every replicate");
    let (a, b) = common(of(&hist, "2", 1), of(&hist, "2", 2));
    assert_eq!(a, b);
    let lives = |rep: u32| -> Vec<(Option<u64>, Option<u64>)> {
        rows.iter()
            .filter(|r| r.case == "2" && r.replicate == rep)
            .map(|r| (r.critical_passes.map(f64::to_bits), r.failure_passes.map(f64::to_bits)))
            .collect()
    };
    assert_eq!(lives(0), lives(1), "and so are its lives");
    assert_eq!(lives(0), lives(2));
    assert_ne!(of(&hist, "3", 0), of(&hist, "3", 1), "case 3 has each replicate's random road");

    // Measured road, random thickness.
    let (rows, _, hist) =
        run("road", smoke_text.replacen("initial_iri_mm_per_m = 3.0 ", "profile_file = \"road.csv\" ", 1));
    assert!(rows.iter().all(|r| r.is_ok()));
    let (a, b) = common(of(&hist, "1", 0), of(&hist, "1", 1));
    assert_eq!(a, b, "case 1 (measured road, uniform thickness) is the same in every replicate");
    let (a, b) = common(of(&hist, "1", 1), of(&hist, "1", 2));
    assert_eq!(a, b);
    assert_ne!(of(&hist, "3", 0), of(&hist, "3", 1), "case 3 has each replicate's random thickness");
    let flat = of(&hist, "0", 0);
    assert_ne!(of(&hist, "1", 0), flat, "the measured road loads differently from the smooth one");
}

/// A results directory is locked while a run, a shard or a merge writes it: the same shard
/// twice, a whole run over a running shard and a merge while a shard runs are refused with
/// exit 2 and write nothing, while another shard runs beside it. The lock goes with its
/// holder (here this test process's open file; the kill -9 tests above show a killed run
/// leaves none behind).
#[test]
fn a_second_writer_is_refused_while_the_directory_is_locked() {
    use wlppm::store::lock::{lock_dir, LockRole};
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    std::fs::create_dir_all(&dir).unwrap();
    let held = lock_dir(&dir, LockRole::Shard(store::Shard { index: 1, count: 2 })).unwrap();
    let listing = |d: &Path| -> Vec<PathBuf> {
        let mut v = walkdir(d);
        v.sort();
        v
    };
    let before = listing(&dir);
    for (args, says) in [
        (vec!["run", s(&smoke()), "--out", s(&dir), "--no-report", "--shard", "1/2"], "shard 1/2 is already running"),
        (vec!["run", s(&smoke()), "--out", s(&dir), "--no-report"], "cannot run the whole study here"),
        (vec!["merge", s(&dir), "--study", s(&smoke()), "--no-report"], "cannot merge here"),
    ] {
        let o = wlppm(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains(says) && e.contains(".wlppm") && e.lines().count() <= 2, "{args:?}: {e}");
        assert_eq!(listing(&dir), before, "{args:?} wrote something");
    }
    // Another shard of the same run may work beside the held one.
    run_ok(&smoke(), &dir, &["--shard", "0/2"]);
    drop(held);
    run_ok(&smoke(), &dir, &["--shard", "1/2"]);
    let o = wlppm(&["merge", s(&dir), "--no-report"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

/// A study whose measured thickness file is given by a relative path: its shards merge without
/// `--study` (the manifests record where the study file was, and the copy's relative paths are
/// resolved there), from any working directory, into the bytes of a whole run.
#[test]
fn shards_of_a_study_with_relative_measured_files_merge_without_study() {
    let tmp = tempfile::tempdir().unwrap();
    let mut thickness = String::from("distance_m,thickness_m\n");
    for i in 0..300 {
        thickness.push_str(&format!("{:.1},{}\n", i as f64 * 0.1, if i < 150 { 0.110 } else { 0.140 }));
    }
    std::fs::write(tmp.path().join("asphalt.csv"), thickness).unwrap();
    let text = std::fs::read_to_string(smoke())
        .unwrap()
        .replacen("cov = 0.067 ", "thickness_file = \"asphalt.csv\" ", 1)
        .replacen("levels = 6 ", "levels = 2 ", 1);
    assert!(text.contains("thickness_file = \"asphalt.csv\""));
    let study = tmp.path().join("s.toml");
    std::fs::write(&study, text).unwrap();
    let whole = tmp.path().join("whole");
    run_ok(&study, &whole, &[]);
    let sharded = tmp.path().join("out").join("sharded");
    for i in ["0/2", "1/2"] {
        run_ok(&study, &sharded, &["--shard", i]);
    }
    let o = cmd(&["merge", s(&sharded), "--no-report"]).current_dir("/").output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_same_results(&results(&whole), &results(&sharded), "merged shards with a relative thickness_file");
}

/// `output.histories`: "none" and "replicate-0" drop the per-increment histories and thickness
/// rows of (some) realizations but not one byte of the aggregates, which come from the `series`
/// parts every realization writes; "replicate-0" keeps exactly replicate 0's rows.
#[test]
fn histories_option_changes_no_aggregate_and_keeps_what_it_says() {
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(smoke()).unwrap();
    let all_dir = tmp.path().join("all");
    run_ok(&smoke(), &all_dir, &[]);
    let all = results(&all_dir);
    let rows = |dir: &Path, table: &str| -> Vec<u32> {
        let mut reps = Vec::new();
        for p in store::part_files(dir, table).unwrap() {
            match table {
                "histories" => {
                    reps.extend(store::read_table::<store::HistoryRow>(&p).unwrap().iter().map(|r| r.replicate))
                }
                _ => reps.extend(store::read_table::<store::ThicknessRow>(&p).unwrap().iter().map(|r| r.replicate)),
            }
        }
        reps
    };
    let all_hist = rows(&all_dir, "histories");
    assert!(all_hist.contains(&2), "smoke has 3 replicates");
    for (option, keeps) in [("none", None), ("replicate-0", Some(0u32))] {
        let study = tmp.path().join(format!("smoke-{option}.toml"));
        std::fs::write(&study, text.replace("[output]", &format!("[output]\nhistories = \"{option}\""))).unwrap();
        let dir = tmp.path().join(option);
        run_ok(&study, &dir, &[]);
        let got = results(&dir);
        for name in ["summary.json", "replicate_metrics.parquet", "group_summary.parquet", "curves.parquet"] {
            assert!(got[name] == all[name], "{option}: {name} differs from the run with every history");
        }
        for k in all.keys().filter(|k| k.starts_with("series/") || k.starts_with("realizations/")) {
            assert!(got[k] == all[k], "{option}: {k} differs");
        }
        for table in ["histories", "thickness"] {
            let reps = rows(&dir, table);
            match keeps {
                None => assert!(reps.is_empty(), "{option}: {table} has rows"),
                Some(r) => {
                    assert!(!reps.is_empty() && reps.iter().all(|&x| x == r), "{option}: {table}");
                    assert_eq!(reps.len(), rows(&all_dir, table).iter().filter(|&&x| x == r).count(), "{table}");
                }
            }
        }
    }
}

/// Beyond 1 024 replicates a chunk holds a block of replicates (here 1 030 → blocks of 2, 515
/// chunks): one thread, two threads, and two shards merged still give the same bytes, and the
/// manifest lists every chunk once.
#[test]
fn replicate_blocks_are_deterministic_across_threads_and_shards() {
    let tmp = tempfile::tempdir().unwrap();
    let tiny = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/tiny.toml")).unwrap();
    let text = tiny
        .lines()
        .map(|l| if l.starts_with("replicates =") { "replicates = 1030".to_owned() } else { l.to_owned() })
        .collect::<Vec<_>>()
        .join("\n")
        .replace(r#"run = ["0", "1", "2", "3"]"#, r#"run = ["0", "3"]"#);
    let study = tmp.path().join("blocks.toml");
    std::fs::write(&study, text).unwrap();
    let one = tmp.path().join("one");
    run_ok(&study, &one, &["--threads", "1"]);
    let reference = results(&one);
    assert_eq!(reference.keys().filter(|k| k.starts_with("realizations/")).count(), 515);
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(one.join("manifest.json")).unwrap()).unwrap();
    let chunks = manifest["chunks"].as_array().unwrap();
    assert_eq!(chunks.len(), 515);
    assert_eq!(chunks.iter().map(|c| c["realizations"].as_array().unwrap().len()).sum::<usize>(), 2060);
    let two = tmp.path().join("two");
    run_ok(&study, &two, &["--threads", "2"]);
    assert_same_results(&reference, &results(&two), "two threads");
    let sharded = tmp.path().join("sharded");
    run_ok(&study, &sharded, &["--shard", "0/2"]);
    run_ok(&study, &sharded, &["--shard", "1/2"]);
    let o = wlppm(&["merge", s(&sharded), "--no-report"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_same_results(&reference, &results(&sharded), "two shards merged");
}

/// `wlppm plan --estimate` times a calibration and prints the whole study's cost, writing nothing
/// (the smoke study names no output directory that could appear).
#[test]
fn plan_estimate_prints_core_hours_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let o = cmd(&["plan", s(&smoke()), "--estimate", "--threads", "2"]).current_dir(tmp.path()).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    let line = out.lines().find(|l| l.starts_with("estimate: 24 realizations ≈ ")).unwrap_or_else(|| panic!("{out}"));
    assert!(line.contains("core-hours") && line.contains("on 2 thread(s)"), "{line}");
    assert_eq!(out.lines().filter(|l| l.starts_with("  replicate 0, L2 = ")).count(), 2, "{out}");
    // The shares of the cases (case 0, without random input, counted once) and of the inputs
    // add up to the whole (each rounded to 1 %).
    let costs = out.lines().find(|l| l.starts_with("  cost by case: ")).unwrap_or_else(|| panic!("{out}"));
    assert!(costs.contains("case 0 ") && costs.contains("% (run once), case 1 "), "{costs}");
    let shares: f64 = costs
        .split([',', ';'])
        .filter_map(|p| p.trim_end_matches(" (run once)").trim().strip_suffix(" %"))
        .map(|p| p.rsplit(' ').next().unwrap().parse::<f64>().unwrap())
        .sum();
    assert!((shares - 100.0).abs() <= 3.0, "{costs}: {shares}");
    assert!(std::fs::read_dir(tmp.path()).unwrap().next().is_none(), "plan --estimate wrote files");
}

/// The staging directory of a results directory `dir` (`PARENT/.NAME.wlppm-staging`).
fn staging_of(dir: &Path) -> PathBuf {
    dir.parent().unwrap().join(format!(".{}.wlppm-staging", dir.file_name().unwrap().to_string_lossy()))
}

/// Every file under `dir` with its bytes (the report and figures included).
fn everything(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    walkdir(dir)
        .into_iter()
        .filter(|p| !p.file_name().unwrap().to_string_lossy().starts_with(".wlppm"))
        .map(|p| (p.strip_prefix(dir).unwrap().to_owned(), std::fs::read(&p).unwrap()))
        .collect()
}

/// A rerun over finished results (issue 28): `kill -9` at several moments of the rerun leaves
/// the earlier results — tables, summary.json, report and figures — byte for byte as they were;
/// `--resume` continues the staged rerun; a completed rerun gives the bytes of a fresh run of
/// its study file, and its report is drawn from its own tables (no old report survives).
#[test]
fn a_rerun_replaces_finished_results_only_once_it_is_complete() {
    let tmp = tempfile::tempdir().unwrap();
    let study = slow_study(tmp.path());
    // The rerun uses another seed of the same study, so old and new results differ.
    let text = std::fs::read_to_string(&study).unwrap();
    let changed = tmp.path().join("changed.toml");
    std::fs::write(&changed, text.replacen("seed = 20261213", "seed = 7", 1)).unwrap();
    let fresh_dir = tmp.path().join("fresh");
    let o = wlppm(&["run", s(&changed), "--out", s(&fresh_dir), "--threads", "2"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let fresh = everything(&fresh_dir);

    let dir = tmp.path().join("r");
    let o = wlppm(&["run", s(&study), "--out", s(&dir), "--threads", "2"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let first = everything(&dir);
    assert!(first.contains_key(Path::new("report.md")) && first.contains_key(Path::new("summary.json")));
    assert_ne!(first[Path::new("summary.json")], fresh[Path::new("summary.json")]);
    let staging = staging_of(&dir);
    for (i, target) in [0usize, 3, 12].into_iter().enumerate() {
        // The first rerun starts afresh (a staged run), the later ones resume it.
        let mut args = vec!["run", s(&changed), "--out", s(&dir), "--threads", "1"];
        if i > 0 {
            args.push("--resume");
        }
        let mut child = cmd(&args).stderr(Stdio::null()).spawn().unwrap();
        let t0 = Instant::now();
        while chunk_count(&staging) <= target && child.try_wait().unwrap().is_none() {
            assert!(t0.elapsed() < Duration::from_secs(120), "no progress");
            std::thread::sleep(Duration::from_millis(2));
        }
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        assert!(staging.is_dir(), "the rerun writes beside the results");
        assert_eq!(everything(&dir), first, "kill -9 after {target} chunks of the rerun changed the finished results");
    }
    assert!(chunk_count(&staging) > 0 && chunk_count(&staging) < 20, "every kill missed the rerun");
    let o = wlppm(&["run", s(&changed), "--out", s(&dir), "--threads", "2", "--resume"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(!staging.exists(), "the staging directory is gone after the exchange");
    let now = everything(&dir);
    let tables = |m: &BTreeMap<PathBuf, Vec<u8>>| -> BTreeMap<PathBuf, Vec<u8>> {
        m.iter()
            .filter(|(p, _)| p.extension().is_some_and(|e| e == "parquet") || p.ends_with("summary.json"))
            .map(|(p, b)| (p.clone(), b.clone()))
            .collect()
    };
    assert_eq!(tables(&now), tables(&fresh), "a completed rerun differs from a fresh run");
    assert_eq!(now[Path::new("report.md")], fresh[Path::new("report.md")], "the report is the new run's");
    // A plain rerun of a finished study (the up arrow) also replaces it only at the end, with the
    // same bytes.
    let o = wlppm(&["run", s(&changed), "--out", s(&dir), "--threads", "2"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("stay in place until this run is complete"), "{}", stderr(&o));
    assert_eq!(tables(&everything(&dir)), tables(&fresh));
    // A shard would overwrite the finished study part by part: refused, nothing touched.
    let before = everything(&dir);
    let o = wlppm(&["run", s(&changed), "--out", s(&dir), "--shard", "0/2", "--no-report"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("finished results") && stderr(&o).contains("--resume"), "{}", stderr(&o));
    assert_eq!(everything(&dir), before);
}

/// Sends `signal` to a running child once its results directory (or staging directory) lists
/// at least two chunks.
fn signal_mid_run(child: &Child, dir: &Path, signal: i32) {
    let t0 = Instant::now();
    while chunk_count(dir) < 2 {
        assert!(t0.elapsed() < Duration::from_secs(120), "no progress");
        std::thread::sleep(Duration::from_millis(2));
    }
    // SAFETY: sending a signal to our own child process.
    assert_eq!(unsafe { libc::kill(child.id() as i32, signal) }, 0);
}

/// Ctrl-C and SIGTERM (real signals, issue 28): the run finishes the work in flight, exits with
/// 130 / 143 and prints the exact command that resumes it; running that command finishes the
/// study with the bytes of an uninterrupted run. The progress lines of a run without a terminal
/// say what is done.
#[test]
fn an_interrupted_run_says_how_to_resume_and_the_command_works() {
    let tmp = tempfile::tempdir().unwrap();
    let study = slow_study(tmp.path());
    let reference_dir = tmp.path().join("reference");
    let log = run_ok(&study, &reference_dir, &["--threads", "2"]);
    assert!(log.contains("smoke: starting 80 realizations") && log.contains("80/80 realizations (100 %)"), "{log}");
    let reference = results(&reference_dir);
    for (signal, code) in [(libc::SIGINT, 130), (libc::SIGTERM, 143)] {
        let dir = tmp.path().join(format!("sig{signal}"));
        let child = cmd(&["run", s(&study), "--out", s(&dir), "--threads", "1", "--no-report"])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        signal_mid_run(&child, &dir, signal);
        let o = child.wait_with_output().unwrap();
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(code), "{e}");
        let line = e.lines().find(|l| l.contains("Resume with: ")).unwrap_or_else(|| panic!("no resume line: {e}"));
        let command = line.split("Resume with: ").nth(1).unwrap();
        assert!(command.starts_with("wlppm run ") && command.ends_with(" --resume"), "{command}");
        assert!(e.contains("finishing the work in flight"), "{e}");
        assert!(chunk_count(&dir) < 20, "the run went on after the signal");
        // The printed command, as a user would paste it.
        let words: Vec<&str> = command.split(' ').skip(1).collect();
        let o = wlppm(&words);
        assert_eq!(o.status.code(), Some(0), "{command}: {}", stderr(&o));
        assert!(stderr(&o).contains(" reused)"), "{}", stderr(&o));
        assert_same_results(&reference, &results(&dir), &format!("resumed after signal {signal}"));
    }
}

/// `wlppm simulate` over an earlier instance replaces its files in one step (its old report
/// goes with it), and refuses a study's results directory or a folder of other files.
#[test]
fn simulate_replaces_an_earlier_instance_whole_and_refuses_other_directories() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("inst");
    let sim = |case: &str, out: &Path| wlppm(&["simulate", s(&smoke()), "--case", case, "--out", s(out), "-q"]);
    assert_eq!(sim("1", &out).status.code(), Some(0));
    let o = wlppm(&["report", s(&out), "-q"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(out.join("report.md").exists());
    let fresh = tmp.path().join("fresh");
    assert_eq!(sim("3", &fresh).status.code(), Some(0));
    assert_eq!(sim("3", &out).status.code(), Some(0));
    assert_eq!(everything(&out), everything(&fresh), "the earlier instance's files (and report) did not all go");
    assert!(!staging_of(&out).exists());
    let study_dir = tmp.path().join("study");
    run_ok(&smoke(), &study_dir, &[]);
    let mine = tmp.path().join("mine");
    std::fs::create_dir_all(&mine).unwrap();
    std::fs::write(mine.join("notes.txt"), "keep me").unwrap();
    for (dir, says) in [(&study_dir, "holds the results of a study run"), (&mine, "\"notes.txt\"")] {
        let before = everything(dir);
        let o = sim("3", dir);
        assert_eq!(o.status.code(), Some(2));
        assert!(stderr(&o).contains(says) && stderr(&o).contains("(fix: "), "{}", stderr(&o));
        assert_eq!(everything(dir), before);
    }
}

/// Every numeric option takes a negative number into its range check (no clap "use '-- -1'"
/// tip), and every message carries a fix.
#[test]
fn negative_numbers_reach_the_range_checks_with_a_fix() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    let study = smoke();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["run", s(&study), "--out", s(&out), "--threads", "-1"], "--threads"),
        (vec!["run", s(&study), "--out", s(&out), "--profile-replicates", "-1"], "--profile-replicates"),
        (vec!["plan", s(&study), "--estimate", "--threads", "-2"], "--threads"),
        (vec!["simulate", s(&study), "--out", s(&out), "--replicate", "-1"], "--replicate"),
        (vec!["simulate", s(&study), "--out", s(&out), "--threads", "-1"], "--threads"),
        (vec!["regress", s(&study), "--baseline", s(&out), "--alpha", "-0.1"], "--alpha"),
        (vec!["regress", s(&study), "--baseline", s(&out), "--seed", "-3"], "--seed"),
        (vec!["profile", "--iri", "2", "--length-m", "50", "--seed", "-1"], "--seed"),
        (vec!["iri", s(&study), "--channel", "-1"], "--channel"),
    ];
    for (args, flag) in cases {
        let o = wlppm(&args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains(flag) && e.contains("(fix: ") && !e.contains("-- -1"), "{args:?}: {e}");
        assert!(!out.exists(), "{args:?} wrote something");
    }
}

#[test]
fn refresh_tolerance_is_validated_and_kept_forces_give_the_same_bytes_on_any_thread_count_and_shards() {
    // numerics.refresh_tolerance keeps per-realization state only (simulation/refresh.rs): one
    // and two threads, and two shards merged, give the same bytes; a value out of range is
    // refused with exit code 2 naming the field, writing nothing.
    let tmp = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(smoke()).unwrap();
    let study = tmp.path().join("smoke_refresh.toml");
    let bad = tmp.path().join("smoke_bad.toml");
    std::fs::write(&study, format!("{base}\n[numerics]\nrefresh_tolerance = 1e-3\n")).unwrap();
    std::fs::write(&bad, format!("{base}\n[numerics]\nrefresh_tolerance = -1e-3\n")).unwrap();
    let out = tmp.path().join("bad");
    let o = wlppm(&["run", s(&bad), "--out", s(&out), "--no-report"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("numerics.refresh_tolerance") && e.contains("fix"), "{e}");
    assert!(!out.exists(), "a refused study writes nothing");
    let (one, two, sharded) = (tmp.path().join("one"), tmp.path().join("two"), tmp.path().join("sharded"));
    run_ok(&study, &one, &["--threads", "1"]);
    run_ok(&study, &two, &["--threads", "2"]);
    run_ok(&study, &sharded, &["--threads", "2", "--shard", "0/2"]);
    run_ok(&study, &sharded, &["--threads", "1", "--shard", "1/2"]);
    let o = wlppm(&["merge", s(&sharded), "--no-report"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let reference = results(&one);
    assert_same_results(&reference, &results(&two), "2 threads");
    assert_same_results(&reference, &results(&sharded), "2 shards merged");
    // The tolerance is used: the outputs differ from the exact mode's.
    let exact = tmp.path().join("exact");
    run_ok(&smoke(), &exact, &["--threads", "2"]);
    assert!(results(&exact)["summary.json"] != reference["summary.json"], "forces kept at 1e-3");
}
