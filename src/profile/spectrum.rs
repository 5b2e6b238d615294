//! Random-phase synthesis of stationary random profiles from a one-sided PSD, by inverse FFT;
//! the road surface spectrum of Eq 3.
//!
//! ## Conventions (stated once, used by the surface and the thickness fields)
//!
//! * **PSD.** One-sided, S(γ) on γ > 0 in m²/(cycle/m) = m³/cycle, γ in cycles/m, so that the
//!   variance is σ² = ∫₀^∞ S(γ) dγ.
//! * **Grid.** N samples at x_n = n·dx (any N ≥ 4; rustfft handles every size, powers of two and
//!   other smooth sizes are fastest), record length L = N·dx, bin spacing Δγ = 1/L, bins
//!   γ_k = k·Δγ for k = 1 … ⌊(N−1)/2⌋. The DC bin (k = 0) is zero, so the profile has zero mean;
//!   the Nyquist bin (k = N/2 for even N) is zero too, so every line is a full complex exponential.
//!   The resolved band is therefore [Δγ, ⌊(N−1)/2⌋·Δγ], i.e. wavelengths from 2·dx·N/(N−2)
//!   (≈ 0.2 m at dx = 0.1 m) up to L.
//! * **Amplitudes.** The standard discrete relation with deterministic amplitudes and random
//!   phases (the paper's method, its ref. \[11\]):
//!
//!   ```text
//!   x_n = Σ_k A_k cos(2π k n / N + φ_k),   A_k = √(2 S(γ_k) Δγ),   φ_k ~ U[0, 2π),
//!   ```
//!
//!   so the sample variance of every realization over its full length is exactly
//!   Σ_k S(γ_k) Δγ (Parseval), and its one-sided periodogram 2·dx·|X_k|²/N equals S(γ_k) at every
//!   bin (X_k = Σ_n x_n e^{−2πikn/N}, the forward DFT).
//! * **FFT normalisation.** rustfft's inverse transform is unnormalised,
//!   x_n = Σ_k X_k e^{+2πikn/N}. We load X_k = A_k e^{iφ_k} for k = 1 … ⌊(N−1)/2⌋ only (the other
//!   bins zero) and take the real part, which is exactly the cosine sum above.
//! * **Random numbers.** One phase per bin, φ_k = 2π·u_k with u_k = [`uniform01`], drawn in order
//!   k = 1, 2, … from the caller's stream (e.g. `stream_rng(seed, "surface", key)`), whatever the
//!   amplitude, so a stream fully determines the profile.
//!
//! The profile is periodic with period L; a section cut from it sees wavelengths up to L.
//!
//! ## Eq 3 (surface)
//!
//! S_z(γ) = c·γ^−w with w = 2.5, c in m^0.5·cycle^1.5 (the paper's table gives c/1e-8:
//! motorway 3–50, principal 3–800, minor 50–3000). The paper uses 0.1 m spacing and wavelengths to
//! "several hundred metres"; [`DEFAULT_SURFACE_POINTS`] = 4096 at 0.1 m is 409.6 m. In practice the
//! profile is scaled to a target IRI (see [`surface_with_section_iri`], [`surface_profile_with_iri`] and
//! [`super::iri::scale_to_iri_window`]), and c only fixes the shape. The mean IRI of Eq 3 profiles
//! is ≈ 7.4e3·√c mm/m (docs/model.md §2; measured in the tests).

use std::sync::Arc;

use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};

use crate::rng::{uniform01, StreamRng};
use crate::{Error, Result};

use super::{iri, Profile};

/// Eq 3 exponent w.
pub const SURFACE_EXPONENT_W: f64 = 2.5;
/// Default number of surface points: 4096 × 0.1 m = 409.6 m.
pub const DEFAULT_SURFACE_POINTS: usize = 4096;

/// The road surface spectrum of Eq 3, S(γ) = c·γ^−w.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceSpectrum {
    /// Roughness coefficient c (m^0.5·cycle^1.5 for w = 2.5).
    pub c: f64,
    /// Exponent w (2.5 in the paper).
    pub w: f64,
}

impl SurfaceSpectrum {
    /// Eq 3 with w = 2.5 and the given c (finite, > 0).
    pub fn new(c: f64) -> Result<Self> {
        if !(c.is_finite() && c > 0.0) {
            return Err(Error::input(
                "surface spectrum",
                "c",
                format!("roughness coefficient must be finite and > 0, got {c}"),
                Some("the paper's c values are 3e-8 … 3e-5 m^0.5·cycle^1.5"),
            ));
        }
        Ok(SurfaceSpectrum { c, w: SURFACE_EXPONENT_W })
    }

    /// Eq 3. One-sided PSD S(γ) = c·γ^−w (m³/cycle) at wavenumber γ > 0 (cycles/m).
    pub fn psd(&self, gamma: f64) -> f64 {
        self.c * gamma.powf(-self.w)
    }

    /// ∫ S dγ over [g0, g1] in closed form (m²), for w ≠ 1.
    pub fn band_variance(&self, g0: f64, g1: f64) -> f64 {
        let p = 1.0 - self.w;
        self.c * (g1.powf(p) - g0.powf(p)) / p
    }
}

/// A synthesis plan: grid, amplitudes A_k of one PSD and the inverse-FFT plan. Plain data,
/// `Send + Sync`; build it once, share it across workers, draw realizations with [`Self::generate`].
#[derive(Clone)]
pub struct SpectralSynthesizer {
    n: usize,
    dx_m: f64,
    /// A_k for k = 0 … ⌊(N−1)/2⌋ (A_0 = 0).
    amplitude: Vec<f64>,
    fft: Arc<dyn Fft<f64>>,
}

impl std::fmt::Debug for SpectralSynthesizer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SpectralSynthesizer").field("n", &self.n).field("dx_m", &self.dx_m).finish()
    }
}

impl SpectralSynthesizer {
    /// Plans the synthesis of `n` points at spacing `dx_m` from the one-sided PSD `psd(γ)`.
    /// Errors if n < 4, dx is not finite and positive, or the PSD is negative or non-finite at a bin.
    pub fn new(n: usize, dx_m: f64, psd: impl Fn(f64) -> f64) -> Result<Self> {
        if n < 4 {
            return Err(Error::input(
                "spectral synthesis",
                "points",
                format!("need at least 4 points, got {n}"),
                Some("use several hundred metres of profile, e.g. 4096 points at 0.1 m"),
            ));
        }
        if !(dx_m.is_finite() && dx_m > 0.0) {
            return Err(Error::input(
                "spectral synthesis",
                "dx_m",
                format!("sample spacing must be finite and > 0, got {dx_m}"),
                None,
            ));
        }
        let dg = 1.0 / (n as f64 * dx_m);
        let kmax = (n - 1) / 2;
        let mut amplitude = vec![0.0; kmax + 1];
        for (k, a) in amplitude.iter_mut().enumerate().skip(1) {
            let g = k as f64 * dg;
            let s = psd(g);
            if !(s.is_finite() && s >= 0.0) {
                return Err(Error::numerical(
                    "spectral synthesis",
                    format!("PSD at γ = {g} cycles/m is {s}; it must be finite and ≥ 0"),
                ));
            }
            *a = (2.0 * s * dg).sqrt();
        }
        let fft = FftPlanner::<f64>::new().plan_fft_inverse(n);
        Ok(SpectralSynthesizer { n, dx_m, amplitude, fft })
    }

    /// Number of points N.
    pub fn n(&self) -> usize {
        self.n
    }
    /// Sample spacing dx (m).
    pub fn dx_m(&self) -> f64 {
        self.dx_m
    }
    /// Bin spacing Δγ = 1/(N·dx) (cycles/m).
    pub fn delta_gamma(&self) -> f64 {
        1.0 / (self.n as f64 * self.dx_m)
    }
    /// Highest non-zero bin index ⌊(N−1)/2⌋.
    pub fn max_bin(&self) -> usize {
        self.amplitude.len() - 1
    }
    /// Amplitudes A_k, index k = 0 … [`Self::max_bin`] (A_0 = 0).
    pub fn amplitudes(&self) -> &[f64] {
        &self.amplitude
    }
    /// The variance every realization has over its full length, Σ_k S(γ_k)·Δγ = Σ_k A_k²/2 (m²).
    pub fn variance(&self) -> f64 {
        self.amplitude.iter().map(|a| 0.5 * a * a).sum()
    }

    /// Draws the phases φ_k = 2π·u_k (k = 1, 2, …) from `rng` and returns the N samples.
    pub fn generate(&self, rng: &mut StreamRng) -> Vec<f64> {
        let n = self.n;
        let mut buf = vec![Complex::new(0.0, 0.0); n];
        for (k, &a) in self.amplitude.iter().enumerate().skip(1) {
            let phi = std::f64::consts::TAU * uniform01(rng);
            let (s, c) = phi.sin_cos();
            buf[k] = Complex::new(a * c, a * s);
        }
        let mut scratch = vec![Complex::new(0.0, 0.0); self.fft.get_inplace_scratch_len()];
        self.fft.process_with_scratch(&mut buf, &mut scratch);
        buf.into_iter().map(|z| z.re).collect()
    }
}

/// Eq 3. A random surface profile of `n` points at spacing `dx_m` with PSD c·γ^−2.5, phases from
/// `rng` (see the module conventions).
pub fn surface_profile(c: f64, n: usize, dx_m: f64, rng: &mut StreamRng) -> Result<Profile> {
    let spec = SurfaceSpectrum::new(c)?;
    let plan = SpectralSynthesizer::new(n, dx_m, |g| spec.psd(g))?;
    Ok(Profile { dx_m, elevation_m: plan.generate(rng) })
}

/// Eq 3 profile of `n` points at `dx_m`, scaled so that the IRI of the whole profile is exactly
/// `target_iri_mm_per_m` (the spectrum's c only fixes the shape; the phases come from `rng`).
/// To scale by the IRI of an evaluated section instead of the whole profile, use
/// [`surface_profile`] with any c and then [`super::iri::scale_to_iri_window`].
pub fn surface_profile_with_iri(target_iri_mm_per_m: f64, n: usize, dx_m: f64, rng: &mut StreamRng) -> Result<Profile> {
    // c from the expected-IRI relation, so the unscaled profile is already of the right size.
    let c = (target_iri_mm_per_m.max(1e-3) / 7.4e3).powi(2);
    let mut p = surface_profile(c, n, dx_m, rng)?;
    iri::scale_to_iri(&mut p, target_iri_mm_per_m)?;
    Ok(p)
}

/// Eq 3 profile for a section with a lead-in: covers 0 … `lead_in_m + section_m` (both ends
/// included, spacing `dx_m`), cut from the start of a synthesis of
/// max([`DEFAULT_SURFACE_POINTS`], next power of two) points so that wavelengths of several
/// hundred metres are present, and scaled so that the IRI of the section window
/// [`lead_in_m`, `lead_in_m + section_m`] (evaluated as a profile of its own, see
/// [`super::iri::iri_window`]) is exactly `target_iri_mm_per_m`. `lead_in_m` may be 0.
pub fn surface_with_section_iri(
    target_iri_mm_per_m: f64,
    lead_in_m: f64,
    section_m: f64,
    dx_m: f64,
    rng: &mut StreamRng,
) -> Result<Profile> {
    if !(lead_in_m.is_finite() && lead_in_m >= 0.0 && section_m.is_finite() && section_m > 0.0) {
        return Err(Error::input(
            "surface profile",
            "lead_in_m/section_m",
            format!("need lead-in ≥ 0 and section > 0, got {lead_in_m} m and {section_m} m"),
            None,
        ));
    }
    if !(dx_m.is_finite() && dx_m > 0.0) {
        return Err(Error::input("surface profile", "dx_m", format!("must be finite and > 0, got {dx_m}"), None));
    }
    let points = ((lead_in_m + section_m) / dx_m).round();
    if points > 1e8 {
        return Err(Error::input(
            "surface profile",
            "section_m",
            format!("{points} points is too many"),
            Some("use a shorter profile or a coarser spacing"),
        ));
    }
    let points = points as usize + 1;
    let n_gen = points.next_power_of_two().max(DEFAULT_SURFACE_POINTS);
    let c = (target_iri_mm_per_m.max(1e-3) / 7.4e3).powi(2);
    let mut full = surface_profile(c, n_gen, dx_m, rng)?;
    full.elevation_m.truncate(points);
    iri::scale_to_iri_window(&mut full, target_iri_mm_per_m, lead_in_m, section_m)?;
    Ok(full)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::stream_rng;

    /// Naive forward DFT bin X_k = Σ x_n e^{−2πikn/N} (slow, obviously correct).
    fn dft_bin(x: &[f64], k: usize) -> Complex<f64> {
        let n = x.len() as f64;
        x.iter().enumerate().fold(Complex::new(0.0, 0.0), |acc, (i, &v)| {
            let ang = -std::f64::consts::TAU * (k as f64) * (i as f64) / n;
            acc + Complex::new(v * ang.cos(), v * ang.sin())
        })
    }

    #[test]
    fn fft_synthesis_equals_direct_cosine_sum() {
        // Same phases, evaluated as Σ A_k cos(2πkn/N + φ_k) by brute force.
        for n in [64usize, 100, 4096] {
            let spec = SurfaceSpectrum::new(1e-7).unwrap();
            let plan = SpectralSynthesizer::new(n, 0.1, |g| spec.psd(g)).unwrap();
            let x = plan.generate(&mut stream_rng(9, "surface", &["t"]));
            let mut rng = stream_rng(9, "surface", &["t"]);
            let phi: Vec<f64> = (1..=plan.max_bin()).map(|_| std::f64::consts::TAU * uniform01(&mut rng)).collect();
            let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for i in [0, 1, 2, n / 3, n - 1] {
                let direct: f64 = (1..=plan.max_bin())
                    .map(|k| {
                        plan.amplitudes()[k] * (std::f64::consts::TAU * (k * i) as f64 / n as f64 + phi[k - 1]).cos()
                    })
                    .sum();
                assert!((x[i] - direct).abs() < 1e-12 * scale, "n {n} i {i}");
            }
        }
    }

    #[test]
    fn eq3_periodogram_equals_psd_at_every_checked_bin() {
        let n = 1024;
        let dx = 0.1;
        let spec = SurfaceSpectrum::new(2e-7).unwrap();
        let plan = SpectralSynthesizer::new(n, dx, |g| spec.psd(g)).unwrap();
        let x = plan.generate(&mut stream_rng(1, "surface", &["p"]));
        let dg = plan.delta_gamma();
        for k in [1usize, 2, 7, 100, 511] {
            let xk = dft_bin(&x, k);
            let p = 2.0 * dx * xk.norm_sqr() / n as f64;
            let s = spec.psd(k as f64 * dg);
            assert!((p / s - 1.0).abs() < 1e-9, "k {k}: {p} vs {s}");
        }
        // DC and Nyquist are empty
        assert!(dft_bin(&x, 0).norm() < 1e-12 && dft_bin(&x, 512).norm() < 1e-12);
    }

    #[test]
    fn eq3_variance_equals_integral_of_psd_over_resolved_band() {
        let n = 4096;
        let dx = 0.1;
        let spec = SurfaceSpectrum::new(1e-7).unwrap();
        let plan = SpectralSynthesizer::new(n, dx, |g| spec.psd(g)).unwrap();
        let x = plan.generate(&mut stream_rng(3, "surface", &["v"]));
        let mean = x.iter().sum::<f64>() / n as f64;
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 1e-15);
        // Parseval: exactly Σ S(γ_k) Δγ.
        assert!((var / plan.variance() - 1.0).abs() < 1e-10);
        // Band-limited variance vs the closed-form integral: keep bins k in [kl, kh] of a
        // forward FFT of x; their power must equal ∫ S dγ over [(kl−½)Δγ, (kh+½)Δγ]
        // (midpoint rule; S varies slowly across one bin here, error ~1e-6).
        let dg = plan.delta_gamma();
        let (kl, kh) = (410usize, 2047usize); // 1 … 5 cycles/m (1 m … 0.2 m)
        let mut buf: Vec<Complex<f64>> = x.iter().map(|&v| Complex::new(v, 0.0)).collect();
        FftPlanner::<f64>::new().plan_fft_forward(n).process(&mut buf);
        let band: f64 = (kl..=kh).map(|k| 2.0 * buf[k].norm_sqr() / (n as f64 * n as f64)).sum();
        let exact = spec.band_variance((kl as f64 - 0.5) * dg, (kh as f64 + 0.5) * dg);
        assert!((band / exact - 1.0).abs() < 1e-4, "{band} vs {exact}");
    }

    #[test]
    fn welch_psd_averaged_over_seeds_matches_eq3_within_sampling_error() {
        // A statistical check independent of the synthesis internals: Hann-windowed periodograms
        // of 512-point segments (non-periodic pieces, so each has chi-square scatter), averaged
        // over 8 segments × 24 seeds, compared with S(γ) in octave bands.
        let (n, dx, seg) = (4096usize, 0.1, 512usize);
        let spec = SurfaceSpectrum::new(1e-7).unwrap();
        let plan = SpectralSynthesizer::new(n, dx, |g| spec.psd(g)).unwrap();
        let fft = FftPlanner::<f64>::new().plan_fft_forward(seg);
        let w: Vec<f64> = (0..seg).map(|i| 0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / seg as f64).cos()).collect();
        let u = w.iter().map(|v| v * v).sum::<f64>() / seg as f64;
        let mut acc = vec![0.0; seg / 2];
        let mut count = 0usize;
        for s in 0..24u64 {
            let x = plan.generate(&mut stream_rng(s, "surface", &["welch"]));
            for c in x.chunks_exact(seg) {
                let mut b: Vec<Complex<f64>> = c.iter().zip(&w).map(|(v, wi)| Complex::new(v * wi, 0.0)).collect();
                fft.process(&mut b);
                for k in 1..seg / 2 {
                    acc[k] += 2.0 * dx * b[k].norm_sqr() / (seg as f64 * u);
                }
                count += 1;
            }
        }
        let dg = 1.0 / (seg as f64 * dx);
        let mut k0 = 8usize;
        while 2 * k0 <= seg / 2 {
            let bins = k0..2 * k0;
            let nb = bins.len() as f64;
            let ratio: f64 = bins.map(|k| acc[k] / count as f64 / spec.psd(k as f64 * dg)).sum::<f64>() / nb;
            // Hann bins are ~correlated in pairs: σ of the mean ≈ sqrt(2/(count·nb)).
            let sigma = (2.0 / (count as f64 * nb)).sqrt();
            assert!((ratio - 1.0).abs() < 4.0 * sigma + 0.03, "bins {k0}..{}: ratio {ratio}", 2 * k0);
            k0 *= 2;
        }
    }

    #[test]
    fn surface_known_answer_first_values() {
        // Pins the stream → profile mapping (seed 42, stream "surface", key ["0"], c = 1e-7,
        // 4096 × 0.1 m). A dependency bump that changes draws or FFT ordering fails here; the
        // tolerance allows FFT SIMD paths to differ in the last bits.
        let p = surface_profile(1e-7, 4096, 0.1, &mut stream_rng(42, "surface", &["0"])).unwrap();
        let expect = [0.025144738969245326, 0.025470045542601884, 0.0252181765386223, 0.025210718057959935];
        let scale = p.elevation_m.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (i, e) in expect.iter().enumerate() {
            assert!((p.elevation_m[i] - e).abs() <= 1e-12 * scale, "[{i}] {:.17e}", p.elevation_m[i]);
        }
    }

    #[test]
    fn eq3_mean_iri_is_about_7400_sqrt_c() {
        // docs/model.md §2: expected IRI ≈ 7.4e3·√c mm/m (IRI 2 ↔ c ≈ 7.3e-8). A property of the
        // spectrum, so checked loosely (±5 %) on the mean over 48 seeds of 409.6 m (measured:
        // 7411 ± 10, per-seed spread ≈ 1 %).
        let c = 7.3e-8;
        let spec = SurfaceSpectrum::new(c).unwrap();
        let plan = SpectralSynthesizer::new(4096, 0.1, |g| spec.psd(g)).unwrap();
        let vals: Vec<f64> = (0..48u64)
            .map(|s| {
                let p = Profile { dx_m: 0.1, elevation_m: plan.generate(&mut stream_rng(s, "surface", &["iri"])) };
                iri::iri(&p).unwrap() / c.sqrt()
            })
            .collect();
        let mean = vals.iter().sum::<f64>() / vals.len() as f64;
        let sd = (vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (vals.len() - 1) as f64).sqrt();
        eprintln!("IRI/√c = {mean:.1} ± {:.1} (sd {sd:.1}, 48 seeds × 409.6 m)", sd / (vals.len() as f64).sqrt());
        assert!((mean / 7.4e3 - 1.0).abs() < 0.05, "IRI/√c = {mean}");
    }

    #[test]
    fn section_profile_has_exact_section_iri_and_length() {
        let mut rng = stream_rng(4, "surface", &["sec"]);
        let p = surface_with_section_iri(3.0, 50.0, 100.0, 0.1, &mut rng).unwrap();
        assert_eq!(p.len(), 1501);
        assert!((iri::iri_window(&p, 50.0, 100.0).unwrap() - 3.0).abs() < 1e-9);
        // the lead-in is rough too (not exactly 3: a different stretch of road)
        let lead = iri::iri_window(&p, 0.0, 50.0).unwrap();
        assert!(lead > 1.0 && lead < 9.0, "{lead}");
        // the same stream gives the first 1501 points of the full synthesis, scaled
        let full =
            surface_profile((3.0f64 / 7.4e3).powi(2), 4096, 0.1, &mut stream_rng(4, "surface", &["sec"])).unwrap();
        let f = p.elevation_m[700] / full.elevation_m[700];
        assert!((p.elevation_m[3] / full.elevation_m[3] - f).abs() < 1e-12 * f.abs());
        assert!(surface_with_section_iri(3.0, -1.0, 100.0, 0.1, &mut rng).is_err());
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert!(SurfaceSpectrum::new(0.0).is_err());
        assert!(SurfaceSpectrum::new(f64::NAN).is_err());
        assert!(SpectralSynthesizer::new(3, 0.1, |_| 1.0).is_err());
        assert!(SpectralSynthesizer::new(64, -0.1, |_| 1.0).is_err());
        assert!(SpectralSynthesizer::new(64, 0.1, |_| -1.0).is_err());
    }
}
