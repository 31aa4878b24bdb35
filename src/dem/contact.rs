//! The contact laws of the model contract ([`crate::dem`], theory notes [§3](crate::theory::notes::collisions), [§7](crate::theory::notes::simulation)), written once
//! for both engines: closest points of the core segments, overlap, normal, lever arms,
//! normal velocity and effective mass ([`geometry`], [`normal_kinematics`]); the soft law,
//! the linear spring–dashpot normal force with its torques ([`pair_force`]); and the hard
//! law, the instantaneous impulse `J = −(1 + α) μ g` ([`collision_impulse`]). Reduced units
//! (`crate::units`). The GPU twin (`gpu::twin`) and the WGSL kernel are the only other
//! copies of the soft law, by design (f32, parity-tested).

use crate::dem::scene::damping_coefficient;
use crate::dem::state::{Damping, Model, Particles};
use crate::geometry::segment::closest_params;

/// `a·b`.
#[inline(always)]
pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `a × b`.
#[inline(always)]
pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Minimum-image difference `b − a` for coordinates wrapped into `[0, B)` (units of `d`).
#[inline(always)]
pub(crate) fn min_image(a: [f64; 3], b: [f64; 3], box_len: f64) -> [f64; 3] {
    let h = 0.5 * box_len;
    let mut d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    for c in &mut d {
        if *c > h {
            *c -= box_len;
        } else if *c < -h {
            *c += box_len;
        }
    }
    d
}

/// One particle as seen by the contact law. A sphere has `half_len = 0`, `axis` and
/// `omega` unused (zero).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    /// Centre `x` (units of `d`, wrapped into the box).
    pub x: [f64; 3],
    /// Velocity `v` (units of `√(T(0)/m)`).
    pub v: [f64; 3],
    /// Unit axis `u` (rods).
    pub u: [f64; 3],
    /// Angular velocity `ω` (rods, units of `√(T(0)/m)/d`).
    pub w: [f64; 3],
    /// Half-length `L` of the core segment (0 for a sphere).
    pub half_len: f64,
    /// Contact radius `R` (`σ` or `r`).
    pub radius: f64,
    /// True for a rod (has lever arms and rotation).
    pub rod: bool,
}

impl Body {
    /// The contact body of a particle of `p` at centre `x` with velocity `v`: for a rod
    /// (`rod = true`) half-length `L`, radius `r`, axis `u` and angular velocity `w`; for a
    /// sphere `L = 0`, radius `σ`, and `u = ẑ`, `ω = 0` whatever is passed (spheres carry
    /// no rotation). The one builder of a body from a particle's state, on every engine
    /// (see also [`State::body`](crate::dem::state::State::body)).
    #[inline(always)]
    pub fn new(
        p: &Particles,
        rod: bool,
        x: [f64; 3],
        v: [f64; 3],
        u: [f64; 3],
        w: [f64; 3],
    ) -> Body {
        if rod {
            Body {
                x,
                v,
                u,
                w,
                half_len: p.rod_half_length,
                radius: p.rod_radius,
                rod: true,
            }
        } else {
            Body {
                x,
                v,
                u: [0.0, 0.0, 1.0],
                w: [0.0; 3],
                half_len: 0.0,
                radius: p.sphere_radius,
                rod: false,
            }
        }
    }
}

/// Geometry of a pair `(a, b)`: closest points `p_a = x_a + s_a u_a`, `p_b = x_b + s_b u_b`,
/// `D = p_b − p_a` (minimum image), `dist = |D|`, overlap `δ = R_a + R_b − dist`, unit
/// normal `n = D/dist` from `a` to `b`. Units of `d`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactGeometry {
    /// Axial coordinate of the closest point on `a`'s segment.
    pub s_a: f64,
    /// Axial coordinate of the closest point on `b`'s segment.
    pub s_b: f64,
    /// Distance of the two core segments.
    pub dist: f64,
    /// Overlap `δ` (positive in contact).
    pub overlap: f64,
    /// Unit normal from `a` to `b` (arbitrary if `dist = 0`).
    pub normal: [f64; 3],
    /// `p_a` relative to `x_a`: `s_a u_a`.
    pub arm_a: [f64; 3],
    /// `p_b` relative to `x_b`: `s_b u_b`.
    pub arm_b: [f64; 3],
}

/// Closest-point geometry of a pair (see [`ContactGeometry`]).
#[inline]
pub fn geometry(a: &Body, b: &Body, box_len: f64) -> ContactGeometry {
    let d = min_image(a.x, b.x, box_len);
    let (s_a, s_b) = closest_params(d, a.u, a.half_len, b.u, b.half_len);
    let arm_a = [s_a * a.u[0], s_a * a.u[1], s_a * a.u[2]];
    let arm_b = [s_b * b.u[0], s_b * b.u[1], s_b * b.u[2]];
    let g = [
        d[0] + arm_b[0] - arm_a[0],
        d[1] + arm_b[1] - arm_a[1],
        d[2] + arm_b[2] - arm_a[2],
    ];
    let dist = dot(g, g).sqrt();
    let normal = if dist > 0.0 {
        [g[0] / dist, g[1] / dist, g[2] / dist]
    } else {
        [0.0, 0.0, 1.0]
    };
    ContactGeometry {
        s_a,
        s_b,
        dist,
        overlap: a.radius + b.radius - dist,
        normal,
        arm_a,
        arm_b,
    }
}

/// Constants of the contact law taken from the [`Model`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactLaw {
    /// Spring constant `k` (units `T(0)/d²`).
    pub k: f64,
    /// `1/I` of a rod (units `1/(m d²)`).
    pub inv_inertia: f64,
    /// `4k / ((π/ln(1/α))² + 1)`, so `γ = √(c μ)`; 0 at `α = 1`.
    pub gamma_coef: f64,
    /// `γ` of the reduced-mass model (`μ = m/2`), used when `reduced_mass` is set.
    pub gamma_reduced: f64,
    /// Damping model: true for `reduced-mass`.
    pub reduced_mass: bool,
}

impl ContactLaw {
    /// Constants of the model's contact law.
    pub fn new(m: &Model) -> Self {
        // γ² = 4kμ/((π/ln(1/α))²+1) is linear in μ: store the coefficient.
        let gamma_coef = damping_coefficient(m.stiffness, 1.0, m.alpha).powi(2);
        ContactLaw {
            k: m.stiffness,
            inv_inertia: if m.rod_inertia > 0.0 {
                1.0 / m.rod_inertia
            } else {
                0.0
            },
            gamma_coef,
            gamma_reduced: damping_coefficient(m.stiffness, 0.5, m.alpha),
            reduced_mass: m.damping == Damping::ReducedMass,
        }
    }
}

/// Force and torques of one contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairForce {
    /// Force on `b`, `F = f n` with `f = k δ − γ v_n` (units `T(0)/d`); `a` feels `−F`.
    pub force: [f64; 3],
    /// Torque on `a`, `τ_a = −f a_a`, `a_a = s_a (u_a × n)` (units `T(0)`).
    pub torque_a: [f64; 3],
    /// Torque on `b`, `τ_b = f a_b`.
    pub torque_b: [f64; 3],
    /// Overlap `δ > 0` (units of `d`).
    pub overlap: f64,
    /// Normal relative velocity `v_n` (negative while approaching).
    pub vn: f64,
}

/// The linear spring–dashpot force of a pair in contact, `None` if `δ ≤ 0`
/// (model contract in [`crate::dem`]; theory notes [§3](crate::theory::notes::collisions), [§7](crate::theory::notes::simulation)):
/// `v_n = (v_b − v_a)·n + ω_b·a_b − ω_a·a_a`, `1/μ = 2/m + |a_a|²/I + |a_b|²/I`,
/// `γ = √(4kμ/((π/ln(1/α))² + 1))` (or the fixed `μ = m/2` value), `f = kδ − γ v_n`.
#[inline]
pub fn pair_force(a: &Body, b: &Body, box_len: f64, law: &ContactLaw) -> Option<PairForce> {
    let g = geometry(a, b, box_len);
    if g.overlap <= 0.0 {
        return None;
    }
    let n = g.normal;
    let NormalKinematics {
        vn,
        lev_a,
        lev_b,
        inv_mu,
    } = normal_kinematics(a, b, &g, law.inv_inertia);
    let gamma = if law.reduced_mass {
        law.gamma_reduced
    } else {
        (law.gamma_coef / inv_mu).sqrt()
    };
    let f = law.k * g.overlap - gamma * vn;
    Some(PairForce {
        force: [f * n[0], f * n[1], f * n[2]],
        torque_a: [-f * lev_a[0], -f * lev_a[1], -f * lev_a[2]],
        torque_b: [f * lev_b[0], f * lev_b[1], f * lev_b[2]],
        overlap: g.overlap,
        vn,
    })
}

/// The sphere–sphere special case of [`pair_force`] (no lever arms, `μ = m/2` either way):
/// returns the force on `b` and the overlap.
#[inline(always)]
pub fn sphere_pair_force(
    xa: [f64; 3],
    va: [f64; 3],
    xb: [f64; 3],
    vb: [f64; 3],
    contact: f64,
    box_len: f64,
    gamma: f64,
    k: f64,
) -> Option<([f64; 3], f64)> {
    let d = min_image(xa, xb, box_len);
    let r2 = dot(d, d);
    if r2 >= contact * contact {
        return None;
    }
    let dist = r2.sqrt();
    let n = if dist > 0.0 {
        [d[0] / dist, d[1] / dist, d[2] / dist]
    } else {
        [0.0, 0.0, 1.0]
    };
    let vn = (vb[0] - va[0]) * n[0] + (vb[1] - va[1]) * n[1] + (vb[2] - va[2]) * n[2];
    let overlap = contact - dist;
    let f = k * overlap - gamma * vn;
    Some(([f * n[0], f * n[1], f * n[2]], overlap))
}

/// Normal kinematics of a pair at its contact geometry `g` ([§3](crate::theory::notes::collisions)):
/// lever arms `a_a = s_a (u_a × n)`, `a_b = s_b (u_b × n)` (zero for spheres),
/// normal velocity `v_n = (v_b − v_a)·n + ω_b·a_b − ω_a·a_a` (negative while approaching;
/// units `√(T(0)/m)`), inverse effective mass `1/μ = 1/m_a + 1/m_b + |a_a|²/I + |a_b|²/I`
/// (units `1/m`, masses 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalKinematics {
    /// Normal relative velocity `v_n` at the contact point (`g` of the collision rule).
    pub vn: f64,
    /// Lever arm `a_a` of body `a`.
    pub lev_a: [f64; 3],
    /// Lever arm `a_b` of body `b`.
    pub lev_b: [f64; 3],
    /// `1/μ`.
    pub inv_mu: f64,
}

/// [`NormalKinematics`] of `a`, `b` at geometry `g`; `inv_inertia = 1/I`.
#[inline(always)]
pub fn normal_kinematics(
    a: &Body,
    b: &Body,
    g: &ContactGeometry,
    inv_inertia: f64,
) -> NormalKinematics {
    let n = g.normal;
    let dv = [b.v[0] - a.v[0], b.v[1] - a.v[1], b.v[2] - a.v[2]];
    let mut vn = dot(dv, n);
    let mut inv_mu = 2.0;
    let mut lev_a = [0.0; 3];
    let mut lev_b = [0.0; 3];
    if a.rod {
        lev_a = cross(g.arm_a, n);
        vn -= dot(a.w, lev_a);
        inv_mu += dot(lev_a, lev_a) * inv_inertia;
    }
    if b.rod {
        lev_b = cross(g.arm_b, n);
        vn += dot(b.w, lev_b);
        inv_mu += dot(lev_b, lev_b) * inv_inertia;
    }
    NormalKinematics {
        vn,
        lev_a,
        lev_b,
        inv_mu,
    }
}

/// The hard collision rule ([§3](crate::theory::notes::collisions); issue 8): at contact, with `g = v_n < 0`
/// approaching, the impulse `J = −(1 + α) μ g` along `n` acts on `b` (and `−J n` on `a`):
/// `v_b += J n/m`, `v_a −= J n/m`, `ω_b += J a_b/I`, `ω_a −= J a_a/I`. Then the normal
/// velocity becomes `g' = −α g` exactly (to round-off) and the kinetic energy changes by
/// `ΔE = −½ (1 − α²) μ g²`; momentum and the angular momentum about any point are
/// conserved. Frictionless: `ω` stays perpendicular to the axis (the torque `J a ⊥ u`).
/// Returns the impulse `J` (units `√(m T(0))`) and `g`, or `None` when not approaching
/// (`g ≥ 0`: nothing happens).
#[inline]
pub fn collision_impulse(
    a: &mut Body,
    b: &mut Body,
    g: &ContactGeometry,
    inv_inertia: f64,
    alpha: f64,
) -> Option<(f64, f64)> {
    let k = normal_kinematics(a, b, g, inv_inertia);
    if k.vn >= 0.0 {
        return None;
    }
    let j = -(1.0 + alpha) * k.vn / k.inv_mu;
    let n = g.normal;
    for c in 0..3 {
        b.v[c] += j * n[c];
        a.v[c] -= j * n[c];
    }
    if a.rod {
        for c in 0..3 {
            a.w[c] -= j * k.lev_a[c] * inv_inertia;
        }
    }
    if b.rod {
        for c in 0..3 {
            b.w[c] += j * k.lev_b[c] * inv_inertia;
        }
    }
    Some((j, k.vn))
}
