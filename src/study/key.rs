//! Realization keys: the coordinates of one WLPPM instance inside a study.

use serde::{Deserialize, Serialize};

/// The coordinates of one realization: (case, subgrade law, fleet, replicate).
///
/// The cases of one (law, fleet, replicate) share their random surface profile and thickness
/// field (common random numbers): those depend only on `replicate`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RealizationKey {
    /// Case name (the paper's are "0"–"3").
    pub case: String,
    /// Subgrade rut exponent L2 of Eq 15.
    pub l2: f64,
    /// Subgrade rut constant L1 of Eq 15 (mm) paired with `l2`.
    pub l1_mm: f64,
    /// Fleet name.
    pub fleet: String,
    /// Replicate number, 0-based.
    pub replicate: u32,
}

impl RealizationKey {
    /// A stable, human-readable identifier, e.g. `case=3/l2=3.5/fleet=minor-road/rep=0007`.
    /// `l2` is printed with Rust's shortest round-trip float formatting.
    pub fn id(&self) -> String {
        format!("case={}/l2={}/fleet={}/rep={:04}", self.case, self.l2, self.fleet, self.replicate)
    }
}
