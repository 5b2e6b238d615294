//! Spatial repeatability of a fleet's tyre forces along one wheel path (paper, "Spatial
//! repeatability": vehicles of similar dynamics load the same spots; Cole and Cebon's measures).
//!
//! Every axle of every vehicle gives a force history **by road position** (axle `i` of a run is at
//! sample `first_index[i] + m` at step `m`, [`super::AxleForces`]). Over the positions that every
//! history covers:
//!
//! - the **correlation** of two histories is Pearson's coefficient of their forces there
//!   (1: the same spots loaded alike; ≈ 0: unrelated);
//! - the **weighted aggregate force** at position `x` is `A(x) = Σ_k w_k F_k(x)^n`, the sum over
//!   all axles `k` of the fleet with weights `w_k` (a vehicle's traffic share, the same for each
//!   of its axles) and exponent `n` (4 for the fourth-power law); its spread along the road —
//!   the ratio of its 95th percentile to its mean — says how strongly the fleet concentrates its
//!   damage on particular spots (1 for static loads).

use super::AxleForces;

/// Road samples covered by every axle of every run (half-open; empty if they do not overlap).
pub fn common_positions(runs: &[&AxleForces]) -> std::ops::Range<usize> {
    let mut lo = 0usize;
    let mut hi = usize::MAX;
    for r in runs {
        for &f in &r.first_index {
            lo = lo.max(f);
            hi = hi.min(f + r.steps());
        }
    }
    lo..hi.max(lo)
}

/// Axle `axle`'s forces at road samples `range` (which must lie within its run).
pub fn forces_at(run: &AxleForces, axle: usize, range: std::ops::Range<usize>) -> &[f64] {
    let f = run.first_index[axle];
    &run.forces_n[axle][range.start - f..range.end - f]
}

/// Pearson's correlation coefficient of two equally long series (NaN if either is constant).
pub fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len()) as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        let (dx, dy) = (x - ma, y - mb);
        sab += dx * dy;
        saa += dx * dx;
        sbb += dy * dy;
    }
    sab / (saa * sbb).sqrt()
}

/// Spatial-repeatability summary of one realization.
#[derive(Debug, Clone, PartialEq)]
pub struct Repeatability {
    /// Road samples the measures cover.
    pub positions: std::ops::Range<usize>,
    /// Correlation matrix of the histories, in the order (run, axle), row-major.
    pub correlation: Vec<Vec<f64>>,
    /// Weighted aggregate force A(x) at each covered position (N^n).
    pub aggregate: Vec<f64>,
    /// Mean of A over the positions.
    pub aggregate_mean: f64,
    /// 95th percentile of A (nearest rank).
    pub aggregate_p95: f64,
}

impl Repeatability {
    /// 95th percentile over mean of the aggregate force (1 for static loads).
    pub fn concentration(&self) -> f64 {
        self.aggregate_p95 / self.aggregate_mean
    }
}

/// The measures for runs of several vehicles over the **same road** (the same sample indices),
/// each with its traffic weight, for the aggregate-force exponent `exponent`.
pub fn repeatability(runs: &[(&AxleForces, f64)], exponent: f64) -> Repeatability {
    let refs: Vec<&AxleForces> = runs.iter().map(|r| r.0).collect();
    let pos = common_positions(&refs);
    let mut series: Vec<(&[f64], f64)> = Vec::new();
    for &(r, w) in runs {
        for i in 0..r.first_index.len() {
            series.push((forces_at(r, i, pos.clone()), w));
        }
    }
    let correlation = series.iter().map(|a| series.iter().map(|b| correlation(a.0, b.0)).collect()).collect();
    let aggregate: Vec<f64> =
        (0..pos.len()).map(|k| series.iter().map(|(f, w)| w * f[k].max(0.0).powf(exponent)).sum()).collect();
    let aggregate_mean = aggregate.iter().sum::<f64>() / aggregate.len().max(1) as f64;
    let mut sorted = aggregate.clone();
    sorted.sort_by(f64::total_cmp);
    let aggregate_p95 = if sorted.is_empty() {
        f64::NAN
    } else {
        sorted[((0.95 * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1]
    };
    Repeatability { positions: pos, correlation, aggregate, aggregate_mean, aggregate_p95 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn static_fleet_aggregate_is_the_weighted_power_sum() {
        // Oracle: constant forces W_k give A = Σ w_k W_k^n everywhere; concentration 1.
        let a = AxleForces { first_index: vec![10, 0], forces_n: vec![vec![3e4; 50], vec![5e4; 50]] };
        let b = AxleForces { first_index: vec![4], forces_n: vec![vec![4e4; 70]] };
        let r = repeatability(&[(&a, 0.25), (&b, 0.75)], 4.0);
        assert_eq!(r.positions, 10..50);
        let expect = 0.25 * (3e4f64.powi(4) + 5e4f64.powi(4)) + 0.75 * 4e4f64.powi(4);
        assert!(r.aggregate.iter().all(|x| (x / expect - 1.0).abs() < 1e-12));
        assert!((r.concentration() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn correlation_of_shifted_and_inverted_histories() {
        // Oracle: identical forces by position → 1; mirrored about the mean → −1.
        let base: Vec<f64> =
            (0..200).map(|i| 4e4 + 3e3 * (i as f64 * 0.3).sin() + 1e3 * (i as f64 * 0.05).cos()).collect();
        // The same spots loaded alike: a run starting 7 samples later carries base shifted by 7.
        let a = AxleForces { first_index: vec![0], forces_n: vec![base.clone()] };
        let b = AxleForces { first_index: vec![7], forces_n: vec![base[7..].to_vec()] };
        let inv = AxleForces { first_index: vec![0], forces_n: vec![base.iter().map(|x| 8e4 - x).collect()] };
        let r = repeatability(&[(&a, 0.5), (&b, 0.3), (&inv, 0.2)], 4.0);
        assert!((r.correlation[0][1] - 1.0).abs() < 1e-12, "{:?}", r.correlation);
        assert!((r.correlation[0][2] + 1.0).abs() < 1e-12, "{:?}", r.correlation);
        assert!(r.concentration() > 1.0);
    }
}
