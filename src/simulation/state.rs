//! The state-update stage: the section's accumulated damage, its profile and its modulus levels
//! ([`SectionState`]), and how one increment's damage ([`IncrementDamage`]) moves them
//! (docs/model.md §2, "One increment", steps 4–5): the rut is subtracted from the section's
//! profile — the lead-in lowered by the rut at the section entrance and the lead-out by the rut
//! at its exit, so the road stays continuous and no artificial step excites the vehicles — and,
//! with modulus feedback on, each sub-section's level follows its mean fatigue damage (Eq 16),
//! or the mean over `damage.modulus_averaging_m` centred on it.

use crate::damage::{self, LevelPosition, ModulusDegradation};
use crate::{Error, Result};

use super::config::Section;
use super::functions::Blend;

/// One increment's damage per section point, before it is added to the state.
pub(super) struct IncrementDamage {
    /// Miner fatigue damage.
    pub(super) fat: Vec<f64>,
    /// Subgrade rut (m).
    pub(super) rut_s: Vec<f64>,
    /// Asphalt (viscous) rut (m).
    pub(super) rut_a: Vec<f64>,
}

impl IncrementDamage {
    /// Zero damage at `n` points.
    pub(super) fn new(n: usize) -> Self {
        IncrementDamage { fat: vec![0.0; n], rut_s: vec![0.0; n], rut_a: vec![0.0; n] }
    }

    /// Back to zero for the next increment.
    pub(super) fn clear(&mut self) {
        for v in [&mut self.fat, &mut self.rut_s, &mut self.rut_a] {
            v.iter_mut().for_each(|x| *x = 0.0);
        }
    }
}

/// The section's state after the increments so far.
pub(super) struct SectionState {
    /// The road as driven: lead-in, section, lead-out (m, up positive).
    pub(super) road: Vec<f64>,
    pub(super) initial_road: Vec<f64>,
    /// First section sample of `road` (the lead-in's length).
    i0: usize,
    /// Asphalt (viscous) rut per point (m).
    pub(super) rut_a: Vec<f64>,
    /// Subgrade rut per point (m).
    pub(super) rut_s: Vec<f64>,
    /// Miner fatigue damage per point.
    pub(super) fat: Vec<f64>,
    /// Modulus-level position per sub-section (Eq 16).
    pub(super) mod_level: Vec<LevelPosition>,
}

impl SectionState {
    /// The undamaged section of `n` points and `n_sub` sub-sections on `road`, whose section
    /// starts at sample `i0`.
    pub(super) fn new(road: &[f64], i0: usize, n: usize, n_sub: usize) -> Self {
        SectionState {
            road: road.to_vec(),
            initial_road: road.to_vec(),
            i0,
            rut_a: vec![0.0; n],
            rut_s: vec![0.0; n],
            fat: vec![0.0; n],
            mod_level: vec![LevelPosition::default(); n_sub],
        }
    }

    /// The section's part of the road (samples `i0 ..= i0 + n`, the IRI's input).
    pub(super) fn section_road(&self) -> Vec<f64> {
        let (road, i0, n) = (&self.road, self.i0, self.fat.len());
        road[i0..=i0 + n.min(road.len() - i0 - 1)].to_vec()
    }

    /// The section's surface elevation per point.
    pub(super) fn elevation(&self) -> &[f64] {
        &self.road[self.i0..self.i0 + self.fat.len()]
    }

    /// Adds increment `k`'s damage, then updates the profile and (with `feedback`) the modulus
    /// levels; errors if any damage is no longer finite.
    pub(super) fn apply(
        &mut self,
        inc: &IncrementDamage,
        k: u32,
        feedback: Option<(&[Blend], &ModulusDegradation, &Section)>,
    ) -> Result<()> {
        for j in 0..self.fat.len() {
            self.rut_a[j] += inc.rut_a[j];
            self.rut_s[j] += inc.rut_s[j];
            self.fat[j] += inc.fat[j];
        }
        if !self.rut_a.iter().chain(&self.rut_s).chain(&self.fat).all(|v| v.is_finite()) {
            return Err(Error::numerical("damage accumulation", format!("non-finite damage after increment {k}")));
        }
        update_road(&mut self.road, &self.initial_road, self.i0, self.fat.len(), &self.rut_a, &self.rut_s);
        if let Some((blend, deg, sec)) = feedback {
            update_modulus_levels(&mut self.mod_level, &self.fat, blend, deg, sec);
        }
        Ok(())
    }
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

/// Eq 16 feedback: each sub-section's modulus level from the mean fatigue damage of its points,
/// or of the points within `damage.modulus_averaging_m` centred on it
/// ([`damage::averaged_subsection_damage`]).
fn update_modulus_levels(
    levels: &mut [LevelPosition],
    fat: &[f64],
    blend: &[Blend],
    deg: &ModulusDegradation,
    sec: &Section,
) {
    if let Some(length) = deg.averaging_m {
        let per = (sec.subsection_m / sec.dx_m).round() as usize;
        let window = (length / sec.dx_m).round() as usize;
        let mut d = Vec::with_capacity(levels.len());
        damage::averaged_subsection_damage(fat, per, window, &mut d);
        for (level, &d) in levels.iter_mut().zip(&d) {
            *level = deg.position(d);
        }
        return;
    }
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
