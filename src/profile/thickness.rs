//! Random asphalt-layer thickness fields (Eq 17).
//!
//! The thickness spectrum fitted to ground-penetrating-radar data of the A500T (paper,
//! "Pavement stiffness variations", Fig. 4) is
//!
//! ```text
//!   S_h(γ) = F / (1 + (γ/γ0)^H),   F = 6.3e-2 m³/cycle,  γ0 = 3.13e-3 cycle/m,  H = 2.25
//! ```
//!
//! (the printed γ0 lost its minus sign; docs/model.md §2). One-sided, γ in cycles/m — the same
//! conventions as [`super::spectrum`]. Its total variance in closed form is
//!
//! ```text
//!   σ² = ∫₀^∞ S_h dγ = F·γ0·(π/H)/sin(π/H)  = 2.796e-4 m²  (σ = 16.72 mm)
//! ```
//!
//! i.e. σ/mean = 6.69 % for the A500T's 250 mm. The paper scales the spectrum "such that the
//! ratio of the standard deviation to the mean asphalt thickness was the same for all pavements".
//!
//! ## How the CoV is applied (decision)
//!
//! **Spectral scaling**, not per-realization rescaling. [`ThicknessSpectrum::from_cov`] sets
//! F = (CoV·mean)² / (γ0·(π/H)/sin(π/H)), so the CoV holds *over all wavelengths* of the model
//! spectrum (0 < γ < ∞). Default CoV 6.7 % ([`DEFAULT_COV`]); at 250 mm this gives
//! F = 6.322e-2 m³/cycle, the printed 6.3e-2 within the rounding of 6.7 % (the exact printed F
//! is [`ThicknessSpectrum::paper_for_mean`], F·(mean/0.25 m)²). Every realization is drawn from
//! that one spectrum; no realization is rescaled to its own sample σ.
//!
//! Because the synthesis uses deterministic amplitudes (see [`super::spectrum`]), the sample
//! variance of a full generated field is exactly Σ_k S_h(γ_k)Δγ — the same for every seed — and
//! falls short of σ² only by the band below the first bin, ≈ F·Δγ/2 = F/(2L). With the default
//! length [`DEFAULT_THICKNESS_POINTS`] = 131072 × 0.1 m = 13.1 km (≈ 42 wavelengths 1/γ0 = 320 m)
//! that shortfall is 0.86 % of σ² (0.43 % of σ); the field's CoV is 6.67 % for a requested 6.7 %.
//!
//! Most of this variance sits at wavelengths far beyond a 100 m section (docs/model.md §2). The
//! wavelengths shorter than 100 m carry a spectral σ of 6.0 mm at 250 mm. The σ about a 100 m window's own mean is larger,
//! ≈ 10.1 mm, because the 100–320 m wavelengths still bend the field inside the window (≈ 7.0 mm
//! after removing a linear trend); the window mean itself varies between realizations by
//! ≈ 13.3 mm. (Test `visible_sigma_in_100m_window_matches_expectation`.)

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::rng::StreamRng;
use crate::{Error, Result};

use super::sections::{quantize_levels, subsection_means, Levels};
use super::spectrum::SpectralSynthesizer;

/// Eq 17 level F (m³/cycle) fitted for the A500T (mean asphalt thickness 250 mm).
pub const PAPER_F: f64 = 6.3e-2;
/// Eq 17 corner wavenumber γ0 (cycles/m), wavelength ≈ 320 m.
pub const PAPER_GAMMA0: f64 = 3.13e-3;
/// Eq 17 exponent H.
pub const PAPER_H: f64 = 2.25;
/// Mean asphalt thickness (m) the fitted F belongs to (docs/model.md §2 reading).
pub const PAPER_MEAN_M: f64 = 0.25;
/// Default coefficient of variation σ/mean over all wavelengths (docs/model.md §2).
pub const DEFAULT_COV: f64 = 0.067;
/// Default thickness-field length: 131072 points (13.1 km at 0.1 m), so the missing variance
/// below the first bin is < 1 % of σ² (see the module doc).
pub const DEFAULT_THICKNESS_POINTS: usize = 131_072;

/// The thickness spectrum of Eq 17, S_h(γ) = F/(1 + (γ/γ0)^H).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThicknessSpectrum {
    /// Low-wavenumber level F (m³/cycle).
    pub f: f64,
    /// Corner wavenumber γ0 (cycles/m).
    pub gamma0: f64,
    /// Exponent H (> 1 for a finite variance).
    pub h: f64,
}

fn check_mean(mean_m: f64) -> Result<()> {
    if !(mean_m.is_finite() && mean_m > 0.0) {
        return Err(Error::input(
            "thickness field",
            "mean_m",
            format!("mean asphalt thickness must be finite and > 0, got {mean_m} m"),
            None,
        ));
    }
    Ok(())
}

impl ThicknessSpectrum {
    /// The paper's fitted spectrum with F scaled by (mean/0.25 m)², i.e. σ/mean = 6.69 % for any
    /// mean.
    pub fn paper_for_mean(mean_m: f64) -> Result<Self> {
        check_mean(mean_m)?;
        Ok(ThicknessSpectrum { f: PAPER_F * (mean_m / PAPER_MEAN_M).powi(2), gamma0: PAPER_GAMMA0, h: PAPER_H })
    }

    /// The Eq 17 shape (γ0, H of the paper) with F chosen so that the variance over all
    /// wavelengths is (cov·mean)².
    pub fn from_cov(mean_m: f64, cov: f64) -> Result<Self> {
        check_mean(mean_m)?;
        if !(cov.is_finite() && (0.0..0.5).contains(&cov)) {
            return Err(Error::input(
                "thickness field",
                "cov",
                format!("coefficient of variation must be in [0, 0.5), got {cov}"),
                Some("the paper's A500T value is 0.067"),
            ));
        }
        let unit = ThicknessSpectrum { f: 1.0, gamma0: PAPER_GAMMA0, h: PAPER_H };
        Ok(ThicknessSpectrum { f: (cov * mean_m).powi(2) / unit.variance(), ..unit })
    }

    /// Eq 17. One-sided PSD S_h(γ) = F/(1 + (γ/γ0)^H) (m³/cycle) at γ ≥ 0 (cycles/m).
    pub fn psd(&self, gamma: f64) -> f64 {
        self.f / (1.0 + (gamma / self.gamma0).powf(self.h))
    }

    /// Total variance ∫₀^∞ S_h dγ = F·γ0·(π/H)/sin(π/H) (m²), closed form (H > 1).
    pub fn variance(&self) -> f64 {
        let a = PI / self.h;
        self.f * self.gamma0 * a / a.sin()
    }
}

/// A random asphalt thickness field: thickness (m) at x_i = i·dx.
#[derive(Debug, Clone, PartialEq)]
pub struct ThicknessField {
    /// Sample spacing (m).
    pub dx_m: f64,
    /// The mean the field was generated about (m).
    pub mean_m: f64,
    /// Thickness (m), every value > 0.
    pub thickness_m: Vec<f64>,
}

impl ThicknessField {
    /// The `round(length/dx)` samples of the half-open stretch [start, start + length): sample j
    /// of the result lies at start + j·dx and represents the road up to the next sample. This is
    /// the input [`subsection_means`] expects (100 m at 0.1 m → 1000 samples → 200 sub-sections
    /// of 0.5 m).
    pub fn points(&self, start_m: f64, length_m: f64) -> Result<&[f64]> {
        let n = self.thickness_m.len();
        let bad = !(start_m.is_finite() && start_m >= 0.0 && length_m.is_finite() && length_m > 0.0);
        let i0 = (start_m / self.dx_m).round() as usize;
        let m = (length_m / self.dx_m).round() as usize;
        if bad || m == 0 || i0 + m > n {
            return Err(Error::input(
                "thickness field",
                "start_m/length_m",
                format!(
                    "stretch {start_m} m + {length_m} m is not inside the field of {n} points \
                     ({} m at dx = {} m)",
                    n as f64 * self.dx_m,
                    self.dx_m
                ),
                Some("generate a longer field or choose a stretch inside it"),
            ));
        }
        Ok(&self.thickness_m[i0..i0 + m])
    }

    /// Sub-section means of the stretch [start, start + length) and their quantisation to
    /// `n_levels` levels (see [`super::sections`]).
    pub fn levels(&self, start_m: f64, length_m: f64, subsection_m: f64, n_levels: usize) -> Result<Levels> {
        let pts = self.points(start_m, length_m)?;
        let means = subsection_means(pts, self.dx_m, subsection_m)?;
        quantize_levels(&means, n_levels)
    }
}

/// Eq 17. A random thickness field of `n` points at `dx_m` about `mean_m`, with PSD `spectrum`
/// and phases from `rng` (use a stream separate from the surface's, e.g.
/// `stream_rng(seed, "thickness", key)`, so the two fields are independent).
///
/// Errors if any generated thickness is ≤ 0 (the CoV is too large for a Gaussian field) or if the
/// inputs are invalid.
pub fn thickness_field(
    spectrum: &ThicknessSpectrum,
    mean_m: f64,
    n: usize,
    dx_m: f64,
    rng: &mut StreamRng,
) -> Result<ThicknessField> {
    check_mean(mean_m)?;
    let plan = SpectralSynthesizer::new(n, dx_m, |g| spectrum.psd(g))?;
    thickness_field_from(&plan, mean_m, rng)
}

/// [`thickness_field`] from a synthesizer planned for the thickness spectrum
/// (`SpectralSynthesizer::new(n, dx, |g| spectrum.psd(g))`), so that a study plans it once and
/// every replicate only draws its phases (the same numbers as [`thickness_field`]).
pub fn thickness_field_from(plan: &SpectralSynthesizer, mean_m: f64, rng: &mut StreamRng) -> Result<ThicknessField> {
    check_mean(mean_m)?;
    let dx_m = plan.dx_m();
    let mut t = plan.generate(rng);
    for v in t.iter_mut() {
        *v += mean_m;
    }
    if let Some(i) = t.iter().position(|&v| v.is_nan() || v <= 0.0) {
        return Err(Error::input(
            "thickness field",
            "cov",
            format!(
                "generated thickness {:.4} m ≤ 0 at x = {:.1} m (mean {mean_m} m, σ {:.4} m)",
                t[i],
                i as f64 * dx_m,
                plan.variance().sqrt()
            ),
            Some("lower the coefficient of variation of the thickness"),
        ));
    }
    Ok(ThicknessField { dx_m, mean_m, thickness_m: t })
}

/// What the evaluated section's mean thickness is (`thickness.section_mean`).
///
/// The field is generated over 13 km and the section is a 100 m window of it, so the window's
/// mean wanders about the design thickness (±6.6 mm at 125 mm between replicates). The paper
/// contrasts "uniform" and "random" thickness about the design, generated by inverse FFT over
/// the simulated length, which implies a section whose mean is the design thickness.
///
/// Default `nominal` (issue 12): the paper's cases compare the design thickness ("uniform") with
/// variation about it ("random"); a window thicker or thinner than the design confounds the two.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SectionMean {
    /// The window's own mean, wherever the long wavelengths put it.
    Free,
    /// The window is shifted so that its mean is exactly the nominal thickness (default).
    #[default]
    Nominal,
}

/// What the thickness CoV is the σ/mean of (`thickness.cov_basis`).
///
/// Default `section` (issue 12): the paper assigns each sub-section a random thickness "with the
/// overall variation between sub-sections being representative of measured thickness
/// variations"; and its two thickness results (PLRF of case 2, 58.7 %; the simplified case's
/// 40 mm depression, 20 mm below the mean rut) are met with it and missed without it (RESULTS.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CovBasis {
    /// Eq 17 over all wavelengths: most of the variance lies beyond a 100 m section, and only
    /// σ ≈ 4 % is visible inside it.
    AllWavelengths,
    /// σ/mean of the thickness inside the evaluated section: the window's deviations about its
    /// mean are scaled so that their σ is `cov` × the section mean (the Eq 17 shape is kept)
    /// (default).
    #[default]
    Section,
}

impl SectionMean {
    /// The study-file spelling.
    pub fn as_str(&self) -> &'static str {
        match self {
            SectionMean::Free => "free",
            SectionMean::Nominal => "nominal",
        }
    }
}

impl CovBasis {
    /// The study-file spelling.
    pub fn as_str(&self) -> &'static str {
        match self {
            CovBasis::AllWavelengths => "all-wavelengths",
            CovBasis::Section => "section",
        }
    }
}

/// Applies the section readings to the thickness samples `pts` of the evaluated section (the
/// window of a generated field): with [`CovBasis::Section`] the deviations about the window's
/// mean are scaled to σ = `cov` × mean (mean = the nominal or the window's own, per `mean`);
/// with [`SectionMean::Nominal`] the window is moved so its mean is `nominal_m`. Both defaults
/// leave the samples untouched (bit for bit). Errors if a thickness becomes ≤ 0.
pub fn apply_section_readings(
    pts: &[f64],
    nominal_m: f64,
    cov: f64,
    mean: SectionMean,
    basis: CovBasis,
) -> Result<Vec<f64>> {
    if mean == SectionMean::Free && basis == CovBasis::AllWavelengths {
        return Ok(pts.to_vec());
    }
    let n = pts.len().max(1) as f64;
    let m = pts.iter().sum::<f64>() / n;
    let target_mean = match mean {
        SectionMean::Nominal => nominal_m,
        SectionMean::Free => m,
    };
    let scale = match basis {
        CovBasis::AllWavelengths => 1.0,
        CovBasis::Section => {
            let sd = (pts.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n).sqrt();
            if sd > 0.0 {
                cov * target_mean / sd
            } else {
                1.0
            }
        }
    };
    let out: Vec<f64> = pts.iter().map(|v| target_mean + scale * (v - m)).collect();
    if let Some(i) = out.iter().position(|&v| !(v.is_finite() && v > 0.0)) {
        return Err(Error::input(
            "thickness field",
            "cov",
            format!("section thickness {:.4} m ≤ 0 at sample {i} after the section readings", out[i]),
            Some("lower the coefficient of variation of the thickness"),
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::stream_rng;

    #[test]
    fn section_readings_give_the_nominal_mean_and_the_section_cov() {
        let nominal = 0.125;
        let s = ThicknessSpectrum::from_cov(nominal, DEFAULT_COV).unwrap();
        for seed in 0..8u64 {
            let f =
                thickness_field(&s, nominal, DEFAULT_THICKNESS_POINTS, 0.1, &mut stream_rng(seed, "thickness", &["0"]))
                    .unwrap();
            let w = f.points(0.0, 100.0).unwrap();
            let stats = |v: &[f64]| {
                let m = v.iter().sum::<f64>() / v.len() as f64;
                (m, (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt())
            };
            let (m0, sd0) = stats(w);
            // Defaults: untouched.
            let same = apply_section_readings(w, nominal, 0.067, SectionMean::Free, CovBasis::AllWavelengths).unwrap();
            assert_eq!(same, w.to_vec());
            // Nominal mean: the design thickness to 1e-9, the shape (σ) unchanged.
            let a = apply_section_readings(w, nominal, 0.067, SectionMean::Nominal, CovBasis::AllWavelengths).unwrap();
            let (ma, sda) = stats(&a);
            assert!((ma - nominal).abs() < 1e-9, "seed {seed}: mean {ma}");
            assert!((sda - sd0).abs() < 1e-12);
            // Section basis: σ/mean inside the section is the requested CoV.
            let b = apply_section_readings(w, nominal, 0.067, SectionMean::Nominal, CovBasis::Section).unwrap();
            let (mb, sdb) = stats(&b);
            assert!((mb - nominal).abs() < 1e-9 && (sdb / mb - 0.067).abs() < 1e-9, "{mb} {sdb}");
            let c = apply_section_readings(w, nominal, 0.067, SectionMean::Free, CovBasis::Section).unwrap();
            let (mc, sdc) = stats(&c);
            assert!((mc - m0).abs() < 1e-12 && (sdc / mc - 0.067).abs() < 1e-9);
        }
        assert!(apply_section_readings(&[0.1, 0.2], 0.01, 0.29, SectionMean::Nominal, CovBasis::Section).is_ok());
        assert!(apply_section_readings(&[0.1, 0.3], 0.01, 0.0, SectionMean::Nominal, CovBasis::AllWavelengths).is_err());
    }

    #[test]
    fn eq17_variance_closed_form_matches_quadrature_and_paper_cov() {
        let s = ThicknessSpectrum::paper_for_mean(0.25).unwrap();
        // Brute-force quadrature: substitution γ = γ0·t/(1−t) maps [0, ∞) to [0, 1).
        let m = 200_000;
        let mut q = 0.0;
        for i in 0..m {
            let t = (i as f64 + 0.5) / m as f64;
            let g = s.gamma0 * t / (1.0 - t);
            q += s.psd(g) * s.gamma0 / (1.0 - t).powi(2) / m as f64;
        }
        assert!((q / s.variance() - 1.0).abs() < 1e-6, "{q} vs {}", s.variance());
        // σ/mean of the printed constants at 250 mm: 6.69 % (docs/model.md §2).
        let cov = s.variance().sqrt() / 0.25;
        assert!((cov - 0.0669).abs() < 5e-4, "{cov}");
        // from_cov(0.067) at 250 mm reproduces the printed F within the rounding of 6.7 %.
        let c = ThicknessSpectrum::from_cov(0.25, DEFAULT_COV).unwrap();
        assert!((c.f / PAPER_F - 1.0).abs() < 0.005, "F = {}", c.f);
        assert!((c.variance().sqrt() - 0.067 * 0.25).abs() < 1e-12);
        // F scales with mean²: same CoV at 125 mm.
        let c125 = ThicknessSpectrum::from_cov(0.125, DEFAULT_COV).unwrap();
        assert!((c125.f / c.f - 0.25).abs() < 1e-12);
    }

    #[test]
    fn thickness_field_has_requested_mean_and_cov() {
        let mean = 0.25;
        let s = ThicknessSpectrum::from_cov(mean, DEFAULT_COV).unwrap();
        let n = DEFAULT_THICKNESS_POINTS;
        let f = thickness_field(&s, mean, n, 0.1, &mut stream_rng(5, "thickness", &["0"])).unwrap();
        let m = f.thickness_m.iter().sum::<f64>() / n as f64;
        let var = f.thickness_m.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n as f64;
        assert!((m - mean).abs() < 1e-12, "mean {m}");
        // Full-field variance is Σ S_h(γ_k) Δγ (deterministic amplitudes) …
        let dg = 1.0 / (n as f64 * 0.1);
        let discrete: f64 = (1..=(n - 1) / 2).map(|k| s.psd(k as f64 * dg) * dg).sum();
        assert!((var / discrete - 1.0).abs() < 1e-9);
        // … which falls short of the all-wavelength σ² by ≈ F·Δγ/2 (the band below bin 1):
        let shortfall = 1.0 - var / s.variance();
        let predicted = s.f * dg / 2.0 / s.variance();
        assert!((shortfall - predicted).abs() < 0.1 * predicted, "{shortfall} vs {predicted}");
        // so the realized CoV is the requested 6.7 % to within 0.5 % of itself.
        let cov = var.sqrt() / m;
        assert!((cov / DEFAULT_COV - 1.0).abs() < 0.005, "cov {cov}");
    }

    #[test]
    fn visible_sigma_in_100m_window_matches_expectation() {
        // Within-window variance (about the window mean) of W = 100 m, n_w = 1000 points.
        // Exact expectation over random phases: Σ_k (A_k²/2)·(1 − |D(γ_k)|²) with
        // D(γ) = (1/n_w) Σ_j e^{2πiγ x_j}; compare with a Monte Carlo over seeds and windows.
        let mean = 0.25;
        let s = ThicknessSpectrum::from_cov(mean, DEFAULT_COV).unwrap();
        let (n, dx, nw) = (32_768usize, 0.1, 1000usize);
        let plan = SpectralSynthesizer::new(n, dx, |g| s.psd(g)).unwrap();
        let dg = plan.delta_gamma();
        let mut expect = 0.0;
        for (k, a) in plan.amplitudes().iter().enumerate().skip(1) {
            let th = PI * k as f64 * dg * dx; // half phase step
            let d2 =
                if th.sin().abs() < 1e-300 { 1.0 } else { ((nw as f64 * th).sin() / (nw as f64 * th.sin())).powi(2) };
            expect += 0.5 * a * a * (1.0 - d2);
        }
        let mut acc = 0.0;
        let mut count = 0;
        for seed in 0..24u64 {
            let f = thickness_field(&s, mean, n, dx, &mut stream_rng(seed, "thickness", &["w"])).unwrap();
            for w in f.thickness_m.chunks_exact(nw) {
                let m = w.iter().sum::<f64>() / nw as f64;
                acc += w.iter().map(|v| (v - m).powi(2)).sum::<f64>() / nw as f64;
                count += 1;
            }
        }
        let mc = acc / count as f64;
        assert!((mc / expect - 1.0).abs() < 0.05, "MC {mc} vs expected {expect}");
        let sigma_mm = 1e3 * expect.sqrt();
        // docs/model.md §2: the wavelengths shorter than 100 m carry σ ≈ 6 mm at 250 mm (spectral
        // σ with a sharp cut-off, by quadrature with γ = γ1/(1 − t)):
        let g1 = 0.01;
        let m = 200_000;
        let short: f64 = (0..m)
            .map(|i| {
                let t = (i as f64 + 0.5) / m as f64;
                s.psd(g1 / (1.0 - t)) * g1 / (1.0 - t).powi(2) / m as f64
            })
            .sum();
        let short_mm = 1e3 * short.sqrt();
        assert!((5.5..6.5).contains(&short_mm), "σ(λ < 100 m) = {short_mm} mm");
        // The σ actually seen about a window's own mean is larger, because wavelengths of
        // 100–320 m still bend the field inside the window (1 − sinc² ≈ (πγW)²/3 is not small):
        // ≈ 10.1 mm. This number is reported, not assumed; it is what the whole-life loop sees.
        assert!(sigma_mm > short_mm && sigma_mm < s.variance().sqrt() * 1e3);
        eprintln!(
            "100 m window at 250 mm: σ about window mean {sigma_mm:.3} mm (MC {:.3} mm), \
             spectral σ of λ < 100 m {short_mm:.3} mm",
            1e3 * mc.sqrt()
        );
    }

    #[test]
    fn thickness_and_surface_streams_are_independent() {
        // Different stream names give different phases; the same stream gives the same field.
        let s = ThicknessSpectrum::from_cov(0.25, DEFAULT_COV).unwrap();
        let a = thickness_field(&s, 0.25, 4096, 0.1, &mut stream_rng(1, "thickness", &["0"])).unwrap();
        let b = thickness_field(&s, 0.25, 4096, 0.1, &mut stream_rng(1, "thickness", &["0"])).unwrap();
        let c = thickness_field(&s, 0.25, 4096, 0.1, &mut stream_rng(1, "surface", &["0"])).unwrap();
        assert_eq!(a, b);
        assert_ne!(a.thickness_m, c.thickness_m);
    }

    #[test]
    fn too_large_cov_or_bad_mean_is_an_error() {
        assert!(ThicknessSpectrum::from_cov(0.25, 0.6).is_err());
        assert!(ThicknessSpectrum::from_cov(-0.25, 0.06).is_err());
        let s = ThicknessSpectrum::from_cov(0.25, 0.45).unwrap();
        let r = thickness_field(&s, 0.25, 131_072, 0.1, &mut stream_rng(1, "thickness", &["0"]));
        let e = r.unwrap_err().to_string();
        assert!(e.contains("≤ 0") && e.contains("cov"), "{e}");
    }

    #[test]
    fn points_are_the_half_open_stretch() {
        let f = ThicknessField { dx_m: 0.1, mean_m: 0.2, thickness_m: (0..2000).map(|i| i as f64).collect() };
        let p = f.points(10.0, 100.0).unwrap();
        assert_eq!(p.len(), 1000);
        assert_eq!((p[0], p[999]), (100.0, 1099.0));
        assert!(f.points(150.0, 100.0).is_err());
        assert!(f.points(100.0, 100.0).is_ok());
    }
}
