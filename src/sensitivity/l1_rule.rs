//! The paper's rule pairing the subgrade rut constant L1 with an exponent L2 (Eq 15).
//!
//! The paper chose L1 "such that, for a thick asphalt pavement (250mm), at a mean yearly air
//! temperature of 10°C …, approximately half the rutting occurred in the asphaltic layers and
//! half in the subgrade and granular layers", on the simplified case's loading (20.75 million
//! static passes of its steel-suspension vehicle, no modulus degradation). The rule is computed
//! here, not looked up: the reference pavement below is run once per L2 with L1 = 1 mm (subgrade
//! rut is linear in L1), and L1 = (asphalt rut) / (subgrade rut at L1 = 1 mm), so both halves are
//! equal after 20.75 M passes. The reference pavement is the paper's simplified case, fixed —
//! whatever the study around it varies.

use std::path::Path;

use crate::simulation::run_instance;
use crate::study::influences::StudyInfluences;
use crate::study::{plan, spec};
use crate::{Error, Result};

/// Passes of the rule's loading (the simplified case's horizon).
pub const RULE_PASSES: f64 = 20.75e6;

/// The reference pavement: the paper's simplified case (250 mm asphalt, 200 mm granular at
/// 100 MPa, CBR 4, no ageing, air fixed at 10 °C, the steel quarter-car at 22.5 m/s, 80 profile
/// updates to 20.75 M passes), static loads on a flat, uniform section without modulus
/// feedback. `L2VALUE` is replaced by the exponent.
const REFERENCE: &str = r#"
[study]
name = "l1-rule"
seed = 1
replicates = 1
[pavement.asphalt]
thickness_mm = 250.0
ageing = false
[pavement.granular]
thickness_mm = 200.0
modulus_mpa = 100.0
poisson = 0.3
[pavement.subgrade]
cbr_percent = 4.0
poisson = 0.4
[climate]
air_max_c = 10.0
air_min_c = 10.0
[traffic]
horizon_passes = 20.75e6
increments = 80
[damage]
modulus_feedback = false
cycle_counting = "peak"
[[subgrade_laws]]
l2 = L2VALUE
l1_mm = 1.0
[[fleets]]
name = "steel"
preset = "simplified-case"
[cases]
run = ["0"]
"#;

/// The paper's rule: asphalt and subgrade rut of the reference pavement after 20.75 M static
/// passes at an exponent `l2` (mm, mm with L1 = 1 mm).
pub fn reference_ruts(l2: f64) -> Result<(f64, f64)> {
    if !(l2.is_finite() && l2 > 0.0) {
        return Err(Error::input("(L1 rule)", "l2", format!("must be a positive number, got {l2}"), None));
    }
    let text = REFERENCE.replace("L2VALUE", &format!("{l2:?}"));
    let p = spec::from_text(&text, Path::new("(L1 rule reference pavement)"))?;
    let influences = StudyInfluences::for_plan(&p)?;
    let group = plan::group(&p, 0);
    let r = &group.realizations[0];
    let rep = plan::replicate_inputs(&p, r.surface_seed, r.thickness_seed)?;
    let inputs = plan::case_inputs(&p, &p.cases[0], &rep);
    let config = plan::instance_config(&p, r);
    let out = run_instance(&config, &inputs, &influences)?;
    let last = out.history.last().ok_or_else(|| Error::numerical("L1 rule", "empty history"))?;
    Ok((last.rut_asphalt_mean_mm, last.rut_subgrade_mean_mm))
}

/// L1 (mm) for exponent `l2` by the paper's rule: equal asphalt and subgrade rut on the
/// reference pavement after 20.75 M passes.
pub fn paper_l1(l2: f64) -> Result<f64> {
    let (asphalt, subgrade_per_unit_l1) = reference_ruts(l2)?;
    let l1 = asphalt / subgrade_per_unit_l1;
    if !(l1.is_finite() && l1 > 0.0) {
        return Err(Error::numerical("L1 rule", format!("L1 = {l1} for L2 = {l2}")));
    }
    Ok(l1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's pairs (L2, L1) = (1, 2.47e-3 mm), (4, 3.31e8 mm), (3.5, 4.63e6 mm) all
    /// correspond to a peak subgrade strain ε_p ≈ 1.95e-4; our layered-elastic strain on the
    /// reference pavement is ε_o = 2.046e-4 (5 % higher, RESULTS.md). With the same asphalt rut the
    /// rule then gives L1_paper·(ε_p/ε_o)^L2: the test allows 5 % around that for the asphalt-rut
    /// difference (ours 10.09 mm vs the paper's ≈ 10) and the paper's three-digit values. The
    /// uncorrected paper values are outside that band for L2 = 3.5 and 4 (the correction matters).
    #[test]
    fn rule_reproduces_the_papers_pairs_up_to_the_strain_difference() {
        let (eps_p, eps_o) = (1.95e-4f64, 2.046e-4f64);
        for (l2, l1_paper) in [(1.0, 2.47e-3), (4.0, 3.31e8), (3.5, 4.63e6)] {
            let l1 = paper_l1(l2).unwrap();
            let expected = l1_paper * (eps_p / eps_o).powf(l2);
            let ratio = l1 / expected;
            assert!((ratio - 1.0).abs() < 0.05, "L2 = {l2}: rule L1 = {l1:.4e}, expected {expected:.4e} ({ratio:.4})");
            if l2 > 3.0 {
                assert!((l1 / l1_paper - 1.0).abs() > 0.1, "L2 = {l2}: {l1:.4e} vs {l1_paper:.4e}");
            }
        }
    }
}
