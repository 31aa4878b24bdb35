//! CPU twins of the WGSL kernels in `shaders/`: same names, same binding order (the
//! arguments after `params` are the buffers a kernel uses, in binding-number order), the
//! same f32 operations in the same order, run sequentially. The parity tests compare each
//! kernel with its twin; the twins also serve as a readable statement of what the kernels
//! do. Where the GPU's order is not defined (atomic slots in `cell_scatter`) the twin takes
//! ascending particle order, which `cell_sort` makes irrelevant.

use super::{Params, WG_SCAN, WG_SUMS};

type V3 = [f32; 3];

fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn mul(s: f32, a: V3) -> V3 {
    [s * a[0], s * a[1], s * a[2]]
}
fn dot(a: V3, b: V3) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn xyz(a: [f32; 4]) -> V3 {
    [a[0], a[1], a[2]]
}
fn v4(a: V3, w: f32) -> [f32; 4] {
    [a[0], a[1], a[2], w]
}

/// One particle as the contact law sees it (twin of WGSL `Body`). Spheres have
/// `u = w = 0`, `half_len = 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    /// Fixed-point centre (`x = q B/2³²`).
    pub q: [u32; 3],
    /// Velocity.
    pub v: V3,
    /// Axis (rods).
    pub u: V3,
    /// Angular velocity (rods).
    pub w: V3,
    /// Half-length `L` of the core segment (d).
    pub half_len: f32,
    /// Contact radius `σ` or `r` (d).
    pub radius: f32,
}

/// Twin of WGSL `load_body`.
pub fn load_body(
    p: &Params,
    i: u32,
    pos: &[[u32; 4]],
    vel: &[[f32; 4]],
    axis: &[[f32; 4]],
    omega: &[[f32; 4]],
) -> Body {
    let iu = i as usize;
    let mut b = Body {
        q: [pos[iu][0], pos[iu][1], pos[iu][2]],
        v: xyz(vel[iu]),
        u: [0.0; 3],
        w: [0.0; 3],
        half_len: 0.0,
        radius: p.sphere_radius,
    };
    if p.n_rods > 0 && i >= p.n_spheres {
        let k = (i - p.n_spheres) as usize;
        b.u = xyz(axis[k]);
        b.w = xyz(omega[k]);
        b.half_len = p.rod_half_length;
        b.radius = p.rod_radius;
    }
    b
}

/// Twin of WGSL `cell_coord`: `⌊q M / 2³²⌋` in 32-bit integer arithmetic.
pub fn cell_coord(q: u32, m: u32) -> u32 {
    ((q >> 16) * m + (((q & 0xffff) * m) >> 16)) >> 16
}

/// Twin of WGSL `cell_of`: `c = ix + M (iy + M iz)`, `ix = ⌊q_x M / 2³²⌋`.
pub fn cell_of(p: &Params, q: [u32; 3]) -> u32 {
    let m = p.cells_per_side;
    cell_coord(q[0], m) + m * (cell_coord(q[1], m) + m * cell_coord(q[2], m))
}

/// Twin of `cell_clear`: zero the per-cell counters.
pub fn cell_clear(p: &Params, cell_counter: &mut [u32]) {
    cell_counter[..p.n_cells as usize].fill(0);
}

/// Twin of `cell_count`: `particle_cell[i] = cell_of(x_i)`, count per cell.
pub fn cell_count(
    p: &Params,
    pos: &[[u32; 4]],
    cell_counter: &mut [u32],
    particle_cell: &mut [u32],
) {
    for i in 0..p.n as usize {
        let c = cell_of(p, [pos[i][0], pos[i][1], pos[i][2]]);
        particle_cell[i] = c;
        cell_counter[c as usize] += 1;
    }
}

/// Twin of `cell_scan` (prefix sum, phase 1): per block of `WG_SCAN` cells, the
/// block-local exclusive prefix of the counts into `cell_start`, the block total into
/// `block_sums`.
pub fn cell_scan(p: &Params, cell_counter: &[u32], cell_start: &mut [u32], block_sums: &mut [u32]) {
    let n_cells = p.n_cells as usize;
    let w = WG_SCAN as usize;
    for (blk, sum) in block_sums.iter_mut().take(n_cells.div_ceil(w)).enumerate() {
        let mut run = 0u32;
        for c in blk * w..((blk + 1) * w).min(n_cells) {
            cell_start[c] = run;
            run += cell_counter[c];
        }
        *sum = run;
    }
}

/// Twin of `cell_scan_blocks` (phase 2): exclusive prefix of the block totals in place,
/// `block_sums[n_blocks] = N`.
pub fn cell_scan_blocks(p: &Params, block_sums: &mut [u32]) {
    let n_blocks = p.n_cells.div_ceil(WG_SCAN) as usize;
    let mut run = 0u32;
    for b in block_sums.iter_mut().take(n_blocks) {
        let k = *b;
        *b = run;
        run += k;
    }
    block_sums[n_blocks] = run;
}

/// Twin of `cell_scan_add` (phase 3): block offsets added to the starts, cursors set to
/// the starts, `cell_start[n_cells] = N`.
pub fn cell_scan_add(
    p: &Params,
    cell_counter: &mut [u32],
    cell_start: &mut [u32],
    block_sums: &[u32],
) {
    let n_cells = p.n_cells as usize;
    for c in 0..n_cells {
        let start = cell_start[c] + block_sums[c / WG_SCAN as usize];
        cell_start[c] = start;
        cell_counter[c] = start;
    }
    cell_start[n_cells] = block_sums[n_cells.div_ceil(WG_SCAN as usize)];
}

/// Twin of `cell_scatter`: each particle, in ascending order, takes the next slot of its
/// cell.
pub fn cell_scatter(
    p: &Params,
    cell_counter: &mut [u32],
    cell_particles: &mut [u32],
    particle_cell: &[u32],
) {
    for i in 0..p.n {
        let c = particle_cell[i as usize] as usize;
        cell_particles[cell_counter[c] as usize] = i;
        cell_counter[c] += 1;
    }
}

/// Twin of `cell_sort`: ascending particle indices within each cell.
pub fn cell_sort(p: &Params, cell_start: &[u32], cell_particles: &mut [u32]) {
    for c in 0..p.n_cells as usize {
        cell_particles[cell_start[c] as usize..cell_start[c + 1] as usize].sort_unstable();
    }
}

/// Twin of WGSL `min_image`: minimum-image separation `b − a` of fixed-point centres,
/// the wrapping difference read as `i32`, converted and scaled by `B/2³²`.
pub fn min_image(p: &Params, qb: [u32; 3], qa: [u32; 3]) -> V3 {
    [0, 1, 2].map(|k| (qb[k].wrapping_sub(qa[k]) as i32) as f32 * p.pos_unit)
}

/// `|u_a × u_b|²` below which two segments count as parallel (`PARALLEL_EPS`).
pub const PARALLEL_EPS: f32 = 1e-6;

/// Twin of WGSL `seg_dist2`: squared distance from `s u_a` to the closest point of `b`.
fn seg_dist2(d0: V3, ua: V3, ub: V3, lb: f32, beta: f32, cb: f32, s: f32) -> f32 {
    let t = (beta * s - cb).clamp(-lb, lb);
    let d = sub(add(d0, mul(t, ub)), mul(s, ua));
    dot(d, d)
}

/// Twin of WGSL `closest_params`: axial coordinates `(s, t)` of the closest points of the
/// segments `s u_a` (`|s| ≤ L_a`) and `d0 + t u_b` (`|t| ≤ L_b`). Unconstrained optimum
/// `s = (c_a − β c_b)/|u_a × u_b|²`, `β = u_a·u_b`, `c_a = u_a·d0`, `c_b = u_b·d0`; clamp,
/// optimal clamped `t` for it, optimal clamped `s` for that `t`. Near-parallel segments
/// (`|u_a × u_b|² ≤ 10⁻⁶`) start from the closer end of the overlap of their projections,
/// or its middle when both ends are equally close (relative 10⁻⁶; truly parallel).
/// Lengths in `d`.
pub fn closest_params(d0: V3, ua: V3, la: f32, ub: V3, lb: f32) -> (f32, f32) {
    let beta = dot(ua, ub);
    let ca = dot(ua, d0);
    let cb = dot(ub, d0);
    let cr = cross(ua, ub);
    let denom = dot(cr, cr);
    let mut s = if denom > PARALLEL_EPS {
        ((ca - beta * cb) / denom).clamp(-la, la)
    } else {
        let lo = (-la).max(ca - lb);
        let hi = la.min(ca + lb);
        let mut s = (0.5 * (lo + hi)).clamp(-la, la);
        if lo < hi {
            let e_lo = seg_dist2(d0, ua, ub, lb, beta, cb, lo);
            let e_hi = seg_dist2(d0, ua, ub, lb, beta, cb, hi);
            let tol = 1e-6 * (e_lo + e_hi);
            if e_lo + tol < e_hi {
                s = lo;
            } else if e_hi + tol < e_lo {
                s = hi;
            }
        }
        s
    };
    let t = (beta * s - cb).clamp(-lb, lb);
    s = (ca + beta * t).clamp(-la, la);
    (s, t)
}

/// One pair's contact (twin of WGSL `PairForce`): force on `b` is `f n`, on `a` `−f n`;
/// torques `f arm_b`, `−f arm_a`. `overlap ≤ 0`: no contact.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PairForce {
    /// Signed normal force `f = kδ − γ v_n` (T₀/d).
    pub f: f32,
    /// Unit normal from `a` to `b`.
    pub n: V3,
    /// Lever arm `s_a (u_a × n)` (d).
    pub arm_a: V3,
    /// Lever arm `s_b (u_b × n)` (d).
    pub arm_b: V3,
    /// Overlap `δ` (d).
    pub overlap: f32,
    /// Closest-point parameters `(s_a, s_b)` (d), for error estimates.
    pub s: (f32, f32),
}

/// Twin of WGSL `pair_force`: the contract's linear spring–dashpot (theory notes [§3](crate::theory::notes::collisions), [§7](crate::theory::notes::simulation)).
/// `D = p_b − p_a`, `δ = R_a + R_b − |D|`, `n = D/|D|`, `v_n = (v_b − v_a)·n + ω_b·arm_b −
/// ω_a·arm_a`, `1/μ = 2 + (|arm_a|² + |arm_b|²)/I` or `μ = 1/2`, `γ = √(k μ factor)`,
/// `f = kδ − γ v_n`.
pub fn pair_force(p: &Params, a: &Body, b: &Body) -> PairForce {
    let mut out = PairForce::default();
    let d0 = min_image(p, b.q, a.q);
    let (sa, sb) = if p.n_rods > 0 {
        closest_params(d0, a.u, a.half_len, b.u, b.half_len)
    } else {
        (0.0, 0.0)
    };
    let d = sub(add(d0, mul(sb, b.u)), mul(sa, a.u));
    let dist2 = dot(d, d);
    let reach = a.radius + b.radius;
    if dist2 >= reach * reach || dist2 == 0.0 {
        return out;
    }
    let dist = dist2.sqrt();
    let n = d.map(|q| q / dist);
    let overlap = reach - dist;
    let (arm_a, arm_b) = if p.n_rods > 0 {
        (mul(sa, cross(a.u, n)), mul(sb, cross(b.u, n)))
    } else {
        ([0.0; 3], [0.0; 3])
    };
    let vn = dot(sub(b.v, a.v), n) + dot(b.w, arm_b) - dot(a.w, arm_a);
    let mu = if p.damping == 0 {
        1.0 / (2.0 + (dot(arm_a, arm_a) + dot(arm_b, arm_b)) * p.inv_inertia)
    } else {
        0.5
    };
    let gamma = (p.stiffness * mu * p.damping_factor).sqrt();
    out.f = p.stiffness * overlap - gamma * vn;
    out.n = n;
    out.arm_a = arm_a;
    out.arm_b = arm_b;
    out.overlap = overlap;
    out.s = (sa, sb);
    out
}

/// The neighbour cells of cell `c` in the kernel's visiting order (`dz`, `dy`, `dx` from
/// −reach to +reach, periodic).
pub fn neighbour_cells(p: &Params, c: u32) -> Vec<u32> {
    let m = p.cells_per_side as i32;
    let (cx, cy, cz) = ((c as i32) % m, (c as i32 / m) % m, c as i32 / (m * m));
    let r = p.reach as i32;
    let mut out = Vec::new();
    for dz in -r..=r {
        let z = (cz + dz + m) % m;
        for dy in -r..=r {
            let y = (cy + dy + m) % m;
            for dx in -r..=r {
                let x = (cx + dx + m) % m;
                out.push((x + m * (y + m * z)) as u32);
            }
        }
    }
    out
}

/// Twin of `forces`: per particle, gather over the neighbour cells in the kernel's order,
/// each pair evaluated with the lower index first; writes `force[i] = [F, max δ]`,
/// `torque`, and `contact_count[i]` (partners `j > i` in contact).
#[allow(clippy::too_many_arguments)]
pub fn forces(
    p: &Params,
    pos: &[[u32; 4]],
    vel: &[[f32; 4]],
    force: &mut [[f32; 4]],
    axis: &[[f32; 4]],
    omega: &[[f32; 4]],
    torque: &mut [[f32; 4]],
    contact_count: &mut [u32],
    cell_start: &[u32],
    cell_particles: &[u32],
    particle_cell: &[u32],
) {
    for i in 0..p.n {
        let me = load_body(p, i, pos, vel, axis, omega);
        let mut f_sum = [0.0f32; 3];
        let mut t_sum = [0.0f32; 3];
        let mut max_overlap = 0.0f32;
        let mut count = 0u32;
        for cell in neighbour_cells(p, particle_cell[i as usize]) {
            let cu = cell as usize;
            for &j in &cell_particles[cell_start[cu] as usize..cell_start[cu + 1] as usize] {
                if j == i {
                    continue;
                }
                let other = load_body(p, j, pos, vel, axis, omega);
                let (a, b) = if j < i { (&other, &me) } else { (&me, &other) };
                let pf = pair_force(p, a, b);
                if pf.overlap <= 0.0 {
                    continue;
                }
                if j > i {
                    f_sum = sub(f_sum, mul(pf.f, pf.n));
                    t_sum = sub(t_sum, mul(pf.f, pf.arm_a));
                    count += 1;
                } else {
                    f_sum = add(f_sum, mul(pf.f, pf.n));
                    t_sum = add(t_sum, mul(pf.f, pf.arm_b));
                }
                max_overlap = max_overlap.max(pf.overlap);
            }
        }
        force[i as usize] = v4(f_sum, max_overlap);
        contact_count[i as usize] = count;
        if p.n_rods > 0 && i >= p.n_spheres {
            torque[(i - p.n_spheres) as usize] = v4(t_sum, 0.0);
        }
    }
}

/// Twin of WGSL `half_kick`: `v += F Δt/2`, `ω += τ Δt/(2I)`, `ω −= (ω·u)u`.
#[allow(clippy::too_many_arguments)]
fn half_kick(
    p: &Params,
    i: u32,
    vel: &mut [[f32; 4]],
    force: &[[f32; 4]],
    axis: &[[f32; 4]],
    omega: &mut [[f32; 4]],
    torque: &[[f32; 4]],
) {
    let h = 0.5 * p.dt;
    let iu = i as usize;
    vel[iu] = v4(add(xyz(vel[iu]), mul(h, xyz(force[iu]))), 0.0);
    if p.n_rods > 0 && i >= p.n_spheres {
        let k = (i - p.n_spheres) as usize;
        let u = xyz(axis[k]);
        let mut w = add(xyz(omega[k]), mul(h * p.inv_inertia, xyz(torque[k])));
        w = sub(w, mul(dot(w, u), u));
        omega[k] = v4(w, 0.0);
    }
}

/// Twin of WGSL `rotate_axis`: Rodrigues rotation of `u` by `w = ω Δt`,
/// `u' = u + (sin θ/θ)(w × u) + ((1 − cos θ)/θ²)(w × (w × u))`, `θ = |w|` (Taylor series
/// to θ⁶ for θ² < 1/16), renormalised.
// The series coefficients are the WGSL's decimal literals, digit for digit, so both parse
// to the same f32.
#[allow(clippy::excessive_precision)]
pub fn rotate_axis(u: V3, w: V3) -> V3 {
    let th2 = dot(w, w);
    let (sa, cb) = if th2 < 0.0625 {
        (
            1.0 - th2 * 0.166_666_67 * (1.0 - th2 * 0.05 * (1.0 - th2 * 0.023_809_524)),
            0.5 * (1.0
                - th2 * 0.083_333_333 * (1.0 - th2 * 0.033_333_333 * (1.0 - th2 * 0.017_857_143))),
        )
    } else {
        let th = th2.sqrt();
        (th.sin() / th, (1.0 - th.cos()) / th2)
    };
    let wxu = cross(w, u);
    let r = add(add(u, mul(sa, wxu)), mul(cb, cross(w, wxu)));
    mul(1.0 / dot(r, r).sqrt(), r)
}

/// Twin of `kick_drift`: half kick, fixed-point drift `q += round(v Δt 2³²/B)` (wrapping),
/// axis rotation.
#[allow(clippy::too_many_arguments)]
pub fn kick_drift(
    p: &Params,
    pos: &mut [[u32; 4]],
    vel: &mut [[f32; 4]],
    force: &[[f32; 4]],
    axis: &mut [[f32; 4]],
    omega: &mut [[f32; 4]],
    torque: &[[f32; 4]],
) {
    for i in 0..p.n {
        half_kick(p, i, vel, force, axis, omega, torque);
        let iu = i as usize;
        for k in 0..3 {
            let step = (vel[iu][k] * p.drift_units).round_ties_even() as i32;
            pos[iu][k] = pos[iu][k].wrapping_add(step as u32);
        }
        if p.n_rods > 0 && i >= p.n_spheres {
            let k = (i - p.n_spheres) as usize;
            axis[k] = v4(rotate_axis(xyz(axis[k]), mul(p.dt, xyz(omega[k]))), 0.0);
        }
    }
}

/// Twin of `kick`: the second half kick.
pub fn kick(
    p: &Params,
    vel: &mut [[f32; 4]],
    force: &[[f32; 4]],
    axis: &[[f32; 4]],
    omega: &mut [[f32; 4]],
    torque: &[[f32; 4]],
) {
    for i in 0..p.n {
        half_kick(p, i, vel, force, axis, omega, torque);
    }
}

/// Twin of `rescale`: `v ← c v`, `ω ← c ω` with `c = params.scale`.
pub fn rescale(p: &Params, vel: &mut [[f32; 4]], omega: &mut [[f32; 4]]) {
    let c = p.scale;
    for i in 0..p.n {
        let iu = i as usize;
        vel[iu] = v4(mul(c, xyz(vel[iu])), 0.0);
        if p.n_rods > 0 && i >= p.n_spheres {
            let k = (i - p.n_spheres) as usize;
            omega[k] = v4(mul(c, xyz(omega[k])), 0.0);
        }
    }
}

/// Twin of `sums`: per workgroup of `WG_SUMS` particles, the same binary-tree reduction
/// in f32; writes two `vec4` partials per workgroup.
pub fn sums(
    p: &Params,
    vel: &[[f32; 4]],
    force: &[[f32; 4]],
    omega: &[[f32; 4]],
    contact_count: &[u32],
    partials: &mut [[f32; 4]],
) {
    let wgs = super::sums_workgroups(p.n) as usize;
    let w = WG_SUMS as usize;
    for g in 0..wgs {
        let mut ra = vec![[0.0f32; 4]; w];
        let mut rb = vec![[0.0f32; 4]; w];
        let mut rc = vec![0u32; w];
        for t in 0..w {
            let i = (g * w + t) as u32;
            if i < p.n {
                let v = xyz(vel[i as usize]);
                let v2 = dot(v, v);
                if p.n_rods > 0 && i >= p.n_spheres {
                    let om = xyz(omega[(i - p.n_spheres) as usize]);
                    ra[t][1] = v2;
                    ra[t][2] = dot(om, om) * p.inertia;
                } else {
                    ra[t][0] = v2;
                }
                ra[t][3] = force[i as usize][3];
                rb[t] = v4(v, 0.0);
                rc[t] = contact_count[i as usize];
            }
        }
        let mut half = w / 2;
        while half > 0 {
            for t in 0..half {
                let (pa, qa) = (ra[t], ra[t + half]);
                ra[t] = [
                    pa[0] + qa[0],
                    pa[1] + qa[1],
                    pa[2] + qa[2],
                    pa[3].max(qa[3]),
                ];
                let (pb, qb) = (rb[t], rb[t + half]);
                rb[t] = [pb[0] + qb[0], pb[1] + qb[1], pb[2] + qb[2], pb[3] + qb[3]];
                rc[t] += rc[t + half];
            }
            half /= 2;
        }
        partials[2 * g] = ra[0];
        partials[2 * g + 1] = [rb[0][0], rb[0][1], rb[0][2], f32::from_bits(rc[0])];
    }
}

/// The whole cell-list build (`cell_clear` … `cell_sort`, seven kernels) on host buffers.
pub fn build_cells(p: &Params, b: &mut super::Buffers) {
    cell_clear(p, &mut b.cell_counter);
    cell_count(p, &b.pos, &mut b.cell_counter, &mut b.particle_cell);
    cell_scan(p, &b.cell_counter, &mut b.cell_start, &mut b.block_sums);
    cell_scan_blocks(p, &mut b.block_sums);
    cell_scan_add(p, &mut b.cell_counter, &mut b.cell_start, &b.block_sums);
    cell_scatter(
        p,
        &mut b.cell_counter,
        &mut b.cell_particles,
        &b.particle_cell,
    );
    cell_sort(p, &b.cell_start, &mut b.cell_particles);
}

/// `forces` on host buffers.
pub fn forces_on(p: &Params, b: &mut super::Buffers) {
    forces(
        p,
        &b.pos,
        &b.vel,
        &mut b.force,
        &b.axis,
        &b.omega,
        &mut b.torque,
        &mut b.contact_count,
        &b.cell_start,
        &b.cell_particles,
        &b.particle_cell,
    );
}

/// One velocity-Verlet step of the twins, in the order `GpuSystem::step` runs the kernels.
pub fn step(p: &Params, b: &mut super::Buffers) {
    kick_drift(
        p,
        &mut b.pos,
        &mut b.vel,
        &b.force,
        &mut b.axis,
        &mut b.omega,
        &b.torque,
    );
    build_cells(p, b);
    forces_on(p, b);
    kick(p, &mut b.vel, &b.force, &b.axis, &mut b.omega, &b.torque);
}
