//! Study files: the TOML (or JSON) document a user writes, and its validation into an immutable
//! [`StudyPlan`] that nothing downstream re-validates (the ripgrep `LowArgs → HiArgs` pattern).
//!
//! Every table and field is listed, with unit, default and the default's source, in the README's
//! study-file reference; the defaults live here, next to the types.
//!
//! ## Validation: every problem at once
//!
//! A study file is checked in two passes, and the problems of both are reported together, each as
//! `FILE: field `PATH`: problem (fix: …)`, so one edit–run cycle fixes them all:
//!
//! 1. **Structure** — the text is parsed into a generic tree (`toml::Value`; JSON is converted to
//!    the same tree) and walked against the schema (the private `SCHEMA` table below): unknown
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
use crate::vehicle::{Fleet, LoadMode, Vehicle};
use crate::{Error, Result};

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
    /// (E/E0)_c of Eq 16. Paper: 0.2.
    pub modulus_residual_ratio: f64,
    /// Modulus levels from 1 down to (E/E0)_c. Paper: 9.
    pub modulus_levels: usize,
    /// When a sub-section takes a modulus level: "nearest", "when-reached" or "continuous"
    /// ([`ModulusStepping`]; the paper does not say).
    pub modulus_stepping: ModulusStepping,
    /// "elastic-viscous-analogy" (default) or "deviator-integral".
    pub viscous_method: ViscousMethod,
}

impl Default for DamageSpec {
    fn default() -> Self {
        DamageSpec {
            fatigue_constant: FATIGUE_CONSTANT_LR1132,
            cycle_counting: CycleCounting::Peak,
            modulus_feedback: true,
            modulus_residual_ratio: 0.2,
            modulus_levels: 9,
            modulus_stepping: ModulusStepping::Nearest,
            viscous_method: ViscousMethod::RigidBaseAnalogy,
        }
    }
}

/// `[[fleets]]`: a preset or an explicit list of vehicles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FleetSpec {
    /// Fleet name (keys, tables).
    pub name: String,
    /// "minor-road" or "simplified-case" (docs/model.md §2).
    #[serde(default)]
    pub preset: Option<String>,
    /// Explicit vehicles (instead of a preset).
    #[serde(default)]
    pub vehicles: Option<Vec<Vehicle>>,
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
        Some(CaseDef { name: name.into(), profile, thickness, loads, modulus_feedback: None })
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
}

impl Default for NumericsSpec {
    fn default() -> Self {
        NumericsSpec { vehicle_substeps: 1, table_thickness_nodes: 9, table_modulus_nodes: 13 }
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
    /// FNV-1a hash of the study file's bytes (recorded in manifests).
    pub file_hash: u64,
    /// The study file it came from.
    pub source: PathBuf,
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

// ---------------------------------------------------------------------------------------------
// Structure: the schema and the tree walk (pass 1 of the validation)
// ---------------------------------------------------------------------------------------------

/// The generic tree both TOML and JSON study files are checked as.
pub type Tree = toml::map::Map<String, toml::Value>;

/// The type of a field in the study-file schema.
#[derive(Debug, Clone, Copy)]
enum Ty {
    /// A number (integer or float); the unit is in the field name.
    Num,
    /// A whole number in `min ..= max` (the Rust type's range; finer ranges are semantic checks).
    Int { min: i64, max: i64 },
    /// `true` / `false`.
    Bool,
    /// Text (also paths).
    Str,
    /// One of these strings.
    Enum(&'static [&'static str]),
    /// A table with these fields.
    Table(&'static [Field]),
    /// A table whose fields depend on the string field `tag` (serde's internally tagged enum).
    Tagged { tag: &'static str, variants: &'static [(&'static str, &'static [Field])] },
    /// An array of values of one type.
    List(&'static Ty),
    /// An array of tables (`[[name]]`).
    Tables(&'static [Field]),
}

/// Value a required field gets after its problem is reported, so the typed file can still be
/// built and the semantic checks can run (their findings on this path are dropped).
#[derive(Debug, Clone, Copy)]
enum Ph {
    Num(f64),
    Int(i64),
    Str(&'static str),
}

/// One field of a table.
#[derive(Debug, Clone, Copy)]
struct Field {
    name: &'static str,
    ty: Ty,
    /// `Some` for a required field (serde has no default), with its placeholder; tables, arrays
    /// and tagged tables use an empty/auto placeholder and ignore the value.
    required: Option<Ph>,
}

const fn opt(name: &'static str, ty: Ty) -> Field {
    Field { name, ty, required: None }
}
const fn req(name: &'static str, ty: Ty, ph: Ph) -> Field {
    Field { name, ty, required: Some(ph) }
}
const AUTO: Ph = Ph::Int(0);
const USIZE: Ty = Ty::Int { min: 0, max: i64::MAX };
const U64: Ty = Ty::Int { min: 0, max: i64::MAX };
// Integer fields with their real accepted range (the semantic checks in `validate_with` use the
// same bounds), so a value outside it is reported once with the range that is really accepted.
const REPLICATES: Ty = Ty::Int { min: 1, max: MAX_REALIZATIONS as i64 };
const COUNT: Ty = Ty::Int { min: 1, max: u32::MAX as i64 };
const MONTH: Ty = Ty::Int { min: 1, max: 12 };
const LEVELS: Ty = Ty::Int { min: 1, max: 100 };
const SUBSTEPS: Ty = Ty::Int { min: 1, max: 4096 };
const H_NODES: Ty = Ty::Int { min: 4, max: 64 };
const E_NODES: Ty = Ty::Int { min: 4, max: 128 };
const SPEEDS: Ty = Ty::Int { min: 1, max: 10 };

const STUDY: &[Field] = &[
    req("name", Ty::Str, Ph::Str("")),
    req("seed", U64, Ph::Int(0)),
    req("replicates", REPLICATES, Ph::Int(1)),
    opt("description", Ty::Str),
];
const SECTION: &[Field] = &[
    opt("length_m", Ty::Num),
    opt("dx_m", Ty::Num),
    opt("subsection_m", Ty::Num),
    opt("lead_in_m", Ty::Num),
    opt("lead_out_m", Ty::Num),
];
const ASPHALT: &[Field] = &[
    req("thickness_mm", Ty::Num, Ph::Num(125.0)),
    opt("poisson", Ty::Num),
    opt("initial_penetration", Ty::Num),
    opt("binder_volume_percent", Ty::Num),
    opt("air_voids_percent", Ty::Num),
    opt("ageing", Ty::Bool),
    opt("ageing_lambda_c2_per_h", Ty::Num),
];
const GRANULAR: &[Field] = &[opt("thickness_mm", Ty::Num), opt("modulus_mpa", Ty::Num), opt("poisson", Ty::Num)];
const SUBGRADE: &[Field] = &[opt("cbr_percent", Ty::Num), opt("poisson", Ty::Num)];
const PAVEMENT: &[Field] = &[
    req("asphalt", Ty::Table(ASPHALT), AUTO),
    opt("granular", Ty::Table(GRANULAR)),
    opt("subgrade", Ty::Table(SUBGRADE)),
];
const SURFACE: &[Field] =
    &[opt("initial_iri_mm_per_m", Ty::Num), opt("profile_file", Ty::Str), opt("profile_channel", USIZE)];
const THICKNESS: &[Field] = &[
    opt("cov", Ty::Num),
    opt("levels", LEVELS),
    opt("section_mean", Ty::Enum(&["free", "nominal"])),
    opt("cov_basis", Ty::Enum(&["all-wavelengths", "section"])),
    opt("thickness_file", Ty::Str),
];
const CLIMATE: &[Field] = &[
    req("air_max_c", Ty::Num, Ph::Num(18.0)),
    req("air_min_c", Ty::Num, Ph::Num(4.0)),
    opt("warmest_month", MONTH),
    opt("increment_temperature", Ty::Enum(&["per-month", "averaged"])),
];
const TRAFFIC: &[Field] = &[
    opt("passes_per_year", Ty::Num),
    req("horizon_passes", Ty::Num, Ph::Num(1e6)),
    opt("increment_months", COUNT),
    opt("increments", COUNT),
];
const DAMAGE: &[Field] = &[
    opt("fatigue_constant", Ty::Num),
    opt("cycle_counting", Ty::Enum(&["peak", "rainflow"])),
    opt("modulus_feedback", Ty::Bool),
    opt("modulus_residual_ratio", Ty::Num),
    opt("modulus_levels", LEVELS),
    opt("modulus_stepping", Ty::Enum(&["nearest", "when-reached", "continuous"])),
    opt("viscous_method", Ty::Enum(&["elastic-viscous-analogy", "deviator-integral"])),
];
const CRITERIA: &[Field] = &[
    opt("percentile", Ty::Num),
    opt("critical_rut_mm", Ty::Num),
    opt("critical_fatigue", Ty::Num),
    opt("failure_rut_mm", Ty::Num),
    opt("failure_fatigue", Ty::Num),
    opt("baseline_case", Ty::Str),
    opt("reference_case", Ty::Str),
    opt("stop_rut_mm", Ty::Num),
];
const LAW: &[Field] = &[req("l1_mm", Ty::Num, Ph::Num(4.63e6)), req("l2", Ty::Num, Ph::Num(3.5))];
const SUSPENSION: &[Field] = &[
    req("sprung_mass_kg", Ty::Num, Ph::Num(4500.0)),
    req("unsprung_mass_kg", Ty::Num, Ph::Num(500.0)),
    req("suspension_stiffness_n_per_m", Ty::Num, Ph::Num(1.6e6)),
    opt("suspension_damping_ns_per_m", Ty::Num),
    opt("suspension_damping_ratio", Ty::Num),
    req("tyre_stiffness_n_per_m", Ty::Num, Ph::Num(3.5e6)),
    opt("tyre_damping_ns_per_m", Ty::Num),
];
const RADIUS: &[Field] = &[req("radius_m", Ty::Num, Ph::Num(0.108))];
const DUAL: &[Field] = &[req("radius_m", Ty::Num, Ph::Num(0.108)), req("spacing_m", Ty::Num, Ph::Num(0.35))];
/// The tyre kinds (the tags of [`TYRE`]).
const TYRE_KINDS: &[&str] = &["dual", "single", "super-single"];
const TYRE: Ty = Ty::Tagged { tag: "kind", variants: &[("dual", DUAL), ("single", RADIUS), ("super-single", RADIUS)] };
const VEHICLE: &[Field] = &[
    req("name", Ty::Str, Ph::Str("")),
    req("suspension", Ty::Table(SUSPENSION), AUTO),
    req("speed_m_per_s", Ty::Num, Ph::Num(20.0)),
    req("share", Ty::Num, Ph::Num(1.0)),
    req("tyre", TYRE, AUTO),
    opt("speed_range_m_per_s", Ty::List(&Ty::Num)),
];
const FLEET: &[Field] = &[
    req("name", Ty::Str, Ph::Str("")),
    opt("preset", Ty::Enum(&["minor-road", "simplified-case"])),
    opt("vehicles", Ty::Tables(VEHICLE)),
    opt("speeds_per_band", SPEEDS),
    opt("suspension_damping_ratio", Ty::Num),
];
const CASE: &[Field] = &[
    req("name", Ty::Str, Ph::Str("")),
    req("profile", Ty::Enum(&["smooth", "random"]), AUTO),
    req("thickness", Ty::Enum(&["uniform", "random"]), AUTO),
    req("loads", Ty::Enum(&["dynamic", "static"]), AUTO),
    opt("modulus_feedback", Ty::Bool),
];
const CASES: &[Field] = &[req("run", Ty::List(&Ty::Str), AUTO), opt("custom", Ty::Tables(CASE))];
const OUTPUT: &[Field] = &[
    opt("dir", Ty::Str),
    opt("snapshot_passes", Ty::List(&Ty::Num)),
    opt("histories", Ty::Enum(&["all", "replicate-0", "none"])),
];
const NUMERICS: &[Field] =
    &[opt("vehicle_substeps", SUBSTEPS), opt("table_thickness_nodes", H_NODES), opt("table_modulus_nodes", E_NODES)];

/// The whole study file ([`StudyFile`]).
const SCHEMA: &[Field] = &[
    req("study", Ty::Table(STUDY), AUTO),
    opt("section", Ty::Table(SECTION)),
    req("pavement", Ty::Table(PAVEMENT), AUTO),
    opt("surface", Ty::Table(SURFACE)),
    opt("thickness", Ty::Table(THICKNESS)),
    req("climate", Ty::Table(CLIMATE), AUTO),
    req("traffic", Ty::Table(TRAFFIC), AUTO),
    opt("damage", Ty::Table(DAMAGE)),
    opt("criteria", Ty::Table(CRITERIA)),
    req("subgrade_laws", Ty::Tables(LAW), AUTO),
    req("fleets", Ty::Tables(FLEET), AUTO),
    req("cases", Ty::Table(CASES), AUTO),
    opt("output", Ty::Table(OUTPUT)),
    opt("numerics", Ty::Table(NUMERICS)),
];

/// The fix for an integer field outside its range, by field name.
fn int_fix(path: &str) -> String {
    match path.rsplit('.').next().unwrap_or(path) {
        "replicates" => format!(
            "100 replicates give confidence intervals; the whole study (replicates × laws × fleets × cases) may \
             expand to at most {MAX_REALIZATIONS} realizations"
        ),
        "levels" => "the paper uses 6 thickness levels".to_owned(),
        "modulus_levels" => "the paper uses 9 (10 % steps)".to_owned(),
        "warmest_month" => "7 (July) for the UK".to_owned(),
        "increment_months" => "1 (one month per increment) follows the climate month by month".to_owned(),
        "increments" => "e.g. 80, or give increment_months instead".to_owned(),
        "vehicle_substeps" => "the default 1 is exact between contact switches".to_owned(),
        "table_thickness_nodes" => "the default is 9".to_owned(),
        "table_modulus_nodes" => "the default is 13".to_owned(),
        "seed" => "any whole number ≥ 0, e.g. 20240611".to_owned(),
        "speeds_per_band" => "each extra speed adds a full vehicle simulation; 3 resolves a band well".to_owned(),
        _ => "write a whole number in that range".to_owned(),
    }
}

fn join(path: &str, name: &str) -> String {
    if path.is_empty() {
        name.to_owned()
    } else {
        format!("{path}.{name}")
    }
}

/// A placeholder of type `ty` (a required field's own placeholder when given).
fn placeholder(ty: &Ty, ph: Option<Ph>) -> toml::Value {
    use toml::Value as V;
    match (ty, ph) {
        (Ty::Num, Some(Ph::Num(x))) => V::Float(x),
        (Ty::Int { .. }, Some(Ph::Int(i))) => V::Integer(i),
        (Ty::Str, Some(Ph::Str(s))) => V::String(s.to_owned()),
        (Ty::Num, _) => V::Float(0.0),
        (Ty::Int { min, .. }, _) => V::Integer((*min).max(0)),
        (Ty::Bool, _) => V::Boolean(false),
        (Ty::Str, _) => V::String(String::new()),
        (Ty::Enum(options), _) => V::String(options[0].to_owned()),
        (Ty::Table(fields), _) => V::Table(required_placeholders(fields)),
        (Ty::Tagged { tag, variants }, _) => {
            let mut t = required_placeholders(variants[0].1);
            t.insert((*tag).to_owned(), V::String(variants[0].0.to_owned()));
            V::Table(t)
        }
        (Ty::List(_) | Ty::Tables(_), _) => V::Array(Vec::new()),
    }
}

fn required_placeholders(fields: &[Field]) -> Tree {
    fields
        .iter()
        .filter(|f| f.required.is_some())
        .map(|f| (f.name.to_owned(), placeholder(&f.ty, f.required)))
        .collect()
}

fn describe(v: &toml::Value) -> String {
    use toml::Value as V;
    match v {
        V::String(s) => format!("the string {s:?}"),
        V::Integer(i) => format!("the integer {i}"),
        V::Float(x) => format!("the number {x:?}"),
        V::Boolean(b) => format!("{b}"),
        V::Datetime(d) => format!("the date-time {d}"),
        V::Array(a) => format!("an array of {} values", a.len()),
        V::Table(_) => "a table".to_owned(),
    }
}

fn type_name(ty: &Ty) -> String {
    match ty {
        Ty::Num => "a number".into(),
        Ty::Int { min, .. } => format!("a whole number ≥ {min}"),
        Ty::Bool => "true or false".into(),
        Ty::Str => "a string".into(),
        Ty::Enum(o) => format!("one of {}", quoted(o)),
        Ty::Table(_) | Ty::Tagged { .. } => "a table".into(),
        Ty::List(e) => format!("an array of {}s", type_name(e).trim_start_matches("a ").trim_start_matches("an ")),
        Ty::Tables(_) => "an array of tables ([[…]] entries)".into(),
    }
}

fn quoted(options: &[&str]) -> String {
    options.iter().map(|o| format!("{o:?}")).collect::<Vec<_>>().join(", ")
}

/// Levenshtein distance (for "did you mean" hints).
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, &cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != cb)).min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The closest of `options` to `word`, if it is close enough to be a likely typo (or differs only
/// in case or in its unit suffix, e.g. `thickness_m` for `thickness_mm`).
fn closest<'a>(word: &str, options: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let lower = word.to_ascii_lowercase();
    let stem = |s: &str| s.rsplit_once('_').map_or(s.to_owned(), |(a, _)| a.to_owned());
    let mut best: Option<(usize, &str)> = None;
    for o in options {
        let d = if o.eq_ignore_ascii_case(word) || (stem(o) == stem(&lower) && o.contains('_')) {
            0
        } else {
            edit_distance(&lower, o)
        };
        if d <= (word.len() / 3).max(2) && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, o));
        }
    }
    best.map(|(_, o)| o)
}

/// Every schema path (`pavement.asphalt`, `fleets[].vehicles[].tyre`) whose table has a field
/// called `name`.
fn tables_with_field(name: &str) -> Vec<String> {
    fn walk(fields: &[Field], path: &str, name: &str, out: &mut Vec<String>) {
        if fields.iter().any(|f| f.name == name) {
            out.push(path.to_owned());
        }
        for f in fields {
            match f.ty {
                Ty::Table(sub) => walk(sub, &join(path, f.name), name, out),
                Ty::Tables(sub) => walk(sub, &format!("{}[]", join(path, f.name)), name, out),
                Ty::Tagged { tag, variants } => {
                    let p = join(path, f.name);
                    if name == tag {
                        out.push(p.clone());
                    }
                    for (_, sub) in variants {
                        walk(sub, &p, name, out);
                    }
                }
                _ => {}
            }
        }
    }
    let mut out = Vec::new();
    walk(SCHEMA, "", name, &mut out);
    out.dedup();
    out
}

/// Pass 1: walks a tree against the schema, recording problems and repairing the tree.
struct Structure<'a> {
    src: &'a str,
    errs: Vec<Error>,
    /// Paths with a structural problem (their semantic findings are dropped).
    bad: Vec<String>,
    /// Paths present in the file (for checks of what the user wrote explicitly).
    present: std::collections::BTreeSet<String>,
}

impl Structure<'_> {
    fn problem(&mut self, path: &str, problem: String, fix: Option<String>) {
        self.errs.push(Error::Input { source_name: self.src.to_owned(), field: path.to_owned(), problem, fix });
        self.bad.push(path.to_owned());
    }

    fn table(&mut self, path: &str, t: &mut Tree, fields: &[Field], tag: Option<&str>) {
        let unknown: Vec<String> = t
            .keys()
            .filter(|k| Some(k.as_str()) != tag && !fields.iter().any(|f| f.name == k.as_str()))
            .cloned()
            .collect();
        for k in unknown {
            let here = if path.is_empty() { "the top level".to_owned() } else { format!("[{path}]") };
            let names: Vec<&str> = fields.iter().map(|f| f.name).chain(tag).collect();
            let fix = match closest(&k, names.iter().copied()) {
                Some(c) => format!("did you mean `{c}`?"),
                None => {
                    let elsewhere = tables_with_field(&k);
                    if elsewhere.is_empty() {
                        format!("the fields of {here} are: {}", names.join(", "))
                    } else {
                        let list: Vec<String> = elsewhere
                            .iter()
                            .take(3)
                            .map(|p| if p.is_empty() { "the top level".into() } else { format!("[{p}]") })
                            .collect();
                        format!("`{k}` belongs in {}", list.join(" or "))
                    }
                }
            };
            self.problem(&join(path, &k), format!("unknown field in {here}"), Some(fix));
            t.remove(&k);
        }
        for f in fields {
            let p = join(path, f.name);
            let ok = match t.get_mut(f.name) {
                None => {
                    if f.required.is_some() {
                        let fix = match (&f.ty, f.required) {
                            (Ty::Table(_), _) => format!("add a [{p}] table"),
                            (Ty::Tagged { tag, variants }, _) => {
                                format!(
                                    "add a `{p}` table with {tag} = one of {}",
                                    quoted(&variants.iter().map(|v| v.0).collect::<Vec<_>>())
                                )
                            }
                            (Ty::Tables(_), _) => format!("add at least one [[{p}]] entry"),
                            (Ty::List(_), _) => format!("add `{} = [ … ]` to [{path}]", f.name),
                            (Ty::Enum(o), _) => {
                                format!("add `{} = {:?}` (one of {}) to [{path}]", f.name, o[0], quoted(o))
                            }
                            (_, Some(Ph::Num(x))) => format!("add `{} = {x:?}` (for example) to [{path}]", f.name),
                            (_, Some(Ph::Int(i))) => format!("add `{} = {i}` (for example) to [{path}]", f.name),
                            (_, _) => format!("add `{} = \"…\"` to [{path}]", f.name),
                        };
                        self.problem(
                            &p,
                            "is required but missing".into(),
                            Some(fix.replace("to []", "at the top level")),
                        );
                        t.insert(f.name.to_owned(), placeholder(&f.ty, f.required));
                    }
                    continue;
                }
                Some(v) => {
                    self.present.insert(p.clone());
                    self.value(&p, v, &f.ty)
                }
            };
            if !ok {
                if f.required.is_some() {
                    t.insert(f.name.to_owned(), placeholder(&f.ty, f.required));
                } else {
                    t.remove(f.name);
                }
            }
        }
    }

    /// Checks `v` against `ty`, repairing inside containers. `false`: `v` itself has the wrong
    /// type (already reported); the caller removes or replaces it.
    fn value(&mut self, path: &str, v: &mut toml::Value, ty: &Ty) -> bool {
        use toml::Value as V;
        let wrong = |s: &mut Self, v: &V, fix: Option<String>| {
            s.problem(path, format!("must be {}, got {}", type_name(ty), describe(v)), fix);
            false
        };
        match (ty, &mut *v) {
            (Ty::Num, V::Float(_) | V::Integer(_)) => true,
            (Ty::Num, V::String(s)) => {
                let fix = if s.trim().parse::<f64>().is_ok() {
                    format!(
                        "write the number without quotes: {} = {}",
                        path.rsplit('.').next().unwrap_or(path),
                        s.trim()
                    )
                } else {
                    "write a number in the unit of the field name's suffix (_mm, _m, _mpa, _percent, …)".to_owned()
                };
                wrong(self, &v.clone(), Some(fix))
            }
            (Ty::Int { min, max }, V::Integer(i)) => {
                if *i < *min || *i > *max {
                    self.problem(
                        path,
                        format!("must be a whole number in {min} … {max}, got {i}"),
                        Some(int_fix(path)),
                    );
                    false
                } else {
                    true
                }
            }
            (Ty::Int { .. }, V::Float(x)) if x.is_finite() && x.fract() == 0.0 && x.abs() < 9e15 => {
                let fix = format!("write it without a decimal point: {}", *x as i64);
                wrong(self, &v.clone(), Some(fix))
            }
            (Ty::Int { .. }, V::String(s)) if s.trim().parse::<i64>().is_ok() => {
                let fix = format!("write the number without quotes: {}", s.trim());
                wrong(self, &v.clone(), Some(fix))
            }
            (Ty::Bool, V::Boolean(_)) | (Ty::Str, V::String(_)) => true,
            (Ty::Bool, V::String(s)) if ["true", "false"].contains(&s.trim().to_ascii_lowercase().as_str()) => {
                let fix = format!("write {} without quotes", s.trim().to_ascii_lowercase());
                wrong(self, &v.clone(), Some(fix))
            }
            (Ty::Enum(options), V::String(s)) => {
                if options.contains(&s.as_str()) {
                    return true;
                }
                let fix = match closest(s, options.iter().copied()) {
                    Some(c) => format!("did you mean {c:?}?"),
                    None => format!("use one of {}", quoted(options)),
                };
                self.problem(path, format!("unknown value {s:?}"), Some(fix));
                false
            }
            (Ty::Table(fields), V::Table(t)) => {
                self.table(path, t, fields, None);
                true
            }
            (Ty::Tagged { tag, variants }, V::Table(t)) => {
                let names: Vec<&str> = variants.iter().map(|v| v.0).collect();
                let tag_path = join(path, tag);
                match t.get(*tag) {
                    Some(V::String(k)) => match variants.iter().find(|v| v.0 == k.as_str()) {
                        Some((_, fields)) => {
                            self.present.insert(tag_path);
                            self.table(path, t, fields, Some(tag));
                            true
                        }
                        None => {
                            let fix = match closest(k, names.iter().copied()) {
                                Some(c) => format!("did you mean {c:?}?"),
                                None => format!("use one of {}", quoted(&names)),
                            };
                            self.problem(&tag_path, format!("unknown value {k:?}"), Some(fix));
                            false
                        }
                    },
                    Some(other) => {
                        let d = describe(other);
                        self.problem(&tag_path, format!("must be one of {}, got {d}", quoted(&names)), None);
                        false
                    }
                    None => {
                        self.problem(
                            &tag_path,
                            "is required but missing".into(),
                            Some(format!("add `{tag} = ` one of {}", quoted(&names))),
                        );
                        false
                    }
                }
            }
            (Ty::List(elem), V::Array(items)) => {
                for (i, item) in items.iter_mut().enumerate() {
                    if !self.value(&format!("{path}[{i}]"), item, elem) {
                        *item = placeholder(elem, None);
                    }
                }
                true
            }
            (Ty::Tables(fields), V::Array(items)) => {
                for (i, item) in items.iter_mut().enumerate() {
                    let p = format!("{path}[{i}]");
                    if let V::Table(t) = item {
                        self.table(&p, t, fields, None);
                    } else {
                        let d = describe(item);
                        self.problem(&p, format!("must be a table, got {d}"), None);
                        *item = V::Table(required_placeholders(fields));
                    }
                }
                true
            }
            (Ty::Tables(_), V::Table(_)) => {
                let name = path.rsplit('.').next().unwrap_or(path);
                wrong(
                    self,
                    &v.clone(),
                    Some(format!("write each entry as [[{name}]] (double brackets), or `{name} = [{{…}}, …]`")),
                )
            }
            (Ty::List(_), V::Integer(_) | V::Float(_) | V::String(_)) => {
                let fix = format!(
                    "write a one-element array: [{}]",
                    match v {
                        V::String(s) => format!("{s:?}"),
                        V::Integer(i) => i.to_string(),
                        V::Float(x) => format!("{x:?}"),
                        _ => "…".to_owned(),
                    }
                );
                wrong(self, &v.clone(), Some(fix))
            }
            _ => wrong(self, &v.clone(), None),
        }
    }
}

/// Converts a JSON study document into the TOML tree (JSON `null` means "not given"; integers
/// beyond ±2⁶³ are rejected, as TOML cannot hold them either).
fn json_to_tree(v: serde_json::Value, path: &str, s: &mut Structure<'_>) -> Option<toml::Value> {
    use serde_json::Value as J;
    use toml::Value as V;
    Some(match v {
        J::Null => return None,
        J::Bool(b) => V::Boolean(b),
        J::Number(n) => match (n.as_i64(), n.as_f64()) {
            (Some(i), _) => V::Integer(i),
            (None, _) if n.is_u64() => {
                s.problem(
                    path,
                    format!("{n} is beyond the largest supported integer 2^63 − 1"),
                    Some("use a smaller value".into()),
                );
                V::Integer(i64::MAX)
            }
            (None, Some(x)) => V::Float(x),
            (None, None) => V::Float(f64::NAN),
        },
        J::String(t) => V::String(t),
        J::Array(items) => V::Array(
            items
                .into_iter()
                .enumerate()
                .map(|(i, x)| json_to_tree(x, &format!("{path}[{i}]"), s).unwrap_or_else(|| V::String("null".into())))
                .collect(),
        ),
        J::Object(m) => {
            V::Table(m.into_iter().filter_map(|(k, x)| json_to_tree(x, &join(path, &k), s).map(|x| (k, x))).collect())
        }
    })
}

/// The result of pass 1: the repaired typed file (if the text parsed at all), the structural
/// problems and the paths the file sets explicitly.
struct Parsed {
    file: Option<StudyFile>,
    errs: Vec<Error>,
    bad: Vec<String>,
    present: std::collections::BTreeSet<String>,
}

fn parse_structure(text: &str, path: &Path) -> Parsed {
    match parse_tree(text, path) {
        Ok(root) => structure_of(root, path),
        Err(e) => Parsed { file: None, errs: vec![e], bad: Vec::new(), present: Default::default() },
    }
}

/// Parses study-file text (TOML, or JSON for a `.json` path) into the generic tree, without any
/// schema check; only a syntax error (or a JSON integer beyond TOML's range) is an error.
pub fn parse_tree(text: &str, path: &Path) -> Result<Tree> {
    let src = path.display().to_string();
    let mut s = Structure { src: &src, errs: Vec::new(), bad: Vec::new(), present: Default::default() };
    let is_json = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let syntax = |problem: String, loc: String| {
        Error::input(&src, loc, problem, Some("fix the syntax first; see the study-file reference in the README"))
    };
    let root: Tree = if is_json {
        match serde_json::from_str::<serde_json::Value>(text) {
            Err(e) => {
                return Err(syntax(format!("not valid JSON: {e}"), format!("line {} column {}", e.line(), e.column())))
            }
            Ok(serde_json::Value::Object(m)) => match json_to_tree(serde_json::Value::Object(m), "", &mut s) {
                Some(toml::Value::Table(t)) => t,
                _ => Tree::new(),
            },
            Ok(other) => {
                return Err(syntax(format!("the document must be a JSON object, got {other}"), "(document)".into()))
            }
        }
    } else {
        match toml::from_str::<Tree>(text) {
            Ok(t) => t,
            Err(e) => {
                let loc = e
                    .span()
                    .map(|sp| format!("line {}", text[..sp.start.min(text.len())].matches('\n').count() + 1))
                    .unwrap_or_else(|| "(document)".into());
                return Err(syntax(format!("not valid TOML: {}", e.message().trim().replace('\n', " ")), loc));
            }
        }
    };
    into_result(s.errs)?;
    Ok(root)
}

/// Pass 1 on a parsed tree: the schema walk and the typed file.
fn structure_of(mut root: Tree, path: &Path) -> Parsed {
    let src = path.display().to_string();
    let mut s = Structure { src: &src, errs: Vec::new(), bad: Vec::new(), present: Default::default() };
    s.table("", &mut root, SCHEMA, None);
    let file = match StudyFile::deserialize(toml::Value::Table(root)) {
        Ok(f) => Some(f),
        Err(e) => {
            // Not expected once the walk passed: the schema and the types are kept in step by a
            // test. Report it rather than panic.
            s.problem(
                "(document)",
                e.message().replace('\n', " "),
                Some("see the study-file reference in the README".into()),
            );
            None
        }
    };
    Parsed { file, errs: s.errs, bad: s.bad, present: s.present }
}

// ---------------------------------------------------------------------------------------------
// Field paths (what the sensitivity layer may set in a study tree)
// ---------------------------------------------------------------------------------------------

/// The kind of value a leaf field of the study file holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldKind {
    /// A number.
    Number,
    /// A whole number in `min ..= max`.
    Integer {
        /// Smallest value.
        min: i64,
        /// Largest value.
        max: i64,
    },
    /// `true` / `false`.
    Bool,
    /// Free text (names, file paths).
    Text,
    /// One of these strings.
    Choice(&'static [&'static str]),
}

fn kind_of(ty: &Ty) -> Option<FieldKind> {
    Some(match ty {
        Ty::Num => FieldKind::Number,
        Ty::Int { min, max } => FieldKind::Integer { min: *min, max: *max },
        Ty::Bool => FieldKind::Bool,
        Ty::Str => FieldKind::Text,
        Ty::Enum(o) => FieldKind::Choice(o),
        _ => return None,
    })
}

/// The kind of the leaf field at a dotted `path` (array entries written `name[i]` or `name[*]`),
/// or `None` when the schema has no such leaf. A tagged table (a vehicle's `tyre`) offers the
/// fields of every variant.
pub fn field_kind(path: &str) -> Option<FieldKind> {
    let mut fields: Vec<Field> = SCHEMA.to_vec();
    let segs: Vec<&str> = path.split('.').collect();
    for (n, seg) in segs.iter().enumerate() {
        let (name, indexed) = match seg.split_once('[') {
            Some((name, rest)) => {
                let idx = rest.strip_suffix(']')?;
                if idx != "*" && idx.parse::<usize>().is_err() {
                    return None;
                }
                (name, true)
            }
            None => (*seg, false),
        };
        let f = *fields.iter().find(|f| f.name == name)?;
        let last = n + 1 == segs.len();
        match f.ty {
            Ty::Table(sub) if !indexed && !last => fields = sub.to_vec(),
            Ty::Tables(sub) if indexed && !last => fields = sub.to_vec(),
            Ty::Tagged { tag, variants } if !indexed && !last => {
                fields = vec![opt(tag, Ty::Enum(TYRE_KINDS))];
                for (_, vf) in variants {
                    for x in vf.iter() {
                        if !fields.iter().any(|y| y.name == x.name) {
                            fields.push(*x);
                        }
                    }
                }
            }
            ref ty if last && !indexed => return kind_of(ty),
            _ => return None,
        }
    }
    None
}

/// Every leaf field of the schema that a factor can set: (path, with `[*]` for array entries;
/// kind; the default serde gives it, `None` for a required field or one without a default).
pub fn leaf_fields() -> Vec<(String, FieldKind, Option<serde_json::Value>)> {
    let defaults = StudyFile::deserialize(toml::Value::Table(required_placeholders(SCHEMA)))
        .ok()
        .and_then(|f| serde_json::to_value(&f).ok())
        .unwrap_or(serde_json::Value::Null);
    let mut out = Vec::new();
    fn walk(
        fields: &[Field],
        path: &str,
        json: Option<&serde_json::Value>,
        out: &mut Vec<(String, FieldKind, Option<serde_json::Value>)>,
    ) {
        for f in fields {
            let p = join(path, f.name);
            let j = json.and_then(|j| j.get(f.name));
            match f.ty {
                Ty::Table(sub) => walk(sub, &p, j, out),
                Ty::Tables(sub) => walk(sub, &format!("{p}[*]"), None, out),
                Ty::Tagged { tag, variants } => {
                    out.push((join(&p, tag), FieldKind::Choice(TYRE_KINDS), None));
                    let mut seen: Vec<&str> = Vec::new();
                    for (_, vf) in variants {
                        for x in vf.iter() {
                            if seen.contains(&x.name) {
                                continue;
                            }
                            seen.push(x.name);
                            walk(std::slice::from_ref(x), &p, None, out);
                        }
                    }
                }
                ref ty => {
                    if let Some(k) = kind_of(ty) {
                        let d = if f.required.is_some() { None } else { j.filter(|v| !v.is_null()).cloned() };
                        out.push((p, k, d));
                    }
                }
            }
        }
    }
    walk(SCHEMA, "", Some(&defaults), &mut out);
    out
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
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let text = String::from_utf8(bytes).map_err(|_| {
        Error::input(path.display().to_string(), "(file)", "is not UTF-8 text", Some("save the study file as UTF-8"))
    })?;
    from_text(&text, path)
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

/// [`validate`], with the set of paths the file sets explicitly (from pass 1) when known: some
/// combination checks only apply to values the user wrote.
fn validate_with(
    f: &StudyFile,
    path: &Path,
    present: Option<&std::collections::BTreeSet<String>>,
) -> Result<StudyPlan> {
    let given = |p: &str| present.is_some_and(|s| s.contains(p));
    let src = path.display().to_string();
    let mut p = Problems { src: src.clone(), errs: Vec::new() };
    let finite_pos = |v: f64| v.is_finite() && v > 0.0;

    // [study]
    if f.study.name.trim().is_empty() || f.study.name.contains(['/', '\\']) {
        p.bad(
            "study.name",
            format!("must be a non-empty name without slashes, got {:?}", f.study.name),
            Some("e.g. name = \"minor_road\"; it names the results directory"),
        );
    }
    if f.study.replicates == 0 {
        p.bad(
            "study.replicates",
            "must be ≥ 1".into(),
            Some("the paper used one realization; 100+ gives confidence intervals"),
        );
    }

    // [section]
    let s = f.section;
    if !finite_pos(s.dx_m) || s.dx_m > 1.0 {
        p.bad("section.dx_m", format!("must be in (0, 1] m, got {}", s.dx_m), Some("the paper uses 0.1"));
    }
    // The section's IRI (every increment) needs the golden car's 11 m initialisation plus one
    // slope base inside the section; decided here so no realization fails for it at run time.
    let iri_min_m = (finite_pos(s.dx_m) && s.dx_m <= 1.0)
        .then(|| crate::profile::IriFilter::new(s.dx_m).ok())
        .flatten()
        .map(|f| (f.min_points() - 1) as f64 * s.dx_m);
    let min_len = iri_min_m.unwrap_or(0.0).max(20.0 * s.dx_m.max(0.0));
    if !finite_pos(s.length_m) || s.length_m < min_len - 1e-9 * min_len {
        let why = match iri_min_m {
            Some(m) if m >= 20.0 * s.dx_m => format!(
                "the section IRI needs 11 m of initialisation plus a slope base: {} m at dx = {} m",
                crate::error::show_num(m),
                crate::error::show_num(s.dx_m)
            ),
            _ => "at least 20 points".to_owned(),
        };
        p.bad(
            "section.length_m",
            format!("must be ≥ {} m ({why}), got {}", crate::error::show_num(min_len), s.length_m),
            Some("the paper's section is 100 m"),
        );
    }
    if !finite_pos(s.subsection_m) || s.subsection_m < s.dx_m || s.subsection_m > s.length_m {
        p.bad(
            "section.subsection_m",
            format!("must be between dx and the section length, got {}", s.subsection_m),
            Some("the paper uses 0.5"),
        );
    }
    if !(s.lead_in_m.is_finite() && s.lead_in_m >= 20.0) {
        p.bad(
            "section.lead_in_m",
            format!("must be ≥ 20 m so the vehicle dynamics settle, got {}", s.lead_in_m),
            Some("200 m is ample"),
        );
    }
    if !(s.lead_out_m.is_finite() && s.lead_out_m >= 5.0) {
        p.bad(
            "section.lead_out_m",
            format!("must be ≥ 5 m (the influence functions' reach), got {}", s.lead_out_m),
            Some("the default 10 m is ample"),
        );
    }
    for (field, v) in
        [("section.length_m", s.length_m), ("section.lead_in_m", s.lead_in_m), ("section.lead_out_m", s.lead_out_m)]
    {
        if v.is_finite() && v > 10_000.0 {
            p.bad(
                field,
                format!("must be at most 10 000 m, got {v}"),
                Some("lengths are in metres (the paper's section is 100 m)"),
            );
        }
    }
    if s.dx_m > 0.0 && s.subsection_m > 0.0 {
        let ratio = s.subsection_m / s.dx_m;
        if (ratio - ratio.round()).abs() > 1e-6 {
            p.bad(
                "section.subsection_m",
                format!("must be a whole number of point spacings, got {} / {}", s.subsection_m, s.dx_m),
                Some("the paper uses subsection_m = 0.5 with dx_m = 0.1"),
            );
        }
    }

    // [pavement]
    let a = &f.pavement.asphalt;
    if !(finite_pos(a.thickness_mm) && a.thickness_mm <= 1000.0) {
        p.bad(
            "pavement.asphalt.thickness_mm",
            format!("must be in (0, 1000] mm, got {}", a.thickness_mm),
            Some("a positive thickness in mm; the paper's minor road has 125 mm"),
        );
    } else if a.thickness_mm < 10.0 {
        let fix = format!("the unit is mm: {} m is {} mm", a.thickness_mm, a.thickness_mm * 1e3);
        p.bad(
            "pavement.asphalt.thickness_mm",
            format!("{} mm is thinner than any structural asphalt layer (≥ 10 mm)", a.thickness_mm),
            Some(&fix),
        );
    }
    if !(a.poisson > 0.0 && a.poisson <= 0.5) {
        p.bad(
            "pavement.asphalt.poisson",
            format!("must be in (0, 0.5], got {}", a.poisson),
            Some("the default is 0.4"),
        );
    }
    let mix = MixDesign {
        initial_penetration: a.initial_penetration,
        binder_volume_percent: a.binder_volume_percent,
        air_voids_percent: a.air_voids_percent,
    };
    for (field, problem) in mix.problems() {
        let fix = match field {
            "initial_penetration" => "the paper's binder is a 50 pen (the default)",
            "air_voids_percent" => "the default is 4 %",
            _ => "the default is V_B = 12 % with V_V = 4 %",
        };
        p.bad(&format!("pavement.asphalt.{field}"), problem, Some(fix));
    }
    if a.ageing
        && !(a.ageing_lambda_c2_per_h.is_finite() && a.ageing_lambda_c2_per_h >= 0.0 && a.ageing_lambda_c2_per_h < 1.0)
    {
        p.bad(
            "pavement.asphalt.ageing_lambda_c2_per_h",
            format!("must be in [0, 1) °C²/h, got {}", a.ageing_lambda_c2_per_h),
            Some("the paper uses 1.65e-3"),
        );
    }
    let g = f.pavement.granular;
    if !(g.thickness_mm.is_finite() && g.thickness_mm >= 0.0 && g.thickness_mm <= 2000.0) {
        p.bad(
            "pavement.granular.thickness_mm",
            format!("must be in [0, 2000] mm, got {}", g.thickness_mm),
            Some("a thickness in mm, 0 for no granular layer; the default is 200"),
        );
    } else if g.thickness_mm > 0.0 && g.thickness_mm < 10.0 {
        let fix =
            format!("the unit is mm: {} m is {} mm; 0 means no granular layer", g.thickness_mm, g.thickness_mm * 1e3);
        p.bad(
            "pavement.granular.thickness_mm",
            format!("{} mm is thinner than any granular layer (≥ 10 mm)", g.thickness_mm),
            Some(&fix),
        );
    }
    if !finite_pos(g.modulus_mpa) {
        p.bad(
            "pavement.granular.modulus_mpa",
            format!("must be > 0, got {}", g.modulus_mpa),
            Some("the default is 100 MPa"),
        );
    }
    if !(g.poisson > 0.0 && g.poisson <= 0.5) {
        p.bad(
            "pavement.granular.poisson",
            format!("must be in (0, 0.5], got {}", g.poisson),
            Some("the default is 0.3"),
        );
    }
    let sg = f.pavement.subgrade;
    if !(finite_pos(sg.cbr_percent) && sg.cbr_percent <= 100.0) {
        p.bad(
            "pavement.subgrade.cbr_percent",
            format!("must be in (0, 100] %, got {}", sg.cbr_percent),
            Some("CBR in percent; the default is 4"),
        );
    }
    if !(sg.poisson > 0.0 && sg.poisson <= 0.5) {
        p.bad(
            "pavement.subgrade.poisson",
            format!("must be in (0, 0.5], got {}", sg.poisson),
            Some("the default is 0.4"),
        );
    }

    // [surface] and [thickness]
    let sf = &f.surface;
    if !(sf.initial_iri_mm_per_m.is_finite() && sf.initial_iri_mm_per_m > 0.0 && sf.initial_iri_mm_per_m <= 20.0) {
        p.bad(
            "surface.initial_iri_mm_per_m",
            format!("must be in (0, 20] mm/m, got {}", sf.initial_iri_mm_per_m),
            Some("2 is a new principal road, 3 the paper's minor road"),
        );
    }
    let th = &f.thickness;
    if !(th.cov.is_finite() && (0.0..0.3).contains(&th.cov)) {
        let fix = if (1.0..30.0).contains(&th.cov) {
            "cov is a fraction, not a percentage: 6.7 % is 0.067"
        } else {
            "the A500T fit gives 0.067"
        };
        p.bad("thickness.cov", format!("must be in [0, 0.3), got {}", th.cov), Some(fix));
    }
    if th.levels == 0 || th.levels > 100 {
        p.bad("thickness.levels", format!("must be in 1 … 100, got {}", th.levels), Some("the paper uses 6"));
    }

    // [climate]
    for (field, problem) in f.climate.problems() {
        let fix = match field {
            "warmest_month" => "7 (July) for the UK",
            _ => "the paper's UK climate: air_max_c = 18, air_min_c = 4 (monthly means)",
        };
        p.bad(&format!("climate.{field}"), problem, Some(fix));
    }

    // [traffic]
    let t = f.traffic;
    if !(finite_pos(t.passes_per_year) && t.passes_per_year < 1e9) {
        p.bad(
            "traffic.passes_per_year",
            format!("must be in (0, 1e9), got {}", t.passes_per_year),
            Some("the default is 75 000 passes a year"),
        );
    }
    if !(finite_pos(t.horizon_passes) && t.horizon_passes < 1e12) {
        p.bad(
            "traffic.horizon_passes",
            format!("must be in (0, 1e12), got {}", t.horizon_passes),
            Some("e.g. 1e6; the paper's case-3 lives are 0.48 M and 0.55 M passes"),
        );
    }
    let increments = match (t.increment_months, t.increments) {
        (Some(m), None) if m >= 1 => Some(Increments::Months(m)),
        (None, Some(n)) if n >= 1 => Some(Increments::Count(n)),
        (Some(_), Some(_)) => {
            p.bad(
                "traffic.increment_months",
                "give either increment_months or increments, not both".into(),
                Some("remove one of the two"),
            );
            None
        }
        (None, None) => {
            p.bad(
                "traffic.increment_months",
                "missing: give increment_months (e.g. 1) or increments (e.g. 80)".into(),
                Some("add increment_months = 1 under [traffic]"),
            );
            None
        }
        _ => {
            p.bad("traffic.increments", "must be ≥ 1".into(), Some("e.g. 80, or give increment_months instead"));
            None
        }
    };
    if let Some(inc) = increments {
        let count = match inc {
            Increments::Months(m) if finite_pos(t.passes_per_year) => {
                (t.horizon_passes / (t.passes_per_year * f64::from(m) / 12.0)).ceil()
            }
            Increments::Count(n) => f64::from(n),
            _ => 0.0,
        };
        if count > 100_000.0 {
            p.bad(
                "traffic.horizon_passes",
                format!("gives {count} increments, more than 100 000"),
                Some("use longer increments or a shorter horizon"),
            );
        }
    }

    // [damage]
    let d = f.damage;
    if !(d.fatigue_constant.is_finite() && (-100.0..0.0).contains(&d.fatigue_constant)) {
        p.bad(
            "damage.fatigue_constant",
            format!("must be in (−100, 0), got {}", d.fatigue_constant),
            Some("−40.7 (LR1132) or the printed −46.06"),
        );
    }
    if !(d.modulus_residual_ratio > 0.0 && d.modulus_residual_ratio <= 1.0) {
        p.bad(
            "damage.modulus_residual_ratio",
            format!("must be in (0, 1], got {}", d.modulus_residual_ratio),
            Some("the paper uses 0.2"),
        );
    }
    if d.modulus_levels == 0 || d.modulus_levels > 100 {
        p.bad(
            "damage.modulus_levels",
            format!("must be in 1 … 100, got {}", d.modulus_levels),
            Some("the paper uses 9"),
        );
    }

    // [criteria]
    if let Err(e) = f.criteria.validate(&src, "criteria") {
        p.absorb(e);
    }

    // [[subgrade_laws]]
    if f.subgrade_laws.is_empty() {
        p.bad(
            "subgrade_laws",
            "needs at least one [[subgrade_laws]] entry".into(),
            Some("e.g. l2 = 3.5, l1_mm = 4.63e6"),
        );
    }
    for (i, law) in f.subgrade_laws.iter().enumerate() {
        if !(finite_pos(law.l2) && law.l2 <= 20.0) {
            p.bad(
                &format!("subgrade_laws[{i}].l2"),
                format!("must be in (0, 20], got {}", law.l2),
                Some("the paper's laws: l2 = 3.5 with l1_mm = 4.63e6, l2 = 1 with l1_mm = 2.47e-3"),
            );
        }
        if !finite_pos(law.l1_mm) {
            p.bad(
                &format!("subgrade_laws[{i}].l1_mm"),
                format!("must be > 0, got {}", law.l1_mm),
                Some("the paper's laws: l1_mm = 4.63e6 with l2 = 3.5, 2.47e-3 with l2 = 1"),
            );
        }
        if f.subgrade_laws[..i].iter().any(|o| o.l2 == law.l2) {
            p.bad(
                &format!("subgrade_laws[{i}].l2"),
                format!("duplicate L2 = {}", law.l2),
                Some("each L2 value may appear once"),
            );
        }
    }

    // [[fleets]]
    if f.fleets.is_empty() {
        p.bad(
            "fleets",
            "needs at least one [[fleets]] entry".into(),
            Some("e.g. name = \"minor-road\", preset = \"minor-road\""),
        );
    }
    let mut fleets = Vec::new();
    for (i, fs) in f.fleets.iter().enumerate() {
        let path = format!("fleets[{i}]");
        if fs.name.trim().is_empty() || fs.name.contains(['/', '\\', '=']) {
            p.bad(
                &format!("{path}.name"),
                format!("must be a non-empty name without / \\ =, got {:?}", fs.name),
                Some("e.g. name = \"minor-road\""),
            );
        }
        if f.fleets[..i].iter().any(|o| o.name == fs.name) {
            p.bad(
                &format!("{path}.name"),
                format!("duplicate fleet name {:?}", fs.name),
                Some("give each fleet its own name"),
            );
        }
        let fleet = match (&fs.preset, &fs.vehicles) {
            (Some(preset), None) => match preset.as_str() {
                "minor-road" => Some(Fleet::minor_road()),
                "simplified-case" => Some(Fleet::simplified_case()),
                other => {
                    p.bad(
                        &format!("{path}.preset"),
                        format!("unknown preset {other:?}"),
                        Some("use \"minor-road\" or \"simplified-case\", or list vehicles"),
                    );
                    None
                }
            },
            (None, Some(v)) => {
                for (j, veh) in v.iter().enumerate() {
                    let vp = format!("{path}.vehicles[{j}]");
                    vehicle_units(&mut p, &vp, veh);
                    let sp = format!("{vp}.suspension");
                    let abs = given(&format!("{sp}.suspension_damping_ns_per_m"));
                    let ratio = veh.suspension.suspension_damping_ratio.is_some();
                    if present.is_some() && abs == ratio && fs.suspension_damping_ratio.is_none() {
                        p.bad(
                            &format!("{sp}.suspension_damping_ns_per_m"),
                            if abs {
                                "give either suspension_damping_ns_per_m or suspension_damping_ratio, not both".into()
                            } else {
                                "missing: give suspension_damping_ns_per_m (e.g. 15e3) or suspension_damping_ratio (e.g. 0.1)".into()
                            },
                            None,
                        );
                    }
                }
                Some(Fleet { vehicles: v.clone() })
            }
            _ => {
                p.bad(
                    &path,
                    "give exactly one of `preset` and `vehicles`".into(),
                    Some("preset = \"minor-road\", or [[fleets.vehicles]] tables"),
                );
                None
            }
        };
        if let Some(mut fleet) = fleet {
            if let Some(z) = fs.suspension_damping_ratio {
                for v in &mut fleet.vehicles {
                    v.suspension.suspension_damping_ratio = Some(z);
                }
            }
            if let Err(e) = fleet.validate(&src, &format!("{path}.vehicles")) {
                p.absorb(e);
            }
            // A damping ratio becomes the absolute c_s = 2ζ√(k_s·m_s) everything downstream uses.
            for v in &mut fleet.vehicles {
                v.suspension = v.suspension.resolved();
            }
            if !(1..=10).contains(&fs.speeds_per_band) {
                p.bad(
                    &format!("{path}.speeds_per_band"),
                    format!("must be in 1 … 10, got {}", fs.speeds_per_band),
                    Some("each extra speed adds a full vehicle simulation; 3 resolves a band well"),
                );
            } else {
                match fleet.with_speeds_per_band(fs.speeds_per_band) {
                    Ok(spread) => fleet = spread,
                    Err(problem) => p.bad(
                        &format!("{path}.speeds_per_band"),
                        problem,
                        Some("give every vehicle speed_range_m_per_s = [low, high], or use speeds_per_band = 1"),
                    ),
                }
            }
            fleets.push((fs.name.clone(), fleet));
        }
    }

    // [cases]
    let mut cases = Vec::new();
    if f.cases.run.is_empty() {
        p.bad("cases.run", "must list at least one case".into(), Some("the paper's are [\"0\", \"1\", \"2\", \"3\"]"));
    }
    for (i, c) in f.cases.custom.iter().enumerate() {
        if c.name.trim().is_empty() || c.name.contains(['/', '\\', '=']) {
            p.bad(
                &format!("cases.custom[{i}].name"),
                format!("must be a non-empty name without / \\ =, got {:?}", c.name),
                Some("e.g. name = \"3-static\""),
            );
        }
        if CaseDef::paper(&c.name).is_some() {
            p.bad(
                &format!("cases.custom[{i}].name"),
                format!("{:?} is one of the paper's cases", c.name),
                Some("choose another name"),
            );
        }
        if f.cases.custom[..i].iter().any(|o| o.name == c.name) {
            p.bad(
                &format!("cases.custom[{i}].name"),
                format!("duplicate case name {:?}", c.name),
                Some("give each case its own name"),
            );
        }
    }
    for (i, name) in f.cases.run.iter().enumerate() {
        if f.cases.run[..i].contains(name) {
            p.bad(&format!("cases.run[{i}]"), format!("case {name:?} listed twice"), Some("remove the repeat"));
            continue;
        }
        match f.cases.custom.iter().find(|c| &c.name == name).cloned().or_else(|| CaseDef::paper(name)) {
            Some(c) => cases.push(c),
            None => p.bad(
                &format!("cases.run[{i}]"),
                format!("unknown case {name:?}"),
                Some("use \"0\"–\"3\" or define it under [[cases.custom]]"),
            ),
        }
    }

    // Combinations with the cases.
    for (field, name) in
        [("criteria.baseline_case", &f.criteria.baseline_case), ("criteria.reference_case", &f.criteria.reference_case)]
    {
        if given(field) && !name.is_empty() && !f.cases.run.contains(name) {
            let fix = format!("add {name:?} to cases.run, or name one of {:?}", f.cases.run);
            p.bad(
                field,
                format!("case {name:?} is not in cases.run, so Eq 18/19 would have nothing to compare with"),
                Some(&fix),
            );
        }
    }
    let random_profile = cases.iter().any(|c| c.profile == ProfileKind::Random);
    let random_thickness = cases.iter().any(|c| c.thickness == ThicknessKind::Random);
    if sf.profile_channel.is_some() && sf.profile_file.is_none() {
        p.bad(
            "surface.profile_channel",
            "is set but surface.profile_file is not".into(),
            Some("profile_channel selects a channel of a measured ERD profile_file; remove it or add the file"),
        );
    }
    if sf.profile_file.is_some() && given("surface.initial_iri_mm_per_m") {
        p.bad(
            "surface.initial_iri_mm_per_m",
            "cannot be combined with surface.profile_file: a measured profile keeps its own IRI".into(),
            Some("remove one of the two"),
        );
    }
    if sf.profile_file.is_some() && !cases.is_empty() && !random_profile {
        p.bad(
            "surface.profile_file",
            "is unused: no case in cases.run has profile = \"random\" (the measured profile)".into(),
            Some("remove it, or run a case with a random profile (\"1\", \"3\")"),
        );
    }
    if th.thickness_file.is_some() && given("thickness.cov") {
        p.bad(
            "thickness.cov",
            "cannot be combined with thickness.thickness_file: a measured thickness has its own variation".into(),
            Some("remove one of the two"),
        );
    }
    if th.thickness_file.is_some() && !cases.is_empty() && !random_thickness {
        p.bad(
            "thickness.thickness_file",
            "is unused: no case in cases.run has thickness = \"random\" (the measured thickness)".into(),
            Some("remove it, or run a case with random thickness (\"2\", \"3\")"),
        );
    }
    let varies = (random_profile && sf.profile_file.is_none()) || (random_thickness && th.thickness_file.is_none());
    if f.study.replicates > 1 && !cases.is_empty() && !varies {
        p.bad(
            "study.replicates",
            format!("is {}, but every replicate would be identical: no case draws a random profile (Eq 3) or thickness (Eq 17)", f.study.replicates),
            Some("set replicates = 1 (measured or smooth profiles and uniform or measured thickness are deterministic)"),
        );
    }

    // [output] and [numerics]
    for (i, v) in f.output.snapshot_passes.iter().enumerate() {
        if !(v.is_finite() && *v >= 0.0) {
            p.bad(
                &format!("output.snapshot_passes[{i}]"),
                format!("must be a pass count ≥ 0, got {v}"),
                Some("e.g. [0, 1e6] for the initial and the final profile"),
            );
        } else if t.horizon_passes.is_finite() && *v > t.horizon_passes {
            p.bad(
                &format!("output.snapshot_passes[{i}]"),
                format!("{v} passes is beyond traffic.horizon_passes = {}", t.horizon_passes),
                Some("snapshots are taken during the simulation; lower it or raise the horizon"),
            );
        } else if f.output.snapshot_passes[..i].contains(v) {
            p.bad(
                &format!("output.snapshot_passes[{i}]"),
                format!("duplicate pass count {v}"),
                Some("remove the repeat"),
            );
        }
    }
    let nu = f.numerics;
    if !(1..=4096).contains(&nu.vehicle_substeps) {
        p.bad(
            "numerics.vehicle_substeps",
            format!("must be in 1 … 4096, got {}", nu.vehicle_substeps),
            Some("the default 1 is exact between contact switches"),
        );
    }
    if !(4..=64).contains(&nu.table_thickness_nodes) {
        p.bad(
            "numerics.table_thickness_nodes",
            format!("must be in 4 … 64, got {}", nu.table_thickness_nodes),
            Some("the default is 9"),
        );
    }
    if !(4..=128).contains(&nu.table_modulus_nodes) {
        p.bad(
            "numerics.table_modulus_nodes",
            format!("must be in 4 … 128, got {}", nu.table_modulus_nodes),
            Some("the default is 13"),
        );
    }

    // Size cap.
    let count =
        u64::from(f.study.replicates) * f.subgrade_laws.len() as u64 * f.fleets.len() as u64 * f.cases.run.len() as u64;
    if count > MAX_REALIZATIONS {
        p.bad(
            "study.replicates",
            format!(
                "the study expands to {count} realizations (replicates × subgrade laws × fleets × cases), more \
                 than the cap of {MAX_REALIZATIONS}"
            ),
            Some(
                "use fewer replicates, or split the factors over several study files (e.g. one per subgrade law \
                 or fleet, each with its own name and results directory); sharding (--shard) spreads one \
                 study's realizations over machines but does not lift the cap",
            ),
        );
    }

    // Measured surface.
    let section = Section {
        length_m: s.length_m,
        dx_m: s.dx_m,
        subsection_m: s.subsection_m,
        lead_in_m: s.lead_in_m,
        lead_out_m: s.lead_out_m,
    };
    let surface = match &sf.profile_file {
        None => Some(SurfaceSource::Random { iri_mm_per_m: sf.initial_iri_mm_per_m }),
        Some(file) => {
            let resolved = resolve(path, file);
            let is_erd = std::fs::read_to_string(&resolved).is_ok_and(|t| crate::profile::io::is_erd(&t));
            if sf.profile_channel.is_some() && !is_erd && resolved.is_file() {
                p.bad(
                    "surface.profile_channel",
                    format!("is set, but {} is a CSV profile with one elevation column", resolved.display()),
                    Some("remove profile_channel (it selects a channel of an ERD file)"),
                );
            }
            match crate::profile::io::read_profile(&resolved, sf.profile_channel.filter(|_| is_erd)) {
                Err(e) => {
                    p.errs.push(Error::input(
                        &src,
                        "surface.profile_file",
                        e.to_string(),
                        Some("check the path (relative to the study file) and the file's format"),
                    ));
                    None
                }
                Ok(prof) => {
                    let need = section.road_points();
                    if (prof.dx_m - s.dx_m).abs() > 1e-6 * s.dx_m {
                        p.errs.push(Error::input(
                            &src,
                            "surface.profile_file",
                            format!(
                                "{}: spacing {} m differs from section.dx_m = {} m",
                                resolved.display(),
                                prof.dx_m,
                                s.dx_m
                            ),
                            Some("resample the profile or set section.dx_m to its spacing"),
                        ));
                        None
                    } else if prof.len() < need {
                        p.errs.push(Error::input(
                            &src,
                            "surface.profile_file",
                            format!(
                                "{}: {} samples, but lead-in + section + lead-out need {need}",
                                resolved.display(),
                                prof.len()
                            ),
                            Some("use a longer profile or shorten section.lead_in_m"),
                        ));
                        None
                    } else {
                        Some(SurfaceSource::Measured { road_m: prof.elevation_m[..need].to_vec(), path: resolved })
                    }
                }
            }
        }
    };

    // Measured thickness.
    let measured_thickness = match &th.thickness_file {
        None => None,
        Some(file) => {
            let resolved = resolve(path, file);
            let field = "thickness.thickness_file";
            let read = std::fs::read_to_string(&resolved)
                .map_err(|e| Error::io(&resolved, e))
                .and_then(|text| parse_thickness_csv(&text, &resolved.display().to_string()));
            match read {
                Err(e) => {
                    p.errs.push(Error::input(
                        &src,
                        field,
                        e.to_string(),
                        Some("check the path (relative to the study file) and the file's format"),
                    ));
                    None
                }
                Ok((dx, values)) => {
                    let need = section.points();
                    if (dx - s.dx_m).abs() > 1e-6 * s.dx_m {
                        p.errs.push(Error::input(
                            &src,
                            field,
                            format!("{}: spacing {dx} m differs from section.dx_m = {} m", resolved.display(), s.dx_m),
                            Some("resample the thickness or set section.dx_m to its spacing"),
                        ));
                        None
                    } else if values.len() < need {
                        p.errs.push(Error::input(
                            &src,
                            field,
                            format!(
                                "{}: {} samples, but the section needs {need} ({} m at {} m)",
                                resolved.display(),
                                values.len(),
                                s.length_m,
                                s.dx_m
                            ),
                            Some("use a longer thickness record or shorten section.length_m"),
                        ));
                        None
                    } else if (1..=100).contains(&th.levels) && finite_pos(s.subsection_m) {
                        match crate::profile::subsection_means(&values[..need], s.dx_m, s.subsection_m)
                            .and_then(|m| crate::profile::quantize_levels(&m, th.levels))
                        {
                            Ok(levels) => {
                                let lo = levels.values.iter().copied().fold(f64::INFINITY, f64::min);
                                let hi = levels.values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                                Some(MeasuredThickness { levels, range_m: (lo, hi), path: resolved })
                            }
                            Err(e) => {
                                p.errs.push(Error::input(
                                    &src,
                                    field,
                                    format!("{}: {e}", resolved.display()),
                                    Some("check the thickness values (mm) and thickness.levels"),
                                ));
                                None
                            }
                        }
                    } else {
                        None
                    }
                }
            }
        }
    };

    p.into_result()?;

    let base = InstanceConfig {
        asphalt: AsphaltLayer {
            thickness_m: a.thickness_mm * 1e-3,
            poisson: a.poisson,
            mix,
            ageing_lambda: a.ageing.then_some(a.ageing_lambda_c2_per_h),
        },
        lower: LowerLayers {
            granular_thickness_m: g.thickness_mm * 1e-3,
            granular_modulus_mpa: g.modulus_mpa,
            granular_poisson: g.poisson,
            subgrade_modulus_mpa: crate::materials::subgrade_modulus(sg.cbr_percent),
            subgrade_poisson: sg.poisson,
        },
        section,
        climate: f.climate,
        traffic: Traffic {
            passes_per_year: t.passes_per_year,
            horizon_passes: t.horizon_passes,
            increments: increments.expect("validated"),
        },
        damage: DamageModel {
            fatigue_constant: d.fatigue_constant,
            cycle_counting: d.cycle_counting,
            subgrade: f.subgrade_laws[0],
            degradation: ModulusDegradation {
                residual_ratio: d.modulus_residual_ratio,
                levels: d.modulus_levels,
                stepping: d.modulus_stepping,
            },
            modulus_feedback: d.modulus_feedback,
            viscous_method: d.viscous_method,
        },
        criteria: f.criteria.clone(),
        fleet: fleets[0].1.clone(),
        loads: LoadMode::Dynamic,
        snapshot_passes: f.output.snapshot_passes.clone(),
        vehicle_substeps: nu.vehicle_substeps,
    };
    Ok(StudyPlan {
        name: f.study.name.clone(),
        seed: f.study.seed,
        replicates: f.study.replicates,
        laws: f.subgrade_laws.clone(),
        fleets,
        cases,
        base,
        thickness: f.thickness.clone(),
        surface: surface.expect("validated"),
        measured_thickness,
        numerics: nu,
        output_dir: f.output.dir.clone().unwrap_or_else(|| PathBuf::from("results").join(&f.study.name)),
        histories: f.output.histories,
        file_hash: 0,
        source: path.to_path_buf(),
    })
}

/// A file named in the study, relative to the study file's folder unless absolute.
fn resolve(study: &Path, file: &Path) -> PathBuf {
    if file.is_absolute() {
        file.to_path_buf()
    } else {
        study.parent().unwrap_or(Path::new(".")).join(file)
    }
}

/// Unit plausibility of an explicit vehicle: values that only make sense in another unit.
fn vehicle_units(p: &mut Problems, path: &str, v: &Vehicle) {
    let speed = v.speed_m_per_s;
    if speed.is_finite() && speed > 45.0 {
        let fix = format!("the unit is m/s: {speed} km/h is {:.1} m/s", speed / 3.6);
        p.bad(
            &format!("{path}.speed_m_per_s"),
            format!("{speed} m/s ({:.0} km/h) is faster than any truck", speed * 3.6),
            Some(&fix),
        );
    }
    let q = &v.suspension;
    for (name, value, least, unit) in [
        ("sprung_mass_kg", q.sprung_mass_kg, 50.0, "kg (4.5 t is 4500)"),
        ("unsprung_mass_kg", q.unsprung_mass_kg, 10.0, "kg (0.5 t is 500)"),
        ("suspension_stiffness_n_per_m", q.suspension_stiffness_n_per_m, 1e3, "N/m (1.6 MN/m is 1.6e6)"),
        ("tyre_stiffness_n_per_m", q.tyre_stiffness_n_per_m, 1e4, "N/m (3.5 MN/m is 3.5e6)"),
    ] {
        if value.is_finite() && value > 0.0 && value < least {
            let fix = format!("the unit is {unit}");
            p.bad(
                &format!("{path}.suspension.{name}"),
                format!("{value} is implausibly small for a truck wheel station"),
                Some(&fix),
            );
        }
    }
    let r = match v.tyre {
        crate::vehicle::Tyre::SuperSingle { radius_m }
        | crate::vehicle::Tyre::Single { radius_m }
        | crate::vehicle::Tyre::Dual { radius_m, .. } => radius_m,
    };
    if r.is_finite() && r > 1.0 {
        let fix = format!("the unit is m: {r} mm is {} m", r * 1e-3);
        p.bad(
            &format!("{path}.tyre.radius_m"),
            format!("a contact radius of {r} m is larger than any tyre"),
            Some(&fix),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use toml::Value as V;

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
                .replace("[cases]", "[cases]")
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
