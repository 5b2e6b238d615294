//! Climate: monthly air temperature (Eq 1), effective asphalt temperature (Eq 2), ageing clock.
