//! Free flight between contacts, written once for both engines (model contract in
//! [`crate::dem`]): `x(t) = x₀ + v t` wrapped into the periodic box, and for a rod with
//! `ω ⊥ u` the axis turns about the fixed `ω̂`:
//! `u(t) = u₀ cos(|ω| t) + (ω̂ × u₀) sin(|ω| t)` (Rodrigues' formula; the `ω̂ (ω̂·u₀)`
//! term vanishes for `ω ⊥ u` and is kept for round-off). Lengths in `d`, times in
//! `d √(m/T(0))`.

use crate::dem::contact::{cross, dot};

/// The axis `u` turned about `ω̂` by the angle `|ω| h` (Rodrigues), renormalised.
#[inline(always)]
pub fn rotate(u: [f64; 3], w: [f64; 3], h: f64) -> [f64; 3] {
    let wn = dot(w, w).sqrt();
    let phi = wn * h;
    if phi == 0.0 {
        return u;
    }
    let k = [w[0] / wn, w[1] / wn, w[2] / wn];
    let (s, c) = phi.sin_cos();
    let kxu = cross(k, u);
    let ku = dot(k, u) * (1.0 - c);
    let r = [
        u[0] * c + kxu[0] * s + k[0] * ku,
        u[1] * c + kxu[1] * s + k[1] * ku,
        u[2] * c + kxu[2] * s + k[2] * ku,
    ];
    let n = dot(r, r).sqrt();
    [r[0] / n, r[1] / n, r[2] / n]
}

/// `ω ← ω − (ω·u) u`: removes the (round-off) spin about the axis.
#[inline(always)]
pub fn project_perp(w: &mut [f64; 3], u: [f64; 3]) {
    let p = dot(*w, u);
    w[0] -= p * u[0];
    w[1] -= p * u[1];
    w[2] -= p * u[2];
}

/// Wrap a centre that moved less than one box side back into `[0, B)³`.
#[inline(always)]
pub fn wrap(x: &mut [f64; 3], b: f64) {
    for c in x.iter_mut() {
        if *c >= b {
            *c -= b;
        } else if *c < 0.0 {
            *c += b;
        }
    }
}
