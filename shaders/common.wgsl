// Shared declarations of every haff DEM kernel (prepended to each kernel file by
// `src/dem/gpu/mod.rs` with `concat!(include_str!(..))`). The model is the contract of
// `src/dem/mod.rs`, in f32. The buffer table is declared once on the Rust side
// (`storage_buffers!` in `src/dem/gpu/layout.rs`: binding, name, element type); the
// bindings below must match it, which the test `shader_bindings_match_the_rust_table`
// checks by parsing this file with naga. The CPU twins in `src/dem/gpu/twin.rs` take the
// same buffers in the same order.

// Pipeline-overridable constant: false for a sphere-only scene (beta = 0). Every rod code
// path (axis/omega/torque loads and stores, closest points of segments, lever arms, axis
// rotation) is behind `if (HAS_RODS)`; wgpu substitutes the constant at pipeline creation,
// so in the sphere-only pipeline those branches are constant-false and compiled away, and
// the rod bindings are one-element dummies that are never touched.
override HAS_RODS: bool = true;

// Threads per workgroup of the per-particle and per-cell kernels.
const WG: u32 = 64u;
// Cells per `cell_scan` workgroup (= its threads), threads of the single `cell_scan_blocks`
// workgroup, and threads of each `sums` workgroup.
const WG_SCAN: u32 = 256u;
const WG_SUMS: u32 = 256u;
// Segments whose |u_a x u_b|^2 is below this are treated as parallel (see `closest_params`).
const PARALLEL_EPS: f32 = 1e-6;

// Rust twin: `haff::dem::gpu::Params` (96 bytes).
struct Params {
    n: u32,               // particles N
    n_spheres: u32,       // spheres N_S (indices 0..N_S)
    n_rods: u32,          // rods N_R
    cells_per_side: u32,  // M (1 = single-cell all-pairs fallback)
    n_cells: u32,         // M^3
    damping: u32,         // 0 = contact-mass, 1 = reduced-mass
    reach: u32,           // neighbour cells visited per direction: 1, or 0 when M = 1
    count_begins: u32,    // 1: `forces` counts contacts that began since the last evaluation
    box_len: f32,         // B [d]
    pos_unit: f32,        // B/2^32: length of one fixed-point position unit [d]
    inv_pos_unit: f32,    // 2^32/B [1/d]
    dt: f32,              // time step [d sqrt(m/T0)]
    sphere_radius: f32,   // sigma [d]
    rod_radius: f32,      // r [d]
    rod_half_length: f32, // L [d]
    inv_inertia: f32,     // 1/I [1/(m d^2)]
    stiffness: f32,       // k [T0/d^2]
    damping_factor: f32,  // 4/((pi/ln(1/alpha))^2 + 1), so gamma = sqrt(k mu factor)
    scale: f32,           // velocity factor c of `rescale`
    inertia: f32,         // I [m d^2]
    drift_units: f32,     // dt 2^32/B: fixed-point units per unit velocity per step
    _pad1: f32,
    _pad2: f32,
    _pad3: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
// Centres in 32-bit fixed point: x = q B / 2^32, q in [0, 2^32), [qx, qy, qz, 0]. Integer
// arithmetic makes the drift's wrap and the minimum image exact (wrapping u32 add and
// subtract) and resolves B/2^32 (1.6e-8 d at B = 67) everywhere in the box, which an f32
// coordinate (4e-6 d near 67) does not.
@group(0) @binding(1) var<storage, read_write> pos: array<vec4<u32>>;
// Velocities [vx, vy, vz, 0].
@group(0) @binding(2) var<storage, read_write> vel: array<vec4<f32>>;
// Force [Fx, Fy, Fz, largest overlap of the particle's contacts (0 if none)].
@group(0) @binding(3) var<storage, read_write> force: array<vec4<f32>>;
// Rod axes u (rod k = particle N_S + k); a 1-element dummy in a sphere-only scene.
@group(0) @binding(4) var<storage, read_write> axis: array<vec4<f32>>;
// Rod angular velocities omega (perpendicular to u); dummy for spheres only.
@group(0) @binding(5) var<storage, read_write> omega: array<vec4<f32>>;
// Rod torques; dummy for spheres only.
@group(0) @binding(6) var<storage, read_write> torque: array<vec4<f32>>;
// Per particle i: number of partners j > i in contact at the last force evaluation.
@group(0) @binding(7) var<storage, read_write> contact_count: array<u32>;
// Per cell: particle count, then (after `cell_scan`) the scatter cursor.
@group(0) @binding(8) var<storage, read_write> cell_counter: array<atomic<u32>>;
// Per cell: first slot in `cell_particles`; entry n_cells holds N.
@group(0) @binding(9) var<storage, read_write> cell_start: array<u32>;
// Particle indices grouped by cell, ascending within a cell after `cell_sort`.
@group(0) @binding(10) var<storage, read_write> cell_particles: array<u32>;
// Cell of each particle.
@group(0) @binding(11) var<storage, read_write> particle_cell: array<u32>;
// Per `sums` workgroup: [S mv^2 spheres, S mv^2 rods, S I w^2, max overlap],
// [Px, Py, Pz, bitcast<f32>(contact count)], [bitcast<f32>(contacts begun),
// peak overlap, 0, 0] (three vec4 per workgroup).
@group(0) @binding(12) var<storage, read_write> partials: array<vec4<f32>>;
// Per block of WG_SCAN cells: its count total, then (after `cell_scan_blocks`) the
// exclusive prefix of the totals; entry n_blocks holds N.
@group(0) @binding(13) var<storage, read_write> block_sums: array<u32>;
// Health counters per particle i since the last `sums` (which harvests and zeroes them):
// [contacts with partners j > i that began, bitcast<u32>(largest overlap at any force
// evaluation)]. Overlaps are >= 0, so their f32 bit patterns order like the values.
@group(0) @binding(14) var<storage, read_write> health: array<vec2<u32>>;

// One particle as the contact law sees it. Spheres have u = w = 0, half_len = 0.
struct Body {
    q: vec3<u32>,
    v: vec3<f32>,
    u: vec3<f32>,
    w: vec3<f32>,
    half_len: f32,
    radius: f32,
}

fn load_body(i: u32) -> Body {
    var b: Body;
    b.q = pos[i].xyz;
    b.v = vel[i].xyz;
    b.u = vec3<f32>(0.0);
    b.w = vec3<f32>(0.0);
    b.half_len = 0.0;
    b.radius = params.sphere_radius;
    if (HAS_RODS) {
        if (i >= params.n_spheres) {
            let k = i - params.n_spheres;
            b.u = axis[k].xyz;
            b.w = omega[k].xyz;
            b.half_len = params.rod_half_length;
            b.radius = params.rod_radius;
        }
    }
    return b;
}

// floor(q M / 2^32) for q < 2^32, M < 2^16, in exact 32-bit integer arithmetic
// (q = qh 2^16 + ql: floor((qh M + floor(ql M / 2^16)) / 2^16)).
fn cell_coord(q: u32, m: u32) -> u32 {
    return ((q >> 16u) * m + (((q & 0xffffu) * m) >> 16u)) >> 16u;
}

// Cell index of a fixed-point centre: c = ix + M (iy + M iz), ix = floor(qx M / 2^32).
fn cell_of(q: vec3<u32>) -> u32 {
    let m = params.cells_per_side;
    return cell_coord(q.x, m) + m * (cell_coord(q.y, m) + m * cell_coord(q.z, m));
}

// Half kick of velocity Verlet: v += F dt/2, omega += tau dt/(2I), then omega -= (omega.u)u.
fn half_kick(i: u32) {
    let h = 0.5 * params.dt;
    vel[i] = vec4<f32>(vel[i].xyz + force[i].xyz * h, 0.0);
    if (HAS_RODS) {
        if (i >= params.n_spheres) {
            let k = i - params.n_spheres;
            let u = axis[k].xyz;
            var w = omega[k].xyz + torque[k].xyz * (h * params.inv_inertia);
            w = w - dot(w, u) * u;
            omega[k] = vec4<f32>(w, 0.0);
        }
    }
}

// Rodrigues with w = omega dt, th = |w|: u' = u + (sin th/th) (w x u)
// + ((1 - cos th)/th^2) (w x (w x u)). For th^2 < 1/16 both coefficients come from their
// Taylor series to th^6 (truncation < 1e-9, below f32 round-off), which avoids the
// loosely specified precision of GPU sin/cos at the small angles of every step.
fn rotate_axis(u: vec3<f32>, w: vec3<f32>) -> vec3<f32> {
    let th2 = dot(w, w);
    var sa = 0.0;
    var cb = 0.0;
    if (th2 < 0.0625) {
        sa = 1.0 - th2 * 0.16666667 * (1.0 - th2 * 0.05 * (1.0 - th2 * 0.023809524));
        cb = 0.5 * (1.0 - th2 * 0.083333333 * (1.0 - th2 * 0.033333333 * (1.0 - th2 * 0.017857143)));
    } else {
        let th = sqrt(th2);
        sa = sin(th) / th;
        cb = (1.0 - cos(th)) / th2;
    }
    let wxu = cross(w, u);
    let r = u + sa * wxu + cb * cross(w, wxu);
    return r * inverseSqrt(dot(r, r));
}
