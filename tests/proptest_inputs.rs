//! Property tests of every user-input entry point (issue 7): the study-file parser and
//! validator, the `wlppm response` request and the layered-elastic solver's public API, the
//! golden-car IRI, and the profile readers (CSV, ERD) and the measured-thickness reader. On any
//! input they return `Ok` or an `Err` — never panic — an `Ok` response holds only finite
//! numbers, and every input error names its source.
//!
//! Case counts are modest (the suite's CI budget); the generators concentrate on the values that
//! break numerical code: NaN, ±∞, 0, negatives, huge and tiny magnitudes, ν = 0.5, interfaces.

use std::path::Path;

use proptest::prelude::*;
use proptest::test_runner::Config;

use wlppm::profile::io::{parse_erd, parse_profile_csv};
use wlppm::profile::IriFilter;
use wlppm::response::request::Request;
use wlppm::study::spec;
use wlppm::Error;

/// A fixed RNG seed, so CI runs the same cases every time (a failure reproduces); set
/// PROPTEST_RNG_SEED to explore others, e.g. `for s in $(seq 1 50); do PROPTEST_RNG_SEED=$s
/// cargo test --release --test proptest_inputs; done`.
fn config(cases: u32) -> Config {
    let base = Config::default();
    let rng_seed = if std::env::var_os("PROPTEST_RNG_SEED").is_some() {
        base.rng_seed
    } else {
        proptest::test_runner::RngSeed::Fixed(20261213)
    };
    Config { cases, failure_persistence: None, rng_seed, ..base }
}

/// Every input error (also inside `Error::Inputs`) names `source`.
fn names_source(e: &Error, source: &str) -> bool {
    match e {
        Error::Input { source_name, .. } => source_name == source || source_name.contains(source),
        Error::Inputs(v) => v.iter().all(|e| names_source(e, source)),
        Error::Io { .. } | Error::Numerical { .. } => true,
    }
}

/// A number drawn mostly from awkward values.
fn awkward() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(-0.0),
        Just(0.5),
        Just(0.499),
        Just(1e300),
        Just(1e-300),
        Just(f64::MIN_POSITIVE),
        -1e3..1e3f64,
        1e-6..10.0f64,
    ]
}

/// JSON text of a number, with the request format's NaN/Infinity tokens for non-finite values.
fn json_num(x: f64) -> String {
    if x.is_nan() {
        "NaN".into()
    } else if x.is_infinite() {
        if x > 0.0 {
            "Infinity".into()
        } else {
            "-Infinity".into()
        }
    } else {
        format!("{x:?}")
    }
}

// ---------------------------------------------------------------------------------------------
// Study files
// ---------------------------------------------------------------------------------------------

fn smoke_text() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/smoke.toml")).unwrap()
}

/// One random edit of a text: delete, duplicate or replace a line, replace a value, insert a
/// token, truncate.
#[derive(Debug, Clone)]
enum Edit {
    DeleteLine(usize),
    DuplicateLine(usize),
    ReplaceValue(usize, String),
    InsertLine(usize, String),
    Truncate(usize),
    ReplaceChar(usize, char),
}

fn edit() -> impl Strategy<Value = Edit> {
    let token = prop_oneof![
        Just("nan".to_owned()),
        Just("-inf".to_owned()),
        Just("\"x\"".to_owned()),
        Just("[]".to_owned()),
        Just("{}".to_owned()),
        Just("[[1, 2], \"a\"]".to_owned()),
        Just("{ kind = \"dual\" }".to_owned()),
        Just("-1".to_owned()),
        Just("0".to_owned()),
        Just("9223372036854775807".to_owned()),
        Just("1e400".to_owned()),
        Just("true".to_owned()),
        Just("1979-05-27T07:32:00Z".to_owned()),
        "[a-z_\\.\\[\\]= \"0-9]{0,12}",
    ];
    let line = prop_oneof![
        Just("[[fleets]]".to_owned()),
        Just("[cases]".to_owned()),
        Just("[[cases.custom]]".to_owned()),
        Just("[pavement]".to_owned()),
        Just("[surface]\nprofile_file = \"nope.csv\"".to_owned()),
        Just("[thickness]\nthickness_file = \"/dev/null\"".to_owned()),
        Just("vehicles = [{ name = \"a\" }]".to_owned()),
        Just("tyre = { kind = \"single\", radius_m = 1e9 }".to_owned()),
        "[a-z_]{1,12} = [0-9\\.e\\-]{1,8}",
        "\\PC{0,20}",
    ];
    prop_oneof![
        (0usize..100).prop_map(Edit::DeleteLine),
        (0usize..100).prop_map(Edit::DuplicateLine),
        ((0usize..100), token).prop_map(|(i, t)| Edit::ReplaceValue(i, t)),
        ((0usize..100), line).prop_map(|(i, l)| Edit::InsertLine(i, l)),
        (0usize..4000).prop_map(Edit::Truncate),
        ((0usize..4000), any::<char>()).prop_map(|(i, c)| Edit::ReplaceChar(i, c)),
    ]
}

fn apply(text: &str, e: &Edit) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    let n = lines.len().max(1);
    match e {
        Edit::DeleteLine(i) => {
            if !lines.is_empty() {
                lines.remove(i % n);
            }
        }
        Edit::DuplicateLine(i) => {
            if !lines.is_empty() {
                let l = lines[i % n].clone();
                lines.insert(i % n, l);
            }
        }
        Edit::ReplaceValue(i, t) => {
            if let Some(l) = lines.get_mut(i % n) {
                if let Some((k, _)) = l.split_once('=') {
                    *l = format!("{k}= {t}");
                }
            }
        }
        Edit::InsertLine(i, l) => lines.insert((i % (n + 1)).min(lines.len()), l.clone()),
        Edit::Truncate(i) => {
            let cut: String = text.chars().take(*i).collect();
            return cut;
        }
        Edit::ReplaceChar(i, c) => {
            let mut chars: Vec<char> = text.chars().collect();
            if !chars.is_empty() {
                let k = i % chars.len();
                chars[k] = *c;
            }
            return chars.into_iter().collect();
        }
    }
    lines.join("\n")
}

fn check_study(text: &str, name: &str) {
    let path = Path::new(name);
    match spec::from_text(text, path) {
        Ok(plan) => assert!(plan.replicates >= 1 && !plan.cases.is_empty()),
        Err(e) => assert!(names_source(&e, name), "error does not name {name}: {e}"),
    }
    // `parse` alone is total as well.
    if let Err(e) = spec::parse(text, path) {
        assert!(names_source(&e, name), "{e}");
    }
}

proptest! {
    #![proptest_config(config(256))]

    #[test]
    fn study_parser_never_panics_on_arbitrary_text(text in "\\PC{0,200}") {
        check_study(&text, "arbitrary.toml");
        check_study(&text, "arbitrary.json");
    }

    #[test]
    fn study_parser_never_panics_on_toml_like_text(text in "(\\[{1,2}[a-z_\\.]{0,10}\\]{1,2}\n|[a-z_]{1,10} = [0-9a-z\"\\.\\[\\]\\{\\}, =-]{0,14}\n){0,12}") {
        check_study(&text, "tomlish.toml");
    }

    #[test]
    fn study_parser_never_panics_on_mutated_study_files(edits in prop::collection::vec(edit(), 1..5)) {
        let mut text = smoke_text();
        for e in &edits {
            text = apply(&text, e);
        }
        check_study(&text, "mutated.toml");
    }

    #[test]
    fn study_parser_never_panics_on_mutated_json_study_files(edits in prop::collection::vec(edit(), 1..4)) {
        let tree: toml::Table = toml::from_str(&smoke_text()).unwrap();
        let json = serde_json::to_string_pretty(&tree).unwrap();
        let mut text = json;
        for e in &edits {
            text = apply(&text, e);
        }
        check_study(&text, "mutated.json");
    }
}

// ---------------------------------------------------------------------------------------------
// Layered-elastic responses through the public API
// ---------------------------------------------------------------------------------------------

#[derive(Debug, Clone)]
struct LayerIn {
    thickness_m: f64,
    modulus_mpa: f64,
    poisson: f64,
}

fn layer() -> impl Strategy<Value = LayerIn> {
    let thickness = prop_oneof![3 => 0.01..1.0f64, 1 => awkward()];
    let modulus = prop_oneof![3 => 1.0..30_000.0f64, 1 => awkward()];
    let poisson = prop_oneof![2 => 0.1..0.5f64, 1 => Just(0.5), 1 => awkward()];
    (thickness, modulus, poisson).prop_map(|(thickness_m, modulus_mpa, poisson)| LayerIn {
        thickness_m,
        modulus_mpa,
        poisson,
    })
}

fn request_json(layers: &[LayerIn], radius: f64, pressure: f64, points: &[(f64, f64, u64)]) -> String {
    let n = layers.len();
    let ls: Vec<String> = layers
        .iter()
        .enumerate()
        .map(|(i, l)| {
            if i + 1 < n {
                format!(
                    "{{\"thickness_m\":{},\"modulus_mpa\":{},\"poisson\":{}}}",
                    json_num(l.thickness_m),
                    json_num(l.modulus_mpa),
                    json_num(l.poisson)
                )
            } else {
                format!("{{\"modulus_mpa\":{},\"poisson\":{}}}", json_num(l.modulus_mpa), json_num(l.poisson))
            }
        })
        .collect();
    let ps: Vec<String> = points
        .iter()
        .map(|(r, z, k)| format!("{{\"r_m\":{},\"z_m\":{},\"layer\":{k}}}", json_num(*r), json_num(*z)))
        .collect();
    format!(
        "{{\"layers\":[{}],\"load\":{{\"radius_m\":{},\"pressure_mpa\":{}}},\"points\":[{}]}}",
        ls.join(","),
        json_num(radius),
        json_num(pressure),
        ps.join(",")
    )
}

fn check_response(text: &str) {
    match Request::from_json(text, "req.json") {
        Err(e) => assert!(names_source(&e, "req.json"), "{e}"),
        Ok(req) => match req.solve("req.json") {
            Err(e) => assert!(names_source(&e, "req.json"), "{e}"),
            Ok((out, _work)) => {
                assert_eq!(out.points.len(), req.points.len());
                for p in &out.points {
                    for v in [p.u_z_m, p.sigma_z_mpa, p.sigma_r_mpa, p.sigma_t_mpa, p.eps_z, p.eps_r, p.eps_t] {
                        assert!(v.is_finite(), "non-finite response {v} at {p:?} for {text}");
                    }
                }
            }
        },
    }
}

proptest! {
    #![proptest_config(config(256))]

    #[test]
    fn response_never_panics_and_ok_values_are_finite(
        layers in prop::collection::vec(layer(), 1..5),
        radius in prop_oneof![3 => 0.05..0.3f64, 1 => awkward()],
        pressure in prop_oneof![3 => 0.1..1.5f64, 1 => awkward()],
        raw_points in prop::collection::vec((prop_oneof![3 => 0.0..2.0f64, 1 => awkward()], 0.0..1.0f64, 0u64..6, any::<bool>()), 1..4),
    ) {
        // Depths: some exactly on the interfaces of the (finite, positive part of the) stack.
        let mut tops = vec![0.0];
        for l in &layers[..layers.len() - 1] {
            let last = *tops.last().unwrap();
            tops.push(last + if l.thickness_m.is_finite() { l.thickness_m.abs() } else { 0.1 });
        }
        let points: Vec<(f64, f64, u64)> = raw_points
            .iter()
            .map(|&(r, frac, k, on_interface)| {
                let z = if on_interface { tops[(k as usize) % tops.len()] } else { frac * (tops.last().unwrap() + 0.5) };
                (r, z, k)
            })
            .collect();
        check_response(&request_json(&layers, radius, pressure, &points));
    }

    /// Physically valid requests (mostly), including extreme modulus ratios, ν = 0.5, points on
    /// interfaces (under either adjacent layer's index), at the surface, at the axis, far away.
    #[test]
    fn valid_responses_are_finite(
        layers in prop::collection::vec(
            (0.02..0.6f64, prop_oneof![1.0..100.0f64, 100.0..30_000.0f64, Just(1e5)], prop_oneof![3 => 0.15..0.49f64, 1 => Just(0.5)]),
            1..5,
        ),
        radius in 0.05..0.3f64,
        pressure in prop_oneof![0.1..1.5f64, Just(0.0), Just(-0.7)],
        raw_points in prop::collection::vec((prop_oneof![4 => 0.0..1.0f64, 1 => Just(0.0), 1 => 1.0..20.0f64], 0.0..1.0f64, any::<bool>(), any::<bool>()), 1..4),
    ) {
        let layers: Vec<LayerIn> = layers.into_iter().map(|(thickness_m, modulus_mpa, poisson)| LayerIn { thickness_m, modulus_mpa, poisson }).collect();
        let mut tops = vec![0.0];
        for l in &layers[..layers.len() - 1] {
            tops.push(tops.last().unwrap() + l.thickness_m);
        }
        let deepest = tops.last().unwrap() + 0.5;
        let points: Vec<(f64, f64, u64)> = raw_points
            .iter()
            .map(|&(r, frac, on_interface, upper)| {
                let z = if on_interface { tops[((frac * tops.len() as f64) as usize).min(tops.len() - 1)] } else { frac * deepest };
                // Depths in (0, 1 mm) are outside what the quadrature supports (the solver says
                // so with an input error, tested in tests/cli_response.rs): take the surface.
                let z = if z < 1e-3 { 0.0 } else { z };
                // The layer containing z (an interface belongs to both).
                let below = tops.iter().filter(|&&t| t <= z).count().max(1) - 1;
                let k = if on_interface && upper && below > 0 { below - 1 } else { below };
                (r, z, k as u64)
            })
            .collect();
        let text = request_json(&layers, radius, pressure, &points);
        let req = Request::from_json(&text, "req.json");
        prop_assert!(req.is_ok(), "a valid request is rejected: {:?}\n{text}", req.as_ref().err().map(|e| e.to_string()));
        let solved = req.unwrap().solve("req.json");
        prop_assert!(solved.is_ok(), "a valid request does not solve: {:?}\n{text}", solved.as_ref().err().map(|e| e.to_string()));
        check_response(&text);
    }

    #[test]
    fn response_request_parser_never_panics_on_arbitrary_text(text in "\\PC{0,160}") {
        check_response(&text);
    }

    #[test]
    fn response_request_parser_never_panics_on_json_like_text(
        text in "\\{(\"(layers|load|points|thickness_m|modulus_mpa|poisson|radius_m|pressure_mpa|r_m|z_m|layer)\":(-?[0-9]{1,3}(\\.[0-9])?|NaN|Infinity|null|\"x\"|\\[\\]|\\{\\}|\\[\\{\\}\\]),?){0,8}\\}"
    ) {
        check_response(&text);
    }
}

// ---------------------------------------------------------------------------------------------
// IRI and profile readers
// ---------------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(config(128))]

    #[test]
    fn iri_never_panics_and_is_finite_and_non_negative(
        dx in prop_oneof![3 => 0.05..0.5f64, 1 => awkward()],
        y in prop::collection::vec(prop_oneof![6 => -0.05..0.05f64, 1 => awkward()], 0..400),
    ) {
        match IriFilter::new(dx) {
            Err(e) => {
                let is_input = matches!(e, Error::Input { .. });
                prop_assert!(is_input, "{}", e);
            }
            Ok(f) => {
                if let Ok(iri) = f.iri(&y) {
                    prop_assert!(iri.is_finite() && iri >= 0.0, "{iri}");
                }
            }
        }
    }

    #[test]
    fn profile_csv_reader_never_panics(text in "\\PC{0,200}") {
        if let Err(e) = parse_profile_csv(&text, "p.csv") {
            prop_assert!(names_source(&e, "p.csv"), "{e}");
        }
    }

    #[test]
    fn profile_csv_reader_never_panics_on_csv_like_text(
        rows in prop::collection::vec((prop_oneof![3 => 0.0..10.0f64, 1 => awkward()], awkward()), 0..40),
        header in prop_oneof![Just("distance_m,elevation_m"), Just("distance_m, elevation_m"), Just("x,y"), Just("")],
        decimals in 0usize..6,
    ) {
        let mut text = format!("{header}\n");
        for (i, (x, y)) in rows.iter().enumerate() {
            let x = if i % 3 == 0 { *x } else { i as f64 * 0.1 };
            text.push_str(&format!("{x:.decimals$},{y}\n"));
        }
        match parse_profile_csv(&text, "p.csv") {
            Ok(p) => prop_assert!(p.dx_m > 0.0 && p.elevation_m.iter().all(|v| v.is_finite())),
            Err(e) => prop_assert!(names_source(&e, "p.csv"), "{e}"),
        }
    }

    #[test]
    fn measured_thickness_reader_never_panics(
        rows in prop::collection::vec((prop_oneof![3 => 0.0..10.0f64, 1 => awkward()], awkward()), 0..40),
        text in "\\PC{0,100}",
    ) {
        let mut csv = String::from("distance_m,thickness_m\n");
        for (i, (x, t)) in rows.iter().enumerate() {
            let x = if i % 4 == 0 { *x } else { i as f64 * 0.1 };
            csv.push_str(&format!("{x},{t}\n"));
        }
        for input in [csv, text] {
            match spec::parse_thickness_csv(&input, "h.csv") {
                Ok((dx, t)) => prop_assert!(dx > 0.0 && t.iter().all(|v| v.is_finite() && *v > 0.0)),
                Err(e) => prop_assert!(names_source(&e, "h.csv"), "{e}"),
            }
        }
    }

    #[test]
    fn erd_reader_never_panics(text in "\\PC{0,200}") {
        if let Err(e) = parse_erd(&text, "p.erd") {
            prop_assert!(names_source(&e, "p.erd"), "{e}");
        }
    }

    #[test]
    fn erd_reader_never_panics_on_erd_like_text(
        nchan in prop_oneof![Just("1".to_owned()), Just("2".to_owned()), Just("0".to_owned()), Just("-3".to_owned()), Just("x".to_owned()), Just("99999999999".to_owned())],
        npts in prop_oneof![Just("3".to_owned()), Just("0".to_owned()), Just("1".to_owned()), Just("4".to_owned()), Just("1e9".to_owned())],
        dt in prop_oneof![Just("0.1".to_owned()), Just("0".to_owned()), Just("-1".to_owned()), Just("NaN".to_owned()), Just("inf".to_owned())],
        units in prop_oneof![Just("mm"), Just("m"), Just("furlong"), Just("")],
        xunits in prop_oneof![Just("m"), Just("ft"), Just("km"), Just("parsec")],
        scale in prop_oneof![Just("1.0"), Just("0"), Just("NaN"), Just("1.0, 2.0"), Just("")],
        data in prop::collection::vec(awkward(), 0..10),
    ) {
        let values: Vec<String> = data.iter().map(|v| format!("{v}")).collect();
        let text = format!(
            "ERDFILEV2.00\n{nchan}, {npts}, 1, 1, 0, {dt}, 0\nTITLE   t\nSHORTNAMLeft    Right\nUNITSNAM{units}      {units}\nSCALFACT{scale}\nXUNITS  {xunits}\nEND\n{}\n",
            values.join(" ")
        );
        match parse_erd(&text, "p.erd") {
            Ok(f) => {
                for c in 0..3 {
                    if let Ok(p) = f.profile(c, "p.erd") {
                        prop_assert!(p.dx_m > 0.0 && p.dx_m.is_finite() && p.elevation_m.iter().all(|v| v.is_finite()));
                    }
                }
            }
            Err(e) => prop_assert!(names_source(&e, "p.erd"), "{e}"),
        }
    }
}
