// Contact forces and torques (model contract of src/dem/mod.rs; theory notes §3, §7: src/theory/notes/collisions.md, simulation.md).
// One thread per particle gathers over the 27 neighbour cells (or the single cell when
// M = 1). Each pair is evaluated by both partners with the same function on the same
// arguments in the same order (lower index first), so the two partners get bitwise
// opposite forces: no float atomics, momentum conserved to the round-off of the kicks.
// Each particle also adds to its health counters (binding 14): the contacts with partners
// j > i that began at this evaluation (in contact now, not one step earlier, judged by
// `previous_body`) and its largest overlap, harvested by `sums`.
// Twin: `twin::forces`.

// Minimum-image separation b - a of two fixed-point centres: the wrapping u32 difference
// read as i32 is the minimum image exactly; one rounding in the i32 -> f32 conversion and
// one in the scaling, so |error| <= 2 eps |b - a|.
fn min_image(qb: vec3<u32>, qa: vec3<u32>) -> vec3<f32> {
    return vec3<f32>(bitcast<vec3<i32>>(qb - qa)) * params.pos_unit;
}

// Squared distance between s u_a and the point of segment b closest to it (t clamped).
fn seg_dist2(d0: vec3<f32>, ua: vec3<f32>, ub: vec3<f32>, lb: f32, beta: f32, cb: f32, s: f32) -> f32 {
    let t = clamp(beta * s - cb, -lb, lb);
    let d = d0 + t * ub - s * ua;
    return dot(d, d);
}

// Closest points of the core segments a: s u_a, s in [-L_a, L_a] and b: d0 + t u_b,
// t in [-L_b, L_b] (d0 = centre of b minus centre of a). Returns (s, t).
// Unconstrained optimum s = (c_a - beta c_b)/|u_a x u_b|^2 with beta = u_a.u_b,
// c_a = u_a.d0, c_b = u_b.d0; clamp s, take the optimal t for it and clamp, then the
// optimal s for that t and clamp (exact for segments). When |u_a x u_b|^2 < PARALLEL_EPS
// the optimum is ill-conditioned in f32 and the rods are treated as parallel: s starts at
// whichever end of the overlap of their projections is closer (a slightly tilted pair
// touches there), or at its middle when the two ends are equally close to round-off
// (truly parallel). Either way the distance is within L^2 |u_a x u_b|^2 / (2 dist)
// < 1e-6 d of the exact one; the general branch's f32 error in s enters the distance
// only at second order. Spheres (u = 0, L = 0) give s = t = 0.
fn closest_params(d0: vec3<f32>, ua: vec3<f32>, la: f32, ub: vec3<f32>, lb: f32) -> vec2<f32> {
    let beta = dot(ua, ub);
    let ca = dot(ua, d0);
    let cb = dot(ub, d0);
    let cr = cross(ua, ub);
    let denom = dot(cr, cr);
    var s = 0.0;
    if (denom > PARALLEL_EPS) {
        s = clamp((ca - beta * cb) / denom, -la, la);
    } else {
        let lo = max(-la, ca - lb);
        let hi = min(la, ca + lb);
        s = clamp(0.5 * (lo + hi), -la, la);
        if (lo < hi) {
            let e_lo = seg_dist2(d0, ua, ub, lb, beta, cb, lo);
            let e_hi = seg_dist2(d0, ua, ub, lb, beta, cb, hi);
            let tol = 1e-6 * (e_lo + e_hi);
            if (e_lo + tol < e_hi) {
                s = lo;
            } else if (e_hi + tol < e_lo) {
                s = hi;
            }
        }
    }
    let t = clamp(beta * s - cb, -lb, lb);
    s = clamp(ca + beta * t, -la, la);
    return vec2<f32>(s, t);
}

// Result of one pair (a, b), a the lower index: force on b is f n, on a is -f n; torques
// f arm_b and -f arm_a. overlap <= 0 means no contact (then f = 0).
struct PairForce {
    f: f32,
    n: vec3<f32>,
    arm_a: vec3<f32>,
    arm_b: vec3<f32>,
    overlap: f32,
}

// Separation D = p_b - p_a of the closest points of the two cores and their axial
// parameters (s_a, s_b); spheres have s = 0.
struct PairGeometry {
    d: vec3<f32>,
    sa: f32,
    sb: f32,
}

fn pair_geometry(a: Body, b: Body) -> PairGeometry {
    var g: PairGeometry;
    let d0 = min_image(b.q, a.q);
    g.sa = 0.0;
    g.sb = 0.0;
    if (HAS_RODS) {
        let st = closest_params(d0, a.u, a.half_len, b.u, b.half_len);
        g.sa = st.x;
        g.sb = st.y;
    }
    g.d = d0 + g.sb * b.u - g.sa * a.u;
    return g;
}

// In contact iff |D|^2 < (R_a + R_b)^2. Cores that touch exactly (|D| = 0) are in
// contact with the normal +z and overlap R_a + R_b, as on the CPU (`contact::geometry`).
fn touching(a: Body, b: Body) -> bool {
    let g = pair_geometry(a, b);
    let reach = a.radius + b.radius;
    return dot(g.d, g.d) < reach * reach;
}

// Particle `i` as it was at the previous force evaluation, one step earlier: the centre
// moved back by the very fixed-point step `kick_drift` took (the same velocity, the same
// rounding, so exactly the previous centre), a rod's axis rotated back by -omega dt (the
// omega `kick_drift` rotated with; f32 round-off ~1e-7 of the axis). Sphere pairs
// therefore see exactly the geometry of the previous evaluation.
fn previous_body(i: u32, b: Body) -> Body {
    var o = b;
    let step = vec3<i32>(round(b.v * params.drift_units));
    o.q = b.q - bitcast<vec3<u32>>(step);
    if (HAS_RODS) {
        if (i >= params.n_spheres) {
            o.u = rotate_axis(b.u, -params.dt * b.w);
        }
    }
    return o;
}

// Linear spring–dashpot of the contract: D = p_b - p_a, delta = R_a + R_b - |D|,
// n = D/|D| (+z when |D| = 0), arm = s (u x n), v_n = (v_b - v_a).n + w_b.arm_b - w_a.arm_a,
// 1/mu = 2 + (|arm_a|^2 + |arm_b|^2)/I (contact-mass) or mu = 1/2 (reduced-mass),
// gamma = sqrt(k mu damping_factor), f = k delta - gamma v_n. Units: m = d = T0 = 1.
fn pair_force(a: Body, b: Body) -> PairForce {
    var out: PairForce;
    out.f = 0.0;
    out.n = vec3<f32>(0.0);
    out.arm_a = vec3<f32>(0.0);
    out.arm_b = vec3<f32>(0.0);
    out.overlap = 0.0;
    let g = pair_geometry(a, b);
    let d = g.d;
    let dist2 = dot(d, d);
    let reach = a.radius + b.radius;
    if (dist2 >= reach * reach) {
        return out;
    }
    let dist = sqrt(dist2);
    var n = vec3<f32>(0.0, 0.0, 1.0);
    if (dist2 > 0.0) {
        n = d / dist;
    }
    let overlap = reach - dist;
    var arm_a = vec3<f32>(0.0);
    var arm_b = vec3<f32>(0.0);
    if (HAS_RODS) {
        arm_a = g.sa * cross(a.u, n);
        arm_b = g.sb * cross(b.u, n);
    }
    let vn = dot(b.v - a.v, n) + dot(b.w, arm_b) - dot(a.w, arm_a);
    var mu = 0.5;
    if (params.damping == 0u) {
        mu = 1.0 / (2.0 + (dot(arm_a, arm_a) + dot(arm_b, arm_b)) * params.inv_inertia);
    }
    let gamma = sqrt(params.stiffness * mu * params.damping_factor);
    out.f = params.stiffness * overlap - gamma * vn;
    out.n = n;
    out.arm_a = arm_a;
    out.arm_b = arm_b;
    out.overlap = overlap;
    return out;
}

@compute @workgroup_size(WG)
fn forces(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= params.n) {
        return;
    }
    let me = load_body(i);
    let m = params.cells_per_side;
    let c = particle_cell[i];
    let cx = i32(c % m);
    let cy = i32((c / m) % m);
    let cz = i32(c / (m * m));
    let mi = i32(m);
    let r = i32(params.reach);
    var f_sum = vec3<f32>(0.0);
    var t_sum = vec3<f32>(0.0);
    var max_overlap = 0.0;
    var count = 0u;
    var begun = 0u;
    for (var dz = -r; dz <= r; dz += 1) {
        let z = u32((cz + dz + mi) % mi);
        for (var dy = -r; dy <= r; dy += 1) {
            let y = u32((cy + dy + mi) % mi);
            for (var dx = -r; dx <= r; dx += 1) {
                let x = u32((cx + dx + mi) % mi);
                let cell = x + m * (y + m * z);
                let end = cell_start[cell + 1u];
                for (var k = cell_start[cell]; k < end; k += 1u) {
                    let j = cell_particles[k];
                    if (j == i) {
                        continue;
                    }
                    let other = load_body(j);
                    var a = me;
                    var b = other;
                    if (j < i) {
                        a = other;
                        b = me;
                    }
                    let pf = pair_force(a, b);
                    if (pf.overlap <= 0.0) {
                        continue;
                    }
                    if (j > i) {
                        f_sum -= pf.f * pf.n;
                        t_sum -= pf.f * pf.arm_a;
                        count += 1u;
                        if (params.count_begins != 0u) {
                            if (!touching(previous_body(i, me), previous_body(j, other))) {
                                begun += 1u;
                            }
                        }
                    } else {
                        f_sum += pf.f * pf.n;
                        t_sum += pf.f * pf.arm_b;
                    }
                    max_overlap = max(max_overlap, pf.overlap);
                }
            }
        }
    }
    force[i] = vec4<f32>(f_sum, max_overlap);
    contact_count[i] = count;
    let h = health[i];
    health[i] = vec2<u32>(h.x + begun, max(h.y, bitcast<u32>(max_overlap)));
    if (HAS_RODS) {
        if (i >= params.n_spheres) {
            torque[i - params.n_spheres] = vec4<f32>(t_sum, 0.0);
        }
    }
}
