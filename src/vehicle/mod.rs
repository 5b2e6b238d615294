//! Quarter-car vehicles and fleets.
