//! Deterministic reference evaluator: nested double-exponential quadrature (the
//! `quadrature` crate) over the reduced coordinates of each excluded-surface piece
//! (`crate::geometry::excluded`), and the closed form of `D_RS` (theory notes [§5](crate::theory::notes::cooling)).
//!
//! The integrands are analytic on each piece (polynomials in the reduced coordinates
//! composed with an analytic `Φ`), so the double-exponential rule converges
//! exponentially; the error estimate is the rule's own (the difference of the last two
//! levels), propagated through the nesting as `ε_outer + max ε_inner` per piece and
//! summed over pieces weighted by their areas.

use super::Estimate;
use crate::geometry::Rod;
use crate::geometry::excluded::{RrPiece, RrSurface, RsPiece, RsSurface};
use std::cell::Cell;
use std::f64::consts::PI;

/// `∫₀¹∫₀¹ g(w₁, w₂) dw₂ dw₁` by nested double-exponential quadrature to absolute error
/// `tol`, with its error estimate.
pub fn integrate_unit_square<G: Fn(f64, f64) -> f64>(g: G, tol: f64) -> Estimate {
    let inner_err = Cell::new(0.0_f64);
    let outer = quadrature::integrate(
        |w1| {
            let inner = quadrature::integrate(|w2| g(w1, w2), 0.0, 1.0, 0.25 * tol);
            inner_err.set(inner_err.get().max(inner.error_estimate));
            inner.integral
        },
        0.0,
        1.0,
        0.5 * tol,
    );
    Estimate::new(
        outer.integral,
        outer.error_estimate + inner_err.get() + ROUNDOFF * outer.integral.abs(),
    )
}

/// Relative round-off floor of the `quadrature` crate's double-exponential rule, which its
/// own estimate (a difference of levels) cannot see: measured on constant and polynomial
/// integrands, its result is off by up to 3.3e-14 relative at the finest level (tabulated
/// weights); nesting two rules doubles that, and 1e-13 keeps a 1.5× margin.
const ROUNDOFF: f64 = 1e-13;

/// `∫₀¹ g(w) dw` by double-exponential quadrature to absolute error `tol`.
pub fn integrate_unit_interval<G: Fn(f64) -> f64>(g: G, tol: f64) -> Estimate {
    let o = quadrature::integrate(g, 0.0, 1.0, tol);
    Estimate::new(o.integral, o.error_estimate + ROUNDOFF * o.integral.abs())
}

/// `⟨Φ⟩_RR = Σ_pieces A_piece ∫₀¹∫₀¹ Φ(X(w₁, w₂)) dw₁ dw₂` (theory notes [§4](crate::theory::notes::excluded_surfaces); units of `d²`
/// times those of `Φ`) to an absolute error about `rel_tol · max(|Φ(0)|, |Φ(2L²)|)` per unit area.
pub fn bracket_rr<F: Fn(f64) -> f64>(rod: &Rod, phi: F, rel_tol: f64) -> Estimate {
    let surf = RrSurface::new(*rod);
    // the integrand's scale: Φ is monotone in X on [0, 2L²] for every integrand of Eq. (12)
    let scale = phi(0.0)
        .abs()
        .max(phi(2.0 * rod.half_length().powi(2)).abs())
        .max(1e-300);
    let mut total = Estimate::exact(0.0);
    for piece in RrPiece::ALL {
        let area = surf.piece_area(piece);
        if area == 0.0 {
            continue; // ξ = 1: faces and edges have no area
        }
        let e = integrate_unit_square(|w1, w2| phi(surf.lever_sum(piece, w1, w2)), rel_tol * scale);
        total.value += area * e.value;
        total.error += area * e.error;
    }
    total
}

/// `⟨Φ⟩_RS = 2π R l ∫₀¹ Φ(λ w²) dw + 4π R² ∫₀¹ Φ(λ(1 − w²)) dw` (theory notes [§4](crate::theory::notes::excluded_surfaces)).
pub fn bracket_rs<F: Fn(f64) -> f64>(rod: &Rod, phi: F, rel_tol: f64) -> Estimate {
    let surf = RsSurface::new(*rod);
    let scale = phi(0.0)
        .abs()
        .max(phi(rod.half_length().powi(2)).abs())
        .max(1e-300);
    let mut total = Estimate::exact(0.0);
    for piece in RsPiece::ALL {
        let area = surf.piece_area(piece);
        if area == 0.0 {
            continue;
        }
        let e = integrate_unit_interval(|w| phi(surf.lever(piece, w)), rel_tol * scale);
        total.value += area * e.value;
        total.error += area * e.error;
    }
    total
}

/// Closed form of `D_RS = ⟨√(1 + k a₁²)⟩_RS`, `k = m/(2I)` (Eq. 15; theory notes [§5](crate::theory::notes::cooling)), units `d²`:
///
/// `D_RS = 4π R · ½[L √(1 + kL²) + asinh(√k L)/√k] + 4π R² · [½ + (1 + A) atan(√A) / (2√A)]`,
/// with `A = k L²`, `R = r + σ`. The paper fits this number to simulations; it is elementary.
pub fn d_rs_closed_form(rod: &Rod) -> f64 {
    let k = rod.k();
    let lh = rod.half_length();
    let rr = rod.rs_contact_radius();
    let sk = k.sqrt();
    let cyl = 0.5 * (lh * (1.0 + k * lh * lh).sqrt() + (sk * lh).asinh() / sk);
    let a = k * lh * lh;
    // atan(√A)/√A → 1 as A → 0 without cancellation
    let ratio = if a > 0.0 {
        a.sqrt().atan() / a.sqrt()
    } else {
        1.0
    };
    let cap = 0.5 + 0.5 * (1.0 + a) * ratio;
    4.0 * PI * rr * cyl + 4.0 * PI * rr * rr * cap
}
