//! `wlppm simulate STUDY --out DIR` — one WLPPM instance of a study (docs/model.md §5).

use std::path::PathBuf;

use anyhow::Context as _;

use super::{Verbosity, EXIT_OK};
use wlppm::simulation::run_instance;
use wlppm::store::{self, HistoryRow, TableMeta};
use wlppm::study::influences::StudyInfluences;
use wlppm::study::{plan, run as runner, spec};

/// Arguments of `wlppm simulate`.
#[derive(Debug, clap::Args)]
#[command(
    // A negative --l2 reaches the "not in the study" message instead of clap's "unexpected argument".
    allow_negative_numbers = true,
    about = "Run one WLPPM instance of a study and write its summary, history and profiles",
    after_help = "Examples:\n  wlppm simulate studies/simplified_case.toml --case 0 --l2 4 --out results/case0\n  \
                  wlppm simulate studies/minor_road.toml --case 3 --l2 3.5 --replicate 7 --out results/mr-3-7\n\n\
                  Writes DIR/summary.json, DIR/histories.parquet (one row per increment), \
                  DIR/profiles.parquet (whole profiles at the study's output.snapshot_passes) and \
                  DIR/thickness.parquet (sub-section thickness levels)."
)]
pub struct Args {
    /// Study file (TOML, or JSON by extension).
    pub study: PathBuf,
    /// Case name (default: the study's first case).
    #[arg(long)]
    pub case: Option<String>,
    /// Subgrade rut exponent L2 of Eq 15 (default: the study's first law).
    #[arg(long, value_parser = super::numbers::finite)]
    pub l2: Option<f64>,
    /// Fleet name (default: the study's first fleet).
    #[arg(long)]
    pub fleet: Option<String>,
    /// Replicate number.
    #[arg(long, default_value_t = 0, value_parser = super::numbers::replicate)]
    pub replicate: u32,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Threads for the influence tables, the only parallel part (default: SLURM_CPUS_PER_TASK
    /// inside a Slurm job, else all cores).
    #[arg(long, value_parser = super::numbers::threads)]
    pub threads: Option<usize>,
}

/// Runs the subcommand.
pub fn run(args: Args, v: Verbosity) -> anyhow::Result<i32> {
    // The bytes are kept for the study copy written beside the outputs: the very file that ran.
    let study_bytes = spec::read_study_file(&args.study)?;
    let plan = spec::from_bytes(&study_bytes, &args.study)?;
    let src = args.study.display().to_string();
    let pick = |what: &str, ok: bool, options: String| -> anyhow::Result<()> {
        if ok {
            Ok(())
        } else {
            Err(wlppm::Error::input(
                "command line",
                format!("--{what}"),
                format!("not in {src}"),
                Some(&format!("choose one of {options}")),
            )
            .into())
        }
    };
    let case = match &args.case {
        Some(c) => plan.cases.iter().position(|x| &x.name == c),
        None => Some(0),
    };
    pick("case", case.is_some(), format!("{:?}", plan.cases.iter().map(|c| &c.name).collect::<Vec<_>>()))?;
    let law = match args.l2 {
        Some(l2) => plan.laws.iter().position(|l| l.l2 == l2),
        None => Some(0),
    };
    pick("l2", law.is_some(), format!("{:?}", plan.laws.iter().map(|l| l.l2).collect::<Vec<_>>()))?;
    let fleet = match &args.fleet {
        Some(f) => plan.fleets.iter().position(|x| &x.0 == f),
        None => Some(0),
    };
    pick("fleet", fleet.is_some(), format!("{:?}", plan.fleets.iter().map(|f| &f.0).collect::<Vec<_>>()))?;
    pick("replicate", args.replicate < plan.replicates, format!("0 … {}", plan.replicates - 1))?;
    let (case, law, fleet) = (case.unwrap_or(0), law.unwrap_or(0), fleet.unwrap_or(0));

    let reps = u64::from(plan.replicates);
    let g = (law as u64 * plan.fleets.len() as u64 + fleet as u64) * reps + u64::from(args.replicate);
    let group = plan::group(&plan, g);
    let r = &group.realizations[case];
    if v == Verbosity::Verbose {
        eprintln!("realization {} (surface seed {}, thickness seed {})", r.key.id(), r.surface_seed, r.thickness_seed);
    }

    let t0 = std::time::Instant::now();
    let threads = super::study::threads_from(args.threads);
    let influences =
        runner::with_threads(threads, || StudyInfluences::for_plan(&plan))?.context("building the influence tables")?;
    if v == Verbosity::Verbose {
        eprintln!("influence tables built in {:.2} s", t0.elapsed().as_secs_f64());
    }
    let rep = plan::replicate_inputs(&plan, r.surface_seed, r.thickness_seed)?;
    let config = plan::instance_config(&plan, r);
    let inputs = plan::case_inputs(&plan, &plan.cases[case], &rep);
    let t1 = std::time::Instant::now();
    let outcome = run_instance(&config, &inputs, &influences).with_context(|| format!("realization {}", r.key.id()))?;
    if v == Verbosity::Verbose {
        eprintln!("instance ran in {:.3} s ({} increments)", t1.elapsed().as_secs_f64(), outcome.history.len() - 1);
    }

    let dest = InstanceDir::open(&args.out)?;
    let dir = dest.write_dir();
    // A copy of the study, so `wlppm report` knows the thresholds and the case definitions.
    store::write_atomic(&dir.join(super::study::study_copy_name(&args.study)), &study_bytes)?;
    let meta = TableMeta { study: plan.name.clone(), seed: plan.seed };
    store::write_whole(dir, &HistoryRow::from_history(&r.key, &outcome.history), &meta)?;
    store::write_whole(dir, &runner::profile_rows(&plan, &r.key, &outcome)?, &meta)?;
    store::write_whole(dir, &runner::thickness_rows(&plan, &r.key, &inputs)?, &meta)?;
    // Values at the end of the run are those at the horizon, also when an extended horizon
    // (`traffic.max_horizon_passes`) ran on for the lives; `passes` says how far it ran.
    let last = outcome.to_horizon_rows().last().expect("a history has at least its initial row");
    let first = outcome.failure.first();
    let summary = store::InstanceSummary {
        study: plan.name.clone(),
        seed: plan.seed,
        case: r.key.case.clone(),
        l2: r.key.l2,
        l1_mm: r.key.l1_mm,
        fleet: r.key.fleet.clone(),
        replicate: r.key.replicate,
        surface_seed: r.surface_seed,
        thickness_seed: r.thickness_seed,
        passes: outcome.last().passes,
        rut_mean_mm: last.rut_mean_mm,
        rut_p95_mm: last.rut_p95_mm,
        rut_max_mm: last.rut_max_mm,
        rut_asphalt_mean_mm: last.rut_asphalt_mean_mm,
        rut_subgrade_mean_mm: last.rut_subgrade_mean_mm,
        fatigue_p95: last.fatigue_p95,
        fatigue_max: last.fatigue_max,
        iri_mm_per_m: last.iri_mm_per_m,
        liftoff_events: outcome.to_horizon_rows().iter().map(|h| h.liftoff_events).sum(),
        critical_passes: outcome.critical.first().map(|(p, _)| p),
        failure_passes: first.map(|(p, _)| p),
        failure_mode: first.map(|(_, m)| m.as_str().to_owned()),
        force_correlation: outcome.repeatability.and_then(|r| r.force_correlation),
        force_concentration: outcome.repeatability.map(|r| r.force_concentration),
        validity_stop: outcome.validity_stop.clone(),
        warnings: outcome.warnings.clone(),
    };
    let mut text = serde_json::to_string_pretty(&summary)?;
    text.push('\n');
    store::write_atomic(&dir.join(store::SUMMARY_FILE), text.as_bytes())?;
    dest.commit()?;
    if v != Verbosity::Quiet {
        // After a model-validity stop the last row holds the state at the stop: say so first.
        let when = match &outcome.validity_stop {
            Some(stop) => {
                format!("at the model-validity stop ({:.4e} passes, held to {:.4e})", stop.passes, last.passes)
            }
            None => format!("after {:.4e} passes", last.passes),
        };
        println!(
            "{}: {when} rut mean {:.2} mm (asphalt {:.2}, subgrade {:.2}), p95 {:.2} mm, max {:.2} mm; fatigue p95 {:.3e}; IRI {:.2} mm/m",
            r.key.id(),
            last.rut_mean_mm,
            last.rut_asphalt_mean_mm,
            last.rut_subgrade_mean_mm,
            last.rut_p95_mm,
            last.rut_max_mm,
            last.fatigue_p95,
            last.iri_mm_per_m
        );
        if let Some(stop) = &outcome.validity_stop {
            println!("{}: {}", r.key.id(), stop.describe());
        }
        println!("wrote {}", args.out.display());
    }
    Ok(EXIT_OK)
}

/// Where an instance's files go: straight into `--out` when it is new or empty; over an earlier
/// instance's files, into a staging directory beside it that replaces it in one step once every
/// file is written (so a kill never leaves a mix of two instances, nor a report of the old one
/// beside the new tables). A study's results directory, or a folder with other files, is
/// refused before anything is written.
struct InstanceDir {
    out: PathBuf,
    staging: Option<PathBuf>,
    _locks: Vec<wlppm::store::lock::DirLock>,
}

/// The files `wlppm simulate` (and `wlppm report` after it) write.
const INSTANCE_FILES: [&str; 8] = [
    "summary.json",
    "histories.parquet",
    "profiles.parquet",
    "thickness.parquet",
    "study.toml",
    "study.json",
    "report.md",
    "figures",
];

impl InstanceDir {
    fn open(out: &std::path::Path) -> anyhow::Result<InstanceDir> {
        use wlppm::store::{lock, staging};
        let shown = out.display().to_string();
        let refuse = |problem: String, fix: &str| -> anyhow::Error {
            wlppm::Error::input(shown.clone(), "--out", problem, Some(fix)).into()
        };
        staging::recover_interrupted_exchange(out)?;
        let mut earlier = false;
        if out.exists() {
            if !out.is_dir() {
                return Err(refuse("exists and is not a directory".into(), "choose a new directory"));
            }
            if !wlppm::store::Manifest::find(out)?.is_empty() {
                return Err(refuse(
                    "holds the results of a study run (a manifest); `simulate` would overwrite its summary.json".into(),
                    "give the instance its own directory, e.g. --out results/instance",
                ));
            }
            for entry in std::fs::read_dir(out).with_context(|| format!("reading {shown}"))? {
                let name = entry?.file_name().to_string_lossy().into_owned();
                if lock::is_lock_file(&name) || name.contains(".tmp-") {
                    continue;
                }
                if !INSTANCE_FILES.contains(&name.as_str()) {
                    return Err(refuse(
                        format!("holds {name:?}, which `wlppm simulate` did not write"),
                        "point --out at a new or empty directory, or at an earlier instance's directory",
                    ));
                }
                earlier = true;
            }
        }
        std::fs::create_dir_all(out).with_context(|| format!("creating {shown}"))?;
        let mut locks = vec![lock::lock_dir(out, lock::LockRole::Whole)?];
        if !earlier {
            return Ok(InstanceDir { out: out.to_path_buf(), staging: None, _locks: locks });
        }
        let staged = staging::staging_path(out)?;
        staging::remove_tree(&staged)?;
        std::fs::create_dir_all(&staged).with_context(|| format!("creating {}", staged.display()))?;
        locks.push(lock::lock_dir(&staged, lock::LockRole::Whole)?);
        Ok(InstanceDir { out: out.to_path_buf(), staging: Some(staged), _locks: locks })
    }

    fn write_dir(&self) -> &std::path::Path {
        self.staging.as_deref().unwrap_or(&self.out)
    }

    fn commit(&self) -> anyhow::Result<()> {
        if let Some(staged) = &self.staging {
            wlppm::store::staging::exchange(staged, &self.out)?;
            wlppm::store::staging::remove_tree(staged)?;
        }
        Ok(())
    }
}
