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

mod kernels;
mod layout;
mod params;
mod system;
pub mod twin;

pub use kernels::{Kernel, WG, WG_SCAN, WG_SUMS, scan_blocks, sums_workgroups, validate_kernel};
pub use layout::{Buffers, FlatState, POS_SCALE, Slot, from_fixed, to_fixed};
pub use params::{CELL_OCCUPANCY, Params, damping_factor, max_contact_distance};
pub use system::{AdapterProbe, GpuSystem, Harvest, Pipeline, probe_adapter, sums_from_partials};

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
pub(crate) fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}
