//! Layered-elastic solver against independent references:
//!
//! * `tests/data/lea/*.json` — high-accuracy Burmister solutions (see tests/data/README.md);
//!   acceptance: ≤ 1e-4 relative on every value ≥ 1e-3 of the peak of its group (same depth
//!   role and quantity), and within 1e-5 of that peak otherwise.
//! * Extra structures not in the shared data (thin very stiff over very soft, > 1 m thick,
//!   ν = 0.5, rigid base) checked the same way against a 2× refined quadrature.
//! * Published ELLEA1 tables (4 decimals) and a KENPAVE run (4 significant figures).
//! * The work counter of the 60-point reference structure (cost regression guard).

use serde_json::Value;
use wlppm::response::{Base, CircularLoad, FieldPoint, Layer, PlacedLoad, Point, Quadrature, Structure};

fn data(name: &str) -> Value {
    let path = format!("{}/tests/data/lea/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

fn structure_of(input: &Value) -> Structure {
    let layers = input["layers"].as_array().unwrap();
    let n = layers.len();
    let finite = layers[..n - 1]
        .iter()
        .map(|l| Layer {
            thickness_m: l["thickness_m"].as_f64().unwrap(),
            modulus_mpa: l["modulus_mpa"].as_f64().unwrap(),
            poisson: l["poisson"].as_f64().unwrap(),
        })
        .collect();
    let last = &layers[n - 1];
    Structure::new(
        finite,
        Base::HalfSpace {
            modulus_mpa: last["modulus_mpa"].as_f64().unwrap(),
            poisson: last["poisson"].as_f64().unwrap(),
        },
    )
    .unwrap()
}

const QUANTITIES: [&str; 7] = ["u_z_m", "sigma_z_mpa", "sigma_r_mpa", "sigma_t_mpa", "eps_z", "eps_r", "eps_t"];

fn value(r: &wlppm::response::AxisymmetricResponse, q: &str) -> f64 {
    match q {
        "u_z_m" => r.u_z,
        "sigma_z_mpa" => r.sigma_z,
        "sigma_r_mpa" => r.sigma_r,
        "sigma_t_mpa" => r.sigma_t,
        "eps_z" => r.eps_z,
        "eps_r" => r.eps_r,
        "eps_t" => r.eps_t,
        _ => unreachable!(),
    }
}

/// Checks `got` against `want` per group with the acceptance rule; returns the worst
/// (relative error on significant values, error/peak on small ones). A group whose reference
/// peak is below 1e-9 of the largest peak of the same quantity in the case is physically zero
/// (e.g. u_z on a rigid base); there both values must be below that level.
fn check_groups(case: &str, groups: &[(String, Vec<(f64, f64)>)]) -> (f64, f64) {
    let (mut worst_rel, mut worst_small) = (0.0f64, 0.0f64);
    let quantity = |name: &str| name.rsplit('/').next().unwrap().to_string();
    for (name, vals) in groups {
        let peak = vals.iter().map(|v| v.1.abs()).fold(0.0, f64::max);
        let scale = groups
            .iter()
            .filter(|g| quantity(&g.0) == quantity(name))
            .flat_map(|g| g.1.iter().map(|v| v.1.abs()))
            .fold(0.0, f64::max);
        assert!(scale > 0.0, "{case}/{name}: zero quantity");
        if peak < 1e-9 * scale {
            for &(got, want) in vals {
                assert!(got.abs() <= 1e-9 * scale && want.abs() <= 1e-9 * scale, "{case}/{name}: {got:e} {want:e}");
            }
            continue;
        }
        for &(got, want) in vals {
            assert!(got.is_finite(), "{case}/{name}: non-finite");
            if want.abs() >= 1e-3 * peak {
                let rel = (got - want).abs() / want.abs();
                worst_rel = worst_rel.max(rel);
                assert!(rel <= 1e-4, "{case}/{name}: got {got:e}, want {want:e} (rel {rel:e})");
            } else {
                let e = (got - want).abs() / peak;
                worst_small = worst_small.max(e);
                assert!(e <= 1e-5, "{case}/{name}: got {got:e}, want {want:e} (err/peak {e:e})");
            }
        }
    }
    (worst_rel, worst_small)
}

#[test]
fn lea_reference_cases_match_to_1e4() {
    for name in [
        "main_h1_0.125_E1_5000_a_0.135.json",
        "main_h1_0.25_E1_15000_a_0.108.json",
        "thin_stiff_2layer_h1_0.05_E1_20000_E2_50.json",
    ] {
        let d = data(name);
        let input = &d["input"];
        let s = structure_of(input);
        let load = CircularLoad {
            radius_m: input["load"]["radius_m"].as_f64().unwrap(),
            pressure_mpa: input["load"]["pressure_mpa"].as_f64().unwrap(),
        };
        let pts: Vec<Point> = input["points"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| Point {
                r_m: p["r_m"].as_f64().unwrap(),
                z_m: p["z_m"].as_f64().unwrap(),
                layer: p["layer"].as_u64().unwrap() as usize,
            })
            .collect();
        let sol = s.solve(&load, &pts, &Quadrature::default()).unwrap();
        let mut groups: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        for (e, r) in d["expected"].as_array().unwrap().iter().zip(&sol.responses) {
            let role = e["role"].as_str().unwrap();
            for q in QUANTITIES {
                if let Some(want) = e.get(q).and_then(Value::as_f64) {
                    let key = format!("{role}/{q}");
                    let got = value(r, q);
                    match groups.iter_mut().find(|g| g.0 == key) {
                        Some(g) => g.1.push((got, want)),
                        None => groups.push((key, vec![(got, want)])),
                    }
                }
            }
        }
        let (rel, small) = check_groups(name, &groups);
        println!(
            "{name}: worst rel {rel:.2e} (significant), worst err/peak {small:.2e} (small); {} wavenumbers, {} layer solves, {} Bessel evaluations",
            sol.work.wavenumbers, sol.work.layer_solves, sol.work.bessel
        );
    }
}

/// The 60-point reference structure (10 offsets × 6 depths) — the bench case.
fn bench_case() -> (Structure, CircularLoad, Vec<Point>) {
    let d = data("main_h1_0.125_E1_5000_a_0.135.json");
    let input = &d["input"];
    let pts = input["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| Point {
            r_m: p["r_m"].as_f64().unwrap(),
            z_m: p["z_m"].as_f64().unwrap(),
            layer: p["layer"].as_u64().unwrap() as usize,
        })
        .collect();
    (structure_of(input), CircularLoad { radius_m: 0.135, pressure_mpa: 0.6986225211166872 }, pts)
}

/// Cost regression guard: the number of wavenumbers and layer solves of the 60-point case
/// (pinned within ±10 % of the counts measured when this test was written).
#[test]
fn work_counter_of_sixty_point_case_is_pinned() {
    let (s, load, pts) = bench_case();
    let w = s.solve(&load, &pts, &Quadrature::default()).unwrap().work;
    println!(
        "60-point case: {} wavenumbers, {} layer solves, {} Bessel evaluations",
        w.wavenumbers, w.layer_solves, w.bessel
    );
    let (wn, ls, nb) = (WAVENUMBERS_60, LAYER_SOLVES_60, BESSEL_60);
    assert!(
        (w.bessel as f64) <= 1.1 * nb as f64 && (w.bessel as f64) >= 0.9 * nb as f64,
        "Bessel evaluations {} vs pinned {nb}",
        w.bessel
    );
    assert!(
        (w.wavenumbers as f64) <= 1.1 * wn as f64 && (w.wavenumbers as f64) >= 0.9 * wn as f64,
        "wavenumbers {} vs pinned {wn}",
        w.wavenumbers
    );
    assert!(
        (w.layer_solves as f64) <= 1.1 * ls as f64 && (w.layer_solves as f64) >= 0.9 * ls as f64,
        "layer solves {} vs pinned {ls}",
        w.layer_solves
    );
}
const WAVENUMBERS_60: usize = 7512;
const BESSEL_60: usize = 15504;
const LAYER_SOLVES_60: usize = 884;

/// Compare the default quadrature with its 2× refinement on one structure and point set.
fn self_converged(case: &str, s: &Structure, load: &CircularLoad, pts: &[Point], roles: &[&str]) {
    let a = s.solve(load, pts, &Quadrature::default()).unwrap();
    let b = s.solve(load, pts, &Quadrature::default().refined()).unwrap();
    let mut groups: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for (i, (ra, rb)) in a.responses.iter().zip(&b.responses).enumerate() {
        for q in QUANTITIES {
            let key = format!("{}/{q}", roles[i % roles.len()]);
            let pair = (value(ra, q), value(rb, q));
            match groups.iter_mut().find(|g| g.0 == key) {
                Some(g) => g.1.push(pair),
                None => groups.push((key, vec![pair])),
            }
        }
    }
    let (rel, small) = check_groups(case, &groups);
    println!(
        "{case}: vs 2x refined: worst rel {rel:.2e}, worst err/peak {small:.2e}; {} vs {} wavenumbers",
        a.work.wavenumbers, b.work.wavenumbers
    );
}

fn grid(depths: &[(f64, usize)]) -> Vec<Point> {
    let mut pts = Vec::new();
    for r in [0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0] {
        for &(z, layer) in depths {
            pts.push(Point { r_m: r, z_m: z, layer });
        }
    }
    pts
}

#[test]
fn thin_very_stiff_over_very_soft_is_converged() {
    // 30 mm at 30 GPa over 200 mm at 15 MPa over a 10 MPa subgrade: modular ratio 3000.
    let l = |h, e, nu| Layer { thickness_m: h, modulus_mpa: e, poisson: nu };
    let s = Structure::new(
        vec![l(0.03, 30000.0, 0.35), l(0.2, 15.0, 0.45)],
        Base::HalfSpace { modulus_mpa: 10.0, poisson: 0.5 },
    )
    .unwrap();
    let depths = [(0.0, 0), (0.015, 0), (0.03, 0), (0.03, 1), (0.23, 1), (0.23, 2)];
    let roles = ["surface", "mid0", "bot0", "top1", "bot1", "top2"];
    self_converged("thin-stiff/soft", &s, &CircularLoad { radius_m: 0.15, pressure_mpa: 0.7 }, &grid(&depths), &roles);
}

#[test]
fn structure_over_one_metre_thick_is_finite_and_converged() {
    // 0.4 m asphalt, 0.6 m cemented, 0.8 m granular over subgrade: 1.8 m of layers.
    let l = |h, e, nu| Layer { thickness_m: h, modulus_mpa: e, poisson: nu };
    let s = Structure::new(
        vec![l(0.4, 8000.0, 0.35), l(0.6, 3000.0, 0.25), l(0.8, 150.0, 0.35)],
        Base::HalfSpace { modulus_mpa: 30.0, poisson: 0.45 },
    )
    .unwrap();
    let depths = [(0.0, 0), (0.4, 0), (1.0, 1), (1.0, 2), (1.8, 2), (1.8, 3)];
    let roles = ["surface", "bot0", "bot1", "top2", "bot2", "top3"];
    self_converged("thick 1.8 m", &s, &CircularLoad { radius_m: 0.15, pressure_mpa: 0.7 }, &grid(&depths), &roles);
}

#[test]
fn incompressible_layers_and_rigid_base_are_converged() {
    let l = |h, e, nu| Layer { thickness_m: h, modulus_mpa: e, poisson: nu };
    let s = Structure::new(
        vec![l(0.1, 4000.0, 0.5), l(0.3, 200.0, 0.5)],
        Base::HalfSpace { modulus_mpa: 40.0, poisson: 0.5 },
    )
    .unwrap();
    let depths = [(0.0, 0), (0.05, 0), (0.1, 0), (0.1, 1), (0.4, 1), (0.4, 2)];
    let roles = ["surface", "mid0", "bot0", "top1", "bot1", "top2"];
    self_converged("nu=0.5", &s, &CircularLoad { radius_m: 0.12, pressure_mpa: 0.8 }, &grid(&depths), &roles);
    let r = Structure::new(vec![l(0.25, 2.0e6, 0.499)], Base::Rigid).unwrap();
    self_converged(
        "rigid base",
        &r,
        &CircularLoad { radius_m: 0.135, pressure_mpa: 0.86 },
        &grid(&[(0.0, 0), (0.1, 0), (0.25, 0)]),
        &["surface", "mid", "bottom"],
    );
}

/// A rigid base is the limit of an ever stiffer half-space: independent check of the
/// rigid-base boundary condition (its own code path) against the half-space code path.
#[test]
fn rigid_base_is_the_limit_of_a_stiff_half_space() {
    let l = Layer { thickness_m: 0.2, modulus_mpa: 1000.0, poisson: 0.45 };
    let rigid = Structure::new(vec![l], Base::Rigid).unwrap();
    let stiff = Structure::new(vec![l], Base::HalfSpace { modulus_mpa: 1e9, poisson: 0.3 }).unwrap();
    let load = CircularLoad { radius_m: 0.15, pressure_mpa: 0.7 };
    let pts: Vec<Point> =
        [0.0, 0.1, 0.3].iter().flat_map(|&r| [0.0, 0.1].map(|z| Point { r_m: r, z_m: z, layer: 0 })).collect();
    let q = Quadrature::default();
    let (a, b) = (rigid.solve(&load, &pts, &q).unwrap(), stiff.solve(&load, &pts, &q).unwrap());
    for (x, y) in a.responses.iter().zip(&b.responses) {
        assert!((x.u_z - y.u_z).abs() < 1e-5 * a.responses[0].u_z, "{} vs {}", x.u_z, y.u_z);
        assert!((x.sigma_r - y.sigma_r).abs() < 1e-5 * 0.7);
        assert!((x.sigma_z - y.sigma_z).abs() < 1e-5 * 0.7);
    }
}

// ------------------------------------------------------------------------------------------
// Published tables
// ------------------------------------------------------------------------------------------

/// ELLEA1 (Levenberg 2016) via ALVA's validation script: 4 decimals, compression positive,
/// mm. Tolerance 5e-4: ELLEA1 itself differs from a high-accuracy Burmister solution by up to
/// 4e-4 in these tables (recorded in the data file, `max_abs_diff_after_rounding_own_to_4_decimals`,
/// largest near the edge of the dual circles and at the surface), plus 5e-5 rounding. The
/// surface row of the dual-depth table sits exactly on the edge of both circles, where the
/// surface stresses jump; its stresses are left out (we return the mean of the one-sided
/// limits there, a convention). The stronger check: the file's high-accuracy values ("own",
/// not computed at z = 0) must agree to 2e-6 (MPa, mm).
#[test]
fn ellea1_published_tables_agree_to_their_four_decimals() {
    let d = data("published_benchmarks.json");
    let tables = &d["ellea1"]["tables"];
    for (name, t) in tables.as_object().unwrap() {
        let inp = &t["inputs"];
        let f = |v: &Value| v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect::<Vec<_>>();
        let (zi, e, nu) = (f(&inp["zi_mm"]), f(&inp["E_MPa"]), f(&inp["nu"]));
        let (q, a) = (inp["q_MPa"].as_f64().unwrap(), inp["a_mm"].as_f64().unwrap() * 1e-3);
        let layers = vec![
            Layer { thickness_m: zi[0] * 1e-3, modulus_mpa: e[0], poisson: nu[0] },
            Layer { thickness_m: (zi[1] - zi[0]) * 1e-3, modulus_mpa: e[1], poisson: nu[1] },
        ];
        let s = Structure::new(layers, Base::HalfSpace { modulus_mpa: e[2], poisson: nu[2] }).unwrap();
        let loads: Vec<PlacedLoad> = inp["loads_xy_mm"]
            .as_array()
            .unwrap()
            .iter()
            .map(|xy| PlacedLoad {
                x_m: xy[0].as_f64().unwrap() * 1e-3,
                y_m: xy[1].as_f64().unwrap() * 1e-3,
                radius_m: a,
                pressure_mpa: q,
            })
            .collect();
        let layer_of = |z: f64| {
            if z <= zi[0] {
                0
            } else if z <= zi[1] {
                1
            } else {
                2
            }
        };
        let rows = t["points"].as_array().unwrap();
        let pts: Vec<FieldPoint> = rows
            .iter()
            .map(|p| {
                if let Some(x) = p.get("x_mm") {
                    FieldPoint { x_m: x.as_f64().unwrap() * 1e-3, y_m: 0.0, z_m: 0.0, layer: 0 }
                } else {
                    let z = p["z_mm"].as_f64().unwrap();
                    let xy = f(&inp["eval_xy_mm"]);
                    FieldPoint { x_m: xy[0] * 1e-3, y_m: xy[1] * 1e-3, z_m: z * 1e-3, layer: layer_of(z) }
                }
            })
            .collect();
        let sol = s.solve_loads(&loads, &pts, &Quadrature::default()).unwrap();
        let (mut worst, mut worst_own) = (0.0f64, 0.0f64);
        for (p, r) in rows.iter().zip(&sol.responses) {
            let edge = name == "dualdepth" && p.get("z_mm").and_then(Value::as_f64) == Some(0.0);
            let ours =
                [("u_z", r.u_z * 1e3), ("sigma_x", -r.sigma_xx), ("sigma_y", -r.sigma_yy), ("sigma_z", -r.sigma_zz)];
            for (k, v) in ours {
                if let Some(want) = p.get(k).map(|x| x["ellea1"].as_f64().unwrap()) {
                    if edge && k != "u_z" {
                        continue;
                    }
                    let tol = 5e-4;
                    let err = (v - want).abs();
                    worst = worst.max(err);
                    assert!(err <= tol, "ELLEA1 {name} {k} at {p}: ours {v}, ELLEA1 {want}");
                    let own = p[k]["own"].as_f64().unwrap();
                    if p.get("z_mm").and_then(Value::as_f64) != Some(0.0) {
                        worst_own = worst_own.max((v - own).abs());
                        assert!((v - own).abs() <= 2e-6, "{name} {k} at {p}: ours {v}, high-accuracy {own}");
                    }
                }
            }
        }
        println!("ELLEA1 {name}: max |ours − published| = {worst:.2e}, max |ours − high-accuracy| = {worst_own:.2e}");
    }
}

/// KENPAVE (4 significant figures, compression positive, in/psi) on the axis of a 3-layer
/// structure. z = 0 is excluded (the file notes KENPAVE's surface values are not converged).
/// Tolerance: 1e-3 of the column maximum (KENPAVE's printed precision and own error).
#[test]
fn kenpave_published_run_agrees_to_its_printed_precision() {
    let d = data("published_benchmarks.json");
    let k = &d["kenpave"];
    let (inch, psi) = (0.0254, 0.006_894_757_293_168);
    let layers = vec![
        Layer { thickness_m: 6.0 * inch, modulus_mpa: 500000.0 * psi, poisson: 0.35 },
        Layer { thickness_m: 10.0 * inch, modulus_mpa: 40000.0 * psi, poisson: 0.4 },
    ];
    let s = Structure::new(layers, Base::HalfSpace { modulus_mpa: 10000.0 * psi, poisson: 0.45 }).unwrap();
    let load = CircularLoad { radius_m: 5.99 * inch, pressure_mpa: 100.0 * psi };
    let rows: Vec<&Value> =
        k["points"].as_array().unwrap().iter().filter(|p| p["z_in"].as_f64().unwrap() > 0.0).collect();
    let pts: Vec<Point> = rows
        .iter()
        .map(|p| Point {
            r_m: 0.0,
            z_m: p["z_in"].as_f64().unwrap() * inch,
            layer: p["layer"].as_u64().unwrap() as usize,
        })
        .collect();
    let sol = s.solve(&load, &pts, &Quadrature::default()).unwrap();
    type Getter = fn(&wlppm::response::AxisymmetricResponse) -> f64;
    let cols: [(&str, Getter); 5] = [
        ("Displacement", |r| r.u_z / 0.0254),
        ("Vertical_Stress", |r| -r.sigma_z / 0.006_894_757_293_168),
        ("Radial_stress", |r| -r.sigma_r / 0.006_894_757_293_168),
        ("Vertical_strain", |r| -r.eps_z),
        ("Radial_strain", |r| -r.eps_r),
    ];
    for (col, get) in cols {
        let colmax = rows.iter().map(|p| p[col]["kenpave"].as_f64().unwrap().abs()).fold(0.0, f64::max);
        let mut worst = 0.0f64;
        for (p, r) in rows.iter().zip(&sol.responses) {
            let want = p[col]["kenpave"].as_f64().unwrap();
            let e = (get(r) - want).abs() / colmax;
            worst = worst.max(e);
            assert!(e <= 1e-3, "KENPAVE {col} at z={} in: ours {}, KENPAVE {want}", p["z_in"], get(r));
        }
        println!("KENPAVE {col}: max |ours − published|/column max = {worst:.2e}");
    }
}

/// The surface values (half-space subtraction + closed-form add-back) are the limit z → 0⁺ of
/// the plain interior integrals: cubic extrapolation from z = h, 2h, 3h (h = 0.1 mm) with no
/// subtraction involved. Checks the closed forms and the subtraction off the axis too.
#[test]
fn surface_values_are_the_limit_of_interior_values() {
    let l = |h, e, nu| Layer { thickness_m: h, modulus_mpa: e, poisson: nu };
    let s = Structure::new(
        vec![l(0.15, 3000.0, 0.3), l(0.6, 200.0, 0.35)],
        Base::HalfSpace { modulus_mpa: 40.0, poisson: 0.4 },
    )
    .unwrap();
    let p = 1.1;
    let load = CircularLoad { radius_m: 0.15, pressure_mpa: p };
    let q = Quadrature { max_panels: 10_000_000, ..Quadrature::default() };
    for r in [0.0, 0.1, 0.4] {
        let f = |z: f64| s.solve(&load, &[Point { r_m: r, z_m: z, layer: 0 }], &q).unwrap().responses[0];
        let h = 1e-4;
        let (a, b, c, d) = (f(0.0), f(h), f(2.0 * h), f(3.0 * h));
        type G = fn(&wlppm::response::AxisymmetricResponse) -> f64;
        let getters: [(&str, G, f64); 4] = [
            ("sigma_r", |x| x.sigma_r, 1e-6 * p),
            ("sigma_t", |x| x.sigma_t, 1e-6 * p),
            ("sigma_z", |x| x.sigma_z, 1e-6 * p),
            ("u_z", |x| x.u_z, 1e-6 * a.u_z.abs()),
        ];
        for (name, g, tol) in getters {
            let limit = 3.0 * g(&b) - 3.0 * g(&c) + g(&d);
            assert!((g(&a) - limit).abs() <= tol, "r={r} {name}: surface {} vs limit {limit}", g(&a));
        }
    }
}

// ------------------------------------------------------------------------------------------
// Influence functions: consistency checks of the chain (docs/model.md §2), truncation, table
// ------------------------------------------------------------------------------------------

use wlppm::materials::{Asphalt, MixDesign};
use wlppm::response::{InfluenceFunctions, InfluenceSetup, InfluenceTable, TableSpec, ViscousMethod};
use wlppm::vehicle::Tyre;

/// The 250 mm reference pavement (simplified case study): asphalt E_m from air 10 °C through
/// Eq 2 at 81 km/h (`wlppm::materials`), ν 0.4; granular 200 mm 100 MPa ν 0.3; subgrade
/// 10·CBR 4 = 40 MPa ν 0.4; super-single r = 0.135 m, 49 050 N.
///
/// These are checks of the chain, not targets (nothing is tuned to them); the bands are
/// generous. docs/model.md expects a peak subgrade strain near 1.95e-4 (the value all three
/// (L1, L2) pairs of Eq 15 correspond to) and an asphalt rut near 10 mm over 20.75 M passes,
/// 20.75e6·(F/V)·Σ I_v·dx with V = 22.5 m/s and λ_a from Eq 13/14.
#[test]
fn reference_pavement_consistency_checks() {
    let state = Asphalt::new(MixDesign::default(), None).state(10.0, 0.25, 22.5, 0.0);
    let (e_m, lambda) = (state.mix_stiffness_mpa, state.mix_viscosity_mpa_s);
    let f = 49_050.0;
    let v = 22.5;
    let mut setup = InfluenceSetup::paper(wlppm::materials::subgrade_modulus(4.0), Tyre::super_single());
    let inf = setup.compute(0.25, e_m).unwrap();
    let peak_sub = f * inf.subgrade_strain.iter().cloned().fold(f64::MIN, f64::max);
    let peak_asp = f * inf.asphalt_strain.iter().cloned().fold(f64::MIN, f64::max);
    let rut_mm = 1e3 * 20.75e6 * (f / v) * InfluenceFunctions::line_integral(inf.dx_m, &inf.viscous) / lambda;
    setup.viscous_method = ViscousMethod::StressIntegral;
    let alt = setup.compute(0.25, e_m).unwrap();
    let rut_alt_mm = 1e3 * 20.75e6 * (f / v) * InfluenceFunctions::line_integral(alt.dx_m, &alt.viscous) / lambda;
    println!("reference pavement: E_m = {e_m:.0} MPa, λ_a = {lambda:.4e} MPa·s");
    println!("  peak subgrade compressive strain = {peak_sub:.4e} (docs/model.md ≈ 1.95e-4)");
    println!("  peak asphalt tensile strain      = {peak_asp:.4e}");
    println!("  asphalt rut over 20.75 M passes  = {rut_mm:.2} mm (rigid-base analogy; docs/model.md ≈ 10 mm)");
    println!(
        "  asphalt rut, stress-integral alt = {rut_alt_mm:.2} mm (length {} offsets; depends on the cap, see response::influence)",
        alt.viscous.len()
    );
    println!(
        "  lengths (offsets at 0.1 m): asphalt {}, subgrade {}, viscous {}",
        inf.asphalt_strain.len(),
        inf.subgrade_strain.len(),
        inf.viscous.len()
    );
    for (l1, l2) in [(2.47e-3, 1.0), (3.31e8, 4.0), (4.63e6, 3.5)] {
        println!("  Eq 15 L1 = {l1:e}, L2 = {l2}: {:.3e} mm per pass", l1 * peak_sub.powf(l2));
    }
    assert!((1.5e-4..2.5e-4).contains(&peak_sub), "subgrade strain {peak_sub:e}");
    assert!((5.0..20.0).contains(&rut_mm), "rut {rut_mm} mm");
    assert!((3e-5..3e-4).contains(&peak_asp), "asphalt strain {peak_asp:e}");
}

/// The length rule (response::influence module doc) against the same functions computed to
/// twice the cap: the viscous integral Σ I_v·dx (what the rut uses) and Σ|I_v| change by
/// < 0.1 %; for the strains the extreme values (main lobe and opposite-sign lobe) change by
/// < 0.1 % of the peak, and the peak response under a dynamic tyre force (what fatigue and
/// subgrade rut use: `damage::peak_response`, the full scan that the loop's
/// `peak_response_blend` equals) is unchanged.
#[test]
fn influence_truncation_keeps_what_the_damage_laws_use() {
    for (tyre, h, e) in
        [(Tyre::dual(), 0.16, 20000.0), (Tyre::super_single(), 0.25, 11800.0), (Tyre::single(), 0.09, 1000.0)]
    {
        let setup = InfluenceSetup::paper(40.0, tyre);
        let cut = setup.compute(h, e).unwrap();
        let long = 2 * setup.probe_len();
        let (a, s, _) = setup.elastic_raw(h, e, long, long).unwrap();
        let (v, _) = setup.viscous_raw(h, e, long).unwrap();
        let sum = |x: &[f64]| x[0] + 2.0 * x[1..].iter().sum::<f64>();
        let abs_sum = |x: &[f64]| x[0].abs() + 2.0 * x[1..].iter().map(|v| v.abs()).sum::<f64>();
        let dv = (sum(&v) - sum(&cut.viscous)).abs() / sum(&v).abs();
        let dva = (abs_sum(&v) - abs_sum(&cut.viscous)).abs() / abs_sum(&v);
        println!(
            "{} h={h} E={e}: viscous length {} → ΣI change {dv:.2e}, Σ|I| change {dva:.2e}",
            tyre.name(),
            cut.viscous.len()
        );
        assert!(dv < 1e-3 && dva < 1e-3, "viscous {dv} {dva}");
        assert!(cut.viscous.len() < setup.probe_len(), "viscous did not decay within the cap");
        // A dynamic force history: 8 m body bounce ±30 % plus a 1.2 m wheel-hop ripple.
        let n = 400;
        let force: Vec<f64> = (0..n)
            .map(|i| {
                let x = i as f64 * setup.dx_m;
                49_050.0
                    * (1.0
                        + 0.3 * (2.0 * std::f64::consts::PI * x / 8.0).sin()
                        + 0.1 * (2.0 * std::f64::consts::PI * x / 1.2).sin())
            })
            .collect();
        for (name, c, full) in [("asphalt", &cut.asphalt_strain, &a), ("subgrade", &cut.subgrade_strain, &s)] {
            let (fmax, fmin) = full.iter().fold((f64::MIN, f64::MAX), |(hi, lo), &x| (hi.max(x), lo.min(x)));
            let (cmax, cmin) = c.iter().fold((f64::MIN, f64::MAX), |(hi, lo), &x| (hi.max(x), lo.min(x)));
            let de = ((fmax - cmax).abs().max((fmin - cmin).abs())) / fmax;
            let mut dp = 0.0f64;
            for j in (100..300).step_by(7) {
                let (pf, pc) =
                    (wlppm::damage::peak_response(&force, full, j), wlppm::damage::peak_response(&force, c, j));
                dp = dp.max((pf - pc).abs() / pf.abs());
            }
            println!(
                "  {name}: length {} (cap {}), extreme values change {de:.2e} of peak, dynamic peak change {dp:.1e}",
                c.len(),
                setup.probe_len()
            );
            assert!(de < 1e-3, "{name}: extremes {de}");
            assert!(dp < 1e-9, "{name}: dynamic peak {dp}"); // quadrature noise only (different r_max)
        }
    }
}

/// The minor-road table of the study: 125 mm mean asphalt, CoV 6.7 % → ±4σ thickness; moduli
/// from monthly E_m over air 11 ± 7 °C at 11.2–24.6 m/s times degradation 0.2–1; dual tyres;
/// dx 0.1 m.
pub fn minor_road_spec(nh: usize, ne: usize) -> (TableSpec, (f64, f64)) {
    let sigma = 0.067 * 0.125;
    let (h_lo, h_hi) = (0.125 - 4.0 * sigma, 0.125 + 4.0 * sigma);
    let asphalt = Asphalt::new(MixDesign::default(), None);
    let mut e_lo = f64::INFINITY;
    let mut e_hi = 0.0f64;
    for h in [h_lo, h_hi] {
        for (t, v) in [(4.0, 11.2), (4.0, 24.6), (18.0, 11.2), (18.0, 24.6)] {
            let e = asphalt.state(t, h, v, 0.0).mix_stiffness_mpa;
            e_lo = e_lo.min(0.2 * e);
            e_hi = e_hi.max(e);
        }
    }
    let setup = InfluenceSetup::paper(wlppm::materials::subgrade_modulus(4.0), Tyre::dual());
    (TableSpec::uniform(setup, (h_lo, h_hi), nh, (e_lo, e_hi), ne), (e_lo, e_hi))
}

/// Interpolation error of the minor-road table against direct solves at off-grid points (cell
/// centres and a quarter point): max relative error on the peaks and on Σ|I|, per quantity.
#[test]
fn minor_road_table_interpolation_error_against_direct_solves() {
    let (spec, (e_lo, e_hi)) = minor_road_spec(MINOR_NH, MINOR_NE);
    let t0 = std::time::Instant::now();
    let table = InfluenceTable::build(&spec).unwrap();
    let build = t0.elapsed();
    let (na, ns, nv) = table.lengths();
    println!(
        "minor-road table: h {:.4}–{:.4} m × {MINOR_NH}, E {e_lo:.0}–{e_hi:.0} MPa × {MINOR_NE}; lengths {na}/{ns}/{nv}; built in {:.2} s ({} wavenumbers, {} layer solves, {} Bessel)",
        spec.thickness_m[0],
        spec.thickness_m[MINOR_NH - 1],
        build.as_secs_f64(),
        table.build_work().wavenumbers,
        table.build_work().layer_solves,
        table.build_work().bessel
    );
    let (hg, lg) = (&spec.thickness_m, &spec.log10_modulus);
    let mut probes = Vec::new();
    for (i, j, fu, fv) in [
        (0, 0, 0.5, 0.5),
        (3, 6, 0.5, 0.5),
        (MINOR_NH - 2, MINOR_NE - 2, 0.5, 0.5),
        (2, 9, 0.25, 0.75),
        (5, 2, 0.7, 0.3),
    ] {
        let h = hg[i] + fu * (hg[i + 1] - hg[i]);
        let e = 10f64.powf(lg[j] + fv * (lg[j + 1] - lg[j]));
        probes.push((h, e));
    }
    let setup = table.setup().clone();
    let (mut a, mut s, mut v) = (vec![0.0; na], vec![0.0; ns], vec![0.0; nv]);
    let mut worst = [[0.0f64; 2]; 3];
    for (h, e) in probes {
        table.elastic_into(h, e, &mut a, &mut s).unwrap();
        table.viscous_into(h, e, 1.0, &mut v).unwrap();
        let (da, ds, _) = setup.elastic_raw(h, e, na, ns).unwrap();
        let (dv, _) = setup.viscous_raw(h, e, nv).unwrap();
        let peak = |x: &[f64]| x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let abs_sum = |x: &[f64]| x.iter().map(|v| v.abs()).sum::<f64>();
        for (q, (got, want)) in [(&a, &da), (&s, &ds), (&v, &dv)].into_iter().enumerate() {
            let ep = (peak(got) - peak(want)).abs() / peak(want);
            let es = (abs_sum(got) - abs_sum(want)).abs() / abs_sum(want);
            let emax = got.iter().zip(want.iter()).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max) / peak(want);
            worst[q][0] = worst[q][0].max(ep.max(emax));
            worst[q][1] = worst[q][1].max(es);
        }
    }
    for (q, name) in ["asphalt strain", "subgrade strain", "viscous"].iter().enumerate() {
        println!(
            "  {name}: max rel error on peak (and max |ΔI|/peak) {:.2e}, on Σ|I| {:.2e}",
            worst[q][0], worst[q][1]
        );
        assert!(worst[q][0] < 2e-3 && worst[q][1] < 2e-3, "{name}: {:?}", worst[q]);
    }
    // Lookup cost, for the record (benches/response.rs measures it properly).
    let t0 = std::time::Instant::now();
    let n = 20_000;
    for k in 0..n {
        let h = hg[0] + (hg[MINOR_NH - 1] - hg[0]) * ((k * 37 % 1000) as f64 / 1000.0);
        table.elastic_into(h, 5000.0, &mut a, &mut s).unwrap();
    }
    println!("  elastic lookup: {:.2} µs", t0.elapsed().as_secs_f64() * 1e6 / n as f64);
}
const MINOR_NH: usize = 9;
const MINOR_NE: usize = 14;

/// The analytic depth integral ∫₀^h [σ_z − ½(σ_r+σ_θ)] dz of the stress-integral option against
/// a 32-point Gauss–Legendre depth quadrature of the field solver's stresses (independent code
/// path: no surface subtraction, no closed-form add-back), on the layered reference pavement,
/// near and far from the load.
#[test]
fn deviator_depth_integral_matches_depth_quadrature_of_field_stresses() {
    use wlppm::response::special::{GL8_W, GL8_X};
    let l = |h, e, nu| Layer { thickness_m: h, modulus_mpa: e, poisson: nu };
    let s = Structure::new(
        vec![l(0.25, 11824.0, 0.4), l(0.2, 100.0, 0.3)],
        Base::HalfSpace { modulus_mpa: 40.0, poisson: 0.4 },
    )
    .unwrap();
    let load = PlacedLoad { x_m: 0.0, y_m: 0.0, radius_m: 0.135, pressure_mpa: 1.0 };
    let q = Quadrature::default();
    let xs = [0.5, 1.0, 2.0, 5.0, 10.0];
    let d = s.top_layer_deviator_integral(&[load], &xs.iter().map(|&x| (x, 0.0)).collect::<Vec<_>>(), &q).unwrap();
    for (i, &x) in xs.iter().enumerate() {
        let (mut pts, mut ws) = (Vec::new(), Vec::new());
        for p in 0..4 {
            let (z0, z1) = (0.25 * p as f64 / 4.0, 0.25 * (p + 1) as f64 / 4.0);
            for k in 0..8 {
                pts.push(FieldPoint { x_m: x, y_m: 0.0, z_m: 0.5 * (z0 + z1) + 0.5 * (z1 - z0) * GL8_X[k], layer: 0 });
                ws.push(0.5 * (z1 - z0) * GL8_W[k]);
            }
        }
        let r = s.solve_loads(&[load], &pts, &q).unwrap().responses;
        let dq: f64 = r.iter().zip(&ws).map(|(r, w)| w * (r.sigma_zz - 0.5 * (r.sigma_xx + r.sigma_yy))).sum();
        assert!(
            (d.responses[i] - dq).abs() <= 1e-6 * dq.abs(),
            "x = {x}: analytic {} vs depth quadrature {dq}",
            d.responses[i]
        );
    }
}
