//! Time integration of the quarter-car over a road profile: exact discretisation, wheel lift-off.
//!
//! ## Input and time base
//!
//! The road `y(x)` is a profile sampled at `x_i = i·dx` (m, elevation positive up), taken as
//! **piecewise linear between samples** (first-order hold). The vehicle moves at a constant speed
//! `V`, so the sample interval in time is `Δt = dx/V` and within an interval the road under the
//! tyre is `y(t) = y_i + s·t` with slope-rate `s = (y_{i+1} − y_i)/Δt`.
//!
//! ## Discretisation
//!
//! Each contact mode is a linear (affine) system, written with the augmented state
//! `ξ = [x, y, s, 1]` (7 components; `ẏ = s`, `ṡ = 0`):
//!
//! ```text
//! in contact: ẋ = A_c x + b y            b = [0, 0, 0, k_t/m_u]
//! airborne:   ẋ = A_a x + f              f = [0, 0, 0, −W/m_u],  A_a = A_c without k_t
//! ξ(t+τ) = exp(M τ) ξ(t)                 M = [[A, b, 0, f], [0, 0, 1, 0], [0, 0, 0, 0], [0, 0, 0, 0]]
//! ```
//!
//! so `x(t+τ) = Φ(τ) x + g_y(τ) y(t) + g_s(τ) s + g_1(τ)` is **exact** for a piecewise-linear road
//! in either mode, at any step size. The matrix exponentials (nalgebra's Padé scaling-and-squaring
//! `exp`) are computed once per (car, speed, dx, sub-steps) when a [`QuarterCarSim`] is built and
//! reused for every run. Each profile interval may be split into `substeps` equal sub-steps.
//!
//! ## Wheel lift-off (a piecewise-linear, continuous system)
//!
//! The tyre force is `F = k_t·max(0, δ)` with the tyre deflection `δ = W/k_t + y − z_u`: the wheel
//! is in contact while `δ > 0` and airborne while `δ ≤ 0`; both modes agree at `δ = 0`, so the
//! state is continuous through a switch (no impact). Within a sub-step the code detects a switch
//! (a sign change of `δ` at the sub-step end, or an interior dip of `δ` through zero: when `δ` is
//! small compared with `Δt_sub·|δ̇|`, the local minimum of the cubic Hermite interpolant of
//! `δ, δ̇` is refined by Newton's method on `δ̇ = 0` along the exact trajectory and its exact `δ`
//! decides) and locates it by bisection **on the exact trajectory**: the sub-step is divided into
//! `2^30` time units and exact maps for every power-of-two number of units are precomputed, so the
//! switch time is found to `Δt_sub/2^30` (≈ 4 ps at 0.1 m and 22.5 m/s) with 31 cheap
//! matrix–vector products and no run-time matrix exponential. The rest of the sub-step is then
//! integrated exactly in the new mode (further switches are handled the same way, at most
//! [`MAX_SWITCHES_PER_SUBSTEP`]). A lift-off event is a contact → air transition.
//!
//! The output force is never negative: `F_i = 0` at samples where the wheel is airborne and
//! `k_t·max(0, δ_i)` otherwise.
//!
//! ## Initial conditions and lead-in
//!
//! A run starts in static equilibrium at the first profile point (`z_s = z_u = y_0`, velocities
//! zero, wheel in contact). The start-up transient is the caller's business: pass a profile that
//! begins with a lead-in of road before the section of interest and discard the forces on the
//! lead-in; the caller chooses its length. The slowest transient is the steel set's body bounce
//! (ζ ≈ 0.05, ω ≈ 15.6 rad/s: time constant 1/(ζω) ≈ 1.3 s, ≈ 30 m at 22.5 m/s), so ≈ 140 m
//! brings it below 1 % and 200 m below 0.2 %; the air set settles about twice as fast.
//!
//! ## Units
//!
//! Road and states in m and m/s (positive up), forces in N (compression positive), time in s.

use nalgebra::SMatrix;
use serde::{Deserialize, Serialize};

use super::QuarterCar;
use crate::{Error, Result};

/// log₂ of the number of time units per sub-step used to locate contact-mode switches.
const UNIT_BITS: usize = 30;
/// Number of precomputed power-of-two step maps per mode (2⁰ … 2³⁰ units).
const LEVELS: usize = UNIT_BITS + 1;
/// Largest accepted number of internal sub-steps per profile interval.
pub const MAX_SUBSTEPS: usize = 4096;
/// Upper bound on contact-mode switches handled inside one sub-step (a safeguard against a
/// grazing contact chattering; the sub-step is then finished in the current mode).
pub const MAX_SWITCHES_PER_SUBSTEP: usize = 16;

/// Whether a vehicle applies its dynamic tyre force or only its static load (cases 0 and 2 of
/// the paper use static loads).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum LoadMode {
    /// Tyre force from the quarter-car simulation over the profile.
    #[default]
    Dynamic,
    /// The constant static wheel load W at every point.
    Static,
}

/// The state of a quarter-car at one profile point, for resuming a run
/// ([`QuarterCarSim::tyre_forces_resumable`]). Positions are relative to the road elevation at
/// that point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleState {
    /// [z_s, ż_s, z_u, ż_u] (m, m/s; positions relative to the road there, from equilibrium).
    pub x: [f64; 4],
    /// Whether the wheel is in the air.
    pub airborne: bool,
    /// Tyre deflection δ (m).
    pub tyre_deflection_m: f64,
}

impl VehicleState {
    /// Static equilibrium on the road.
    fn equilibrium(static_deflection: f64) -> Self {
        VehicleState { x: [0.0; 4], airborne: false, tyre_deflection_m: static_deflection }
    }
}

/// Counters of one run (work and lift-off), in the spirit of "assert the work counters".
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RunStats {
    /// Profile points simulated (= output length).
    pub points: usize,
    /// Number of contact → air transitions.
    pub liftoff_events: usize,
    /// Output samples at which the wheel was airborne (force 0).
    pub airborne_samples: usize,
    /// Total airborne time (s), from the located switch times.
    pub airborne_time_s: f64,
    /// Sub-steps that went through the switch search (a work counter; 0 on a road without
    /// near-lift-off events).
    pub switch_searches: usize,
}

/// Full state history of a run (diagnostics and tests; the hot path is
/// [`QuarterCarSim::tyre_forces`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trace {
    /// Time of each profile point, `i·Δt` (s).
    pub time_s: Vec<f64>,
    /// States `[z_s, ż_s, z_u, ż_u]` at each profile point (m, m/s; positive up; absolute, i.e.
    /// on the same datum as the road).
    pub states: Vec<[f64; 4]>,
    /// Tyre force at each point (N, ≥ 0).
    pub tyre_force_n: Vec<f64>,
    /// Whether the wheel was airborne at each point.
    pub airborne: Vec<bool>,
    /// Counters of the run.
    pub stats: RunStats,
}

/// Exact one-step map of one contact mode over one step length:
/// `x' = Φ x + g_y y + g_s s + g_1`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct StepMap {
    /// Φ stored by columns, `cols[j][i] = Φ_ij` (contiguous columns vectorise).
    cols: [[f64; 4]; 4],
    gy: [f64; 4],
    gs: [f64; 4],
    g1: [f64; 4],
}

impl StepMap {
    #[inline(always)]
    fn apply(&self, x: &[f64; 4], y: f64, s: f64) -> [f64; 4] {
        let c = &self.cols;
        let mut r = [0.0; 4];
        for (i, ri) in r.iter_mut().enumerate() {
            // Balanced sums: a short dependency chain from x to x'.
            *ri = (c[0][i] * x[0] + c[1][i] * x[1])
                + (c[2][i] * x[2] + c[3][i] * x[3])
                + (self.gy[i] * y + self.gs[i] * s + self.g1[i]);
        }
        r
    }

    /// [`Self::apply`] for the in-contact map (g_1 = 0).
    #[inline(always)]
    fn apply_contact(&self, x: &[f64; 4], y: f64, s: f64) -> [f64; 4] {
        let c = &self.cols;
        let mut r = [0.0; 4];
        for (i, ri) in r.iter_mut().enumerate() {
            *ri = (c[0][i] * x[0] + c[1][i] * x[1])
                + (c[2][i] * x[2] + c[3][i] * x[3])
                + (self.gy[i] * y + self.gs[i] * s);
        }
        r
    }

    /// [`Self::apply`] for the airborne map (g_y = g_s = 0).
    #[inline(always)]
    fn apply_air(&self, x: &[f64; 4]) -> [f64; 4] {
        let c = &self.cols;
        let mut r = [0.0; 4];
        for (i, ri) in r.iter_mut().enumerate() {
            *ri = (c[0][i] * x[0] + c[1][i] * x[1]) + (c[2][i] * x[2] + c[3][i] * x[3]) + self.g1[i];
        }
        r
    }

    /// The exact map over time `tau` of `ẋ = A x + b y + b_s s + f`, with `y` ramping at rate
    /// `s` (`b_s` carries the tyre damping's c_t·ẏ).
    fn exact(a: &nalgebra::Matrix4<f64>, b: &[f64; 4], bs: &[f64; 4], f: &[f64; 4], tau: f64) -> Result<Self> {
        let mut m = SMatrix::<f64, 7, 7>::zeros();
        for i in 0..4 {
            for j in 0..4 {
                m[(i, j)] = a[(i, j)];
            }
            m[(i, 4)] = b[i];
            m[(i, 5)] = bs[i];
            m[(i, 6)] = f[i];
        }
        m[(4, 5)] = 1.0;
        let e = (m * tau).exp();
        if e.iter().any(|v| !v.is_finite()) {
            return Err(Error::numerical("quarter-car discretisation", format!("exp(M·{tau:e}) is not finite")));
        }
        let mut map = StepMap { cols: [[0.0; 4]; 4], gy: [0.0; 4], gs: [0.0; 4], g1: [0.0; 4] };
        for i in 0..4 {
            for j in 0..4 {
                map.cols[j][i] = e[(i, j)];
            }
            map.gy[i] = e[(i, 4)];
            map.gs[i] = e[(i, 5)];
            map.g1[i] = e[(i, 6)];
        }
        Ok(map)
    }
}

/// A quarter-car prepared for one speed and profile spacing: holds the discretised matrices so
/// that runs over many profiles cost only matrix–vector products.
#[derive(Debug, Clone)]
pub struct QuarterCarSim {
    car: QuarterCar,
    speed: f64,
    dx: f64,
    dt: f64,
    substeps: usize,
    h_sub: f64,
    kt: f64,
    static_load: f64,
    static_deflection: f64,
    /// Full sub-step maps, [contact, air] (the hot path).
    full: [StepMap; 2],
    /// `levels[mode][j]`: exact map over `2^j` units of `h_sub / 2^UNIT_BITS`.
    levels: Box<[[StepMap; LEVELS]; 2]>,
}

impl QuarterCarSim {
    /// Prepares `car` at `speed_m_per_s` over a profile spaced `dx_m`, with `substeps` ≥ 1 equal
    /// internal sub-steps per profile interval (1 is exact between switches; more sub-steps only
    /// tighten the detection of very short contact/air episodes).
    pub fn new(car: &QuarterCar, speed_m_per_s: f64, dx_m: f64, substeps: usize) -> Result<Self> {
        let mut errors = Vec::new();
        car.collect_problems("quarter-car simulation", "suspension", &mut errors);
        check_speed_and_spacing("quarter-car simulation", speed_m_per_s, dx_m, &mut errors);
        if !(1..=MAX_SUBSTEPS).contains(&substeps) {
            errors.push(Error::input(
                "quarter-car simulation",
                "substeps",
                format!("must be between 1 and {MAX_SUBSTEPS}, got {substeps}"),
                Some("1 is exact between contact switches; use 4–16 only for a refinement check"),
            ));
        }
        super::quarter_car::into_result(errors)?;

        let dt = dx_m / speed_m_per_s;
        let h_sub = dt / substeps as f64;
        let w = car.static_load_n();
        let mu = car.unsprung_mass_kg;
        let b_contact = [0.0, 0.0, 0.0, car.tyre_stiffness_n_per_m / mu];
        let bs_contact = [0.0, 0.0, 0.0, car.tyre_damping_ns_per_m / mu];
        let f_air = [0.0, 0.0, 0.0, -w / mu];
        let a_contact = car.system_matrix(true);
        let a_air = car.system_matrix(false);
        let unit = h_sub / (1u64 << UNIT_BITS) as f64;
        let mut maps = Vec::with_capacity(2);
        for (a, b, bs, f) in [(&a_contact, &b_contact, &bs_contact, &[0.0; 4]), (&a_air, &[0.0; 4], &[0.0; 4], &f_air)]
        {
            let mut level = Vec::with_capacity(LEVELS);
            for j in 0..LEVELS {
                level.push(StepMap::exact(a, b, bs, f, unit * (1u64 << j) as f64)?);
            }
            let level: [StepMap; LEVELS] = level.try_into().expect("LEVELS maps");
            maps.push(level);
        }
        let levels: Box<[[StepMap; LEVELS]; 2]> = Box::new([maps[0], maps[1]]);
        Ok(QuarterCarSim {
            car: *car,
            speed: speed_m_per_s,
            dx: dx_m,
            dt,
            substeps,
            h_sub,
            kt: car.tyre_stiffness_n_per_m,
            static_load: w,
            static_deflection: w / car.tyre_stiffness_n_per_m,
            full: [levels[0][UNIT_BITS], levels[1][UNIT_BITS]],
            levels,
        })
    }

    /// The car being simulated.
    pub fn car(&self) -> &QuarterCar {
        &self.car
    }
    /// Speed (m/s).
    pub fn speed_m_per_s(&self) -> f64 {
        self.speed
    }
    /// Profile spacing (m).
    pub fn dx_m(&self) -> f64 {
        self.dx
    }
    /// Time between profile points, dx/V (s).
    pub fn dt_s(&self) -> f64 {
        self.dt
    }
    /// Internal sub-steps per profile interval.
    pub fn substeps(&self) -> usize {
        self.substeps
    }
    /// Static wheel load W (N).
    pub fn static_load_n(&self) -> f64 {
        self.static_load
    }

    /// Tyre force (N, ≥ 0) at every point of `road_m` (elevations at spacing dx, positive up),
    /// written into `out` (cleared and resized; reuse it across calls to avoid allocation).
    /// Starts in static equilibrium at the first point (see the module doc on lead-in).
    ///
    /// Errors (`Error::Numerical`) if the road holds a non-finite elevation.
    pub fn tyre_forces(&self, road_m: &[f64], out: &mut Vec<f64>) -> Result<RunStats> {
        out.clear();
        out.resize(road_m.len(), 0.0);
        self.run(road_m, |i, x, air, delta| {
            out[i] = self.tyre_force(road_m, i, x, air, delta);
        })
    }

    /// Like [`Self::tyre_forces`], but starting from `start` (a state captured by an earlier run,
    /// positions relative to `road_m[0]`; `None` = static equilibrium), and capturing the state
    /// at point `capture` (relative to `road_m[capture]`) for a later resumed run.
    ///
    /// The model is translation invariant (forces depend on road − axle only), so a run resumed
    /// from a captured state over a road that differs before the capture point only by a
    /// constant offset reproduces the full run's forces after it: the whole-life loop simulates
    /// its long lead-in once and resumes at the section on every later increment.
    pub fn tyre_forces_resumable(
        &self,
        start: Option<&VehicleState>,
        road_m: &[f64],
        capture: Option<usize>,
        out: &mut Vec<f64>,
    ) -> Result<(RunStats, Option<VehicleState>)> {
        out.clear();
        out.resize(road_m.len(), 0.0);
        let eq = VehicleState::equilibrium(self.static_deflection);
        let mut captured = None;
        let y0 = road_m.first().copied().unwrap_or(0.0);
        let stats = self.run_from(start.unwrap_or(&eq), road_m, |i, x, air, delta| {
            out[i] = self.tyre_force(road_m, i, x, air, delta);
            if Some(i) == capture {
                let shift = y0 - road_m[i];
                captured = Some(VehicleState {
                    x: [x[0] + shift, x[1], x[2] + shift, x[3]],
                    airborne: air,
                    tyre_deflection_m: delta,
                });
            }
        })?;
        Ok((stats, captured))
    }

    /// Tyre forces in the given [`LoadMode`]: the simulation for `Dynamic`, the constant static
    /// load W at every point for `Static` (then all counters but `points` are 0).
    pub fn forces(&self, mode: LoadMode, road_m: &[f64], out: &mut Vec<f64>) -> Result<RunStats> {
        match mode {
            LoadMode::Dynamic => self.tyre_forces(road_m, out),
            LoadMode::Static => {
                out.clear();
                out.resize(road_m.len(), self.static_load);
                Ok(RunStats { points: road_m.len(), ..RunStats::default() })
            }
        }
    }

    /// The full state history of a dynamic run (allocates; for diagnostics and tests).
    pub fn trace(&self, road_m: &[f64]) -> Result<Trace> {
        let n = road_m.len();
        let mut tr = Trace {
            time_s: (0..n).map(|i| i as f64 * self.dt).collect(),
            states: vec![[0.0; 4]; n],
            tyre_force_n: vec![0.0; n],
            airborne: vec![false; n],
            stats: RunStats::default(),
        };
        let y_ref = road_m.first().copied().unwrap_or(0.0);
        tr.stats = self.run(road_m, |i, x, air, delta| {
            tr.states[i] = [x[0] + y_ref, x[1], x[2] + y_ref, x[3]];
            tr.airborne[i] = air;
            tr.tyre_force_n[i] = self.tyre_force(road_m, i, x, air, delta);
        })?;
        Ok(tr)
    }

    /// Tyre force (N, ≥ 0) at point `i` for state `x` and tyre deflection `delta`: 0 in the air,
    /// `k_t·max(0, δ)` in contact without tyre damping (the paper's model), and
    /// `max(0, k_t·δ + c_t·δ̇)` with it, δ̇ = ẏ − ż_u. The road's slope-rate ẏ jumps at samples
    /// (piecewise-linear road); the force takes the mean of the two one-sided values (the
    /// centred difference of the road). Contact is still decided by δ > 0: with c_t > 0 a tyre
    /// springing back fast may briefly carry less force than k_t·δ — then 0, not a pull.
    #[inline(always)]
    fn tyre_force(&self, road_m: &[f64], i: usize, x: &[f64; 4], air: bool, delta: f64) -> f64 {
        if air {
            return 0.0;
        }
        let ct = self.car.tyre_damping_ns_per_m;
        if ct == 0.0 {
            return self.kt * delta.max(0.0);
        }
        let n = road_m.len();
        let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
        let ydot = if b > a { (road_m[b] - road_m[a]) / ((b - a) as f64 * self.dt) } else { 0.0 };
        (self.kt * delta + ct * (ydot - x[3])).max(0.0)
    }

    /// The integration loop. States are kept relative to the first road elevation `y_ref` (the
    /// model is translation invariant) so absolute elevations cost no precision.
    /// `sink(i, x, air, δ)` receives the relative state and the tyre deflection at every point.
    fn run<F: FnMut(usize, &[f64; 4], bool, f64)>(&self, road_m: &[f64], sink: F) -> Result<RunStats> {
        self.run_from(&VehicleState::equilibrium(self.static_deflection), road_m, sink)
    }

    /// [`Self::run`] from a given state (positions relative to `road_m[0]`).
    fn run_from<F: FnMut(usize, &[f64; 4], bool, f64)>(
        &self,
        start: &VehicleState,
        road_m: &[f64],
        mut sink: F,
    ) -> Result<RunStats> {
        let mut stats = RunStats { points: road_m.len(), ..RunStats::default() };
        let Some(&y_ref) = road_m.first() else {
            return Ok(stats);
        };
        if !y_ref.is_finite() {
            return Err(non_finite_road(road_m));
        }
        let mut x = start.x;
        let mut air = start.airborne;
        let mut delta = start.tyre_deflection_m;
        sink(0, &x, air, delta);
        let inv_dt = 1.0 / self.dt;
        let inv_sub = 1.0 / self.substeps as f64;
        for (i, pair) in road_m.windows(2).enumerate() {
            let ya = pair[0] - y_ref;
            let dy = pair[1] - pair[0];
            let s = dy * inv_dt;
            if self.substeps == 1 {
                delta = self.substep(&mut x, &mut air, delta, ya, s, &mut stats);
            } else {
                for k in 0..self.substeps {
                    delta = self.substep(&mut x, &mut air, delta, ya + dy * (k as f64 * inv_sub), s, &mut stats);
                }
            }
            stats.airborne_samples += usize::from(air);
            sink(i + 1, &x, air, delta);
        }
        if !x.iter().all(|v| v.is_finite()) {
            return Err(non_finite_road(road_m));
        }
        Ok(stats)
    }

    /// Advances one sub-step from road elevation `y0` (relative) at slope-rate `s`; `d0` is the
    /// tyre deflection δ at the start. Returns δ at the end.
    #[inline(always)]
    fn substep(&self, x: &mut [f64; 4], air: &mut bool, d0: f64, y0: f64, s: f64, stats: &mut RunStats) -> f64 {
        let x1 = if *air { self.full[1].apply_air(x) } else { self.full[0].apply_contact(x, y0, s) };
        let sig = if *air { -1.0 } else { 1.0 };
        let w = self.static_deflection;
        let d1 = w + y0 + s * self.h_sub - x1[2];
        let g1 = sig * d1;
        if g1 >= 0.0 {
            // No sign change at the end. An interior dip of σδ below 0 is possible only if σδ is
            // small compared with h·|δ̇| at the ends: the cubic Hermite interpolant of (δ, δ̇)
            // lies above min(g0, g1) − (4/27)·h·(|g0'| + |g1'|); 0.25 adds margin for the
            // difference between the true trajectory and the cubic.
            let gp0 = sig * (s - x[3]);
            let gp1 = sig * (s - x1[3]);
            if (sig * d0).min(g1) >= 0.25 * self.h_sub * (gp0.abs() + gp1.abs()) {
                *x = x1;
                if *air {
                    stats.airborne_time_s += self.h_sub;
                }
                return d1;
            }
        }
        self.switching_substep(x, air, y0, s, stats);
        w + y0 + s * self.h_sub - x[2]
    }

    /// Exact state after `n` units from unit time `t` in one mode (composition of the
    /// power-of-two maps).
    fn advance(&self, x: &[f64; 4], air: bool, mut t: u64, n: u64, y0: f64, s: f64) -> [f64; 4] {
        let unit = self.h_sub / (1u64 << UNIT_BITS) as f64;
        let maps = &self.levels[usize::from(air)];
        let mut x = *x;
        for j in (0..LEVELS).rev() {
            if n & (1u64 << j) != 0 {
                x = maps[j].apply(&x, y0 + s * (t as f64 * unit), s);
                t += 1u64 << j;
            }
        }
        x
    }

    /// Axle acceleration z̈_u (m/s²) of a relative state with the road at relative elevation `y`
    /// rising at rate `s`.
    fn axle_acceleration(&self, x: &[f64; 4], air: bool, y: f64, s: f64) -> f64 {
        let c = &self.car;
        let susp = c.suspension_stiffness_n_per_m * (x[0] - x[2]) + c.suspension_damping_ns_per_m * (x[1] - x[3]);
        let tyre = if air { -self.static_load } else { self.kt * (y - x[2]) + c.tyre_damping_ns_per_m * (s - x[3]) };
        (susp + tyre) / c.unsprung_mass_kg
    }

    /// Looks for an interior dip of σδ below zero between unit times `t` and `end` (both ends
    /// valid in the current mode) and returns a unit time at which the mode is violated.
    ///
    /// Candidates are the interior local minima of the cubic Hermite interpolant of (σδ, σδ̇);
    /// each is refined on the exact trajectory by Newton's method on σδ̇ = 0 (σδ̈ = σ(ÿ − z̈_u)
    /// with ÿ = 0 within the step), safeguarded by bisection when σδ̇ changes sign over the
    /// step, and the exact σδ at the refined minimum decides.
    #[allow(clippy::too_many_arguments)]
    fn interior_violation(
        &self,
        xt: &[f64; 4],
        t: u64,
        x_end: &[f64; 4],
        end: u64,
        air: bool,
        y0: f64,
        s: f64,
    ) -> Option<u64> {
        let unit = self.h_sub / (1u64 << UNIT_BITS) as f64;
        let sig = if air { -1.0 } else { 1.0 };
        let w = self.static_deflection;
        let road = |t: u64| y0 + s * (t as f64 * unit);
        let g = |x: &[f64; 4], t: u64| sig * (w + road(t) - x[2]);
        let gp = |x: &[f64; 4]| sig * (s - x[3]);
        let (g0, g1, gp0, gp1) = (g(xt, t), g(x_end, end), gp(xt), gp(x_end));
        let span = end - t;
        let h = span as f64 * unit;
        if g0.min(g1) >= 0.25 * h * (gp0.abs() + gp1.abs()) {
            return None;
        }
        if let Some(theta) = hermite_local_minimum(g0, gp0 * h, g1, gp1 * h) {
            // Safeguarding bracket [lo, hi] with σδ̇(lo) < 0 < σδ̇(hi), when the ends provide one.
            let mut bracket = (gp0 < 0.0 && gp1 > 0.0).then_some((t, end));
            let mut tm = t + ((theta * span as f64).round() as u64).clamp(1, span - 1);
            let mut xm = self.advance(xt, air, t, tm - t, y0, s);
            for _ in 0..40 {
                let d1 = gp(&xm);
                let d2 = -sig * self.axle_acceleration(&xm, air, road(tm), s);
                if let Some((lo, hi)) = bracket.as_mut() {
                    if d1 < 0.0 {
                        *lo = tm;
                    } else {
                        *hi = tm;
                    }
                }
                let newton = (d2 > 0.0).then(|| tm as f64 - d1 / d2 / unit);
                let next = match (newton, bracket) {
                    (Some(n), Some((lo, hi))) if n > lo as f64 && n < hi as f64 => n.round() as u64,
                    (_, Some((lo, hi))) => lo + (hi - lo) / 2,
                    (Some(n), None) => (n.round().max((t + 1) as f64) as u64).min(end - 1),
                    (None, None) => break,
                };
                if next == tm || bracket.is_some_and(|(lo, hi)| hi - lo <= 1) {
                    break;
                }
                tm = next;
                xm = self.advance(xt, air, t, tm - t, y0, s);
            }
            if g(&xm, tm) < 0.0 {
                return Some(tm);
            }
        }
        None
    }

    /// The slow path of one sub-step: find and cross every contact-mode switch exactly.
    #[inline(never)]
    #[cold]
    fn switching_substep(&self, x: &mut [f64; 4], air: &mut bool, y0: f64, s: f64, stats: &mut RunStats) {
        stats.switch_searches += 1;
        let end: u64 = 1u64 << UNIT_BITS;
        let unit = self.h_sub / end as f64;
        let w = self.static_deflection;
        let road = |t: u64| y0 + s * (t as f64 * unit);
        let delta = |x: &[f64; 4], t: u64| w + road(t) - x[2];
        let mut t = 0u64;
        let mut xt = *x;
        let mut switches = 0;
        loop {
            let mode = usize::from(*air);
            let sig = if *air { -1.0 } else { 1.0 };
            let x_end = self.advance(&xt, *air, t, end - t, y0, s);
            let g_end = sig * delta(&x_end, end);
            // First point b (in units) where the current mode is known to be violated.
            let mut bracket = None;
            if g_end < 0.0 || !g_end.is_finite() {
                bracket = Some(end);
            } else if end - t >= 2 {
                bracket = self.interior_violation(&xt, t, &x_end, end, *air, y0, s);
            }
            let Some(b) = bracket else {
                if *air {
                    stats.airborne_time_s += (end - t) as f64 * unit;
                }
                xt = x_end;
                break;
            };
            // Bisection on the exact trajectory: the last unit time in [t, b) still in this mode.
            let mut tt = t;
            let mut xw = xt;
            for j in (0..LEVELS).rev() {
                let step = 1u64 << j;
                if tt + step < b {
                    let xn = self.levels[mode][j].apply(&xw, road(tt), s);
                    if sig * delta(&xn, tt + step) >= 0.0 {
                        tt += step;
                        xw = xn;
                    }
                }
            }
            // One unit further the other mode holds strictly; switch there.
            xw = self.levels[mode][0].apply(&xw, road(tt), s);
            tt += 1;
            if *air {
                stats.airborne_time_s += (tt - t) as f64 * unit;
            } else {
                stats.liftoff_events += 1;
            }
            *air = !*air;
            xt = xw;
            t = tt;
            switches += 1;
            if t >= end {
                break;
            }
            if switches >= MAX_SWITCHES_PER_SUBSTEP {
                if *air {
                    stats.airborne_time_s += (end - t) as f64 * unit;
                }
                xt = self.advance(&xt, *air, t, end - t, y0, s);
                break;
            }
        }
        *x = xt;
    }
}

/// The interior local minimum θ ∈ (0, 1), if any, of the cubic Hermite interpolant with values
/// `p0`, `p1` and θ-derivatives `d0`, `d1` at θ = 0, 1 (a cubic has at most one local minimum).
/// The checks every vehicle simulation makes of its speed and profile spacing (finite, > 0),
/// reported under `source_name`: the quarter-car's and the pitch-plane model's share them.
pub(crate) fn check_speed_and_spacing(source_name: &str, speed_m_per_s: f64, dx_m: f64, errors: &mut Vec<Error>) {
    if !(speed_m_per_s.is_finite() && speed_m_per_s > 0.0) {
        errors.push(Error::input(
            source_name,
            "speed_m_per_s",
            format!("must be a finite number > 0, got {speed_m_per_s}"),
            Some("give the vehicle speed in m/s, e.g. 22.5"),
        ));
    }
    if !(dx_m.is_finite() && dx_m > 0.0) {
        errors.push(Error::input(
            source_name,
            "dx_m",
            format!("must be a finite number > 0, got {dx_m}"),
            Some("give the profile spacing in m, e.g. 0.1"),
        ));
    }
}

fn hermite_local_minimum(p0: f64, d0: f64, p1: f64, d1: f64) -> Option<f64> {
    // p(θ) = aθ³ + bθ² + d0·θ + p0; p'(θ) = 3aθ² + 2bθ + d0; minimum where p' = 0 and p'' > 0.
    let a = 2.0 * p0 - 2.0 * p1 + d0 + d1;
    let b = -3.0 * p0 + 3.0 * p1 - 2.0 * d0 - d1;
    let (qa, qb, qc) = (3.0 * a, 2.0 * b, d0);
    let is_min = |th: f64| th > 0.0 && th < 1.0 && 2.0 * qa * th + qb > 0.0;
    if qa.abs() <= 1e-14 * (qb.abs() + qc.abs()) {
        // Quadratic p: one stationary point.
        return (qb != 0.0).then(|| -qc / qb).filter(|&th| is_min(th));
    }
    let disc = qb * qb - 4.0 * qa * qc;
    if disc < 0.0 {
        return None;
    }
    // Stable roots of the quadratic p'; the minimum is the one where p'' > 0.
    let q = -0.5 * (qb + qb.signum() * disc.sqrt());
    let roots = [q / qa, if q != 0.0 { qc / q } else { f64::NAN }];
    roots.into_iter().find(|&th| is_min(th))
}

fn non_finite_road(road_m: &[f64]) -> Error {
    match road_m.iter().position(|v| !v.is_finite()) {
        Some(i) => Error::numerical(
            "quarter-car run",
            format!("road elevation at index {i} is {} (every elevation must be finite)", road_m[i]),
        ),
        None => Error::numerical("quarter-car run", "the vehicle state became non-finite"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resumed_run_reproduces_the_full_run_after_a_shifted_lead_in() {
        // A rough road with lift-off; the lead-in (before the capture point) is then lowered by
        // 12 mm, as the whole-life loop does with the rut at the section entrance.
        let sim = QuarterCarSim::new(&QuarterCar::steel(), 26.8, 0.1, 1).unwrap();
        let road: Vec<f64> = (0..3000)
            .map(|i| 0.02 * (i as f64 * 0.1 / 1.7 * std::f64::consts::TAU).sin() + 1e-3 * (i as f64 * 0.37).cos())
            .collect();
        let cap = 2000;
        let mut full = Vec::new();
        let (stats, state) = sim.tyre_forces_resumable(None, &road, Some(cap), &mut full).unwrap();
        assert!(stats.liftoff_events > 0);
        let mut shifted = road.clone();
        for v in &mut shifted[..=cap] {
            *v -= 0.012;
        }
        // The tail after the capture point changes too (a new rut), but the state at the capture
        // point only depends on the road before it.
        for (k, v) in shifted[cap + 1..].iter_mut().enumerate() {
            *v += 1e-4 * k as f64 / 1000.0 - 0.012;
        }
        let mut reference = Vec::new();
        sim.tyre_forces(&shifted, &mut reference).unwrap();
        let mut resumed = Vec::new();
        sim.tyre_forces_resumable(state.as_ref(), &shifted[cap..], None, &mut resumed).unwrap();
        for (k, (a, b)) in resumed.iter().zip(&reference[cap..]).enumerate() {
            assert!((a - b).abs() <= 1e-6 * sim.static_load_n(), "point {k}: {a} vs {b}");
        }
        // At the capture point itself the resumed run starts with the full run's force.
        assert!((resumed[0] - full[cap]).abs() <= 1e-9 * sim.static_load_n());
    }

    /// Slow, obviously-correct reference: RK4 on the nonlinear ODE with F = k_t·max(0, δ), the
    /// road linear between samples, `n` RK4 steps per profile interval.
    fn rk4_forces(car: &QuarterCar, v: f64, dx: f64, road: &[f64], n: usize) -> Vec<f64> {
        let (ms, mu) = (car.sprung_mass_kg, car.unsprung_mass_kg);
        let (ks, cs, kt) =
            (car.suspension_stiffness_n_per_m, car.suspension_damping_ns_per_m, car.tyre_stiffness_n_per_m);
        let w = car.static_load_n();
        let rhs = |x: &[f64; 4], y: f64| {
            let fs = ks * (x[0] - x[2]) + cs * (x[1] - x[3]);
            let ft = (w + kt * (y - x[2])).max(0.0);
            [x[1], -fs / ms, x[3], (fs + ft - w) / mu]
        };
        let dt = dx / v;
        let h = dt / n as f64;
        let mut x = [road[0], 0.0, road[0], 0.0];
        let mut out = vec![w];
        for p in road.windows(2) {
            let s = (p[1] - p[0]) / dt;
            for k in 0..n {
                let t0 = k as f64 * h;
                let y = |t: f64| p[0] + s * t;
                let add = |a: &[f64; 4], b: &[f64; 4], c: f64| {
                    [a[0] + c * b[0], a[1] + c * b[1], a[2] + c * b[2], a[3] + c * b[3]]
                };
                let k1 = rhs(&x, y(t0));
                let k2 = rhs(&add(&x, &k1, h / 2.0), y(t0 + h / 2.0));
                let k3 = rhs(&add(&x, &k2, h / 2.0), y(t0 + h / 2.0));
                let k4 = rhs(&add(&x, &k3, h), y(t0 + h));
                for i in 0..4 {
                    x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                }
            }
            out.push((w + kt * (p[1] - x[2])).max(0.0));
        }
        out
    }

    #[test]
    fn exact_map_matches_rk4_in_contact() {
        // Smooth road that never lifts the wheel: exact discretisation vs fine RK4.
        let car = QuarterCar::steel();
        let (v, dx) = (20.0, 0.1);
        let road: Vec<f64> =
            (0..600).map(|i| 0.004 * (0.9 * i as f64 * dx).sin() + 0.001 * (7.0 * i as f64 * dx).cos()).collect();
        let sim = QuarterCarSim::new(&car, v, dx, 1).unwrap();
        let mut f = Vec::new();
        let st = sim.tyre_forces(&road, &mut f).unwrap();
        assert_eq!(st.liftoff_events, 0);
        let r = rk4_forces(&car, v, dx, &road, 64);
        let max_diff = f.iter().zip(&r).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(max_diff < 1e-5, "max |exact − RK4| = {max_diff} N");
    }

    #[test]
    fn bump_lifts_wheel_and_matches_rk4() {
        // A 40 mm step-like ramp up then down at speed: the wheel leaves the ground. Oracle: RK4
        // with 2000 steps per interval on F = k_t·max(0, δ) (error O(h²) at the kinks).
        let car = QuarterCar::steel();
        let (v, dx) = (25.0, 0.1);
        let mut road = vec![0.0; 400];
        for (i, r) in road.iter_mut().enumerate() {
            let x = i as f64 * dx;
            if (10.0..10.3).contains(&x) {
                *r = 0.04 * (x - 10.0) / 0.3;
            } else if (10.3..13.0).contains(&x) {
                *r = 0.04;
            } else if (13.0..13.2).contains(&x) {
                *r = 0.04 * (1.0 - (x - 13.0) / 0.2);
            }
        }
        let sim = QuarterCarSim::new(&car, v, dx, 1).unwrap();
        let mut f = Vec::new();
        let st = sim.tyre_forces(&road, &mut f).unwrap();
        assert!(st.liftoff_events >= 1, "{st:?}");
        assert!(st.airborne_samples >= 1, "{st:?}");
        assert!(f.iter().all(|&v| v >= 0.0 && v.is_finite()));
        let r = rk4_forces(&car, v, dx, &road, 2000);
        let max_diff = f.iter().zip(&r).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(max_diff < 1e-2, "max |exact − RK4| = {max_diff} N, {st:?}");
    }

    #[test]
    fn airborne_episodes_inside_one_step_are_caught() {
        // A staircase road with 0.5 m spacing at 20 m/s (Δt = 25 ms): after each 75 mm rise over
        // one interval (every 3 m) the axle overshoots and hops off the flat tread for a few ms
        // (≈ 9 ms on average), mostly landing again before the next sample, so δ > 0 at both ends of the step that holds the episode.
        // Only the interior-extremum check can see these. Oracles: 64 sub-steps and RK4.
        let car = QuarterCar::steel();
        let (v, dx) = (20.0, 0.5);
        let road: Vec<f64> = (0..400).map(|i| 0.075 * ((i + 5) / 6) as f64).collect();
        let mut f1 = Vec::new();
        let mut f64_ = Vec::new();
        let s1 = QuarterCarSim::new(&car, v, dx, 1).unwrap().tyre_forces(&road, &mut f1).unwrap();
        let s64 = QuarterCarSim::new(&car, v, dx, 64).unwrap().tyre_forces(&road, &mut f64_).unwrap();
        assert!(s1.liftoff_events > 20, "{s1:?}");
        assert!(s1.airborne_samples < s1.liftoff_events / 2, "episodes should be mostly between samples: {s1:?}");
        assert_eq!(s1.liftoff_events, s64.liftoff_events, "{s1:?} {s64:?}");
        assert!((s1.airborne_time_s - s64.airborne_time_s).abs() < 1e-9, "{s1:?} {s64:?}");
        let r = rk4_forces(&car, v, dx, &road, 1000);
        let d64 = f1.iter().zip(&f64_).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let drk = f1.iter().zip(&r).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(d64 < 1e-4 && drk < 0.05, "1× vs 64×: {d64} N, vs RK4: {drk} N");
    }

    #[test]
    fn flat_road_stays_static_and_static_mode_is_constant() {
        let car = QuarterCar::air();
        let sim = QuarterCarSim::new(&car, 22.5, 0.1, 1).unwrap();
        let road = vec![3.7; 100];
        let mut f = Vec::new();
        sim.tyre_forces(&road, &mut f).unwrap();
        assert!(f.iter().all(|v| (v - 49_050.0).abs() < 1e-6), "{:?}", &f[..3]);
        let st = sim.forces(LoadMode::Static, &[0.0, 1.0, -2.0], &mut f).unwrap();
        assert_eq!(f, vec![car.static_load_n(); 3]);
        assert_eq!(st.points, 3);
        assert!(sim.tyre_forces(&[], &mut f).unwrap().points == 0 && f.is_empty());
    }

    /// Successive maxima (parabolic sub-sample refinement) of `v` from index `from` on.
    fn maxima(v: &[f64], from: usize) -> Vec<(f64, f64)> {
        (from.max(1)..v.len() - 1)
            .filter(|&i| v[i] > v[i - 1] && v[i] >= v[i + 1])
            .map(|i| {
                let (a, b, c) = (v[i - 1], v[i], v[i + 1]);
                let d = 0.5 * (a - c) / (a - 2.0 * b + c);
                (i as f64 + d, b - 0.25 * (a - c) * d)
            })
            .collect()
    }

    #[test]
    fn damping_ratio_gives_the_body_bounce_decay_of_the_2dof_eigenvalues() {
        // c_s = 2ζ√(k_s·m_s); the free response of the body mode (released from a 10 mm body
        // offset on a flat road) must decay per cycle by exp(Re λ · 2π/Im λ) of the body-bounce
        // eigenvalue pair and oscillate at Im λ/2π.
        for (ks, zeta) in [(1.616e6, 0.1), (0.396e6, 0.2), (1.0e6, 0.05)] {
            let spec = QuarterCar {
                suspension_damping_ratio: Some(zeta),
                ..QuarterCar::steel().with_suspension_stiffness(ks)
            };
            let car = spec.resolved();
            let cs = car.suspension_damping_ns_per_m;
            assert!((cs - 2.0 * zeta * (ks * 4500.0f64).sqrt()).abs() < 1e-9 * cs);
            assert!((car.suspension_ratio() - zeta).abs() < 1e-12);
            let modes = car.natural_modes().unwrap();
            let bb = modes.body_bounce;
            let wd = 2.0 * std::f64::consts::PI * bb.damped_hz;
            let re = -bb.damping_ratio * 2.0 * std::f64::consts::PI * bb.natural_hz;
            let (v, dx) = (20.0, 0.02);
            let sim = QuarterCarSim::new(&car, v, dx, 1).unwrap();
            let dt = dx / v;
            let start = VehicleState {
                x: [0.01, 0.0, 0.0, 0.0],
                airborne: false,
                tyre_deflection_m: car.static_tyre_deflection_m(),
            };
            let n = (7.0 / dt) as usize;
            let mut f = Vec::new();
            sim.tyre_forces_resumable(Some(&start), &vec![0.0; n], None, &mut f).unwrap();
            let dynamic: Vec<f64> = f.iter().map(|x| x - car.static_load_n()).collect();
            // After 2.5 s the wheel-hop mode (decay rate ≥ 6.7/s at ζ_s = 0.05) is gone to
            // < 1e-7 of its start; the body mode is left alone.
            let peaks = maxima(&dynamic, (2.5 / dt) as usize);
            assert!(peaks.len() >= 3, "ks {ks} ζ {zeta}: {peaks:?}");
            let period = (peaks[1].0 - peaks[0].0) * dt;
            assert!((period * bb.damped_hz - 1.0).abs() < 2e-3, "period {period} vs {}", 1.0 / bb.damped_hz);
            let measured = (peaks[1].1 / peaks[0].1).ln();
            let expected = re * 2.0 * std::f64::consts::PI / wd;
            assert!(
                (measured / expected - 1.0).abs() < 5e-3,
                "ks {ks} ζ {zeta}: log decrement {measured} vs {expected}"
            );
        }
    }

    #[test]
    fn tyre_damping_force_matches_the_frequency_response() {
        // Steady state on a sinusoidal road near wheel hop: the tyre-force amplitude equals
        // |F/Y|(ω) of the analytic response with the tyre impedance k_t + iωc_t.
        let car = QuarterCar { tyre_damping_ns_per_m: 20e3, ..QuarterCar::steel() };
        let (v, dx, lambda, amp) = (20.0, 0.02, 1.6, 1e-3);
        let omega = 2.0 * std::f64::consts::PI * v / lambda;
        let n = (240.0 / dx) as usize;
        let road: Vec<f64> =
            (0..n).map(|i| amp * (2.0 * std::f64::consts::PI * i as f64 * dx / lambda).sin()).collect();
        let sim = QuarterCarSim::new(&car, v, dx, 1).unwrap();
        let mut f = Vec::new();
        let st = sim.tyre_forces(&road, &mut f).unwrap();
        assert_eq!(st.liftoff_events, 0);
        let tail = &f[n - (10.0 * lambda / dx) as usize..];
        let w = car.static_load_n();
        let measured = tail.iter().map(|x| (x - w).abs()).fold(0.0, f64::max);
        let expected = car.frequency_response(omega).tyre_force.norm() * amp;
        assert!((measured / expected - 1.0).abs() < 0.01, "{measured} vs {expected}");
        let undamped = QuarterCar::steel().frequency_response(omega).tyre_force.norm() * amp;
        assert!((undamped / expected - 1.0).abs() > 0.05, "the test must see the tyre damping");
        // The in-contact eigenvalues include c_t: λ² M + λ C + K singular with C_uu = c_s + c_t.
        let m = car.natural_modes().unwrap();
        let hop = m.wheel_hop;
        let tp = 2.0 * std::f64::consts::PI;
        let l = nalgebra::Complex::new(-hop.damping_ratio * hop.natural_hz * tp, hop.damped_hz * tp);
        let (cs, ct) = (car.suspension_damping_ns_per_m, car.tyre_damping_ns_per_m);
        let (ms, mu, ks, kt) =
            (car.sprung_mass_kg, car.unsprung_mass_kg, car.suspension_stiffness_n_per_m, car.tyre_stiffness_n_per_m);
        let a = l * l * ms + l * cs + ks;
        let b = -(l * cs + ks);
        let d = l * l * mu + l * (cs + ct) + ks + kt;
        let det = a * d - b * b;
        assert!(det.norm() < 1e-9 * ks * kt, "{det}");
    }

    #[test]
    fn simulator_can_be_shared_across_threads() {
        fn shared<T: Send + Sync>() {}
        shared::<QuarterCarSim>();
        shared::<RunStats>();
    }

    #[test]
    fn bad_inputs_are_errors_not_panics() {
        let car = QuarterCar::steel();
        for (v, dx, n) in [(0.0, 0.1, 1), (22.5, f64::NAN, 1), (22.5, 0.1, 0), (-1.0, -0.1, 99_999)] {
            assert!(QuarterCarSim::new(&car, v, dx, n).is_err());
        }
        let e = QuarterCarSim::new(&car, -1.0, 0.1, 1).unwrap_err().to_string();
        assert!(e.contains("speed_m_per_s"), "{e}");
        let sim = QuarterCarSim::new(&car, 22.5, 0.1, 1).unwrap();
        let mut f = Vec::new();
        let e = sim.tyre_forces(&[0.0, 0.01, f64::NAN, 0.0], &mut f).unwrap_err().to_string();
        assert!(e.contains("index 2"), "{e}");
        assert!(sim.tyre_forces(&[f64::INFINITY, 0.0], &mut f).is_err());
    }

    #[test]
    fn hermite_local_minimum_of_known_cubics() {
        // p(θ) = (θ − ½)²: p0 = p1 = ¼, d0 = −1, d1 = 1 ⇒ minimum at θ = ½.
        assert!((hermite_local_minimum(0.25, -1.0, 0.25, 1.0).unwrap() - 0.5).abs() < 1e-12);
        // p(θ) = θ³ − θ²: p(0) = 0, p'(0) = 0 (a maximum), p(1) = 0, p'(1) = 1 ⇒ minimum at θ = ⅔.
        assert!((hermite_local_minimum(0.0, 0.0, 0.0, 1.0).unwrap() - 2.0 / 3.0).abs() < 1e-12);
        // p(θ) = θ: monotone, no interior minimum.
        assert!(hermite_local_minimum(0.0, 1.0, 1.0, 1.0).is_none());
    }
}
