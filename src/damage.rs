//! damage (not yet implemented).
