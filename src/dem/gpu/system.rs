//! `GpuSystem`: the device, the pipelines, the buffers, and the host side of each call.

use super::kernels::{Kernel, WG};
use super::layout::{Buffers, FlatState, ReadSlot, Slot};
use super::params::Params;
use super::{GpuError, one_line};
use crate::dem::state::{Model, State, Sums};
use bytemuck::Pod;

/// Which specialisation of the kernels a system runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pipeline {
    /// `HAS_RODS = false`, rod buffers are dummies (β = 0).
    SpheresOnly,
    /// `HAS_RODS = true`.
    Mixture,
}

/// The GPU buffers: the uniform parameters (binding 0) and the storage buffers in the
/// order of [`Slot::ALL`].
struct GpuBuffers {
    params: wgpu::Buffer,
    storage: Vec<wgpu::Buffer>,
}

impl GpuBuffers {
    /// Storage buffer `s`.
    fn get(&self, s: Slot) -> &wgpu::Buffer {
        &self.storage[s.index()]
    }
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
    software: bool,
    /// Contacts that began so far (harvested from the `health` buffer by [`Self::sums`]).
    collisions: u64,
    /// Largest overlap at any force evaluation since the last [`Self::take_peak_overlap`]
    /// (harvested by [`Self::sums`]).
    peak_overlap: f64,
}

/// Rebuild the cell list on the GPU and evaluate the forces of the current positions: the
/// middle of every step, and all of a refresh after an upload.
const CELLS_AND_FORCES: [Kernel; 8] = [
    Kernel::CellClear,
    Kernel::CellCount,
    Kernel::CellScan,
    Kernel::CellScanBlocks,
    Kernel::CellScanAdd,
    Kernel::CellScatter,
    Kernel::CellSort,
    Kernel::Forces,
];

impl GpuSystem {
    /// Sets up the first Vulkan adapter (a real GPU when there is one, else Mesa's
    /// software driver), compiles the kernels, uploads `state` and evaluates its forces.
    pub fn new(model: &Model, state: &State) -> Result<Self, GpuError> {
        check_state(state)?;
        let params = Params::new(model, state.n_spheres, state.n_rods())?;
        let (adapter, probe) = request_adapter()?;
        let info = probe.description.clone();
        let limits = adapter.limits();
        let need_buffers = Slot::ALL.len() as u64;
        if (limits.max_storage_buffers_per_shader_stage as u64) < need_buffers {
            return Err(GpuError::Limits {
                adapter: info,
                what: "max_storage_buffers_per_shader_stage",
                have: limits.max_storage_buffers_per_shader_stage as u64,
                need: need_buffers,
            });
        }
        let largest = 16 * (params.n as u64).max(params.n_cells as u64 + 1);
        if limits.max_storage_buffer_binding_size < largest {
            return Err(GpuError::Limits {
                adapter: info,
                what: "max_storage_buffer_binding_size",
                have: limits.max_storage_buffer_binding_size,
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
        let layout_entries: Vec<wgpu::BindGroupLayoutEntry> = std::iter::once(0)
            .chain(Slot::ALL.map(Slot::binding))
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
        .chain(Slot::ALL.map(|s| wgpu::BindGroupEntry {
            binding: s.binding(),
            resource: buffers.get(s).as_entire_binding(),
        }))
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
            software: probe.software,
            collisions: 0,
            peak_overlap: 0.0,
        };
        sys.refresh_forces();
        Ok(sys)
    }

    /// Name, type, backend and driver of the adapter in use.
    pub fn adapter_info(&self) -> String {
        self.info.clone()
    }

    /// True when the adapter is a software driver (device type `Cpu`, e.g. lavapipe).
    pub fn is_software_adapter(&self) -> bool {
        self.software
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
        self.buffers.get(Slot::Axis).size()
    }

    /// Advances `n_steps` velocity-Verlet steps (model contract of [`crate::dem`]).
    pub fn step(&mut self, n_steps: u32) {
        let one: Vec<Kernel> = std::iter::once(Kernel::KickDrift)
            .chain(CELLS_AND_FORCES)
            .chain(std::iter::once(Kernel::Kick))
            .collect();
        let mut left = n_steps;
        while left > 0 {
            let now = left.min(STEPS_PER_SUBMIT);
            let seq: Vec<Kernel> = (0..now).flat_map(|_| one.iter().copied()).collect();
            self.run_kernels(&seq);
            left -= now;
        }
    }

    /// Raw sums of the current state (reduced on the GPU in f32 per workgroup of 256
    /// particles, partials added here in f64 in workgroup order). Also harvests the
    /// health counters: contacts begun into [`Self::collisions`], the peak overlap into
    /// [`Self::take_peak_overlap`].
    pub fn sums(&mut self) -> Result<Sums, GpuError> {
        self.run_kernels(&[Kernel::Sums]);
        let partials: Vec<[f32; 4]> = self.read(Slot::Partials)?;
        let (s, h) = sums_from_partials(&partials);
        self.collisions += h.begun;
        self.peak_overlap = self.peak_overlap.max(h.peak_overlap);
        Ok(s)
    }

    /// Contacts that began so far (pairs in contact at a force evaluation and not at the
    /// one before, each pair counted once), as of the last [`Self::sums`]. Contacts
    /// present at construction or after an [`Self::upload`] are not counted, as on the CPU.
    pub fn collisions(&self) -> u64 {
        self.collisions
    }

    /// Largest overlap (units of `d`) at any force evaluation since the last call, the
    /// forces kernel's per-particle running maximum reduced by `sums` (which this runs).
    pub fn take_peak_overlap(&mut self) -> Result<f64, GpuError> {
        let now = self.sums()?.max_overlap;
        let p = self.peak_overlap.max(now);
        self.peak_overlap = 0.0;
        Ok(p)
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
    pub fn download(&mut self) -> Result<State, GpuError> {
        let nr = self.params.n_rods as usize;
        let mut axis: Vec<[f32; 4]> = self.read(Slot::Axis)?;
        let mut omega: Vec<[f32; 4]> = self.read(Slot::Omega)?;
        axis.truncate(nr);
        omega.truncate(nr);
        Ok(FlatState {
            n_spheres: self.n_spheres,
            pos: self.read(Slot::Pos)?,
            vel: self.read(Slot::Vel)?,
            axis,
            omega,
        }
        .to_state(self.box_len))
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
        let w = |s: Slot, d: &[u8]| self.queue.write_buffer(self.buffers.get(s), 0, d);
        // centres are fixed-point u32, the other buffers f32
        w(Slot::Pos, bytemuck::cast_slice(&flat.pos));
        w(Slot::Vel, bytemuck::cast_slice(&flat.vel));
        if !flat.axis.is_empty() {
            w(Slot::Axis, bytemuck::cast_slice(&flat.axis));
            w(Slot::Omega, bytemuck::cast_slice(&flat.omega));
        }
        self.refresh_forces();
    }

    /// Rebuilds the cell list and evaluates the forces of the current positions. No drift
    /// precedes this evaluation, so it counts no begun contacts (`count_begins = 0`).
    fn refresh_forces(&mut self) {
        self.set_count_begins(false);
        self.run_kernels(&CELLS_AND_FORCES);
        self.set_count_begins(true);
    }

    /// Whether `forces` counts the contacts that began (see [`Params::count_begins`]).
    pub fn set_count_begins(&mut self, on: bool) {
        self.params.count_begins = on as u32;
        self.queue
            .write_buffer(&self.buffers.params, 0, bytemuck::bytes_of(&self.params));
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
    pub fn buffers(&mut self) -> Result<Buffers, GpuError> {
        Buffers::read_with(self)
    }

    /// Overwrites every storage buffer with `b` (same sizes as [`GpuSystem::buffers`]
    /// returns; panics otherwise). For the parity tests.
    pub fn set_buffers(&mut self, b: &Buffers) {
        for s in Slot::ALL {
            let (bytes, buf) = (b.bytes(s), self.buffers.get(s));
            assert_eq!(
                bytes.len() as u64,
                buf.size(),
                "GpuSystem::set_buffers: buffer {} has the wrong size",
                s.name()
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

    /// Copies storage buffer `s` back to the host ([`GpuError::Readback`] when the
    /// staging buffer cannot be mapped, e.g. after a lost device).
    fn read_buffer<T: Pod>(&self, s: Slot) -> Result<Vec<T>, GpuError> {
        let src = self.buffers.get(s);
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
            other => {
                return Err(GpuError::Readback(format!("mapping failed: {other:?}")));
            }
        }
        let out = {
            let view = slice
                .get_mapped_range()
                .map_err(|e| GpuError::Readback(format!("mapped range: {e:?}")))?;
            bytemuck::cast_slice::<u8, T>(&view).to_vec()
        };
        staging.unmap();
        Ok(out)
    }
}

impl ReadSlot for GpuSystem {
    type Error = GpuError;
    fn read<T: Pod>(&self, s: Slot) -> Result<Vec<T>, GpuError> {
        self.read_buffer(s)
    }
}

/// What [`probe_adapter`] finds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AdapterProbe {
    /// Name, device type, backend and driver, as [`GpuSystem::adapter_info`] reports it.
    pub description: String,
    /// True for a software driver (device type `Cpu`, e.g. Mesa's lavapipe), which
    /// `--backend auto` may prefer to skip in favour of the CPU backend.
    pub software: bool,
}

/// The Vulkan adapter `GpuSystem::new` would use (high-performance preference), without
/// creating a device.
pub fn probe_adapter() -> Result<AdapterProbe, GpuError> {
    request_adapter().map(|(_, p)| p)
}

fn request_adapter() -> Result<(wgpu::Adapter, AdapterProbe), GpuError> {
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
    let description = format!(
        "{} ({:?}, {:?}, driver {} {})",
        ai.name, ai.device_type, ai.backend, ai.driver, ai.driver_info
    );
    let software = ai.device_type == wgpu::DeviceType::Cpu;
    Ok((
        adapter,
        AdapterProbe {
            description,
            software,
        },
    ))
}

/// What the `sums` kernel harvests from the `health` buffer.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Harvest {
    /// Contacts that began since the last harvest.
    pub begun: u64,
    /// Largest overlap at any force evaluation since the last harvest (units of `d`).
    pub peak_overlap: f64,
}

/// Adds the `sums` workgroup partials in f64, in workgroup order (the host half of the
/// reduction; see `shaders/sums.wgsl`), and the harvested health counters.
pub fn sums_from_partials(partials: &[[f32; 4]]) -> (Sums, Harvest) {
    let mut s = Sums::default();
    let mut h = Harvest::default();
    for part in partials.chunks_exact(3) {
        let (a, b, c) = (part[0], part[1], part[2]);
        h.begun += c[0].to_bits() as u64;
        h.peak_overlap = h.peak_overlap.max(c[1] as f64);
        s.sphere_mv2 += a[0] as f64;
        s.rod_mv2 += a[1] as f64;
        s.rod_iw2 += a[2] as f64;
        s.max_overlap = s.max_overlap.max(a[3] as f64);
        for (p, bk) in s.momentum.iter_mut().zip(&b[..3]) {
            *p += *bk as f64;
        }
        s.contacts += b[3].to_bits() as u64;
    }
    (s, h)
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
    let storage = Slot::ALL
        .iter()
        .map(|&s| init(s.name(), host.bytes(s)))
        .collect();
    GpuBuffers {
        params: params_buf,
        storage,
    }
}
