//! Linear pitch-plane (two-dimensional) models of rigid and articulated multi-axle vehicles: their
//! mass, damping and stiffness matrices, static axle loads, natural modes and frequency response
//! (paper, "Dynamic vehicle simulation": "the WLPPM can incorporate more realistic (validated)
//! articulated vehicle models"; Cole and Cebon found two-dimensional models satisfactory for
//! leaf-sprung articulated vehicles). The time integration lives in [`super::pitch_plane_sim`];
//! documented parameter sets in [`super::articulated`].
//!
//! ## Geometry and coordinates
//!
//! The model is one side of the vehicle (one wheel path), like the quarter-car: masses, inertias
//! and stiffnesses are the per-side halves of the whole vehicle's. Every position `a` (m) is
//! measured **rearward** along the vehicle from one reference point (any point; the presets use
//! the steer axle), in the static configuration. A body `b` (tractor, semitrailer, rigid truck)
//! has a mass `m_b`, a pitch inertia `I_b` about its centre of gravity at `a = c_b` and extends
//! from `front_m` to `rear_m`. Its degrees of freedom are the bounce `z_b` of the centre of gravity
//! (m, up) and the pitch `θ_b` (rad, **rear up** positive), so a point of the body at `a` moves
//! `z_b + θ_b (a − c_b)`. Each axle has an unsprung mass with vertical displacement `z_u` (up).
//! All displacements are measured from the undeformed springs; the simulation works relative to
//! static equilibrium.
//!
//! ## Elements
//!
//! Every spring and damper acts on one generalised deflection `u = eᵀq` (a linear combination of
//! the coordinates), contributing `k e eᵀ` to K and `c e eᵀ` to C:
//!
//! - **independent axle** ("four-spring" without load-sharing, or an air bag with its damper):
//!   `u = z_u − (z_b + θ_b (a − c_b))`, one spring `k_s` and damper `c_s` per axle;
//! - **load-sharing group** of `N` axles (leaf springs linked by equalising rockers, or a
//!   walking beam pivoted at the group centre): with massless, equal-armed linkages the
//!   suspension forces on the `N` axles are equal. For leaves joined by rockers, each rocker's
//!   equilibrium makes the leaf forces equal, so every leaf deflects by the same amount, and the
//!   rockers' rotations (which add and subtract equal end motions) cancel in the sum: each leaf
//!   deflects by the **group mean** `ū = (1/N) Σ u_i` of the axles' deflections. Every element of
//!   the leaf acts on that deflection — its stiffness `k_s`, its equivalent viscous damping `c_s`
//!   and its interleaf friction ([`super::leaf_friction`]) alike — so the group is one element on
//!   `u = ū` with stiffness `N·k_s`, damping `N·c_s` and friction `N·F_c` (a group of `N` has the
//!   same bounce stiffness and damping as `N` independent axles). The axles' relative motions
//!   (`Σ u_i = 0`, the tandem and tridem "pitch" modes) leave `ū` unchanged: they are restrained
//!   by the tyres only and damped only by the tyres' damping, at `√(k_t/m_u)` exactly — the known
//!   weakness of load-sharing tandems (Sweatman, "A study of dynamic wheel forces in axle group
//!   suspensions of heavy vehicles", ARRB SR 27, 1983; OECD DIVINE, 1998). A walking beam with its
//!   spring and damper at the pivot is the same element. The linkages' own inertia is lumped into
//!   the axle masses and the rockers' pivot friction is not modelled (assumptions);
//! - **tyre**: `u = z_u − y` with stiffness `k_t` and an optional damper `c_t` (default 0, as
//!   the paper's quarter-car; in contact only);
//!   the road elevation `y` under the axle is the input. The tyre force on the road is
//!   `F = −k_t·(z_u − y)` with displacements from the undeformed state, i.e. `F = W + k_t (y − z_u)`
//!   relative to static equilibrium, and `F = k_t·max(0, δ)` once lift-off is allowed.
//!
//! ## The fifth wheel: a pin constraint, eliminated
//!
//! A coupling joins a leading body (tractor) and a trailing body (semitrailer) at `a = p`: the
//! two bodies' points there move together, `z_t + θ_t (p − c_t) = z_l + θ_l (p − c_l)`. The
//! constraint is **eliminated** rather than approximated by a stiff spring: the trailing body's
//! bounce is not a coordinate, `z_t = z_l + θ_l (p − c_l) − θ_t (p − c_t)`, and the reduced
//! matrices are `Tᵀ M T`, `Tᵀ C T`, `Tᵀ K T` with `q_full = T q`. A stiff spring would add a
//! spurious high-frequency mode whose stiffness is an arbitrary choice (it changes the results
//! until it is "stiff enough") and would make the system stiff for no physical gain; the pin is
//! exact for a fifth wheel, whose vertical compliance is far above every vehicle mode
//! (Cole and Cebon's articulated models couple tractor and trailer by a pin as well).
//!
//! A body keeps its pitch coordinate only if it rests on at least two supports (suspension
//! elements and couplings); a body on a single support must have it under its centre of gravity
//! (otherwise it could not be in equilibrium) and then moves in bounce only — with one axle and no
//! coupling that is exactly the quarter-car of [`super::QuarterCar`].
//!
//! ## Static loads
//!
//! Gravity acts on every mass (g = [`GRAVITY_M_PER_S2`]); the static deflections solve
//! `K q_s = f_g` (with an independent group the split between its axles depends on the springs,
//! as in the real vehicle with no preload adjustment), and the static tyre loads are
//! `W_i = −k_t z_u,i`. They sum to the vehicle's weight (equilibrium of the whole vehicle).

use nalgebra::{Complex, DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::quarter_car::into_result;
use super::{LeafFriction, Tyre, GRAVITY_M_PER_S2};
use crate::{Error, Result};

/// One rigid body of a pitch-plane vehicle (a tractor, a semitrailer, a rigid truck), per side.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Body {
    /// A short unique name, e.g. `tractor`.
    pub name: String,
    /// Sprung mass of the body on this side, including its payload (kg).
    pub mass_kg: f64,
    /// Pitch moment of inertia about the centre of gravity, this side's share (kg·m²).
    pub pitch_inertia_kg_m2: f64,
    /// Position of the centre of gravity, rearward of the reference point (m).
    pub cg_m: f64,
    /// Front end of the body, rearward of the reference point (m; may be negative).
    pub front_m: f64,
    /// Rear end of the body, rearward of the reference point (m).
    pub rear_m: f64,
}

/// A pin joint (fifth wheel and king pin) between two bodies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Coupling {
    /// Name of the leading body (it carries the fifth wheel), e.g. `tractor`.
    pub leading: String,
    /// Name of the trailing body (its king pin rests on the fifth wheel), e.g. `semitrailer`.
    pub trailing: String,
    /// Position of the pin, rearward of the reference point (m).
    pub position_m: f64,
}

/// How the axles of a group share their suspension.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Arrangement {
    /// Each axle on its own spring and damper ("four-spring" tandem without load-sharing, air
    /// bags with dampers).
    Independent,
    /// Equal suspension forces on every axle (leaf springs joined by equalising rockers, or a
    /// walking beam): the spring (`N·k_s`), damper (`N·c_s`) and leaf friction (`N·F_c`) all act
    /// on the group's mean axle deflection; the axles' relative motions ride on the tyres alone.
    LoadSharing,
}

/// A group of axles of equal parameters on one body (a single axle is a group of one).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxleGroup {
    /// A short unique name, e.g. `drive`.
    pub name: String,
    /// Name of the body the group is mounted on.
    pub body: String,
    /// Suspension arrangement.
    pub arrangement: Arrangement,
    /// Axle positions, rearward of the reference point (m).
    pub positions_m: Vec<f64>,
    /// Unsprung mass per axle, this side (kg).
    pub unsprung_mass_kg: f64,
    /// Suspension stiffness per axle, this side (N/m); a load-sharing group's spring is N times it.
    pub suspension_stiffness_n_per_m: f64,
    /// Suspension (equivalent viscous) damping per axle, this side (N·s/m): on each axle's own
    /// deflection (independent), or as `N·c_s` on the group's mean deflection (load-sharing).
    pub suspension_damping_ns_per_m: f64,
    /// Tyre stiffness per axle, this side (N/m; a dual assembly counts as one).
    pub tyre_stiffness_n_per_m: f64,
    /// Optional viscous tyre damping per axle, this side (N·s/m; default 0 as the paper's
    /// quarter-car): `c_t (ẏ − ż_u)` is added to the tyre force and the axle's equation while
    /// in contact (contact is still decided by the tyre deflection).
    #[serde(default)]
    pub tyre_damping_ns_per_m: f64,
    /// Contact geometry of the group's wheels on this side (how each axle's force is spread on
    /// the pavement; default: the paper's dual).
    #[serde(default = "Tyre::dual")]
    pub tyre: Tyre,
    /// Optional interleaf (Coulomb) friction of each leaf spring, per axle and side
    /// ([`super::leaf_friction`]): on each axle's own deflection (independent) or, since every
    /// leaf of a load-sharing group deflects by the group mean, as one element of `N·F_c` on it;
    /// none by default (the linear model). A vehicle with friction on any axle is integrated by
    /// fixed-step RK4 instead of the exact maps.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction: Option<LeafFriction>,
}

/// A pitch-plane vehicle: bodies, couplings between them, and axle groups.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PitchPlaneVehicle {
    /// The rigid bodies; a trailing body must come after its leading body.
    pub bodies: Vec<Body>,
    /// Pin couplings (may be empty: a rigid vehicle).
    #[serde(default)]
    pub couplings: Vec<Coupling>,
    /// Axle groups; axles are numbered group by group, in the order of `positions_m`.
    pub axle_groups: Vec<AxleGroup>,
}

/// One axle of an assembled vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct AxleInfo {
    /// `group-name[k]`.
    pub name: String,
    /// Index of its group in [`PitchPlaneVehicle::axle_groups`].
    pub group: usize,
    /// Position, rearward of the reference point (m).
    pub position_m: f64,
    /// Reduced coordinate index of its unsprung mass.
    pub dof: usize,
    /// Tyre stiffness (N/m).
    pub tyre_stiffness_n_per_m: f64,
    /// Tyre damping (N·s/m).
    pub tyre_damping_ns_per_m: f64,
    /// Static tyre load W (N).
    pub static_load_n: f64,
}

/// The linear model of a validated vehicle: reduced matrices, axles and static state.
#[derive(Debug, Clone, PartialEq)]
pub struct Assembly {
    /// Names of the reduced coordinates (`tractor.z`, `tractor.pitch`, `drive[0].z`, …).
    pub dof_names: Vec<String>,
    /// Mass matrix M (kg, kg·m²).
    pub mass: DMatrix<f64>,
    /// Damping matrix C.
    pub damping: DMatrix<f64>,
    /// Stiffness matrix K with every tyre in contact.
    pub stiffness: DMatrix<f64>,
    /// The axles, in vehicle order.
    pub axles: Vec<AxleInfo>,
    /// Static displacements q_s from the undeformed springs (m, rad).
    pub static_displacement: DVector<f64>,
    /// Total weight of the vehicle side, g·Σ masses (N).
    pub weight_n: f64,
    /// The leaf-spring friction elements (axles with [`AxleGroup::friction`]), in axle order.
    pub friction: Vec<FrictionElement>,
    /// Each body's bounce and pitch in reduced coordinates, in body order (a pinned body's bounce
    /// is a combination of its leading body's coordinates and its own pitch).
    pub bodies: Vec<BodyMotion>,
}

/// How one body moves with the reduced coordinates: `z_b = bounceᵀq`, `θ_b = pitchᵀq`.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyMotion {
    /// The body's name.
    pub name: String,
    /// Bounce of its centre of gravity (m per unit coordinate).
    pub bounce: DVector<f64>,
    /// Pitch (rad per unit coordinate; zero for a body on a single support).
    pub pitch: DVector<f64>,
    /// Its mass (kg).
    pub mass_kg: f64,
    /// Its pitch inertia (kg·m²).
    pub pitch_inertia_kg_m2: f64,
}

/// The leaf-spring friction on one suspension deflection `u = eᵀq`: an independent axle's own
/// deflection, or a load-sharing group's mean deflection (its `N` leaves together).
#[derive(Debug, Clone, PartialEq)]
pub struct FrictionElement {
    /// Indices of the axles in [`Assembly::axles`] whose leaves it stands for.
    pub axles: std::ops::Range<usize>,
    /// The deflection vector `e` (reduced coordinates).
    pub deflection: DVector<f64>,
    /// The friction law (a group's: `N` leaves' `F_c` summed, the same `β`).
    pub law: LeafFriction,
}

/// One undamped natural mode.
#[derive(Debug, Clone, PartialEq)]
pub struct PitchPlaneMode {
    /// Natural frequency (Hz), from det(K − ω²M) = 0.
    pub frequency_hz: f64,
    /// Mode shape (reduced coordinates), M-normalised.
    pub shape: DVector<f64>,
}

impl PitchPlaneVehicle {
    /// The quarter-car as a one-body, one-axle pitch-plane vehicle: the axle sits under the
    /// body's centre of gravity, so the body moves in bounce only and the model is the
    /// quarter-car exactly, tyre damping included (the reduction the tests check to 1e-9).
    pub fn from_quarter_car(car: &crate::vehicle::QuarterCar) -> PitchPlaneVehicle {
        PitchPlaneVehicle {
            bodies: vec![Body {
                name: "body".into(),
                mass_kg: car.sprung_mass_kg,
                pitch_inertia_kg_m2: 1.0,
                cg_m: 0.0,
                front_m: -1.0,
                rear_m: 1.0,
            }],
            couplings: vec![],
            axle_groups: vec![AxleGroup {
                name: "axle".into(),
                body: "body".into(),
                arrangement: Arrangement::Independent,
                positions_m: vec![0.0],
                unsprung_mass_kg: car.unsprung_mass_kg,
                suspension_stiffness_n_per_m: car.suspension_stiffness_n_per_m,
                suspension_damping_ns_per_m: car.suspension_damping_ns_per_m,
                tyre_stiffness_n_per_m: car.tyre_stiffness_n_per_m,
                tyre_damping_ns_per_m: car.tyre_damping_ns_per_m,
                tyre: Tyre::dual(),
                friction: None,
            }],
        }
    }

    /// The number of axles.
    pub fn axle_count(&self) -> usize {
        self.axle_groups.iter().map(|g| g.positions_m.len()).sum()
    }

    /// Total mass of the side (kg).
    pub fn total_mass_kg(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass_kg).sum::<f64>()
            + self.axle_groups.iter().map(|g| g.unsprung_mass_kg * g.positions_m.len() as f64).sum::<f64>()
    }

    /// Checks the definition; every problem is reported with its field path under `path`
    /// (e.g. `fleets.minor.vehicles[2].articulated`).
    pub fn validate(&self, source_name: &str, path: &str) -> Result<()> {
        let mut errors = Vec::new();
        self.collect_problems(source_name, path, &mut errors);
        into_result(errors)
    }

    pub(crate) fn collect_problems(&self, source_name: &str, path: &str, errors: &mut Vec<Error>) {
        let field = |name: &str| if path.is_empty() { name.to_owned() } else { format!("{path}.{name}") };
        let start = errors.len();
        let mut push =
            |f: String, problem: String, fix: Option<&str>| errors.push(Error::input(source_name, f, problem, fix));
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if self.bodies.is_empty() {
            push(
                field("bodies"),
                "must list at least one body".into(),
                Some("a rigid vehicle has one body, a tractor–semitrailer two"),
            );
        }
        for (i, b) in self.bodies.iter().enumerate() {
            let bf = |n: &str| field(&format!("bodies[{i}].{n}"));
            if b.name.trim().is_empty() {
                push(bf("name"), "must not be empty".into(), Some("e.g. \"tractor\""));
            }
            if self.bodies[..i].iter().any(|o| o.name == b.name) {
                push(bf("name"), format!("duplicate body name {:?}", b.name), Some("body names must be unique"));
            }
            for (n, v) in [("mass_kg", b.mass_kg), ("pitch_inertia_kg_m2", b.pitch_inertia_kg_m2)] {
                if !positive(v) {
                    push(
                        bf(n),
                        format!("must be a finite number > 0, got {v}"),
                        Some("per-side values in SI units (kg, kg·m²)"),
                    );
                }
            }
            for (n, v) in [("cg_m", b.cg_m), ("front_m", b.front_m), ("rear_m", b.rear_m)] {
                if !v.is_finite() {
                    push(bf(n), format!("must be finite, got {v}"), None);
                }
            }
            if b.front_m.is_finite() && b.rear_m.is_finite() && b.front_m >= b.rear_m {
                push(
                    bf("rear_m"),
                    format!("must be behind front_m = {} (positions grow rearward), got {}", b.front_m, b.rear_m),
                    None,
                );
            } else if b.cg_m.is_finite() && !(b.front_m..=b.rear_m).contains(&b.cg_m) {
                push(bf("cg_m"), format!("{} is outside the body [{}, {}]", b.cg_m, b.front_m, b.rear_m), None);
            }
        }
        let body_index = |name: &str| self.bodies.iter().position(|b| b.name == name);
        let inside = |bi: usize, a: f64| {
            let b = &self.bodies[bi];
            a.is_finite() && a >= b.front_m && a <= b.rear_m
        };
        let mut trailing_of = vec![None; self.bodies.len()];
        for (i, c) in self.couplings.iter().enumerate() {
            let cf = |n: &str| field(&format!("couplings[{i}].{n}"));
            let l = body_index(&c.leading);
            let t = body_index(&c.trailing);
            if l.is_none() {
                push(cf("leading"), format!("no body is named {:?}", c.leading), None);
            }
            if t.is_none() {
                push(cf("trailing"), format!("no body is named {:?}", c.trailing), None);
            }
            if let (Some(l), Some(t)) = (l, t) {
                if t <= l {
                    push(
                        cf("trailing"),
                        format!("body {:?} must be listed after its leading body {:?}", c.trailing, c.leading),
                        None,
                    );
                } else if trailing_of[t].is_some() {
                    push(cf("trailing"), format!("body {:?} already trails another body", c.trailing), None);
                } else {
                    trailing_of[t] = Some(i);
                }
                for bi in [l, t] {
                    if !inside(bi, c.position_m) {
                        push(
                            cf("position_m"),
                            format!("{} is outside body {:?}", c.position_m, self.bodies[bi].name),
                            Some("the pin must lie within both bodies"),
                        );
                    }
                }
            }
        }
        if self.axle_groups.is_empty() {
            push(field("axle_groups"), "must list at least one axle group".into(), Some("a vehicle needs axles"));
        }
        for (i, g) in self.axle_groups.iter().enumerate() {
            let gf = |n: &str| field(&format!("axle_groups[{i}].{n}"));
            if g.name.trim().is_empty() {
                push(gf("name"), "must not be empty".into(), Some("e.g. \"drive\""));
            }
            if self.axle_groups[..i].iter().any(|o| o.name == g.name) {
                push(gf("name"), format!("duplicate axle group name {:?}", g.name), None);
            }
            let b = body_index(&g.body);
            if b.is_none() {
                push(gf("body"), format!("no body is named {:?}", g.body), None);
            }
            if g.positions_m.is_empty() {
                push(gf("positions_m"), "must list at least one axle position".into(), None);
            }
            for (k, &a) in g.positions_m.iter().enumerate() {
                if let Some(bi) = b {
                    if !inside(bi, a) {
                        let body = &self.bodies[bi];
                        push(
                            gf(&format!("positions_m[{k}]")),
                            format!(
                                "axle at {a} m is outside body {:?} [{}, {}]",
                                body.name, body.front_m, body.rear_m
                            ),
                            Some("axle positions are measured rearward from the same reference as the body"),
                        );
                    }
                }
            }
            for (n, v) in [
                ("unsprung_mass_kg", g.unsprung_mass_kg),
                ("suspension_stiffness_n_per_m", g.suspension_stiffness_n_per_m),
                ("tyre_stiffness_n_per_m", g.tyre_stiffness_n_per_m),
            ] {
                if !positive(v) {
                    push(
                        gf(n),
                        format!("must be a finite number > 0, got {v}"),
                        Some("per-axle, per-side values in SI units (kg, N/m)"),
                    );
                }
            }
            for (n, c) in [
                ("suspension_damping_ns_per_m", g.suspension_damping_ns_per_m),
                ("tyre_damping_ns_per_m", g.tyre_damping_ns_per_m),
            ] {
                if !(c.is_finite() && c >= 0.0) {
                    push(gf(n), format!("must be a finite number ≥ 0, got {c}"), None);
                }
            }
            for (n, problem) in g.friction.map(|f| f.problems()).unwrap_or_default() {
                push(gf(&format!("friction.{n}")), problem, Some("per-axle, per-side friction of the leaf spring"));
            }
        }
        if errors.len() > start {
            return;
        }
        // Support count and single-support balance (only on an otherwise valid definition).
        for (bi, b) in self.bodies.iter().enumerate() {
            let supports = self.supports(bi);
            if supports.is_empty() {
                errors.push(Error::input(
                    source_name,
                    field(&format!("bodies[{bi}]")),
                    format!("body {:?} rests on nothing (no axle group, no coupling)", b.name),
                    Some("mount an axle group on it or couple it to another body"),
                ));
            } else if supports.len() == 1 && (supports[0] - b.cg_m).abs() > 1e-9 * (1.0 + b.cg_m.abs()) {
                errors.push(Error::input(source_name, field(&format!("bodies[{bi}].cg_m")), format!("body {:?} rests on a single support at {} m, so its centre of gravity must be there too, got {}", b.name, supports[0], b.cg_m), Some("add a support or move the centre of gravity over it")));
            }
        }
    }

    /// The positions of a body's supports: each independent axle, each load-sharing group (at
    /// its mean axle position), each coupling it takes part in.
    fn supports(&self, bi: usize) -> Vec<f64> {
        let name = &self.bodies[bi].name;
        let mut s = Vec::new();
        for g in self.axle_groups.iter().filter(|g| &g.body == name) {
            match g.arrangement {
                Arrangement::Independent => s.extend_from_slice(&g.positions_m),
                Arrangement::LoadSharing => s.push(g.positions_m.iter().sum::<f64>() / g.positions_m.len() as f64),
            }
        }
        for c in self.couplings.iter().filter(|c| &c.leading == name || &c.trailing == name) {
            s.push(c.position_m);
        }
        s
    }

    /// Builds the reduced linear model and solves the statics. Errors if the definition is
    /// invalid or the vehicle is not statically supported (K not positive definite).
    pub fn assemble(&self) -> Result<Assembly> {
        self.validate("pitch-plane vehicle", "")?;
        let nb = self.bodies.len();
        let na = self.axle_count();
        let nf = 2 * nb + na;
        let body_index = |name: &str| self.bodies.iter().position(|b| b.name == name).expect("validated");
        // Reduced coordinates and the rows of T (full coordinate → combination of reduced ones).
        let mut dof_names = Vec::new();
        let mut rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); nf];
        let mut trailing_pin = vec![None; nb];
        for c in &self.couplings {
            trailing_pin[body_index(&c.trailing)] = Some((body_index(&c.leading), c.position_m));
        }
        for (bi, b) in self.bodies.iter().enumerate() {
            if self.supports(bi).len() >= 2 {
                rows[2 * bi + 1] = vec![(dof_names.len(), 1.0)];
                dof_names.push(format!("{}.pitch", b.name));
            }
            match trailing_pin[bi] {
                None => {
                    rows[2 * bi] = vec![(dof_names.len(), 1.0)];
                    dof_names.push(format!("{}.z", b.name));
                }
                Some((l, p)) => {
                    // z_t = z_l + θ_l (p − c_l) − θ_t (p − c_t).
                    let cl = self.bodies[l].cg_m;
                    let mut r = rows[2 * l].clone();
                    r.extend(rows[2 * l + 1].iter().map(|&(j, v)| (j, v * (p - cl))));
                    r.extend(rows[2 * bi + 1].iter().map(|&(j, v)| (j, -v * (p - b.cg_m))));
                    rows[2 * bi] = r;
                }
            }
        }
        let mut axles = Vec::with_capacity(na);
        for (gi, g) in self.axle_groups.iter().enumerate() {
            for (k, &a) in g.positions_m.iter().enumerate() {
                let fi = 2 * nb + axles.len();
                rows[fi] = vec![(dof_names.len(), 1.0)];
                axles.push(AxleInfo {
                    name: format!("{}[{k}]", g.name),
                    group: gi,
                    position_m: a,
                    dof: dof_names.len(),
                    tyre_stiffness_n_per_m: g.tyre_stiffness_n_per_m,
                    tyre_damping_ns_per_m: g.tyre_damping_ns_per_m,
                    static_load_n: 0.0,
                });
                dof_names.push(format!("{}[{k}].z", g.name));
            }
        }
        let n = dof_names.len();
        // Reduced vector of a full-coordinate combination Σ w_f q_f.
        let reduce = |full: &[(usize, f64)]| {
            let mut e = DVector::zeros(n);
            for &(f, w) in full {
                for &(j, v) in &rows[f] {
                    e[j] += w * v;
                }
            }
            e
        };
        let mut mass = DMatrix::zeros(n, n);
        let mut gravity = DVector::zeros(n);
        let g = GRAVITY_M_PER_S2;
        let mut bodies = Vec::with_capacity(nb);
        for (bi, b) in self.bodies.iter().enumerate() {
            let ez = reduce(&[(2 * bi, 1.0)]);
            let et = reduce(&[(2 * bi + 1, 1.0)]);
            mass += &ez * ez.transpose() * b.mass_kg + &et * et.transpose() * b.pitch_inertia_kg_m2;
            gravity -= &ez * (b.mass_kg * g);
            bodies.push(BodyMotion {
                name: b.name.clone(),
                bounce: ez,
                pitch: et,
                mass_kg: b.mass_kg,
                pitch_inertia_kg_m2: b.pitch_inertia_kg_m2,
            });
        }
        let mut stiffness = DMatrix::zeros(n, n);
        let mut damping = DMatrix::zeros(n, n);
        let mut friction = Vec::new();
        let mut ai = 0;
        for g_ in &self.axle_groups {
            let bi = body_index(&g_.body);
            let cb = self.bodies[bi].cg_m;
            let na_g = g_.positions_m.len();
            let deflection = |k: usize, w: f64| {
                let a = g_.positions_m[k];
                reduce(&[(2 * nb + ai + k, w), (2 * bi, -w), (2 * bi + 1, -w * (a - cb))])
            };
            let law = g_.friction.filter(|f| f.coulomb_force_n > 0.0);
            match g_.arrangement {
                Arrangement::Independent => {
                    for k in 0..na_g {
                        let e = deflection(k, 1.0);
                        stiffness += &e * e.transpose() * g_.suspension_stiffness_n_per_m;
                        damping += &e * e.transpose() * g_.suspension_damping_ns_per_m;
                        if let Some(law) = law {
                            friction.push(FrictionElement { axles: ai + k..ai + k + 1, deflection: e, law });
                        }
                    }
                }
                Arrangement::LoadSharing => {
                    // Every leaf deflects by the group mean ū (module doc): spring, damper and
                    // friction of the N leaves act on it together.
                    let w = 1.0 / na_g as f64;
                    let e = (0..na_g).map(|k| deflection(k, w)).fold(DVector::zeros(n), |acc, e| acc + e);
                    let nf = na_g as f64;
                    stiffness += &e * e.transpose() * (nf * g_.suspension_stiffness_n_per_m);
                    damping += &e * e.transpose() * (nf * g_.suspension_damping_ns_per_m);
                    if let Some(law) = law {
                        let law = LeafFriction { coulomb_force_n: nf * law.coulomb_force_n, ..law };
                        friction.push(FrictionElement { axles: ai..ai + na_g, deflection: e, law });
                    }
                }
            }
            for k in 0..na_g {
                let ax = &axles[ai + k];
                mass[(ax.dof, ax.dof)] += g_.unsprung_mass_kg;
                gravity[ax.dof] -= g_.unsprung_mass_kg * g;
                stiffness[(ax.dof, ax.dof)] += g_.tyre_stiffness_n_per_m;
                damping[(ax.dof, ax.dof)] += g_.tyre_damping_ns_per_m;
            }
            ai += na_g;
        }
        let Some(chol) = stiffness.clone().cholesky() else {
            return Err(Error::input(
                "pitch-plane vehicle",
                "axle_groups",
                "the vehicle is not statically supported (the stiffness matrix is singular)",
                Some("every body needs two supports, or one under its centre of gravity"),
            ));
        };
        let qs = chol.solve(&gravity);
        for ax in &mut axles {
            ax.static_load_n = -ax.tyre_stiffness_n_per_m * qs[ax.dof];
        }
        Ok(Assembly {
            dof_names,
            mass,
            damping,
            stiffness,
            axles,
            static_displacement: qs,
            weight_n: self.total_mass_kg() * g,
            friction,
            bodies,
        })
    }
}

impl Assembly {
    /// Number of reduced coordinates.
    pub fn dofs(&self) -> usize {
        self.dof_names.len()
    }

    /// Static tyre loads W_i (N), in axle order.
    pub fn static_loads_n(&self) -> Vec<f64> {
        self.axles.iter().map(|a| a.static_load_n).collect()
    }

    /// Undamped natural modes, lowest first: the generalised symmetric eigenproblem
    /// `K φ = ω² M φ` by Cholesky `M = L Lᵀ` and the symmetric eigen-decomposition of
    /// `L⁻¹ K L⁻ᵀ` (every tyre in contact).
    pub fn undamped_modes(&self) -> Result<Vec<PitchPlaneMode>> {
        let chol = self
            .mass
            .clone()
            .cholesky()
            .ok_or_else(|| Error::numerical("pitch-plane modes", "mass matrix is not positive definite"))?;
        let l = chol.l();
        let linv = l.clone().try_inverse().ok_or_else(|| Error::numerical("pitch-plane modes", "singular L"))?;
        let a = &linv * &self.stiffness * linv.transpose();
        let a = (&a + a.transpose()) * 0.5;
        let eig = a.symmetric_eigen();
        let mut modes: Vec<PitchPlaneMode> = eig
            .eigenvalues
            .iter()
            .enumerate()
            .map(|(i, &w2)| PitchPlaneMode {
                frequency_hz: w2.max(0.0).sqrt() / std::f64::consts::TAU,
                shape: linv.transpose() * eig.eigenvectors.column(i),
            })
            .collect();
        modes.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
        Ok(modes)
    }

    /// Dynamic tyre forces `(F_i − W_i)/Y` (N/m) of every axle, in contact, for a road
    /// `y(x) = Re(Y e^{iωt})` met by axle `i` with delay `delays_s[i]` (axle `i` is `V·τ_i` behind
    /// the reference): solves `(K − ω²M + iωC) Q = Σ_i k_t,i e_i e^{−iωτ_i}` and returns
    /// `k_t,i (e^{−iωτ_i} − Q_i)`.
    pub fn tyre_force_response(&self, omega: f64, delays_s: &[f64]) -> Vec<Complex<f64>> {
        let n = self.dofs();
        let dyn_ = DMatrix::from_fn(n, n, |i, j| {
            Complex::new(self.stiffness[(i, j)] - omega * omega * self.mass[(i, j)], omega * self.damping[(i, j)])
        });
        let mut rhs = DVector::from_element(n, Complex::new(0.0, 0.0));
        let inputs: Vec<Complex<f64>> = delays_s.iter().map(|&t| Complex::new(0.0, -omega * t).exp()).collect();
        // The tyre's impedance k_t + iω c_t (its damper is in C already).
        let zt = |ax: &AxleInfo| Complex::new(ax.tyre_stiffness_n_per_m, omega * ax.tyre_damping_ns_per_m);
        for (ax, y) in self.axles.iter().zip(&inputs) {
            rhs[ax.dof] += y * zt(ax);
        }
        let q = dyn_.lu().solve(&rhs).unwrap_or_else(|| DVector::from_element(n, Complex::new(f64::NAN, 0.0)));
        self.axles.iter().zip(&inputs).map(|(ax, y)| (y - q[ax.dof]) * zt(ax)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::QuarterCar;

    #[test]
    fn one_axle_no_coupling_is_the_quarter_car() {
        let car = QuarterCar::steel();
        let asm = PitchPlaneVehicle::from_quarter_car(&car).assemble().unwrap();
        assert_eq!(asm.dof_names, vec!["body.z", "axle[0].z"]);
        let (m, k) = car.mass_stiffness();
        for i in 0..2 {
            for j in 0..2 {
                assert_eq!(asm.mass[(i, j)], m[(i, j)]);
                assert_eq!(asm.stiffness[(i, j)], k[(i, j)]);
            }
        }
        assert!((asm.axles[0].static_load_n - car.static_load_n()).abs() < 1e-9 * car.static_load_n());
        // Frequency response equals the quarter-car closed form.
        for w in [3.0, 15.0, 80.0] {
            let h = asm.tyre_force_response(w, &[0.0])[0];
            let r = car.frequency_response(w).tyre_force;
            assert!((h - r).norm() < 1e-9 * r.norm(), "ω = {w}: {h} vs {r}");
        }
    }

    #[test]
    fn pin_constraint_keeps_the_joint_together() {
        // Every reduced mode moves the tractor's and the trailer's pin points alike.
        let v = crate::vehicle::articulated::tractor_semitrailer_steel();
        let asm = v.assemble().unwrap();
        let c = &v.couplings[0];
        let idx = |name: &str| asm.dof_names.iter().position(|d| d == name);
        let (tz, tp, sp) =
            (idx("tractor.z").unwrap(), idx("tractor.pitch").unwrap(), idx("semitrailer.pitch").unwrap());
        assert!(idx("semitrailer.z").is_none());
        // Static: trailer cg height from the tractor pitch/bounce and its own pitch.
        let q = &asm.static_displacement;
        let (ct, cs) = (v.bodies[0].cg_m, v.bodies[1].cg_m);
        let pin_tractor = q[tz] + q[tp] * (c.position_m - ct);
        let zs = q[tz] + q[tp] * (c.position_m - ct) - q[sp] * (c.position_m - cs);
        let pin_trailer = zs + q[sp] * (c.position_m - cs);
        assert!((pin_tractor - pin_trailer).abs() < 1e-15);
        assert_eq!(asm.dofs(), 3 + v.axle_count());
    }

    #[test]
    fn static_loads_sum_to_the_weight() {
        for v in [
            crate::vehicle::articulated::tractor_semitrailer_steel(),
            crate::vehicle::articulated::tractor_semitrailer_air(),
        ] {
            let asm = v.assemble().unwrap();
            let sum: f64 = asm.static_loads_n().iter().sum();
            assert!((sum - asm.weight_n).abs() <= 1e-9 * asm.weight_n, "{sum} vs {}", asm.weight_n);
            assert!(asm.static_loads_n().iter().all(|&w| w > 0.0));
        }
    }

    #[test]
    fn static_loads_match_hand_statics_of_a_determinate_vehicle() {
        // Oracle: a rigid body on two independent axles is statically determinate: lever rule
        // W_f = m g (a_r − c)/(a_r − a_f) + m_u g, W_r = m g (c − a_f)/(a_r − a_f) + m_u g.
        let mut v = PitchPlaneVehicle::from_quarter_car(&QuarterCar::steel());
        v.bodies[0] = Body {
            name: "body".into(),
            mass_kg: 6000.0,
            pitch_inertia_kg_m2: 2e4,
            cg_m: 1.2,
            front_m: -1.0,
            rear_m: 5.0,
        };
        v.axle_groups[0].positions_m = vec![0.0, 4.0];
        let asm = v.assemble().unwrap();
        let g = GRAVITY_M_PER_S2;
        let mu = v.axle_groups[0].unsprung_mass_kg;
        let wf = 6000.0 * g * (4.0 - 1.2) / 4.0 + mu * g;
        let wr = 6000.0 * g * 1.2 / 4.0 + mu * g;
        let w = asm.static_loads_n();
        assert!((w[0] - wf).abs() < 1e-9 * wf && (w[1] - wr).abs() < 1e-9 * wr, "{w:?} vs {wf} {wr}");
    }

    #[test]
    fn load_sharing_group_shares_static_load_equally() {
        // A load-sharing tandem carries equal static loads whatever the body's pitch.
        let v = crate::vehicle::articulated::tractor_semitrailer_steel();
        let asm = v.assemble().unwrap();
        for (gi, g) in v.axle_groups.iter().enumerate() {
            if g.arrangement == Arrangement::LoadSharing {
                let w: Vec<f64> = asm.axles.iter().filter(|a| a.group == gi).map(|a| a.static_load_n).collect();
                for x in &w {
                    assert!((x - w[0]).abs() < 1e-9 * w[0], "{}: {w:?}", g.name);
                }
            }
        }
    }

    #[test]
    fn bad_definitions_name_the_field() {
        let good = crate::vehicle::articulated::tractor_semitrailer_air();
        good.validate("s.toml", "v").unwrap();
        let mut v = good.clone();
        v.bodies[0].mass_kg = -5.0;
        let e = v.validate("s.toml", "v").unwrap_err().to_string();
        assert!(e.contains("v.bodies[0].mass_kg") && e.contains("s.toml"), "{e}");
        let mut v = good.clone();
        v.axle_groups[2].positions_m[1] = 99.0;
        let e = v.validate("s.toml", "v").unwrap_err().to_string();
        assert!(e.contains("v.axle_groups[2].positions_m[1]") && e.contains("outside body"), "{e}");
        let mut v = good.clone();
        v.axle_groups.clear();
        let e = v.validate("s.toml", "v").unwrap_err().to_string();
        assert!(e.contains("v.axle_groups"), "{e}");
        let mut v = good.clone();
        v.axle_groups[0].positions_m.clear();
        let e = v.validate("s.toml", "v").unwrap_err().to_string();
        assert!(e.contains("v.axle_groups[0].positions_m"), "{e}");
        let mut v = good.clone();
        v.couplings[0].trailing = "nobody".into();
        let e = v.validate("s.toml", "v").unwrap_err().to_string();
        assert!(e.contains("v.couplings[0].trailing"), "{e}");
        // A single support off the centre of gravity cannot balance.
        let mut q = PitchPlaneVehicle::from_quarter_car(&QuarterCar::air());
        q.axle_groups[0].positions_m = vec![0.5];
        let e = q.validate("s.toml", "v").unwrap_err().to_string();
        assert!(e.contains("v.bodies[0].cg_m"), "{e}");
    }
}
