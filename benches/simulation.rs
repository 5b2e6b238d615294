//! Criterion benches of whole WLPPM instances (issue 4): the simplified case (80 increments) and
//! one minor-road case-3 instance to 1.5 M passes in monthly increments (240 increments).
//!
//! `cargo bench --bench simulation`

use criterion::{criterion_group, criterion_main, Criterion};
use std::path::Path;
use wlppm::simulation::run_instance;
use wlppm::study::influences::StudyInfluences;
use wlppm::study::{plan, spec};

fn instance(c: &mut Criterion, study: &str, case: &str, l2: f64, name: &str) {
    let p = spec::load(Path::new(&format!("{}/studies/{study}", env!("CARGO_MANIFEST_DIR")))).expect("study loads");
    let influences = StudyInfluences::for_plan(&p).expect("tables build");
    let law = p.laws.iter().position(|l| l.l2 == l2).expect("law");
    let g = plan::group(&p, law as u64 * u64::from(p.replicates));
    let r = g.realizations.iter().find(|r| r.key.case == case).expect("case").clone();
    let rep = plan::replicate_inputs(&p, r.surface_seed, r.thickness_seed).expect("inputs");
    let mut config = plan::instance_config(&p, &r);
    config.snapshot_passes.clear();
    let inputs = plan::case_inputs(&p, &p.cases[r.case], &rep);
    c.bench_function(name, |b| b.iter(|| run_instance(&config, &inputs, &influences).expect("runs")));
}

fn benches(c: &mut Criterion) {
    instance(c, "simplified_case.toml", "weak-spots", 4.0, "simplified_case_weak_spots_l2_4_80_increments");
    instance(c, "simplified_case.toml", "0", 4.0, "simplified_case_0_l2_4_80_increments");
    instance(c, "minor_road.toml", "3", 3.5, "minor_road_case3_l2_3.5_240_months");
    instance(c, "minor_road.toml", "3", 1.0, "minor_road_case3_l2_1_240_months");
}

criterion_group! {
    name = simulation;
    config = Criterion::default().sample_size(10);
    targets = benches
}
criterion_main!(simulation);
