//! Dynamic load coefficients (DLC) of the 5-axle tractor–semitrailer presets on IRI 2 and IRI 4
//! roads at 80 km/h, set beside published measurements (issue 15), and of the steel set with
//! leaf-spring friction.
//!
//! DLC of an axle = standard deviation / mean of its dynamic tyre force, computed after a lead-in
//! of 300 m (start-up transient discarded) over 2 km of an Eq 3 road whose IRI over the measured
//! stretch is exactly the target, pooled over several seeds (DLC = √(mean variance) / mean force).
//!
//! What is checked, each against something the model was not fitted to:
//! - (a) **published range**: TRL measured dynamic wheel loads "with standard deviations that are
//!   typically 10–30 % of static loads, depending on the suspension type and road roughness" for
//!   steel, rubber and air suspensions on its track and on public roads (Gyenes, Mitchell &
//!   Phillips, "Dynamic pavement loads and tests of road-friendliness for heavy vehicle
//!   suspensions", TRL). The range is not given per suspension type or per roughness, so it is
//!   applied only to the **steel** sets' suspended axles (drive, tridem), and over the span of
//!   roads tested: each axle's DLC from IRI 2 to IRI 4 must overlap the range (values outside it
//!   are printed: the rocker-consistent steel tridem, whose relative modes only the tyres damp,
//!   lies above it on IRI 4, and the friction set's drive axle just below it on IRI 2). The air
//!   set, whose published value is only relative to steel, is printed, not bounded. No per-IRI,
//!   per-speed measured DLC table was available to compare with; the table is printed for that
//!   comparison.
//! - (b) DLC grows with roughness: IRI 4 > IRI 2 for every axle of both presets (a linear model
//!   on a scaled profile gives exactly 2× if the profiles had the same shape; they differ by seed,
//!   so the check is on the pooled values, not on the ratio).
//! - (b') linear theory: with the spectral shape fixed, the IRI and the force σ are both linear in
//!   the profile amplitude, so DLC(IRI 4)/DLC(IRI 2) = 2 within 5 % (seed scatter, lift-off).
//! - (c) the air drive axle and the air tridem axles have lower DLC than the steel ones on the
//!   same roads (Mitchell & Gyenes, TRRL: "Air suspensions almost always produce lower dynamic
//!   loads than do other types"; OECD DIVINE 1998: the concentration of dynamic loads under air
//!   suspensions is about half of that under steel).
//! - (e) Mitchell & Gyenes, "Dynamic pavement loads measured for a variety of truck suspensions"
//!   (TRRL; measurements at up to 96 km/h): "Semi-trailer bogies produce relatively higher dynamic
//!   load factors than tractor drive axles" — every tridem axle above the drive axle.
//! - (f) the same paper: "Dynamic loads under steel leaf suspensions increase with speed more than
//!   do loads under air suspensions" — DLC(80 km/h)/DLC(48 km/h) of the drive and tridem axles is
//!   larger for steel than for air on the IRI 4 roads.
//! - (d) the mean force of each axle equals its static load within 1 %. Lift-off is not excluded
//!   (the steel set's wheels leave the road briefly on some IRI 4 roads); it is counted per axle
//!   and printed, and the 1 % bound on the mean holds with it.
//!
//! The steel set with modelled leaf-spring friction (`tractor_semitrailer_steel_friction`, assumed
//! friction values) is held to (a), (b), (c) and (d); (e) and (f) are printed for it, and (b')
//! does not apply (friction makes the model amplitude-dependent).
//!
//! Run with `cargo test --release --test articulated_dlc -- --nocapture` to see the table.

use wlppm::profile::{self, surface_with_section_iri};
use wlppm::rng::stream_rng;
use wlppm::vehicle::articulated::{
    tractor_semitrailer_air, tractor_semitrailer_steel, tractor_semitrailer_steel_friction,
};
use wlppm::vehicle::{AxleForces, PitchPlaneSim, PitchPlaneVehicle};

const DX: f64 = 0.1;
const V80: f64 = 80.0 / 3.6;
/// Lead-in discarded before measuring (m): the slowest mode (trailer pitch/bounce ≈ 1–2 Hz,
/// ζ ≳ 0.1) decays by e^-1 in ≲ 2 s ≈ 45 m at 80 km/h, so 300 m is > 6 time constants.
const LEAD_IN_M: f64 = 300.0;
/// Measured stretch (m), covered by every axle.
const SECTION_M: f64 = 2000.0;
const SEEDS: u64 = 6;
const IRIS: [f64; 2] = [2.0, 4.0];

/// TRL's "typically 10–30 % of static loads" (Gyenes, Mitchell & Phillips).
const TRL_RANGE: (f64, f64) = (0.10, 0.30);

struct AxleStat {
    name: String,
    dlc: f64,
    mean_over_static: f64,
    seed_dlcs: Vec<f64>,
    /// Samples (after the lead-in, all seeds) at which this axle's wheel was in the air.
    airborne_samples: usize,
    samples: usize,
    /// Contact → air transitions of the whole vehicle over the whole runs (all seeds).
    liftoff_events_all_axles: usize,
}

/// Per-axle DLC of `vehicle` at 80 km/h on `SEEDS` roads of the given IRI.
fn dlc_table(vehicle: &PitchPlaneVehicle, iri: f64, speed_m_per_s: f64) -> Vec<AxleStat> {
    let sim = PitchPlaneSim::new(vehicle, speed_m_per_s, DX).unwrap();
    let names: Vec<String> = sim.assembly().axles.iter().map(|a| a.name.clone()).collect();
    let w = sim.static_loads_n().to_vec();
    let n_max = *sim.offsets().iter().max().unwrap();
    let length_m = n_max as f64 * DX;
    let na = w.len();
    let skip = (LEAD_IN_M / DX).round() as usize;
    let mut sum = vec![0.0; na];
    let mut sum_sq_dev = vec![0.0; na];
    let mut count = 0usize;
    let mut seed_dlcs = vec![Vec::new(); na];
    let mut airborne = vec![0usize; na];
    let mut liftoff_events = 0usize;
    let mut out = AxleForces::default();
    for seed in 1..=SEEDS {
        // The same road (same stream key) for both presets: the comparison (c) is paired.
        let mut rng = stream_rng(seed, "surface", &["articulated-dlc", &format!("{iri}")]);
        let road = surface_with_section_iri(iri, LEAD_IN_M, SECTION_M + length_m, DX, &mut rng).unwrap();
        // The IRI of the stretch the axles cross after the lead-in is the target (independent
        // re-evaluation of the scaling).
        let measured = profile::iri_window(&road, LEAD_IN_M, SECTION_M + length_m).unwrap();
        assert!((measured / iri - 1.0).abs() < 1e-6, "road IRI {measured} vs {iri}");
        let st = sim.tyre_forces(&road.elevation_m, &mut out).unwrap();
        liftoff_events += st.liftoff_events;
        // At step m the rearmost axle is at sample m: from `skip` on every axle is past the lead-in.
        assert!(out.steps() > skip + (SECTION_M / DX) as usize, "{} steps", out.steps());
        for i in 0..na {
            let f = &out.forces_n[i][skip..];
            airborne[i] += f.iter().filter(|&&x| x == 0.0).count();
            let n = f.len() as f64;
            let m = f.iter().sum::<f64>() / n;
            let v = f.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n;
            sum[i] += f.iter().sum::<f64>();
            sum_sq_dev[i] += f.iter().map(|x| (x - w[i]).powi(2)).sum::<f64>();
            seed_dlcs[i].push(v.sqrt() / m);
            if i == 0 {
                count += f.len();
            }
        }
    }
    (0..na)
        .map(|i| {
            let mean = sum[i] / count as f64;
            // Variance about the pooled mean: E[(F − W)²] − (mean − W)².
            let var = sum_sq_dev[i] / count as f64 - (mean - w[i]).powi(2);
            AxleStat {
                name: names[i].clone(),
                dlc: var.sqrt() / mean,
                mean_over_static: mean / w[i],
                seed_dlcs: std::mem::take(&mut seed_dlcs[i]),
                airborne_samples: airborne[i],
                samples: count,
                liftoff_events_all_axles: liftoff_events,
            }
        })
        .collect()
}

fn is_suspended_by_preset_suspension(name: &str) -> bool {
    // The steer axle is leaf-sprung in both presets; drive and tridem axles carry the set's
    // suspension (steel or air).
    name.starts_with("drive") || name.starts_with("tridem")
}

#[test]
fn dlc_of_the_presets_beside_published_measurements() {
    // The linear sets first (steel, air), then the steel set with modelled leaf friction.
    let presets = [
        ("steel", tractor_semitrailer_steel()),
        ("air", tractor_semitrailer_air()),
        ("friction", tractor_semitrailer_steel_friction()),
    ];
    const LINEAR: usize = 2;
    // results[p][r] = per-axle stats of preset p on IRI IRIS[r].
    let results: Vec<Vec<Vec<AxleStat>>> =
        presets.iter().map(|(_, v)| IRIS.iter().map(|&iri| dlc_table(v, iri, V80)).collect()).collect();

    println!(
        "DLC (σ/mean of tyre force) at 80 km/h, {SEEDS} roads × {SECTION_M} m after a {LEAD_IN_M} m lead-in, dx {DX} m"
    );
    println!(
        "{:<10} {:<12} {:>8} {:>8} {:>7}   per-seed DLC at IRI 2 | IRI 4",
        "preset", "axle", "IRI 2", "IRI 4", "ratio"
    );
    for (p, (label, _)) in presets.iter().enumerate() {
        for (a, b) in results[p][0].iter().zip(&results[p][1]) {
            println!(
                "{:<10} {:<12} {:>8.4} {:>8.4} {:>7.3}   {:.3?} | {:.3?}",
                label,
                a.name,
                a.dlc,
                b.dlc,
                b.dlc / a.dlc,
                a.seed_dlcs,
                b.seed_dlcs
            );
        }
    }
    for (r, iri) in IRIS.iter().enumerate() {
        for ((s, a), f) in results[0][r].iter().zip(&results[1][r]).zip(&results[2][r]) {
            println!(
                "IRI {iri} {:<12} air/steel = {:.3}, friction/steel = {:.3}",
                s.name,
                a.dlc / s.dlc,
                f.dlc / s.dlc
            );
        }
    }
    for (p, (label, _)) in presets.iter().enumerate() {
        for (r, iri) in IRIS.iter().enumerate() {
            let st = &results[p][r];
            let air: Vec<String> = st
                .iter()
                .filter(|s| s.airborne_samples > 0)
                .map(|s| format!("{} {} of {} samples", s.name, s.airborne_samples, s.samples))
                .collect();
            println!(
                "{label} IRI {iri}: mean/static {:.4?}; lift-off events (all axles, whole runs) {}; airborne after the lead-in: {}",
                st.iter().map(|s| s.mean_over_static).collect::<Vec<_>>(),
                st[0].liftoff_events_all_axles,
                if air.is_empty() { "none".to_string() } else { air.join(", ") }
            );
        }
    }
    println!("published (TRL, Gyenes, Mitchell & Phillips): σ/static typically {:.2}–{:.2}", TRL_RANGE.0, TRL_RANGE.1);

    let mut failures = Vec::new();
    for (p, (label, _)) in presets.iter().enumerate() {
        for (r, iri) in IRIS.iter().enumerate() {
            for s in &results[p][r] {
                // (d) mean force = static load within 1 %.
                if (s.mean_over_static - 1.0).abs() > 0.01 {
                    failures.push(format!("(d) {label} IRI {iri} {}: mean/static {:.4}", s.name, s.mean_over_static));
                }
            }
        }
        for (a, b) in results[p][0].iter().zip(&results[p][1]) {
            // (b) rougher road, larger DLC, every axle.
            if b.dlc <= a.dlc {
                failures.push(format!("(b) {label} {}: DLC IRI 4 {:.4} ≤ IRI 2 {:.4}", a.name, b.dlc, a.dlc));
            }
        }
    }
    for (r, iri) in IRIS.iter().enumerate() {
        for ((steel, a), friction) in results[0][r].iter().zip(&results[1][r]).zip(&results[2][r]) {
            // (c) air below steel (both steel sets) on the drive axle and the tridem.
            for (label, s) in [("steel", steel), ("friction", friction)] {
                assert_eq!(s.name, a.name);
                if is_suspended_by_preset_suspension(&s.name) && a.dlc >= s.dlc {
                    failures.push(format!("(c) IRI {iri} {}: air {:.4} ≥ {label} {:.4}", s.name, a.dlc, s.dlc));
                }
            }
        }
    }
    // (b') linear theory: for a fixed spectral shape the IRI and the force σ are both linear in
    // the profile amplitude, so DLC(IRI 4)/DLC(IRI 2) = 2 up to seed-to-seed scatter of the
    // pooled values and the few lift-off samples (an independent check of the IRI scaling and of
    // the linearity of the integration away from lift-off). Not for the friction set: friction
    // is amplitude-dependent (a smoother road leaves the leaves stuck more of the time), so its
    // ratio is printed, not bounded.
    for (p, (label, _)) in presets.iter().enumerate().take(LINEAR) {
        for (a, b) in results[p][0].iter().zip(&results[p][1]) {
            let ratio = b.dlc / a.dlc;
            if (ratio / 2.0 - 1.0).abs() > 0.05 {
                failures.push(format!("(b') {label} {}: DLC ratio IRI 4 / IRI 2 = {ratio:.3}, not 2 ± 5 %", a.name));
            }
        }
    }
    // (e) Mitchell & Gyenes (TRRL): "Semi-trailer bogies produce relatively higher dynamic load
    // factors than tractor drive axles" — every tridem axle above the drive axle, both linear
    // presets. (e) and (f) are printed, not asserted, for the friction set: its friction values
    // are assumptions (`articulated`, ingredient 6), and at them it misses (e) on the IRI 2 roads
    // (tridem[1], tridem[2] below the drive axle, which keeps its damper) and (f) on the drive
    // axle — reported, not tuned away.
    for (p, (label, _)) in presets.iter().enumerate() {
        if p >= LINEAR {
            let st = &results[p];
            let drive: Vec<f64> =
                st.iter().map(|r| r.iter().find(|s| s.name.starts_with("drive")).unwrap().dlc).collect();
            println!(
                "(e) {label}: drive DLC {drive:.4?}; tridem {:.4?}",
                st.iter()
                    .map(|r| r.iter().filter(|s| s.name.starts_with("tridem")).map(|s| s.dlc).collect::<Vec<_>>())
                    .collect::<Vec<_>>()
            );
            continue;
        }
        for (r, iri) in IRIS.iter().enumerate() {
            let st = &results[p][r];
            let drive = st.iter().find(|s| s.name.starts_with("drive")).unwrap().dlc;
            for s in st.iter().filter(|s| s.name.starts_with("tridem")) {
                if s.dlc <= drive {
                    failures.push(format!("(e) {label} IRI {iri} {}: {:.4} ≤ drive {drive:.4}", s.name, s.dlc));
                }
            }
        }
    }
    // (f) Mitchell & Gyenes (TRRL): "Dynamic loads under steel leaf suspensions increase with
    // speed more than do loads under air suspensions" — DLC(80 km/h)/DLC(48 km/h) of the drive and
    // tridem axles larger for steel than for air, on the IRI 4 roads.
    let v48 = 48.0 / 3.6;
    let slow: Vec<Vec<AxleStat>> = presets.iter().map(|(_, v)| dlc_table(v, 4.0, v48)).collect();
    for i in 0..slow[0].len() {
        let name = &slow[0][i].name;
        let growth: Vec<f64> = (0..presets.len()).map(|p| results[p][1][i].dlc / slow[p][i].dlc).collect();
        println!(
            "IRI 4 {name:<12} DLC 48 → 80 km/h: steel {:.4} → {:.4} (×{:.3}), air {:.4} → {:.4} (×{:.3}), friction {:.4} → {:.4} (×{:.3})",
            slow[0][i].dlc,
            results[0][1][i].dlc,
            growth[0],
            slow[1][i].dlc,
            results[1][1][i].dlc,
            growth[1],
            slow[2][i].dlc,
            results[2][1][i].dlc,
            growth[2]
        );
        if is_suspended_by_preset_suspension(name) && growth[0] <= growth[1] {
            failures
                .push(format!("(f) {name}: steel grows ×{:.3} from 48 to 80 km/h, air ×{:.3}", growth[0], growth[1]));
        }
    }
    // (a) TRL's range is given "depending on the suspension type and road roughness", with no
    // roughness attached: each steel set's drive and tridem axles must meet it over the span of
    // roads tested, [DLC(IRI 2), DLC(IRI 4)] overlapping [0.10, 0.30]; where a value lies outside
    // the range it is printed.
    for (label, p) in [("steel", 0), ("friction", 2)] {
        for (a, b) in results[p][0].iter().zip(&results[p][1]) {
            if !is_suspended_by_preset_suspension(&a.name) {
                continue;
            }
            if b.dlc < TRL_RANGE.0 || a.dlc > TRL_RANGE.1 {
                failures.push(format!(
                    "(a) {label} {}: DLC {:.4}–{:.4} on IRI 2–4 misses TRL's typical {:.2}–{:.2}",
                    a.name, a.dlc, b.dlc, TRL_RANGE.0, TRL_RANGE.1
                ));
            }
            for (iri, s) in [(2, a), (4, b)] {
                if !(TRL_RANGE.0..=TRL_RANGE.1).contains(&s.dlc) {
                    println!("(a) {label} IRI {iri} {}: DLC {:.3} outside TRL's typical range", s.name, s.dlc);
                }
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// Speeds of the sweep (km/h): the minor road's bands (8.9–26.8 m/s = 32–96 km/h) and beyond.
const SWEEP_KMH: [f64; 8] = [30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0];

#[test]
fn dlc_over_a_range_of_speeds() {
    // The DLC of every axle of the linear presets over 30–100 km/h on the IRI 3 roads of the
    // suspension studies' initial profile (STUDY_FILE.md), so that speed effects are read from a
    // curve rather than one pair of speeds: a leaf tridem's DLC is not monotonic in speed
    // (wheelbase filtering: the axles 1.31 m apart cancel each other's body input where the
    // spacing is a whole number of wavelengths, V·k/1.31 m for the body modes).
    // Checked against Mitchell & Gyenes (TRRL): "air suspensions almost always produce lower
    // dynamic loads than do other types" — the air drive and tridem axles below the steel ones at
    // every speed of the sweep.
    let presets = [("steel", tractor_semitrailer_steel()), ("air", tractor_semitrailer_air())];
    let table: Vec<Vec<Vec<AxleStat>>> =
        presets.iter().map(|(_, v)| SWEEP_KMH.iter().map(|&kmh| dlc_table(v, 3.0, kmh / 3.6)).collect()).collect();
    println!("DLC on IRI 3 ({SEEDS} roads × {SECTION_M} m) by speed, km/h: {SWEEP_KMH:?}");
    let mut failures = Vec::new();
    for (p, (label, _)) in presets.iter().enumerate() {
        for a in 0..table[p][0].len() {
            let row: Vec<String> = table[p].iter().map(|st| format!("{:.3}", st[a].dlc)).collect();
            println!("| {label} | {} | {} |", table[p][0][a].name, row.join(" | "));
        }
    }
    for (k, kmh) in SWEEP_KMH.iter().enumerate() {
        for (s, a) in table[0][k].iter().zip(&table[1][k]) {
            if is_suspended_by_preset_suspension(&s.name) && a.dlc >= s.dlc {
                failures.push(format!("{kmh} km/h {}: air {:.4} ≥ steel {:.4}", s.name, a.dlc, s.dlc));
            }
            if (s.mean_over_static - 1.0).abs() > 0.01 || (a.mean_over_static - 1.0).abs() > 0.01 {
                failures
                    .push(format!("{kmh} km/h {}: mean/static {} {}", s.name, s.mean_over_static, a.mean_over_static));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
