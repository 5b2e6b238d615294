//! Quarter-car vehicles and fleets: dynamic tyre forces over a road profile.

pub mod tyre;

pub use tyre::{ContactCircle, Tyre};
