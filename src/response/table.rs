//! Interpolated influence-function table on a (asphalt thickness × log10 asphalt modulus) grid.
//!
//! Once the lower layers, the asphalt ν, the tyre and the spacing are fixed, the influence
//! functions depend only on the asphalt thickness h and modulus E (docs/model.md §2), so a study
//! builds one [`InfluenceTable`] and every realization looks functions up from it.
//!
//! * **Build** (once per study, parallel over grid nodes with rayon, results collected in node
//!   order — deterministic for any thread count). Lengths are fixed per quantity for the whole
//!   table: the decay-length rule of [`super::influence`] evaluated at the four grid corners at
//!   the probe length, the maximum taken; every node's tail is then checked against the rule.
//! * **Interpolation**: a bicubic spline per offset — tensor-product cubic Hermite patches whose
//!   node derivatives ∂/∂h, ∂/∂log10E and the cross derivative come from not-a-knot cubic splines
//!   along the grid lines. The interpolant is C¹ everywhere, C² along grid lines, reproduces
//!   bicubic polynomials exactly and interpolates the node values.
//! * **Viscous part**: with the rigid-base analogy λ·I_v depends on h only (exact 1/λ scaling of
//!   one layer on a rigid base), so it is a 1-D spline over h; with the stress-integral method it
//!   is a second 2-D surface. Lookups divide by the caller's λ_a.
//! * **Lookup** fills caller buffers (no allocation), costs 16 multiply-adds per offset, and is
//!   `&self` on a `Send + Sync` value: share the table across rayon threads with `Arc`.
//!   Points outside the grid are an error (widen the grid), never extrapolated.
//! * **Single offsets** ([`InfluenceTable::point`], [`InfluenceTable::asphalt_at`],
//!   [`InfluenceTable::subgrade_at`]): a point's cell and 16 Hermite weights, then any offset by
//!   the same arithmetic as a whole lookup (the same bits), for callers that read a few offsets
//!   only. Each cell carries **tail bounds** of both strain functions
//!   ([`InfluenceTable::asphalt_tail_bound`]): `bound[k]` ≥ the interpolant as computed at every
//!   offset ≥ k and every point of the cell (see [`cell_tail_bound`]), so a peak search can stop
//!   without interpolating the whole function.

use super::influence::{decay_length, InfluenceFunctions, InfluenceSetup, ViscousMethod};
use super::solver::{BesselCache, Work};
use crate::{Error, Result};
use nalgebra::DMatrix;
use rayon::prelude::*;

const SOURCE: &str = "influence table";

/// Grid definition of a table.
#[derive(Debug, Clone, PartialEq)]
pub struct TableSpec {
    /// Everything but the asphalt thickness and modulus.
    pub setup: InfluenceSetup,
    /// Asphalt thickness nodes (m), strictly increasing, at least 2.
    pub thickness_m: Vec<f64>,
    /// log10 of the asphalt modulus nodes (MPa), strictly increasing, at least 2.
    pub log10_modulus: Vec<f64>,
}

impl TableSpec {
    /// Equally spaced thickness nodes and log-equally spaced modulus nodes over the ranges.
    pub fn uniform(setup: InfluenceSetup, h_m: (f64, f64), nh: usize, e_mpa: (f64, f64), ne: usize) -> Self {
        let lin = |a: f64, b: f64, n: usize| -> Vec<f64> {
            (0..n).map(|i| if n == 1 { a } else { a + (b - a) * i as f64 / (n - 1) as f64 }).collect()
        };
        TableSpec {
            setup,
            thickness_m: lin(h_m.0, h_m.1, nh),
            log10_modulus: lin(e_mpa.0.log10(), e_mpa.1.log10(), ne),
        }
    }

    fn validate(&self) -> Result<()> {
        self.setup.validate()?;
        for (name, g) in [("thickness_m", &self.thickness_m), ("log10_modulus", &self.log10_modulus)] {
            if g.len() < 2 {
                return Err(Error::input(SOURCE, name, format!("needs at least 2 nodes, got {}", g.len()), None));
            }
            if g.iter().any(|v| !v.is_finite()) || g.windows(2).any(|w| w[1] <= w[0]) {
                return Err(Error::input(SOURCE, name, "nodes must be finite and strictly increasing", None));
            }
        }
        if self.thickness_m[0] <= 0.0 {
            return Err(Error::input(SOURCE, "thickness_m", "thicknesses must be > 0", None));
        }
        Ok(())
    }
}

/// Node values and derivatives of one quantity on the 2-D grid, `len` offsets per node, and
/// the tail bounds of every cell ([`cell_tail_bound`]; empty for the viscous surface).
#[derive(Debug, Clone)]
struct Surface {
    len: usize,
    f: Vec<f64>,
    fh: Vec<f64>,
    fe: Vec<f64>,
    fhe: Vec<f64>,
    /// `[cell (i·(ne − 1) + j)][k]`.
    tail: Vec<f64>,
}

/// Node values and h-derivatives on the thickness axis only.
#[derive(Debug, Clone)]
struct Line {
    len: usize,
    f: Vec<f64>,
    fh: Vec<f64>,
}

#[derive(Debug, Clone)]
enum Viscous {
    OverThickness(Line),
    Full(Surface),
}

/// Influence functions tabulated over asphalt thickness and log modulus (module docs).
#[derive(Debug, Clone)]
pub struct InfluenceTable {
    setup: InfluenceSetup,
    h: Vec<f64>,
    le: Vec<f64>,
    asphalt: Surface,
    subgrade: Surface,
    viscous: Viscous,
    work: Work,
}

/// Slopes of the not-a-knot cubic spline through (x, y) as a linear map: row-major n×n matrix S
/// with s = S·y (n = 2: chord; n = 3: the parabola).
pub fn spline_slope_matrix(x: &[f64]) -> Vec<f64> {
    let n = x.len();
    let mut s = vec![0.0; n * n];
    if n == 2 {
        let d = 1.0 / (x[1] - x[0]);
        s.copy_from_slice(&[-d, d, -d, d]);
        return s;
    }
    if n == 3 {
        // Derivatives of the Lagrange basis of the parabola at each node.
        for i in 0..3 {
            for j in 0..3 {
                let mut v = 0.0;
                for k in 0..3 {
                    if k == j {
                        continue;
                    }
                    let mut t = 1.0 / (x[j] - x[k]);
                    for l in 0..3 {
                        if l != j && l != k {
                            t *= (x[i] - x[l]) / (x[j] - x[l]);
                        }
                    }
                    v += t;
                }
                s[i * 3 + j] = v;
            }
        }
        return s;
    }
    let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
    // A·s = B·y; δ_i = (y_{i+1} − y_i)/h_i is itself linear in y.
    let mut a = DMatrix::<f64>::zeros(n, n);
    let mut b = DMatrix::<f64>::zeros(n, n);
    let delta = |b: &mut DMatrix<f64>, row: usize, i: usize, c: f64| {
        b[(row, i + 1)] += c / h[i];
        b[(row, i)] -= c / h[i];
    };
    // Not-a-knot at x_1: (s0 + s1 − 2δ0)/h0² = (s1 + s2 − 2δ1)/h1².
    let (q0, q1) = (1.0 / (h[0] * h[0]), 1.0 / (h[1] * h[1]));
    a[(0, 0)] = q0;
    a[(0, 1)] = q0 - q1;
    a[(0, 2)] = -q1;
    delta(&mut b, 0, 0, 2.0 * q0);
    delta(&mut b, 0, 1, -2.0 * q1);
    // C² at interior nodes.
    for i in 1..n - 1 {
        a[(i, i - 1)] = 1.0 / h[i - 1];
        a[(i, i)] = 2.0 * (1.0 / h[i - 1] + 1.0 / h[i]);
        a[(i, i + 1)] = 1.0 / h[i];
        delta(&mut b, i, i - 1, 3.0 / h[i - 1]);
        delta(&mut b, i, i, 3.0 / h[i]);
    }
    // Not-a-knot at x_{n−2}.
    let (p0, p1) = (1.0 / (h[n - 3] * h[n - 3]), 1.0 / (h[n - 2] * h[n - 2]));
    a[(n - 1, n - 3)] = p0;
    a[(n - 1, n - 2)] = p0 - p1;
    a[(n - 1, n - 1)] = -p1;
    delta(&mut b, n - 1, n - 3, 2.0 * p0);
    delta(&mut b, n - 1, n - 2, -2.0 * p1);
    let m = a.lu().solve(&b).expect("spline system of distinct nodes is nonsingular");
    for i in 0..n {
        for j in 0..n {
            s[i * n + j] = m[(i, j)];
        }
    }
    s
}

/// Applies a slope matrix along one axis of `f` laid out as [outer][axis][inner].
fn along(f: &[f64], s: &[f64], outer: usize, n: usize, inner: usize) -> Vec<f64> {
    let mut out = vec![0.0; f.len()];
    for o in 0..outer {
        for i in 0..n {
            let dst = (o * n + i) * inner;
            for j in 0..n {
                let w = s[i * n + j];
                if w == 0.0 {
                    continue;
                }
                let src = (o * n + j) * inner;
                for k in 0..inner {
                    out[dst + k] += w * f[src + k];
                }
            }
        }
    }
    out
}

impl Surface {
    fn new(f: Vec<f64>, len: usize, sh: &[f64], se: &[f64], grid: (&[f64], &[f64]), tails: bool) -> Self {
        let (nh, ne) = (grid.0.len(), grid.1.len());
        let fh = along(&f, sh, 1, nh, ne * len);
        let fe = along(&f, se, nh, ne, len);
        let fhe = along(&fh, se, nh, ne, len);
        let mut s = Surface { len, f, fh, fe, fhe, tail: Vec::new() };
        if tails {
            for i in 0..nh - 1 {
                for j in 0..ne - 1 {
                    let (dh, de) = (grid.0[i + 1] - grid.0[i], grid.1[j + 1] - grid.1[j]);
                    let t = cell_tail_bound(&s, ne, (i, j), (dh, de));
                    s.tail.extend(t);
                }
            }
        }
        s
    }

    /// The four node arrays' values at corner (i + a, j + b) and offset k.
    #[inline]
    fn corner(&self, ne: usize, i: usize, j: usize, k: usize) -> [f64; 4] {
        let base = (i * ne + j) * self.len + k;
        [self.f[base], self.fh[base], self.fe[base], self.fhe[base]]
    }
}

/// Largest |cubic Hermite slope weight| on [0, 1]: max of u(1 − u)² (and of u²(1 − u)), at
/// u = 1/3 (2/3).
const HERMITE_SLOPE_MAX: f64 = 4.0 / 27.0;

/// Tail bounds of one cell: `bound[k] = max(0, max over k' ≥ k of B(k'))` where B(k') bounds the
/// bicubic Hermite patch at offset k' over the whole cell from above. On the cell the value
/// weights hu·hv are ≥ 0 and sum to 1, so their part is ≤ the largest corner value; each slope
/// weight is at most 4/27 in size, so the derivative parts are ≤ 4/27·Δh·Σ_a max_b |∂f/∂h| (and
/// likewise for log E, and (4/27)²·Δh·Δe·Σ |∂²f/∂h∂e| for the cross term). A margin of
/// 64 ε times the sum of every term's size covers the rounding of the computed interpolant (16
/// products summed, weights rounded), so the bound holds for the numbers a lookup returns.
pub fn cell_tail_bound_of(corners: &[[f64; 4]; 4], dh: f64, de: f64) -> (f64, f64) {
    // corners[2a + b] = [f, fh, fe, fhe] at (i + a, j + b).
    let value = corners.iter().map(|c| c[0]).fold(f64::NEG_INFINITY, f64::max);
    let max_abs = |x: f64, y: f64| x.abs().max(y.abs());
    let d_h = HERMITE_SLOPE_MAX * dh * (max_abs(corners[0][1], corners[1][1]) + max_abs(corners[2][1], corners[3][1]));
    let d_e = HERMITE_SLOPE_MAX * de * (max_abs(corners[0][2], corners[2][2]) + max_abs(corners[1][2], corners[3][2]));
    let d_he = HERMITE_SLOPE_MAX * HERMITE_SLOPE_MAX * dh * de * corners.iter().map(|c| c[3].abs()).sum::<f64>();
    let size: f64 = corners.iter().map(|c| c[0].abs()).sum::<f64>() + d_h + d_e + d_he;
    (value + d_h + d_e + d_he, 64.0 * f64::EPSILON * size)
}

/// [`cell_tail_bound_of`] at every offset of cell (i, j), as the running maximum from the end.
fn cell_tail_bound(s: &Surface, ne: usize, (i, j): (usize, usize), (dh, de): (f64, f64)) -> Vec<f64> {
    let mut bound = vec![0.0; s.len];
    let mut m = 0.0f64;
    for k in (0..s.len).rev() {
        let corners = [
            s.corner(ne, i, j, k),
            s.corner(ne, i, j + 1, k),
            s.corner(ne, i + 1, j, k),
            s.corner(ne, i + 1, j + 1, k),
        ];
        let (b, margin) = cell_tail_bound_of(&corners, dh, de);
        m = m.max(b + margin);
        bound[k] = m;
    }
    bound
}

/// One (h, E) of a table: its cell and the 16 weights of the bicubic Hermite patch there
/// ([`InfluenceTable::point`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TablePoint {
    i: usize,
    j: usize,
    /// Per corner (a, b), index 2a + b: the weights of f, ∂f/∂h, ∂f/∂log10 E and ∂²f/∂h∂log10 E.
    w: [[f64; 4]; 4],
}

/// Cubic Hermite basis at u ∈ [0, 1]: (value weights at 0 and 1, slope weights at 0 and 1).
#[inline]
fn hermite(u: f64) -> ([f64; 2], [f64; 2]) {
    let (u2, u3) = (u * u, u * u * u);
    ([2.0 * u3 - 3.0 * u2 + 1.0, -2.0 * u3 + 3.0 * u2], [u3 - 2.0 * u2 + u, u3 - u2])
}

/// Cell index and local coordinate of x on a grid; error outside (with 1e-9 relative slack).
fn locate(grid: &[f64], x: f64, field: &str) -> Result<(usize, f64, f64)> {
    let (lo, hi) = (grid[0], grid[grid.len() - 1]);
    let slack = 1e-9 * (hi - lo);
    if !(x.is_finite() && x >= lo - slack && x <= hi + slack) {
        return Err(Error::input(
            SOURCE,
            field,
            format!("{x} is outside the table range [{lo}, {hi}]"),
            Some("widen the table grid to cover every thickness and modulus the study reaches"),
        ));
    }
    let x = x.clamp(lo, hi);
    let i = grid.partition_point(|&g| g <= x).clamp(1, grid.len() - 1) - 1;
    let d = grid[i + 1] - grid[i];
    Ok((i, (x - grid[i]) / d, d))
}

impl InfluenceTable {
    /// Builds the table (see the module documentation). Parallel over nodes with rayon.
    pub fn build(spec: &TableSpec) -> Result<Self> {
        spec.validate()?;
        let setup = &spec.setup;
        let (h, le) = (&spec.thickness_m, &spec.log10_modulus);
        let (nh, ne) = (h.len(), le.len());
        let (thr, thr_v) = (setup.decay_threshold, setup.decay_threshold);
        let probe = setup.probe_len();
        let by_h = setup.viscous_method == ViscousMethod::RigidBaseAnalogy;
        // Pass 1: lengths from the four corners at the probe length.
        let corners: Vec<(f64, f64)> = [(h[0], le[0]), (h[0], le[ne - 1]), (h[nh - 1], le[0]), (h[nh - 1], le[ne - 1])]
            .into_iter()
            .map(|(a, b)| (a, 10f64.powf(b)))
            .collect();
        let probes: Vec<Result<(usize, usize, usize, Work)>> = corners
            .par_iter()
            .map(|&(hh, e)| {
                let (a, s, mut w) = setup.elastic_raw(hh, e, probe, probe)?;
                let (v, wv) = setup.viscous_raw(hh, e, probe)?;
                w += wv;
                Ok((decay_length(&a, thr), decay_length(&s, thr), decay_length(&v, thr_v), w))
            })
            .collect();
        let mut work = Work::default();
        let (mut na, mut ns, mut nv) = (0, 0, 0);
        for p in probes {
            let (a, s, v, w) = p?;
            na = na.max(a);
            ns = ns.max(s);
            nv = nv.max(v);
            work += w;
        }
        // Pass 2: every node at the common lengths; parallel over thicknesses, each thickness's
        // moduli in turn with one Bessel cache (their wavenumbers are the same; see
        // `BesselCache`), so the Bessel functions are evaluated once per thickness.
        let nodes: Vec<(usize, usize)> = (0..nh).flat_map(|i| (0..ne).map(move |j| (i, j))).collect();
        type Node = (Vec<f64>, Vec<f64>, Option<Vec<f64>>, Work);
        let results: Vec<Result<Node>> = (0..nh)
            .into_par_iter()
            .flat_map_iter(|i| {
                let mut cache = BesselCache::default();
                (0..ne)
                    .map(|j| {
                        let e = 10f64.powf(le[j]);
                        let (a, s, mut w) = setup.elastic_raw_cached(h[i], e, na, ns, Some(&mut cache))?;
                        let v = if by_h {
                            None
                        } else {
                            let (v, wv) = setup.viscous_raw(h[i], e, nv)?;
                            w += wv;
                            Some(v)
                        };
                        Ok((a, s, v, w))
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        let viscous_by_h: Vec<Result<(Vec<f64>, Work)>> =
            if by_h { h.par_iter().map(|&hh| setup.viscous_raw(hh, 0.0, nv)).collect() } else { Vec::new() };
        let mut fa = Vec::with_capacity(nh * ne * na);
        let mut fs = Vec::with_capacity(nh * ne * ns);
        let mut fv = Vec::new();
        // A node's function must satisfy the length rule at the common length: its last two
        // values below the threshold, unless the common length is the cap.
        let tail_ok = |v: &[f64], t: f64| {
            let peak = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            v.len() == probe || v.len() >= 2 && v[v.len() - 2..].iter().all(|x| x.abs() < t * peak)
        };
        for (&(i, j), r) in nodes.iter().zip(results) {
            let (a, s, v, w) = r?;
            work += w;
            let e = 10f64.powf(le[j]);
            let vv: &[f64] = v.as_deref().unwrap_or(&[]);
            for (name, vals, n, t) in [
                ("asphalt strain", &a[..], na, thr),
                ("subgrade strain", &s[..], ns, thr),
                ("viscous rate", vv, nv, thr_v),
            ] {
                if !vals.is_empty() && !tail_ok(vals, t) {
                    return Err(Error::numerical(
                        format!("influence table node h = {} m, E = {e:.0} MPa", h[i]),
                        format!("{name} has not decayed within {n} offsets (corner lengths); raise max_length_m"),
                    ));
                }
            }
            fa.extend_from_slice(&a);
            fs.extend_from_slice(&s);
            if let Some(v) = v {
                fv.extend_from_slice(&v);
            }
        }
        let sh = spline_slope_matrix(h);
        let se = spline_slope_matrix(le);
        let viscous = if by_h {
            for (&hh, r) in h.iter().zip(viscous_by_h) {
                let (v, w) = r?;
                work += w;
                if !tail_ok(&v, thr_v) {
                    return Err(Error::numerical(
                        format!("influence table node h = {hh} m"),
                        format!(
                            "viscous rate has not decayed within {nv} offsets (corner lengths); raise max_length_m"
                        ),
                    ));
                }
                fv.extend_from_slice(&v);
            }
            let fh = along(&fv, &sh, 1, nh, nv);
            Viscous::OverThickness(Line { len: nv, f: fv, fh })
        } else {
            Viscous::Full(Surface::new(fv, nv, &sh, &se, (h, le), false))
        };
        Ok(InfluenceTable {
            setup: setup.clone(),
            h: h.clone(),
            le: le.clone(),
            asphalt: Surface::new(fa, na, &sh, &se, (h, le), true),
            subgrade: Surface::new(fs, ns, &sh, &se, (h, le), true),
            viscous,
            work,
        })
    }

    /// The setup the table was built for.
    pub fn setup(&self) -> &InfluenceSetup {
        &self.setup
    }

    /// Offset spacing (m).
    pub fn dx_m(&self) -> f64 {
        self.setup.dx_m
    }

    /// Thickness range (m) covered.
    pub fn thickness_range(&self) -> (f64, f64) {
        (self.h[0], self.h[self.h.len() - 1])
    }

    /// Modulus range (MPa) covered.
    pub fn modulus_range(&self) -> (f64, f64) {
        (10f64.powf(self.le[0]), 10f64.powf(self.le[self.le.len() - 1]))
    }

    /// Lengths (number of offsets k = 0..len) of the asphalt-strain, subgrade-strain and
    /// viscous functions.
    pub fn lengths(&self) -> (usize, usize, usize) {
        let nv = match &self.viscous {
            Viscous::OverThickness(l) => l.len,
            Viscous::Full(s) => s.len,
        };
        (self.asphalt.len, self.subgrade.len, nv)
    }

    /// Solver work spent building the table.
    pub fn build_work(&self) -> Work {
        self.work
    }

    fn interp(&self, s: &Surface, ih: (usize, f64, f64), ie: (usize, f64, f64), out: &mut [f64]) {
        let ne = self.le.len();
        let (i, u, dh) = ih;
        let (j, v, de) = ie;
        let (hu, gu) = hermite(u);
        let (hv, gv) = hermite(v);
        out.fill(0.0);
        let len = s.len;
        for a in 0..2 {
            for b in 0..2 {
                let base = ((i + a) * ne + (j + b)) * len;
                let (w, wh, we, whe) = (hu[a] * hv[b], dh * gu[a] * hv[b], de * hu[a] * gv[b], dh * de * gu[a] * gv[b]);
                let (f, fh, fe, fhe) = (
                    &s.f[base..base + len],
                    &s.fh[base..base + len],
                    &s.fe[base..base + len],
                    &s.fhe[base..base + len],
                );
                for k in 0..len {
                    out[k] += w * f[k] + wh * fh[k] + we * fe[k] + whe * fhe[k];
                }
            }
        }
    }

    fn check_len(field: &str, got: usize, want: usize) -> Result<()> {
        if got == want {
            Ok(())
        } else {
            Err(Error::input(
                SOURCE,
                field,
                format!("buffer has {got} values, the table has {want}"),
                Some("size buffers with InfluenceTable::lengths()"),
            ))
        }
    }

    /// Interpolated elastic influence functions at (h, E) into caller buffers of lengths
    /// `lengths().0` and `lengths().1`: ε_xx at the asphalt bottom and the subgrade compressive
    /// strain, per N.
    pub fn elastic_into(&self, h_m: f64, e_mpa: f64, asphalt: &mut [f64], subgrade: &mut [f64]) -> Result<()> {
        Self::check_len("asphalt buffer", asphalt.len(), self.asphalt.len)?;
        Self::check_len("subgrade buffer", subgrade.len(), self.subgrade.len)?;
        let ih = locate(&self.h, h_m, "asphalt thickness (m)")?;
        let ie = locate(&self.le, e_mpa.log10(), "log10 asphalt modulus (MPa)")?;
        self.interp(&self.asphalt, ih, ie, asphalt);
        self.interp(&self.subgrade, ih, ie, subgrade);
        Ok(())
    }

    /// Interpolated I_v (m/s per N) at (h, E) for the asphalt viscosity `lambda_mpa_s` into a
    /// buffer of length `lengths().2`. E is used only by the stress-integral method.
    pub fn viscous_into(&self, h_m: f64, e_mpa: f64, lambda_mpa_s: f64, out: &mut [f64]) -> Result<()> {
        if !(lambda_mpa_s.is_finite() && lambda_mpa_s > 0.0) {
            return Err(Error::input(
                SOURCE,
                "asphalt viscosity (MPa·s)",
                format!("must be > 0, got {lambda_mpa_s}"),
                None,
            ));
        }
        let ih = locate(&self.h, h_m, "asphalt thickness (m)")?;
        match &self.viscous {
            Viscous::OverThickness(l) => {
                Self::check_len("viscous buffer", out.len(), l.len)?;
                let (i, u, dh) = ih;
                let (hu, gu) = hermite(u);
                let len = l.len;
                for (k, o) in out.iter_mut().enumerate() {
                    let (a, b) = (i * len + k, (i + 1) * len + k);
                    *o = (hu[0] * l.f[a] + hu[1] * l.f[b] + dh * (gu[0] * l.fh[a] + gu[1] * l.fh[b])) / lambda_mpa_s;
                }
            }
            Viscous::Full(s) => {
                Self::check_len("viscous buffer", out.len(), s.len)?;
                let ie = locate(&self.le, e_mpa.log10(), "log10 asphalt modulus (MPa)")?;
                self.interp(s, ih, ie, out);
                out.iter_mut().for_each(|v| *v /= lambda_mpa_s);
            }
        }
        Ok(())
    }

    /// The cell and Hermite weights of (h, E), for single offsets ([`Self::asphalt_at`],
    /// [`Self::subgrade_at`]) and the cell's tail bounds; an error outside the grid, as for
    /// [`Self::elastic_into`].
    pub fn point(&self, h_m: f64, e_mpa: f64) -> Result<TablePoint> {
        let (i, u, dh) = locate(&self.h, h_m, "asphalt thickness (m)")?;
        let (j, v, de) = locate(&self.le, e_mpa.log10(), "log10 asphalt modulus (MPa)")?;
        let (hu, gu) = hermite(u);
        let (hv, gv) = hermite(v);
        let mut w = [[0.0; 4]; 4];
        for a in 0..2 {
            for b in 0..2 {
                w[2 * a + b] = [hu[a] * hv[b], dh * gu[a] * hv[b], de * hu[a] * gv[b], dh * de * gu[a] * gv[b]];
            }
        }
        Ok(TablePoint { i, j, w })
    }

    /// One offset of a surface at a point: the same operations in the same order as `interp`.
    #[inline]
    fn at(&self, s: &Surface, p: &TablePoint, k: usize) -> f64 {
        let ne = self.le.len();
        let mut out = 0.0;
        for a in 0..2 {
            for b in 0..2 {
                let [f, fh, fe, fhe] = s.corner(ne, p.i + a, p.j + b, k);
                let [w, wh, we, whe] = p.w[2 * a + b];
                out += w * f + wh * fh + we * fe + whe * fhe;
            }
        }
        out
    }

    /// Offset `k` (< `lengths().0`) of the asphalt-strain function at `p`: bit for bit the value
    /// [`Self::elastic_into`] gives there.
    #[inline]
    pub fn asphalt_at(&self, p: &TablePoint, k: usize) -> f64 {
        self.at(&self.asphalt, p, k)
    }

    /// Offset `k` (< `lengths().1`) of the subgrade-strain function at `p` (as
    /// [`Self::elastic_into`]).
    #[inline]
    pub fn subgrade_at(&self, p: &TablePoint, k: usize) -> f64 {
        self.at(&self.subgrade, p, k)
    }

    /// Tail bounds of the asphalt-strain function valid over `p`'s whole cell: `bound[k]` ≥ every
    /// value [`Self::asphalt_at`] returns at offsets ≥ k anywhere in the cell, and ≥ 0.
    pub fn asphalt_tail_bound(&self, p: &TablePoint) -> &[f64] {
        let len = self.asphalt.len;
        let c = p.i * (self.le.len() - 1) + p.j;
        &self.asphalt.tail[c * len..(c + 1) * len]
    }

    /// [`Self::asphalt_tail_bound`] of the subgrade-strain function.
    pub fn subgrade_tail_bound(&self, p: &TablePoint) -> &[f64] {
        let len = self.subgrade.len;
        let c = p.i * (self.le.len() - 1) + p.j;
        &self.subgrade.tail[c * len..(c + 1) * len]
    }

    /// Whether the viscous function depends on the thickness only (the rigid-base analogy):
    /// then one lookup per thickness serves every modulus.
    pub fn viscous_by_thickness(&self) -> bool {
        matches!(self.viscous, Viscous::OverThickness(_))
    }

    /// Allocating convenience: all three functions at (h, E); `viscous` holds λ·I_v as in
    /// [`InfluenceFunctions`] (divide by λ_a).
    pub fn lookup(&self, h_m: f64, e_mpa: f64) -> Result<InfluenceFunctions> {
        let (na, ns, nv) = self.lengths();
        let (mut a, mut s, mut v) = (vec![0.0; na], vec![0.0; ns], vec![0.0; nv]);
        self.elastic_into(h_m, e_mpa, &mut a, &mut s)?;
        self.viscous_into(h_m, e_mpa, 1.0, &mut v)?;
        Ok(InfluenceFunctions {
            dx_m: self.setup.dx_m,
            asphalt_strain: a,
            subgrade_strain: s,
            viscous: v,
            work: Work::default(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::Tyre;

    #[test]
    fn spline_slopes_are_exact_for_cubics() {
        let x = [0.0, 0.3, 0.45, 1.0, 1.2, 2.0];
        let s = spline_slope_matrix(&x);
        let f = |t: f64| 1.0 - 2.0 * t + 0.7 * t * t - 0.4 * t * t * t;
        let df = |t: f64| -2.0 + 1.4 * t - 1.2 * t * t;
        for i in 0..x.len() {
            let si: f64 = (0..x.len()).map(|j| s[i * x.len() + j] * f(x[j])).sum();
            assert!((si - df(x[i])).abs() < 1e-11, "node {i}: {si} vs {}", df(x[i]));
        }
        let s3 = spline_slope_matrix(&x[..3]);
        let q = |t: f64| 0.5 + t - 3.0 * t * t;
        for i in 0..3 {
            let si: f64 = (0..3).map(|j| s3[i * 3 + j] * q(x[j])).sum();
            assert!((si - (1.0 - 6.0 * x[i])).abs() < 1e-12);
        }
    }

    /// A small table interpolates its own nodes exactly, rejects out-of-range lookups, and is
    /// identical whatever the rayon thread count.
    #[test]
    fn table_interpolates_nodes_and_is_thread_count_independent() {
        let mut setup = InfluenceSetup::paper(40.0, Tyre::dual());
        setup.max_length_m = 3.0;
        let spec = TableSpec::uniform(setup.clone(), (0.1, 0.16), 3, (2000.0, 16000.0), 4);
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let t1 = one.install(|| InfluenceTable::build(&spec)).unwrap();
        let t2 = InfluenceTable::build(&spec).unwrap();
        let (na, ns, nv) = t1.lengths();
        let (mut a1, mut s1, mut v1) = (vec![0.0; na], vec![0.0; ns], vec![0.0; nv]);
        let (mut a2, mut s2, mut v2) = (vec![0.0; na], vec![0.0; ns], vec![0.0; nv]);
        t1.elastic_into(0.13, 5000.0, &mut a1, &mut s1).unwrap();
        t2.elastic_into(0.13, 5000.0, &mut a2, &mut s2).unwrap();
        t1.viscous_into(0.13, 5000.0, 2e6, &mut v1).unwrap();
        t2.viscous_into(0.13, 5000.0, 2e6, &mut v2).unwrap();
        assert!(a1 == a2 && s1 == s2 && v1 == v2, "thread count changed the table");
        // Node (h = 0.13, E = 4000): interpolant equals a direct solve.
        let e = 10f64.powf(spec.log10_modulus[1]);
        t1.elastic_into(0.13, e, &mut a1, &mut s1).unwrap();
        let (a, s, _) = setup.elastic_raw(0.13, e, na, ns).unwrap();
        for (x, y) in a1.iter().zip(&a).chain(s1.iter().zip(&s)) {
            assert!((x - y).abs() <= 1e-12 * y.abs().max(1e-30) + 1e-22, "{x} vs {y}");
        }
        assert!(t1.elastic_into(0.09, 5000.0, &mut a1, &mut s1).is_err());
        assert!(t1.elastic_into(0.13, 1000.0, &mut a1, &mut s1).is_err());
        assert!(t1.elastic_into(0.13, f64::NAN, &mut a1, &mut s1).is_err());
        assert!(t1.elastic_into(0.13, 5000.0, &mut a1[..na - 1], &mut s1).is_err());
        fn is_send_sync<T: Send + Sync>() {}
        is_send_sync::<InfluenceTable>();
    }

    /// Single offsets are the whole lookup's numbers bit for bit, and a cell's tail bound is at
    /// least every interpolated value at and beyond its offset anywhere in the cell (checked on
    /// a 9 × 9 grid of points in each of three cells, corners and edges included).
    #[test]
    fn single_offsets_match_lookups_and_cell_tail_bounds_hold() {
        let mut setup = InfluenceSetup::paper(40.0, Tyre::dual());
        setup.max_length_m = 3.0;
        let spec = TableSpec::uniform(setup, (0.1, 0.16), 3, (2000.0, 16000.0), 4);
        let t = InfluenceTable::build(&spec).unwrap();
        let (na, ns, _) = t.lengths();
        let (mut a, mut s) = (vec![0.0; na], vec![0.0; ns]);
        let (h0, h1) = (spec.thickness_m[0], spec.thickness_m[1]);
        for (cell_h, cell_e) in [(0usize, 0usize), (1, 1), (1, 2)] {
            let (ha, hb) = (spec.thickness_m[cell_h], spec.thickness_m[cell_h + 1]);
            let (ea, eb) = (spec.log10_modulus[cell_e], spec.log10_modulus[cell_e + 1]);
            let mut first = None;
            for iu in 0..9 {
                for iv in 0..9 {
                    let h = ha + (hb - ha) * iu as f64 / 8.0;
                    let e = 10f64.powf(ea + (eb - ea) * iv as f64 / 8.0);
                    t.elastic_into(h, e, &mut a, &mut s).unwrap();
                    let p = t.point(h, e).unwrap();
                    // Points on a cell's upper edge belong to the next cell; bound by their own.
                    let (ba, bs) = (t.asphalt_tail_bound(&p), t.subgrade_tail_bound(&p));
                    for k in 0..na {
                        assert_eq!(t.asphalt_at(&p, k).to_bits(), a[k].to_bits(), "asphalt k = {k}");
                        assert!(a[k..].iter().all(|&v| v <= ba[k]), "asphalt bound at k = {k}, h = {h}, E = {e}");
                    }
                    for k in 0..ns {
                        assert_eq!(t.subgrade_at(&p, k).to_bits(), s[k].to_bits(), "subgrade k = {k}");
                        assert!(s[k..].iter().all(|&v| v <= bs[k]), "subgrade bound at k = {k}");
                    }
                    assert!(ba.iter().chain(bs).all(|&b| b >= 0.0) && ba.windows(2).all(|w| w[1] <= w[0]));
                    first.get_or_insert(ba[0]);
                }
            }
            assert!(first.unwrap() > 0.0);
        }
        // Not vacuous: the bound is within a small factor of the peak (it ends the searches).
        t.elastic_into(0.5 * (h0 + h1), 5000.0, &mut a, &mut s).unwrap();
        let p = t.point(0.5 * (h0 + h1), 5000.0).unwrap();
        let peak = a.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert!(t.asphalt_tail_bound(&p)[0] < 2.0 * peak, "{} vs peak {peak}", t.asphalt_tail_bound(&p)[0]);
    }

    /// With the stress-integral method the viscous part is a 2-D surface: it interpolates the
    /// node values of direct solves and scales as 1/λ.
    #[test]
    fn stress_integral_viscous_table_matches_direct_solves_at_nodes() {
        let mut setup = InfluenceSetup::paper(40.0, Tyre::super_single());
        setup.viscous_method = ViscousMethod::StressIntegral;
        setup.max_length_m = 2.0;
        let spec = TableSpec::uniform(setup.clone(), (0.2, 0.3), 3, (4000.0, 16000.0), 3);
        let t = InfluenceTable::build(&spec).unwrap();
        let nv = t.lengths().2;
        let (mut v1, mut v2) = (vec![0.0; nv], vec![0.0; nv]);
        t.viscous_into(0.25, 8000.0, 1.0, &mut v1).unwrap();
        t.viscous_into(0.25, 8000.0, 2.0e6, &mut v2).unwrap();
        let (direct, _) = setup.viscous_raw(0.25, 8000.0, nv).unwrap();
        for ((a, b), d) in v1.iter().zip(&v2).zip(&direct) {
            assert!((a - d).abs() <= 1e-10 * direct[0].abs(), "{a} vs {d}");
            assert!((b * 2.0e6 - a).abs() <= 1e-12 * a.abs().max(1e-30));
        }
        // E matters for this method (it does not for the rigid-base analogy).
        t.viscous_into(0.25, 4000.0, 1.0, &mut v2).unwrap();
        assert!((v2[0] - v1[0]).abs() > 1e-3 * v1[0].abs());
    }
}
