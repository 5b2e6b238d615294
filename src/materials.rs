//! Materials: bitumen and mix stiffness and viscosity (Eq 4–9, 11, 13, 14).
