//! `wlppm response FILE.json` through the built binary: the JSON contract of docs/model.md §5 on the
//! shared reference cases, and bad input → exit code 2 with a one-line message naming the field.

use serde_json::Value;
use std::io::Write;
use std::process::Command;

fn run(json: &str) -> (i32, String, String) {
    let mut f = tempfile::NamedTempFile::new().unwrap();
    f.write_all(json.as_bytes()).unwrap();
    run_path(f.path().to_str().unwrap())
}

fn run_path(path: &str) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_wlppm")).args(["response", path]).output().unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap())
}

const KEYS: [&str; 10] =
    ["r_m", "z_m", "layer", "u_z_m", "sigma_z_mpa", "sigma_r_mpa", "sigma_t_mpa", "eps_z", "eps_r", "eps_t"];

/// Every shared reference case through the binary: output keys exactly the contract's, points in
/// request order, values within the acceptance rule (≤ 1e-4 relative where ≥ 1e-3 of the group
/// peak, else within 1e-5 of the peak; group = role × quantity).
#[test]
fn reference_cases_through_the_binary() {
    for name in [
        "main_h1_0.125_E1_5000_a_0.135.json",
        "main_h1_0.25_E1_15000_a_0.108.json",
        "thin_stiff_2layer_h1_0.05_E1_20000_E2_50.json",
    ] {
        let path = format!("{}/tests/data/lea/{name}", env!("CARGO_MANIFEST_DIR"));
        let d: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        let (code, out, err) = run(&d["input"].to_string());
        assert_eq!(code, 0, "{name}: {err}");
        let out: Value = serde_json::from_str(&out).unwrap();
        assert_eq!(out.as_object().unwrap().keys().collect::<Vec<_>>(), vec!["points"]);
        let got = out["points"].as_array().unwrap();
        let want = d["expected"].as_array().unwrap();
        let req = d["input"]["points"].as_array().unwrap();
        assert_eq!(got.len(), req.len());
        let mut groups: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        for ((g, w), q) in got.iter().zip(want).zip(req) {
            let obj = g.as_object().unwrap();
            let mut keys: Vec<&str> = obj.keys().map(|k| k.as_str()).collect();
            keys.sort_unstable();
            let mut expect = KEYS.to_vec();
            expect.sort_unstable();
            assert_eq!(keys, expect, "{name}: output keys");
            for k in ["r_m", "z_m", "layer"] {
                assert_eq!(g[k], q[k], "{name}: {k} echoed");
            }
            for k in &KEYS[3..] {
                assert!(g[k].as_f64().unwrap().is_finite());
                if let Some(wv) = w.get(*k).and_then(Value::as_f64) {
                    let key = format!("{}/{k}", w["role"].as_str().unwrap());
                    let pair = (g[k].as_f64().unwrap(), wv);
                    match groups.iter_mut().find(|x| x.0 == key) {
                        Some(x) => x.1.push(pair),
                        None => groups.push((key, vec![pair])),
                    }
                }
            }
        }
        for (key, vals) in groups {
            let peak = vals.iter().map(|v| v.1.abs()).fold(0.0, f64::max);
            for (g, w) in vals {
                if w.abs() >= 1e-3 * peak {
                    assert!((g - w).abs() <= 1e-4 * w.abs(), "{name} {key}: {g} vs {w}");
                } else {
                    assert!((g - w).abs() <= 1e-5 * peak, "{name} {key}: {g} vs {w}");
                }
            }
        }
    }
}

const GOOD: &str = r#"{"layers": [{"thickness_m": 0.125, "modulus_mpa": 5000, "poisson": 0.4},
  {"thickness_m": 0.2, "modulus_mpa": 100, "poisson": 0.3}, {"modulus_mpa": 40, "poisson": 0.4}],
  "load": {"radius_m": 0.135, "pressure_mpa": 0.7},
  "points": [{"r_m": 0, "z_m": 0, "layer": 0}, {"r_m": 0.1, "z_m": 0.125, "layer": 1}, {"r_m": 0, "z_m": 0.325, "layer": 2}]}"#;

#[test]
fn valid_edge_inputs_are_accepted() {
    let (code, out, err) = run(GOOD);
    assert_eq!(code, 0, "{err}");
    assert_eq!(serde_json::from_str::<Value>(&out).unwrap()["points"].as_array().unwrap().len(), 3);
    // ν = 0.5 exactly is valid (incompressible); the interface depth belongs to both layers.
    let (code, _, err) = run(&GOOD.replace("\"poisson\": 0.3", "\"poisson\": 0.5"));
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = run(&GOOD.replace("\"z_m\": 0.125, \"layer\": 1", "\"z_m\": 0.125, \"layer\": 0"));
    assert_eq!(code, 0, "{err}");
}

/// Bad input: exit code 2, nothing on stdout, one line on stderr naming the field.
#[test]
fn bad_inputs_exit_2_with_one_line_naming_the_field() {
    let cases: Vec<(&str, String, &str)> = vec![
        ("no layers", r#"{"layers": [], "load": {"radius_m": 0.1, "pressure_mpa": 0.7}, "points": [{"r_m": 0, "z_m": 0, "layer": 0}]}"#.into(), "layers"),
        ("negative thickness", GOOD.replace("\"thickness_m\": 0.2", "\"thickness_m\": -0.2"), "layers[1].thickness_m"),
        ("zero thickness", GOOD.replace("\"thickness_m\": 0.125", "\"thickness_m\": 0"), "layers[0].thickness_m"),
        ("missing thickness", GOOD.replace("\"thickness_m\": 0.2, ", ""), "layers[1].thickness_m"),
        ("thickness on subgrade", GOOD.replace("{\"modulus_mpa\": 40", "{\"thickness_m\": 1, \"modulus_mpa\": 40"), "layers[2].thickness_m"),
        ("nu zero", GOOD.replace("\"poisson\": 0.3", "\"poisson\": 0"), "layers[1].poisson"),
        ("nu negative", GOOD.replace("\"poisson\": 0.3", "\"poisson\": -0.2"), "layers[1].poisson"),
        ("nu above half", GOOD.replace("\"modulus_mpa\": 40, \"poisson\": 0.4", "\"modulus_mpa\": 40, \"poisson\": 0.51"), "layers[2].poisson"),
        ("negative modulus", GOOD.replace("\"modulus_mpa\": 100", "\"modulus_mpa\": -100"), "layers[1].modulus_mpa"),
        ("NaN token", GOOD.replace("\"modulus_mpa\": 100", "\"modulus_mpa\": NaN"), "layers[1].modulus_mpa"),
        ("NaN string", GOOD.replace("\"pressure_mpa\": 0.7", "\"pressure_mpa\": \"NaN\""), "load.pressure_mpa"),
        ("Infinity", GOOD.replace("\"radius_m\": 0.135", "\"radius_m\": Infinity"), "load.radius_m"),
        ("null", GOOD.replace("\"z_m\": 0.325", "\"z_m\": null"), "points[2].z_m"),
        ("string number", GOOD.replace("\"r_m\": 0.1", "\"r_m\": \"0.1\""), "points[1].r_m"),
        ("depth outside layer", GOOD.replace("\"z_m\": 0.325, \"layer\": 2", "\"z_m\": 0.3, \"layer\": 2"), "points[2].z_m"),
        ("depth below finite layer", GOOD.replace("\"z_m\": 0.125, \"layer\": 1", "\"z_m\": 0.4, \"layer\": 1"), "points[1].z_m"),
        ("negative depth", GOOD.replace("\"z_m\": 0, \"layer\": 0", "\"z_m\": -0.01, \"layer\": 0"), "points[0].z_m"),
        ("layer index out of range", GOOD.replace("\"layer\": 2", "\"layer\": 3"), "points[2].layer"),
        ("negative radius r", GOOD.replace("\"r_m\": 0.1", "\"r_m\": -0.1"), "points[1].r_m"),
        ("zero load radius", GOOD.replace("\"radius_m\": 0.135", "\"radius_m\": 0"), "load.radius_m"),
        ("missing load", GOOD.replace("\"load\": {\"radius_m\": 0.135, \"pressure_mpa\": 0.7},", ""), "load"),
        ("no points", GOOD[..GOOD.find("\"points\"").unwrap()].to_string() + "\"points\": []}", "points"),
        ("unknown field", GOOD.replace("\"load\": {", "\"load\": {\"x_m\": 0, "), "load.x_m"),
        ("malformed JSON", GOOD.replace("]}", "]"), "(document)"),
        // Finite inputs whose response overflows f64 (found by proptest).
        ("overflowing response", r#"{"layers": [{"thickness_m": 0.01, "modulus_mpa": 1e-300, "poisson": 0.1}, {"modulus_mpa": 1.0, "poisson": 0.1}], "load": {"radius_m": 0.05, "pressure_mpa": 1e300}, "points": [{"r_m": 0.0, "z_m": 0.0, "layer": 0}]}"#.into(), "points[0]"),
        // Far from the load and 34 µm deep: beyond what the quadrature resolves (found by proptest).
        ("depth too close to the surface", r#"{"layers": [{"modulus_mpa": 1.0, "poisson": 0.15}], "load": {"radius_m": 0.05, "pressure_mpa": 0.1}, "points": [{"r_m": 15.07, "z_m": 3.36e-5, "layer": 0}]}"#.into(), "points"),
    ];
    for (what, json, field) in cases {
        let (code, out, err) = run(&json);
        assert_eq!(code, 2, "{what}: exit code {code}, stderr {err}");
        assert!(out.is_empty(), "{what}: stdout {out}");
        assert_eq!(err.trim_end().lines().count(), 1, "{what}: not one line: {err}");
        assert!(err.contains(&format!("`{field}`")), "{what}: message does not name `{field}`: {err}");
    }
    // A missing file: exit 2, the message names the file.
    let (code, out, err) = run_path("/nonexistent/dir/request.json");
    assert_eq!(code, 2);
    assert!(out.is_empty());
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("/nonexistent/dir/request.json"), "{err}");
}
