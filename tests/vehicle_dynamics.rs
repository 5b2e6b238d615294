//! Quarter-car dynamics against independent oracles (issue 3, part 3).
//!
//! Oracles:
//! - the complex frequency response H(ω) of the linear 2-DOF model, solved here from the mass,
//!   damping and stiffness matrices (Cramer's rule; independent of the library's closed form);
//! - the *sampled first-order-hold* response: a sampled sinusoid joined by straight lines is
//!   Σ_m sinc²(ω_m Δt/2) e^{iω_m t}, ω_m = ω + 2πm/Δt, so the output at the sample times is
//!   e^{iωt_n} Σ_m H(ω_m) sinc²(ω_m Δt/2). The exact discretisation must reproduce it to round-off;
//! - spectral line sums: an Eq 3 profile from `profile::SpectralSynthesizer` is a finite sum of
//!   cosines with known amplitudes A_k on the bins of one period, so over one full period the
//!   steady-state force variance is Σ_k ½A_k²|h(ω_k)|² and the cross-covariance of two vehicles
//!   Σ_k ½A_k² Re(h_i h_j*) — exactly (discrete orthogonality);
//! - a slow RK4 integration of the nonlinear (lift-off) equations with 1000 steps per interval;
//! - a time-domain measurement of the body-bounce period after a step.
//!
//! Run with `cargo test --test vehicle_dynamics -- --nocapture` to see the reported numbers.

use nalgebra::Complex;
use wlppm::profile::{self, SpectralSynthesizer, SurfaceSpectrum};
use wlppm::rng::stream_rng;
use wlppm::vehicle::{Fleet, QuarterCar, QuarterCarSim};

const TAU: f64 = std::f64::consts::TAU;
const DX: f64 = 0.1;
/// Surface points per period: 4096 × 0.1 m = 409.6 m (the profile module's default).
const N: usize = 4096;

/// H(ω) per metre of road for (dynamic tyre force N/m, body acceleration (m/s²)/m), from
/// (K − ω²M + iωC) Z = [0, k_t]ᵀ by Cramer's rule.
fn h_oracle(car: &QuarterCar, w: f64) -> (Complex<f64>, Complex<f64>) {
    let (ms, mu) = (car.sprung_mass_kg, car.unsprung_mass_kg);
    let (ks, cs, kt) = (car.suspension_stiffness_n_per_m, car.suspension_damping_ns_per_m, car.tyre_stiffness_n_per_m);
    let m = [[ms, 0.0], [0.0, mu]];
    let c = [[cs, -cs], [-cs, cs]];
    let k = [[ks, -ks], [-ks, ks + kt]];
    let d = |i: usize, j: usize| Complex::new(k[i][j] - w * w * m[i][j], w * c[i][j]);
    let rhs = [Complex::new(0.0, 0.0), Complex::new(kt, 0.0)];
    let det = d(0, 0) * d(1, 1) - d(0, 1) * d(1, 0);
    let zs = (rhs[0] * d(1, 1) - d(0, 1) * rhs[1]) / det;
    let zu = (d(0, 0) * rhs[1] - rhs[0] * d(1, 0)) / det;
    ((Complex::new(1.0, 0.0) - zu) * kt, zs * (-w * w))
}

fn sinc2(theta: f64) -> f64 {
    if theta.abs() < 1e-12 {
        1.0
    } else {
        (theta.sin() / theta).powi(2)
    }
}

/// Response at the sample times to a first-order-hold road of samples e^{iωt_n}, spacing `dt`:
/// (tyre force, body acceleration). Uses Σ_m sinc²(θ + πm) = 1 to subtract the tyre force's
/// high-frequency limit k_t so the alias sum converges like 1/m⁴.
fn h_sampled(car: &QuarterCar, w: f64, dt: f64) -> (Complex<f64>, Complex<f64>) {
    let kt = car.tyre_stiffness_n_per_m;
    let mut f = Complex::new(kt, 0.0);
    let mut a = Complex::new(0.0, 0.0);
    for m in -400i64..=400 {
        let wm = w + TAU * m as f64 / dt;
        let (hf, ha) = h_oracle(car, wm);
        let s = sinc2(0.5 * wm * dt);
        f += (hf - kt) * s;
        a += ha * s;
    }
    (f, a)
}

/// Least-squares fit of samples v_n ≈ a cos(ωt_n) + b sin(ωt_n) + c; returns C = a − ib so that
/// v ≈ Re(C e^{iωt}).
fn fit_phasor(t: &[f64], v: &[f64], w: f64) -> Complex<f64> {
    let mut ata = [[0.0f64; 3]; 3];
    let mut atb = [0.0f64; 3];
    for (&ti, &vi) in t.iter().zip(v) {
        let r = [(w * ti).cos(), (w * ti).sin(), 1.0];
        for i in 0..3 {
            atb[i] += r[i] * vi;
            for j in 0..3 {
                ata[i][j] += r[i] * r[j];
            }
        }
    }
    let m = nalgebra::Matrix3::from_fn(|i, j| ata[i][j]);
    let sol = m.lu().solve(&nalgebra::Vector3::new(atb[0], atb[1], atb[2])).expect("regular LS system");
    Complex::new(sol[0], -sol[1])
}

/// Steady-state (tyre-force, body-acceleration) phasors per metre of road for a sinusoidal road
/// of frequency `f_hz` at speed `v`, spacing `dx`.
fn simulated_phasors(car: &QuarterCar, f_hz: f64, v: f64, dx: f64) -> (Complex<f64>, Complex<f64>) {
    let amp = 1e-3;
    let w = TAU * f_hz;
    let duration = 40.0; // s: the slowest transient (steel body bounce, ζω ≈ 0.76 1/s) decays by e^-23 before the fit
    let n = (duration * v / dx).round() as usize;
    let road: Vec<f64> = (0..n).map(|i| amp * (w * i as f64 * dx / v).sin()).collect();
    let sim = QuarterCarSim::new(car, v, dx, 1).unwrap();
    let tr = sim.trace(&road).unwrap();
    assert_eq!(tr.stats.liftoff_events, 0);
    let start = n - (10.0 * v / dx) as usize;
    let t = &tr.time_s[start..];
    let load = car.static_load_n();
    let force: Vec<f64> = tr.tyre_force_n[start..].iter().map(|f| f - load).collect();
    let acc: Vec<f64> = tr.states[start..].iter().map(|s| car.body_acceleration(s)).collect();
    // Road = Re(−i·amp·e^{iωt}).
    let y = Complex::new(0.0, -amp);
    (fit_phasor(t, &force, w) / y, fit_phasor(t, &acc, w) / y)
}

#[test]
fn sine_road_steady_state_matches_frequency_response() {
    let v = 22.5;
    for car in [QuarterCar::steel(), QuarterCar::air()] {
        for f_hz in [0.5, 2.5, 10.0] {
            let w = TAU * f_hz;
            let (hf, ha) = h_oracle(&car, w);
            // The library's closed form agrees with the matrix solve.
            let lib = car.frequency_response(w);
            assert!((lib.tyre_force - hf).norm() < 1e-9 * hf.norm());
            assert!((lib.body_acceleration - ha).norm() < 1e-9 * ha.norm());

            // Production spacing: exact against the sampled-FOH oracle, reported against H(ω).
            let (sf, sa) = simulated_phasors(&car, f_hz, v, DX);
            let (of, oa) = h_sampled(&car, w, DX / v);
            let ef = (sf - of).norm() / of.norm();
            let ea = (sa - oa).norm() / oa.norm();
            let raw_f = sf.norm() / hf.norm() - 1.0;
            let raw_a = sa.norm() / ha.norm() - 1.0;
            // What the road's linear interpolation alone does to the amplitude (oracle vs H).
            let foh_f = of.norm() / hf.norm() - 1.0;
            let foh_a = oa.norm() / ha.norm() - 1.0;
            // Finer spacing: the road interpolation error shrinks like dx², H(ω) is the oracle.
            let (mf, ma) = simulated_phasors(&car, f_hz, v, 0.05);
            let mid_f = mf.norm() / hf.norm() - 1.0;
            let mid_a = ma.norm() / ha.norm() - 1.0;
            let (ff, fa) = simulated_phasors(&car, f_hz, v, 0.02);
            let fine_f = ff.norm() / hf.norm() - 1.0;
            let fine_a = fa.norm() / ha.norm() - 1.0;
            println!(
                "{:>5} {f_hz:>4} Hz |H_F| = {:.4e} N/m, |H_a| = {:.4e} 1/s²: error vs sampled-FOH oracle {ef:.1e} / {ea:.1e}; \
                 amplitude vs H(ω) (force / body acc.): dx 0.1 m {:+.3} % / {:+.3} % (FOH road predicts {:+.3} % / {:+.3} %), \
                 dx 0.05 m {:+.3} % / {:+.3} %, dx 0.02 m {:+.4} % / {:+.4} %",
                if car == QuarterCar::steel() { "steel" } else { "air" },
                hf.norm(),
                ha.norm(),
                100.0 * raw_f,
                100.0 * raw_a,
                100.0 * foh_f,
                100.0 * foh_a,
                100.0 * mid_f,
                100.0 * mid_a,
                100.0 * fine_f,
                100.0 * fine_a
            );
            assert!(ef < 1e-9 && ea < 1e-9, "discretisation not exact: {ef:e} {ea:e}");
            // At dx = 0.1 m the gap to H(ω) is the road's piecewise-linear interpolation
            // (reported above, −0.65 % for the body acceleration at 10 Hz), not the integration.
            assert!(mid_f.abs() < 5e-3 && mid_a.abs() < 5e-3, "dx = 0.05 m: {mid_f:e} {mid_a:e}");
            assert!(fine_f.abs() < 5e-4 && fine_a.abs() < 5e-4, "dx = 0.02 m: {fine_f:e} {fine_a:e}");
        }
    }
}

#[test]
fn body_bounce_from_eigenvalues_matches_time_domain_period() {
    for (car, name) in [(QuarterCar::steel(), "steel"), (QuarterCar::air(), "air")] {
        let modes = car.natural_modes().unwrap();
        let fb = modes.body_bounce.damped_hz;
        // 10 mm step (over one sample) at 20 m/s; measure the body's zero crossings about the new level.
        let v = 20.0;
        let road: Vec<f64> = (0..2000).map(|i| if i < 100 { 0.0 } else { 0.01 }).collect();
        let tr = QuarterCarSim::new(&car, v, DX, 1).unwrap().trace(&road).unwrap();
        let z: Vec<f64> = tr.states.iter().map(|s| s[0] - 0.01).collect();
        let mut ups = Vec::new();
        for i in 101..z.len() {
            if z[i - 1] < 0.0 && z[i] >= 0.0 {
                ups.push(tr.time_s[i - 1] + (tr.time_s[i] - tr.time_s[i - 1]) * (-z[i - 1]) / (z[i] - z[i - 1]));
            }
        }
        assert!(ups.len() >= 4, "{name}: {ups:?}");
        let period = (ups[3] - ups[1]) / 2.0;
        println!(
            "{name}: body bounce damped {fb:.4} Hz (natural {:.4}, undamped {:.4}, ζ = {:.3}); wheel hop damped {:.3} Hz \
             (ζ = {:.3}); step-response period ⇒ {:.4} Hz",
            modes.body_bounce.natural_hz,
            modes.body_bounce.undamped_hz,
            modes.body_bounce.damping_ratio,
            modes.wheel_hop.damped_hz,
            modes.wheel_hop.damping_ratio,
            1.0 / period
        );
        assert!((1.0 / period - fb).abs() < 0.01 * fb, "{name}");
    }
    let steel = QuarterCar::steel().natural_modes().unwrap().body_bounce;
    assert!((steel.damped_hz - 2.5).abs() < 0.1 && (steel.undamped_hz - 2.5).abs() < 0.1, "{steel:?}");
}

/// An Eq 3 profile of one period (N points) scaled to `iri` over the whole period, and its line
/// amplitudes A_k (after scaling) on bins γ_k = k/(N dx).
fn eq3_road(iri: f64, seed: u64, tag: &str) -> (Vec<f64>, Vec<f64>) {
    let c = (iri / 7.4e3).powi(2);
    let spec = SurfaceSpectrum::new(c).unwrap();
    let plan = SpectralSynthesizer::new(N, DX, |g| spec.psd(g)).unwrap();
    let mut rng = stream_rng(seed, "surface", &["vehicle-test", tag]);
    let mut p = profile::Profile::new(DX, plan.generate(&mut rng)).unwrap();
    let realized = profile::iri(&p).unwrap();
    let factor = iri / realized;
    p.scale(factor);
    assert!((profile::iri(&p).unwrap() - iri).abs() < 1e-9 * iri);
    (p.elevation_m, plan.amplitudes().iter().map(|a| a * factor).collect())
}

/// Two periods back to back (the second sees a fully settled vehicle) plus the closing point.
fn two_periods(one: &[f64]) -> Vec<f64> {
    let mut r = Vec::with_capacity(2 * one.len() + 1);
    r.extend_from_slice(one);
    r.extend_from_slice(one);
    r.push(one[0]);
    r
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (m, (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt())
}

/// Sampled tyre-force response of each line k of the road for a car at speed v.
fn line_responses(car: &QuarterCar, v: f64, nk: usize) -> Vec<Complex<f64>> {
    (0..nk)
        .map(|k| {
            if k == 0 {
                Complex::new(0.0, 0.0)
            } else {
                h_sampled(car, TAU * k as f64 / (N as f64 * DX) * v, DX / v).0
            }
        })
        .collect()
}

#[test]
fn dynamic_load_coefficient_on_iri2_road() {
    let v = 22.5;
    let mut report = Vec::new();
    for (car, name) in [(QuarterCar::steel(), "steel"), (QuarterCar::air(), "air")] {
        let sim = QuarterCarSim::new(&car, v, DX, 1).unwrap();
        let w = car.static_load_n();
        let mut dlcs = Vec::new();
        let mut oracle = Vec::new();
        let mut window = Vec::new();
        let mut f = Vec::new();
        for seed in 1..=5u64 {
            let (road, amps) = eq3_road(2.0, seed, "iri2");
            let st = sim.tyre_forces(&two_periods(&road), &mut f).unwrap();
            assert_eq!(st.liftoff_events, 0, "{name} seed {seed}");
            // Work counter: far from lift-off the hot path never enters the switch search.
            assert_eq!(st.switch_searches, 0, "{name} seed {seed}: {st:?}");
            let (_, sd) = mean_std(&f[N..2 * N]);
            let h = line_responses(&car, v, amps.len());
            let var: f64 = amps.iter().zip(&h).map(|(a, h)| 0.5 * a * a * h.norm_sqr()).sum();
            let (d, o) = (sd / w, var.sqrt() / w);
            assert!((d - o).abs() < 1e-6 * o, "{name} seed {seed}: simulated DLC {d} vs line-sum {o}");
            // A 100 m section (the paper's section length) after the settled lead-in.
            let (_, sd100) = mean_std(&f[N..N + 1001]);
            dlcs.push(d);
            oracle.push(o);
            window.push(sd100 / w);
        }
        let (m, s) = mean_std(&dlcs);
        let (m100, s100) = mean_std(&window);
        println!(
            "{name}: DLC on IRI 2 at {v} m/s over 409.6 m = {dlcs:.4?} (mean {m:.4} ± {s:.4}); line-sum oracle {oracle:.4?}; \
             over 100 m sections {m100:.4} ± {s100:.4}"
        );
        report.push(m);
    }
    let (steel, air) = (report[0], report[1]);
    println!("DLC air/steel = {:.3}", air / steel);
    // Expectations from the literature (Cebon 1999: DLC 0.1–0.3 for steel, air about half);
    // loose bounds, the line-sum oracle above is the real test.
    assert!(steel > 0.05 && steel < 0.3, "steel DLC {steel}");
    assert!(air < steel, "air {air} vs steel {steel}");
}

/// RK4 on the nonlinear equations with F = max(0, W + k_t (y − z_u)), road linear between
/// samples, `n` steps per interval.
fn rk4_forces(car: &QuarterCar, v: f64, road: &[f64], n: usize) -> Vec<f64> {
    let (ms, mu) = (car.sprung_mass_kg, car.unsprung_mass_kg);
    let (ks, cs, kt) = (car.suspension_stiffness_n_per_m, car.suspension_damping_ns_per_m, car.tyre_stiffness_n_per_m);
    let w = car.static_load_n();
    let rhs = |x: &[f64; 4], y: f64| {
        let fs = ks * (x[0] - x[2]) + cs * (x[1] - x[3]);
        let ft = (w + kt * (y - x[2])).max(0.0);
        [x[1], -fs / ms, x[3], (fs + ft - w) / mu]
    };
    let dt = DX / v;
    let h = dt / n as f64;
    let mut x = [road[0], 0.0, road[0], 0.0];
    let mut out = vec![w];
    let add = |a: &[f64; 4], b: &[f64; 4], c: f64| [a[0] + c * b[0], a[1] + c * b[1], a[2] + c * b[2], a[3] + c * b[3]];
    for p in road.windows(2) {
        let s = (p[1] - p[0]) / dt;
        for k in 0..n {
            let t0 = k as f64 * h;
            let y = |t: f64| p[0] + s * t;
            let k1 = rhs(&x, y(t0));
            let k2 = rhs(&add(&x, &k1, h / 2.0), y(t0 + h / 2.0));
            let k3 = rhs(&add(&x, &k2, h / 2.0), y(t0 + h / 2.0));
            let k4 = rhs(&add(&x, &k3, h), y(t0 + h));
            for i in 0..4 {
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        out.push((w + kt * (p[1] - x[2])).max(0.0));
    }
    out
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[test]
fn iri10_road_lifts_the_wheel_and_stays_accurate() {
    let v = 26.8;
    let car = QuarterCar::steel();
    let w = car.static_load_n();
    let (one, _) = eq3_road(10.0, 7, "iri10");
    // 100 m lead-in then the 400 m run (4001 points).
    let road: Vec<f64> = one.iter().chain(one.iter()).copied().take(1000 + 4001).collect();
    let mut runs = Vec::new();
    for sub in [1usize, 4, 16] {
        let sim = QuarterCarSim::new(&car, v, DX, sub).unwrap();
        let mut f = Vec::new();
        let st = sim.tyre_forces(&road, &mut f).unwrap();
        assert!(f.iter().all(|x| x.is_finite() && *x >= 0.0), "{sub}×: negative or non-finite force");
        let tr = sim.trace(&road).unwrap();
        assert_eq!(tr.tyre_force_n, f, "trace and hot path disagree");
        for (a, &fx) in tr.airborne.iter().zip(&f) {
            if *a {
                assert_eq!(fx, 0.0);
            }
        }
        println!(
            "IRI 10, {v} m/s, {sub:>2}× sub-steps: {} lift-offs, {} airborne samples, airborne {:.4} s, {} switch searches, \
             max F = {:.0} N ({:.2} W), DLC {:.3}",
            st.liftoff_events,
            st.airborne_samples,
            st.airborne_time_s,
            st.switch_searches,
            f.iter().copied().fold(0.0, f64::max),
            f.iter().copied().fold(0.0, f64::max) / w,
            mean_std(&f[1000..]).1 / w
        );
        assert!(st.liftoff_events > 0 && st.airborne_samples > 0);
        runs.push((st, f));
    }
    let d1 = max_abs_diff(&runs[0].1, &runs[2].1);
    let d4 = max_abs_diff(&runs[1].1, &runs[2].1);
    let rk = rk4_forces(&car, v, &road, 1000);
    let drk = max_abs_diff(&runs[0].1, &rk);
    let drk16 = max_abs_diff(&runs[2].1, &rk);
    println!("max |F(1×) − F(16×)| = {d1:.3e} N, max |F(4×) − F(16×)| = {d4:.3e} N; max |F(1×) − RK4(1000×)| = {drk:.3e} N, 16×: {drk16:.3e} N");
    assert_eq!(runs[0].0.liftoff_events, runs[2].0.liftoff_events);
    assert!(d1 < 1e-3 * w && d4 < 1e-3 * w);
    assert!(drk < 1e-3 * w, "exact-switching run vs RK4 reference: {drk} N");
}

fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let (ma, sa) = mean_std(a);
    let (mb, sb) = mean_std(b);
    a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum::<f64>() / (a.len() as f64 * sa * sb)
}

#[test]
fn minor_road_fleet_spatial_repeatability() {
    let fleet = Fleet::minor_road();
    let sims = fleet.simulators(DX, 1).unwrap();
    let nv = sims.len();
    // Line-sum oracle (seed independent over a full period: only the amplitudes matter).
    let (road0, amps) = eq3_road(3.0, 1, "iri3");
    let h: Vec<Vec<Complex<f64>>> =
        fleet.vehicles.iter().map(|v| line_responses(&v.suspension, v.speed_m_per_s, amps.len())).collect();
    let cov = |i: usize, j: usize| -> f64 {
        amps.iter().enumerate().map(|(k, a)| 0.5 * a * a * (h[i][k] * h[j][k].conj()).re).sum()
    };
    let rho_oracle: Vec<Vec<f64>> =
        (0..nv).map(|i| (0..nv).map(|j| cov(i, j) / (cov(i, i) * cov(j, j)).sqrt()).collect()).collect();
    let mut rho_100 = vec![vec![Vec::new(); nv]; nv];
    for seed in 1..=8u64 {
        let road = if seed == 1 { road0.clone() } else { eq3_road(3.0, seed, "iri3").0 };
        let long = two_periods(&road);
        let forces: Vec<Vec<f64>> = sims
            .iter()
            .map(|s| {
                let mut f = Vec::new();
                let st = s.tyre_forces(&long, &mut f).unwrap();
                assert_eq!(st.liftoff_events, 0);
                f
            })
            .collect();
        for i in 0..nv {
            for j in 0..nv {
                let full = correlation(&forces[i][N..2 * N], &forces[j][N..2 * N]);
                assert!(
                    (full - rho_oracle[i][j]).abs() < 1e-6,
                    "seed {seed} ({i},{j}): {full} vs {}",
                    rho_oracle[i][j]
                );
                rho_100[i][j].push(correlation(&forces[i][N..N + 1001], &forces[j][N..N + 1001]));
            }
        }
    }
    println!("minor-road fleet on IRI 3: correlation of dynamic tyre forces along the road (full 409.6 m period = ensemble value):");
    for (i, row) in rho_oracle.iter().enumerate() {
        let v = &fleet.vehicles[i];
        let lam = v.suspension.body_bounce_wavelength_m(v.speed_m_per_s).unwrap();
        println!(
            "  {} (k_s {:.3} MN/m, {:.1} m/s, λ_bounce {:.2} m, DLC {:.3}): {}",
            v.name,
            v.suspension.suspension_stiffness_n_per_m / 1e6,
            v.speed_m_per_s,
            lam,
            cov(i, i).sqrt() / v.suspension.static_load_n(),
            row.iter().map(|r| format!("{r:6.3}")).collect::<Vec<_>>().join(" ")
        );
    }
    println!("  over 100 m sections, mean ± std of 8 roads:");
    for row in &rho_100 {
        println!(
            "  {}",
            row.iter()
                .map(|r| {
                    let (m, s) = mean_std(r);
                    format!("{m:6.3}±{s:.3}")
                })
                .collect::<Vec<_>>()
                .join(" ")
        );
    }
    for (i, row) in rho_oracle.iter().enumerate() {
        assert!((row[i] - 1.0).abs() < 1e-12);
    }
}
