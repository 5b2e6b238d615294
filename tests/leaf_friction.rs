//! Leaf-spring friction in the pitch-plane models (issue 15): the RK4 integration of the
//! nonlinear model against the exact linear discretisation, its convergence in the step, and the
//! small-motion limit in which the friction element is a spring of stiffness F_c/β.

use wlppm::profile::{self, SpectralSynthesizer, SurfaceSpectrum};
use wlppm::rng::stream_rng;
use wlppm::vehicle::articulated::{tractor_semitrailer_steel, tractor_semitrailer_steel_friction};
use wlppm::vehicle::{AxleForces, LeafFriction, PitchPlaneSim, PitchPlaneVehicle, QuarterCar};

const DX: f64 = 0.1;
const V: f64 = 80.0 / 3.6;

fn eq3_road(iri: f64, seed: u64, len: usize) -> Vec<f64> {
    let c = (iri / 7.4e3).powi(2);
    let spec = SurfaceSpectrum::new(c).unwrap();
    let plan = SpectralSynthesizer::new(len, DX, |g| spec.psd(g)).unwrap();
    let mut rng = stream_rng(seed, "surface", &["leaf-friction-test"]);
    let mut p = profile::Profile::new(DX, plan.generate(&mut rng)).unwrap();
    let factor = iri / profile::iri(&p).unwrap();
    p.scale(factor);
    p.elevation_m
}

fn forces(v: &PitchPlaneVehicle, road: &[f64], step: Option<f64>) -> AxleForces {
    let mut sim = PitchPlaneSim::new(v, V, DX).unwrap();
    if let Some(h) = step {
        sim = sim.with_friction_step(h);
    }
    let mut out = AxleForces::default();
    sim.tyre_forces(road, &mut out).unwrap();
    out
}

/// Largest force difference over every axle and sample, relative to the largest static load.
fn max_diff(a: &AxleForces, b: &AxleForces, w: f64) -> f64 {
    a.forces_n.iter().flatten().zip(b.forces_n.iter().flatten()).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max) / w
}

fn with_friction(v: &PitchPlaneVehicle, fc: f64, beta: f64) -> PitchPlaneVehicle {
    let mut v = v.clone();
    for g in &mut v.axle_groups {
        g.friction = Some(LeafFriction { coulomb_force_n: fc, deflection_m: beta });
    }
    v
}

#[test]
fn negligible_friction_reproduces_the_exact_linear_model() {
    // Oracle: the exact (matrix-exponential) discretisation of the same linear vehicle; a
    // friction level of 1 µN leaves the model linear, so the RK4 path must agree to its
    // truncation error.
    let steel = tractor_semitrailer_steel();
    let w = steel.assemble().unwrap().static_loads_n().iter().copied().fold(0.0, f64::max);
    let road = eq3_road(2.0, 3, 4000);
    let exact = forces(&steel, &road, None);
    let rk4 = forces(&with_friction(&steel, 1e-6, 1e-3), &road, None);
    let d = max_diff(&exact, &rk4, w);
    println!("linear vs RK4 at the default step: {d:.3e} of the static load");
    assert!(d < 1e-6, "{d}");
}

#[test]
fn rk4_converges_as_the_step_is_halved() {
    let v = tractor_semitrailer_steel_friction();
    let w = v.assemble().unwrap().static_loads_n().iter().copied().fold(0.0, f64::max);
    let road = eq3_road(4.0, 5, 3000);
    // The preset's β = 1 mm sets its step to 1 ms (min(1 ms, β / 1 m/s)).
    let h0 = 1e-3;
    let reference = forces(&v, &road, Some(h0 / 32.0));
    assert_eq!(max_diff(&forces(&v, &road, None), &forces(&v, &road, Some(h0)), w), 0.0);
    let mut errors = Vec::new();
    for div in [0.5, 1.0, 2.0, 4.0, 8.0] {
        let h = h0 / div;
        let e = max_diff(&forces(&v, &road, Some(h)), &reference, w);
        println!("h = {h:.3e} s: max |F − F_ref| = {e:.3e} of the static load");
        errors.push(e);
    }
    for pair in errors.windows(2) {
        assert!(pair[1] < pair[0], "{errors:?}");
    }
    // At the default step the forces are within 0.01 % of the static load of the converged ones,
    // and halving the step cuts the error at least 2× (RK4's order is lowered by the kinks of
    // |u̇| at reversals and of contact).
    assert!(errors[1] < 1e-4, "{errors:?}");
    assert!(errors[1] / errors[2] > 2.0 && errors[2] / errors[3] > 2.0, "{errors:?}");
}

#[test]
fn small_motions_see_the_friction_as_a_spring_of_fc_over_beta() {
    // Oracle: for deflections |u| ≪ β the law gives f ≈ (F_c/β)·u, so the vehicle is the linear
    // one with suspension stiffness k + F_c/β, integrated exactly. On a road of 0.1 mm IRI the
    // locked suspension deflects ~µm (|u|/β ~ 1e-3), so the two agree to well under 1 % of the
    // dynamic force.
    let car = QuarterCar::steel();
    let (fc, beta) = (5e3, 1e-3);
    let mut locked = car;
    locked.suspension_stiffness_n_per_m += fc / beta;
    let w = car.static_load_n();
    let road = eq3_road(1e-4, 11, 3000);
    let linear = forces(&PitchPlaneVehicle::from_quarter_car(&locked), &road, None);
    let nonlinear = forces(&with_friction(&PitchPlaneVehicle::from_quarter_car(&car), fc, beta), &road, None);
    let dynamic = linear.forces_n[0].iter().map(|f| (f - w).abs()).fold(0.0, f64::max);
    let d = max_diff(&linear, &nonlinear, w) * w / dynamic;
    println!("locked-spring limit: max |ΔF| = {d:.3e} of the largest dynamic force ({dynamic:.1} N)");
    assert!(d < 1e-2, "{d}");
    // And friction matters at this amplitude: the unlocked linear car differs by far more.
    let free = forces(&PitchPlaneVehicle::from_quarter_car(&car), &road, None);
    assert!(max_diff(&free, &nonlinear, w) * w / dynamic > 0.1);
}

#[test]
fn a_deep_pothole_stays_finite_and_its_impact_peaks_converge() {
    // A 300 mm deep, 1 m long pothole with vertical walls at 40 km/h (the whole-life loop's
    // model-validity stop lets ruts reach 500 mm): deflection rates of metres per second, where
    // a fixed 0.5 ms step without the guard made the friction law unstable (non-finite state). The
    // per-interval stability guard refines the step. What follows the impacts — wheels bouncing
    // with the leaves sticking and slipping — is sensitive to the step (trajectories part), so
    // the check is on what is determined: finite forces, lift-off, and each axle's impact peak
    // (up to 25× its static load) equal to a 16× finer run's within 0.5 %.
    let v = tractor_semitrailer_steel_friction();
    let mut road = vec![0.0; 3000];
    road[2000..2010].iter_mut().for_each(|y| *y = -0.3);
    let speed = 40.0 / 3.6;
    let run = |h: Option<f64>| {
        let mut sim = PitchPlaneSim::new(&v, speed, DX).unwrap();
        if let Some(h) = h {
            sim = sim.with_friction_step(h);
        }
        let mut out = AxleForces::default();
        let stats = sim.tyre_forces(&road, &mut out).unwrap();
        (out, stats)
    };
    let (coarse, stats) = run(None);
    assert!(stats.liftoff_events > 0, "the wheels must leave the road over the pothole");
    assert!(coarse.forces_n.iter().flatten().all(|f| f.is_finite() && *f >= 0.0));
    let (fine, _) = run(Some(0.5e-3 / 16.0));
    let peak = |f: &[f64]| f.iter().copied().fold(0.0, f64::max);
    for (a, (c, f)) in coarse.forces_n.iter().zip(&fine.forces_n).enumerate() {
        let (pc, pf) = (peak(c), peak(f));
        println!("pothole axle {a}: impact peak {pc:.0} N vs {pf:.0} N (16× finer)");
        assert!((pc / pf - 1.0).abs() < 5e-3, "axle {a}: {pc} vs {pf}");
    }
}

#[test]
fn small_motions_of_a_leaf_tridem_lock_only_its_mean_deflection() {
    // Oracle: the equalising rockers make every leaf of the tridem deflect by the group's mean
    // ū, so a stuck leaf stiffens ū only: for motions ≪ β the friction set is the linear set
    // with each leaf's stiffness raised by F_c/β (integrated exactly), the tridem's relative
    // modes untouched at √(k_t/m_u). Friction on each axle's own deflection would stiffen those
    // modes too (3.2 MN/m per axle for the preset) and miss this oracle by far.
    let v = tractor_semitrailer_steel_friction();
    let mut locked = v.clone();
    let mut per_axle = v.clone();
    for (l, p) in locked.axle_groups.iter_mut().zip(&mut per_axle.axle_groups) {
        let f = l.friction.take().unwrap();
        l.suspension_stiffness_n_per_m += f.coulomb_force_n / f.deflection_m;
        // The same stiffening put on every axle's own deflection instead (independent axles).
        p.friction = None;
        p.arrangement = wlppm::vehicle::Arrangement::Independent;
        p.suspension_stiffness_n_per_m = l.suspension_stiffness_n_per_m;
    }
    let road = eq3_road(1e-4, 13, 3000);
    // Dynamic forces F − W of each vehicle about its own static loads (the independent variant
    // splits the trailer's load by its springs, not equally).
    let dynamic = |v: &PitchPlaneVehicle| {
        let w = v.assemble().unwrap().static_loads_n();
        let f = forces(v, &road, None);
        f.forces_n.iter().zip(&w).map(|(f, w)| f.iter().map(|x| x - w).collect::<Vec<f64>>()).collect::<Vec<_>>()
    };
    let diff = |a: &[Vec<f64>], b: &[Vec<f64>]| {
        a.iter().flatten().zip(b.iter().flatten()).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
    };
    let (nonlinear, linear) = (dynamic(&v), dynamic(&locked));
    let amplitude = linear.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
    let d = diff(&linear, &nonlinear) / amplitude;
    let other = diff(&dynamic(&per_axle), &nonlinear) / amplitude;
    println!(
        "locked tridem: max |ΔF| = {d:.3e} of the largest dynamic force ({amplitude:.1} N); \
         with the friction locked on each axle instead: {other:.3e}"
    );
    assert!(d < 1e-2, "{d}");
    assert!(other > 10.0 * d, "{other} vs {d}");
}
