//! The `wlppm response` JSON contract (docs/model.md §5).
//!
//! Input:
//! `{"layers":[{"thickness_m","modulus_mpa","poisson"},…,{"modulus_mpa","poisson"}],
//!   "load":{"radius_m","pressure_mpa"},"points":[{"r_m","z_m","layer"}]}` — the last layer is the
//! semi-infinite subgrade (no thickness); `layer` is the 0-based layer whose solution applies
//! (an interface depth belongs to both layers it separates).
//!
//! Output: `{"points":[{"r_m","z_m","layer","u_z_m","sigma_z_mpa","sigma_r_mpa","sigma_t_mpa",
//! "eps_z","eps_r","eps_t"}]}`; tension positive, z and u_z positive downward, MPa and m.
//!
//! Parsing goes through `serde_json::Value` by hand so that every problem is reported with its
//! field path (`layers[1].thickness_m`); unknown fields are errors. JSON has no NaN or Infinity;
//! the bare tokens `NaN`, `Infinity`, `-Infinity` (as written by some tools) are accepted by the
//! reader only to be rejected with the field that holds them.

use super::solver::{self, Base, CircularLoad, Layer, Point, Quadrature, Structure, Work};
use crate::{Error, Result};
use serde::Serialize;
use serde_json::{Map, Value};

/// A validated `wlppm response` request.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    /// The layered structure.
    pub structure: Structure,
    /// The circular load.
    pub load: CircularLoad,
    /// Response points (depths validated against their layers).
    pub points: Vec<Point>,
}

/// One output point (field order is the contract's).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OutputPoint {
    /// Radial distance (m).
    pub r_m: f64,
    /// Depth (m).
    pub z_m: f64,
    /// Layer index whose solution applies.
    pub layer: usize,
    /// Vertical displacement (m, downward positive).
    pub u_z_m: f64,
    /// Vertical stress (MPa, tension positive).
    pub sigma_z_mpa: f64,
    /// Radial stress (MPa).
    pub sigma_r_mpa: f64,
    /// Tangential stress (MPa).
    pub sigma_t_mpa: f64,
    /// Vertical strain.
    pub eps_z: f64,
    /// Radial strain.
    pub eps_r: f64,
    /// Tangential strain.
    pub eps_t: f64,
}

/// The output document.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Output {
    /// One entry per requested point, in request order.
    pub points: Vec<OutputPoint>,
}

/// Replaces bare `NaN`, `Infinity`, `-Infinity` tokens outside strings by the strings
/// `"NaN"`, `"Infinity"`, `"-Infinity"` so that the field holding them can be named.
fn quote_non_finite_tokens(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len() + 16);
    let mut i = 0;
    let mut last = 0;
    let mut in_string = false;
    while i < b.len() {
        let c = b[i];
        if in_string {
            if c == b'\\' {
                i += 2;
                continue;
            }
            if c == b'"' {
                in_string = false;
            }
            i += 1;
            continue;
        }
        if c == b'"' {
            in_string = true;
            i += 1;
            continue;
        }
        let boundary = i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
        if boundary {
            for tok in ["-Infinity", "Infinity", "NaN"] {
                let end = i + tok.len();
                // Compare bytes: `i` may lie inside a multi-byte character of `text`.
                if b[i..].starts_with(tok.as_bytes()) && (end == b.len() || !b[end].is_ascii_alphanumeric()) {
                    out.push_str(&text[last..i]);
                    out.push('"');
                    out.push_str(tok);
                    out.push('"');
                    i = end;
                    last = end;
                    break;
                }
            }
        }
        i += 1;
    }
    out.push_str(&text[last.min(text.len())..]);
    out
}

struct Ctx<'a> {
    source: &'a str,
}

impl Ctx<'_> {
    fn err(&self, field: impl Into<String>, problem: impl Into<String>, fix: Option<&str>) -> Error {
        Error::input(self.source, field, problem, fix)
    }

    fn object<'v>(&self, v: &'v Value, field: &str, allowed: &[&str]) -> Result<&'v Map<String, Value>> {
        let obj = v.as_object().ok_or_else(|| self.err(field, format!("must be an object, got {}", kind(v)), None))?;
        for key in obj.keys() {
            if !allowed.contains(&key.as_str()) {
                let path = if field.is_empty() { key.clone() } else { format!("{field}.{key}") };
                return Err(self.err(path, "unknown field", Some(&format!("allowed fields: {}", allowed.join(", ")))));
            }
        }
        Ok(obj)
    }

    fn number(&self, obj: &Map<String, Value>, field: &str, key: &str) -> Result<f64> {
        let path = if field.is_empty() { key.to_string() } else { format!("{field}.{key}") };
        match obj.get(key) {
            None => Err(self.err(path, "is missing", None)),
            Some(Value::Number(n)) => match n.as_f64() {
                Some(x) if x.is_finite() => Ok(x),
                _ => Err(self.err(path, "must be a finite number", None)),
            },
            Some(Value::String(s)) if matches!(s.as_str(), "NaN" | "Infinity" | "-Infinity") => {
                Err(self.err(path, format!("must be a finite number, got {s}"), None))
            }
            Some(v) => Err(self.err(path, format!("must be a number, got {}", kind(v)), None)),
        }
    }

    fn array<'v>(&self, obj: &'v Map<String, Value>, key: &str) -> Result<&'v Vec<Value>> {
        match obj.get(key) {
            None => Err(self.err(key, "is missing", None)),
            Some(Value::Array(a)) => Ok(a),
            Some(v) => Err(self.err(key, format!("must be an array, got {}", kind(v)), None)),
        }
    }
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// Renames the solver's generic source to the request's source.
fn sourced(e: Error, source: &str) -> Error {
    match e {
        Error::Input { source_name, field, problem, fix } if source_name == solver::SOURCE => {
            Error::Input { source_name: source.to_string(), field, problem, fix }
        }
        other => other,
    }
}

impl Request {
    /// Parses and validates a request; `source` names it in errors (the file path).
    pub fn from_json(text: &str, source: &str) -> Result<Self> {
        let ctx = Ctx { source };
        let value: Value = serde_json::from_str(&quote_non_finite_tokens(text)).map_err(|e| {
            ctx.err("(document)", format!("malformed JSON: {e}"), Some("see docs/model.md §5 for the request format"))
        })?;
        let root = ctx.object(&value, "", &["layers", "load", "points"])?;
        let layers = ctx.array(root, "layers")?;
        if layers.is_empty() {
            return Err(ctx.err(
                "layers",
                "must contain at least one layer",
                Some("list the layers top down; the last one is the semi-infinite subgrade and has no thickness_m"),
            ));
        }
        let n = layers.len();
        let mut finite = Vec::with_capacity(n - 1);
        for (i, l) in layers.iter().enumerate() {
            let field = format!("layers[{i}]");
            let obj = ctx.object(l, &field, &["thickness_m", "modulus_mpa", "poisson"])?;
            let modulus_mpa = ctx.number(obj, &field, "modulus_mpa")?;
            let poisson = ctx.number(obj, &field, "poisson")?;
            if i + 1 < n {
                let thickness_m = ctx.number(obj, &field, "thickness_m")?;
                finite.push(Layer { thickness_m, modulus_mpa, poisson });
            } else {
                if obj.contains_key("thickness_m") {
                    return Err(ctx.err(
                        format!("{field}.thickness_m"),
                        "the last layer is the semi-infinite subgrade and has no thickness",
                        Some("remove thickness_m from the last layer, or add the subgrade below it"),
                    ));
                }
                let structure = Structure::new(finite.clone(), Base::HalfSpace { modulus_mpa, poisson })
                    .map_err(|e| sourced(e, source))?;
                let load_v = root.get("load").ok_or_else(|| ctx.err("load", "is missing", None))?;
                let load_obj = ctx.object(load_v, "load", &["radius_m", "pressure_mpa"])?;
                let load = CircularLoad {
                    radius_m: ctx.number(load_obj, "load", "radius_m")?,
                    pressure_mpa: ctx.number(load_obj, "load", "pressure_mpa")?,
                };
                if load.radius_m <= 0.0 {
                    return Err(ctx.err("load.radius_m", format!("must be > 0, got {}", load.radius_m), None));
                }
                let pts = ctx.array(root, "points")?;
                if pts.is_empty() {
                    return Err(ctx.err("points", "must contain at least one point", None));
                }
                let mut points = Vec::with_capacity(pts.len());
                for (j, p) in pts.iter().enumerate() {
                    let field = format!("points[{j}]");
                    let obj = ctx.object(p, &field, &["r_m", "z_m", "layer"])?;
                    let r_m = ctx.number(obj, &field, "r_m")?;
                    let z_m = ctx.number(obj, &field, "z_m")?;
                    let layer = match obj.get("layer") {
                        None => {
                            return Err(ctx.err(
                                format!("{field}.layer"),
                                "is missing",
                                Some("give the 0-based layer index"),
                            ))
                        }
                        Some(v) => v.as_u64().ok_or_else(|| {
                            ctx.err(format!("{field}.layer"), format!("must be a non-negative integer, got {v}"), None)
                        })? as usize,
                    };
                    if r_m < 0.0 {
                        return Err(ctx.err(format!("{field}.r_m"), format!("must be ≥ 0, got {r_m}"), None));
                    }
                    let z = structure.check_depth(&field, z_m, layer).map_err(|e| sourced(e, source))?;
                    points.push(Point { r_m, z_m: z, layer });
                }
                return Ok(Request { structure, load, points });
            }
        }
        unreachable!("the loop returns at the last layer")
    }

    /// Solves the request with the default quadrature.
    pub fn solve(&self, source: &str) -> Result<(Output, Work)> {
        let sol =
            self.structure.solve(&self.load, &self.points, &Quadrature::default()).map_err(|e| sourced(e, source))?;
        let points = sol
            .responses
            .iter()
            .zip(&self.points)
            .map(|(r, p)| OutputPoint {
                r_m: p.r_m,
                z_m: p.z_m,
                layer: p.layer,
                u_z_m: r.u_z,
                sigma_z_mpa: r.sigma_z,
                sigma_r_mpa: r.sigma_r,
                sigma_t_mpa: r.sigma_t,
                eps_z: r.eps_z,
                eps_r: r.eps_r,
                eps_t: r.eps_t,
            })
            .collect::<Vec<OutputPoint>>();
        // Finite inputs can still overflow f64 (e.g. a 1e-300 MPa layer under 1e300 MPa): say
        // so instead of printing inf.
        for (i, p) in points.iter().enumerate() {
            let values = [p.u_z_m, p.sigma_z_mpa, p.sigma_r_mpa, p.sigma_t_mpa, p.eps_z, p.eps_r, p.eps_t];
            if values.iter().any(|v| !v.is_finite()) {
                return Err(Error::input(
                    source,
                    format!("points[{i}]"),
                    "the response overflows (it is not finite in double precision)",
                    Some("check the units: moduli and pressure in MPa, lengths in m"),
                ));
            }
        }
        Ok((Output { points }, sol.work))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(text: &str) -> String {
        match Request::from_json(text, "t.json").unwrap_err() {
            Error::Input { field, source_name, .. } => {
                assert_eq!(source_name, "t.json");
                field
            }
            e => panic!("{e}"),
        }
    }

    const GOOD: &str = r#"{"layers":[{"thickness_m":0.1,"modulus_mpa":3000,"poisson":0.35},{"modulus_mpa":50,"poisson":0.5}],
        "load":{"radius_m":0.15,"pressure_mpa":0.7},"points":[{"r_m":0,"z_m":0.1,"layer":1}]}"#;

    #[test]
    fn good_request_parses_and_bad_fields_are_named() {
        let r = Request::from_json(GOOD, "t.json").unwrap();
        assert_eq!(r.points.len(), 1);
        assert_eq!(field_of(&GOOD.replace("0.1,\"mod", "-0.1,\"mod")), "layers[0].thickness_m");
        assert_eq!(field_of(&GOOD.replace("0.35", "NaN")), "layers[0].poisson");
        assert_eq!(field_of(&GOOD.replace("0.35", "\"NaN\"")), "layers[0].poisson");
        assert_eq!(field_of(&GOOD.replace("0.35", "null")), "layers[0].poisson");
        assert_eq!(field_of(&GOOD.replace("\"poisson\":0.5", "\"poisson\":0.6")), "layers[1].poisson");
        assert_eq!(field_of(&GOOD.replace("\"z_m\":0.1,\"layer\":1", "\"z_m\":0.05,\"layer\":1")), "points[0].z_m");
        assert_eq!(field_of(&GOOD.replace("\"layer\":1", "\"layer\":2")), "points[0].layer");
        assert_eq!(field_of(&GOOD.replace("\"radius_m\":0.15", "\"radius_m\":Infinity")), "load.radius_m");
        assert_eq!(
            field_of(&GOOD.replace("{\"modulus_mpa\":50", "{\"thickness_m\":1,\"modulus_mpa\":50")),
            "layers[1].thickness_m"
        );
        assert_eq!(field_of(&GOOD.replace("\"r_m\":0", "\"r_m\":0,\"x\":1")), "points[0].x");
        assert_eq!(field_of(r#"{"layers":[],"load":{},"points":[]}"#), "layers");
        assert_eq!(field_of("{\"layers\": [ "), "(document)");
    }

    #[test]
    fn non_finite_tokens_are_quoted_only_outside_strings() {
        assert_eq!(
            quote_non_finite_tokens(r#"{"a": NaN, "b": "NaN x", "c": -Infinity}"#),
            r#"{"a": "NaN", "b": "NaN x", "c": "-Infinity"}"#
        );
        assert_eq!(quote_non_finite_tokens(r#"{"NaNa": 1}"#), r#"{"NaNa": 1}"#);
    }
}
