//! Road surface and asphalt thickness profiles (Eq 3, Eq 17), IRI, sub-sections and levels.
