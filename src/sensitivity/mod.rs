//! Sensitivity studies: factors on study-file paths, designs, and the estimators that turn a
//! design's outputs into Morris and Sobol' indices.
//!
//! The layer sits between the study engine and the aggregator:
//!
//! ```text
//! study file + [sensitivity] ─► factors (paths, distributions, levels) ─► design (unit points)
//!   ─► one study plan per design point (the study tree with the factors' values, validated by
//!      study::spec like any study file) ─► study::run (pool, shards, resume, Parquet store)
//!   ─► per-point quantities of interest ─► estimate (indices, CIs, replicate share) ─► report
//! ```
//!
//! The designs and estimators are plain functions on unit coordinates and output vectors, tested
//! on functions with known indices (Ishigami, linear) and against SALib on the same evaluations.

pub mod design;
pub mod estimate;
pub mod factors;
pub mod l1_rule;
pub mod qoi;
pub mod report;
pub mod study;
pub mod tables;
