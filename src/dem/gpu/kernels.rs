//! The WGSL kernels: names, sources (`shaders/common.wgsl` prepended to each kernel file),
//! dispatch sizes and naga validation.

use super::{GpuError, Params, one_line};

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
    pub(crate) fn workgroups(self, p: &Params) -> u32 {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kernel_passes_naga() {
        for k in Kernel::ALL {
            validate_kernel(k).unwrap_or_else(|e| panic!("{e}"));
        }
    }
}
