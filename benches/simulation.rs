//! Criterion benches of whole WLPPM instances (issue 4): the simplified case (80 increments) and
//! minor-road instances to 1.5 M passes in monthly increments (240 increments): case 3 at both
//! laws, and cases 0, 1 and 2 at L2 = 1 (the per-case cost of a study).
//!
//! The suspension benches put the quarter-car fleet and the two articulated (5-axle
//! tractor–semitrailer) fleets of `studies/suspension_minor_road.toml` side by side on the same
//! road and thickness: case 3 at L2 = 3.5 over its first 8 monthly increments (50 000 vehicle
//! passes, before any fleet reaches its critical rut, so all do the same number of increments).
//!
//! `cargo bench --bench simulation` (a filter, e.g. `-- case3_l2_1`, runs one; the influence
//! tables of a study are built once, before its benches).

use criterion::{criterion_group, criterion_main, Criterion};
use std::path::Path;
use wlppm::simulation::run_instance;
use wlppm::study::influences::StudyInfluences;
use wlppm::study::{plan, spec};

fn study(c: &mut Criterion, study: &str, instances: &[(&str, f64, &str)]) {
    // Skip building a study's tables when criterion's filter (taken as a plain substring)
    // matches none of its benches.
    let filter = bench_filter();
    if !instances.iter().any(|(_, _, name)| filter.as_deref().is_none_or(|f| name.contains(f))) {
        return;
    }
    let p = spec::load(Path::new(&format!("{}/studies/{study}", env!("CARGO_MANIFEST_DIR")))).expect("study loads");
    let influences = StudyInfluences::for_plan(&p).expect("tables build");
    for &(case, l2, name) in instances {
        let law = p.laws.iter().position(|l| l.l2 == l2).expect("law");
        let g = plan::group(&p, law as u64 * u64::from(p.replicates));
        let r = g.realizations.iter().find(|r| r.key.case == case).expect("case").clone();
        let rep = plan::replicate_inputs(&p, r.surface_seed, r.thickness_seed).expect("inputs");
        let mut config = plan::instance_config(&p, &r);
        config.snapshot_passes.clear();
        let inputs = plan::case_inputs(&p, &p.cases[r.case], &rep);
        c.bench_function(name, |b| b.iter(|| run_instance(&config, &inputs, &influences).expect("runs")));
    }
}

/// Case 3 at L2 = 3.5 of every fleet of the suspension study, over its first 8 increments.
fn fleets(c: &mut Criterion) {
    let names: Vec<String> = ["quarter-car", "steel-articulated", "air-articulated", "steel-friction-articulated"]
        .iter()
        .map(|f| format!("suspension_case3_{f}_8_months"))
        .collect();
    let filter = bench_filter();
    if !names.iter().any(|n| filter.as_deref().is_none_or(|f| n.contains(f))) {
        return;
    }
    let path = format!("{}/studies/suspension_minor_road.toml", env!("CARGO_MANIFEST_DIR"));
    let p = spec::load(Path::new(&path)).expect("study loads");
    let influences = StudyInfluences::for_plan(&p).expect("tables build");
    let law = p.laws.iter().position(|l| l.l2 == 3.5).expect("law") as u64;
    for (bench, name) in names.iter().enumerate() {
        // The fourth is the steel fleet with the leaf-friction vehicle in its place.
        let fleet = bench.min(p.fleets.len() - 1).min(if bench == 3 { 1 } else { bench });
        let g = plan::group(&p, (law * p.fleets.len() as u64 + fleet as u64) * u64::from(p.replicates));
        let r = g.realizations.iter().find(|r| r.key.case == "3").expect("case").clone();
        let rep = plan::replicate_inputs(&p, r.surface_seed, r.thickness_seed).expect("inputs");
        let mut config = plan::instance_config(&p, &r);
        if bench == 3 {
            for a in &mut config.fleet.articulated {
                a.model = wlppm::vehicle::articulated::tractor_semitrailer_steel_friction();
            }
        }
        config.snapshot_passes.clear();
        config.traffic.horizon_passes = 50_000.0;
        let inputs = plan::case_inputs(&p, &p.cases[r.case], &rep);
        c.bench_function(name, |b| b.iter(|| run_instance(&config, &inputs, &influences).expect("runs")));
    }
}

/// The positional filter argument criterion was given, if any (values of options skipped).
fn bench_filter() -> Option<String> {
    const WITH_VALUE: [&str; 12] = [
        "--profile-time",
        "--warm-up-time",
        "--measurement-time",
        "--sample-size",
        "--save-baseline",
        "--baseline",
        "--load-baseline",
        "--output-format",
        "--color",
        "--nresamples",
        "--noise-threshold",
        "--significance-level",
    ];
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if WITH_VALUE.contains(&a.as_str()) {
            args.next();
        } else if !a.starts_with('-') {
            return Some(a);
        }
    }
    None
}

fn benches(c: &mut Criterion) {
    study(
        c,
        "simplified_case.toml",
        &[
            ("weak-spots", 4.0, "simplified_case_weak_spots_l2_4_80_increments"),
            ("0", 4.0, "simplified_case_0_l2_4_80_increments"),
        ],
    );
    study(
        c,
        "minor_road.toml",
        &[
            ("3", 3.5, "minor_road_case3_l2_3.5_240_months"),
            ("3", 1.0, "minor_road_case3_l2_1_240_months"),
            ("0", 1.0, "minor_road_case0_l2_1_240_months"),
            ("1", 1.0, "minor_road_case1_l2_1_240_months"),
            ("2", 1.0, "minor_road_case2_l2_1_240_months"),
        ],
    );
    fleets(c);
}

criterion_group! {
    name = simulation;
    config = Criterion::default().sample_size(10);
    targets = benches
}
criterion_main!(simulation);
