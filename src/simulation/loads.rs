//! The loads stage: each vehicle of the fleet driven over the current road (or applying its
//! static load), giving its tyre force at every road sample the section's points need
//! (docs/model.md §2, "One increment", step 1).
//!
//! Runs start `reach` samples before the section (the influence functions' reach, the first
//! sample a point's response reads). The lead-in before that only ever moves by a constant (the
//! entrance rut), which leaves a vehicle's trajectory unchanged (translation invariance): it is
//! simulated once, in the first increment, and every later run resumes from the state saved
//! there. An articulated vehicle's run starts with its rearmost axle at road sample `r0` (its
//! front axle then at the quarter-cars' start).

use crate::axle_loading::AxleOwners;
use crate::vehicle::{AxleForces, Fleet, LoadMode, PitchPlaneSim, QuarterCarSim, Tyre, VehicleState};
use crate::{Error, Result};

use super::config::Section;

/// The quarter-car vehicles' tyre forces.
pub(super) struct QuarterCarLoads {
    sims: Vec<QuarterCarSim>,
    mode: LoadMode,
    /// First road sample of every run after the first (`i_cap`).
    start: usize,
    /// Each vehicle's state at `start`, saved by its first run (dynamic loads).
    lead_in_state: Vec<Option<VehicleState>>,
    forces: Vec<f64>,
    full_forces: Vec<f64>,
}

impl QuarterCarLoads {
    /// The simulators of `fleet`'s quarter-car vehicles; runs report forces from road sample
    /// `start` on.
    pub(super) fn new(fleet: &Fleet, dx: f64, substeps: usize, mode: LoadMode, start: usize) -> Result<Self> {
        let sims = fleet.simulators(dx, substeps)?;
        let lead_in_state = vec![None; sims.len()];
        Ok(QuarterCarLoads { sims, mode, start, lead_in_state, forces: Vec::new(), full_forces: Vec::new() })
    }

    /// Static tyre load of vehicle `v` (one entry: a quarter-car has one tyre).
    pub(super) fn static_loads_n(&self, v: usize) -> Vec<f64> {
        vec![self.sims[v].static_load_n()]
    }

    /// Vehicle `v` (named `name`) over `road`: its tyre forces from road sample `start` on and
    /// its lift-off count. A tyre force is finite and never negative (lift-off gives 0): the
    /// peak searches' early end relies on it (`damage::peak_response_blend`).
    pub(super) fn run(&mut self, v: usize, name: &str, road: &[f64]) -> Result<(&[f64], u64)> {
        let (sim, start) = (&self.sims[v], self.start);
        let stats = match self.mode {
            LoadMode::Static => sim.forces(LoadMode::Static, &road[start..], &mut self.forces)?,
            LoadMode::Dynamic => match &self.lead_in_state[v] {
                Some(state) => sim.tyre_forces_resumable(Some(state), &road[start..], None, &mut self.forces)?.0,
                None => {
                    let (stats, state) = sim.tyre_forces_resumable(None, road, Some(start), &mut self.full_forces)?;
                    self.lead_in_state[v] = state;
                    self.forces.clear();
                    self.forces.extend_from_slice(&self.full_forces[start..]);
                    stats
                }
            },
        };
        // Static forces are all W: checking the first suffices.
        let forces = &self.forces;
        let check = if self.mode == LoadMode::Static { &forces[..forces.len().min(1)] } else { &forces[..] };
        if check.iter().any(|f| !(f.is_finite() && *f >= 0.0)) {
            return Err(Error::numerical(
                "quarter-car",
                format!("non-finite or negative tyre force for vehicle `{name}`"),
            ));
        }
        Ok((forces, stats.liftoff_events as u64))
    }
}

/// What stays fixed for one articulated vehicle over a run.
pub(super) struct ArticulatedGeometry {
    /// Road sample of the rearmost axle at the first step of every run after the first.
    pub(super) r0: usize,
    /// The lead-in is long enough to simulate once and resume at `r0`.
    pub(super) resumable: bool,
    /// Nearest axle by `u = j − m`.
    pub(super) owners: AxleOwners,
    /// The distinct tyres of its axle groups.
    pub(super) tyres: Vec<Tyre>,
    /// Index into `tyres` of each axle.
    pub(super) axle_tyre: Vec<usize>,
}

/// The articulated vehicles' axle forces.
pub(super) struct ArticulatedLoads {
    sims: Vec<PitchPlaneSim>,
    /// One per vehicle, in fleet order.
    geometry: Vec<ArticulatedGeometry>,
    mode: LoadMode,
    /// Each vehicle's state at `r0`, saved by its first run (dynamic loads, resumable lead-in).
    state: Vec<Option<Vec<f64>>>,
    forces: AxleForces,
    full_forces: AxleForces,
}

impl ArticulatedLoads {
    /// The simulators and geometry of `fleet`'s articulated vehicles, whose front axle starts
    /// at road sample `start`, for influence functions reaching `reach` samples (`max_len` the
    /// longest function). The lead-out must hold the axles' span plus that reach.
    pub(super) fn new(
        fleet: &Fleet,
        section: &Section,
        mode: LoadMode,
        start: usize,
        reach: usize,
        max_len: usize,
    ) -> Result<Self> {
        let dx = section.dx_m;
        let sims = fleet.articulated_simulators(dx)?;
        let mut geometry = Vec::with_capacity(sims.len());
        for (a, sim) in fleet.articulated.iter().zip(&sims) {
            let span = sim.offsets().iter().copied().max().unwrap_or(0);
            if section.lead_out_points() < span + reach {
                return Err(Error::input(
                    "instance",
                    "section.lead_out_m",
                    format!(
                        "{} m is too short for the articulated vehicle `{}`: its axles span {:.1} m and the influence functions reach {:.1} m",
                        section.lead_out_m,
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
            let r0 = start.saturating_sub(span);
            let first: Vec<usize> = sim.offsets().iter().map(|&o| span - o).collect();
            geometry.push(ArticulatedGeometry {
                r0,
                resumable: start >= span,
                owners: AxleOwners::new(&first, reach + max_len),
                tyres,
                axle_tyre,
            });
        }
        let state = vec![None; sims.len()];
        Ok(ArticulatedLoads {
            sims,
            geometry,
            mode,
            state,
            forces: AxleForces::default(),
            full_forces: AxleForces::default(),
        })
    }

    /// Static axle loads of vehicle `v`, rear to front as its force series.
    pub(super) fn static_loads_n(&self, v: usize) -> Vec<f64> {
        self.sims[v].static_loads_n().to_vec()
    }

    /// Vehicle `v` (named `name`) over `road`: its geometry, its axle forces from its rearmost
    /// axle at road sample `r0` on, and its lift-off count. Forces are finite and never negative.
    pub(super) fn run(
        &mut self,
        v: usize,
        name: &str,
        road: &[f64],
    ) -> Result<(&ArticulatedGeometry, &AxleForces, u64)> {
        let (sim, geo) = (&self.sims[v], &self.geometry[v]);
        let r0 = geo.r0;
        let stats = match self.mode {
            LoadMode::Static => sim.forces(LoadMode::Static, &road[r0..], &mut self.forces)?,
            LoadMode::Dynamic => match &self.state[v] {
                Some(state) => sim.tyre_forces_resumable(Some(state), &road[r0..], None, &mut self.forces)?.0,
                None => {
                    let save = geo.resumable.then_some(r0);
                    let (stats, state) = sim.tyre_forces_resumable(None, road, save, &mut self.full_forces)?;
                    self.state[v] = state;
                    // Step m of the whole run is step m − r0 of a run from the rear axle at r0.
                    let (dst, src) = (&mut self.forces, &self.full_forces);
                    dst.first_index.clone_from(&src.first_index);
                    dst.forces_n.resize(src.forces_n.len(), Vec::new());
                    for (d, s) in dst.forces_n.iter_mut().zip(&src.forces_n) {
                        d.clear();
                        d.extend_from_slice(&s[r0..]);
                    }
                    stats
                }
            },
        };
        if self.forces.forces_n.iter().flatten().any(|f| !(f.is_finite() && *f >= 0.0)) {
            return Err(Error::numerical(
                "pitch-plane vehicle",
                format!("non-finite or negative tyre force for vehicle `{name}`"),
            ));
        }
        Ok((&self.geometry[v], &self.forces, stats.liftoff_events as u64))
    }
}
