//! Criterion benches of the layered-elastic solver and the influence table.
//!
//! * `solve_60`: one structure (the 125 mm reference case of tests/data/lea), 60 responses
//!   (10 offsets × 6 depths: surface, asphalt quarter depths, asphalt bottom, subgrade top).
//!   Target ≤ 2 ms on one core.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use wlppm::response::{Base, CircularLoad, Layer, Point, Quadrature, Structure};

fn sixty_point_case() -> (Structure, CircularLoad, Vec<Point>) {
    let l = |h, e, nu| Layer { thickness_m: h, modulus_mpa: e, poisson: nu };
    let s = Structure::new(vec![l(0.125, 5000.0, 0.4), l(0.2, 100.0, 0.3)], Base::HalfSpace { modulus_mpa: 40.0, poisson: 0.4 })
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

fn bench_solver(c: &mut Criterion) {
    let (s, load, pts) = sixty_point_case();
    let q = Quadrature::default();
    c.bench_function("solve_60", |b| b.iter(|| s.solve(black_box(&load), black_box(&pts), &q).unwrap()));
}

criterion_group!(benches, bench_solver);
criterion_main!(benches);
