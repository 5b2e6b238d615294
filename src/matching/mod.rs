//! History matching: which settings of a study's open inputs are consistent with observed
//! numbers (here the paper's printed and implied results), rather than which single setting
//! fits best. A design's points are evaluated on common-random-number replicates; each
//! target's implausibility ([`implausibility`]) rules points out; the surviving region is
//! sampled again in waves ([`waves`]) until it stops shrinking — or is empty, which says the
//! targets cannot be met together by any setting of those inputs (a structural difference,
//! not a reading).

pub mod emulator;
pub mod implausibility;
pub mod report;
pub mod study;
pub mod targets;
pub mod waves;

#[cfg(test)]
mod tests {
    use super::implausibility::{not_ruled_out, target_fit, Rule, Sample, TargetFit, Uncertainty};
    use super::waves::{next_wave, sobol_points, Region, TargetSurface};
    use crate::rng::{rng_from_seed, uniform01, StreamRng};

    /// A standard normal draw (Box–Muller).
    fn normal(rng: &mut StreamRng) -> f64 {
        let (u, v) = (uniform01(rng).max(1e-300), uniform01(rng));
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }

    /// A noisy simulator of two inputs with two outputs: f(x) + ε, ε ~ N(0, σ²) per replicate,
    /// the replicate's noise drawn from (seed, replicate) so every point shares it (common
    /// random numbers, as wlppm's replicates share their roads).
    fn simulate(x: &[f64], replicate: u64, seed: u64) -> [f64; 2] {
        let mut rng = rng_from_seed(seed ^ replicate.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let f = [3.0 * x[0] + x[1] * x[1], (3.0 * x[1]).sin() + x[0] * x[1]];
        [f[0] + 0.05 * normal(&mut rng), f[1] + 0.05 * normal(&mut rng)]
    }

    fn fits(x: &[f64], z: &[f64; 2], reps: u64, seed: u64, u: &Uncertainty) -> Vec<TargetFit> {
        let runs: Vec<[f64; 2]> = (0..reps).map(|r| simulate(x, r, seed)).collect();
        (0..2)
            .map(|t| target_fit(z[t], &runs.iter().map(|y| Sample::Value(y[t])).collect::<Vec<_>>(), u, 3.0))
            .collect()
    }

    fn kept(x: &[f64], z: &[f64; 2], reps: u64, seed: u64, u: &Uncertainty) -> bool {
        let i: Vec<f64> = fits(x, z, reps, seed, u).iter().map(|f| f.score).collect();
        not_ruled_out(&i, Rule::Max, 3.0)
    }

    /// A wave: every point's fits, its kept flags, and the region its emulators leave.
    fn wave(points: &[Vec<f64>], z: &[f64; 2], reps: u64, seed: u64, u: &Uncertainty) -> (Vec<bool>, Region) {
        let all: Vec<Vec<TargetFit>> = points.iter().map(|x| fits(x, z, reps, seed, u)).collect();
        let kept =
            all.iter().map(|f| not_ruled_out(&f.iter().map(|t| t.score).collect::<Vec<_>>(), Rule::Max, 3.0)).collect();
        let targets = (0..2)
            .map(|t| {
                let means: Vec<f64> = all.iter().map(|f| f[t].mean).collect();
                let vars: Vec<f64> = all.iter().map(|f| f[t].variance).collect();
                TargetSurface::fit(z[t], *u, points, &means, &vars).unwrap()
            })
            .collect();
        (kept, Region { targets, rule: Rule::Max, cutoff: 3.0 })
    }

    /// The acceptance test of history matching on a synthetic simulator with a known answer:
    /// targets are one realization of the simulator at x* = (0.3, 0.7) (as the paper's numbers
    /// are one realization of its model). Over 20 seeds the region each wave leaves to search
    /// (the share of fresh space-filling points its emulators keep) shrinks from the first wave
    /// to the second, and the true point stays in it whenever its own implausibility does not
    /// rule it out. How often the truth's own implausibility exceeds the cut-off is a
    /// probability (an atypical observation), checked against its nominal value in the next
    /// test.
    #[test]
    fn two_waves_shrink_the_region_and_never_rule_out_the_truth() {
        let truth = [0.3, 0.7];
        let u = Uncertainty { observation_sd: 0.0, discrepancy_sd: 0.02, single_realization: true };
        let reps = 8;
        let probe = sobol_points(2, 20_000, 4096, 77);
        let region = |r: &[Region]| next_wave(&probe, r, usize::MAX).len() as f64 / probe.len() as f64;
        let truth_in = |r: &[Region]| next_wave(&[truth.to_vec()], r, 1) == vec![0];
        let mut lost = 0;
        for seed in 0..20u64 {
            // The observation: one realization, from a replicate stream the design does not use.
            let z = simulate(&truth, 1_000 + seed, seed);
            let own = kept(&truth, &z, reps, seed, &u);
            lost += usize::from(!own);
            let p1 = sobol_points(2, 0, 64, seed);
            let (k1, r1) = wave(&p1, &z, reps, seed, &u);
            let v1 = region(std::slice::from_ref(&r1));
            assert!(truth_in(std::slice::from_ref(&r1)) || !own, "seed {seed}: wave 1 lost the truth");
            let candidates = sobol_points(2, 64, 4096, seed);
            let chosen = next_wave(&candidates, std::slice::from_ref(&r1), 64);
            assert_eq!(chosen.len(), 64, "seed {seed}: too few candidates in the region");
            let p2: Vec<Vec<f64>> = chosen.iter().map(|&c| candidates[c].clone()).collect();
            let (k2, r2) = wave(&p2, &z, reps, seed, &u);
            let both = [r1, r2];
            let v2 = region(&both);
            assert!(truth_in(&both) || !own, "seed {seed}: wave 2 lost the truth");
            let n_kept = |k: &[bool]| k.iter().filter(|&&k| k).count();
            assert!(n_kept(&k2) > n_kept(&k1), "seed {seed}: wave 2 did not refocus");
            assert!(v2 < v1 && v1 < 0.5, "seed {seed}: region {v1} after wave 1, {v2} after wave 2");
        }
        assert!(lost <= 1, "the truth's own implausibility ruled it out in {lost} of 20 seeds");
    }

    /// The truth's false rule-out rate is the three-sigma rule's tail, although each point's
    /// variance is estimated from 8 replicates: over 4 000 independent observations of the
    /// simulator at x* (each with its own 8 replicates), the truth is ruled out by the
    /// Student-t-scaled score in about 2 × 0.27 % of them (two targets), while comparing the raw
    /// I with 3 would rule it out several times as often.
    #[test]
    fn the_truth_is_ruled_out_at_the_nominal_rate_despite_estimated_variances() {
        let truth = [0.3, 0.7];
        let u = Uncertainty { observation_sd: 0.0, discrepancy_sd: 0.02, single_realization: true };
        let (trials, reps) = (4000u64, 8);
        let (mut scored, mut raw) = (0, 0);
        for t in 0..trials {
            let seed = 7_000_000 + t;
            let z = simulate(&truth, 1_000, seed);
            let f = fits(&truth, &z, reps, seed, &u);
            scored += usize::from(f.iter().any(|f| f.score >= 3.0));
            raw += usize::from(f.iter().any(|f| f.implausibility >= 3.0));
        }
        // Nominal: 1 − (1 − 0.0027)² ≈ 0.54 %, 21.6 of 4 000; P(Binomial(4000, 0.0054) > 40) < 1e-4.
        assert!(scored <= 40, "the scaled rule ruled the truth out {scored} times in {trials}");
        assert!(raw > 2 * scored.max(10), "raw I ≥ 3: {raw}, scaled: {scored}");
    }
}
