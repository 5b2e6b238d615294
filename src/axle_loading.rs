//! Per-axle loading of the pavement by a multi-axle vehicle: the response history at a point is
//! the superposition of every axle's force times the influence function at that axle's distance,
//! and it is reduced to cycles per pass by peaks per axle or by rainflow (issue 15; paper,
//! "Pavement primary response model" and "Pavement deterioration models").
//!
//! ## Superposition
//!
//! All axles run along the same wheel path. At time step `m` axle `i` is at road sample
//! `p_i(m) = first_index[i] + m` and carries `F_i(m)` ([`crate::vehicle::AxleForces`]); the
//! response at sample `j` is
//!
//! ```text
//! R_j(m) = Σ_i F_i(m) · I(j − p_i(m)),      I(±k) = half[k] for k < half.len(), 0 beyond
//! ```
//!
//! (linear elasticity: responses of simultaneous loads add). Between closely spaced axles the
//! history need not return to zero: a tandem's second peak starts from the first one's tail.
//!
//! ## Cycle counting per pass
//!
//! - [`AxleCounting::PeakPerAxle`] (the paper's one-cycle-per-load method, per axle): axle `i`
//!   owns the time steps at which it is the axle nearest to the point (ties to the front-most);
//!   it contributes one cycle at the largest value of the superposed history within them. With
//!   one axle this is the paper's peak `max_ξ F(ξ)·I(x − ξ)` ([`crate::damage::peak_response`]).
//! - [`AxleCounting::Rainflow`]: the whole superposed history by rainflow
//!   ([`crate::damage::rainflow`], ASTM E1049-85), each cycle at its range.

use serde::{Deserialize, Serialize};

use crate::damage::{rainflow, RainflowCycle};
use crate::vehicle::pitch_plane_sim::MAX_AXLES;
use crate::vehicle::AxleForces;

/// How one pass's superposed history becomes cycles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AxleCounting {
    /// One cycle per axle at the peak of the superposed history while that axle is nearest.
    #[default]
    PeakPerAxle,
    /// Rainflow counting of the whole superposed history.
    Rainflow,
}

/// The influence function at offset `k` samples (symmetric, zero beyond its length).
#[inline]
fn influence(half: &[f64], k: i64) -> f64 {
    half.get(k.unsigned_abs() as usize).copied().unwrap_or(0.0)
}

/// The time steps during which some axle is within the influence function's reach of sample `j`
/// (half-open, clipped to the run).
pub fn history_range(forces: &AxleForces, half_len: usize, j: usize) -> std::ops::Range<usize> {
    let steps = forces.steps() as i64;
    let reach = half_len as i64 - 1;
    let (mut lo, mut hi) = (i64::MAX, i64::MIN);
    for &f in &forces.first_index {
        let c = j as i64 - f as i64; // step at which this axle is over the point
        lo = lo.min(c - reach);
        hi = hi.max(c + reach + 1);
    }
    let lo = lo.clamp(0, steps) as usize;
    let hi = hi.clamp(0, steps) as usize;
    lo..hi.max(lo)
}

/// The superposed response history `R_j(m)` over [`history_range`], written into `out`.
pub fn response_history(forces: &AxleForces, half: &[f64], j: usize, out: &mut Vec<f64>) {
    out.clear();
    for m in history_range(forces, half.len(), j) {
        let mut r = 0.0;
        for (f, &first) in forces.forces_n.iter().zip(&forces.first_index) {
            r += f[m] * influence(half, j as i64 - (first + m) as i64);
        }
        out.push(r);
    }
}

/// The axle nearest to sample `j` at step `m` (ties to the lower index, the front-most when
/// axles are listed front to back).
fn nearest_axle(forces: &AxleForces, j: usize, m: usize) -> usize {
    let mut best = (i64::MAX, 0);
    for (i, &f) in forces.first_index.iter().enumerate() {
        let d = (j as i64 - (f + m) as i64).abs();
        if d < best.0 {
            best = (d, i);
        }
    }
    best.1
}

/// Per-axle peaks of the superposed history at sample `j` (one value per axle, in axle order;
/// −∞ for an axle that never comes within reach of the point during the run).
pub fn peaks_per_axle(forces: &AxleForces, half: &[f64], j: usize, history: &mut Vec<f64>) -> Vec<f64> {
    response_history(forces, half, j, history);
    let range = history_range(forces, half.len(), j);
    let mut peaks = vec![f64::NEG_INFINITY; forces.first_index.len()];
    for (r, m) in history.iter().zip(range) {
        let i = nearest_axle(forces, j, m);
        if *r > peaks[i] {
            peaks[i] = *r;
        }
    }
    peaks
}

/// Miner damage of one pass at sample `j`: Σ over the cycles of `damage_per_cycle(level)`,
/// counted as `counting` says (levels ≤ 0 do no damage).
pub fn pass_damage(
    forces: &AxleForces,
    half: &[f64],
    j: usize,
    counting: AxleCounting,
    damage_per_cycle: impl Fn(f64) -> f64,
    history: &mut Vec<f64>,
    cycles: &mut Vec<RainflowCycle>,
) -> f64 {
    match counting {
        AxleCounting::PeakPerAxle => {
            peaks_per_axle(forces, half, j, history).into_iter().filter(|&p| p > 0.0).map(&damage_per_cycle).sum()
        }
        AxleCounting::Rainflow => {
            response_history(forces, half, j, history);
            rainflow(history, cycles);
            cycles.iter().filter(|c| c.range > 0.0).map(|c| c.count * damage_per_cycle(c.range)).sum()
        }
    }
}

/// Which axle is nearest to a point, as a function of `u = j − m` (the road sample that is
/// under the reference of the run's first sample at step `m`): axle `i` is over sample `j` when
/// `u = first_index[i]`, so the owner depends on `u` only and is tabulated once per run
/// geometry (ties to the lower index, as [`peaks_per_axle`]).
#[derive(Debug, Clone, Default)]
pub struct AxleOwners {
    lo: i64,
    owner: Vec<u8>,
    /// Per axle, the interval of `u` it owns (unbounded at the run's ends).
    owned: Vec<(i64, i64)>,
    /// `gap[a][b]`: the least distance (samples) from axle `b` to a `u` that axle `a` owns.
    gap: Vec<Vec<usize>>,
}

impl AxleOwners {
    /// The table for axles at `first_index`, over every `u` within `reach` samples of an axle.
    pub fn new(first_index: &[usize], reach: usize) -> Self {
        let lo = first_index.iter().copied().min().unwrap_or(0) as i64 - reach as i64;
        let hi = first_index.iter().copied().max().unwrap_or(0) as i64 + reach as i64;
        let owner = (lo..=hi)
            .map(|u| {
                let mut best = (i64::MAX, 0u8);
                for (i, &f) in first_index.iter().enumerate() {
                    let d = (u - f as i64).abs();
                    if d < best.0 {
                        best = (d, i as u8);
                    }
                }
                best.1
            })
            .collect::<Vec<u8>>();
        let na = first_index.len();
        let mut owned = vec![(i64::MAX, i64::MIN); na];
        for (k, &a) in owner.iter().enumerate() {
            let u = lo + k as i64;
            let o = &mut owned[a as usize];
            *o = (o.0.min(u), o.1.max(u));
        }
        // The axles owning the table's ends own everything beyond them.
        if let (Some(&first), Some(&last)) = (owner.first(), owner.last()) {
            owned[first as usize].0 = i64::MIN;
            owned[last as usize].1 = i64::MAX;
        }
        let gap = (0..na)
            .map(|a| {
                (0..na)
                    .map(|b| {
                        let (l, h) = owned[a];
                        let f = first_index[b] as i64;
                        if f < l {
                            (l - f) as usize
                        } else if f > h {
                            (f - h) as usize
                        } else {
                            0
                        }
                    })
                    .collect()
            })
            .collect();
        AxleOwners { lo, owner, owned, gap }
    }

    /// The nearest axle for `u = j − m` (clamped to the table's ends, where the end axles own).
    #[inline]
    pub fn at(&self, u: i64) -> usize {
        let k = (u - self.lo).clamp(0, self.owner.len() as i64 - 1);
        self.owner[k as usize] as usize
    }
}

/// Influence functions of one axle at one point: its own sub-section's, or a blend
/// `w·own + (1 − w)·other` with the neighbouring sub-section's.
#[derive(Debug, Clone, Copy)]
pub struct AxleFunction<'a> {
    /// The own sub-section's half function.
    pub own: &'a [f64],
    /// The neighbour's half function (ignored when `w ≥ 1`).
    pub other: &'a [f64],
    /// Weight of `own`.
    pub w: f64,
}

impl AxleFunction<'_> {
    fn len(&self) -> usize {
        if self.w >= 1.0 {
            self.own.len()
        } else {
            self.own.len().max(self.other.len())
        }
    }

    #[inline(always)]
    fn at(&self, k: usize) -> f64 {
        if self.w >= 1.0 {
            self.own[k]
        } else {
            let v = |h: &[f64]| h.get(k).copied().unwrap_or(0.0);
            self.w * v(self.own) + (1.0 - self.w) * v(self.other)
        }
    }
}

/// The superposed history at sample `j` with a function per axle (tyres and sub-sections may
/// differ between axles): `out[m − start] = Σ_i F_i(m)·I_i(j − first_i − m)` over the steps at
/// which some axle is within its function's reach; returns that step range. The sum at each step
/// runs in axle order from 0, as [`response_history`] (the same numbers for equal functions).
pub fn superposed_history(
    forces: &AxleForces,
    fns: &[AxleFunction<'_>],
    j: usize,
    out: &mut Vec<f64>,
) -> std::ops::Range<usize> {
    let steps = forces.steps() as i64;
    let (mut lo, mut hi) = (i64::MAX, i64::MIN);
    for (&f, g) in forces.first_index.iter().zip(fns) {
        let c = j as i64 - f as i64;
        let reach = g.len() as i64 - 1;
        lo = lo.min(c - reach);
        hi = hi.max(c + reach + 1);
    }
    let lo = lo.clamp(0, steps) as usize;
    let hi = (hi.clamp(0, steps) as usize).max(lo);
    out.clear();
    out.resize(hi - lo, 0.0);
    for ((force, &f), g) in forces.forces_n.iter().zip(&forces.first_index).zip(fns) {
        let c = j as i64 - f as i64;
        let reach = g.len() as i64 - 1;
        let m0 = (c - reach).max(lo as i64);
        let m1 = (c + reach + 1).min(hi as i64);
        for m in m0..m1 {
            let k = (c - m).unsigned_abs() as usize;
            out[m as usize - lo] += force[m as usize] * g.at(k);
        }
    }
    lo..hi
}

/// The per-axle peaks of a superposed history over `range` (from [`superposed_history`]) at
/// sample `j`, written into `peaks` (−∞ for an axle that owns no step of the range).
pub fn peaks_of_history(
    history: &[f64],
    range: std::ops::Range<usize>,
    j: usize,
    owners: &AxleOwners,
    peaks: &mut [f64],
) {
    peaks.iter_mut().for_each(|p| *p = f64::NEG_INFINITY);
    for (r, m) in history.iter().zip(range) {
        let i = owners.at(j as i64 - m as i64);
        if *r > peaks[i] {
            peaks[i] = *r;
        }
    }
}

/// An upper bound on each axle's force over any range of time steps, in O(1) per query: the
/// largest force of the blocks of [`FORCE_BLOCK`] steps that the range touches (a sparse table
/// over the blocks: level `l` holds the maxima of `2^l` consecutive blocks). It lets the peak
/// search bound an axle's remaining products by the forces near that axle's own window rather
/// than by the run's largest force (a dynamic force varies by tens of per cent along a road, so
/// the global bound kept searches going long after nothing nearby could win). Blocks keep the
/// table small: it is rebuilt for every vehicle and slice, also where the memo leaves little
/// else to do.
#[derive(Debug, Clone, Default)]
pub struct ForceMaxima {
    /// `levels[a][l][k]` = max of axle `a`'s forces over blocks `k .. k + 2^l`.
    levels: Vec<Vec<Vec<f64>>>,
}

/// Steps per block of [`ForceMaxima`].
pub const FORCE_BLOCK: usize = 8;

impl ForceMaxima {
    /// The table of `forces` (reusing this one's storage).
    pub fn rebuild(&mut self, forces: &AxleForces) {
        let steps = forces.steps();
        let blocks = steps.div_ceil(FORCE_BLOCK).max(1);
        let depth = (usize::BITS - blocks.leading_zeros()) as usize;
        self.levels.resize(forces.forces_n.len(), Vec::new());
        for (levels, f) in self.levels.iter_mut().zip(&forces.forces_n) {
            levels.resize(depth, Vec::new());
            levels[0].clear();
            levels[0]
                .extend(f[..steps].chunks(FORCE_BLOCK).map(|c| c.iter().fold(f64::NEG_INFINITY, |m, &x| m.max(x))));
            for l in 1..depth {
                let (done, rest) = levels.split_at_mut(l);
                let (prev, cur) = (&done[l - 1], &mut rest[0]);
                let half = 1 << (l - 1);
                cur.clear();
                cur.extend((0..=blocks - (1 << l)).map(|k| prev[k].max(prev[k + half])));
            }
        }
    }

    /// The table of `forces`.
    pub fn new(forces: &AxleForces) -> Self {
        let mut t = ForceMaxima::default();
        t.rebuild(forces);
        t
    }

    /// At least the largest force of axle `a` over steps `lo ..= hi` (`lo ≤ hi` < steps): the
    /// largest over the blocks they touch.
    #[inline]
    pub fn max(&self, a: usize, lo: usize, hi: usize) -> f64 {
        let (kl, kh) = (lo / FORCE_BLOCK, hi / FORCE_BLOCK);
        let l = (usize::BITS - 1 - (kh - kl + 1).leading_zeros()) as usize;
        let v = &self.levels[a][l];
        v[kl].max(v[kh + 1 - (1 << l)])
    }
}

/// [`peaks_of_history`] of [`superposed_history`] without building the whole history: the same
/// numbers (each `R(m)` is summed in the same order), found by walking outward from the step at
/// which each axle is over the point and stopping once nothing further in its owned steps can
/// beat the best so far.
///
/// The bound on `R(m)` at `k` or more steps from axle `a`'s own position, over the steps `W_a`
/// that `a` owns, is `F_a·cap_a(k) + Σ_{b≠a} F_b·cap_b(g_ab)`: `cap` is a tail bound of the
/// positive part of each axle's function (`caps[i]`, blended as `fns[i]`, e.g.
/// [`crate::damage::tail_cap`]), `F_b` a bound on axle `b`'s force over `W_a` (the largest of
/// the [`ForceMaxima`] blocks `W_a` touches; forces are ≥ 0) and `g_ab` the least distance of
/// axle `b` from any step `a` owns ([`AxleOwners`]).
/// The test carries a relative margin of 1e-12 for the different order of the bound's sum, so a
/// skipped step never holds a larger value. Axles whose function cannot reach `W_a` are left out
/// of its sums (they add nothing there).
#[allow(clippy::too_many_arguments)]
pub fn peaks_bounded(
    forces: &AxleForces,
    fns: &[AxleFunction<'_>],
    caps: &[AxleFunction<'_>],
    force_max: &ForceMaxima,
    j: usize,
    owners: &AxleOwners,
    peaks: &mut [f64],
) {
    let steps = forces.steps() as i64;
    let na = forces.first_index.len();
    // Per axle: the step at which it is over the point, and its function's length (no
    // allocation: this runs twice per point, vehicle and slice).
    let (mut c, mut len) = ([0i64; MAX_AXLES], [0i64; MAX_AXLES]);
    for a in 0..na {
        c[a] = j as i64 - forces.first_index[a] as i64;
        len[a] = fns[a].len() as i64;
    }
    // The history's range (as `superposed_history`): steps at which some axle is within reach.
    let (mut lo, mut hi) = (i64::MAX, i64::MIN);
    for a in 0..na {
        lo = lo.min(c[a] - (len[a] - 1));
        hi = hi.max(c[a] + len[a]);
    }
    let (lo, hi) = (lo.clamp(0, steps), hi.clamp(0, steps).max(lo.clamp(0, steps)));
    for a in 0..na {
        // Steps a owns: u = j − m in owned[a].
        let (ul, uh) = owners.owned[a];
        let m_lo = if uh == i64::MAX { lo } else { (j as i64 - uh).max(lo) };
        let m_hi = if ul == i64::MIN { hi - 1 } else { (j as i64 - ul).min(hi - 1) };
        let mut best = f64::NEG_INFINITY;
        if m_lo > m_hi {
            peaks[a] = best;
            continue;
        }
        // The axles whose function reaches a step of W_a, in axle order (the order of the sum).
        let (mut near, mut n_near) = ([0usize; MAX_AXLES], 0);
        let mut others = 0.0;
        for b in 0..na {
            let g = owners.gap[a][b];
            if (g as i64) < len[b] {
                near[n_near] = b;
                n_near += 1;
            }
            if b != a && g < caps[b].len() {
                others += force_max.max(b, m_lo as usize, m_hi as usize) * caps[b].at(g);
            }
        }
        let near = &near[..n_near];
        let r_at = |m: i64| -> f64 {
            let mut r = 0.0;
            for &b in near {
                let k = (c[b] - m).unsigned_abs() as usize;
                if (k as i64) < len[b] {
                    r += forces.forces_n[b][m as usize] * fns[b].at(k);
                }
            }
            r
        };
        let f_a = force_max.max(a, m_lo as usize, m_hi as usize);
        let ca = c[a];
        let reach = (ca - m_lo).max(m_hi - ca).max(0);
        let mut k = 0i64;
        while k <= reach {
            if k > 0 {
                let cap = if (k as usize) < caps[a].len() { caps[a].at(k as usize) } else { 0.0 };
                if (f_a * cap + others) * (1.0 + 1e-12) <= best {
                    break;
                }
            }
            for m in [ca + k, ca - k] {
                if m >= m_lo && m <= m_hi && (k > 0 || m == ca + k) {
                    let r = r_at(m);
                    if r > best {
                        best = r;
                    }
                }
                if k == 0 {
                    break;
                }
            }
            k += 1;
        }
        peaks[a] = best;
    }
}

/// `Σ_i Σ_k F_i·I_i` at sample `j`, each axle's force by road position convolved with its own
/// function ([`crate::damage::convolve_at`]; linear, so the superposition of the axles' results);
/// with a blend, `w·(conv_own/λ_own) + (1 − w)·(conv_other/λ_other)` per axle.
pub fn convolution_sum(forces: &AxleForces, fns: &[AxleFunction<'_>], j: usize, lambda: (f64, f64)) -> f64 {
    let mut sum = 0.0;
    for ((force, &f), g) in forces.forces_n.iter().zip(&forces.first_index).zip(fns) {
        let Some(c) = j.checked_sub(f) else { continue };
        sum += if g.w >= 1.0 {
            crate::damage::convolve_at(force, g.own, c) / lambda.0
        } else {
            let (a, b) = crate::damage::convolve_pair_at(force, g.own, g.other, c);
            g.w * (a / lambda.0) + (1.0 - g.w) * (b / lambda.1)
        };
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::damage::peak_response;

    fn one_axle(force: Vec<f64>) -> AxleForces {
        AxleForces { first_index: vec![0], forces_n: vec![force] }
    }

    #[test]
    fn one_axle_peak_is_the_papers_peak() {
        // Oracle: damage::peak_response (the single-wheel peak of F·I used by the whole-life loop).
        let force: Vec<f64> = (0..300).map(|i| 4e4 + 5e3 * (i as f64 * 0.37).sin()).collect();
        let half: Vec<f64> = (0..25).map(|k| (-(k as f64) * 0.2).exp() * (1.0 - 0.05 * k as f64)).collect();
        let f = one_axle(force.clone());
        let mut h = Vec::new();
        for j in [30, 100, 250] {
            let p = peaks_per_axle(&f, &half, j, &mut h);
            assert_eq!(p[0], peak_response(&force, &half, j), "j = {j}");
        }
    }

    #[test]
    fn tandem_superposes_and_counts_two_peaks() {
        // Two equal static axles 8 samples apart over a triangular influence function of reach
        // 6: the history between them dips to 0 only where neither reaches; peaks = W·I(0).
        let steps = 60;
        let w = 1e4;
        let f = AxleForces { first_index: vec![20, 12], forces_n: vec![vec![w; steps], vec![w; steps]] };
        let half: Vec<f64> = (0..7).map(|k| 1.0 - k as f64 / 7.0).collect();
        let mut h = Vec::new();
        let p = peaks_per_axle(&f, &half, 40, &mut h);
        assert_eq!(p, vec![w, w]);
        // At the step where axle 0 is over j = 40 (m = 20), axle 1 is 8 samples behind: beyond reach.
        // Closer axles (4 apart): the history at the instant axle 0 is over the point is
        // W·I(0) + W·I(4).
        let g = AxleForces { first_index: vec![20, 16], forces_n: vec![vec![w; steps], vec![w; steps]] };
        let range = history_range(&g, half.len(), 40);
        response_history(&g, &half, 40, &mut h);
        let at = h[20 - range.start];
        assert!((at - w * (half[0] + half[4])).abs() < 1e-9, "{at}");
        // Rainflow of the superposed history sees the dip between the axles as an extra cycle.
        let mut cyc = Vec::new();
        let d_peak = pass_damage(&g, &half, 40, AxleCounting::PeakPerAxle, |e| e, &mut h, &mut cyc);
        let d_rain = pass_damage(&g, &half, 40, AxleCounting::Rainflow, |e| e, &mut h, &mut cyc);
        assert!(d_peak > 0.0 && d_rain > 0.0);
    }

    #[test]
    fn per_axle_functions_reproduce_the_one_function_history_and_peaks() {
        // Oracle: `response_history` / `peaks_per_axle` with one function for every axle (the
        // same sums in the same order, so the same numbers), and the blend against a history
        // built from the blended function.
        let steps = 200;
        let f = AxleForces {
            first_index: vec![60, 47, 0],
            forces_n: (0..3)
                .map(|a| (0..steps).map(|m| 3e4 + 4e3 * ((m + 17 * a) as f64 * 0.21).sin()).collect())
                .collect(),
        };
        let a: Vec<f64> = (0..20).map(|k| (-(k as f64) * 0.25).exp() - 0.1).collect();
        let b: Vec<f64> = (0..26).map(|k| 1.3 * (-(k as f64) * 0.2).exp() - 0.05).collect();
        let owners = AxleOwners::new(&f.first_index, 40);
        let (mut h1, mut h2) = (Vec::new(), Vec::new());
        for j in [70, 100, 150] {
            let one = AxleFunction { own: &a, other: &a, w: 1.0 };
            let range = superposed_history(&f, &[one; 3], j, &mut h1);
            response_history(&f, &a, j, &mut h2);
            assert_eq!(range, history_range(&f, a.len(), j));
            assert_eq!(h1, h2, "j = {j}");
            let mut peaks = vec![0.0; 3];
            peaks_of_history(&h1, range, j, &owners, &mut peaks);
            assert_eq!(peaks, peaks_per_axle(&f, &a, j, &mut h2), "j = {j}");
            // Blend w = 0.3 on axle 1 only.
            let blended: Vec<f64> = (0..26).map(|k| 0.3 * a.get(k).copied().unwrap_or(0.0) + 0.7 * b[k]).collect();
            let fns = [one, AxleFunction { own: &a, other: &b, w: 0.3 }, one];
            let r1 = superposed_history(&f, &fns, j, &mut h1);
            for (n, m) in r1.clone().enumerate() {
                let mut want = 0.0;
                for (i, half) in [&a, &blended, &a].into_iter().enumerate() {
                    let k = (j as i64 - (f.first_index[i] + m) as i64).unsigned_abs() as usize;
                    want += f.forces_n[i][m] * half.get(k).copied().unwrap_or(0.0);
                }
                assert!((h1[n] - want).abs() <= 1e-12 * want.abs().max(1.0), "j = {j}, m = {m}");
            }
        }
    }

    #[test]
    fn convolution_sum_is_the_sum_of_each_axles_convolution() {
        // Oracle: a direct double sum over road positions ξ of Σ_i F_i(ξ)·I(j − ξ).
        let steps = 120;
        let f = AxleForces {
            first_index: vec![30, 0],
            forces_n: vec![(0..steps).map(|m| 1e4 + m as f64).collect(), vec![2e4; steps]],
        };
        let half: Vec<f64> = (0..15).map(|k| 1.0 / (1.0 + k as f64)).collect();
        let g = AxleFunction { own: &half, other: &half, w: 1.0 };
        for j in [40usize, 80] {
            let mut want = 0.0;
            for (i, &first) in f.first_index.iter().enumerate() {
                for m in 0..steps {
                    let k = (j as i64 - (first + m) as i64).unsigned_abs() as usize;
                    want += f.forces_n[i][m] * half.get(k).copied().unwrap_or(0.0);
                }
            }
            let got = convolution_sum(&f, &[g, g], j, (2.0, 2.0));
            assert!((got - want / 2.0).abs() < 1e-9 * want, "{got} vs {}", want / 2.0);
        }
    }

    #[test]
    fn force_maxima_are_the_maxima_of_the_blocks_every_range_touches() {
        // Oracle: a direct scan of each range.
        let steps = 37;
        let f = AxleForces {
            first_index: vec![5, 0],
            forces_n: (0..2)
                .map(|a| (0..steps).map(|m| ((m * (a + 2)) as f64 * 0.71).sin().abs() * 1e4).collect())
                .collect(),
        };
        let t = ForceMaxima::new(&f);
        for a in 0..2 {
            for lo in 0..steps {
                for hi in lo..steps {
                    // The blocks the range touches, scanned.
                    let (bl, bh) = (lo / FORCE_BLOCK * FORCE_BLOCK, ((hi / FORCE_BLOCK + 1) * FORCE_BLOCK).min(steps));
                    let want = f.forces_n[a][bl..bh].iter().fold(f64::NEG_INFINITY, |m, &x| m.max(x));
                    let exact = f.forces_n[a][lo..=hi].iter().fold(f64::NEG_INFINITY, |m, &x| m.max(x));
                    assert_eq!(t.max(a, lo, hi), want, "axle {a}, {lo}..={hi}");
                    assert!(want >= exact);
                }
            }
        }
    }

    #[test]
    fn bounded_peaks_are_the_peaks_of_the_whole_history() {
        // Oracle: peaks_of_history over superposed_history (every step computed), bit for bit,
        // for forces with lift-off zeros, blends and functions with negative lobes.
        let steps = 400;
        let first = vec![120, 82, 69, 56, 0];
        let f = AxleForces {
            first_index: first.clone(),
            forces_n: (0..5)
                .map(|a| {
                    (0..steps)
                        .map(|m| {
                            (3e4 + 2.5e4 * ((m * (a + 3)) as f64 * 0.13).sin() * ((m as f64) * 0.011).cos()).max(0.0)
                        })
                        .collect()
                })
                .collect(),
        };
        let fmax = ForceMaxima::new(&f);
        let bottom: Vec<f64> = (0..18)
            .map(|k| {
                let u = k as f64 / 4.0;
                (1.0 - 2.0 * u * u) * (-u * u).exp()
            })
            .collect();
        let wide: Vec<f64> = (0..40).map(|k| (-(k as f64) / 12.0).exp()).collect();
        let other: Vec<f64> = (0..25).map(|k| 1.2 * (-(k as f64) / 9.0).exp() - 0.1).collect();
        let cap = |h: &[f64]| {
            let mut c = Vec::new();
            crate::damage::tail_cap(h, &mut c);
            c
        };
        let (cb, cw, co) = (cap(&bottom), cap(&wide), cap(&other));
        let owners = AxleOwners::new(&first, 80);
        let (mut h, mut want, mut got) = (Vec::new(), vec![0.0; 5], vec![0.0; 5]);
        for (own, cown) in [(&bottom, &cb), (&wide, &cw)] {
            for w in [1.0, 0.35] {
                let g = AxleFunction { own, other: &other, w };
                let gc = AxleFunction { own: cown, other: &co, w };
                for j in (130..330).step_by(7) {
                    let range = superposed_history(&f, &[g; 5], j, &mut h);
                    peaks_of_history(&h, range, j, &owners, &mut want);
                    peaks_bounded(&f, &[g; 5], &[gc; 5], &fmax, j, &owners, &mut got);
                    for a in 0..5 {
                        assert_eq!(
                            got[a].to_bits(),
                            want[a].to_bits(),
                            "j = {j}, w = {w}, axle {a}: {got:?} vs {want:?}"
                        );
                    }
                }
            }
        }
    }
}
