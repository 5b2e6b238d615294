//! Profile benchmarks: Eq 3 surface synthesis of 4096 points and the IRI of 1 km.
//!
//! Run: `cargo bench --bench profile`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use wlppm::profile::spectrum::{surface_profile, SpectralSynthesizer, SurfaceSpectrum};
use wlppm::profile::thickness::{thickness_field, ThicknessSpectrum, DEFAULT_THICKNESS_POINTS};
use wlppm::profile::{iri, IriFilter};
use wlppm::rng::stream_rng;

fn bench_generation(c: &mut Criterion) {
    let spec = SurfaceSpectrum::new(7.3e-8).unwrap();
    let plan = SpectralSynthesizer::new(4096, 0.1, |g| spec.psd(g)).unwrap();
    let mut key = 0u64;
    c.bench_function("surface_4096_planned", |b| {
        b.iter(|| {
            key += 1;
            let mut rng = stream_rng(1, "surface", &[&key.to_string()]);
            black_box(plan.generate(&mut rng))
        })
    });
    c.bench_function("surface_4096_plan_and_generate", |b| {
        b.iter(|| {
            let mut rng = stream_rng(1, "surface", &["0"]);
            black_box(surface_profile(7.3e-8, 4096, 0.1, &mut rng).unwrap())
        })
    });
    let ts = ThicknessSpectrum::from_cov(0.25, 0.067).unwrap();
    let mut g = c.benchmark_group("thickness");
    g.sample_size(20);
    g.bench_function("thickness_131072", |b| {
        b.iter(|| {
            let mut rng = stream_rng(1, "thickness", &["0"]);
            black_box(thickness_field(&ts, 0.25, DEFAULT_THICKNESS_POINTS, 0.1, &mut rng).unwrap())
        })
    });
    g.finish();
}

fn bench_iri(c: &mut Criterion) {
    let mut rng = stream_rng(2, "surface", &["0"]);
    let p = surface_profile(7.3e-8, 16384, 0.1, &mut rng).unwrap();
    let km = wlppm::profile::Profile { dx_m: 0.1, elevation_m: p.elevation_m[..10_001].to_vec() };
    let filter = IriFilter::new(0.1).unwrap();
    c.bench_function("iri_1km_planned", |b| b.iter(|| black_box(filter.iri(black_box(&km.elevation_m)).unwrap())));
    c.bench_function("iri_1km_with_expm", |b| b.iter(|| black_box(iri(black_box(&km)).unwrap())));
}

criterion_group!(benches, bench_generation, bench_iri);
criterion_main!(benches);
