//! IRI against the reference cases and published golden-car coefficients in `tests/data/iri/`
//! (see tests/data/README.md), plus a steady-state sine oracle.
//!
//! Oracles:
//! * `cases.json` — IRI values of sine and file profiles by the standard golden-car algorithm
//!   (tolerance in the issue: ≤ 0.3 %; flat/grade: 0 to 1e-9). Sine cases are defined by formula:
//!   y_i = a·sin(2π x_i/λ), x_i = i·dx, i = 0 … n−1 with n = L/dx + 1 (both ends included, like the
//!   CSV files, which hold 1001 points for 100 m).
//! * `st_pr_coeffs.json` — the published ST/PR tables (Sayers, World Bank TP 46 / ASTM E1926) for
//!   dx = 0.1 and 0.25 m, and high-precision expm values with the base length K for other dx.
//! * the discrete steady-state response of the golden car to a sinusoid (complex transfer
//!   function), which checks the slope base, the time stepping and the averaging independently
//!   of the reference implementation.

use std::path::{Path, PathBuf};

use serde_json::Value;
use wlppm::profile::iri::{base_points, state_transition, IriFilter, IRI_SPEED_M_PER_S};
use wlppm::profile::{io, iri, Profile};

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/iri")
}

fn load(name: &str) -> Value {
    let text = std::fs::read_to_string(data_dir().join(name)).expect("reference file");
    serde_json::from_str(&text).expect("valid JSON")
}

fn num(v: &Value) -> f64 {
    v.as_f64().expect("number")
}

fn sine_profile(a: f64, lambda: f64, dx: f64, length: f64) -> Profile {
    let n = (length / dx).round() as usize + 1;
    let y = (0..n).map(|i| a * (std::f64::consts::TAU * i as f64 * dx / lambda).sin()).collect();
    Profile::new(dx, y).unwrap()
}

#[test]
fn iri_matches_every_reference_case() {
    let cases = load("cases.json");
    let cases = cases["cases"].as_array().expect("cases array");
    assert!(cases.len() >= 5);
    for c in cases {
        let name = c["case"].as_str().unwrap();
        let expect = num(&c["iri_mm_per_m"]);
        let p = match c["kind"].as_str().unwrap() {
            "sine" => {
                sine_profile(num(&c["amplitude_m"]), num(&c["wavelength_m"]), num(&c["dx_m"]), num(&c["length_m"]))
            }
            "file" => io::read_profile_csv(&data_dir().join(c["profile"].as_str().unwrap())).unwrap(),
            k => panic!("unknown case kind {k}"),
        };
        assert!((p.dx_m - num(&c["dx_m"])).abs() < 1e-12, "{name}: dx");
        assert!((p.length_m() - num(&c["length_m"])).abs() < 1e-9, "{name}: length");
        let got = iri(&p).unwrap();
        if expect.abs() < 1e-9 {
            assert!(got.abs() < 1e-9, "{name}: IRI {got} should be 0");
            eprintln!("{name}: IRI {got:.3e} (reference {expect:.3e})");
        } else {
            let rel = got / expect - 1.0;
            eprintln!("{name}: IRI {got:.10} reference {expect:.10} rel. error {rel:+.2e}");
            // The issue allows 0.3 %; the implementation reproduces the reference algorithm, so
            // hold it to 1e-6 to catch any convention drift.
            assert!(rel.abs() < 1e-6, "{name}: IRI {got} vs {expect}");
        }
    }
}

fn mat(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().unwrap().iter().map(|r| r.as_array().unwrap().iter().map(num).collect()).collect()
}

fn vecf(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(num).collect()
}

#[test]
fn model_matrices_match_reference_file() {
    let j = load("st_pr_coeffs.json");
    let m = &j["model"];
    assert!((num(&m["V_m_per_s"]) - IRI_SPEED_M_PER_S).abs() < 1e-12);
    let a = mat(&m["A"]);
    let mine = wlppm::profile::iri::golden_car_a();
    for i in 0..4 {
        for k in 0..4 {
            assert!((a[i][k] - mine[i][k]).abs() < 1e-9 * a[i][k].abs().max(1.0));
        }
    }
    let b = vecf(&m["B"]);
    assert!((b[3] - wlppm::profile::iri::golden_car_b()[3]).abs() < 1e-9);
}

#[test]
fn st_pr_match_published_tables() {
    // Published tables carry 7 significant digits; the file records their largest difference
    // from an exact expm as 9.2e-7 (ST) — so 1.5e-6 relative per entry. PR[0], the smallest entry,
    // is known to be inaccurate in the published tables (7.3e-4 relative at dx = 0.1, 1.8e-5 at
    // 0.25, per `rel_diff_vs_expm_PR` in the file): checked to 1e-3 only.
    let j = load("st_pr_coeffs.json");
    for (key, dx) in [("dx=0.1", 0.1), ("dx=0.25", 0.25)] {
        let publ = &j["published"][key];
        let st_p = mat(&publ["ST"]);
        let pr_p = vecf(&publ["PR"]);
        let (st, pr) = state_transition(dx);
        for i in 0..4 {
            for k in 0..4 {
                let rel = (st[i][k] - st_p[i][k]).abs() / st_p[i][k].abs();
                assert!(rel < 1.5e-6, "{key} ST[{i}][{k}] {} vs published {}", st[i][k], st_p[i][k]);
            }
            let tol = if i == 0 { 1e-3 } else { 1.5e-6 };
            let rel = (pr[i] - pr_p[i]).abs() / pr_p[i].abs();
            assert!(rel < tol, "{key} PR[{i}] {} vs published {}", pr[i], pr_p[i]);
        }
    }
}

#[test]
fn st_pr_and_base_match_high_precision_expm_for_all_spacings() {
    let j = load("st_pr_coeffs.json");
    let mut seen = 0;
    for (key, v) in j.as_object().unwrap() {
        let Some(dx) = key.strip_prefix("expm_dx=") else { continue };
        let dx: f64 = dx.parse().unwrap();
        let (st, pr) = state_transition(dx);
        let st_r = mat(&v["ST"]);
        let pr_r = vecf(&v["PR"]);
        let scale = st_r.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
        for i in 0..4 {
            for k in 0..4 {
                assert!((st[i][k] - st_r[i][k]).abs() < 1e-12 * scale, "{key} ST[{i}][{k}]");
            }
            assert!((pr[i] - pr_r[i]).abs() < 1e-11 * pr_r[i].abs(), "{key} PR[{i}] {} vs {}", pr[i], pr_r[i]);
        }
        let k = v["K_points"].as_u64().unwrap() as usize;
        assert_eq!(base_points(dx), k, "{key}: K");
        assert_eq!(IriFilter::new(dx).unwrap().base_points(), k);
        let base = num(&v["base_m"]);
        assert!(((k - 1) as f64 * dx - base).abs() < 1e-12, "{key}: base");
        seen += 1;
    }
    assert_eq!(seen, 7, "expected 7 expm_dx entries");
}

/// Complex arithmetic for the steady-state oracle.
#[derive(Clone, Copy, Debug)]
struct C(f64, f64);
impl C {
    fn add(self, o: C) -> C {
        C(self.0 + o.0, self.1 + o.1)
    }
    fn sub(self, o: C) -> C {
        C(self.0 - o.0, self.1 - o.1)
    }
    fn mul(self, o: C) -> C {
        C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn div(self, o: C) -> C {
        let d = o.0 * o.0 + o.1 * o.1;
        C((self.0 * o.0 + self.1 * o.1) / d, (self.1 * o.0 - self.0 * o.1) / d)
    }
    fn abs(self) -> f64 {
        self.0.hypot(self.1)
    }
}

/// Solves (z I − ST) w = pr for complex z by Gaussian elimination with partial pivoting.
#[allow(clippy::needless_range_loop)] // Gaussian elimination reads clearer with explicit indices.
fn steady_state(st: &[[f64; 4]; 4], pr: &[f64; 4], z: C) -> [C; 4] {
    let mut m = [[C(0.0, 0.0); 4]; 4];
    let mut r = [C(0.0, 0.0); 4];
    for i in 0..4 {
        for k in 0..4 {
            m[i][k] = C(-st[i][k], 0.0);
        }
        m[i][i] = m[i][i].add(z);
        r[i] = C(pr[i], 0.0);
    }
    for col in 0..4 {
        let p = (col..4).max_by(|&a, &b| m[a][col].abs().total_cmp(&m[b][col].abs())).unwrap();
        m.swap(col, p);
        r.swap(col, p);
        for row in col + 1..4 {
            let f = m[row][col].div(m[col][col]);
            for k in col..4 {
                m[row][k] = m[row][k].sub(f.mul(m[col][k]));
            }
            r[row] = r[row].sub(f.mul(r[col]));
        }
    }
    let mut w = [C(0.0, 0.0); 4];
    for row in (0..4).rev() {
        let mut acc = r[row];
        for k in row + 1..4 {
            acc = acc.sub(m[row][k].mul(w[k]));
        }
        w[row] = acc.div(m[row][row]);
    }
    w
}

#[test]
fn sine_iri_matches_discrete_steady_state_response() {
    // y = a sin(kx) gives the base slope s_i = S cos(θ i + ψ) with S = (2a/B) sin(kB/2),
    // ψ = kB/2, θ = k dx; in steady state Z_i = Re(W e^{iθi}), W = (e^{iθ} I − ST)⁻¹ PR S e^{iψ},
    // and IRI = 1000/steps · Σ_i |Re((W1 − W3) e^{iθ(i+1)})|. The only approximation is the
    // start-up transient, which 5 km of profile dilutes below 0.5 %.
    for &(dx, lambda) in
        &[(0.1, 1.0), (0.1, 2.0), (0.1, 3.7), (0.1, 10.0), (0.1, 25.0), (0.05, 2.0), (0.25, 8.0), (0.25, 40.0)]
    {
        let a = 1e-3;
        let length = 5000.0;
        let p = sine_profile(a, lambda, dx, length);
        let got = iri(&p).unwrap();
        let (st, pr) = state_transition(dx);
        let kpts = base_points(dx);
        let base = (kpts - 1) as f64 * dx;
        let k = std::f64::consts::TAU / lambda;
        let s_amp = 2.0 * a / base * (k * base / 2.0).sin();
        let th = k * dx;
        let w = steady_state(&st, &pr, C(th.cos(), th.sin()));
        let g = w[0].sub(w[2]).mul(C(s_amp * (k * base / 2.0).cos(), s_amp * (k * base / 2.0).sin()));
        let steps = p.len() - (kpts - 1);
        let mut sum = 0.0;
        for i in 0..steps {
            let ang = th * (i + 1) as f64;
            sum += (g.0 * ang.cos() - g.1 * ang.sin()).abs();
        }
        let expect = 1000.0 * sum / steps as f64;
        let rel = got / expect - 1.0;
        eprintln!("dx {dx} λ {lambda}: IRI {got:.6} steady-state {expect:.6} rel {rel:+.2e}");
        assert!(rel.abs() < 5e-3, "dx {dx} λ {lambda}: {got} vs {expect}");
    }
}

#[test]
fn flat_and_constant_grade_give_zero_at_any_spacing() {
    for dx in [0.01, 0.025, 0.05, 0.1, 0.125, 0.25, 0.3048, 0.5] {
        let n = (200.0 / dx) as usize;
        for g in [0.0, 0.02, -0.07] {
            let y = (0..n).map(|i| 3.0 + g * i as f64 * dx).collect();
            let v = iri(&Profile::new(dx, y).unwrap()).unwrap();
            assert!(v.abs() < 1e-9, "dx {dx} grade {g}: IRI {v}");
        }
    }
}

#[test]
fn iri_is_invariant_to_offset_and_grade_added_to_a_rough_profile() {
    // Adding a constant grade changes neither the relative motion nor the initial state mismatch.
    let base = sine_profile(2e-3, 6.3, 0.1, 300.0);
    let v0 = iri(&base).unwrap();
    let tilted: Vec<f64> = base.elevation_m.iter().enumerate().map(|(i, y)| y + 10.0 - 0.04 * i as f64 * 0.1).collect();
    let v1 = iri(&Profile::new(0.1, tilted).unwrap()).unwrap();
    assert!((v1 - v0).abs() < 1e-9 * v0, "{v0} vs {v1}");
}
