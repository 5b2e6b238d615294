//! Study files: the TOML (or JSON) document a user writes, and its validation into an immutable
//! [`StudyPlan`] that nothing downstream re-validates (the ripgrep `LowArgs → HiArgs` pattern).
//!
//! Every table and field is listed, with unit, default and the default's source, in the README's
//! study-file reference; the defaults live here, next to the types. Unknown fields are errors.
//! Parsing stops at the first syntax or type error (serde's nature); the semantic validation
//! after it reports **every** problem at once, each with its field path and the fix.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::aggregate::Criteria;
use crate::climate::Climate;
use crate::damage::{CycleCounting, ModulusDegradation, SubgradeRutLaw};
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
    /// σ/mean over all wavelengths of Eq 17 (DESIGN.md §2 proposal: 0.067, the A500T fit read
    /// at a 250 mm mean).
    pub cov: f64,
    /// Quantisation levels. Paper: 6.
    pub levels: usize,
}

impl Default for ThicknessSpec {
    fn default() -> Self {
        ThicknessSpec { cov: 0.067, levels: 6 }
    }
}

/// `[traffic]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrafficSpec {
    /// Passes per year of the whole fleet (DESIGN.md §2 proposal: 75 000).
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
    /// Last term of log10 k1 in Eq 11 (DESIGN.md §2: −40.7, LR1132; the paper prints −46.06).
    pub fatigue_constant: f64,
    /// "peak" (paper) or "rainflow".
    pub cycle_counting: CycleCounting,
    /// Asphalt modulus degradation feedback (Eq 16) on or off.
    pub modulus_feedback: bool,
    /// (E/E0)_c of Eq 16. Paper: 0.2.
    pub modulus_residual_ratio: f64,
    /// Modulus levels from 1 down to (E/E0)_c. Paper: 9.
    pub modulus_levels: usize,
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
            viscous_method: ViscousMethod::ElasticViscousAnalogy,
        }
    }
}

/// `[[fleets]]`: a preset or an explicit list of vehicles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FleetSpec {
    /// Fleet name (keys, tables).
    pub name: String,
    /// "minor-road" or "simplified-case" (DESIGN.md §2).
    #[serde(default)]
    pub preset: Option<String>,
    /// Explicit vehicles (instead of a preset).
    #[serde(default)]
    pub vehicles: Option<Vec<Vehicle>>,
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
    /// Numerical settings.
    pub numerics: NumericsSpec,
    /// Default output directory.
    pub output_dir: PathBuf,
    /// FNV-1a hash of the study file's bytes (recorded in manifests).
    pub file_hash: u64,
    /// The study file it came from.
    pub source: PathBuf,
}

/// Largest number of realizations a study may expand to (a typo guard, like hyperfine's cap).
pub const MAX_REALIZATIONS: u64 = 1_000_000;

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

/// Reads, parses and validates a study file (TOML, or JSON when the name ends in `.json`).
pub fn load(path: &Path) -> Result<StudyPlan> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let text = String::from_utf8(bytes.clone()).map_err(|_| {
        Error::input(path.display().to_string(), "(file)", "is not UTF-8 text", Some("save the study file as UTF-8"))
    })?;
    let file = parse(&text, path)?;
    let mut plan = validate(&file, path)?;
    plan.file_hash = fnv1a64(&bytes);
    Ok(plan)
}

/// Parses study-file text; `path` names the source in errors and picks JSON for `.json`.
pub fn parse(text: &str, path: &Path) -> Result<StudyFile> {
    let src = path.display().to_string();
    let is_json = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"));
    if is_json {
        serde_json::from_str(text).map_err(|e| {
            Error::input(src, format!("line {} column {}", e.line(), e.column()), e.to_string(), Some("see the study-file reference in the README"))
        })
    } else {
        toml::from_str(text).map_err(|e| {
            let loc = e
                .span()
                .map(|s| {
                    let line = text[..s.start.min(text.len())].matches('\n').count() + 1;
                    format!("line {line}")
                })
                .unwrap_or_else(|| "(document)".into());
            Error::input(src, loc, e.message().replace('\n', " "), Some("see the study-file reference in the README"))
        })
    }
}

/// Validates a parsed study file, reporting every problem at once.
pub fn validate(f: &StudyFile, path: &Path) -> Result<StudyPlan> {
    let src = path.display().to_string();
    let mut p = Problems { src: src.clone(), errs: Vec::new() };
    let finite_pos = |v: f64| v.is_finite() && v > 0.0;

    // [study]
    if f.study.name.trim().is_empty() || f.study.name.contains(['/', '\\']) {
        p.bad("study.name", format!("must be a non-empty name without slashes, got {:?}", f.study.name), None);
    }
    if f.study.replicates == 0 {
        p.bad("study.replicates", "must be ≥ 1".into(), Some("the paper used one realization; 100+ gives confidence intervals"));
    }

    // [section]
    let s = f.section;
    if !finite_pos(s.dx_m) || s.dx_m > 1.0 {
        p.bad("section.dx_m", format!("must be in (0, 1] m, got {}", s.dx_m), Some("the paper uses 0.1"));
    }
    if !finite_pos(s.length_m) || (s.dx_m > 0.0 && s.length_m < 20.0 * s.dx_m) {
        p.bad("section.length_m", format!("must be ≥ 20·dx, got {}", s.length_m), None);
    }
    if !finite_pos(s.subsection_m) || s.subsection_m < s.dx_m || s.subsection_m > s.length_m {
        p.bad("section.subsection_m", format!("must be between dx and the section length, got {}", s.subsection_m), Some("the paper uses 0.5"));
    }
    if !(s.lead_in_m.is_finite() && s.lead_in_m >= 20.0) {
        p.bad("section.lead_in_m", format!("must be ≥ 20 m so the vehicle dynamics settle, got {}", s.lead_in_m), Some("200 m is ample"));
    }
    if !(s.lead_out_m.is_finite() && s.lead_out_m >= 5.0) {
        p.bad("section.lead_out_m", format!("must be ≥ 5 m (the influence functions' reach), got {}", s.lead_out_m), None);
    }
    if s.dx_m > 0.0 && s.subsection_m > 0.0 {
        let ratio = s.subsection_m / s.dx_m;
        if (ratio - ratio.round()).abs() > 1e-6 {
            p.bad("section.subsection_m", format!("must be a whole number of point spacings, got {} / {}", s.subsection_m, s.dx_m), None);
        }
    }

    // [pavement]
    let a = &f.pavement.asphalt;
    if !(finite_pos(a.thickness_mm) && a.thickness_mm <= 1000.0) {
        p.bad("pavement.asphalt.thickness_mm", format!("must be in (0, 1000] mm, got {}", a.thickness_mm), None);
    }
    if !(a.poisson > 0.0 && a.poisson <= 0.5) {
        p.bad("pavement.asphalt.poisson", format!("must be in (0, 0.5], got {}", a.poisson), None);
    }
    let mix = MixDesign { initial_penetration: a.initial_penetration, binder_volume_percent: a.binder_volume_percent, air_voids_percent: a.air_voids_percent };
    for (field, problem) in mix.problems() {
        p.bad(&format!("pavement.asphalt.{field}"), problem, None);
    }
    if a.ageing && !(a.ageing_lambda_c2_per_h.is_finite() && a.ageing_lambda_c2_per_h >= 0.0 && a.ageing_lambda_c2_per_h < 1.0) {
        p.bad("pavement.asphalt.ageing_lambda_c2_per_h", format!("must be in [0, 1) °C²/h, got {}", a.ageing_lambda_c2_per_h), Some("the paper uses 1.65e-3"));
    }
    let g = f.pavement.granular;
    if !(g.thickness_mm.is_finite() && g.thickness_mm >= 0.0 && g.thickness_mm <= 2000.0) {
        p.bad("pavement.granular.thickness_mm", format!("must be in [0, 2000] mm, got {}", g.thickness_mm), None);
    }
    if !finite_pos(g.modulus_mpa) {
        p.bad("pavement.granular.modulus_mpa", format!("must be > 0, got {}", g.modulus_mpa), None);
    }
    if !(g.poisson > 0.0 && g.poisson <= 0.5) {
        p.bad("pavement.granular.poisson", format!("must be in (0, 0.5], got {}", g.poisson), None);
    }
    let sg = f.pavement.subgrade;
    if !(finite_pos(sg.cbr_percent) && sg.cbr_percent <= 100.0) {
        p.bad("pavement.subgrade.cbr_percent", format!("must be in (0, 100] %, got {}", sg.cbr_percent), None);
    }
    if !(sg.poisson > 0.0 && sg.poisson <= 0.5) {
        p.bad("pavement.subgrade.poisson", format!("must be in (0, 0.5], got {}", sg.poisson), None);
    }

    // [surface] and [thickness]
    let sf = &f.surface;
    if !(sf.initial_iri_mm_per_m.is_finite() && sf.initial_iri_mm_per_m > 0.0 && sf.initial_iri_mm_per_m <= 20.0) {
        p.bad("surface.initial_iri_mm_per_m", format!("must be in (0, 20] mm/m, got {}", sf.initial_iri_mm_per_m), Some("2 is a new principal road, 3 the paper's minor road"));
    }
    let th = &f.thickness;
    if !(th.cov.is_finite() && (0.0..0.3).contains(&th.cov)) {
        p.bad("thickness.cov", format!("must be in [0, 0.3), got {}", th.cov), Some("the A500T fit gives 0.067"));
    }
    if th.levels == 0 || th.levels > 100 {
        p.bad("thickness.levels", format!("must be in 1 … 100, got {}", th.levels), Some("the paper uses 6"));
    }

    // [climate]
    for (field, problem) in f.climate.problems() {
        p.bad(&format!("climate.{field}"), problem, None);
    }

    // [traffic]
    let t = f.traffic;
    if !(finite_pos(t.passes_per_year) && t.passes_per_year < 1e9) {
        p.bad("traffic.passes_per_year", format!("must be in (0, 1e9), got {}", t.passes_per_year), None);
    }
    if !(finite_pos(t.horizon_passes) && t.horizon_passes < 1e12) {
        p.bad("traffic.horizon_passes", format!("must be in (0, 1e12), got {}", t.horizon_passes), None);
    }
    let increments = match (t.increment_months, t.increments) {
        (Some(m), None) if m >= 1 => Some(Increments::Months(m)),
        (None, Some(n)) if n >= 1 => Some(Increments::Count(n)),
        (Some(_), Some(_)) => {
            p.bad("traffic.increment_months", "give either increment_months or increments, not both".into(), None);
            None
        }
        (None, None) => {
            p.bad("traffic.increment_months", "missing: give increment_months (e.g. 1) or increments (e.g. 80)".into(), None);
            None
        }
        _ => {
            p.bad("traffic.increments", "must be ≥ 1".into(), None);
            None
        }
    };
    if let Some(inc) = increments {
        let count = match inc {
            Increments::Months(m) if finite_pos(t.passes_per_year) => (t.horizon_passes / (t.passes_per_year * f64::from(m) / 12.0)).ceil(),
            Increments::Count(n) => f64::from(n),
            _ => 0.0,
        };
        if count > 100_000.0 {
            p.bad("traffic.horizon_passes", format!("gives {count} increments, more than 100 000"), Some("use longer increments or a shorter horizon"));
        }
    }

    // [damage]
    let d = f.damage;
    if !(d.fatigue_constant.is_finite() && (-100.0..0.0).contains(&d.fatigue_constant)) {
        p.bad("damage.fatigue_constant", format!("must be in (−100, 0), got {}", d.fatigue_constant), Some("−40.7 (LR1132) or the printed −46.06"));
    }
    if !(d.modulus_residual_ratio > 0.0 && d.modulus_residual_ratio <= 1.0) {
        p.bad("damage.modulus_residual_ratio", format!("must be in (0, 1], got {}", d.modulus_residual_ratio), Some("the paper uses 0.2"));
    }
    if d.modulus_levels == 0 || d.modulus_levels > 100 {
        p.bad("damage.modulus_levels", format!("must be in 1 … 100, got {}", d.modulus_levels), Some("the paper uses 9"));
    }

    // [criteria]
    if let Err(e) = f.criteria.validate(&src, "criteria") {
        p.absorb(e);
    }

    // [[subgrade_laws]]
    if f.subgrade_laws.is_empty() {
        p.bad("subgrade_laws", "needs at least one [[subgrade_laws]] entry".into(), Some("e.g. l2 = 3.5, l1_mm = 4.63e6"));
    }
    for (i, law) in f.subgrade_laws.iter().enumerate() {
        if !(finite_pos(law.l2) && law.l2 <= 20.0) {
            p.bad(&format!("subgrade_laws[{i}].l2"), format!("must be in (0, 20], got {}", law.l2), None);
        }
        if !finite_pos(law.l1_mm) {
            p.bad(&format!("subgrade_laws[{i}].l1_mm"), format!("must be > 0, got {}", law.l1_mm), None);
        }
        if f.subgrade_laws[..i].iter().any(|o| o.l2 == law.l2) {
            p.bad(&format!("subgrade_laws[{i}].l2"), format!("duplicate L2 = {}", law.l2), Some("each L2 value may appear once"));
        }
    }

    // [[fleets]]
    if f.fleets.is_empty() {
        p.bad("fleets", "needs at least one [[fleets]] entry".into(), Some("e.g. name = \"minor-road\", preset = \"minor-road\""));
    }
    let mut fleets = Vec::new();
    for (i, fs) in f.fleets.iter().enumerate() {
        let path = format!("fleets[{i}]");
        if fs.name.trim().is_empty() || fs.name.contains(['/', '\\', '=']) {
            p.bad(&format!("{path}.name"), format!("must be a non-empty name without / \\ =, got {:?}", fs.name), None);
        }
        if f.fleets[..i].iter().any(|o| o.name == fs.name) {
            p.bad(&format!("{path}.name"), format!("duplicate fleet name {:?}", fs.name), None);
        }
        let fleet = match (&fs.preset, &fs.vehicles) {
            (Some(preset), None) => match preset.as_str() {
                "minor-road" => Some(Fleet::minor_road()),
                "simplified-case" => Some(Fleet::simplified_case()),
                other => {
                    p.bad(&format!("{path}.preset"), format!("unknown preset {other:?}"), Some("use \"minor-road\" or \"simplified-case\", or list vehicles"));
                    None
                }
            },
            (None, Some(v)) => Some(Fleet { vehicles: v.clone() }),
            _ => {
                p.bad(&format!("{path}"), "give exactly one of `preset` and `vehicles`".into(), None);
                None
            }
        };
        if let Some(fleet) = fleet {
            if let Err(e) = fleet.validate(&src, &format!("{path}.vehicles")) {
                p.absorb(e);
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
            p.bad(&format!("cases.custom[{i}].name"), format!("must be a non-empty name without / \\ =, got {:?}", c.name), None);
        }
        if CaseDef::paper(&c.name).is_some() {
            p.bad(&format!("cases.custom[{i}].name"), format!("{:?} is one of the paper's cases", c.name), Some("choose another name"));
        }
        if f.cases.custom[..i].iter().any(|o| o.name == c.name) {
            p.bad(&format!("cases.custom[{i}].name"), format!("duplicate case name {:?}", c.name), None);
        }
    }
    for (i, name) in f.cases.run.iter().enumerate() {
        if f.cases.run[..i].contains(name) {
            p.bad(&format!("cases.run[{i}]"), format!("case {name:?} listed twice"), None);
            continue;
        }
        match f.cases.custom.iter().find(|c| &c.name == name).cloned().or_else(|| CaseDef::paper(name)) {
            Some(c) => cases.push(c),
            None => p.bad(&format!("cases.run[{i}]"), format!("unknown case {name:?}"), Some("use \"0\"–\"3\" or define it under [[cases.custom]]")),
        }
    }

    // [output] and [numerics]
    if let Some((i, v)) = f.output.snapshot_passes.iter().enumerate().find(|(_, v)| !(v.is_finite() && **v >= 0.0)) {
        p.bad(&format!("output.snapshot_passes[{i}]"), format!("must be a pass count ≥ 0, got {v}"), None);
    }
    let nu = f.numerics;
    if !(1..=4096).contains(&nu.vehicle_substeps) {
        p.bad("numerics.vehicle_substeps", format!("must be in 1 … 4096, got {}", nu.vehicle_substeps), None);
    }
    if !(4..=64).contains(&nu.table_thickness_nodes) {
        p.bad("numerics.table_thickness_nodes", format!("must be in 4 … 64, got {}", nu.table_thickness_nodes), None);
    }
    if !(4..=128).contains(&nu.table_modulus_nodes) {
        p.bad("numerics.table_modulus_nodes", format!("must be in 4 … 128, got {}", nu.table_modulus_nodes), None);
    }

    // Size cap.
    let count = u64::from(f.study.replicates) * f.subgrade_laws.len() as u64 * f.fleets.len() as u64 * f.cases.run.len() as u64;
    if count > MAX_REALIZATIONS {
        p.bad("study.replicates", format!("the study expands to {count} realizations, more than {MAX_REALIZATIONS}"), Some("lower the replicate count or split the study"));
    }

    // Measured surface.
    let section = Section { length_m: s.length_m, dx_m: s.dx_m, subsection_m: s.subsection_m, lead_in_m: s.lead_in_m, lead_out_m: s.lead_out_m };
    let surface = match &sf.profile_file {
        None => Some(SurfaceSource::Random { iri_mm_per_m: sf.initial_iri_mm_per_m }),
        Some(file) => {
            let resolved = if file.is_absolute() { file.clone() } else { path.parent().unwrap_or(Path::new(".")).join(file) };
            match crate::profile::io::read_profile(&resolved, sf.profile_channel) {
                Err(e) => {
                    p.errs.push(Error::input(&src, "surface.profile_file", e.to_string(), Some("check the path (relative to the study file) and the file's format")));
                    None
                }
                Ok(prof) => {
                    let need = section.road_points();
                    if (prof.dx_m - s.dx_m).abs() > 1e-6 * s.dx_m {
                        p.errs.push(Error::input(&src, "surface.profile_file", format!("{}: spacing {} m differs from section.dx_m = {} m", resolved.display(), prof.dx_m, s.dx_m), Some("resample the profile or set section.dx_m to its spacing")));
                        None
                    } else if prof.len() < need {
                        p.errs.push(Error::input(&src, "surface.profile_file", format!("{}: {} samples, but lead-in + section + lead-out need {need}", resolved.display(), prof.len()), Some("use a longer profile or shorten section.lead_in_m")));
                        None
                    } else {
                        Some(SurfaceSource::Measured { road_m: prof.elevation_m[..need].to_vec(), path: resolved })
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
        traffic: Traffic { passes_per_year: t.passes_per_year, horizon_passes: t.horizon_passes, increments: increments.expect("validated") },
        damage: DamageModel {
            fatigue_constant: d.fatigue_constant,
            cycle_counting: d.cycle_counting,
            subgrade: f.subgrade_laws[0],
            degradation: ModulusDegradation { residual_ratio: d.modulus_residual_ratio, levels: d.modulus_levels },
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
        numerics: nu,
        output_dir: f.output.dir.clone().unwrap_or_else(|| PathBuf::from("results").join(&f.study.name)),
        file_hash: 0,
        source: path.to_path_buf(),
    })
}
