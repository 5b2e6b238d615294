//! Quarter-car vehicles and fleets: dynamic tyre forces over a road profile (paper, "Dynamic
//! vehicle simulation", "Spatial repeatability", Appendix; docs/model.md §2 "Vehicles", "Tyres and
//! response points", "One increment").
//!
//! - [`quarter_car`]: the linear two-degree-of-freedom quarter-car (paper Figure 2), its steel and
//!   air parameter sets, natural modes (eigenvalues of the system matrix) and analytic frequency
//!   response.
//! - [`simulate`]: the time integration over a sampled profile at constant speed — exact
//!   state-transition discretisation for a piecewise-linear road, wheel lift-off located on the
//!   exact trajectory, a static-load mode — prepared once per (car, speed, dx) and run in a hot
//!   loop with a reusable output buffer.
//! - [`fleet`]: vehicles (suspension, speed, traffic share, tyre) and fleets, with the simplified
//!   case and minor-road defaults.
//! - [`tyre`]: contact geometry of the wheel (how its force is spread over contact circles).
//! - [`pitch_plane`]: linear pitch-plane models of rigid and articulated multi-axle vehicles
//!   (bodies with bounce and pitch, fifth-wheel pin, independent and load-sharing axle groups),
//!   their static axle loads, modes and frequency response; [`pitch_plane_sim`] integrates them
//!   exactly with lift-off per axle (by fixed-step RK4 when an axle has [`leaf_friction`], the
//!   optional Coulomb friction of leaf springs); [`articulated`] holds the documented 5-axle
//!   tractor–semitrailer parameter sets (steel and air); [`modes`] names a vehicle's natural
//!   modes (frequencies, damping ratios, body/axle/relative); [`repeatability`] measures how alike a
//!   fleet's axles load the same spots (corresponding axles' force correlation, aggregate force).
//!
//! Vehicle states and road elevations are positive **up** (the road profile's convention); the
//! tyre force is a compression, positive, in N. The static wheel load uses
//! g = [`GRAVITY_M_PER_S2`] = 9.81 m/s².

pub mod articulated;
pub mod fleet;
pub mod leaf_friction;
pub mod modes;
pub mod pitch_plane;
pub mod pitch_plane_sim;
pub mod quarter_car;
pub mod repeatability;
pub mod simulate;
pub mod tyre;

pub use fleet::{ArticulatedVehicle, Fleet, Vehicle};
pub use leaf_friction::LeafFriction;
pub use pitch_plane::{Arrangement, Assembly, AxleGroup, Body, Coupling, FrictionElement, PitchPlaneVehicle};
pub use pitch_plane_sim::{AxleForces, PitchPlaneSim};
pub use quarter_car::{FrequencyResponse, NaturalMode, NaturalModes, QuarterCar, GRAVITY_M_PER_S2};
pub use simulate::{LoadMode, QuarterCarSim, RunStats, Trace, VehicleState};
pub use tyre::{ContactCircle, Tyre};
