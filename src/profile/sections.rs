//! Sub-section means and quantisation to levels (paper, "Simplified case study": 0.5 m
//! sub-sections, 6 thickness levels; docs/model.md §2).
//!
//! ## Sub-sections (boundary handling)
//!
//! Samples are given for a stretch that starts at x = 0 with spacing dx; sample i lies at
//! x_i = i·dx and stands for the road [x_i, x_i + dx). Sub-section j is the half-open interval
//! [j·s, (j+1)·s) of length s; sample i belongs to sub-section ⌊x_i/s + 1e-9⌋ (the 1e-9 snap puts a
//! sample lying on a boundary up to rounding, e.g. 15·0.1 = 1.5000000000000002, into the
//! sub-section that starts there). The number of sub-sections is ⌈n·dx/s − 1e-9⌉; if n·dx is not
//! a multiple of s the last sub-section is partial and averages the samples it has. Example:
//! 1000 samples at 0.1 m, s = 0.5 m → 200 sub-sections of exactly 5 samples each.
//!
//! ## Levels
//!
//! Default (the only method here): N levels equally spaced between the minimum and maximum
//! sub-section means, level ℓ = min + ℓ·(max − min)/(N − 1), ℓ = 0 … N−1 (both extremes are
//! levels); each sub-section takes the nearest level (a mean exactly halfway goes to the upper
//! level). With N = 1, or when all means are equal, there is one level whose value is the average
//! of the sub-section means.

use crate::{Error, Result};

/// Default sub-section length (m).
pub const DEFAULT_SUBSECTION_M: f64 = 0.5;
/// Default number of thickness levels.
pub const DEFAULT_LEVELS: usize = 6;

/// Boundary snap used when assigning samples to sub-sections.
const SNAP: f64 = 1e-9;

/// The sub-section (0-based) that sample `i` at spacing `dx_m` belongs to, for sub-sections of
/// length `subsection_m` (see the module doc).
pub fn subsection_of(i: usize, dx_m: f64, subsection_m: f64) -> usize {
    (i as f64 * dx_m / subsection_m + SNAP).floor() as usize
}

/// Number of sub-sections covering `n` samples at `dx_m`: ⌈n·dx/s − 1e-9⌉.
pub fn subsection_count(n: usize, dx_m: f64, subsection_m: f64) -> usize {
    ((n as f64 * dx_m / subsection_m - SNAP).ceil() as usize).max(usize::from(n > 0))
}

/// Means of `values` (sample i at x = i·dx) over consecutive sub-sections of length
/// `subsection_m`. Errors on empty or non-finite input, dx ≤ 0, or s < dx (a sub-section must hold
/// at least one sample).
pub fn subsection_means(values: &[f64], dx_m: f64, subsection_m: f64) -> Result<Vec<f64>> {
    if values.is_empty() {
        return Err(Error::input("sub-sections", "values", "no samples given", None));
    }
    if !(dx_m.is_finite() && dx_m > 0.0 && subsection_m.is_finite() && subsection_m >= dx_m * (1.0 - SNAP)) {
        return Err(Error::input(
            "sub-sections",
            "subsection_m",
            format!("need dx > 0 and sub-section length ≥ dx, got dx {dx_m} m, sub-section {subsection_m} m"),
            Some("the paper uses 0.5 m sub-sections on a 0.1 m grid"),
        ));
    }
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(Error::input(
            "sub-sections",
            format!("values[{i}]"),
            format!("value must be finite, got {}", values[i]),
            None,
        ));
    }
    let m = subsection_count(values.len(), dx_m, subsection_m);
    let mut sum = vec![0.0; m];
    let mut cnt = vec![0usize; m];
    for (i, &v) in values.iter().enumerate() {
        let j = subsection_of(i, dx_m, subsection_m).min(m - 1);
        sum[j] += v;
        cnt[j] += 1;
    }
    Ok(sum.iter().zip(&cnt).map(|(s, &c)| s / c as f64).collect())
}

/// Quantised sub-sections: the level values and each sub-section's level.
#[derive(Debug, Clone, PartialEq)]
pub struct Levels {
    /// Level values, ascending (m for thickness).
    pub values: Vec<f64>,
    /// Level index (into `values`) of every sub-section.
    pub index: Vec<usize>,
    /// The unquantised sub-section means.
    pub means: Vec<f64>,
}

impl Levels {
    /// The quantised value of sub-section `j`.
    pub fn value_of(&self, j: usize) -> f64 {
        self.values[self.index[j]]
    }
    /// The quantised value of every sub-section.
    pub fn quantized(&self) -> Vec<f64> {
        self.index.iter().map(|&l| self.values[l]).collect()
    }
}

/// Quantises sub-section `means` to `n_levels` equally spaced levels between their minimum and
/// maximum (see the module doc). Errors on empty or non-finite input, `n_levels == 0`, or a
/// mean ≤ 0 (these are thicknesses: a non-positive layer is not a pavement).
pub fn quantize_levels(means: &[f64], n_levels: usize) -> Result<Levels> {
    if means.is_empty() {
        return Err(Error::input("levels", "means", "no sub-section means given", None));
    }
    if n_levels == 0 {
        return Err(Error::input(
            "levels",
            "levels",
            "number of levels must be ≥ 1, got 0",
            Some("the paper uses 6 thickness levels"),
        ));
    }
    if let Some(i) = means.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
        return Err(Error::input(
            "levels",
            format!("means[{i}]"),
            format!("sub-section thickness must be finite and > 0, got {}", means[i]),
            Some("lower the thickness coefficient of variation or raise the mean"),
        ));
    }
    let lo = means.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = means.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if n_levels == 1 || hi == lo {
        let avg = if hi == lo { lo } else { means.iter().sum::<f64>() / means.len() as f64 };
        return Ok(Levels { values: vec![avg], index: vec![0; means.len()], means: means.to_vec() });
    }
    let step = (hi - lo) / (n_levels - 1) as f64;
    let values: Vec<f64> = (0..n_levels).map(|l| if l == n_levels - 1 { hi } else { lo + l as f64 * step }).collect();
    let index = means.iter().map(|&m| (((m - lo) / step).round() as usize).min(n_levels - 1)).collect();
    Ok(Levels { values, index, means: means.to_vec() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subsection_means_average_five_points_each() {
        let v: Vec<f64> = (0..1000).map(|i| i as f64).collect();
        let m = subsection_means(&v, 0.1, 0.5).unwrap();
        assert_eq!(m.len(), 200);
        // sub-section j holds samples 5j … 5j+4, mean 5j + 2
        for (j, mj) in m.iter().enumerate() {
            assert_eq!(*mj, 5.0 * j as f64 + 2.0, "j {j}");
        }
        // boundary sample 15 (x = 1.5000000000000002) opens sub-section 3
        assert_eq!(subsection_of(15, 0.1, 0.5), 3);
        assert_eq!(subsection_of(14, 0.1, 0.5), 2);
    }

    #[test]
    fn partial_last_subsection_and_bad_inputs() {
        let m = subsection_means(&[1.0; 12], 0.1, 0.5).unwrap();
        assert_eq!(m.len(), 3);
        assert!(subsection_means(&[], 0.1, 0.5).is_err());
        assert!(subsection_means(&[1.0], 0.1, 0.05).is_err());
        assert!(subsection_means(&[1.0, f64::NAN], 0.1, 0.5).is_err());
    }

    #[test]
    fn levels_are_equally_spaced_and_nearest() {
        let means = [0.20, 0.30, 0.215, 0.247, 0.2999, 0.26];
        let l = quantize_levels(&means, 6).unwrap();
        let expect = [0.20, 0.22, 0.24, 0.26, 0.28, 0.30];
        for (a, b) in l.values.iter().zip(expect) {
            assert!((a - b).abs() < 1e-15);
        }
        assert_eq!(l.index, vec![0, 5, 1, 2, 5, 3]);
        assert!((l.value_of(3) - 0.24).abs() < 1e-15);
        // brute force: every sub-section's level is a nearest level
        for (j, &m) in means.iter().enumerate() {
            let d = (l.value_of(j) - m).abs();
            assert!(l.values.iter().all(|v| (v - m).abs() >= d - 1e-15));
        }
    }

    #[test]
    fn one_level_or_equal_means_do_not_divide_by_zero() {
        let l = quantize_levels(&[0.2, 0.3], 1).unwrap();
        assert_eq!(l.values.len(), 1);
        assert!((l.values[0] - 0.25).abs() < 1e-15);
        let l = quantize_levels(&[0.2; 7], 6).unwrap();
        assert_eq!(l.values, vec![0.2]);
        assert_eq!(l.index, vec![0; 7]);
        assert!(quantize_levels(&[0.2, -0.01], 6).is_err());
        assert!(quantize_levels(&[0.2, 0.0], 6).is_err());
        assert!(quantize_levels(&[0.2], 0).is_err());
    }
}
