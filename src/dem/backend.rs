//! The seam between the run driver and a backend: the CPU system implements it here, the
//! GPU system (`crate::dem::gpu::GpuSystem`) is plugged in at merge time.

use crate::dem::cpu::CpuSystem;
use crate::dem::state::{State, Sums};
use crate::error::Result;

/// What the driver needs from a backend. All quantities in simulated units.
pub trait Backend {
    /// `"cpu"` or `"gpu"`.
    fn name(&self) -> &'static str;
    /// The device that runs it, in words (CPU: thread count; GPU: adapter name).
    fn adapter(&self) -> String;
    /// Advance `n` time steps; returns synchronised.
    fn step(&mut self, n: u64) -> Result<()>;
    /// Raw sums at the current state.
    fn sums(&mut self) -> Result<Sums>;
    /// Multiply all velocities and angular velocities by `c`.
    fn rescale(&mut self, c: f64) -> Result<()>;
    /// A copy of the particle state.
    fn state(&mut self) -> Result<State>;
    /// Contacts that began so far, if the backend counts them.
    fn collisions(&self) -> Option<u64> {
        None
    }
    /// Largest overlap at any force evaluation since the last call (units of `d`), if the
    /// backend tracks it; otherwise the driver uses `sums().max_overlap`.
    fn take_peak_overlap(&mut self) -> Option<f64> {
        None
    }
    /// Counters of the work done, for run.json.
    fn work_report(&self) -> Option<serde_json::Value> {
        None
    }
    /// The exact internal state for a checkpoint, if the backend can restore bitwise.
    fn exact_checkpoint(&self) -> Option<crate::dem::cpu::CpuCheckpoint> {
        None
    }
}

impl Backend for CpuSystem {
    fn name(&self) -> &'static str {
        "cpu"
    }
    fn adapter(&self) -> String {
        format!("CPU, {} rayon threads, f64", rayon::current_num_threads())
    }
    fn step(&mut self, n: u64) -> Result<()> {
        CpuSystem::step(self, n);
        Ok(())
    }
    fn sums(&mut self) -> Result<Sums> {
        Ok(CpuSystem::sums(self))
    }
    fn rescale(&mut self, c: f64) -> Result<()> {
        CpuSystem::rescale(self, c);
        Ok(())
    }
    fn state(&mut self) -> Result<State> {
        Ok(CpuSystem::state(self))
    }
    fn collisions(&self) -> Option<u64> {
        Some(CpuSystem::collisions(self))
    }
    fn take_peak_overlap(&mut self) -> Option<f64> {
        Some(CpuSystem::take_peak_overlap(self))
    }
    fn exact_checkpoint(&self) -> Option<crate::dem::cpu::CpuCheckpoint> {
        Some(self.checkpoint())
    }
    fn work_report(&self) -> Option<serde_json::Value> {
        serde_json::to_value(self.stats()).ok()
    }
}

/// The GPU system behind the same seam. Its checkpoints store the particle state (f64 on
/// the host), so a resumed GPU run continues from it but is not bitwise identical to an
/// uninterrupted one (the GPU state is f32 with fixed-point centres).
impl Backend for crate::dem::gpu::GpuSystem {
    fn name(&self) -> &'static str {
        "gpu"
    }
    fn adapter(&self) -> String {
        format!("{}, f32", self.adapter_info())
    }
    fn step(&mut self, n: u64) -> Result<()> {
        let mut left = n;
        while left > 0 {
            let k = left.min(u32::MAX as u64) as u32;
            crate::dem::gpu::GpuSystem::step(self, k);
            left -= k as u64;
        }
        Ok(())
    }
    fn sums(&mut self) -> Result<Sums> {
        Ok(crate::dem::gpu::GpuSystem::sums(self)?)
    }
    fn rescale(&mut self, c: f64) -> Result<()> {
        crate::dem::gpu::GpuSystem::rescale(self, c);
        Ok(())
    }
    fn state(&mut self) -> Result<State> {
        Ok(self.download()?)
    }
}
