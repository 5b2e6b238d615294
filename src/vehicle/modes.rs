//! Natural modes of a pitch-plane vehicle ([`super::pitch_plane`]), named for a user: body bounce
//! and pitch, axle hop, and the relative modes of load-sharing axle groups — what
//! `wlppm vehicle modes` prints, so a preset or a user's own vehicle can be checked before a
//! study (every tyre in contact, linear model; leaf friction is not part of it).
//!
//! ## What is computed
//!
//! - **Undamped natural frequencies and shapes**: `K φ = ω² M φ`
//!   ([`super::pitch_plane::Assembly::undamped_modes`]), shapes M-normalised.
//! - **Damping ratio** of each mode from the damped system itself: the eigenvalues `λ` of the
//!   state matrix `[[0, I], [−M⁻¹K, −M⁻¹C]]`, each with its eigenvector (inverse iteration), are
//!   matched to the undamped modes by the mass-weighted modal assurance criterion
//!   `MAC = |ψᵀMφ|² / ((ψᵀMψ)(φᴴMφ))` of the displacement parts; then `ζ = −Re λ/|λ|` and the
//!   damped frequency is `Im λ/2π`. A mode whose matched eigenvalue is real is overdamped
//!   (reported as ζ = 1). Beside it, the **modal** ratio `ζ_m = ψᵀCψ/(2ω)` (M-normalised ψ),
//!   exact only when the damping is proportional; the two differ where dampers couple modes.
//! - **Description** from the mode's kinetic-energy distribution `½ω²·(…)` over the parts:
//!   each body's bounce `m_b (z_bᵀψ)²` and pitch `I_b (θ_bᵀψ)²`, each axle's `m_u ψ_i²`. A mode
//!   with at least half its energy in the bodies is a body mode named after its largest part
//!   (e.g. "semitrailer pitch"); otherwise it is an axle mode of the group with the most energy:
//!   **hop** if the group's axles move mostly in phase (`(Σψ_i)² / (N Σψ_i²) ≥ ½`), else a
//!   **relative** mode (tandem/tridem "pitch": for a load-sharing group, `Σψ_i = 0` leaves the
//!   suspension undeflected, so it rides on the tyres alone at `√(k_t/m_u)`, damped by `c_t`).

use nalgebra::{Complex, DMatrix, DVector};
use serde::Serialize;

use super::pitch_plane::PitchPlaneVehicle;
use crate::{Error, Result};

/// What kind of motion a mode is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModeKind {
    /// Mostly the bounce of a body.
    BodyBounce,
    /// Mostly the pitch of a body.
    BodyPitch,
    /// Mostly the unsprung masses of one axle group moving together.
    AxleHop,
    /// The axles of one group moving against each other.
    GroupRelative,
}

/// One natural mode of a vehicle.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VehicleMode {
    /// Undamped natural frequency (Hz).
    pub frequency_hz: f64,
    /// Damped natural frequency `Im λ/2π` (Hz; 0 for an overdamped mode).
    pub damped_frequency_hz: f64,
    /// Damping ratio `−Re λ/|λ|` of the damped system's eigenvalue matched to the mode.
    pub damping_ratio: f64,
    /// Modal damping ratio `ψᵀCψ/(2ω)` (the proportional-damping approximation).
    pub modal_damping_ratio: f64,
    /// The kind of motion.
    pub kind: ModeKind,
    /// The body or axle group the mode belongs to.
    pub part: String,
    /// A one-line description for people.
    pub description: String,
    /// Share of the mode's kinetic energy per part (`tractor.bounce`, `semitrailer.pitch`,
    /// `drive[0]`, …), largest first; shares below 0.1 % are left out.
    pub energy_shares: Vec<(String, f64)>,
    /// The mode shape in the reduced coordinates, scaled to a largest component of 1.
    pub shape: Vec<(String, f64)>,
}

/// The natural modes of `vehicle`, lowest undamped frequency first.
pub fn vehicle_modes(vehicle: &PitchPlaneVehicle) -> Result<Vec<VehicleMode>> {
    let asm = vehicle.assemble()?;
    let n = asm.dofs();
    let undamped = asm.undamped_modes()?;
    let eigen = damped_eigenpairs(&asm.mass, &asm.damping, &asm.stiffness)?;
    let matched = match_modes(&asm.mass, &undamped.iter().map(|m| m.shape.clone()).collect::<Vec<_>>(), &eigen);
    let mut out = Vec::with_capacity(n);
    for (mode, &(lambda, _)) in undamped.iter().zip(&matched) {
        let psi = &mode.shape;
        let omega = mode.frequency_hz * std::f64::consts::TAU;
        let norm = (psi.transpose() * &asm.mass * psi)[(0, 0)];
        let modal = (psi.transpose() * &asm.damping * psi)[(0, 0)] / (2.0 * omega * norm);
        let (damping_ratio, damped) = if lambda.im > 0.0 {
            // A ratio of rounding size (an undamped mode) is reported as 0.
            let zeta = -lambda.re / lambda.norm();
            (if zeta.abs() < 1e-9 { 0.0 } else { zeta }, lambda.im / std::f64::consts::TAU)
        } else {
            (1.0, 0.0)
        };
        // Kinetic energy per part.
        let mut parts: Vec<(String, f64)> = Vec::new();
        for b in &asm.bodies {
            parts.push((format!("{}.bounce", b.name), b.mass_kg * b.bounce.dot(psi).powi(2)));
            if b.pitch.iter().any(|&v| v != 0.0) {
                parts.push((format!("{}.pitch", b.name), b.pitch_inertia_kg_m2 * b.pitch.dot(psi).powi(2)));
            }
        }
        for ax in &asm.axles {
            parts.push((ax.name.clone(), asm.mass[(ax.dof, ax.dof)] * psi[ax.dof].powi(2)));
        }
        let total: f64 = parts.iter().map(|p| p.1).sum();
        for p in &mut parts {
            p.1 /= total;
        }
        let body_share: f64 = parts[..parts.len() - asm.axles.len()].iter().map(|p| p.1).sum();
        let (kind, part, description) = if body_share >= 0.5 {
            let (name, share) = parts[..parts.len() - asm.axles.len()]
                .iter()
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .cloned()
                .expect("a vehicle has a body");
            let (body, motion) = name.split_once('.').expect("body.motion");
            let kind = if motion == "pitch" { ModeKind::BodyPitch } else { ModeKind::BodyBounce };
            let others: Vec<String> = parts
                .iter()
                .filter(|p| p.0 != name && p.1 >= 0.1)
                .map(|p| format!("{} {:.0} %", p.0.replace('.', " "), 100.0 * p.1))
                .collect();
            let also = if others.is_empty() { String::new() } else { format!("; also {}", others.join(", ")) };
            (kind, body.to_owned(), format!("{body}: {motion} ({:.0} % of the energy{also})", 100.0 * share))
        } else {
            let mut group_share = vec![0.0; vehicle.axle_groups.len()];
            for (ax, p) in asm.axles.iter().zip(&parts[parts.len() - asm.axles.len()..]) {
                group_share[ax.group] += p.1;
            }
            let gi = (0..group_share.len()).max_by(|&a, &b| group_share[a].total_cmp(&group_share[b])).expect("axles");
            let group = &vehicle.axle_groups[gi];
            let disp: Vec<f64> = asm.axles.iter().filter(|a| a.group == gi).map(|a| psi[a.dof]).collect();
            let sum: f64 = disp.iter().sum();
            let sq: f64 = disp.iter().map(|d| d * d).sum();
            let in_phase = sum * sum / (disp.len() as f64 * sq);
            let share = 100.0 * group_share[gi];
            if disp.len() == 1 || in_phase >= 0.5 {
                let phase = if disp.len() > 1 { " (axles in phase)" } else { "" };
                (
                    ModeKind::AxleHop,
                    group.name.clone(),
                    format!("{}: axle hop{phase} ({share:.0} % of the energy)", group.name),
                )
            } else {
                let big = disp.iter().fold(0.0f64, |m, d| m.max(d.abs()));
                let shape: Vec<String> = disp.iter().map(|d| format!("{:+.2}", d / big)).collect();
                (
                    ModeKind::GroupRelative,
                    group.name.clone(),
                    format!(
                        "{}: axles against each other ({}; {share:.0} % of the energy)",
                        group.name,
                        shape.join(" ")
                    ),
                )
            }
        };
        parts.retain(|p| p.1 >= 1e-3);
        parts.sort_by(|a, b| b.1.total_cmp(&a.1));
        let big = psi.iter().fold(0.0f64, |m, v| if v.abs() > m.abs() { *v } else { m });
        out.push(VehicleMode {
            frequency_hz: mode.frequency_hz,
            damped_frequency_hz: damped,
            damping_ratio,
            modal_damping_ratio: modal,
            kind,
            part,
            description,
            energy_shares: parts,
            shape: asm.dof_names.iter().cloned().zip(psi.iter().map(|v| v / big)).collect(),
        });
    }
    Ok(out)
}

/// A damped eigenvalue λ with the displacement part of its eigenvector.
type EigenPair = (Complex<f64>, DVector<Complex<f64>>);

/// Eigenvalues of the state matrix with non-negative imaginary part (one of each conjugate pair,
/// and every real one), each with the displacement part of its eigenvector.
fn damped_eigenpairs(mass: &DMatrix<f64>, damping: &DMatrix<f64>, stiffness: &DMatrix<f64>) -> Result<Vec<EigenPair>> {
    let n = mass.nrows();
    let minv = mass
        .clone()
        .cholesky()
        .ok_or_else(|| Error::numerical("vehicle modes", "mass matrix is not positive definite"))?
        .inverse();
    let (mk, mc) = (&minv * stiffness, &minv * damping);
    let a = DMatrix::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, true) => 0.0,
        (true, false) => f64::from(u8::from(j - n == i)),
        (false, true) => -mk[(i - n, j)],
        (false, false) => -mc[(i - n, j - n)],
    });
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let ac = a.map(|v| Complex::new(v, 0.0));
    let mut out = Vec::new();
    for lambda in a.complex_eigenvalues().iter().filter(|l| l.im >= -1e-12 * scale) {
        // Inverse iteration at a shift just off the eigenvalue.
        let shift = lambda + Complex::new(1e-9, 1e-9) * lambda.norm().max(1e-12);
        let lu = (&ac - DMatrix::identity(2 * n, 2 * n) * shift).lu();
        let mut v = DVector::from_element(2 * n, Complex::new(1.0, 0.3));
        for _ in 0..3 {
            let Some(x) = lu.solve(&v) else { break };
            let norm = x.norm();
            if !(norm.is_finite() && norm > 0.0) {
                break;
            }
            v = x / Complex::new(norm, 0.0);
        }
        let lambda = if lambda.im.abs() <= 1e-12 * scale { Complex::new(lambda.re, 0.0) } else { *lambda };
        out.push((lambda, v.rows(0, n).into_owned()));
    }
    Ok(out)
}

/// For each undamped shape, the damped eigenpair that matches it best by the mass-weighted
/// MAC, each pair used once (greedy, best matches first).
fn match_modes(mass: &DMatrix<f64>, shapes: &[DVector<f64>], eigen: &[EigenPair]) -> Vec<(Complex<f64>, f64)> {
    let mc = mass.map(|v| Complex::new(v, 0.0));
    let mut mac = Vec::new();
    for (j, psi) in shapes.iter().enumerate() {
        let psic = psi.map(|v| Complex::new(v, 0.0));
        let mpsi = &mc * &psic;
        let pp = psi.dot(&(mass * psi));
        for (k, (_, phi)) in eigen.iter().enumerate() {
            let num = mpsi.dotc(phi).norm_sqr();
            let ff = phi.dotc(&(&mc * phi)).re;
            mac.push((num / (pp * ff), j, k));
        }
    }
    mac.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut chosen: Vec<Option<(Complex<f64>, f64)>> = vec![None; shapes.len()];
    let mut used = vec![false; eigen.len()];
    for (m, j, k) in mac {
        if chosen[j].is_none() && !used[k] {
            chosen[j] = Some((eigen[k].0, m));
            used[k] = true;
        }
    }
    chosen.into_iter().map(|c| c.unwrap_or((Complex::new(f64::NAN, f64::NAN), 0.0))).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::QuarterCar;

    #[test]
    fn quarter_car_modes_are_bounce_then_hop() {
        let m = vehicle_modes(&PitchPlaneVehicle::from_quarter_car(&QuarterCar::steel())).unwrap();
        assert_eq!(m.len(), 2);
        assert_eq!((m[0].kind, m[1].kind), (ModeKind::BodyBounce, ModeKind::AxleHop));
        assert!(m.iter().all(|x| x.damping_ratio > 0.0 && x.damping_ratio < 1.0));
    }
}
