//! GPU marching cubes: bounds -> plan -> field -> classify -> scan -> emit -> finish, all on
//! the GPU, into vertex / index / indirect-draw buffers a renderer draws directly. No CPU round
//! trip per frame: the counts come back a frame late through the read-back ring and grow the
//! buffers when a frame overflowed them. A frame that overflows leaves the last mesh that fit
//! in the buffers, and its draw arguments, so the water never disappears for a frame.

use super::stages::{Fixed, INIT_BOUNDS, Pipelines, SizedBuffers, Sizing, Stage};
use super::{FieldGrid, SurfaceMesh, SurfaceParams};
use crate::error::{CascataError, Result};
use crate::fluid::GpuFluid;
use crate::gpu::{Gpu, Profiler, ReadbackRing, Recorder, TimingTable};
use glam::Vec3;

pub use super::stages::{SurfaceState, VERTEX_STRIDE};

/// `caps` (nodes, vertices, triangles) within what one storage binding of the device holds
/// (`max_storage_buffer_binding_size`, and `max_buffer_size`): 4 bytes a node, a vertex
/// [`VERTEX_STRIDE`], 12 bytes a triangle. A frame that needs more overflows and keeps the last
/// mesh, rather than failing to create the buffers (bevy's default limits hold 128 MiB a
/// binding: about 4.2M vertices).
fn most_caps(gpu: &Gpu, caps: [u32; 3]) -> [u32; 3] {
    let l = gpu.device.limits();
    let bytes = l.max_storage_buffer_binding_size.min(l.max_buffer_size);
    let each = [4, VERTEX_STRIDE, 12];
    std::array::from_fn(|k| {
        caps[k]
            .min((bytes / each[k]).saturating_sub(1).min(u32::MAX as u64) as u32)
            .max(1)
    })
}

/// Most synchronous redos of one update before a mesh has ever been drawn.
const FIRST_MESH_TRIES: u32 = 6;

/// The water surface of a [`GpuFluid`], rebuilt on the GPU every [`GpuSurface::update`].
pub struct GpuSurface {
    gpu: Gpu,
    params: SurfaceParams,
    sizing: Sizing,
    pipelines: Pipelines,
    fixed: Fixed,
    sized: SizedBuffers,
    ring: ReadbackRing<u64>,
    last: SurfaceState,
    overflows: u64,
    /// Frames updated; the last frame counted as overflowed.
    frame: u64,
    counted_frame: u64,
    /// True once a frame drew a mesh (until then an overflowing frame is redone at once).
    drawn: bool,
    /// True once an overflow at the device's binding limit (where nothing can grow) was
    /// reported; until a frame fits again, such overflows are only counted.
    limit_reported: bool,
    profiler: Option<Profiler>,
    profiled: u64,
}

impl GpuSurface {
    /// Prepares the passes for `fluid` with the given settings.
    pub fn new(fluid: &GpuFluid, params: SurfaceParams) -> Result<Self> {
        params.validate()?;
        let gpu = fluid.gpu().clone();
        let scope = gpu.scope();
        let pipelines = Pipelines::new(&gpu, fluid);
        let fixed = Fixed::new(&gpu);
        let d = fluid.params().domain;
        let sizing = Sizing {
            cell: params.cell_factor * fluid.params().spacing,
            iso: params.iso,
            clip: (d.min, d.max),
            caps: most_caps(
                &gpu,
                [params.max_nodes, params.max_vertices, params.max_triangles],
            ),
        };
        let sized = SizedBuffers::new(&gpu, &pipelines, &fixed, sizing);
        scope.finish("creating the surface")?;
        Ok(Self {
            gpu,
            params,
            sizing,
            pipelines,
            fixed,
            sized,
            ring: ReadbackRing::new(
                "surface state ring",
                std::mem::size_of::<SurfaceState>() as u64,
                2,
            ),
            last: SurfaceState::default(),
            overflows: 0,
            frame: 0,
            counted_frame: 0,
            drawn: false,
            limit_reported: false,
            profiler: None,
            profiled: 0,
        })
    }

    /// The settings.
    pub fn params(&self) -> &SurfaceParams {
        &self.params
    }

    /// Rebuilds the mesh from the fluid's current particles (records and submits GPU work
    /// only). If an earlier frame overflowed, the buffers grow first, keeping the last mesh.
    /// Until a first mesh has been drawn, an overflowing frame is redone at once after
    /// growing (this waits for the GPU, at most a few times at start-up).
    pub fn update(&mut self, fluid: &GpuFluid) -> Result<()> {
        self.collect()?;
        self.record(fluid)?;
        let mut tries = 0;
        while !self.drawn && fluid.dispatch_bound() > 0 && tries < FIRST_MESH_TRIES {
            let s = self.state_sync()?;
            if s.overflow == 0 {
                self.drawn = s.triangles > 0;
                break;
            }
            self.record(fluid)?;
            tries += 1;
        }
        Ok(())
    }

    /// Grows the buffers if the latest counts ask for it, then records and submits a frame.
    fn record(&mut self, fluid: &GpuFluid) -> Result<()> {
        let scope = self.gpu.scope();
        let mut rec = Recorder::new(&self.gpu, "cascata surface", self.profiler.take());
        let need = self.needed_caps();
        if need != self.sized.caps {
            log::info!("cascata: surface buffers grow to {need:?} (nodes, vertices, triangles)");
            self.sizing.caps = need;
            let grown = SizedBuffers::new(&self.gpu, &self.pipelines, &self.fixed, self.sizing);
            grown.keep_mesh(&self.sized, rec.encoder());
            self.sized = grown;
        }
        let (bounds, init) = (self.fixed.bounds.raw(), self.fixed.init_bounds.raw());
        let bytes = std::mem::size_of_val(&INIT_BOUNDS) as u64;
        rec.encoder()
            .copy_buffer_to_buffer(init, 0, bounds, 0, bytes);
        self.sized.clear(rec.encoder());
        for stage in Stage::ALL {
            let (k, f, s) = (&self.pipelines, &self.fixed, &self.sized);
            rec.stage(stage.name(), |p| s.encode(stage, k, f, fluid, p));
        }
        self.frame += 1;
        let (frame, state) = (self.frame, self.fixed.state.raw());
        self.ring.record(&self.gpu, rec.tail(), state, frame);
        let after = vec![self.ring.map_after_submit()];
        let timed = rec.submit_later(&self.gpu, &mut self.profiler, after);
        self.profiled += timed? as u64;
        scope.finish("surface update")
    }

    /// Turns per-stage GPU timestamps on or off (false when the device has none). While on,
    /// each update waits for its timestamps.
    pub fn set_profiling(&mut self, on: bool) -> bool {
        if on && self.profiler.is_none() {
            self.profiler = Profiler::new(&self.gpu, 64);
        }
        if !on {
            self.profiler = None;
        }
        self.profiled = 0;
        self.profiler.is_some()
    }

    /// Per-stage GPU times accumulated while profiling.
    pub fn timings(&self) -> TimingTable {
        self.profiler
            .as_ref()
            .map(|p| p.table(self.profiled))
            .unwrap_or_default()
    }

    /// Takes the counts that came back (without waiting).
    fn collect(&mut self) -> Result<()> {
        self.gpu.poll()?;
        if let Some((frame, bytes)) = self.ring.newest() {
            self.last = bytemuck::pod_read_unaligned(&bytes);
            self.note(frame);
        }
        Ok(())
    }

    /// Counts an overflow of `frame` (once), or notes that it drew a mesh.
    fn note(&mut self, frame: u64) {
        if self.last.overflow != 0 && frame > self.counted_frame {
            self.counted_frame = frame;
            self.overflows += 1;
            let stuck = self.needed_caps() == self.sized.caps;
            if !stuck {
                log::warn!(
                    "cascata: surface frame {frame} overflowed its buffers (the last mesh \
                     stays): {:?}",
                    self.last
                );
            } else if !self.limit_reported {
                // Reported once: a frame past the limit would otherwise warn every frame.
                self.limit_reported = true;
                log::warn!(
                    "cascata: surface frame {frame} needs more than one storage binding of the \
                     device holds ({:?} nodes, vertices, triangles at most); frames that need \
                     more keep the last mesh: {:?}",
                    self.sized.caps,
                    self.last
                );
            }
        } else if self.last.overflow == 0 {
            self.limit_reported = false;
            self.drawn |= self.last.triangles > 0;
        }
    }

    fn needed_caps(&self) -> [u32; 3] {
        // Twice what the frame needed: a splash that keeps growing overflows once or twice
        // instead of at every half again (each growth costs the caller milliseconds of buffer
        // creation; BENCHMARKS run 38: five growths of 1.5x in a 1M splash's 30 timed frames).
        let grow = |cap: u32, need: u32| {
            if need > cap {
                need.saturating_mul(2)
            } else {
                cap
            }
        };
        let l = &self.last;
        let c = self.sized.caps;
        let want = [
            grow(c[0], l.needed_nodes),
            grow(c[1], l.vertices),
            grow(c[2], l.triangles),
        ];
        most_caps(&self.gpu, want)
    }

    /// Blocks until the GPU is done and returns the latest frame's counts.
    pub fn state_sync(&mut self) -> Result<SurfaceState> {
        self.gpu.wait()?;
        self.collect()?;
        let s = self.fixed.state.read(&self.gpu, 1)?[0];
        self.last = s;
        self.note(self.frame);
        Ok(s)
    }

    /// Reads the latest frame's mesh back to the CPU (blocking). If that frame overflowed the
    /// buffers, this is [`CascataError::SurfaceOverflow`]: the buffers still hold (and draw)
    /// the mesh before it, and grow at the next update; [`GpuSurface::update_exact`] redoes the
    /// frame until it fits.
    pub fn read_mesh(&mut self) -> Result<SurfaceMesh> {
        let s = self.state_sync()?;
        if s.overflow != 0 {
            return Err(CascataError::SurfaceOverflow {
                nodes: s.needed_nodes,
                vertices: s.vertices,
                triangles: s.triangles,
                capacities: self.sized.caps,
            });
        }
        if s.triangles == 0 {
            return Ok(SurfaceMesh::default());
        }
        let v: Vec<[f32; 4]> = bytemuck::pod_collect_to_vec(&crate::gpu::read_buffer(
            &self.gpu,
            &self.sized.vertices,
            0,
            s.vertices as u64 * VERTEX_STRIDE,
        )?);
        let indices: Vec<u32> = bytemuck::pod_collect_to_vec(&crate::gpu::read_buffer(
            &self.gpu,
            &self.sized.indices,
            0,
            s.triangles as u64 * 12,
        )?);
        Ok(SurfaceMesh {
            positions: v
                .iter()
                .step_by(2)
                .map(|p| Vec3::new(p[0], p[1], p[2]))
                .collect(),
            normals: v
                .iter()
                .skip(1)
                .step_by(2)
                .map(|p| Vec3::new(p[0], p[1], p[2]))
                .collect(),
            indices,
        })
    }

    /// Updates from the fluid and reads the mesh back, growing the buffers and redoing the
    /// frame until it fits (blocking; exports and tools).
    pub fn update_exact(&mut self, fluid: &GpuFluid) -> Result<SurfaceMesh> {
        self.update(fluid)?;
        loop {
            match self.read_mesh() {
                Err(CascataError::SurfaceOverflow { .. }) => self.record(fluid)?,
                r => return r,
            }
        }
    }

    /// This frame's field grid and node values (blocking; for tests and debugging).
    pub fn read_field(&mut self) -> Result<(FieldGrid, Vec<f32>)> {
        let s = self.state_sync()?;
        let grid = FieldGrid {
            origin: Vec3::from(s.origin),
            cell: self.sizing.cell,
            dims: s.dims,
        };
        Ok((grid, self.sized.phi.read(&self.gpu, s.node_count as u64)?))
    }

    /// Vertex buffer (`VERTEX | STORAGE`): [`VERTEX_STRIDE`] bytes per vertex.
    pub fn vertices(&self) -> &wgpu::Buffer {
        &self.sized.vertices
    }

    /// Index buffer (`INDEX | STORAGE`), u32.
    pub fn indices(&self) -> &wgpu::Buffer {
        &self.sized.indices
    }

    /// `DrawIndexedIndirectArgs` for `draw_indexed_indirect`: the latest mesh that fit.
    pub fn draw_args(&self) -> &wgpu::Buffer {
        &self.fixed.draw
    }

    /// Index count the draw arguments hold now (blocking; tests).
    pub fn drawn_indices(&self) -> Result<u32> {
        let b = crate::gpu::read_buffer(&self.gpu, &self.fixed.draw, 0, 4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    /// Capacities (nodes, vertices, triangles).
    pub fn capacities(&self) -> [u32; 3] {
        self.sized.caps
    }

    /// Frames whose output did not fit (reported; they drew the mesh before them, then the
    /// buffers grew).
    pub fn overflows(&self) -> u64 {
        self.overflows
    }
}
