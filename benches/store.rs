//! Store and aggregation benchmarks: encoding / atomically writing / reading one chunk of
//! histories (4 realizations × 241 rows), the per-increment 95th percentile over 1000 points
//! (select vs sort), and aggregating a 4-case × 100-replicate study of 241-row histories.
//!
//! Run: `cargo bench --bench store`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use wlppm::aggregate::{percentile, percentile_select, Criteria, StudyAggregator};
use wlppm::simulation::IncrementRecord;
use wlppm::store::{self, HistoryRow, TableMeta};
use wlppm::study::RealizationKey;

fn key(case: &str, replicate: u32) -> RealizationKey {
    RealizationKey { case: case.into(), l2: 3.5, l1_mm: 4.63e6, fleet: "minor-road".into(), replicate }
}

fn history(rate: f64) -> Vec<IncrementRecord> {
    (0..=240u32)
        .map(|i| {
            let p = 2000.0 * i as f64;
            IncrementRecord {
                increment: i,
                passes: p,
                years: i as f64 / 12.0,
                air_temperature_c: 11.0 + 7.0 * (i as f64 * 0.52).cos(),
                rut_mean_mm: 0.7 * rate * p.sqrt() / 100.0,
                rut_p95_mm: rate * p.sqrt() / 100.0,
                rut_max_mm: 1.3 * rate * p.sqrt() / 100.0,
                rut_asphalt_mean_mm: 0.3 * rate * p.sqrt() / 100.0,
                rut_subgrade_mean_mm: 0.4 * rate * p.sqrt() / 100.0,
                fatigue_mean: 0.6 * rate * p / 1e6,
                fatigue_p95: rate * p / 1e6,
                fatigue_max: 1.4 * rate * p / 1e6,
                iri_mm_per_m: 3.0 + 0.001 * i as f64,
                modulus_ratio_mean: 1.0 - 0.0005 * i as f64,
                liftoff_events: u64::from(i % 5),
            }
        })
        .collect()
}

fn bench_store(c: &mut Criterion) {
    let meta = TableMeta { study: "bench".into(), seed: 1 };
    let rows: Vec<HistoryRow> = ["0", "1", "2", "3"]
        .iter()
        .enumerate()
        .flat_map(|(i, case)| HistoryRow::from_history(&key(case, 0), &history(1.0 + i as f64)))
        .collect();
    assert_eq!(rows.len(), 964);
    c.bench_function("histories_chunk_964_rows_encode", |b| {
        b.iter(|| black_box(store::encode_table(black_box(&rows), &meta).unwrap()))
    });
    let dir = tempfile::tempdir().unwrap();
    c.bench_function("histories_chunk_964_rows_write_part_fsync", |b| {
        b.iter(|| black_box(store::write_part(dir.path(), 0, black_box(&rows), &meta).unwrap()))
    });
    let path = store::part_path(dir.path(), "histories", 0);
    c.bench_function("histories_chunk_964_rows_read", |b| {
        b.iter(|| black_box(store::read_table::<HistoryRow>(&path).unwrap()))
    });
}

fn bench_percentile(c: &mut Criterion) {
    let values: Vec<f64> = (0..1000).map(|i| ((i as f64) * 0.7371).sin().abs() * 12.0).collect();
    let mut scratch = values.clone();
    c.bench_function("p95_1000_points_select", |b| {
        b.iter(|| {
            scratch.copy_from_slice(&values);
            black_box(percentile_select(&mut scratch, 95.0).unwrap())
        })
    });
    c.bench_function("p95_1000_points_sort", |b| b.iter(|| black_box(percentile(black_box(&values), 95.0).unwrap())));
}

fn bench_aggregate(c: &mut Criterion) {
    let cases: Vec<String> = ["0", "1", "2", "3"].iter().map(|s| s.to_string()).collect();
    let hists: Vec<(RealizationKey, Vec<IncrementRecord>)> = (0..100u32)
        .flat_map(|rep| {
            cases
                .iter()
                .enumerate()
                .map(move |(ci, case)| (key(case, rep), history(5.0 + ci as f64 * 4.0 + rep as f64 * 0.05)))
        })
        .collect();
    let mut g = c.benchmark_group("aggregate");
    g.sample_size(20);
    g.bench_function("study_4_cases_100_replicates_241_rows", |b| {
        b.iter(|| {
            let mut agg = StudyAggregator::new(
                Criteria::default(),
                vec![(3.5, 4.63e6)],
                vec!["minor-road".into()],
                cases.clone(),
            )
            .unwrap();
            for (k, h) in &hists {
                agg.add_history(k, h).unwrap();
            }
            black_box(agg.finish("bench", 1, 400).unwrap())
        })
    });
    g.finish();
}

criterion_group!(benches, bench_store, bench_percentile, bench_aggregate);
criterion_main!(benches);
