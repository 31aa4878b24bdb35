//! Shapes and contact geometry: the spherocylinder (rod), its equal-volume sphere,
//! and the excluded-volume surfaces of the three collision types (THEORY.md §1, §4).
//!
//! Geometry knows no thermodynamics: it returns lengths, areas, lever arms and normals.

pub mod excluded;
pub mod segment;
pub mod spherocylinder;

pub use spherocylinder::Rod;
