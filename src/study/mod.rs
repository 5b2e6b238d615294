//! Study engine: study file → plan (realizations, seeds) → parallel run → store → aggregate.

pub mod key;

pub use key::RealizationKey;
