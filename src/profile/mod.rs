//! Road surface and asphalt thickness profiles (Eq 3, Eq 17), IRI, sub-sections and levels.
//!
//! * [`spectrum`] — random-phase synthesis by inverse FFT of the surface PSD (Eq 3,
//!   S(γ) = c·γ^−2.5) and the thickness PSD (Eq 17, S_h(γ) = F/(1 + (γ/γ0)^H)); the FFT and PSD
//!   conventions are stated there once.
//! * [`mod@iri`] — the International Roughness Index by the golden-car algorithm (ASTM E1926), and
//!   exact scaling of a profile (or of one window of it) to a target IRI.
//! * [`thickness`] — random asphalt thickness fields with a given mean and coefficient of
//!   variation.
//! * [`sections`] — means over sub-sections (0.5 m default) and quantisation to N levels
//!   (6 default).
//! * [`io`] — profile CSV (`distance_m,elevation_m`) reading/writing and the UMTRI/ProVAL ERD
//!   text format of measured profiles.
//!
//! Units: distances and elevations in m, wavenumbers γ in cycles/m, IRI in mm/m (= m/km).
//! Sample `i` of a profile lies at x_i = i·dx, x increasing in the direction of travel; elevation
//! is positive **upward** (the road surface height; a rut lowers it).

pub mod io;
pub mod iri;
pub mod sections;
pub mod spectrum;
pub mod thickness;

use crate::{Error, Result};

pub use iri::{iri, iri_window, scale_to_iri, scale_to_iri_window, IriFilter};
pub use sections::{quantize_levels, subsection_means, Levels};
pub use spectrum::{
    surface_profile, surface_profile_with_iri, surface_with_section_iri, SpectralSynthesizer, SurfaceSpectrum,
};
pub use thickness::{
    apply_section_readings, thickness_field, CovBasis, SectionMean, ThicknessField, ThicknessSpectrum,
};

/// Default profile sample spacing (m): the paper's 0.1 m (Nyquist wavelength 0.2 m).
pub const DEFAULT_DX_M: f64 = 0.1;

/// An equally spaced longitudinal profile: elevation (m, up positive) at x_i = i·dx_m.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// Sample spacing (m), finite and > 0.
    pub dx_m: f64,
    /// Elevations (m), one per sample.
    pub elevation_m: Vec<f64>,
}

impl Profile {
    /// A profile with spacing `dx_m` (finite, > 0) and finite elevations.
    pub fn new(dx_m: f64, elevation_m: Vec<f64>) -> Result<Self> {
        if !(dx_m.is_finite() && dx_m > 0.0) {
            return Err(Error::input(
                "profile",
                "dx_m",
                format!("sample spacing must be finite and > 0, got {dx_m}"),
                None,
            ));
        }
        if let Some(i) = elevation_m.iter().position(|v| !v.is_finite()) {
            return Err(Error::input(
                "profile",
                format!("elevation_m[{i}]"),
                format!("elevation must be finite, got {}", elevation_m[i]),
                Some("remove or interpolate invalid samples"),
            ));
        }
        Ok(Profile { dx_m, elevation_m })
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.elevation_m.len()
    }

    /// True when the profile has no samples.
    pub fn is_empty(&self) -> bool {
        self.elevation_m.is_empty()
    }

    /// Distance of sample `i` from the start, i·dx (m).
    pub fn x_m(&self, i: usize) -> f64 {
        i as f64 * self.dx_m
    }

    /// Distance from the first to the last sample, (n − 1)·dx (m).
    pub fn length_m(&self) -> f64 {
        self.len().saturating_sub(1) as f64 * self.dx_m
    }

    /// The sub-profile of points `i0 ..= i0 + m` with i0 = round(start/dx), m = round(length/dx)
    /// (so a 100 m window at 0.1 m has 1001 points, both ends included). Errors when the window
    /// is empty or reaches past the profile.
    pub fn window(&self, start_m: f64, length_m: f64) -> Result<Profile> {
        let (i0, i1) = window_indices(self.dx_m, self.len(), start_m, length_m)?;
        Ok(Profile { dx_m: self.dx_m, elevation_m: self.elevation_m[i0..=i1].to_vec() })
    }

    /// Multiplies every elevation by `factor`.
    pub fn scale(&mut self, factor: f64) {
        for v in self.elevation_m.iter_mut() {
            *v *= factor;
        }
    }
}

/// First and last index of the window `[start, start + length]` on a grid of `n` points at `dx`.
pub(crate) fn window_indices(dx: f64, n: usize, start_m: f64, length_m: f64) -> Result<(usize, usize)> {
    if !(start_m.is_finite() && start_m >= 0.0 && length_m.is_finite() && length_m > 0.0) {
        return Err(Error::input(
            "profile window",
            "start_m/length_m",
            format!("need start ≥ 0 and length > 0, got start {start_m} m, length {length_m} m"),
            None,
        ));
    }
    let i0 = (start_m / dx).round() as usize;
    let i1 = i0 + (length_m / dx).round() as usize;
    if i1 >= n || i1 == i0 {
        return Err(Error::input(
            "profile window",
            "start_m/length_m",
            format!(
                "window {start_m} m + {length_m} m needs points {i0}..={i1}, but the profile has {n} \
                 points ({} m at dx = {dx} m)",
                n.saturating_sub(1) as f64 * dx
            ),
            Some("generate a longer profile or choose a window inside it"),
        ));
    }
    Ok((i0, i1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_includes_both_ends_and_rejects_overrun() {
        let p = Profile::new(0.1, (0..2000).map(|i| i as f64).collect()).unwrap();
        let w = p.window(50.0, 100.0).unwrap();
        assert_eq!(w.len(), 1001);
        assert_eq!(w.elevation_m[0], 500.0);
        assert_eq!(*w.elevation_m.last().unwrap(), 1500.0);
        assert!(p.window(150.0, 100.0).is_err());
        assert!(p.window(-1.0, 10.0).is_err());
        assert!(Profile::new(0.1, vec![0.0, f64::NAN]).is_err());
        assert!(Profile::new(-0.1, vec![0.0]).is_err());
    }
}
