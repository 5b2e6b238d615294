//! `wlppm plan`, `wlppm run`, `wlppm merge` — the study engine's front end (docs/model.md §4–5).

use std::path::{Path, PathBuf};
use std::time::Instant;

use super::progress::Progress;
use super::{Verbosity, EXIT_ERROR, EXIT_OK};
use anyhow::Context as _;
use wlppm::store::Shard;
use wlppm::study::destination::Destination;
use wlppm::study::influences::StudyInfluences;
use wlppm::study::run::{self as runner, RunOptions};
use wlppm::study::{plan, spec};

/// A copy of the study file kept in every results directory (`study.toml`, or `study.json` for a
/// JSON study), so `merge` and `report` know the study without being told.
pub fn study_copy_name(study: &Path) -> &'static str {
    if study.extension().is_some_and(|e| e.eq_ignore_ascii_case("json")) {
        "study.json"
    } else {
        "study.toml"
    }
}

/// Arguments of `wlppm plan`.
#[derive(Debug, clap::Args)]
#[command(
    allow_negative_numbers = true,
    about = "Print a study's realizations (keys and seeds) without running them",
    after_help = "Examples:\n  wlppm plan studies/minor_road.toml\n  wlppm plan studies/minor_road.toml --json | head"
)]
pub struct PlanArgs {
    /// Study file (TOML, or JSON by extension); not needed with --factors.
    #[arg(required_unless_present = "factors")]
    pub study: Option<PathBuf>,
    /// List every study-file path a sensitivity factor can set, with its unit and default.
    #[arg(long)]
    pub factors: bool,
    /// One JSON object per realization (JSON lines) instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Instead of listing the realizations, time a short calibration run (the influence tables
    /// and replicate 0 of every subgrade law and fleet, each case on its own, on one core) and
    /// print the expected core-hours and wall time of the whole study; nothing is written.
    #[arg(long, conflicts_with = "json")]
    pub estimate: bool,
    /// Worker threads the wall-time estimate assumes (default: as `wlppm run` would use).
    #[arg(long, requires = "estimate", value_parser = super::numbers::threads)]
    pub threads: Option<usize>,
}

/// Arguments of `wlppm run`.
#[derive(Debug, clap::Args)]
#[command(
    allow_negative_numbers = true,
    about = "Run a study: every realization in parallel, results streamed to Parquet, then aggregated",
    after_help = "Examples:\n  wlppm run studies/minor_road.toml                       # → results/minor_road/\n  \
                  wlppm run studies/smoke.toml --out /tmp/smoke --threads 2\n  \
                  wlppm run studies/minor_road.toml --resume              # continue after a crash\n  \
                  wlppm run studies/minor_road.toml --shard 3/8           # shard 3 of 8, then `wlppm merge DIR`\n  \
                  sbatch --array=0-7 ... wlppm run STUDY --shard 8        # index from SLURM_ARRAY_TASK_ID\n\n\
                  The study file and the flags are checked before anything is written. Results are \
                  written atomically chunk by chunk (a chunk: a block of replicates of one subgrade \
                  law and fleet, every case of them); after a crash or kill, rerun the same command \
                  with --resume: intact finished chunks are kept, the rest (and chunks with failed \
                  realizations) recomputed, with the same bytes as an uninterrupted run.\n\n\
                  A directory that already holds results is never emptied first: the new run is \
                  written into a staging directory beside it (.NAME.wlppm-staging) and replaces the \
                  old results in one step once it is complete, report and figures included; until \
                  then, and if the run is killed or interrupted, the old results stay whole. Ctrl-C \
                  or SIGTERM finish the chunks in flight and print the command that resumes the run \
                  (a second signal stops at once).\n\n\
                  Exit codes: 0 all realizations finished; 2 bad input, a runtime error, or some \
                  realizations failed (they are listed and recorded with status \"error\"); 130 \
                  interrupted by Ctrl-C, 143 by SIGTERM (resumable)."
)]
pub struct RunArgs {
    /// Study file (TOML, or JSON by extension).
    pub study: PathBuf,
    /// Results directory (default: the study's output.dir, else results/<study name>). Earlier
    /// results of the same study there are replaced once the new run is complete (without
    /// --resume); results of another study are refused.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: SLURM_CPUS_PER_TASK inside a Slurm job, else all cores).
    #[arg(long, value_parser = super::numbers::threads)]
    pub threads: Option<usize>,
    /// Run one shard: `i/n` (0-based i), or `n` alone to take i from SLURM_ARRAY_TASK_ID or
    /// JOB_COMPLETION_INDEX (Kubernetes Indexed Jobs).
    #[arg(long, value_name = "i/n")]
    pub shard: Option<String>,
    /// Continue an interrupted run: finished, intact chunks are kept, the rest recomputed.
    #[arg(long)]
    pub resume: bool,
    /// Replicates (from 0) whose whole profiles are kept when the study lists snapshot passes.
    #[arg(long, default_value_t = 1, value_parser = super::numbers::profile_replicates)]
    pub profile_replicates: u32,
    /// Do not draw figures and report.md after a complete run.
    #[arg(long)]
    pub no_report: bool,
}

/// Arguments of `wlppm merge`.
#[derive(Debug, clap::Args)]
#[command(
    about = "Aggregate the shards of a sharded run into the same tables and summary as a whole run",
    after_help = "Example:\n  wlppm merge results/minor_road     # after every `wlppm run … --shard i/n --out results/minor_road`"
)]
pub struct MergeArgs {
    /// The shared results directory of the shards.
    pub dir: PathBuf,
    /// The study file (default: the copy `wlppm run` left in DIR, with its relative file paths
    /// resolved where the study file was, as the manifests record; pass the study here when
    /// that folder is gone or has moved).
    #[arg(long)]
    pub study: Option<PathBuf>,
    /// Do not draw figures and report.md after merging.
    #[arg(long)]
    pub no_report: bool,
}

/// Reads and validates a study file. Several problems are printed one per line (each names the
/// file, the field, the problem and the fix) and summarised in the returned error.
fn load_study(path: &Path) -> anyhow::Result<(spec::StudyPlan, Vec<u8>)> {
    let bytes = spec::read_study_file(path)?;
    study_from_bytes(bytes, path)
}

/// Parses and validates study-file bytes; `path` names them in errors and is the base of their
/// relative file paths.
fn study_from_bytes(bytes: Vec<u8>, path: &Path) -> anyhow::Result<(spec::StudyPlan, Vec<u8>)> {
    match spec::from_bytes(&bytes, path) {
        Ok(plan) => Ok((plan, bytes)),
        Err(e) => Err(input_problems(e, path)),
    }
}

/// A study file of one kind (`is` says whether the text is one), read and loaded with `load`;
/// `None` when the file is of another kind (or not UTF-8: the ordinary loader reports that).
pub(super) fn load_kind<T>(
    path: &Path,
    is: impl Fn(&str, &Path) -> bool,
    load: impl Fn(&str, &Path) -> wlppm::Result<T>,
) -> anyhow::Result<Option<(T, Vec<u8>)>> {
    let bytes = spec::read_study_file(path)?;
    let Ok(text) = std::str::from_utf8(&bytes) else { return Ok(None) };
    if !is(text, path) {
        return Ok(None);
    }
    match load(text, path) {
        Ok(s) => Ok(Some((s, bytes))),
        Err(e) => Err(input_problems(e, path)),
    }
}

/// A loader's error for the CLI: a study file's several problems are listed on stderr, one a
/// line, and summed up in the error; any other error passes through.
pub(super) fn input_problems(e: wlppm::Error, path: &Path) -> anyhow::Error {
    match e {
        wlppm::Error::Inputs(problems) => {
            for e in &problems {
                eprintln!("error: {}", e.to_string().replace('\n', " "));
            }
            anyhow::anyhow!("{} problems in {} (listed above); nothing was written", problems.len(), path.display())
        }
        e => e.into(),
    }
}

/// Worker threads: `--threads`, else the CPUs Slurm gave the task (`SLURM_CPUS_PER_TASK`).
pub(super) fn threads_from(arg: Option<usize>) -> Option<usize> {
    arg.or_else(|| {
        std::env::var("SLURM_CPUS_PER_TASK").ok().and_then(|v| v.trim().parse::<usize>().ok()).filter(|&n| n >= 1)
    })
}

/// `wlppm plan --estimate`: times the influence tables and one replicate of every (law, fleet),
/// case by case, and scales the per-replicate cost to the study's replicates (a deterministic
/// case is run once per run, so it counts once). Replicates differ
/// (a realization that reaches the model-validity stop early is cheaper), so the figure is an
/// estimate of the order of ±20 %, not a promise; the calibration itself is printed.
fn estimate(p: &wlppm::study::spec::StudyPlan, threads: Option<usize>) -> anyhow::Result<i32> {
    let threads = threads_from(threads).unwrap_or_else(rayon::current_num_threads).max(1);
    println!("calibration of study {} (one core):", p.name);
    let c = calibrate(p)?;
    let total_core_s = c.core_s(p.replicates);
    let realizations = plan::realization_count(p);
    println!(
        "estimate: {realizations} realizations ≈ {:.3} core-hours = {:.0} core-seconds ({:.1} ms per realization \
         on average); wall ≈ {} on {threads} thread(s) plus the tables",
        total_core_s / 3600.0,
        total_core_s,
        1e3 * total_core_s / realizations.max(1) as f64,
        human_duration(total_core_s / threads as f64)
    );
    let shares: Vec<String> = p
        .cases
        .iter()
        .enumerate()
        .map(|(k, case)| {
            let once = if c.once[k] { " (run once)" } else { "" };
            format!(
                "case {} {:.0} %{once}",
                case.name,
                100.0 * c.case_core_s(k, p.replicates) / total_core_s.max(1e-12)
            )
        })
        .collect();
    let inputs = 100.0 * c.inputs_s * f64::from(p.replicates) / total_core_s.max(1e-12);
    println!("  cost by case: {}; the replicates' random inputs {inputs:.0} %", shares.join(", "));
    Ok(EXIT_OK)
}

/// What a calibration run measured (seconds on one core).
pub(super) struct Calibration {
    /// Building the study's influence tables.
    pub tables_s: f64,
    /// One replicate's random inputs.
    pub inputs_s: f64,
    /// Each case of one replicate, every law and fleet (study case order).
    pub per_case_s: Vec<f64>,
    /// Per case: deterministic, so run once per run whatever the replicates
    /// (`wlppm::study::run::SharedOutcomes`).
    pub once: Vec<bool>,
}

impl Calibration {
    /// Core-seconds of case `k` in a run of `replicates` replicates.
    pub fn case_core_s(&self, k: usize, replicates: u32) -> f64 {
        self.per_case_s[k] * if self.once[k] { 1.0 } else { f64::from(replicates) }
    }

    /// Core-seconds of a run of `replicates` replicates (the tables excepted).
    pub fn core_s(&self, replicates: u32) -> f64 {
        self.inputs_s * f64::from(replicates)
            + (0..self.per_case_s.len()).map(|k| self.case_core_s(k, replicates)).sum::<f64>()
    }
}

/// Times the influence tables and replicate 0 of every (law, fleet), case by case, printing
/// each figure.
pub(super) fn calibrate(p: &wlppm::study::spec::StudyPlan) -> anyhow::Result<Calibration> {
    let t0 = Instant::now();
    let influences = StudyInfluences::for_plan(p).context("building the influence tables")?;
    let tables_s = t0.elapsed().as_secs_f64();
    println!("  influence tables: {tables_s:.2} s (built once per run, or per shard)");
    // Replicate 0's road and thickness field, made once for all its laws and fleets (as a run
    // does; the seeds depend on the replicate only).
    let t = Instant::now();
    let (surface_seed, thickness_seed) = plan::replicate_seeds(p.seed, 0);
    let inputs = plan::InputSynthesis::new(p)
        .and_then(|s| s.replicate_inputs(p, surface_seed, thickness_seed))
        .map_err(|e| e.to_string());
    let inputs_s = t.elapsed().as_secs_f64();
    let mut per_case = vec![0.0f64; p.cases.len()];
    for law in 0..p.laws.len() {
        for fleet in 0..p.fleets.len() {
            let g = (law * p.fleets.len() + fleet) as u64 * u64::from(p.replicates);
            let group = plan::group(p, g);
            let mut line = format!("  replicate 0, L2 = {}, fleet {}:", p.laws[law].l2, p.fleets[fleet].0);
            if law == 0 && fleet == 0 {
                line.push_str(&format!(" inputs {inputs_s:.3} s,"));
            }
            for (c, r) in group.realizations.iter().enumerate() {
                let one = plan::Group { realizations: vec![r.clone()], ..group.clone() };
                let t = Instant::now();
                let out = runner::run_group_with(p, &one, &influences, &runner::SharedOutcomes::default(), 0, &inputs);
                let secs = t.elapsed().as_secs_f64();
                if let Some((id, msg)) = out.failed.first() {
                    anyhow::bail!("the calibration realization {id} failed: {msg}");
                }
                per_case[c] += secs;
                line.push_str(&format!("{} case {} {:.3} s", if c == 0 { "" } else { "," }, r.key.case, secs));
            }
            println!("{line}");
        }
    }
    let once = p.cases.iter().map(|c| c.is_deterministic()).collect();
    Ok(Calibration { tables_s, inputs_s, per_case_s: per_case, once })
}

/// `93 s`, `12.5 min`, `3.2 h`.
pub(super) fn human_duration(s: f64) -> String {
    if s < 120.0 {
        format!("{s:.0} s")
    } else if s < 7200.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

/// Runs `wlppm plan`.
pub fn plan(args: PlanArgs, v: Verbosity) -> anyhow::Result<i32> {
    if args.factors {
        return super::sensitivity::list_factors();
    }
    let study = args.study.clone().expect("clap requires the study without --factors");
    if args.estimate {
        if let Some(code) = super::matching::estimate_if_matching(&study, args.threads)? {
            return Ok(code);
        }
        if let Some(code) = super::sensitivity::estimate_if_sensitivity(&study, args.threads)? {
            return Ok(code);
        }
    }
    if let Some(code) = super::matching::plan_if_matching(&study, args.json)? {
        return Ok(code);
    }
    if let Some(code) = super::sensitivity::plan_if_sensitivity(&study, args.json, v)? {
        return Ok(code);
    }
    let (p, _) = load_study(&study)?;
    if args.estimate {
        return estimate(&p, args.threads);
    }
    if args.json {
        for r in plan::realizations(&p) {
            println!(
                "{}",
                serde_json::json!({
                    "index": r.index, "id": r.key.id(), "case": r.key.case, "l2": r.key.l2, "l1_mm": r.key.l1_mm,
                    "fleet": r.key.fleet, "replicate": r.key.replicate,
                    "surface_seed": r.surface_seed, "thickness_seed": r.thickness_seed,
                })
            );
        }
        return Ok(EXIT_OK);
    }
    println!(
        "study {} (seed {}): {} realizations = {} subgrade laws × {} fleets × {} replicates × {} cases, in {} chunks \
         of {} replicate(s)",
        p.name,
        p.seed,
        plan::realization_count(&p),
        p.laws.len(),
        p.fleets.len(),
        p.replicates,
        p.cases.len(),
        plan::chunk_count(&p),
        plan::chunk_replicates(&p)
    );
    print_axle_loads(&p)?;
    println!("{:>8}  {:<48}  {:>20}  {:>20}", "index", "key", "surface_seed", "thickness_seed");
    for r in plan::realizations(&p) {
        println!("{:>8}  {:<48}  {:>20}  {:>20}", r.index, r.key.id(), r.surface_seed, r.thickness_seed);
    }
    Ok(EXIT_OK)
}

/// The static axle loads of every articulated vehicle of the plan's fleets (per side, as the
/// model; a pass of such a vehicle is one vehicle pass of all its axles).
fn print_axle_loads(p: &spec::StudyPlan) -> anyhow::Result<()> {
    for (name, fleet) in &p.fleets {
        for a in &fleet.articulated {
            let asm = a.model.assemble()?;
            let loads: Vec<String> =
                asm.axles.iter().map(|x| format!("{} {:.1}", x.name, x.static_load_n / 1e3)).collect();
            let sum: f64 = asm.axles.iter().map(|x| x.static_load_n).sum();
            // Leaf friction makes the vehicle nonlinear: integrated by RK4, several times slower.
            let friction = if asm.friction.is_empty() {
                String::new()
            } else {
                format!(
                    "; leaf friction on {} axles (RK4 integration)",
                    asm.friction.iter().map(|e| e.axles.len()).sum::<usize>()
                )
            };
            println!(
                "fleet {name}, vehicle {} ({:.1} m/s, share {}): static axle loads per side (kN) {}; sum {:.1} kN = weight {:.1} kN{friction}",
                a.name,
                a.speed_m_per_s,
                a.share,
                loads.join(", "),
                sum / 1e3,
                asm.weight_n / 1e3
            );
        }
    }
    Ok(())
}

/// Parses `--shard`: `i/n`, or `n` with the index from the scheduler's environment.
pub fn parse_shard(s: &str) -> anyhow::Result<Shard> {
    let bad = |why: String| -> anyhow::Error {
        wlppm::Error::input(
            "command line",
            "--shard",
            why,
            Some("use --shard i/n (0 ≤ i < n), or --shard n inside a Slurm job array numbered 0…n−1 (sbatch --array=0-<n−1>) or a Kubernetes Indexed Job with completions = n"),
        )
        .into()
    };
    let (index, count) = match s.split_once('/') {
        Some((i, n)) => (
            i.trim().parse::<u32>().map_err(|_| bad(format!("bad shard index {i:?}")))?,
            n.trim().parse::<u32>().map_err(|_| bad(format!("bad shard count {n:?}")))?,
        ),
        None => {
            let n = s.trim().parse::<u32>().map_err(|_| bad(format!("{s:?} is neither i/n nor a count")))?;
            let env = ["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX"]
                .iter()
                .find_map(|k| std::env::var(k).ok().map(|v| (k, v)));
            match env {
                Some((k, v)) => (v.trim().parse::<u32>().map_err(|_| bad(format!("{k}={v:?} is not an index")))?, n),
                None => {
                    return Err(bad(format!("--shard {n} needs SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX to be set")))
                }
            }
        }
    };
    if count == 0 || index >= count {
        return Err(bad(format!("shard {index}/{count} does not exist")));
    }
    Ok(Shard { index, count })
}

/// Says on stderr, before anything is written, when a run without --resume is about to replace
/// results of the same study name that came from a different study file (the study check lets it
/// through: same name, so the same study, but the bytes differ).
fn warn_if_other_study_file(p: &spec::StudyPlan, bytes: &[u8], out: &Path, resume: bool, v: Verbosity) {
    if resume || v == Verbosity::Quiet || !out.is_dir() {
        return;
    }
    let fresh = wlppm::store::Manifest::new(&p.name, p.seed, bytes, plan::realization_count(p), None).study_hash;
    let Ok(found) = wlppm::store::Manifest::find(out) else { return };
    let other = found
        .iter()
        .filter_map(|m| wlppm::store::Manifest::load(m).ok())
        .find(|m| m.study == p.name && m.study_hash != fresh);
    if let Some(m) = other {
        let from = m.study_file.as_deref().map(|f| format!(" (from {f})")).unwrap_or_default();
        eprintln!(
            "warning: {} holds results of study {:?} made with a different study file{from} (hash {}, this file {fresh}); they are being replaced",
            out.display(),
            p.name,
            m.study_hash
        );
    }
}

/// Runs `wlppm run`. Everything is checked (study file, flags, the output directory) before the
/// first byte is written. A directory that already holds results is replaced only once the new
/// run is complete (`wlppm::study::destination`); Ctrl-C or SIGTERM finish the work in flight,
/// leave a resumable directory and print the command that resumes it.
pub fn run(args: RunArgs, v: Verbosity) -> anyhow::Result<i32> {
    let interrupt = super::interrupt::Interrupt::install();
    if let Some(code) = super::matching::run_if_matching(&args, v)? {
        return Ok(code);
    }
    if let Some(code) = super::sensitivity::run_if_sensitivity(&args, v)? {
        return Ok(code);
    }
    let (p, bytes) = load_study(&args.study)?;
    let shard = args.shard.as_deref().map(parse_shard).transpose()?;
    let out = args.out.clone().unwrap_or_else(|| p.output_dir.clone());
    let opts = RunOptions {
        out_dir: out.clone(),
        threads: threads_from(args.threads),
        shard,
        resume: args.resume,
        profile_replicates: args.profile_replicates,
        cancel: Some(interrupt.any.clone()),
    };
    Destination::check(&p, &bytes, &opts)?;
    warn_if_other_study_file(&p, &bytes, &out, args.resume, v);

    let t0 = Instant::now();
    let influences = runner::with_threads(opts.threads, || StudyInfluences::for_plan(&p))?
        .context("building the influence tables")?;
    if v == Verbosity::Verbose {
        eprintln!("influence tables built in {:.2} s", t0.elapsed().as_secs_f64());
    }
    if interrupt.fired() {
        eprintln!("{}: {} before the run started; nothing was written", p.name, interrupt.name());
        return Ok(interrupt.exit_code());
    }
    // Creates the directory (or, over existing results, a staging directory beside it) and
    // locks it against a second process (the same shard twice, a whole run over shards, a
    // merge); checks it again under the lock.
    let dest = Destination::open(&p, &bytes, &opts)?;
    let wopts = dest.run_options(&opts);
    if dest.is_staged() && v != Verbosity::Quiet {
        eprintln!(
            "{} holds earlier results; they stay in place until this run is complete, then are replaced in one step",
            out.display()
        );
    }
    wlppm::store::write_atomic(&dest.write_dir().join(study_copy_name(&args.study)), &bytes)?;
    let total = runner::shard_realizations(&p, shard);
    let progress = Progress::new(&p.name, total, v);
    let t1 = Instant::now();
    let finished = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let announcer = (v != Verbosity::Quiet).then(|| interrupt.announce(&p.name, finished.clone()));
    let report =
        runner::run_study(&p, &bytes, &influences, &wopts, dest.lock(), &|n, reused| progress.on_group(n, reused));
    finished.store(true, std::sync::atomic::Ordering::SeqCst);
    if let Some(a) = announcer {
        let _ = a.join();
    }
    let report = report?;
    progress.finish_and_clear();
    let secs = t1.elapsed().as_secs_f64();
    let computed = report.realizations_run;
    if report.interrupted {
        let done = report.realizations_run + report.realizations_skipped;
        let kept = if dest.is_staged() {
            format!("; the earlier results in {} are untouched", out.display())
        } else {
            String::new()
        };
        eprintln!(
            "{}: {} after {done} of {} realizations ({:.1} s); the finished ones are kept{kept}. Resume with: {}",
            p.name,
            interrupt.name(),
            report.realizations,
            secs,
            resume_command(&args, &out)
        );
        return Ok(interrupt.exit_code());
    }
    if v != Verbosity::Quiet {
        eprintln!(
            "{}: {} realizations ({} computed, {} reused) in {:.1} s — {:.1} realizations/s; results in {}",
            p.name,
            report.realizations,
            computed,
            report.realizations_skipped,
            secs,
            computed as f64 / secs.max(1e-9),
            out.display()
        );
    }
    for (id, msg) in &report.failed {
        eprintln!("error: realization {id} failed: {msg}");
    }
    if !report.failed.is_empty() {
        eprintln!(
            "error: {} of {} realizations failed; they are recorded with status \"error\" in {}; \
             the others finished (exit code 2)",
            report.failed.len(),
            report.realizations,
            out.join("realizations").display()
        );
    }
    if report.aggregated && !args.no_report {
        super::report::render_into(dest.write_dir(), &out, v)?;
    }
    if report.aggregated {
        wlppm::matching::targets::write_point(&p, dest.write_dir())?;
    }
    dest.commit()?;
    if shard.is_some() && v != Verbosity::Quiet {
        eprintln!("shard done; when every shard has finished, run `wlppm merge {}`", out.display());
    }
    Ok(if report.failed.is_empty() { EXIT_OK } else { EXIT_ERROR })
}

/// The command that resumes an interrupted run: this one, with `--out` spelled out and
/// `--resume` added (the flags that change what is computed are kept).
pub(super) fn resume_command(args: &RunArgs, out: &Path) -> String {
    let quote = |s: String| {
        if !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || "/._-+=:,@".contains(c)) {
            s
        } else {
            format!("'{}'", s.replace('\'', "'\\''"))
        }
    };
    let mut cmd =
        format!("wlppm run {} --out {}", quote(args.study.display().to_string()), quote(out.display().to_string()));
    if let Some(s) = &args.shard {
        cmd.push_str(&format!(" --shard {}", quote(s.clone())));
    }
    if let Some(t) = args.threads {
        cmd.push_str(&format!(" --threads {t}"));
    }
    if args.profile_replicates != 1 {
        cmd.push_str(&format!(" --profile-replicates {}", args.profile_replicates));
    }
    if args.no_report {
        cmd.push_str(" --no-report");
    }
    cmd.push_str(" --resume");
    cmd
}

/// Loads the study of a results directory: `explicit` if given, else the copy `run` left there.
pub fn study_of(dir: &Path, explicit: Option<&Path>) -> anyhow::Result<(spec::StudyPlan, Vec<u8>)> {
    let path = match explicit {
        Some(p) => p.to_path_buf(),
        None => ["study.toml", "study.json"]
            .iter()
            .map(|n| dir.join(n))
            .find(|p| p.exists())
            .unwrap_or_else(|| dir.join("study.toml")),
    };
    if !path.exists() {
        return Err(wlppm::Error::input(
            path.display().to_string(),
            "(file)",
            "cannot read the study copy: it does not exist",
            Some("point at a directory written by `wlppm run`, or pass the study file with --study"),
        )
        .into());
    }
    if explicit.is_some() {
        return load_study(&path);
    }
    // The copy holds the very bytes that were run; its relative file paths (measured profiles
    // and thickness) are relative to where the study file was, which the manifests record.
    let bytes = std::fs::read(&path).map_err(|e| wlppm::Error::io(&path, e))?;
    let recorded = wlppm::store::Manifest::find(dir)?
        .iter()
        .filter_map(|m| wlppm::store::Manifest::load(m).ok()?.study_file)
        .map(PathBuf::from)
        .find(|p| p.parent().is_some_and(Path::is_dir));
    study_from_bytes(bytes, recorded.as_deref().unwrap_or(&path))
}

/// Runs `wlppm merge`.
pub fn merge(args: MergeArgs, v: Verbosity) -> anyhow::Result<i32> {
    if let Some(code) = super::sensitivity::merge_if_sensitivity(&args, v)? {
        return Ok(code);
    }
    let (p, bytes) = study_of(&args.dir, args.study.as_deref())?;
    let summary = runner::merge(&p, &bytes, &args.dir)?;
    let failed: u32 = summary.groups.iter().map(|g| g.failed_realizations).sum();
    if v != Verbosity::Quiet {
        eprintln!("merged {} realizations of {} into {}", summary.realizations, p.name, args.dir.display());
    }
    if failed > 0 {
        eprintln!(
            "error: {failed} of {} realizations failed (status \"error\" in {}); rerun their shards with --resume to retry them",
            summary.realizations,
            args.dir.join("realizations").display()
        );
    }
    if !args.no_report {
        super::report::render(&args.dir, v)?;
    }
    wlppm::matching::targets::write_point(&p, &args.dir)?;
    Ok(if failed == 0 { EXIT_OK } else { EXIT_ERROR })
}
