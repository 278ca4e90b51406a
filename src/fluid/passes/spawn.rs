use super::{shader, source};
use crate::fluid::buffers::{FluidBuffers, StateGpu};
use crate::gpu::{ComputeKernel, Gpu, GpuArray, Slot};
use bytemuck::{Pod, Zeroable};

/// Particles to append: position (m), velocity (m/s), stable id.
pub(crate) struct SpawnBatch {
    pub(crate) pos: Vec<[f32; 4]>,
    pub(crate) vel: Vec<[f32; 4]>,
    pub(crate) ids: Vec<u32>,
}

/// `SpawnBatch` of `fluid/spawn.wgsl`: how many uploaded entries are new.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub(crate) struct SpawnBatchGpu {
    pub(crate) count: u32,
    pub(crate) _b0: u32,
    pub(crate) _b1: u32,
    pub(crate) _b2: u32,
}

/// Upload arrays (reused, grown to the next power of two) and their bind groups.
struct Uploads {
    capacity: u64,
    batch: GpuArray<SpawnBatchGpu>,
    pos: GpuArray<[f32; 4]>,
    vel: GpuArray<[f32; 4]>,
    ids: GpuArray<u32>,
    groups: [wgpu::BindGroup; 2],
}

/// `fluid/spawn.wgsl`: appends uploaded particles to `[cur]`.
pub(crate) struct SpawnPass {
    kernel: ComputeKernel,
    uploads: Option<Uploads>,
}

impl SpawnPass {
    pub(crate) fn new(gpu: &Gpu) -> Self {
        let m = shader(gpu, "spawn", source("spawn"));
        let (r4, w4) = (Slot::read::<[f32; 4]>(), Slot::read_write::<[f32; 4]>());
        let kernel = ComputeKernel::new(
            gpu,
            &m,
            "spawn",
            &[
                Slot::read_write::<StateGpu>(),
                r4,
                r4,
                Slot::read::<u32>(),
                w4,
                w4,
                Slot::read_write::<u32>(),
                Slot::read_write::<f32>(),
                Slot::uniform::<SpawnBatchGpu>(),
            ],
        );
        Self {
            kernel,
            uploads: None,
        }
    }

    /// Uploads the particles (into the reused upload arrays; they grow when a batch is larger
    /// than any before) and records the append.
    pub(crate) fn encode(
        &mut self,
        gpu: &Gpu,
        enc: &mut wgpu::CommandEncoder,
        b: &FluidBuffers,
        cur: usize,
        batch: &SpawnBatch,
    ) {
        let n = batch.ids.len() as u64;
        if self.uploads.as_ref().is_none_or(|u| u.capacity < n) {
            self.uploads = Some(self.allocate(gpu, b, n.next_power_of_two()));
        }
        let u = self.uploads.as_ref().unwrap();
        u.batch.write(
            gpu,
            0,
            &[SpawnBatchGpu {
                count: n as u32,
                _b0: 0,
                _b1: 0,
                _b2: 0,
            }],
        );
        u.pos.write(gpu, 0, &batch.pos);
        u.vel.write(gpu, 0, &batch.vel);
        u.ids.write(gpu, 0, &batch.ids);
        let mut pass = crate::gpu::PassCommands::default();
        self.kernel.dispatch(&mut pass, &u.groups[cur], n as u32);
        pass.record(enc, None, "spawn");
    }

    fn allocate(&self, gpu: &Gpu, b: &FluidBuffers, capacity: u64) -> Uploads {
        let none = wgpu::BufferUsages::empty();
        let batch = GpuArray::new(gpu, "spawn batch", 1, wgpu::BufferUsages::UNIFORM);
        let pos = GpuArray::new(gpu, "spawn pos", capacity, none);
        let vel = GpuArray::new(gpu, "spawn vel", capacity, none);
        let ids = GpuArray::new(gpu, "spawn ids", capacity, none);
        let groups = [0, 1].map(|c| {
            self.kernel.bind(
                gpu,
                &[
                    b.state.raw(),
                    pos.raw(),
                    vel.raw(),
                    ids.raw(),
                    b.pos[c].raw(),
                    b.vel[c].raw(),
                    b.ids[c].raw(),
                    b.density.raw(),
                    batch.raw(),
                ],
            )
        });
        Uploads {
            capacity,
            batch,
            pos,
            vel,
            ids,
            groups,
        }
    }
}
