//! Time integration of a pitch-plane vehicle ([`super::pitch_plane`]) over one wheel path:
//! exact discretisation per contact mode, wheel lift-off per axle.
//!
//! ## Inputs and time base
//!
//! The road `y(x)` is sampled at `x_j = j·dx` (m, up) and taken as piecewise linear between
//! samples (first-order hold), as for the quarter-car ([`super::simulate`]). The vehicle moves
//! toward increasing `x` at constant speed `V`; time step `Δt = dx/V`. Axle `i` runs
//! `n_i = round((a_i − a_front)/dx)` samples behind the front axle: **axle positions are snapped
//! to the profile grid** (≤ dx/2 = 5 cm at 0.1 m), so every axle's road input is linear within
//! every step and the discretisation stays exact; [`PitchPlaneSim::offsets`] reports the snapped
//! offsets. At step `m` the front axle is at sample `n_max + m` and axle `i` at
//! `n_max − n_i + m`: a run starts with the rearmost axle on the first sample, in static
//! equilibrium on the road under the axles (`K q = Σ k_t,i e_i y_i`, at rest); the lead-in that
//! lets the start-up transient decay is the caller's business, as for the quarter-car.
//!
//! ## Discretisation
//!
//! State `x = [q, q̇]` relative to static equilibrium (n reduced coordinates, 2n states). In a
//! contact mode (a set of airborne axles `A`) the equations are
//!
//! ```text
//! M q̈ + C q̇ + K_A q = Σ_{i∉A} k_t,i e_i y_i − Σ_{i∈A} W_i e_i,    K_A = K − Σ_{i∈A} k_t,i e_i e_iᵀ
//! ```
//!
//! (an airborne axle loses its tyre spring and its static load W_i). With the augmented state
//! `ξ = [x, y_1..y_N, s_1..s_N, 1]` (`ẏ_i = s_i`, `ṡ_i = 0`) the map over a step is
//! `ξ(t+τ) = exp(M_A τ) ξ(t)`, **exact** for the piecewise-linear road in that mode. The maps of
//! the all-contact mode are built when the simulator is; those of other modes on first use
//! (thread-safe, once). A mode's maps for every power-of-two number of units `Δt/2^30`, which
//! only switch searches use, are built on its first switch search.
//!
//! ## Lift-off per axle
//!
//! Axle `i` is in contact while its tyre deflection `δ_i = W_i/k_t,i + y_i − z_u,i > 0`, and its
//! force is `F_i = k_t,i·max(0, δ_i)`; the force is continuous through a switch. A step is taken
//! with the current mode's map and accepted if no axle's `σ_i δ_i` (σ = +1 in contact, −1 in the
//! air) changes sign at its end and every axle passes the quarter-car's interior-dip bound
//! `min(σδ₀, σδ₁) ≥ ¼·Δt·(|δ̇₀| + |δ̇₁|)`. Otherwise the step is re-walked on the exact
//! trajectory at 64 check points; at the first check point where some axle violates its mode,
//! bisection over the `2^30` units finds the last unit time at which every axle is valid, the
//! violated axles switch one unit later, and the walk goes on in the new mode. An episode shorter
//! than Δt/64 that starts and ends between two check points is missed (≈ 70 µs at 0.1 m and
//! 22.5 m/s) — the quarter-car's Newton refinement of interior minima is not repeated here.
//!
//! ## Leaf-spring friction: fixed-step RK4
//!
//! An axle group with [`super::pitch_plane::AxleGroup::friction`] adds one friction force
//! `f_e` per leaf-spring element ([`super::leaf_friction`]: an independent axle, or a
//! load-sharing group's leaves together on its mean deflection); the
//! model is then nonlinear and the exact maps do not apply. The state becomes
//! `[q, q̇, f_1..f_m]` and is integrated by classical fourth-order Runge–Kutta with a fixed step
//! `h = Δt/k`, the whole number `k` chosen so that `h ≤ min(`[`FRICTION_STEP_S`]`, β/(1 m/s))`:
//! 1 ms resolves the vehicle's modes (the fastest, axle hop on a stuck leaf spring, is
//! ≈ 20 Hz) and the β rule keeps the friction law's rate `|u̇|/β` inside RK4's stability
//! limit (`h·|u̇|/β < 2.8`) for deflection rates up to ≈ 2.8 m/s. A stability guard refines one
//! road interval further, so that `h·rate/β ≤ 1`, when the deflection rate at its start plus the
//! fastest tyre compression rate would otherwise exceed `β/h` (`k ≥ Δt·(|u̇| + max|ẏ − ż_u|)/β`:
//! deep ruts and steps, never ordinary roads),
//! and each friction force is kept within ±F_c, as the exact solution is. After such an impact
//! the bouncing that follows is sensitive to the step; the impact peaks are not (the pothole
//! test). The road stays piecewise linear and every RK4 step
//! lies inside one road interval. A tyre carries `k_t δ + c_t(ẏ − ż_u)` while `δ > 0` and
//! nothing in the air, evaluated at every RK4 stage; lift-off is counted at step ends (no switch
//! search: the RK4 steps are a few hundredths of an axle-hop period). Measured on the
//! friction preset over an IRI 4 road at 80 km/h (`tests/leaf_friction.rs`): the largest force
//! error against a 32× finer run is 9e-5 of the static load at the preset's h = 1 ms and 4e-5
//! at 0.5 ms, falling ≈ 2–4× per halving (second order where `|u̇|` and contact kink); with
//! negligible friction the RK4 path agrees with the exact maps to 6e-7 of the static load.
//! A resumed run carries the friction forces in its saved state.

use std::sync::OnceLock;

use nalgebra::DMatrix;

use super::pitch_plane::{Assembly, PitchPlaneVehicle};
use super::LeafFriction;
use super::{LoadMode, RunStats};
use crate::{Error, Result};

/// log₂ of the time units per step used to locate switches.
const UNIT_BITS: usize = 30;
const LEVELS: usize = UNIT_BITS + 1;
/// log₂ of the check points per step on the slow path.
const CHECK_BITS: usize = 6;
/// Largest number of axles (contact modes are 2^axles, built lazily).
pub const MAX_AXLES: usize = 12;
/// Upper bound on mode switches inside one step (a guard against chattering contact).
pub const MAX_SWITCHES_PER_STEP: usize = 64;
/// Largest RK4 step (s) of a vehicle with leaf-spring friction; the step is also at most
/// β/(1 m/s) for its smallest characteristic deflection β (module doc, "Leaf-spring friction").
pub const FRICTION_STEP_S: f64 = 1e-3;
/// The deflection rate (m/s) below which the friction law's RK4 step β/rate is kept.
const FRICTION_RATE_M_PER_S: f64 = 1.0;

/// Exact map of one mode over one duration, `ns × (ns + 2·na + 1)` acting on `[x, y, s, 1]`,
/// stored four rows at a time: `w[p·width + c][r]` is row `4p + r`, column `c` (rows past `ns`
/// are zero). [`PitchPlaneSim::apply`] then forms four rows' dot products side by side, each in
/// the order of [`dot`], so the vector unit works on four independent sums.
#[derive(Debug, Clone)]
struct Map {
    w: Vec<[f64; 4]>,
}

#[derive(Debug)]
struct ModeMaps {
    /// The map over one whole step (2^UNIT_BITS units): all the contact-keeping steps need.
    step: Map,
    /// `levels[j]`: the map over `2^j` units, built on the first switch search in this mode
    /// (31 matrix exponentials a run without lift-off never needs).
    fine: OnceLock<std::result::Result<Vec<Map>, String>>,
}

/// Tyre forces of one run: `forces_n[i][m]` is axle `i`'s force (N, ≥ 0) when it is at road
/// sample `first_index[i] + m`; every axle has the same number of samples.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AxleForces {
    /// Road sample of each axle at the start of the run.
    pub first_index: Vec<usize>,
    /// Force histories, one per axle, indexed by time step.
    pub forces_n: Vec<Vec<f64>>,
}

impl AxleForces {
    /// Samples per axle.
    pub fn steps(&self) -> usize {
        self.forces_n.first().map_or(0, Vec::len)
    }
}

/// A pitch-plane vehicle prepared for one speed and profile spacing.
#[derive(Debug)]
pub struct PitchPlaneSim {
    asm: Assembly,
    speed: f64,
    dx: f64,
    dt: f64,
    /// Reduced coordinates n; states 2n.
    n: usize,
    na: usize,
    width: usize,
    offsets: Vec<usize>,
    n_max: usize,
    dof: Vec<usize>,
    kt: Vec<f64>,
    /// Tyre damping per axle (N·s/m).
    ct: Vec<f64>,
    static_load: Vec<f64>,
    static_deflection: Vec<f64>,
    minv: DMatrix<f64>,
    /// Cholesky factor of K (all tyres in contact), for the static start on an uneven road.
    kchol: nalgebra::Cholesky<f64, nalgebra::Dyn>,
    /// The rigid unit vertical translation in reduced coordinates (velocities zero): the static
    /// equilibrium on a road raised by 1 m under every axle.
    translation: Vec<f64>,
    modes: Vec<OnceLock<std::result::Result<Box<ModeMaps>, String>>>,
    /// The nonlinear model of a vehicle with leaf-spring friction (None: linear, exact maps).
    friction: Option<FrictionModel>,
}

/// What the RK4 integration of a vehicle with leaf-spring friction needs (module doc,
/// "Leaf-spring friction"); matrices row-major n × n.
#[derive(Debug)]
struct FrictionModel {
    minv: Vec<f64>,
    /// K and C of the suspensions alone (tyres are applied as forces, with their contact).
    k_susp: Vec<f64>,
    c_susp: Vec<f64>,
    /// Deflection vector and law of every friction element.
    elements: Vec<(Vec<f64>, LeafFriction)>,
    /// RK4 steps per road sample.
    substeps: usize,
}

impl PitchPlaneSim {
    /// Prepares `vehicle` at `speed_m_per_s` over a profile spaced `dx_m`.
    pub fn new(vehicle: &PitchPlaneVehicle, speed_m_per_s: f64, dx_m: f64) -> Result<Self> {
        let mut errors = Vec::new();
        vehicle.collect_problems("pitch-plane simulation", "vehicle", &mut errors);
        super::simulate::check_speed_and_spacing("pitch-plane simulation", speed_m_per_s, dx_m, &mut errors);
        let na = vehicle.axle_count();
        if na > MAX_AXLES {
            errors.push(Error::input(
                "pitch-plane simulation",
                "vehicle.axle_groups",
                format!("at most {MAX_AXLES} axles are supported, got {na}"),
                None,
            ));
        }
        super::quarter_car::into_result(errors)?;
        let asm = vehicle.assemble()?;
        let n = asm.dofs();
        let front = asm.axles.iter().map(|a| a.position_m).fold(f64::INFINITY, f64::min);
        let offsets: Vec<usize> = asm.axles.iter().map(|a| ((a.position_m - front) / dx_m).round() as usize).collect();
        let n_max = offsets.iter().copied().max().unwrap_or(0);
        let minv = asm
            .mass
            .clone()
            .cholesky()
            .ok_or_else(|| Error::numerical("pitch-plane simulation", "mass matrix is not positive definite"))?
            .inverse();
        let kchol =
            asm.stiffness.clone().cholesky().ok_or_else(|| {
                Error::numerical("pitch-plane simulation", "stiffness matrix is not positive definite")
            })?;
        let mut lift = nalgebra::DVector::zeros(n);
        for a in &asm.axles {
            lift[a.dof] += a.tyre_stiffness_n_per_m;
        }
        let mut translation = vec![0.0; 2 * n];
        translation[..n].copy_from_slice(kchol.solve(&lift).as_slice());
        let sim = PitchPlaneSim {
            translation,
            kchol,
            speed: speed_m_per_s,
            dx: dx_m,
            dt: dx_m / speed_m_per_s,
            n,
            na,
            width: 2 * n + 2 * na + 1,
            offsets,
            n_max,
            dof: asm.axles.iter().map(|a| a.dof).collect(),
            kt: asm.axles.iter().map(|a| a.tyre_stiffness_n_per_m).collect(),
            ct: asm.axles.iter().map(|a| a.tyre_damping_ns_per_m).collect(),
            static_load: asm.axles.iter().map(|a| a.static_load_n).collect(),
            static_deflection: asm.axles.iter().map(|a| a.static_load_n / a.tyre_stiffness_n_per_m).collect(),
            minv,
            modes: (0..1usize << na).map(|_| OnceLock::new()).collect(),
            friction: None,
            asm,
        };
        if sim.asm.friction.is_empty() {
            sim.maps(0)?;
            Ok(sim)
        } else {
            let beta = sim.asm.friction.iter().map(|e| e.law.deflection_m).fold(f64::INFINITY, f64::min);
            Ok(sim.with_friction_step(FRICTION_STEP_S.min(beta / FRICTION_RATE_M_PER_S)))
        }
    }

    /// The same simulator integrating the friction model with RK4 steps of at most `h_s`
    /// seconds (a whole number per road sample); a vehicle without friction is unchanged. For
    /// convergence checks: the default is [`FRICTION_STEP_S`] or β/(1 m/s) if smaller.
    pub fn with_friction_step(mut self, h_s: f64) -> Self {
        if self.asm.friction.is_empty() {
            return self;
        }
        let n = self.n;
        let rows =
            |m: &DMatrix<f64>| (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).map(|(i, j)| m[(i, j)]).collect();
        let (mut k, mut c) = (self.asm.stiffness.clone(), self.asm.damping.clone());
        for (i, &d) in self.dof.iter().enumerate() {
            k[(d, d)] -= self.kt[i];
            c[(d, d)] -= self.ct[i];
        }
        self.friction = Some(FrictionModel {
            minv: rows(&self.minv),
            k_susp: rows(&k),
            c_susp: rows(&c),
            elements: self.asm.friction.iter().map(|e| (e.deflection.as_slice().to_vec(), e.law)).collect(),
            substeps: ((self.dt / h_s) - 1e-9).ceil().max(1.0) as usize,
        });
        self
    }

    /// The assembled linear model.
    pub fn assembly(&self) -> &Assembly {
        &self.asm
    }
    /// Speed (m/s).
    pub fn speed_m_per_s(&self) -> f64 {
        self.speed
    }
    /// Profile spacing (m).
    pub fn dx_m(&self) -> f64 {
        self.dx
    }
    /// Time step dx/V (s).
    pub fn dt_s(&self) -> f64 {
        self.dt
    }
    /// Each axle's snapped distance behind the front axle, in samples.
    pub fn offsets(&self) -> &[usize] {
        &self.offsets
    }
    /// Static tyre loads (N), in axle order.
    pub fn static_loads_n(&self) -> &[f64] {
        &self.static_load
    }

    /// The augmented continuous-time matrix of contact mode `mask` (bit i set: axle i airborne).
    fn augmented(&self, mask: usize) -> DMatrix<f64> {
        let (n, na) = (self.n, self.na);
        let mut k = self.asm.stiffness.clone();
        for i in 0..na {
            if mask & (1 << i) != 0 {
                k[(self.dof[i], self.dof[i])] -= self.kt[i];
            }
        }
        // An airborne axle loses its tyre damper too.
        let mut c = self.asm.damping.clone();
        for i in 0..na {
            if mask & (1 << i) != 0 {
                c[(self.dof[i], self.dof[i])] -= self.ct[i];
            }
        }
        let mk = &self.minv * k;
        let mc = &self.minv * c;
        let mut m = DMatrix::zeros(self.width, self.width);
        for i in 0..n {
            m[(i, n + i)] = 1.0;
            for j in 0..n {
                m[(n + i, j)] = -mk[(i, j)];
                m[(n + i, n + j)] = -mc[(i, j)];
            }
        }
        let konst = 2 * n + 2 * na;
        for a in 0..na {
            let d = self.dof[a];
            let airborne = mask & (1 << a) != 0;
            for i in 0..n {
                if airborne {
                    m[(n + i, konst)] -= self.minv[(i, d)] * self.static_load[a];
                } else {
                    m[(n + i, 2 * n + a)] = self.minv[(i, d)] * self.kt[a];
                    m[(n + i, 2 * n + na + a)] = self.minv[(i, d)] * self.ct[a];
                }
            }
            m[(2 * n + a, 2 * n + na + a)] = 1.0;
        }
        m
    }

    /// The exact map of mode `mask` over `2^j` units.
    fn level_map(&self, a: &DMatrix<f64>, mask: usize, j: usize) -> std::result::Result<Map, String> {
        let ns = 2 * self.n;
        let unit = self.dt / (1u64 << UNIT_BITS) as f64;
        let tau = unit * (1u64 << j) as f64;
        let e = (a * tau).exp();
        if e.iter().any(|v| !v.is_finite()) {
            return Err(format!("exp(M·{tau:e}) is not finite (mode {mask:#b})"));
        }
        let mut w = vec![[0.0; 4]; ns.div_ceil(4) * self.width];
        for i in 0..ns {
            for c in 0..self.width {
                w[(i / 4) * self.width + c][i % 4] = e[(i, c)];
            }
        }
        Ok(Map { w })
    }

    fn build_mode(&self, mask: usize) -> std::result::Result<ModeMaps, String> {
        let a = self.augmented(mask);
        Ok(ModeMaps { step: self.level_map(&a, mask, UNIT_BITS)?, fine: OnceLock::new() })
    }

    /// The maps of mode `mask` over every power of two of units (see [`ModeMaps::fine`]).
    fn fine_maps<'a>(&self, maps: &'a ModeMaps, mask: usize) -> Result<&'a [Map]> {
        let fine = maps.fine.get_or_init(|| {
            let a = self.augmented(mask);
            (0..LEVELS).map(|j| self.level_map(&a, mask, j)).collect()
        });
        match fine {
            Ok(levels) => Ok(levels),
            Err(e) => Err(Error::numerical("pitch-plane discretisation", e.clone())),
        }
    }

    fn maps(&self, mask: usize) -> Result<&ModeMaps> {
        match self.modes[mask].get_or_init(|| self.build_mode(mask).map(Box::new)) {
            Ok(m) => Ok(m),
            Err(e) => Err(Error::numerical("pitch-plane discretisation", e.clone())),
        }
    }

    /// `out = W·[x, y, s, 1]`.
    #[inline(always)]
    fn apply(&self, map: &Map, x: &[f64], y: &[f64], s: &[f64], out: &mut [f64]) {
        let ns = 2 * self.n;
        let na = self.na;
        for (p, block) in map.w.chunks_exact(self.width).enumerate() {
            let (rx, rest) = block.split_at(ns);
            let (ry, rest) = rest.split_at(na);
            let (rs, r1) = rest.split_at(na);
            let (dx, dy, ds) = (dot4(rx, x), dot4(ry, y), dot4(rs, s));
            for r in 0..4.min(ns - 4 * p) {
                out[4 * p + r] = dx[r] + (dy[r] + ds[r]) + r1[0][r];
            }
        }
    }

    /// Exact state after `units` units from unit time `t` in the mode of `maps`.
    #[allow(clippy::too_many_arguments)]
    fn advance(&self, levels: &[Map], x: &[f64], mut t: u64, units: u64, y: &[f64], s: &[f64], unit: f64) -> Vec<f64> {
        let mut cur = x.to_vec();
        let mut next = vec![0.0; cur.len()];
        let mut yt = vec![0.0; self.na];
        for j in (0..LEVELS).rev() {
            if units & (1u64 << j) != 0 {
                road_at(y, s, t as f64 * unit, &mut yt);
                self.apply(&levels[j], &cur, &yt, s, &mut next);
                std::mem::swap(&mut cur, &mut next);
                t += 1u64 << j;
            }
        }
        cur
    }

    /// Tyre deflection δ (m, compression positive) of axle `i` in state `x` (positions first)
    /// with road `yt` under the axles: static deflection + road − axle position.
    #[inline(always)]
    fn tyre_deflection(&self, i: usize, x: &[f64], yt: &[f64]) -> f64 {
        self.static_deflection[i] + yt[i] - x[self.dof[i]]
    }

    /// Bit set of axles that violate mode `mask` in state `x` with road `yt` under them.
    fn violations(&self, x: &[f64], yt: &[f64], mask: usize) -> usize {
        let mut bits = 0;
        for i in 0..self.na {
            let delta = self.tyre_deflection(i, x, yt);
            let air = mask & (1 << i) != 0;
            if (air && delta > 0.0) || (!air && delta < 0.0) || !delta.is_finite() {
                bits |= 1 << i;
            }
        }
        bits
    }

    /// Tyre forces of a dynamic run over `road_m` (elevations at spacing dx), written into `out`
    /// (buffers reused). Errors if the road is shorter than the vehicle or not finite.
    pub fn tyre_forces(&self, road_m: &[f64], out: &mut AxleForces) -> Result<RunStats> {
        self.tyre_forces_resumable(None, road_m, None, out).map(|r| r.0)
    }

    /// A dynamic run that starts from a saved state and/or saves one, so that a long lead-in is
    /// simulated once ([`crate::simulation`]). `start`: a state returned by an earlier call (None:
    /// static equilibrium on the road under the axles). `save_at = Some(m)`: also return the state
    /// at step `m` — when the rearmost axle is at road sample `m` — re-expressed for a run over
    /// `road_m[m..]` (states are relative to the first road sample's elevation, so it is shifted
    /// by the rigid vertical translation of `road_m[0] − road_m[m]`). A run over `road_m[m..]`
    /// from that state continues the trajectory to rounding; and since a constant offset of the
    /// whole road moves the vehicle rigidly, it also continues it on that road lowered or raised
    /// by a constant.
    pub fn tyre_forces_resumable(
        &self,
        start: Option<&[f64]>,
        road_m: &[f64],
        save_at: Option<usize>,
        out: &mut AxleForces,
    ) -> Result<(RunStats, Option<Vec<f64>>)> {
        self.prepare_out(road_m, out)?;
        let (kt, ct, d) = (&self.kt, &self.ct, &self.static_deflection);
        let (dof, n, dt) = (&self.dof, self.n, self.dt);
        let first: Vec<usize> = self.offsets.iter().map(|&o| self.n_max - o).collect();
        let len = road_m.len();
        let mut saved = None;
        let stats = self.run(road_m, start, |m, x, mask, yt| {
            for i in 0..kt.len() {
                out.forces_n[i][m] = if mask & (1 << i) != 0 {
                    0.0
                } else if ct[i] == 0.0 {
                    kt[i] * (d[i] + yt[i] - x[dof[i]]).max(0.0)
                } else {
                    // As the quarter-car: ẏ from the centred difference of the road at the
                    // axle's sample; contact is still δ > 0, and a tyre springing back fast
                    // carries 0, not a pull.
                    let j = first[i] + m;
                    let (a, b) = (j.saturating_sub(1), (j + 1).min(len - 1));
                    let ydot = if b > a { (road_m[b] - road_m[a]) / ((b - a) as f64 * dt) } else { 0.0 };
                    (kt[i] * (d[i] + yt[i] - x[dof[i]]) + ct[i] * (ydot - x[n + dof[i]])).max(0.0)
                };
            }
            if save_at == Some(m) {
                saved = Some(x.to_vec());
            }
        })?;
        if let (Some(mut x), Some(m)) = (saved.take(), save_at) {
            let shift = road_m[0] - road_m[m];
            for (xi, ti) in x.iter_mut().zip(self.translation.iter()) {
                *xi += shift * ti;
            }
            saved = Some(x);
        }
        Ok((stats, saved))
    }

    /// Tyre forces in the given [`LoadMode`] (static: every axle's W at every sample).
    pub fn forces(&self, mode: LoadMode, road_m: &[f64], out: &mut AxleForces) -> Result<RunStats> {
        match mode {
            LoadMode::Dynamic => self.tyre_forces(road_m, out),
            LoadMode::Static => {
                self.prepare_out(road_m, out)?;
                for (f, &w) in out.forces_n.iter_mut().zip(&self.static_load) {
                    f.iter_mut().for_each(|v| *v = w);
                }
                Ok(RunStats { points: out.steps(), ..RunStats::default() })
            }
        }
    }

    /// The state history `[q, q̇]` (relative to static equilibrium, positions relative to the
    /// first road sample; then the friction forces, if any) of a run from `start` (None:
    /// equilibrium), for diagnostics and tests.
    pub fn states(&self, road_m: &[f64], start: Option<&[f64]>) -> Result<(Vec<Vec<f64>>, RunStats)> {
        let steps = self.steps(road_m)?;
        let mut states = vec![Vec::new(); steps];
        let stats = self.run(road_m, start, |m, x, _, _| states[m] = x.to_vec())?;
        Ok((states, stats))
    }

    fn steps(&self, road_m: &[f64]) -> Result<usize> {
        if road_m.len() <= self.n_max {
            return Err(Error::input(
                "pitch-plane run",
                "road",
                format!(
                    "{} samples cannot hold the vehicle ({} samples from first to last axle)",
                    road_m.len(),
                    self.n_max + 1
                ),
                Some("pass a longer profile"),
            ));
        }
        Ok(road_m.len() - self.n_max)
    }

    fn prepare_out(&self, road_m: &[f64], out: &mut AxleForces) -> Result<()> {
        let steps = self.steps(road_m)?;
        out.first_index.clear();
        out.first_index.extend(self.offsets.iter().map(|&o| self.n_max - o));
        out.forces_n.resize(self.na, Vec::new());
        for f in &mut out.forces_n {
            f.clear();
            f.resize(steps, 0.0);
        }
        Ok(())
    }

    /// The integration loop; `sink(m, x, mask, y_under_axles)` at every step (m = 0 initial).
    fn run<F: FnMut(usize, &[f64], usize, &[f64])>(
        &self,
        road_m: &[f64],
        start: Option<&[f64]>,
        mut sink: F,
    ) -> Result<RunStats> {
        let steps = self.steps(road_m)?;
        let mut stats = RunStats { points: steps, ..RunStats::default() };
        if let Some(i) = road_m.iter().position(|v| !v.is_finite()) {
            return Err(Error::numerical(
                "pitch-plane run",
                format!("road elevation at index {i} is {} (every elevation must be finite)", road_m[i]),
            ));
        }
        let ns = 2 * self.n;
        let na = self.na;
        let y_ref = road_m[0];
        let mut y0 = vec![0.0; na];
        for i in 0..na {
            y0[i] = road_m[self.n_max - self.offsets[i]] - y_ref;
        }
        // A vehicle with friction carries one friction force per element after [q, q̇].
        let states = ns + self.friction.as_ref().map_or(0, |f| f.elements.len());
        let x = match start {
            Some(s) if s.len() == states => s.to_vec(),
            Some(s) => {
                return Err(Error::numerical(
                    "pitch-plane run",
                    format!("start state has {} components, expected {states}", s.len()),
                ))
            }
            None => {
                // Static equilibrium on the road under the axles: K q = Σ k_t,i e_i y_i (no
                // friction force locked in).
                let mut f = nalgebra::DVector::zeros(self.n);
                for i in 0..na {
                    f[self.dof[i]] += self.kt[i] * y0[i];
                }
                let q = self.kchol.solve(&f);
                let mut x = vec![0.0; states];
                x[..self.n].copy_from_slice(q.as_slice());
                x
            }
        };
        if let Some(model) = &self.friction {
            return self.run_rk4(model, road_m, x, y0, stats, sink);
        }
        let mut x = x;
        let mut mask = self.violations(&x, &y0, 0);
        let mut y = vec![0.0; na];
        let mut y1 = y0;
        let mut s = vec![0.0; na];
        let mut x1 = vec![0.0; ns];
        sink(0, &x, mask, &y1);
        let h = self.dt;
        for m in 0..steps - 1 {
            self.road_interval(road_m, m, (&mut y, &mut y1, &mut s));
            let maps = self.maps(mask)?;
            self.apply(&maps.step, &x, &y, &s, &mut x1);
            let ok = s.iter().enumerate().all(|(i, &si)| {
                let sig = if mask & (1 << i) != 0 { -1.0 } else { 1.0 };
                let vi = self.n + self.dof[i];
                let g0 = sig * self.tyre_deflection(i, &x, &y);
                let g1 = sig * self.tyre_deflection(i, &x1, &y1);
                let bound = 0.25 * h * ((si - x[vi]).abs() + (si - x1[vi]).abs());
                g1 >= 0.0 && g0.min(g1) >= bound
            });
            if ok {
                std::mem::swap(&mut x, &mut x1);
                stats.airborne_time_s += h * mask.count_ones() as f64;
            } else {
                self.switching_step(&mut x, &mut mask, &y, &s, &mut stats)?;
            }
            stats.airborne_samples += mask.count_ones() as usize;
            sink(m + 1, &x, mask, &y1);
        }
        if !x.iter().all(|v| v.is_finite()) {
            return Err(Error::numerical("pitch-plane run", "the vehicle state became non-finite"));
        }
        Ok(stats)
    }

    /// The road under every axle over step `m`: elevations at its start `y` and end `y1`
    /// (relative to the first sample) and slopes `s` in time.
    #[inline(always)]
    fn road_interval(&self, road_m: &[f64], m: usize, (y, y1, s): (&mut [f64], &mut [f64], &mut [f64])) {
        let (y_ref, inv_dt) = (road_m[0], 1.0 / self.dt);
        for i in 0..self.na {
            let j = self.n_max + m - self.offsets[i];
            y[i] = road_m[j] - y_ref;
            y1[i] = road_m[j + 1] - y_ref;
            s[i] = (road_m[j + 1] - road_m[j]) * inv_dt;
        }
    }

    /// The integration loop of a vehicle with leaf-spring friction (module doc, "Leaf-spring
    /// friction"): `substeps` classical RK4 steps per road sample on the state
    /// `[q, q̇, f_1..f_m]` from `x`, the tyres in contact while their deflection is positive;
    /// `y1` is the road under the axles at the start (relative to the first sample).
    fn run_rk4<F: FnMut(usize, &[f64], usize, &[f64])>(
        &self,
        model: &FrictionModel,
        road_m: &[f64],
        mut x: Vec<f64>,
        mut y1: Vec<f64>,
        mut stats: RunStats,
        mut sink: F,
    ) -> Result<RunStats> {
        let (n, na) = (self.n, self.na);
        let steps = stats.points;
        let len = x.len();
        let (mut y, mut s) = (vec![0.0; na], vec![0.0; na]);
        let mut force = vec![0.0; n];
        let mut k = [vec![0.0; len], vec![0.0; len], vec![0.0; len], vec![0.0; len]];
        let mut trial = vec![0.0; len];
        // In the air unless the tyre deflection is positive (as in `friction_rhs`).
        let airborne = |x: &[f64], yt: &[f64]| {
            (0..na)
                .filter(|&i| {
                    let delta = self.tyre_deflection(i, x, yt);
                    delta.is_nan() || delta <= 0.0
                })
                .fold(0, |m, i| m | (1 << i))
        };
        let mut mask = airborne(&x, &y1);
        sink(0, &x, mask, &y1);
        let mut yt = vec![0.0; na];
        for m in 0..steps - 1 {
            self.road_interval(road_m, m, (&mut y, &mut y1, &mut s));
            // Stability guard of the friction law (module doc): more steps in this interval if
            // the deflection rates could make h·|u̇|/β exceed 1 (a deep rut or a step in the
            // road; never on ordinary roads). Bound: the current rate plus the largest rate at
            // which a tyre is being compressed or released (what an impact can pass on).
            let tyre_rate = (0..na).map(|i| (s[i] - x[n + self.dof[i]]).abs()).fold(0.0f64, f64::max);
            let needed = model
                .elements
                .iter()
                .map(|(dir, law)| (dot(dir, &x[n..2 * n]).abs() + tyre_rate) * self.dt / law.deflection_m)
                .fold(0.0f64, f64::max);
            let substeps = if needed <= model.substeps as f64 { model.substeps } else { needed.ceil() as usize };
            let h = self.dt / substeps as f64;
            for sub in 0..substeps {
                let t = sub as f64 * h;
                // Stage `stage` at t + frac·h from x + frac·h·k[stage − 1].
                for (stage, frac) in [0.0, 0.5, 0.5, 1.0].into_iter().enumerate() {
                    for c in 0..len {
                        trial[c] = if stage == 0 { x[c] } else { x[c] + frac * h * k[stage - 1][c] };
                    }
                    road_at(&y, &s, t + frac * h, &mut yt);
                    self.friction_rhs(model, &trial, &yt, &s, &mut k[stage], &mut force);
                }
                for c in 0..len {
                    x[c] += h / 6.0 * (k[0][c] + 2.0 * k[1][c] + 2.0 * k[2][c] + k[3][c]);
                }
                // |f| ≤ F_c holds for the exact solution; keep it for the numerical one.
                for (f, (_, law)) in x[2 * n..].iter_mut().zip(&model.elements) {
                    *f = f.clamp(-law.coulomb_force_n, law.coulomb_force_n);
                }
                road_at(&y, &s, t + h, &mut yt);
                let now = airborne(&x, &yt);
                stats.liftoff_events += (now & !mask).count_ones() as usize;
                stats.airborne_time_s += h * now.count_ones() as f64;
                mask = now;
            }
            stats.airborne_samples += mask.count_ones() as usize;
            sink(m + 1, &x, mask, &y1);
        }
        if !x.iter().all(|v| v.is_finite()) {
            return Err(Error::numerical("pitch-plane run", "the vehicle state became non-finite"));
        }
        Ok(stats)
    }

    /// `dx/dt` of the friction model at state `x` with road `yt` (slopes `s`) under the axles:
    /// `M q̈ = −K_s q − C_s q̇ − Σ_e e f_e + Σ_i e_i (F_i − W_i)`, with the tyre force relative to
    /// static `F_i − W_i = k_t (y_i − z_i) + c_t (ẏ_i − ż_i)` in contact (`δ_i > 0`) and `−W_i`
    /// in the air, and `ḟ_e` from [`LeafFriction::rate`] at `u̇_e = eᵀq̇`.
    #[inline]
    fn friction_rhs(&self, model: &FrictionModel, x: &[f64], yt: &[f64], s: &[f64], out: &mut [f64], g: &mut [f64]) {
        let n = self.n;
        let (q, v) = (&x[..n], &x[n..2 * n]);
        for ((gi, kr), cr) in g.iter_mut().zip(model.k_susp.chunks_exact(n)).zip(model.c_susp.chunks_exact(n)) {
            *gi = -(dot(kr, q) + dot(cr, v));
        }
        for (e, (dir, law)) in model.elements.iter().enumerate() {
            let f = x[2 * n + e];
            let u_dot = dot(dir, v);
            out[2 * n + e] = law.rate(f, u_dot);
            for i in 0..n {
                g[i] -= dir[i] * f;
            }
        }
        for a in 0..self.na {
            let d = self.dof[a];
            let delta = self.tyre_deflection(a, q, yt);
            g[d] += if delta > 0.0 {
                self.kt[a] * (yt[a] - q[d]) + self.ct[a] * (s[a] - v[d])
            } else {
                -self.static_load[a]
            };
        }
        out[..n].copy_from_slice(v);
        for i in 0..n {
            out[n + i] = dot(&model.minv[i * n..(i + 1) * n], g);
        }
    }

    /// The slow path of one step: walk it at check points and cross every switch exactly.
    #[cold]
    #[inline(never)]
    fn switching_step(
        &self,
        x: &mut Vec<f64>,
        mask: &mut usize,
        y: &[f64],
        s: &[f64],
        stats: &mut RunStats,
    ) -> Result<()> {
        stats.switch_searches += 1;
        let end: u64 = 1 << UNIT_BITS;
        let check: u64 = 1 << (UNIT_BITS - CHECK_BITS);
        let unit = self.dt / end as f64;
        let na = self.na;
        let mut yt = vec![0.0; na];
        let mut xn = vec![0.0; x.len()];
        let mut t = 0u64;
        let mut switches = 0;
        while t < end {
            let maps = self.fine_maps(self.maps(*mask)?, *mask)?;
            let airborne = mask.count_ones() as f64;
            if switches >= MAX_SWITCHES_PER_STEP {
                *x = self.advance(maps, x, t, end - t, y, s, unit);
                stats.airborne_time_s += (end - t) as f64 * unit * airborne;
                break;
            }
            let t1 = ((t / check + 1) * check).min(end);
            let x1 = self.advance(maps, x, t, t1 - t, y, s, unit);
            road_at(y, s, t1 as f64 * unit, &mut yt);
            if self.violations(&x1, &yt, *mask) == 0 {
                stats.airborne_time_s += (t1 - t) as f64 * unit * airborne;
                *x = x1;
                t = t1;
                continue;
            }
            // Bisection: the last unit time in [t, t1) at which every axle is valid.
            let mut tt = t;
            let mut xw = x.clone();
            for j in (0..LEVELS).rev() {
                let step = 1u64 << j;
                if tt + step < t1 {
                    road_at(y, s, tt as f64 * unit, &mut yt);
                    self.apply(&maps[j], &xw, &yt, s, &mut xn);
                    road_at(y, s, (tt + step) as f64 * unit, &mut yt);
                    if self.violations(&xn, &yt, *mask) == 0 {
                        tt += step;
                        std::mem::swap(&mut xw, &mut xn);
                    }
                }
            }
            road_at(y, s, tt as f64 * unit, &mut yt);
            self.apply(&maps[0], &xw, &yt, s, &mut xn);
            tt += 1;
            road_at(y, s, tt as f64 * unit, &mut yt);
            let flips = self.violations(&xn, &yt, *mask);
            stats.airborne_time_s += (tt - t) as f64 * unit * airborne;
            stats.liftoff_events += (flips & !*mask).count_ones() as usize;
            *mask ^= flips;
            *x = xn.clone();
            t = tt;
            switches += 1;
        }
        Ok(())
    }
}

/// Road elevations under every axle at time `tau` into the step.
#[inline(always)]
fn road_at(y: &[f64], s: &[f64], tau: f64, out: &mut [f64]) {
    for ((o, &a), &b) in out.iter_mut().zip(y).zip(s) {
        *o = a + b * tau;
    }
}

/// [`dot`] of four rows with one vector (`rows[k][r]` = row `r`, column `k`), each row's sum in
/// the same order as [`dot`]'s, so each lane is the same number `dot` gives.
#[inline(always)]
fn dot4(rows: &[[f64; 4]], b: &[f64]) -> [f64; 4] {
    let mut acc = [[0.0f64; 4]; 4];
    let chunks = rows.len() / 4;
    for c in 0..chunks {
        for l in 0..4 {
            let (w, v) = (rows[4 * c + l], b[4 * c + l]);
            for r in 0..4 {
                acc[l][r] += w[r] * v;
            }
        }
    }
    let mut tail = [0.0f64; 4];
    for k in 4 * chunks..rows.len() {
        for r in 0..4 {
            tail[r] += rows[k][r] * b[k];
        }
    }
    std::array::from_fn(|r| (acc[0][r] + acc[1][r]) + (acc[2][r] + acc[3][r]) + tail[r])
}

/// Dot product with four partial sums (a short dependency chain; deterministic order).
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let chunks = a.len() / 4;
    for c in 0..chunks {
        for l in 0..4 {
            acc[l] += a[4 * c + l] * b[4 * c + l];
        }
    }
    let mut tail = 0.0;
    for k in 4 * chunks..a.len() {
        tail += a[k] * b[k];
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

#[cfg(test)]
mod tests {
    use super::{dot, dot4};

    #[test]
    fn four_row_dot_gives_each_rows_dot_bit_for_bit() {
        // Oracle: `dot` of each row on its own (the order every map application used before
        // rows were interleaved), for lengths with and without a tail.
        for len in [1usize, 3, 4, 7, 16, 27] {
            let rows: Vec<Vec<f64>> = (0..4)
                .map(|r| {
                    (0..len).map(|k| ((k * 7 + r * 3) as f64 * 0.37).sin() * 10f64.powi((k % 5) as i32 - 2)).collect()
                })
                .collect();
            let v: Vec<f64> = (0..len).map(|k| (k as f64 * 1.3).cos() - 0.2).collect();
            let interleaved: Vec<[f64; 4]> = (0..len).map(|k| std::array::from_fn(|r| rows[r][k])).collect();
            let got = dot4(&interleaved, &v);
            for r in 0..4 {
                assert_eq!(got[r].to_bits(), dot(&rows[r], &v).to_bits(), "len {len}, row {r}");
            }
        }
    }
}
