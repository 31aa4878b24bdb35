//! GPU backend (wgpu compute shaders in `shaders/`), implementing the model contract of
//! [`crate::dem`] in f32. Every kernel has a CPU twin in [`twin`] with the same name and
//! binding order, and a parity test (`tests/gpu_kernels.rs`).
//!
//! # One step
//! `kick_drift` (half kick, drift, axis rotation) → cell list (`cell_clear`, `cell_count`,
//! the three-phase prefix sum `cell_scan`, `cell_scan_blocks`, `cell_scan_add`,
//! `cell_scatter`, `cell_sort`) → `forces` → `kick` (half kick). The forces of
//! the current positions are always held on the GPU: [`GpuSystem::new`] and
//! [`GpuSystem::upload`] evaluate them, so a step starts with a valid half kick.
//!
//! # Precision
//! Everything is f32 except the centres, which are 32-bit fixed point ([`FlatState`]):
//! in a box of side B ≈ 70 an f32 coordinate resolves only 4·10⁻⁶ d, which is 5 % of a
//! typical drift `v Δt` and would make the overlaps noisy; fixed point resolves B/2³² and
//! separations come out with f32 round-off of the separation itself.
//!
//! # Cell list
//! `M = min(⌊B / (c_max (1 + 10⁻⁶))⌋, round((N/0.25)^{1/3}), 1024)` cells per side,
//! `c_max` the largest centre distance at which two particles of the scene can touch
//! (`2σ`, `σ + r + L`, `2(r + L)`), so cells are at least `c_max` wide and a contact
//! partner is always in one of the 27 neighbour cells; in a dilute gas the second term
//! keeps the number of (mostly empty) cells near 4N. When `M < 3` the neighbour cells
//! would repeat, so the grid falls back to a single cell (`M = 1`) and `forces` visits all
//! pairs with the minimum image. `B ≥ 2 c_max` is required (else a particle could touch two
//! images of another).
//!
//! # Sphere-only pipeline
//! With no rods the pipelines are built with the WGSL override `HAS_RODS = false`: every
//! rod code path is behind `if (HAS_RODS)`, constant-false and compiled away there, and
//! the rod buffers are 16-byte dummies ([`GpuSystem::pipeline`],
//! [`GpuSystem::rod_buffer_bytes`]).

pub mod twin;

use crate::dem::state::State;
use crate::dem::state::{Damping, Model, Sums};
use bytemuck::{Pod, Zeroable};
use std::f64::consts::PI;

/// Errors of the GPU backend, one line each.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No Vulkan adapter at all.
    #[error("no GPU adapter found: install mesa-vulkan-drivers for the software driver")]
    NoAdapter,
    /// The adapter refused the device.
    #[error("GPU device request failed on {adapter}: {message}")]
    Device {
        /// Adapter description.
        adapter: String,
        /// wgpu's message, on one line.
        message: String,
    },
    /// The adapter's limits are too small for the kernels or the scene.
    #[error("GPU adapter {adapter} too small: {what} is {have}, the DEM kernels need {need}")]
    Limits {
        /// Adapter description.
        adapter: String,
        /// Name of the limit.
        what: &'static str,
        /// The adapter's value.
        have: u64,
        /// What this scene needs.
        need: u64,
    },
    /// A WGSL kernel failed validation or pipeline creation.
    #[error("shader {kernel} rejected: {message}")]
    Shader {
        /// Kernel (entry point) name.
        kernel: &'static str,
        /// The validator's message, on one line.
        message: String,
    },
    /// The scene cannot run on this backend.
    #[error("invalid scene for the GPU backend: {0}")]
    Scene(String),
    /// Reading a buffer back failed.
    #[error("GPU readback failed: {0}")]
    Readback(String),
}

/// Collapses a multi-line message to one line.
fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Uniform parameters of every kernel. WGSL twin: `struct Params` in
/// `shaders/common.wgsl` (96 bytes; field order and meaning identical).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct Params {
    /// Particles `N`.
    pub n: u32,
    /// Spheres `N_S`.
    pub n_spheres: u32,
    /// Rods `N_R`.
    pub n_rods: u32,
    /// Cells per side `M` (1 = single-cell all-pairs fallback).
    pub cells_per_side: u32,
    /// `M³`.
    pub n_cells: u32,
    /// 0 = contact-mass, 1 = reduced-mass damping.
    pub damping: u32,
    /// Neighbour cells visited per direction: 1, or 0 when `M = 1`.
    pub reach: u32,
    /// Padding.
    pub _pad0: u32,
    /// Box side `B` (d).
    pub box_len: f32,
    /// `B/2³²`: length of one fixed-point position unit (d).
    pub pos_unit: f32,
    /// `2³²/B` (1/d).
    pub inv_pos_unit: f32,
    /// Time step `Δt` (d √(m/T₀)).
    pub dt: f32,
    /// Sphere radius `σ` (d).
    pub sphere_radius: f32,
    /// Rod radius `r` (d).
    pub rod_radius: f32,
    /// Rod half-length `L` (d).
    pub rod_half_length: f32,
    /// `1/I` (1/(m d²)).
    pub inv_inertia: f32,
    /// Spring constant `k` (T₀/d²).
    pub stiffness: f32,
    /// `4 / ((π/ln(1/α))² + 1)`, so that `γ = √(k μ · factor)` (THEORY.md §7); 0 at α = 1.
    pub damping_factor: f32,
    /// Velocity factor `c` of `rescale`.
    pub scale: f32,
    /// Rod inertia `I` (m d²).
    pub inertia: f32,
    /// `Δt 2³²/B`: fixed-point units moved per unit velocity in one step.
    pub drift_units: f32,
    /// Padding to 96 bytes.
    pub _pad1: [f32; 3],
}

/// Largest centre distance at which two particles of the scene can touch (units of `d`):
/// `2σ` (SS), `σ + r + L` (RS), `2(r + L)` (RR), over the pair types present.
pub fn max_contact_distance(model: &Model, n_spheres: usize, n_rods: usize) -> f64 {
    let s = model.sphere_radius;
    let rod = model.rod_radius + model.rod_half_length;
    let mut c: f64 = 0.0;
    if n_spheres > 0 {
        c = c.max(2.0 * s);
    }
    if n_rods > 0 {
        c = c.max(2.0 * rod);
        if n_spheres > 0 {
            c = c.max(s + rod);
        }
    }
    c
}

/// `4 / ((π / ln(1/α))² + 1)`: the restitution factor of the dashpot,
/// `γ = √(4kμ / ((π/ln(1/α))² + 1))` (THEORY.md §7); zero at `α = 1`.
pub fn damping_factor(alpha: f64) -> f64 {
    if alpha >= 1.0 {
        return 0.0;
    }
    let q = PI / (1.0 / alpha).ln();
    4.0 / (q * q + 1.0)
}

/// Target mean number of particles per cell when the gas is dilute enough for cells of
/// side `c_max` to be mostly empty (see [`Params::new`]). Chosen on lavapipe among
/// 0.1–4 (0.1–0.5 were within the noise of a shared machine); not tuned on a real GPU.
pub const CELL_OCCUPANCY: f64 = 0.25;

impl Params {
    /// Parameters for `model` and a scene of `n_spheres` spheres and `n_rods` rods.
    ///
    /// Errors when the box is shorter than twice the largest contact distance or a model
    /// number is not finite and positive.
    pub fn new(model: &Model, n_spheres: usize, n_rods: usize) -> Result<Self, GpuError> {
        let n = n_spheres + n_rods;
        let b = model.box_len;
        let finite_pos = |x: f64| x.is_finite() && x > 0.0;
        if !finite_pos(b) || !finite_pos(model.dt) || !finite_pos(model.stiffness) {
            return Err(GpuError::Scene(format!(
                "box_len {b}, dt {}, stiffness {} must be finite and > 0",
                model.dt, model.stiffness
            )));
        }
        if !(model.alpha > 0.0 && model.alpha <= 1.0) {
            return Err(GpuError::Scene(format!(
                "alpha {} must lie in (0, 1]",
                model.alpha
            )));
        }
        if n_spheres > 0 && !finite_pos(model.sphere_radius) {
            return Err(GpuError::Scene(format!(
                "sphere radius {} must be > 0",
                model.sphere_radius
            )));
        }
        if n_rods > 0
            && !(finite_pos(model.rod_radius)
                && finite_pos(model.rod_inertia)
                && model.rod_half_length.is_finite()
                && model.rod_half_length >= 0.0)
        {
            return Err(GpuError::Scene(
                "rod radius and inertia must be > 0, half-length >= 0".into(),
            ));
        }
        if n == 0 || n > u32::MAX as usize / 2 {
            return Err(GpuError::Scene(format!(
                "particle count {n} must lie in [1, 2^31)"
            )));
        }
        let c_max = max_contact_distance(model, n_spheres, n_rods);
        if b < 2.0 * c_max {
            return Err(GpuError::Scene(format!(
                "box side {b} d is below twice the largest contact distance {c_max} d"
            )));
        }
        // Cells at least c_max wide (the margin absorbs rounding), but no more cells than
        // about N / CELL_OCCUPANCY: in a dilute gas the per-cell passes (clear, scan,
        // sort) over mostly empty cells would cost more than the pair checks they save.
        // Coarser cells are always correct, only the gather visits more candidates.
        let m_fine = (b / (c_max * (1.0 + 1e-6))).floor() as u64;
        let m_dilute = ((n as f64 / CELL_OCCUPANCY).cbrt().round() as u64).max(1);
        let m = m_fine.min(m_dilute).min(1024);
        let (m, reach) = if m < 3 {
            (1u32, 0u32)
        } else {
            (m as u32, 1u32)
        };
        let inertia = if n_rods > 0 { model.rod_inertia } else { 1.0 };
        Ok(Params {
            n: n as u32,
            n_spheres: n_spheres as u32,
            n_rods: n_rods as u32,
            cells_per_side: m,
            n_cells: m * m * m,
            damping: match model.damping {
                Damping::ContactMass => 0,
                Damping::ReducedMass => 1,
            },
            reach,
            _pad0: 0,
            box_len: b as f32,
            pos_unit: (b / POS_SCALE) as f32,
            inv_pos_unit: (POS_SCALE / b) as f32,
            dt: model.dt as f32,
            sphere_radius: model.sphere_radius as f32,
            rod_radius: model.rod_radius as f32,
            rod_half_length: model.rod_half_length as f32,
            inv_inertia: (1.0 / inertia) as f32,
            stiffness: model.stiffness as f32,
            damping_factor: damping_factor(model.alpha) as f32,
            scale: 1.0,
            inertia: inertia as f32,
            drift_units: (model.dt * POS_SCALE / b) as f32,
            _pad1: [0.0; 3],
        })
    }
}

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

/// Host copies of every storage buffer, in binding order (bindings 1–12 of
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
    /// 12: `sums` workgroup partials (2 per workgroup).
    pub partials: Vec<[f32; 4]>,
    /// 13: per block of `WG_SCAN` cells: count totals, then their exclusive prefix
    /// (`n_blocks + 1` entries).
    pub block_sums: Vec<u32>,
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
            partials: vec![[0.0; 4]; 2 * sums_workgroups(params.n) as usize],
            block_sums: vec![0; scan_blocks(params.n_cells) as usize + 1],
        }
    }
}

/// Threads per workgroup of the per-particle and per-cell kernels (`WG` in WGSL).
pub const WG: u32 = 64;
/// Cells per `cell_scan` workgroup, threads of `cell_scan_blocks` (`WG_SCAN`).
pub const WG_SCAN: u32 = 256;

/// Number of `cell_scan` blocks for `n_cells` cells.
pub fn scan_blocks(n_cells: u32) -> u32 {
    n_cells.div_ceil(WG_SCAN)
}
/// Threads per `sums` workgroup (`WG_SUMS`).
pub const WG_SUMS: u32 = 256;

/// Number of `sums` workgroups for `n` particles.
pub fn sums_workgroups(n: u32) -> u32 {
    n.div_ceil(WG_SUMS)
}

/// The kernels, in the order one step runs them (plus `Rescale` and `Sums`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kernel {
    /// `shaders/kick_drift.wgsl`.
    KickDrift,
    /// `shaders/cell_clear.wgsl`.
    CellClear,
    /// `shaders/cell_count.wgsl`.
    CellCount,
    /// `shaders/cell_scan.wgsl`.
    CellScan,
    /// `shaders/cell_scan_blocks.wgsl`.
    CellScanBlocks,
    /// `shaders/cell_scan_add.wgsl`.
    CellScanAdd,
    /// `shaders/cell_scatter.wgsl`.
    CellScatter,
    /// `shaders/cell_sort.wgsl`.
    CellSort,
    /// `shaders/forces.wgsl`.
    Forces,
    /// `shaders/kick.wgsl`.
    Kick,
    /// `shaders/rescale.wgsl`.
    Rescale,
    /// `shaders/sums.wgsl`.
    Sums,
}

macro_rules! kernel_source {
    ($file:literal) => {
        concat!(
            include_str!("../../../shaders/common.wgsl"),
            include_str!(concat!("../../../shaders/", $file))
        )
    };
}

impl Kernel {
    /// Every kernel.
    pub const ALL: [Kernel; 12] = [
        Kernel::KickDrift,
        Kernel::CellClear,
        Kernel::CellCount,
        Kernel::CellScan,
        Kernel::CellScanBlocks,
        Kernel::CellScanAdd,
        Kernel::CellScatter,
        Kernel::CellSort,
        Kernel::Forces,
        Kernel::Kick,
        Kernel::Rescale,
        Kernel::Sums,
    ];

    /// WGSL entry point (and twin) name.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::KickDrift => "kick_drift",
            Kernel::CellClear => "cell_clear",
            Kernel::CellCount => "cell_count",
            Kernel::CellScan => "cell_scan",
            Kernel::CellScanBlocks => "cell_scan_blocks",
            Kernel::CellScanAdd => "cell_scan_add",
            Kernel::CellScatter => "cell_scatter",
            Kernel::CellSort => "cell_sort",
            Kernel::Forces => "forces",
            Kernel::Kick => "kick",
            Kernel::Rescale => "rescale",
            Kernel::Sums => "sums",
        }
    }

    /// Full WGSL source: `shaders/common.wgsl` followed by the kernel's file.
    pub fn source(self) -> &'static str {
        match self {
            Kernel::KickDrift => kernel_source!("kick_drift.wgsl"),
            Kernel::CellClear => kernel_source!("cell_clear.wgsl"),
            Kernel::CellCount => kernel_source!("cell_count.wgsl"),
            Kernel::CellScan => kernel_source!("cell_scan.wgsl"),
            Kernel::CellScanBlocks => kernel_source!("cell_scan_blocks.wgsl"),
            Kernel::CellScanAdd => kernel_source!("cell_scan_add.wgsl"),
            Kernel::CellScatter => kernel_source!("cell_scatter.wgsl"),
            Kernel::CellSort => kernel_source!("cell_sort.wgsl"),
            Kernel::Forces => kernel_source!("forces.wgsl"),
            Kernel::Kick => kernel_source!("kick.wgsl"),
            Kernel::Rescale => kernel_source!("rescale.wgsl"),
            Kernel::Sums => kernel_source!("sums.wgsl"),
        }
    }

    /// Workgroups of one dispatch.
    fn workgroups(self, p: &Params) -> u32 {
        match self {
            Kernel::CellClear | Kernel::CellSort | Kernel::CellScanAdd => p.n_cells.div_ceil(WG),
            Kernel::CellScan => scan_blocks(p.n_cells),
            Kernel::CellScanBlocks => 1,
            Kernel::Sums => sums_workgroups(p.n),
            _ => p.n.div_ceil(WG),
        }
    }
}

/// Parses and validates a kernel's WGSL with naga (the validator wgpu itself runs), with
/// `HAS_RODS` left at its default. Returns the one-line error.
pub fn validate_kernel(kernel: Kernel) -> Result<(), GpuError> {
    use wgpu::naga;
    let err = |m: String| GpuError::Shader {
        kernel: kernel.name(),
        message: one_line(&m),
    };
    let module = naga::front::wgsl::parse_str(kernel.source())
        .map_err(|e| err(e.emit_to_string(kernel.source())))?;
    let mut v = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    );
    v.validate(&module).map_err(|e| err(format!("{e:?}")))?;
    if !module.entry_points.iter().any(|e| e.name == kernel.name()) {
        return Err(err(format!("no entry point named {}", kernel.name())));
    }
    Ok(())
}

/// Which specialisation of the kernels a system runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pipeline {
    /// `HAS_RODS = false`, rod buffers are dummies (β = 0).
    SpheresOnly,
    /// `HAS_RODS = true`.
    Mixture,
}

/// The GPU buffers, in binding order.
struct GpuBuffers {
    params: wgpu::Buffer,
    storage: Vec<wgpu::Buffer>,
}

/// Index of each storage buffer in [`GpuBuffers::storage`] (binding − 1).
mod slot {
    pub const POS: usize = 0;
    pub const VEL: usize = 1;
    pub const FORCE: usize = 2;
    pub const AXIS: usize = 3;
    pub const OMEGA: usize = 4;
    pub const TORQUE: usize = 5;
    pub const CONTACT_COUNT: usize = 6;
    pub const CELL_COUNT: usize = 7;
    pub const CELL_START: usize = 8;
    pub const CELL_PARTICLES: usize = 9;
    pub const PARTICLE_CELL: usize = 10;
    pub const PARTIALS: usize = 11;
    pub const BLOCK_SUMS: usize = 12;
    pub const COUNT: usize = 13;
}

/// Steps per command buffer in [`GpuSystem::step`] (bounds the encoder's size).
const STEPS_PER_SUBMIT: u32 = 64;

/// A DEM system living on the GPU: buffers, pipelines and the contract's parameters.
pub struct GpuSystem {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: String,
    params: Params,
    pipeline: Pipeline,
    pipelines: Vec<(Kernel, wgpu::ComputePipeline)>,
    bind_group: wgpu::BindGroup,
    buffers: GpuBuffers,
    n_spheres: usize,
    box_len: f64,
}

impl GpuSystem {
    /// Sets up the first Vulkan adapter (a real GPU when there is one, else Mesa's
    /// software driver), compiles the kernels, uploads `state` and evaluates its forces.
    pub fn new(model: &Model, state: &State) -> Result<Self, GpuError> {
        check_state(state)?;
        let params = Params::new(model, state.n_spheres, state.n_rods())?;
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = wgpu::Backends::VULKAN;
        let instance = wgpu::Instance::new(desc);
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            apply_limit_buckets: false,
        }))
        .map_err(|_| GpuError::NoAdapter)?;
        let ai = adapter.get_info();
        let info = format!(
            "{} ({:?}, {:?}, driver {} {})",
            ai.name, ai.device_type, ai.backend, ai.driver, ai.driver_info
        );
        let limits = adapter.limits();
        let need_buffers = slot::COUNT as u64;
        if (limits.max_storage_buffers_per_shader_stage as u64) < need_buffers {
            return Err(GpuError::Limits {
                adapter: info,
                what: "max_storage_buffers_per_shader_stage",
                have: limits.max_storage_buffers_per_shader_stage as u64,
                need: need_buffers,
            });
        }
        let largest = 16 * (params.n as u64).max(params.n_cells as u64 + 1);
        if (limits.max_storage_buffer_binding_size as u64) < largest {
            return Err(GpuError::Limits {
                adapter: info,
                what: "max_storage_buffer_binding_size",
                have: limits.max_storage_buffer_binding_size as u64,
                need: largest,
            });
        }
        let groups = params.n.div_ceil(WG).max(params.n_cells.div_ceil(WG));
        if groups > limits.max_compute_workgroups_per_dimension {
            return Err(GpuError::Limits {
                adapter: info,
                what: "max_compute_workgroups_per_dimension",
                have: limits.max_compute_workgroups_per_dimension as u64,
                need: groups as u64,
            });
        }
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("haff-dem"),
            required_features: wgpu::Features::empty(),
            required_limits: limits,
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device {
            adapter: info.clone(),
            message: one_line(&e.to_string()),
        })?;

        let pipeline = if params.n_rods == 0 {
            Pipeline::SpheresOnly
        } else {
            Pipeline::Mixture
        };
        let layout_entries: Vec<wgpu::BindGroupLayoutEntry> = (0..=slot::COUNT as u32)
            .map(|b| wgpu::BindGroupLayoutEntry {
                binding: b,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: if b == 0 {
                        wgpu::BufferBindingType::Uniform
                    } else {
                        wgpu::BufferBindingType::Storage { read_only: false }
                    },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            })
            .collect();
        let bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("dem-bindings"),
            entries: &layout_entries,
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("dem-layout"),
            bind_group_layouts: &[Some(&bgl)],
            immediate_size: 0,
        });
        let has_rods = if pipeline == Pipeline::Mixture {
            1.0
        } else {
            0.0
        };
        let constants = [("HAS_RODS", has_rods)];
        let mut pipelines = Vec::new();
        for kernel in Kernel::ALL {
            let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(kernel.name()),
                source: wgpu::ShaderSource::Wgsl(kernel.source().into()),
            });
            let p = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(kernel.name()),
                layout: Some(&layout),
                module: &module,
                entry_point: Some(kernel.name()),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: &constants,
                    zero_initialize_workgroup_memory: true,
                },
                cache: None,
            });
            if let Some(e) = pollster::block_on(scope.pop()) {
                return Err(GpuError::Shader {
                    kernel: kernel.name(),
                    message: one_line(&e.to_string()),
                });
            }
            pipelines.push((kernel, p));
        }

        let flat = FlatState::from_state(state, model.box_len);
        let host = Buffers::new(&params, &flat);
        let buffers = create_buffers(&device, &params, &host);
        let entries: Vec<wgpu::BindGroupEntry> = std::iter::once(wgpu::BindGroupEntry {
            binding: 0,
            resource: buffers.params.as_entire_binding(),
        })
        .chain(
            buffers
                .storage
                .iter()
                .enumerate()
                .map(|(k, b)| wgpu::BindGroupEntry {
                    binding: k as u32 + 1,
                    resource: b.as_entire_binding(),
                }),
        )
        .collect();
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("dem-bind-group"),
            layout: &bgl,
            entries: &entries,
        });
        let mut sys = GpuSystem {
            device,
            queue,
            info,
            params,
            pipeline,
            pipelines,
            bind_group,
            buffers,
            n_spheres: state.n_spheres,
            box_len: model.box_len,
        };
        sys.refresh_forces();
        Ok(sys)
    }

    /// Name, type, backend and driver of the adapter in use.
    pub fn adapter_info(&self) -> String {
        self.info.clone()
    }

    /// Which kernel specialisation runs (sphere-only for a scene without rods).
    pub fn pipeline(&self) -> Pipeline {
        self.pipeline
    }

    /// The kernels' uniform parameters.
    pub fn params(&self) -> Params {
        self.params
    }

    /// Size in bytes of the rod buffers (axis, omega, torque): 16 (one dummy `vec4`) in a
    /// sphere-only scene.
    pub fn rod_buffer_bytes(&self) -> u64 {
        self.buffers.storage[slot::AXIS].size()
    }

    /// Advances `n_steps` velocity-Verlet steps (model contract of [`crate::dem`]).
    pub fn step(&mut self, n_steps: u32) {
        const STEP: [Kernel; 10] = [
            Kernel::KickDrift,
            Kernel::CellClear,
            Kernel::CellCount,
            Kernel::CellScan,
            Kernel::CellScanBlocks,
            Kernel::CellScanAdd,
            Kernel::CellScatter,
            Kernel::CellSort,
            Kernel::Forces,
            Kernel::Kick,
        ];
        let mut left = n_steps;
        while left > 0 {
            let now = left.min(STEPS_PER_SUBMIT);
            let seq: Vec<Kernel> = (0..now).flat_map(|_| STEP).collect();
            self.run_kernels(&seq);
            left -= now;
        }
    }

    /// Raw sums of the current state (reduced on the GPU in f32 per workgroup of 256
    /// particles, partials added here in f64 in workgroup order).
    pub fn sums(&mut self) -> Sums {
        self.run_kernels(&[Kernel::Sums]);
        let partials: Vec<[f32; 4]> = self.read(slot::PARTIALS);
        sums_from_partials(&partials)
    }

    /// Multiplies every `v` and `ω` by `c` on the GPU. The stored forces are left as they
    /// are (the next half kick uses them, as after any step).
    pub fn rescale(&mut self, c: f64) {
        self.params.scale = c as f32;
        self.queue
            .write_buffer(&self.buffers.params, 0, bytemuck::bytes_of(&self.params));
        self.run_kernels(&[Kernel::Rescale]);
    }

    /// The current state in f64 (centres `hi + lo`).
    pub fn download(&mut self) -> State {
        let nr = self.params.n_rods as usize;
        let mut axis: Vec<[f32; 4]> = self.read(slot::AXIS);
        let mut omega: Vec<[f32; 4]> = self.read(slot::OMEGA);
        axis.truncate(nr);
        omega.truncate(nr);
        FlatState {
            n_spheres: self.n_spheres,
            pos: self.read(slot::POS),
            vel: self.read(slot::VEL),
            axis,
            omega,
        }
        .to_state(self.box_len)
    }

    /// Replaces the state (same `N_S` and `N_R` as at construction; panics otherwise, a
    /// caller's bug) and evaluates its forces.
    pub fn upload(&mut self, state: &State) {
        assert!(
            state.n_spheres as u32 == self.params.n_spheres
                && state.n_rods() as u32 == self.params.n_rods,
            "GpuSystem::upload: particle counts differ from the system's"
        );
        let flat = FlatState::from_state(state, self.box_len);
        let w = |s: usize, d: &[[f32; 4]]| {
            self.queue
                .write_buffer(&self.buffers.storage[s], 0, bytemuck::cast_slice(d))
        };
        self.queue.write_buffer(
            &self.buffers.storage[slot::POS],
            0,
            bytemuck::cast_slice(&flat.pos),
        );
        w(slot::VEL, &flat.vel);
        if !flat.axis.is_empty() {
            w(slot::AXIS, &flat.axis);
            w(slot::OMEGA, &flat.omega);
        }
        self.refresh_forces();
    }

    /// Rebuilds the cell list and evaluates the forces of the current positions.
    fn refresh_forces(&mut self) {
        self.run_kernels(&[
            Kernel::CellClear,
            Kernel::CellCount,
            Kernel::CellScan,
            Kernel::CellScanBlocks,
            Kernel::CellScanAdd,
            Kernel::CellScatter,
            Kernel::CellSort,
            Kernel::Forces,
        ]);
    }

    /// Runs the given kernels in order, in one compute pass and one submission, and waits.
    /// For the per-kernel parity tests.
    pub fn run_kernels(&mut self, kernels: &[Kernel]) {
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("dem") });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("dem"),
                timestamp_writes: None,
            });
            pass.set_bind_group(0, &self.bind_group, &[]);
            for &k in kernels {
                let p = &self
                    .pipelines
                    .iter()
                    .find(|(kk, _)| *kk == k)
                    .expect("every kernel has a pipeline")
                    .1;
                pass.set_pipeline(p);
                pass.dispatch_workgroups(k.workgroups(&self.params), 1, 1);
            }
        }
        self.queue.submit(Some(enc.finish()));
        // A lost device surfaces at the next readback; nothing to do here.
        let _ = self.device.poll(wgpu::PollType::wait_indefinitely());
    }

    /// Host copies of every storage buffer (for the parity tests).
    pub fn buffers(&mut self) -> Buffers {
        Buffers {
            pos: self.read(slot::POS),
            vel: self.read(slot::VEL),
            force: self.read(slot::FORCE),
            axis: self.read(slot::AXIS),
            omega: self.read(slot::OMEGA),
            torque: self.read(slot::TORQUE),
            contact_count: self.read(slot::CONTACT_COUNT),
            cell_counter: self.read(slot::CELL_COUNT),
            cell_start: self.read(slot::CELL_START),
            cell_particles: self.read(slot::CELL_PARTICLES),
            particle_cell: self.read(slot::PARTICLE_CELL),
            partials: self.read(slot::PARTIALS),
            block_sums: self.read(slot::BLOCK_SUMS),
        }
    }

    /// Overwrites every storage buffer with `b` (same sizes as [`GpuSystem::buffers`]
    /// returns; panics otherwise). For the parity tests.
    pub fn set_buffers(&mut self, b: &Buffers) {
        let parts: [&[u8]; slot::COUNT] = [
            bytemuck::cast_slice(&b.pos),
            bytemuck::cast_slice(&b.vel),
            bytemuck::cast_slice(&b.force),
            bytemuck::cast_slice(&b.axis),
            bytemuck::cast_slice(&b.omega),
            bytemuck::cast_slice(&b.torque),
            bytemuck::cast_slice(&b.contact_count),
            bytemuck::cast_slice(&b.cell_counter),
            bytemuck::cast_slice(&b.cell_start),
            bytemuck::cast_slice(&b.cell_particles),
            bytemuck::cast_slice(&b.particle_cell),
            bytemuck::cast_slice(&b.partials),
            bytemuck::cast_slice(&b.block_sums),
        ];
        for (k, bytes) in parts.iter().enumerate() {
            let buf = &self.buffers.storage[k];
            assert_eq!(
                bytes.len() as u64,
                buf.size(),
                "GpuSystem::set_buffers: buffer {k} has the wrong size"
            );
            self.queue.write_buffer(buf, 0, bytes);
        }
        self.queue.submit(None);
    }

    /// Sets the velocity factor used by the next `Rescale` kernel (for the parity tests).
    pub fn set_scale(&mut self, c: f32) {
        self.params.scale = c;
        self.queue
            .write_buffer(&self.buffers.params, 0, bytemuck::bytes_of(&self.params));
    }

    /// Copies storage buffer `s` back to the host.
    fn read<T: Pod>(&self, s: usize) -> Vec<T> {
        let src = &self.buffers.storage[s];
        let size = src.size();
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("readback"),
            });
        enc.copy_buffer_to_buffer(src, 0, &staging, 0, size);
        self.queue.submit(Some(enc.finish()));
        let slice = staging.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        let _ = self.device.poll(wgpu::PollType::wait_indefinitely());
        match rx.recv() {
            Ok(Ok(())) => {}
            other => panic!(
                "{}",
                GpuError::Readback(format!("mapping failed: {other:?}"))
            ),
        }
        let out = {
            let view = slice
                .get_mapped_range()
                .expect("mapped range of a mapped buffer");
            bytemuck::cast_slice::<u8, T>(&view).to_vec()
        };
        staging.unmap();
        out
    }
}

/// Adds the `sums` workgroup partials in f64, in workgroup order (the host half of the
/// reduction; see `shaders/sums.wgsl`).
pub fn sums_from_partials(partials: &[[f32; 4]]) -> Sums {
    let mut s = Sums::default();
    for pair in partials.chunks_exact(2) {
        let (a, b) = (pair[0], pair[1]);
        s.sphere_mv2 += a[0] as f64;
        s.rod_mv2 += a[1] as f64;
        s.rod_iw2 += a[2] as f64;
        s.max_overlap = s.max_overlap.max(a[3] as f64);
        for (p, bk) in s.momentum.iter_mut().zip(&b[..3]) {
            *p += *bk as f64;
        }
        s.contacts += b[3].to_bits() as u64;
    }
    s
}

/// Checks the shapes of a state.
fn check_state(state: &State) -> Result<(), GpuError> {
    let n = state.len();
    if state.vel.len() != n
        || state.n_spheres > n
        || state.axis.len() != n - state.n_spheres
        || state.omega.len() != state.axis.len()
    {
        return Err(GpuError::Scene(format!(
            "state arrays disagree: {} centres, {} velocities, {} spheres, {} axes, {} angular velocities",
            n,
            state.vel.len(),
            state.n_spheres,
            state.axis.len(),
            state.omega.len()
        )));
    }
    Ok(())
}

fn create_buffers(device: &wgpu::Device, params: &Params, host: &Buffers) -> GpuBuffers {
    use wgpu::util::DeviceExt;
    let params_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("params"),
        contents: bytemuck::bytes_of(params),
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
    });
    let usage =
        wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST;
    let init = |label: &str, bytes: &[u8]| {
        device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytes,
            usage,
        })
    };
    let storage = vec![
        init("pos", bytemuck::cast_slice(&host.pos)),
        init("vel", bytemuck::cast_slice(&host.vel)),
        init("force", bytemuck::cast_slice(&host.force)),
        init("axis", bytemuck::cast_slice(&host.axis)),
        init("omega", bytemuck::cast_slice(&host.omega)),
        init("torque", bytemuck::cast_slice(&host.torque)),
        init("contact_count", bytemuck::cast_slice(&host.contact_count)),
        init("cell_counter", bytemuck::cast_slice(&host.cell_counter)),
        init("cell_start", bytemuck::cast_slice(&host.cell_start)),
        init("cell_particles", bytemuck::cast_slice(&host.cell_particles)),
        init("particle_cell", bytemuck::cast_slice(&host.particle_cell)),
        init("partials", bytemuck::cast_slice(&host.partials)),
        init("block_sums", bytemuck::cast_slice(&host.block_sums)),
    ];
    GpuBuffers {
        params: params_buf,
        storage,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `Params` must match the WGSL struct byte for byte: 24 four-byte scalars.
    #[test]
    fn params_is_96_bytes() {
        assert_eq!(std::mem::size_of::<Params>(), 96);
        assert_eq!(std::mem::align_of::<Params>(), 4);
    }

    #[test]
    fn every_kernel_passes_naga() {
        for k in Kernel::ALL {
            validate_kernel(k).unwrap_or_else(|e| panic!("{e}"));
        }
    }

    #[test]
    fn damping_factor_limits() {
        assert_eq!(damping_factor(1.0), 0.0);
        // α → 0: ln(1/α) → ∞, factor → 4 (critical damping γ = 2√(kμ)).
        assert!((damping_factor(1e-300) - 4.0).abs() < 0.01);
    }
}
