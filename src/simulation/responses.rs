//! The responses stage: one vehicle's passes in one climate slice added to the increment's
//! damage at every section point (docs/model.md §2, "One increment", step 3) — the per-pass
//! fatigue (peak or rainflow counting, Eq 10–12), subgrade rut (Eq 15, peaks) and viscous asphalt
//! rut ((1/V)·∫F·I_v dξ) from the tyre forces and each point's blended influence functions
//! ([`crate::damage`]; for articulated vehicles the axles' superposed histories,
//! [`crate::axle_loading`]). Under equal forces a point's responses are memoised by the function
//! sets it uses ([`add_points`]).

use crate::axle_loading::{self, AxleFunction};
use crate::damage::{self, CycleCounting, LevelPosition, Rainflow};
use crate::materials::FatigueLaw;
use crate::vehicle::{ArticulatedVehicle, AxleForces, Vehicle};
use crate::Result;

use super::config::DamageModel;
use super::functions::{blend_into, present_pairs, Blend, Holding, LevelFns, Strains, SubFns, Whole};
use super::increments::{slice_states, Slice};
use super::loads::ArticulatedGeometry;
use super::refresh::{self, Reuse};
use super::state::IncrementDamage;
use super::Setup;

/// The responses stage's buffers: the influence functions of the vehicle and slice in hand
/// (one set for a quarter-car, one per tyre of an articulated vehicle), the level pairs present
/// this increment, and the increment's damage so far.
pub(super) struct Responses<'t> {
    qc_fns: LevelFns<'t>,
    art_fns: Vec<LevelFns<'t>>,
    present: Vec<bool>,
    scratch: Scratch,
    /// The increment's damage so far.
    pub(super) damage: IncrementDamage,
}

impl<'t> Responses<'t> {
    /// Empty buffers for a run. The quarter-cars' peak searches read strain offsets on demand
    /// where the source can look them up singly (not for rainflow counting, which reads every
    /// offset, nor continuous stepping, whose sub-section sets are whole interpolations); the
    /// articulated path takes whole functions (functions/module doc).
    pub(super) fn new(setup: &Setup<'t>) -> Self {
        let n_t = setup.levels.values.len();
        let pairs = n_t * setup.n_m;
        let n_cont = if setup.continuous { setup.n_sub } else { 0 };
        let max_tyres = setup.config.fleet.articulated.iter().map(|a| a.tyres().len()).max().unwrap_or(0);
        let by_thickness = setup.influences.viscous_by_thickness() && !setup.continuous;
        let peaks = setup.config.damage.cycle_counting == CycleCounting::Peak;
        let qc = if setup.on_demand && peaks && !setup.continuous { Holding::OnDemand } else { Holding::Whole };
        Responses {
            qc_fns: LevelFns::new(pairs, n_t, qc, by_thickness, n_cont),
            art_fns: (0..max_tyres).map(|_| LevelFns::new(pairs, n_t, Holding::Whole, by_thickness, n_cont)).collect(),
            present: Vec::new(),
            scratch: Scratch::default(),
            damage: IncrementDamage::new(setup.n),
        }
    }

    /// Starts an increment on sub-section levels `mod_level`: zero damage, and the (thickness,
    /// modulus) level pairs they use.
    pub(super) fn start(&mut self, setup: &Setup<'t>, mod_level: &[LevelPosition]) {
        self.damage.clear();
        self.present = present_pairs(mod_level, &setup.levels.index, setup.levels.values.len(), setup.n_m);
    }

    /// Whether a quarter-car's points can use kept forces (refresh.rs): peak counting over
    /// prefixes on demand and a viscous function of the thickness only (its sums kept).
    pub(super) fn can_keep(&self) -> bool {
        self.qc_fns.holding() == Holding::OnDemand && self.qc_fns.viscous_by_thickness()
    }

    /// Adds quarter-car `veh`'s passes in each of `slices` with tyre forces `forces` (from road
    /// sample `setup.i_cap` on; `f_max` their largest, computed when `None`) and their points'
    /// `reuse` of kept forces; new material-range warnings go to `warnings`.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn add_quarter_car(
        &mut self,
        setup: &Setup<'t>,
        veh: &Vehicle,
        (forces, f_max): (&[f64], Option<f64>),
        mut reuse: Reuse<'_>,
        slices: &[Slice],
        mod_level: &[LevelPosition],
        warnings: &mut Vec<String>,
    ) -> Result<()> {
        let (levels, n_m) = (setup.levels, setup.n_m);
        let f_max = f_max.unwrap_or_else(|| forces.iter().fold(0.0f64, |m, &f| m.max(f)));
        for sl in slices {
            let weight = sl.passes * veh.share;
            if weight <= 0.0 {
                continue;
            }
            let (e_by_t, lambda_by_t) = slice_states(&setup.asphalt, sl, &levels.values, veh.speed_m_per_s, warnings);
            setup.fill(&mut self.qc_fns, &veh.tyre, &e_by_t, &self.present, mod_level)?;
            let (d, scratch) = (&mut self.damage, &mut self.scratch);
            let dt = setup.dx / veh.speed_m_per_s;
            let pass = (forces, f_max, &lambda_by_t[..], dt, weight);
            let reuse = reuse.reborrow();
            match self.qc_fns.holding() {
                Holding::Whole => {
                    quarter_car(setup, &self.qc_fns.whole(mod_level, &levels.index, n_m), pass, d, scratch, reuse)
                }
                Holding::OnDemand => {
                    let fns = self.qc_fns.on_demand(mod_level, &levels.index, n_m);
                    quarter_car(setup, &fns, pass, d, scratch, reuse)
                }
            }
        }
        Ok(())
    }

    /// Adds articulated vehicle `veh`'s passes in each of `slices` with axle forces `forces`
    /// (its rearmost axle from road sample `geo.r0` on).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn add_articulated(
        &mut self,
        setup: &Setup<'t>,
        veh: &ArticulatedVehicle,
        geo: &ArticulatedGeometry,
        forces: &AxleForces,
        slices: &[Slice],
        mod_level: &[LevelPosition],
        warnings: &mut Vec<String>,
    ) -> Result<()> {
        let (levels, n_m) = (setup.levels, setup.n_m);
        for sl in slices {
            let weight = sl.passes * veh.share;
            if weight <= 0.0 {
                continue;
            }
            let (e_by_t, lambda_by_t) = slice_states(&setup.asphalt, sl, &levels.values, veh.speed_m_per_s, warnings);
            for (fns, tyre) in self.art_fns.iter_mut().zip(&geo.tyres) {
                setup.fill(fns, tyre, &e_by_t, &self.present, mod_level)?;
            }
            let by_tyre: Vec<Vec<SubFns<'_, Whole<'_>>>> =
                self.art_fns[..geo.tyres.len()].iter().map(|f| f.whole(mod_level, &levels.index, n_m)).collect();
            let d = &mut self.damage;
            accumulate_axles(
                forces,
                setup.i0 - geo.r0,
                &setup.blend,
                &levels.index,
                &by_tyre,
                geo,
                &lambda_by_t,
                setup.dx / veh.speed_m_per_s,
                weight,
                &setup.config.damage,
                &setup.fatigue_law,
                &mut d.fat,
                &mut d.rut_s,
                &mut d.rut_a,
                &mut self.scratch,
            );
        }
        Ok(())
    }
}

/// Adds one articulated vehicle's passes in one climate slice to the increment's damage
/// ([`crate::axle_loading`]): at each point the per-axle functions (each axle's tyre, the
/// point's own and neighbouring sub-section blended as for the quarter-car) give the superposed
/// histories of the asphalt-bottom and subgrade strains; fatigue counts them by peaks per axle
/// (`damage.cycle_counting = "peak"`) or by rainflow, the subgrade rut (Eq 15) by peaks per axle,
/// and the viscous rut is the sum of every axle's convolution. The peaks come from
/// [`axle_loading::peaks_bounded`] (the whole history's peaks without building it).
///
/// `forces` is the run from the rearmost axle at road sample `r0`; section point `j` is index
/// `i0 + j` of that run's road (`i0` = lead-in − r0). `by_tyre[t][s]` holds tyre `t`'s functions
/// of sub-section `s`.
#[allow(clippy::too_many_arguments)]
pub(super) fn accumulate_axles(
    forces: &AxleForces,
    i0: usize,
    blend: &[Blend],
    thick_level: &[usize],
    by_tyre: &[Vec<SubFns<'_, Whole<'_>>>],
    geo: &ArticulatedGeometry,
    lambda_by_t: &[f64],
    dt: f64,
    weight: f64,
    damage_model: &DamageModel,
    fatigue_law: &FatigueLaw,
    fat: &mut [f64],
    rut_s: &mut [f64],
    rut_a: &mut [f64],
    scratch: &mut Scratch,
) {
    use crate::vehicle::pitch_plane_sim::MAX_AXLES;
    let na = forces.first_index.len();
    let law = damage_model.subgrade;
    let rainflow = damage_model.cycle_counting == CycleCounting::Rainflow;
    let empty: &[f64] = &[];
    let mut peaks = [0.0f64; MAX_AXLES];
    let mut f_max = std::mem::take(&mut scratch.force_max);
    f_max.rebuild(forces);
    let point = |i: usize, b: &Blend, scratch: &mut Scratch| -> (f64, f64, f64) {
        let none = AxleFunction { own: empty, other: empty, w: 1.0 };
        let (mut bottom, mut sub, mut visc) = ([none; MAX_AXLES], [none; MAX_AXLES], [none; MAX_AXLES]);
        let (mut cap_bottom, mut cap_sub) = ([none; MAX_AXLES], [none; MAX_AXLES]);
        // Per tyre: the blend weight (1 where the point takes one set) and, for a blended point,
        // its strain functions formed once rather than at every offset the peak searches read
        // (the same expression as `AxleFunction::at`, so the same numbers).
        let mut blended = std::mem::take(&mut scratch.blended);
        blended.resize(2 * by_tyre.len(), Vec::new());
        let mut w_of = [1.0f64; MAX_AXLES];
        for (t, fns) in by_tyre.iter().enumerate() {
            let (fo, fb) = (&fns[b.own], &fns[b.other]);
            let (own, other) = (fo.strains.set, fb.strains.set);
            if !b.single(fo.id, fb.id) {
                w_of[t] = b.w_own;
                let n = own.strain_bottom.len().max(other.strain_bottom.len());
                blend_into(&mut blended[2 * t], &own.strain_bottom, &other.strain_bottom, b.w_own, n);
                let n = own.strain_subgrade.len().max(other.strain_subgrade.len());
                blend_into(&mut blended[2 * t + 1], &own.strain_subgrade, &other.strain_subgrade, b.w_own, n);
            }
        }
        for a in 0..na {
            let t = geo.axle_tyre[a];
            let (fo, fb) = (&by_tyre[t][b.own], &by_tyre[t][b.other]);
            let (own, other) = (fo.strains.set, fb.strains.set);
            let (co, cb) = (fo.strains.caps, fb.strains.caps);
            let w = w_of[t];
            if w >= 1.0 {
                bottom[a] = AxleFunction { own: &own.strain_bottom, other: &other.strain_bottom, w };
                sub[a] = AxleFunction { own: &own.strain_subgrade, other: &other.strain_subgrade, w };
            } else {
                bottom[a] = AxleFunction { own: &blended[2 * t], other: empty, w: 1.0 };
                sub[a] = AxleFunction { own: &blended[2 * t + 1], other: empty, w: 1.0 };
            }
            visc[a] = AxleFunction { own: fo.viscous, other: fb.viscous, w };
            cap_bottom[a] = AxleFunction { own: &co.bottom, other: &cb.bottom, w };
            cap_sub[a] = AxleFunction { own: &co.subgrade, other: &cb.subgrade, w };
        }
        let d_fat = if rainflow {
            axle_loading::superposed_history(forces, &bottom[..na], i, &mut scratch.hist);
            damage::miner_damage_of_history(
                &scratch.hist,
                CycleCounting::Rainflow,
                |e| fatigue_law.damage_per_cycle(e),
                &mut scratch.rainflow,
            )
        } else {
            axle_loading::peaks_bounded(
                forces,
                &bottom[..na],
                &cap_bottom[..na],
                &f_max,
                i,
                &geo.owners,
                &mut peaks[..na],
            );
            peaks[..na].iter().map(|&p| fatigue_law.damage_per_cycle(p)).sum()
        };
        axle_loading::peaks_bounded(forces, &sub[..na], &cap_sub[..na], &f_max, i, &geo.owners, &mut peaks[..na]);
        let d_sub = peaks[..na].iter().map(|&p| law.rut_per_pass_m(p)).sum();
        let conv = axle_loading::convolution_sum(
            forces,
            &visc[..na],
            i,
            (lambda_by_t[thick_level[b.own]], lambda_by_t[thick_level[b.other]]),
        );
        scratch.blended = blended;
        (d_fat, d_sub, conv)
    };
    // Constant forces on every axle (static loads): see `add_points`.
    let constant = forces.forces_n.iter().all(|f| f.first().is_some_and(|&f0| f.iter().all(|&x| x == f0)));
    let reach = by_tyre
        .iter()
        .flatten()
        .map(|f| f.strains.set.strain_bottom.len().max(f.strains.set.strain_subgrade.len()).max(f.viscous.len()))
        .max()
        .unwrap_or(0);
    let (lo_first, hi_first) = forces.first_index.iter().fold((usize::MAX, 0), |(l, h), &f| (l.min(f), h.max(f)));
    let steps = forces.steps();
    let memo_ok = |i: usize| constant && i >= hi_first + reach && i + reach < lo_first + steps;
    add_points(blend, i0, memo_ok, |s| by_tyre[0][s].id, point, (weight, dt), (fat, rut_s, rut_a), scratch);
    scratch.force_max = f_max;
}

/// The memo's hasher: its keys are two set ids and a weight's bits, looked up once per point,
/// vehicle and slice — SipHash (the std default, built against adversarial keys) cost more than
/// the static cases' whole damage computation. A multiply–rotate mix (as rustc's FxHash) suffices.
#[derive(Default, Clone, Copy)]
struct MemoHash(u64);

impl std::hash::Hasher for MemoHash {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut b = [0u8; 8];
            b[..chunk.len()].copy_from_slice(chunk);
            self.write_u64(u64::from_le_bytes(b));
        }
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_usize(&mut self, v: usize) {
        self.write_u64(v as u64);
    }
}

type MemoHasher = std::hash::BuildHasherDefault<MemoHash>;
/// A point's memo key under equal forces: its own set, its neighbour's set and the blend weight's
/// bits (see `add_points`).
type MemoKey = (usize, usize, u64);
/// A point's fatigue damage, subgrade rut and viscous convolution of one pass.
type PointResponses = (f64, f64, f64);

#[derive(Default)]
pub(super) struct Scratch {
    a: Vec<f64>,
    hist: Vec<f64>,
    rainflow: Rainflow,
    /// An articulated point's blended strain functions, two per tyre (see `accumulate_axles`).
    blended: Vec<Vec<f64>>,
    /// Block maxima of an articulated vehicle's axle forces (see `axle_loading::peaks_bounded`).
    force_max: axle_loading::ForceMaxima,
    /// Responses per distinct (own set, neighbour set, weight bits) under equal forces.
    memo: std::collections::HashMap<MemoKey, PointResponses, MemoHasher>,
    /// Compute every point (the reference the memo is tested against).
    no_memo: bool,
}

/// One quarter-car pass (forces, their maximum, λ_a per thickness level, dx/V, passes) over
/// every point: [`accumulate`] with the run's fixed data.
type QuarterCarPass<'a> = (&'a [f64], f64, &'a [f64], f64, f64);

fn quarter_car<S: Strains>(
    setup: &Setup<'_>,
    fns: &[SubFns<'_, S>],
    (forces, f_max, lambda_by_t, dt, weight): QuarterCarPass<'_>,
    d: &mut IncrementDamage,
    scratch: &mut Scratch,
    reuse: Reuse<'_>,
) {
    accumulate(
        forces,
        setup.i0 - setup.i_cap,
        &setup.blend,
        &setup.levels.index,
        fns,
        f_max,
        lambda_by_t,
        dt,
        weight,
        &setup.config.damage,
        &setup.fatigue_law,
        (&mut d.fat, &mut d.rut_s, &mut d.rut_a),
        scratch,
        reuse,
    )
}

/// Adds one vehicle's passes in one climate slice to the increment's damage.
///
/// `forces[i]` is the tyre force with the wheel at road sample `i`; section point `j` is road
/// sample `i0 + j`. `fns[s]` holds the influence functions of sub-section `s` (thickness level
/// `thick_level[s]` at its modulus level), whole or on demand (rainflow counting needs whole
/// ones), `lambda_by_t[t]` the asphalt viscosity of thickness level `t`, `dt` = dx/V the time
/// the wheel takes per sample and `weight` the passes.
#[allow(clippy::too_many_arguments)]
pub(super) fn accumulate<S: Strains>(
    forces: &[f64],
    i0: usize,
    blend: &[Blend],
    thick_level: &[usize],
    fns: &[SubFns<'_, S>],
    f_max: f64,
    lambda_by_t: &[f64],
    dt: f64,
    weight: f64,
    damage_model: &DamageModel,
    fatigue_law: &FatigueLaw,
    (fat, rut_s, rut_a): (&mut [f64], &mut [f64], &mut [f64]),
    scratch: &mut Scratch,
    mut reuse: Reuse<'_>,
) {
    let law = damage_model.subgrade;
    let rainflow = damage_model.cycle_counting == CycleCounting::Rainflow;
    let (read, kept) = (matches!(reuse, Reuse::Read(_)), !matches!(reuse, Reuse::Off));
    // The fatigue, subgrade and viscous responses of one pass at road sample `i` for blend `b`.
    let point = |i: usize, b: &Blend, scratch: &mut Scratch| -> (f64, f64, f64) {
        let (own, other) = (&fns[b.own], &fns[b.other]);
        let (t_own, t_other) = (thick_level[b.own], thick_level[b.other]);
        let same = b.single(own.id, other.id);
        let (so, sb) = (&own.strains, &other.strains);
        let w = if same { 1.0 } else { b.w_own };
        if let Reuse::Store(memos) | Reuse::Read(memos) = &mut reuse {
            // Kept forces (refresh.rs): peaks climbed from their last offsets, sums kept.
            let m = &mut memos[i - i0];
            let full = !read || m.sets != (own.id, other.id);
            m.sets = (own.id, other.id);
            let peak =
                |subgrade: bool, offset: &mut i32| kept_peak(so, sb, subgrade, w, forces, i, f_max, offset, full);
            let d_fat = fatigue_law.damage_per_cycle(peak(false, &mut m.offsets[0]));
            let d_sub = law.rut_per_pass_m(peak(true, &mut m.offsets[1]));
            if !read || m.conv.0.is_nan() {
                m.conv = if same {
                    (damage::convolve_at(forces, own.viscous, i), f64::NAN)
                } else {
                    damage::convolve_pair_at(forces, own.viscous, other.viscous, i)
                };
            } else if !same && m.conv.1.is_nan() {
                m.conv.1 = damage::convolve_at(forces, other.viscous, i);
            }
            let (c_own, c_other) = m.conv;
            let conv = if same {
                c_own / lambda_by_t[t_own]
            } else {
                b.w_own * (c_own / lambda_by_t[t_own]) + (1.0 - b.w_own) * (c_other / lambda_by_t[t_other])
            };
            return (d_fat, d_sub, conv);
        }
        let d_fat = if rainflow {
            // Rainflow needs the whole blended function.
            let (own_b, other_b) = (so.whole_bottom(), sb.whole_bottom());
            let nb = own_b.len().max(other_b.len());
            let bottom: &[f64] = if same {
                own_b
            } else {
                blend_into(&mut scratch.a, own_b, other_b, b.w_own, nb);
                &scratch.a
            };
            scratch.rainflow.count_response(forces, bottom, i);
            scratch.rainflow.damage(|e| fatigue_law.damage_per_cycle(e))
        } else {
            fatigue_law.damage_per_cycle(so.peak(sb, false, w, forces, i, f_max))
        };
        let peak_sub = so.peak(sb, true, w, forces, i, f_max);
        let d_sub = law.rut_per_pass_m(peak_sub);
        // The convolution is linear in I_v: blend the results (identical, and cheaper).
        let conv = if same {
            damage::convolve_at(forces, own.viscous, i) / lambda_by_t[t_own]
        } else {
            let (c_own, c_other) = damage::convolve_pair_at(forces, own.viscous, other.viscous, i);
            b.w_own * (c_own / lambda_by_t[t_own]) + (1.0 - b.w_own) * (c_other / lambda_by_t[t_other])
        };
        (d_fat, d_sub, conv)
    };
    // Equal forces everywhere (static loads, or a vehicle at rest on a flat road): see `add_points`.
    // Not with kept forces: their memos are per point.
    let constant = forces.first().is_some_and(|&f0| forces.iter().all(|&f| f == f0));
    let reach = fns
        .iter()
        .map(|f| {
            let (nb, ns) = f.strains.len();
            nb.max(ns).max(f.viscous.len())
        })
        .max()
        .unwrap_or(0);
    let memo_ok = |i: usize| !kept && constant && i >= reach && i + reach < forces.len();
    add_points(blend, i0, memo_ok, |s| fns[s].id, point, (weight, dt), (fat, rut_s, rut_a), scratch);
}

/// A peak under kept forces (refresh.rs): climbed from `offset` with this increment's functions
/// where `full` is false and the climb stays among the offsets at hand, else the full search
/// ([`Strains::peak`]); `offset` is set to where the peak is.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn kept_peak<S: Strains>(
    so: &S,
    sb: &S,
    subgrade: bool,
    w: f64,
    forces: &[f64],
    i: usize,
    f_max: f64,
    offset: &mut i32,
    full: bool,
) -> f64 {
    let (a, b) = (so.at_hand(subgrade), sb.at_hand(subgrade));
    let hand = if w >= 1.0 { a.len() } else { a.len().min(b.len()) };
    let wb = 1.0 - w;
    // F·I at signed offset o (|o| < hand), the same product the full search forms.
    let value = |o: i64| {
        let k = o.unsigned_abs() as usize;
        let h = if w >= 1.0 { a[k] } else { w * a[k] + wb * b[k] };
        match forces.get(i.wrapping_add_signed(o as isize)) {
            Some(&f) => f * h,
            None => f64::NEG_INFINITY,
        }
    };
    if !full {
        if let Some((o, v)) = refresh::climb(value, i64::from(*offset), hand as i64) {
            *offset = o as i32;
            return v;
        }
    }
    let best = so.peak(sb, subgrade, w, forces, i, f_max);
    let n = {
        let ((nb, ns), (mb, ms)) = (so.len(), sb.len());
        if subgrade {
            ns.max(ms)
        } else {
            nb.max(mb)
        }
    };
    let anywhere = |o: i64| match forces.get(i.wrapping_add_signed(o as isize)) {
        Some(&f) => f * so.value(sb, subgrade, w, o.unsigned_abs() as usize),
        None => f64::NEG_INFINITY,
    };
    *offset = refresh::locate(anywhere, best, n as i64) as i32;
    best
}

/// Adds `weight` passes of every point's responses `point(i, blend)` (fatigue, subgrade rut,
/// viscous convolution; `i` = `i0 + j`) to the damage arrays, the convolution times `dt`.
///
/// Where `memo_ok(i)` (equal forces in time, every function inside the run), a point's responses
/// depend only on its own and its neighbour's function sets and the blend weight — the same
/// operations on the same numbers, so the same bits — and each distinct combination is computed
/// once: a uniform section is one point's work. A set is identified by its id (`id_of(s)` for
/// sub-section `s`, [`SubFns::id`]): one per (thickness, modulus level) pair, or one per
/// sub-section between two levels; either fixes the thickness level.
#[allow(clippy::too_many_arguments)]
fn add_points(
    blend: &[Blend],
    i0: usize,
    memo_ok: impl Fn(usize) -> bool,
    id_of: impl Fn(usize) -> usize,
    mut point: impl FnMut(usize, &Blend, &mut Scratch) -> (f64, f64, f64),
    (weight, dt): (f64, f64),
    (fat, rut_s, rut_a): (&mut [f64], &mut [f64], &mut [f64]),
    scratch: &mut Scratch,
) {
    let mut memo = std::mem::take(&mut scratch.memo);
    memo.clear();
    // The last key looked up and its value: neighbouring points mostly share a key (every point
    // of a uniform section does), and a comparison is cheaper than a hash lookup.
    let mut last: Option<(MemoKey, PointResponses)> = None;
    for (j, b) in blend.iter().enumerate() {
        let i = i0 + j;
        let (d_fat, d_sub, conv) = if !scratch.no_memo && memo_ok(i) {
            let (own, other) = (id_of(b.own), id_of(b.other));
            let key = if b.single(own, other) { (own, own, 1f64.to_bits()) } else { (own, other, b.w_own.to_bits()) };
            match last {
                Some((k, v)) if k == key => v,
                _ => {
                    let v = *memo.entry(key).or_insert_with(|| point(i, b, scratch));
                    last = Some((key, v));
                    v
                }
            }
        } else {
            point(i, b, scratch)
        };
        fat[j] += weight * d_fat;
        rut_s[j] += weight * d_sub;
        rut_a[j] += weight * dt * conv;
    }
    scratch.memo = memo;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::axle_loading::AxleOwners;
    use crate::simulation::functions::{blends, positive_len, InfluenceSet, PeakCaps};
    use crate::simulation::tests::{config, random_thickness, Bells};
    use crate::simulation::InfluenceSource;
    use crate::vehicle::{LoadMode, Tyre};

    #[test]
    fn equal_forces_memo_gives_the_bits_of_every_point_computed() {
        // Random thickness and modulus levels under a static load: the per-combination memo
        // must reproduce the point-by-point computation bit for bit, peak and rainflow.
        let c = config(LoadMode::Static, 1, 1e5, true);
        let inputs = random_thickness(&c);
        let lv = &inputs.thickness;
        let n_m = c.damage.degradation.levels;
        let blend = blends(&c.section);
        let n_sub = c.section.subsections();
        let mod_level: Vec<usize> = (0..n_sub).map(|s| (s * 5 / 3) % 3).collect();
        let src = Bells { dx: 0.1 };
        let tyre = Tyre::super_single();
        let mut table: Vec<Option<InfluenceSet>> = vec![None; lv.values.len() * n_m];
        let mut positive = vec![(1, 1); table.len()];
        let mut caps: Vec<PeakCaps> = (0..table.len()).map(|_| PeakCaps::default()).collect();
        for (t, &h) in lv.values.iter().enumerate() {
            for m in 0..3 {
                let idx = t * n_m + m;
                let mut set = InfluenceSet::default();
                src.influence(&tyre, h, 5000.0 * c.damage.degradation.level_ratio(m), &mut set).unwrap();
                positive[idx] = (positive_len(&set.strain_bottom), positive_len(&set.strain_subgrade));
                damage::tail_cap(&set.strain_bottom, &mut caps[idx].bottom);
                damage::tail_cap(&set.strain_subgrade, &mut caps[idx].subgrade);
                table[idx] = Some(set);
            }
        }
        let lambda: Vec<f64> = lv.values.iter().map(|h| 2e6 * h / 0.25).collect();
        let forces = vec![40_000.0; 100 + blend.len() + 100];
        let law = FatigueLaw::from_mix(12.0, 53.6, crate::materials::FATIGUE_CONSTANT_LR1132);
        let sub_fns = || -> Vec<SubFns<'_, Whole<'_>>> {
            (0..n_sub)
                .map(|sub| {
                    let idx = lv.index[sub] * n_m + mod_level[sub];
                    let set = table[idx].as_ref().unwrap();
                    SubFns {
                        id: std::ptr::from_ref(set) as usize,
                        strains: Whole { set, positive: positive[idx], caps: &caps[idx] },
                        viscous: &set.viscous_unit,
                    }
                })
                .collect()
        };
        for counting in [CycleCounting::Peak, CycleCounting::Rainflow] {
            let mut dm = c.damage;
            dm.cycle_counting = counting;
            let run = |no_memo: bool| {
                let n = blend.len();
                let (mut f, mut s, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
                let mut scratch = Scratch { no_memo, ..Scratch::default() };
                let fns = sub_fns();
                accumulate(
                    &forces,
                    100,
                    &blend,
                    &lv.index,
                    &fns,
                    40_000.0,
                    &lambda,
                    0.1 / 22.5,
                    1e3,
                    &dm,
                    &law,
                    (&mut f, &mut s, &mut a),
                    &mut scratch,
                    Reuse::Off,
                );
                (f, s, a, scratch.memo.len())
            };
            let (memo, direct) = (run(false), run(true));
            assert!(memo.3 > 1 && memo.3 < blend.len(), "{} distinct combinations", memo.3);
            assert_eq!(direct.3, 0);
            for (x, y) in [(&memo.0, &direct.0), (&memo.1, &direct.1), (&memo.2, &direct.2)] {
                assert!(x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits()));
                assert!(x.iter().all(|&v| v > 0.0));
            }
            // The same for a static tandem (axles 13 samples apart, superposed histories).
            let len = forces.len() + 13;
            let tandem =
                AxleForces { first_index: vec![13, 0], forces_n: vec![vec![40_000.0; len], vec![35_000.0; len]] };
            let geo = ArticulatedGeometry {
                r0: 0,
                resumable: false,
                owners: AxleOwners::new(&tandem.first_index, 70),
                tyres: vec![tyre],
                axle_tyre: vec![0, 0],
            };
            let run_axles = |no_memo: bool| {
                let n = blend.len();
                let (mut f, mut s, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
                let mut scratch = Scratch { no_memo, ..Scratch::default() };
                let fns = sub_fns();
                accumulate_axles(
                    &tandem,
                    100,
                    &blend,
                    &lv.index,
                    &[fns],
                    &geo,
                    &lambda,
                    0.1 / 22.5,
                    1e3,
                    &dm,
                    &law,
                    &mut f,
                    &mut s,
                    &mut a,
                    &mut scratch,
                );
                (f, s, a, scratch.memo.len())
            };
            let (memo, direct) = (run_axles(false), run_axles(true));
            assert!(memo.3 > 1 && memo.3 < blend.len(), "{} distinct combinations", memo.3);
            for (x, y) in [(&memo.0, &direct.0), (&memo.1, &direct.1), (&memo.2, &direct.2)] {
                assert!(x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits()));
                assert!(x.iter().all(|&v| v > 0.0));
            }
        }
    }

    type PassArgs<'a> = (&'a [f64], &'a [Blend], &'a [usize], f64, &'a [f64]);

    /// One pass of [`accumulate`] at 22.5 m/s and 1 000 passes.
    fn pass<S: Strains>(
        (forces, blend, thick_level, f_max, lambda): PassArgs<'_>,
        fns: &[SubFns<'_, S>],
        dm: &DamageModel,
        law: &FatigueLaw,
        out: (&mut [f64], &mut [f64], &mut [f64]),
        scratch: &mut Scratch,
    ) {
        accumulate(
            forces,
            100,
            blend,
            thick_level,
            fns,
            f_max,
            lambda,
            0.1 / 22.5,
            1e3,
            dm,
            law,
            out,
            scratch,
            Reuse::Off,
        )
    }

    #[test]
    fn on_demand_peak_searches_read_a_few_offsets_and_give_the_bits_of_whole_sets() {
        // Work counter and oracle: one quarter-car pass with varying forces (no memo) over a
        // real table, random thickness and three modulus levels. On demand, each level pair's
        // searches interpolate a few of its offsets (the cell bounds end them) and give the
        // bits of whole functions with exact tail bounds.
        let c = config(LoadMode::Dynamic, 1, 1e5, true);
        let inputs = random_thickness(&c);
        let lv = &inputs.thickness;
        let n_m = c.damage.degradation.levels;
        let blend = blends(&c.section);
        let n_sub = c.section.subsections();
        let mod_level: Vec<LevelPosition> =
            (0..n_sub).map(|s| LevelPosition { lower: (s * 5 / 3) % 3, frac: 0.0 }).collect();
        let src = crate::study::influences::StudyInfluences::build(&c, [&c.fleet], (0.21, 0.29), 4, 6).unwrap();
        let tyre = c.fleet.vehicles[0].tyre;
        let e_by_t = vec![0.6 * src.tables()[0].1.modulus_range().1; lv.values.len()];
        let present = present_pairs(&mod_level, &lv.index, lv.values.len(), n_m);
        let lambda: Vec<f64> = lv.values.iter().map(|h| 2e6 * h / 0.25).collect();
        // Forces down to 1/5 of the largest, so some searches cannot end inside the prefixes.
        let forces: Vec<f64> =
            (0..200 + blend.len()).map(|i| 40_000.0 * (0.6 + 0.4 * (0.37 * i as f64).sin())).collect();
        let f_max = forces.iter().fold(0.0f64, |m, &f| m.max(f));
        let law = FatigueLaw::from_mix(12.0, 53.6, crate::materials::FATIGUE_CONSTANT_LR1132);
        let deg = c.damage.degradation;
        let run = |holding: Holding| {
            let mut fns = LevelFns::new(lv.values.len() * n_m, lv.values.len(), holding, true, 0);
            fns.fill(&src, &tyre, &lv.values, &e_by_t, &present, n_m, &deg, &mod_level, &lv.index).unwrap();
            let n = blend.len();
            let (mut f, mut s, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            let mut scratch = Scratch::default();
            let (dm, out) = (&c.damage, (&mut f[..], &mut s[..], &mut a[..]));
            let args = (&forces[..], &blend[..], &lv.index[..], f_max, &lambda[..]);
            match holding {
                Holding::Whole => pass(args, &fns.whole(&mod_level, &lv.index, n_m), dm, &law, out, &mut scratch),
                Holding::OnDemand => {
                    pass(args, &fns.on_demand(&mod_level, &lv.index, n_m), dm, &law, out, &mut scratch)
                }
            }
            (f, s, a, fns.offsets_read())
        };
        let (whole, on_demand) = (run(Holding::Whole), run(Holding::OnDemand));
        eprintln!("prefixes (pair, bottom, subgrade, lengths, searches beyond): {:?}", on_demand.3);
        for (x, y) in [(&whole.0, &on_demand.0), (&whole.1, &on_demand.1), (&whole.2, &on_demand.2)] {
            assert!(x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits()));
            assert!(x.iter().all(|&v| v > 0.0));
        }
        let read = &on_demand.3;
        assert_eq!(read.len(), present.iter().filter(|&&p| p).count());
        for &(pair, bottom, subgrade, (nb, ns), _) in read {
            assert!(bottom >= 1 && subgrade >= 1, "pair {pair}");
            assert!(
                bottom <= nb / 4 && subgrade <= ns / 4,
                "pair {pair}: {bottom} of {nb}, {subgrade} of {ns} offsets"
            );
        }
        // Both ways of ending a search were taken (the oracle covers the rare one too).
        let whole_searches: usize = read.iter().map(|r| r.4).sum();
        assert!(whole_searches > 0 && whole_searches < blend.len(), "{whole_searches} searches beyond the prefixes");
    }

    #[test]
    fn kept_forces_give_the_full_search_bits_and_stay_within_the_drift_bound() {
        // One quarter-car pass over a real table with random thickness and three modulus
        // levels: under kept forces F̂ a refresh (Store) and a reuse (Read, climbs from the
        // stored offsets, sums kept) give the bits of the full computation under F̂, at the
        // refresh's functions and at another modulus; and against this increment's forces F
        // (drift δ) every point is within the bound of refresh.rs: peaks and sums within a
        // factor 1 ± δ, so fatigue within (1 − δ)^−k2 and the subgrade rut within (1 − δ)^−L2.
        let c = config(LoadMode::Dynamic, 1, 1e5, true);
        let inputs = random_thickness(&c);
        let lv = &inputs.thickness;
        let n_m = c.damage.degradation.levels;
        let blend = blends(&c.section);
        let n_sub = c.section.subsections();
        let mod_level: Vec<LevelPosition> =
            (0..n_sub).map(|s| LevelPosition { lower: (s * 5 / 3) % 3, frac: 0.0 }).collect();
        let src = crate::study::influences::StudyInfluences::build(&c, [&c.fleet], (0.21, 0.29), 4, 6).unwrap();
        let tyre = c.fleet.vehicles[0].tyre;
        let e_top = src.tables()[0].1.modulus_range().1;
        let present = present_pairs(&mod_level, &lv.index, lv.values.len(), n_m);
        let lambda: Vec<f64> = lv.values.iter().map(|h| 2e6 * h / 0.25).collect();
        let now: Vec<f64> = (0..200 + blend.len()).map(|i| 40_000.0 * (0.8 + 0.2 * (0.37 * i as f64).sin())).collect();
        let kept: Vec<f64> = now.iter().enumerate().map(|(i, f)| f * (1.0 + 2e-3 * (0.11 * i as f64).cos())).collect();
        let delta = now.iter().zip(&kept).map(|(n, k)| (n - k).abs() / k).fold(0.0f64, f64::max);
        assert!(delta > 1.9e-3 && delta < 2.01e-3, "δ = {delta}");
        let law = FatigueLaw::from_mix(12.0, 53.6, crate::materials::FATIGUE_CONSTANT_LR1132);
        let deg = c.damage.degradation;
        let memos = std::cell::RefCell::new(vec![refresh::PointMemo::default(); blend.len()]);
        let run = |forces: &[f64], e: f64, reuse: Option<bool>| {
            let e_by_t = vec![e; lv.values.len()];
            let mut fns = LevelFns::new(lv.values.len() * n_m, lv.values.len(), Holding::OnDemand, true, 0);
            fns.fill(&src, &tyre, &lv.values, &e_by_t, &present, n_m, &deg, &mod_level, &lv.index).unwrap();
            let n = blend.len();
            let (mut f, mut s, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            let f_max = forces.iter().fold(0.0f64, |m, &f| m.max(f));
            let mut memos = memos.borrow_mut();
            let reuse = match reuse {
                None => Reuse::Off,
                Some(false) => Reuse::Store(&mut memos),
                Some(true) => Reuse::Read(&mut memos),
            };
            let mut scratch = Scratch::default();
            accumulate(
                forces,
                100,
                &blend,
                &lv.index,
                &fns.on_demand(&mod_level, &lv.index, n_m),
                f_max,
                &lambda,
                0.1 / 22.5,
                1e3,
                &c.damage,
                &law,
                (&mut f, &mut s, &mut a),
                &mut scratch,
                reuse,
            );
            (f, s, a)
        };
        let bits = |x: &(Vec<f64>, Vec<f64>, Vec<f64>), y: &(Vec<f64>, Vec<f64>, Vec<f64>)| {
            [(&x.0, &y.0), (&x.1, &y.1), (&x.2, &y.2)]
                .iter()
                .all(|(p, q)| p.iter().zip(q.iter()).all(|(a, b)| a.to_bits() == b.to_bits()))
        };
        let (e1, e2) = (0.6 * e_top, 0.35 * e_top);
        let full_kept = run(&kept, e1, None);
        assert!(bits(&run(&kept, e1, Some(false)), &full_kept), "a refresh is the full computation");
        assert!(memos.borrow().iter().all(|m| m.conv.0 > 0.0), "every point's sum kept");
        assert!(bits(&run(&kept, e1, Some(true)), &full_kept), "a reuse at the same functions");
        assert!(bits(&run(&kept, e2, Some(true)), &run(&kept, e2, None)), "a reuse at another modulus");
        // Against this increment's forces: the drift bound, point by point.
        let exact = run(&now, e2, None);
        let approx = run(&kept, e2, Some(true));
        let rel = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(a, b)| (a / b - 1.0).abs()).fold(0.0f64, f64::max);
        let (fat, sub, visc) = (rel(&approx.0, &exact.0), rel(&approx.1, &exact.1), rel(&approx.2, &exact.2));
        eprintln!("δ = {delta:e}: fatigue {fat:e}, subgrade {sub:e}, viscous {visc:e} (largest relative)");
        let slack = 1e-12;
        // |ε − ε̂| ≤ δ·ε̂ gives ε̂/ε within [1/(1 + δ), 1/(1 − δ)].
        let bound = |p: f64| (1.0 - delta).powf(-p) - 1.0 + slack;
        assert!(fat <= bound(law.k2), "fatigue {fat} (k2 = {})", law.k2);
        assert!(sub <= bound(c.damage.subgrade.l2), "subgrade {sub}");
        // The viscous sums: |Σ (F − F̂)·I_v| ≤ δ·Σ F̂·|I_v| (I_v changes sign along the road).
        let mut fns = LevelFns::new(lv.values.len() * n_m, lv.values.len(), Holding::OnDemand, true, 0);
        let e_by_t = vec![e2; lv.values.len()];
        fns.fill(&src, &tyre, &lv.values, &e_by_t, &present, n_m, &deg, &mod_level, &lv.index).unwrap();
        let sub_fns = fns.on_demand(&mod_level, &lv.index, n_m);
        let per_pass = 1e3 * 0.1 / 22.5;
        for (j, b) in blend.iter().enumerate() {
            let abs_sum = |s: usize| {
                let abs: Vec<f64> = sub_fns[s].viscous.iter().map(|v| v.abs()).collect();
                damage::convolve_at(&kept, &abs, 100 + j) / lambda[lv.index[s]]
            };
            let limit = delta * per_pass * (b.w_own * abs_sum(b.own) + (1.0 - b.w_own) * abs_sum(b.other));
            let off = (approx.2[j] - exact.2[j]).abs();
            assert!(off <= limit * (1.0 + 1e-9), "point {j}: viscous rut off by {off:e} > {limit:e}");
        }
        // The bound is not loose by orders: the forces' drift shows in the responses.
        assert!(fat > 0.2 * delta && visc > 0.05 * delta, "fatigue {fat}, viscous {visc}, δ = {delta}");
    }
}
