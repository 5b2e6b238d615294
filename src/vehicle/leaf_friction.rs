//! Coulomb (interleaf) friction of leaf springs: an optional nonlinear element of the pitch-plane
//! models ([`super::pitch_plane`]), integrated by fixed-step RK4 ([`super::pitch_plane_sim`]).
//!
//! ## Why
//!
//! A multi-leaf steel spring is not a linear spring and damper: its leaves rub, so its
//! force–deflection curve is a hysteresis loop between a loading and an unloading envelope about
//! `2 F_c` apart, and for small motions the spring sticks — the axle then rides on the stiff,
//! nearly undamped tyre alone. That is the mechanism behind the high dynamic loads of steel
//! suspensions (Fancher, Ervin, MacAdam and Winkler, "Measurement and representation of the
//! mechanical properties of truck leaf springs", SAE 800905, 1980; Cebon, *Handbook of
//! Vehicle–Road Interaction*, 1999, on leaf-spring friction and road damage). The linear models
//! replace it by an equivalent viscous damper (the paper's steel quarter-car); this element lets
//! the friction itself be modelled.
//!
//! ## The model
//!
//! On a leaf spring's suspension deflection `u` (an independent axle's own deflection, or a
//! load-sharing group's mean deflection, on which all its leaves act together; see
//! [`super::pitch_plane`], compression positive), a friction force `f` acts in parallel with the
//! suspension spring and damper. Its evolution is the exponential-envelope law of Fancher et al.
//! written as a rate equation (it is Dahl's 1968 friction model):
//!
//! ```text
//! df/dt = (F_c·u̇ − |u̇|·f) / β          (|f| ≤ F_c at all times)
//! ```
//!
//! so while the deflection moves one way, `f` approaches `±F_c` exponentially with deflection,
//! `f = ±F_c + (f₀ ∓ F_c)·exp(−|u − u₀|/β)`, and the total suspension force
//! `k u + c u̇ + f` runs between the envelopes `k u ± F_c`. After a reversal the tangent stiffness
//! is `k + 2F_c/β` (the spring "sticks"); `β` (m) is the deflection over which it frees itself
//! (Fancher's envelope model has tangent `(F_env − F)/β` there: the two differ by `k`, small
//! beside `2F_c/β` for the values in use). As `β → 0` it is Coulomb friction `F_c·sign(u̇)`.
//! The force depends on the deflection path only, not on its rate: a quasi-static cycle of
//! amplitude `A` dissipates [`cycle_energy_j`] (→ `4 F_c A` for `A ≫ β`), the check the tests
//! make.
//!
//! The friction state starts at 0 (a spring at rest with no locked-in friction force).

use serde::{Deserialize, Serialize};

/// Leaf-spring friction of one axle, this side.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LeafFriction {
    /// Friction force level `F_c` (N): half the gap between the loading and unloading envelopes.
    pub coulomb_force_n: f64,
    /// Characteristic deflection `β` (m) over which the friction force builds up after a
    /// reversal (Fancher et al.'s envelope-approach parameter).
    pub deflection_m: f64,
}

impl LeafFriction {
    /// `df/dt` for friction force `f` at deflection rate `u_dot` (m/s).
    #[inline(always)]
    pub fn rate(&self, f: f64, u_dot: f64) -> f64 {
        (self.coulomb_force_n * u_dot - u_dot.abs() * f) / self.deflection_m
    }

    /// Problems with the values, as (field, message) pairs.
    pub(crate) fn problems(&self) -> Vec<(&'static str, String)> {
        let mut out = Vec::new();
        if !(self.coulomb_force_n.is_finite() && self.coulomb_force_n >= 0.0) {
            out.push(("coulomb_force_n", format!("must be a finite number ≥ 0 (N), got {}", self.coulomb_force_n)));
        }
        if !(self.deflection_m.is_finite() && self.deflection_m > 0.0) {
            out.push(("deflection_m", format!("must be a finite number > 0 (m), got {}", self.deflection_m)));
        }
        out
    }
}

/// Energy (J) dissipated by the friction element over one steady quasi-static cycle of
/// deflection amplitude `amplitude_m` (closed form of the model above).
///
/// On the loading stroke from `u = −A` with `f = −f₀`: `f(u) = F_c − (F_c + f₀)·e^{−(u+A)/β}`;
/// the steady loop has `f(A) = f₀`, so `f₀ = F_c·tanh(A/β)`, and the loop area is
/// `2∫f du = 4 F_c A − 2β (F_c + f₀)(1 − e^{−2A/β})`.
pub fn cycle_energy_j(friction: &LeafFriction, amplitude_m: f64) -> f64 {
    let (fc, beta, a) = (friction.coulomb_force_n, friction.deflection_m, amplitude_m);
    let f0 = fc * (a / beta).tanh();
    4.0 * fc * a - 2.0 * beta * (fc + f0) * (1.0 - (-2.0 * a / beta).exp())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Integrates the element alone under a prescribed sinusoidal deflection with RK4 and
    /// measures the loop area ∮ f du of the last of several cycles.
    fn integrated_cycle_energy(fr: &LeafFriction, a: f64, steps_per_cycle: usize) -> f64 {
        let omega = 2.0 * std::f64::consts::PI; // 1 Hz: the law is rate-independent anyway
        let h = 1.0 / steps_per_cycle as f64;
        let udot = |t: f64| a * omega * (omega * t).cos();
        let u = |t: f64| a * (omega * t).sin();
        let mut f = 0.0;
        let mut energy = 0.0;
        let cycles = 4;
        for k in 0..cycles * steps_per_cycle {
            let t = k as f64 * h;
            let k1 = fr.rate(f, udot(t));
            let k2 = fr.rate(f + 0.5 * h * k1, udot(t + 0.5 * h));
            let k3 = fr.rate(f + 0.5 * h * k2, udot(t + 0.5 * h));
            let k4 = fr.rate(f + h * k3, udot(t + h));
            let f1 = f + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            if k >= (cycles - 1) * steps_per_cycle {
                // Trapezoidal ∮ f du over the last cycle.
                energy += 0.5 * (f + f1) * (u(t + h) - u(t));
            }
            f = f1;
        }
        energy
    }

    #[test]
    fn quasi_static_loop_area_is_the_closed_form() {
        // Oracle: `cycle_energy_j`, derived by hand from the exponential-envelope law; for
        // A ≫ β it tends to Coulomb friction's 4·F_c·A.
        for (beta, a) in [(1e-3, 10e-3), (2e-3, 5e-3), (0.5e-3, 20e-3)] {
            let fr = LeafFriction { coulomb_force_n: 3000.0, deflection_m: beta };
            let exact = cycle_energy_j(&fr, a);
            let got = integrated_cycle_energy(&fr, a, 20_000);
            assert!((got / exact - 1.0).abs() < 1e-4, "β {beta} A {a}: {got} vs {exact}");
            assert!(exact < 4.0 * 3000.0 * a && exact > 0.6 * 4.0 * 3000.0 * a);
        }
        let fr = LeafFriction { coulomb_force_n: 3000.0, deflection_m: 1e-6 };
        assert!((cycle_energy_j(&fr, 0.01) / (4.0 * 3000.0 * 0.01) - 1.0).abs() < 1e-3);
    }

    #[test]
    fn the_force_never_leaves_the_coulomb_band() {
        let fr = LeafFriction { coulomb_force_n: 2000.0, deflection_m: 1e-3 };
        let mut f = 0.0;
        let h = 1e-4;
        for k in 0..20_000 {
            let udot = 0.3 * ((k as f64) * 0.013).sin() + 0.1 * ((k as f64) * 0.071).cos();
            f += h * fr.rate(f, udot);
            assert!(f.abs() <= 2000.0 * (1.0 + 1e-12), "{f}");
        }
        assert!(fr.problems().is_empty());
        let bad = LeafFriction { coulomb_force_n: -1.0, deflection_m: 0.0 };
        let fields: Vec<_> = bad.problems().into_iter().map(|p| p.0).collect();
        assert_eq!(fields, ["coulomb_force_n", "deflection_m"]);
    }
}
