//! Vehicles and fleets: suspension, speed, traffic share and tyre of each quarter-car.
//!
//! A [`Fleet`] is the traffic of one realization: each [`Vehicle`] carries its share of the
//! passes. Shares are fractions that must be > 0 and **sum to 1 within 1e-9**; they are *not*
//! normalised silently, because a sum ≠ 1 almost always means a forgotten vehicle or percentages
//! typed as fractions — the error says what the sum is and how to fix it.
//!
//! Defaults (docs/model.md §2; paper "Spatial repeatability" and Appendix):
//! - [`Fleet::simplified_case`]: one steel vehicle at 22.5 m/s (80 km/h) on a super-single tyre.
//! - [`Fleet::minor_road`]: four steel vehicles with k_s = 0.396 / 0.817 / 1.616 / 1.017 MN/m at the
//!   mid-points 11.2 / 15.6 / 20.1 / 24.6 m/s of the Appendix speed bands, traffic shares
//!   5 / 19 / 48 / 28 %, dual tyres. Bands 1–3 have body-bounce wavelengths V/f ≈ 8 m, so they
//!   load the same spots (spatial repeatability).

use serde::{Deserialize, Serialize};

use super::quarter_car::into_result;
use super::{PitchPlaneSim, PitchPlaneVehicle, QuarterCar, QuarterCarSim, Tyre};
use crate::{Error, Result};

/// The fix offered for an invalid tyre: the paper's dual (a value the checks accept).
const TYRE_FIX: &str = "use the paper's dual tyres: tyre = { kind = \"dual\", radius_m = 0.108, spacing_m = 0.35 }";

/// Tolerance on the sum of a fleet's traffic shares.
pub const SHARE_SUM_TOLERANCE: f64 = 1e-9;

/// One vehicle type of a fleet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vehicle {
    /// A short unique name (used in keys and tables), e.g. `band-1`.
    pub name: String,
    /// Quarter-car parameters.
    pub suspension: QuarterCar,
    /// Constant speed (m/s).
    pub speed_m_per_s: f64,
    /// Fraction of the passes made by this vehicle (0 < share ≤ 1; a fleet's shares sum to 1).
    pub share: f64,
    /// Tyre configuration of the wheel.
    pub tyre: Tyre,
    /// The speed band this vehicle stands for, [low, high] (m/s): used only when a fleet spreads
    /// each band over several speeds ([`Fleet::with_speeds_per_band`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_range_m_per_s: Option<Vec<f64>>,
}

impl Vehicle {
    /// Prepares the quarter-car simulation of this vehicle for a profile spacing `dx_m`.
    pub fn simulator(&self, dx_m: f64, substeps: usize) -> Result<QuarterCarSim> {
        QuarterCarSim::new(&self.suspension, self.speed_m_per_s, dx_m, substeps)
    }

    /// Checks the vehicle; `path` is its field path (e.g. `fleets.minor.vehicles[2]`).
    pub fn validate(&self, source_name: &str, path: &str) -> Result<()> {
        let mut errors = Vec::new();
        self.collect_problems(source_name, path, &mut errors);
        into_result(errors)
    }

    fn collect_problems(&self, source_name: &str, path: &str, errors: &mut Vec<Error>) {
        let field = |name: &str| if path.is_empty() { name.to_owned() } else { format!("{path}.{name}") };
        if self.name.trim().is_empty() {
            errors.push(Error::input(
                source_name,
                field("name"),
                "must not be empty",
                Some("give each vehicle a short name, e.g. \"band-1\""),
            ));
        }
        self.suspension.collect_problems(source_name, &field("suspension"), errors);
        if let Err(problem) = self.tyre.validate() {
            errors.push(Error::input(source_name, field("tyre"), problem, Some(TYRE_FIX)));
        }
        traffic_problems(
            source_name,
            path,
            self.speed_m_per_s,
            self.share,
            self.speed_range_m_per_s.as_deref(),
            errors,
        );
    }
}

/// Checks the speed, share and speed band of a vehicle of any kind at `path`.
fn traffic_problems(source_name: &str, path: &str, v: f64, s: f64, range: Option<&[f64]>, errors: &mut Vec<Error>) {
    let field = |name: &str| if path.is_empty() { name.to_owned() } else { format!("{path}.{name}") };
    if !(v.is_finite() && v > 0.0) {
        errors.push(Error::input(
            source_name,
            field("speed_m_per_s"),
            format!("must be a finite number > 0, got {v}"),
            Some("speeds are in m/s (80 km/h = 22.2 m/s)"),
        ));
    }
    if !(s.is_finite() && s > 0.0 && s <= 1.0) {
        errors.push(Error::input(
            source_name,
            field("share"),
            format!("must be a fraction in (0, 1], got {s}"),
            Some("shares are fractions of the passes, e.g. 0.48 for 48 %; drop vehicles with no traffic"),
        ));
    }
    if let Some(r) = range {
        let ok = r.len() == 2 && r.iter().all(|x| x.is_finite() && *x > 0.0) && r[0] < r[1];
        if !ok {
            errors.push(Error::input(
                source_name,
                field("speed_range_m_per_s"),
                format!("must be [low, high] with 0 < low < high (m/s), got {r:?}"),
                Some("e.g. [17.9, 22.4] for 40–50 mph"),
            ));
        } else if v.is_finite() && !(r[0]..=r[1]).contains(&v) {
            errors.push(Error::input(
                source_name,
                field("speed_m_per_s"),
                format!("{v} m/s is outside the vehicle's speed_range_m_per_s {r:?}"),
                Some("the speed stands for its band: give one inside it"),
            ));
        }
    }
}

/// The distinct tyres of `tyres`, in first-appearance order.
pub fn distinct_tyres(tyres: impl IntoIterator<Item = Tyre>) -> Vec<Tyre> {
    let mut out: Vec<Tyre> = Vec::new();
    for t in tyres {
        if !out.contains(&t) {
            out.push(t);
        }
    }
    out
}

/// One articulated (or rigid multi-axle) vehicle type of a fleet: a pitch-plane model driven at
/// one speed, every axle loading the same wheel path ([`crate::axle_loading`]). Its share counts
/// **vehicle** passes, like a quarter-car's (one quarter-car pass is one axle pass).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArticulatedVehicle {
    /// A short unique name within the fleet (used in keys and tables), e.g. `band-3`.
    pub name: String,
    /// The pitch-plane model (a preset of [`crate::vehicle::articulated`] or an explicit
    /// definition), one side of the vehicle; each axle group carries its tyre.
    pub model: PitchPlaneVehicle,
    /// Constant speed (m/s).
    pub speed_m_per_s: f64,
    /// Fraction of the vehicle passes made by this vehicle (0 < share ≤ 1; a fleet's shares,
    /// quarter-cars and articulated vehicles together, sum to 1).
    pub share: f64,
    /// The speed band this vehicle stands for, [low, high] (m/s), as for [`Vehicle`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_range_m_per_s: Option<Vec<f64>>,
}

impl ArticulatedVehicle {
    /// Prepares the pitch-plane simulation of this vehicle for a profile spacing `dx_m`.
    pub fn simulator(&self, dx_m: f64) -> Result<PitchPlaneSim> {
        PitchPlaneSim::new(&self.model, self.speed_m_per_s, dx_m)
    }

    /// The distinct tyres of its axle groups, in group order.
    pub fn tyres(&self) -> Vec<Tyre> {
        distinct_tyres(self.model.axle_groups.iter().map(|g| g.tyre))
    }

    fn collect_problems(&self, source_name: &str, path: &str, errors: &mut Vec<Error>) {
        let field = |name: &str| if path.is_empty() { name.to_owned() } else { format!("{path}.{name}") };
        if self.name.trim().is_empty() {
            errors.push(Error::input(
                source_name,
                field("name"),
                "must not be empty",
                Some("give each vehicle a short name, e.g. \"tractor-semitrailer\""),
            ));
        }
        self.model.collect_problems(source_name, &field("model"), errors);
        for (i, g) in self.model.axle_groups.iter().enumerate() {
            if let Err(problem) = g.tyre.validate() {
                errors.push(Error::input(
                    source_name,
                    field(&format!("model.axle_groups[{i}].tyre")),
                    problem,
                    Some(TYRE_FIX),
                ));
            }
        }
        let na = self.model.axle_count();
        if na > super::pitch_plane_sim::MAX_AXLES {
            errors.push(Error::input(
                source_name,
                field("model.axle_groups"),
                format!("at most {} axles are supported, got {na}", super::pitch_plane_sim::MAX_AXLES),
                Some("merge axle groups or drop axles until the vehicle has at most 12, or use a preset such as \"tractor-semitrailer-steel\""),
            ));
        }
        traffic_problems(
            source_name,
            path,
            self.speed_m_per_s,
            self.share,
            self.speed_range_m_per_s.as_deref(),
            errors,
        );
    }
}

/// The vehicles of one traffic stream.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fleet {
    /// The quarter-car vehicle types, in a fixed order (outputs follow it).
    #[serde(default)]
    pub vehicles: Vec<Vehicle>,
    /// The articulated (pitch-plane) vehicle types, after the quarter-cars in every output.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub articulated: Vec<ArticulatedVehicle>,
}

impl Fleet {
    /// The simplified case study: one steel vehicle at 22.5 m/s on a super-single tyre.
    pub fn simplified_case() -> Self {
        Fleet {
            vehicles: vec![Vehicle {
                name: "steel-80kmh".to_owned(),
                suspension: QuarterCar::steel(),
                speed_m_per_s: 22.5,
                share: 1.0,
                tyre: Tyre::super_single(),
                speed_range_m_per_s: None,
            }],
            articulated: vec![],
        }
    }

    /// The minor-road fleet of the parameter study (paper Appendix; docs/model.md §2).
    ///
    /// Speed bands (paper Appendix): ≤ 30, 30–40, 40–50, 50–60 mph = ≤ 13.4, 13.4–17.9,
    /// 17.9–22.4, 22.4–26.8 m/s; the lowest band's lower end is not printed and is read as
    /// 20 mph (8.9 m/s), the end that puts its mid-point at the 11.2 m/s used. Each band drives at
    /// its mid-point (rounded to 0.1 m/s) unless the fleet spreads it
    /// ([`Fleet::with_speeds_per_band`]).
    pub fn minor_road() -> Self {
        let bands = [
            (0.396e6, 11.2, 0.05, [8.9, 13.4]),
            (0.817e6, 15.6, 0.19, [13.4, 17.9]),
            (1.616e6, 20.1, 0.48, [17.9, 22.4]),
            (1.017e6, 24.6, 0.28, [22.4, 26.8]),
        ];
        Fleet {
            vehicles: bands
                .iter()
                .enumerate()
                .map(|(i, &(ks, v, share, range))| Vehicle {
                    name: format!("band-{}", i + 1),
                    suspension: QuarterCar::steel().with_suspension_stiffness(ks),
                    speed_m_per_s: v,
                    share,
                    tyre: Tyre::dual(),
                    speed_range_m_per_s: Some(range.to_vec()),
                })
                .collect(),
            articulated: vec![],
        }
    }

    /// The minor road's speed bands and traffic shares ([`Fleet::minor_road`]) with every band
    /// driven by the articulated vehicle `model` instead of a quarter-car: the same traffic
    /// stream, other vehicles (names `band-1` … `band-4`).
    pub fn minor_road_articulated(model: &PitchPlaneVehicle) -> Self {
        let qc = Fleet::minor_road();
        Fleet {
            vehicles: vec![],
            articulated: qc
                .vehicles
                .iter()
                .map(|v| ArticulatedVehicle {
                    name: v.name.clone(),
                    model: model.clone(),
                    speed_m_per_s: v.speed_m_per_s,
                    share: v.share,
                    speed_range_m_per_s: v.speed_range_m_per_s.clone(),
                })
                .collect(),
        }
    }

    /// A fleet preset by name: `minor-road`, `simplified-case`, or a 5-axle tractor–semitrailer
    /// preset of [`super::articulated`] (`tractor-semitrailer-steel`, `tractor-semitrailer-air`,
    /// `tractor-semitrailer-steel-friction`, and the steel and air sets on the paper's tyre,
    /// `…-paper-tyres`) on the minor road's speed bands ([`Fleet::minor_road_articulated`]).
    pub fn preset(name: &str) -> Option<Fleet> {
        match name {
            "minor-road" => Some(Fleet::minor_road()),
            "simplified-case" => Some(Fleet::simplified_case()),
            other => super::articulated::preset(other).map(|m| Fleet::minor_road_articulated(&m)),
        }
    }

    /// The names [`Fleet::preset`] knows.
    pub const PRESETS: &'static [&'static str] = &[
        "minor-road",
        "simplified-case",
        "tractor-semitrailer-steel",
        "tractor-semitrailer-air",
        "tractor-semitrailer-steel-friction",
        "tractor-semitrailer-steel-paper-tyres",
        "tractor-semitrailer-air-paper-tyres",
    ];

    /// Number of vehicle types (quarter-cars and articulated).
    pub fn len(&self) -> usize {
        self.vehicles.len() + self.articulated.len()
    }

    /// True if the fleet has no vehicle.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every vehicle's (name, speed, share), quarter-cars first.
    pub fn traffic(&self) -> impl Iterator<Item = (&str, f64, f64)> {
        self.vehicles
            .iter()
            .map(|v| (v.name.as_str(), v.speed_m_per_s, v.share))
            .chain(self.articulated.iter().map(|a| (a.name.as_str(), a.speed_m_per_s, a.share)))
    }

    /// The distinct tyres of every vehicle and axle group, in first-appearance order.
    pub fn tyres(&self) -> Vec<Tyre> {
        distinct_tyres(
            self.vehicles
                .iter()
                .map(|v| v.tyre)
                .chain(self.articulated.iter().flat_map(|a| a.model.axle_groups.iter().map(|g| g.tyre))),
        )
    }

    /// Each vehicle spread over `n` equally spaced speeds inside its band: the mid-points of `n`
    /// equal parts of `speed_range_m_per_s`, each with 1/n of the vehicle's share, named
    /// `<name>-v1` … `<name>-vn`. `n = 1` returns the fleet unchanged (the band's own speed).
    /// Errors name the vehicle without a range.
    pub fn with_speeds_per_band(&self, n: u32) -> std::result::Result<Fleet, String> {
        if n <= 1 {
            return Ok(self.clone());
        }
        let band = |list: &str, i: usize, name: &str, range: Option<&[f64]>| {
            let Some([lo, hi]) = range.and_then(|r| <[f64; 2]>::try_from(r).ok()) else {
                return Err(format!("{list}[{i}] ({name}) has no speed_range_m_per_s = [low, high]"));
            };
            Ok((0..n).map(move |k| (k + 1, lo + (f64::from(k) + 0.5) * (hi - lo) / f64::from(n))))
        };
        let mut vehicles = Vec::with_capacity(self.vehicles.len() * n as usize);
        for (i, v) in self.vehicles.iter().enumerate() {
            for (k, speed) in band("vehicles", i, &v.name, v.speed_range_m_per_s.as_deref())? {
                vehicles.push(Vehicle {
                    name: format!("{}-v{k}", v.name),
                    speed_m_per_s: speed,
                    share: v.share / f64::from(n),
                    ..v.clone()
                });
            }
        }
        let mut articulated = Vec::with_capacity(self.articulated.len() * n as usize);
        for (i, v) in self.articulated.iter().enumerate() {
            for (k, speed) in band("articulated", i, &v.name, v.speed_range_m_per_s.as_deref())? {
                articulated.push(ArticulatedVehicle {
                    name: format!("{}-v{k}", v.name),
                    speed_m_per_s: speed,
                    share: v.share / f64::from(n),
                    ..v.clone()
                });
            }
        }
        Ok(Fleet { vehicles, articulated })
    }

    /// Checks every vehicle, unique names, and that the shares sum to 1 within
    /// [`SHARE_SUM_TOLERANCE`]. Reports all problems; `path` is the fleet's field path.
    pub fn validate(&self, source_name: &str, path: &str) -> Result<()> {
        let field = |name: &str| if path.is_empty() { name.to_owned() } else { format!("{path}.{name}") };
        let mut errors = Vec::new();
        if self.is_empty() {
            errors.push(Error::input(
                source_name,
                field("vehicles"),
                "must list at least one vehicle",
                Some("give [[…vehicles]] (quarter-cars) or [[…articulated]] tables"),
            ));
        }
        for (i, v) in self.vehicles.iter().enumerate() {
            v.collect_problems(source_name, &field(&format!("vehicles[{i}]")), &mut errors);
        }
        for (i, a) in self.articulated.iter().enumerate() {
            a.collect_problems(source_name, &field(&format!("articulated[{i}]")), &mut errors);
        }
        let names: Vec<(String, &str)> = (self.vehicles.iter().enumerate())
            .map(|(i, v)| (format!("vehicles[{i}].name"), v.name.as_str()))
            .chain(
                self.articulated.iter().enumerate().map(|(i, a)| (format!("articulated[{i}].name"), a.name.as_str())),
            )
            .collect();
        for (k, (f, name)) in names.iter().enumerate() {
            if names[..k].iter().any(|o| o.1 == *name) {
                errors.push(Error::input(
                    source_name,
                    field(f),
                    format!("duplicate vehicle name {name:?}"),
                    Some("vehicle names must be unique within a fleet"),
                ));
            }
        }
        let sum: f64 = self.traffic().map(|t| t.2).sum();
        if !self.is_empty() && sum.is_finite() && (sum - 1.0).abs() > SHARE_SUM_TOLERANCE {
            errors.push(Error::input(
                source_name,
                field(match (self.vehicles.is_empty(), self.articulated.is_empty()) {
                    (_, true) => "vehicles[].share",
                    (true, false) => "articulated[].share",
                    (false, false) => "vehicles[].share + articulated[].share",
                }),
                format!("shares must sum to 1 (±{SHARE_SUM_TOLERANCE:e}), they sum to {sum}"),
                Some("shares are fractions, not percentages; check for a missing vehicle or divide each share by the sum"),
            ));
        }
        into_result(errors)
    }

    /// Prepares one simulator per quarter-car, in fleet order.
    pub fn simulators(&self, dx_m: f64, substeps: usize) -> Result<Vec<QuarterCarSim>> {
        self.vehicles.iter().map(|v| v.simulator(dx_m, substeps)).collect()
    }

    /// Prepares one simulator per articulated vehicle, in fleet order.
    pub fn articulated_simulators(&self, dx_m: f64) -> Result<Vec<PitchPlaneSim>> {
        self.articulated.iter().map(|a| a.simulator(dx_m)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_fleets_are_valid_and_match_design() {
        let f = Fleet::minor_road();
        f.validate("defaults", "fleet").unwrap();
        Fleet::simplified_case().validate("defaults", "fleet").unwrap();
        let ks: Vec<f64> = f.vehicles.iter().map(|v| v.suspension.suspension_stiffness_n_per_m).collect();
        assert_eq!(ks, vec![0.396e6, 0.817e6, 1.616e6, 1.017e6]);
        assert!(f.vehicles.iter().all(|v| v.tyre == Tyre::dual() && v.suspension.sprung_mass_kg == 4500.0));
    }

    #[test]
    fn bands_one_to_three_share_an_8_m_body_bounce_wavelength() {
        // docs/model.md §2 sanity check: V/f ≈ 8 m for bands 1–3 (f from the eigenvalues).
        let f = Fleet::minor_road();
        let lam: Vec<f64> =
            f.vehicles.iter().map(|v| v.suspension.body_bounce_wavelength_m(v.speed_m_per_s).unwrap()).collect();
        for l in &lam[..3] {
            assert!((l - 8.0).abs() < 0.5, "{lam:?}");
        }
        assert!(lam[3] > 10.0, "{lam:?}");
    }

    #[test]
    fn speeds_per_band_spread_each_band_and_keep_its_traffic() {
        let f = Fleet::minor_road();
        assert_eq!(f.with_speeds_per_band(1).unwrap(), f);
        let g = f.with_speeds_per_band(3).unwrap();
        g.validate("test", "fleet").unwrap();
        assert_eq!(g.vehicles.len(), 12);
        // Band 3, 17.9–22.4 m/s: 18.65, 20.15, 21.65 m/s, 16 % of the traffic each.
        let b3: Vec<&Vehicle> = g.vehicles.iter().filter(|v| v.name.starts_with("band-3-")).collect();
        let speeds: Vec<f64> = b3.iter().map(|v| v.speed_m_per_s).collect();
        for (s, e) in speeds.iter().zip([18.65, 20.15, 21.65]) {
            assert!((s - e).abs() < 1e-12, "{speeds:?}");
        }
        assert!(b3.iter().all(|v| (v.share - 0.16).abs() < 1e-12 && v.suspension == f.vehicles[2].suspension));
        let sum: f64 = g.vehicles.iter().map(|v| v.share).sum();
        assert!((sum - 1.0).abs() < 1e-12);
        assert!(Fleet::simplified_case().with_speeds_per_band(2).unwrap_err().contains("speed_range_m_per_s"));
        let mut bad = Fleet::minor_road();
        bad.vehicles[0].speed_range_m_per_s = Some(vec![12.0, 10.0]);
        assert!(bad.validate("s", "f").unwrap_err().to_string().contains("speed_range_m_per_s"));
    }

    #[test]
    fn speeds_per_band_spread_articulated_fleets_too() {
        // Oracle: the minor road's bands and shares (Appendix), each band's n speeds at the
        // mid-points of n equal parts, 1/n of its share each, the same vehicle model.
        let f = Fleet::preset("tractor-semitrailer-steel").unwrap();
        let g = f.with_speeds_per_band(3).unwrap();
        g.validate("test", "fleet").unwrap();
        assert_eq!(g.articulated.len(), 12);
        let b1: Vec<&ArticulatedVehicle> = g.articulated.iter().filter(|v| v.name.starts_with("band-1-")).collect();
        for (v, e) in b1.iter().zip([9.65, 11.15, 12.65]) {
            assert!((v.speed_m_per_s - e).abs() < 1e-12, "{}", v.speed_m_per_s);
            assert!((v.share - 0.05 / 3.0).abs() < 1e-15 && v.model == f.articulated[0].model);
        }
        let sum: f64 = g.traffic().map(|t| t.2).sum();
        assert!((sum - 1.0).abs() < 1e-12);
    }

    #[test]
    fn fleet_round_trips_through_toml_and_rejects_unknown_fields() {
        let f = Fleet::minor_road();
        // The toml crate is built with the `parse` feature only; JSON is the round-trip format here.
        let json = serde_json::to_string(&f).unwrap();
        assert!(json.contains("speed_m_per_s") && json.contains("suspension_stiffness_n_per_m"));
        let back: Fleet = serde_json::from_str(&json).unwrap();
        assert_eq!(back, f);
        let src = r#"
            [[vehicles]]
            name = "a"
            speed_m_per_s = 22.5
            share = 1.0
            tyre = { kind = "super-single", radius_m = 0.135 }
            suspension = { sprung_mass_kg = 4500, unsprung_mass_kg = 500, suspension_stiffness_n_per_m = 1.6e6, suspension_damping_ns_per_m = 15e3, tyre_stiffness_n_per_m = 3.5e6 }
        "#;
        let parsed: Fleet = toml::from_str(src).unwrap();
        assert_eq!(parsed, Fleet::simplified_case_named("a"));
        let bad = src.replace("share = 1.0", "share = 1.0\nspeed_kmh = 80");
        assert!(toml::from_str::<Fleet>(&bad).is_err());
        let bad = src.replace("tyre_stiffness_n_per_m", "tyre_stiffness");
        assert!(toml::from_str::<Fleet>(&bad).is_err());
    }

    #[test]
    fn validation_reports_every_problem_with_its_path() {
        let mut f = Fleet::minor_road();
        f.vehicles[0].speed_m_per_s = -3.0;
        f.vehicles[1].share = 19.0;
        f.vehicles[2].name = "band-1".into();
        f.vehicles[3].suspension.unsprung_mass_kg = f64::NAN;
        let msg = f.validate("study.toml", "fleets.minor").unwrap_err().to_string();
        for s in [
            "fleets.minor.vehicles[0].speed_m_per_s",
            "fleets.minor.vehicles[1].share",
            "fleets.minor.vehicles[2].name",
            "fleets.minor.vehicles[3].suspension.unsprung_mass_kg",
            "sum to",
        ] {
            assert!(msg.contains(s), "missing {s} in {msg}");
        }
        let mut g = Fleet::minor_road();
        g.vehicles.pop();
        assert!(g.validate("s", "").unwrap_err().to_string().contains("sum to 0.72"));
        assert!(Fleet { vehicles: vec![], articulated: vec![] }.validate("s", "").is_err());
    }

    impl Fleet {
        fn simplified_case_named(name: &str) -> Fleet {
            let mut f = Fleet::simplified_case();
            f.vehicles[0].name = name.to_owned();
            f
        }
    }
}
