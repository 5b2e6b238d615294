//! History-matching studies from the command line: `wlppm run`, `plan` and `plan --estimate`
//! of a study file with `[history_matching]` (the waves: `wlppm::matching::study`).

use std::path::Path;
use std::time::Instant;

use super::progress::Progress;
use super::sensitivity::SensitivityDestination;
use super::study::{study_copy_name, threads_from, RunArgs};
use super::{Verbosity, EXIT_ERROR, EXIT_OK};
use wlppm::matching::study::{self as hm, MatchingStudy};

fn load(path: &Path) -> anyhow::Result<Option<(MatchingStudy, Vec<u8>)>> {
    super::study::load_kind(path, hm::is_matching, hm::load)
}

/// `wlppm plan --estimate`: the base point's calibration scaled to every wave's points.
pub fn estimate_if_matching(path: &Path, threads: Option<usize>) -> anyhow::Result<Option<i32>> {
    let Some((m, _)) = load(path)? else { return Ok(None) };
    let threads = threads_from(threads).unwrap_or_else(rayon::current_num_threads).max(1);
    let base = &m.wave1.plans[0];
    println!("calibration of history-matching study {} at wave 1's point 0 (one core):", m.wave1.name);
    let c = super::study::calibrate(base)?;
    let points: usize = 1 + m.spec.waves.iter().sum::<usize>();
    let core_s = c.core_s(base.replicates) * points as f64;
    println!(
        "estimate: the defaults + waves {:?} = {points} points × {} realizations ≈ {:.3} core-hours; wall ≈ {} on \
         {threads} thread(s), plus one influence-table build per wave and structure (≈ {:.1} s each). Points differ \
         in cost: an order of magnitude, not a promise",
        m.spec.waves,
        wlppm::study::plan::realization_count(base),
        core_s / 3600.0,
        super::study::human_duration(core_s / threads as f64),
        c.tables_s
    );
    Ok(Some(EXIT_OK))
}

/// `wlppm plan`: wave 1's points, and each later wave's once its predecessors have finished in
/// the study's output directory.
pub fn plan_if_matching(path: &Path, json: bool) -> anyhow::Result<Option<i32>> {
    let Some((m, _)) = load(path)? else { return Ok(None) };
    let out = m.wave1.output_dir.clone();
    let waves = hm::known_waves(&m, &out)?;
    if !json {
        println!(
            "history-matching study {} ({} targets, rule {} at {}, waves {:?}, seed {}): results in {}",
            m.wave1.name,
            m.targets.len(),
            m.spec.rule,
            m.spec.cutoff,
            m.spec.waves,
            m.wave1.design_seed,
            out.display()
        );
        println!(
            "defaults: the base study as written, {} realizations",
            wlppm::study::plan::realization_count(&m.defaults)
        );
    }
    for (w, s) in waves.iter().enumerate() {
        if json {
            for p in 0..s.points() {
                println!("{}", serde_json::json!({"wave": w + 1, "point": p, "values": s.values_json(p)}));
            }
            continue;
        }
        println!("\nwave {}: {} points, {} realizations", w + 1, s.points(), s.realizations());
        let names: Vec<&str> = s.factors.iter().map(|f| f.name.as_str()).collect();
        println!("{:>6}  {}", "point", names.join("  "));
        for (p, vals) in s.values.iter().enumerate() {
            let v: Vec<String> = vals.iter().map(wlppm::sensitivity::factors::text).collect();
            println!("{p:>6}  {}", v.join("  "));
        }
    }
    if !json && waves.len() < m.spec.waves.len() {
        println!(
            "\nwave {}'s points depend on wave {}'s results (not finished in {}); `wlppm run` picks them",
            waves.len() + 1,
            waves.len(),
            out.display()
        );
    }
    Ok(Some(EXIT_OK))
}

/// `wlppm run` of a history-matching study.
pub fn run_if_matching(args: &RunArgs, v: Verbosity) -> anyhow::Result<Option<i32>> {
    let Some((m, bytes)) = load(&args.study)? else { return Ok(None) };
    if args.shard.is_some() {
        return Err(wlppm::Error::input(
            "command line",
            "--shard",
            "a history-matching study cannot be sharded (each wave's points depend on the previous wave's results)",
            Some("run it whole; `--threads` uses every core"),
        )
        .into());
    }
    let interrupt = super::interrupt::Interrupt::install();
    let out = args.out.clone().unwrap_or_else(|| m.wave1.output_dir.clone());
    let threads = threads_from(args.threads);
    let dest = SensitivityDestination::open(&out, args.resume, None)?;
    let dir = dest.write_dir().to_path_buf();
    if dest.staging.is_some() && v != Verbosity::Quiet {
        eprintln!(
            "{} holds earlier results; they stay in place until this run is complete, then are replaced in one step",
            out.display()
        );
    }
    // Wave sizes are known; the progress counts the defaults and every wave at full size.
    let per_point = wlppm::study::plan::realization_count(&m.wave1.plans[0]);
    let total = per_point * (1 + m.spec.waves.iter().sum::<usize>()) as u64;
    let bar = Progress::new(&m.wave1.name, total, v);
    let t0 = Instant::now();
    wlppm::store::write_atomic(&dir.join(study_copy_name(&args.study)), &bytes)?;
    let finished = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let announcer = (v != Verbosity::Quiet).then(|| interrupt.announce(&m.wave1.name, finished.clone()));
    let report =
        hm::run(&m, &dir, threads, args.resume, Some(interrupt.any.clone()), &|n, reused| bar.on_group(n, reused));
    finished.store(true, std::sync::atomic::Ordering::SeqCst);
    if let Some(a) = announcer {
        let _ = a.join();
    }
    let report = report?;
    bar.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    if report.interrupted {
        let kept = if dest.staging.is_some() {
            format!("; the earlier results in {} are untouched", out.display())
        } else {
            String::new()
        };
        eprintln!(
            "{}: {} after {wall:.1} s; the finished realizations are kept{kept}. Resume with: {}",
            m.wave1.name,
            interrupt.name(),
            super::study::resume_command(args, &out)
        );
        return Ok(Some(interrupt.exit_code()));
    }
    let failed: Vec<&(String, String)> =
        report.waves.iter().flat_map(|w| w.runs.iter()).flat_map(|r| r.failed.iter()).collect();
    if v != Verbosity::Quiet {
        eprintln!(
            "{}: defaults + {} waves, {} realizations in {wall:.1} s; results in {} (report.md, history_matching.json, implausibility.parquet)",
            m.wave1.name,
            report.waves.len(),
            report.realizations,
            out.display()
        );
    }
    for (id, msg) in &failed {
        eprintln!("error: realization {id} failed: {msg}");
    }
    dest.commit()?;
    Ok(Some(if failed.is_empty() { EXIT_OK } else { EXIT_ERROR }))
}
