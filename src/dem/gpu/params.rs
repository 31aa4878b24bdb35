//! The kernels' uniform parameters from the model contract, and the cell-grid sizing.

use super::GpuError;
use super::layout::POS_SCALE;
use crate::dem::state::{Damping, Model};
use bytemuck::{Pod, Zeroable};
use std::f64::consts::PI;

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
    /// `4 / ((π/ln(1/α))² + 1)`, so that `γ = √(k μ · factor)` (theory notes [§7](crate::theory::notes::simulation)); 0 at α = 1.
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
/// `γ = √(4kμ / ((π/ln(1/α))² + 1))` (theory notes [§7](crate::theory::notes::simulation)); zero at `α = 1`.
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
    fn damping_factor_limits() {
        assert_eq!(damping_factor(1.0), 0.0);
        // α → 0: ln(1/α) → ∞, factor → 4 (critical damping γ = 2√(kμ)).
        assert!((damping_factor(1e-300) - 4.0).abs() < 0.01);
    }
}
