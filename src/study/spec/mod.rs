//! Study files: the TOML (or JSON) document a user writes, and its validation into an immutable
//! [`StudyPlan`] that nothing downstream re-validates (the ripgrep `LowArgs → HiArgs` pattern).
//!
//! Every table and field is listed, with unit, default and the default's source, in
//! `STUDY_FILE.md`. Where a field lives in the code:
//!
//! * **this file** — the typed study file ([`StudyFile`] and one struct per table, each field's
//!   default next to it), the validated [`StudyPlan`], and the entry points ([`load`],
//!   [`from_text`], [`from_tree`], [`parse`], [`validate`]);
//! * **`schema.rs`** — pass 1: the schema table of every field (type, accepted range) and the walk
//!   that checks a tree's structure; the field catalogue of sensitivity factors;
//! * **`validate.rs`** — pass 2: one check function per table (`check_traffic`, `check_fleets`,
//!   …), the measured input files, and the plan built from a valid file.
//!
//! ## Validation: every problem at once
//!
//! A study file is checked in two passes, and the problems of both are reported together, each as
//! `FILE: field `PATH`: problem (fix: …)`, so one edit–run cycle fixes them all:
//!
//! 1. **Structure** — the text is parsed into a generic tree (`toml::Value`; JSON is converted to
//!    the same tree) and walked against the schema (the `SCHEMA` table of `schema.rs`): unknown
//!    fields (with "did you mean" and "belongs in \[table\]" hints), wrong types (a string where a
//!    number is expected, `3.0` for a count, `[fleets]` instead of `[[fleets]]`, an unknown enum
//!    value), missing required fields. Each bad value is *repaired* in the tree — removed when
//!    serde has a default, replaced by a placeholder when required — so the typed [`StudyFile`]
//!    can still be built. Only a syntax error (unparsable TOML/JSON) stops here.
//! 2. **Semantics** — [`validate`] checks ranges, units (a thickness in metres where mm are
//!    expected, a speed in km/h), consistent combinations (`increment_months` xor `increments`,
//!    `preset` xor `vehicles`, criteria cases that are run, measured files and the options they
//!    make meaningless) and the measured profile and thickness files (header, spacing equal to
//!    `section.dx_m`, NaN, length, positive thickness). Problems on a path the first pass already
//!    reported (or its parents and children) are dropped: they would only describe placeholders.
//!
//! A unit test keeps the schema and the serde types in step (every schema field deserializes,
//! every serialized field is in the schema, required fields are exactly serde's).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::aggregate::Criteria;
use crate::climate::Climate;
use crate::damage::{CycleCounting, ModulusDegradation, ModulusStepping, SubgradeRutLaw};
use crate::materials::{MixDesign, FATIGUE_CONSTANT_LR1132};
use crate::simulation::{
    AsphaltLayer, DamageModel, Increments, InstanceConfig, LowerLayers, Section, Traffic, ViscousMethod,
};
use crate::vehicle::{Fleet, LoadMode, PitchPlaneVehicle, Vehicle};
use crate::{Error, Result};

mod schema;
mod validate;

use schema::*;
pub use schema::{field_kind, leaf_fields, parse_tree, FieldKind, Tree};
use validate::*;

// ---------------------------------------------------------------------------------------------
// The file as written
// ---------------------------------------------------------------------------------------------

/// A study file as written by the user.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    /// Name, seed and replicate count.
    pub study: StudyMeta,
    /// Section geometry.
    #[serde(default)]
    pub section: SectionSpec,
    /// Layers and materials.
    pub pavement: PavementSpec,
    /// Initial surface profile.
    #[serde(default)]
    pub surface: SurfaceSpec,
    /// Asphalt thickness variation.
    #[serde(default)]
    pub thickness: ThicknessSpec,
    /// Monthly air temperature (Eq 1).
    pub climate: Climate,
    /// Traffic volume, increments and horizon.
    pub traffic: TrafficSpec,
    /// Damage laws and feedback switches.
    #[serde(default)]
    pub damage: DamageSpec,
    /// Critical and failure criteria, PLRF baseline and SE reference cases.
    #[serde(default)]
    pub criteria: Criteria,
    /// Subgrade rut laws (Eq 15) to cross: (L2, L1) pairs.
    pub subgrade_laws: Vec<SubgradeRutLaw>,
    /// Fleets to cross.
    pub fleets: Vec<FleetSpec>,
    /// Cases to cross.
    pub cases: CasesSpec,
    /// Output options.
    #[serde(default)]
    pub output: OutputSpec,
    /// Numerical resolution (rarely changed).
    #[serde(default)]
    pub numerics: NumericsSpec,
    /// Observed values the study's outputs are compared with (history matching, `crate::matching`).
    #[serde(default)]
    pub targets: Vec<TargetSpec>,
}

/// `[[targets]]`: one observed value of a study output, with its uncertainties and source; the
/// implausibility of the study's outputs against it is `crate::matching::implausibility`'s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    /// Label in tables and figures (unique).
    pub name: String,
    /// The output compared (a `crate::sensitivity::qoi` output, an `@N` output or a derived one:
    /// `crate::matching::targets::QUANTITIES`).
    pub quantity: String,
    /// The case it is read in.
    pub case: String,
    /// The subgrade law's L2 (one of `[[subgrade_laws]]`).
    pub l2: f64,
    /// The observed value z.
    pub observed: f64,
    /// Observation standard deviation σ_obs (the target's unit).
    #[serde(default)]
    pub observation_sd: f64,
    /// Model-discrepancy standard deviation σ_disc.
    #[serde(default)]
    pub discrepancy_sd: f64,
    /// Whether the observation is one realization of the model (ρ = 1; the paper's numbers are).
    #[serde(default = "d_true")]
    pub single_realization: bool,
    /// "printed" (a number the source states) or "implied" (one derived from printed ones).
    #[serde(default = "d_printed")]
    pub kind: String,
    /// Where the number comes from, in words.
    #[serde(default)]
    pub source: Option<String>,
}

fn d_printed() -> String {
    "printed".to_owned()
}

/// `[study]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyMeta {
    /// Study name (used in manifests and tables).
    pub name: String,
    /// Study seed: every random stream derives from it.
    pub seed: u64,
    /// Monte-Carlo replicates (road + thickness realizations) per (law, fleet).
    pub replicates: u32,
    /// Free text.
    #[serde(default)]
    pub description: Option<String>,
}

/// `[section]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SectionSpec {
    /// Evaluated length (m). Paper: 100.
    pub length_m: f64,
    /// Point spacing (m). Paper: 0.1.
    pub dx_m: f64,
    /// Sub-section length (m). Paper: 0.5.
    pub subsection_m: f64,
    /// Road before the section for the vehicles to settle (m). Proposal: 200.
    pub lead_in_m: f64,
    /// Road after the section (m), ≥ the influence functions' reach. Proposal: 10.
    pub lead_out_m: f64,
}

impl Default for SectionSpec {
    fn default() -> Self {
        SectionSpec { length_m: 100.0, dx_m: 0.1, subsection_m: 0.5, lead_in_m: 200.0, lead_out_m: 10.0 }
    }
}

/// `[pavement]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PavementSpec {
    /// `[pavement.asphalt]`.
    pub asphalt: AsphaltSpec,
    /// `[pavement.granular]`.
    #[serde(default)]
    pub granular: GranularSpec,
    /// `[pavement.subgrade]`.
    #[serde(default)]
    pub subgrade: SubgradeSpec,
}

/// `[pavement.asphalt]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AsphaltSpec {
    /// Nominal thickness (mm). Paper: 250 (simplified), 125 (minor road).
    pub thickness_mm: f64,
    /// Poisson's ratio. Paper: 0.4.
    #[serde(default = "d_asphalt_poisson")]
    pub poisson: f64,
    /// Initial bitumen penetration P^(I) (dmm). Paper: 50.
    #[serde(default = "d_pen")]
    pub initial_penetration: f64,
    /// Binder volume V_B (%). Paper: 12.
    #[serde(default = "d_vb")]
    pub binder_volume_percent: f64,
    /// Air voids V_V (%). Paper: 4.
    #[serde(default = "d_vv")]
    pub air_voids_percent: f64,
    /// Long-term ageing by Eq 8 on or off. Paper: off (simplified), on (minor road).
    #[serde(default = "d_true")]
    pub ageing: bool,
    /// Ageing reaction constant Λ (°C²/h). Paper: 1.65e-3.
    #[serde(default = "d_lambda")]
    pub ageing_lambda_c2_per_h: f64,
}

/// `[pavement.granular]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GranularSpec {
    /// Thickness (mm). Paper: 200.
    pub thickness_mm: f64,
    /// Modulus (MPa). Paper: 100.
    pub modulus_mpa: f64,
    /// Poisson's ratio. Paper: 0.3.
    pub poisson: f64,
}

impl Default for GranularSpec {
    fn default() -> Self {
        GranularSpec { thickness_mm: 200.0, modulus_mpa: 100.0, poisson: 0.3 }
    }
}

/// `[pavement.subgrade]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SubgradeSpec {
    /// CBR (%); modulus = 10·CBR MPa (Eq 9). Paper: 4.
    pub cbr_percent: f64,
    /// Poisson's ratio. Paper: 0.4.
    pub poisson: f64,
}

impl Default for SubgradeSpec {
    fn default() -> Self {
        SubgradeSpec { cbr_percent: 4.0, poisson: 0.4 }
    }
}

/// `[surface]`: the initial road profile of cases with a random profile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SurfaceSpec {
    /// Target IRI of the section (mm/m); the Eq 3 profile is scaled to it exactly.
    /// Paper: 2 (simplified), 3 (minor road).
    pub initial_iri_mm_per_m: f64,
    /// A measured profile (CSV `distance_m,elevation_m` or ERD) used instead of random ones:
    /// every replicate then shares it. Must cover lead-in + section + lead-out at `section.dx_m`.
    pub profile_file: Option<PathBuf>,
    /// ERD channel of `profile_file` (0-based).
    pub profile_channel: Option<usize>,
}

impl Default for SurfaceSpec {
    fn default() -> Self {
        SurfaceSpec { initial_iri_mm_per_m: 2.0, profile_file: None, profile_channel: None }
    }
}

/// `[thickness]`: the random asphalt thickness of cases with random thickness.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ThicknessSpec {
    /// σ/mean over all wavelengths of Eq 17 (docs/model.md §2 proposal: 0.067, the A500T fit read
    /// at a 250 mm mean).
    pub cov: f64,
    /// Quantisation levels. Paper: 6.
    pub levels: usize,
    /// The evaluated section's mean: "free" (the window's own) or "nominal" (the design).
    pub section_mean: crate::profile::SectionMean,
    /// What `cov` is the σ/mean of: "all-wavelengths" (Eq 17) or "section" (inside the section).
    pub cov_basis: crate::profile::CovBasis,
    /// A measured asphalt thickness (CSV `distance_m,thickness_m`, metres, spacing
    /// `section.dx_m`, covering the section from its first sample) used instead of random fields
    /// by cases with `thickness = "random"`: every replicate then shares it. Relative paths are
    /// relative to the study file.
    pub thickness_file: Option<PathBuf>,
}

impl Default for ThicknessSpec {
    fn default() -> Self {
        ThicknessSpec {
            cov: 0.067,
            levels: 6,
            section_mean: Default::default(),
            cov_basis: Default::default(),
            thickness_file: None,
        }
    }
}

/// `[traffic]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrafficSpec {
    /// Passes per year of the whole fleet (docs/model.md §2 proposal: 75 000).
    #[serde(default = "d_passes_per_year")]
    pub passes_per_year: f64,
    /// Horizon: the simulation stops at this many passes.
    pub horizon_passes: f64,
    /// Months per increment (minor road: 1). Exactly one of this and `increments`.
    #[serde(default)]
    pub increment_months: Option<u32>,
    /// Number of equal increments over the horizon (simplified case: 80).
    #[serde(default)]
    pub increments: Option<u32>,
    /// The horizon extended on demand (absent: none): a realization whose critical or failure
    /// life is not reached by `horizon_passes` runs on, with the same increments, until both are
    /// or this many passes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_horizon_passes: Option<f64>,
}

/// `[damage]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DamageSpec {
    /// Last term of log10 k1 in Eq 11 (docs/model.md §2: −40.7, LR1132; the paper prints −46.06).
    pub fatigue_constant: f64,
    /// "peak" (paper) or "rainflow".
    pub cycle_counting: CycleCounting,
    /// Asphalt modulus degradation feedback (Eq 16) on or off.
    pub modulus_feedback: bool,
    /// Profile feedback on (the paper: vehicles drive the rutted profile) or off (they drive
    /// the initial profile throughout).
    pub profile_feedback: bool,
    /// (E/E0)_c of Eq 16. Paper: 0.2.
    pub modulus_residual_ratio: f64,
    /// Modulus levels from 1 down to (E/E0)_c. Paper: 9.
    pub modulus_levels: usize,
    /// When a sub-section takes a modulus level: "nearest", "when-reached" or "continuous"
    /// ([`ModulusStepping`]; the paper does not say).
    pub modulus_stepping: ModulusStepping,
    /// Length (m) over which fatigue damage is averaged for a sub-section's Eq 16 level, centred
    /// on it; none = the sub-section itself (docs/model.md, "The feedback loop").
    pub modulus_averaging_m: Option<f64>,
    /// "elastic-viscous-analogy" (default) or "deviator-integral".
    pub viscous_method: ViscousMethod,
    /// "under-tyre" (default) or "between-tyres": where across a dual the subgrade strain is read.
    pub subgrade_strain_position: crate::response::influence::StrainPosition,
}

impl Default for DamageSpec {
    fn default() -> Self {
        DamageSpec {
            fatigue_constant: FATIGUE_CONSTANT_LR1132,
            cycle_counting: CycleCounting::Peak,
            modulus_feedback: true,
            profile_feedback: true,
            modulus_residual_ratio: 0.2,
            modulus_levels: 9,
            modulus_stepping: ModulusStepping::Nearest,
            modulus_averaging_m: None,
            viscous_method: ViscousMethod::RigidBaseAnalogy,
            subgrade_strain_position: crate::response::influence::StrainPosition::UnderTyre,
        }
    }
}

/// `[[fleets]]`: a preset or an explicit list of vehicles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FleetSpec {
    /// Fleet name (keys, tables).
    pub name: String,
    /// "minor-road", "simplified-case", "tractor-semitrailer-steel", "tractor-semitrailer-air" or
    /// "tractor-semitrailer-steel-friction" (docs/model.md §2; [`Fleet::preset`]).
    #[serde(default)]
    pub preset: Option<String>,
    /// Explicit quarter-car vehicles (instead of a preset).
    #[serde(default)]
    pub vehicles: Option<Vec<Vehicle>>,
    /// Explicit articulated vehicles (instead of a preset; may be mixed with `vehicles`).
    #[serde(default)]
    pub articulated: Option<Vec<ArticulatedSpec>>,
    /// Speeds per vehicle band: n equally spaced speeds inside each band's
    /// `speed_range_m_per_s`, sharing its traffic (default 1: the band's own speed).
    #[serde(default = "d_one")]
    pub speeds_per_band: u32,
    /// A suspension damping ratio ζ_s = c_s/(2√(k_s·m_s)) applied to every vehicle of the fleet
    /// (replacing each one's own damping); `None` keeps them.
    #[serde(default)]
    pub suspension_damping_ratio: Option<f64>,
}

fn d_one() -> u32 {
    1
}

/// `[[fleets.articulated]]`: one articulated vehicle type, a preset model or an explicit one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArticulatedSpec {
    /// Vehicle name (unique within the fleet).
    pub name: String,
    /// "tractor-semitrailer-steel", "tractor-semitrailer-air" or "tractor-semitrailer-steel-friction" ([`crate::vehicle::articulated`]).
    #[serde(default)]
    pub preset: Option<String>,
    /// An explicit pitch-plane model (instead of a preset).
    #[serde(default)]
    pub model: Option<PitchPlaneVehicle>,
    /// Constant speed (m/s).
    pub speed_m_per_s: f64,
    /// Fraction of the fleet's vehicle passes.
    pub share: f64,
    /// The speed band it stands for, [low, high] (m/s).
    #[serde(default)]
    pub speed_range_m_per_s: Option<Vec<f64>>,
}

/// Initial profile of a case.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ProfileKind {
    /// Flat.
    Smooth,
    /// Random (Eq 3, scaled to the target IRI) or the measured profile file.
    Random,
}

/// Asphalt thickness of a case.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ThicknessKind {
    /// The nominal thickness everywhere.
    Uniform,
    /// Random (Eq 17), averaged over sub-sections and quantised.
    Random,
}

/// One case: a combination of initial profile, thickness and loads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseDef {
    /// Case name.
    pub name: String,
    /// Initial profile.
    pub profile: ProfileKind,
    /// Asphalt thickness.
    pub thickness: ThicknessKind,
    /// Vehicle loads.
    pub loads: LoadMode,
    /// Overrides `damage.modulus_feedback` for this case.
    #[serde(default)]
    pub modulus_feedback: Option<bool>,
    /// Overrides `damage.profile_feedback` for this case.
    #[serde(default)]
    pub profile_feedback: Option<bool>,
}

impl CaseDef {
    /// The paper's cases 0–3 (table in "Parameter study").
    pub fn paper(name: &str) -> Option<CaseDef> {
        use ProfileKind as P;
        use ThicknessKind as T;
        let (profile, thickness, loads) = match name {
            "0" => (P::Smooth, T::Uniform, LoadMode::Static),
            "1" => (P::Random, T::Uniform, LoadMode::Dynamic),
            "2" => (P::Smooth, T::Random, LoadMode::Static),
            "3" => (P::Random, T::Random, LoadMode::Dynamic),
            _ => return None,
        };
        Some(CaseDef { name: name.into(), profile, thickness, loads, modulus_feedback: None, profile_feedback: None })
    }

    /// True when the case has no random input (a smooth road and the nominal thickness, as the
    /// paper's case 0): every replicate of one law and fleet is then the same instance.
    pub fn is_deterministic(&self) -> bool {
        self.profile == ProfileKind::Smooth && self.thickness == ThicknessKind::Uniform
    }
}

/// `[cases]`: the paper's cases by name and/or custom ones.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CasesSpec {
    /// Case names to run, in this order: "0"–"3" or names of `custom` cases.
    pub run: Vec<String>,
    /// Custom case definitions.
    #[serde(default)]
    pub custom: Vec<CaseDef>,
}

/// `[output]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// Output directory (default `results/<study name>`; the `--out` flag overrides it).
    pub dir: Option<PathBuf>,
    /// Pass counts at which `simulate` keeps whole profiles (and the initial state).
    pub snapshot_passes: Vec<f64>,
    /// Which realizations' per-increment histories and sub-section thickness rows a study run
    /// writes (`histories` and `thickness` tables).
    pub histories: HistoryOutput,
    /// How far each realization runs (`output.curves`; unset: `to-outputs`, or `to-horizon` for
    /// a study with `[[targets]]`, whose quantities may be values at the horizon).
    pub curves: Option<CurveOutput>,
}

/// `output.curves`: whether every realization runs to the horizon, or each ends once the
/// study's outputs are known ([`crate::simulation::Needs`]; docs/model.md §2 "Ending when the
/// outputs are known").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CurveOutput {
    /// Every realization to the horizon: full histories and curves (wlppm's behaviour before
    /// the option; what a study asking for end-of-run values gets).
    ToHorizon,
    /// A realization ends after the first increment at which its critical and failure lives,
    /// the pass count of the reference case's failure in its replicate (for SE) and the
    /// study's pass counts (snapshots, sensitivity `at_passes`) are known: the same lives,
    /// PLRF, SE and values at pass counts, bit for bit, for less work. Its history (and the
    /// curves' bands) end there, and its end-of-run columns are null. The default: a study
    /// that wants full curves or end-of-run values says `to-horizon`.
    #[default]
    ToOutputs,
}

/// `output.histories`: which realizations keep their per-increment history (and sub-section
/// thickness) in the results. The aggregates (summary.json, group summaries, PLRF/SE, curves)
/// never need it — they are computed from the compact `series` table every realization writes —
/// so a large study can keep a few KB per realization instead of ≈ 20 KB.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HistoryOutput {
    /// Every realization (the default, and wlppm 0.1's behaviour).
    #[default]
    All,
    /// Replicate 0 of every (case, law, fleet) only: enough for the report's history figures.
    #[serde(rename = "replicate-0")]
    Replicate0,
    /// None.
    None,
}

impl HistoryOutput {
    /// Whether a realization of `replicate` keeps its history.
    pub fn keeps(self, replicate: u32) -> bool {
        match self {
            HistoryOutput::All => true,
            HistoryOutput::Replicate0 => replicate == 0,
            HistoryOutput::None => false,
        }
    }
}

/// `[numerics]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NumericsSpec {
    /// Quarter-car sub-steps per profile interval (1 is exact for a piecewise-linear road).
    pub vehicle_substeps: usize,
    /// Thickness nodes of the influence tables.
    pub table_thickness_nodes: usize,
    /// Modulus nodes (log-spaced) of the influence tables.
    pub table_modulus_nodes: usize,
    /// Largest relative tyre-force drift under which an increment reuses the forces, peak
    /// offsets and convolution sums of the last refresh (0: everything recomputed every
    /// increment; docs/model.md §2 "Loads refreshed on a schedule").
    pub refresh_tolerance: f64,
}

impl Default for NumericsSpec {
    fn default() -> Self {
        NumericsSpec { vehicle_substeps: 1, table_thickness_nodes: 9, table_modulus_nodes: 13, refresh_tolerance: 0.0 }
    }
}

fn d_asphalt_poisson() -> f64 {
    0.4
}
fn d_pen() -> f64 {
    50.0
}
fn d_vb() -> f64 {
    12.0
}
fn d_vv() -> f64 {
    4.0
}
fn d_true() -> bool {
    true
}
fn d_lambda() -> f64 {
    1.65e-3
}
fn d_passes_per_year() -> f64 {
    75_000.0
}

// ---------------------------------------------------------------------------------------------
// The validated plan
// ---------------------------------------------------------------------------------------------

/// Where the initial surface of random-profile cases comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum SurfaceSource {
    /// Eq 3, scaled so the section's IRI is exactly this (mm/m).
    Random {
        /// Target IRI (mm/m).
        iri_mm_per_m: f64,
    },
    /// A measured road (already trimmed to lead-in + section + lead-out, m).
    Measured {
        /// Elevations at `section.dx_m`.
        road_m: Vec<f64>,
        /// The file it came from.
        path: PathBuf,
    },
}

/// A measured asphalt thickness (`thickness.thickness_file`), averaged over the section's
/// sub-sections and quantised to `thickness.levels` levels.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredThickness {
    /// Sub-section means and their levels (m).
    pub levels: crate::profile::Levels,
    /// Thinnest and thickest level (m), for the influence tables' thickness range.
    pub range_m: (f64, f64),
    /// The file it came from.
    pub path: PathBuf,
}

/// A validated, immutable study: what the planner expands and the runner executes.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyPlan {
    /// Study name.
    pub name: String,
    /// Study seed.
    pub seed: u64,
    /// Replicates per (law, fleet).
    pub replicates: u32,
    /// Subgrade laws, in study order.
    pub laws: Vec<SubgradeRutLaw>,
    /// Fleets (name, vehicles), in study order.
    pub fleets: Vec<(String, Fleet)>,
    /// Cases, in study order.
    pub cases: Vec<CaseDef>,
    /// The instance configuration shared by every realization (law, fleet, loads and feedback
    /// are set per realization).
    pub base: InstanceConfig,
    /// Thickness CoV and levels.
    pub thickness: ThicknessSpec,
    /// Initial surface source.
    pub surface: SurfaceSource,
    /// The measured thickness that replaces random fields, if `thickness.thickness_file` is set.
    pub measured_thickness: Option<MeasuredThickness>,
    /// Numerical settings.
    pub numerics: NumericsSpec,
    /// Default output directory.
    pub output_dir: PathBuf,
    /// Which realizations write their histories (`output.histories`).
    pub histories: HistoryOutput,
    /// How far each realization runs (`output.curves`).
    pub curves: CurveOutput,
    /// With [`CurveOutput::ToOutputs`], the pass count every realization's history must reach
    /// besides its lives (a sensitivity study's largest `at_passes`; 0 for a run study).
    pub needs_passes: f64,
    /// FNV-1a hash of the study file's bytes (recorded in manifests).
    pub file_hash: u64,
    /// The study file it came from.
    pub source: PathBuf,
    /// Observed values to compare the outputs with (`[[targets]]`).
    pub targets: Vec<TargetSpec>,
}

/// Largest number of realizations a study may expand to: a guard against a typo such as an extra
/// zero, sized so that one process can still aggregate it. The aggregation keeps every
/// realization's scalars (lives, PLRF, SE: exact percentiles) and peaks at ≈ 0.8 KB per
/// realization (measured at 10⁵, benches/README.md), so 10⁷ realizations need ≈ 8 GB in `run`'s
/// or `merge`'s final step; the per-realization tables are streamed and cost no memory.
pub const MAX_REALIZATIONS: u64 = 10_000_000;

/// FNV-1a 64-bit hash of bytes.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Collects every validation problem of a study file.
struct Problems {
    src: String,
    errs: Vec<Error>,
}

impl Problems {
    fn bad(&mut self, field: &str, problem: String, fix: Option<&str>) {
        self.errs.push(Error::input(&self.src, field, problem, fix));
    }
    fn absorb(&mut self, e: Error) {
        match e {
            Error::Inputs(v) => self.errs.extend(v),
            other => self.errs.push(other),
        }
    }
    fn into_result(mut self) -> Result<()> {
        match self.errs.len() {
            0 => Ok(()),
            1 => Err(self.errs.pop().expect("one error")),
            _ => Err(Error::Inputs(self.errs)),
        }
    }
}

/// Whether `field` (a semantic finding's path) is `bad`, inside it, or one of its parents.
fn related(field: &str, bad: &str) -> bool {
    let inside =
        |a: &str, b: &str| a == b || (a.starts_with(b) && matches!(a.as_bytes().get(b.len()), Some(b'.' | b'[')));
    inside(field, bad) || inside(bad, field)
}

fn into_result(mut errs: Vec<Error>) -> Result<()> {
    match errs.len() {
        0 => Ok(()),
        1 => Err(errs.pop().expect("one error")),
        _ => Err(Error::Inputs(errs)),
    }
}

fn flatten(e: Error, out: &mut Vec<Error>) {
    match e {
        Error::Inputs(v) => v.into_iter().for_each(|e| flatten(e, out)),
        other => out.push(other),
    }
}

/// Reads, parses and validates a study file (TOML, or JSON when the name ends in `.json`),
/// reporting every structural and semantic problem at once (see the module doc).
pub fn load(path: &Path) -> Result<StudyPlan> {
    from_bytes(&read_study_file(path)?, path)
}

/// [`from_text`] of a study file's bytes, which must be UTF-8 (for callers that keep the bytes,
/// e.g. to copy the very file that was run).
pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<StudyPlan> {
    let text = std::str::from_utf8(bytes).map_err(|_| {
        Error::input(path.display().to_string(), "(file)", "is not UTF-8 text", Some("save the study file as UTF-8"))
    })?;
    from_text(text, path)
}

/// The bytes of a study file; a missing one is an input error that says where studies are.
pub fn read_study_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            Error::input(
                path.display().to_string(),
                "(file)",
                "no such study file",
                Some("check the path (relative to the current directory); the shipped studies are in studies/, e.g. studies/minor_road.toml"),
            )
        } else {
            Error::io(path, e)
        }
    })
}

/// Parses and validates study-file text, reporting every problem at once. `path` names the
/// source in errors, selects JSON for `.json`, and is the base of relative file paths in it.
pub fn from_text(text: &str, path: &Path) -> Result<StudyPlan> {
    let mut plan = plan_of(parse_structure(text, path), path)?;
    plan.file_hash = fnv1a64(text.as_bytes());
    Ok(plan)
}

/// Validates a study tree (as [`parse_tree`] returns it, possibly edited — the sensitivity
/// layer sets factor values in it) like [`from_text`] validates text: every structural and
/// semantic problem at once. The plan's `file_hash` is `file_hash`.
pub fn from_tree(root: Tree, path: &Path, file_hash: u64) -> Result<StudyPlan> {
    let mut plan = plan_of(structure_of(root, path), path)?;
    plan.file_hash = file_hash;
    Ok(plan)
}

fn plan_of(parsed: Parsed, path: &Path) -> Result<StudyPlan> {
    let mut errs = parsed.errs;
    let mut plan = None;
    if let Some(file) = &parsed.file {
        match validate_with(file, path, Some(&parsed.present)) {
            Ok(p) => plan = Some(p),
            Err(e) => {
                let mut semantic = Vec::new();
                flatten(e, &mut semantic);
                errs.extend(semantic.into_iter().filter(|e| match e {
                    Error::Input { field, .. } => !parsed.bad.iter().any(|b| related(field, b)),
                    _ => true,
                }));
            }
        }
    }
    into_result(errs)?;
    plan.ok_or_else(|| Error::input(path.display().to_string(), "(document)", "could not be validated", None))
}

/// Parses study-file text into the typed file, reporting every structural problem (syntax,
/// unknown fields, wrong types, missing required fields) at once; `path` names the source in
/// errors and picks JSON for `.json`. Semantic checks are [`validate`]'s.
pub fn parse(text: &str, path: &Path) -> Result<StudyFile> {
    let parsed = parse_structure(text, path);
    into_result(parsed.errs)?;
    parsed.file.ok_or_else(|| Error::input(path.display().to_string(), "(document)", "could not be parsed", None))
}

/// Header of a measured thickness file (`thickness.thickness_file`).
pub const THICKNESS_CSV_HEADER: &str = "distance_m,thickness_m";

/// Parses a measured asphalt-thickness CSV: header `distance_m,thickness_m`, then one
/// `distance,thickness` pair per line in metres, distances strictly increasing and equally
/// spaced (within 1e-6·dx plus half a unit of the last printed decimal, as profile CSVs),
/// thickness finite, > 0 and ≤ 2 m (a larger value is taken for millimetres). Blank lines are
/// ignored. Returns (spacing m, thickness m); errors name `source`, the line and the fix.
pub fn parse_thickness_csv(text: &str, source: &str) -> Result<(f64, Vec<f64>)> {
    crate::profile::io::parse_spaced_csv(
        text,
        source,
        &crate::profile::io::SpacedCsv {
            header: THICKNESS_CSV_HEADER,
            header_fix: "the first line must be exactly `distance_m,thickness_m`, both in metres",
            non_finite_fix: "remove or interpolate invalid samples",
            spacing_fix: "resample the thickness to a constant spacing equal to section.dx_m",
        },
        |t| {
            if t > 0.0 && t <= 2.0 {
                Ok(())
            } else if t > 2.0 {
                Err((format!("must be in (0, 2] m, got {t}"), "thickness is in metres: 125 mm is 0.125"))
            } else {
                Err((format!("must be in (0, 2] m, got {t}"), "every sample needs a positive asphalt thickness"))
            }
        },
    )
}

/// Validates a parsed study file, reporting every problem at once.
pub fn validate(f: &StudyFile, path: &Path) -> Result<StudyPlan> {
    validate_with(f, path, None)
}

#[cfg(test)]
mod tests {
    use super::*;
    use toml::Value as V;

    /// `output.curves` unset: a plain study ends its realizations once their outputs are known,
    /// a study with `[[targets]]` (whose quantities may be horizon values) runs to the horizon;
    /// set, it is what the file says.
    #[test]
    fn curves_default_to_outputs_but_a_study_with_targets_runs_to_the_horizon() {
        let smoke = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/studies/smoke.toml")).unwrap();
        let target = "\n[[targets]]\nname = \"t\"\nquantity = \"failure_passes\"\ncase = \"3\"\nl2 = 3.5\nobserved = 1.0e5\ndiscrepancy_sd = 1.0e4\n";
        let set = smoke.replace("[output]\n", "[output]\ncurves = \"to-outputs\"\n");
        let curves = |text: &str| from_text(text, Path::new("s.toml")).unwrap().curves;
        assert_eq!(curves(&smoke), CurveOutput::ToOutputs);
        assert_eq!(curves(&format!("{smoke}{target}")), CurveOutput::ToHorizon);
        assert_eq!(curves(&format!("{set}{target}")), CurveOutput::ToOutputs);
    }

    /// A value of every field (`all`) or of the required ones only.
    fn example(ty: &Ty, all: bool) -> V {
        match ty {
            Ty::Num => V::Float(1.5),
            Ty::Int { min, .. } => V::Integer((*min).max(1)),
            Ty::Bool => V::Boolean(true),
            Ty::Str => V::String("x".into()),
            Ty::Enum(o) => V::String(o[0].into()),
            Ty::Table(fields) => V::Table(example_table(fields, all)),
            Ty::Tagged { tag, variants } => {
                let mut t = example_table(variants[0].1, all);
                t.insert((*tag).into(), V::String(variants[0].0.into()));
                V::Table(t)
            }
            Ty::List(e) => V::Array(if all { vec![example(e, all)] } else { vec![] }),
            Ty::Tables(fields) => V::Array(if all { vec![V::Table(example_table(fields, all))] } else { vec![] }),
        }
    }

    fn example_table(fields: &[Field], all: bool) -> Tree {
        fields
            .iter()
            .filter(|f| all || f.required.is_some())
            .map(|f| (f.name.to_owned(), example(&f.ty, all)))
            .collect()
    }

    /// Every (path, required) of the full example, descending into the first array element.
    fn locations(fields: &[Field], prefix: Vec<String>, out: &mut Vec<(Vec<String>, bool)>) {
        for f in fields {
            let mut p = prefix.clone();
            p.push(f.name.to_owned());
            out.push((p.clone(), f.required.is_some()));
            match f.ty {
                Ty::Table(sub) => locations(sub, p, out),
                Ty::Tagged { variants, .. } => locations(variants[0].1, p, out),
                Ty::Tables(sub) => {
                    p.push("0".into());
                    locations(sub, p, out);
                }
                _ => {}
            }
        }
    }

    fn remove(t: &mut Tree, path: &[String]) {
        if path.len() == 1 {
            t.remove(&path[0]);
            return;
        }
        match t.get_mut(&path[0]) {
            Some(V::Table(sub)) => remove(sub, &path[1..]),
            Some(V::Array(items)) => match &mut items[path[1].parse::<usize>().unwrap()] {
                V::Table(sub) => remove(sub, &path[2..]),
                _ => unreachable!(),
            },
            _ => unreachable!(),
        }
    }

    fn set(t: &mut Tree, path: &[String], v: V) {
        if path.len() == 1 {
            t.insert(path[0].clone(), v);
            return;
        }
        match t.get_mut(&path[0]) {
            Some(V::Table(sub)) => set(sub, &path[1..], v),
            Some(V::Array(items)) => match &mut items[path[1].parse::<usize>().unwrap()] {
                V::Table(sub) => set(sub, &path[2..], v),
                _ => unreachable!(),
            },
            _ => unreachable!(),
        }
    }

    fn walk(tree: &mut Tree) -> Vec<Error> {
        let mut s = Structure { src: "t.toml", errs: Vec::new(), bad: Vec::new(), present: Default::default() };
        s.table("", tree, SCHEMA, None);
        s.errs
    }

    #[test]
    fn schema_and_serde_types_agree_on_every_field() {
        let full = example_table(SCHEMA, true);
        let file = StudyFile::deserialize(V::Table(full.clone()))
            .expect("every schema field is a serde field of the right type");
        StudyFile::deserialize(V::Table(example_table(SCHEMA, false))).expect("the optional fields are optional");
        let mut locs = Vec::new();
        locations(SCHEMA, Vec::new(), &mut locs);
        assert!(locs.len() > 80, "{}", locs.len());
        for (path, required) in &locs {
            let mut t = full.clone();
            remove(&mut t, path);
            let ok = StudyFile::deserialize(V::Table(t)).is_ok();
            assert_eq!(ok, !required, "{}: schema says required = {required}, serde disagrees", path.join("."));
        }
        // Every variant of the tyre deserializes with its own fields.
        if let Ty::Tagged { tag, variants } = TYRE {
            for (name, fields) in variants {
                let mut t = example_table(fields, true);
                t.insert(tag.into(), V::String((*name).into()));
                crate::vehicle::Tyre::deserialize(V::Table(t)).unwrap_or_else(|e| panic!("{name}: {e}"));
            }
        }
        // Every value of every enum field deserializes (the first one is in `full` already).
        for (path, _) in &locs {
            let mut fields = SCHEMA;
            let mut ty = None;
            for seg in path.iter().filter(|s| s.parse::<usize>().is_err()) {
                let f = fields.iter().find(|f| f.name == seg.as_str()).unwrap();
                ty = Some(f.ty);
                match f.ty {
                    Ty::Table(sub) | Ty::Tables(sub) => fields = sub,
                    Ty::Tagged { variants, .. } => fields = variants[0].1,
                    _ => {}
                }
            }
            if let Some(Ty::Enum(options)) = ty {
                for o in options {
                    let mut t = full.clone();
                    set(&mut t, path, V::String((*o).into()));
                    assert!(
                        StudyFile::deserialize(V::Table(t)).is_ok(),
                        "{} = {o:?} does not deserialize",
                        path.join(".")
                    );
                }
            }
        }
        // Every field serde writes is in the schema (the walk would call it unknown).
        let V::Table(mut back) = V::try_from(&file).unwrap() else { panic!("not a table") };
        assert_eq!(walk(&mut back).len(), 0);
        assert_eq!(back, full);
    }

    const GOOD: &str = r#"
[study]
name = "t"
seed = 7
replicates = 2
[pavement.asphalt]
thickness_mm = 125
[climate]
air_max_c = 18
air_min_c = 4
[traffic]
horizon_passes = 1e5
increment_months = 1
[[subgrade_laws]]
l2 = 3.5
l1_mm = 4.63e6
[[fleets]]
name = "minor-road"
preset = "minor-road"
[cases]
run = ["0", "1", "2", "3"]
"#;

    fn problems(text: &str, name: &str) -> Vec<(String, String, Option<String>)> {
        let mut all = Vec::new();
        match from_text(text, Path::new(name)) {
            Ok(_) => {}
            Err(e) => flatten(e, &mut all),
        }
        all.into_iter()
            .map(|e| match e {
                Error::Input { source_name, field, problem, fix } => {
                    assert_eq!(source_name, name);
                    (field, problem, fix)
                }
                other => panic!("not an input error: {other}"),
            })
            .collect()
    }

    #[test]
    fn issue12_readings_parse_validate_and_resolve() {
        let text = GOOD
            .replace("air_min_c = 4", "air_min_c = 4\nincrement_temperature = \"averaged\"")
            .replace("increment_months = 1", "increment_months = 3")
            .replace("[[fleets]]", "[damage]\nmodulus_stepping = \"when-reached\"\n[thickness]\nsection_mean = \"nominal\"\ncov_basis = \"section\"\n[[fleets]]")
            .replace("preset = \"minor-road\"", "preset = \"minor-road\"\nspeeds_per_band = 3\nsuspension_damping_ratio = 0.1");
        let plan = from_text(&text, Path::new("t.toml")).unwrap();
        assert_eq!(plan.base.damage.degradation.stepping, ModulusStepping::WhenReached);
        assert_eq!(plan.base.climate.increment_temperature, crate::climate::IncrementTemperature::Averaged);
        assert_eq!(plan.thickness.section_mean, crate::profile::SectionMean::Nominal);
        assert_eq!(plan.thickness.cov_basis, crate::profile::CovBasis::Section);
        let fleet = &plan.fleets[0].1;
        assert_eq!(fleet.vehicles.len(), 12);
        for v in &fleet.vehicles {
            let q = &v.suspension;
            assert!(q.suspension_damping_ratio.is_none(), "resolved into c_s");
            let expect = 0.2 * (q.suspension_stiffness_n_per_m * q.sprung_mass_kg).sqrt();
            assert!((q.suspension_damping_ns_per_m - expect).abs() < 1e-9 * expect);
        }
        // Defaults are today's readings.
        let plan = from_text(GOOD, Path::new("t.toml")).unwrap();
        assert_eq!(plan.base.damage.degradation.stepping, ModulusStepping::Nearest);
        assert_eq!(plan.base.fleet, Fleet::minor_road());
        // Explicit vehicles: exactly one of the two damping fields.
        let veh = |susp: &str| {
            GOOD.replace(
                "preset = \"minor-road\"",
                &format!(
                    "[[fleets.vehicles]]\nname = \"a\"\nspeed_m_per_s = 20\nshare = 1\ntyre = {{ kind = \"dual\", radius_m = 0.108, spacing_m = 0.35 }}\nsuspension = {{ sprung_mass_kg = 4500, unsprung_mass_kg = 500, suspension_stiffness_n_per_m = 1.6e6, tyre_stiffness_n_per_m = 3.5e6{susp} }}"
                ),
            )
        };
        let ok = from_text(&veh(", suspension_damping_ratio = 0.25, tyre_damping_ns_per_m = 2e3"), Path::new("t.toml"))
            .unwrap();
        let q = ok.fleets[0].1.vehicles[0].suspension;
        assert!((q.suspension_damping_ns_per_m - 0.5 * (1.6e6f64 * 4500.0).sqrt()).abs() < 1e-6);
        assert_eq!(q.tyre_damping_ns_per_m, 2e3);
        for (susp, word) in
            [(", suspension_damping_ratio = 0.2, suspension_damping_ns_per_m = 1e4", "not both"), ("", "missing")]
        {
            let p = problems(&veh(susp), "t.toml");
            assert!(
                p.iter().any(|(f, m, _)| f.ends_with("suspension.suspension_damping_ns_per_m") && m.contains(word)),
                "{p:?}"
            );
        }
        let p = problems(
            &veh(", suspension_damping_ns_per_m = 1e4")
                .replace("name = \"minor-road\"", "name = \"minor-road\"\nspeeds_per_band = 2"),
            "t.toml",
        );
        assert!(
            p.iter().any(|(f, m, _)| f == "fleets[0].speeds_per_band" && m.contains("speed_range_m_per_s")),
            "{p:?}"
        );
    }

    #[test]
    fn the_good_file_is_valid_in_toml_and_json() {
        assert_eq!(problems(GOOD, "t.toml"), vec![]);
        let tree: Tree = toml::from_str(GOOD).unwrap();
        let json = serde_json::to_string(&tree).unwrap();
        assert_eq!(problems(&json, "t.json"), vec![]);
        assert_eq!(
            from_text(&json, Path::new("t.json")).unwrap().base,
            from_text(GOOD, Path::new("t.toml")).unwrap().base
        );
    }

    #[test]
    fn structural_and_semantic_problems_are_reported_together_with_paths_and_fixes() {
        let text = GOOD
            .replace("thickness_mm = 125", "thickness_m = 125\npoisson = \"0.4\"")
            .replace("replicates = 2", "replicates = 2.0")
            .replace("air_min_c = 4", "air_min_c = 4\nwarmest_month = 13")
            .replace("[[fleets]]", "[[fleets]]\nspeed = 3")
            .replace("increment_months = 1", "increment_months = 1\nincrements = 5")
            .replace("horizon_passes = 1e5", "");
        let got = problems(&text, "bad.toml");
        let fields: Vec<&str> = got.iter().map(|p| p.0.as_str()).collect();
        for want in [
            "pavement.asphalt.thickness_m",
            "pavement.asphalt.poisson",
            "pavement.asphalt.thickness_mm",
            "study.replicates",
            "climate.warmest_month",
            "fleets[0].speed",
            "traffic.increment_months",
            "traffic.horizon_passes",
        ] {
            assert!(fields.contains(&want), "{want} not in {fields:?}");
        }
        let find = |f: &str| got.iter().find(|p| p.0 == f).unwrap();
        assert_eq!(find("pavement.asphalt.thickness_m").2.as_deref(), Some("did you mean `thickness_mm`?"));
        assert!(find("pavement.asphalt.poisson").2.as_deref().unwrap().contains("without quotes"));
        assert!(find("study.replicates").2.as_deref().unwrap().contains("2"));
        assert!(find("traffic.horizon_passes").1.contains("missing"));
        // The placeholder of the missing thickness produces no spurious semantic finding, and no
        // path is reported twice.
        let mut sorted = fields.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), fields.len(), "{fields:?}");
    }

    #[test]
    fn misplaced_fields_and_tables_get_hints() {
        let text = GOOD
            .replace("[climate]", "[climate]\ncbr_percent = 4")
            .replace("[[fleets]]", "[fleetz]\nname = \"a\"\n[[fleets]]");
        let got = problems(&text, "t.toml");
        let cbr = got.iter().find(|p| p.0 == "climate.cbr_percent").unwrap();
        assert!(cbr.2.as_deref().unwrap().contains("[pavement.subgrade]"), "{cbr:?}");
        let fz = got.iter().find(|p| p.0 == "fleetz").unwrap();
        assert_eq!(fz.2.as_deref(), Some("did you mean `fleets`?"));
        let single = GOOD.replace("[[subgrade_laws]]", "[subgrade_laws]");
        let got = problems(&single, "t.toml");
        assert!(
            got.iter().any(|p| p.0 == "subgrade_laws" && p.2.as_deref().unwrap().contains("[[subgrade_laws]]")),
            "{got:?}"
        );
        let enum_typo = GOOD.replace("[cases]", "[damage]\ncycle_counting = \"Peak\"\n[cases]");
        let got = problems(&enum_typo, "t.toml");
        assert_eq!(
            got,
            vec![(
                "damage.cycle_counting".into(),
                "unknown value \"Peak\"".into(),
                Some("did you mean \"peak\"?".into())
            )]
        );
    }

    #[test]
    fn units_and_combinations_are_checked() {
        let metres = GOOD.replace("thickness_mm = 125", "thickness_mm = 0.125");
        let got = problems(&metres, "t.toml");
        assert_eq!(got.len(), 1);
        assert!(got[0].2.as_deref().unwrap().contains("125 mm"), "{got:?}");
        let percent = GOOD.replace("[cases]", "[thickness]\ncov = 6.7\n[cases]");
        assert!(problems(&percent, "t.toml")[0].2.as_deref().unwrap().contains("0.067"));
        let criteria = GOOD.replace("[cases]", "[criteria]\nbaseline_case = \"O\"\n[cases]");
        assert_eq!(problems(&criteria, "t.toml")[0].0, "criteria.baseline_case");
        let deterministic = GOOD.replace("run = [\"0\", \"1\", \"2\", \"3\"]", "run = [\"0\"]");
        assert_eq!(problems(&deterministic, "t.toml")[0].0, "study.replicates");
        let snap = GOOD.replace("[cases]", "[output]\nsnapshot_passes = [5e5]\n[cases]");
        assert_eq!(problems(&snap, "t.toml")[0].0, "output.snapshot_passes[0]");
        let channel = GOOD.replace("[cases]", "[surface]\nprofile_channel = 1\n[cases]");
        assert_eq!(problems(&channel, "t.toml")[0].0, "surface.profile_channel");
        let kmh = GOOD.replace(
            "preset = \"minor-road\"",
            "[[fleets.vehicles]]\nname = \"a\"\nspeed_m_per_s = 80\nshare = 1\nsuspension = { sprung_mass_kg = 4.5, unsprung_mass_kg = 500, suspension_stiffness_n_per_m = 1.6e6, suspension_damping_ns_per_m = 15e3, tyre_stiffness_n_per_m = 3.5e6 }\ntyre = { kind = \"dual\", radius_m = 108, spacing_m = 350 }",
        );
        let got: Vec<String> = problems(&kmh, "t.toml").into_iter().map(|p| p.0).collect();
        assert_eq!(
            got,
            vec![
                "fleets[0].vehicles[0].speed_m_per_s",
                "fleets[0].vehicles[0].suspension.sprung_mass_kg",
                "fleets[0].vehicles[0].tyre.radius_m"
            ]
        );
    }

    #[test]
    fn modulus_averaging_length_is_checked_and_its_fix_is_accepted() {
        let with = |v: &str| GOOD.replace("[cases]", &format!("[damage]\nmodulus_averaging_m = {v}\n[cases]"));
        assert!(problems(&with("1.5"), "t.toml").is_empty());
        assert!(problems(&with("0.5"), "t.toml").is_empty(), "the sub-section itself");
        for (bad, says) in [("0.3", "between section.subsection_m"), ("1.55", "whole number of point spacings")] {
            let got = problems(&with(bad), "t.toml");
            assert_eq!(got.len(), 1, "{got:?}");
            assert_eq!(got[0].0, "damage.modulus_averaging_m");
            assert!(got[0].1.contains(says), "{got:?}");
            let fix = got[0].2.as_deref().expect("a fix");
            assert!(fix.ends_with("e.g. 1.5"), "{fix}");
        }
        let plan = from_text(&with("2.5"), Path::new("t.toml")).expect("valid");
        assert_eq!(plan.base.damage.degradation.averaging_m, Some(2.5));
        assert_eq!(from_text(GOOD, Path::new("t.toml")).unwrap().base.damage.degradation.averaging_m, None);
    }

    #[test]
    fn range_messages_carry_a_fix_and_the_real_range() {
        let one = |from: &str, to: &str, field: &str| {
            assert!(GOOD.contains(from), "{from:?} not in GOOD");
            let got = problems(&GOOD.replacen(from, to, 1), "t.toml");
            got.into_iter().find(|p| p.0 == field).unwrap_or_else(|| panic!("no problem at {field}"))
        };
        // Range errors name the fix.
        let (_, problem, fix) = one("thickness_mm = 125", "thickness_mm = -125", "pavement.asphalt.thickness_mm");
        assert_eq!(problem, "must be in (0, 1000] mm, got -125");
        assert!(fix.as_deref().is_some_and(|f| f.contains("125 mm")), "{fix:?}");
        // An integer field states the range it really accepts, once: 0 replicates and 10¹² are
        // refused by the same rule, and the message gives the realization cap.
        for bad in ["0", "1000000000000"] {
            let (_, problem, fix) = one("replicates = 2", &format!("replicates = {bad}"), "study.replicates");
            assert_eq!(problem, format!("must be a whole number in 1 … 10000000, got {bad}"));
            assert!(fix.as_deref().is_some_and(|f| f.contains("10000000 realizations")), "{fix:?}");
        }
        let (_, problem, _) = one("air_min_c = 4", "air_min_c = 4\nwarmest_month = 0", "climate.warmest_month");
        assert_eq!(problem, "must be a whole number in 1 … 12, got 0");
        // The realization cap: the message says how to get past it.
        let (_, problem, fix) = one("replicates = 2", "replicates = 4000000", "study.replicates");
        assert!(problem.contains("16000000 realizations") && problem.contains("10000000"), "{problem}");
        assert!(fix.as_deref().is_some_and(|f| f.contains("fewer replicates") && f.contains("--shard")), "{fix:?}");
        // A section too short for the IRI is refused here, with the length it needs at this dx.
        let (_, problem, fix) =
            one("[pavement.asphalt]", "[section]\nlength_m = 5\n[pavement.asphalt]", "section.length_m");
        assert!(problem.starts_with("must be ≥ 11.3 m (the section IRI needs 11 m of initialisation"), "{problem}");
        assert!(problem.ends_with("got 5"), "{problem}");
        assert!(fix.is_some());
        assert!(problems(
            &GOOD.replacen("[pavement.asphalt]", "[section]\nlength_m = 11.3\n[pavement.asphalt]", 1),
            "t.toml"
        )
        .is_empty());
        // Every semantic problem of a file with many bad values has a fix.
        let text = GOOD
            .replacen("thickness_mm = 125", "thickness_mm = -1", 1)
            .replacen("l2 = 3.5", "l2 = -1", 1)
            .replacen("air_min_c = 4", "air_min_c = 99", 1)
            .replacen("horizon_passes = 1e5", "horizon_passes = -1", 1);
        let got = problems(&text, "t.toml");
        assert!(got.len() >= 4, "{got:?}");
        for (field, problem, fix) in got {
            assert!(fix.is_some(), "{field}: {problem} has no fix");
        }
    }

    #[test]
    fn syntax_errors_name_the_line() {
        let got = problems("[study]\nname = \"t\"\nseed = = 3\n", "t.toml");
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].0, "line 3");
        let got = problems("{\"study\": [1, }", "t.json");
        assert!(got[0].0.starts_with("line 1 column"), "{got:?}");
        let got = problems("[1, 2]", "t.json");
        assert_eq!(got[0].0, "(document)");
    }

    #[test]
    fn thickness_csv_is_parsed_and_checked() {
        let ok = "distance_m,thickness_m\n0.0,0.120\n0.1,0.130\n\n0.2,0.125\n";
        let (dx, t) = parse_thickness_csv(ok, "h.csv").unwrap();
        assert!((dx - 0.1).abs() < 1e-12);
        assert_eq!(t, vec![0.120, 0.130, 0.125]);
        for (bad, field) in [
            ("distance_m,elevation_m\n0,0.1\n0.1,0.1\n", "header (line 1)"),
            ("", "header"),
            ("distance_m,thickness_m\n0,0.1\n0.1,NaN\n", "thickness_m (line 3)"),
            ("distance_m,thickness_m\n0,0.1\n0.1,125\n", "thickness_m (line 3)"),
            ("distance_m,thickness_m\n0,0.1\n0.1,-0.1\n", "thickness_m (line 3)"),
            ("distance_m,thickness_m\n0,0.1\n0.1,0.1\n0.35,0.1\n", "distance_m (line 4)"),
            ("distance_m,thickness_m\n0,0.1\n", "data"),
            ("distance_m,thickness_m\n0,0.1,3\n", "line 2"),
        ] {
            match parse_thickness_csv(bad, "h.csv") {
                Err(Error::Input { source_name, field: f, .. }) => {
                    assert_eq!(source_name, "h.csv");
                    assert_eq!(f, field, "{bad:?}");
                }
                other => panic!("{bad:?}: {other:?}"),
            }
        }
    }

    #[test]
    fn measured_thickness_is_quantised_and_shared_by_every_replicate() {
        let dir = tempfile::tempdir().unwrap();
        let mut csv = String::from("distance_m,thickness_m\n");
        for i in 0..400 {
            // 0.10 m for the first 10 m, 0.15 m after: two levels.
            csv.push_str(&format!("{:.1},{}\n", i as f64 * 0.1, if i < 100 { 0.10 } else { 0.15 }));
        }
        std::fs::write(dir.path().join("h.csv"), &csv).unwrap();
        let text = GOOD.replace(
            "[cases]",
            "[section]\nlength_m = 30\n[thickness]\nthickness_file = \"h.csv\"\nlevels = 2\n[cases]",
        );
        let study = dir.path().join("s.toml");
        let plan = from_text(&text, &study).unwrap();
        let m = plan.measured_thickness.as_ref().unwrap();
        assert_eq!(m.levels.values, vec![0.10, 0.15]);
        assert_eq!(m.levels.index.len(), 60);
        assert!(m.levels.index[..20].iter().all(|&l| l == 0) && m.levels.index[20..].iter().all(|&l| l == 1));
        let a = crate::study::plan::replicate_inputs(&plan, 1, 2).unwrap();
        let b = crate::study::plan::replicate_inputs(&plan, 3, 4).unwrap();
        assert_eq!(a.thickness, b.thickness);
        assert_eq!(a.thickness, m.levels);
        // Too short for the section, wrong spacing, cov alongside: all reported.
        let short = text.replace("length_m = 30", "length_m = 50");
        assert_eq!(problems(&short, study.to_str().unwrap())[0].0, "thickness.thickness_file");
        let cov = text.replace("levels = 2", "levels = 2\ncov = 0.05");
        assert_eq!(problems(&cov, study.to_str().unwrap())[0].0, "thickness.cov");
        let spacing = text.replace("length_m = 30", "length_m = 30\ndx_m = 0.2\nsubsection_m = 0.6");
        let got = problems(&spacing, study.to_str().unwrap());
        assert!(got.iter().any(|p| p.0 == "thickness.thickness_file" && p.1.contains("spacing")), "{got:?}");
        let missing = text.replace("h.csv", "nope.csv");
        assert_eq!(problems(&missing, study.to_str().unwrap())[0].0, "thickness.thickness_file");
    }
}
