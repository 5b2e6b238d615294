//! Climate: monthly air temperature (Eq 1), effective asphalt temperature (Eq 2) and the
//! ageing clock used by Eq 8.
//!
//! Months are counted from the start of the simulation, which starts on 1 January: month index
//! `k = 0, 1, 2, …` is calendar month `U = (k mod 12) + 1` of the paper's Eq 1 (U = 1 January,
//! U0 = 7 July, the warmest month by default). An increment longer than a month either averages
//! the monthly temperatures it spans (the paper's rule, "Temperature of the asphalt layer") or
//! evaluates each month separately: [`IncrementTemperature`].
//!
//! Eq 2 is the empirical relation of the paper's reference \[9\] between mean air temperature
//! (°C) and the effective temperature of an asphalt layer of thickness `h` (mm).

use serde::{Deserialize, Serialize};

/// Hours in a mean Gregorian year (365.2425 d × 24 h).
pub const HOURS_PER_YEAR: f64 = 365.2425 * 24.0;
/// Hours in a mean month (one twelfth of a year): the ageing clock's unit step.
pub const HOURS_PER_MONTH: f64 = HOURS_PER_YEAR / 12.0;

/// The sinusoidal monthly air-temperature climate of Eq 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Climate {
    /// Highest monthly mean air temperature of the year, T_air^max (°C).
    pub air_max_c: f64,
    /// Lowest monthly mean air temperature of the year, T_air^min (°C).
    pub air_min_c: f64,
    /// Calendar month (1–12) of the highest temperature, U0 (paper: July, 7).
    #[serde(default = "default_warmest_month")]
    pub warmest_month: u32,
    /// How an increment spanning several months is given its temperature.
    #[serde(default)]
    pub increment_temperature: IncrementTemperature,
}

/// The air temperature of an increment longer than a month.
///
/// The paper ("Temperature of the asphalt layer"): "for simulation time increments of longer than
/// 1 month, the air temperature was determined by averaging the appropriate monthly temperatures
/// together". `averaged` is that rule: one temperature, the time-weighted mean of the Eq 1 monthly
/// values the increment spans, and one material state at the increment's mid-time for all its
/// passes. `per-month` evaluates each calendar month (or part) of the increment separately with
/// its own temperature and age and sums the damage — more resolution than the paper used. For
/// 1-month increments aligned with the calendar the two agree (to rounding).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum IncrementTemperature {
    /// Each month of an increment separately.
    PerMonth,
    /// One temperature per increment: the mean of its months (the paper's rule; default).
    #[default]
    Averaged,
}

impl IncrementTemperature {
    /// The study-file spelling.
    pub fn as_str(&self) -> &'static str {
        match self {
            IncrementTemperature::PerMonth => "per-month",
            IncrementTemperature::Averaged => "averaged",
        }
    }
}

fn default_warmest_month() -> u32 {
    7
}

impl Climate {
    /// A constant climate (T_max = T_min), as in the paper's simplified case study.
    pub fn constant(air_c: f64) -> Self {
        Climate {
            air_max_c: air_c,
            air_min_c: air_c,
            warmest_month: 7,
            increment_temperature: IncrementTemperature::Averaged,
        }
    }

    /// Eq 1: monthly mean air temperature (°C) of calendar month `u` (1 = January).
    pub fn air_temperature_of_calendar_month(&self, u: u32) -> f64 {
        let mean = 0.5 * (self.air_max_c + self.air_min_c);
        let amp = 0.5 * (self.air_max_c - self.air_min_c);
        let phase = (f64::from(u) - f64::from(self.warmest_month)) * std::f64::consts::PI / 6.0;
        mean + amp * phase.cos()
    }

    /// Eq 1 for simulation month index `k` (0 = the January in which the simulation starts).
    pub fn air_temperature(&self, month_index: u64) -> f64 {
        self.air_temperature_of_calendar_month((month_index % 12) as u32 + 1)
    }

    /// Mean of the monthly air temperatures over months `first ..first + count` (the paper's rule
    /// for increments longer than one month). `count = 0` is treated as one month.
    pub fn mean_air_temperature(&self, first_month: u64, count: u64) -> f64 {
        let n = count.max(1);
        (first_month..first_month + n).map(|k| self.air_temperature(k)).sum::<f64>() / n as f64
    }

    /// Time-weighted mean air temperature over months [t0, t1) of the simulation (fractional
    /// months allowed; each calendar month contributes its Eq 1 value for the time it covers).
    pub fn mean_air_temperature_between(&self, t0_months: f64, t1_months: f64) -> f64 {
        // Written so that a NaN bound also takes the single-month branch.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(t1_months > t0_months) {
            return self.air_temperature(t0_months.max(0.0).floor() as u64);
        }
        let mut sum = 0.0;
        let mut t = t0_months;
        while t < t1_months - 1e-12 {
            let month = t.floor();
            let end = (month + 1.0).min(t1_months);
            sum += self.air_temperature(month as u64) * (end - t);
            t = end;
        }
        sum / (t1_months - t0_months)
    }

    /// Checks the fields; returns (field, problem) pairs for every violation.
    pub fn problems(&self) -> Vec<(&'static str, String)> {
        let mut out = Vec::new();
        for (name, v) in [("air_max_c", self.air_max_c), ("air_min_c", self.air_min_c)] {
            if !v.is_finite() || !(-60.0..=60.0).contains(&v) {
                out.push((name, format!("must be a temperature in −60 … 60 °C, got {v}")));
            }
        }
        if self.air_max_c < self.air_min_c {
            out.push(("air_max_c", format!("must be ≥ air_min_c ({}), got {}", self.air_min_c, self.air_max_c)));
        }
        if !(1..=12).contains(&self.warmest_month) {
            out.push(("warmest_month", format!("must be a month number 1–12, got {}", self.warmest_month)));
        }
        out
    }
}

/// Eq 2: effective asphalt-layer temperature (°C) from mean air temperature `t_air` (°C) and
/// asphalt thickness `h_mm` (mm).
pub fn asphalt_temperature(t_air: f64, h_mm: f64) -> f64 {
    let d = h_mm + 304.8;
    t_air * (1.0 + 76.2 / d) - 84.7 / d + 3.3
}

/// Ageing clock for Eq 8: hours since construction at the middle of simulation month `k`
/// (the month's temperatures and properties are taken as representative of its midpoint).
pub fn hours_at_mid_month(month_index: u64) -> f64 {
    (month_index as f64 + 0.5) * HOURS_PER_MONTH
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn eq1_extremes_at_warmest_and_coldest_month() {
        let c = Climate {
            air_max_c: 18.0,
            air_min_c: 4.0,
            warmest_month: 7,
            increment_temperature: IncrementTemperature::PerMonth,
        };
        assert_abs_diff_eq!(c.air_temperature_of_calendar_month(7), 18.0, epsilon = 1e-12);
        assert_abs_diff_eq!(c.air_temperature_of_calendar_month(1), 4.0, epsilon = 1e-12);
        // cos(±π/2) = 0 three months either side of the peak: the annual mean.
        assert_abs_diff_eq!(c.air_temperature_of_calendar_month(4), 11.0, epsilon = 1e-12);
        assert_abs_diff_eq!(c.air_temperature_of_calendar_month(10), 11.0, epsilon = 1e-12);
        // Month index 0 is January, 12 is January again.
        assert_abs_diff_eq!(c.air_temperature(0), 4.0, epsilon = 1e-12);
        assert_abs_diff_eq!(c.air_temperature(12), 4.0, epsilon = 1e-12);
    }

    #[test]
    fn eq1_annual_mean_is_midpoint() {
        let c = Climate {
            air_max_c: 18.0,
            air_min_c: 4.0,
            warmest_month: 7,
            increment_temperature: IncrementTemperature::PerMonth,
        };
        assert_abs_diff_eq!(c.mean_air_temperature(0, 12), 11.0, epsilon = 1e-12);
        assert_abs_diff_eq!(c.mean_air_temperature(5, 24), 11.0, epsilon = 1e-12);
        // A two-month increment averages June and July: (18 + 11 + 7·cos(π/6))/2.
        let expect = 0.5 * (18.0 + 11.0 + 7.0 * (std::f64::consts::PI / 6.0).cos());
        assert_abs_diff_eq!(c.mean_air_temperature(5, 2), expect, epsilon = 1e-12);
    }

    #[test]
    fn fractional_month_means_weight_by_time() {
        let c = Climate {
            air_max_c: 18.0,
            air_min_c: 4.0,
            warmest_month: 7,
            increment_temperature: IncrementTemperature::PerMonth,
        };
        // Half of January (4 °C) and a whole February.
        let feb = c.air_temperature(1);
        assert_abs_diff_eq!(c.mean_air_temperature_between(0.5, 2.0), (0.5 * 4.0 + feb) / 1.5, epsilon = 1e-12);
        assert_abs_diff_eq!(c.mean_air_temperature_between(0.0, 12.0), 11.0, epsilon = 1e-12);
    }

    #[test]
    fn eq2_matches_design_check_value() {
        // docs/model.md §2: air 10 °C in 250 mm asphalt → 14.52 °C.
        assert_abs_diff_eq!(asphalt_temperature(10.0, 250.0), 14.52, epsilon = 0.005);
        // Hand evaluation: 10·(1 + 76.2/554.8) − 84.7/554.8 + 3.3.
        let d = 554.8;
        assert_abs_diff_eq!(
            asphalt_temperature(10.0, 250.0),
            10.0 * (1.0 + 76.2 / d) - 84.7 / d + 3.3,
            epsilon = 1e-12
        );
    }

    #[test]
    fn ageing_clock_counts_hours() {
        assert_abs_diff_eq!(hours_at_mid_month(0), 365.2425 * 24.0 / 24.0, epsilon = 1e-9);
        assert_abs_diff_eq!(hours_at_mid_month(11) + HOURS_PER_MONTH / 2.0, HOURS_PER_YEAR, epsilon = 1e-9);
    }

    #[test]
    fn problems_are_reported() {
        let bad = Climate {
            air_max_c: 3.0,
            air_min_c: f64::NAN,
            warmest_month: 13,
            increment_temperature: IncrementTemperature::PerMonth,
        };
        let p = bad.problems();
        assert!(p.iter().any(|(f, _)| *f == "air_min_c"));
        assert!(p.iter().any(|(f, _)| *f == "warmest_month"));
        assert!(Climate::constant(10.0).problems().is_empty());
    }
}
