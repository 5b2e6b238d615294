//! Estimators: Morris elementary-effect statistics, Sobol' first-order and total indices, and the
//! replicate-randomness share of the output variance — each with a bootstrap confidence interval.
//!
//! All of them read the outputs of a design in its own order ([`super::design`]), so the same
//! evaluations can be (and in the tests are) handed to SALib.
//!
//! * **Morris** (Morris 1991; μ* by Campolongo, Cariboni & Saltelli 2007): an elementary effect is
//!   `(y(x + Δ e_i) − y(x)) / Δ`, with Δ in unit coordinates, so it is the output change per
//!   whole range of the factor; μ = mean, μ* = mean of |EE|, σ = standard deviation (n − 1), over
//!   the `r` trajectories — SALib's `morris.analyze` definitions. A linear model
//!   `y = Σ c_i x_i` over ranges `w_i` has every EE = `c_i w_i`.
//! * **Sobol'** (Saltelli et al. 2010, Table 2): with `f` centred by the mean of every
//!   evaluation (as SALib centres before estimating; it removes the bias of non-centred outputs)
//!   and `V` the variance (1/n) of the A and B outputs together,
//!   `S1_j = mean(f(B) (f(AB_j) − f(A))) / V` (Saltelli 2010 eq. (b)) and
//!   `ST_j = mean((f(A) − f(AB_j))²) / (2V)` (Jansen 1999).
//! * **Bootstrap CIs**: percentile intervals over `B` resamples of the trajectories (Morris) or of
//!   the base rows (Sobol', the same rows for every index), drawn from a seeded stream. They
//!   treat the points as independent draws, which overstates the error of a scrambled Sobol' net.
//! * **Replicate share**: each design point runs R replicates with common random numbers; by the
//!   law of total variance over the points `x` and replicates ω,
//!   `Var Y = E_x[Var(Y | x)] + Var_x(E[Y | x])`, and the share `E_x[Var(Y|x)] / Var Y`
//!   ([`replicate_share`]) is the part of the output's spread that is the road and thickness
//!   realization rather than the factors. The factor indices are those of the
//!   replicate mean `E[Y | x]`, a deterministic function of the factors under common random
//!   numbers.

use crate::rng::{rng_from_seed, uniform01};

use super::design::{morris_step, MorrisDesign, SobolDesign};

/// An estimate with a bootstrap percentile interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The point estimate from all data.
    pub value: f64,
    /// Lower end of the interval.
    pub lo: f64,
    /// Upper end of the interval.
    pub hi: f64,
}

/// Bootstrap settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bootstrap {
    /// Resamples.
    pub resamples: usize,
    /// Confidence level, e.g. 0.95.
    pub level: f64,
    /// Seed of the resampling stream.
    pub seed: u64,
}

impl Default for Bootstrap {
    fn default() -> Self {
        Bootstrap { resamples: 1000, level: 0.95, seed: 0 }
    }
}

/// Type-7 (linear) quantile of sorted data.
fn quantile_sorted(x: &[f64], q: f64) -> f64 {
    let h = (x.len() - 1) as f64 * q;
    let (j, g) = (h.floor() as usize, h - h.floor());
    if j + 1 >= x.len() {
        x[x.len() - 1]
    } else {
        x[j] + g * (x[j + 1] - x[j])
    }
}

fn interval(value: f64, mut draws: Vec<f64>, level: f64) -> Estimate {
    draws.retain(|v| v.is_finite());
    if draws.is_empty() {
        return Estimate { value, lo: f64::NAN, hi: f64::NAN };
    }
    draws.sort_by(f64::total_cmp);
    let a = (1.0 - level) / 2.0;
    Estimate { value, lo: quantile_sorted(&draws, a), hi: quantile_sorted(&draws, 1.0 - a) }
}

/// `n` indices drawn with replacement from `0..n`.
fn resample(rng: &mut crate::rng::StreamRng, n: usize) -> Vec<usize> {
    (0..n).map(|_| ((uniform01(rng) * n as f64) as usize).min(n - 1)).collect()
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// Sample standard deviation (n − 1); NaN for fewer than two values.
fn sd(x: &[f64]) -> f64 {
    if x.len() < 2 {
        return f64::NAN;
    }
    let m = mean(x);
    (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (x.len() - 1) as f64).sqrt()
}

/// Morris statistics of one factor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MorrisIndices {
    /// Mean elementary effect.
    pub mu: Estimate,
    /// Mean absolute elementary effect.
    pub mu_star: Estimate,
    /// Standard deviation of the elementary effects.
    pub sigma: Estimate,
}

/// The elementary effects of a Morris design's outputs `y` (in point order): `ee[i][t]` is
/// factor `i`'s effect in trajectory `t`.
pub fn elementary_effects(d: &MorrisDesign, y: &[f64]) -> Vec<Vec<f64>> {
    assert_eq!(y.len(), d.points.len(), "one output per design point");
    let mut ee = vec![Vec::with_capacity(d.r); d.k];
    for t in 0..d.r {
        let base = t * (d.k + 1);
        for s in 0..d.k {
            let (a, b) = (base + s, base + s + 1);
            let (i, step) = morris_step(&d.points[a], &d.points[b]).expect("a Morris step moves one factor");
            ee[i].push((y[b] - y[a]) / step);
        }
    }
    ee
}

/// μ, μ*, σ of every factor with bootstrap intervals (trajectories resampled).
pub fn morris_indices(d: &MorrisDesign, y: &[f64], boot: Bootstrap) -> Vec<MorrisIndices> {
    let ee = elementary_effects(d, y);
    let stats = |e: &[f64]| (mean(e), mean(&e.iter().map(|v| v.abs()).collect::<Vec<_>>()), sd(e));
    let mut rng = rng_from_seed(boot.seed);
    let mut draws: Vec<[Vec<f64>; 3]> = (0..d.k).map(|_| [Vec::new(), Vec::new(), Vec::new()]).collect();
    for _ in 0..boot.resamples {
        let idx = resample(&mut rng, d.r);
        for (i, e) in ee.iter().enumerate() {
            let s: Vec<f64> = idx.iter().map(|&t| e[t]).collect();
            let (m, ms, sg) = stats(&s);
            draws[i][0].push(m);
            draws[i][1].push(ms);
            draws[i][2].push(sg);
        }
    }
    ee.iter()
        .zip(draws)
        .map(|(e, [dm, dms, dsg])| {
            let (m, ms, sg) = stats(e);
            MorrisIndices {
                mu: interval(m, dm, boot.level),
                mu_star: interval(ms, dms, boot.level),
                sigma: interval(sg, dsg, boot.level),
            }
        })
        .collect()
}

/// Sobol' indices of one factor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SobolIndices {
    /// First order S1 (Saltelli 2010).
    pub s1: Estimate,
    /// Total ST (Jansen).
    pub st: Estimate,
}

/// (S1, ST) of factor `j` from centred outputs on the base rows `rows`.
fn sobol_on(a: &[f64], b: &[f64], ab: &[f64], rows: &[usize]) -> (f64, f64) {
    let n = rows.len() as f64;
    let all: Vec<f64> = rows.iter().map(|&i| a[i]).chain(rows.iter().map(|&i| b[i])).collect();
    let m = mean(&all);
    let var = all.iter().map(|v| (v - m).powi(2)).sum::<f64>() / all.len() as f64;
    let s1 = rows.iter().map(|&i| b[i] * (ab[i] - a[i])).sum::<f64>() / n / var;
    let st = 0.5 * rows.iter().map(|&i| (a[i] - ab[i]).powi(2)).sum::<f64>() / n / var;
    (s1, st)
}

/// S1 and ST of every factor from a Saltelli design's outputs `y` (in point order), with
/// bootstrap intervals (base rows resampled).
pub fn sobol_indices(d: &SobolDesign, y: &[f64], boot: Bootstrap) -> Vec<SobolIndices> {
    assert_eq!(y.len(), d.points.len(), "one output per design point");
    let w = d.k + 2;
    // Centre by the mean of every evaluation (SALib does the same before estimating).
    let m = mean(y);
    let col = |c: usize| -> Vec<f64> { (0..d.n).map(|i| y[i * w + c] - m).collect() };
    let (a, b) = (col(0), col(w - 1));
    let ab: Vec<Vec<f64>> = (0..d.k).map(|j| col(1 + j)).collect();
    let all: Vec<usize> = (0..d.n).collect();
    let mut rng = rng_from_seed(boot.seed);
    let resamples: Vec<Vec<usize>> = (0..boot.resamples).map(|_| resample(&mut rng, d.n)).collect();
    ab.iter()
        .map(|abj| {
            let (s1, st) = sobol_on(&a, &b, abj, &all);
            let (d1, dt): (Vec<f64>, Vec<f64>) = resamples.iter().map(|r| sobol_on(&a, &b, abj, r)).unzip();
            SobolIndices { s1: interval(s1, d1, boot.level), st: interval(st, dt, boot.level) }
        })
        .collect()
}

/// The replicate-randomness share of the output variance, `E_x[Var(Y|x)] / Var(Y)`, from
/// `y[p][r]` (design point p, replicate r; every point with the same R ≥ 2 replicates), with
/// both variances unbiased: the within-point variance with R − 1, the total over all P·R values
/// with P·R − 1. Bootstrap over the points. `None` with fewer than two replicates or no spread.
pub fn replicate_share(y: &[Vec<f64>], boot: Bootstrap) -> Option<Estimate> {
    let r = y.first()?.len();
    if r < 2 || y.iter().any(|v| v.len() != r) {
        return None;
    }
    // A point whose replicates are all the same value (a deterministic case: smooth road,
    // uniform thickness) has no within-point variance: exactly 0, not the ~1e-33 rounding noise
    // of subtracting a mean that is not representable.
    let var_within = |v: &[f64]| if v.iter().all(|x| x.to_bits() == v[0].to_bits()) { 0.0 } else { sd(v).powi(2) };
    let share = |pts: &[usize]| -> f64 {
        let within = pts.iter().map(|&p| var_within(&y[p])).sum::<f64>() / pts.len() as f64;
        let all: Vec<f64> = pts.iter().flat_map(|&p| y[p].iter().copied()).collect();
        within / sd(&all).powi(2)
    };
    let all: Vec<usize> = (0..y.len()).collect();
    let value = share(&all);
    if !value.is_finite() {
        return None;
    }
    let mut rng = rng_from_seed(boot.seed);
    let draws = (0..boot.resamples).map(|_| share(&resample(&mut rng, y.len()))).collect();
    Some(interval(value, draws, boot.level))
}

#[cfg(test)]
mod tests {
    use super::super::design::{morris, sobol};
    use super::*;
    use std::f64::consts::PI;

    /// A deterministic output (every replicate of a point equal) has a replicate share of
    /// exactly 0; one with spread inside the points gets the hand value.
    #[test]
    fn replicate_share_is_zero_for_deterministic_outputs_and_matches_a_hand_value() {
        let boot = Bootstrap { resamples: 50, level: 0.95, seed: 1 };
        let det: Vec<Vec<f64>> = [0.1, 0.7, 1.3].iter().map(|&v| vec![v; 4]).collect();
        assert_eq!(replicate_share(&det, boot).unwrap().value, 0.0);
        // Points {0, 2} and {4, 6}: within variances 2 and 2; all four values 0, 2, 4, 6 have
        // variance 20/3; share = 2 / (20/3) = 0.3.
        let y = vec![vec![0.0, 2.0], vec![4.0, 6.0]];
        assert!((replicate_share(&y, boot).unwrap().value - 0.3).abs() < 1e-15);
    }

    fn ishigami(x: &[f64]) -> f64 {
        let (a, b) = (7.0, 0.1);
        x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin()
    }

    /// Ishigami & Homma (1990) with a = 7, b = 0.1, x_i ~ U(−π, π): the analytic partial
    /// variances (Sobol' & Levitan 1999) give S1 = (0.3139, 0.4424, 0) and
    /// ST = (0.5576, 0.4424, 0.2437); recovered within the 95 % bootstrap interval at N = 2^13.
    #[test]
    fn ishigami_indices_are_recovered_within_the_bootstrap_interval() {
        let (a, b) = (7.0f64, 0.1f64);
        let v1 = 0.5 * (1.0 + b * PI.powi(4) / 5.0).powi(2);
        let v2 = a * a / 8.0;
        let v13 = b * b * PI.powi(8) * (1.0 / 18.0 - 1.0 / 50.0);
        let v = v1 + v2 + v13;
        let s1 = [v1 / v, v2 / v, 0.0];
        let st = [(v1 + v13) / v, v2 / v, v13 / v];
        let d = sobol(3, 1 << 13, 11);
        let y: Vec<f64> =
            d.points.iter().map(|u| ishigami(&u.iter().map(|&t| -PI + 2.0 * PI * t).collect::<Vec<_>>())).collect();
        let idx = sobol_indices(&d, &y, Bootstrap { seed: 5, ..Default::default() });
        for j in 0..3 {
            let (e1, et) = (idx[j].s1, idx[j].st);
            assert!(e1.lo <= s1[j] && s1[j] <= e1.hi, "S1[{j}] = {s1:?} vs {e1:?}");
            assert!(et.lo <= st[j] && st[j] <= et.hi, "ST[{j}] = {st:?} vs {et:?}");
            // The intervals are informative (not the whole unit interval).
            assert!(e1.hi - e1.lo < 0.1 && et.hi - et.lo < 0.1, "{e1:?} {et:?}");
        }
    }

    /// A linear model y = Σ c_i x_i, x_i uniform on [lo_i, hi_i]: every elementary effect is
    /// c_i (hi_i − lo_i), so μ = that, μ* = its magnitude and σ = 0.
    #[test]
    fn linear_model_morris_mu_star_is_coefficient_times_range() {
        let c = [3.0, -2.0, 0.5, 0.0];
        let lo = [0.0, 10.0, -1.0, 5.0];
        let hi = [2.0, 20.0, 1.0, 6.0];
        let d = morris(4, 4, 30, 9);
        let y: Vec<f64> =
            d.points.iter().map(|u| (0..4).map(|i| c[i] * (lo[i] + u[i] * (hi[i] - lo[i]))).sum()).collect();
        let idx = morris_indices(&d, &y, Bootstrap::default());
        for i in 0..4 {
            let want = c[i] * (hi[i] - lo[i]);
            assert!((idx[i].mu.value - want).abs() < 1e-9 * want.abs().max(1.0), "{i}: {:?}", idx[i]);
            assert!((idx[i].mu_star.value - want.abs()).abs() < 1e-9 * want.abs().max(1.0));
            assert!(idx[i].sigma.value.abs() < 1e-9 * want.abs().max(1.0));
        }
    }

    /// Y = g(x) + e with e independent of x: the share is Var(e) / (Var g + Var e).
    #[test]
    fn replicate_share_recovers_a_known_noise_fraction() {
        let mut rng = rng_from_seed(3);
        // g uniform on the points with Var g = 1/12 · 4 = 1/3; e ~ U(−1, 1): Var e = 1/3.
        let y: Vec<Vec<f64>> = (0..400)
            .map(|p| {
                let g = 2.0 * (p as f64 + 0.5) / 400.0;
                (0..8).map(|_| g + 2.0 * uniform01(&mut rng) - 1.0).collect()
            })
            .collect();
        let s = replicate_share(&y, Bootstrap::default()).unwrap();
        assert!(s.lo <= 0.5 && 0.5 <= s.hi, "{s:?}");
        assert!((s.value - 0.5).abs() < 0.05, "{s:?}");
    }
}
