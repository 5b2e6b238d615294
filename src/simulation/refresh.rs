//! Loads refreshed on a schedule (`numerics.refresh_tolerance`; docs/model.md §2 "Loads
//! refreshed on a schedule").
//!
//! A quarter-car's tyre forces drift slowly as the road ruts (10⁻⁴ … 10⁻³ of the static load a
//! month on the minor road). With a tolerance τ > 0 each dynamic quarter-car keeps the forces of
//! its last **refresh**; every increment it is still driven over the current road (the check is
//! exact, and cheap beside the point work), and the forces are refreshed when
//!
//! * the drift δ = max_i |F_i − F̂_i| / F̂_i over every road sample the points read exceeds τ
//!   (F̂ the kept forces; a kept zero — lift-off — refreshes on any change), or
//! * [`MAX_REUSED_INCREMENTS`] increments have reused them.
//!
//! Between refreshes each point's responses are computed under the kept forces F̂ with this
//! increment's influence functions ([`Reuse`]): the viscous convolution sums Σ F̂·(λ·I_v) are kept
//! from the refresh (exact: λ·I_v depends on the thickness only, so only the division by this
//! slice's λ_a is redone), and each peak is the local maximum of F̂·I reached by climbing from
//! the offset it had last time (falling back to the full search when the climb leaves the
//! functions' computed prefix or a sub-section's modulus level changed).
//!
//! Error (docs/model.md): under kept forces every peak strain and viscous convolution is within
//! a factor 1 ± δ ≤ 1 ± τ of the one under this increment's forces, so per pass the fatigue
//! damage within (1 + τ)^k2 − 1 and the subgrade rut within (1 + τ)^L2 − 1, relative.
//!
//! All state is per realization (one instance's vehicles and points), so a study gives the same
//! bytes for any thread count, shard or resume.

/// The most increments in a row that reuse one refresh's forces. The drift check alone keeps the
/// error bound; this cap limits how long a stale peak offset (a climb that stopped at a local
/// maximum while the global one moved elsewhere) can last: 12 monthly increments, one climate
/// cycle, over which each point meets every temperature — and so every shape of its functions.
pub(super) const MAX_REUSED_INCREMENTS: u32 = 12;

/// What one point keeps from the last time its responses were computed in full.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct PointMemo {
    /// Σ F̂·(λ·I_v) of the point's own and its neighbour's thickness (NaN: not yet computed).
    pub(super) conv: (f64, f64),
    /// Signed offsets (force sample − point) of the asphalt-bottom and subgrade peaks.
    pub(super) offsets: [i32; 2],
    /// The function sets ([`super::functions::SubFns::id`]: a level pair's) of its own and its
    /// neighbour's sub-section at that time: a changed id is a modulus-level change.
    pub(super) sets: (usize, usize),
}

/// One quarter-car's kept forces and its points' memos.
#[derive(Debug, Default)]
pub(super) struct Kept {
    pub(super) forces: Vec<f64>,
    pub(super) f_max: f64,
    pub(super) points: Vec<PointMemo>,
    /// Increments since the last refresh.
    age: u32,
}

/// How an increment's quarter-car pass treats its points.
pub(super) enum Reuse<'k> {
    /// Everything recomputed (tolerance 0, static loads, whole functions).
    Off,
    /// A refresh: computed in full, the memos written.
    Store(&'k mut [PointMemo]),
    /// Between refreshes: the memos read (and updated where a climb moved or a level changed).
    Read(&'k mut [PointMemo]),
}

impl Reuse<'_> {
    /// The same reuse for one more pass (a climate slice) of the increment.
    pub(super) fn reborrow(&mut self) -> Reuse<'_> {
        match self {
            Reuse::Off => Reuse::Off,
            Reuse::Store(m) => Reuse::Store(m),
            Reuse::Read(m) => Reuse::Read(m),
        }
    }
}

/// Work counters of a run.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub(super) struct RefreshWork {
    /// Vehicle increments that refreshed every force (the first, and after the cap).
    pub(super) refreshes: u64,
    /// Vehicle increments that kept the forces but the drifted samples.
    pub(super) reuses: u64,
    /// Force samples replaced in those increments.
    pub(super) samples: u64,
}

/// The refresh schedule of a run's quarter-cars.
pub(super) struct Refresher {
    tolerance: f64,
    kept: Vec<Kept>,
    /// Force sample of section point 0, and how far either side of its sample a point's
    /// viscous sum reads the forces.
    first_point: usize,
    reach: usize,
    pub(super) work: RefreshWork,
}

impl Refresher {
    /// `vehicles` quarter-cars over `points` section points, point `j` at force sample
    /// `first_point + j` reading up to `reach` samples either side; `tolerance` 0 keeps nothing.
    pub(super) fn new(tolerance: f64, vehicles: usize, points: usize, first_point: usize, reach: usize) -> Self {
        let kept = (0..if tolerance > 0.0 { vehicles } else { 0 })
            .map(|_| Kept { points: vec![PointMemo::default(); points], ..Kept::default() })
            .collect();
        Refresher { tolerance, kept, first_point, reach, work: RefreshWork::default() }
    }

    /// Whether forces are kept at all.
    pub(super) fn active(&self) -> bool {
        !self.kept.is_empty()
    }

    /// Vehicle `v`'s forces this increment are `now`. The first time, after
    /// [`MAX_REUSED_INCREMENTS`] increments or when the length differs every force is refreshed
    /// ([`Reuse::Store`]); otherwise each sample whose drift exceeds the tolerance takes its new
    /// value and the points whose viscous sums read it recompute them ([`Reuse::Read`]). Returns
    /// the forces to use (each within the tolerance of `now`), their largest and the reuse.
    pub(super) fn forces<'s>(&'s mut self, v: usize, now: &[f64]) -> (&'s [f64], Option<f64>, Reuse<'s>) {
        let (tolerance, first, reach) = (self.tolerance, self.first_point, self.reach);
        let k = &mut self.kept[v];
        if k.forces.is_empty() || k.age >= MAX_REUSED_INCREMENTS || k.forces.len() != now.len() {
            k.forces.clear();
            k.forces.extend_from_slice(now);
            k.f_max = now.iter().fold(0.0f64, |m, &f| m.max(f));
            k.age = 0;
            self.work.refreshes += 1;
            return (&k.forces, Some(k.f_max), Reuse::Store(&mut k.points));
        }
        k.age += 1;
        self.work.reuses += 1;
        let (mut replaced, mut stale_until) = (0, 0);
        for (s, (kept, &f)) in k.forces.iter_mut().zip(now).enumerate() {
            if (f - *kept).abs() > tolerance * *kept {
                *kept = f;
                replaced += 1;
                // Points j with |first + j − s| < reach read sample s; ranges met in order, so
                // each point is marked once.
                let lo = (s + 1).saturating_sub(first + reach).max(stale_until).min(k.points.len());
                let hi = (s + reach).saturating_sub(first).min(k.points.len());
                for m in &mut k.points[lo..hi.max(lo)] {
                    m.conv = (f64::NAN, f64::NAN);
                }
                stale_until = stale_until.max(hi);
            }
        }
        if replaced > 0 {
            k.f_max = k.forces.iter().fold(0.0f64, |m, &f| m.max(f));
            self.work.samples += replaced;
        }
        (&k.forces, Some(k.f_max), Reuse::Read(&mut k.points))
    }
}

/// The local maximum of `value(o)` (−∞ outside the forces) reached by climbing from `start`
/// one offset at a time while a neighbour is larger; `None` when the climb would reach an offset
/// of magnitude `limit` or more (values there are not at hand).
#[inline(always)]
pub(super) fn climb(value: impl Fn(i64) -> f64, start: i64, limit: i64) -> Option<(i64, f64)> {
    if start.abs() + 1 >= limit {
        return None;
    }
    let (mut o, mut best) = (start, value(start));
    let (left, right) = (value(start - 1), value(start + 1));
    let step = if right > best && right >= left {
        best = right;
        1
    } else if left > best {
        best = left;
        -1
    } else {
        return Some((o, best));
    };
    o += step;
    loop {
        if o.abs() + 1 >= limit {
            return None;
        }
        let next = value(o + step);
        if next > best {
            (o, best) = (o + step, next);
        } else {
            return Some((o, best));
        }
    }
}

/// The offset o (searched outward, 0, +1, −1, +2, …, up to magnitude `n`) whose `value(o)` has
/// the bits of `best` (the full search's peak); 0 when none has.
pub(super) fn locate(value: impl Fn(i64) -> f64, best: f64, n: i64) -> i64 {
    let is = |o: i64| value(o).to_bits() == best.to_bits();
    if is(0) {
        return 0;
    }
    (1..n).find_map(|k| [k, -k].into_iter().find(|&o| is(o))).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drifted_samples_are_replaced_and_the_sums_reading_them_recomputed() {
        // 3 points at samples 2, 3, 4 of 7, each sum reading 2 samples either side (|Δ| < 2).
        let mut r = Refresher::new(1e-3, 1, 3, 2, 2);
        let base = vec![40_000.0, 41_000.0, 0.0, 39_000.0, 40_000.0, 40_500.0, 39_500.0];
        assert!(matches!(r.forces(0, &base).2, Reuse::Store(_)));
        r.kept[0].points.iter_mut().for_each(|m| m.conv = (1.0, 2.0));
        // 0.9e-3 relative everywhere (the zero unchanged): all kept, no sum recomputed.
        let near: Vec<f64> = base.iter().map(|f| f * (1.0 + 0.9e-3)).collect();
        let (f, f_max, reuse) = r.forces(0, &near);
        assert!(matches!(reuse, Reuse::Read(_)));
        assert_eq!((f, f_max), (&base[..], Some(41_000.0)));
        assert!(r.kept[0].points.iter().all(|m| m.conv == (1.0, 2.0)));
        // 1.1e-3 at sample 6: replaced; no sum reads it (the last point, at sample 4, reads 3 … 5).
        let mut far = base.clone();
        far[6] *= 1.0 + 1.1e-3;
        let (f, _, _) = r.forces(0, &far);
        assert_eq!(f[6], far[6]);
        assert_eq!(&f[..6], &base[..6]);
        assert!(r.kept[0].points.iter().all(|m| m.conv == (1.0, 2.0)));
        // Sample 5 replaced: the point at sample 4 (j = 2) recomputes its sums; a kept zero
        // (lift-off, sample 2) is replaced on any change: points at samples 2 and 3.
        let mut both = far.clone();
        both[5] *= 1.0 - 2e-3;
        both[2] = 1e-9;
        let (f, _, _) = r.forces(0, &both);
        assert_eq!(f, &both[..]);
        let stale: Vec<bool> = r.kept[0].points.iter().map(|m| m.conv.0.is_nan()).collect();
        assert_eq!(stale, [true, true, true]);
        r.kept[0].points.iter_mut().for_each(|m| m.conv = (1.0, 2.0));
        let mut one = both.clone();
        one[1] *= 1.01;
        r.forces(0, &one);
        let stale: Vec<bool> = r.kept[0].points.iter().map(|m| m.conv.0.is_nan()).collect();
        assert_eq!(stale, [true, false, false], "sample 1 is read by the point at sample 2 only (|Δ| < 2)");
        // Unchanged forces: kept up to MAX_REUSED_INCREMENTS increments in a row, then refreshed.
        for _ in 4..MAX_REUSED_INCREMENTS {
            assert!(matches!(r.forces(0, &one).2, Reuse::Read(_)));
        }
        assert!(matches!(r.forces(0, &one).2, Reuse::Store(_)));
        let reuses = u64::from(MAX_REUSED_INCREMENTS);
        assert_eq!(r.work, RefreshWork { refreshes: 2, reuses, samples: 4 });
        assert!(!Refresher::new(0.0, 3, 4, 0, 1).active());
    }

    #[test]
    fn climb_finds_the_local_maximum_and_locate_the_full_search_offset() {
        // A single hump at offset 3 (values by hand), a lower one at −6.
        let f = |o: i64| match o {
            -7..=-5 => 1.1 - 0.1 * (o + 6).abs() as f64,
            _ => 2.0 - 0.25 * (o - 3).abs() as f64,
        };
        assert_eq!(climb(f, 0, 20), Some((3, 2.0)));
        assert_eq!(climb(f, 5, 20), Some((3, 2.0)));
        assert_eq!(climb(f, 3, 20), Some((3, 2.0)));
        // From inside the far hump the climb stops at its top (a local maximum).
        assert_eq!(climb(f, -5, 20), Some((-6, 1.1)));
        // A climb that would reach the edge of what is at hand gives up.
        assert_eq!(climb(f, 0, 4), None);
        assert_eq!(locate(f, 2.0, 20), 3);
        assert_eq!(locate(f, 1.1, 20), -6);
        assert_eq!(locate(f, 7.0, 20), 0);
    }
}
