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
//! 5. With modulus feedback on, each sub-section's level is set from its mean fatigue damage
//!    (or the mean over `damage.modulus_averaging_m` centred on it) by Eq 16 and
//!    `damage.modulus_stepping` (nearest level, the level once reached, or — continuous
//!    — a position between two adjacent levels whose influence functions are then interpolated
//!    linearly, [`damage::ModulusStepping`]).
//!
//! A history row (passes, time, rut mean / percentile / max with its asphalt and subgrade parts,
//! fatigue mean / percentile / max, IRI of the section, mean modulus ratio, lift-off count) is
//! recorded after every increment; row 0 is the initial state. Critical and failure pass counts
//! are interpolated in the history ([`crate::aggregate::Criteria`]).
//!
//! Units: lengths m (rut reported in mm in the history), forces N, moduli MPa.
//!
//! ## Stages
//!
//! [`run_instance`] is the loop; each stage of an increment has its own file:
//!
//! | file | stage |
//! |---|---|
//! | `config.rs` | what defines an instance ([`InstanceConfig`], [`InstanceInputs`], [`validate`]) |
//! | `increments.rs` | the increments (to the horizon, and past it to an extended one) and their climate slices; the asphalt's state in a slice |
//! | `loads.rs` | step 1: the fleet's tyre forces over the current road |
//! | `functions.rs` | step 2: the influence functions of each present level pair; each point's blend |
//! | `responses.rs` | step 3: each point's fatigue, subgrade rut and viscous rut |
//! | `state.rs` | steps 4–5: damage added, the profile and the modulus levels updated |
//! | `records.rs` | the history rows, snapshots and lives ([`Outcome`]) |
//! | `stop.rs` | when a run may end before the horizon, or an extended one past it: its outputs known ([`Needs`]) |
//! | `repeatability.rs` | the fleet's spatial repeatability on the initial road |

mod config;
mod functions;
mod increments;
mod loads;
mod records;
mod refresh;
mod repeatability;
mod responses;
mod state;
mod stop;

pub use config::{
    validate, AsphaltLayer, DamageModel, Increments, InstanceConfig, InstanceInputs, LowerLayers, Section, Traffic,
    ViscousMethod,
};
pub use functions::{InfluenceSet, InfluenceSource};
pub use records::{
    CriterionPasses, FailureMode, IncrementRecord, Outcome, Snapshot, StopMeasure, StopReason, ValidityStop,
};
pub use repeatability::{FleetRepeatability, REPEATABILITY_EXPONENT};
pub use stop::Needs;

use crate::damage::{LevelPosition, ModulusStepping};
use crate::materials::{Asphalt, FatigueLaw};
use crate::profile::{IriFilter, Levels};
use crate::vehicle::{LoadMode, Tyre};
use crate::{Error, Result};

use crate::vehicle::repeatability::VehicleRun;
use functions::{blends, Blend, LevelFns};
use increments::{slices, IncrementPlan};
use loads::{ArticulatedLoads, QuarterCarLoads};
use records::Recorder;
use refresh::{Refresher, Reuse};
use repeatability::{fleet_repeatability, section_forces};
use responses::Responses;
use state::SectionState;

/// What every stage reads and nothing changes during a run.
struct Setup<'a> {
    config: &'a InstanceConfig,
    influences: &'a dyn InfluenceSource,
    /// The thickness level of every sub-section.
    levels: &'a Levels,
    asphalt: Asphalt,
    fatigue_law: FatigueLaw,
    /// Every section point's blend of its own and its neighbour's sub-section.
    blend: Vec<Blend>,
    dx: f64,
    /// Section points and sub-sections.
    n: usize,
    n_sub: usize,
    /// Modulus levels (Eq 16).
    n_m: usize,
    /// Continuous modulus stepping with feedback: sub-sections between two levels.
    continuous: bool,
    /// The source looks strain offsets up singly ([`InfluenceSource::table_point`]).
    on_demand: bool,
    /// Road sample of section point 0 (the lead-in's length).
    i0: usize,
    /// First road sample of the quarter-cars' runs: the influence functions' reach before i0.
    i_cap: usize,
}

impl<'a> Setup<'a> {
    fn new(
        config: &'a InstanceConfig,
        inputs: &'a InstanceInputs,
        influences: &'a dyn InfluenceSource,
    ) -> Result<Self> {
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
        let asphalt = Asphalt::new(config.asphalt.mix, config.asphalt.ageing_lambda);
        let fatigue_law = asphalt.fatigue_law(config.damage.fatigue_constant);
        let i0 = sec.lead_in_points();
        Ok(Setup {
            config,
            influences,
            levels: &inputs.thickness,
            asphalt,
            fatigue_law,
            blend: blends(&sec),
            dx,
            n: sec.points(),
            n_sub: sec.subsections(),
            n_m: config.damage.degradation.levels.max(1),
            continuous: config.damage.modulus_feedback
                && config.damage.degradation.stepping == ModulusStepping::Continuous,
            on_demand: influences.single_offsets(),
            i0,
            i_cap: i0.saturating_sub(Self::reach(influences)),
        })
    }

    /// How far before a point its response reads the forces (the longest influence function).
    fn reach(influences: &dyn InfluenceSource) -> usize {
        influences.max_len() + 2
    }

    /// `fns` for `tyre` at the present level pairs, at the thickness levels' moduli `e_by_t`.
    fn fill(
        &self,
        fns: &mut LevelFns<'a>,
        tyre: &Tyre,
        e_by_t: &[f64],
        present: &[bool],
        mod_level: &[LevelPosition],
    ) -> Result<()> {
        let (levels, deg) = (self.levels, &self.config.damage.degradation);
        fns.fill(self.influences, tyre, &levels.values, e_by_t, present, self.n_m, deg, mod_level, &levels.index)
    }
}

/// Runs one WLPPM instance to the horizon (and, with an extended horizon, on until its lives
/// are known: [`Traffic::max_horizon_passes`]).
pub fn run_instance(
    config: &InstanceConfig,
    inputs: &InstanceInputs,
    influences: &dyn InfluenceSource,
) -> Result<Outcome> {
    run_instance_until(config, inputs, influences, None)
}

/// Runs one WLPPM instance to the horizon (`needs` = `None`, or needs with
/// [`Needs::before_horizon`] false) or until the first increment after which everything in
/// `needs` is known and every snapshot taken ([`Needs`]): its history then ends there, a prefix
/// of the run to the horizon, bit for bit.
///
/// With an extended horizon ([`Traffic::max_horizon_passes`]) a run whose needs (without
/// `needs`: its critical and failure lives) are not met at the horizon goes on, increment by
/// increment, until they are, the model-validity stop fires or the extended horizon is reached.
/// Its rows up to the horizon are those of the run without the extension, bit for bit.
pub fn run_instance_until(
    config: &InstanceConfig,
    inputs: &InstanceInputs,
    influences: &dyn InfluenceSource,
    needs: Option<&Needs>,
) -> Result<Outcome> {
    let setup = Setup::new(config, inputs, influences)?;
    let (fleet, sec) = (&config.fleet, &config.section);
    let mut quarter_cars = QuarterCarLoads::new(fleet, setup.dx, config.vehicle_substeps, config.loads, setup.i_cap)?;
    let mut articulated =
        ArticulatedLoads::new(fleet, sec, config.loads, setup.i_cap, Setup::reach(influences), influences.max_len())?;
    let mut state = SectionState::new(&inputs.road_m, setup.i0, setup.n, setup.n_sub);
    let mut responses = Responses::new(&setup);
    let keeps = config.loads == LoadMode::Dynamic && responses.can_keep();
    let tolerance = if keeps { config.refresh_tolerance } else { 0.0 };
    let first_point = setup.i0 - setup.i_cap;
    let mut refresher = Refresher::new(tolerance, fleet.vehicles.len(), setup.n, first_point, Setup::reach(influences));
    let point_thickness = setup.blend.iter().map(|b| setup.levels.value_of(b.own)).collect();
    let degradation = &config.damage.degradation;
    let feedback = config.damage.modulus_feedback.then_some((&setup.blend[..], degradation, &config.section));
    let year_air = config.climate.mean_air_temperature(0, 12);
    let iri_filter = IriFilter::new(setup.dx)?;
    let mut records = Recorder::new(
        &config.criteria,
        degradation,
        &setup.blend,
        iri_filter,
        point_thickness,
        &config.snapshot_passes,
        &state,
        year_air,
    )?;
    let plan = IncrementPlan::of(&config.traffic);
    let (mut warnings, mut repeatability) = (Vec::new(), None);
    let (mut passes_done, mut stopped, mut last) = (0.0, false, 0);
    let early = needs.filter(|n| n.before_horizon);
    let extension = needs.copied().unwrap_or(Needs::past_horizon(0.0));
    for k in 1..=plan.extended_count {
        let passes = plan.passes_of(k, passes_done);
        let (t0, t1) = (passes_done * plan.months_per_pass, (passes_done + passes) * plan.months_per_pass);
        responses.start(&setup, &state.mod_level);
        let mut liftoffs = 0u64;
        // After the model-validity stop the state is held (see `Criteria::stop_rut_mm`).
        if !stopped {
            let slices = slices(config, t0, t1, passes);
            // Force histories of the first increment, for the spatial-repeatability measure.
            let measure = k == 1 && config.loads == LoadMode::Dynamic;
            let mut runs = Vec::new();
            // The road the vehicles drive (the initial one throughout without profile feedback).
            let drive = if config.damage.profile_feedback { &state.road } else { &state.initial_road };
            for (v, veh) in fleet.vehicles.iter().enumerate() {
                let static_loads_n = if measure { quarter_cars.static_loads_n(v) } else { Vec::new() };
                let (forces, lifts) = quarter_cars.run(v, &veh.name, drive)?;
                liftoffs += lifts;
                if measure {
                    let forces = section_forces(&[forces], &[setup.i_cap], setup.i0, setup.n);
                    runs.push(VehicleRun { forces, share: veh.share, static_loads_n });
                }
                let (forces, f_max, reuse) = match refresher.active() {
                    true => refresher.forces(v, forces),
                    false => (forces, None, Reuse::Off),
                };
                responses.add_quarter_car(
                    &setup,
                    veh,
                    (forces, f_max),
                    reuse,
                    &slices,
                    &state.mod_level,
                    &mut warnings,
                )?;
            }
            for (v, veh) in fleet.articulated.iter().enumerate() {
                let static_loads_n = if measure { articulated.static_loads_n(v) } else { Vec::new() };
                let (geo, forces, lifts) = articulated.run(v, &veh.name, drive)?;
                liftoffs += lifts;
                if measure {
                    let series: Vec<&[f64]> = forces.forces_n.iter().map(Vec::as_slice).collect();
                    let starts: Vec<usize> = forces.first_index.iter().map(|f| f + geo.r0).collect();
                    let forces = section_forces(&series, &starts, setup.i0, setup.n);
                    runs.push(VehicleRun { forces, share: veh.share, static_loads_n });
                }
                responses.add_articulated(&setup, veh, geo, forces, &slices, &state.mod_level, &mut warnings)?;
            }
            if measure {
                repeatability = Some(fleet_repeatability(&runs, setup.fatigue_law.k2, config.damage.subgrade.l2));
            }
        }
        state.apply(&responses.damage, k, feedback)?;
        passes_done += passes;
        let years = passes_done / config.traffic.passes_per_year;
        let air = config.climate.mean_air_temperature_between(t0, t1);
        let row = records.push(k, passes_done, years, air, &state, liftoffs)?;
        stopped = stopped || config.criteria.stops(row);
        last = k;
        if k < plan.count {
            if let Some(needs) = early.filter(|_| records.snapshots_taken()) {
                if needs.met(&config.criteria.lives(records.history()), passes_done) {
                    break;
                }
            }
        } else if k < plan.extended_count
            && (stopped || extension.met(&config.criteria.lives(records.history()), passes_done))
        {
            // At or past the horizon with everything known (or the state held): the extension ends.
            break;
        }
    }
    let (history, snapshots) = records.finish();
    let lives = config.criteria.lives(&history);
    let validity_stop = config.criteria.validity_stop(&history);
    warnings.extend(validity_stop.as_ref().map(|s| s.describe()));
    Ok(Outcome {
        history,
        critical: lives.critical,
        failure: lives.failure,
        snapshots,
        warnings,
        repeatability,
        validity_stop,
        to_horizon: last >= plan.count,
        beyond_horizon: last.saturating_sub(plan.count) as usize,
    })
}

#[cfg(test)]
mod tests;
