//! Materials: bitumen and asphalt-mix stiffness and viscosity, fatigue constants and ageing.
//!
//! From the mix design (initial penetration P^(I), binder volume V_B %, air voids V_V %):
//!
//! * Eq 5a–c: recovered penetration P^(R) = 0.65 P^(I), recovered softening point
//!   T_RB^(R) = 98.4 − 26.35 log10 P^(R), recovered penetration index
//!   PI^(R) = (27 log10 P^(I) − 21.65)/(76.35 log10 P^(I) − 232.82) (printed with P^(I)).
//!   The initial softening point T_RB^(I) is Eq 5b with P^(I).
//! * Eq 6: loading time log10 t_l = 5e-4 h − 0.2 − 0.94 log10 V (h mm, V km/h, t_l s).
//! * Eq 4: bitumen stiffness E_b = 1.157e-7 t_l^−0.368 e^−PI (T_RB^(R) − T_asp)^5 (MPa;
//!   Van der Poel nomograph fit — the paper writes 2.718 for e and so do we).
//! * Eq 7: mix stiffness E_m = E_b [1 + (257.5 − 2.5 VMA)/(n (VMA − 3))]^n,
//!   n = 0.83 log10(4e4/E_b), VMA = V_V + V_B (%). The fit is valid for E_b ≳ 5 MPa; outside it
//!   we evaluate it anyway and raise a [`MaterialWarning`].
//! * Eq 8: ageing T_RB^(R)(t) = T_RB^(R)(0) + √(Λ t), Λ in °C²/h, t in **hours**. It feeds Eq 4
//!   and Eq 13 only (docs/model.md §2): the fatigue constants use the initial T_RB^(I).
//! * Eq 9: subgrade modulus E = 10·CBR (MPa).
//! * Eq 10–11: fatigue Nf = k1 ε^−k2 with ε in **microstrain**; log10 k1 = 14.39 log10 V_B +
//!   24.2 log10 T_RB^(I) + C, k2 = 5.13 log10 V_B + 8.63 log10 T_RB^(I) − 15.8. The paper prints
//!   C = −46.06, which gives Nf(100 µε) ≈ 100 cycles and contradicts its own results; the
//!   standard LR1132 form has C = −40.7 (Nf(100 µε) ≈ 2.3e7), our default (docs/model.md §2). The
//!   factor 440 (rest periods, crack propagation, lateral wander) is already inside Eq 11.
//! * Eq 13: bitumen extensional viscosity λ_b = 3e-6 · 1.3 · 10^(3 + (T_RB^(R) − T_asp)/10) MPa·s.
//! * Eq 14: mix extensional viscosity log10 λ_a = Φ1(VMA) + Φ2(VMA) log10 λ_b, with
//!   Φ1 = 1.86e-3 VMA² − 0.165 VMA + 6.98 and Φ2 = −2.2e-4 VMA + 0.75, in MPa·s **as printed**.
//!
//! Check values (docs/model.md §2; 50 pen, V_B 12 %, V_V 4 %): T_RB^(R) 58.56 °C, PI^(R) −0.235,
//! T_RB^(I) 53.63 °C; 250 mm, air 10 °C, 81 km/h → T_asp 14.52 °C, t_l 0.0135 s, E_b 118 MPa,
//! E_m ≈ 11 800 MPa.

use serde::{Deserialize, Serialize};

/// Speed conversion: m/s → km/h.
pub const KMH_PER_M_PER_S: f64 = 3.6;

/// Asphalt mix design (the paper's Appendix: 50 pen, V_B 12 %, V_V 4 %).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MixDesign {
    /// Initial bitumen penetration P^(I) (dmm).
    pub initial_penetration: f64,
    /// Percentage volume of bitumen V_B (%).
    pub binder_volume_percent: f64,
    /// Percentage volume of air voids V_V (%).
    pub air_voids_percent: f64,
}

impl Default for MixDesign {
    fn default() -> Self {
        MixDesign { initial_penetration: 50.0, binder_volume_percent: 12.0, air_voids_percent: 4.0 }
    }
}

impl MixDesign {
    /// Voids in mixed aggregate, VMA = V_V + V_B (%).
    pub fn vma(&self) -> f64 {
        self.air_voids_percent + self.binder_volume_percent
    }

    /// Checks the fields; returns (field, problem) pairs for every violation.
    pub fn problems(&self) -> Vec<(&'static str, String)> {
        let mut out = Vec::new();
        let p = self.initial_penetration;
        if !(p.is_finite() && (5.0..=500.0).contains(&p)) {
            out.push(("initial_penetration", format!("must be a penetration in 5 … 500 dmm, got {p}")));
        }
        let vb = self.binder_volume_percent;
        if !(vb.is_finite() && vb > 0.0 && vb < 40.0) {
            out.push(("binder_volume_percent", format!("must be in (0, 40) %, got {vb}")));
        }
        let vv = self.air_voids_percent;
        if !((0.0..30.0).contains(&vv)) {
            out.push(("air_voids_percent", format!("must be in [0, 30) %, got {vv}")));
        }
        // Eq 7 needs VMA > 3 (its denominator) and Eq 7's numerator 257.5 − 2.5 VMA > 0.
        let vma = self.vma();
        if vma.is_finite() && !(vma > 3.0 && vma < 103.0) {
            out.push(("binder_volume_percent", format!("V_B + V_V = VMA must be in (3, 103) % for Eq 7, got {vma}")));
        }
        out
    }
}

/// Eq 5a: recovered penetration after mixing and laying.
pub fn recovered_penetration(initial_penetration: f64) -> f64 {
    0.65 * initial_penetration
}

/// Eq 5b: ring-and-ball softening point (°C) of a bitumen of penetration `p`.
/// With the recovered penetration it gives T_RB^(R); with the initial one, T_RB^(I).
pub fn softening_point(p: f64) -> f64 {
    98.4 - 26.35 * p.log10()
}

/// Eq 5c: recovered penetration index PI^(R) from the *initial* penetration (as printed).
pub fn recovered_penetration_index(initial_penetration: f64) -> f64 {
    let l = initial_penetration.log10();
    (27.0 * l - 21.65) / (76.35 * l - 232.82)
}

/// Eq 6: effective loading time (s) for asphalt thickness `h_mm` (mm) and speed `v_kmh` (km/h).
pub fn loading_time(h_mm: f64, v_kmh: f64) -> f64 {
    10f64.powf(5e-4 * h_mm - 0.2 - 0.94 * v_kmh.log10())
}

/// Eq 4: bitumen stiffness E_b (MPa). Returns 0 when the asphalt is at or above the softening
/// point (the nomograph fit has no meaning there; the caller's warning says so).
#[allow(clippy::approx_constant)] // the paper writes 2.718 for e; kept as printed
pub fn bitumen_stiffness(loading_time_s: f64, pi_r: f64, t_rb_r: f64, t_asp: f64) -> f64 {
    let dt = (t_rb_r - t_asp).max(0.0);
    1.157e-7 * loading_time_s.powf(-0.368) * 2.718f64.powf(-pi_r) * dt.powi(5)
}

/// Eq 7: asphalt mix stiffness E_m (MPa) from bitumen stiffness `e_b` (MPa) and VMA (%).
///
/// Valid for 5 MPa ≲ E_b < 4e4 MPa (n > 0). For E_b ≥ 4e4 MPa the exponent n is ≤ 0 and the
/// fit breaks down; the function then returns E_b's glassy limit evaluated at n → 0⁺, which is
/// never reached by real bitumens (E_b ≤ ~3 GPa) — [`mix_stiffness_warning`] flags both ends.
pub fn mix_stiffness(e_b: f64, vma: f64) -> f64 {
    let n = 0.83 * (4e4 / e_b).log10();
    if n <= 0.0 {
        return e_b;
    }
    e_b * (1.0 + (257.5 - 2.5 * vma) / (n * (vma - 3.0))).powf(n)
}

/// A value computed outside the range its empirical fit was made for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MaterialWarning {
    /// Which equation, e.g. "Eq 7".
    pub equation: String,
    /// What happened.
    pub message: String,
}

/// Eq 7's validity check: `Some(warning)` when E_b is outside 5 MPa … 3 000 MPa.
pub fn mix_stiffness_warning(e_b: f64) -> Option<MaterialWarning> {
    if e_b < 5.0 {
        Some(MaterialWarning {
            equation: "Eq 7".into(),
            message: format!("bitumen stiffness E_b = {e_b:.3} MPa is below 5 MPa, where the mix-stiffness fit was not calibrated (hot asphalt or long loading time)"),
        })
    } else if e_b > 3000.0 {
        Some(MaterialWarning {
            equation: "Eq 7".into(),
            message: format!("bitumen stiffness E_b = {e_b:.0} MPa exceeds the ~3 000 MPa glassy limit of bitumen (very cold or heavily aged)"),
        })
    } else {
        None
    }
}

/// Eq 8: softening point (°C) after `hours` of in-service ageing with reaction constant
/// `lambda` (°C²/h).
pub fn aged_softening_point(t_rb_initial: f64, lambda: f64, hours: f64) -> f64 {
    t_rb_initial + (lambda * hours.max(0.0)).sqrt()
}

/// Eq 9: subgrade modulus (MPa) from CBR (%).
pub fn subgrade_modulus(cbr_percent: f64) -> f64 {
    10.0 * cbr_percent
}

/// Eq 13: extensional viscosity of the bitumen λ_b (MPa·s).
pub fn bitumen_viscosity(t_rb_r: f64, t_asp: f64) -> f64 {
    3e-6 * 1.3 * 10f64.powf(3.0 + (t_rb_r - t_asp) / 10.0)
}

/// Eq 14: extensional viscosity of the asphalt mix λ_a (MPa·s) from the bitumen's λ_b (MPa·s).
pub fn mix_viscosity(lambda_b: f64, vma: f64) -> f64 {
    let phi1 = 1.86e-3 * vma * vma - 1.65e-1 * vma + 6.98;
    let phi2 = -2.2e-4 * vma + 7.5e-1;
    10f64.powf(phi1 + phi2 * lambda_b.log10())
}

/// The paper's printed constant in log10 k1 of Eq 11 (gives Nf(100 µε) ≈ 100; see module doc).
pub const FATIGUE_CONSTANT_AS_PRINTED: f64 = -46.06;
/// The LR1132 constant in log10 k1 of Eq 11, our default (docs/model.md §2).
pub const FATIGUE_CONSTANT_LR1132: f64 = -40.7;

/// Fatigue law Nf = k1 ε^−k2, ε in microstrain (Eq 10).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FatigueLaw {
    /// log10 of the multiplicative constant k1.
    pub log10_k1: f64,
    /// Exponent k2.
    pub k2: f64,
}

impl FatigueLaw {
    /// Eq 11: constants from binder volume V_B (%) and initial softening point T_RB^(I) (°C);
    /// `constant` is the last term of log10 k1 (default [`FATIGUE_CONSTANT_LR1132`]).
    pub fn from_mix(binder_volume_percent: f64, t_rb_initial: f64, constant: f64) -> Self {
        let lv = binder_volume_percent.log10();
        let lt = t_rb_initial.log10();
        FatigueLaw { log10_k1: 14.39 * lv + 24.2 * lt + constant, k2: 5.13 * lv + 8.63 * lt - 15.8 }
    }

    /// Eq 10: cycles to failure at a tensile strain of `microstrain` µε.
    pub fn cycles_to_failure(&self, microstrain: f64) -> f64 {
        10f64.powf(self.log10_k1 - self.k2 * microstrain.log10())
    }

    /// Miner damage of one cycle at `strain` (in strain, not microstrain): 1/Nf, 0 for ε ≤ 0.
    #[inline]
    pub fn damage_per_cycle(&self, strain: f64) -> f64 {
        if strain <= 0.0 {
            0.0
        } else {
            // 1/Nf = ε_µ^k2 / k1 = exp(k2·ln(1e6 ε) − ln 10·log10 k1): one ln and one exp
            // (this runs once per point, vehicle and increment).
            (self.k2 * (1e6 * strain).ln() - std::f64::consts::LN_10 * self.log10_k1).exp()
        }
    }
}

/// Bitumen properties fixed by the mix design (Eq 5a–c).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bitumen {
    /// Recovered penetration P^(R) (Eq 5a).
    pub recovered_penetration: f64,
    /// Recovered softening point T_RB^(R) at construction (Eq 5b), °C.
    pub recovered_softening_point_c: f64,
    /// Recovered penetration index PI^(R) (Eq 5c).
    pub recovered_penetration_index: f64,
    /// Initial softening point T_RB^(I) (Eq 5b with P^(I)), °C; used by Eq 11.
    pub initial_softening_point_c: f64,
}

impl Bitumen {
    /// Eq 5a–c from the mix design's initial penetration.
    pub fn from_mix(mix: &MixDesign) -> Self {
        let p_r = recovered_penetration(mix.initial_penetration);
        Bitumen {
            recovered_penetration: p_r,
            recovered_softening_point_c: softening_point(p_r),
            recovered_penetration_index: recovered_penetration_index(mix.initial_penetration),
            initial_softening_point_c: softening_point(mix.initial_penetration),
        }
    }
}

/// Asphalt-layer properties at one moment: elastic modulus and viscosity.
#[derive(Debug, Clone, PartialEq)]
pub struct AsphaltState {
    /// Effective asphalt temperature T_asp (°C).
    pub temperature_c: f64,
    /// Softening point after ageing (Eq 8), °C.
    pub softening_point_c: f64,
    /// Loading time t_l (Eq 6), s.
    pub loading_time_s: f64,
    /// Bitumen stiffness E_b (Eq 4), MPa.
    pub bitumen_stiffness_mpa: f64,
    /// Mix stiffness E_m (Eq 7), MPa — the undamaged modulus E0 of Eq 16.
    pub mix_stiffness_mpa: f64,
    /// Bitumen extensional viscosity λ_b (Eq 13), MPa·s.
    pub bitumen_viscosity_mpa_s: f64,
    /// Mix extensional viscosity λ_a (Eq 14), MPa·s.
    pub mix_viscosity_mpa_s: f64,
    /// Any empirical-range warnings raised on the way.
    pub warnings: Vec<MaterialWarning>,
}

/// An asphalt material: mix design plus ageing behaviour; evaluates [`AsphaltState`]s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Asphalt {
    /// The mix design.
    pub mix: MixDesign,
    /// Bitumen properties from Eq 5.
    pub bitumen: Bitumen,
    /// Ageing reaction constant Λ (°C²/h) of Eq 8; `None` switches ageing off.
    pub ageing_lambda: Option<f64>,
}

impl Asphalt {
    /// A material from its mix design; `ageing_lambda` Λ in °C²/h (paper: 1.65e-3) or `None`.
    pub fn new(mix: MixDesign, ageing_lambda: Option<f64>) -> Self {
        Asphalt { mix, bitumen: Bitumen::from_mix(&mix), ageing_lambda }
    }

    /// Eq 2, 4, 6–8, 13, 14: the layer's state for air temperature `t_air` (°C), thickness `h_m`
    /// (m), vehicle speed `speed_m_per_s` and age `hours` since construction.
    pub fn state(&self, t_air: f64, h_m: f64, speed_m_per_s: f64, hours: f64) -> AsphaltState {
        let h_mm = h_m * 1e3;
        let t_asp = crate::climate::asphalt_temperature(t_air, h_mm);
        let t_rb = match self.ageing_lambda {
            Some(l) => aged_softening_point(self.bitumen.recovered_softening_point_c, l, hours),
            None => self.bitumen.recovered_softening_point_c,
        };
        let t_l = loading_time(h_mm, speed_m_per_s * KMH_PER_M_PER_S);
        let e_b = bitumen_stiffness(t_l, self.bitumen.recovered_penetration_index, t_rb, t_asp);
        let mut warnings = Vec::new();
        if t_asp >= t_rb {
            warnings.push(MaterialWarning {
                equation: "Eq 4".into(),
                message: format!("asphalt temperature {t_asp:.1} °C is at or above the softening point {t_rb:.1} °C"),
            });
        }
        warnings.extend(mix_stiffness_warning(e_b));
        let vma = self.mix.vma();
        let lambda_b = bitumen_viscosity(t_rb, t_asp);
        AsphaltState {
            temperature_c: t_asp,
            softening_point_c: t_rb,
            loading_time_s: t_l,
            bitumen_stiffness_mpa: e_b,
            mix_stiffness_mpa: mix_stiffness(e_b, vma),
            bitumen_viscosity_mpa_s: lambda_b,
            mix_viscosity_mpa_s: mix_viscosity(lambda_b, vma),
            warnings,
        }
    }

    /// Eq 11 for this mix, with the configurable constant of log10 k1.
    pub fn fatigue_law(&self, constant: f64) -> FatigueLaw {
        FatigueLaw::from_mix(self.mix.binder_volume_percent, self.bitumen.initial_softening_point_c, constant)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn reference() -> Asphalt {
        Asphalt::new(MixDesign::default(), None)
    }

    #[test]
    fn eq5_recovered_bitumen_matches_check_values() {
        let b = reference().bitumen;
        assert_relative_eq!(b.recovered_penetration, 32.5, max_relative = 1e-12);
        assert!((b.recovered_softening_point_c - 58.56).abs() < 0.005, "{}", b.recovered_softening_point_c);
        assert!((b.recovered_penetration_index - (-0.235)).abs() < 0.0005, "{}", b.recovered_penetration_index);
        assert!((b.initial_softening_point_c - 53.63).abs() < 0.005, "{}", b.initial_softening_point_c);
    }

    #[test]
    fn eq6_loading_time_matches_check_value() {
        assert!((loading_time(250.0, 81.0) - 0.0135).abs() < 0.00005);
        // Pure power law in V: doubling the speed divides t_l by 2^0.94.
        assert_relative_eq!(
            loading_time(125.0, 40.0) / loading_time(125.0, 80.0),
            2f64.powf(0.94),
            max_relative = 1e-12
        );
    }

    #[test]
    fn eq4_eq7_stiffness_match_check_values() {
        let s = reference().state(10.0, 0.25, 22.5, 0.0);
        assert!((s.temperature_c - 14.52).abs() < 0.005);
        assert!((s.bitumen_stiffness_mpa - 118.0).abs() < 0.5, "E_b = {}", s.bitumen_stiffness_mpa);
        assert!((s.mix_stiffness_mpa - 11_800.0).abs() < 100.0, "E_m = {}", s.mix_stiffness_mpa);
        assert!(s.warnings.is_empty());
    }

    #[test]
    fn eq7_hand_evaluation() {
        // E_b = 100 MPa, VMA 16: n = 0.83·log10(400); E_m = 100·(1 + 217.5/(13 n))^n.
        let n = 0.83 * 400f64.log10();
        let expect = 100.0 * (1.0 + 217.5 / (13.0 * n)).powf(n);
        assert_relative_eq!(mix_stiffness(100.0, 16.0), expect, max_relative = 1e-14);
        assert!(mix_stiffness_warning(1.0).is_some());
        assert!(mix_stiffness_warning(100.0).is_none());
    }

    #[test]
    fn eq8_ageing_raises_softening_point_by_root_lambda_t() {
        // 10 years at Λ = 1.65e-3 °C²/h: √(1.65e-3 · 87 658.2) = 12.03 °C.
        let hours = 10.0 * crate::climate::HOURS_PER_YEAR;
        assert_relative_eq!(
            aged_softening_point(58.56, 1.65e-3, hours) - 58.56,
            (1.65e-3 * hours).sqrt(),
            max_relative = 1e-12
        );
        assert!((aged_softening_point(0.0, 1.65e-3, hours) - 12.03).abs() < 0.01);
        let aged = Asphalt::new(MixDesign::default(), Some(1.65e-3));
        let young = aged.state(10.0, 0.25, 22.5, 0.0);
        let old = aged.state(10.0, 0.25, 22.5, hours);
        assert!(old.mix_stiffness_mpa > young.mix_stiffness_mpa * 1.5);
        assert!(old.mix_viscosity_mpa_s > young.mix_viscosity_mpa_s * 5.0);
    }

    #[test]
    fn eq9_subgrade() {
        assert_relative_eq!(subgrade_modulus(4.0), 40.0);
    }

    #[test]
    fn eq11_fatigue_constants() {
        let law = reference().fatigue_law(FATIGUE_CONSTANT_LR1132);
        // docs/model.md §2: with −40.7, Nf(100 µε) ≈ 2.3e7.
        let nf = law.cycles_to_failure(100.0);
        assert!((nf / 2.3e7 - 1.0).abs() < 0.03, "Nf(100) = {nf:e}");
        // As printed (−46.06): Nf(100 µε) ≈ 100 cycles.
        let printed = reference().fatigue_law(FATIGUE_CONSTANT_AS_PRINTED).cycles_to_failure(100.0);
        assert!((printed / 100.0 - 1.0).abs() < 0.1, "printed Nf(100) = {printed}");
        // Hand evaluation of k2: 5.13·log10 12 + 8.63·log10 T_RB^(I) − 15.8.
        let t = softening_point(50.0);
        assert_relative_eq!(law.k2, 5.13 * 12f64.log10() + 8.63 * t.log10() - 15.8, max_relative = 1e-14);
        // Damage per cycle is 1/Nf at the same strain.
        assert_relative_eq!(law.damage_per_cycle(100e-6), 1.0 / nf, max_relative = 1e-12);
        assert_eq!(law.damage_per_cycle(-1e-4), 0.0);
    }

    #[test]
    fn eq13_eq14_viscosity() {
        // At the softening point λ_b = 3e-6·1.3e3 = 3.9e-3 MPa·s (3 900 Pa·s, i.e. three times the
        // ~1 300 Pa·s shear viscosity of bitumen at its ring-and-ball temperature).
        assert_relative_eq!(bitumen_viscosity(50.0, 50.0), 3.9e-3, max_relative = 1e-12);
        // Ten degrees colder is ten times more viscous.
        assert_relative_eq!(bitumen_viscosity(60.0, 40.0) / bitumen_viscosity(60.0, 50.0), 10.0, max_relative = 1e-12);
        // Reference pavement: λ_b ≈ 98.9 MPa·s, λ_a ≈ 2.0e6 MPa·s (hand evaluation of Eq 13–14).
        let s = reference().state(10.0, 0.25, 22.5, 0.0);
        assert!((s.bitumen_viscosity_mpa_s / 98.9 - 1.0).abs() < 0.01, "{}", s.bitumen_viscosity_mpa_s);
        let phi1 = 1.86e-3 * 256.0 - 0.165 * 16.0 + 6.98;
        let phi2 = -2.2e-4 * 16.0 + 0.75;
        assert_relative_eq!(
            s.mix_viscosity_mpa_s,
            10f64.powf(phi1 + phi2 * s.bitumen_viscosity_mpa_s.log10()),
            max_relative = 1e-12
        );
        assert!((s.mix_viscosity_mpa_s / 2.02e6 - 1.0).abs() < 0.02, "{}", s.mix_viscosity_mpa_s);
    }

    #[test]
    fn mix_design_problems() {
        assert!(MixDesign::default().problems().is_empty());
        let bad = MixDesign { initial_penetration: -3.0, binder_volume_percent: f64::NAN, air_voids_percent: 4.0 };
        let p = bad.problems();
        assert!(p.iter().any(|(f, _)| *f == "initial_penetration"));
        assert!(p.iter().any(|(f, _)| *f == "binder_volume_percent"));
    }
}
