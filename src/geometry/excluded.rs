//! Excluded-volume surfaces (THEORY.md §4).
