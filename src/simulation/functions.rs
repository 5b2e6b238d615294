//! The influence functions an increment uses: the [`InfluenceSource`] they come from, one set per
//! present (thickness level, modulus level) pair with its peak-search bounds ([`LevelFns`]), and
//! how each section point blends its own sub-section's set with its neighbour's ([`Blend`];
//! paper, "Pavement stiffness variations": weight ½ at a boundary, 1 at a sub-section centre).
//!
//! Influence functions are half functions per newton at offsets k·dx, k = 0, 1, … (symmetric
//! about the load; [`crate::damage`]).
//!
//! Two ways to hold a pair's strain functions, the same numbers either way:
//!
//! * **whole** ([`InfluenceSet`] with the exact tail bounds of [`damage::tail_cap`]): for
//!   rainflow counting (which reads every offset), articulated vehicles, continuous modulus
//!   stepping and sources without single-offset lookups;
//! * **prefixes on demand** ([`Prefix`]): the quarter-car peak searches read a few of the ≈ 60
//!   offsets (they stop once the forces' maximum times the tail bound cannot beat the best
//!   product), so a table source interpolates only a prefix of each function, bit for bit as a
//!   whole lookup: up to the offset where the table cell's tail bound
//!   ([`InfluenceTable::asphalt_tail_bound`], valid over the whole cell) falls to
//!   [`PREFIX_FRACTION`] of its value at 0. The prefix's tail bounds are its exact running
//!   maxima started at the cell's bound beyond it; a search that cannot end inside the prefixes
//!   (the bound beyond times the largest force beats its best) goes on over the whole function,
//!   reading the table offset by offset. Either way the result is the full scan's.
//!
//! A viscous function that depends on the thickness only (the rigid-base analogy) is looked up
//! once per tyre and thickness level for the run, not per pair, vehicle and slice.

use crate::damage::{self, LevelPosition, ModulusDegradation};
use crate::response::table::{InfluenceTable, TablePoint};
use crate::vehicle::Tyre;
use crate::{Error, Result};

use super::config::Section;

/// Half influence functions per newton of wheel force at offsets k·dx, k = 0, 1, … (symmetric).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct InfluenceSet {
    /// Longitudinal strain ε_xx at the bottom of the asphalt (tension positive), per N.
    pub strain_bottom: Vec<f64>,
    /// Vertical compressive strain at the top of the subgrade (compression positive), per N.
    pub strain_subgrade: Vec<f64>,
    /// Rate of permanent surface deflection for unit asphalt viscosity (m/s per N, times MPa·s):
    /// divide by λ_a (MPa·s) for I_v.
    pub viscous_unit: Vec<f64>,
}

/// Where influence functions come from: interpolated tables for studies, direct solves or
/// closed-form stand-ins in tests. Must be shareable across threads.
///
/// Only [`Self::influence`], [`Self::dx_m`] and [`Self::max_len`] are required; the rest let a
/// source do less work (the loop gives the same numbers either way).
pub trait InfluenceSource: Sync {
    /// Influence functions for the tyre, asphalt thickness `h_m` and asphalt modulus `e_mpa`,
    /// written into `out` (buffers reused to avoid allocation in the loop).
    fn influence(&self, tyre: &Tyre, h_m: f64, e_mpa: f64, out: &mut InfluenceSet) -> Result<()>;
    /// Profile spacing the functions are sampled at (m).
    fn dx_m(&self) -> f64;
    /// The most offsets (k = 0..n) any function of this source has: how far before the section
    /// the forces are needed.
    fn max_len(&self) -> usize;
    /// Whether [`Self::table_point`] gives single strain offsets; default false.
    fn single_offsets(&self) -> bool {
        false
    }
    /// The table of `tyre` and the point (h, E) in it, for strain offsets on demand; `None` (the
    /// default) when the source fills whole functions only.
    fn table_point(&self, _tyre: &Tyre, _h_m: f64, _e_mpa: f64) -> Result<Option<(&InfluenceTable, TablePoint)>> {
        Ok(None)
    }
    /// Whether the viscous function depends on the asphalt thickness only (then it is looked
    /// up once per thickness); default false.
    fn viscous_by_thickness(&self) -> bool {
        false
    }
    /// The strain functions alone into `out` (its `viscous_unit` left as it is or filled); by
    /// default [`Self::influence`].
    fn strains(&self, tyre: &Tyre, h_m: f64, e_mpa: f64, out: &mut InfluenceSet) -> Result<()> {
        self.influence(tyre, h_m, e_mpa, out)
    }
    /// The viscous function alone (`InfluenceSet::viscous_unit`) into `out`; by default through
    /// [`Self::influence`].
    fn viscous(&self, tyre: &Tyre, h_m: f64, e_mpa: f64, out: &mut Vec<f64>) -> Result<()> {
        let mut set = InfluenceSet::default();
        self.influence(tyre, h_m, e_mpa, &mut set)?;
        *out = set.viscous_unit;
        Ok(())
    }
}

/// Per-point blending: own sub-section, neighbour and the own weight.
#[derive(Debug, Clone, Copy)]
pub(super) struct Blend {
    pub(super) own: usize,
    pub(super) other: usize,
    pub(super) w_own: f64,
}

impl Blend {
    /// True when the point takes one set alone: its own and its neighbour's are the same
    /// (`own`, `other` the two sub-sections' set ids, [`SubFns::id`]) or its own weight is 1.
    pub(super) fn single(&self, own: usize, other: usize) -> bool {
        own == other || self.w_own >= 1.0
    }
}

/// The blend of every section point (see the module doc, step 3).
pub(super) fn blends(section: &Section) -> Vec<Blend> {
    let n = section.points();
    let m = section.subsections();
    let l = section.subsection_m;
    (0..n)
        .map(|j| {
            let x = j as f64 * section.dx_m;
            let own = crate::profile::sections::subsection_of(j, section.dx_m, l).min(m - 1);
            let lo = own as f64 * l;
            let centre = lo + 0.5 * l;
            if x < centre && own > 0 {
                Blend { own, other: own - 1, w_own: 0.5 + (x - lo) / l }
            } else if x >= centre && own + 1 < m {
                Blend { own, other: own + 1, w_own: 0.5 + (lo + l - x) / l }
            } else {
                Blend { own, other: own, w_own: 1.0 }
            }
        })
        .collect()
}

/// Which (thickness level, modulus level) pairs `t·n_m + m` the sub-sections use: each its own
/// thickness level `thick_level[s]` at its modulus level and, part-way between two levels
/// (continuous stepping), the next one too.
pub(super) fn present_pairs(mod_level: &[LevelPosition], thick_level: &[usize], n_t: usize, n_m: usize) -> Vec<bool> {
    let mut present = vec![false; n_t * n_m];
    for (p, &t) in mod_level.iter().zip(thick_level) {
        present[t * n_m + p.lower] = true;
        if p.frac > 0.0 {
            present[t * n_m + p.lower + 1] = true;
        }
    }
    present
}

/// One level pair's strain functions interpolated from the table up to a prefix of offsets
/// (module doc), with the table's point for the rare search that needs more.
pub(super) struct Prefix<'t> {
    table: &'t InfluenceTable,
    point: TablePoint,
    /// The first offsets of both strain functions (bit for bit a whole lookup's); viscous unused.
    set: InfluenceSet,
    /// `caps.bottom[k]` (k ≤ prefix length) bounds every offset ≥ k: the prefix's running
    /// maximum from the end, started at the table cell's bound beyond the prefix (0 where the
    /// prefix is the whole function).
    caps: PeakCaps,
    /// Searches that went on beyond the prefixes (a work counter).
    whole_searches: std::cell::Cell<usize>,
}

/// A prefix ends at the first offset whose cell bound is at most this fraction of the cell's
/// bound at 0 (a search from a point whose force is at least that fraction of the largest ends
/// inside it). Any value gives the same numbers; it only sets how often a search goes on.
const PREFIX_FRACTION: f64 = 0.25;

impl<'t> Prefix<'t> {
    fn new(table: &'t InfluenceTable, point: TablePoint) -> Self {
        let (set, caps, whole_searches) = (InfluenceSet::default(), PeakCaps::default(), Default::default());
        let mut p = Prefix { table, point, set, caps, whole_searches };
        p.reset(table, point);
        p
    }

    /// The prefixes at `point` of `table`.
    fn reset(&mut self, table: &'t InfluenceTable, point: TablePoint) {
        (self.table, self.point) = (table, point);
        let prefix = |cell: &[f64], at: &dyn Fn(usize) -> f64, out: &mut Vec<f64>, cap: &mut Vec<f64>| {
            let limit = PREFIX_FRACTION * cell.first().copied().unwrap_or(0.0);
            let n = cell.iter().position(|&c| c <= limit).map_or(cell.len(), |k| k.max(1));
            out.clear();
            out.extend((0..n).map(at));
            cap.clear();
            cap.resize(n + 1, 0.0);
            let mut m = cell.get(n).copied().unwrap_or(0.0);
            cap[n] = m;
            for (c, &h) in cap[..n].iter_mut().zip(out.iter()).rev() {
                m = if h > m { h } else { m };
                *c = m;
            }
        };
        let (t, p) = (table, &point);
        prefix(t.asphalt_tail_bound(p), &|k| t.asphalt_at(p, k), &mut self.set.strain_bottom, &mut self.caps.bottom);
        let sub = t.subgrade_tail_bound(p);
        prefix(sub, &|k| t.subgrade_at(p, k), &mut self.set.strain_subgrade, &mut self.caps.subgrade);
    }
}

impl Prefix<'_> {
    /// The prefix of one strain function and its bounds.
    #[inline(always)]
    fn pick(&self, subgrade: bool) -> (&[f64], &[f64]) {
        if subgrade {
            (&self.set.strain_subgrade, &self.caps.subgrade)
        } else {
            (&self.set.strain_bottom, &self.caps.bottom)
        }
    }

    /// [`Strains::peak`] over the whole functions, offsets beyond the prefixes read from the
    /// table (the rare search the prefixes cannot end).
    #[cold]
    #[inline(never)]
    fn whole_peak(&self, other: &Self, subgrade: bool, w: f64, forces: &[f64], i: usize, f_max: f64) -> f64 {
        self.whole_searches.set(self.whole_searches.get() + 1);
        let ((a, _), (b, _)) = (self.pick(subgrade), other.pick(subgrade));
        let whole = |p: &Prefix<'_>, h: &[f64], k: usize| {
            if k < h.len() {
                h[k]
            } else if subgrade {
                p.table.subgrade_at(&p.point, k)
            } else {
                p.table.asphalt_at(&p.point, k)
            }
        };
        let (cell_a, cell_b) = (self.cell(subgrade), other.cell(subgrade));
        damage::peak_response_blend_with(
            forces,
            |k| whole(self, a, k),
            |k| cell_a[k],
            |k| whole(other, b, k),
            |k| cell_b[k],
            w,
            cell_a.len(),
            i,
            f_max,
        )
    }

    /// The table cell's tail bounds of one strain function.
    fn cell(&self, subgrade: bool) -> &[f64] {
        if subgrade {
            self.table.subgrade_tail_bound(&self.point)
        } else {
            self.table.asphalt_tail_bound(&self.point)
        }
    }
}

/// One set's strain functions for the peak searches: whole, or prefixes of them.
pub(super) trait Strains {
    /// The peak of the blend `w·self + (1 − w)·other` of the asphalt-bottom (`subgrade` false)
    /// or subgrade strain functions under `forces` at road sample `i` ([`damage::peak_response`]
    /// of the blended function, for forces in [0, `f_max`]; a non-positive peak may differ,
    /// it does no damage).
    fn peak(&self, other: &Self, subgrade: bool, w: f64, forces: &[f64], i: usize, f_max: f64) -> f64;
    /// The blend `w·self + (1 − w)·other` at offset `k` of the asphalt-bottom or subgrade strain
    /// function, bit for bit the value [`Self::peak`]'s search multiplies by a force there (0
    /// beyond a function's end).
    fn value(&self, other: &Self, subgrade: bool, w: f64, k: usize) -> f64;
    /// The first offsets of the asphalt-bottom or subgrade strain function, at hand without a
    /// table read.
    fn at_hand(&self, subgrade: bool) -> &[f64];
    /// Lengths of the whole `bottom` and `subgrade` functions.
    fn len(&self) -> (usize, usize);
    /// The whole `bottom` function (rainflow counting); only whole sets have it.
    fn whole_bottom(&self) -> &[f64];
}

/// A whole set with its exact tail bounds and search lengths.
#[derive(Clone, Copy)]
pub(super) struct Whole<'a> {
    pub(super) set: &'a InfluenceSet,
    pub(super) positive: (usize, usize),
    pub(super) caps: &'a PeakCaps,
}

impl Strains for Whole<'_> {
    #[inline(always)]
    fn peak(&self, other: &Self, subgrade: bool, w: f64, forces: &[f64], i: usize, f_max: f64) -> f64 {
        // Up to the last positive value of either (see `positive_len`).
        let (a, ca, b, cb, n) = if subgrade {
            let n = self.positive.1.max(other.positive.1);
            (&self.set.strain_subgrade, &self.caps.subgrade, &other.set.strain_subgrade, &other.caps.subgrade, n)
        } else {
            let n = self.positive.0.max(other.positive.0);
            (&self.set.strain_bottom, &self.caps.bottom, &other.set.strain_bottom, &other.caps.bottom, n)
        };
        damage::peak_response_blend(forces, a, ca, b, cb, w, n, i, f_max)
    }
    fn value(&self, other: &Self, subgrade: bool, w: f64, k: usize) -> f64 {
        let pick = |s: &Self| if subgrade { &s.set.strain_subgrade } else { &s.set.strain_bottom };
        let at = |v: &[f64]| v.get(k).copied().unwrap_or(0.0);
        if w >= 1.0 {
            at(pick(self))
        } else {
            w * at(pick(self)) + (1.0 - w) * at(pick(other))
        }
    }
    fn at_hand(&self, subgrade: bool) -> &[f64] {
        if subgrade {
            &self.set.strain_subgrade
        } else {
            &self.set.strain_bottom
        }
    }
    fn len(&self) -> (usize, usize) {
        (self.set.strain_bottom.len(), self.set.strain_subgrade.len())
    }
    fn whole_bottom(&self) -> &[f64] {
        &self.set.strain_bottom
    }
}

impl Strains for &Prefix<'_> {
    /// The search over the common prefix; it is the whole function's peak when the bound beyond
    /// (`caps[n]`, the cells' bounds or the longer prefix's running maximum) times `f_max`
    /// cannot beat it (rounding is monotone), else the search goes on over the whole function
    /// with offsets beyond the prefixes interpolated as it reads them.
    #[inline(always)]
    fn peak(&self, other: &Self, subgrade: bool, w: f64, forces: &[f64], i: usize, f_max: f64) -> f64 {
        let ((a, ca), (b, cb)) = (self.pick(subgrade), other.pick(subgrade));
        let n = if w >= 1.0 { a.len() } else { a.len().min(b.len()) };
        let best = damage::peak_response_blend(forces, a, ca, b, cb, w, n, i, f_max);
        let beyond = if w >= 1.0 { ca[n] } else { w * ca[n] + (1.0 - w) * cb[n] };
        if f_max * beyond <= best {
            return best;
        }
        self.whole_peak(other, subgrade, w, forces, i, f_max)
    }
    /// Offsets beyond the prefixes are read from the table (as [`Prefix::whole_peak`] does).
    fn value(&self, other: &Self, subgrade: bool, w: f64, k: usize) -> f64 {
        let at = |p: &Prefix<'_>| {
            let (h, _) = p.pick(subgrade);
            if k < h.len() {
                h[k]
            } else if k >= p.cell(subgrade).len() {
                0.0
            } else if subgrade {
                p.table.subgrade_at(&p.point, k)
            } else {
                p.table.asphalt_at(&p.point, k)
            }
        };
        if w >= 1.0 {
            at(self)
        } else {
            w * at(self) + (1.0 - w) * at(other)
        }
    }
    fn at_hand(&self, subgrade: bool) -> &[f64] {
        self.pick(subgrade).0
    }
    fn len(&self) -> (usize, usize) {
        let (na, ns, _) = self.table.lengths();
        (na, ns)
    }
    fn whole_bottom(&self) -> &[f64] {
        unreachable!("rainflow counting uses whole functions (Responses::new)")
    }
}

/// The influence functions one sub-section uses in an accumulation pass: a level pair's, or
/// (continuous modulus stepping) its own interpolation of two adjacent levels.
pub(super) struct SubFns<'a, S> {
    /// Identity of the set (equal ids, equal functions: the memo's key): the level pair's or
    /// the sub-section's own.
    pub(super) id: usize,
    /// The strain functions.
    pub(super) strains: S,
    /// λ·I_v (divide by λ_a for I_v).
    pub(super) viscous: &'a [f64],
}

/// `out = (1 − f)·lo + f·hi` for each of the three functions (a shorter one padded with zeros).
fn interpolate_set(out: &mut InfluenceSet, lo: &InfluenceSet, hi: &InfluenceSet, f: f64) {
    let w = 1.0 - f;
    let n = lo.strain_bottom.len().max(hi.strain_bottom.len());
    blend_into(&mut out.strain_bottom, &lo.strain_bottom, &hi.strain_bottom, w, n);
    let n = lo.strain_subgrade.len().max(hi.strain_subgrade.len());
    blend_into(&mut out.strain_subgrade, &lo.strain_subgrade, &hi.strain_subgrade, w, n);
    let n = lo.viscous_unit.len().max(hi.viscous_unit.len());
    blend_into(&mut out.viscous_unit, &lo.viscous_unit, &hi.viscous_unit, w, n);
}

/// How a [`LevelFns`] holds its strain functions (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Holding {
    /// Whole functions with exact tail bounds.
    Whole,
    /// Offsets on demand from the source's table.
    OnDemand,
}

/// The influence functions of one tyre for one vehicle and climate slice: one set per present
/// (thickness level, modulus level) pair, and with continuous modulus stepping one
/// interpolated set per part-way sub-section.
pub(super) struct LevelFns<'t> {
    holding: Holding,
    /// Whole sets per pair (their viscous part unused when `by_thickness`).
    table: Vec<Option<InfluenceSet>>,
    positive: Vec<(usize, usize)>,
    caps: Vec<PeakCaps>,
    /// Prefix strains per pair.
    on_demand: Vec<Option<Prefix<'t>>>,
    /// On-demand holding, viscous depending on the modulus: per pair.
    pair_viscous: Vec<Vec<f64>>,
    /// The viscous functions per thickness level (`by_thickness`) of each tyre met so far,
    /// looked up once per run (the thickness levels are fixed): `[tyre][t]`.
    thickness_viscous: Vec<(Tyre, Vec<Vec<f64>>)>,
    /// Index into `thickness_viscous` of the tyre of the last [`Self::fill`].
    tyre: usize,
    thicknesses: usize,
    by_thickness: bool,
    sub_sets: Vec<InfluenceSet>,
    sub_positive: Vec<(usize, usize)>,
    sub_caps: Vec<PeakCaps>,
}

impl<'t> LevelFns<'t> {
    /// Buffers for `pairs` level pairs of `thicknesses` thickness levels, `holding` the strain
    /// functions, the viscous function per thickness when `by_thickness` (not with continuous
    /// stepping, whose sub-section sets interpolate it), and `continuous_subsections` sets for
    /// continuous stepping (whole holding only).
    pub(super) fn new(
        pairs: usize,
        thicknesses: usize,
        holding: Holding,
        by_thickness: bool,
        continuous_subsections: usize,
    ) -> Self {
        assert!(continuous_subsections == 0 || (holding == Holding::Whole && !by_thickness));
        LevelFns {
            holding,
            table: vec![None; pairs],
            positive: vec![(1, 1); pairs],
            caps: (0..pairs).map(|_| PeakCaps::default()).collect(),
            on_demand: (0..pairs).map(|_| None).collect(),
            pair_viscous: vec![Vec::new(); pairs],
            thickness_viscous: Vec::new(),
            tyre: 0,
            thicknesses,
            by_thickness,
            sub_sets: vec![InfluenceSet::default(); continuous_subsections],
            sub_positive: vec![(1, 1); continuous_subsections],
            sub_caps: (0..continuous_subsections).map(|_| PeakCaps::default()).collect(),
        }
    }

    /// How the strain functions are held.
    pub(super) fn holding(&self) -> Holding {
        self.holding
    }

    /// Whether the viscous function is the thickness level's alone.
    pub(super) fn viscous_by_thickness(&self) -> bool {
        self.by_thickness
    }

    /// Fills every present level pair `t·n_m + m` for `tyre` at thickness `h[t]` and modulus
    /// `e_by_t[t]·(E/E0)_m`, then (continuous stepping: built with sub-section sets) the
    /// part-way sub-sections' interpolations.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn fill(
        &mut self,
        influences: &'t dyn InfluenceSource,
        tyre: &Tyre,
        h: &[f64],
        e_by_t: &[f64],
        present: &[bool],
        n_m: usize,
        degradation: &ModulusDegradation,
        mod_level: &[LevelPosition],
        thick_level: &[usize],
    ) -> Result<()> {
        let empty = |h: f64, e: f64| {
            Error::numerical("influence functions", format!("empty influence function at h = {h} m, E = {e} MPa"))
        };
        if self.by_thickness {
            self.tyre = match self.thickness_viscous.iter().position(|(t, _)| t == tyre) {
                Some(i) => i,
                None => {
                    self.thickness_viscous.push((*tyre, vec![Vec::new(); self.thicknesses]));
                    self.thickness_viscous.len() - 1
                }
            };
        }
        for (t, &h) in h.iter().enumerate() {
            let by_t = &mut self.thickness_viscous;
            if self.by_thickness && by_t[self.tyre].1[t].is_empty() && (0..n_m).any(|m| present[t * n_m + m]) {
                // Any modulus will do: the function does not depend on it.
                let out = &mut by_t[self.tyre].1[t];
                influences.viscous(tyre, h, e_by_t[t], out)?;
                if out.is_empty() {
                    return Err(empty(h, e_by_t[t]));
                }
            }
            for m in 0..n_m {
                let idx = t * n_m + m;
                if !present[idx] {
                    continue;
                }
                let e = e_by_t[t] * degradation.level_ratio(m);
                match self.holding {
                    Holding::Whole => {
                        let set = self.table[idx].get_or_insert_with(InfluenceSet::default);
                        if self.by_thickness {
                            influences.strains(tyre, h, e, set)?;
                        } else {
                            influences.influence(tyre, h, e, set)?;
                        }
                        if set.strain_bottom.is_empty()
                            || set.strain_subgrade.is_empty()
                            || (!self.by_thickness && set.viscous_unit.is_empty())
                        {
                            return Err(empty(h, e));
                        }
                        self.positive[idx] = (positive_len(&set.strain_bottom), positive_len(&set.strain_subgrade));
                        damage::tail_cap(&set.strain_bottom, &mut self.caps[idx].bottom);
                        damage::tail_cap(&set.strain_subgrade, &mut self.caps[idx].subgrade);
                    }
                    Holding::OnDemand => {
                        let (table, point) = influences
                            .table_point(tyre, h, e)?
                            .ok_or_else(|| Error::numerical("influence functions", "no single-offset lookup"))?;
                        match &mut self.on_demand[idx] {
                            Some(d) => d.reset(table, point),
                            slot => *slot = Some(Prefix::new(table, point)),
                        }
                        let (na, ns, _) = table.lengths();
                        if na == 0 || ns == 0 {
                            return Err(empty(h, e));
                        }
                        if !self.by_thickness {
                            influences.viscous(tyre, h, e, &mut self.pair_viscous[idx])?;
                            if self.pair_viscous[idx].is_empty() {
                                return Err(empty(h, e));
                            }
                        }
                    }
                }
            }
        }
        if !self.sub_sets.is_empty() {
            self.interpolate(mod_level, thick_level, n_m);
        }
        Ok(())
    }

    /// Continuous stepping: each part-way sub-section gets the linear interpolation of its two
    /// adjacent levels' functions (see `damage::ModulusStepping`).
    fn interpolate(&mut self, mod_level: &[LevelPosition], thick_level: &[usize], n_m: usize) {
        for (s, p) in mod_level.iter().enumerate() {
            if p.frac > 0.0 {
                let t = thick_level[s];
                let lo = self.table[t * n_m + p.lower].as_ref().expect("present level filled");
                let hi = self.table[t * n_m + p.lower + 1].as_ref().expect("present level filled");
                interpolate_set(&mut self.sub_sets[s], lo, hi, p.frac);
                let set = &self.sub_sets[s];
                self.sub_positive[s] = (positive_len(&set.strain_bottom), positive_len(&set.strain_subgrade));
                damage::tail_cap(&set.strain_bottom, &mut self.sub_caps[s].bottom);
                damage::tail_cap(&set.strain_subgrade, &mut self.sub_caps[s].subgrade);
            }
        }
    }

    /// Per filled prefix pair: (pair, prefix lengths of `bottom` and `subgrade`, the whole
    /// functions' lengths, searches that went on beyond the prefixes) — the work counters of the
    /// prefix lookups.
    #[cfg(test)]
    pub(super) fn offsets_read(&self) -> Vec<PrefixWork> {
        let pairs = self.on_demand.iter().enumerate();
        let of = |d: &Prefix<'_>| (d.set.strain_bottom.len(), d.set.strain_subgrade.len(), (&d).len());
        pairs.filter_map(|(i, d)| d.as_ref().map(|d| (i, of(d).0, of(d).1, of(d).2, d.whole_searches.get()))).collect()
    }

    /// The viscous function of pair `idx` (thickness level `t`).
    fn viscous_of(&self, idx: usize, t: usize) -> &[f64] {
        if self.by_thickness {
            &self.thickness_viscous[self.tyre].1[t]
        } else if self.holding == Holding::OnDemand {
            &self.pair_viscous[idx]
        } else {
            &self.table[idx].as_ref().expect("present level filled").viscous_unit
        }
    }

    /// The whole functions of every sub-section (holding [`Holding::Whole`]).
    pub(super) fn whole(
        &self,
        mod_level: &[LevelPosition],
        thick_level: &[usize],
        n_m: usize,
    ) -> Vec<SubFns<'_, Whole<'_>>> {
        assert_eq!(self.holding, Holding::Whole);
        mod_level
            .iter()
            .enumerate()
            .map(|(s, p)| {
                if p.frac > 0.0 {
                    let set = &self.sub_sets[s];
                    SubFns {
                        id: std::ptr::from_ref(set) as usize,
                        strains: Whole { set, positive: self.sub_positive[s], caps: &self.sub_caps[s] },
                        viscous: &set.viscous_unit,
                    }
                } else {
                    let idx = thick_level[s] * n_m + p.lower;
                    let set =
                        self.table[idx].as_ref().expect("influence functions of every present level pair are filled");
                    SubFns {
                        id: std::ptr::from_ref(set) as usize,
                        strains: Whole { set, positive: self.positive[idx], caps: &self.caps[idx] },
                        viscous: self.viscous_of(idx, thick_level[s]),
                    }
                }
            })
            .collect()
    }

    /// The on-demand functions of every sub-section (holding [`Holding::OnDemand`]).
    pub(super) fn on_demand(
        &self,
        mod_level: &[LevelPosition],
        thick_level: &[usize],
        n_m: usize,
    ) -> Vec<SubFns<'_, &Prefix<'t>>> {
        assert_eq!(self.holding, Holding::OnDemand);
        mod_level
            .iter()
            .zip(thick_level)
            .map(|(p, &t)| {
                let idx = t * n_m + p.lower;
                let d =
                    self.on_demand[idx].as_ref().expect("influence functions of every present level pair are filled");
                SubFns { id: std::ptr::from_ref(d) as usize, strains: d, viscous: self.viscous_of(idx, t) }
            })
            .collect()
    }
}

/// [`LevelFns::offsets_read`]: pair, prefix lengths, whole lengths, searches beyond.
#[cfg(test)]
pub(super) type PrefixWork = (usize, usize, usize, (usize, usize), usize);

/// Tail bounds ([`damage::tail_cap`]) of one level pair's strain influence functions.
#[derive(Default)]
pub(super) struct PeakCaps {
    pub(super) bottom: Vec<f64>,
    pub(super) subgrade: Vec<f64>,
}

/// `out = w·a + (1 − w)·b` over the first `n` offsets, a shorter function padded with zeros.
pub(super) fn blend_into(out: &mut Vec<f64>, a: &[f64], b: &[f64], w: f64, n: usize) {
    out.clear();
    out.extend((0..n).map(|k| w * a.get(k).copied().unwrap_or(0.0) + (1.0 - w) * b.get(k).copied().unwrap_or(0.0)));
}

/// Length of the prefix of a half influence function up to its last positive value (at least 1).
/// With non-negative forces, offsets beyond it give F·I ≤ 0 and cannot raise a positive peak (a
/// non-positive peak does no damage either way), so peak searches stop there; a blend of two
/// functions is ≤ 0 beyond both prefixes.
pub(super) fn positive_len(half: &[f64]) -> usize {
    half.iter().rposition(|&v| v > 0.0).map_or(1, |k| k + 1).min(half.len().max(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blend_weights_are_half_at_boundaries_and_one_at_centres() {
        let s = Section { length_m: 2.0, dx_m: 0.05, subsection_m: 0.5, lead_in_m: 0.0, lead_out_m: 0.0 };
        let b = blends(&s);
        // x = 0.5 (j = 10) is a boundary: half own, half the previous sub-section.
        assert_eq!((b[10].own, b[10].other), (1, 0));
        assert!((b[10].w_own - 0.5).abs() < 1e-12);
        // x = 0.75 (j = 15) is the centre of sub-section 1.
        assert!((b[15].w_own - 1.0).abs() < 1e-12);
        // x = 0.6 → 0.7 own toward the left neighbour; x = 0.9 → 0.7 own toward the right.
        assert!((b[12].w_own - 0.7).abs() < 1e-12 && b[12].other == 0);
        assert!((b[18].w_own - 0.7).abs() < 1e-12 && b[18].other == 2);
        // The ends have no neighbour.
        assert_eq!(b[0].w_own, 1.0);
        assert_eq!(b[39].w_own, 1.0);
    }
}
