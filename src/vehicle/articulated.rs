//! Parameter sets of a 5-axle tractor–semitrailer (two-axle tractor, tri-axle semitrailer) with
//! steel and with air suspensions, as [`PitchPlaneVehicle`]s (one side of the vehicle, one wheel
//! path; positions rearward of the steer axle).
//!
//! ## Sources and assumptions (read before using the numbers)
//!
//! No complete published pitch-plane parameter table of such a vehicle was at hand when this file
//! was written (Cole and Cebon's validated tractor–semitrailer models and the OECD DIVINE vehicles
//! are the natural sources; their tables should replace the values below when available). The set
//! is therefore built from three documented ingredients, and every value is an **assumption**
//! derived from them as shown:
//!
//! 1. **Axle loads** at the EU limits for a 40 t five-axle combination (Council Directive
//!    96/53/EC, Annex I: 40 t gross combination weight, 11.5 t driving axle): steer 6.5 t,
//!    drive 11.5 t, tridem 22 t (3 × 7.33 t). Per side: 3250 / 5750 / 3 × 3667 kg.
//! 2. **Geometry** typical of UK 2+3 tractor–semitrailers (assumed): wheelbase 3.8 m, fifth wheel
//!    0.5 m ahead of the drive axle (3.3 m), king pin to tridem centre 7.7 m, tridem spread
//!    1.31 m; tractor body −1.4 … 4.6 m, 13.6 m trailer from 1.7 m.
//! 3. **Masses and inertias** (assumed): tractor tare 7.5 t with 1.8 t unsprung (steer 0.7 t,
//!    drive 1.1 t), trailer tare 6.5 t with 2.4 t unsprung (0.8 t per axle), payload 26 t; so the
//!    per-side sprung masses are 2850 kg (tractor) and 15 050 kg (loaded trailer). Their
//!    centres of gravity follow from the axle loads by statics (tractor 0.854 m, trailer
//!    8.314 m behind the steer axle: king-pin load 5250 kg per side). Pitch inertias: tractor
//!    radius of gyration 1.8 m (2850 · 1.8² ≈ 9.23e3 kg·m² per side), trailer a uniformly loaded
//!    13.6 m deck, radius of gyration 13.6/√12 m (15 050 · 13.6²/12 ≈ 2.32e5 kg·m² per side).
//! 4. **Suspensions and tyres** scaled from the paper's quarter-car sets (its Figure 2, from its
//!    reference \[16\]; the project's [`super::QuarterCar::steel`] and [`super::QuarterCar::air`]:
//!    4500 kg sprung on k_s = 1.6 MN/m, c_s = 15 kN·s/m (steel) or 0.4 MN/m, 20 kN·s/m (air),
//!    tyre 3.5 MN/m for a dual assembly). Each axle's k_s and c_s are those values times its
//!    static sprung load over 4500 kg, which keeps the quarter-car's body-bounce frequency and
//!    damping ratio per axle. Dual assemblies (drive, trailer) take 3.5 MN/m, the single steer
//!    tyre half of it (assumed). Arrangements: steel — leaf steer and drive axles
//!    (independent), load-sharing leaf tridem (equalising rockers); air — the same leaf steer axle
//!    (air-sprung tractors commonly keep a leaf-sprung steer axle), air drive axle and air tridem,
//!    each air axle on its own bag and damper (independent).
//! 6. **Leaf-spring friction** (the `-steel-friction` set; assumed): the paper's steel
//!    quarter-car damping is an *equivalent* viscous damper for the leaves' interleaf friction.
//!    The friction set models the friction itself ([`super::leaf_friction`]): every leaf spring
//!    (steer, drive, each tridem leaf) gets a friction level `F_c` of [`FRICTION_LOAD_FRACTION`]
//!    of its axle's static sprung load and a characteristic deflection `β` of
//!    [`FRICTION_DEFLECTION_M`]; the tractor's axles keep the steel set's dampers (tractors carry
//!    shock absorbers beside their leaves), the trailer's leaves have none (mechanical trailer
//!    suspensions commonly rely on the interleaf friction alone). No measured friction loop of
//!    these springs was at hand: both values are round assumptions of the order of the loops
//!    described for multi-leaf truck springs (Fancher et al., SAE 800905), to be replaced by
//!    measured ones.
//! 5. **Contact geometry** (assumed): the steer axle on one wide single tyre (385/65 R22.5, the
//!    common EU steer tyre), modelled as the paper's super-single circle (r = 0.135 m); drive and
//!    trailer axles on the paper's duals (2 × r = 0.108 m, 0.35 m apart).

use super::pitch_plane::{Arrangement, AxleGroup, Body, Coupling, PitchPlaneVehicle};
use super::{LeafFriction, Tyre, GRAVITY_M_PER_S2};

/// Per-side sprung load carried by each axle's suspension (kg): steer, drive, one tridem axle.
const SPRUNG_PER_AXLE_KG: [f64; 3] = [3250.0 - 350.0, 5750.0 - 550.0, (22_000.0 / 2.0 - 3.0 * 400.0) / 3.0];
/// The quarter-car's sprung mass that the paper's suspension sets belong to (kg).
const QUARTER_CAR_SPRUNG_KG: f64 = 4500.0;

/// Suspension (k_s, c_s) per axle and side, scaled from a quarter-car set (k, c) by the axle's
/// static sprung load over the quarter-car's.
fn scaled(set: (f64, f64), sprung_kg: f64) -> (f64, f64) {
    let r = sprung_kg / QUARTER_CAR_SPRUNG_KG;
    (set.0 * r, set.1 * r)
}

const STEEL: (f64, f64) = (1.6e6, 15.0e3);
const AIR: (f64, f64) = (0.4e6, 20.0e3);
const DUAL_TYRE_N_PER_M: f64 = 3.5e6;

fn vehicle(drive: ((f64, f64), Arrangement), trailer: ((f64, f64), Arrangement)) -> PitchPlaneVehicle {
    let group =
        |name: &str, body: &str, arrangement, positions: Vec<f64>, mu: f64, set: (f64, f64), sprung: f64, kt: f64| {
            let (k, c) = scaled(set, sprung);
            // Contact geometry (module doc, ingredient 5): a wide single on the steer axle.
            let tyre = if kt < DUAL_TYRE_N_PER_M { Tyre::super_single() } else { Tyre::dual() };
            AxleGroup {
                name: name.into(),
                body: body.into(),
                arrangement,
                positions_m: positions,
                unsprung_mass_kg: mu,
                suspension_stiffness_n_per_m: k,
                suspension_damping_ns_per_m: c,
                tyre_stiffness_n_per_m: kt,
                tyre_damping_ns_per_m: 0.0,
                tyre,
                friction: None,
            }
        };
    PitchPlaneVehicle {
        bodies: vec![
            Body {
                name: "tractor".into(),
                mass_kg: 2850.0,
                pitch_inertia_kg_m2: 2850.0 * 1.8 * 1.8,
                cg_m: (5200.0 * 3.8 - 5250.0 * 3.3) / 2850.0,
                front_m: -1.4,
                rear_m: 4.6,
            },
            Body {
                name: "semitrailer".into(),
                mass_kg: 15_050.0,
                pitch_inertia_kg_m2: 15_050.0 * 13.6 * 13.6 / 12.0,
                cg_m: 3.3 + 9800.0 / 15_050.0 * 7.7,
                front_m: 1.7,
                rear_m: 15.3,
            },
        ],
        couplings: vec![Coupling { leading: "tractor".into(), trailing: "semitrailer".into(), position_m: 3.3 }],
        axle_groups: vec![
            group(
                "steer",
                "tractor",
                Arrangement::Independent,
                vec![0.0],
                350.0,
                STEEL,
                SPRUNG_PER_AXLE_KG[0],
                0.5 * DUAL_TYRE_N_PER_M,
            ),
            group("drive", "tractor", drive.1, vec![3.8], 550.0, drive.0, SPRUNG_PER_AXLE_KG[1], DUAL_TYRE_N_PER_M),
            group(
                "tridem",
                "semitrailer",
                trailer.1,
                vec![11.0 - 1.31, 11.0, 11.0 + 1.31],
                400.0,
                trailer.0,
                SPRUNG_PER_AXLE_KG[2],
                DUAL_TYRE_N_PER_M,
            ),
        ],
    }
}

/// The steel-sprung 5-axle tractor–semitrailer: leaf steer and drive axles, load-sharing leaf
/// tridem (see the module doc for every value's source).
pub fn tractor_semitrailer_steel() -> PitchPlaneVehicle {
    vehicle((STEEL, Arrangement::Independent), (STEEL, Arrangement::LoadSharing))
}

/// The air-sprung 5-axle tractor–semitrailer: leaf steer axle, air drive axle and air tridem
/// (independent bags with dampers).
pub fn tractor_semitrailer_air() -> PitchPlaneVehicle {
    vehicle((AIR, Arrangement::Independent), (AIR, Arrangement::Independent))
}

/// Friction level of each leaf spring of the friction set, as a fraction of its axle's static
/// sprung load (module doc, ingredient 6; an assumption).
pub const FRICTION_LOAD_FRACTION: f64 = 0.10;
/// Characteristic deflection β of the friction set's leaf springs (m; an assumption).
pub const FRICTION_DEFLECTION_M: f64 = 1.0e-3;

/// The steel set with the leaves' interleaf friction modelled ([`super::leaf_friction`]) instead
/// of lumped into viscous damping: friction on every leaf spring, dampers on the tractor's axles
/// only (module doc, ingredient 6). Integrated by fixed-step RK4, so several times slower to
/// simulate than the linear sets.
pub fn tractor_semitrailer_steel_friction() -> PitchPlaneVehicle {
    let mut v = tractor_semitrailer_steel();
    for (g, sprung) in v.axle_groups.iter_mut().zip(SPRUNG_PER_AXLE_KG) {
        g.friction = Some(LeafFriction {
            coulomb_force_n: FRICTION_LOAD_FRACTION * sprung * GRAVITY_M_PER_S2,
            deflection_m: FRICTION_DEFLECTION_M,
        });
        if g.body == "semitrailer" {
            g.suspension_damping_ns_per_m = 0.0;
        }
    }
    v
}

/// The names [`preset`] knows.
pub const PRESETS: &[&str] =
    &["tractor-semitrailer-steel", "tractor-semitrailer-air", "tractor-semitrailer-steel-friction"];

/// A named preset: `"tractor-semitrailer-steel"`, `"tractor-semitrailer-air"` or
/// `"tractor-semitrailer-steel-friction"`.
pub fn preset(name: &str) -> Option<PitchPlaneVehicle> {
    match name {
        "tractor-semitrailer-steel" => Some(tractor_semitrailer_steel()),
        "tractor-semitrailer-air" => Some(tractor_semitrailer_air()),
        "tractor-semitrailer-steel-friction" => Some(tractor_semitrailer_steel_friction()),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::GRAVITY_M_PER_S2;

    #[test]
    fn presets_carry_the_documented_axle_loads() {
        // Oracle: the axle loads of ingredient 1 (per side, kg). The steel set is statically
        // determinate (tractor on steer, drive and pin; trailer on pin and one load-sharing group),
        // so it carries them exactly; the air tridem's independent bags split the trailer's
        // load by the springs, within 1 % of them.
        let target = [3250.0, 5750.0, 11_000.0 / 3.0, 11_000.0 / 3.0, 11_000.0 / 3.0];
        for (v, tol) in [(tractor_semitrailer_steel(), 1e-9), (tractor_semitrailer_air(), 0.01)] {
            let w: Vec<f64> = v.assemble().unwrap().static_loads_n().iter().map(|w| w / GRAVITY_M_PER_S2).collect();
            for (x, t) in w.iter().zip(target) {
                assert!((x / t - 1.0).abs() < tol, "{w:?}");
            }
            assert!((v.total_mass_kg() - 20_000.0).abs() < 1e-9);
            // The axle loads sum to the vehicle's weight (equilibrium of the whole vehicle).
            let asm = v.assemble().unwrap();
            let sum: f64 = asm.static_loads_n().iter().sum();
            assert!((sum / (GRAVITY_M_PER_S2 * 20_000.0) - 1.0).abs() < 1e-9, "{sum}");
            assert!((sum / asm.weight_n - 1.0).abs() < 1e-9);
        }
    }
}
