//! Pass 2 of a study file's validation, its meaning: one check per study-file section (ranges,
//! pairings, combinations with the cases, the realization cap), the measured input files read
//! and checked, then the [`StudyPlan`] built from the valid file. Every check adds its problems
//! to one list, so a study file's every problem is reported at once.

use std::path::{Path, PathBuf};

use super::*;

/// A positive finite number.
fn finite_pos(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

/// `[study]`: name and replicates.
pub(super) fn check_study(f: &StudyFile, p: &mut Problems) {
    if f.study.name.trim().is_empty() || f.study.name.contains(['/', '\\']) {
        p.bad(
            "study.name",
            format!("must be a non-empty name without slashes, got {:?}", f.study.name),
            Some("e.g. name = \"minor_road\"; it names the results directory"),
        );
    }
    if f.study.replicates == 0 {
        p.bad(
            "study.replicates",
            "must be ≥ 1".into(),
            Some("the paper used one realization; 100+ gives confidence intervals"),
        );
    }
}

/// `[section]`: spacing, lengths, and a section long enough for the IRI.
pub(super) fn check_section(f: &StudyFile, p: &mut Problems) {
    let s = f.section;
    if !finite_pos(s.dx_m) || s.dx_m > 1.0 {
        p.bad("section.dx_m", format!("must be in (0, 1] m, got {}", s.dx_m), Some("the paper uses 0.1"));
    }
    // The section's IRI (every increment) needs the golden car's 11 m initialisation plus one
    // slope base inside the section; decided here so no realization fails for it at run time.
    let iri_min_m = (finite_pos(s.dx_m) && s.dx_m <= 1.0)
        .then(|| crate::profile::IriFilter::new(s.dx_m).ok())
        .flatten()
        .map(|f| (f.min_points() - 1) as f64 * s.dx_m);
    let min_len = iri_min_m.unwrap_or(0.0).max(20.0 * s.dx_m.max(0.0));
    if !finite_pos(s.length_m) || s.length_m < min_len - 1e-9 * min_len {
        let why = match iri_min_m {
            Some(m) if m >= 20.0 * s.dx_m => format!(
                "the section IRI needs 11 m of initialisation plus a slope base: {} m at dx = {} m",
                crate::error::show_num(m),
                crate::error::show_num(s.dx_m)
            ),
            _ => "at least 20 points".to_owned(),
        };
        p.bad(
            "section.length_m",
            format!("must be ≥ {} m ({why}), got {}", crate::error::show_num(min_len), s.length_m),
            Some("the paper's section is 100 m"),
        );
    }
    if !finite_pos(s.subsection_m) || s.subsection_m < s.dx_m || s.subsection_m > s.length_m {
        p.bad(
            "section.subsection_m",
            format!("must be between dx and the section length, got {}", s.subsection_m),
            Some("the paper uses 0.5"),
        );
    }
    if !(s.lead_in_m.is_finite() && s.lead_in_m >= 20.0) {
        p.bad(
            "section.lead_in_m",
            format!("must be ≥ 20 m so the vehicle dynamics settle, got {}", s.lead_in_m),
            Some("200 m is ample"),
        );
    }
    if !(s.lead_out_m.is_finite() && s.lead_out_m >= 5.0) {
        p.bad(
            "section.lead_out_m",
            format!("must be ≥ 5 m (the influence functions' reach), got {}", s.lead_out_m),
            Some("the default 10 m is ample"),
        );
    }
    for (field, v) in
        [("section.length_m", s.length_m), ("section.lead_in_m", s.lead_in_m), ("section.lead_out_m", s.lead_out_m)]
    {
        if v.is_finite() && v > 10_000.0 {
            p.bad(
                field,
                format!("must be at most 10 000 m, got {v}"),
                Some("lengths are in metres (the paper's section is 100 m)"),
            );
        }
    }
    if s.dx_m > 0.0 && s.subsection_m > 0.0 {
        let ratio = s.subsection_m / s.dx_m;
        if (ratio - ratio.round()).abs() > 1e-6 {
            p.bad(
                "section.subsection_m",
                format!("must be a whole number of point spacings, got {} / {}", s.subsection_m, s.dx_m),
                Some("the paper uses subsection_m = 0.5 with dx_m = 0.1"),
            );
        }
    }
}

/// `[pavement]`: the three layers and the asphalt mix (Eq 4–9); returns the mix design.
pub(super) fn check_pavement(f: &StudyFile, p: &mut Problems) -> MixDesign {
    let a = &f.pavement.asphalt;
    if !(finite_pos(a.thickness_mm) && a.thickness_mm <= 1000.0) {
        p.bad(
            "pavement.asphalt.thickness_mm",
            format!("must be in (0, 1000] mm, got {}", a.thickness_mm),
            Some("a positive thickness in mm; the paper's minor road has 125 mm"),
        );
    } else if a.thickness_mm < 10.0 {
        let fix = format!("the unit is mm: {} m is {} mm", a.thickness_mm, a.thickness_mm * 1e3);
        p.bad(
            "pavement.asphalt.thickness_mm",
            format!("{} mm is thinner than any structural asphalt layer (≥ 10 mm)", a.thickness_mm),
            Some(&fix),
        );
    }
    if !(a.poisson > 0.0 && a.poisson <= 0.5) {
        p.bad(
            "pavement.asphalt.poisson",
            format!("must be in (0, 0.5], got {}", a.poisson),
            Some("the default is 0.4"),
        );
    }
    let mix = MixDesign {
        initial_penetration: a.initial_penetration,
        binder_volume_percent: a.binder_volume_percent,
        air_voids_percent: a.air_voids_percent,
    };
    for (field, problem) in mix.problems() {
        let fix = match field {
            "initial_penetration" => "the paper's binder is a 50 pen (the default)",
            "air_voids_percent" => "the default is 4 %",
            _ => "the default is V_B = 12 % with V_V = 4 %",
        };
        p.bad(&format!("pavement.asphalt.{field}"), problem, Some(fix));
    }
    if a.ageing
        && !(a.ageing_lambda_c2_per_h.is_finite() && a.ageing_lambda_c2_per_h >= 0.0 && a.ageing_lambda_c2_per_h < 1.0)
    {
        p.bad(
            "pavement.asphalt.ageing_lambda_c2_per_h",
            format!("must be in [0, 1) °C²/h, got {}", a.ageing_lambda_c2_per_h),
            Some("the paper uses 1.65e-3"),
        );
    }
    let g = f.pavement.granular;
    if !(g.thickness_mm.is_finite() && g.thickness_mm >= 0.0 && g.thickness_mm <= 2000.0) {
        p.bad(
            "pavement.granular.thickness_mm",
            format!("must be in [0, 2000] mm, got {}", g.thickness_mm),
            Some("a thickness in mm, 0 for no granular layer; the default is 200"),
        );
    } else if g.thickness_mm > 0.0 && g.thickness_mm < 10.0 {
        let fix =
            format!("the unit is mm: {} m is {} mm; 0 means no granular layer", g.thickness_mm, g.thickness_mm * 1e3);
        p.bad(
            "pavement.granular.thickness_mm",
            format!("{} mm is thinner than any granular layer (≥ 10 mm)", g.thickness_mm),
            Some(&fix),
        );
    }
    if !finite_pos(g.modulus_mpa) {
        p.bad(
            "pavement.granular.modulus_mpa",
            format!("must be > 0, got {}", g.modulus_mpa),
            Some("the default is 100 MPa"),
        );
    }
    if !(g.poisson > 0.0 && g.poisson <= 0.5) {
        p.bad(
            "pavement.granular.poisson",
            format!("must be in (0, 0.5], got {}", g.poisson),
            Some("the default is 0.3"),
        );
    }
    let sg = f.pavement.subgrade;
    if !(finite_pos(sg.cbr_percent) && sg.cbr_percent <= 100.0) {
        p.bad(
            "pavement.subgrade.cbr_percent",
            format!("must be in (0, 100] %, got {}", sg.cbr_percent),
            Some("CBR in percent; the default is 4"),
        );
    }
    if !(sg.poisson > 0.0 && sg.poisson <= 0.5) {
        p.bad(
            "pavement.subgrade.poisson",
            format!("must be in (0, 0.5], got {}", sg.poisson),
            Some("the default is 0.4"),
        );
    }
    mix
}

/// `[surface]` and `[thickness]`: initial IRI, CoV and levels.
pub(super) fn check_surface_and_thickness(f: &StudyFile, p: &mut Problems) {
    let sf = &f.surface;
    if !(sf.initial_iri_mm_per_m.is_finite() && sf.initial_iri_mm_per_m > 0.0 && sf.initial_iri_mm_per_m <= 20.0) {
        p.bad(
            "surface.initial_iri_mm_per_m",
            format!("must be in (0, 20] mm/m, got {}", sf.initial_iri_mm_per_m),
            Some("2 is a new principal road, 3 the paper's minor road"),
        );
    }
    let th = &f.thickness;
    if !(th.cov.is_finite() && (0.0..0.3).contains(&th.cov)) {
        let fix = if (1.0..30.0).contains(&th.cov) {
            "cov is a fraction, not a percentage: 6.7 % is 0.067"
        } else {
            "the A500T fit gives 0.067"
        };
        p.bad("thickness.cov", format!("must be in [0, 0.3), got {}", th.cov), Some(fix));
    }
    if th.levels == 0 || th.levels > 100 {
        p.bad("thickness.levels", format!("must be in 1 … 100, got {}", th.levels), Some("the paper uses 6"));
    }
}

/// `[climate]` (Eq 1).
pub(super) fn check_climate(f: &StudyFile, p: &mut Problems) {
    for (field, problem) in f.climate.problems() {
        let fix = match field {
            "warmest_month" => "7 (July) for the UK",
            _ => "the paper's UK climate: air_max_c = 18, air_min_c = 4 (monthly means)",
        };
        p.bad(&format!("climate.{field}"), problem, Some(fix));
    }
}

/// `[traffic]`: rate, horizon and increments; returns the increments when they are valid.
pub(super) fn check_traffic(f: &StudyFile, p: &mut Problems) -> Option<Increments> {
    let t = f.traffic;
    if !(finite_pos(t.passes_per_year) && t.passes_per_year < 1e9) {
        p.bad(
            "traffic.passes_per_year",
            format!("must be in (0, 1e9), got {}", t.passes_per_year),
            Some("the default is 75 000 passes a year"),
        );
    }
    if !(finite_pos(t.horizon_passes) && t.horizon_passes < 1e12) {
        p.bad(
            "traffic.horizon_passes",
            format!("must be in (0, 1e12), got {}", t.horizon_passes),
            Some("e.g. 1e6; the paper's case-3 lives are 0.48 M and 0.55 M passes"),
        );
    }
    let increments = match (t.increment_months, t.increments) {
        (Some(m), None) if m >= 1 => Some(Increments::Months(m)),
        (None, Some(n)) if n >= 1 => Some(Increments::Count(n)),
        (Some(_), Some(_)) => {
            p.bad(
                "traffic.increment_months",
                "give either increment_months or increments, not both".into(),
                Some("remove one of the two"),
            );
            None
        }
        (None, None) => {
            p.bad(
                "traffic.increment_months",
                "missing: give increment_months (e.g. 1) or increments (e.g. 80)".into(),
                Some("add increment_months = 1 under [traffic]"),
            );
            None
        }
        _ => {
            p.bad("traffic.increments", "must be ≥ 1".into(), Some("e.g. 80, or give increment_months instead"));
            None
        }
    };
    if let Some(inc) = increments {
        let count = match inc {
            Increments::Months(m) if finite_pos(t.passes_per_year) => {
                (t.horizon_passes / (t.passes_per_year * f64::from(m) / 12.0)).ceil()
            }
            Increments::Count(n) => f64::from(n),
            _ => 0.0,
        };
        if count > 100_000.0 {
            p.bad(
                "traffic.horizon_passes",
                format!("gives {count} increments, more than 100 000"),
                Some("use longer increments or a shorter horizon"),
            );
        }
    }
    check_max_horizon(f, p, increments);
    increments
}

/// `traffic.max_horizon_passes`: a pass count at or beyond the horizon, within the increment cap.
fn check_max_horizon(f: &StudyFile, p: &mut Problems, increments: Option<Increments>) {
    let t = f.traffic;
    let Some(m) = t.max_horizon_passes else { return };
    if !(m.is_finite() && m < 1e12 && m >= t.horizon_passes) {
        let fix = if finite_pos(t.horizon_passes) {
            format!(
                "e.g. max_horizon_passes = {} (twice the horizon), or remove it to end every run at the horizon",
                2.0 * t.horizon_passes
            )
        } else {
            "a pass count ≥ horizon_passes, or remove it to end every run at the horizon".to_owned()
        };
        p.bad(
            "traffic.max_horizon_passes",
            format!("must be a pass count in [traffic.horizon_passes = {}, 1e12), got {m}", t.horizon_passes),
            Some(&fix),
        );
        return;
    }
    // Increments past the horizon have the length of a full increment before it.
    let per = match increments {
        Some(Increments::Months(k)) if finite_pos(t.passes_per_year) => t.passes_per_year * f64::from(k) / 12.0,
        Some(Increments::Count(n)) if finite_pos(t.horizon_passes) => t.horizon_passes / f64::from(n),
        _ => return,
    };
    let count = ((m - t.horizon_passes) / per).ceil() + (t.horizon_passes / per).ceil();
    if count > 100_000.0 {
        p.bad(
            "traffic.max_horizon_passes",
            format!("gives {count} increments, more than 100 000"),
            Some("use longer increments or a lower max_horizon_passes"),
        );
    }
}

/// `[damage]`: fatigue constant and modulus degradation (Eq 10–16).
pub(super) fn check_damage(f: &StudyFile, p: &mut Problems) {
    let d = f.damage;
    if !(d.fatigue_constant.is_finite() && (-100.0..0.0).contains(&d.fatigue_constant)) {
        p.bad(
            "damage.fatigue_constant",
            format!("must be in (−100, 0), got {}", d.fatigue_constant),
            Some("−40.7 (LR1132) or the printed −46.06"),
        );
    }
    if !(d.modulus_residual_ratio > 0.0 && d.modulus_residual_ratio <= 1.0) {
        p.bad(
            "damage.modulus_residual_ratio",
            format!("must be in (0, 1], got {}", d.modulus_residual_ratio),
            Some("the paper uses 0.2"),
        );
    }
    if d.modulus_levels == 0 || d.modulus_levels > 100 {
        p.bad(
            "damage.modulus_levels",
            format!("must be in 1 … 100, got {}", d.modulus_levels),
            Some("the paper uses 9"),
        );
    }
    if let Some(l) = d.modulus_averaging_m {
        let s = f.section;
        let field = "damage.modulus_averaging_m";
        let fix = format!("an odd number of sub-sections, e.g. {}", (3e6 * s.subsection_m).round() / 1e6);
        if !(l.is_finite() && l >= s.subsection_m - 1e-9 && l <= s.length_m) {
            p.bad(
                field,
                format!(
                    "must be between section.subsection_m ({}) and section.length_m ({}), got {l}",
                    s.subsection_m, s.length_m
                ),
                Some(&fix),
            );
        } else if finite_pos(s.dx_m) && ((l / s.dx_m) - (l / s.dx_m).round()).abs() > 1e-6 {
            p.bad(field, format!("must be a whole number of point spacings, got {l} / {}", s.dx_m), Some(&fix));
        }
    }
}

/// `[criteria]`: thresholds and the PLRF/SE cases.
pub(super) fn check_criteria(f: &StudyFile, p: &mut Problems) {
    let src = p.src.clone();
    if let Err(e) = f.criteria.validate(&src, "criteria") {
        p.absorb(e);
    }
}

/// `[[subgrade_laws]]` (Eq 15).
pub(super) fn check_laws(f: &StudyFile, p: &mut Problems) {
    if f.subgrade_laws.is_empty() {
        p.bad(
            "subgrade_laws",
            "needs at least one [[subgrade_laws]] entry".into(),
            Some("e.g. l2 = 3.5, l1_mm = 4.63e6"),
        );
    }
    for (i, law) in f.subgrade_laws.iter().enumerate() {
        if !(finite_pos(law.l2) && law.l2 <= 20.0) {
            p.bad(
                &format!("subgrade_laws[{i}].l2"),
                format!("must be in (0, 20], got {}", law.l2),
                Some("the paper's laws: l2 = 3.5 with l1_mm = 4.63e6, l2 = 1 with l1_mm = 2.47e-3"),
            );
        }
        if !finite_pos(law.l1_mm) {
            p.bad(
                &format!("subgrade_laws[{i}].l1_mm"),
                format!("must be > 0, got {}", law.l1_mm),
                Some("the paper's laws: l1_mm = 4.63e6 with l2 = 3.5, 2.47e-3 with l2 = 1"),
            );
        }
        if f.subgrade_laws[..i].iter().any(|o| o.l2 == law.l2) {
            p.bad(
                &format!("subgrade_laws[{i}].l2"),
                format!("duplicate L2 = {}", law.l2),
                Some("each L2 value may appear once"),
            );
        }
    }
}

/// `[[fleets]]`: presets and vehicles; returns the fleets that are valid.
pub(super) fn check_fleets(
    f: &StudyFile,
    p: &mut Problems,
    present: Option<&std::collections::BTreeSet<String>>,
) -> Vec<(String, Fleet)> {
    let given = |p: &str| present.is_some_and(|s| s.contains(p));
    let src = p.src.clone();
    if f.fleets.is_empty() {
        p.bad(
            "fleets",
            "needs at least one [[fleets]] entry".into(),
            Some("e.g. name = \"minor-road\", preset = \"minor-road\""),
        );
    }
    let mut fleets = Vec::new();
    for (i, fs) in f.fleets.iter().enumerate() {
        let path = format!("fleets[{i}]");
        if fs.name.trim().is_empty() || fs.name.contains(['/', '\\', '=']) {
            p.bad(
                &format!("{path}.name"),
                format!("must be a non-empty name without / \\ =, got {:?}", fs.name),
                Some("e.g. name = \"minor-road\""),
            );
        }
        if f.fleets[..i].iter().any(|o| o.name == fs.name) {
            p.bad(
                &format!("{path}.name"),
                format!("duplicate fleet name {:?}", fs.name),
                Some("give each fleet its own name"),
            );
        }
        let fleet = match (&fs.preset, &fs.vehicles, &fs.articulated) {
            (Some(preset), None, None) => {
                let fleet = Fleet::preset(preset);
                if fleet.is_none() {
                    p.bad(
                        &format!("{path}.preset"),
                        format!("unknown preset {preset:?}"),
                        Some(&format!("use one of {}, or list vehicles", Fleet::PRESETS.join(", "))),
                    );
                }
                fleet
            }
            (None, v, a) if v.is_some() || a.is_some() => {
                let v = v.clone().unwrap_or_default();
                for (j, veh) in v.iter().enumerate() {
                    let vp = format!("{path}.vehicles[{j}]");
                    vehicle_units(p, &vp, veh);
                    let sp = format!("{vp}.suspension");
                    let abs = given(&format!("{sp}.suspension_damping_ns_per_m"));
                    let ratio = veh.suspension.suspension_damping_ratio.is_some();
                    if present.is_some() && abs == ratio && fs.suspension_damping_ratio.is_none() {
                        p.bad(
                            &format!("{sp}.suspension_damping_ns_per_m"),
                            if abs {
                                "give either suspension_damping_ns_per_m or suspension_damping_ratio, not both".into()
                            } else {
                                "missing: give suspension_damping_ns_per_m (e.g. 15e3) or suspension_damping_ratio (e.g. 0.1)".into()
                            },
                            None,
                        );
                    }
                }
                let mut articulated = Vec::new();
                for (j, a) in a.iter().flatten().enumerate() {
                    let ap = format!("{path}.articulated[{j}]");
                    let model = match (&a.preset, &a.model) {
                        (Some(name), None) => {
                            let m = crate::vehicle::articulated::preset(name);
                            if m.is_none() {
                                p.bad(
                                    &format!("{ap}.preset"),
                                    format!("unknown preset {name:?}"),
                                    Some(&format!("use one of {}", crate::vehicle::articulated::PRESETS.join(", "))),
                                );
                            }
                            m
                        }
                        (None, Some(m)) => Some(m.clone()),
                        _ => {
                            p.bad(
                                &ap,
                                "give exactly one of `preset` and `model`".into(),
                                Some("preset = \"tractor-semitrailer-steel\", or a [fleets.articulated.model] table"),
                            );
                            None
                        }
                    };
                    if let Some(model) = model {
                        articulated.push(crate::vehicle::ArticulatedVehicle {
                            name: a.name.clone(),
                            model,
                            speed_m_per_s: a.speed_m_per_s,
                            share: a.share,
                            speed_range_m_per_s: a.speed_range_m_per_s.clone(),
                        });
                    }
                }
                Some(Fleet { vehicles: v, articulated })
            }
            _ => {
                p.bad(
                    &path,
                    "give exactly one of `preset` and vehicle lists (`vehicles` and/or `articulated`)".into(),
                    Some("preset = \"minor-road\", or [[fleets.vehicles]] / [[fleets.articulated]] tables"),
                );
                None
            }
        };
        if let Some(mut fleet) = fleet {
            if let Some(z) = fs.suspension_damping_ratio {
                for v in &mut fleet.vehicles {
                    v.suspension.suspension_damping_ratio = Some(z);
                }
            }
            if let Err(e) = fleet.validate(&src, &path) {
                p.absorb(e);
            }
            // Every axle must run past the section's end plus the influence functions' reach
            // (`simulation`): the lead-out must hold the longest vehicle behind its front axle.
            let sec = &f.section;
            for (j, a) in fleet.articulated.iter().enumerate() {
                let pos = a.model.axle_groups.iter().flat_map(|g| g.positions_m.iter().copied());
                let (lo, hi) = pos.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| (l.min(x), h.max(x)));
                let need = (hi - lo) + crate::study::influences::MAX_LENGTH_M + 3.0 * sec.dx_m;
                if (hi - lo).is_finite() && sec.lead_out_m.is_finite() && sec.lead_out_m < need {
                    p.bad(
                        "section.lead_out_m",
                        format!(
                            "{} m is too short for {path}.articulated[{j}] ({}): its axles span {:.2} m, plus {} m of influence-function reach",
                            sec.lead_out_m,
                            a.name,
                            hi - lo,
                            crate::study::influences::MAX_LENGTH_M
                        ),
                        Some(&format!("set section.lead_out_m ≥ {}", need.ceil())),
                    );
                }
            }
            // A damping ratio becomes the absolute c_s = 2ζ√(k_s·m_s) everything downstream uses.
            for v in &mut fleet.vehicles {
                v.suspension = v.suspension.resolved();
            }
            if !(1..=10).contains(&fs.speeds_per_band) {
                p.bad(
                    &format!("{path}.speeds_per_band"),
                    format!("must be in 1 … 10, got {}", fs.speeds_per_band),
                    Some("each extra speed adds a full vehicle simulation; 3 resolves a band well"),
                );
            } else {
                match fleet.with_speeds_per_band(fs.speeds_per_band) {
                    Ok(spread) => fleet = spread,
                    Err(problem) => p.bad(
                        &format!("{path}.speeds_per_band"),
                        problem,
                        Some("give every vehicle speed_range_m_per_s = [low, high], or use speeds_per_band = 1"),
                    ),
                }
            }
            fleets.push((fs.name.clone(), fleet));
        }
    }
    fleets
}

/// `[cases]`: the cases to run and custom definitions; returns the cases found.
pub(super) fn check_cases(f: &StudyFile, p: &mut Problems) -> Vec<CaseDef> {
    let mut cases = Vec::new();
    if f.cases.run.is_empty() {
        p.bad("cases.run", "must list at least one case".into(), Some("the paper's are [\"0\", \"1\", \"2\", \"3\"]"));
    }
    for (i, c) in f.cases.custom.iter().enumerate() {
        if c.name.trim().is_empty() || c.name.contains(['/', '\\', '=']) {
            p.bad(
                &format!("cases.custom[{i}].name"),
                format!("must be a non-empty name without / \\ =, got {:?}", c.name),
                Some("e.g. name = \"3-static\""),
            );
        }
        if CaseDef::paper(&c.name).is_some() {
            p.bad(
                &format!("cases.custom[{i}].name"),
                format!("{:?} is one of the paper's cases", c.name),
                Some("choose another name"),
            );
        }
        if f.cases.custom[..i].iter().any(|o| o.name == c.name) {
            p.bad(
                &format!("cases.custom[{i}].name"),
                format!("duplicate case name {:?}", c.name),
                Some("give each case its own name"),
            );
        }
    }
    for (i, name) in f.cases.run.iter().enumerate() {
        if f.cases.run[..i].contains(name) {
            p.bad(&format!("cases.run[{i}]"), format!("case {name:?} listed twice"), Some("remove the repeat"));
            continue;
        }
        match f.cases.custom.iter().find(|c| &c.name == name).cloned().or_else(|| CaseDef::paper(name)) {
            Some(c) => cases.push(c),
            None => p.bad(
                &format!("cases.run[{i}]"),
                format!("unknown case {name:?}"),
                Some("use \"0\"–\"3\" or define it under [[cases.custom]]"),
            ),
        }
    }
    cases
}

/// Fields whose meaning depends on the cases run (PLRF/SE cases, measured inputs).
pub(super) fn check_case_combinations(
    f: &StudyFile,
    p: &mut Problems,
    given: &dyn Fn(&str) -> bool,
    cases: &[CaseDef],
) {
    let sf = &f.surface;
    let th = &f.thickness;
    for (field, name) in
        [("criteria.baseline_case", &f.criteria.baseline_case), ("criteria.reference_case", &f.criteria.reference_case)]
    {
        if given(field) && !name.is_empty() && !f.cases.run.contains(name) {
            let fix = format!("add {name:?} to cases.run, or name one of {:?}", f.cases.run);
            p.bad(
                field,
                format!("case {name:?} is not in cases.run, so Eq 18/19 would have nothing to compare with"),
                Some(&fix),
            );
        }
    }
    let random_profile = cases.iter().any(|c| c.profile == ProfileKind::Random);
    let random_thickness = cases.iter().any(|c| c.thickness == ThicknessKind::Random);
    if sf.profile_channel.is_some() && sf.profile_file.is_none() {
        p.bad(
            "surface.profile_channel",
            "is set but surface.profile_file is not".into(),
            Some("profile_channel selects a channel of a measured ERD profile_file; remove it or add the file"),
        );
    }
    if sf.profile_file.is_some() && given("surface.initial_iri_mm_per_m") {
        p.bad(
            "surface.initial_iri_mm_per_m",
            "cannot be combined with surface.profile_file: a measured profile keeps its own IRI".into(),
            Some("remove one of the two"),
        );
    }
    if sf.profile_file.is_some() && !cases.is_empty() && !random_profile {
        p.bad(
            "surface.profile_file",
            "is unused: no case in cases.run has profile = \"random\" (the measured profile)".into(),
            Some("remove it, or run a case with a random profile (\"1\", \"3\")"),
        );
    }
    if th.thickness_file.is_some() && given("thickness.cov") {
        p.bad(
            "thickness.cov",
            "cannot be combined with thickness.thickness_file: a measured thickness has its own variation".into(),
            Some("remove one of the two"),
        );
    }
    if th.thickness_file.is_some() && !cases.is_empty() && !random_thickness {
        p.bad(
            "thickness.thickness_file",
            "is unused: no case in cases.run has thickness = \"random\" (the measured thickness)".into(),
            Some("remove it, or run a case with random thickness (\"2\", \"3\")"),
        );
    }
    let varies = (random_profile && sf.profile_file.is_none()) || (random_thickness && th.thickness_file.is_none());
    if f.study.replicates > 1 && !cases.is_empty() && !varies {
        p.bad(
            "study.replicates",
            format!("is {}, but every replicate would be identical: no case draws a random profile (Eq 3) or thickness (Eq 17)", f.study.replicates),
            Some("set replicates = 1 (measured or smooth profiles and uniform or measured thickness are deterministic)"),
        );
    }
}

/// `[output]` and `[numerics]`.
pub(super) fn check_output_and_numerics(f: &StudyFile, p: &mut Problems) {
    let t = f.traffic;
    for (i, v) in f.output.snapshot_passes.iter().enumerate() {
        if !(v.is_finite() && *v >= 0.0) {
            p.bad(
                &format!("output.snapshot_passes[{i}]"),
                format!("must be a pass count ≥ 0, got {v}"),
                Some("e.g. [0, 1e6] for the initial and the final profile"),
            );
        } else if t.horizon_passes.is_finite() && *v > t.horizon_passes {
            p.bad(
                &format!("output.snapshot_passes[{i}]"),
                format!("{v} passes is beyond traffic.horizon_passes = {}", t.horizon_passes),
                Some("snapshots are taken during the simulation; lower it or raise the horizon"),
            );
        } else if f.output.snapshot_passes[..i].contains(v) {
            p.bad(
                &format!("output.snapshot_passes[{i}]"),
                format!("duplicate pass count {v}"),
                Some("remove the repeat"),
            );
        }
    }
    let nu = f.numerics;
    if !(1..=4096).contains(&nu.vehicle_substeps) {
        p.bad(
            "numerics.vehicle_substeps",
            format!("must be in 1 … 4096, got {}", nu.vehicle_substeps),
            Some("the default 1 is exact between contact switches"),
        );
    }
    if !(4..=64).contains(&nu.table_thickness_nodes) {
        p.bad(
            "numerics.table_thickness_nodes",
            format!("must be in 4 … 64, got {}", nu.table_thickness_nodes),
            Some("the default is 9"),
        );
    }
    if !(4..=128).contains(&nu.table_modulus_nodes) {
        p.bad(
            "numerics.table_modulus_nodes",
            format!("must be in 4 … 128, got {}", nu.table_modulus_nodes),
            Some("the default is 13"),
        );
    }
    if !(0.0..=MAX_REFRESH_TOLERANCE).contains(&nu.refresh_tolerance) {
        p.bad(
            "numerics.refresh_tolerance",
            format!("must be in 0 … {MAX_REFRESH_TOLERANCE}, got {}", nu.refresh_tolerance),
            Some("0 recomputes the loads every increment (exact); see docs/model.md for the default"),
        );
    }
}

/// The largest `numerics.refresh_tolerance`: a 5 % force drift already bounds the fatigue
/// damage rate only within ≈ (1.05)^k2 − 1 ≈ 25 % (docs/model.md §2), far beyond any use.
const MAX_REFRESH_TOLERANCE: f64 = 0.05;

/// The realization cap ([`MAX_REALIZATIONS`]).
pub(super) fn check_size(f: &StudyFile, p: &mut Problems) {
    let count =
        u64::from(f.study.replicates) * f.subgrade_laws.len() as u64 * f.fleets.len() as u64 * f.cases.run.len() as u64;
    if count > MAX_REALIZATIONS {
        p.bad(
            "study.replicates",
            format!(
                "the study expands to {count} realizations (replicates × subgrade laws × fleets × cases), more \
                 than the cap of {MAX_REALIZATIONS}"
            ),
            Some(
                "use fewer replicates, or split the factors over several study files (e.g. one per subgrade law \
                 or fleet, each with its own name and results directory); sharding (--shard) spreads one \
                 study's realizations over machines but does not lift the cap",
            ),
        );
    }
}

/// The section geometry and the surface source: random, or a measured profile file read and checked here.
pub(super) fn measured_surface(f: &StudyFile, p: &mut Problems, path: &Path) -> (Section, Option<SurfaceSource>) {
    let src = p.src.clone();
    let s = f.section;
    let sf = &f.surface;
    let section = Section {
        length_m: s.length_m,
        dx_m: s.dx_m,
        subsection_m: s.subsection_m,
        lead_in_m: s.lead_in_m,
        lead_out_m: s.lead_out_m,
    };
    let surface = match &sf.profile_file {
        None => Some(SurfaceSource::Random { iri_mm_per_m: sf.initial_iri_mm_per_m }),
        Some(file) => {
            let resolved = resolve(path, file);
            let is_erd = std::fs::read_to_string(&resolved).is_ok_and(|t| crate::profile::io::is_erd(&t));
            if sf.profile_channel.is_some() && !is_erd && resolved.is_file() {
                p.bad(
                    "surface.profile_channel",
                    format!("is set, but {} is a CSV profile with one elevation column", resolved.display()),
                    Some("remove profile_channel (it selects a channel of an ERD file)"),
                );
            }
            match crate::profile::io::read_profile(&resolved, sf.profile_channel.filter(|_| is_erd)) {
                Err(e) => {
                    p.errs.push(Error::input(
                        &src,
                        "surface.profile_file",
                        e.to_string(),
                        Some("check the path (relative to the study file) and the file's format"),
                    ));
                    None
                }
                Ok(prof) => {
                    let need = section.road_points();
                    if (prof.dx_m - s.dx_m).abs() > 1e-6 * s.dx_m {
                        p.errs.push(Error::input(
                            &src,
                            "surface.profile_file",
                            format!(
                                "{}: spacing {} m differs from section.dx_m = {} m",
                                resolved.display(),
                                prof.dx_m,
                                s.dx_m
                            ),
                            Some("resample the profile or set section.dx_m to its spacing"),
                        ));
                        None
                    } else if prof.len() < need {
                        p.errs.push(Error::input(
                            &src,
                            "surface.profile_file",
                            format!(
                                "{}: {} samples, but lead-in + section + lead-out need {need}",
                                resolved.display(),
                                prof.len()
                            ),
                            Some("use a longer profile or shorten section.lead_in_m"),
                        ));
                        None
                    } else {
                        Some(SurfaceSource::Measured { road_m: prof.elevation_m[..need].to_vec(), path: resolved })
                    }
                }
            }
        }
    };
    (section, surface)
}

/// A measured thickness file (`thickness.thickness_file`), read, checked and quantised here.
pub(super) fn measured_thickness(
    f: &StudyFile,
    p: &mut Problems,
    path: &Path,
    section: &Section,
) -> Option<MeasuredThickness> {
    let src = p.src.clone();
    let s = f.section;
    let th = &f.thickness;
    let measured_thickness = match &th.thickness_file {
        None => None,
        Some(file) => {
            let resolved = resolve(path, file);
            let field = "thickness.thickness_file";
            let read = std::fs::read_to_string(&resolved)
                .map_err(|e| Error::io(&resolved, e))
                .and_then(|text| parse_thickness_csv(&text, &resolved.display().to_string()));
            match read {
                Err(e) => {
                    p.errs.push(Error::input(
                        &src,
                        field,
                        e.to_string(),
                        Some("check the path (relative to the study file) and the file's format"),
                    ));
                    None
                }
                Ok((dx, values)) => {
                    let need = section.points();
                    if (dx - s.dx_m).abs() > 1e-6 * s.dx_m {
                        p.errs.push(Error::input(
                            &src,
                            field,
                            format!("{}: spacing {dx} m differs from section.dx_m = {} m", resolved.display(), s.dx_m),
                            Some("resample the thickness or set section.dx_m to its spacing"),
                        ));
                        None
                    } else if values.len() < need {
                        p.errs.push(Error::input(
                            &src,
                            field,
                            format!(
                                "{}: {} samples, but the section needs {need} ({} m at {} m)",
                                resolved.display(),
                                values.len(),
                                s.length_m,
                                s.dx_m
                            ),
                            Some("use a longer thickness record or shorten section.length_m"),
                        ));
                        None
                    } else if (1..=100).contains(&th.levels) && finite_pos(s.subsection_m) {
                        match crate::profile::subsection_means(&values[..need], s.dx_m, s.subsection_m)
                            .and_then(|m| crate::profile::quantize_levels(&m, th.levels))
                        {
                            Ok(levels) => {
                                let lo = levels.values.iter().copied().fold(f64::INFINITY, f64::min);
                                let hi = levels.values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                                Some(MeasuredThickness { levels, range_m: (lo, hi), path: resolved })
                            }
                            Err(e) => {
                                p.errs.push(Error::input(
                                    &src,
                                    field,
                                    format!("{}: {e}", resolved.display()),
                                    Some("check the thickness values (mm) and thickness.levels"),
                                ));
                                None
                            }
                        }
                    } else {
                        None
                    }
                }
            }
        }
    };
    measured_thickness
}

/// [`validate`], with the set of paths the file sets explicitly (from pass 1) when known: some
/// combination checks only apply to values the user wrote.
pub(super) fn validate_with(
    f: &StudyFile,
    path: &Path,
    present: Option<&std::collections::BTreeSet<String>>,
) -> Result<StudyPlan> {
    let given = |p: &str| present.is_some_and(|s| s.contains(p));
    let mut p = Problems { src: path.display().to_string(), errs: Vec::new() };
    check_study(f, &mut p);
    check_section(f, &mut p);
    let mix = check_pavement(f, &mut p);
    check_surface_and_thickness(f, &mut p);
    check_climate(f, &mut p);
    let increments = check_traffic(f, &mut p);
    check_damage(f, &mut p);
    check_criteria(f, &mut p);
    check_laws(f, &mut p);
    let fleets = check_fleets(f, &mut p, present);
    let cases = check_cases(f, &mut p);
    check_case_combinations(f, &mut p, &given, &cases);
    check_output_and_numerics(f, &mut p);
    check_size(f, &mut p);
    check_targets(f, &mut p, &cases);
    let (section, surface) = measured_surface(f, &mut p, path);
    let measured_thickness = measured_thickness(f, &mut p, path, &section);
    let (a, g, sg, t, d, nu) =
        (&f.pavement.asphalt, f.pavement.granular, f.pavement.subgrade, f.traffic, f.damage, f.numerics);
    p.into_result()?;

    let base = InstanceConfig {
        asphalt: AsphaltLayer {
            thickness_m: a.thickness_mm * 1e-3,
            poisson: a.poisson,
            mix,
            ageing_lambda: a.ageing.then_some(a.ageing_lambda_c2_per_h),
        },
        lower: LowerLayers {
            granular_thickness_m: g.thickness_mm * 1e-3,
            granular_modulus_mpa: g.modulus_mpa,
            granular_poisson: g.poisson,
            subgrade_modulus_mpa: crate::materials::subgrade_modulus(sg.cbr_percent),
            subgrade_poisson: sg.poisson,
        },
        section,
        climate: f.climate,
        traffic: Traffic {
            passes_per_year: t.passes_per_year,
            horizon_passes: t.horizon_passes,
            increments: increments.expect("validated"),
            max_horizon_passes: t.max_horizon_passes,
        },
        damage: DamageModel {
            fatigue_constant: d.fatigue_constant,
            cycle_counting: d.cycle_counting,
            subgrade: f.subgrade_laws[0],
            degradation: ModulusDegradation {
                residual_ratio: d.modulus_residual_ratio,
                levels: d.modulus_levels,
                stepping: d.modulus_stepping,
                averaging_m: d.modulus_averaging_m,
            },
            modulus_feedback: d.modulus_feedback,
            profile_feedback: d.profile_feedback,
            viscous_method: d.viscous_method,
            subgrade_strain_position: d.subgrade_strain_position,
        },
        criteria: f.criteria.clone(),
        fleet: fleets[0].1.clone(),
        loads: LoadMode::Dynamic,
        snapshot_passes: f.output.snapshot_passes.clone(),
        vehicle_substeps: nu.vehicle_substeps,
        refresh_tolerance: nu.refresh_tolerance,
    };
    Ok(StudyPlan {
        name: f.study.name.clone(),
        seed: f.study.seed,
        replicates: f.study.replicates,
        laws: f.subgrade_laws.clone(),
        fleets,
        cases,
        base,
        thickness: f.thickness.clone(),
        surface: surface.expect("validated"),
        measured_thickness,
        numerics: nu,
        output_dir: f.output.dir.clone().unwrap_or_else(|| PathBuf::from("results").join(&f.study.name)),
        histories: f.output.histories,
        curves: f.output.curves.unwrap_or(if f.targets.is_empty() {
            CurveOutput::ToOutputs
        } else {
            CurveOutput::ToHorizon
        }),
        needs_passes: 0.0,
        file_hash: 0,
        source: path.to_path_buf(),
        targets: f.targets.clone(),
    })
}

/// A file named in the study, relative to the study file's folder unless absolute.
pub(super) fn resolve(study: &Path, file: &Path) -> PathBuf {
    if file.is_absolute() {
        file.to_path_buf()
    } else {
        study.parent().unwrap_or(Path::new(".")).join(file)
    }
}

/// Unit plausibility of an explicit vehicle: values that only make sense in another unit.
pub(super) fn vehicle_units(p: &mut Problems, path: &str, v: &Vehicle) {
    let speed = v.speed_m_per_s;
    if speed.is_finite() && speed > 45.0 {
        let fix = format!("the unit is m/s: {speed} km/h is {:.1} m/s", speed / 3.6);
        p.bad(
            &format!("{path}.speed_m_per_s"),
            format!("{speed} m/s ({:.0} km/h) is faster than any truck", speed * 3.6),
            Some(&fix),
        );
    }
    let q = &v.suspension;
    for (name, value, least, unit) in [
        ("sprung_mass_kg", q.sprung_mass_kg, 50.0, "kg (4.5 t is 4500)"),
        ("unsprung_mass_kg", q.unsprung_mass_kg, 10.0, "kg (0.5 t is 500)"),
        ("suspension_stiffness_n_per_m", q.suspension_stiffness_n_per_m, 1e3, "N/m (1.6 MN/m is 1.6e6)"),
        ("tyre_stiffness_n_per_m", q.tyre_stiffness_n_per_m, 1e4, "N/m (3.5 MN/m is 3.5e6)"),
    ] {
        if value.is_finite() && value > 0.0 && value < least {
            let fix = format!("the unit is {unit}");
            p.bad(
                &format!("{path}.suspension.{name}"),
                format!("{value} is implausibly small for a truck wheel station"),
                Some(&fix),
            );
        }
    }
    let r = match v.tyre {
        crate::vehicle::Tyre::SuperSingle { radius_m }
        | crate::vehicle::Tyre::Single { radius_m }
        | crate::vehicle::Tyre::Dual { radius_m, .. } => radius_m,
    };
    if r.is_finite() && r > 1.0 {
        let fix = format!("the unit is m: {r} mm is {} m", r * 1e-3);
        p.bad(
            &format!("{path}.tyre.radius_m"),
            format!("a contact radius of {r} m is larger than any tyre"),
            Some(&fix),
        );
    }
}

/// `[[targets]]`: known quantity, a case that is run, a law of the study, finite values,
/// non-negative uncertainties, unique names.
pub(super) fn check_targets(f: &StudyFile, p: &mut Problems, cases: &[CaseDef]) {
    for (i, t) in f.targets.iter().enumerate() {
        let at = |leaf: &str| format!("targets[{i}].{leaf}");
        if let Err(e) = crate::matching::targets::check_quantity(&t.quantity) {
            p.bad(
                &at("quantity"),
                e,
                Some("e.g. \"failure_passes\", \"plrf_percent\", \"rut_p95_mm@480000\" (STUDY_FILE.md, [[targets]])"),
            );
        }
        if !cases.is_empty() && !cases.iter().any(|c| c.name == t.case) {
            let run: Vec<&str> = cases.iter().map(|c| c.name.as_str()).collect();
            p.bad(&at("case"), format!("case {:?} is not run", t.case), Some(&format!("one of {run:?}")));
        }
        if !f.subgrade_laws.is_empty() && !f.subgrade_laws.iter().any(|l| l.l2 == t.l2) {
            let l2s: Vec<f64> = f.subgrade_laws.iter().map(|l| l.l2).collect();
            p.bad(&at("l2"), format!("no [[subgrade_laws]] entry has l2 = {}", t.l2), Some(&format!("one of {l2s:?}")));
        }
        if !t.observed.is_finite() {
            p.bad(
                &at("observed"),
                format!("must be a finite number, got {}", t.observed),
                Some("the observed value in the quantity's unit"),
            );
        }
        for (leaf, v) in [("observation_sd", t.observation_sd), ("discrepancy_sd", t.discrepancy_sd)] {
            if !(v.is_finite() && v >= 0.0) {
                p.bad(
                    &at(leaf),
                    format!("must be ≥ 0, got {v}"),
                    Some("a standard deviation in the quantity's unit, e.g. half the last printed digit"),
                );
            }
        }
        if !["printed", "implied"].contains(&t.kind.as_str()) {
            p.bad(&at("kind"), format!("unknown kind {:?}", t.kind), Some("\"printed\" or \"implied\""));
        }
        if f.targets[..i].iter().any(|o| o.name == t.name) {
            p.bad(&at("name"), format!("the name {:?} is used twice", t.name), Some("give each target its own name"));
        }
    }
}
