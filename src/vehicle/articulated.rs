//! Parameter sets of a 5-axle tractor–semitrailer (two-axle tractor, tri-axle semitrailer) with
//! steel and with air suspensions, as [`PitchPlaneVehicle`]s (one side of the vehicle, one wheel
//! path; positions rearward of the steer axle).
//!
//! ## Sources and assumptions (read before using the numbers)
//!
//! No complete published pitch-plane parameter table of such a vehicle was at hand when this file
//! was written (Cole and Cebon's validated tractor–semitrailer models and the OECD DIVINE vehicles
//! are the natural sources; their tables should replace the values below when available). The set
//! is therefore built from the documented ingredients below, and every value not taken from a
//! cited source is an **assumption** derived from them as shown:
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
//! 4. **Suspensions** scaled from the paper's quarter-car sets (its Figure 2, from its reference
//!    \[16\]; the project's [`super::QuarterCar::steel`] and [`super::QuarterCar::air`]: 4500 kg
//!    sprung on k_s = 1.6 MN/m, c_s = 15 kN·s/m (steel) or 0.4 MN/m, 20 kN·s/m (air)). Each
//!    axle's k_s and c_s are those values times its static sprung load over 4500 kg, which keeps
//!    the quarter-car's suspension frequency `√(k_s/m_s)` and damping ratio per axle.
//!    Arrangements: steel — leaf steer and drive axles (independent), load-sharing leaf tridem
//!    (equalising rockers: every leaf on the group's mean deflection, [`super::pitch_plane`]);
//!    air — the same leaf steer axle (air-sprung tractors commonly keep a leaf-sprung steer
//!    axle), air drive axle and air tridem, each air axle on its own bag and damper
//!    (independent). The steer axle keeps the steel quarter-car's set scaled to its load: no
//!    published steer-axle parameters were at hand (an open point, RESULTS.md).
//! 5. **Tyres** ([`TyreSet`]): [`TyreSet::Measured`] (the presets' default) puts
//!    [`TYRE_STIFFNESS_N_PER_M`] = 1.0 MN/m on **each tyre** — the middle of the 0.8–1.2 MN/m
//!    that radial truck tyres show at rated load and pressure (Fancher, Ervin, Winkler and
//!    Gillespie, *A factbook of the mechanical properties of the components for single-unit and
//!    articulated heavy trucks*, UMTRI-86-12, 1986, §tires; Cebon, *Handbook of Vehicle–Road
//!    Interaction*, 1999) — so 2.0 MN/m for a dual pair and 1.0 MN/m for the single steer tyre
//!    per side; and [`TYRE_DAMPING_NS_PER_M`] = 1 kN·s/m per tyre, a small damping (ζ_t =
//!    c_t/(2√(k_t m_u)) = 0.027–0.035 on the presets' unsprung masses) that the relative modes
//!    of the load-sharing tridem need, which nothing else damps (an assumption of order of
//!    magnitude: tyre damping is small and speed-dependent, and no measured value for these tyres
//!    was at hand). [`TyreSet::PaperQuarterCar`] is the earlier choice, the paper's quarter-car
//!    tyre (3.5 MN/m for a dual, half of it for the steer tyre, no damping): 1.75 MN/m per tyre,
//!    stiffer than measured truck tyres, which puts axle hop at 15.8–17.2 Hz (the `-paper-tyres`
//!    presets).
//! 6. **Leaf-spring friction** (the `-steel-friction` set; assumed): the paper's steel
//!    quarter-car damping is an *equivalent* viscous damper for the leaves' interleaf friction.
//!    The friction set models the friction itself ([`super::leaf_friction`]): every leaf spring
//!    (steer, drive, each tridem leaf) gets a friction level `F_c` of [`FRICTION_LOAD_FRACTION`]
//!    of its axle's static sprung load and a characteristic deflection `β` of
//!    [`FRICTION_DEFLECTION_M`]; the tridem's leaves act together on the group's mean deflection
//!    (equalising rockers). The tractor's axles keep the steel set's dampers (tractors carry
//!    shock absorbers beside their leaves), the trailer's leaves have none (mechanical trailer
//!    suspensions commonly rely on the interleaf friction alone). No measured friction loop of
//!    these springs was at hand: both values are round assumptions of the order of the loops
//!    described for multi-leaf truck springs (Fancher et al., SAE 800905), to be replaced by
//!    measured ones.
//! 7. **Contact geometry** (assumed): the steer axle on one wide single tyre (385/65 R22.5, the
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

/// Vertical stiffness of one truck tyre (N/m; module doc, ingredient 5).
pub const TYRE_STIFFNESS_N_PER_M: f64 = 1.0e6;
/// Vertical (viscous) damping of one truck tyre (N·s/m; module doc, ingredient 5).
pub const TYRE_DAMPING_NS_PER_M: f64 = 1.0e3;
/// The paper's quarter-car tyre: 3.5 MN/m for a dual assembly (its Figure 2), no damping.
const PAPER_DUAL_TYRE_N_PER_M: f64 = 3.5e6;

/// Which tyre values a preset carries (module doc, ingredient 5).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TyreSet {
    /// 1.0 MN/m and 1 kN·s/m per tyre (measured truck tyres; the presets' default).
    Measured,
    /// The paper's quarter-car tyre: 1.75 MN/m per tyre (3.5 MN/m for a dual), no damping.
    PaperQuarterCar,
}

impl TyreSet {
    /// (stiffness N/m, damping N·s/m) of `tyres` tyres side by side on one side of an axle.
    fn per_side(self, tyres: f64) -> (f64, f64) {
        match self {
            TyreSet::Measured => (tyres * TYRE_STIFFNESS_N_PER_M, tyres * TYRE_DAMPING_NS_PER_M),
            TyreSet::PaperQuarterCar => (tyres * 0.5 * PAPER_DUAL_TYRE_N_PER_M, 0.0),
        }
    }
}

fn vehicle(drive: ((f64, f64), Arrangement), trailer: ((f64, f64), Arrangement), tyres: TyreSet) -> PitchPlaneVehicle {
    let group = |name: &str,
                 body: &str,
                 arrangement,
                 positions: Vec<f64>,
                 mu: f64,
                 set: (f64, f64),
                 sprung: f64,
                 tyre: Tyre| {
        let (k, c) = scaled(set, sprung);
        // One wide single on the steer axle, a dual pair elsewhere (ingredients 5 and 7).
        let (kt, ct) = tyres.per_side(if matches!(tyre, Tyre::Dual { .. }) { 2.0 } else { 1.0 });
        AxleGroup {
            name: name.into(),
            body: body.into(),
            arrangement,
            positions_m: positions,
            unsprung_mass_kg: mu,
            suspension_stiffness_n_per_m: k,
            suspension_damping_ns_per_m: c,
            tyre_stiffness_n_per_m: kt,
            tyre_damping_ns_per_m: ct,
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
                Tyre::super_single(),
            ),
            group("drive", "tractor", drive.1, vec![3.8], 550.0, drive.0, SPRUNG_PER_AXLE_KG[1], Tyre::dual()),
            group(
                "tridem",
                "semitrailer",
                trailer.1,
                vec![11.0 - 1.31, 11.0, 11.0 + 1.31],
                400.0,
                trailer.0,
                SPRUNG_PER_AXLE_KG[2],
                Tyre::dual(),
            ),
        ],
    }
}

/// The steel-sprung 5-axle tractor–semitrailer: leaf steer and drive axles, load-sharing leaf
/// tridem (see the module doc for every value's source).
pub fn tractor_semitrailer_steel() -> PitchPlaneVehicle {
    tractor_semitrailer_steel_with(TyreSet::Measured)
}

/// The steel set with the given tyres.
pub fn tractor_semitrailer_steel_with(tyres: TyreSet) -> PitchPlaneVehicle {
    vehicle((STEEL, Arrangement::Independent), (STEEL, Arrangement::LoadSharing), tyres)
}

/// The air-sprung 5-axle tractor–semitrailer: leaf steer axle, air drive axle and air tridem
/// (independent bags with dampers).
pub fn tractor_semitrailer_air() -> PitchPlaneVehicle {
    tractor_semitrailer_air_with(TyreSet::Measured)
}

/// The air set with the given tyres.
pub fn tractor_semitrailer_air_with(tyres: TyreSet) -> PitchPlaneVehicle {
    vehicle((AIR, Arrangement::Independent), (AIR, Arrangement::Independent), tyres)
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
pub const PRESETS: &[&str] = &[
    "tractor-semitrailer-steel",
    "tractor-semitrailer-air",
    "tractor-semitrailer-steel-friction",
    "tractor-semitrailer-steel-paper-tyres",
    "tractor-semitrailer-air-paper-tyres",
];

/// A named preset: `"tractor-semitrailer-steel"`, `"tractor-semitrailer-air"`,
/// `"tractor-semitrailer-steel-friction"` (measured tyres), or the steel and air sets on the
/// paper's quarter-car tyre, `"tractor-semitrailer-steel-paper-tyres"` and
/// `"tractor-semitrailer-air-paper-tyres"` (module doc, ingredient 5).
pub fn preset(name: &str) -> Option<PitchPlaneVehicle> {
    match name {
        "tractor-semitrailer-steel" => Some(tractor_semitrailer_steel()),
        "tractor-semitrailer-air" => Some(tractor_semitrailer_air()),
        "tractor-semitrailer-steel-friction" => Some(tractor_semitrailer_steel_friction()),
        "tractor-semitrailer-steel-paper-tyres" => Some(tractor_semitrailer_steel_with(TyreSet::PaperQuarterCar)),
        "tractor-semitrailer-air-paper-tyres" => Some(tractor_semitrailer_air_with(TyreSet::PaperQuarterCar)),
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
