//! # haff
//!
//! Kinetic theory of the homogeneous cooling of dilute gases of frictionless spheres
//! and spherocylinders ("rods"), after Hidalgo, Serero & Pöschel, *Phys. Fluids* **28**,
//! 073301 (2016), with the corrections of `THEORY.md`.
//!
//! Dependencies point one way: `theory → geometry`, `dem → geometry`,
//! `calibrate → theory, dem`, `cli → everything`. Nothing below `cli` prints.
//!
//! Units: see [`units`].

pub mod calibrate;
pub mod cli;
pub mod dem;
pub mod error;
pub mod geometry;
pub mod io;
pub mod plot;
pub mod table;
pub mod theory;
pub mod units;

pub use error::{HaffError, Result};
