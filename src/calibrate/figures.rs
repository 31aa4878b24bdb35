//! Figures from the tables and runs.
