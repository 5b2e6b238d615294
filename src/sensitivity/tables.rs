//! The sensitivity study's Parquet tables (declared once: schema, writer and reader).

use crate::store::column::table;

table! {
    /// `design`: one row per design point and factor.
    DesignRow = "design" {
        /// Design point (0-based; its results are in `points/pNNNNN`).
        point: u32 [""],
        /// Factor name.
        factor: String [""],
        /// The factor's value when it is a number (in the field's unit); null for a choice or switch.
        value: Option<f64> [""],
        /// The value as written in the point's study file.
        label: String [""],
        /// Unit coordinate of the design (null for a one-at-a-time base taken from the file).
        unit_coordinate: Option<f64> [""],
    }
}

table! {
    /// `point_summary`: per design point, case and output, statistics over the replicates.
    PointSummaryRow = "point_summary" {
        /// Design point.
        point: u32 [""],
        /// Case name.
        case: String [""],
        /// Quantity of interest.
        output: String [""],
        /// Replicates run.
        replicates: u32 [""],
        /// Replicates where the output is defined.
        defined: u32 [""],
        /// Mean over the defined replicates.
        mean: Option<f64> [""],
        /// Median over the defined replicates.
        median: Option<f64> [""],
        /// Standard deviation (n − 1) over the defined replicates.
        sd: Option<f64> [""],
    }
}

table! {
    /// `sensitivity`: one row per (output, case, factor, index).
    SensitivityRow = "sensitivity" {
        /// Quantity of interest.
        output: String [""],
        /// Case name.
        case: String [""],
        /// Factor name, or "(replicate)" for the replicate-randomness share.
        factor: String [""],
        /// mu, mu_star, sigma (Morris); S1, ST (Sobol'); oat_low, oat_high (one-at-a-time); main_effect_range (grid); replicate_share.
        index: String [""],
        /// The estimate (in the output's unit for Morris, one-at-a-time and grid; a fraction for S1, ST and the share).
        value: Option<f64> [""],
        /// Lower end of the 95 % bootstrap interval.
        ci_low: Option<f64> [""],
        /// Upper end of the 95 % bootstrap interval.
        ci_high: Option<f64> [""],
    }
}
