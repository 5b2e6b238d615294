//! Layered-elastic primary response, influence functions and tables.
//!
//! * [`solver`]: the axisymmetric multilayer (Burmister) solver — fully bonded layers on a
//!   half-space or a rigid base, uniform circular loads, superposition of circles, work counters.
//! * [`special`]: Gauss–Legendre rule, Bessel J0/J1 (libm, plus Hankel's expansion for large
//!   arguments), elliptic integrals, the closed-form surface integrals of a circular load.
//! * [`influence`]: influence functions along the wheel path per newton of wheel force —
//!   longitudinal strain at the bottom of the asphalt, vertical compressive strain at the top of
//!   the subgrade, and λ·I_v (viscous surface-deflection rate × asphalt viscosity).
//! * [`request`]: the `wlppm response` JSON contract (docs/model.md §5), with field-path errors.
//! * [`table`]: [`InfluenceTable`], those functions on a (thickness × log modulus) grid, built once
//!   per study (rayon), interpolated by bicubic splines, shared read-only across threads.
//!
//! Units and signs (crate level): m, MPa, N, s; tension positive; z and u_z positive downward.
//! Influence functions are stored as halves: `values[k]` applies at offsets ±k·dx.

pub mod influence;
pub mod request;
pub mod solver;
pub mod special;
pub mod table;

pub use influence::{InfluenceFunctions, InfluenceSetup, ViscousMethod};
pub use solver::{
    AxisymmetricResponse, Base, CartesianResponse, CircularLoad, FieldPoint, Layer, PlacedLoad, Point, Quadrature,
    Solution, Structure, Work,
};
pub use table::{InfluenceTable, TableSpec};
