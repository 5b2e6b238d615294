//! `wlppm vehicle modes` and [`wlppm::vehicle::modes`] against hand-derived closed forms (issue 27).
//!
//! Oracles:
//! - **quarter-car**: the undamped frequencies are the roots of
//!   `m_s m_u ω⁴ − (m_s(k_s + k_t) + k_s m_u) ω² + k_s k_t = 0`, and the damped eigenvalues the
//!   roots of the characteristic quartic of `det(λ²M + λC + K) = 0`,
//!   `m_s m_u λ⁴ + (c_s(m_s + m_u) + c_t m_s) λ³ + (m_s(k_s + k_t) + k_s m_u + c_s c_t) λ² +
//!   (c_s k_t + k_s c_t) λ + k_s k_t = 0`, expanded by hand and solved here by Durand–Kerner
//!   iteration (no eigen-solver);
//! - **two-axle rigid vehicle** with dynamic index `I/(m a b) = 1` (a, b: the centre of gravity's
//!   distances to the front and rear axles): its kinetic energy separates into `½(m b/L) ż_f² +
//!   ½(m a/L) ż_r²` in the end displacements, so the vehicle is exactly two independent
//!   quarter-cars with sprung masses `m b/L` (front) and `m a/L` (rear) — four modes from the two
//!   quartics above;
//! - **tandem/tridem relative modes** of a load-sharing group: `Σ u_i = 0` leaves the suspension
//!   undeflected, so each such mode is the axle on its tyre alone: `ω = √(k_t/m_u)`,
//!   `ζ = c_t/(2√(k_t m_u))` (`N − 1` of them).

use std::process::{Command, Output};

use nalgebra::Complex;
use wlppm::vehicle::articulated::{tractor_semitrailer_air, tractor_semitrailer_steel};
use wlppm::vehicle::modes::{vehicle_modes, ModeKind, VehicleMode};
use wlppm::vehicle::{Arrangement, AxleGroup, Body, PitchPlaneVehicle, QuarterCar, Tyre};

const TAU: f64 = std::f64::consts::TAU;

/// Roots of Σ a_k λ^k (a[0] constant term) by Durand–Kerner iteration.
fn roots(a: &[f64]) -> Vec<Complex<f64>> {
    let deg = a.len() - 1;
    let lead = a[deg];
    let p = |z: Complex<f64>| a.iter().rev().fold(Complex::new(0.0, 0.0), |acc, &c| acc * z + c / lead);
    let scale = a[0].abs().powf(1.0 / deg as f64) / lead.abs().powf(1.0 / deg as f64);
    let mut z: Vec<Complex<f64>> =
        (0..deg).map(|k| Complex::from_polar(scale, 0.4 + TAU * k as f64 / deg as f64)).collect();
    for _ in 0..2000 {
        let prev = z.clone();
        for i in 0..deg {
            let den = (0..deg).filter(|&j| j != i).fold(Complex::new(1.0, 0.0), |acc, j| acc * (z[i] - z[j]));
            let step = p(z[i]) / den;
            z[i] -= step;
        }
        if z.iter().zip(&prev).all(|(a, b)| (a - b).norm() <= 1e-15 * a.norm()) {
            break;
        }
    }
    z
}

/// Closed-form modes of a quarter-car: (undamped Hz, damped Hz, ζ), body first.
fn quarter_car_closed_form(ms: f64, mu: f64, ks: f64, cs: f64, kt: f64, ct: f64) -> Vec<(f64, f64, f64)> {
    let (a, b, c) = (ms * mu, ms * (ks + kt) + ks * mu, ks * kt);
    let disc = (b * b - 4.0 * a * c).sqrt();
    let w2 = [(b - disc) / (2.0 * a), (b + disc) / (2.0 * a)];
    let quartic = [ks * kt, cs * kt + ks * ct, ms * (ks + kt) + ks * mu + cs * ct, cs * (ms + mu) + ct * ms, ms * mu];
    let mut pairs: Vec<Complex<f64>> = roots(&quartic).into_iter().filter(|z| z.im > 0.0).collect();
    assert_eq!(pairs.len(), 2, "two underdamped modes expected");
    pairs.sort_by(|x, y| x.norm().total_cmp(&y.norm()));
    w2.iter().zip(&pairs).map(|(w2, l)| (w2.sqrt() / TAU, l.im / TAU, -l.re / l.norm())).collect()
}

fn check(modes: &[VehicleMode], expect: &[(f64, f64, f64)], label: &str) {
    assert_eq!(modes.len(), expect.len(), "{label}");
    for (m, &(f, fd, z)) in modes.iter().zip(expect) {
        println!(
            "{label}: f {:.6}/{f:.6} Hz, f_d {:.6}/{fd:.6} Hz, ζ {:.6}/{z:.6} — {}",
            m.frequency_hz, m.damped_frequency_hz, m.damping_ratio, m.description
        );
        assert!((m.frequency_hz / f - 1.0).abs() < 1e-9, "{label}: f {} vs {f}", m.frequency_hz);
        assert!((m.damped_frequency_hz / fd - 1.0).abs() < 1e-7, "{label}: f_d {} vs {fd}", m.damped_frequency_hz);
        assert!((m.damping_ratio - z).abs() < 1e-7, "{label}: ζ {} vs {z}", m.damping_ratio);
    }
}

#[test]
fn quarter_car_modes_match_the_closed_form() {
    let damped_tyre = QuarterCar { tyre_damping_ns_per_m: 2e3, ..QuarterCar::steel() };
    for (label, car) in
        [("steel", QuarterCar::steel()), ("air", QuarterCar::air()), ("steel, c_t 2 kN·s/m", damped_tyre)]
    {
        let modes = vehicle_modes(&PitchPlaneVehicle::from_quarter_car(&car)).unwrap();
        let expect = quarter_car_closed_form(
            car.sprung_mass_kg,
            car.unsprung_mass_kg,
            car.suspension_stiffness_n_per_m,
            car.suspension_damping_ns_per_m,
            car.tyre_stiffness_n_per_m,
            car.tyre_damping_ns_per_m,
        );
        check(&modes, &expect, label);
        assert_eq!(modes[0].kind, ModeKind::BodyBounce, "{label}");
        assert_eq!(modes[1].kind, ModeKind::AxleHop, "{label}");
        // One degree of freedom each: the modal ratio is the exact one of a single mode only when
        // the modes do not couple through C; here it must at least lie close.
        assert!((modes[0].modal_damping_ratio / modes[0].damping_ratio - 1.0).abs() < 0.05, "{label}");
    }
}

#[test]
fn two_axle_rigid_vehicle_with_dynamic_index_one_is_two_quarter_cars() {
    // m = 6000 kg, centre of gravity a = 1.5 m behind the front axle, b = 2.5 m ahead of the
    // rear one (L = 4 m), I = m a b: front and rear quarter-cars of 3750 and 2250 kg.
    let (m, a, b) = (6000.0, 1.5, 2.5);
    let l = a + b;
    let axle = |name: &str, pos: f64, mu: f64, ks: f64, cs: f64, kt: f64, ct: f64| AxleGroup {
        name: name.into(),
        body: "truck".into(),
        arrangement: Arrangement::Independent,
        positions_m: vec![pos],
        unsprung_mass_kg: mu,
        suspension_stiffness_n_per_m: ks,
        suspension_damping_ns_per_m: cs,
        tyre_stiffness_n_per_m: kt,
        tyre_damping_ns_per_m: ct,
        tyre: Tyre::single(),
        friction: None,
    };
    let v = PitchPlaneVehicle {
        bodies: vec![Body {
            name: "truck".into(),
            mass_kg: m,
            pitch_inertia_kg_m2: m * a * b,
            cg_m: a,
            front_m: -1.0,
            rear_m: 5.5,
        }],
        couplings: vec![],
        axle_groups: vec![
            axle("front", 0.0, 350.0, 0.5e6, 8e3, 1.0e6, 1e3),
            axle("rear", l, 600.0, 1.2e6, 14e3, 2.0e6, 2e3),
        ],
    };
    let modes = vehicle_modes(&v).unwrap();
    let mut expect = quarter_car_closed_form(m * b / l, 350.0, 0.5e6, 8e3, 1.0e6, 1e3);
    expect.extend(quarter_car_closed_form(m * a / l, 600.0, 1.2e6, 14e3, 2.0e6, 2e3));
    expect.sort_by(|x, y| x.0.total_cmp(&y.0));
    check(&modes, &expect, "two-axle, I = m·a·b");
    let kinds: Vec<ModeKind> = modes.iter().map(|m| m.kind).collect();
    assert!(kinds[..2].iter().all(|k| matches!(k, ModeKind::BodyBounce | ModeKind::BodyPitch)), "{kinds:?}");
    assert_eq!(&kinds[2..], &[ModeKind::AxleHop, ModeKind::AxleHop]);
}

#[test]
fn tridem_relative_modes_ride_on_the_tyres_alone() {
    // Oracle: ω = √(k_t/m_u), ζ = c_t/(2√(k_t m_u)) for the N − 1 = 2 relative modes of the steel
    // preset's load-sharing tridem (equalising rockers: every leaf on the mean deflection).
    let v = tractor_semitrailer_steel();
    let g = v.axle_groups.iter().find(|g| g.name == "tridem").unwrap();
    assert_eq!(g.arrangement, Arrangement::LoadSharing);
    let (kt, ct, mu) = (g.tyre_stiffness_n_per_m, g.tyre_damping_ns_per_m, g.unsprung_mass_kg);
    let (f, zeta) = ((kt / mu).sqrt() / TAU, ct / (2.0 * (kt * mu).sqrt()));
    let modes = vehicle_modes(&v).unwrap();
    let rel: Vec<&VehicleMode> = modes.iter().filter(|m| m.kind == ModeKind::GroupRelative).collect();
    assert_eq!(rel.len(), 2, "{modes:#?}");
    for m in rel {
        assert_eq!(m.part, "tridem");
        assert!((m.frequency_hz / f - 1.0).abs() < 1e-9, "{} vs {f}", m.frequency_hz);
        assert!((m.damping_ratio - zeta).abs() < 1e-9, "{} vs {zeta}", m.damping_ratio);
        assert!((m.modal_damping_ratio - zeta).abs() < 1e-9, "{} vs {zeta}", m.modal_damping_ratio);
        assert!((m.damped_frequency_hz / (f * (1.0 - zeta * zeta).sqrt()) - 1.0).abs() < 1e-9);
    }
    // Without tyre damping they are undamped (nothing else acts on them).
    let mut bare = v.clone();
    bare.axle_groups.iter_mut().for_each(|g| g.tyre_damping_ns_per_m = 0.0);
    let m = vehicle_modes(&bare).unwrap();
    assert!(m.iter().filter(|m| m.kind == ModeKind::GroupRelative).all(|m| m.damping_ratio.abs() < 1e-9));
}

fn wlppm(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wlppm")).args(args).output().expect("run wlppm")
}

fn json_modes(vehicle: &str) -> serde_json::Value {
    let o = wlppm(&["vehicle", "modes", vehicle, "--json"]);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("JSON output")
}

#[test]
fn modes_command_reports_the_presets_within_the_published_ranges() {
    // Issue 27's acceptance: steel — body modes 1.5–3.5 Hz, axle hop 8–16 Hz with the cited tyre,
    // the tridem's relative modes damped only by the tyres (ζ < 0.05); air — the semitrailer's
    // body modes (on the air bags) 1–2 Hz. The tractor's body mode of the air preset rides on the
    // leaf steer axle shared with the steel preset and is printed, not bounded (RESULTS.md).
    for preset in ["tractor-semitrailer-steel", "tractor-semitrailer-air"] {
        let v = json_modes(preset);
        let modes = v["modes"].as_array().unwrap();
        assert_eq!(modes.len(), 8, "{preset}");
        // The command prints what the library computes.
        let lib = vehicle_modes(&wlppm::vehicle::articulated::preset(preset).unwrap()).unwrap();
        for (j, m) in modes.iter().zip(&lib) {
            // (JSON parsing may round the last bit.)
            assert!((j["frequency_hz"].as_f64().unwrap() / m.frequency_hz - 1.0).abs() < 1e-14);
            assert_eq!(j["description"].as_str().unwrap(), m.description);
        }
        for m in modes {
            let (f, zeta, kind, part) = (
                m["frequency_hz"].as_f64().unwrap(),
                m["damping_ratio"].as_f64().unwrap(),
                m["kind"].as_str().unwrap(),
                m["part"].as_str().unwrap(),
            );
            println!("{preset}: {f:.3} Hz, ζ {zeta:.3}, {kind} {part}");
            match kind {
                "body-bounce" | "body-pitch" if preset.ends_with("steel") => assert!((1.5..=3.5).contains(&f)),
                "body-bounce" | "body-pitch" if part == "semitrailer" => assert!((1.0..=2.0).contains(&f), "{f}"),
                "axle-hop" | "group-relative" => assert!((8.0..=16.0).contains(&f), "{preset} {part} {f}"),
                _ => {}
            }
            if kind == "group-relative" && preset.ends_with("steel") {
                assert!(zeta > 0.0 && zeta < 0.05, "{zeta}");
            }
        }
        assert_eq!(v["axles"].as_array().unwrap().len(), 5);
    }
    // The two presets differ in what they should.
    assert!(tractor_semitrailer_air().axle_groups[2].arrangement == Arrangement::Independent);
}

#[test]
fn modes_command_reads_a_model_file_and_rejects_unknown_names() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("qc.toml");
    std::fs::write(
        &path,
        r#"
[[bodies]]
name = "body"
mass_kg = 4500.0
pitch_inertia_kg_m2 = 1.0
cg_m = 0.0
front_m = -1.0
rear_m = 1.0

[[axle_groups]]
name = "axle"
body = "body"
arrangement = "independent"
positions_m = [0.0]
unsprung_mass_kg = 500.0
suspension_stiffness_n_per_m = 1.6e6
suspension_damping_ns_per_m = 15e3
tyre_stiffness_n_per_m = 3.5e6
"#,
    )
    .unwrap();
    let from_file = json_modes(path.to_str().unwrap());
    let preset = json_modes("quarter-car-steel");
    assert_eq!(from_file["modes"], preset["modes"]);
    let o = wlppm(&["vehicle", "modes", "tractor-semitrailer-steal"]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("tractor-semitrailer-steel") && e.contains("preset"), "{e}");
    std::fs::write(&path, "[[bodies]]\nname = 3\n").unwrap();
    let o = wlppm(&["vehicle", "modes", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("qc.toml"));
}
