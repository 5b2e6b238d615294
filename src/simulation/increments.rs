//! The increments of a run and their climate slices: how many increments the horizon takes and
//! how many passes each carries ([`IncrementPlan`]), the calendar-month pieces of one increment
//! with their air temperature, age and passes ([`slices`], Eq 1; [`IncrementTemperature`]), and
//! the asphalt's stiffness and viscosity in a slice ([`slice_states`], Eq 2, 4, 6–8, 13–14).

use crate::climate::{IncrementTemperature, HOURS_PER_MONTH};
use crate::materials::Asphalt;

use super::config::{Increments, InstanceConfig, Traffic};

/// How the horizon is cut into increments, and how a horizon extended on demand
/// ([`Traffic::max_horizon_passes`]) goes on past it.
///
/// Increments 1 … `count` are those of the horizon (the last cut there). An extension continues
/// from the horizon with full increments, the last cut at the extended horizon, so its months
/// keep the calendar (Eq 1) and ageing clock of the run: a run extended from a horizon that is a
/// whole number of increments has the increments of a run whose horizon is the extended one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct IncrementPlan {
    /// Number of increments to the horizon.
    pub(super) count: u32,
    /// Number of increments to the extended horizon (`count` without an extension).
    pub(super) extended_count: u32,
    /// Passes of a full increment (the last before a horizon may carry fewer).
    pub(super) passes_per_increment: f64,
    /// Months of traffic per pass (12 / passes per year).
    pub(super) months_per_pass: f64,
    /// The horizon (passes).
    pub(super) horizon_passes: f64,
    /// The extended horizon (passes; the horizon without an extension).
    pub(super) max_horizon_passes: f64,
}

impl IncrementPlan {
    /// The plan of `traffic` (`Months(m)`: m months per increment, the last one cut at the
    /// horizon; `Count(c)`: c equal increments).
    pub(super) fn of(traffic: &Traffic) -> IncrementPlan {
        let (count, passes_per_increment) = match traffic.increments {
            Increments::Months(m) => {
                let p = traffic.passes_per_year * f64::from(m) / 12.0;
                ((traffic.horizon_passes / p - 1e-9).ceil().max(1.0) as u32, p)
            }
            Increments::Count(c) => (c, traffic.horizon_passes / f64::from(c)),
        };
        let max_horizon_passes = traffic.censoring_passes();
        let beyond = ((max_horizon_passes - traffic.horizon_passes) / passes_per_increment - 1e-9).ceil().max(0.0);
        IncrementPlan {
            count,
            extended_count: count + beyond as u32,
            passes_per_increment,
            months_per_pass: 12.0 / traffic.passes_per_year,
            horizon_passes: traffic.horizon_passes,
            max_horizon_passes,
        }
    }

    /// The passes of increment `k` (1-based), which starts after `passes_done`.
    pub(super) fn passes_of(&self, k: u32, passes_done: f64) -> f64 {
        let end = if k <= self.count { self.horizon_passes } else { self.max_horizon_passes };
        self.passes_per_increment.min(end - passes_done).max(0.0)
    }
}

/// A climate slice of an increment: part of one calendar month.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Slice {
    pub(super) air_c: f64,
    pub(super) hours: f64,
    pub(super) passes: f64,
}

/// The climate slices of an increment spanning months [t0, t1) of traffic: calendar-month
/// pieces, merged where neither temperature nor age differs (no ageing and equal temperature).
///
/// With [`IncrementTemperature::Averaged`] (the paper's rule for increments longer than a month)
/// the increment is one slice: the time-weighted mean of its months' Eq 1 temperatures, at the
/// age of the increment's mid-time.
pub(super) fn slices(config: &InstanceConfig, t0_months: f64, t1_months: f64, passes: f64) -> Vec<Slice> {
    let span = t1_months - t0_months;
    if config.climate.increment_temperature == IncrementTemperature::Averaged && span > 0.0 {
        let air = config.climate.mean_air_temperature_between(t0_months, t1_months);
        let hours = 0.5 * (t0_months + t1_months) * HOURS_PER_MONTH;
        return vec![Slice { air_c: air, hours, passes }];
    }
    let mut out: Vec<Slice> = Vec::new();
    let mut t = t0_months;
    while t < t1_months - 1e-12 {
        let month = t.floor();
        let end = (month + 1.0).min(t1_months);
        let frac = (end - t) / span;
        let air = config.climate.air_temperature(month as u64);
        let hours = 0.5 * (t + end) * HOURS_PER_MONTH;
        let p = passes * frac;
        let ageing = config.asphalt.ageing_lambda.is_some();
        match out.iter_mut().find(|s| !ageing && s.air_c == air) {
            Some(s) => s.passes += p,
            None => out.push(Slice { air_c: air, hours, passes: p }),
        }
        t = end;
    }
    out
}

/// Asphalt stiffness E0 (MPa) and viscosity λ_a per thickness level for one slice and speed
/// (Eq 2, 4, 6–8, 13–14); new material-range warnings are appended to `warnings`.
pub(super) fn slice_states(
    asphalt: &Asphalt,
    sl: &Slice,
    h: &[f64],
    speed: f64,
    warnings: &mut Vec<String>,
) -> (Vec<f64>, Vec<f64>) {
    let mut e = Vec::with_capacity(h.len());
    let mut lambda = Vec::with_capacity(h.len());
    for &h in h {
        let st = asphalt.state(sl.air_c, h, speed, sl.hours);
        for w in &st.warnings {
            let msg = format!("{}: {}", w.equation, w.message);
            if !warnings.contains(&msg) {
                warnings.push(msg);
            }
        }
        e.push(st.mix_stiffness_mpa);
        lambda.push(st.mix_viscosity_mpa_s);
    }
    (e, lambda)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::climate::Climate;
    use crate::simulation::tests::config;
    use crate::vehicle::LoadMode;
    use std::f64::consts::PI;

    /// The passes of every increment of `plan`, in order.
    fn increments_of(plan: &IncrementPlan) -> Vec<f64> {
        let mut done = 0.0;
        (1..=plan.extended_count)
            .map(|k| {
                let p = plan.passes_of(k, done);
                done += p;
                p
            })
            .collect()
    }

    #[test]
    fn an_extended_horizon_goes_on_with_full_increments_from_the_horizon() {
        let traffic = |horizon: f64, max: Option<f64>, increments| Traffic {
            passes_per_year: 12_000.0,
            horizon_passes: horizon,
            increments,
            max_horizon_passes: max,
        };
        // 1 000 passes a month; horizon 2 500 cut in the third month, then on to 5 200.
        let plan = IncrementPlan::of(&traffic(2_500.0, Some(5_200.0), Increments::Months(1)));
        assert_eq!((plan.count, plan.extended_count), (3, 6));
        assert_eq!(increments_of(&plan), [1e3, 1e3, 500.0, 1e3, 1e3, 700.0]);
        // No extension, or one to the horizon itself: the horizon's increments.
        for max in [None, Some(2_500.0)] {
            let plan = IncrementPlan::of(&traffic(2_500.0, max, Increments::Months(1)));
            assert_eq!((plan.count, plan.extended_count), (3, 3));
            assert_eq!(increments_of(&plan), [1e3, 1e3, 500.0]);
        }
        // A horizon of whole increments: the increments of the run whose horizon is the extended one.
        let extended = IncrementPlan::of(&traffic(3_000.0, Some(5_000.0), Increments::Months(1)));
        let longer = IncrementPlan::of(&traffic(5_000.0, None, Increments::Months(1)));
        assert_eq!(increments_of(&extended), increments_of(&longer));
        // Equal increments: the extension keeps their length (horizon / count).
        let plan = IncrementPlan::of(&traffic(1_000.0, Some(1_650.0), Increments::Count(4)));
        assert_eq!(increments_of(&plan), [250.0, 250.0, 250.0, 250.0, 250.0, 250.0, 150.0]);
    }

    #[test]
    fn slices_average_months_and_merge_without_ageing() {
        let mut c = config(LoadMode::Static, 1, 1.0, false);
        c.climate = Climate {
            air_max_c: 18.0,
            air_min_c: 4.0,
            warmest_month: 7,
            increment_temperature: IncrementTemperature::PerMonth,
        };
        // 1.5 months from the start of January: 2/3 of the passes in January, 1/3 in February.
        let s = slices(&c, 0.0, 1.5, 300.0);
        assert_eq!(s.len(), 2);
        assert!((s[0].passes - 200.0).abs() < 1e-9 && (s[1].passes - 100.0).abs() < 1e-9);
        assert!((s[0].air_c - 4.0).abs() < 1e-12);
        // A whole year without ageing: 12 distinct temperatures? cos is symmetric about July, so
        // months equally far from July share a temperature and merge: 7 slices.
        let s = slices(&c, 0.0, 12.0, 1200.0);
        assert_eq!(s.len(), 7);
        assert!((s.iter().map(|x| x.passes).sum::<f64>() - 1200.0).abs() < 1e-9);
    }

    #[test]
    fn averaged_increment_temperature_is_the_mean_of_its_months() {
        // A 3-month increment, March–May, with ageing on (so per-month slices never merge).
        let mut c = config(LoadMode::Static, 1, 1.0, false);
        c.asphalt.ageing_lambda = Some(1.65e-3);
        c.climate = Climate {
            air_max_c: 18.0,
            air_min_c: 4.0,
            warmest_month: 7,
            increment_temperature: IncrementTemperature::PerMonth,
        };
        // Eq 1 by hand: T(U) = 11 + 7 cos((U − 7)π/6) for U = 3, 4, 5: 7.5, 11, 14.5.
        let by_hand = [
            11.0 + 7.0 * (-4.0 * PI / 6.0).cos(),
            11.0 + 7.0 * (-3.0 * PI / 6.0).cos(),
            11.0 + 7.0 * (-2.0 * PI / 6.0).cos(),
        ];
        let per_month = slices(&c, 2.0, 5.0, 300.0);
        assert_eq!(per_month.len(), 3);
        for (sl, t) in per_month.iter().zip(by_hand) {
            assert!((sl.air_c - t).abs() < 1e-12 && (sl.passes - 100.0).abs() < 1e-9);
        }
        assert!((per_month[1].hours - 3.5 * HOURS_PER_MONTH).abs() < 1e-9);
        c.climate.increment_temperature = IncrementTemperature::Averaged;
        let avg = slices(&c, 2.0, 5.0, 300.0);
        assert_eq!(avg.len(), 1);
        assert!((avg[0].air_c - (7.5 + 11.0 + 14.5) / 3.0).abs() < 1e-12, "{}", avg[0].air_c);
        assert!((avg[0].passes - 300.0).abs() < 1e-12);
        assert!((avg[0].hours - 3.5 * HOURS_PER_MONTH).abs() < 1e-9);
        // One calendar month: both readings give the same temperature.
        let one = slices(&c, 6.0, 7.0, 100.0);
        c.climate.increment_temperature = IncrementTemperature::PerMonth;
        let one_pm = slices(&c, 6.0, 7.0, 100.0);
        assert_eq!(one.len(), 1);
        assert_eq!(one_pm.len(), 1);
        assert!((one[0].air_c - one_pm[0].air_c).abs() < 1e-12 && (one[0].hours - one_pm[0].hours).abs() < 1e-9);
    }
}
