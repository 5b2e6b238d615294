//! The planner: expands a [`StudyPlan`] into realizations with keys and seeds, and generates the
//! random inputs of a replicate.
//!
//! ## Expansion order (pinned by a test)
//!
//! ```text
//! for law in subgrade_laws (study order)        ← outermost
//!   for fleet in fleets (study order)
//!     for replicate in 0..replicates
//!       for case in cases.run (study order)      ← innermost
//! ```
//!
//! The realizations of one (law, fleet, replicate) are contiguous: that **group** holds every
//! case of one replicate, because Eq 18 and Eq 19 compare the cases of one replicate with each
//! other.
//!
//! ## Chunks: the unit of storage, resume and sharding
//!
//! A **chunk** is a block of consecutive replicates of one (law, fleet): its groups share one part
//! file per table and one manifest record. A block holds [`chunk_replicates`] replicates — one
//! while a study has at most [`MAX_BLOCKS`] replicates (then chunk = group, as in wlppm 0.1),
//! more beyond, so that a (law, fleet) never has more than [`MAX_BLOCKS`] chunks: the number of
//! files, manifest records and manifest rewrites stays bounded however many replicates a study
//! has. The block size depends only on the plan, never on threads or shards, so part files are
//! the same for every run layout.
//!
//! ## Seeds and common random numbers
//!
//! A replicate's surface phases and thickness phases come from two separate streams,
//! `rng::stream_seed(study seed, "surface", [replicate])` and `(…, "thickness", [replicate])`.
//! They depend on the replicate only, so every case, law and fleet of one replicate sees the same
//! road and the same thickness field (common random numbers): case 1 and case 3 share the road,
//! cases 2 and 3 the thickness field, and differences between cases are not blurred by sampling
//! noise. No seed depends on thread, shard or run order.

use crate::profile::{self, Levels, ThicknessSpectrum};
use crate::rng::{rng_from_seed, stream_seed};
use crate::simulation::{InstanceConfig, InstanceInputs};
use crate::study::key::RealizationKey;
use crate::study::spec::{CaseDef, ProfileKind, StudyPlan, SurfaceSource, ThicknessKind};
use crate::Result;

/// Name of the surface-phase stream.
pub const SURFACE_STREAM: &str = "surface";
/// Name of the thickness-phase stream.
pub const THICKNESS_STREAM: &str = "thickness";
/// Smallest FFT length for a surface profile: 4096 points (409.6 m at 0.1 m), so wavelengths of
/// several hundred metres are present (paper: "several hundred metres").
pub const MIN_SURFACE_POINTS: usize = 4096;

/// One realization of the study.
#[derive(Debug, Clone, PartialEq)]
pub struct Realization {
    /// Position in the expansion order (0-based).
    pub index: u64,
    /// Its key.
    pub key: RealizationKey,
    /// Index of its subgrade law in the study.
    pub law: usize,
    /// Index of its fleet.
    pub fleet: usize,
    /// Index of its case.
    pub case: usize,
    /// Seed of the surface-phase stream.
    pub surface_seed: u64,
    /// Seed of the thickness-phase stream.
    pub thickness_seed: u64,
}

/// The realizations sharing one (law, fleet, replicate): the unit of work.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// Position among groups (0-based) — also the part-file chunk number.
    pub index: u64,
    /// Subgrade law index.
    pub law: usize,
    /// Fleet index.
    pub fleet: usize,
    /// Replicate number.
    pub replicate: u32,
    /// Its realizations, in case order.
    pub realizations: Vec<Realization>,
}

/// Most chunks of one (law, fleet): beyond this many replicates, chunks hold blocks of several.
pub const MAX_BLOCKS: u32 = 1024;

/// Replicates per chunk: ⌈replicates / [`MAX_BLOCKS`]⌉ (1 up to 1 024 replicates).
pub fn chunk_replicates(plan: &StudyPlan) -> u32 {
    plan.replicates.div_ceil(MAX_BLOCKS).max(1)
}

/// Replicate blocks of one (law, fleet).
pub fn block_count(plan: &StudyPlan) -> u64 {
    u64::from(plan.replicates.div_ceil(chunk_replicates(plan)))
}

/// Number of chunks of a plan: laws × fleets × blocks.
pub fn chunk_count(plan: &StudyPlan) -> u64 {
    plan.laws.len() as u64 * plan.fleets.len() as u64 * block_count(plan)
}

/// A block of consecutive replicates of one (law, fleet): the unit of storage (one part file per
/// table), of the manifest and of sharding.
#[derive(Debug, Clone, PartialEq)]
pub struct Chunk {
    /// Position among chunks (0-based, in expansion order) — the part-file number.
    pub index: u64,
    /// Subgrade law index.
    pub law: usize,
    /// Fleet index.
    pub fleet: usize,
    /// Its replicate block (0-based block number, the same for every law and fleet).
    pub block: u64,
    /// Its groups' numbers, in replicate order.
    pub groups: std::ops::Range<u64>,
}

/// Chunk number `c` (0-based, in expansion order: law, fleet, block).
pub fn chunk(plan: &StudyPlan, c: u64) -> Chunk {
    let blocks = block_count(plan);
    let per_law = plan.fleets.len() as u64 * blocks;
    let law = (c / per_law) as usize;
    let fleet = ((c % per_law) / blocks) as usize;
    let block = c % blocks;
    let b = u64::from(chunk_replicates(plan));
    let reps = u64::from(plan.replicates);
    let first_rep = block * b;
    let last_rep = (first_rep + b).min(reps);
    let base = (law as u64 * plan.fleets.len() as u64 + fleet as u64) * reps;
    Chunk { index: c, law, fleet, block, groups: base + first_rep..base + last_rep }
}

/// Seeds of replicate `r`: (surface, thickness).
pub fn replicate_seeds(study_seed: u64, replicate: u32) -> (u64, u64) {
    let r = replicate.to_string();
    (stream_seed(study_seed, SURFACE_STREAM, &[&r]), stream_seed(study_seed, THICKNESS_STREAM, &[&r]))
}

/// Number of groups of a plan.
pub fn group_count(plan: &StudyPlan) -> u64 {
    plan.laws.len() as u64 * plan.fleets.len() as u64 * u64::from(plan.replicates)
}

/// Number of realizations of a plan.
pub fn realization_count(plan: &StudyPlan) -> u64 {
    group_count(plan) * plan.cases.len() as u64
}

/// Group number `g` (0-based, in expansion order).
pub fn group(plan: &StudyPlan, g: u64) -> Group {
    let reps = u64::from(plan.replicates);
    let per_law = plan.fleets.len() as u64 * reps;
    let law = (g / per_law) as usize;
    let fleet = ((g % per_law) / reps) as usize;
    let replicate = (g % reps) as u32;
    let (surface_seed, thickness_seed) = replicate_seeds(plan.seed, replicate);
    let first = g * plan.cases.len() as u64;
    let realizations = plan
        .cases
        .iter()
        .enumerate()
        .map(|(c, case)| Realization {
            index: first + c as u64,
            key: RealizationKey {
                case: case.name.clone(),
                l2: plan.laws[law].l2,
                l1_mm: plan.laws[law].l1_mm,
                fleet: plan.fleets[fleet].0.clone(),
                replicate,
            },
            law,
            fleet,
            case: c,
            surface_seed,
            thickness_seed,
        })
        .collect();
    Group { index: g, law, fleet, replicate, realizations }
}

/// Every group in expansion order.
pub fn groups(plan: &StudyPlan) -> impl Iterator<Item = Group> + '_ {
    (0..group_count(plan)).map(move |g| group(plan, g))
}

/// Every realization in expansion order.
pub fn realizations(plan: &StudyPlan) -> impl Iterator<Item = Realization> + '_ {
    groups(plan).flat_map(|g| g.realizations)
}

/// The instance configuration of a realization: the study's base with its law, fleet, loads and
/// feedback switches.
pub fn instance_config(plan: &StudyPlan, r: &Realization) -> InstanceConfig {
    let case: &CaseDef = &plan.cases[r.case];
    let mut c = plan.base.clone();
    c.damage.subgrade = plan.laws[r.law];
    c.fleet = plan.fleets[r.fleet].1.clone();
    c.loads = case.loads;
    if let Some(fb) = case.modulus_feedback {
        c.damage.modulus_feedback = fb;
    }
    if let Some(fb) = case.profile_feedback {
        c.damage.profile_feedback = fb;
    }
    c
}

/// The random inputs of one replicate, shared by its cases (common random numbers).
#[derive(Debug, Clone, PartialEq)]
pub struct ReplicateInputs {
    /// Random (or measured) road: lead-in, section, lead-out (m).
    pub road_m: Vec<f64>,
    /// Random thickness levels of the section's sub-sections.
    pub thickness: Levels,
}

/// Generates a replicate's random road (Eq 3, scaled so the section's IRI is the target) and
/// thickness levels (Eq 17, averaged over sub-sections and quantised).
///
/// Plans the spectral syntheses on every call; a study run plans them once with
/// [`InputSynthesis`] (the same numbers).
pub fn replicate_inputs(plan: &StudyPlan, surface_seed: u64, thickness_seed: u64) -> Result<ReplicateInputs> {
    InputSynthesis::new(plan)?.replicate_inputs(plan, surface_seed, thickness_seed)
}

/// The spectral syntheses of a study's random inputs (amplitudes and inverse-FFT plans of the
/// surface and thickness spectra), planned once per study and shared by every replicate: a
/// replicate then only draws its phases and runs the transforms. The thickness field is
/// 131 072 points long (see [`profile::thickness`]), so planning it per replicate cost about as
/// much as a short realization's physics.
#[derive(Debug, Clone)]
pub struct InputSynthesis {
    surface: Option<profile::SpectralSynthesizer>,
    thickness: Option<profile::SpectralSynthesizer>,
}

impl InputSynthesis {
    /// Plans the syntheses a plan's replicates need (none for a measured surface or thickness).
    pub fn new(plan: &StudyPlan) -> Result<InputSynthesis> {
        let sec = plan.base.section;
        let dx = sec.dx_m;
        let surface = match &plan.surface {
            SurfaceSource::Measured { .. } => None,
            SurfaceSource::Random { iri_mm_per_m } => {
                let n = sec.road_points().next_power_of_two().max(MIN_SURFACE_POINTS);
                let spec = profile::SurfaceSpectrum::new((iri_mm_per_m / 7.4e3).powi(2))?;
                Some(profile::SpectralSynthesizer::new(n, dx, |g| spec.psd(g))?)
            }
        };
        let thickness = match &plan.measured_thickness {
            Some(_) => None,
            None => {
                let spectrum = ThicknessSpectrum::from_cov(plan.base.asphalt.thickness_m, plan.thickness.cov)?;
                let n = profile::thickness::DEFAULT_THICKNESS_POINTS;
                Some(profile::SpectralSynthesizer::new(n, dx, |g| spectrum.psd(g))?)
            }
        };
        Ok(InputSynthesis { surface, thickness })
    }

    /// The random inputs of the replicate with these seeds (see [`replicate_inputs`]).
    pub fn replicate_inputs(
        &self,
        plan: &StudyPlan,
        surface_seed: u64,
        thickness_seed: u64,
    ) -> Result<ReplicateInputs> {
        let sec = plan.base.section;
        let dx = sec.dx_m;
        let n_road = sec.road_points();
        let road_m = match (&plan.surface, &self.surface) {
            (SurfaceSource::Measured { road_m, .. }, _) => road_m.clone(),
            (SurfaceSource::Random { iri_mm_per_m }, Some(synth)) => {
                let mut rng = rng_from_seed(surface_seed);
                let mut p = profile::Profile { dx_m: dx, elevation_m: synth.generate(&mut rng) };
                p.elevation_m.truncate(n_road);
                profile::scale_to_iri_window(&mut p, *iri_mm_per_m, sec.lead_in_m, sec.length_m)?;
                p.elevation_m
            }
            (SurfaceSource::Random { .. }, None) => unreachable!("InputSynthesis::new plans a random surface"),
        };
        // A measured thickness (spec: `thickness.thickness_file`) is shared by every replicate.
        if let Some(m) = &plan.measured_thickness {
            return Ok(ReplicateInputs { road_m, thickness: m.levels.clone() });
        }
        let synth = self.thickness.as_ref().expect("InputSynthesis::new plans a random thickness");
        let mean = plan.base.asphalt.thickness_m;
        let mut rng = rng_from_seed(thickness_seed);
        let field = profile::thickness::thickness_field_from(synth, mean, &mut rng)?;
        let th = &plan.thickness;
        let thickness =
            if th.section_mean == profile::SectionMean::Free && th.cov_basis == profile::CovBasis::AllWavelengths {
                field.levels(0.0, sec.length_m, sec.subsection_m, th.levels)?
            } else {
                let pts = profile::apply_section_readings(
                    field.points(0.0, sec.length_m)?,
                    mean,
                    th.cov,
                    th.section_mean,
                    th.cov_basis,
                )?;
                let means = profile::subsection_means(&pts, dx, sec.subsection_m)?;
                profile::quantize_levels(&means, th.levels)?
            };
        Ok(ReplicateInputs { road_m, thickness })
    }
}

/// The inputs of one case from its replicate's random inputs: smooth cases get a flat road,
/// uniform cases the nominal thickness.
pub fn case_inputs(plan: &StudyPlan, case: &CaseDef, rep: &ReplicateInputs) -> InstanceInputs {
    let sec = plan.base.section;
    let road_m = match case.profile {
        ProfileKind::Random => rep.road_m.clone(),
        ProfileKind::Smooth => vec![0.0; sec.road_points()],
    };
    let thickness = match case.thickness {
        ThicknessKind::Random => rep.thickness.clone(),
        ThicknessKind::Uniform => {
            let m = sec.subsections();
            let h = plan.base.asphalt.thickness_m;
            Levels { values: vec![h], index: vec![0; m], means: vec![h; m] }
        }
    };
    InstanceInputs { road_m, thickness }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::spec;
    use std::path::Path;

    const STUDY: &str = r#"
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
[[subgrade_laws]]
l2 = 1
l1_mm = 2.47e-3
[[fleets]]
name = "minor-road"
preset = "minor-road"
[cases]
run = ["0", "1", "2", "3"]
"#;

    fn plan() -> StudyPlan {
        let f = spec::parse(STUDY, Path::new("t.toml")).unwrap();
        spec::validate(&f, Path::new("t.toml")).unwrap()
    }

    #[test]
    fn expansion_order_is_law_fleet_replicate_case() {
        let p = plan();
        let ids: Vec<String> = realizations(&p).map(|r| r.key.id()).collect();
        assert_eq!(ids.len(), 16);
        assert_eq!(realization_count(&p), 16);
        assert_eq!(ids[0], "case=0/l2=3.5/fleet=minor-road/rep=0000");
        assert_eq!(ids[3], "case=3/l2=3.5/fleet=minor-road/rep=0000");
        assert_eq!(ids[4], "case=0/l2=3.5/fleet=minor-road/rep=0001");
        assert_eq!(ids[8], "case=0/l2=1/fleet=minor-road/rep=0000");
        assert_eq!(ids[15], "case=3/l2=1/fleet=minor-road/rep=0001");
        for (i, r) in realizations(&p).enumerate() {
            assert_eq!(r.index, i as u64);
        }
    }

    #[test]
    fn chunks_are_groups_up_to_max_blocks_and_blocks_beyond_covering_every_group_once() {
        let mut p = plan();
        // 2 replicates: one group per chunk, chunk number = group number.
        assert_eq!(chunk_replicates(&p), 1);
        assert_eq!(chunk_count(&p), group_count(&p));
        for c in 0..chunk_count(&p) {
            assert_eq!(chunk(&p, c).groups, c..c + 1);
        }
        // 2 500 replicates: ⌈2500 / 1024⌉ = 3 per block, ⌈2500 / 3⌉ = 834 blocks per law, the
        // last holding 2500 − 833·3 = 1 replicate.
        p.replicates = 2500;
        assert_eq!(chunk_replicates(&p), 3);
        assert_eq!(block_count(&p), 834);
        assert_eq!(chunk_count(&p), 2 * 834);
        let mut seen = Vec::new();
        for c in 0..chunk_count(&p) {
            let ch = chunk(&p, c);
            assert!(ch.groups.end - ch.groups.start <= 3);
            for g in ch.groups.clone() {
                let grp = group(&p, g);
                assert_eq!((grp.law, grp.fleet), (ch.law, ch.fleet), "chunk {c} group {g}");
                assert_eq!(u64::from(grp.replicate) / 3, ch.block);
                seen.push(g);
            }
        }
        assert_eq!(seen, (0..group_count(&p)).collect::<Vec<_>>());
        assert_eq!(chunk(&p, 833).groups, 2499..2500);
        assert_eq!(chunk(&p, 834).law, 1);
    }

    #[test]
    fn seeds_are_shared_by_the_cases_of_a_replicate_and_differ_between_replicates() {
        let p = plan();
        let g0 = group(&p, 0);
        let g1 = group(&p, 1);
        let g2 = group(&p, 2); // law 1, replicate 0
        assert!(g0.realizations.iter().all(|r| r.surface_seed == g0.realizations[0].surface_seed));
        assert_ne!(g0.realizations[0].surface_seed, g1.realizations[0].surface_seed);
        assert_ne!(g0.realizations[0].surface_seed, g0.realizations[0].thickness_seed);
        assert_eq!(g0.realizations[0].surface_seed, g2.realizations[0].surface_seed);
        // Known answer: the seed is a stable function of (study seed, stream, replicate).
        assert_eq!(replicate_seeds(7, 0), (stream_seed(7, "surface", &["0"]), stream_seed(7, "thickness", &["0"])));
    }

    #[test]
    fn replicate_inputs_hit_the_target_iri_and_are_reproducible() {
        let p = plan();
        let (s, t) = replicate_seeds(p.seed, 0);
        let a = replicate_inputs(&p, s, t).unwrap();
        let b = replicate_inputs(&p, s, t).unwrap();
        assert_eq!(a, b);
        let sec = p.base.section;
        let prof = profile::Profile::new(sec.dx_m, a.road_m.clone()).unwrap();
        let iri = profile::iri_window(&prof, sec.lead_in_m, sec.length_m).unwrap();
        assert!((iri - 2.0).abs() < 1e-9, "{iri}");
        assert_eq!(a.thickness.index.len(), sec.subsections());
        assert_eq!(a.thickness.values.len(), 6);
        let case0 = case_inputs(&p, &p.cases[0], &a);
        assert!(case0.road_m.iter().all(|&v| v == 0.0));
        assert_eq!(case0.thickness.values, vec![0.125]);
        let case3 = case_inputs(&p, &p.cases[3], &a);
        assert_eq!(case3.road_m, a.road_m);
    }
}
