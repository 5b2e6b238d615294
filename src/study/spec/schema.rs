//! Pass 1 of a study file's validation, its structure: the schema of every table and field
//! (names, types, accepted integer ranges, placeholders), the walk of the parsed tree that reports
//! unknown fields (with the closest known name), wrong types and missing required fields, and
//! the field catalogue sensitivity factors are checked against ([`field_kind`], [`leaf_fields`]).

use std::path::Path;

use super::*;

/// The generic tree both TOML and JSON study files are checked as.
pub type Tree = toml::map::Map<String, toml::Value>;

/// The type of a field in the study-file schema.
#[derive(Debug, Clone, Copy)]
pub(super) enum Ty {
    /// A number (integer or float); the unit is in the field name.
    Num,
    /// A whole number in `min ..= max` (the Rust type's range; finer ranges are semantic checks).
    Int { min: i64, max: i64 },
    /// `true` / `false`.
    Bool,
    /// Text (also paths).
    Str,
    /// One of these strings.
    Enum(&'static [&'static str]),
    /// A table with these fields.
    Table(&'static [Field]),
    /// A table whose fields depend on the string field `tag` (serde's internally tagged enum).
    Tagged { tag: &'static str, variants: &'static [(&'static str, &'static [Field])] },
    /// An array of values of one type.
    List(&'static Ty),
    /// An array of tables (`[[name]]`).
    Tables(&'static [Field]),
}

/// Value a required field gets after its problem is reported, so the typed file can still be
/// built and the semantic checks can run (their findings on this path are dropped).
#[derive(Debug, Clone, Copy)]
pub(super) enum Ph {
    Num(f64),
    Int(i64),
    Str(&'static str),
}

/// One field of a table.
#[derive(Debug, Clone, Copy)]
pub(super) struct Field {
    pub(super) name: &'static str,
    pub(super) ty: Ty,
    /// `Some` for a required field (serde has no default), with its placeholder; tables, arrays
    /// and tagged tables use an empty/auto placeholder and ignore the value.
    pub(super) required: Option<Ph>,
}

pub(super) const fn opt(name: &'static str, ty: Ty) -> Field {
    Field { name, ty, required: None }
}
pub(super) const fn req(name: &'static str, ty: Ty, ph: Ph) -> Field {
    Field { name, ty, required: Some(ph) }
}
pub(super) const AUTO: Ph = Ph::Int(0);
pub(super) const USIZE: Ty = Ty::Int { min: 0, max: i64::MAX };
pub(super) const U64: Ty = Ty::Int { min: 0, max: i64::MAX };
// Integer fields with their real accepted range (the semantic checks in `validate_with` use the
// same bounds), so a value outside it is reported once with the range that is really accepted.
pub(super) const REPLICATES: Ty = Ty::Int { min: 1, max: MAX_REALIZATIONS as i64 };
pub(super) const COUNT: Ty = Ty::Int { min: 1, max: u32::MAX as i64 };
pub(super) const MONTH: Ty = Ty::Int { min: 1, max: 12 };
pub(super) const LEVELS: Ty = Ty::Int { min: 1, max: 100 };
pub(super) const SUBSTEPS: Ty = Ty::Int { min: 1, max: 4096 };
pub(super) const H_NODES: Ty = Ty::Int { min: 4, max: 64 };
pub(super) const E_NODES: Ty = Ty::Int { min: 4, max: 128 };
pub(super) const SPEEDS: Ty = Ty::Int { min: 1, max: 10 };

pub(super) const STUDY: &[Field] = &[
    req("name", Ty::Str, Ph::Str("")),
    req("seed", U64, Ph::Int(0)),
    req("replicates", REPLICATES, Ph::Int(1)),
    opt("description", Ty::Str),
];
pub(super) const SECTION: &[Field] = &[
    opt("length_m", Ty::Num),
    opt("dx_m", Ty::Num),
    opt("subsection_m", Ty::Num),
    opt("lead_in_m", Ty::Num),
    opt("lead_out_m", Ty::Num),
];
pub(super) const ASPHALT: &[Field] = &[
    req("thickness_mm", Ty::Num, Ph::Num(125.0)),
    opt("poisson", Ty::Num),
    opt("initial_penetration", Ty::Num),
    opt("binder_volume_percent", Ty::Num),
    opt("air_voids_percent", Ty::Num),
    opt("ageing", Ty::Bool),
    opt("ageing_lambda_c2_per_h", Ty::Num),
];
pub(super) const GRANULAR: &[Field] =
    &[opt("thickness_mm", Ty::Num), opt("modulus_mpa", Ty::Num), opt("poisson", Ty::Num)];
pub(super) const SUBGRADE: &[Field] = &[opt("cbr_percent", Ty::Num), opt("poisson", Ty::Num)];
pub(super) const PAVEMENT: &[Field] = &[
    req("asphalt", Ty::Table(ASPHALT), AUTO),
    opt("granular", Ty::Table(GRANULAR)),
    opt("subgrade", Ty::Table(SUBGRADE)),
];
pub(super) const SURFACE: &[Field] =
    &[opt("initial_iri_mm_per_m", Ty::Num), opt("profile_file", Ty::Str), opt("profile_channel", USIZE)];
pub(super) const THICKNESS: &[Field] = &[
    opt("cov", Ty::Num),
    opt("levels", LEVELS),
    opt("section_mean", Ty::Enum(&["free", "nominal"])),
    opt("cov_basis", Ty::Enum(&["all-wavelengths", "section"])),
    opt("thickness_file", Ty::Str),
];
pub(super) const CLIMATE: &[Field] = &[
    req("air_max_c", Ty::Num, Ph::Num(18.0)),
    req("air_min_c", Ty::Num, Ph::Num(4.0)),
    opt("warmest_month", MONTH),
    opt("increment_temperature", Ty::Enum(&["per-month", "averaged"])),
];
pub(super) const TRAFFIC: &[Field] = &[
    opt("passes_per_year", Ty::Num),
    req("horizon_passes", Ty::Num, Ph::Num(1e6)),
    opt("increment_months", COUNT),
    opt("increments", COUNT),
    opt("max_horizon_passes", Ty::Num),
];
pub(super) const DAMAGE: &[Field] = &[
    opt("fatigue_constant", Ty::Num),
    opt("cycle_counting", Ty::Enum(&["peak", "rainflow"])),
    opt("modulus_feedback", Ty::Bool),
    opt("profile_feedback", Ty::Bool),
    opt("modulus_residual_ratio", Ty::Num),
    opt("modulus_levels", LEVELS),
    opt("modulus_stepping", Ty::Enum(&["nearest", "when-reached", "continuous"])),
    opt("modulus_averaging_m", Ty::Num),
    opt("viscous_method", Ty::Enum(&["elastic-viscous-analogy", "deviator-integral"])),
    opt("subgrade_strain_position", Ty::Enum(&["under-tyre", "between-tyres"])),
];
pub(super) const CRITERIA: &[Field] = &[
    opt("percentile", Ty::Num),
    opt("critical_rut_mm", Ty::Num),
    opt("critical_fatigue", Ty::Num),
    opt("failure_rut_mm", Ty::Num),
    opt("failure_fatigue", Ty::Num),
    opt("baseline_case", Ty::Str),
    opt("reference_case", Ty::Str),
    opt("stop_rut_mm", Ty::Num),
];
pub(super) const LAW: &[Field] = &[req("l1_mm", Ty::Num, Ph::Num(4.63e6)), req("l2", Ty::Num, Ph::Num(3.5))];
pub(super) const SUSPENSION: &[Field] = &[
    req("sprung_mass_kg", Ty::Num, Ph::Num(4500.0)),
    req("unsprung_mass_kg", Ty::Num, Ph::Num(500.0)),
    req("suspension_stiffness_n_per_m", Ty::Num, Ph::Num(1.6e6)),
    opt("suspension_damping_ns_per_m", Ty::Num),
    opt("suspension_damping_ratio", Ty::Num),
    req("tyre_stiffness_n_per_m", Ty::Num, Ph::Num(3.5e6)),
    opt("tyre_damping_ns_per_m", Ty::Num),
];
pub(super) const RADIUS: &[Field] = &[req("radius_m", Ty::Num, Ph::Num(0.108))];
pub(super) const DUAL: &[Field] = &[req("radius_m", Ty::Num, Ph::Num(0.108)), req("spacing_m", Ty::Num, Ph::Num(0.35))];
/// The tyre kinds (the tags of [`TYRE`]).
pub(super) const TYRE_KINDS: &[&str] = &["dual", "single", "super-single"];
pub(super) const TYRE: Ty =
    Ty::Tagged { tag: "kind", variants: &[("dual", DUAL), ("single", RADIUS), ("super-single", RADIUS)] };
pub(super) const VEHICLE: &[Field] = &[
    req("name", Ty::Str, Ph::Str("")),
    req("suspension", Ty::Table(SUSPENSION), AUTO),
    req("speed_m_per_s", Ty::Num, Ph::Num(20.0)),
    req("share", Ty::Num, Ph::Num(1.0)),
    req("tyre", TYRE, AUTO),
    opt("speed_range_m_per_s", Ty::List(&Ty::Num)),
];
pub(super) const BODY: &[Field] = &[
    req("name", Ty::Str, Ph::Str("")),
    req("mass_kg", Ty::Num, Ph::Num(1.0)),
    req("pitch_inertia_kg_m2", Ty::Num, Ph::Num(1.0)),
    req("cg_m", Ty::Num, Ph::Num(0.0)),
    req("front_m", Ty::Num, Ph::Num(-1.0)),
    req("rear_m", Ty::Num, Ph::Num(1.0)),
];
pub(super) const COUPLING: &[Field] = &[
    req("leading", Ty::Str, Ph::Str("")),
    req("trailing", Ty::Str, Ph::Str("")),
    req("position_m", Ty::Num, Ph::Num(0.0)),
];
pub(super) const FRICTION: &[Field] =
    &[req("coulomb_force_n", Ty::Num, Ph::Num(3e3)), req("deflection_m", Ty::Num, Ph::Num(1e-3))];
pub(super) const AXLE_GROUP: &[Field] = &[
    req("name", Ty::Str, Ph::Str("")),
    req("body", Ty::Str, Ph::Str("")),
    req("arrangement", Ty::Enum(&["independent", "load-sharing"]), AUTO),
    req("positions_m", Ty::List(&Ty::Num), AUTO),
    req("unsprung_mass_kg", Ty::Num, Ph::Num(500.0)),
    req("suspension_stiffness_n_per_m", Ty::Num, Ph::Num(1.6e6)),
    req("suspension_damping_ns_per_m", Ty::Num, Ph::Num(15e3)),
    req("tyre_stiffness_n_per_m", Ty::Num, Ph::Num(3.5e6)),
    opt("tyre_damping_ns_per_m", Ty::Num),
    opt("tyre", TYRE),
    opt("friction", Ty::Table(FRICTION)),
];
pub(super) const PITCH_PLANE: &[Field] = &[
    req("bodies", Ty::Tables(BODY), AUTO),
    opt("couplings", Ty::Tables(COUPLING)),
    req("axle_groups", Ty::Tables(AXLE_GROUP), AUTO),
];
pub(super) const ARTICULATED: &[Field] = &[
    req("name", Ty::Str, Ph::Str("")),
    opt("preset", Ty::Enum(crate::vehicle::articulated::PRESETS)),
    opt("model", Ty::Table(PITCH_PLANE)),
    req("speed_m_per_s", Ty::Num, Ph::Num(20.0)),
    req("share", Ty::Num, Ph::Num(1.0)),
    opt("speed_range_m_per_s", Ty::List(&Ty::Num)),
];
pub(super) const FLEET: &[Field] = &[
    req("name", Ty::Str, Ph::Str("")),
    opt("preset", Ty::Enum(crate::vehicle::Fleet::PRESETS)),
    opt("vehicles", Ty::Tables(VEHICLE)),
    opt("articulated", Ty::Tables(ARTICULATED)),
    opt("speeds_per_band", SPEEDS),
    opt("suspension_damping_ratio", Ty::Num),
];
pub(super) const CASE: &[Field] = &[
    req("name", Ty::Str, Ph::Str("")),
    req("profile", Ty::Enum(&["smooth", "random"]), AUTO),
    req("thickness", Ty::Enum(&["uniform", "random"]), AUTO),
    req("loads", Ty::Enum(&["dynamic", "static"]), AUTO),
    opt("modulus_feedback", Ty::Bool),
    opt("profile_feedback", Ty::Bool),
];
pub(super) const CASES: &[Field] = &[req("run", Ty::List(&Ty::Str), AUTO), opt("custom", Ty::Tables(CASE))];
pub(super) const OUTPUT: &[Field] = &[
    opt("dir", Ty::Str),
    opt("snapshot_passes", Ty::List(&Ty::Num)),
    opt("histories", Ty::Enum(&["all", "replicate-0", "none"])),
    opt("curves", Ty::Enum(&["to-horizon", "to-outputs"])),
];
pub(super) const NUMERICS: &[Field] = &[
    opt("vehicle_substeps", SUBSTEPS),
    opt("table_thickness_nodes", H_NODES),
    opt("table_modulus_nodes", E_NODES),
    opt("refresh_tolerance", Ty::Num),
];

pub(super) const TARGET: &[Field] = &[
    req("name", Ty::Str, Ph::Str("")),
    req("quantity", Ty::Str, Ph::Str("failure_passes")),
    req("case", Ty::Str, Ph::Str("")),
    req("l2", Ty::Num, Ph::Num(3.5)),
    req("observed", Ty::Num, Ph::Num(0.0)),
    opt("observation_sd", Ty::Num),
    opt("discrepancy_sd", Ty::Num),
    opt("single_realization", Ty::Bool),
    opt("kind", Ty::Enum(&["printed", "implied"])),
    opt("source", Ty::Str),
];

/// The whole study file ([`StudyFile`]).
pub(super) const SCHEMA: &[Field] = &[
    req("study", Ty::Table(STUDY), AUTO),
    opt("section", Ty::Table(SECTION)),
    req("pavement", Ty::Table(PAVEMENT), AUTO),
    opt("surface", Ty::Table(SURFACE)),
    opt("thickness", Ty::Table(THICKNESS)),
    req("climate", Ty::Table(CLIMATE), AUTO),
    req("traffic", Ty::Table(TRAFFIC), AUTO),
    opt("damage", Ty::Table(DAMAGE)),
    opt("criteria", Ty::Table(CRITERIA)),
    req("subgrade_laws", Ty::Tables(LAW), AUTO),
    req("fleets", Ty::Tables(FLEET), AUTO),
    req("cases", Ty::Table(CASES), AUTO),
    opt("output", Ty::Table(OUTPUT)),
    opt("numerics", Ty::Table(NUMERICS)),
    opt("targets", Ty::Tables(TARGET)),
];

/// The fix for an integer field outside its range, by field name.
pub(super) fn int_fix(path: &str) -> String {
    match path.rsplit('.').next().unwrap_or(path) {
        "replicates" => format!(
            "100 replicates give confidence intervals; the whole study (replicates × laws × fleets × cases) may \
             expand to at most {MAX_REALIZATIONS} realizations"
        ),
        "levels" => "the paper uses 6 thickness levels".to_owned(),
        "modulus_levels" => "the paper uses 9 (10 % steps)".to_owned(),
        "warmest_month" => "7 (July) for the UK".to_owned(),
        "increment_months" => "1 (one month per increment) follows the climate month by month".to_owned(),
        "increments" => "e.g. 80, or give increment_months instead".to_owned(),
        "vehicle_substeps" => "the default 1 is exact between contact switches".to_owned(),
        "table_thickness_nodes" => "the default is 9".to_owned(),
        "table_modulus_nodes" => "the default is 13".to_owned(),
        "seed" => "any whole number ≥ 0, e.g. 20240611".to_owned(),
        "speeds_per_band" => "each extra speed adds a full vehicle simulation; 3 resolves a band well".to_owned(),
        _ => "write a whole number in that range".to_owned(),
    }
}

/// An accepted example value of an integer field, by field name (else the range's lower end).
fn int_example(path: &str, min: i64) -> i64 {
    match path.rsplit('.').next().unwrap_or(path) {
        "replicates" => 100,
        "levels" => 6,
        "modulus_levels" => 9,
        "warmest_month" => 7,
        "increment_months" | "vehicle_substeps" => 1,
        "increments" => 80,
        "table_thickness_nodes" => 9,
        "table_modulus_nodes" => 13,
        "seed" => 20240611,
        "speeds_per_band" => 3,
        _ => min.max(1),
    }
}

/// The fix for a value of the wrong type: how to write a value of `ty` at `path`.
pub(super) fn type_fix(path: &str, ty: &Ty) -> String {
    let name = path.rsplit('.').next().unwrap_or(path);
    let name = name.split('[').next().unwrap_or(name);
    match ty {
        Ty::Num => "write a number without quotes, in the unit of the field name's suffix (_mm, _m, _mpa, _percent, …)"
            .to_owned(),
        Ty::Int { min, .. } => {
            format!("write a whole number without quotes, e.g. {name} = {}", int_example(path, *min))
        }
        Ty::Bool => format!("write {name} = true or {name} = false, without quotes"),
        Ty::Str => format!("write the text in double quotes: {name} = \"…\""),
        Ty::Enum(options) => format!("use one of {}", quoted(options)),
        Ty::Table(_) | Ty::Tagged { .. } => format!("write it as a table: a [{path}] section, or {name} = {{ … }}"),
        Ty::List(e) => format!(
            "write an array of {}s: {name} = [ … ]",
            type_name(e).trim_start_matches("a ").trim_start_matches("an ")
        ),
        Ty::Tables(_) => format!("write each entry as [[{path}]] (double brackets)"),
    }
}

pub(super) fn join(path: &str, name: &str) -> String {
    if path.is_empty() {
        name.to_owned()
    } else {
        format!("{path}.{name}")
    }
}

/// A placeholder of type `ty` (a required field's own placeholder when given).
pub(super) fn placeholder(ty: &Ty, ph: Option<Ph>) -> toml::Value {
    use toml::Value as V;
    match (ty, ph) {
        (Ty::Num, Some(Ph::Num(x))) => V::Float(x),
        (Ty::Int { .. }, Some(Ph::Int(i))) => V::Integer(i),
        (Ty::Str, Some(Ph::Str(s))) => V::String(s.to_owned()),
        (Ty::Num, _) => V::Float(0.0),
        (Ty::Int { min, .. }, _) => V::Integer((*min).max(0)),
        (Ty::Bool, _) => V::Boolean(false),
        (Ty::Str, _) => V::String(String::new()),
        (Ty::Enum(options), _) => V::String(options[0].to_owned()),
        (Ty::Table(fields), _) => V::Table(required_placeholders(fields)),
        (Ty::Tagged { tag, variants }, _) => {
            let mut t = required_placeholders(variants[0].1);
            t.insert((*tag).to_owned(), V::String(variants[0].0.to_owned()));
            V::Table(t)
        }
        (Ty::List(_) | Ty::Tables(_), _) => V::Array(Vec::new()),
    }
}

pub(super) fn required_placeholders(fields: &[Field]) -> Tree {
    fields
        .iter()
        .filter(|f| f.required.is_some())
        .map(|f| (f.name.to_owned(), placeholder(&f.ty, f.required)))
        .collect()
}

pub(super) fn describe(v: &toml::Value) -> String {
    use toml::Value as V;
    match v {
        V::String(s) => format!("the string {s:?}"),
        V::Integer(i) => format!("the integer {i}"),
        V::Float(x) => format!("the number {x:?}"),
        V::Boolean(b) => format!("{b}"),
        V::Datetime(d) => format!("the date-time {d}"),
        V::Array(a) => format!("an array of {} values", a.len()),
        V::Table(_) => "a table".to_owned(),
    }
}

pub(super) fn type_name(ty: &Ty) -> String {
    match ty {
        Ty::Num => "a number".into(),
        Ty::Int { min, .. } => format!("a whole number ≥ {min}"),
        Ty::Bool => "true or false".into(),
        Ty::Str => "a string".into(),
        Ty::Enum(o) => format!("one of {}", quoted(o)),
        Ty::Table(_) | Ty::Tagged { .. } => "a table".into(),
        Ty::List(e) => format!("an array of {}s", type_name(e).trim_start_matches("a ").trim_start_matches("an ")),
        Ty::Tables(_) => "an array of tables ([[…]] entries)".into(),
    }
}

pub(super) fn quoted(options: &[&str]) -> String {
    options.iter().map(|o| format!("{o:?}")).collect::<Vec<_>>().join(", ")
}

/// Levenshtein distance (for "did you mean" hints).
pub(super) fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, &cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != cb)).min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The closest of `options` to `word`, if it is close enough to be a likely typo (or differs only
/// in case or in its unit suffix, e.g. `thickness_m` for `thickness_mm`).
pub(super) fn closest<'a>(word: &str, options: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let lower = word.to_ascii_lowercase();
    let stem = |s: &str| s.rsplit_once('_').map_or(s.to_owned(), |(a, _)| a.to_owned());
    let mut best: Option<(usize, &str)> = None;
    for o in options {
        let d = if o.eq_ignore_ascii_case(word) || (stem(o) == stem(&lower) && o.contains('_')) {
            0
        } else {
            edit_distance(&lower, o)
        };
        if d <= (word.len() / 3).max(2) && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, o));
        }
    }
    best.map(|(_, o)| o)
}

/// Every schema path (`pavement.asphalt`, `fleets[].vehicles[].tyre`) whose table has a field
/// called `name`.
pub(super) fn tables_with_field(name: &str) -> Vec<String> {
    fn walk(fields: &[Field], path: &str, name: &str, out: &mut Vec<String>) {
        if fields.iter().any(|f| f.name == name) {
            out.push(path.to_owned());
        }
        for f in fields {
            match f.ty {
                Ty::Table(sub) => walk(sub, &join(path, f.name), name, out),
                Ty::Tables(sub) => walk(sub, &format!("{}[]", join(path, f.name)), name, out),
                Ty::Tagged { tag, variants } => {
                    let p = join(path, f.name);
                    if name == tag {
                        out.push(p.clone());
                    }
                    for (_, sub) in variants {
                        walk(sub, &p, name, out);
                    }
                }
                _ => {}
            }
        }
    }
    let mut out = Vec::new();
    walk(SCHEMA, "", name, &mut out);
    out.dedup();
    out
}

/// Pass 1: walks a tree against the schema, recording problems and repairing the tree.
pub(super) struct Structure<'a> {
    pub(super) src: &'a str,
    pub(super) errs: Vec<Error>,
    /// Paths with a structural problem (their semantic findings are dropped).
    pub(super) bad: Vec<String>,
    /// Paths present in the file (for checks of what the user wrote explicitly).
    pub(super) present: std::collections::BTreeSet<String>,
}

impl Structure<'_> {
    fn problem(&mut self, path: &str, problem: String, fix: Option<String>) {
        self.errs.push(Error::Input { source_name: self.src.to_owned(), field: path.to_owned(), problem, fix });
        self.bad.push(path.to_owned());
    }

    pub(super) fn table(&mut self, path: &str, t: &mut Tree, fields: &[Field], tag: Option<&str>) {
        let unknown: Vec<String> = t
            .keys()
            .filter(|k| Some(k.as_str()) != tag && !fields.iter().any(|f| f.name == k.as_str()))
            .cloned()
            .collect();
        for k in unknown {
            let here = if path.is_empty() { "the top level".to_owned() } else { format!("[{path}]") };
            let names: Vec<&str> = fields.iter().map(|f| f.name).chain(tag).collect();
            let fix = match closest(&k, names.iter().copied()) {
                Some(c) => format!("did you mean `{c}`?"),
                None => {
                    let elsewhere = tables_with_field(&k);
                    if elsewhere.is_empty() {
                        format!("the fields of {here} are: {}", names.join(", "))
                    } else {
                        let list: Vec<String> = elsewhere
                            .iter()
                            .take(3)
                            .map(|p| if p.is_empty() { "the top level".into() } else { format!("[{p}]") })
                            .collect();
                        format!("`{k}` belongs in {}", list.join(" or "))
                    }
                }
            };
            self.problem(&join(path, &k), format!("unknown field in {here}"), Some(fix));
            t.remove(&k);
        }
        for f in fields {
            let p = join(path, f.name);
            let ok = match t.get_mut(f.name) {
                None => {
                    if f.required.is_some() {
                        let fix = match (&f.ty, f.required) {
                            (Ty::Table(_), _) => format!("add a [{p}] table"),
                            (Ty::Tagged { tag, variants }, _) => {
                                format!(
                                    "add a `{p}` table with {tag} = one of {}",
                                    quoted(&variants.iter().map(|v| v.0).collect::<Vec<_>>())
                                )
                            }
                            (Ty::Tables(_), _) => format!("add at least one [[{p}]] entry"),
                            (Ty::List(_), _) => format!("add `{} = [ … ]` to [{path}]", f.name),
                            (Ty::Enum(o), _) => {
                                format!("add `{} = {:?}` (one of {}) to [{path}]", f.name, o[0], quoted(o))
                            }
                            (_, Some(Ph::Num(x))) => format!("add `{} = {x:?}` (for example) to [{path}]", f.name),
                            (_, Some(Ph::Int(i))) => format!("add `{} = {i}` (for example) to [{path}]", f.name),
                            (_, _) => format!("add `{} = \"…\"` to [{path}]", f.name),
                        };
                        self.problem(
                            &p,
                            "is required but missing".into(),
                            Some(fix.replace("to []", "at the top level")),
                        );
                        t.insert(f.name.to_owned(), placeholder(&f.ty, f.required));
                    }
                    continue;
                }
                Some(v) => {
                    self.present.insert(p.clone());
                    self.value(&p, v, &f.ty)
                }
            };
            if !ok {
                if f.required.is_some() {
                    t.insert(f.name.to_owned(), placeholder(&f.ty, f.required));
                } else {
                    t.remove(f.name);
                }
            }
        }
    }

    /// Checks `v` against `ty`, repairing inside containers. `false`: `v` itself has the wrong
    /// type (already reported); the caller removes or replaces it.
    fn value(&mut self, path: &str, v: &mut toml::Value, ty: &Ty) -> bool {
        use toml::Value as V;
        let wrong = |s: &mut Self, v: &V, fix: Option<String>| {
            s.problem(path, format!("must be {}, got {}", type_name(ty), describe(v)), fix);
            false
        };
        match (ty, &mut *v) {
            (Ty::Num, V::Float(_) | V::Integer(_)) => true,
            (Ty::Num, V::String(s)) => {
                let fix = if s.trim().parse::<f64>().is_ok() {
                    format!(
                        "write the number without quotes: {} = {}",
                        path.rsplit('.').next().unwrap_or(path),
                        s.trim()
                    )
                } else {
                    "write a number in the unit of the field name's suffix (_mm, _m, _mpa, _percent, …)".to_owned()
                };
                wrong(self, &v.clone(), Some(fix))
            }
            (Ty::Int { min, max }, V::Integer(i)) => {
                if *i < *min || *i > *max {
                    self.problem(
                        path,
                        format!("must be a whole number in {min} … {max}, got {i}"),
                        Some(int_fix(path)),
                    );
                    false
                } else {
                    true
                }
            }
            (Ty::Int { .. }, V::Float(x)) if x.is_finite() && x.fract() == 0.0 && x.abs() < 9e15 => {
                let fix = format!("write it without a decimal point: {}", *x as i64);
                wrong(self, &v.clone(), Some(fix))
            }
            (Ty::Int { .. }, V::String(s)) if s.trim().parse::<i64>().is_ok() => {
                let fix = format!("write the number without quotes: {}", s.trim());
                wrong(self, &v.clone(), Some(fix))
            }
            (Ty::Bool, V::Boolean(_)) | (Ty::Str, V::String(_)) => true,
            (Ty::Bool, V::String(s)) if ["true", "false"].contains(&s.trim().to_ascii_lowercase().as_str()) => {
                let fix = format!("write {} without quotes", s.trim().to_ascii_lowercase());
                wrong(self, &v.clone(), Some(fix))
            }
            (Ty::Enum(options), V::String(s)) => {
                if options.contains(&s.as_str()) {
                    return true;
                }
                let fix = match closest(s, options.iter().copied()) {
                    Some(c) => format!("did you mean {c:?}?"),
                    None => format!("use one of {}", quoted(options)),
                };
                self.problem(path, format!("unknown value {s:?}"), Some(fix));
                false
            }
            (Ty::Table(fields), V::Table(t)) => {
                self.table(path, t, fields, None);
                true
            }
            (Ty::Tagged { tag, variants }, V::Table(t)) => {
                let names: Vec<&str> = variants.iter().map(|v| v.0).collect();
                let tag_path = join(path, tag);
                match t.get(*tag) {
                    Some(V::String(k)) => match variants.iter().find(|v| v.0 == k.as_str()) {
                        Some((_, fields)) => {
                            self.present.insert(tag_path);
                            self.table(path, t, fields, Some(tag));
                            true
                        }
                        None => {
                            let fix = match closest(k, names.iter().copied()) {
                                Some(c) => format!("did you mean {c:?}?"),
                                None => format!("use one of {}", quoted(&names)),
                            };
                            self.problem(&tag_path, format!("unknown value {k:?}"), Some(fix));
                            false
                        }
                    },
                    Some(other) => {
                        let d = describe(other);
                        self.problem(
                            &tag_path,
                            format!("must be one of {}, got {d}", quoted(&names)),
                            Some(format!("write {tag} = {:?}", names[0])),
                        );
                        false
                    }
                    None => {
                        self.problem(
                            &tag_path,
                            "is required but missing".into(),
                            Some(format!("add `{tag} = ` one of {}", quoted(&names))),
                        );
                        false
                    }
                }
            }
            (Ty::List(elem), V::Array(items)) => {
                for (i, item) in items.iter_mut().enumerate() {
                    if !self.value(&format!("{path}[{i}]"), item, elem) {
                        *item = placeholder(elem, None);
                    }
                }
                true
            }
            (Ty::Tables(fields), V::Array(items)) => {
                for (i, item) in items.iter_mut().enumerate() {
                    let p = format!("{path}[{i}]");
                    if let V::Table(t) = item {
                        self.table(&p, t, fields, None);
                    } else {
                        let d = describe(item);
                        self.problem(
                            &p,
                            format!("must be a table, got {d}"),
                            Some(type_fix(path, &Ty::Tables(fields))),
                        );
                        *item = V::Table(required_placeholders(fields));
                    }
                }
                true
            }
            (Ty::Tables(_), V::Table(_)) => {
                let name = path.rsplit('.').next().unwrap_or(path);
                wrong(
                    self,
                    &v.clone(),
                    Some(format!("write each entry as [[{name}]] (double brackets), or `{name} = [{{…}}, …]`")),
                )
            }
            (Ty::List(_), V::Integer(_) | V::Float(_) | V::String(_)) => {
                let fix = format!(
                    "write a one-element array: [{}]",
                    match v {
                        V::String(s) => format!("{s:?}"),
                        V::Integer(i) => i.to_string(),
                        V::Float(x) => format!("{x:?}"),
                        _ => "…".to_owned(),
                    }
                );
                wrong(self, &v.clone(), Some(fix))
            }
            _ => {
                let fix = type_fix(path, ty);
                wrong(self, &v.clone(), Some(fix))
            }
        }
    }
}

/// Converts a JSON study document into the TOML tree (JSON `null` means "not given"; integers
/// beyond ±2⁶³ are rejected, as TOML cannot hold them either).
pub(super) fn json_to_tree(v: serde_json::Value, path: &str, s: &mut Structure<'_>) -> Option<toml::Value> {
    use serde_json::Value as J;
    use toml::Value as V;
    Some(match v {
        J::Null => return None,
        J::Bool(b) => V::Boolean(b),
        J::Number(n) => match (n.as_i64(), n.as_f64()) {
            (Some(i), _) => V::Integer(i),
            (None, _) if n.is_u64() => {
                s.problem(
                    path,
                    format!("{n} is beyond the largest supported integer 2^63 − 1"),
                    Some("use a smaller value".into()),
                );
                V::Integer(i64::MAX)
            }
            (None, Some(x)) => V::Float(x),
            (None, None) => V::Float(f64::NAN),
        },
        J::String(t) => V::String(t),
        J::Array(items) => V::Array(
            items
                .into_iter()
                .enumerate()
                .map(|(i, x)| json_to_tree(x, &format!("{path}[{i}]"), s).unwrap_or_else(|| V::String("null".into())))
                .collect(),
        ),
        J::Object(m) => {
            V::Table(m.into_iter().filter_map(|(k, x)| json_to_tree(x, &join(path, &k), s).map(|x| (k, x))).collect())
        }
    })
}

/// The result of pass 1: the repaired typed file (if the text parsed at all), the structural
/// problems and the paths the file sets explicitly.
pub(super) struct Parsed {
    pub(super) file: Option<StudyFile>,
    pub(super) errs: Vec<Error>,
    pub(super) bad: Vec<String>,
    pub(super) present: std::collections::BTreeSet<String>,
}

pub(super) fn parse_structure(text: &str, path: &Path) -> Parsed {
    match parse_tree(text, path) {
        Ok(root) => structure_of(root, path),
        Err(e) => Parsed { file: None, errs: vec![e], bad: Vec::new(), present: Default::default() },
    }
}

/// Parses study-file text (TOML, or JSON for a `.json` path) into the generic tree, without any
/// schema check; only a syntax error (or a JSON integer beyond TOML's range) is an error.
pub fn parse_tree(text: &str, path: &Path) -> Result<Tree> {
    let src = path.display().to_string();
    let mut s = Structure { src: &src, errs: Vec::new(), bad: Vec::new(), present: Default::default() };
    let is_json = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let syntax = |problem: String, loc: String| {
        Error::input(&src, loc, problem, Some("fix the syntax first; see the study-file reference in the README"))
    };
    let root: Tree = if is_json {
        match serde_json::from_str::<serde_json::Value>(text) {
            Err(e) => {
                return Err(syntax(format!("not valid JSON: {e}"), format!("line {} column {}", e.line(), e.column())))
            }
            Ok(serde_json::Value::Object(m)) => match json_to_tree(serde_json::Value::Object(m), "", &mut s) {
                Some(toml::Value::Table(t)) => t,
                _ => Tree::new(),
            },
            Ok(other) => {
                return Err(syntax(format!("the document must be a JSON object, got {other}"), "(document)".into()))
            }
        }
    } else {
        match toml::from_str::<Tree>(text) {
            Ok(t) => t,
            Err(e) => {
                let loc = e
                    .span()
                    .map(|sp| format!("line {}", text[..sp.start.min(text.len())].matches('\n').count() + 1))
                    .unwrap_or_else(|| "(document)".into());
                return Err(syntax(format!("not valid TOML: {}", e.message().trim().replace('\n', " ")), loc));
            }
        }
    };
    into_result(s.errs)?;
    Ok(root)
}

/// Pass 1 on a parsed tree: the schema walk and the typed file.
pub(super) fn structure_of(mut root: Tree, path: &Path) -> Parsed {
    let src = path.display().to_string();
    let mut s = Structure { src: &src, errs: Vec::new(), bad: Vec::new(), present: Default::default() };
    s.table("", &mut root, SCHEMA, None);
    let file = match StudyFile::deserialize(toml::Value::Table(root)) {
        Ok(f) => Some(f),
        Err(e) => {
            // Not expected once the walk passed: the schema and the types are kept in step by a
            // test. Report it rather than panic.
            s.problem(
                "(document)",
                e.message().replace('\n', " "),
                Some("see the study-file reference in the README".into()),
            );
            None
        }
    };
    Parsed { file, errs: s.errs, bad: s.bad, present: s.present }
}

// ---------------------------------------------------------------------------------------------
// Field paths (what the sensitivity layer may set in a study tree)
// ---------------------------------------------------------------------------------------------

/// The kind of value a leaf field of the study file holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldKind {
    /// A number.
    Number,
    /// A whole number in `min ..= max`.
    Integer {
        /// Smallest value.
        min: i64,
        /// Largest value.
        max: i64,
    },
    /// `true` / `false`.
    Bool,
    /// Free text (names, file paths).
    Text,
    /// One of these strings.
    Choice(&'static [&'static str]),
}

pub(super) fn kind_of(ty: &Ty) -> Option<FieldKind> {
    Some(match ty {
        Ty::Num => FieldKind::Number,
        Ty::Int { min, max } => FieldKind::Integer { min: *min, max: *max },
        Ty::Bool => FieldKind::Bool,
        Ty::Str => FieldKind::Text,
        Ty::Enum(o) => FieldKind::Choice(o),
        _ => return None,
    })
}

/// The kind of the leaf field at a dotted `path` (array entries written `name[i]` or `name[*]`),
/// or `None` when the schema has no such leaf. A tagged table (a vehicle's `tyre`) offers the
/// fields of every variant.
pub fn field_kind(path: &str) -> Option<FieldKind> {
    let mut fields: Vec<Field> = SCHEMA.to_vec();
    let segs: Vec<&str> = path.split('.').collect();
    for (n, seg) in segs.iter().enumerate() {
        let (name, indexed) = match seg.split_once('[') {
            Some((name, rest)) => {
                let idx = rest.strip_suffix(']')?;
                if idx != "*" && idx.parse::<usize>().is_err() {
                    return None;
                }
                (name, true)
            }
            None => (*seg, false),
        };
        let f = *fields.iter().find(|f| f.name == name)?;
        let last = n + 1 == segs.len();
        match f.ty {
            Ty::Table(sub) if !indexed && !last => fields = sub.to_vec(),
            Ty::Tables(sub) if indexed && !last => fields = sub.to_vec(),
            Ty::Tagged { tag, variants } if !indexed && !last => {
                fields = vec![opt(tag, Ty::Enum(TYRE_KINDS))];
                for (_, vf) in variants {
                    for x in vf.iter() {
                        if !fields.iter().any(|y| y.name == x.name) {
                            fields.push(*x);
                        }
                    }
                }
            }
            ref ty if last && !indexed => return kind_of(ty),
            _ => return None,
        }
    }
    None
}

/// Every leaf field of the schema that a factor can set: (path, with `[*]` for array entries;
/// kind; the default serde gives it, `None` for a required field or one without a default).
pub fn leaf_fields() -> Vec<(String, FieldKind, Option<serde_json::Value>)> {
    let defaults = StudyFile::deserialize(toml::Value::Table(required_placeholders(SCHEMA)))
        .ok()
        .and_then(|f| serde_json::to_value(&f).ok())
        .unwrap_or(serde_json::Value::Null);
    let mut out = Vec::new();
    fn walk(
        fields: &[Field],
        path: &str,
        json: Option<&serde_json::Value>,
        out: &mut Vec<(String, FieldKind, Option<serde_json::Value>)>,
    ) {
        for f in fields {
            let p = join(path, f.name);
            let j = json.and_then(|j| j.get(f.name));
            match f.ty {
                Ty::Table(sub) => walk(sub, &p, j, out),
                Ty::Tables(sub) => walk(sub, &format!("{p}[*]"), None, out),
                Ty::Tagged { tag, variants } => {
                    out.push((join(&p, tag), FieldKind::Choice(TYRE_KINDS), None));
                    let mut seen: Vec<&str> = Vec::new();
                    for (_, vf) in variants {
                        for x in vf.iter() {
                            if seen.contains(&x.name) {
                                continue;
                            }
                            seen.push(x.name);
                            walk(std::slice::from_ref(x), &p, None, out);
                        }
                    }
                }
                ref ty => {
                    if let Some(k) = kind_of(ty) {
                        let d = if f.required.is_some() { None } else { j.filter(|v| !v.is_null()).cloned() };
                        out.push((p, k, d));
                    }
                }
            }
        }
    }
    walk(SCHEMA, "", Some(&defaults), &mut out);
    out
}
