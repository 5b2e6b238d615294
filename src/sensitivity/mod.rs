//! Sensitivity studies: factors on study-file paths, designs, and the estimators that turn a
//! design's outputs into Morris and Sobol' indices and the realization's share of the variance.
//!
//! The layer sits between the study engine and the aggregator:
//!
//! ```text
//! study file + [sensitivity] ─► factors (paths, distributions, levels, groups) ─► design (unit
//!   points) ─► one study plan per design point (the study tree with the factors' values,
//!   validated by study::spec like any study file) ─► study::run (pool, shards, resume, Parquet
//!   store) ─► per-point, per-replicate quantities (qoi: known, censored or missing)
//!   ─► analysis: realization shares (variance), Morris (estimate), Sobol' with noise correction
//!   and convergence (sobol) ─► report
//! ```
//!
//! The model is stochastic: every point runs the same R replicates (common random numbers), so
//! every output is a P × R crossed table. The designs and estimators are plain functions on unit
//! coordinates and such tables, tested on functions with known indices (Ishigami, linear,
//! additive groups, noisy and crossed synthetic models) and against SALib on the same
//! evaluations.

pub mod analysis;
pub mod design;
pub mod estimate;
pub mod factors;
pub mod l1_rule;
pub mod qoi;
pub mod report;
pub mod sobol;
pub mod study;
pub mod tables;
pub mod target;
pub mod variance;
