//! The robot binary library (see main.rs).
