//! wlppm's Sobol' and Morris estimators against SALib on the very same design points and model
//! outputs (the Ishigami function): every index agrees to 1e-10.
//!
//! The Python interpreter is `$WLPPM_PYTHON` (default `python3`); when SALib is not installed in
//! it the test prints why and passes without comparing (tests/run.sh installs SALib).

use std::f64::consts::PI;
use std::fmt::Write as _;
use std::process::Command;

use wlppm::sensitivity::design::{morris, sobol};
use wlppm::sensitivity::estimate::{morris_indices, sobol_indices, Bootstrap};

fn ishigami(u: &[f64]) -> f64 {
    let x: Vec<f64> = u.iter().map(|&t| -PI + 2.0 * PI * t).collect();
    x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
}

fn lines(v: &[f64]) -> String {
    v.iter().fold(String::new(), |mut s, x| {
        let _ = writeln!(s, "{x:.17e}");
        s
    })
}

#[test]
fn sobol_and_morris_indices_match_salib_on_the_same_evaluations() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sd = sobol(3, 1 << 10, 4);
    let sy: Vec<f64> = sd.points.iter().map(|u| ishigami(u)).collect();
    std::fs::write(d.join("sobol_k.txt"), "3").unwrap();
    std::fs::write(d.join("sobol_y.txt"), lines(&sy)).unwrap();
    let md = morris(3, 4, 40, 8);
    let my: Vec<f64> = md.points.iter().map(|u| ishigami(u)).collect();
    let mx = md.points.iter().fold(String::new(), |mut s, p| {
        let row: Vec<String> = p.iter().map(|x| format!("{x:.17e}")).collect();
        let _ = writeln!(s, "{}", row.join(" "));
        s
    });
    std::fs::write(d.join("morris_x.txt"), mx).unwrap();
    std::fs::write(d.join("morris_y.txt"), lines(&my)).unwrap();
    std::fs::write(d.join("morris_p.txt"), "4").unwrap();

    let python = std::env::var("WLPPM_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/salib_compare.py");
    let out = match Command::new(&python).arg(script).arg(d).output() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("SKIPPED: cannot run {python} ({e}); set WLPPM_PYTHON to a Python with SALib");
            return;
        }
    };
    if out.status.code() == Some(3) {
        eprintln!("SKIPPED: SALib is not installed in {python} (pip install SALib; see tests/requirements.txt)");
        return;
    }
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let get = |k: &str| -> Vec<f64> { v[k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect() };

    let si = sobol_indices(&sd, &sy, Bootstrap { resamples: 10, ..Default::default() });
    let mi = morris_indices(&md, &my, Bootstrap { resamples: 10, ..Default::default() });
    let close = |what: &str, ours: &[f64], theirs: &[f64]| {
        assert_eq!(ours.len(), theirs.len());
        for (i, (a, b)) in ours.iter().zip(theirs).enumerate() {
            assert!((a - b).abs() <= 1e-10, "{what}[{i}]: wlppm {a:.15} vs SALib {b:.15}");
        }
    };
    close("S1", &si.iter().map(|s| s.s1.value).collect::<Vec<_>>(), &get("S1"));
    close("ST", &si.iter().map(|s| s.st.value).collect::<Vec<_>>(), &get("ST"));
    close("mu", &mi.iter().map(|m| m.mu.value).collect::<Vec<_>>(), &get("mu"));
    close("mu_star", &mi.iter().map(|m| m.mu_star.value).collect::<Vec<_>>(), &get("mu_star"));
    close("sigma", &mi.iter().map(|m| m.sigma.value).collect::<Vec<_>>(), &get("sigma"));
    // Not trivially equal: the indices differ between factors and are not all zero.
    assert!(si[1].s1.value > 0.3 && si[2].st.value > 0.1 && mi[0].sigma.value > 0.1);
}
