//! Linear quarter-car parameters, system matrices, natural modes and the analytic frequency
//! response (paper, "Dynamic vehicle simulation", Figure 2; docs/model.md §2 "Vehicles").
//!
//! ## Model
//!
//! Two masses on springs: the sprung (body) mass `m_s` sits on the suspension (`k_s`, `c_s`), the
//! unsprung (axle + wheel) mass `m_u` sits on the tyre spring `k_t`, which rests on the road. The
//! states `x = [z_s, ż_s, z_u, ż_u]` are measured **upward from static equilibrium** (the same
//! sense as the road elevation `y`; inside this module "up" is positive — the pavement modules'
//! "z positive downward" does not apply to vehicle states). While the tyre is in contact:
//!
//! ```text
//! m_s z̈_s = −k_s (z_s − z_u) − c_s (ż_s − ż_u)
//! m_u z̈_u =  k_s (z_s − z_u) + c_s (ż_s − ż_u) − k_t (z_u − y)
//! F       =  W + k_t (y − z_u)            tyre force on the road, compression positive (N)
//! W       = (m_s + m_u) g                 static wheel load, g = 9.81 m/s²
//! ```
//!
//! The tyre cannot pull on the road: when `F` would become negative the wheel is airborne,
//! `F = 0`, and the unsprung mass moves under gravity and the suspension only
//! (`m_u z̈_u = k_s (z_s − z_u) + c_s (ż_s − ż_u) − W`). Equivalently `F = k_t·max(0, δ)` with the
//! tyre deflection `δ = W/k_t + y − z_u`. The time integration lives in
//! [`super::simulate`]. The paper's Figure 2 model has no tyre damping; an optional viscous
//! `c_t` (`tyre_damping_ns_per_m`, default 0) in parallel with `k_t` adds `c_t (ẏ − ż_u)` to the
//! tyre force and to the axle's equation while in contact (contact is still `δ > 0`).
//!
//! The suspension damping may be given as a ratio ζ_s = c_s / (2√(k_s m_s)) (the sprung mass on
//! its suspension with the axle held; `suspension_damping_ratio`), resolved once into c_s
//! ([`QuarterCar::resolved`]). The body-bounce mode's own damping ratio (from the 2-DOF
//! eigenvalues, [`QuarterCar::natural_modes`]) is lower, as the tyre is in series.
//!
//! ## Defaults
//!
//! Steel and air sets of a fully laden heavy vehicle, as tabulated by docs/model.md §2 (the paper's
//! Figure 2 values, from its reference \[16\]): masses 4500 kg / 500 kg, tyre 3.5 MN/m; steel
//! `k_s` 1.6 MN/m, `c_s` 15 kN·s/m; air `k_s` 0.4 MN/m, `c_s` 20 kN·s/m.

use nalgebra::{Complex, Matrix2, Matrix4};
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// Gravitational acceleration used for the static wheel load (m/s²).
///
/// 9.81 m/s² is standard gravity g_n = 9.806 65 m/s² (3rd CGPM, 1901) rounded to three
/// significant figures; it is the value behind docs/model.md §2's static load
/// (4500 + 500 kg)·g = 49.05 kN.
pub const GRAVITY_M_PER_S2: f64 = 9.81;

/// Parameters of a linear quarter-car (paper Figure 2). Field names carry units because study
/// files specify them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuarterCar {
    /// Sprung (body) mass m_s (kg).
    pub sprung_mass_kg: f64,
    /// Unsprung (axle and wheel) mass m_u (kg).
    pub unsprung_mass_kg: f64,
    /// Suspension stiffness k_s (N/m).
    pub suspension_stiffness_n_per_m: f64,
    /// Suspension (viscous) damping c_s (N·s/m). In a study file either this or
    /// `suspension_damping_ratio` is given; the study resolves a ratio into this value.
    #[serde(default)]
    pub suspension_damping_ns_per_m: f64,
    /// Suspension damping as a ratio ζ_s = c_s / (2√(k_s·m_s)) (study files only: resolved into
    /// `suspension_damping_ns_per_m` by [`QuarterCar::resolved`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub suspension_damping_ratio: Option<f64>,
    /// Tyre stiffness k_t (N/m).
    pub tyre_stiffness_n_per_m: f64,
    /// Tyre (viscous) damping c_t (N·s/m), in parallel with k_t while the wheel is in contact
    /// (default 0: the paper's Figure 2 model has none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub tyre_damping_ns_per_m: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// One vibration mode of the quarter-car (a complex-conjugate eigenvalue pair λ of the system
/// matrix, `λ = −ζ ω_n ± i ω_n √(1 − ζ²)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NaturalMode {
    /// Natural frequency of the same mode with the suspension damping removed (c_s = 0), Hz:
    /// `Im λ / 2π` of the undamped system matrix.
    pub undamped_hz: f64,
    /// Modal natural frequency `|λ| / 2π` of the damped system (Hz).
    pub natural_hz: f64,
    /// Damped natural frequency `Im λ / 2π` (Hz); 0 for an overdamped mode.
    pub damped_hz: f64,
    /// Modal damping ratio `ζ = −Re λ / |λ|`.
    pub damping_ratio: f64,
}

/// The two modes of the quarter-car, lowest first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NaturalModes {
    /// Body bounce (the sprung mass moving on the suspension and tyre in series).
    pub body_bounce: NaturalMode,
    /// Wheel hop (the unsprung mass moving between suspension and tyre).
    pub wheel_hop: NaturalMode,
}

/// Steady-state response to a road `y(t) = Re(Y e^{iωt})`, per metre of road amplitude `Y`:
/// each field is the complex ratio (response amplitude)/(Y), phase relative to the road.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrequencyResponse {
    /// Body displacement z_s / y (m/m).
    pub body_displacement: Complex<f64>,
    /// Axle displacement z_u / y (m/m).
    pub axle_displacement: Complex<f64>,
    /// Dynamic tyre force (F − W) / y (N/m), valid while the wheel stays in contact.
    pub tyre_force: Complex<f64>,
    /// Body acceleration z̈_s / y ((m/s²)/m).
    pub body_acceleration: Complex<f64>,
}

impl QuarterCar {
    /// The steel-suspension set (docs/model.md §2; body bounce ≈ 2.5 Hz).
    pub const fn steel() -> Self {
        QuarterCar {
            sprung_mass_kg: 4500.0,
            unsprung_mass_kg: 500.0,
            suspension_stiffness_n_per_m: 1.6e6,
            suspension_damping_ns_per_m: 15.0e3,
            suspension_damping_ratio: None,
            tyre_stiffness_n_per_m: 3.5e6,
            tyre_damping_ns_per_m: 0.0,
        }
    }

    /// The air-suspension set (docs/model.md §2): the steel masses and tyre, k_s 0.4 MN/m,
    /// c_s 20 kN·s/m.
    pub const fn air() -> Self {
        QuarterCar { suspension_stiffness_n_per_m: 0.4e6, suspension_damping_ns_per_m: 20.0e3, ..QuarterCar::steel() }
    }

    /// A named preset: `"steel"` or `"air"`.
    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "steel" => Some(Self::steel()),
            "air" => Some(Self::air()),
            _ => None,
        }
    }

    /// The same car with another suspension stiffness (N/m).
    pub const fn with_suspension_stiffness(self, k_s: f64) -> Self {
        QuarterCar { suspension_stiffness_n_per_m: k_s, ..self }
    }

    /// The suspension damping that gives the ratio ζ_s = c_s / (2√(k_s·m_s)) (N·s/m): the
    /// damping ratio of the sprung mass on its suspension alone (wheel held fixed).
    pub fn damping_for_ratio(&self, zeta: f64) -> f64 {
        2.0 * zeta * (self.suspension_stiffness_n_per_m * self.sprung_mass_kg).sqrt()
    }

    /// The suspension damping ratio ζ_s = c_s / (2√(k_s·m_s)) of the absolute damping.
    pub fn suspension_ratio(&self) -> f64 {
        self.suspension_damping_ns_per_m / (2.0 * (self.suspension_stiffness_n_per_m * self.sprung_mass_kg).sqrt())
    }

    /// The car with a damping ratio (if given) resolved into the absolute c_s.
    pub fn resolved(&self) -> Self {
        match self.suspension_damping_ratio {
            Some(z) => QuarterCar {
                suspension_damping_ns_per_m: self.damping_for_ratio(z),
                suspension_damping_ratio: None,
                ..*self
            },
            None => *self,
        }
    }

    /// Static wheel load W = (m_s + m_u)·g (N); 49 050 N for the default masses.
    pub fn static_load_n(&self) -> f64 {
        (self.sprung_mass_kg + self.unsprung_mass_kg) * GRAVITY_M_PER_S2
    }

    /// Static tyre deflection W / k_t (m): how far the axle may rise relative to the road before
    /// the wheel leaves it.
    pub fn static_tyre_deflection_m(&self) -> f64 {
        self.static_load_n() / self.tyre_stiffness_n_per_m
    }

    /// Checks every parameter: masses and stiffnesses finite and > 0, damping finite and ≥ 0.
    /// `source_name` names the file, `path` the field prefix (e.g. `fleet.vehicles[0].suspension`);
    /// all problems are reported.
    pub fn validate(&self, source_name: &str, path: &str) -> Result<()> {
        let mut errors = Vec::new();
        self.collect_problems(source_name, path, &mut errors);
        into_result(errors)
    }

    pub(crate) fn collect_problems(&self, source_name: &str, path: &str, errors: &mut Vec<Error>) {
        let field = |name: &str| if path.is_empty() { name.to_owned() } else { format!("{path}.{name}") };
        let positive = [
            ("sprung_mass_kg", self.sprung_mass_kg),
            ("unsprung_mass_kg", self.unsprung_mass_kg),
            ("suspension_stiffness_n_per_m", self.suspension_stiffness_n_per_m),
            ("tyre_stiffness_n_per_m", self.tyre_stiffness_n_per_m),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                errors.push(Error::input(
                    source_name,
                    field(name),
                    format!("must be a finite number > 0, got {v}"),
                    Some("use SI units (kg, N/m); e.g. the steel set has sprung_mass_kg = 4500, tyre_stiffness_n_per_m = 3.5e6"),
                ));
            }
        }
        let c = self.suspension_damping_ns_per_m;
        if !(c.is_finite() && c >= 0.0) {
            errors.push(Error::input(
                source_name,
                field("suspension_damping_ns_per_m"),
                format!("must be a finite number ≥ 0, got {c}"),
                Some("give the viscous damping in N·s/m, e.g. 15e3 for the steel set"),
            ));
        }
        if let Some(z) = self.suspension_damping_ratio {
            if !(z.is_finite() && (0.0..=2.0).contains(&z)) {
                errors.push(Error::input(
                    source_name,
                    field("suspension_damping_ratio"),
                    format!("must be a ratio in [0, 2], got {z}"),
                    Some("ζ = c_s/(2√(k_s·m_s)) is a fraction of critical damping: 20 % is 0.2"),
                ));
            }
        }
        let ct = self.tyre_damping_ns_per_m;
        if !(ct.is_finite() && ct >= 0.0) {
            errors.push(Error::input(
                source_name,
                field("tyre_damping_ns_per_m"),
                format!("must be a finite number ≥ 0, got {ct}"),
                Some("give the tyre's viscous damping in N·s/m (0 = none)"),
            ));
        }
    }

    /// The system matrix A of `ẋ = A x + b y` in contact (`with_tyre = true`) or airborne
    /// (`false`: no tyre spring), for states `[z_s, ż_s, z_u, ż_u]`.
    pub fn system_matrix(&self, with_tyre: bool) -> Matrix4<f64> {
        let (ms, mu) = (self.sprung_mass_kg, self.unsprung_mass_kg);
        let (ks, cs) = (self.suspension_stiffness_n_per_m, self.suspension_damping_ns_per_m);
        let kt = if with_tyre { self.tyre_stiffness_n_per_m } else { 0.0 };
        let ct = if with_tyre { self.tyre_damping_ns_per_m } else { 0.0 };
        #[rustfmt::skip]
        let a = Matrix4::new(
            0.0,      1.0,      0.0,             0.0,
            -ks / ms, -cs / ms, ks / ms,         cs / ms,
            0.0,      0.0,      0.0,             1.0,
            ks / mu,  cs / mu,  -(ks + kt) / mu, -(cs + ct) / mu,
        );
        a
    }

    /// Body-bounce and wheel-hop modes from the eigenvalues of the in-contact system matrix
    /// (nalgebra's real Schur decomposition). The undamped frequencies come from the same matrix
    /// with c_s = 0.
    ///
    /// Eigenvalues with Im λ > 0 are taken as the modes; if a mode is overdamped (two real
    /// eigenvalues), the real eigenvalues are paired by magnitude and `ω_n = √(λ₁λ₂)`,
    /// `ζ = −(λ₁+λ₂)/(2ω_n)`, `damped_hz = 0`. Errors if the parameters are invalid.
    pub fn natural_modes(&self) -> Result<NaturalModes> {
        self.validate("quarter-car", "")?;
        let damped = mode_pairs(&self.system_matrix(true))?;
        let undamped_car = QuarterCar { suspension_damping_ns_per_m: 0.0, tyre_damping_ns_per_m: 0.0, ..*self };
        let undamped = mode_pairs(&undamped_car.system_matrix(true))?;
        let two_pi = 2.0 * std::f64::consts::PI;
        let mode = |i: usize| {
            let (wn, zeta, wd) = damped[i];
            NaturalMode {
                undamped_hz: undamped[i].2 / two_pi,
                natural_hz: wn / two_pi,
                damped_hz: wd / two_pi,
                damping_ratio: zeta,
            }
        };
        Ok(NaturalModes { body_bounce: mode(0), wheel_hop: mode(1) })
    }

    /// Body-bounce wavelength V / f (m) at speed `speed_m_per_s`, with f the damped body-bounce
    /// frequency: the spacing of the spots this vehicle loads hardest (spatial repeatability).
    pub fn body_bounce_wavelength_m(&self, speed_m_per_s: f64) -> Result<f64> {
        Ok(speed_m_per_s / self.natural_modes()?.body_bounce.damped_hz)
    }

    /// The complex frequency response at angular frequency `omega` (rad/s) of the in-contact
    /// linear model. Derived from the equations of motion with `y = Y e^{iωt}`:
    ///
    /// ```text
    /// [k_s + iωc_s − ω²m_s      −(k_s + iωc_s)           ] [Z_s]   [  0   ]
    /// [−(k_s + iωc_s)       k_s + k_t + iωc_s − ω²m_u    ] [Z_u] = [k_t Y ]
    /// D   = (k_s + iωc_s − ω²m_s)(k_s + k_t + iωc_s − ω²m_u) − (k_s + iωc_s)²
    /// Z_u = k_t (k_s + iωc_s − ω²m_s) Y / D,   Z_s = k_t (k_s + iωc_s) Y / D
    /// F − W = k_t (Y − Z_u),   z̈_s = −ω² Z_s
    /// ```
    ///
    /// With tyre damping, k_t is replaced by the tyre impedance k_t + iωc_t throughout.
    pub fn frequency_response(&self, omega: f64) -> FrequencyResponse {
        let (ms, mu) = (self.sprung_mass_kg, self.unsprung_mass_kg);
        let (ks, cs, kt) =
            (self.suspension_stiffness_n_per_m, self.suspension_damping_ns_per_m, self.tyre_stiffness_n_per_m);
        let susp = Complex::new(ks, omega * cs);
        let kt = Complex::new(kt, omega * self.tyre_damping_ns_per_m);
        let body = susp - omega * omega * ms;
        let axle = susp + kt - omega * omega * mu;
        let d = body * axle - susp * susp;
        let zu = body * kt / d;
        let zs = susp * kt / d;
        FrequencyResponse {
            body_displacement: zs,
            axle_displacement: zu,
            tyre_force: (Complex::new(1.0, 0.0) - zu) * kt,
            body_acceleration: zs * (-omega * omega),
        }
    }

    /// Body (sprung-mass) acceleration z̈_s (m/s²) for a state `[z_s, ż_s, z_u, ż_u]`; the same in
    /// contact and in the air.
    pub fn body_acceleration(&self, state: &[f64; 4]) -> f64 {
        let [zs, vs, zu, vu] = *state;
        (-self.suspension_stiffness_n_per_m * (zs - zu) - self.suspension_damping_ns_per_m * (vs - vu))
            / self.sprung_mass_kg
    }

    /// Mass and stiffness matrices `(M, K)` of the in-contact model (for modal checks).
    pub fn mass_stiffness(&self) -> (Matrix2<f64>, Matrix2<f64>) {
        let (ks, kt) = (self.suspension_stiffness_n_per_m, self.tyre_stiffness_n_per_m);
        (Matrix2::new(self.sprung_mass_kg, 0.0, 0.0, self.unsprung_mass_kg), Matrix2::new(ks, -ks, -ks, ks + kt))
    }
}

/// Groups the four eigenvalues of `a` into two modes, lowest first: `(ω_n, ζ, ω_d)` each.
fn mode_pairs(a: &Matrix4<f64>) -> Result<[(f64, f64, f64); 2]> {
    let eig = a.complex_eigenvalues();
    if eig.iter().any(|l| !(l.re.is_finite() && l.im.is_finite())) {
        return Err(Error::numerical("quarter-car eigenvalues", "non-finite eigenvalue"));
    }
    let tol = 1e-9 * eig.iter().map(|l| l.norm()).fold(0.0, f64::max);
    let mut modes: Vec<(f64, f64, f64)> = eig
        .iter()
        .filter(|l| l.im > tol)
        .map(|l| {
            let wn = l.norm();
            (wn, -l.re / wn, l.im)
        })
        .collect();
    let mut reals: Vec<f64> = eig.iter().filter(|l| l.im.abs() <= tol).map(|l| l.re).collect();
    reals.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
    for pair in reals.chunks(2) {
        if let [l1, l2] = *pair {
            let wn = (l1 * l2).abs().sqrt();
            modes.push((wn, -(l1 + l2) / (2.0 * wn), 0.0));
        }
    }
    if modes.len() != 2 {
        return Err(Error::numerical(
            "quarter-car eigenvalues",
            format!("could not group eigenvalues {eig:?} into two modes"),
        ));
    }
    modes.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok([modes[0], modes[1]])
}

pub(crate) fn into_result(mut errors: Vec<Error>) -> Result<()> {
    match errors.len() {
        0 => Ok(()),
        1 => Err(errors.pop().expect("one error")),
        _ => Err(Error::Inputs(errors)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn static_load_of_default_masses_is_49050_n() {
        assert!((QuarterCar::steel().static_load_n() - 49_050.0).abs() < 1e-9);
        assert!((QuarterCar::air().static_load_n() - 49_050.0).abs() < 1e-9);
    }

    #[test]
    fn undamped_modes_match_closed_form_two_dof_roots() {
        // Oracle: det(K − ω² M) = 0 ⇒ m_s m_u ω⁴ − (k_s m_u + (k_s + k_t) m_s) ω² + k_s k_t = 0.
        for car in [QuarterCar::steel(), QuarterCar::air()] {
            let (ms, mu) = (car.sprung_mass_kg, car.unsprung_mass_kg);
            let (ks, kt) = (car.suspension_stiffness_n_per_m, car.tyre_stiffness_n_per_m);
            let (a, b, c) = (ms * mu, -(ks * mu + (ks + kt) * ms), ks * kt);
            let disc = (b * b - 4.0 * a * c).sqrt();
            let w_lo = ((-b - disc) / (2.0 * a)).sqrt();
            let w_hi = ((-b + disc) / (2.0 * a)).sqrt();
            let m = car.natural_modes().unwrap();
            let tp = 2.0 * std::f64::consts::PI;
            assert!((m.body_bounce.undamped_hz - w_lo / tp).abs() < 1e-9 * w_lo, "{m:?}");
            assert!((m.wheel_hop.undamped_hz - w_hi / tp).abs() < 1e-9 * w_hi, "{m:?}");
        }
    }

    #[test]
    fn damped_eigenvalues_satisfy_characteristic_equation() {
        // Oracle: each λ = −ζω_n + iω_d must make det(λ²M + λC + K) vanish.
        let car = QuarterCar::steel();
        let (mm, kk) = car.mass_stiffness();
        let cs = car.suspension_damping_ns_per_m;
        let m = car.natural_modes().unwrap();
        for mode in [m.body_bounce, m.wheel_hop] {
            let tp = 2.0 * std::f64::consts::PI;
            let wn = mode.natural_hz * tp;
            let l = Complex::new(-mode.damping_ratio * wn, mode.damped_hz * tp);
            let e = |i: usize, j: usize| {
                let c = if i == j { cs } else { -cs };
                l * l * mm[(i, j)] + l * c + kk[(i, j)]
            };
            let det = e(0, 0) * e(1, 1) - e(0, 1) * e(1, 0);
            let scale = (kk[(0, 0)] * kk[(1, 1)]).abs();
            assert!(det.norm() < 1e-9 * scale, "det = {det}, mode {mode:?}");
            assert!(
                (mode.damped_hz - (mode.natural_hz.powi(2) * (1.0 - mode.damping_ratio.powi(2))).sqrt()).abs() < 1e-9
            );
        }
    }

    #[test]
    fn steel_body_bounce_is_about_2_5_hz() {
        // docs/model.md §2 / paper: "body bounce ≈ 2.5 Hz".
        let m = QuarterCar::steel().natural_modes().unwrap();
        assert!((m.body_bounce.damped_hz - 2.5).abs() < 0.1, "{m:?}");
        assert!(m.wheel_hop.damped_hz > 10.0 && m.wheel_hop.damped_hz < 20.0, "{m:?}");
    }

    #[test]
    fn frequency_response_limits_and_force_balance() {
        let car = QuarterCar::steel();
        // ω → 0: the car follows the road, no dynamic force.
        let r0 = car.frequency_response(1e-6);
        assert!((r0.body_displacement - Complex::new(1.0, 0.0)).norm() < 1e-9);
        assert!(r0.tyre_force.norm() < 1e-3);
        // Newton on the whole car: F − W = m_s z̈_s + m_u z̈_u.
        for w in [1.0, 15.0, 60.0, 100.0, 400.0] {
            let r = car.frequency_response(w);
            let balance =
                (r.body_displacement * car.sprung_mass_kg + r.axle_displacement * car.unsprung_mass_kg) * (-w * w);
            assert!((balance - r.tyre_force).norm() < 1e-9 * r.tyre_force.norm(), "ω = {w}");
        }
        // ω → ∞: the axle cannot follow, F − W → k_t Y.
        let rinf = car.frequency_response(1e5);
        assert!((rinf.tyre_force.norm() / car.tyre_stiffness_n_per_m - 1.0).abs() < 1e-3);
    }

    #[test]
    fn validation_names_each_bad_field() {
        let bad = QuarterCar {
            sprung_mass_kg: -1.0,
            suspension_damping_ns_per_m: f64::NAN,
            tyre_stiffness_n_per_m: 0.0,
            ..QuarterCar::steel()
        };
        let msg = bad.validate("study.toml", "fleet.vehicles[0].suspension").unwrap_err().to_string();
        for f in ["sprung_mass_kg", "suspension_damping_ns_per_m", "tyre_stiffness_n_per_m", "study.toml"] {
            assert!(msg.contains(f), "{msg}");
        }
        assert!(!msg.contains("unsprung_mass_kg"), "{msg}");
        assert!(QuarterCar::steel().validate("x", "").is_ok());
        assert!(bad.natural_modes().is_err());
    }
}
