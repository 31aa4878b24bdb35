//! Closest points of two line segments ("core segments" of spherocylinders).
//!
//! A segment is written in centred form `c + s u`, `s ∈ [−L, L]`, with a unit axis `u`
//! and half-length `L ≥ 0`; `L = 0` is a point (a sphere's centre). Lengths in `d`.
//!
//! For two segments with centre offset `D = c₂ − c₁`, the squared distance
//! `Q(s₁, s₂) = |D + s₂u₂ − s₁u₁|²` is a convex quadratic on the box
//! `[−L₁, L₁] × [−L₂, L₂]`. With `b = u₁·u₂`, `e = u₁·D`, `f = u₂·D` its unconstrained
//! minimum is `s₁ = (e − b f)/(1 − b²)`, `s₂ = (b e − f)/(1 − b²)`. On the box the minimum
//! is reached by clamping `s₁`, taking the best `s₂ = b s₁ − f` for it, and, only if that
//! leaves `[−L₂, L₂]`, clamping `s₂` and taking the best `s₁ = clamp(b s₂ + e)` for it
//! (the KKT conditions of the convex problem then hold; tested); degenerate cases are
//! handled explicitly:
//! - parallel axes (`1 − b² < PARALLEL_EPS`): the minimiser is not unique; we take the
//!   middle of the overlap of segment 2's projection with segment 1, which puts the
//!   contact point at the centre of a line contact (no spurious torque);
//! - zero-length segments: their parameter is fixed at 0.

/// Below this value of `1 − (u₁·u₂)²` the axes are treated as parallel (angle < 1e-7 rad):
/// the midpoint rule then misses the exact distance by at most `L · 1e-7`. Above it the
/// unconstrained solution is used; its round-off (relative `ε_f64/(1 − b²)` ≤ 2e-2 along
/// the nearly flat direction of `Q`) changes the distance only at second order, and the
/// stationarity `∂Q/∂s = 0` holds to round-off by construction.
pub const PARALLEL_EPS: f64 = 1e-14;

#[inline(always)]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn clamp(x: f64, h: f64) -> f64 {
    x.clamp(-h, h)
}

/// Axial coordinates `(s₁, s₂)` of the closest points `c₁ + s₁u₁` and `c₂ + s₂u₂` of two
/// segments with centre offset `d = c₂ − c₁`, unit axes `u1`, `u2` and half-lengths
/// `l1`, `l2 ≥ 0` (units of `d`). Robust for parallel, crossing and zero-length segments.
#[inline]
pub fn closest_params(d: [f64; 3], u1: [f64; 3], l1: f64, u2: [f64; 3], l2: f64) -> (f64, f64) {
    let e = dot(u1, d);
    let f = dot(u2, d);
    if l1 == 0.0 {
        return (0.0, if l2 == 0.0 { 0.0 } else { clamp(-f, l2) });
    }
    if l2 == 0.0 {
        return (clamp(e, l1), 0.0);
    }
    let b = dot(u1, u2);
    let denom = 1.0 - b * b;
    let s1 = if denom < PARALLEL_EPS {
        // Segment 2 projects onto line 1 as [e − |b| l2, e + |b| l2].
        let lo = (e - b.abs() * l2).max(-l1);
        let hi = (e + b.abs() * l2).min(l1);
        if lo <= hi {
            0.5 * (lo + hi)
        } else {
            clamp(e, l1)
        }
    } else {
        clamp((e - b * f) / denom, l1)
    };
    // Best s2 for this s1; only if it leaves its range is s1 re-optimised for the clamped
    // s2 (re-optimising an interior s2 would undo the exact stationarity in s2).
    let t2 = b * s1 - f;
    if t2 < -l2 {
        (clamp(-b * l2 + e, l1), -l2)
    } else if t2 > l2 {
        (clamp(b * l2 + e, l1), l2)
    } else {
        (s1, t2)
    }
}

/// Closest points of two segments as returned by [`segment_closest`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentPair {
    /// Axial coordinate of the closest point on segment 1 (units of `d`).
    pub s1: f64,
    /// Axial coordinate of the closest point on segment 2 (units of `d`).
    pub s2: f64,
    /// `p₂ − p₁`, from the closest point of segment 1 to that of segment 2 (units of `d`).
    pub gap: [f64; 3],
    /// `|p₂ − p₁|`, the distance of the two segments (units of `d`).
    pub dist: f64,
}

/// Closest points, separation vector and distance of two segments (see the module
/// documentation for the construction). `d = c₂ − c₁`.
#[inline]
pub fn segment_closest(d: [f64; 3], u1: [f64; 3], l1: f64, u2: [f64; 3], l2: f64) -> SegmentPair {
    let (s1, s2) = closest_params(d, u1, l1, u2, l2);
    let gap = [
        d[0] + s2 * u2[0] - s1 * u1[0],
        d[1] + s2 * u2[1] - s1 * u1[1],
        d[2] + s2 * u2[2] - s1 * u1[2],
    ];
    SegmentPair {
        s1,
        s2,
        gap,
        dist: dot(gap, gap).sqrt(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn unit(rng: &mut Xoshiro256PlusPlus) -> [f64; 3] {
        loop {
            let v: [f64; 3] = [
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            ];
            let n = dot(v, v).sqrt();
            if n > 0.1 && n < 1.0 {
                return [v[0] / n, v[1] / n, v[2] / n];
            }
        }
    }

    fn dist_at(d: [f64; 3], u1: [f64; 3], u2: [f64; 3], s1: f64, s2: f64) -> f64 {
        let g = [
            d[0] + s2 * u2[0] - s1 * u1[0],
            d[1] + s2 * u2[1] - s1 * u1[1],
            d[2] + s2 * u2[2] - s1 * u1[2],
        ];
        dot(g, g).sqrt()
    }

    /// The returned distance is the minimum over a fine grid of parameter pairs (a second,
    /// brute-force method); the grid spacing h bounds how far the grid can miss the minimum:
    /// the distance is 1-Lipschitz in each s, so the grid minimum exceeds the true one by at
    /// most h√2/2 in distance, and the routine must never exceed the grid minimum.
    #[test]
    fn matches_brute_force_minimum() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let (l1, l2) = (0.7, 0.4);
        let m = 200;
        let h1 = 2.0 * l1 / m as f64;
        let h2 = 2.0 * l2 / m as f64;
        for _ in 0..200 {
            let u1 = unit(&mut rng);
            let u2 = unit(&mut rng);
            let d = [
                rng.random_range(-1.5..1.5),
                rng.random_range(-1.5..1.5),
                rng.random_range(-1.5..1.5),
            ];
            let p = segment_closest(d, u1, l1, u2, l2);
            let mut best = f64::INFINITY;
            for a in 0..=m {
                for b in 0..=m {
                    best = best.min(dist_at(d, u1, u2, -l1 + a as f64 * h1, -l2 + b as f64 * h2));
                }
            }
            assert!(p.dist <= best + 1e-12, "routine {} > grid {}", p.dist, best);
            assert!(
                p.dist >= best - (h1 + h2),
                "routine {} far below grid {}",
                p.dist,
                best
            );
            assert!(p.s1.abs() <= l1 && p.s2.abs() <= l2);
        }
    }

    #[test]
    fn exactly_parallel_segments_take_the_middle_of_the_overlap() {
        // Two parallel segments along x, offset by (0.3, 0.5, 0): overlap of projections is
        // [−0.7 ∩ (0.3 − 0.4)…] = [−0.1, 0.7]; its middle is 0.3, and s2 = 0.3 − 0.3 = 0.
        let u = [1.0, 0.0, 0.0];
        let p = segment_closest([0.3, 0.5, 0.0], u, 0.7, u, 0.4);
        assert!((p.dist - 0.5).abs() < 1e-15);
        assert!((p.s1 - 0.3).abs() < 1e-15 && p.s2.abs() < 1e-15, "{p:?}");
        // Antiparallel: same distance and the same physical midpoint.
        let p = segment_closest([0.3, 0.5, 0.0], u, 0.7, [-1.0, 0.0, 0.0], 0.4);
        assert!((p.dist - 0.5).abs() < 1e-15 && (p.s1 - 0.3).abs() < 1e-15);
        // Parallel, no axial overlap: end to end, distance √(0.4² + 0.5²).
        let p = segment_closest([1.5, 0.5, 0.0], u, 0.7, u, 0.4);
        assert!((p.dist - (0.16f64 + 0.25).sqrt()).abs() < 1e-15 && p.s1 == 0.7 && p.s2 == -0.4);
    }

    #[test]
    fn crossing_segments_touch_at_the_crossing() {
        // Perpendicular segments crossing at (0.2, 0, 0) of segment 1 and −0.1 of segment 2.
        let p = segment_closest([0.2, 0.1, 0.0], [1.0, 0.0, 0.0], 0.7, [0.0, 1.0, 0.0], 0.4);
        assert!(
            p.dist < 1e-15 && (p.s1 - 0.2).abs() < 1e-15 && (p.s2 + 0.1).abs() < 1e-15,
            "{p:?}"
        );
        // Crossing with an offset along z: distance is the offset.
        let p = segment_closest([0.2, 0.1, 0.3], [1.0, 0.0, 0.0], 0.7, [0.0, 1.0, 0.0], 0.4);
        assert!((p.dist - 0.3).abs() < 1e-15);
    }

    #[test]
    fn zero_length_segments_are_points() {
        let u = [0.0, 0.0, 1.0];
        // point–point
        let p = segment_closest([0.3, 0.4, 0.0], u, 0.0, u, 0.0);
        assert!((p.dist - 0.5).abs() < 1e-15 && p.s1 == 0.0 && p.s2 == 0.0);
        // segment–point: the point (0.3, 0, 2) is nearest to the tip s1 = 0.7
        let p = segment_closest([0.3, 0.0, 2.0], u, 0.7, u, 0.0);
        assert!((p.s1 - 0.7).abs() < 1e-15 && (p.dist - (0.09f64 + 1.69).sqrt()).abs() < 1e-14);
        // point–segment: nearest is at s2 = −0.2 (the foot of the perpendicular)
        let p = segment_closest([0.3, 0.0, 0.2], u, 0.0, u, 0.7);
        assert!((p.s2 + 0.2).abs() < 1e-15 && (p.dist - 0.3).abs() < 1e-15);
    }

    #[test]
    fn nearly_parallel_segments_are_continuous_with_the_parallel_case() {
        // Tilt segment 2 by a tiny angle φ: the distance changes by at most L₂ φ.
        let l = 0.6;
        for &phi in &[1e-3f64, 1e-5, 1e-7, 1e-9] {
            let u2 = [phi.cos(), phi.sin(), 0.0];
            let p = segment_closest([0.1, 0.0, 0.4], [1.0, 0.0, 0.0], l, u2, l);
            assert!(
                (p.dist - 0.4).abs() <= l * phi + 1e-15,
                "phi {phi}: {}",
                p.dist
            );
        }
    }

    /// A unit vector from the cosine of its polar angle and its azimuth.
    fn unit_from(c: f64, phi: f64) -> [f64; 3] {
        let r = (1.0 - c * c).max(0.0).sqrt();
        [r * phi.cos(), r * phi.sin(), c]
    }

    /// Two axes: independent, or the second within `tilt` rad of `±u1` (the parallel and
    /// near-parallel branches, which independent draws never reach).
    fn axes() -> impl Strategy<Value = ([f64; 3], [f64; 3])> {
        let u = (-1.0..=1.0f64, 0.0..std::f64::consts::TAU).prop_map(|(c, p)| unit_from(c, p));
        let independent = (u.clone(), u.clone());
        let tilt = prop_oneof![Just(0.0), Just(1e-9), Just(1e-7), Just(1e-4)];
        let near = (u.clone(), u, tilt, proptest::bool::ANY).prop_map(|(u1, w, t, flip)| {
            let sign = if flip { -1.0 } else { 1.0 };
            let v = [
                sign * u1[0] + t * w[0],
                sign * u1[1] + t * w[1],
                sign * u1[2] + t * w[2],
            ];
            let n = dot(v, v).sqrt();
            (u1, [v[0] / n, v[1] / n, v[2] / n])
        });
        prop_oneof![independent, near]
    }

    /// A half-length: a point (0) or a segment up to 2 d.
    fn half_len() -> impl Strategy<Value = f64> {
        prop_oneof![1 => Just(0.0), 4 => 0.0..2.0f64]
    }

    proptest! {
        // 1024 cases (about 10 ms); failures are shrunk and printed, not written to a file
        // (the repository's top level is fixed).
        #![proptest_config(ProptestConfig {
            cases: 1024,
            failure_persistence: None,
            ..ProptestConfig::default()
        })]

        /// The KKT conditions of the convex problem `min Q(s₁, s₂)` on the box hold at the
        /// returned parameters: with the gap `g = D + s₂u₂ − s₁u₁`, `∂Q/∂s₁ = −2 g·u₁` and
        /// `∂Q/∂s₂ = 2 g·u₂` vanish where `sᵢ` is inside `(−Lᵢ, Lᵢ)` and point out of the box
        /// where it is at a bound. Tolerance: f64 round-off of dot products of O(1) vectors
        /// (`|D| ≤ 3√3`, `L ≤ 2`), 1e-12; in the parallel branch (`1 − b² < PARALLEL_EPS`)
        /// the midpoint of the overlap is optimal only up to the tilt `φ = |u₁ × u₂|`:
        /// `|g·uᵢ|` may be `φ (2|D| + L₁ + L₂)` more (the gradient of `Q` changes by at most
        /// `φ` times the lengths it multiplies).
        #[test]
        fn closest_points_satisfy_kkt(
            (u1, u2) in axes(),
            d in proptest::array::uniform3(-3.0..3.0f64),
            l1 in half_len(),
            l2 in half_len(),
        ) {
            let p = segment_closest(d, u1, l1, u2, l2);
            prop_assert!(p.s1.abs() <= l1 && p.s2.abs() <= l2, "{p:?} outside the box");
            let b = dot(u1, u2);
            // the tilt from |u₁ × u₂| (1 − b² loses it below φ ~ 1e-8)
            let c = [
                u1[1] * u2[2] - u1[2] * u2[1],
                u1[2] * u2[0] - u1[0] * u2[2],
                u1[0] * u2[1] - u1[1] * u2[0],
            ];
            let slack = if 1.0 - b * b < PARALLEL_EPS {
                dot(c, c).sqrt() * (2.0 * dot(d, d).sqrt() + l1 + l2)
            } else {
                0.0
            };
            let tol = 1e-12 + slack;
            // half gradients: ∂Q/∂s₁ / 2 and ∂Q/∂s₂ / 2
            let g1 = -dot(p.gap, u1);
            let g2 = dot(p.gap, u2);
            let kkt = |s: f64, h: f64, grad: f64| {
                if h == 0.0 {
                    s == 0.0
                } else if s >= h {
                    grad <= tol
                } else if s <= -h {
                    grad >= -tol
                } else {
                    grad.abs() <= tol
                }
            };
            prop_assert!(kkt(p.s1, l1, g1), "s1 = {} of ±{l1}: ∂Q/∂s1/2 = {g1:e}", p.s1);
            prop_assert!(kkt(p.s2, l2, g2), "s2 = {} of ±{l2}: ∂Q/∂s2/2 = {g2:e}", p.s2);
            prop_assert!((p.dist - dot(p.gap, p.gap).sqrt()).abs() == 0.0);
        }
    }
}
