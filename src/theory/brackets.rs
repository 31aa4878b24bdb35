//! The brackets `⟨Φ⟩_XY` of Eq. (12) — orientation averages of `∫ Φ dS` over the
//! excluded-volume surfaces (theory notes [§4](crate::theory::notes::excluded_surfaces)) — dispatched to either evaluator.

use super::sampling::{self, Sampler};
use super::{Estimate, reference};
use crate::geometry::Rod;
use std::f64::consts::PI;

/// How to evaluate a bracket.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Deterministic nested quadrature to the given relative tolerance.
    Quadrature {
        /// Relative error target.
        rel_tol: f64,
    },
    /// Monte Carlo with `samples` points per bracket.
    Sampling {
        /// The estimator.
        sampler: Sampler,
        /// Points per bracket.
        samples: u64,
        /// Seed of the random streams.
        seed: u64,
    },
}

impl Method {
    /// Short name for output: `quadrature` or `sampling:<estimator>`.
    pub fn name(&self) -> String {
        match self {
            Method::Quadrature { .. } => "quadrature".into(),
            Method::Sampling { sampler, .. } => {
                format!("sampling:{}", format!("{sampler:?}").to_lowercase())
            }
        }
    }
}

/// `⟨Φ⟩_RR` for an integrand of `X = a₁² + a₂²` (units of `d²` × units of `Φ`).
pub fn rr<F: Fn(f64) -> f64 + Sync>(rod: &Rod, phi: F, method: Method) -> Estimate {
    match method {
        Method::Quadrature { rel_tol } => reference::bracket_rr(rod, phi, rel_tol),
        Method::Sampling {
            sampler,
            samples,
            seed,
        } => sampling::bracket_rr(rod, phi, samples, seed, sampler),
    }
}

/// `⟨Φ⟩_RS` for an integrand of `a₁²` (units of `d²` × units of `Φ`).
pub fn rs<F: Fn(f64) -> f64 + Sync>(rod: &Rod, phi: F, method: Method) -> Estimate {
    match method {
        Method::Quadrature { rel_tol } => reference::bracket_rs(rod, phi, rel_tol),
        Method::Sampling {
            sampler,
            samples,
            seed,
        } => sampling::bracket_rs(rod, phi, samples, seed, sampler),
    }
}

/// `⟨1⟩_SS = 4π (2σ)² = 4π d²` (theory notes [§4](crate::theory::notes::excluded_surfaces)): the sphere–sphere excluded area. Exact.
pub fn ss() -> f64 {
    4.0 * PI * crate::units::SPHERE_DIAMETER.powi(2)
}
