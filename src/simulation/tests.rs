//! Whole-loop tests of [`run_instance`] (each stage's own tests sit in its file) and the
//! closed-form stand-ins for the influence tables they and the stage tests share.

use super::*;
use crate::climate::{Climate, HOURS_PER_MONTH};
use crate::damage::{CycleCounting, ModulusDegradation, ModulusStepping, SubgradeRutLaw};
use crate::history::Criteria;
use crate::materials::{Asphalt, MixDesign};
use crate::vehicle::{Fleet, LoadMode, QuarterCar, Tyre, Vehicle};

/// A closed-form stand-in for the layered-elastic tables: bell-shaped influence functions
/// whose size falls with modulus and thickness, so the loop can be tested on its own.
pub(super) struct Bells {
    pub(super) dx: f64,
}

impl InfluenceSource for Bells {
    fn influence(&self, _tyre: &Tyre, h: f64, e: f64, out: &mut InfluenceSet) -> Result<()> {
        let n = 31;
        let s = |k: usize| k as f64 * self.dx;
        out.strain_bottom = (0..n)
            .map(|k| {
                let u = s(k) / 0.3;
                2.0e-9 * (1.0 - 2.0 * u * u) * (-u * u).exp() * (5000.0 / e) * (0.25 / h).powi(2)
            })
            .collect();
        out.strain_subgrade = (0..n)
            .map(|k| {
                let u = s(k) / 0.6;
                4.0e-9 * (-u * u).exp() * (5000.0 / e).powf(0.3) * (0.25 / h).powf(1.5)
            })
            .collect();
        out.viscous_unit = (0..n)
            .map(|k| {
                let u = s(k) / 0.4;
                1.0e-6 * (-u * u).exp() * h / 0.25
            })
            .collect();
        Ok(())
    }
    fn dx_m(&self) -> f64 {
        self.dx
    }
    fn max_len(&self) -> usize {
        31
    }
}

pub(super) fn config(loads: LoadMode, increments: u32, horizon: f64, feedback: bool) -> InstanceConfig {
    let section = Section { length_m: 50.0, dx_m: 0.1, subsection_m: 0.5, lead_in_m: 60.0, lead_out_m: 5.0 };
    InstanceConfig {
        asphalt: AsphaltLayer { thickness_m: 0.25, poisson: 0.4, mix: MixDesign::default(), ageing_lambda: None },
        lower: LowerLayers {
            granular_thickness_m: 0.2,
            granular_modulus_mpa: 100.0,
            granular_poisson: 0.3,
            subgrade_modulus_mpa: 40.0,
            subgrade_poisson: 0.4,
        },
        section,
        climate: Climate::constant(10.0),
        traffic: Traffic {
            passes_per_year: 75_000.0,
            horizon_passes: horizon,
            increments: Increments::Count(increments),
            max_horizon_passes: None,
        },
        damage: DamageModel {
            fatigue_constant: crate::materials::FATIGUE_CONSTANT_LR1132,
            cycle_counting: CycleCounting::Peak,
            subgrade: SubgradeRutLaw { l1_mm: 3.31e8, l2: 4.0 },
            degradation: ModulusDegradation::default(),
            modulus_feedback: feedback,
            profile_feedback: true,
            viscous_method: ViscousMethod::RigidBaseAnalogy,
            subgrade_strain_position: Default::default(),
        },
        criteria: Criteria::default(),
        fleet: Fleet::simplified_case(),
        loads,
        snapshot_passes: vec![],
        vehicle_substeps: 1,
        refresh_tolerance: 0.0,
    }
}

pub(super) fn uniform_inputs(c: &InstanceConfig, h: f64) -> InstanceInputs {
    let m = c.section.subsections();
    InstanceInputs {
        road_m: vec![0.0; c.section.road_points()],
        thickness: Levels { values: vec![h], index: vec![0; m], means: vec![h; m] },
    }
}

pub(super) fn random_thickness(c: &InstanceConfig) -> InstanceInputs {
    let m = c.section.subsections();
    let values = vec![0.22, 0.24, 0.25, 0.26, 0.28];
    let index: Vec<usize> = (0..m).map(|s| (s * 7 + s / 3) % values.len()).collect();
    let means = index.iter().map(|&i| values[i]).collect();
    InstanceInputs { road_m: vec![0.0; c.section.road_points()], thickness: Levels { values, index, means } }
}

/// A road with waves of a few wavelengths (a deterministic stand-in for a random profile).
pub(super) fn wavy_road(c: &InstanceConfig) -> Vec<f64> {
    (0..c.section.road_points())
        .map(|i| {
            let x = i as f64 * c.section.dx_m;
            0.004 * (x / 7.9 * std::f64::consts::TAU).sin() + 0.002 * (x / 2.3 * std::f64::consts::TAU + 1.0).sin()
        })
        .collect()
}

/// The fleet as one articulated vehicle per quarter-car, each a one-body, one-axle
/// pitch-plane model of it ([`crate::vehicle::PitchPlaneVehicle::from_quarter_car`]).
pub(super) fn as_articulated(f: &Fleet) -> Fleet {
    Fleet {
        vehicles: vec![],
        articulated: f
            .vehicles
            .iter()
            .map(|v| {
                let mut model = crate::vehicle::PitchPlaneVehicle::from_quarter_car(&v.suspension);
                model.axle_groups[0].tyre = v.tyre;
                crate::vehicle::ArticulatedVehicle {
                    name: v.name.clone(),
                    model,
                    speed_m_per_s: v.speed_m_per_s,
                    share: v.share,
                    speed_range_m_per_s: None,
                }
            })
            .collect(),
    }
}

#[test]
fn static_uniform_gives_every_point_the_same_damage() {
    let mut c = config(LoadMode::Static, 5, 1e6, true);
    c.snapshot_passes = vec![1e6];
    let out = run_instance(&c, &uniform_inputs(&c, 0.25), &Bells { dx: 0.1 }).unwrap();
    let snap = out.snapshots.last().unwrap();
    for v in [&snap.rut_asphalt_m, &snap.rut_subgrade_m, &snap.fatigue] {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert!(lo > 0.0);
        assert!((hi - lo) <= 1e-12 * hi, "spread {lo} .. {hi}");
    }
    let last = out.last();
    assert!((last.rut_p95_mm - last.rut_mean_mm).abs() < 1e-9 * last.rut_mean_mm);
    assert_eq!(last.iri_mm_per_m, 0.0);
}

#[test]
fn without_feedback_one_increment_of_2n_equals_two_of_n() {
    // Static loads: the profile update cannot change the loads, and without modulus feedback
    // damage is linear in passes.
    let c1 = config(LoadMode::Static, 1, 2e6, false);
    let c2 = config(LoadMode::Static, 2, 2e6, false);
    let inputs = random_thickness(&c1);
    let a = run_instance(&c1, &inputs, &Bells { dx: 0.1 }).unwrap();
    let b = run_instance(&c2, &inputs, &Bells { dx: 0.1 }).unwrap();
    let (x, y) = (a.last(), b.last());
    for (p, q) in [
        (x.rut_mean_mm, y.rut_mean_mm),
        (x.rut_max_mm, y.rut_max_mm),
        (x.fatigue_max, y.fatigue_max),
        (x.rut_p95_mm, y.rut_p95_mm),
    ] {
        assert!((p - q).abs() <= 1e-12 * p.abs(), "{p} vs {q}");
    }
    assert!(x.rut_max_mm > x.rut_mean_mm * 1.01, "random thickness must make the rut uneven");
}

#[test]
fn without_profile_or_modulus_feedback_dynamic_damage_is_linear_in_passes() {
    // Oracle: with both feedbacks off every increment drives the initial road with the same
    // moduli (constant climate, no ageing), so one increment of 2N passes equals two of N — as
    // for static loads — while profile feedback on makes the second increment's loads differ.
    let mk = |increments, profile_feedback| {
        let mut c = config(LoadMode::Dynamic, increments, 4e6, false);
        c.damage.profile_feedback = profile_feedback;
        c
    };
    let mut inputs = random_thickness(&mk(1, false));
    inputs.road_m = (0..mk(1, false).section.road_points())
        .map(|i| 0.004 * ((i as f64 * 0.1 / 7.3) * std::f64::consts::TAU).sin())
        .collect();
    let src = Bells { dx: 0.1 };
    let one = run_instance(&mk(1, false), &inputs, &src).unwrap();
    let two = run_instance(&mk(2, false), &inputs, &src).unwrap();
    let fed = run_instance(&mk(2, true), &inputs, &src).unwrap();
    let (x, y, z) = (one.last(), two.last(), fed.last());
    for (p, q) in [(x.rut_mean_mm, y.rut_mean_mm), (x.rut_max_mm, y.rut_max_mm), (x.fatigue_max, y.fatigue_max)] {
        assert!((p - q).abs() <= 1e-12 * p.abs(), "{p} vs {q}");
    }
    assert!((z.rut_max_mm - y.rut_max_mm).abs() > 1e-9 * y.rut_max_mm, "profile feedback must move the loads");
    // The rut is still recorded without profile feedback.
    assert!(y.rut_max_mm > 0.0 && y.iri_mm_per_m != one.history[0].iri_mm_per_m);
}

#[test]
fn rough_road_with_liftoff_gives_finite_damage_everywhere() {
    let mut c = config(LoadMode::Dynamic, 3, 3e5, true);
    c.fleet = Fleet {
        vehicles: vec![Vehicle {
            name: "fast".into(),
            suspension: QuarterCar::steel(),
            speed_m_per_s: 26.8,
            share: 1.0,
            tyre: Tyre::super_single(),
            speed_range_m_per_s: None,
        }],
        articulated: vec![],
    };
    let mut inputs = random_thickness(&c);
    // A harsh road: 20 mm waves of 1.7 m excite wheel hop (≈ 15.8 Hz at 26.8 m/s): lift-off.
    inputs.road_m =
        (0..c.section.road_points()).map(|i| 0.02 * ((i as f64 * 0.1 / 1.7) * std::f64::consts::TAU).sin()).collect();
    let out = run_instance(&c, &inputs, &Bells { dx: 0.1 }).unwrap();
    assert!(out.history.iter().map(|r| r.liftoff_events).sum::<u64>() > 0, "the wheel should leave the ground");
    for r in &out.history {
        for v in [r.rut_mean_mm, r.rut_max_mm, r.fatigue_max, r.fatigue_p95, r.iri_mm_per_m] {
            assert!(v.is_finite());
        }
    }
}

#[test]
fn one_axle_articulated_vehicles_reproduce_the_quarter_car_whole_life() {
    // Oracle: the quarter-car path of the whole-life loop. A one-body, one-axle pitch-plane
    // vehicle is the quarter-car (forces equal to 1e-9, tests/articulated_dynamics.rs), so the
    // per-axle path — its lead-in resume, superposed histories, per-axle peaks, rainflow,
    // convolution sum and blending — must give the same history, with modulus feedback,
    // for both cycle countings and both nearest and continuous modulus stepping; so must a
    // fleet that mixes a quarter-car and an articulated vehicle.
    for counting in [CycleCounting::Peak, CycleCounting::Rainflow] {
        for stepping in [ModulusStepping::Nearest, ModulusStepping::Continuous] {
            let mut c = config(LoadMode::Dynamic, 6, 3e8, true);
            c.criteria.stop_rut_mm = 1e9;
            c.fleet = Fleet::minor_road();
            c.fleet.vehicles.truncate(2);
            // Two tyres through one set of buffers: per-thickness viscous functions are kept per tyre.
            c.fleet.vehicles[1].tyre = Tyre::super_single();
            c.fleet.vehicles[0].share = 0.3;
            c.fleet.vehicles[1].share = 0.7;
            c.damage.cycle_counting = counting;
            c.damage.degradation.stepping = stepping;
            let mut inputs = random_thickness(&c);
            inputs.road_m = wavy_road(&c);
            let src = Bells { dx: 0.1 };
            let qc = run_instance(&c, &inputs, &src).unwrap();
            let mut a = c.clone();
            a.fleet = as_articulated(&c.fleet);
            let art = run_instance(&a, &inputs, &src).unwrap();
            // A mixed fleet: the first vehicle a quarter-car, the second its articulated twin.
            let mut mixed = c.clone();
            mixed.fleet.vehicles.truncate(1);
            mixed.fleet.articulated = a.fleet.articulated[1..].to_vec();
            let mix = run_instance(&mixed, &inputs, &src).unwrap();
            assert_eq!(qc.history.len(), art.history.len());
            assert_eq!(qc.history.len(), mix.history.len());
            let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * x.abs().max(y.abs()).max(1e-30);
            for (p, q) in qc.history.iter().zip(&art.history).chain(qc.history.iter().zip(&mix.history)) {
                for (name, x, y) in [
                    ("rut_mean_mm", p.rut_mean_mm, q.rut_mean_mm),
                    ("rut_p95_mm", p.rut_p95_mm, q.rut_p95_mm),
                    ("rut_max_mm", p.rut_max_mm, q.rut_max_mm),
                    ("rut_asphalt_mean_mm", p.rut_asphalt_mean_mm, q.rut_asphalt_mean_mm),
                    ("fatigue_p95", p.fatigue_p95, q.fatigue_p95),
                    ("fatigue_max", p.fatigue_max, q.fatigue_max),
                    ("modulus_ratio_mean", p.modulus_ratio_mean, q.modulus_ratio_mean),
                    ("iri_mm_per_m", p.iri_mm_per_m, q.iri_mm_per_m),
                ] {
                    assert!(close(x, y), "{counting:?} {stepping:?} increment {}: {name} {x} vs {y}", p.increment);
                }
            }
            assert!(
                qc.last().fatigue_p95 > 0.0 && qc.last().modulus_ratio_mean < 1.0,
                "feedback exercised: {:?}",
                qc.last()
            );
            // Spatial repeatability sees the same force histories.
            let r = qc.repeatability.unwrap();
            for s in [art.repeatability.unwrap(), mix.repeatability.unwrap()] {
                assert!(close(r.force_correlation.unwrap(), s.force_correlation.unwrap()));
                assert!(close(r.force_concentration, s.force_concentration));
            }
        }
    }
}

#[test]
fn static_axles_beyond_each_others_reach_add_their_damage() {
    // Oracle: two quarter-cars whose static loads are the two axles' (shares ½ each). Axles
    // 8 m apart (beyond the 3 m influence functions) do not superpose, so one pass of the
    // two-axle vehicle does the damage of one pass of each quarter-car: twice the fleet's.
    let mut c = config(LoadMode::Static, 2, 2e5, false);
    c.section.lead_out_m = 15.0;
    let truck = crate::vehicle::PitchPlaneVehicle {
        bodies: vec![crate::vehicle::Body {
            name: "truck".into(),
            mass_kg: 8000.0,
            pitch_inertia_kg_m2: 4e4,
            cg_m: 3.0,
            front_m: -1.0,
            rear_m: 9.0,
        }],
        couplings: vec![],
        axle_groups: vec![crate::vehicle::AxleGroup {
            name: "axles".into(),
            body: "truck".into(),
            arrangement: crate::vehicle::Arrangement::Independent,
            positions_m: vec![0.0, 8.0],
            unsprung_mass_kg: 500.0,
            suspension_stiffness_n_per_m: 1.6e6,
            suspension_damping_ns_per_m: 15e3,
            tyre_stiffness_n_per_m: 3.5e6,
            tyre_damping_ns_per_m: 0.0,
            tyre: Tyre::super_single(),
            friction: None,
        }],
    };
    let w = truck.assemble().unwrap().static_loads_n();
    c.fleet = Fleet {
        vehicles: vec![],
        articulated: vec![crate::vehicle::ArticulatedVehicle {
            name: "truck".into(),
            model: truck,
            speed_m_per_s: 22.5,
            share: 1.0,
            speed_range_m_per_s: None,
        }],
    };
    let mut q = c.clone();
    q.fleet = Fleet::simplified_case();
    let v0 = q.fleet.vehicles[0].clone();
    q.fleet.vehicles = w
        .iter()
        .enumerate()
        .map(|(i, &wi)| {
            let mut v = v0.clone();
            v.name = format!("axle-{i}");
            v.share = 0.5;
            // Static load (m_s + m_u)·g = W_i.
            v.suspension.sprung_mass_kg = wi / crate::vehicle::GRAVITY_M_PER_S2 - v.suspension.unsprung_mass_kg;
            v
        })
        .collect();
    let inputs = random_thickness(&c);
    let src = Bells { dx: 0.1 };
    let art = run_instance(&c, &inputs, &src).unwrap();
    let qc = run_instance(&q, &inputs, &src).unwrap();
    for (p, r) in qc.history.iter().zip(&art.history).skip(1) {
        for (x, y) in [
            (p.rut_mean_mm, r.rut_mean_mm),
            (p.fatigue_p95, r.fatigue_p95),
            (p.fatigue_max, r.fatigue_max),
            (p.rut_asphalt_mean_mm, r.rut_asphalt_mean_mm),
        ] {
            assert!((2.0 * x - y).abs() <= 1e-9 * y.abs(), "{x} × 2 vs {y}");
        }
    }
    assert!(art.repeatability.is_none(), "static loads: no repeatability measure");
}

#[test]
fn continuous_stepping_interpolates_the_influence_functions_of_adjacent_levels() {
    // Static, uniform: every point sees W·I. After increment 1 the section sits part-way
    // between two levels (Eq 16 at its damage D1); increment 2's fatigue per pass must be
    // 1/Nf of W·max_k[(1 − f)·I_lo(k) + f·I_hi(k)], the functions of the two levels blended
    // — not the function at the blended modulus (Bells' strain ∝ 1/E tells them apart).
    let src = Bells { dx: 0.1 };
    let mut picked = None;
    for horizon in [3e4, 1e5, 3e5, 1e6, 3e6, 1e7, 3e7] {
        let mut c = config(LoadMode::Static, 2, horizon, true);
        c.damage.degradation.stepping = ModulusStepping::Continuous;
        let out = run_instance(&c, &uniform_inputs(&c, 0.25), &src).unwrap();
        let d1 = out.history[1].fatigue_mean;
        let p = c.damage.degradation.position(d1);
        if p.frac > 0.1 && p.frac < 0.9 && p.lower + 1 < c.damage.degradation.levels {
            picked = Some((c, out, p));
            break;
        }
    }
    let (c, out, p) = picked.expect("some horizon puts the section between two levels");
    let asphalt = Asphalt::new(c.asphalt.mix, None);
    let law = asphalt.fatigue_law(c.damage.fatigue_constant);
    let veh = &c.fleet.vehicles[0];
    let e0 = asphalt.state(10.0, 0.25, veh.speed_m_per_s, 1.5 * HOURS_PER_MONTH).mix_stiffness_mpa;
    let deg = c.damage.degradation;
    let mut lo = InfluenceSet::default();
    let mut hi = InfluenceSet::default();
    src.influence(&veh.tyre, 0.25, e0 * deg.level_ratio(p.lower), &mut lo).unwrap();
    src.influence(&veh.tyre, 0.25, e0 * deg.level_ratio(p.lower + 1), &mut hi).unwrap();
    let w = veh.suspension.static_load_n();
    let peak = (0..lo.strain_bottom.len())
        .map(|k| w * ((1.0 - p.frac) * lo.strain_bottom[k] + p.frac * hi.strain_bottom[k]))
        .fold(f64::NEG_INFINITY, f64::max);
    let passes = c.traffic.horizon_passes / 2.0;
    let expect = passes * law.damage_per_cycle(peak);
    let got = out.history[2].fatigue_mean - out.history[1].fatigue_mean;
    assert!((got / expect - 1.0).abs() < 1e-9, "{got} vs {expect}");
    // The function at the interpolated modulus gives a different number.
    let mut mid = InfluenceSet::default();
    src.influence(&veh.tyre, 0.25, e0 * deg.position_ratio(p), &mut mid).unwrap();
    let other = passes * law.damage_per_cycle(w * mid.strain_bottom[0]);
    assert!((other / expect - 1.0).abs() > 1e-4, "{other} vs {expect}");
    // The recorded modulus ratio is Eq 16's.
    assert!((out.history[1].modulus_ratio_mean - deg.ratio(out.history[1].fatigue_mean)).abs() < 1e-12);
}

#[test]
fn validity_stop_holds_the_state_and_says_which_limit_fired_and_how_far_past() {
    // Static loads on a uniform section: the rut grows by the same amount every increment, so
    // the stop fires at the first row whose 95th-percentile rut reaches the limit, and the
    // overshoot is at most that increment's growth.
    let mut c = config(LoadMode::Static, 40, 4e7, false);
    let out = run_instance(&c, &uniform_inputs(&c, 0.25), &Bells { dx: 0.1 }).unwrap();
    let growth = out.history[1].rut_p95_mm;
    assert!(out.last().rut_p95_mm > 3.0 * growth, "the unstopped run must grow well past one increment");
    c.criteria.stop_rut_mm = 20.0;
    c.criteria.failure_rut_mm = 20.0;
    let out = run_instance(&c, &uniform_inputs(&c, 0.25), &Bells { dx: 0.1 }).unwrap();
    let stop = out.validity_stop.clone().expect("the stop fires");
    let k = stop.increment as usize;
    let (row, prev) = (&out.history[k], &out.history[k - 1]);
    assert!(prev.rut_p95_mm < 20.0 && row.rut_p95_mm >= 20.0);
    assert_eq!(stop.passes, row.passes);
    assert_eq!(stop.previous_passes, prev.passes);
    assert_eq!(stop.reasons.len(), 1, "{stop:?}");
    let r = stop.reasons[0];
    assert_eq!(r.measure, StopMeasure::RutP95);
    assert_eq!((r.limit_mm, r.value_mm, r.previous_mm), (20.0, row.rut_p95_mm, prev.rut_p95_mm));
    assert!(r.past_limit_mm >= 0.0 && r.past_limit_mm <= r.value_mm - r.previous_mm);
    // Linear growth: the crossing is where the straight line between the two rows reaches 20 mm.
    let want = prev.passes + (20.0 - prev.rut_p95_mm) / (row.rut_p95_mm - prev.rut_p95_mm) * (row.passes - prev.passes);
    assert!((r.crossing_passes.unwrap() - want).abs() <= 1e-9 * want);
    // Every later row holds the state at the stop.
    for later in &out.history[k + 1..] {
        assert_eq!(
            (later.rut_p95_mm, later.rut_max_mm, later.fatigue_p95),
            (row.rut_p95_mm, row.rut_max_mm, row.fatigue_p95)
        );
    }
    assert!(out.warnings.iter().any(|w| w.contains("model-validity stop") && w.contains("95th-percentile rut")));
    assert_eq!(c.criteria.stop_passes(&out.history), Some(row.passes));
}

/// The first row of `history` at which every need holds, from the run to the horizon's own
/// lives (an oracle independent of the stop check): both lives strictly before the row, the row
/// at or past `passes`, every snapshot pass count reached.
fn first_row_knowing(out: &Outcome, passes: f64, snapshots: &[f64]) -> usize {
    let (nc, nf) = (out.critical.first().unwrap().0, out.failure.first().unwrap().0);
    let last_snapshot = snapshots.iter().copied().fold(0.0, f64::max);
    out.history
        .iter()
        .position(|r| r.passes > nc && r.passes > nf && r.passes >= passes && r.passes * (1.0 + 1e-9) >= last_snapshot)
        .unwrap()
}

#[test]
fn a_run_ends_after_the_increment_that_makes_its_outputs_known_with_the_same_rows_and_lives() {
    // Dynamic loads on a wavy road with random thickness and modulus feedback: both lives are
    // reached well inside the horizon.
    let mut c = config(LoadMode::Dynamic, 40, 1.2e7, true);
    c.criteria.critical_rut_mm = 2.0;
    c.criteria.failure_rut_mm = 4.0;
    let mut inputs = random_thickness(&c);
    inputs.road_m = wavy_road(&c);
    let src = Bells { dx: 0.1 };
    let full = run_instance(&c, &inputs, &src).unwrap();
    assert!(full.to_horizon);
    let horizon_rows = full.history.len();
    let (nc, nf) = (full.critical.first().expect("critical").0, full.failure.first().expect("failure").0);
    assert!(nf < 0.6 * c.traffic.horizon_passes, "the test needs an early failure, got {nf} (critical {nc})");
    for (passes, snapshots) in [(0.0, vec![]), (0.7 * c.traffic.horizon_passes, vec![]), (0.0, vec![0.8e7])] {
        let mut c = c.clone();
        c.snapshot_passes = snapshots.clone();
        let full = run_instance(&c, &inputs, &src).unwrap();
        let early = run_instance_until(&c, &inputs, &src, Some(&Needs::lives_and(passes))).unwrap();
        let k = first_row_knowing(&full, passes, &snapshots);
        assert_eq!(early.history.len(), k + 1, "needs {passes} passes, snapshots {snapshots:?}");
        assert!(!early.to_horizon && k + 1 < horizon_rows);
        // Every row computed is the run to the horizon's, bit for bit (Debug prints every bit).
        assert_eq!(format!("{:?}", early.history), format!("{:?}", &full.history[..=k]));
        assert_eq!(format!("{:?}", early.snapshots), format!("{:?}", full.snapshots));
        assert_eq!(early.critical.first(), full.critical.first());
        assert_eq!(early.failure.first(), full.failure.first());
        assert_eq!(early.repeatability, full.repeatability);
    }
    // Needs that are never met run to the horizon, with the same outcome.
    let never = Needs::lives_and(2.0 * c.traffic.horizon_passes);
    let out = run_instance_until(&c, &inputs, &src, Some(&never)).unwrap();
    assert_eq!(format!("{out:?}"), format!("{full:?}"));
}

/// The table source with its single-offset lookups and per-thickness viscous functions hidden:
/// every set is filled whole, as before on-demand lookups existed.
struct WholeOnly<'a>(&'a crate::study::influences::StudyInfluences);

impl InfluenceSource for WholeOnly<'_> {
    fn influence(&self, tyre: &Tyre, h: f64, e: f64, out: &mut InfluenceSet) -> crate::Result<()> {
        self.0.influence(tyre, h, e, out)
    }
    fn dx_m(&self) -> f64 {
        self.0.dx_m()
    }
    fn max_len(&self) -> usize {
        self.0.max_len()
    }
}

#[test]
fn on_demand_offsets_and_per_thickness_viscous_functions_give_the_bits_of_whole_sets() {
    // Oracle: the same instance with every influence function filled whole (exact tail bounds,
    // viscous function per level pair and vehicle). A small real table, dynamic loads on a wavy road,
    // random thickness and modulus feedback: the peak searches end on the table cells' bounds
    // and read a few interpolated offsets, which must change no bit of the history.
    let mut c = config(LoadMode::Dynamic, 6, 3e8, true);
    c.criteria.stop_rut_mm = 1e9;
    c.fleet = Fleet::minor_road();
    c.fleet.vehicles.truncate(2);
    // Two tyres through one set of buffers: per-thickness viscous functions are kept per tyre.
    c.fleet.vehicles[1].tyre = Tyre::super_single();
    let mut inputs = random_thickness(&c);
    inputs.road_m = wavy_road(&c);
    let table = crate::study::influences::StudyInfluences::build(&c, [&c.fleet], (0.21, 0.29), 4, 6).unwrap();
    assert!(table.single_offsets() && table.viscous_by_thickness());
    let on_demand = run_instance(&c, &inputs, &table).unwrap();
    let whole = run_instance(&c, &inputs, &WholeOnly(&table)).unwrap();
    assert!(on_demand.last().fatigue_p95 > 0.0 && on_demand.last().modulus_ratio_mean < 1.0, "feedback exercised");
    assert_eq!(on_demand.history.len(), whole.history.len());
    for (p, q) in on_demand.history.iter().zip(&whole.history) {
        assert_eq!(format!("{p:?}"), format!("{q:?}"), "increment {}", p.increment);
        for (x, y) in [(p.rut_p95_mm, q.rut_p95_mm), (p.rut_max_mm, q.rut_max_mm), (p.fatigue_max, q.fatigue_max)] {
            assert_eq!(x.to_bits(), y.to_bits());
        }
    }
}

/// A horizon extended on demand (`traffic.max_horizon_passes`): a run whose lives are known by
/// the horizon is unchanged, bit for bit; one whose lives lie past it runs on to the first
/// increment that knows them and has the rows and lives of the run whose horizon is the
/// extended one (the oracle: that longer run alone); one that does not reach them stops at the
/// extended horizon, its lives not reached.
#[test]
fn an_extended_horizon_runs_on_exactly_as_far_as_the_lives_need() {
    // The early-stop test's instance: 40 increments of 3e5 passes to 1.2e7.
    let mut long = config(LoadMode::Dynamic, 40, 1.2e7, true);
    long.criteria.critical_rut_mm = 2.0;
    long.criteria.failure_rut_mm = 4.0;
    let mut inputs = random_thickness(&long);
    inputs.road_m = wavy_road(&long);
    let src = Bells { dx: 0.1 };
    let full = run_instance(&long, &inputs, &src).unwrap();
    let (nc, nf) = (full.critical.first().expect("critical").0, full.failure.first().expect("failure").0);
    let per = 3e5;
    // A horizon of whole increments before the critical life, more than one increment before it.
    let m = (nc / per).floor() as u32 - 1;
    assert!(m >= 1 && nc < nf, "the test needs lives past a few increments, got {nc}, {nf}");
    let horizon = f64::from(m) * per;
    let short = |max: Option<f64>| {
        let mut c = long.clone();
        c.traffic =
            Traffic { horizon_passes: horizon, increments: Increments::Count(m), max_horizon_passes: max, ..c.traffic };
        c
    };
    let at_horizon = run_instance(&short(None), &inputs, &src).unwrap();
    assert_eq!((at_horizon.history.len(), at_horizon.beyond_horizon), (m as usize + 1, 0));
    assert_eq!((at_horizon.critical.first(), at_horizon.failure.first()), (None, None));

    // Extended to the long run's horizon: it ends after the first row past both lives.
    let extended = run_instance(&short(Some(long.traffic.horizon_passes)), &inputs, &src).unwrap();
    let k = first_row_knowing(&full, 0.0, &[]);
    assert_eq!(format!("{:?}", extended.history), format!("{:?}", &full.history[..=k]));
    assert_eq!((extended.critical.first(), extended.failure.first()), (full.critical.first(), full.failure.first()));
    assert!(extended.to_horizon && extended.beyond_horizon == k - m as usize);
    // Its rows to the horizon are the run to the horizon's.
    assert_eq!(format!("{:?}", extended.to_horizon_rows()), format!("{:?}", at_horizon.history));
    // A study's needs past the horizon (e.g. the reference case's failure for SE) run it further.
    let needs = Needs::past_horizon(full.history[k + 3].passes);
    let further = run_instance_until(&short(Some(long.traffic.horizon_passes)), &inputs, &src, Some(&needs)).unwrap();
    assert_eq!(format!("{:?}", further.history), format!("{:?}", &full.history[..=k + 3]));

    // An extension that ends before the critical life: the lives are not reached, the run
    // stops at the extended horizon (half an increment past the horizon here).
    let halfway = run_instance(&short(Some(horizon + 0.5 * per)), &inputs, &src).unwrap();
    assert_eq!((halfway.history.len(), halfway.beyond_horizon), (m as usize + 2, 1));
    assert_eq!(halfway.last().passes, horizon + 0.5 * per);
    assert_eq!((halfway.critical.first(), halfway.failure.first()), (None, None));

    // The long run itself, extended: its lives are known by its horizon, nothing changes.
    let mut same = long.clone();
    same.traffic.max_horizon_passes = Some(2.0 * long.traffic.horizon_passes);
    assert_eq!(format!("{:?}", run_instance(&same, &inputs, &src).unwrap()), format!("{full:?}"));
    // Nor does an extension in a run that may end early once its outputs are known.
    let early = Needs::lives_and(0.0);
    assert_eq!(
        format!("{:?}", run_instance_until(&same, &inputs, &src, Some(&early)).unwrap()),
        format!("{:?}", run_instance_until(&long, &inputs, &src, Some(&early)).unwrap())
    );
}

/// The model-validity stop ends an extension: the state is held after it, so nothing more
/// can be learnt past the horizon.
#[test]
fn the_model_validity_stop_ends_an_extended_horizon() {
    let mut c = config(LoadMode::Dynamic, 10, 3e6, true);
    // Critical and failure far beyond what the rut stop allows.
    c.criteria.critical_rut_mm = 1e3;
    c.criteria.failure_rut_mm = 2e3;
    c.criteria.critical_fatigue = 1e9;
    c.criteria.failure_fatigue = 2e9;
    let mut inputs = random_thickness(&c);
    inputs.road_m = wavy_road(&c);
    let src = Bells { dx: 0.1 };
    let base = run_instance(&c, &inputs, &src).unwrap();
    assert_eq!(c.criteria.stop_passes(&base.history), None, "the test needs a run that stops past its horizon");
    c.traffic.max_horizon_passes = Some(1e3 * c.traffic.horizon_passes);
    let out = run_instance(&c, &inputs, &src).unwrap();
    // It ran on until the first row that reached the stop, and no further.
    let at = c.criteria.stop_passes(&out.history).expect("the rut stop is reached within 1 000 horizons");
    assert_eq!(out.last().passes, at);
    assert!(out.beyond_horizon > 0 && out.validity_stop.is_some());
    assert_eq!(format!("{:?}", out.to_horizon_rows()), format!("{:?}", base.history));
}

#[test]
fn refresh_tolerance_reuses_forces_within_its_bound_and_refreshing_every_increment_gives_the_bits_of_zero() {
    // Tolerance 0 is the exact mode. A tolerance below every drift replaces every changed force
    // sample, so the kept forces are this increment's and the kept sums are of the same numbers;
    // the peaks climbed from their last offsets are the full searches' (none stops at another
    // local maximum here): the history of tolerance 0, bit for bit.
    // A tolerance of 1e-2 reuses the forces (the history differs) and the rut stays within the
    // per-pass bound of the subgrade law, (1 − τ)^−L2 − 1, relative.
    let mut c = config(LoadMode::Dynamic, 24, 3e6, true);
    c.fleet = Fleet::minor_road();
    c.fleet.vehicles.truncate(2);
    let mut inputs = random_thickness(&c);
    inputs.road_m = wavy_road(&c);
    let table = crate::study::influences::StudyInfluences::build(&c, [&c.fleet], (0.21, 0.29), 4, 6).unwrap();
    let exact = run_instance(&c, &inputs, &table).unwrap();
    assert!(exact.last().fatigue_p95 > 0.0 && exact.last().rut_mean_mm > 0.0);
    let with = |tolerance: f64| {
        let mut c = c.clone();
        c.refresh_tolerance = tolerance;
        run_instance(&c, &inputs, &table).unwrap()
    };
    let every = with(1e-300);
    assert_eq!(format!("{:?}", every.history), format!("{:?}", exact.history));
    let tau = 1e-2;
    let kept = with(tau);
    assert!(format!("{:?}", kept.history) != format!("{:?}", exact.history), "forces reused");
    let bound = (1.0 - tau).powf(-c.damage.subgrade.l2) - 1.0;
    for (p, q) in kept.history.iter().zip(&exact.history).skip(1) {
        let rel = (p.rut_subgrade_mean_mm / q.rut_subgrade_mean_mm - 1.0).abs();
        assert!(rel <= bound, "increment {}: subgrade rut off by {rel:e} > {bound:e}", p.increment);
    }
    // Bad values are refused naming the field.
    c.refresh_tolerance = f64::NAN;
    let err = run_instance(&c, &inputs, &table).unwrap_err().to_string();
    assert!(err.contains("refresh_tolerance"), "{err}");
}
