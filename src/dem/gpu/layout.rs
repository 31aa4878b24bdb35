//! Host-side layout of the GPU buffers: the particle state in fixed-point and f32
//! (`FlatState`) and copies of every storage buffer in binding order (`Buffers`).

use super::Params;
use super::kernels::{scan_blocks, sums_workgroups};
use crate::dem::state::State;

/// Fixed-point scale of the centres: `x = q B / 2³²` (see `shaders/common.wgsl`).
pub const POS_SCALE: f64 = 4_294_967_296.0;

/// The particle state as the GPU holds it: `vec4` per particle, centres in 32-bit fixed
/// point `pos[i] = [qx, qy, qz, 0]` with `x = q B/2³²` (resolution `B/2³²`, 1.6·10⁻⁸ d at
/// B = 67; exact periodic wrap and minimum image), `vel[i] = [vx, vy, vz, 0]` in f32, and
/// for rods (index `i − N_S`) `axis[k]`, `omega[k]` in f32. This replaces the f32 centres
/// sketched in [`crate::dem`]: f32 centres resolve only 4·10⁻⁶ d near B = 67, 5 % of a
/// typical drift `v Δt`, and compensated (double-single) sums are not safe on GPUs, whose
/// compilers may simplify `(a + b) − a` to `b` (Mesa does).
#[derive(Debug, Clone, PartialEq)]
pub struct FlatState {
    /// Spheres `N_S`.
    pub n_spheres: usize,
    /// Fixed-point centres.
    pub pos: Vec<[u32; 4]>,
    /// Velocities.
    pub vel: Vec<[f32; 4]>,
    /// Rod axes.
    pub axis: Vec<[f32; 4]>,
    /// Rod angular velocities.
    pub omega: Vec<[f32; 4]>,
}

fn v4(a: &[f64; 3]) -> [f32; 4] {
    [a[0] as f32, a[1] as f32, a[2] as f32, 0.0]
}

/// Fixed-point coordinate of `x` in a box of side `b`: `round(x 2³²/B) mod 2³²`.
pub fn to_fixed(x: f64, b: f64) -> u32 {
    let q = (x.rem_euclid(b) / b * POS_SCALE).round();
    (q as u64 % (1u64 << 32)) as u32
}

/// Coordinate in `[0, B)` of a fixed-point value (exact in f64).
pub fn from_fixed(q: u32, b: f64) -> f64 {
    q as f64 / POS_SCALE * b
}

impl FlatState {
    /// Converts an f64 state in a box of side `box_len`.
    pub fn from_state(state: &State, box_len: f64) -> Self {
        FlatState {
            n_spheres: state.n_spheres,
            pos: state
                .pos
                .iter()
                .map(|p| {
                    [
                        to_fixed(p[0], box_len),
                        to_fixed(p[1], box_len),
                        to_fixed(p[2], box_len),
                        0,
                    ]
                })
                .collect(),
            vel: state.vel.iter().map(v4).collect(),
            axis: state.axis.iter().map(v4).collect(),
            omega: state.omega.iter().map(v4).collect(),
        }
    }

    /// Converts back to f64.
    pub fn to_state(&self, box_len: f64) -> State {
        let f = |a: &[f32; 4]| [a[0] as f64, a[1] as f64, a[2] as f64];
        State {
            n_spheres: self.n_spheres,
            pos: self
                .pos
                .iter()
                .map(|q| {
                    [
                        from_fixed(q[0], box_len),
                        from_fixed(q[1], box_len),
                        from_fixed(q[2], box_len),
                    ]
                })
                .collect(),
            vel: self.vel.iter().map(f).collect(),
            axis: self.axis.iter().map(f).collect(),
            omega: self.omega.iter().map(f).collect(),
        }
    }
}

/// Host copies of every storage buffer, in binding order (bindings 1–14 of
/// `shaders/common.wgsl`). The twins operate on these.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Buffers {
    /// 1: fixed-point centres.
    pub pos: Vec<[u32; 4]>,
    /// 2: velocities.
    pub vel: Vec<[f32; 4]>,
    /// 3: forces, `w` = largest overlap of the particle.
    pub force: Vec<[f32; 4]>,
    /// 4: rod axes (1 dummy element without rods).
    pub axis: Vec<[f32; 4]>,
    /// 5: rod angular velocities.
    pub omega: Vec<[f32; 4]>,
    /// 6: rod torques.
    pub torque: Vec<[f32; 4]>,
    /// 7: contacts with higher-index partners.
    pub contact_count: Vec<u32>,
    /// 8: per-cell counts / scatter cursors.
    pub cell_counter: Vec<u32>,
    /// 9: cell starts (`n_cells + 1`).
    pub cell_start: Vec<u32>,
    /// 10: particle indices by cell.
    pub cell_particles: Vec<u32>,
    /// 11: cell of each particle.
    pub particle_cell: Vec<u32>,
    /// 12: `sums` workgroup partials (3 per workgroup).
    pub partials: Vec<[f32; 4]>,
    /// 13: per block of `WG_SCAN` cells: count totals, then their exclusive prefix
    /// (`n_blocks + 1` entries).
    pub block_sums: Vec<u32>,
    /// 14: per particle, contacts begun (`j > i`) and the bits of the peak overlap since
    /// the last `sums`.
    pub health: Vec<[u32; 2]>,
}

impl Buffers {
    /// Zeroed buffers for `params`, holding `flat`.
    pub fn new(params: &Params, flat: &FlatState) -> Self {
        let n = params.n as usize;
        let nr = (params.n_rods as usize).max(1);
        let pad = |v: &Vec<[f32; 4]>| {
            if v.is_empty() {
                vec![[0.0; 4]]
            } else {
                v.clone()
            }
        };
        Buffers {
            pos: flat.pos.clone(),
            vel: flat.vel.clone(),
            force: vec![[0.0; 4]; n],
            axis: pad(&flat.axis),
            omega: pad(&flat.omega),
            torque: vec![[0.0; 4]; nr],
            contact_count: vec![0; n],
            cell_counter: vec![0; params.n_cells as usize],
            cell_start: vec![0; params.n_cells as usize + 1],
            cell_particles: vec![0; n],
            particle_cell: vec![0; n],
            partials: vec![[0.0; 4]; 3 * sums_workgroups(params.n) as usize],
            block_sums: vec![0; scan_blocks(params.n_cells) as usize + 1],
            health: vec![[0; 2]; n],
        }
    }
}
