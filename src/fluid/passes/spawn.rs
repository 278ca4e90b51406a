use crate::fluid::buffers::FluidBuffers;
use crate::gpu::{Binding, ComputeKernel, Gpu, GpuArray, shader_module};

/// Particles to append: position (m), velocity (m/s), stable id.
pub struct SpawnBatch {
    pub pos: Vec<[f32; 4]>,
    pub vel: Vec<[f32; 4]>,
    pub ids: Vec<u32>,
}

/// `spawn.wgsl`: appends uploaded particles to `[cur]`.
pub struct SpawnPass {
    kernel: ComputeKernel,
}

impl SpawnPass {
    pub fn new(gpu: &Gpu) -> Self {
        use Binding::*;
        let m = shader_module(gpu, "spawn", include_str!("../../../shaders/spawn.wgsl"));
        let kernel = ComputeKernel::new(
            gpu,
            &m,
            "spawn",
            &[
                ReadWrite, ReadOnly, ReadOnly, ReadOnly, ReadWrite, ReadWrite, ReadWrite, ReadWrite,
            ],
        );
        Self { kernel }
    }

    /// Uploads the particles and records the append.
    pub fn encode(
        &self,
        gpu: &Gpu,
        enc: &mut wgpu::CommandEncoder,
        b: &FluidBuffers,
        cur: usize,
        batch: &SpawnBatch,
    ) {
        let (pos, vel, ids) = (&batch.pos[..], &batch.vel[..], &batch.ids[..]);
        let none = wgpu::BufferUsages::empty();
        let sp = GpuArray::from_slice(gpu, "spawn pos", pos, none);
        let sv = GpuArray::from_slice(gpu, "spawn vel", vel, none);
        let si = GpuArray::from_slice(gpu, "spawn ids", ids, none);
        let group = self.kernel.bind(
            gpu,
            &[
                &b.state.buffer,
                &sp.buffer,
                &sv.buffer,
                &si.buffer,
                &b.pos[cur].buffer,
                &b.vel[cur].buffer,
                &b.ids[cur].buffer,
                &b.density.buffer,
            ],
        );
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("spawn"),
            timestamp_writes: None,
        });
        self.kernel.dispatch(&mut pass, &group, ids.len() as u32);
    }
}
