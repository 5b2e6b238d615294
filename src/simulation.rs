//! simulation (not yet implemented).
