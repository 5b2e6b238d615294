//! What defines one instance: the layers, the section, traffic and increments, the damage laws,
//! the fleet and load mode ([`InstanceConfig`]), the random inputs ([`InstanceInputs`]), and the
//! checks both pass before a run ([`validate`]).

use serde::{Deserialize, Serialize};

use crate::climate::Climate;
use crate::damage::{CycleCounting, ModulusDegradation, SubgradeRutLaw};
use crate::history::Criteria;
use crate::materials::MixDesign;
use crate::profile::Levels;
use crate::vehicle::{Fleet, LoadMode};
use crate::{Error, Result};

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
    /// Cumulative passes at which the simulation stops (the horizon every value "at the end of
    /// the run" is read at).
    pub horizon_passes: f64,
    /// Increment definition.
    pub increments: Increments,
    /// The horizon extended on demand: a run whose critical or failure life is not reached at
    /// `horizon_passes` goes on, increment by increment, until both are (or the model-validity
    /// stop, or this many passes). `None`: every run ends at the horizon.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_horizon_passes: Option<f64>,
}

impl Traffic {
    /// The pass count a life not reached is censored at: the extended horizon when there is
    /// one, else the horizon.
    pub fn censoring_passes(&self) -> f64 {
        self.max_horizon_passes.unwrap_or(self.horizon_passes)
    }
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
    /// Where across a dual the subgrade strain is read.
    #[serde(default)]
    pub subgrade_strain_position: crate::response::influence::StrainPosition,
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
    /// Largest relative tyre-force drift under which a quarter-car's increment reuses its last
    /// refresh's forces, peak offsets and convolution sums (0: all recomputed every increment;
    /// docs/model.md §2 "Loads refreshed on a schedule").
    pub refresh_tolerance: f64,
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
    if let Some(m) = t.max_horizon_passes {
        need(
            m.is_finite() && m >= t.horizon_passes,
            "traffic.max_horizon_passes",
            format!("must be ≥ traffic.horizon_passes = {}, got {m}", t.horizon_passes),
        );
    }
    match t.increments {
        Increments::Months(m) => need(m > 0, "traffic.increment_months", "must be ≥ 1".into()),
        Increments::Count(n) => need(n > 0, "traffic.increments", "must be ≥ 1".into()),
    }
    need(config.vehicle_substeps >= 1, "vehicle_substeps", "must be ≥ 1".into());
    need(
        config.refresh_tolerance.is_finite() && config.refresh_tolerance >= 0.0,
        "refresh_tolerance",
        format!("must be ≥ 0, got {}", config.refresh_tolerance),
    );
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
