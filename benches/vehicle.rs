//! Quarter-car benchmarks (criterion bench of issue 3, part 3): one run of 4 000 points at
//! 0.1 m (400 m) — the unit of work the whole-life loop repeats for 4 vehicles × hundreds of
//! increments per realization — plus the same run on a very rough road with lift-off, the
//! minor-road fleet, and the one-off preparation of the discretised matrices.
//!
//! Run: `cargo bench --bench vehicle`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use wlppm::profile::surface_profile_with_iri;
use wlppm::rng::stream_rng;
use wlppm::vehicle::{Fleet, QuarterCar, QuarterCarSim};

const POINTS: usize = 4000;
const DX: f64 = 0.1;

fn road(iri: f64) -> Vec<f64> {
    let mut rng = stream_rng(1, "surface", &["bench-vehicle"]);
    let p = surface_profile_with_iri(iri, 4096, DX, &mut rng).unwrap();
    p.elevation_m[..POINTS].to_vec()
}

fn bench_quarter_car(c: &mut Criterion) {
    let smooth = road(2.0);
    let rough = road(10.0);
    let steel = QuarterCarSim::new(&QuarterCar::steel(), 22.5, DX, 1).unwrap();
    let mut out = Vec::with_capacity(POINTS);
    let st = steel.tyre_forces(&smooth, &mut out).unwrap();
    assert_eq!(st.liftoff_events, 0);
    c.bench_function("quarter_car_4000_pts_iri2_steel_22.5", |b| {
        b.iter(|| black_box(steel.tyre_forces(black_box(&smooth), &mut out).unwrap()))
    });
    let fast = QuarterCarSim::new(&QuarterCar::steel(), 26.8, DX, 1).unwrap();
    let st = fast.tyre_forces(&rough, &mut out).unwrap();
    eprintln!("IRI 10 bench road: {st:?}");
    c.bench_function("quarter_car_4000_pts_iri10_liftoff_steel_26.8", |b| {
        b.iter(|| black_box(fast.tyre_forces(black_box(&rough), &mut out).unwrap()))
    });
    let sims = Fleet::minor_road().simulators(DX, 1).unwrap();
    let mut outs = vec![Vec::with_capacity(POINTS); sims.len()];
    c.bench_function("minor_road_fleet_4x4000_pts_iri2", |b| {
        b.iter(|| {
            for (s, o) in sims.iter().zip(outs.iter_mut()) {
                black_box(s.tyre_forces(black_box(&smooth), o).unwrap());
            }
        })
    });
    c.bench_function("quarter_car_prepare", |b| {
        b.iter(|| black_box(QuarterCarSim::new(&QuarterCar::steel(), black_box(22.5), DX, 1).unwrap()))
    });
}

criterion_group!(benches, bench_quarter_car);
criterion_main!(benches);
