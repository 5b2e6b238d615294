//! The records stage: what one instance produces ([`Outcome`]) — the history, one row per
//! increment after the initial state (passes, time, rut mean / percentile / max with its
//! asphalt and subgrade parts, fatigue mean / percentile / max, IRI of the section, mean modulus
//! ratio, lift-off count), whole-section [`Snapshot`]s at the requested pass counts, and the
//! critical and failure pass counts interpolated in the history ([`crate::history::Criteria`]).

use crate::damage::{LevelPosition, ModulusDegradation};
use crate::history::{percentile_select, Criteria};
use crate::profile::IriFilter;
use crate::Result;

use super::functions::Blend;
use super::repeatability::FleetRepeatability;
use super::state::SectionState;

pub use crate::history::{CriterionPasses, FailureMode, IncrementRecord, StopMeasure, StopReason, ValidityStop};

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
    /// When and why the model-validity stop fired, if it did ([`Criteria::stop_rut_mm`]).
    pub validity_stop: Option<ValidityStop>,
    /// Whether the history reaches the horizon (`false`: it ended once its outputs were known,
    /// [`super::Needs`]; the last row is then not the state at the horizon).
    pub to_horizon: bool,
    /// History rows after the horizon's: the increments an extended horizon ran on for
    /// ([`super::Traffic::max_horizon_passes`]; 0 without one).
    pub beyond_horizon: usize,
}

impl Outcome {
    /// The last history row (the state at the horizon, or where the run ended: [`Self::to_horizon`]).
    pub fn last(&self) -> &IncrementRecord {
        self.history.last().expect("a history has at least its initial row")
    }

    /// The history up to the horizon's row (all of it without an extension past the horizon).
    pub fn to_horizon_rows(&self) -> &[IncrementRecord] {
        &self.history[..self.history.len() - self.beyond_horizon]
    }
}

/// The history and snapshots of a run as it goes.
pub(super) struct Recorder<'a> {
    criteria: &'a Criteria,
    degradation: &'a ModulusDegradation,
    blend: &'a [Blend],
    iri_filter: IriFilter,
    /// Asphalt thickness per point (its sub-section's level).
    point_thickness: Vec<f64>,
    history: Vec<IncrementRecord>,
    snapshots: Vec<Snapshot>,
    /// Snapshot pass counts not reached yet, in increasing order.
    pending: Vec<f64>,
    work: Vec<f64>,
}

impl<'a> Recorder<'a> {
    /// Starts the records of a run from its initial `state`: history row 0 (with the year's
    /// mean air temperature `air_c`) and, if any snapshot is asked for, the initial snapshot.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn new(
        criteria: &'a Criteria,
        degradation: &'a ModulusDegradation,
        blend: &'a [Blend],
        iri_filter: IriFilter,
        point_thickness: Vec<f64>,
        snapshot_passes: &[f64],
        state: &SectionState,
        air_c: f64,
    ) -> Result<Self> {
        let mut pending = snapshot_passes.to_vec();
        pending.sort_by(f64::total_cmp);
        let mut r = Recorder {
            criteria,
            degradation,
            blend,
            iri_filter,
            point_thickness,
            history: Vec::new(),
            snapshots: Vec::new(),
            pending,
            work: Vec::new(),
        };
        let mut row0 = r.record(0, 0.0, 0.0, f64::NAN, state, 0)?;
        row0.air_temperature_c = air_c;
        r.history.push(row0);
        if !r.pending.is_empty() {
            let s = r.snapshot(0.0, state);
            r.snapshots.push(s);
            r.pending.retain(|&p| p > 0.0);
        }
        Ok(r)
    }

    /// Records the state after increment `k` (`passes` cumulative, `years` elapsed, `air_c`
    /// the increment's mean air temperature, `liftoffs` its lift-off events) and the snapshots
    /// it reaches; returns the new history row.
    pub(super) fn push(
        &mut self,
        k: u32,
        passes: f64,
        years: f64,
        air_c: f64,
        state: &SectionState,
        liftoffs: u64,
    ) -> Result<&IncrementRecord> {
        let row = self.record(k, passes, years, air_c, state, liftoffs)?;
        self.history.push(row);
        while let Some(&p) = self.pending.first() {
            if passes + 1e-9 * passes.max(1.0) >= p {
                let s = self.snapshot(passes, state);
                self.snapshots.push(s);
                self.pending.remove(0);
            } else {
                break;
            }
        }
        Ok(self.history.last().expect("just pushed"))
    }

    /// The history so far.
    pub(super) fn history(&self) -> &[IncrementRecord] {
        &self.history
    }

    /// Whether every requested snapshot has been taken.
    pub(super) fn snapshots_taken(&self) -> bool {
        self.pending.is_empty()
    }

    /// The history and snapshots recorded.
    pub(super) fn finish(self) -> (Vec<IncrementRecord>, Vec<Snapshot>) {
        (self.history, self.snapshots)
    }

    fn record(
        &mut self,
        increment: u32,
        passes: f64,
        years: f64,
        air: f64,
        state: &SectionState,
        liftoffs: u64,
    ) -> Result<IncrementRecord> {
        let iri = self.iri_filter.iri(&state.section_road())?;
        record(
            increment,
            passes,
            years,
            air,
            (&state.rut_a, &state.rut_s, &state.fat),
            &state.mod_level,
            self.degradation,
            self.criteria,
            iri,
            liftoffs,
            &mut self.work,
        )
    }

    fn snapshot(&self, passes: f64, state: &SectionState) -> Snapshot {
        let deg = self.degradation;
        Snapshot {
            passes,
            elevation_m: state.elevation().to_vec(),
            rut_asphalt_m: state.rut_a.clone(),
            rut_subgrade_m: state.rut_s.clone(),
            fatigue: state.fat.clone(),
            thickness_m: self.point_thickness.clone(),
            modulus_ratio: self.blend.iter().map(|b| deg.position_ratio(state.mod_level[b.own])).collect(),
        }
    }
}

/// One history row from the section's damage (rut in m, reported in mm).
#[allow(clippy::too_many_arguments)]
fn record(
    increment: u32,
    passes: f64,
    years: f64,
    air: f64,
    (rut_a, rut_s, fat): (&[f64], &[f64], &[f64]),
    mod_level: &[LevelPosition],
    deg: &ModulusDegradation,
    criteria: &Criteria,
    iri: f64,
    liftoffs: u64,
    work: &mut Vec<f64>,
) -> Result<IncrementRecord> {
    let n = rut_a.len() as f64;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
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
