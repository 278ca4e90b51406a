//! GPU marching cubes: bounds -> plan -> field -> classify -> scan -> emit -> finish, all on
//! the GPU, into public vertex / index / indirect-draw buffers. No CPU round trip per frame:
//! the counts come back a frame late through a staging buffer and grow the buffers when a
//! frame overflowed them.

use super::tables::{MAX_TRIANGLES, triangle_table};
use super::{FieldGrid, SurfaceMesh, SurfaceParams};
use crate::error::Result;
use crate::fluid::GpuFluid;
use crate::gpu::{
    Binding, ComputeKernel, Gpu, GpuArray, PrefixScan, Profiler, TimingTable, compute_pass,
    shader_module,
};
use bytemuck::{Pod, Zeroable};
use glam::Vec3;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// `SurfaceParams` of common.wgsl.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct SurfaceUniform {
    cell: f32,
    iso: f32,
    max_nodes: u32,
    max_vertices: u32,
    max_triangles: u32,
    _pad: [u32; 3],
}

/// `SurfaceState` of common.wgsl: this frame's grid and counts.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, Default, PartialEq)]
pub struct SurfaceState {
    pub origin: [f32; 3],
    pub node_count: u32,
    pub dims: [u32; 3],
    /// Bit 0 nodes, bit 1 vertices, bit 2 triangles.
    pub overflow: u32,
    pub vertices: u32,
    pub triangles: u32,
    pub needed_nodes: u32,
    pub _pad: u32,
}

/// Vertex layout of [`GpuSurface::vertices`]: position (w = 1) then normal (w = 0), 32 bytes.
pub const VERTEX_STRIDE: u64 = 32;

struct Kernels {
    bounds: ComputeKernel,
    plan: ComputeKernel,
    field: ComputeKernel,
    classify: ComputeKernel,
    emit: ComputeKernel,
    finish: ComputeKernel,
}

/// Buffers sized by the capacities, and the bind groups over them.
struct Sized {
    caps: [u32; 3],
    _uniform: GpuArray<SurfaceUniform>,
    phi: GpuArray<f32>,
    vcount: GpuArray<u32>,
    tcount: GpuArray<u32>,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    vscan: PrefixScan,
    tscan: PrefixScan,
    groups: [wgpu::BindGroup; 2], // bounds (per parity)
    plan: wgpu::BindGroup,
    field: [wgpu::BindGroup; 2],
    classify: wgpu::BindGroup,
    emit: wgpu::BindGroup,
    finish: wgpu::BindGroup,
}

/// The water surface of a [`GpuFluid`], rebuilt on the GPU every [`GpuSurface::update`].
pub struct GpuSurface {
    gpu: Gpu,
    params: SurfaceParams,
    cell: f32,
    k: Kernels,
    table: GpuArray<u32>,
    bounds: GpuArray<u32>,
    state: GpuArray<SurfaceState>,
    dispatch: wgpu::Buffer,
    draw: wgpu::Buffer,
    sized: Sized,
    readback: wgpu::Buffer,
    ready: Arc<AtomicBool>,
    in_flight: bool,
    last: SurfaceState,
    overflows: u64,
    /// Frames updated, the frame the readback holds, the last frame counted as overflowed.
    frame: u64,
    readback_frame: u64,
    counted_frame: u64,
    profiler: Option<Profiler>,
    profiled: u64,
}

const INIT_BOUNDS: [u32; 6] = [u32::MAX, u32::MAX, u32::MAX, 0, 0, 0];

impl GpuSurface {
    /// Prepares the passes for `fluid` with the given settings.
    pub fn new(fluid: &GpuFluid, params: SurfaceParams) -> Result<Self> {
        params.validate()?;
        let gpu = fluid.gpu().clone();
        let scope = gpu.scope();
        use Binding::*;
        let m = |name: &str, src: &str| shader_module(&gpu, name, src);
        let k = Kernels {
            bounds: ComputeKernel::new(
                &gpu,
                &m(
                    "surface_bounds",
                    include_str!("../../shaders/surface_bounds.wgsl"),
                ),
                "surface_bounds",
                &[Uniform, ReadOnly, ReadOnly, ReadWrite],
            ),
            plan: ComputeKernel::new(
                &gpu,
                &m(
                    "surface_plan",
                    include_str!("../../shaders/surface_plan.wgsl"),
                ),
                "surface_plan",
                &[Uniform, Uniform, ReadOnly, ReadWrite, ReadWrite],
            ),
            field: ComputeKernel::new(
                &gpu,
                &m(
                    "surface_field",
                    include_str!("../../shaders/surface_field.wgsl"),
                ),
                "surface_field",
                &[
                    Uniform, Uniform, ReadOnly, ReadOnly, ReadOnly, ReadOnly, ReadWrite,
                ],
            ),
            classify: ComputeKernel::new(
                &gpu,
                &m(
                    "surface_classify",
                    include_str!("../../shaders/surface_classify.wgsl"),
                ),
                "surface_classify",
                &[Uniform, ReadOnly, ReadOnly, ReadOnly, ReadWrite, ReadWrite],
            ),
            emit: ComputeKernel::new(
                &gpu,
                &m(
                    "surface_emit",
                    include_str!("../../shaders/surface_emit.wgsl"),
                ),
                "surface_emit",
                &[
                    Uniform, ReadOnly, ReadOnly, ReadOnly, ReadOnly, ReadOnly, ReadWrite, ReadWrite,
                ],
            ),
            finish: ComputeKernel::new(
                &gpu,
                &m(
                    "surface_finish",
                    include_str!("../../shaders/surface_finish.wgsl"),
                ),
                "surface_finish",
                &[Uniform, ReadWrite, ReadOnly, ReadOnly, ReadWrite],
            ),
        };
        let flat: Vec<u32> = triangle_table()
            .iter()
            .flat_map(|row| row.iter().map(|&e| e as u32))
            .collect();
        debug_assert_eq!(flat.len(), 256 * 3 * MAX_TRIANGLES);
        let none = wgpu::BufferUsages::empty();
        let table = GpuArray::from_slice(&gpu, "mc table", &flat, none);
        let bounds = GpuArray::from_slice(&gpu, "surface bounds", &INIT_BOUNDS, none);
        let state = GpuArray::from_slice(&gpu, "surface state", &[SurfaceState::default()], none);
        let mk = |label, size, usage| {
            gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        };
        let indirect = wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::INDIRECT
            | wgpu::BufferUsages::COPY_SRC;
        let dispatch = mk("surface dispatch", 24, indirect);
        let draw = mk("surface draw", 20, indirect);
        let readback = mk(
            "surface readback",
            std::mem::size_of::<SurfaceState>() as u64,
            wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        );
        let cell = params.cell_factor * fluid.params().spacing;
        let caps = [params.max_nodes, params.max_vertices, params.max_triangles];
        let sized = Self::allocate(
            &gpu, &k, fluid, &table, &bounds, &state, &dispatch, &draw, cell, params.iso, caps,
        );
        scope.finish("creating the surface")?;
        Ok(Self {
            gpu,
            params,
            cell,
            k,
            table,
            bounds,
            state,
            dispatch,
            draw,
            sized,
            readback,
            ready: Arc::new(AtomicBool::new(false)),
            in_flight: false,
            last: SurfaceState::default(),
            overflows: 0,
            frame: 0,
            readback_frame: 0,
            counted_frame: 0,
            profiler: None,
            profiled: 0,
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn allocate(
        gpu: &Gpu,
        k: &Kernels,
        fluid: &GpuFluid,
        table: &GpuArray<u32>,
        bounds: &GpuArray<u32>,
        state: &GpuArray<SurfaceState>,
        dispatch: &wgpu::Buffer,
        draw: &wgpu::Buffer,
        cell: f32,
        iso: f32,
        caps: [u32; 3],
    ) -> Sized {
        let [max_nodes, max_vertices, max_triangles] = caps;
        let none = wgpu::BufferUsages::empty();
        let uniform = GpuArray::from_slice(
            gpu,
            "surface params",
            &[SurfaceUniform {
                cell,
                iso,
                max_nodes,
                max_vertices,
                max_triangles,
                _pad: [0; 3],
            }],
            wgpu::BufferUsages::UNIFORM,
        );
        let phi = GpuArray::new(gpu, "surface phi", max_nodes as u64, none);
        let vcount = GpuArray::new(gpu, "surface vcount", max_nodes as u64 + 1, none);
        let tcount = GpuArray::new(gpu, "surface tcount", max_nodes as u64 + 1, none);
        let out = |label, size, usage: wgpu::BufferUsages| {
            gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: usage | wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            })
        };
        let vertices = out(
            "surface vertices",
            max_vertices as u64 * VERTEX_STRIDE,
            wgpu::BufferUsages::VERTEX,
        );
        let indices = out(
            "surface indices",
            max_triangles as u64 * 12,
            wgpu::BufferUsages::INDEX,
        );
        let vscan = PrefixScan::new(gpu, &vcount.buffer, max_nodes + 1);
        let tscan = PrefixScan::new(gpu, &tcount.buffer, max_nodes + 1);
        let b = fluid.buffers();
        let groups = [0, 1].map(|c| {
            k.bounds.bind(
                gpu,
                &[
                    &b.params.buffer,
                    &b.cells.buffer,
                    &b.pos[c].buffer,
                    &bounds.buffer,
                ],
            )
        });
        let plan = k.plan.bind(
            gpu,
            &[
                &b.params.buffer,
                &uniform.buffer,
                &bounds.buffer,
                &state.buffer,
                dispatch,
            ],
        );
        let field = [0, 1].map(|c| {
            k.field.bind(
                gpu,
                &[
                    &b.params.buffer,
                    &uniform.buffer,
                    &state.buffer,
                    &b.cells.buffer,
                    &b.pos[c].buffer,
                    &b.density.buffer,
                    &phi.buffer,
                ],
            )
        });
        let classify = k.classify.bind(
            gpu,
            &[
                &uniform.buffer,
                &state.buffer,
                &phi.buffer,
                &table.buffer,
                &vcount.buffer,
                &tcount.buffer,
            ],
        );
        let emit = k.emit.bind(
            gpu,
            &[
                &uniform.buffer,
                &state.buffer,
                &phi.buffer,
                &table.buffer,
                &vcount.buffer,
                &tcount.buffer,
                &vertices,
                &indices,
            ],
        );
        let finish = k.finish.bind(
            gpu,
            &[
                &uniform.buffer,
                &state.buffer,
                &vcount.buffer,
                &tcount.buffer,
                draw,
            ],
        );
        Sized {
            caps,
            _uniform: uniform,
            phi,
            vcount,
            tcount,
            vertices,
            indices,
            vscan,
            tscan,
            groups,
            plan,
            field,
            classify,
            emit,
            finish,
        }
    }

    /// Rebuilds the mesh from the fluid's current particles (records and submits GPU work
    /// only). If an earlier frame overflowed, the buffers grow first.
    pub fn update(&mut self, fluid: &GpuFluid) -> Result<()> {
        self.collect()?;
        let need = self.needed_caps();
        if need != self.sized.caps {
            log::info!("cascata: surface buffers grow to {need:?} (nodes, vertices, triangles)");
            self.sized = Self::allocate(
                &self.gpu,
                &self.k,
                fluid,
                &self.table,
                &self.bounds,
                &self.state,
                &self.dispatch,
                &self.draw,
                self.cell,
                self.params.iso,
                need,
            );
        }
        let scope = self.gpu.scope();
        self.bounds.write(&self.gpu, 0, &INIT_BOUNDS);
        let mut enc = self.gpu.device.create_command_encoder(&Default::default());
        self.encode(&mut enc, fluid);
        if !self.in_flight {
            enc.copy_buffer_to_buffer(&self.state.buffer, 0, &self.readback, 0, None);
        }
        self.gpu.queue.submit([enc.finish()]);
        if let Some(p) = &mut self.profiler {
            p.collect(&self.gpu)?;
            self.profiled += 1;
        }
        self.frame += 1;
        if !self.in_flight {
            self.in_flight = true;
            self.readback_frame = self.frame;
            let r = self.ready.clone();
            self.readback
                .slice(..)
                .map_async(wgpu::MapMode::Read, move |res| {
                    r.store(res.is_ok(), Ordering::Release);
                });
        }
        scope.finish("surface update")
    }

    /// Records the surface stages into `enc` (the bounds must have been reset):
    /// bounds -> plan -> field -> classify -> scan -> emit -> finish. One compute pass for all
    /// of them, or one per stage while profiling.
    fn encode(&mut self, enc: &mut wgpu::CommandEncoder, fluid: &GpuFluid) {
        let c = fluid.current();
        let upper = fluid.params().capacity;
        enc.clear_buffer(&self.sized.vcount.buffer, 0, None);
        enc.clear_buffer(&self.sized.tcount.buffer, 0, None);
        const STAGES: [&str; 7] = [
            "surface_bounds",
            "surface_plan",
            "surface_field",
            "surface_classify",
            "surface_scan",
            "surface_emit",
            "surface_finish",
        ];
        if let Some(prof) = self.profiler.as_mut() {
            for (k, name) in STAGES.iter().enumerate() {
                let mut p = compute_pass(enc, Some(&mut *prof), name);
                Self::stage(&self.k, &self.sized, &self.dispatch, &mut p, k, c, upper);
            }
            prof.resolve(enc);
        } else {
            let mut p = compute_pass(enc, None, "surface");
            for k in 0..STAGES.len() {
                Self::stage(&self.k, &self.sized, &self.dispatch, &mut p, k, c, upper);
            }
        }
    }

    fn stage(
        k: &Kernels,
        s: &Sized,
        dispatch: &wgpu::Buffer,
        p: &mut wgpu::ComputePass<'_>,
        stage: usize,
        c: usize,
        upper: u32,
    ) {
        let indirect = |p: &mut wgpu::ComputePass<'_>,
                        kernel: &ComputeKernel,
                        group: &wgpu::BindGroup,
                        offset: u64| {
            p.set_pipeline(&kernel.pipeline);
            p.set_bind_group(0, group, &[]);
            p.dispatch_workgroups_indirect(dispatch, offset);
        };
        match stage {
            0 => k.bounds.dispatch(p, &s.groups[c], upper),
            1 => single(p, &k.plan, &s.plan),
            2 => indirect(p, &k.field, &s.field[c], 12),
            3 => indirect(p, &k.classify, &s.classify, 0),
            4 => {
                s.vscan.encode(p);
                s.tscan.encode(p);
            }
            5 => indirect(p, &k.emit, &s.emit, 0),
            _ => single(p, &k.finish, &s.finish),
        }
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

    fn collect(&mut self) -> Result<()> {
        if !self.in_flight {
            return Ok(());
        }
        self.gpu.poll()?;
        if self.ready.swap(false, Ordering::AcqRel) {
            self.last =
                bytemuck::pod_read_unaligned(&self.readback.slice(..).get_mapped_range()[..]);
            self.readback.unmap();
            self.in_flight = false;
            self.count_overflow(self.readback_frame);
        }
        Ok(())
    }

    fn count_overflow(&mut self, frame: u64) {
        if self.last.overflow != 0 && frame > self.counted_frame {
            self.counted_frame = frame;
            self.overflows += 1;
            log::warn!("cascata: surface overflowed its buffers: {:?}", self.last);
        }
    }

    fn needed_caps(&self) -> [u32; 3] {
        let grow = |cap: u32, need: u32| {
            if need > cap {
                need.saturating_add(need / 2)
            } else {
                cap
            }
        };
        let l = &self.last;
        let c = self.sized.caps;
        [
            grow(c[0], l.needed_nodes),
            grow(c[1], l.vertices),
            grow(c[2], l.triangles),
        ]
    }

    /// Blocks until the GPU is done and returns this frame's counts.
    pub fn state_sync(&mut self) -> Result<SurfaceState> {
        self.gpu.wait()?;
        self.collect()?;
        let s = self.state.read(&self.gpu, 1)?[0];
        self.last = s;
        self.count_overflow(self.frame);
        Ok(s)
    }

    /// Reads the mesh back to the CPU (blocking).
    pub fn read_mesh(&mut self) -> Result<SurfaceMesh> {
        let s = self.state_sync()?;
        if s.overflow != 0 || s.triangles == 0 {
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

    /// This frame's field grid and node values (blocking; for tests and debugging).
    pub fn read_field(&mut self) -> Result<(FieldGrid, Vec<f32>)> {
        let s = self.state_sync()?;
        let grid = FieldGrid {
            origin: Vec3::from(s.origin),
            cell: self.cell,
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

    /// `DrawIndexedIndirectArgs` for `draw_indexed_indirect` (0 indices on overflow).
    pub fn draw_args(&self) -> &wgpu::Buffer {
        &self.draw
    }

    /// Capacities (nodes, vertices, triangles).
    pub fn capacities(&self) -> [u32; 3] {
        self.sized.caps
    }

    /// Frames whose output did not fit (reported, then the buffers grew).
    pub fn overflows(&self) -> u64 {
        self.overflows
    }
}

fn single(p: &mut wgpu::ComputePass<'_>, k: &ComputeKernel, g: &wgpu::BindGroup) {
    p.set_pipeline(&k.pipeline);
    p.set_bind_group(0, g, &[]);
    p.dispatch_workgroups(1, 1, 1);
}
