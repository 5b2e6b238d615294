//! Layered-elastic primary response, influence functions and tables.
//!
//! * [`solver`]: the axisymmetric multilayer (Burmister) solver — fully bonded layers on a
//!   half-space or a rigid base, uniform circular loads, superposition of circles.
//! * [`special`]: Gauss–Legendre rule, Bessel J0/J1 (libm), elliptic integrals, the closed-form
//!   surface integrals of a circular load.
//!
//! Units and signs (crate level): m, MPa, N; tension positive; z and u_z positive downward.

pub mod solver;
pub mod special;

pub use solver::{
    AxisymmetricResponse, Base, CartesianResponse, CircularLoad, FieldPoint, Layer, PlacedLoad, Point, Quadrature,
    Solution, Structure, Work,
};
