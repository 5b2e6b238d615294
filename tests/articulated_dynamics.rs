//! Pitch-plane (articulated, multi-axle) vehicle dynamics against independent oracles (issue 15).
//!
//! Oracles:
//! - the existing quarter-car simulator: a one-body, one-axle pitch-plane vehicle without coupling
//!   must reproduce its forces to 1e-9 of the static load, with and without lift-off and tyre
//!   damping;
//! - the generalised eigenvalues of (K, M), solved here with nalgebra: the free response started
//!   on each undamped mode must oscillate at that frequency (zero-crossing count);
//! - spectral line sums: an Eq 3 profile is a finite sum of cosines with known amplitudes A_k, so
//!   the steady-state variance of axle i's force over one period is Σ_k ½A_k²|H_i(ω_k)|², with H_i
//!   solved here from (K − ω²M + iωC) including each axle's delay — with the continuous H (the
//!   frequency-domain prediction) and with the sampled first-order-hold H (exact);
//! - a slow RK4 integration of the nonlinear (lift-off) equations with 400 steps per interval.
//!
//! Run with `cargo test --release --test articulated_dynamics -- --nocapture` to see the numbers.

use nalgebra::{Complex, DMatrix, DVector};
use wlppm::axle_loading::{history_range, peaks_per_axle, response_history};
use wlppm::profile::{self, SpectralSynthesizer, SurfaceSpectrum};
use wlppm::response::solver::{FieldPoint, PlacedLoad};
use wlppm::response::InfluenceSetup;
use wlppm::rng::stream_rng;
use wlppm::vehicle::articulated::{
    tractor_semitrailer_air, tractor_semitrailer_steel, tractor_semitrailer_steel_friction,
};
use wlppm::vehicle::{
    Arrangement, AxleForces, AxleGroup, Body, LoadMode, PitchPlaneSim, PitchPlaneVehicle, QuarterCar, QuarterCarSim,
    Tyre,
};

const TAU: f64 = std::f64::consts::TAU;
const DX: f64 = 0.1;
const N: usize = 4096;
const V80: f64 = 80.0 / 3.6;

/// A rigid truck on a walking-beam (load-sharing) tandem and an independent steer axle.
fn walking_beam_truck() -> PitchPlaneVehicle {
    PitchPlaneVehicle {
        bodies: vec![Body {
            name: "truck".into(),
            mass_kg: 9000.0,
            pitch_inertia_kg_m2: 6e4,
            cg_m: 3.2,
            front_m: -1.2,
            rear_m: 7.0,
        }],
        couplings: vec![],
        axle_groups: vec![
            AxleGroup {
                name: "steer".into(),
                body: "truck".into(),
                arrangement: Arrangement::Independent,
                positions_m: vec![0.0],
                unsprung_mass_kg: 350.0,
                suspension_stiffness_n_per_m: 0.9e6,
                suspension_damping_ns_per_m: 10e3,
                tyre_stiffness_n_per_m: 1.75e6,
                tyre_damping_ns_per_m: 0.0,
                tyre: Tyre::single(),
                friction: None,
            },
            AxleGroup {
                name: "tandem".into(),
                body: "truck".into(),
                arrangement: Arrangement::LoadSharing,
                positions_m: vec![4.2, 5.5],
                unsprung_mass_kg: 550.0,
                suspension_stiffness_n_per_m: 1.6e6,
                suspension_damping_ns_per_m: 12e3,
                tyre_stiffness_n_per_m: 3.5e6,
                tyre_damping_ns_per_m: 0.0,
                tyre: Tyre::dual(),
                friction: None,
            },
        ],
    }
}

fn eq3_road(iri: f64, seed: u64, tag: &str) -> (Vec<f64>, Vec<f64>) {
    let c = (iri / 7.4e3).powi(2);
    let spec = SurfaceSpectrum::new(c).unwrap();
    let plan = SpectralSynthesizer::new(N, DX, |g| spec.psd(g)).unwrap();
    let mut rng = stream_rng(seed, "surface", &["articulated-test", tag]);
    let mut p = profile::Profile::new(DX, plan.generate(&mut rng)).unwrap();
    let factor = iri / profile::iri(&p).unwrap();
    p.scale(factor);
    (p.elevation_m, plan.amplitudes().iter().map(|a| a * factor).collect())
}

/// The vehicle with its tyre dampers removed: the oracles below whose sampled form assumes a
/// pure tyre spring (the sampled-H alias sum, the RK4 lift-off reference, the undamped free
/// response) use it; tyre damping is checked through the quarter-car equivalence and the
/// continuous frequency-domain prediction.
fn without_tyre_damping(mut v: PitchPlaneVehicle) -> PitchPlaneVehicle {
    for g in &mut v.axle_groups {
        g.tyre_damping_ns_per_m = 0.0;
    }
    v
}

/// The periodic road repeated to `len` samples.
fn periodic(one: &[f64], len: usize) -> Vec<f64> {
    (0..len).map(|i| one[i % one.len()]).collect()
}

#[test]
fn one_axle_without_coupling_reproduces_the_quarter_car() {
    let mut worst: f64 = 0.0;
    // Also with the optional tyre damper (2 kN·s/m), which the pitch-plane model carries per axle.
    let damped = QuarterCar { tyre_damping_ns_per_m: 2e3, ..QuarterCar::steel() };
    for car in [QuarterCar::steel(), QuarterCar::air(), damped] {
        let w = car.static_load_n();
        let qc = QuarterCarSim::new(&car, 22.5, DX, 1).unwrap();
        let pp = PitchPlaneSim::new(&PitchPlaneVehicle::from_quarter_car(&car), 22.5, DX).unwrap();
        // IRI 2 (no lift-off) and a rough IRI 12 road (lift-off).
        for (iri, expect_liftoff) in [(2.0, false), (12.0, true)] {
            let (road, _) = eq3_road(iri, 7, "qc");
            let mut f = Vec::new();
            let sq = qc.tyre_forces(&road, &mut f).unwrap();
            let mut out = AxleForces::default();
            let sp = pp.tyre_forces(&road, &mut out).unwrap();
            assert_eq!(out.first_index, vec![0]);
            assert_eq!(sq.liftoff_events > 0, expect_liftoff, "{sq:?}");
            assert_eq!(sq.liftoff_events, sp.liftoff_events, "{sq:?} {sp:?}");
            let d = f.iter().zip(&out.forces_n[0]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / w;
            println!("quarter-car vs pitch-plane, IRI {iri}: max |ΔF|/W = {d:e}; lift-offs {}", sq.liftoff_events);
            worst = worst.max(d);
        }
    }
    assert!(worst < 1e-9, "max |ΔF|/W = {worst:e}");
}

/// Generalised eigenpairs of (K, M) solved here: ω² ascending with M-orthonormal shapes.
fn eigen(k: &DMatrix<f64>, m: &DMatrix<f64>) -> Vec<(f64, DVector<f64>)> {
    let l = m.clone().cholesky().unwrap().l();
    let li = l.try_inverse().unwrap();
    let a = &li * k * li.transpose();
    let e = ((&a + a.transpose()) * 0.5).symmetric_eigen();
    let mut v: Vec<(f64, DVector<f64>)> =
        (0..e.eigenvalues.len()).map(|i| (e.eigenvalues[i], li.transpose() * e.eigenvectors.column(i))).collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v
}

/// Frequency (Hz) of a sampled sinusoid from its zero crossings (linear interpolation).
fn zero_crossing_hz(v: &[f64], dt: f64) -> f64 {
    let mut times = Vec::new();
    for (i, w) in v.windows(2).enumerate() {
        if (w[0] < 0.0) != (w[1] < 0.0) {
            times.push((i as f64 + w[0] / (w[0] - w[1])) * dt);
        }
    }
    assert!(times.len() > 20, "too few crossings: {}", times.len());
    (times.len() - 1) as f64 / (2.0 * (times[times.len() - 1] - times[0]))
}

#[test]
fn free_response_oscillates_at_the_eigenfrequencies() {
    for (name, mut v) in [
        ("steel", tractor_semitrailer_steel()),
        ("air", tractor_semitrailer_air()),
        ("walking-beam", walking_beam_truck()),
    ] {
        for g in &mut v.axle_groups {
            g.suspension_damping_ns_per_m = 0.0;
            g.tyre_damping_ns_per_m = 0.0;
        }
        let sim = PitchPlaneSim::new(&v, V80, DX).unwrap();
        let asm = sim.assembly();
        let n = asm.dofs();
        let modes = eigen(&asm.stiffness, &asm.mass);
        let mut report = Vec::new();
        for (w2, shape) in &modes {
            let f_eig = w2.sqrt() / TAU;
            // Start on the mode, 1 mm at its largest axle displacement (far from lift-off).
            let amax = asm.axles.iter().map(|a| shape[a.dof].abs()).fold(0.0, f64::max);
            let scale = 1e-3 / amax;
            let mut x0 = vec![0.0; 2 * n];
            for i in 0..n {
                x0[i] = shape[i] * scale;
            }
            let periods = 60.0;
            let len = (periods / f_eig / sim.dt_s()) as usize + sim.offsets().iter().max().unwrap() + 1;
            let (states, stats) = sim.states(&vec![0.0; len], Some(&x0)).unwrap();
            assert_eq!(stats.liftoff_events, 0);
            // Observe the coordinate with the largest modal kinetic share.
            let j = (0..n)
                .max_by(|&a, &b| {
                    (shape[a].powi(2) * asm.mass[(a, a)]).total_cmp(&(shape[b].powi(2) * asm.mass[(b, b)]))
                })
                .unwrap();
            let trace: Vec<f64> = states.iter().map(|s| s[j]).collect();
            let f_sim = zero_crossing_hz(&trace, sim.dt_s());
            let err = (f_sim / f_eig - 1.0).abs();
            report.push(format!("{f_eig:.3}/{f_sim:.3} Hz ({err:.1e})"));
            assert!(err < 5e-3, "{name}: mode {f_eig} Hz, simulated {f_sim} Hz");
        }
        println!("{name}: eigen/simulated {}", report.join(", "));
    }
}

/// Dynamic tyre-force response of every axle to a road Re(e^{iωt}) at the front axle, solved here.
fn h_continuous(sim: &PitchPlaneSim, omega: f64) -> Vec<Complex<f64>> {
    let asm = sim.assembly();
    let n = asm.dofs();
    let a = DMatrix::from_fn(n, n, |i, j| {
        Complex::new(asm.stiffness[(i, j)] - omega * omega * asm.mass[(i, j)], omega * asm.damping[(i, j)])
    });
    let inputs: Vec<Complex<f64>> =
        sim.offsets().iter().map(|&o| Complex::new(0.0, -omega * o as f64 * sim.dt_s()).exp()).collect();
    // The tyre's impedance k_t + iω c_t (its damper is in C already).
    let zt = |ax: &wlppm::vehicle::pitch_plane::AxleInfo| {
        Complex::new(ax.tyre_stiffness_n_per_m, omega * ax.tyre_damping_ns_per_m)
    };
    let mut rhs = DVector::from_element(n, Complex::new(0.0, 0.0));
    for (ax, y) in asm.axles.iter().zip(&inputs) {
        rhs[ax.dof] += y * zt(ax);
    }
    let q = a.lu().solve(&rhs).unwrap();
    asm.axles.iter().zip(&inputs).map(|(ax, y)| (y - q[ax.dof]) * zt(ax)).collect()
}

fn sinc2(theta: f64) -> f64 {
    if theta.abs() < 1e-12 {
        1.0
    } else {
        (theta.sin() / theta).powi(2)
    }
}

/// The sampled first-order-hold response Σ_m sinc²(ω_m Δt/2) H(ω_m) (high-frequency limit k_t·e^{−iωτ}
/// subtracted so the alias sum converges fast).
fn h_sampled(sim: &PitchPlaneSim, omega: f64) -> Vec<Complex<f64>> {
    let dt = sim.dt_s();
    let asm = sim.assembly();
    let lim: Vec<Complex<f64>> = asm
        .axles
        .iter()
        .zip(sim.offsets())
        .map(|(ax, &o)| Complex::new(0.0, -omega * o as f64 * dt).exp() * ax.tyre_stiffness_n_per_m)
        .collect();
    let mut acc = lim.clone();
    for m in -300i64..=300 {
        let wm = omega + TAU * m as f64 / dt;
        let s = sinc2(0.5 * wm * dt);
        for ((a, h), l) in acc.iter_mut().zip(h_continuous(sim, wm)).zip(&lim) {
            *a += (h - l) * s;
        }
    }
    acc
}

#[test]
fn rms_dynamic_force_on_a_random_road_matches_the_frequency_domain() {
    let mut lines = Vec::new();
    // The presets (tyre dampers on) against the continuous frequency-domain prediction, and the
    // air set without tyre dampers also against the exact sampled response (the steel set
    // without them has undamped tridem relative modes, which this periodic road's lines excite
    // until a wheel lifts).
    for (name, v, exact_oracle) in [
        ("steel", tractor_semitrailer_steel(), false),
        ("air", tractor_semitrailer_air(), false),
        ("air, c_t = 0", without_tyre_damping(tractor_semitrailer_air()), true),
    ] {
        let sim = PitchPlaneSim::new(&v, V80, DX).unwrap();
        let na = sim.offsets().len();
        let n_max = *sim.offsets().iter().max().unwrap();
        let mut out = AxleForces::default();
        // IRI 1 and 2 (the steel tridem's tyres leave this periodic road scaled to IRI 3: a linear
        // oracle needs contact throughout).
        for iri in [1.0, 2.0] {
            let (one, amps) = eq3_road(iri, 3, "rms");
            let road = periodic(&one, 2 * N + n_max + 1);
            let st = sim.tyre_forces(&road, &mut out).unwrap();
            assert_eq!(st.liftoff_events, 0, "{name} IRI {iri}");
            assert_eq!(st.switch_searches, 0, "{name} IRI {iri}");
            let hc: Vec<Vec<Complex<f64>>> =
                (0..amps.len()).map(|k| h_continuous(&sim, TAU * k as f64 / (N as f64 * DX) * V80)).collect();
            let hs: Vec<Vec<Complex<f64>>> = (0..amps.len())
                .map(|k| {
                    if k == 0 || !exact_oracle {
                        vec![Complex::new(0.0, 0.0); na]
                    } else {
                        h_sampled(&sim, TAU * k as f64 / (N as f64 * DX) * V80)
                    }
                })
                .collect();
            let mut dlc = Vec::new();
            for i in 0..na {
                let w = sim.static_loads_n()[i];
                let f = &out.forces_n[i][N..2 * N];
                let mean = f.iter().sum::<f64>() / N as f64;
                let rms = (f.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / N as f64).sqrt();
                let var_c: f64 = amps.iter().zip(&hc).skip(1).map(|(a, h)| 0.5 * a * a * h[i].norm_sqr()).sum();
                let var_s: f64 = amps.iter().zip(&hs).map(|(a, h)| 0.5 * a * a * h[i].norm_sqr()).sum();
                let (ec, es) = (rms / var_c.sqrt() - 1.0, rms / var_s.sqrt() - 1.0);
                assert!(!exact_oracle || es.abs() < 1e-6, "{name} IRI {iri} axle {i}: sampled-H oracle off by {es:e}");
                assert!(ec.abs() < 0.02, "{name} IRI {iri} axle {i}: frequency-domain prediction off by {ec:.4}");
                let sampled = if exact_oracle { format!(", sampled {es:+.0e}") } else { String::new() };
                dlc.push(format!("{:.3} (|H|²·PSD {ec:+.2e}{sampled})", rms / w));
            }
            lines.push(format!("{name} IRI {iri} at 80 km/h: DLC per axle {}", dlc.join(", ")));
        }
    }
    for l in lines {
        println!("{l}");
    }
}

/// RK4 reference of the nonlinear (lift-off) equations, `sub` steps per interval; forces per axle.
fn rk4_forces(sim: &PitchPlaneSim, road: &[f64], sub: usize) -> Vec<Vec<f64>> {
    let asm = sim.assembly();
    let n = asm.dofs();
    let minv = asm.mass.clone().try_inverse().unwrap();
    let w: Vec<f64> = asm.axles.iter().map(|a| a.static_load_n).collect();
    let offs = sim.offsets().to_vec();
    let n_max = *offs.iter().max().unwrap();
    let kt: Vec<f64> = asm.axles.iter().map(|a| a.tyre_stiffness_n_per_m).collect();
    // K without tyres: the tyres enter through their (clipped) forces.
    let mut k0 = asm.stiffness.clone();
    for (ax, k) in asm.axles.iter().zip(&kt) {
        k0[(ax.dof, ax.dof)] -= k;
    }
    let rhs = |x: &DVector<f64>, y: &[f64]| {
        let q = x.rows(0, n);
        let v = x.rows(n, n);
        let mut f = -(&k0 * q) - &asm.damping * v;
        for (i, ax) in asm.axles.iter().enumerate() {
            // Tyre force change relative to static: max(0, W + k_t(y − z)) − W.
            f[ax.dof] += (w[i] + kt[i] * (y[i] - q[ax.dof])).max(0.0) - w[i];
        }
        let a = &minv * f;
        let mut d = DVector::zeros(2 * n);
        d.rows_mut(0, n).copy_from(&v);
        d.rows_mut(n, n).copy_from(&a);
        d
    };
    let steps = road.len() - n_max;
    let dt = sim.dt_s();
    let h = dt / sub as f64;
    let mut x = DVector::zeros(2 * n);
    let y0 = road[0];
    let mut out = vec![Vec::with_capacity(steps); offs.len()];
    let force = |x: &DVector<f64>, y: &[f64], i: usize, ax_dof: usize| (w[i] + kt[i] * (y[i] - x[ax_dof])).max(0.0);
    let yat = |m: usize, frac: f64| -> Vec<f64> {
        offs.iter()
            .map(|&o| {
                let j = n_max + m - o;
                let a = road[j] - y0;
                let b = road.get(j + 1).map_or(a, |v| v - y0);
                a + (b - a) * frac
            })
            .collect()
    };
    for m in 0..steps {
        let y = yat(m, 0.0);
        for (i, ax) in asm.axles.iter().enumerate() {
            out[i].push(force(&x, &y, i, ax.dof));
        }
        if m + 1 == steps {
            break;
        }
        for k in 0..sub {
            let f0 = k as f64 / sub as f64;
            let fm = (k as f64 + 0.5) / sub as f64;
            let f1 = (k as f64 + 1.0) / sub as f64;
            let (ya, yb, yc) = (yat(m, f0), yat(m, fm), yat(m, f1));
            let k1 = rhs(&x, &ya);
            let k2 = rhs(&(&x + &k1 * (h / 2.0)), &yb);
            let k3 = rhs(&(&x + &k2 * (h / 2.0)), &yb);
            let k4 = rhs(&(&x + &k3 * h), &yc);
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
    }
    out
}

#[test]
fn lift_off_per_axle_matches_rk4() {
    // A 50 mm ramped step up and back down: every axle leaves the road in turn.
    let v = without_tyre_damping(tractor_semitrailer_steel());
    let speed = 25.0;
    let sim = PitchPlaneSim::new(&v, speed, DX).unwrap();
    let n_max = *sim.offsets().iter().max().unwrap();
    let len = n_max + 500;
    let road: Vec<f64> = (0..len)
        .map(|j| {
            let x = (j as f64 - n_max as f64) * DX;
            if (5.0..5.3).contains(&x) {
                0.05 * (x - 5.0) / 0.3
            } else if (5.3..20.0).contains(&x) {
                0.05
            } else if (20.0..20.2).contains(&x) {
                0.05 * (1.0 - (x - 20.0) / 0.2)
            } else {
                0.0
            }
        })
        .collect();
    let mut out = AxleForces::default();
    let st = sim.tyre_forces(&road, &mut out).unwrap();
    assert!(st.liftoff_events >= 5, "{st:?}");
    let r = rk4_forces(&sim, &road, 400);
    let mut worst: f64 = 0.0;
    for ((exact, rk4), w) in out.forces_n.iter().zip(&r).zip(sim.static_loads_n()) {
        let d = exact.iter().zip(rk4).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / w;
        worst = worst.max(d);
        assert!(exact.iter().all(|f| *f >= 0.0 && f.is_finite()));
    }
    println!("lift-off bump: {st:?}; max |exact − RK4|/W over axles = {worst:e}");
    assert!(worst < 1e-4, "max |exact − RK4|/W = {worst:e}");
}

#[test]
fn a_point_under_a_tandem_at_rest_sees_the_superposed_strain_of_both_axles() {
    // Oracle: the layered-elastic solver with every tyre circle of the vehicle placed where its
    // axle stands (linear elasticity superposes), against the superposed history built from the
    // one-wheel influence function.
    let v = walking_beam_truck();
    let sim = PitchPlaneSim::new(&v, V80, DX).unwrap();
    let mut out = AxleForces::default();
    sim.forces(LoadMode::Static, &vec![0.0; 400], &mut out).unwrap();
    let setup = InfluenceSetup::paper(50.0, Tyre::dual());
    let (h, e) = (0.15, 3000.0);
    let inf = setup.compute(h, e).unwrap();
    let half = &inf.asphalt_strain;
    // The point under the front tandem axle (axle 1) at step m0.
    let m0 = 150;
    let j = out.first_index[1] + m0;
    let mut hist = Vec::new();
    let range = history_range(&out, half.len(), j);
    response_history(&out, half, j, &mut hist);
    let superposed = hist[m0 - range.start];
    let w = sim.static_loads_n();
    let loads: Vec<PlacedLoad> = (0..w.len())
        .flat_map(|i| {
            let x = (out.first_index[i] + m0) as f64 * DX - j as f64 * DX;
            setup.unit_loads().into_iter().map(move |l| PlacedLoad { x_m: x, pressure_mpa: l.pressure_mpa * w[i], ..l })
        })
        .collect();
    let s = setup.elastic_structure(h, e).unwrap();
    let pt = FieldPoint { x_m: 0.0, y_m: 0.0, z_m: h, layer: 0 };
    let direct = s.solve_loads(&loads, &[pt], &setup.quadrature).unwrap().responses[0].eps_xx;
    // The two tandem axles alone, from the influence function: W1·I(0) + W2·I(13).
    let spacing = sim.offsets()[2] - sim.offsets()[1];
    let two = w[1] * half[0] + w[2] * half.get(spacing).copied().unwrap_or(0.0);
    let single = w[1] * half[0];
    println!(
        "tandem at rest: superposed {superposed:e}, layered-elastic direct {direct:e}, two-axle sum {two:e}, front axle alone {single:e}"
    );
    assert!((superposed - direct).abs() < 2e-3 * direct.abs(), "{superposed:e} vs {direct:e}");
    assert!((superposed - two).abs() < 1e-3 * two.abs(), "{superposed:e} vs {two:e}");
    assert!((superposed - single).abs() > 1e-3 * single.abs(), "the second axle must show");
    // Peaks per axle: one per axle, the tandem's from the superposed history.
    let p = peaks_per_axle(&out, half, j, &mut hist);
    assert_eq!(p.len(), 3);
    assert!(p[1] >= superposed - 1e-18);
}

#[test]
fn a_run_resumed_from_a_saved_state_continues_the_trajectory() {
    // Oracle: the uninterrupted run. The whole-life loop simulates the lead-in once and resumes
    // every later increment from the state saved when the rearmost axle is at sample m; it also
    // relies on a constant offset of the road before m moving the vehicle rigidly.
    let (road, _) = eq3_road(6.0, 11, "resume");
    // Also the friction set (RK4, friction forces in the state).
    for v in [tractor_semitrailer_steel(), tractor_semitrailer_air(), tractor_semitrailer_steel_friction()] {
        let sim = PitchPlaneSim::new(&v, V80, DX).unwrap();
        let m = 1500;
        let mut full = AxleForces::default();
        let (_, state) = sim.tyre_forces_resumable(None, &road, Some(m), &mut full).unwrap();
        let state = state.expect("state saved at step m");
        let mut part = AxleForces::default();
        sim.tyre_forces_resumable(Some(&state), &road[m..], None, &mut part).unwrap();
        let w = sim.static_loads_n().iter().copied().fold(0.0, f64::max);
        // The rearmost axle's first sample of the resumed run is left out where the tyres are
        // damped: its ẏ is the centred difference of the road there, which the resumed run
        // (starting at that sample) can only take one-sided. The whole-life loop never uses it
        // (it lies more than the influence functions' reach before the section).
        let skip = |a: usize| usize::from(part.first_index[a] == 0);
        for (a, (f, p)) in full.forces_n.iter().zip(&part.forces_n).enumerate() {
            assert_eq!(p.len(), f.len() - m);
            let err = f[m + skip(a)..].iter().zip(&p[skip(a)..]).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
            assert!(err < 1e-9 * w, "axle {a}: resumed run differs by {err} N");
        }
        // The road lowered by 30 mm up to sample m + front offset (everything under the vehicle
        // when the state was saved): the state saved on the original road, resumed over the
        // lowered road from m on, gives the uninterrupted run on the lowered road.
        let front = sim.offsets().iter().copied().max().unwrap();
        let mut lowered = road.clone();
        lowered[..=m + front].iter_mut().for_each(|y| *y -= 0.03);
        sim.tyre_forces_resumable(None, &lowered, None, &mut full).unwrap();
        let mut again = AxleForces::default();
        sim.tyre_forces_resumable(Some(&state), &lowered[m..], None, &mut again).unwrap();
        for (a, (f, p)) in full.forces_n.iter().zip(&again.forces_n).enumerate() {
            let err = f[m + skip(a)..].iter().zip(&p[skip(a)..]).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
            assert!(err < 1e-9 * w, "axle {a}: offset lead-in differs by {err} N");
        }
    }
}
