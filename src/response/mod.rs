//! Layered-elastic primary response, influence functions and tables.
