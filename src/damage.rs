//! Damage laws: fatigue (Eq 10–12), subgrade rut (Eq 15), asphalt viscous rut and modulus
//! degradation (Eq 16), and the per-pass kernels that turn a tyre-force history and influence
//! functions into damage at one point.
//!
//! **Quasi-static influence-function method.** A wheel at position ξ carrying force F(ξ) produces
//! at a point x the response F(ξ)·I(x − ξ), where I is the response per newton (influence
//! function) of the structure *at the response point*. As the wheel passes, the point sees the
//! history h(ξ) = F(ξ)·I(x − ξ) over ξ.
//!
//! * Fatigue (Eq 10–12): peak counting (the paper's method) takes one cycle per pass at the
//!   peak tensile longitudinal strain max_ξ h(ξ) at the bottom of the asphalt; rainflow counting
//!   (ASTM E1049-85 §5.4.4) is offered as an option and counts every closed cycle of the history
//!   with its range as the strain level. Miner's rule sums 1/Nf.
//! * Subgrade rut (Eq 15): δ = L1·ε^L2 per pass (δ in mm, ε the peak vertical compressive strain
//!   at the top of the subgrade **in strain**, docs/model.md §2), with peak counting.
//! * Asphalt viscous rut: Δw(x) = (1/V)·∫F(ξ)·I_v(x − ξ) dξ with I_v the rate of permanent
//!   surface deflection per newton (m/s/N) — evaluated by the rectangle rule at the profile
//!   spacing (exact to the accuracy of the sampled force, since I_v decays to zero at both ends).
//! * Modulus degradation (Eq 16): E/E0 = exp(K·D), K = ln (E/E0)_c, and (E/E0)_c for D ≥ 1;
//!   discretised to `levels` equal steps from 1 down to (E/E0)_c (paper: 9 levels, 1.0 … 0.2).
//!
//! Influence functions here are *half* functions: `half[k]` is the response at offset k·dx and,
//! by symmetry of every tyre configuration about the load centre, also at −k·dx.

use serde::{Deserialize, Serialize};

/// How strain histories are reduced to cycles for Miner's rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CycleCounting {
    /// One cycle per pass at the peak tensile strain (the paper's choice, after Gillespie et al.).
    #[default]
    Peak,
    /// Rainflow counting of the whole history; each cycle's strain level is its range.
    Rainflow,
}

/// Eq 15 subgrade rut law δ = L1·ε^L2 (δ mm per pass, ε in strain).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SubgradeRutLaw {
    /// Multiplicative constant L1 (mm).
    pub l1_mm: f64,
    /// Exponent L2.
    pub l2: f64,
}

impl SubgradeRutLaw {
    /// Eq 15: permanent deformation (m) of one pass at peak compressive strain `strain`.
    #[inline]
    pub fn rut_per_pass_m(&self, strain: f64) -> f64 {
        if strain <= 0.0 {
            0.0
        } else {
            // ε^L2 as exp(L2·ln ε) (faster than powf; relative error ~1e-15·L2·|ln ε|).
            let p = if self.l2 == 1.0 { strain } else { (self.l2 * strain.ln()).exp() };
            1e-3 * self.l1_mm * p
        }
    }
}

/// How a sub-section's Miner damage D is mapped onto the discrete modulus levels of Eq 16.
///
/// The paper: "the modulus of the asphalt layer was degraded in 10 % steps (9 increments
/// altogether)" — it does not say when a step is taken. With 9 levels (1.0, 0.9, …, 0.2):
///
/// * `nearest`: the level whose ratio is nearest to Eq 16's, so a sub-section drops to 0.9 at
///   D ≈ 0.033, where Eq 16 still gives 0.95 (half a step early).
/// * `when-reached`: a level is taken once Eq 16 has reached it (0.9 at D = 0.065, 0.8 at
///   D = 0.139, …): the modulus used is never lower than Eq 16's.
/// * `continuous`: the influence functions are interpolated linearly between the two levels
///   adjacent to Eq 16's ratio (the same linear interpolation the paper uses across sub-section
///   boundaries), so the modulus follows Eq 16 without steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModulusStepping {
    /// Nearest level (the default so far).
    #[default]
    Nearest,
    /// Drop a level once Eq 16 reaches it.
    WhenReached,
    /// Linear interpolation between the adjacent levels.
    Continuous,
}

impl ModulusStepping {
    /// The study-file spelling.
    pub fn as_str(&self) -> &'static str {
        match self {
            ModulusStepping::Nearest => "nearest",
            ModulusStepping::WhenReached => "when-reached",
            ModulusStepping::Continuous => "continuous",
        }
    }
}

/// Eq 16 modulus degradation with its discretisation into levels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModulusDegradation {
    /// (E/E0)_c, the modulus ratio at the end of the fatigue life (paper: 0.2).
    pub residual_ratio: f64,
    /// Number of discrete levels from 1.0 down to `residual_ratio` inclusive (paper: 9).
    pub levels: usize,
    /// When a level is taken (see [`ModulusStepping`]).
    #[serde(default)]
    pub stepping: ModulusStepping,
    /// Length (m) over which the fatigue damage is averaged for a sub-section's Eq 16 level,
    /// centred on the sub-section ([`averaged_subsection_damage`]); `None` = the sub-section
    /// itself (the reading so far). The paper does not say how a sub-section's damage is formed.
    #[serde(default)]
    pub averaging_m: Option<f64>,
}

impl Default for ModulusDegradation {
    fn default() -> Self {
        ModulusDegradation { residual_ratio: 0.2, levels: 9, stepping: ModulusStepping::Nearest, averaging_m: None }
    }
}

/// The damage each sub-section's Eq 16 level is taken from: the mean of `fat` (one value per
/// section point) over `window` consecutive points centred on the sub-section, clipped to the
/// section. Sub-section `s` holds points `s·per_subsection ..` (the last may be shorter); the
/// window starts ⌊(window − per_subsection)/2⌋ points before it, so it is centred exactly when
/// the two counts have the same parity and holds one more point downstream otherwise.
/// `window = per_subsection` is the sub-section's own mean.
///
/// Why it matters (docs/model.md, "The feedback loop"): the modulus loop (Eq 16 → strain →
/// Miner damage) amplifies a damage difference between neighbouring sub-sections at a rate
/// that averaging over `window` points divides by `window / per_subsection`.
pub fn averaged_subsection_damage(fat: &[f64], per_subsection: usize, window: usize, out: &mut Vec<f64>) {
    let n = fat.len();
    let per = per_subsection.max(1);
    let subsections = n.div_ceil(per);
    let before = window.saturating_sub(per) / 2;
    out.clear();
    out.extend((0..subsections).map(|s| {
        let lo = (s * per).saturating_sub(before);
        let hi = (s * per + window.max(per) - before).min(n);
        fat[lo..hi].iter().sum::<f64>() / (hi - lo) as f64
    }));
}

/// A sub-section's position on the level ladder: level `lower` and the weight `frac` ∈ [0, 1) of
/// the next more damaged level (`frac` = 0 except with [`ModulusStepping::Continuous`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LevelPosition {
    /// The less damaged of the two adjacent levels.
    pub lower: usize,
    /// Weight of level `lower + 1` in the linear interpolation (0 = exactly level `lower`).
    pub frac: f64,
}

impl ModulusDegradation {
    /// Eq 16: continuous modulus ratio E/E0 at Miner damage `d`.
    pub fn ratio(&self, d: f64) -> f64 {
        if d >= 1.0 {
            self.residual_ratio
        } else {
            (self.residual_ratio.ln() * d.max(0.0)).exp()
        }
    }

    /// The modulus ratio of level `i` (0 = undamaged, 1.0; `levels − 1` = `residual_ratio`).
    pub fn level_ratio(&self, level: usize) -> f64 {
        if self.levels <= 1 {
            return 1.0;
        }
        let step = (1.0 - self.residual_ratio) / (self.levels - 1) as f64;
        1.0 - step * level.min(self.levels - 1) as f64
    }

    /// The level whose ratio is nearest to Eq 16's ratio at damage `d` (ties go to the less
    /// damaged level, so an undamaged section stays at level 0).
    pub fn level(&self, d: f64) -> usize {
        if self.levels <= 1 {
            return 0;
        }
        let step = (1.0 - self.residual_ratio) / (self.levels - 1) as f64;
        let x = (1.0 - self.ratio(d)) / step;
        // Round half down: level k covers ratios within half a step of its own.
        let k = (x - 0.5).ceil().max(0.0) as usize;
        k.min(self.levels - 1)
    }

    /// The most damaged level whose ratio Eq 16 has reached at damage `d` (ratio(d) ≤ its
    /// ratio): the level ratio is never below Eq 16's. A relative 1e-12 of a step absorbs the
    /// rounding of exp/ln at the exact level damages.
    pub fn level_reached(&self, d: f64) -> usize {
        if self.levels <= 1 {
            return 0;
        }
        let step = (1.0 - self.residual_ratio) / (self.levels - 1) as f64;
        let x = (1.0 - self.ratio(d)) / step;
        ((x + 1e-12).floor().max(0.0) as usize).min(self.levels - 1)
    }

    /// The position on the level ladder at damage `d` under this degradation's stepping.
    pub fn position(&self, d: f64) -> LevelPosition {
        match self.stepping {
            ModulusStepping::Nearest => LevelPosition { lower: self.level(d), frac: 0.0 },
            ModulusStepping::WhenReached => LevelPosition { lower: self.level_reached(d), frac: 0.0 },
            ModulusStepping::Continuous => {
                if self.levels <= 1 {
                    return LevelPosition::default();
                }
                let step = (1.0 - self.residual_ratio) / (self.levels - 1) as f64;
                let x = ((1.0 - self.ratio(d)) / step).max(0.0);
                let lower = (x.floor() as usize).min(self.levels - 1);
                let frac = if lower + 1 >= self.levels { 0.0 } else { (x - lower as f64).clamp(0.0, 1.0) };
                LevelPosition { lower, frac }
            }
        }
    }

    /// The modulus ratio of a ladder position: the level ratios interpolated linearly.
    pub fn position_ratio(&self, p: LevelPosition) -> f64 {
        if p.frac == 0.0 {
            self.level_ratio(p.lower)
        } else {
            (1.0 - p.frac) * self.level_ratio(p.lower) + p.frac * self.level_ratio(p.lower + 1)
        }
    }
}

/// Peak of F(ξ)·I(x − ξ) over ξ for the point at sample index `j` of `force`.
///
/// `force[i]` is the tyre force (N) with the wheel at sample `i`; `half[k]` the influence
/// function at offsets ±k·dx; only offsets `0..half.len()` with both samples inside `force`
/// contribute. Returns the largest value (it may be negative only if I < 0 everywhere).
///
/// This is the plain full scan; the whole-life loop calls [`peak_response_blend`], which gives
/// the same number with an early end (and is tested against this).
#[inline]
pub fn peak_response(force: &[f64], half: &[f64], j: usize) -> f64 {
    let n = half.len();
    if n > 0 && j + 1 >= n && j + n <= force.len() {
        // Interior point: every offset is inside `force` — a branch-free loop over slices.
        let fwd = &force[j + 1..j + n];
        let back = &force[j + 1 - n..j];
        let mut best = force[j] * half[0];
        for ((&f, &b), &h) in fwd.iter().zip(back.iter().rev()).zip(&half[1..]) {
            let (x, y) = (f * h, b * h);
            best = if x > best { x } else { best };
            best = if y > best { y } else { best };
        }
        return best;
    }
    let mut best = force.get(j).map_or(f64::NEG_INFINITY, |f| f * half[0]);
    for (k, &ik) in half.iter().enumerate().skip(1) {
        if let Some(&f) = force.get(j + k) {
            best = best.max(f * ik);
        }
        if k <= j {
            best = best.max(force[j - k] * ik);
        }
    }
    best
}

/// Tail bound of a half influence function: `cap[k] = max(0, max over k' ≥ k of half[k'])`.
///
/// With forces in [0, f_max], every product F·I at offset k or beyond is ≤ f_max·cap\[k\]: the
/// bound that lets [`peak_response_blend`] stop early.
pub fn tail_cap(half: &[f64], cap: &mut Vec<f64>) {
    cap.clear();
    cap.resize(half.len(), 0.0);
    let mut m = 0.0f64;
    for (c, &h) in cap.iter_mut().zip(half).rev() {
        m = if h > m { h } else { m };
        *c = m;
    }
}

/// [`peak_response`] of the blend `w·a + (1 − w)·b` over the first `n` offsets (a shorter
/// function padded with zeros), for forces that are ≥ 0 and ≤ `f_max`.
///
/// The search walks outward from the point and stops once `f_max · (w·cap_a + (1 − w)·cap_b)`
/// (see [`tail_cap`]) cannot beat the best product so far. The result is the same number a
/// full scan of the blended function gives: rounding is monotone, so every skipped product is
/// ≤ the bound ≤ the best. With `w = 1` and `b = a` it is the peak of `a` itself.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn peak_response_blend(
    force: &[f64],
    a: &[f64],
    cap_a: &[f64],
    b: &[f64],
    cap_b: &[f64],
    w: f64,
    n: usize,
    j: usize,
    f_max: f64,
) -> f64 {
    let at = |v: &[f64], k: usize| v.get(k).copied().unwrap_or(0.0);
    if w >= 1.0 {
        peak_scan(force, j, n.min(a.len()), f_max, |k| a[k], |k| cap_a[k])
    } else {
        let wb = 1.0 - w;
        peak_scan(force, j, n, f_max, |k| w * at(a, k) + wb * at(b, k), |k| w * at(cap_a, k) + wb * at(cap_b, k))
    }
}

/// [`peak_response_blend`] with the two functions and their tail bounds read through closures
/// (each 0 beyond its function's length), for functions interpolated on demand: the same
/// arithmetic, so the same number for the same values. With `w ≥ 1`, `n` must not exceed
/// `a`'s length.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn peak_response_blend_with(
    force: &[f64],
    a: impl Fn(usize) -> f64,
    cap_a: impl Fn(usize) -> f64,
    b: impl Fn(usize) -> f64,
    cap_b: impl Fn(usize) -> f64,
    w: f64,
    n: usize,
    j: usize,
    f_max: f64,
) -> f64 {
    if w >= 1.0 {
        peak_scan(force, j, n, f_max, a, cap_a)
    } else {
        let wb = 1.0 - w;
        peak_scan(force, j, n, f_max, |k| w * a(k) + wb * b(k), |k| w * cap_a(k) + wb * cap_b(k))
    }
}

/// The outward search of [`peak_response_blend`] over offsets `0..n` of `h`, ended by `bound`.
#[inline(always)]
fn peak_scan(
    force: &[f64],
    j: usize,
    n: usize,
    f_max: f64,
    h: impl Fn(usize) -> f64,
    bound: impl Fn(usize) -> f64,
) -> f64 {
    if n == 0 {
        return f64::NEG_INFINITY;
    }
    let mut best = force.get(j).map_or(f64::NEG_INFINITY, |f| f * h(0));
    for k in 1..n {
        if f_max * bound(k) <= best {
            break;
        }
        let hk = h(k);
        if let Some(&f) = force.get(j + k) {
            let x = f * hk;
            best = if x > best { x } else { best };
        }
        if k <= j {
            let y = force[j - k] * hk;
            best = if y > best { y } else { best };
        }
    }
    best
}

/// Σ_ξ F(ξ)·I(x − ξ) over the samples around index `j` (the discrete convolution at one point).
///
/// Multiply by dx/V for the viscous rut per pass.
#[inline]
pub fn convolve_at(force: &[f64], half: &[f64], j: usize) -> f64 {
    let n = half.len();
    if n > 0 && j + 1 >= n && j + n <= force.len() {
        let fwd = &force[j + 1..j + n];
        let back = &force[j + 1 - n..j];
        let mut s = force[j] * half[0];
        for ((&f, &b), &h) in fwd.iter().zip(back.iter().rev()).zip(&half[1..]) {
            s += (f + b) * h;
        }
        return s;
    }
    let mut s = force.get(j).map_or(0.0, |f| f * half[0]);
    for (k, &ik) in half.iter().enumerate().skip(1) {
        let fwd = force.get(j + k).copied().unwrap_or(0.0);
        let back = if k <= j { force[j - k] } else { 0.0 };
        s += (fwd + back) * ik;
    }
    s
}

/// [`convolve_at`] of two influence functions at once, in one pass over the forces (each sum
/// is accumulated in the same order as by [`convolve_at`], so the results are the same numbers).
#[inline]
pub fn convolve_pair_at(force: &[f64], a: &[f64], b: &[f64], j: usize) -> (f64, f64) {
    let n = a.len().min(b.len());
    let m = a.len().max(b.len());
    if n == 0 || !(j + 1 >= m && j + m <= force.len()) {
        return (convolve_at(force, a, j), convolve_at(force, b, j));
    }
    let (mut sa, mut sb) = (force[j] * a[0], force[j] * b[0]);
    let fwd = &force[j + 1..j + n];
    let back = &force[j + 1 - n..j];
    for (((&f, &g), &ha), &hb) in fwd.iter().zip(back.iter().rev()).zip(&a[1..n]).zip(&b[1..n]) {
        let s = f + g;
        sa += s * ha;
        sb += s * hb;
    }
    // The longer function's remaining offsets.
    let (long, acc) = if a.len() > n { (a, &mut sa) } else { (b, &mut sb) };
    for (k, &h) in long.iter().enumerate().skip(n) {
        *acc += (force[j + k] + force[j - k]) * h;
    }
    (sa, sb)
}

/// The full response history F(ξ)·I(x − ξ) at sample `j`, ordered by wheel position ξ
/// (for rainflow counting).
pub fn response_history(force: &[f64], half: &[f64], j: usize, out: &mut Vec<f64>) {
    out.clear();
    out.extend(response_samples(force, half, j));
}

/// The values of [`response_history`] one by one, without storing them.
pub fn response_samples<'a>(force: &'a [f64], half: &'a [f64], j: usize) -> impl Iterator<Item = f64> + 'a {
    let n = half.len();
    let behind = (1..n).rev().filter(move |&k| k <= j).map(move |k| force[j - k] * half[k]);
    let here = force.get(j).map(|&f| f * half[0]);
    let ahead = half.iter().enumerate().skip(1).filter_map(move |(k, &w)| force.get(j + k).map(|&f| f * w));
    behind.chain(here).chain(ahead)
}

/// One rainflow cycle: its range (peak − valley) and count (1 for a full, 0.5 for a half cycle).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RainflowCycle {
    /// Range |peak − valley|.
    pub range: f64,
    /// Mean (peak + valley)/2.
    pub mean: f64,
    /// 1.0 for a full cycle, 0.5 for a residual half cycle.
    pub count: f64,
}

/// Rainflow counting by the ASTM E1049-85 §5.4.4 four-point rule on the turning points of
/// `history`; the residue is counted as half cycles.
pub fn rainflow(history: &[f64], cycles: &mut Vec<RainflowCycle>) {
    let mut r = Rainflow { cycles: std::mem::take(cycles), stack: Vec::new() };
    r.count(history.iter().copied());
    *cycles = r.cycles;
}

/// [`rainflow`] with its buffers kept between calls: it runs once per point, vehicle and
/// increment under rainflow counting, so it allocates nothing, and it takes the history as a
/// stream (see [`response_samples`]) of which it keeps only the turning points still open.
#[derive(Debug, Clone, Default)]
pub struct Rainflow {
    /// The cycles of the last [`Rainflow::count`], in the order they were closed.
    pub cycles: Vec<RainflowCycle>,
    stack: Vec<f64>,
}

impl Rainflow {
    /// Counts the cycles of `history` into `self.cycles`.
    pub fn count(&mut self, history: impl IntoIterator<Item = f64>) {
        let mut t = self.start();
        for v in history {
            self.push(&mut t, v);
        }
        self.finish(t);
    }

    /// [`Self::count`] of the response history at sample `j` ([`response_history`]): the same
    /// values in the same order, read straight from the forces and the function.
    pub fn count_response(&mut self, force: &[f64], half: &[f64], j: usize) {
        let n = half.len();
        if n == 0 || !(j + 1 >= n && j + n <= force.len()) {
            return self.count(response_samples(force, half, j));
        }
        let mut t = self.start();
        for (&f, &h) in force[j + 1 - n..j].iter().zip(half[1..].iter().rev()) {
            self.push(&mut t, f * h);
        }
        for (&f, &h) in force[j..j + n].iter().zip(half) {
            self.push(&mut t, f * h);
        }
        self.finish(t);
    }

    fn start(&mut self) -> Turning {
        self.cycles.clear();
        self.stack.clear();
        Turning::default()
    }

    /// The next history value. The turning points (local extrema, end points included,
    /// plateaus collapsed) go to the four-point rule as they become final: `last` may still
    /// move on in the same direction, `before` may not.
    #[inline(always)]
    fn push(&mut self, t: &mut Turning, v: f64) {
        match t.n {
            0 => {
                t.last = v;
                t.n = 1;
            }
            1 if v != t.last => {
                self.turning_point(t.last);
                (t.before, t.last, t.n) = (t.last, v, 2);
            }
            1 => {}
            _ if v == t.last => {}
            _ if (t.last - t.before) * (v - t.last) > 0.0 => t.last = v, // still moving the same way
            _ => {
                self.turning_point(t.last);
                (t.before, t.last) = (t.last, v);
            }
        }
    }

    fn finish(&mut self, t: Turning) {
        if t.n > 0 {
            self.turning_point(t.last);
        }
        for w in self.stack.windows(2) {
            self.cycles.push(RainflowCycle::of(w[0], w[1], 0.5));
        }
    }

    /// The four-point rule for one more turning point.
    fn turning_point(&mut self, p: f64) {
        let stack = &mut self.stack;
        stack.push(p);
        while stack.len() >= 3 {
            let n = stack.len();
            let x = (stack[n - 1] - stack[n - 2]).abs();
            let y = (stack[n - 2] - stack[n - 3]).abs();
            if x < y {
                break;
            }
            if n == 3 {
                // Y contains the starting point: half cycle, drop the first point.
                self.cycles.push(RainflowCycle::of(stack[0], stack[1], 0.5));
                stack.remove(0);
            } else {
                self.cycles.push(RainflowCycle::of(stack[n - 3], stack[n - 2], 1.0));
                let last = stack[n - 1];
                stack.truncate(n - 3);
                stack.push(last);
            }
        }
    }

    /// Σ count · `damage_per_cycle(range)` over the cycles of the last count (Eq 12).
    pub fn damage(&self, damage_per_cycle: impl Fn(f64) -> f64) -> f64 {
        self.cycles.iter().map(|c| c.count * damage_per_cycle(c.range)).sum()
    }
}

/// The state of the turning-point search of [`Rainflow`]: `n` points seen so far (0, 1 or
/// more), the last final one and the one that may still move.
#[derive(Debug, Clone, Copy, Default)]
struct Turning {
    n: u8,
    before: f64,
    last: f64,
}

impl RainflowCycle {
    fn of(a: f64, b: f64, count: f64) -> Self {
        RainflowCycle { range: (a - b).abs(), mean: 0.5 * (a + b), count }
    }
}

/// Miner damage (Eq 12) of one pass from a history under the chosen cycle counting.
///
/// `damage_per_cycle(ε)` is 1/Nf(ε) of Eq 10 with ε in strain.
pub fn miner_damage_of_history(
    history: &[f64],
    counting: CycleCounting,
    damage_per_cycle: impl Fn(f64) -> f64,
    scratch: &mut Rainflow,
) -> f64 {
    match counting {
        CycleCounting::Peak => {
            let peak = history.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if peak > 0.0 {
                damage_per_cycle(peak)
            } else {
                0.0
            }
        }
        CycleCounting::Rainflow => {
            scratch.count(history.iter().copied());
            scratch.damage(damage_per_cycle)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn eq15_matches_design_consistency_pairs() {
        // docs/model.md §2: all three (L1, L2) pairs give ≈ 4.8e-7 mm per pass at ε ≈ 1.95e-4.
        for (l1, l2) in [(2.47e-3, 1.0), (3.31e8, 4.0), (4.63e6, 3.5)] {
            let law = SubgradeRutLaw { l1_mm: l1, l2 };
            let mm = 1e3 * law.rut_per_pass_m(1.95e-4);
            assert!((mm / 4.8e-7 - 1.0).abs() < 0.06, "L2 = {l2}: {mm:e} mm");
        }
        assert_eq!(SubgradeRutLaw { l1_mm: 1.0, l2: 2.0 }.rut_per_pass_m(-1e-4), 0.0);
    }

    #[test]
    fn eq16_ratio_and_levels() {
        let m = ModulusDegradation::default();
        assert_relative_eq!(m.ratio(0.0), 1.0);
        assert_relative_eq!(m.ratio(1.0), 0.2);
        assert_relative_eq!(m.ratio(5.0), 0.2);
        assert_relative_eq!(m.ratio(0.5), 0.2f64.sqrt(), max_relative = 1e-12);
        let ratios: Vec<f64> = (0..9).map(|l| m.level_ratio(l)).collect();
        for (l, r) in ratios.iter().enumerate() {
            assert_relative_eq!(*r, 1.0 - 0.1 * l as f64, epsilon = 1e-12);
        }
        assert_eq!(m.level(0.0), 0);
        assert_eq!(m.level(1.0), 8);
        assert_eq!(m.level(3.0), 8);
        // E/E0 = 0.7 at D = ln 0.7 / ln 0.2 → level 3 exactly; slightly less damage rounds to it too.
        let d07 = 0.7f64.ln() / 0.2f64.ln();
        assert_eq!(m.level(d07), 3);
        // The level is always the nearest ratio.
        for i in 0..200 {
            let d = i as f64 / 150.0;
            let l = m.level(d);
            let r = m.ratio(d);
            for other in 0..9 {
                assert!((m.level_ratio(l) - r).abs() <= (m.level_ratio(other) - r).abs() + 1e-12);
            }
        }
    }

    #[test]
    fn when_reached_never_gives_a_lower_ratio_than_eq16_and_steps_at_the_level_damages() {
        let m = ModulusDegradation { stepping: ModulusStepping::WhenReached, ..Default::default() };
        for i in 0..=3000 {
            let d = i as f64 / 2000.0;
            let p = m.position(d);
            assert_eq!(p.frac, 0.0);
            let r = m.position_ratio(p);
            assert!(r >= m.ratio(d) - 1e-12, "D = {d}: level ratio {r} < Eq 16 {}", m.ratio(d));
            // …and it is the lowest level that is not below Eq 16 (one step down would be).
            if p.lower + 1 < m.levels {
                assert!(m.level_ratio(p.lower + 1) < m.ratio(d) + 1e-12, "D = {d}");
            }
        }
        // Level k is taken at D_k = ln(1 − 0.1k)/ln 0.2 (closed form of Eq 16): 0.0655, 0.1386, …
        for k in 1..9usize {
            let dk = (1.0 - 0.1 * k as f64).ln() / 0.2f64.ln();
            assert_eq!(m.level_reached(dk * (1.0 + 1e-9)), k, "just after D_{k} = {dk}");
            assert_eq!(m.level_reached(dk * (1.0 - 1e-6)), k - 1, "just before D_{k} = {dk}");
        }
        assert!((0.9f64.ln() / 0.2f64.ln() - 0.0655).abs() < 1e-4);
        // Nearest drops to 0.9 already at ratio 0.95 (D = ln 0.95 / ln 0.2 = 0.0319).
        let nearest = ModulusDegradation::default();
        let d = 0.033;
        assert_eq!(nearest.level(d), 1);
        assert_eq!(m.level_reached(d), 0);
    }

    #[test]
    fn averaged_subsection_damage_is_the_window_mean() {
        // A ramp D_j = j: a window's mean is the mean of its first and last index.
        let fat: Vec<f64> = (0..23).map(|j| j as f64).collect();
        let mut d = Vec::new();
        // The sub-section itself (5 points, the last one 3): its own mean.
        averaged_subsection_damage(&fat, 5, 5, &mut d);
        assert_eq!(d, vec![2.0, 7.0, 12.0, 17.0, 21.0]);
        // Three sub-sections centred on each, clipped at the ends: [0, 10), [0, 15), [5, 20), ...
        averaged_subsection_damage(&fat, 5, 15, &mut d);
        assert_eq!(d, vec![4.5, 7.0, 12.0, 16.0, 18.5]);
        // An even window on odd sub-sections: one more point downstream ([s·5 − 2, s·5 + 8)).
        averaged_subsection_damage(&fat, 5, 10, &mut d);
        assert_eq!(d, vec![3.5, 7.5, 12.5, 17.5, 20.0]);
        // The same bits as a plain per-sub-section mean of an irregular field.
        let fat: Vec<f64> = (0..20).map(|j| ((j * 37 % 11) as f64).sqrt() / 3.0).collect();
        averaged_subsection_damage(&fat, 5, 5, &mut d);
        for (s, &v) in d.iter().enumerate() {
            let own = fat[5 * s..5 * s + 5].iter().sum::<f64>() / 5.0;
            assert_eq!(v.to_bits(), own.to_bits());
        }
        // A one-sub-section spike δ is spread over the window: each covered sub-section sees
        // δ·5/15 (the modulus loop's gain at the sub-section scale divided by 3).
        let mut spike = vec![0.0; 50];
        spike[25..30].iter_mut().for_each(|v| *v = 0.3);
        averaged_subsection_damage(&spike, 5, 15, &mut d);
        assert_relative_eq!(d[4], 0.1, epsilon = 1e-15);
        assert_relative_eq!(d[5], 0.1, epsilon = 1e-15);
        assert_relative_eq!(d[6], 0.1, epsilon = 1e-15);
        assert_eq!(d[3], 0.0);
        assert_eq!(d[7], 0.0);
    }

    #[test]
    fn continuous_stepping_interpolates_between_adjacent_levels_to_eq16() {
        let m = ModulusDegradation { stepping: ModulusStepping::Continuous, ..Default::default() };
        for i in 0..=2000 {
            let d = i as f64 / 1500.0;
            let p = m.position(d);
            assert!((0.0..1.0).contains(&p.frac) && p.lower < m.levels);
            // Equally spaced levels: interpolating the level ratios gives Eq 16 itself.
            assert_relative_eq!(m.position_ratio(p), m.ratio(d), epsilon = 1e-12);
            assert!(m.level_ratio(p.lower) >= m.ratio(d) - 1e-12);
        }
        assert_eq!(m.position(0.0), LevelPosition { lower: 0, frac: 0.0 });
        assert_eq!(m.position(2.0), LevelPosition { lower: 8, frac: 0.0 });
        // E/E0 = 0.85 (D = ln 0.85/ln 0.2) is half-way between levels 1 (0.9) and 2 (0.8).
        let p = m.position(0.85f64.ln() / 0.2f64.ln());
        assert_eq!(p.lower, 1);
        assert_relative_eq!(p.frac, 0.5, epsilon = 1e-9);
    }

    #[test]
    fn bounded_blended_peak_is_exactly_the_full_scan() {
        // Bell-shaped functions with negative tails and random dips (so tail_cap is not just
        // the function), random forces in [0, f_max] and blend weights, points at both ends.
        use rand_core::{RngCore, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(11);
        let mut u = move || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let (mut cap_a, mut cap_b, mut blended) = (Vec::new(), Vec::new(), Vec::new());
        for trial in 0..400 {
            let len_a = 1 + (u() * 30.0) as usize;
            let len_b = 1 + (u() * 30.0) as usize;
            let bell = |k: usize, w: f64, dip: f64| (-(k as f64 / w).powi(2)).exp() - 0.2 + dip;
            let (wa, wb) = (1.0 + 8.0 * u(), 1.0 + 8.0 * u());
            let a: Vec<f64> = (0..len_a).map(|k| bell(k, wa, 0.3 * (u() - 0.5))).collect();
            let b: Vec<f64> = (0..len_b).map(|k| bell(k, wb, 0.3 * (u() - 0.5))).collect();
            tail_cap(&a, &mut cap_a);
            tail_cap(&b, &mut cap_b);
            let force: Vec<f64> = (0..80).map(|_| if u() < 0.05 { 0.0 } else { 4e4 * (0.6 + 0.8 * u()) }).collect();
            let f_max = force.iter().fold(0.0f64, |m, &f| m.max(f));
            let w = if trial % 5 == 0 { 1.0 } else { u() };
            let n = len_a.max(len_b);
            if w >= 1.0 {
                blended.clear();
                blended.extend_from_slice(&a);
            } else {
                blended.clear();
                blended.extend(
                    (0..n).map(|k| w * a.get(k).copied().unwrap_or(0.0) + (1.0 - w) * b.get(k).copied().unwrap_or(0.0)),
                );
            }
            for j in [0, 1, 5, 29, 40, 70, 79] {
                let full = peak_response(&force, &blended, j);
                let fast = peak_response_blend(&force, &a, &cap_a, &b, &cap_b, w, n, j, f_max);
                assert_eq!(fast.to_bits(), full.to_bits(), "trial {trial} j {j}: {fast} vs {full}");
            }
        }
        // tail_cap: the running maximum from the tail, floored at 0.
        tail_cap(&[1.0, -2.0, 0.5, -1.0], &mut cap_a);
        assert_eq!(cap_a, vec![1.0, 0.5, 0.5, 0.0]);
    }

    #[test]
    fn paired_convolution_is_exactly_two_single_ones() {
        let force: Vec<f64> = (0..60).map(|i| 4e4 + 5e3 * (i as f64 * 0.37).sin()).collect();
        for (la, lb) in [(1, 1), (5, 19), (19, 5), (19, 19), (30, 2)] {
            let a: Vec<f64> = (0..la).map(|k| (-(k as f64) / 4.0).exp() - 0.01 * k as f64).collect();
            let b: Vec<f64> = (0..lb).map(|k| 1.0 / (1.0 + k as f64 * k as f64)).collect();
            for j in [0, 3, 18, 29, 30, 31, 40, 58, 59] {
                let (x, y) = convolve_pair_at(&force, &a, &b, j);
                assert_eq!(x.to_bits(), convolve_at(&force, &a, j).to_bits(), "({la}, {lb}) j {j}");
                assert_eq!(y.to_bits(), convolve_at(&force, &b, j).to_bits(), "({la}, {lb}) j {j}");
            }
        }
    }

    #[test]
    fn peak_and_convolution_against_brute_force() {
        let force: Vec<f64> = (0..40).map(|i| 1000.0 + 100.0 * (i as f64 * 0.7).sin()).collect();
        let half = [3.0, 2.0, 0.5, -0.4, -0.1];
        for j in [0usize, 1, 3, 17, 38, 39] {
            let mut best = f64::NEG_INFINITY;
            let mut sum = 0.0;
            for (i, f) in force.iter().enumerate() {
                let k = (i as i64 - j as i64).unsigned_abs() as usize;
                if k < half.len() {
                    best = best.max(f * half[k]);
                    sum += f * half[k];
                }
            }
            assert_relative_eq!(peak_response(&force, &half, j), best);
            assert_relative_eq!(convolve_at(&force, &half, j), sum, max_relative = 1e-14);
            let mut h = Vec::new();
            response_history(&force, &half, j, &mut h);
            assert_relative_eq!(h.iter().sum::<f64>(), sum, max_relative = 1e-14);
            assert_relative_eq!(h.iter().copied().fold(f64::NEG_INFINITY, f64::max), best);
        }
    }

    /// The two-pass counter the streaming one replaced: turning points first, then the
    /// four-point rule over them (the oracle of the next test).
    fn reference_rainflow(history: &[f64]) -> Vec<RainflowCycle> {
        let mut tp: Vec<f64> = Vec::new();
        for &v in history {
            match tp.len() {
                0 => tp.push(v),
                1 => {
                    if v != tp[0] {
                        tp.push(v)
                    }
                }
                n => {
                    let (a, b) = (tp[n - 2], tp[n - 1]);
                    if v == b {
                        continue;
                    }
                    if (b - a) * (v - b) > 0.0 {
                        tp[n - 1] = v;
                    } else {
                        tp.push(v);
                    }
                }
            }
        }
        let (mut cycles, mut stack) = (Vec::new(), Vec::<f64>::new());
        let cycle = |a: f64, b: f64, count: f64| RainflowCycle { range: (a - b).abs(), mean: 0.5 * (a + b), count };
        for p in tp {
            stack.push(p);
            while stack.len() >= 3 {
                let n = stack.len();
                if (stack[n - 1] - stack[n - 2]).abs() < (stack[n - 2] - stack[n - 3]).abs() {
                    break;
                }
                if n == 3 {
                    cycles.push(cycle(stack[0], stack[1], 0.5));
                    stack.remove(0);
                } else {
                    cycles.push(cycle(stack[n - 3], stack[n - 2], 1.0));
                    let last = stack[n - 1];
                    stack.truncate(n - 3);
                    stack.push(last);
                }
            }
        }
        cycles.extend(stack.windows(2).map(|w| cycle(w[0], w[1], 0.5)));
        cycles
    }

    #[test]
    fn streaming_rainflow_gives_the_cycles_of_the_two_pass_count() {
        // Random histories with plateaus and repeated values; and response histories of a
        // function with a negative tail under varying forces, at interior and end points (the
        // direct read of `count_response` against `response_history`), cycle for cycle.
        use rand_core::{RngCore, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
        let mut u = move || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let mut counter = Rainflow::default();
        let bits =
            |c: &[RainflowCycle]| c.iter().map(|c| (c.range.to_bits(), c.mean.to_bits(), c.count)).collect::<Vec<_>>();
        for len in [0, 1, 2, 3, 5, 40, 200] {
            for _ in 0..20 {
                let h: Vec<f64> = (0..len).map(|_| (8.0 * u()).floor() - 3.0).collect();
                counter.count(h.iter().copied());
                assert_eq!(bits(&counter.cycles), bits(&reference_rainflow(&h)), "{h:?}");
            }
        }
        let half: Vec<f64> =
            (0..25).map(|k| (-(k as f64 / 6.0).powi(2)).exp() - 0.15 * (-(k as f64) / 12.0).exp()).collect();
        let force: Vec<f64> = (0..90).map(|i| 4e4 * (1.0 + 0.3 * (i as f64 * 0.7).sin()) * u().max(0.5)).collect();
        let mut hist = Vec::new();
        for j in [0, 3, 24, 25, 40, 65, 66, 89] {
            response_history(&force, &half, j, &mut hist);
            counter.count_response(&force, &half, j);
            assert_eq!(bits(&counter.cycles), bits(&reference_rainflow(&hist)), "j {j}");
            let damage = counter.damage(|e| e * e);
            let want: f64 = reference_rainflow(&hist).iter().map(|c| c.count * (c.range * c.range)).sum();
            assert_eq!(damage.to_bits(), want.to_bits());
        }
    }

    #[test]
    fn rainflow_matches_astm_e1049_example() {
        // ASTM E1049-85 Fig. 6 example: -2, 1, -3, 5, -1, 3, -4, 4, -2.
        // Expected (range: count): 3: 0.5, 4: 1.5, 6: 0.5, 8: 1.0, 9: 0.5.
        let hist = [-2.0, 1.0, -3.0, 5.0, -1.0, 3.0, -4.0, 4.0, -2.0];
        let mut cycles = Vec::new();
        rainflow(&hist, &mut cycles);
        let mut by_range = std::collections::BTreeMap::new();
        for c in &cycles {
            *by_range.entry(c.range as i64).or_insert(0.0) += c.count;
        }
        let expect: std::collections::BTreeMap<i64, f64> =
            [(3, 0.5), (4, 1.5), (6, 0.5), (8, 1.0), (9, 0.5)].into_iter().collect();
        assert_eq!(by_range, expect);
    }

    #[test]
    fn rainflow_of_single_pulse_equals_peak_count() {
        // A zero-to-peak-to-zero pulse is two half cycles of range = peak: one full cycle.
        let hist = [0.0, 0.5, 1.0, 0.5, 0.0];
        let law = |e: f64| e * e;
        let mut s = Rainflow::default();
        let peak = miner_damage_of_history(&hist, CycleCounting::Peak, law, &mut s);
        let rain = miner_damage_of_history(&hist, CycleCounting::Rainflow, law, &mut s);
        assert_relative_eq!(peak, 1.0);
        assert_relative_eq!(rain, 1.0);
        // Compressive valleys either side make the rainflow range larger than the peak.
        let hist = [0.0, -0.2, 1.0, -0.2, 0.0];
        let rain = miner_damage_of_history(&hist, CycleCounting::Rainflow, law, &mut s);
        assert!(rain > 1.0);
    }
}
