//! One WLPPM instance: the whole-life loop (paper Fig 1; docs/model.md §2 "One increment",
//! "Criteria").
//!
//! ## Geometry
//!
//! The evaluated section has `N = length/dx` points at x_j = j·dx (0.1 m default), grouped into
//! sub-sections of `subsection_m` (0.5 m) that each carry one asphalt-thickness level (fixed)
//! and one modulus-degradation level (updated after every increment, Eq 16). The road the
//! vehicles drive on is longer: a **lead-in** before the section lets the quarter-car dynamics
//! settle, and a short **lead-out** after it keeps every influence function inside the sampled
//! forces. Road sample `lead_in + j` is section point `j`.
//!
//! ## One increment
//!
//! 1. Every vehicle of the fleet is driven over the current road (or applies its static load),
//!    giving its tyre force at every road sample.
//! 2. The increment is split into climate slices (the calendar months it spans, merged when
//!    nothing differs between them). For each slice, each vehicle and each (thickness level,
//!    modulus level) present, the asphalt modulus E = E0·(E/E0)_level with E0 from Eq 2, 4, 6–8
//!    at that slice's air temperature, the layer's thickness, the vehicle's speed and the age, and
//!    the asphalt viscosity λ_a from Eq 13–14, select influence functions from the
//!    [`InfluenceSource`].
//! 3. At each point the influence functions of its sub-section are blended linearly with the
//!    neighbouring sub-section's (weight ½ at a boundary, 1 at a sub-section centre; paper,
//!    "Pavement stiffness variations"), and the damage kernels of [`crate::damage`] give the
//!    per-pass fatigue (peak or rainflow, Eq 10–12), subgrade rut (Eq 15, peak counting) and
//!    viscous asphalt rut ((1/V)·∫F·I_v dξ), weighted by the slice's passes × the vehicle's share.
//!    For the convolution (linear in I) the blend is applied to the results, which is identical.
//!    The peak searches walk outward from the point and stop once the forces' maximum times
//!    the influence functions' tail bound cannot beat the best product so far
//!    ([`damage::peak_response_blend`]): the same number as a full scan, at a fraction of it.
//! 4. The rut (asphalt + subgrade) is subtracted from the section's profile. The lead-in is
//!    lowered by the rut at the section entrance and the lead-out by the rut at its exit, so the
//!    road stays continuous and no artificial step excites the vehicles (a constant offset of
//!    the whole lead-in, where the vehicle starts in equilibrium, excites nothing).
//! 5. With modulus feedback on, each sub-section's level is set from its mean fatigue damage by
//!    Eq 16 and `damage.modulus_stepping` (nearest level, the level once reached, or — continuous
//!    — a position between two adjacent levels whose influence functions are then interpolated
//!    linearly, [`damage::ModulusStepping`]).
//!
//! A history row (passes, time, rut mean / percentile / max with its asphalt and subgrade parts,
//! fatigue mean / percentile / max, IRI of the section, mean modulus ratio, lift-off count) is
//! recorded after every increment; row 0 is the initial state. Critical and failure pass counts
//! are interpolated in the history ([`crate::aggregate::Criteria`]).
//!
//! Units: lengths m (rut reported in mm in the history), forces N, moduli MPa.

use serde::{Deserialize, Serialize};

use crate::axle_loading::{self, AxleFunction, AxleOwners};
use crate::climate::{Climate, IncrementTemperature, HOURS_PER_MONTH};
use crate::damage::{
    self, CycleCounting, LevelPosition, ModulusDegradation, ModulusStepping, Rainflow, SubgradeRutLaw,
};
use crate::history::{percentile_select, Criteria};
use crate::materials::{Asphalt, FatigueLaw, MixDesign};
use crate::profile::{IriFilter, Levels};
use crate::vehicle::repeatability::VehicleRun;
use crate::vehicle::{AxleForces, Fleet, LoadMode, PitchPlaneSim, QuarterCarSim, Tyre};
use crate::{Error, Result};

// ---------------------------------------------------------------------------------------------
// Configuration
// ---------------------------------------------------------------------------------------------

/// The asphalt layer: nominal thickness, Poisson's ratio, mix design and ageing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AsphaltLayer {
    /// Nominal (mean) thickness (m).
    pub thickness_m: f64,
    /// Poisson's ratio (paper: 0.4).
    pub poisson: f64,
    /// Mix design (Eq 5–7, 11, 14).
    pub mix: MixDesign,
    /// Ageing reaction constant Λ of Eq 8 (°C²/h), `None` = no ageing.
    pub ageing_lambda: Option<f64>,
}

/// The layers under the asphalt: granular sub-base and semi-infinite subgrade.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LowerLayers {
    /// Granular sub-base thickness (m; paper: 0.2).
    pub granular_thickness_m: f64,
    /// Granular sub-base modulus (MPa; paper: 100).
    pub granular_modulus_mpa: f64,
    /// Granular sub-base Poisson's ratio (paper: 0.3).
    pub granular_poisson: f64,
    /// Subgrade modulus (MPa; Eq 9: 10·CBR).
    pub subgrade_modulus_mpa: f64,
    /// Subgrade Poisson's ratio (paper: 0.4).
    pub subgrade_poisson: f64,
}

/// The evaluated section and the road around it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Section {
    /// Evaluated length (m; paper: 100).
    pub length_m: f64,
    /// Point spacing (m; paper: 0.1).
    pub dx_m: f64,
    /// Sub-section length for thickness and modulus levels (m; paper: 0.5).
    pub subsection_m: f64,
    /// Road before the section, for the vehicle dynamics to settle (m).
    pub lead_in_m: f64,
    /// Road after the section, at least the influence functions' reach (m).
    pub lead_out_m: f64,
}

impl Section {
    /// Number of evaluated points, round(length/dx).
    pub fn points(&self) -> usize {
        (self.length_m / self.dx_m).round() as usize
    }
    /// Number of lead-in samples, round(lead_in/dx).
    pub fn lead_in_points(&self) -> usize {
        (self.lead_in_m / self.dx_m).round() as usize
    }
    /// Number of lead-out samples, round(lead_out/dx).
    pub fn lead_out_points(&self) -> usize {
        (self.lead_out_m / self.dx_m).round() as usize
    }
    /// Total road samples: lead-in + section + lead-out.
    pub fn road_points(&self) -> usize {
        self.lead_in_points() + self.points() + self.lead_out_points()
    }
    /// Number of sub-sections, ceil(points·dx/subsection) (the last may be shorter).
    pub fn subsections(&self) -> usize {
        crate::profile::sections::subsection_count(self.points(), self.dx_m, self.subsection_m)
    }
}

/// How the horizon is divided into increments (profile and modulus updates).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Increments {
    /// Each increment spans this many months of traffic (minor road: 1).
    Months(u32),
    /// The horizon is split into this many equal increments (simplified case: 80).
    Count(u32),
}

/// Traffic volume and time stepping.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Traffic {
    /// Passes of the whole fleet per year, spread evenly over the months (default 75 000).
    pub passes_per_year: f64,
    /// Cumulative passes at which the simulation stops.
    pub horizon_passes: f64,
    /// Increment definition.
    pub increments: Increments,
}

pub use crate::response::influence::ViscousMethod;

/// Damage laws and feedback switches.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DamageModel {
    /// Last term of log10 k1 in Eq 11 (default −40.7, LR1132; printed −46.06).
    pub fatigue_constant: f64,
    /// Cycle counting for fatigue.
    pub cycle_counting: CycleCounting,
    /// Subgrade rut law (Eq 15).
    pub subgrade: SubgradeRutLaw,
    /// Modulus degradation (Eq 16) and its levels.
    pub degradation: ModulusDegradation,
    /// Whether fatigue damage lowers the asphalt modulus of later increments.
    pub modulus_feedback: bool,
    /// Whether the vehicles drive the rutted profile of later increments (the paper's profile
    /// feedback); off, they drive the initial profile throughout (the rut is still accumulated
    /// and recorded) — with `modulus_feedback` off too, the loads of every increment are those
    /// of the initial road, the "no feedback" reference of a life decomposition.
    pub profile_feedback: bool,
    /// Viscous rut method.
    pub viscous_method: ViscousMethod,
}

/// Everything that defines one WLPPM instance except the random inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct InstanceConfig {
    /// Asphalt layer.
    pub asphalt: AsphaltLayer,
    /// Granular and subgrade layers.
    pub lower: LowerLayers,
    /// Section geometry.
    pub section: Section,
    /// Monthly climate (Eq 1).
    pub climate: Climate,
    /// Traffic and increments.
    pub traffic: Traffic,
    /// Damage laws.
    pub damage: DamageModel,
    /// Critical and failure criteria.
    pub criteria: Criteria,
    /// The vehicle fleet.
    pub fleet: Fleet,
    /// Dynamic or static tyre forces.
    pub loads: LoadMode,
    /// Pass counts at which whole profiles are kept (the first increment reaching each is used);
    /// the initial state is always kept when this is non-empty.
    pub snapshot_passes: Vec<f64>,
    /// Internal quarter-car sub-steps per profile interval (1 is exact for a piecewise-linear road).
    pub vehicle_substeps: usize,
}

/// The random (or measured) inputs of one instance.
#[derive(Debug, Clone, PartialEq)]
pub struct InstanceInputs {
    /// Initial road elevation (m, up positive) at spacing dx: lead-in, section, lead-out
    /// ([`Section::road_points`] samples).
    pub road_m: Vec<f64>,
    /// Asphalt thickness level of every sub-section (values in m).
    pub thickness: Levels,
}

// ---------------------------------------------------------------------------------------------
// Influence functions
// ---------------------------------------------------------------------------------------------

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
pub trait InfluenceSource: Sync {
    /// Influence functions for the tyre, asphalt thickness `h_m` and asphalt modulus `e_mpa`,
    /// written into `out` (buffers reused to avoid allocation in the loop).
    fn influence(&self, tyre: &Tyre, h_m: f64, e_mpa: f64, out: &mut InfluenceSet) -> Result<()>;
    /// Profile spacing the functions are sampled at (m).
    fn dx_m(&self) -> f64;
    /// The most offsets (k = 0..n) any function of this source has: how far before the section
    /// the forces are needed.
    fn max_len(&self) -> usize;
}

// ---------------------------------------------------------------------------------------------
// Outputs
// ---------------------------------------------------------------------------------------------

pub use crate::history::{CriterionPasses, FailureMode, IncrementRecord};

/// The section's state per point at one pass count.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Cumulative passes.
    pub passes: f64,
    /// Surface elevation of the section's points (m, up positive).
    pub elevation_m: Vec<f64>,
    /// Asphalt (viscous) rut per point (m).
    pub rut_asphalt_m: Vec<f64>,
    /// Subgrade rut per point (m).
    pub rut_subgrade_m: Vec<f64>,
    /// Miner fatigue damage per point.
    pub fatigue: Vec<f64>,
    /// Asphalt thickness per point (its sub-section's level, m).
    pub thickness_m: Vec<f64>,
    /// Modulus ratio E/E0 per point (its sub-section's level).
    pub modulus_ratio: Vec<f64>,
}

/// Everything one instance produces.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Row 0 = initial state, then one row per increment.
    pub history: Vec<IncrementRecord>,
    /// When the critical thresholds were reached.
    pub critical: CriterionPasses,
    /// When the failure thresholds were reached.
    pub failure: CriterionPasses,
    /// Whole-section snapshots at the requested pass counts.
    pub snapshots: Vec<Snapshot>,
    /// Distinct material-range warnings raised during the run.
    pub warnings: Vec<String>,
    /// Spatial repeatability of the fleet's tyre forces over the section on the initial road
    /// (dynamic loads only; [`FleetRepeatability`]).
    pub repeatability: Option<FleetRepeatability>,
}

/// How alike the fleet's vehicles load the section's spots, from their tyre forces over the
/// initial road ([`crate::vehicle::repeatability`]): one number each per realization.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FleetRepeatability {
    /// Spatial repeatability (Cole and Cebon): share-weighted mean Pearson correlation of the
    /// force histories (by road position) of **corresponding axles** of different vehicle types,
    /// pooled over axle positions; `None` for a fleet of one vehicle type.
    pub force_correlation: Option<f64>,
    /// 95th percentile of the fleet-normalised aggregate force `Σ_k w_k F_k(x)⁴ / mean` along
    /// the section (1 when every spot is loaded alike).
    pub force_concentration: f64,
    /// The same with the fatigue law's exponent k2 (Eq 10).
    pub force_concentration_fatigue: f64,
    /// The same with the subgrade law's exponent L2 (Eq 15).
    pub force_concentration_subgrade: f64,
    /// 95th percentile of `Σ_k w_k F_k(x)⁴` over its static value `Σ_k w_k W_k⁴`.
    pub aggregate_p95_static: f64,
    /// The same with the exponent k2.
    pub aggregate_p95_static_fatigue: f64,
    /// The same with the exponent L2.
    pub aggregate_p95_static_subgrade: f64,
}

/// The exponent of [`FleetRepeatability::force_concentration`] (the fourth-power law).
pub const REPEATABILITY_EXPONENT: f64 = 4.0;

impl Outcome {
    /// The last history row (the state at the horizon).
    pub fn last(&self) -> &IncrementRecord {
        self.history.last().expect("a history has at least its initial row")
    }
}

// ---------------------------------------------------------------------------------------------
// The loop
// ---------------------------------------------------------------------------------------------

/// A climate slice of an increment: part of one calendar month.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Slice {
    air_c: f64,
    hours: f64,
    passes: f64,
}

/// Per-point blending: own sub-section, neighbour and the own weight.
#[derive(Debug, Clone, Copy)]
struct Blend {
    own: usize,
    other: usize,
    w_own: f64,
}

impl Blend {
    /// True when the point takes one set alone: its own and its neighbour's are the same
    /// (`own`, `other` the two sub-sections' sets) or its own weight is 1.
    fn single(&self, own: &InfluenceSet, other: &InfluenceSet) -> bool {
        std::ptr::eq(own, other) || self.w_own >= 1.0
    }
}

/// Checks an instance before it runs; every problem is reported with its field.
pub fn validate(config: &InstanceConfig, inputs: &InstanceInputs) -> Result<()> {
    let mut errs = Vec::new();
    let src = "instance";
    let s = &config.section;
    let mut need = |ok: bool, field: &str, problem: String| {
        if !ok {
            errs.push(Error::input(src, field, problem, None));
        }
    };
    need(s.dx_m.is_finite() && s.dx_m > 0.0, "section.dx_m", format!("must be > 0, got {}", s.dx_m));
    need(
        s.length_m.is_finite() && s.length_m >= 10.0 * s.dx_m,
        "section.length_m",
        format!("must be ≥ 10·dx, got {}", s.length_m),
    );
    need(
        s.subsection_m.is_finite() && s.subsection_m >= s.dx_m,
        "section.subsection_m",
        format!("must be ≥ dx, got {}", s.subsection_m),
    );
    need(
        s.lead_in_m.is_finite() && s.lead_in_m >= 0.0,
        "section.lead_in_m",
        format!("must be ≥ 0, got {}", s.lead_in_m),
    );
    need(
        s.lead_out_m.is_finite() && s.lead_out_m >= 0.0,
        "section.lead_out_m",
        format!("must be ≥ 0, got {}", s.lead_out_m),
    );
    let t = &config.traffic;
    need(
        t.passes_per_year.is_finite() && t.passes_per_year > 0.0,
        "traffic.passes_per_year",
        format!("must be > 0, got {}", t.passes_per_year),
    );
    need(
        t.horizon_passes.is_finite() && t.horizon_passes > 0.0,
        "traffic.horizon_passes",
        format!("must be > 0, got {}", t.horizon_passes),
    );
    match t.increments {
        Increments::Months(m) => need(m > 0, "traffic.increment_months", "must be ≥ 1".into()),
        Increments::Count(n) => need(n > 0, "traffic.increments", "must be ≥ 1".into()),
    }
    need(config.vehicle_substeps >= 1, "vehicle_substeps", "must be ≥ 1".into());
    let h = config.asphalt.thickness_m;
    need(h.is_finite() && h > 0.0, "pavement.asphalt.thickness_mm", format!("must be > 0, got {}", h * 1e3));
    if s.dx_m > 0.0 && s.subsection_m > 0.0 && s.length_m > 0.0 {
        need(
            inputs.road_m.len() == s.road_points(),
            "road",
            format!(
                "has {} samples, the section needs lead-in + section + lead-out = {}",
                inputs.road_m.len(),
                s.road_points()
            ),
        );
        need(
            inputs.thickness.index.len() == s.subsections(),
            "thickness",
            format!("has {} sub-sections, the section has {}", inputs.thickness.index.len(), s.subsections()),
        );
    }
    need(inputs.road_m.iter().all(|v| v.is_finite()), "road", "contains a non-finite elevation".into());
    need(
        inputs.thickness.values.iter().all(|v| v.is_finite() && *v > 0.0),
        "thickness",
        "every level must be a finite thickness > 0".into(),
    );
    match errs.len() {
        0 => Ok(()),
        1 => Err(errs.pop().expect("one error")),
        _ => Err(Error::Inputs(errs)),
    }
}

/// The climate slices of an increment spanning months [t0, t1) of traffic: calendar-month
/// pieces, merged where neither temperature nor age differs (no ageing and equal temperature).
///
/// With [`IncrementTemperature::Averaged`] (the paper's rule for increments longer than a month)
/// the increment is one slice: the time-weighted mean of its months' Eq 1 temperatures, at the
/// age of the increment's mid-time.
fn slices(config: &InstanceConfig, t0_months: f64, t1_months: f64, passes: f64) -> Vec<Slice> {
    let span = t1_months - t0_months;
    if config.climate.increment_temperature == IncrementTemperature::Averaged && span > 0.0 {
        let air = config.climate.mean_air_temperature_between(t0_months, t1_months);
        let hours = 0.5 * (t0_months + t1_months) * HOURS_PER_MONTH;
        return vec![Slice { air_c: air, hours, passes }];
    }
    let mut out: Vec<Slice> = Vec::new();
    let mut t = t0_months;
    while t < t1_months - 1e-12 {
        let month = t.floor();
        let end = (month + 1.0).min(t1_months);
        let frac = (end - t) / span;
        let air = config.climate.air_temperature(month as u64);
        let hours = 0.5 * (t + end) * HOURS_PER_MONTH;
        let p = passes * frac;
        let ageing = config.asphalt.ageing_lambda.is_some();
        match out.iter_mut().find(|s| !ageing && s.air_c == air) {
            Some(s) => s.passes += p,
            None => out.push(Slice { air_c: air, hours, passes: p }),
        }
        t = end;
    }
    out
}

/// The blend of every section point (see the module doc, step 3).
fn blends(section: &Section) -> Vec<Blend> {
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

/// Runs one WLPPM instance to the horizon.
pub fn run_instance(
    config: &InstanceConfig,
    inputs: &InstanceInputs,
    influences: &dyn InfluenceSource,
) -> Result<Outcome> {
    validate(config, inputs)?;
    let sec = config.section;
    let dx = sec.dx_m;
    if (influences.dx_m() - dx).abs() > 1e-12 * dx {
        return Err(Error::input(
            "instance",
            "section.dx_m",
            format!("{dx} m differs from the influence tables' spacing {} m", influences.dx_m()),
            None,
        ));
    }
    let n = sec.points();
    let n_sub = sec.subsections();
    let i0 = sec.lead_in_points();
    let asphalt = Asphalt::new(config.asphalt.mix, config.asphalt.ageing_lambda);
    let fatigue_law: FatigueLaw = asphalt.fatigue_law(config.damage.fatigue_constant);
    let blend = blends(&sec);
    let levels = &inputs.thickness;
    let n_t = levels.values.len();
    let n_m = config.damage.degradation.levels.max(1);
    let point_thickness: Vec<f64> = blend.iter().map(|b| levels.value_of(b.own)).collect();

    let sims: Vec<QuarterCarSim> = config.fleet.simulators(dx, config.vehicle_substeps)?;
    let iri_filter = IriFilter::new(dx)?;
    let initial_road = inputs.road_m.clone();
    let mut road = inputs.road_m.clone();

    // State.
    let mut rut_a = vec![0.0; n];
    let mut rut_s = vec![0.0; n];
    let mut fat = vec![0.0; n];
    let mut mod_level = vec![LevelPosition::default(); n_sub];

    // Increment plan.
    let months_per_pass = 12.0 / config.traffic.passes_per_year;
    let (n_inc, passes_per_inc) = match config.traffic.increments {
        Increments::Months(m) => {
            let p = config.traffic.passes_per_year * f64::from(m) / 12.0;
            ((config.traffic.horizon_passes / p - 1e-9).ceil().max(1.0) as u32, p)
        }
        Increments::Count(c) => (c, config.traffic.horizon_passes / f64::from(c)),
    };

    let mut warnings: Vec<String> = Vec::new();
    let mut history = Vec::with_capacity(n_inc as usize + 1);
    let mut scratch = Scratch::default();
    let section_road = |road: &[f64]| road[i0..=i0 + n.min(road.len() - i0 - 1)].to_vec();
    history.push(record(
        0,
        0.0,
        0.0,
        f64::NAN,
        &rut_a,
        &rut_s,
        &fat,
        &mod_level,
        &config.damage.degradation,
        &config.criteria,
        iri_filter.iri(&section_road(&road))?,
        0,
        &mut scratch,
    )?);
    history[0].air_temperature_c = config.climate.mean_air_temperature(0, 12);

    let mut snapshots = Vec::new();
    let mut pending: Vec<f64> = config.snapshot_passes.clone();
    pending.sort_by(f64::total_cmp);
    // The section's state (the damage arrays change every increment; the rest is fixed).
    let snap = |passes, road: &[f64], rut_a: &[f64], rut_s: &[f64], fat: &[f64], mod_level: &[LevelPosition]| {
        snapshot(
            passes,
            &road[i0..i0 + n],
            rut_a,
            rut_s,
            fat,
            &point_thickness,
            &blend,
            mod_level,
            &config.damage.degradation,
        )
    };
    if !pending.is_empty() {
        snapshots.push(snap(0.0, &road, &rut_a, &rut_s, &fat, &mod_level));
        pending.retain(|&p| p > 0.0);
    }

    // Per-(thickness level, modulus level) influence functions for the current vehicle/slice:
    // one set for the quarter-car in hand, one per tyre of the articulated vehicle in hand.
    let continuous =
        config.damage.modulus_feedback && config.damage.degradation.stepping == ModulusStepping::Continuous;
    let n_cont = if continuous { n_sub } else { 0 };
    let mut qc_fns = LevelFns::new(n_t * n_m, n_cont);
    let max_tyres = config.fleet.articulated.iter().map(|a| a.tyres().len()).max().unwrap_or(0);
    let mut art_fns: Vec<LevelFns> = (0..max_tyres).map(|_| LevelFns::new(n_t * n_m, n_cont)).collect();
    let mut forces: Vec<f64> = Vec::with_capacity(road.len());
    let mut full_forces: Vec<f64> = Vec::with_capacity(road.len());
    // Forces are needed from `reach` samples before the section (the influence functions' reach).
    let reach = influences.max_len() + 2;
    let i_cap = i0.saturating_sub(reach);
    let mut lead_in_state: Vec<Option<crate::vehicle::VehicleState>> = vec![None; sims.len()];
    let mut inc_rut_a = vec![0.0; n];
    let mut inc_rut_s = vec![0.0; n];
    let mut inc_fat = vec![0.0; n];

    // Articulated vehicles: the run starts with the rearmost axle at road sample `r0` (the front
    // axle then at `i_cap`); the lead-in before it is simulated once, as for the quarter-cars.
    let art = &config.fleet.articulated;
    let art_sims: Vec<PitchPlaneSim> = config.fleet.articulated_simulators(dx)?;
    let mut art_geometry = Vec::with_capacity(art.len());
    for (a, sim) in art.iter().zip(&art_sims) {
        let span = sim.offsets().iter().copied().max().unwrap_or(0);
        if sec.lead_out_points() < span + reach {
            return Err(Error::input(
                "instance",
                "section.lead_out_m",
                format!(
                    "{} m is too short for the articulated vehicle `{}`: its axles span {:.1} m and the influence functions reach {:.1} m",
                    sec.lead_out_m,
                    a.name,
                    span as f64 * dx,
                    reach as f64 * dx
                ),
                Some(&format!("set section.lead_out_m ≥ {:.0}", ((span + reach) as f64 * dx).ceil())),
            ));
        }
        let tyres = a.tyres();
        let axle_tyre: Vec<usize> = a
            .model
            .axle_groups
            .iter()
            .flat_map(|g| {
                std::iter::repeat_n(tyres.iter().position(|t| *t == g.tyre).expect("own tyre"), g.positions_m.len())
            })
            .collect();
        let r0 = i_cap.saturating_sub(span);
        let first: Vec<usize> = sim.offsets().iter().map(|&o| span - o).collect();
        art_geometry.push(ArticulatedGeometry {
            r0,
            resumable: i_cap >= span,
            owners: AxleOwners::new(&first, reach + influences.max_len()),
            tyres,
            axle_tyre,
        });
    }
    let mut art_state: Vec<Option<Vec<f64>>> = vec![None; art.len()];
    let mut axle_forces = AxleForces::default();
    let mut full_axle_forces = AxleForces::default();
    let mut repeatability = None;

    let mut passes_done = 0.0;
    let mut stopped = false;
    for k in 1..=n_inc {
        let passes = passes_per_inc.min(config.traffic.horizon_passes - passes_done).max(0.0);
        let t0 = passes_done * months_per_pass;
        let t1 = (passes_done + passes) * months_per_pass;
        let slices = slices(config, t0, t1, if stopped { 0.0 } else { passes });
        inc_rut_a.iter_mut().for_each(|v| *v = 0.0);
        inc_rut_s.iter_mut().for_each(|v| *v = 0.0);
        inc_fat.iter_mut().for_each(|v| *v = 0.0);
        let mut liftoffs = 0u64;

        // Which (thickness, modulus) level pairs occur.
        let mut present = vec![false; n_t * n_m];
        for s in 0..n_sub {
            let p = mod_level[s];
            present[levels.index[s] * n_m + p.lower] = true;
            if p.frac > 0.0 {
                present[levels.index[s] * n_m + p.lower + 1] = true;
            }
        }
        // A tyre's influence functions at every present level pair, at a slice's moduli.
        let fill = |fns: &mut LevelFns, tyre: &Tyre, e_by_t: &[f64]| {
            fns.fill(
                influences,
                tyre,
                &levels.values,
                e_by_t,
                &present,
                n_m,
                &config.damage.degradation,
                &mod_level,
                &levels.index,
            )
        };

        // After the model-validity stop the state is held (see `Criteria::stop_rut_mm`).
        let vehicles = if stopped { &config.fleet.vehicles[..0] } else { &config.fleet.vehicles[..] };
        // Force histories of the first increment, for the spatial-repeatability measure.
        let measure = k == 1 && config.loads == LoadMode::Dynamic && !stopped;
        let mut runs: Vec<VehicleRun> = Vec::new();
        // The road the vehicles drive (the initial one throughout without profile feedback).
        let drive: &[f64] = if config.damage.profile_feedback { &road } else { &initial_road };
        for (v, (veh, sim)) in vehicles.iter().zip(&sims).enumerate() {
            // The lead-in only ever moves by a constant (the entrance rut), which leaves the
            // quarter-car's trajectory unchanged (translation invariance): simulate it once,
            // then resume every later increment at `i_cap`, just before the section.
            let stats = match config.loads {
                LoadMode::Static => sim.forces(LoadMode::Static, &drive[i_cap..], &mut forces)?,
                LoadMode::Dynamic => match &lead_in_state[v] {
                    Some(state) => sim.tyre_forces_resumable(Some(state), &drive[i_cap..], None, &mut forces)?.0,
                    None => {
                        let (stats, state) = sim.tyre_forces_resumable(None, drive, Some(i_cap), &mut full_forces)?;
                        lead_in_state[v] = state;
                        forces.clear();
                        forces.extend_from_slice(&full_forces[i_cap..]);
                        stats
                    }
                },
            };
            liftoffs += stats.liftoff_events as u64;
            // A tyre force is finite and never negative (lift-off gives 0): the peak searches'
            // early end relies on it (`damage::peak_response_blend`). Static forces are all W.
            let check = if config.loads == LoadMode::Static { &forces[..forces.len().min(1)] } else { &forces[..] };
            if check.iter().any(|f| !(f.is_finite() && *f >= 0.0)) {
                return Err(Error::numerical(
                    "quarter-car",
                    format!("non-finite or negative tyre force for vehicle `{}`", veh.name),
                ));
            }
            if measure {
                runs.push(VehicleRun {
                    forces: section_forces(&[forces.as_slice()], &[i_cap], i0, n),
                    share: veh.share,
                    static_loads_n: vec![sim.static_load_n()],
                });
            }
            let f_max = forces.iter().fold(0.0f64, |m, &f| m.max(f));
            for sl in &slices {
                let weight = sl.passes * veh.share;
                if weight <= 0.0 {
                    continue;
                }
                let (e_by_t, lambda_by_t) =
                    slice_states(&asphalt, sl, &levels.values, veh.speed_m_per_s, &mut warnings);
                fill(&mut qc_fns, &veh.tyre, &e_by_t)?;
                let fns = qc_fns.fns(&mod_level, &levels.index, n_m);
                accumulate(
                    &forces,
                    i0 - i_cap,
                    &blend,
                    &levels.index,
                    &fns,
                    f_max,
                    &lambda_by_t,
                    dx / veh.speed_m_per_s,
                    weight,
                    &config.damage,
                    &fatigue_law,
                    &mut inc_fat,
                    &mut inc_rut_s,
                    &mut inc_rut_a,
                    &mut scratch,
                );
            }
        }

        let articulated = if stopped { &art[..0] } else { &art[..] };
        for (v, (veh, sim)) in articulated.iter().zip(&art_sims).enumerate() {
            let geo = &art_geometry[v];
            let r0 = geo.r0;
            let stats = match config.loads {
                LoadMode::Static => sim.forces(LoadMode::Static, &drive[r0..], &mut axle_forces)?,
                LoadMode::Dynamic => match &art_state[v] {
                    Some(state) => sim.tyre_forces_resumable(Some(state), &drive[r0..], None, &mut axle_forces)?.0,
                    None => {
                        let save = geo.resumable.then_some(r0);
                        let (stats, state) = sim.tyre_forces_resumable(None, drive, save, &mut full_axle_forces)?;
                        art_state[v] = state;
                        // Step m of the whole run is step m − r0 of a run from the rear axle at r0.
                        axle_forces.first_index.clone_from(&full_axle_forces.first_index);
                        axle_forces.forces_n.resize(full_axle_forces.forces_n.len(), Vec::new());
                        for (dst, src) in axle_forces.forces_n.iter_mut().zip(&full_axle_forces.forces_n) {
                            dst.clear();
                            dst.extend_from_slice(&src[r0..]);
                        }
                        stats
                    }
                },
            };
            liftoffs += stats.liftoff_events as u64;
            if axle_forces.forces_n.iter().flatten().any(|f| !(f.is_finite() && *f >= 0.0)) {
                return Err(Error::numerical(
                    "pitch-plane vehicle",
                    format!("non-finite or negative tyre force for vehicle `{}`", veh.name),
                ));
            }
            if measure {
                let series: Vec<&[f64]> = axle_forces.forces_n.iter().map(Vec::as_slice).collect();
                let starts: Vec<usize> = axle_forces.first_index.iter().map(|f| f + r0).collect();
                runs.push(VehicleRun {
                    forces: section_forces(&series, &starts, i0, n),
                    share: veh.share,
                    static_loads_n: sim.static_loads_n().to_vec(),
                });
            }
            for sl in &slices {
                let weight = sl.passes * veh.share;
                if weight <= 0.0 {
                    continue;
                }
                let (e_by_t, lambda_by_t) =
                    slice_states(&asphalt, sl, &levels.values, veh.speed_m_per_s, &mut warnings);
                for (fns, tyre) in art_fns.iter_mut().zip(&geo.tyres) {
                    fill(fns, tyre, &e_by_t)?;
                }
                let by_tyre: Vec<Vec<SubFns<'_>>> =
                    art_fns[..geo.tyres.len()].iter().map(|f| f.fns(&mod_level, &levels.index, n_m)).collect();
                accumulate_axles(
                    &axle_forces,
                    i0 - r0,
                    &blend,
                    &levels.index,
                    &by_tyre,
                    geo,
                    &lambda_by_t,
                    dx / veh.speed_m_per_s,
                    weight,
                    &config.damage,
                    &fatigue_law,
                    &mut inc_fat,
                    &mut inc_rut_s,
                    &mut inc_rut_a,
                    &mut scratch,
                );
            }
        }
        if measure {
            repeatability = Some(fleet_repeatability(&runs, fatigue_law.k2, config.damage.subgrade.l2));
        }

        for j in 0..n {
            rut_a[j] += inc_rut_a[j];
            rut_s[j] += inc_rut_s[j];
            fat[j] += inc_fat[j];
        }
        if !rut_a.iter().chain(&rut_s).chain(&fat).all(|v| v.is_finite()) {
            return Err(Error::numerical("damage accumulation", format!("non-finite damage after increment {k}")));
        }
        update_road(&mut road, &initial_road, i0, n, &rut_a, &rut_s);
        if config.damage.modulus_feedback {
            update_modulus_levels(&mut mod_level, &fat, &blend, &config.damage.degradation);
        }
        passes_done += passes;
        let years = passes_done / config.traffic.passes_per_year;
        let air = config.climate.mean_air_temperature_between(t0, t1);
        let iri = iri_filter.iri(&section_road(&road))?;
        let row = record(
            k,
            passes_done,
            years,
            air,
            &rut_a,
            &rut_s,
            &fat,
            &mod_level,
            &config.damage.degradation,
            &config.criteria,
            iri,
            liftoffs,
            &mut scratch,
        )?;
        stopped = stopped || config.criteria.stops(&row);
        history.push(row);
        while let Some(&p) = pending.first() {
            if passes_done + 1e-9 * passes_done.max(1.0) >= p {
                snapshots.push(snap(passes_done, &road, &rut_a, &rut_s, &fat, &mod_level));
                pending.remove(0);
            } else {
                break;
            }
        }
    }

    let lives = config.criteria.lives(&history);
    Ok(Outcome { history, critical: lives.critical, failure: lives.failure, snapshots, warnings, repeatability })
}

/// The influence functions one sub-section uses in an accumulation pass: a level pair's from the
/// table, or (continuous modulus stepping) its own interpolation of two adjacent levels.
struct SubFns<'a> {
    set: &'a InfluenceSet,
    positive: (usize, usize),
    caps: &'a PeakCaps,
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

/// The influence functions of one tyre for one vehicle and climate slice: one set per present
/// (thickness level, modulus level) pair, and with continuous modulus stepping one
/// interpolated set per part-way sub-section.
struct LevelFns {
    table: Vec<Option<InfluenceSet>>,
    positive: Vec<(usize, usize)>,
    caps: Vec<PeakCaps>,
    sub_sets: Vec<InfluenceSet>,
    sub_positive: Vec<(usize, usize)>,
    sub_caps: Vec<PeakCaps>,
}

impl LevelFns {
    fn new(pairs: usize, continuous_subsections: usize) -> Self {
        LevelFns {
            table: vec![None; pairs],
            positive: vec![(1, 1); pairs],
            caps: (0..pairs).map(|_| PeakCaps::default()).collect(),
            sub_sets: vec![InfluenceSet::default(); continuous_subsections],
            sub_positive: vec![(1, 1); continuous_subsections],
            sub_caps: (0..continuous_subsections).map(|_| PeakCaps::default()).collect(),
        }
    }

    /// Fills every present level pair `t·n_m + m` for `tyre` at thickness `h[t]` and modulus
    /// `e_by_t[t]·(E/E0)_m`, then (continuous stepping: built with sub-section sets) the
    /// part-way sub-sections' interpolations.
    #[allow(clippy::too_many_arguments)]
    fn fill(
        &mut self,
        influences: &dyn InfluenceSource,
        tyre: &Tyre,
        h: &[f64],
        e_by_t: &[f64],
        present: &[bool],
        n_m: usize,
        degradation: &ModulusDegradation,
        mod_level: &[LevelPosition],
        thick_level: &[usize],
    ) -> Result<()> {
        for (t, &h) in h.iter().enumerate() {
            for m in 0..n_m {
                let idx = t * n_m + m;
                if !present[idx] {
                    continue;
                }
                let e = e_by_t[t] * degradation.level_ratio(m);
                let set = self.table[idx].get_or_insert_with(InfluenceSet::default);
                influences.influence(tyre, h, e, set)?;
                if set.strain_bottom.is_empty() || set.strain_subgrade.is_empty() || set.viscous_unit.is_empty() {
                    return Err(Error::numerical(
                        "influence functions",
                        format!("empty influence function at h = {h} m, E = {e} MPa"),
                    ));
                }
                self.positive[idx] = (positive_len(&set.strain_bottom), positive_len(&set.strain_subgrade));
                damage::tail_cap(&set.strain_bottom, &mut self.caps[idx].bottom);
                damage::tail_cap(&set.strain_subgrade, &mut self.caps[idx].subgrade);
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

    /// The functions of every sub-section.
    fn fns(&self, mod_level: &[LevelPosition], thick_level: &[usize], n_m: usize) -> Vec<SubFns<'_>> {
        mod_level
            .iter()
            .enumerate()
            .map(|(s, p)| {
                if p.frac > 0.0 {
                    SubFns { set: &self.sub_sets[s], positive: self.sub_positive[s], caps: &self.sub_caps[s] }
                } else {
                    let idx = thick_level[s] * n_m + p.lower;
                    SubFns {
                        set: self.table[idx]
                            .as_ref()
                            .expect("influence functions of every present level pair are filled"),
                        positive: self.positive[idx],
                        caps: &self.caps[idx],
                    }
                }
            })
            .collect()
    }
}

/// Asphalt stiffness E0 (MPa) and viscosity λ_a per thickness level for one slice and speed
/// (Eq 2, 4, 6–8, 13–14); new material-range warnings are appended to `warnings`.
fn slice_states(
    asphalt: &Asphalt,
    sl: &Slice,
    h: &[f64],
    speed: f64,
    warnings: &mut Vec<String>,
) -> (Vec<f64>, Vec<f64>) {
    let mut e = Vec::with_capacity(h.len());
    let mut lambda = Vec::with_capacity(h.len());
    for &h in h {
        let st = asphalt.state(sl.air_c, h, speed, sl.hours);
        for w in &st.warnings {
            let msg = format!("{}: {}", w.equation, w.message);
            if !warnings.contains(&msg) {
                warnings.push(msg);
            }
        }
        e.push(st.mix_stiffness_mpa);
        lambda.push(st.mix_viscosity_mpa_s);
    }
    (e, lambda)
}

/// What stays fixed for one articulated vehicle over a run.
struct ArticulatedGeometry {
    /// Road sample of the rearmost axle at the first step of every run after the first.
    r0: usize,
    /// The lead-in is long enough to simulate once and resume at `r0`.
    resumable: bool,
    /// Nearest axle by `u = j − m`.
    owners: AxleOwners,
    /// The distinct tyres of its axle groups.
    tyres: Vec<Tyre>,
    /// Index into `tyres` of each axle.
    axle_tyre: Vec<usize>,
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
fn accumulate_axles(
    forces: &AxleForces,
    i0: usize,
    blend: &[Blend],
    thick_level: &[usize],
    by_tyre: &[Vec<SubFns<'_>>],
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
            let (own, other) = (fns[b.own].set, fns[b.other].set);
            if !b.single(own, other) {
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
            let (own, other) = (fo.set, fb.set);
            let w = w_of[t];
            if w >= 1.0 {
                bottom[a] = AxleFunction { own: &own.strain_bottom, other: &other.strain_bottom, w };
                sub[a] = AxleFunction { own: &own.strain_subgrade, other: &other.strain_subgrade, w };
            } else {
                bottom[a] = AxleFunction { own: &blended[2 * t], other: empty, w: 1.0 };
                sub[a] = AxleFunction { own: &blended[2 * t + 1], other: empty, w: 1.0 };
            }
            visc[a] = AxleFunction { own: &own.viscous_unit, other: &other.viscous_unit, w };
            cap_bottom[a] = AxleFunction { own: &fo.caps.bottom, other: &fb.caps.bottom, w };
            cap_sub[a] = AxleFunction { own: &fo.caps.subgrade, other: &fb.caps.subgrade, w };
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
        .map(|f| f.set.strain_bottom.len().max(f.set.strain_subgrade.len()).max(f.set.viscous_unit.len()))
        .max()
        .unwrap_or(0);
    let (lo_first, hi_first) = forces.first_index.iter().fold((usize::MAX, 0), |(l, h), &f| (l.min(f), h.max(f)));
    let steps = forces.steps();
    let memo_ok = |i: usize| constant && i >= hi_first + reach && i + reach < lo_first + steps;
    add_points(blend, i0, memo_ok, |s| by_tyre[0][s].set, point, (weight, dt), (fat, rut_s, rut_a), scratch);
    scratch.force_max = f_max;
}

/// Force histories by section point: series `k` starts at road sample `starts[k]`; the result
/// holds each series' forces at road samples `i0 .. i0 + n` (every series must cover them).
fn section_forces(series: &[&[f64]], starts: &[usize], i0: usize, n: usize) -> AxleForces {
    AxleForces {
        first_index: vec![0; series.len()],
        forces_n: series.iter().zip(starts).map(|(f, &s)| f[i0 - s..i0 - s + n].to_vec()).collect(),
    }
}

/// [`FleetRepeatability`] of the fleet's runs, the aggregate force at the exponents 4, `k2`
/// (fatigue) and `l2` (subgrade).
fn fleet_repeatability(runs: &[VehicleRun], k2: f64, l2: f64) -> FleetRepeatability {
    let m = crate::vehicle::repeatability::fleet_measures(runs, &[REPEATABILITY_EXPONENT, k2, l2]);
    let a = &m.aggregate;
    FleetRepeatability {
        force_correlation: m.axle_correlation,
        force_concentration: a[0].concentration(),
        force_concentration_fatigue: a[1].concentration(),
        force_concentration_subgrade: a[2].concentration(),
        aggregate_p95_static: a[0].p95_over_static(),
        aggregate_p95_static_fatigue: a[1].p95_over_static(),
        aggregate_p95_static_subgrade: a[2].p95_over_static(),
    }
}

/// Tail bounds ([`damage::tail_cap`]) of one level pair's strain influence functions.
#[derive(Default)]
struct PeakCaps {
    bottom: Vec<f64>,
    subgrade: Vec<f64>,
}

/// The memo's hasher: its keys are two addresses and a weight's bits, looked up once per point,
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
struct Scratch {
    a: Vec<f64>,
    hist: Vec<f64>,
    rainflow: Rainflow,
    work: Vec<f64>,
    /// An articulated point's blended strain functions, two per tyre (see `accumulate_axles`).
    blended: Vec<Vec<f64>>,
    /// Block maxima of an articulated vehicle's axle forces (see `axle_loading::peaks_bounded`).
    force_max: axle_loading::ForceMaxima,
    /// Responses per distinct (own set, neighbour set, weight bits) under equal forces.
    memo: std::collections::HashMap<MemoKey, PointResponses, MemoHasher>,
    /// Compute every point (the reference the memo is tested against).
    no_memo: bool,
}

/// Adds one vehicle's passes in one climate slice to the increment's damage.
///
/// `forces[i]` is the tyre force with the wheel at road sample `i`; section point `j` is road
/// sample `i0 + j`. `fns[s]` holds the influence functions of sub-section `s` (thickness level
/// `thick_level[s]` at its modulus level), `lambda_by_t[t]` the asphalt viscosity of
/// thickness level `t`, `dt` = dx/V the time the wheel takes per sample and `weight` the passes.
#[allow(clippy::too_many_arguments)]
fn accumulate(
    forces: &[f64],
    i0: usize,
    blend: &[Blend],
    thick_level: &[usize],
    fns: &[SubFns<'_>],
    f_max: f64,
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
    let get = |s: usize| -> (&InfluenceSet, usize, (usize, usize), &PeakCaps) {
        let f = &fns[s];
        (f.set, thick_level[s], f.positive, f.caps)
    };
    let law = damage_model.subgrade;
    let rainflow = damage_model.cycle_counting == CycleCounting::Rainflow;
    // The fatigue, subgrade and viscous responses of one pass at road sample `i` for blend `b`.
    let point = |i: usize, b: &Blend, scratch: &mut Scratch| -> (f64, f64, f64) {
        let (own, t_own, p_own, c_own) = get(b.own);
        let (other, t_other, p_other, c_other) = get(b.other);
        let same = b.single(own, other);
        // Peaks need the blended influence functions only up to the last positive value of
        // either (see `positive_len`), and only until the tail bound ends the search.
        let w = if same { 1.0 } else { b.w_own };
        let peak = |a: &[f64], cap_a: &[f64], o: &[f64], cap_o: &[f64], n: usize| {
            damage::peak_response_blend(forces, a, cap_a, o, cap_o, w, n, i, f_max)
        };
        let d_fat = if rainflow {
            // Rainflow needs the whole blended function.
            let nb = own.strain_bottom.len().max(other.strain_bottom.len());
            let bottom: &[f64] = if same {
                &own.strain_bottom
            } else {
                blend_into(&mut scratch.a, &own.strain_bottom, &other.strain_bottom, b.w_own, nb);
                &scratch.a
            };
            scratch.rainflow.count_response(forces, bottom, i);
            scratch.rainflow.damage(|e| fatigue_law.damage_per_cycle(e))
        } else {
            let nb = p_own.0.max(p_other.0);
            fatigue_law.damage_per_cycle(peak(
                &own.strain_bottom,
                &c_own.bottom,
                &other.strain_bottom,
                &c_other.bottom,
                nb,
            ))
        };
        let ns = p_own.1.max(p_other.1);
        let peak_sub = peak(&own.strain_subgrade, &c_own.subgrade, &other.strain_subgrade, &c_other.subgrade, ns);
        let d_sub = law.rut_per_pass_m(peak_sub);
        // The convolution is linear in I_v: blend the results (identical, and cheaper).
        let conv = if same {
            damage::convolve_at(forces, &own.viscous_unit, i) / lambda_by_t[t_own]
        } else {
            let (c_own, c_other) = damage::convolve_pair_at(forces, &own.viscous_unit, &other.viscous_unit, i);
            b.w_own * (c_own / lambda_by_t[t_own]) + (1.0 - b.w_own) * (c_other / lambda_by_t[t_other])
        };
        (d_fat, d_sub, conv)
    };
    // Equal forces everywhere (static loads, or a vehicle at rest on a flat road): see `add_points`.
    let constant = forces.first().is_some_and(|&f0| forces.iter().all(|&f| f == f0));
    let reach = fns
        .iter()
        .map(|f| f.set.strain_bottom.len().max(f.set.strain_subgrade.len()).max(f.set.viscous_unit.len()))
        .max()
        .unwrap_or(0);
    let memo_ok = |i: usize| constant && i >= reach && i + reach < forces.len();
    add_points(blend, i0, memo_ok, |s| fns[s].set, point, (weight, dt), (fat, rut_s, rut_a), scratch);
}

/// Adds `weight` passes of every point's responses `point(i, blend)` (fatigue, subgrade rut,
/// viscous convolution; `i` = `i0 + j`) to the damage arrays, the convolution times `dt`.
///
/// Where `memo_ok(i)` (equal forces in time, every function inside the run), a point's responses
/// depend only on its own and its neighbour's function sets and the blend weight — the same
/// operations on the same numbers, so the same bits — and each distinct combination is computed
/// once: a uniform section is one point's work. A set is identified by its address (`set_of(s)`
/// for sub-section `s`): one per (thickness, modulus level) pair, or one per sub-section between
/// two levels; either fixes the thickness level.
#[allow(clippy::too_many_arguments)]
fn add_points<'s>(
    blend: &[Blend],
    i0: usize,
    memo_ok: impl Fn(usize) -> bool,
    set_of: impl Fn(usize) -> &'s InfluenceSet,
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
            let (own, other) = (set_of(b.own), set_of(b.other));
            let id = |set: &InfluenceSet| std::ptr::from_ref(set) as usize;
            let key = if b.single(own, other) {
                (id(own), id(own), 1f64.to_bits())
            } else {
                (id(own), id(other), b.w_own.to_bits())
            };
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

/// `out = w·a + (1 − w)·b` over the first `n` offsets, a shorter function padded with zeros.
fn blend_into(out: &mut Vec<f64>, a: &[f64], b: &[f64], w: f64, n: usize) {
    out.clear();
    out.extend((0..n).map(|k| w * a.get(k).copied().unwrap_or(0.0) + (1.0 - w) * b.get(k).copied().unwrap_or(0.0)));
}

/// Length of the prefix of a half influence function up to its last positive value (at least 1).
/// With non-negative forces, offsets beyond it give F·I ≤ 0 and cannot raise a positive peak (a
/// non-positive peak does no damage either way), so peak searches stop there; a blend of two
/// functions is ≤ 0 beyond both prefixes.
fn positive_len(half: &[f64]) -> usize {
    half.iter().rposition(|&v| v > 0.0).map_or(1, |k| k + 1).min(half.len().max(1))
}

/// Section profile = initial − rut; lead-in and lead-out follow the rut at the section's ends.
fn update_road(road: &mut [f64], initial: &[f64], i0: usize, n: usize, rut_a: &[f64], rut_s: &[f64]) {
    let entrance = rut_a[0] + rut_s[0];
    let exit = rut_a[n - 1] + rut_s[n - 1];
    for i in 0..road.len() {
        let r = if i < i0 {
            entrance
        } else if i < i0 + n {
            rut_a[i - i0] + rut_s[i - i0]
        } else {
            exit
        };
        road[i] = initial[i] - r;
    }
}

/// Eq 16 feedback: each sub-section's modulus level from the mean fatigue damage of its points.
fn update_modulus_levels(levels: &mut [LevelPosition], fat: &[f64], blend: &[Blend], deg: &ModulusDegradation) {
    let mut sum = vec![0.0; levels.len()];
    let mut cnt = vec![0usize; levels.len()];
    for (j, b) in blend.iter().enumerate() {
        sum[b.own] += fat[j];
        cnt[b.own] += 1;
    }
    for s in 0..levels.len() {
        if cnt[s] > 0 {
            levels[s] = deg.position(sum[s] / cnt[s] as f64);
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn record(
    increment: u32,
    passes: f64,
    years: f64,
    air: f64,
    rut_a: &[f64],
    rut_s: &[f64],
    fat: &[f64],
    mod_level: &[LevelPosition],
    deg: &ModulusDegradation,
    criteria: &Criteria,
    iri: f64,
    liftoffs: u64,
    scratch: &mut Scratch,
) -> Result<IncrementRecord> {
    let n = rut_a.len() as f64;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let work = &mut scratch.work;
    work.clear();
    work.extend(rut_a.iter().zip(rut_s).map(|(a, s)| 1e3 * (a + s)));
    let rut_mean = work.iter().sum::<f64>() / n;
    let rut_max = work.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let rut_p = percentile_select(work, criteria.percentile)?.unwrap_or(0.0);
    work.clear();
    work.extend_from_slice(fat);
    let fat_max = work.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let fat_p = percentile_select(work, criteria.percentile)?.unwrap_or(0.0);
    Ok(IncrementRecord {
        increment,
        passes,
        years,
        air_temperature_c: air,
        rut_mean_mm: rut_mean,
        rut_p95_mm: rut_p,
        rut_max_mm: rut_max,
        rut_asphalt_mean_mm: 1e3 * mean(rut_a),
        rut_subgrade_mean_mm: 1e3 * mean(rut_s),
        fatigue_mean: mean(fat),
        fatigue_p95: fat_p,
        fatigue_max: fat_max,
        iri_mm_per_m: iri,
        modulus_ratio_mean: mod_level.iter().map(|&p| deg.position_ratio(p)).sum::<f64>() / mod_level.len() as f64,
        liftoff_events: liftoffs,
    })
}

#[allow(clippy::too_many_arguments)]
fn snapshot(
    passes: f64,
    elevation: &[f64],
    rut_a: &[f64],
    rut_s: &[f64],
    fat: &[f64],
    thickness: &[f64],
    blend: &[Blend],
    mod_level: &[LevelPosition],
    deg: &ModulusDegradation,
) -> Snapshot {
    Snapshot {
        passes,
        elevation_m: elevation.to_vec(),
        rut_asphalt_m: rut_a.to_vec(),
        rut_subgrade_m: rut_s.to_vec(),
        fatigue: fat.to_vec(),
        thickness_m: thickness.to_vec(),
        modulus_ratio: blend.iter().map(|b| deg.position_ratio(mod_level[b.own])).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::{QuarterCar, Vehicle};
    use std::f64::consts::PI;

    /// A closed-form stand-in for the layered-elastic tables: bell-shaped influence functions
    /// whose size falls with modulus and thickness, so the loop can be tested on its own.
    struct Bells {
        dx: f64,
    }

    impl InfluenceSource for Bells {
        fn influence(&self, _tyre: &Tyre, h: f64, e: f64, out: &mut InfluenceSet) -> Result<()> {
            let n = 31;
            let s = |k: usize| k as f64 * self.dx;
            out.strain_bottom = (0..n)
                .map(|k| {
                    let u = s(k) / 0.3;
                    2.0e-9 * (1.0 - 2.0 * u * u) * (-u * u).exp() * (5000.0 / e) * (0.25 / h).powi(2)
                })
                .collect();
            out.strain_subgrade = (0..n)
                .map(|k| {
                    let u = s(k) / 0.6;
                    4.0e-9 * (-u * u).exp() * (5000.0 / e).powf(0.3) * (0.25 / h).powf(1.5)
                })
                .collect();
            out.viscous_unit = (0..n)
                .map(|k| {
                    let u = s(k) / 0.4;
                    1.0e-6 * (-u * u).exp() * h / 0.25
                })
                .collect();
            Ok(())
        }
        fn dx_m(&self) -> f64 {
            self.dx
        }
        fn max_len(&self) -> usize {
            31
        }
    }

    fn config(loads: LoadMode, increments: u32, horizon: f64, feedback: bool) -> InstanceConfig {
        let section = Section { length_m: 50.0, dx_m: 0.1, subsection_m: 0.5, lead_in_m: 60.0, lead_out_m: 5.0 };
        InstanceConfig {
            asphalt: AsphaltLayer { thickness_m: 0.25, poisson: 0.4, mix: MixDesign::default(), ageing_lambda: None },
            lower: LowerLayers {
                granular_thickness_m: 0.2,
                granular_modulus_mpa: 100.0,
                granular_poisson: 0.3,
                subgrade_modulus_mpa: 40.0,
                subgrade_poisson: 0.4,
            },
            section,
            climate: Climate::constant(10.0),
            traffic: Traffic {
                passes_per_year: 75_000.0,
                horizon_passes: horizon,
                increments: Increments::Count(increments),
            },
            damage: DamageModel {
                fatigue_constant: crate::materials::FATIGUE_CONSTANT_LR1132,
                cycle_counting: CycleCounting::Peak,
                subgrade: SubgradeRutLaw { l1_mm: 3.31e8, l2: 4.0 },
                degradation: ModulusDegradation::default(),
                modulus_feedback: feedback,
                profile_feedback: true,
                viscous_method: ViscousMethod::RigidBaseAnalogy,
            },
            criteria: Criteria::default(),
            fleet: Fleet::simplified_case(),
            loads,
            snapshot_passes: vec![],
            vehicle_substeps: 1,
        }
    }

    fn uniform_inputs(c: &InstanceConfig, h: f64) -> InstanceInputs {
        let m = c.section.subsections();
        InstanceInputs {
            road_m: vec![0.0; c.section.road_points()],
            thickness: Levels { values: vec![h], index: vec![0; m], means: vec![h; m] },
        }
    }

    fn random_thickness(c: &InstanceConfig) -> InstanceInputs {
        let m = c.section.subsections();
        let values = vec![0.22, 0.24, 0.25, 0.26, 0.28];
        let index: Vec<usize> = (0..m).map(|s| (s * 7 + s / 3) % values.len()).collect();
        let means = index.iter().map(|&i| values[i]).collect();
        InstanceInputs { road_m: vec![0.0; c.section.road_points()], thickness: Levels { values, index, means } }
    }

    #[test]
    fn static_uniform_gives_every_point_the_same_damage() {
        let mut c = config(LoadMode::Static, 5, 1e6, true);
        c.snapshot_passes = vec![1e6];
        let out = run_instance(&c, &uniform_inputs(&c, 0.25), &Bells { dx: 0.1 }).unwrap();
        let snap = out.snapshots.last().unwrap();
        for v in [&snap.rut_asphalt_m, &snap.rut_subgrade_m, &snap.fatigue] {
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            assert!(lo > 0.0);
            assert!((hi - lo) <= 1e-12 * hi, "spread {lo} .. {hi}");
        }
        let last = out.last();
        assert!((last.rut_p95_mm - last.rut_mean_mm).abs() < 1e-9 * last.rut_mean_mm);
        assert_eq!(last.iri_mm_per_m, 0.0);
    }

    #[test]
    fn without_feedback_one_increment_of_2n_equals_two_of_n() {
        // Static loads: the profile update cannot change the loads, and without modulus feedback
        // damage is linear in passes.
        let c1 = config(LoadMode::Static, 1, 2e6, false);
        let c2 = config(LoadMode::Static, 2, 2e6, false);
        let inputs = random_thickness(&c1);
        let a = run_instance(&c1, &inputs, &Bells { dx: 0.1 }).unwrap();
        let b = run_instance(&c2, &inputs, &Bells { dx: 0.1 }).unwrap();
        let (x, y) = (a.last(), b.last());
        for (p, q) in [
            (x.rut_mean_mm, y.rut_mean_mm),
            (x.rut_max_mm, y.rut_max_mm),
            (x.fatigue_max, y.fatigue_max),
            (x.rut_p95_mm, y.rut_p95_mm),
        ] {
            assert!((p - q).abs() <= 1e-12 * p.abs(), "{p} vs {q}");
        }
        assert!(x.rut_max_mm > x.rut_mean_mm * 1.01, "random thickness must make the rut uneven");
    }

    #[test]
    fn without_profile_or_modulus_feedback_dynamic_damage_is_linear_in_passes() {
        // Oracle: with both feedbacks off every increment drives the initial road with the same
        // moduli (constant climate, no ageing), so one increment of 2N passes equals two of N — as
        // for static loads — while profile feedback on makes the second increment's loads differ.
        let mk = |increments, profile_feedback| {
            let mut c = config(LoadMode::Dynamic, increments, 4e6, false);
            c.damage.profile_feedback = profile_feedback;
            c
        };
        let mut inputs = random_thickness(&mk(1, false));
        inputs.road_m = (0..mk(1, false).section.road_points())
            .map(|i| 0.004 * ((i as f64 * 0.1 / 7.3) * std::f64::consts::TAU).sin())
            .collect();
        let src = Bells { dx: 0.1 };
        let one = run_instance(&mk(1, false), &inputs, &src).unwrap();
        let two = run_instance(&mk(2, false), &inputs, &src).unwrap();
        let fed = run_instance(&mk(2, true), &inputs, &src).unwrap();
        let (x, y, z) = (one.last(), two.last(), fed.last());
        for (p, q) in [(x.rut_mean_mm, y.rut_mean_mm), (x.rut_max_mm, y.rut_max_mm), (x.fatigue_max, y.fatigue_max)] {
            assert!((p - q).abs() <= 1e-12 * p.abs(), "{p} vs {q}");
        }
        assert!((z.rut_max_mm - y.rut_max_mm).abs() > 1e-9 * y.rut_max_mm, "profile feedback must move the loads");
        // The rut is still recorded without profile feedback.
        assert!(y.rut_max_mm > 0.0 && y.iri_mm_per_m != one.history[0].iri_mm_per_m);
    }

    #[test]
    fn rough_road_with_liftoff_gives_finite_damage_everywhere() {
        let mut c = config(LoadMode::Dynamic, 3, 3e5, true);
        c.fleet = Fleet {
            vehicles: vec![Vehicle {
                name: "fast".into(),
                suspension: QuarterCar::steel(),
                speed_m_per_s: 26.8,
                share: 1.0,
                tyre: Tyre::super_single(),
                speed_range_m_per_s: None,
            }],
            articulated: vec![],
        };
        let mut inputs = random_thickness(&c);
        // A harsh road: 20 mm waves of 1.7 m excite wheel hop (≈ 15.8 Hz at 26.8 m/s): lift-off.
        inputs.road_m = (0..c.section.road_points())
            .map(|i| 0.02 * ((i as f64 * 0.1 / 1.7) * std::f64::consts::TAU).sin())
            .collect();
        let out = run_instance(&c, &inputs, &Bells { dx: 0.1 }).unwrap();
        assert!(out.history.iter().map(|r| r.liftoff_events).sum::<u64>() > 0, "the wheel should leave the ground");
        for r in &out.history {
            for v in [r.rut_mean_mm, r.rut_max_mm, r.fatigue_max, r.fatigue_p95, r.iri_mm_per_m] {
                assert!(v.is_finite());
            }
        }
    }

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
        let sub_fns = || -> Vec<SubFns<'_>> {
            (0..n_sub)
                .map(|sub| {
                    let idx = lv.index[sub] * n_m + mod_level[sub];
                    SubFns { set: table[idx].as_ref().unwrap(), positive: positive[idx], caps: &caps[idx] }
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
                    &mut f,
                    &mut s,
                    &mut a,
                    &mut scratch,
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

    /// A road with waves of a few wavelengths (a deterministic stand-in for a random profile).
    fn wavy_road(c: &InstanceConfig) -> Vec<f64> {
        (0..c.section.road_points())
            .map(|i| {
                let x = i as f64 * c.section.dx_m;
                0.004 * (x / 7.9 * std::f64::consts::TAU).sin() + 0.002 * (x / 2.3 * std::f64::consts::TAU + 1.0).sin()
            })
            .collect()
    }

    /// The fleet as one articulated vehicle per quarter-car, each a one-body, one-axle
    /// pitch-plane model of it ([`crate::vehicle::PitchPlaneVehicle::from_quarter_car`]).
    fn as_articulated(f: &Fleet) -> Fleet {
        Fleet {
            vehicles: vec![],
            articulated: f
                .vehicles
                .iter()
                .map(|v| {
                    let mut model = crate::vehicle::PitchPlaneVehicle::from_quarter_car(&v.suspension);
                    model.axle_groups[0].tyre = v.tyre;
                    crate::vehicle::ArticulatedVehicle {
                        name: v.name.clone(),
                        model,
                        speed_m_per_s: v.speed_m_per_s,
                        share: v.share,
                        speed_range_m_per_s: None,
                    }
                })
                .collect(),
        }
    }

    #[test]
    fn one_axle_articulated_vehicles_reproduce_the_quarter_car_whole_life() {
        // Oracle: the quarter-car path of the whole-life loop. A one-body, one-axle pitch-plane
        // vehicle is the quarter-car (forces equal to 1e-9, tests/articulated_dynamics.rs), so the
        // per-axle path — its lead-in resume, superposed histories, per-axle peaks, rainflow,
        // convolution sum and blending — must give the same history, with modulus feedback,
        // for both cycle countings and both nearest and continuous modulus stepping; so must a
        // fleet that mixes a quarter-car and an articulated vehicle.
        for counting in [CycleCounting::Peak, CycleCounting::Rainflow] {
            for stepping in [ModulusStepping::Nearest, ModulusStepping::Continuous] {
                let mut c = config(LoadMode::Dynamic, 6, 3e8, true);
                c.criteria.stop_rut_mm = 1e9;
                c.fleet = Fleet::minor_road();
                c.fleet.vehicles.truncate(2);
                c.fleet.vehicles[0].share = 0.3;
                c.fleet.vehicles[1].share = 0.7;
                c.damage.cycle_counting = counting;
                c.damage.degradation.stepping = stepping;
                let mut inputs = random_thickness(&c);
                inputs.road_m = wavy_road(&c);
                let src = Bells { dx: 0.1 };
                let qc = run_instance(&c, &inputs, &src).unwrap();
                let mut a = c.clone();
                a.fleet = as_articulated(&c.fleet);
                let art = run_instance(&a, &inputs, &src).unwrap();
                // A mixed fleet: the first vehicle a quarter-car, the second its articulated twin.
                let mut mixed = c.clone();
                mixed.fleet.vehicles.truncate(1);
                mixed.fleet.articulated = a.fleet.articulated[1..].to_vec();
                let mix = run_instance(&mixed, &inputs, &src).unwrap();
                assert_eq!(qc.history.len(), art.history.len());
                assert_eq!(qc.history.len(), mix.history.len());
                let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * x.abs().max(y.abs()).max(1e-30);
                for (p, q) in qc.history.iter().zip(&art.history).chain(qc.history.iter().zip(&mix.history)) {
                    for (name, x, y) in [
                        ("rut_mean_mm", p.rut_mean_mm, q.rut_mean_mm),
                        ("rut_p95_mm", p.rut_p95_mm, q.rut_p95_mm),
                        ("rut_max_mm", p.rut_max_mm, q.rut_max_mm),
                        ("rut_asphalt_mean_mm", p.rut_asphalt_mean_mm, q.rut_asphalt_mean_mm),
                        ("fatigue_p95", p.fatigue_p95, q.fatigue_p95),
                        ("fatigue_max", p.fatigue_max, q.fatigue_max),
                        ("modulus_ratio_mean", p.modulus_ratio_mean, q.modulus_ratio_mean),
                        ("iri_mm_per_m", p.iri_mm_per_m, q.iri_mm_per_m),
                    ] {
                        assert!(close(x, y), "{counting:?} {stepping:?} increment {}: {name} {x} vs {y}", p.increment);
                    }
                }
                assert!(
                    qc.last().fatigue_p95 > 0.0 && qc.last().modulus_ratio_mean < 1.0,
                    "feedback exercised: {:?}",
                    qc.last()
                );
                // Spatial repeatability sees the same force histories.
                let r = qc.repeatability.unwrap();
                for s in [art.repeatability.unwrap(), mix.repeatability.unwrap()] {
                    assert!(close(r.force_correlation.unwrap(), s.force_correlation.unwrap()));
                    assert!(close(r.force_concentration, s.force_concentration));
                }
            }
        }
    }

    #[test]
    fn static_axles_beyond_each_others_reach_add_their_damage() {
        // Oracle: two quarter-cars whose static loads are the two axles' (shares ½ each). Axles
        // 8 m apart (beyond the 3 m influence functions) do not superpose, so one pass of the
        // two-axle vehicle does the damage of one pass of each quarter-car: twice the fleet's.
        let mut c = config(LoadMode::Static, 2, 2e5, false);
        c.section.lead_out_m = 15.0;
        let truck = crate::vehicle::PitchPlaneVehicle {
            bodies: vec![crate::vehicle::Body {
                name: "truck".into(),
                mass_kg: 8000.0,
                pitch_inertia_kg_m2: 4e4,
                cg_m: 3.0,
                front_m: -1.0,
                rear_m: 9.0,
            }],
            couplings: vec![],
            axle_groups: vec![crate::vehicle::AxleGroup {
                name: "axles".into(),
                body: "truck".into(),
                arrangement: crate::vehicle::Arrangement::Independent,
                positions_m: vec![0.0, 8.0],
                unsprung_mass_kg: 500.0,
                suspension_stiffness_n_per_m: 1.6e6,
                suspension_damping_ns_per_m: 15e3,
                tyre_stiffness_n_per_m: 3.5e6,
                tyre_damping_ns_per_m: 0.0,
                tyre: Tyre::super_single(),
                friction: None,
            }],
        };
        let w = truck.assemble().unwrap().static_loads_n();
        c.fleet = Fleet {
            vehicles: vec![],
            articulated: vec![crate::vehicle::ArticulatedVehicle {
                name: "truck".into(),
                model: truck,
                speed_m_per_s: 22.5,
                share: 1.0,
                speed_range_m_per_s: None,
            }],
        };
        let mut q = c.clone();
        q.fleet = Fleet::simplified_case();
        let v0 = q.fleet.vehicles[0].clone();
        q.fleet.vehicles = w
            .iter()
            .enumerate()
            .map(|(i, &wi)| {
                let mut v = v0.clone();
                v.name = format!("axle-{i}");
                v.share = 0.5;
                // Static load (m_s + m_u)·g = W_i.
                v.suspension.sprung_mass_kg = wi / crate::vehicle::GRAVITY_M_PER_S2 - v.suspension.unsprung_mass_kg;
                v
            })
            .collect();
        let inputs = random_thickness(&c);
        let src = Bells { dx: 0.1 };
        let art = run_instance(&c, &inputs, &src).unwrap();
        let qc = run_instance(&q, &inputs, &src).unwrap();
        for (p, r) in qc.history.iter().zip(&art.history).skip(1) {
            for (x, y) in [
                (p.rut_mean_mm, r.rut_mean_mm),
                (p.fatigue_p95, r.fatigue_p95),
                (p.fatigue_max, r.fatigue_max),
                (p.rut_asphalt_mean_mm, r.rut_asphalt_mean_mm),
            ] {
                assert!((2.0 * x - y).abs() <= 1e-9 * y.abs(), "{x} × 2 vs {y}");
            }
        }
        assert!(art.repeatability.is_none(), "static loads: no repeatability measure");
    }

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

    #[test]
    fn slices_average_months_and_merge_without_ageing() {
        let mut c = config(LoadMode::Static, 1, 1.0, false);
        c.climate = Climate {
            air_max_c: 18.0,
            air_min_c: 4.0,
            warmest_month: 7,
            increment_temperature: IncrementTemperature::PerMonth,
        };
        // 1.5 months from the start of January: 2/3 of the passes in January, 1/3 in February.
        let s = slices(&c, 0.0, 1.5, 300.0);
        assert_eq!(s.len(), 2);
        assert!((s[0].passes - 200.0).abs() < 1e-9 && (s[1].passes - 100.0).abs() < 1e-9);
        assert!((s[0].air_c - 4.0).abs() < 1e-12);
        // A whole year without ageing: 12 distinct temperatures? cos is symmetric about July, so
        // months equally far from July share a temperature and merge: 7 slices.
        let s = slices(&c, 0.0, 12.0, 1200.0);
        assert_eq!(s.len(), 7);
        assert!((s.iter().map(|x| x.passes).sum::<f64>() - 1200.0).abs() < 1e-9);
    }

    #[test]
    fn continuous_stepping_interpolates_the_influence_functions_of_adjacent_levels() {
        // Static, uniform: every point sees W·I. After increment 1 the section sits part-way
        // between two levels (Eq 16 at its damage D1); increment 2's fatigue per pass must be
        // 1/Nf of W·max_k[(1 − f)·I_lo(k) + f·I_hi(k)], the functions of the two levels blended
        // — not the function at the blended modulus (Bells' strain ∝ 1/E tells them apart).
        let src = Bells { dx: 0.1 };
        let mut picked = None;
        for horizon in [3e4, 1e5, 3e5, 1e6, 3e6, 1e7, 3e7] {
            let mut c = config(LoadMode::Static, 2, horizon, true);
            c.damage.degradation.stepping = ModulusStepping::Continuous;
            let out = run_instance(&c, &uniform_inputs(&c, 0.25), &src).unwrap();
            let d1 = out.history[1].fatigue_mean;
            let p = c.damage.degradation.position(d1);
            if p.frac > 0.1 && p.frac < 0.9 && p.lower + 1 < c.damage.degradation.levels {
                picked = Some((c, out, p));
                break;
            }
        }
        let (c, out, p) = picked.expect("some horizon puts the section between two levels");
        let asphalt = Asphalt::new(c.asphalt.mix, None);
        let law = asphalt.fatigue_law(c.damage.fatigue_constant);
        let veh = &c.fleet.vehicles[0];
        let e0 = asphalt.state(10.0, 0.25, veh.speed_m_per_s, 1.5 * HOURS_PER_MONTH).mix_stiffness_mpa;
        let deg = c.damage.degradation;
        let mut lo = InfluenceSet::default();
        let mut hi = InfluenceSet::default();
        src.influence(&veh.tyre, 0.25, e0 * deg.level_ratio(p.lower), &mut lo).unwrap();
        src.influence(&veh.tyre, 0.25, e0 * deg.level_ratio(p.lower + 1), &mut hi).unwrap();
        let w = veh.suspension.static_load_n();
        let peak = (0..lo.strain_bottom.len())
            .map(|k| w * ((1.0 - p.frac) * lo.strain_bottom[k] + p.frac * hi.strain_bottom[k]))
            .fold(f64::NEG_INFINITY, f64::max);
        let passes = c.traffic.horizon_passes / 2.0;
        let expect = passes * law.damage_per_cycle(peak);
        let got = out.history[2].fatigue_mean - out.history[1].fatigue_mean;
        assert!((got / expect - 1.0).abs() < 1e-9, "{got} vs {expect}");
        // The function at the interpolated modulus gives a different number.
        let mut mid = InfluenceSet::default();
        src.influence(&veh.tyre, 0.25, e0 * deg.position_ratio(p), &mut mid).unwrap();
        let other = passes * law.damage_per_cycle(w * mid.strain_bottom[0]);
        assert!((other / expect - 1.0).abs() > 1e-4, "{other} vs {expect}");
        // The recorded modulus ratio is Eq 16's.
        assert!((out.history[1].modulus_ratio_mean - deg.ratio(out.history[1].fatigue_mean)).abs() < 1e-12);
    }

    #[test]
    fn averaged_increment_temperature_is_the_mean_of_its_months() {
        // A 3-month increment, March–May, with ageing on (so per-month slices never merge).
        let mut c = config(LoadMode::Static, 1, 1.0, false);
        c.asphalt.ageing_lambda = Some(1.65e-3);
        c.climate = Climate {
            air_max_c: 18.0,
            air_min_c: 4.0,
            warmest_month: 7,
            increment_temperature: IncrementTemperature::PerMonth,
        };
        // Eq 1 by hand: T(U) = 11 + 7 cos((U − 7)π/6) for U = 3, 4, 5: 7.5, 11, 14.5.
        let by_hand = [
            11.0 + 7.0 * (-4.0 * PI / 6.0).cos(),
            11.0 + 7.0 * (-3.0 * PI / 6.0).cos(),
            11.0 + 7.0 * (-2.0 * PI / 6.0).cos(),
        ];
        let per_month = slices(&c, 2.0, 5.0, 300.0);
        assert_eq!(per_month.len(), 3);
        for (sl, t) in per_month.iter().zip(by_hand) {
            assert!((sl.air_c - t).abs() < 1e-12 && (sl.passes - 100.0).abs() < 1e-9);
        }
        assert!((per_month[1].hours - 3.5 * HOURS_PER_MONTH).abs() < 1e-9);
        c.climate.increment_temperature = IncrementTemperature::Averaged;
        let avg = slices(&c, 2.0, 5.0, 300.0);
        assert_eq!(avg.len(), 1);
        assert!((avg[0].air_c - (7.5 + 11.0 + 14.5) / 3.0).abs() < 1e-12, "{}", avg[0].air_c);
        assert!((avg[0].passes - 300.0).abs() < 1e-12);
        assert!((avg[0].hours - 3.5 * HOURS_PER_MONTH).abs() < 1e-9);
        // One calendar month: both readings give the same temperature.
        let one = slices(&c, 6.0, 7.0, 100.0);
        c.climate.increment_temperature = IncrementTemperature::PerMonth;
        let one_pm = slices(&c, 6.0, 7.0, 100.0);
        assert_eq!(one.len(), 1);
        assert_eq!(one_pm.len(), 1);
        assert!((one[0].air_c - one_pm[0].air_c).abs() < 1e-12 && (one[0].hours - one_pm[0].hours).abs() < 1e-9);
    }
}
