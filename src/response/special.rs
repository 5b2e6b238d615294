//! Special functions and quadrature rules used by the layered-elastic solver.
//!
//! * 8-point Gauss–Legendre rule on [−1, 1] (Abramowitz & Stegun Table 25.4).
//! * Bessel functions J0, J1 of the first kind: `libm::j0`, `libm::j1` (FreeBSD msun ports);
//!   their accuracy near zeros and for large arguments is checked in the tests below.
//! * Complete elliptic integrals K(k), E(k) by the arithmetic–geometric mean, and
//!   B(k) = (E − k′²K)/k² = ∫₀^{π/2} cos²θ/√(1 − k² sin²θ) dθ by its hypergeometric series
//!   B = (π/4)·₂F₁(½, ½; 2; k²) where E − k′²K would cancel (small k).
//! * The four Lipschitz–Hankel integrals of a uniform circular load of radius a at the surface
//!   (Watson §13.42; Timoshenko & Goodier §138), used to add back the half-space surface
//!   solution in closed form:
//!   - ∫₀^∞ J1(ma) J0(mr) dm = 1/a (r < a), 1/(2a) (r = a), 0 (r > a);
//!   - ∫₀^∞ J1(ma) J1(mr) dm/(mr) = 1/(2a) (r ≤ a), a/(2r²) (r ≥ a);
//!   - ∫₀^∞ J1(ma) J1(mr) dm/m = r/(2a) (r ≤ a), a/(2r) (r ≥ a);
//!   - ∫₀^∞ J1(ma) J0(mr) dm/m = (2/π) E(r/a) (r ≤ a), (2/π)(r/a)[E(a/r) − (1 − a²/r²) K(a/r)] (r > a).

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// Abscissae of the 8-point Gauss–Legendre rule on [−1, 1], ascending.
pub const GL8_X: [f64; 8] = [
    -0.960_289_856_497_536_2,
    -0.796_666_477_413_626_7,
    -0.525_532_409_916_329,
    -0.183_434_642_495_649_8,
    0.183_434_642_495_649_8,
    0.525_532_409_916_329,
    0.796_666_477_413_626_7,
    0.960_289_856_497_536_2,
];

/// Weights of the 8-point Gauss–Legendre rule on [−1, 1], matching [`GL8_X`].
pub const GL8_W: [f64; 8] = [
    0.101_228_536_290_376_3,
    0.222_381_034_453_374_5,
    0.313_706_645_877_887_3,
    0.362_683_783_378_362,
    0.362_683_783_378_362,
    0.313_706_645_877_887_3,
    0.222_381_034_453_374_5,
    0.101_228_536_290_376_3,
];

/// J0(x), Bessel function of the first kind of order 0 (libm).
#[inline]
pub fn j0(x: f64) -> f64 {
    libm::j0(x)
}

/// J1(x), Bessel function of the first kind of order 1 (libm).
#[inline]
pub fn j1(x: f64) -> f64 {
    libm::j1(x)
}

/// Switch from libm to the Hankel asymptotic expansion in [`j0_j1`].
const ASYMPTOTIC_FROM: f64 = 25.0;

// Hankel's expansion (DLMF 10.17.1–10.17.3): J_ν(x) = √(2/(πx)) [P cos ω − Q sin ω],
// ω = x − νπ/2 − π/4, P = Σ_j (−1)^j a_{2j}(ν) x^{−2j}, Q = Σ_j (−1)^j a_{2j+1}(ν) x^{−2j−1},
// a_k(ν) = (4ν² − 1²)(4ν² − 3²)…(4ν² − (2k−1)²)/(k! 8^k). Exact rationals rounded to f64.
// For x ≥ 25 the first omitted term (k = 20) is below 1e-17.
const P0: [f64; 10] = [
    1.0,
    -0.0703125,
    0.112152099609375,
    -0.5725014209747314,
    6.074042001273483,
    -110.01714026924674,
    3038.090510922384,
    -118838.42625678325,
    6252951.493434797,
    -425939216.5047669,
];
const Q0: [f64; 10] = [
    -0.125,
    0.0732421875,
    -0.22710800170898438,
    1.7277275025844574,
    -24.380529699556064,
    551.3358961220206,
    -18257.755474293175,
    832859.3040162893,
    -50069589.531988926,
    3836255180.2304335,
];
const P1: [f64; 10] = [
    1.0,
    0.1171875,
    -0.144195556640625,
    0.6765925884246826,
    -6.883914268109947,
    121.59789187653587,
    -3302.2722944808525,
    127641.2726461746,
    -6656367.718817688,
    450278600.3050393,
];
const Q1: [f64; 10] = [
    0.375,
    -0.1025390625,
    0.2775764465332031,
    -1.993531733751297,
    27.248827311268542,
    -603.8440767050702,
    19718.37591223663,
    -890297.8767070678,
    53104110.10968523,
    -4043620325.107754,
];

#[inline(always)]
fn horner<const N: usize>(c: &[f64; 10], y: f64) -> f64 {
    let mut acc = 0.0;
    for &ci in c[..N].iter().rev() {
        acc = acc * y + ci;
    }
    acc
}

/// (J0(x), J1(x), J1(x)/x) for x ≥ 0 together: libm below x = 25; above, Hankel's asymptotic
/// expansion with one shared `sincos` (libm's j0 and j1 each reduce the argument and evaluate
/// both sin and cos, which dominated the solver's cost). The number of terms drops with x so
/// that the first omitted term stays below 1e-17 (x ≥ 25: 10 + 10, ≥ 50: 7 + 6, ≥ 100: 5 + 5,
/// ≥ 200: 4 + 4). Agrees with libm and with 30-digit references to ~1e-16 absolute (tests).
#[inline]
pub fn j0_j1_j1x(x: f64) -> (f64, f64, f64) {
    if x < ASYMPTOTIC_FROM {
        let j1 = libm::j1(x);
        return (libm::j0(x), j1, if x < 1e-8 { 0.5 - x * x / 16.0 } else { j1 / x });
    }
    let (s, c) = libm::sincos(x);
    let inv = 1.0 / x;
    let y = inv * inv;
    let amp = (std::f64::consts::FRAC_2_PI * inv).sqrt() * std::f64::consts::FRAC_1_SQRT_2;
    let (p0, q0, p1, q1) = if x >= 200.0 {
        (horner::<4>(&P0, y), horner::<4>(&Q0, y), horner::<4>(&P1, y), horner::<4>(&Q1, y))
    } else if x >= 100.0 {
        (horner::<5>(&P0, y), horner::<5>(&Q0, y), horner::<5>(&P1, y), horner::<5>(&Q1, y))
    } else if x >= 50.0 {
        (horner::<7>(&P0, y), horner::<6>(&Q0, y), horner::<7>(&P1, y), horner::<6>(&Q1, y))
    } else {
        (horner::<10>(&P0, y), horner::<10>(&Q0, y), horner::<10>(&P1, y), horner::<10>(&Q1, y))
    };
    // cos(x − π/4) = (c + s)/√2, sin(x − π/4) = (s − c)/√2;
    // cos(x − 3π/4) = (s − c)/√2, sin(x − 3π/4) = −(s + c)/√2.
    let j0 = amp * (p0 * (c + s) - inv * q0 * (s - c));
    let j1 = amp * (p1 * (s - c) + inv * q1 * (s + c));
    (j0, j1, j1 * inv)
}

/// (J0(x), J1(x)); see [`j0_j1_j1x`].
#[inline]
pub fn j0_j1(x: f64) -> (f64, f64) {
    let (a, b, _) = j0_j1_j1x(x);
    (a, b)
}

/// J1(x)/x, with its limit ½ at x = 0.
#[inline]
pub fn j1_over_x(x: f64) -> f64 {
    if x.abs() < 1e-8 {
        0.5 - x * x / 16.0
    } else {
        libm::j1(x) / x
    }
}

/// Complete elliptic integrals (K(k), E(k)) of modulus k, 0 ≤ k < 1, by the AGM.
pub fn elliptic_ke(k: f64) -> (f64, f64) {
    debug_assert!((0.0..1.0).contains(&k));
    let mut a = 1.0;
    let mut b = (1.0 - k * k).sqrt();
    let mut c = k;
    let mut sum = 0.5 * c * c;
    let mut pow2 = 0.5;
    for _ in 0..40 {
        if c.abs() < 1e-17 * a {
            break;
        }
        let an = 0.5 * (a + b);
        let bn = (a * b).sqrt();
        c = 0.5 * (a - b);
        a = an;
        b = bn;
        pow2 *= 2.0;
        sum += pow2 * c * c;
    }
    let kk = FRAC_PI_2 / a;
    (kk, kk * (1.0 - sum))
}

/// B(k) = (E(k) − (1 − k²) K(k))/k², stable for all 0 ≤ k < 1 (B(0) = π/4, B(1) = 1).
pub fn elliptic_b(k: f64) -> f64 {
    let k2 = k * k;
    if k2 <= 0.36 {
        // (π/4) Σ [(½)_n]² / (n! (n+1)!) k^{2n}; term ratio → k², 0.36^70 < 1e-31.
        let mut term = 1.0;
        let mut sum = 1.0;
        for n in 0..200 {
            let nf = n as f64;
            term *= (nf + 0.5) * (nf + 0.5) / ((nf + 1.0) * (nf + 2.0)) * k2;
            sum += term;
            if term < 1e-18 * sum {
                break;
            }
        }
        FRAC_PI_4 * sum
    } else {
        let (kk, ee) = elliptic_ke(k);
        (ee - (1.0 - k2) * kk) / k2
    }
}

/// The surface Lipschitz–Hankel integrals of a circular load of radius `a` at distance `r`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceIntegrals {
    /// ∫ J1(ma) J0(mr) dm (1/m).
    pub i10: f64,
    /// ∫ J1(ma) J1(mr) dm/(mr) (1/m).
    pub i11_over_r: f64,
    /// ∫ J1(ma) J1(mr) dm/m (dimensionless).
    pub i11: f64,
    /// ∫ J1(ma) J0(mr) dm/m (dimensionless).
    pub i10_over_m: f64,
}

/// The closed forms listed in the module documentation. At r = a the step integral takes the
/// mean of its two one-sided limits (the value the Hankel inversion converges to).
pub fn surface_integrals(a: f64, r: f64) -> SurfaceIntegrals {
    if r < a {
        let k = r / a;
        let (_, ee) = elliptic_ke(k);
        SurfaceIntegrals { i10: 1.0 / a, i11_over_r: 0.5 / a, i11: 0.5 * k, i10_over_m: 2.0 / PI * ee }
    } else if r == a {
        SurfaceIntegrals { i10: 0.5 / a, i11_over_r: 0.5 / a, i11: 0.5, i10_over_m: 2.0 / PI }
    } else {
        let k = a / r;
        SurfaceIntegrals {
            i10: 0.0,
            i11_over_r: 0.5 * a / (r * r),
            i11: 0.5 * k,
            i10_over_m: 2.0 / PI / k * (k * k * elliptic_b(k)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_8_integrates_degree_15_exactly() {
        let s: f64 = GL8_W.iter().sum();
        assert!((s - 2.0).abs() < 1e-15);
        for p in 0..16 {
            let q: f64 = GL8_X.iter().zip(GL8_W).map(|(x, w)| w * x.powi(p)).sum();
            let exact = if p % 2 == 1 { 0.0 } else { 2.0 / (p as f64 + 1.0) };
            assert!((q - exact).abs() < 2e-15, "x^{p}: {q} vs {exact}");
        }
    }

    /// Reference values of J0, J1 (Abramowitz & Stegun Table 9.1 and, for all rows, mpmath at
    /// 30 digits at the exact f64 argument; zeros from DLMF Table 10.21.1).
    #[test]
    fn libm_bessel_matches_reference_near_zeros_and_large_arguments() {
        // (x, J0(x), J1(x))
        let table: [(f64, f64, f64); 6] = [
            (1.0, 0.765_197_686_557_966_6, 0.440_050_585_744_933_5),
            (5.0, -0.177_596_771_314_338_3, -0.327_579_137_591_465_2),
            (10.0, -0.245_935_764_451_348_3, 0.043_472_746_168_861_44),
            (100.0, 0.019_985_850_304_223_12, -0.077_145_352_014_112_16),
            (1000.0, 0.024_786_686_152_420_17, 0.004_728_311_907_089_523),
            (12345.6, -0.000_529_050_080_739_178_2, -0.007_161_490_385_020_108),
        ];
        for (x, r0, r1) in table {
            assert!((j0(x) - r0).abs() < 2e-15, "J0({x}) = {} vs {r0}", j0(x));
            assert!((j1(x) - r1).abs() < 2e-15, "J1({x}) = {} vs {r1}", j1(x));
        }
        // Zeros of J0 and J1 (DLMF Table 10.21.1): absolute error near a zero.
        for z in [2.404_825_557_695_773, 5.520_078_110_286_311, 30.634_606_468_431_975] {
            assert!(j0(z).abs() < 1e-15, "J0 at zero {z}: {}", j0(z));
        }
        for z in [3.831_705_970_207_512, 7.015_586_669_815_619, 29.046_828_534_916_855] {
            assert!(j1(z).abs() < 1e-15, "J1 at zero {z}: {}", j1(z));
        }
        for (x, r0, r1) in table {
            let (a, b) = j0_j1(x);
            assert!((a - r0).abs() < 2e-15 && (b - r1).abs() < 2e-15, "j0_j1({x}) = ({a}, {b})");
        }
        // 30-digit references just above the switch to the asymptotic expansion.
        for (x, r0, r1) in [
            (25.0, 0.096_266_783_275_958_12, -0.125_350_249_580_289_9),
            (25.7, 0.153_477_015_157_197, -0.031_825_885_750_454_32),
            (31.7, 0.123_997_877_576_981_1, -0.066_643_835_466_589_81),
        ] {
            let (a, b) = j0_j1(x);
            assert!((a - r0).abs() < 1e-15 && (b - r1).abs() < 1e-15, "j0_j1({x}) = ({a}, {b}) vs ({r0}, {r1})");
        }
        // Dense sweep against libm (itself ~1e-16): both ways agree to ≤ 1e-15 absolute.
        let mut x = 0.0;
        while x < 3000.0 {
            let (a, b, c) = j0_j1_j1x(x);
            assert!((a - j0(x)).abs() < 1e-15 && (b - j1(x)).abs() < 1e-15, "x = {x}");
            assert!((c - j1_over_x(x)).abs() < 1e-15, "x = {x}");
            x += 0.0137;
        }
        assert!((j1_over_x(0.0) - 0.5).abs() < 1e-16);
        assert!((j1_over_x(1e-9) - j1(1e-9) / 1e-9).abs() < 1e-15);
    }

    #[test]
    fn elliptic_integrals_match_reference_values() {
        // K(1/√2) = Γ(1/4)²/(4√π), E(1/√2) (DLMF 19.20.2 and A&S Table 17.1).
        let (k, e) = elliptic_ke(std::f64::consts::FRAC_1_SQRT_2);
        assert!((k - 1.854_074_677_301_372).abs() < 1e-14);
        assert!((e - 1.350_643_881_047_675_5).abs() < 1e-14);
        let (k0, e0) = elliptic_ke(0.0);
        assert!((k0 - FRAC_PI_2).abs() < 1e-15 && (e0 - FRAC_PI_2).abs() < 1e-15);
        // B is continuous across the series / AGM switch and has B(0) = π/4.
        assert!((elliptic_b(0.0) - FRAC_PI_4).abs() < 1e-16);
        let (lo, hi) = (elliptic_b(0.6 - 1e-12), elliptic_b(0.6 + 1e-12));
        assert!((lo - hi).abs() < 1e-11, "{lo} {hi}");
        let k = 0.6f64;
        let (kk, ee) = elliptic_ke(k);
        assert!((elliptic_b(k) - (ee - (1.0 - k * k) * kk) / (k * k)).abs() < 1e-14);
    }

    /// Brute-force check of the closed-form surface integrals: the same integrals with a
    /// convergence factor e^{−mε} evaluated by fine Gauss–Legendre panels (slow reference),
    /// extrapolated to ε → 0 quadratically (Richardson) from ε, 2ε, 4ε.
    #[test]
    fn surface_integrals_match_brute_force_quadrature() {
        let a = 0.135;
        for r in [0.0, 0.05, 0.3, 0.5, 1.0] {
            let cf = surface_integrals(a, r);
            let brute = |eps: f64| {
                let (mut s10m, mut s11m) = (0.0, 0.0);
                let width = 0.5;
                let mmax = 40.0 / eps;
                let mut m0 = 0.0;
                while m0 < mmax {
                    for (x, w) in GL8_X.iter().zip(GL8_W) {
                        let m = m0 + 0.5 * width * (x + 1.0);
                        let f = 0.5 * width * w * j1(m * a) * (-m * eps).exp() / m;
                        s10m += f * j0(m * r);
                        s11m += f * j1(m * r);
                    }
                    m0 += width;
                }
                (s10m, s11m)
            };
            let e = 5e-4;
            let (f1, g1) = brute(e);
            let (f2, g2) = brute(2.0 * e);
            let (f4, g4) = brute(4.0 * e);
            let e10m = (8.0 * f1 - 6.0 * f2 + f4) / 3.0;
            let e11m = (8.0 * g1 - 6.0 * g2 + g4) / 3.0;
            assert!((e10m - cf.i10_over_m).abs() < 1e-6, "r={r}: {e10m} vs {}", cf.i10_over_m);
            assert!((e11m - cf.i11).abs() < 1e-6, "r={r}: {e11m} vs {}", cf.i11);
        }
    }
}
