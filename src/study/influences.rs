//! Influence functions for a study: one interpolated [`InfluenceTable`] per tyre type, built once
//! and shared read-only by every realization (and thread).
//!
//! The grid must cover every (thickness, modulus) a realization will ask for:
//!
//! * thickness: the nominal thickness ± 6 standard deviations of the thickness field
//!   (σ = CoV·mean; a sub-section mean beyond 6σ has probability < 2e-9 per sub-section), or just
//!   around the nominal thickness when no case has random thickness;
//! * modulus: Eq 2, 4, 6–8 evaluated at the corners of (air temperature min/max of Eq 1, age 0 and
//!   the (extended) horizon, every vehicle speed, the thickness range ends) — E0 is monotone in each — times
//!   the lowest modulus level (E/E0)_c, with a 2 % margin in log E either side.
//!
//! A lookup outside the grid is an error of that realization (never an extrapolation).

use crate::materials::Asphalt;
use crate::response::influence::InfluenceSetup;
use crate::response::solver::{Layer, Quadrature};
use crate::response::table::{InfluenceTable, TablePoint, TableSpec};
use crate::simulation::{InfluenceSet, InfluenceSource, InstanceConfig};
use crate::study::spec::{StudyPlan, ThicknessKind};
use crate::vehicle::{Fleet, Tyre};
use crate::{Error, Result};

/// Longest influence function considered (m) and the relative tail cut (see `response::influence`).
pub const MAX_LENGTH_M: f64 = 6.0;
const DECAY_THRESHOLD: f64 = 1e-4;

/// The influence setup (everything but asphalt thickness and modulus) of a configuration.
pub fn setup_for(config: &InstanceConfig, tyre: Tyre) -> InfluenceSetup {
    let lower = &config.lower;
    let mut lower_layers = Vec::new();
    if lower.granular_thickness_m > 0.0 {
        lower_layers.push(Layer {
            thickness_m: lower.granular_thickness_m,
            modulus_mpa: lower.granular_modulus_mpa,
            poisson: lower.granular_poisson,
        });
    }
    InfluenceSetup {
        lower_layers,
        subgrade_modulus_mpa: lower.subgrade_modulus_mpa,
        subgrade_poisson: lower.subgrade_poisson,
        asphalt_poisson: config.asphalt.poisson,
        tyre,
        dx_m: config.section.dx_m,
        viscous_method: config.damage.viscous_method,
        subgrade_position: config.damage.subgrade_strain_position,
        max_length_m: MAX_LENGTH_M,
        decay_threshold: DECAY_THRESHOLD,
        quadrature: Quadrature::default(),
    }
}

/// The distinct tyres of some fleets, in first-appearance order.
pub fn tyres_of<'a>(fleets: impl IntoIterator<Item = &'a Fleet>) -> Vec<Tyre> {
    crate::vehicle::fleet::distinct_tyres(fleets.into_iter().flat_map(Fleet::tyres))
}

/// The modulus range (MPa) a configuration can ask for over thicknesses `h_range`, with all
/// vehicles of `fleets`.
pub fn modulus_range<'a>(
    config: &InstanceConfig,
    fleets: impl IntoIterator<Item = &'a Fleet>,
    h_range: (f64, f64),
) -> (f64, f64) {
    let asphalt = Asphalt::new(config.asphalt.mix, config.asphalt.ageing_lambda);
    // The oldest asphalt a run reaches: at the extended horizon when there is one.
    let horizon_hours =
        config.traffic.censoring_passes() / config.traffic.passes_per_year * crate::climate::HOURS_PER_YEAR;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let temps = [config.climate.air_min_c, config.climate.air_max_c];
    for f in fleets {
        for (_, speed, _) in f.traffic() {
            for &t in &temps {
                for hours in [0.0, horizon_hours] {
                    for h in [h_range.0, h_range.1] {
                        let e = asphalt.state(t, h, speed, hours).mix_stiffness_mpa;
                        lo = lo.min(e);
                        hi = hi.max(e);
                    }
                }
            }
        }
    }
    let margin = 10f64.powf(0.02 * (hi / lo).log10().max(0.5));
    (lo * config.damage.degradation.residual_ratio / margin, hi * margin)
}

/// One table per tyre type.
#[derive(Debug)]
pub struct StudyInfluences {
    tables: Vec<(Tyre, InfluenceTable)>,
    dx_m: f64,
}

impl StudyInfluences {
    /// Builds the tables for a configuration, the fleets it will run with, a thickness range and
    /// grid resolution.
    pub fn build<'a>(
        config: &InstanceConfig,
        fleets: impl IntoIterator<Item = &'a Fleet> + Clone,
        h_range: (f64, f64),
        thickness_nodes: usize,
        modulus_nodes: usize,
    ) -> Result<Self> {
        let e_range = modulus_range(config, fleets.clone(), h_range);
        Self::build_ranges(config, &tyres_of(fleets), h_range, e_range, thickness_nodes, modulus_nodes)
    }

    /// Builds one table per tyre of `tyres` over given thickness (m) and modulus (MPa) ranges —
    /// for a sensitivity study, whose design points share a structure's tables over the union of
    /// their modulus ranges.
    pub fn build_ranges(
        config: &InstanceConfig,
        tyres: &[Tyre],
        h_range: (f64, f64),
        e_range: (f64, f64),
        thickness_nodes: usize,
        modulus_nodes: usize,
    ) -> Result<Self> {
        let mut tables = Vec::new();
        for &tyre in tyres {
            let spec = TableSpec::uniform(setup_for(config, tyre), h_range, thickness_nodes, e_range, modulus_nodes);
            tables.push((tyre, InfluenceTable::build(&spec)?));
        }
        Ok(StudyInfluences { tables, dx_m: config.section.dx_m })
    }

    /// The thickness range (m) a plan's tables cover: its nominal thickness ± 6σ of the random
    /// thickness (or ± 2 % without random thickness), or a measured thickness's levels.
    pub fn thickness_range(plan: &StudyPlan) -> (f64, f64) {
        let h = plan.base.asphalt.thickness_m;
        let random = plan.cases.iter().any(|c| c.thickness == ThicknessKind::Random);
        let half_width = if random && plan.thickness.cov > 0.0 { 6.0 * plan.thickness.cov * h } else { 0.02 * h };
        let mut h_range = ((h - half_width).max(0.2 * h), h + half_width);
        // A measured thickness (spec: `thickness.thickness_file`) replaces the random fields:
        // cover its levels and the nominal thickness of the uniform cases, 2 % beyond each.
        if let (true, Some(m)) = (random, &plan.measured_thickness) {
            h_range = ((0.98 * h).min(0.98 * m.range_m.0), (1.02 * h).max(1.02 * m.range_m.1));
        }
        h_range
    }

    /// The tables of a study plan (thickness range from its nominal thickness and CoV).
    pub fn for_plan(plan: &StudyPlan) -> Result<Self> {
        let h_range = Self::thickness_range(plan);
        let fleets: Vec<&Fleet> = plan.fleets.iter().map(|f| &f.1).collect();
        Self::build(
            &plan.base,
            fleets.iter().copied(),
            h_range,
            plan.numerics.table_thickness_nodes,
            plan.numerics.table_modulus_nodes,
        )
    }

    /// The tables, one per tyre.
    pub fn tables(&self) -> &[(Tyre, InfluenceTable)] {
        &self.tables
    }
}

impl StudyInfluences {
    fn table(&self, tyre: &Tyre) -> Result<&InfluenceTable> {
        Ok(&self
            .tables
            .iter()
            .find(|(t, _)| t == tyre)
            .ok_or_else(|| Error::input("influence tables", "tyre", format!("no table for tyre {tyre:?}"), None))?
            .1)
    }
}

impl InfluenceSource for StudyInfluences {
    fn influence(&self, tyre: &Tyre, h_m: f64, e_mpa: f64, out: &mut InfluenceSet) -> Result<()> {
        let table = self.table(tyre)?;
        let (na, ns, nv) = table.lengths();
        out.strain_bottom.resize(na, 0.0);
        out.strain_subgrade.resize(ns, 0.0);
        out.viscous_unit.resize(nv, 0.0);
        table.elastic_into(h_m, e_mpa, &mut out.strain_bottom, &mut out.strain_subgrade)?;
        table.viscous_into(h_m, e_mpa, 1.0, &mut out.viscous_unit)
    }

    fn dx_m(&self) -> f64 {
        self.dx_m
    }

    fn single_offsets(&self) -> bool {
        true
    }

    fn strains(&self, tyre: &Tyre, h_m: f64, e_mpa: f64, out: &mut InfluenceSet) -> Result<()> {
        let table = self.table(tyre)?;
        let (na, ns, _) = table.lengths();
        out.strain_bottom.resize(na, 0.0);
        out.strain_subgrade.resize(ns, 0.0);
        table.elastic_into(h_m, e_mpa, &mut out.strain_bottom, &mut out.strain_subgrade)
    }

    fn table_point(&self, tyre: &Tyre, h_m: f64, e_mpa: f64) -> Result<Option<(&InfluenceTable, TablePoint)>> {
        let table = self.table(tyre)?;
        Ok(Some((table, table.point(h_m, e_mpa)?)))
    }

    fn viscous_by_thickness(&self) -> bool {
        self.tables.iter().all(|(_, t)| t.viscous_by_thickness())
    }

    fn viscous(&self, tyre: &Tyre, h_m: f64, e_mpa: f64, out: &mut Vec<f64>) -> Result<()> {
        let table = self.table(tyre)?;
        out.resize(table.lengths().2, 0.0);
        table.viscous_into(h_m, e_mpa, 1.0, out)
    }

    fn max_len(&self) -> usize {
        self.tables
            .iter()
            .map(|(_, t)| {
                let (a, s, v) = t.lengths();
                a.max(s).max(v)
            })
            .max()
            .unwrap_or(0)
    }
}

/// Influence functions by a direct layered-elastic solve at every request (slow; the reference
/// the tables are checked against, and the source for one-off checks).
#[derive(Debug)]
pub struct DirectInfluences {
    setups: Vec<(Tyre, InfluenceSetup)>,
    dx_m: f64,
}

impl DirectInfluences {
    /// Direct solves for a configuration and the tyres of `fleets`.
    pub fn new<'a>(config: &InstanceConfig, fleets: impl IntoIterator<Item = &'a Fleet>) -> Self {
        let setups = tyres_of(fleets).into_iter().map(|t| (t, setup_for(config, t))).collect();
        DirectInfluences { setups, dx_m: config.section.dx_m }
    }
}

impl InfluenceSource for DirectInfluences {
    fn influence(&self, tyre: &Tyre, h_m: f64, e_mpa: f64, out: &mut InfluenceSet) -> Result<()> {
        let setup = &self
            .setups
            .iter()
            .find(|(t, _)| t == tyre)
            .ok_or_else(|| Error::input("influence functions", "tyre", format!("no setup for tyre {tyre:?}"), None))?
            .1;
        let f = setup.compute(h_m, e_mpa)?;
        out.strain_bottom = f.asphalt_strain;
        out.strain_subgrade = f.subgrade_strain;
        out.viscous_unit = f.viscous;
        Ok(())
    }

    fn dx_m(&self) -> f64 {
        self.dx_m
    }

    fn max_len(&self) -> usize {
        self.setups.iter().map(|(_, s)| s.probe_len()).max().unwrap_or(0)
    }
}
