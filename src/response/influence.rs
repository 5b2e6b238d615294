//! Influence functions along the wheel path (docs/model.md §2, "Tyres and response points" and
//! "Asphalt viscous rut").
//!
//! For an asphalt layer of thickness h and modulus E over fixed lower layers, and a tyre whose
//! circles share one wheel force F, the quasi-static response at a point of the wheel path at
//! longitudinal offset s = x_point − x_load is F·I(s). Per newton of wheel force (each circle
//! carries its `load_fraction`, pressure fraction·1e-6/(π a²) MPa) we tabulate:
//!
//! * `asphalt_strain` — ε_xx (longitudinal, direction of travel) at the bottom of the asphalt
//!   (layer 0 at z = h), tension positive, per N. For a dual the response line runs under the
//!   first circle; the second circle's (ε_r, ε_θ) at distance ρ = √(s² + y²) becomes
//!   ε_xx = ε_r cos²φ + ε_θ sin²φ, cos φ = s/ρ (done by the solver's Cartesian superposition).
//! * `subgrade_strain` — the vertical strain at the top of the subgrade (the half-space at
//!   z = h + Σ lower thicknesses) as a **compressive strain: positive in compression**, i.e.
//!   −ε_z in the crate's tension-positive convention, per N.
//! * `viscous` — λ·I_v, where I_v is the rate of permanent vertical surface deflection (m/s per N,
//!   downward positive) and λ the asphalt's extensional viscosity λ_a (MPa·s, Eq 14): divide by
//!   λ_a to get I_v. Two methods ([`ViscousMethod`]):
//!   - `RigidBaseAnalogy` (default, docs/model.md §2): the elastic–viscous analogy — the asphalt layer
//!     with "modulus" λ and ν = 0.499 bonded to a rigid base (u_z = u_r = 0 at z = h), the lower
//!     layers' permanent deformation being Eq 15's business. For one layer on a rigid base every
//!     response scales exactly as 1/λ, so λ·I_v depends on h only (solved with λ = 1 MPa·s).
//!   - `StressIntegral`: I_v = −(1/λ)∫₀^h [σ_z − ½(σ_r + σ_θ)] dz under the elastic stresses of the
//!     real structure (h, E over the lower layers), i.e. the vertical strain rate of an
//!     incompressible Newtonian asphalt (Trouton viscosity λ) integrated over its depth; the depth
//!     integral is analytic in the transformed domain (checked against a depth quadrature of the
//!     field stresses). λ·I_v then depends on h and E. **Caveat:** over an elastic half-space this
//!     function has a slowly decaying negative tail (≈ −1/s: on the 250 mm reference pavement
//!     −0.24 % of its peak at 4 m, −0.085 % at 10 m, −0.037 % at 20 m), so Σ I_v·dx keeps falling
//!     with the length (logarithmically): the rut of this option depends on the length cap
//!     (reference pavement, 20.75 M passes: 7.6 mm at 4 m, 7.3 mm at 6 m). The default analogy
//!     has no such tail.
//!
//! The viscous rut of one pass at speed V is Δw(x) = (1/V)·Σ_ξ F(ξ)·I_v(x − ξ)·dx (damage.rs).
//!
//! **Storage.** Every function is symmetric in s for all three tyre types (the dual's second
//! circle sits beside the response line, not along it), so only the half k ≥ 0 is stored:
//! `values[k]` is the response at s = ±k·dx.
//!
//! **Length rule.** Each quantity is computed out to `max_length_m` (default 4 m) and cut after
//! the last offset whose |I| is at least a threshold times the peak |I|, plus two offsets (so the
//! last two stored values are below the threshold); if it never decays that far, the 4 m cap
//! applies. Default threshold 1e-4 (`decay_threshold`). λ·I_v decays exponentially (one layer on
//! a rigid base; cut at ≈ 2 m) and its integral Σ I_v·dx is what the rut uses — the cut changes
//! it by < 0.1 % (tested). The two strains, whose peaks (and, for rainflow, ranges) are what the
//! damage laws use, have long algebraic tails over a soft subgrade (on the 250 mm reference
//! pavement ε_xx is −0.7 % of its peak at 6 m and still −0.1 % at 11 m; the subgrade strain turns
//! tensile beyond ≈ 3.3 m, −0.66 % at 4 m, −0.04 % at 10 m), so for them the length cap applies.
//! The cut keeps the main lobe and the opposite-sign lobe (the extreme values of I are unchanged
//! to < 0.1 % of the peak, and peak responses under a dynamic force are unchanged — tested), but
//! Σ|I| of the strains is *not* converged at 4 m, and nothing downstream should integrate them.

use super::solver::{Base, BesselCache, FieldPoint, Layer, PlacedLoad, Quadrature, Structure, Work};
use crate::vehicle::Tyre;
use crate::{Error, Result};
use std::f64::consts::PI;

/// Source name in input errors.
const SOURCE: &str = "influence functions";

/// Poisson's ratio of the asphalt in the elastic–viscous analogy (docs/model.md §2: 0.5, use 0.499).
pub const VISCOUS_POISSON: f64 = 0.499;

/// How the viscous surface-deflection rate I_v is obtained (study files: `damage.viscous_method`
/// = "elastic-viscous-analogy" or "deviator-integral").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum ViscousMethod {
    /// Asphalt with modulus λ_a and ν = 0.499 on a rigid base (default).
    #[default]
    #[serde(rename = "elastic-viscous-analogy")]
    RigidBaseAnalogy,
    /// Depth integral of [σ_z − ½(σ_r+σ_θ)]/λ_a under the elastic stresses (its line integral
    /// depends on the length cap; see the module documentation).
    #[serde(rename = "deviator-integral")]
    StressIntegral,
}

/// Where across a dual tyre the subgrade strain is read (study files:
/// `damage.subgrade_strain_position`). The paper says only "the vertical compressive strain at the
/// top of the subgrade"; under a dual the strain is largest midway between the tyres on a soft
/// subgrade (the two circles' strains add), under a tyre on a stiff one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum StrainPosition {
    /// Under the first circle, on the response line (the reading so far; default).
    #[default]
    #[serde(rename = "under-tyre")]
    UnderTyre,
    /// Midway between a dual's circles (the same as under the tyre for a single tyre).
    #[serde(rename = "between-tyres")]
    BetweenTyres,
}

/// Everything fixed for a study: layers below the asphalt, asphalt ν, tyre, spacing, method.
#[derive(Debug, Clone, PartialEq)]
pub struct InfluenceSetup {
    /// Finite layers below the asphalt, top down (e.g. the granular sub-base).
    pub lower_layers: Vec<Layer>,
    /// Subgrade (half-space) modulus, MPa.
    pub subgrade_modulus_mpa: f64,
    /// Subgrade Poisson's ratio.
    pub subgrade_poisson: f64,
    /// Asphalt Poisson's ratio (elastic responses).
    pub asphalt_poisson: f64,
    /// Tyre configuration (circles, load fractions).
    pub tyre: Tyre,
    /// Offset spacing (m): the profile spacing.
    pub dx_m: f64,
    /// Viscous method.
    pub viscous_method: ViscousMethod,
    /// Where across the tyre the subgrade strain is read.
    pub subgrade_position: StrainPosition,
    /// Longest influence function kept (m): the length cap.
    pub max_length_m: f64,
    /// Relative level (of the peak |I|) below which tails are cut (see the module doc).
    pub decay_threshold: f64,
    /// Hankel quadrature settings.
    pub quadrature: Quadrature,
}

impl InfluenceSetup {
    /// The paper's lower layers (granular 200 mm, 100 MPa, ν 0.3; subgrade ν 0.4) with the
    /// subgrade modulus `subgrade_mpa` (Eq 9: 10·CBR), asphalt ν 0.4, 0.1 m spacing and defaults.
    pub fn paper(subgrade_mpa: f64, tyre: Tyre) -> Self {
        InfluenceSetup {
            lower_layers: vec![Layer { thickness_m: 0.2, modulus_mpa: 100.0, poisson: 0.3 }],
            subgrade_modulus_mpa: subgrade_mpa,
            subgrade_poisson: 0.4,
            asphalt_poisson: 0.4,
            tyre,
            dx_m: 0.1,
            viscous_method: ViscousMethod::RigidBaseAnalogy,
            subgrade_position: StrainPosition::UnderTyre,
            max_length_m: 4.0,
            decay_threshold: 1e-4,
            quadrature: Quadrature::default(),
        }
    }

    /// Checks the setup (tyre geometry, spacing, lengths; layers are checked when solving).
    pub fn validate(&self) -> Result<()> {
        self.tyre.validate().map_err(|p| Error::input(SOURCE, "tyre", p, None))?;
        if !(self.dx_m.is_finite() && self.dx_m > 0.0) {
            return Err(Error::input(SOURCE, "dx_m", format!("must be > 0, got {}", self.dx_m), None));
        }
        if !(self.max_length_m.is_finite() && self.max_length_m >= self.dx_m) {
            return Err(Error::input(
                SOURCE,
                "max_length_m",
                format!("must be ≥ dx_m, got {}", self.max_length_m),
                None,
            ));
        }
        if !(self.decay_threshold > 0.0 && self.decay_threshold < 1.0) {
            return Err(Error::input(
                SOURCE,
                "decay_threshold",
                format!("must be in (0, 1), got {}", self.decay_threshold),
                None,
            ));
        }
        Ok(())
    }

    /// Number of offsets k = 0..n at the probe length.
    pub fn probe_len(&self) -> usize {
        (self.max_length_m / self.dx_m).floor() as usize + 1
    }

    /// The elastic structure: asphalt (h, E, ν_a) over the lower layers and the subgrade.
    pub fn elastic_structure(&self, h_m: f64, e_mpa: f64) -> Result<Structure> {
        let mut layers = vec![Layer { thickness_m: h_m, modulus_mpa: e_mpa, poisson: self.asphalt_poisson }];
        layers.extend_from_slice(&self.lower_layers);
        Structure::new(
            layers,
            Base::HalfSpace { modulus_mpa: self.subgrade_modulus_mpa, poisson: self.subgrade_poisson },
        )
    }

    /// The viscous-analogy structure: one layer of "modulus" 1 MPa·s, ν = 0.499, on a rigid base.
    pub fn viscous_structure(&self, h_m: f64) -> Result<Structure> {
        Structure::new(vec![Layer { thickness_m: h_m, modulus_mpa: 1.0, poisson: VISCOUS_POISSON }], Base::Rigid)
    }

    /// The tyre's circles as loads of 1 N in total, centred at x = 0 (y = lateral offset).
    pub fn unit_loads(&self) -> Vec<PlacedLoad> {
        self.tyre
            .circles()
            .iter()
            .map(|c| PlacedLoad {
                x_m: 0.0,
                y_m: c.lateral_m,
                radius_m: c.radius_m,
                pressure_mpa: c.load_fraction * 1e-6 / (PI * c.radius_m * c.radius_m),
            })
            .collect()
    }

    fn line(&self, n: usize, z: f64, layer: usize) -> impl Iterator<Item = FieldPoint> + '_ {
        self.line_at(n, 0.0, z, layer)
    }

    fn line_at(&self, n: usize, y: f64, z: f64, layer: usize) -> impl Iterator<Item = FieldPoint> + '_ {
        (0..n).map(move |k| FieldPoint { x_m: k as f64 * self.dx_m, y_m: y, z_m: z, layer })
    }

    /// Lateral offset (m) of the subgrade strain's line from the response line.
    pub fn subgrade_lateral_m(&self) -> f64 {
        match self.subgrade_position {
            StrainPosition::UnderTyre => 0.0,
            StrainPosition::BetweenTyres => {
                let c = self.tyre.circles();
                let (lo, hi) = c.iter().fold((0.0f64, 0.0f64), |(a, b), c| (a.min(c.lateral_m), b.max(c.lateral_m)));
                0.5 * (lo + hi)
            }
        }
    }

    /// The two elastic functions (asphalt strain, subgrade compressive strain) with `na`, `ns`
    /// offsets, untruncated.
    pub fn elastic_raw(&self, h_m: f64, e_mpa: f64, na: usize, ns: usize) -> Result<(Vec<f64>, Vec<f64>, Work)> {
        self.elastic_raw_cached(h_m, e_mpa, na, ns, None)
    }

    /// [`Self::elastic_raw`] with the Bessel values of `cache` (see [`BesselCache`]): the same
    /// numbers; for a series of moduli at one thickness they are computed once.
    pub fn elastic_raw_cached(
        &self,
        h_m: f64,
        e_mpa: f64,
        na: usize,
        ns: usize,
        cache: Option<&mut BesselCache>,
    ) -> Result<(Vec<f64>, Vec<f64>, Work)> {
        let s = self.elastic_structure(h_m, e_mpa)?;
        let sub_layer = s.layer_count() - 1;
        let z_sub = s.top_of(sub_layer);
        let y_sub = self.subgrade_lateral_m();
        let pts: Vec<FieldPoint> = self.line(na, h_m, 0).chain(self.line_at(ns, y_sub, z_sub, sub_layer)).collect();
        let sol = s.solve_loads_cached(&self.unit_loads(), &pts, &self.quadrature, cache)?;
        let asphalt = sol.responses[..na].iter().map(|r| r.eps_xx).collect();
        let subgrade = sol.responses[na..].iter().map(|r| -r.eps_zz).collect();
        Ok((asphalt, subgrade, sol.work))
    }

    /// λ·I_v with `nv` offsets, untruncated (m·MPa per N; m/s per N at λ = 1 MPa·s). For the
    /// rigid-base analogy `e_mpa` is not used.
    pub fn viscous_raw(&self, h_m: f64, e_mpa: f64, nv: usize) -> Result<(Vec<f64>, Work)> {
        match self.viscous_method {
            ViscousMethod::RigidBaseAnalogy => {
                let s = self.viscous_structure(h_m)?;
                let pts: Vec<FieldPoint> = self.line(nv, 0.0, 0).collect();
                let sol = s.solve_loads(&self.unit_loads(), &pts, &self.quadrature)?;
                Ok((sol.responses.iter().map(|r| r.u_z).collect(), sol.work))
            }
            ViscousMethod::StressIntegral => {
                let s = self.elastic_structure(h_m, e_mpa)?;
                let xy: Vec<(f64, f64)> = (0..nv).map(|k| (k as f64 * self.dx_m, 0.0)).collect();
                let sol = s.top_layer_deviator_integral(&self.unit_loads(), &xy, &self.quadrature)?;
                Ok((sol.responses.iter().map(|d| -d).collect(), sol.work))
            }
        }
    }

    /// All three influence functions, each computed to the probe length and cut by the length
    /// rule of the module documentation.
    pub fn compute(&self, h_m: f64, e_mpa: f64) -> Result<InfluenceFunctions> {
        self.validate()?;
        let n = self.probe_len();
        let (mut a, mut s, mut work) = self.elastic_raw(h_m, e_mpa, n, n)?;
        let (mut v, w) = self.viscous_raw(h_m, e_mpa, n)?;
        work += w;
        a.truncate(decay_length(&a, self.decay_threshold));
        s.truncate(decay_length(&s, self.decay_threshold));
        v.truncate(decay_length(&v, self.decay_threshold));
        Ok(InfluenceFunctions { dx_m: self.dx_m, asphalt_strain: a, subgrade_strain: s, viscous: v, work })
    }
}

/// The length rule: one past the last index with |I| ≥ threshold·max|I|, plus two, capped at
/// the available length.
pub fn decay_length(values: &[f64], threshold: f64) -> usize {
    let peak = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let last = values.iter().rposition(|v| v.abs() >= threshold * peak).unwrap_or(0);
    (last + 3).min(values.len())
}

/// Half influence functions per newton of wheel force (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct InfluenceFunctions {
    /// Offset spacing (m): `values[k]` applies at s = ±k·dx.
    pub dx_m: f64,
    /// ε_xx at the bottom of the asphalt per N (tension positive).
    pub asphalt_strain: Vec<f64>,
    /// Vertical compressive strain at the top of the subgrade per N (compression positive).
    pub subgrade_strain: Vec<f64>,
    /// λ·I_v: viscosity times the surface deflection rate, m·MPa per N (divide by λ_a in MPa·s
    /// to get m/s per N).
    pub viscous: Vec<f64>,
    /// Solver work spent.
    pub work: Work,
}

impl InfluenceFunctions {
    /// Σ over the full (two-sided) line, `dx·(half[0] + 2 Σ_{k≥1} half[k])` — the integral ∫I ds.
    pub fn line_integral(dx: f64, half: &[f64]) -> f64 {
        dx * (half.first().copied().unwrap_or(0.0) + 2.0 * half.iter().skip(1).sum::<f64>())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decay_length_keeps_two_offsets_below_threshold() {
        let v = [1.0, 0.5, 0.1, 1e-3, 1e-5, 1e-6, 1e-7, 1e-8];
        assert_eq!(decay_length(&v, 1e-4), 6);
        assert_eq!(decay_length(&v, 1e-2), 5);
        assert_eq!(decay_length(&v[..4], 1e-4), 4);
    }

    /// Between the tyres of a dual the subgrade strain of the two circles adds: on the minor
    /// road's structure (125 mm at 3 000 MPa over 200 mm of 100 MPa granular on 40 MPa, ν
    /// 0.4/0.3/0.4) the vertical strain at the top of the subgrade midway between two 0.108 m
    /// circles 0.35 m apart is 1.0814 times the strain under one of them — computed with the
    /// axisymmetric single-load path (`wlppm response`: ε_z(0) + ε_z(0.35) against 2·ε_z(0.175)),
    /// not the Cartesian superposition used here.
    #[test]
    fn the_subgrade_strain_between_dual_tyres_is_the_axisymmetric_sum() {
        let mut s = InfluenceSetup::paper(40.0, Tyre::dual());
        let (_, under, _) = s.elastic_raw(0.125, 3000.0, 1, 1).unwrap();
        s.subgrade_position = StrainPosition::BetweenTyres;
        assert!((s.subgrade_lateral_m() - 0.175).abs() < 1e-12);
        let (_, between, _) = s.elastic_raw(0.125, 3000.0, 1, 1).unwrap();
        let ratio = between[0] / under[0];
        assert!((ratio - 1.0814).abs() < 2e-3, "{ratio}");
        // A single tyre has one line.
        let mut single = InfluenceSetup::paper(40.0, Tyre::single());
        single.subgrade_position = StrainPosition::BetweenTyres;
        assert_eq!(single.subgrade_lateral_m(), 0.0);
    }

    /// Unit loads carry 1 N in total and the dual's second circle sits beside the line.
    #[test]
    fn unit_loads_sum_to_one_newton() {
        for t in [Tyre::super_single(), Tyre::single(), Tyre::dual()] {
            let s = InfluenceSetup::paper(40.0, t);
            let total: f64 = s.unit_loads().iter().map(|l| l.pressure_mpa * 1e6 * PI * l.radius_m * l.radius_m).sum();
            assert!((total - 1.0).abs() < 1e-12, "{t:?}");
            assert!(s.unit_loads().iter().all(|l| l.x_m == 0.0));
        }
    }

    /// Symmetry claim of the half storage, checked directly for the dual: the response at −s
    /// equals that at +s.
    #[test]
    fn dual_influence_is_symmetric_in_offset() {
        let setup = InfluenceSetup::paper(40.0, Tyre::dual());
        let s = setup.elastic_structure(0.125, 5000.0).unwrap();
        let pts: Vec<FieldPoint> =
            [0.3, -0.3, 0.7, -0.7].iter().map(|&x| FieldPoint { x_m: x, y_m: 0.0, z_m: 0.125, layer: 0 }).collect();
        let r = s.solve_loads(&setup.unit_loads(), &pts, &setup.quadrature).unwrap().responses;
        for k in [0, 2] {
            assert!((r[k].eps_xx - r[k + 1].eps_xx).abs() <= 1e-12 * r[k].eps_xx.abs().max(1e-12));
            assert!((r[k].eps_zz - r[k + 1].eps_zz).abs() <= 1e-12 * r[k].eps_zz.abs().max(1e-12));
        }
    }

    /// 1/λ scaling of the rigid-base analogy: a layer of modulus λ gives exactly u_z(λ=1)/λ.
    #[test]
    fn viscous_analogy_scales_as_inverse_viscosity() {
        let setup = InfluenceSetup::paper(40.0, Tyre::super_single());
        let (v1, _) = setup.viscous_raw(0.25, 0.0, 5).unwrap();
        let lambda = 2.0e6;
        let s = Structure::new(
            vec![Layer { thickness_m: 0.25, modulus_mpa: lambda, poisson: VISCOUS_POISSON }],
            Base::Rigid,
        )
        .unwrap();
        let pts: Vec<FieldPoint> =
            (0..5).map(|k| FieldPoint { x_m: 0.1 * k as f64, y_m: 0.0, z_m: 0.0, layer: 0 }).collect();
        let r = s.solve_loads(&setup.unit_loads(), &pts, &setup.quadrature).unwrap().responses;
        for (a, b) in v1.iter().zip(&r) {
            assert!((a / lambda - b.u_z).abs() <= 1e-12 * b.u_z.abs(), "{} vs {}", a / lambda, b.u_z);
        }
    }
}
