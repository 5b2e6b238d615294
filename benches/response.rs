//! Criterion benches of the layered-elastic solver and the influence table.
//!
//! * `solve_60`: one structure (the 125 mm reference case of tests/data/lea), 60 responses
//!   (10 offsets × 6 depths: surface, asphalt quarter depths, asphalt bottom, subgrade top).
//!   Target ≤ 2 ms on one core.
//! * `influence_direct_dual`: the three influence functions of one (h, E) by direct solves
//!   (dual tyre, 4 m cap) — the cost of one table node.
//! * `table_build_minor_road`: the minor-road table (125 mm mean asphalt, CoV 6.7 % → ±4σ,
//!   9 thickness nodes; E 1 037–17 787 MPa from monthly E_m over air 11 ± 7 °C at 11.2–24.6 m/s
//!   times degradation 0.2–1, 14 log-spaced nodes; dual tyres; dx 0.1 m), on the rayon pool
//!   (set RAYON_NUM_THREADS=1 for one core).
//! * `table_lookup_elastic`, `table_lookup_viscous`: one interpolated lookup into caller buffers.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use wlppm::materials::{Asphalt, MixDesign};
use wlppm::response::{
    Base, CircularLoad, InfluenceSetup, InfluenceTable, Layer, Point, Quadrature, Structure, TableSpec,
};
use wlppm::vehicle::Tyre;

fn sixty_point_case() -> (Structure, CircularLoad, Vec<Point>) {
    let l = |h, e, nu| Layer { thickness_m: h, modulus_mpa: e, poisson: nu };
    let s = Structure::new(
        vec![l(0.125, 5000.0, 0.4), l(0.2, 100.0, 0.3)],
        Base::HalfSpace { modulus_mpa: 40.0, poisson: 0.4 },
    )
    .unwrap();
    let depths = [(0.0, 0), (0.03125, 0), (0.0625, 0), (0.09375, 0), (0.125, 0), (0.325, 2)];
    let mut pts = Vec::new();
    for r in [0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0] {
        for (z, layer) in depths {
            pts.push(Point { r_m: r, z_m: z, layer });
        }
    }
    (s, CircularLoad { radius_m: 0.135, pressure_mpa: 0.7 }, pts)
}

fn minor_road_spec() -> TableSpec {
    let sigma = 0.067 * 0.125;
    let (h_lo, h_hi) = (0.125 - 4.0 * sigma, 0.125 + 4.0 * sigma);
    let asphalt = Asphalt::new(MixDesign::default(), None);
    let (mut e_lo, mut e_hi) = (f64::INFINITY, 0.0f64);
    for h in [h_lo, h_hi] {
        for (t, v) in [(4.0, 11.2), (4.0, 24.6), (18.0, 11.2), (18.0, 24.6)] {
            let e = asphalt.state(t, h, v, 0.0).mix_stiffness_mpa;
            e_lo = e_lo.min(0.2 * e);
            e_hi = e_hi.max(e);
        }
    }
    TableSpec::uniform(InfluenceSetup::paper(40.0, Tyre::dual()), (h_lo, h_hi), 9, (e_lo, e_hi), 14)
}

fn bench_solver(c: &mut Criterion) {
    let (s, load, pts) = sixty_point_case();
    let q = Quadrature::default();
    c.bench_function("solve_60", |b| b.iter(|| s.solve(black_box(&load), black_box(&pts), &q).unwrap()));
    let setup = InfluenceSetup::paper(40.0, Tyre::dual());
    c.bench_function("influence_direct_dual", |b| {
        b.iter(|| setup.compute(black_box(0.125), black_box(5000.0)).unwrap())
    });
}

fn bench_table(c: &mut Criterion) {
    let spec = minor_road_spec();
    let mut g = c.benchmark_group("table");
    g.sample_size(10);
    g.bench_function("table_build_minor_road", |b| b.iter(|| InfluenceTable::build(black_box(&spec)).unwrap()));
    g.finish();
    let table = InfluenceTable::build(&spec).unwrap();
    let (na, ns, nv) = table.lengths();
    let (mut a, mut s, mut v) = (vec![0.0; na], vec![0.0; ns], vec![0.0; nv]);
    let mut k = 0u32;
    c.bench_function("table_lookup_elastic", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let h = 0.095 + 0.06 * ((k % 97) as f64 / 97.0);
            let e = 1500.0 + 15000.0 * ((k % 89) as f64 / 89.0);
            table.elastic_into(black_box(h), black_box(e), &mut a, &mut s).unwrap();
        })
    });
    c.bench_function("table_lookup_viscous", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let h = 0.095 + 0.06 * ((k % 97) as f64 / 97.0);
            table.viscous_into(black_box(h), 5000.0, 2.0e6, &mut v).unwrap();
        })
    });
}

criterion_group!(benches, bench_solver, bench_table);
criterion_main!(benches);
