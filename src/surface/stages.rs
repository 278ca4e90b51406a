//! The surface's GPU stages, their kernels and the buffers sized by the capacities. Every
//! stage has the fluid's read-only group as group 0 (`shaders/fluid/view.wgsl`; no gap in a
//! pipeline layout, so switching stages keeps it bound) and its own buffers in group 1.

use super::tables::{MAX_TRIANGLES, triangle_table};
use crate::fluid::GpuFluid;
use crate::gpu::{ComputeKernel, Gpu, GpuArray, PrefixScan, Slot};
use bytemuck::{Pod, Zeroable};
use glam::Vec3;

/// `SurfaceParams` of the surface prelude (uniform).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct SurfaceParamsGpu {
    /// Vertices are clamped into [clip_min, clip_max] (the domain, m).
    pub clip_min: [f32; 3],
    /// Field node pitch (m).
    pub cell: f32,
    pub clip_max: [f32; 3],
    pub iso: f32,
    pub max_nodes: u32,
    pub max_vertices: u32,
    pub max_triangles: u32,
    pub _s0: u32,
}

/// `SurfaceState` of the surface prelude: this frame's grid and counts.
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

/// Vertex layout of `GpuSurface::vertices`: position (w = 1) then normal (w = 0), 32 bytes.
pub const VERTEX_STRIDE: u64 = 32;

/// Bounds reset value: min at +max, max at 0 (in the order-preserving u32 map).
pub(crate) const INIT_BOUNDS: [u32; 6] = [u32::MAX, u32::MAX, u32::MAX, 0, 0, 0];

/// The stages, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Stage {
    /// Bounds of the particles (atomic min / max).
    Bounds,
    /// The field grid and the indirect dispatch arguments.
    Plan,
    /// phi at every node.
    Field,
    /// Vertices per node, triangles per cell.
    Classify,
    /// Prefix sums into output offsets.
    Scan,
    /// Vertices and triangles.
    Emit,
    /// Counts, overflow flags, draw arguments.
    Finish,
}

impl Stage {
    pub(crate) const ALL: [Stage; 7] = [
        Stage::Bounds,
        Stage::Plan,
        Stage::Field,
        Stage::Classify,
        Stage::Scan,
        Stage::Emit,
        Stage::Finish,
    ];

    /// Pass label (and profiler row).
    pub(crate) fn name(self) -> &'static str {
        match self {
            Stage::Bounds => "surface_bounds",
            Stage::Plan => "surface_plan",
            Stage::Field => "surface_field",
            Stage::Classify => "surface_classify",
            Stage::Scan => "surface_scan",
            Stage::Emit => "surface_emit",
            Stage::Finish => "surface_finish",
        }
    }
}

/// The surface prelude and the fluid's, with its read-only group.
const PRELUDES: [&str; 3] = [
    crate::fluid::passes::PRELUDE,
    include_str!("../../shaders/fluid/view.wgsl"),
    include_str!("../../shaders/surface/prelude.wgsl"),
];

/// (entry point, pass source) of each kernel.
pub(crate) const SOURCES: [(&str, &str); 6] = [
    (
        "surface_bounds",
        include_str!("../../shaders/surface/bounds.wgsl"),
    ),
    (
        "surface_plan",
        include_str!("../../shaders/surface/plan.wgsl"),
    ),
    (
        "surface_field",
        include_str!("../../shaders/surface/field.wgsl"),
    ),
    (
        "surface_classify",
        include_str!("../../shaders/surface/classify.wgsl"),
    ),
    (
        "surface_emit",
        include_str!("../../shaders/surface/emit.wgsl"),
    ),
    (
        "surface_finish",
        include_str!("../../shaders/surface/finish.wgsl"),
    ),
];

/// Full source of a surface pass (shader contract tests).
pub(crate) fn source(pass: &str) -> String {
    let mut parts = PRELUDES.to_vec();
    parts.push(pass);
    crate::gpu::shader_source(&parts)
}

/// The kernels, built once.
pub(crate) struct Pipelines {
    bounds: ComputeKernel,
    plan: ComputeKernel,
    field: ComputeKernel,
    classify: ComputeKernel,
    emit: ComputeKernel,
    finish: ComputeKernel,
}

impl Pipelines {
    pub(crate) fn new(gpu: &Gpu, fluid: &GpuFluid) -> Self {
        let view = Some(fluid.groups().read_layout());
        let (ru, wu) = (Slot::read::<u32>(), Slot::read_write::<u32>());
        let (rf, wf) = (Slot::read::<f32>(), Slot::read_write::<f32>());
        let u = Slot::uniform::<SurfaceParamsGpu>();
        let (rs, ws) = (
            Slot::read::<SurfaceState>(),
            Slot::read_write::<SurfaceState>(),
        );
        let k = |i: usize, fluid_group, slots: &[Slot]| {
            let (entry, src) = SOURCES[i];
            let m = crate::gpu::shader_module(gpu, entry, &{
                let mut parts = PRELUDES.to_vec();
                parts.push(src);
                parts
            });
            ComputeKernel::with_own(gpu, &m, entry, &[fluid_group], slots)
        };
        Self {
            bounds: k(0, view, &[Slot::read_write::<[u32; 6]>()]),
            plan: k(
                1,
                view,
                &[
                    u,
                    Slot::read::<[u32; 6]>(),
                    ws,
                    Slot::read_write::<[u32; 6]>(),
                ],
            ),
            field: k(2, view, &[u, rs, wf]),
            classify: k(3, view, &[u, rs, rf, ru, wu, wu]),
            emit: k(
                4,
                view,
                &[u, rs, rf, ru, ru, ru, Slot::read_write::<[f32; 4]>(), wu],
            ),
            finish: k(5, view, &[u, ws, ru, ru, Slot::read_write::<[u32; 5]>()]),
        }
    }
}

/// Buffers shared by every capacity: the table, bounds, state and the indirect arguments.
pub(crate) struct Fixed {
    pub(crate) table: GpuArray<u32>,
    pub(crate) bounds: GpuArray<u32>,
    /// [`INIT_BOUNDS`], copied into `bounds` at the start of each update (a copy in the
    /// frame's encoder, not a queue write, which would wait for the submit thread).
    pub(crate) init_bounds: GpuArray<u32>,
    pub(crate) state: GpuArray<SurfaceState>,
    /// Indirect dispatch arguments: nodes (0), field bricks (12).
    pub(crate) dispatch: wgpu::Buffer,
    /// `DrawIndexedIndirectArgs`.
    pub(crate) draw: wgpu::Buffer,
}

impl Fixed {
    pub(crate) fn new(gpu: &Gpu) -> Self {
        let flat: Vec<u32> = triangle_table()
            .iter()
            .flat_map(|row| row.iter().map(|&e| e as u32))
            .collect();
        debug_assert_eq!(flat.len(), 256 * 3 * MAX_TRIANGLES);
        let none = wgpu::BufferUsages::empty();
        let indirect = wgpu::BufferUsages::INDIRECT;
        Self {
            table: GpuArray::from_slice(gpu, "mc table", &flat, none),
            bounds: GpuArray::from_slice(gpu, "surface bounds", &INIT_BOUNDS, none),
            init_bounds: GpuArray::from_slice(gpu, "surface init bounds", &INIT_BOUNDS, none),
            state: GpuArray::from_slice(gpu, "surface state", &[SurfaceState::default()], none),
            dispatch: GpuArray::<u32>::new(gpu, "surface dispatch", 6, indirect).buffer,
            draw: GpuArray::<u32>::new(gpu, "surface draw", 5, indirect).buffer,
        }
    }
}

/// What the sized buffers are made for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Sizing {
    pub(crate) cell: f32,
    pub(crate) iso: f32,
    pub(crate) clip: (Vec3, Vec3),
    /// Nodes, vertices, triangles.
    pub(crate) caps: [u32; 3],
}

/// Buffers sized by the capacities, and the bind groups over them.
pub(crate) struct SizedBuffers {
    pub(crate) caps: [u32; 3],
    _uniform: GpuArray<SurfaceParamsGpu>,
    pub(crate) phi: GpuArray<f32>,
    vcount: GpuArray<u32>,
    tcount: GpuArray<u32>,
    pub(crate) vertices: wgpu::Buffer,
    pub(crate) indices: wgpu::Buffer,
    vscan: PrefixScan,
    tscan: PrefixScan,
    groups: [wgpu::BindGroup; 6],
}

impl SizedBuffers {
    pub(crate) fn new(gpu: &Gpu, k: &Pipelines, f: &Fixed, s: Sizing) -> Self {
        let [max_nodes, max_vertices, max_triangles] = s.caps;
        let none = wgpu::BufferUsages::empty();
        let uniform = GpuArray::from_slice(
            gpu,
            "surface params",
            &[SurfaceParamsGpu {
                clip_min: s.clip.0.into(),
                cell: s.cell,
                clip_max: s.clip.1.into(),
                iso: s.iso,
                max_nodes,
                max_vertices,
                max_triangles,
                _s0: 0,
            }],
            wgpu::BufferUsages::UNIFORM,
        );
        let phi = GpuArray::new(gpu, "surface phi", max_nodes as u64, none);
        let vcount = GpuArray::new(gpu, "surface vcount", max_nodes as u64 + 1, none);
        let tcount = GpuArray::new(gpu, "surface tcount", max_nodes as u64 + 1, none);
        let vertices = GpuArray::<[f32; 4]>::new(
            gpu,
            "surface vertices",
            max_vertices as u64 * 2,
            wgpu::BufferUsages::VERTEX,
        )
        .buffer;
        let indices = GpuArray::<u32>::new(
            gpu,
            "surface indices",
            max_triangles as u64 * 3,
            wgpu::BufferUsages::INDEX,
        )
        .buffer;
        let vscan = PrefixScan::new(gpu, vcount.raw(), max_nodes + 1);
        let tscan = PrefixScan::new(gpu, tcount.raw(), max_nodes + 1);
        let (u, st) = (uniform.raw(), f.state.raw());
        let (ph, vc, tc) = (phi.raw(), vcount.raw(), tcount.raw());
        let tb = f.table.raw();
        let groups = [
            k.bounds.bind(gpu, &[f.bounds.raw()]),
            k.plan.bind(gpu, &[u, f.bounds.raw(), st, &f.dispatch]),
            k.field.bind(gpu, &[u, st, ph]),
            k.classify.bind(gpu, &[u, st, ph, tb, vc, tc]),
            k.emit
                .bind(gpu, &[u, st, ph, tb, vc, tc, &vertices, &indices]),
            k.finish.bind(gpu, &[u, st, vc, tc, &f.draw]),
        ];
        Self {
            caps: s.caps,
            _uniform: uniform,
            phi,
            vcount,
            tcount,
            vertices,
            indices,
            vscan,
            tscan,
            groups,
        }
    }

    /// Zeroes the per-node counts (before the stages).
    pub(crate) fn clear(&self, enc: &mut wgpu::CommandEncoder) {
        enc.clear_buffer(self.vcount.raw(), 0, None);
        enc.clear_buffer(self.tcount.raw(), 0, None);
    }

    /// Copies the mesh held by `old` (the last one drawn) into these buffers, so that the
    /// draw arguments still draw it after a growth.
    pub(crate) fn keep_mesh(&self, old: &SizedBuffers, enc: &mut wgpu::CommandEncoder) {
        let v = old.vertices.size().min(self.vertices.size());
        let i = old.indices.size().min(self.indices.size());
        enc.copy_buffer_to_buffer(&old.vertices, 0, &self.vertices, 0, v);
        enc.copy_buffer_to_buffer(&old.indices, 0, &self.indices, 0, i);
    }

    /// Records `stage`.
    pub(crate) fn encode(
        &self,
        stage: Stage,
        k: &Pipelines,
        f: &Fixed,
        fluid: &GpuFluid,
        p: &mut crate::gpu::PassCommands,
    ) {
        let view = Some(fluid.read_group());
        let own = |i: usize| Some(&self.groups[i]);
        match stage {
            Stage::Bounds => k
                .bounds
                .dispatch_groups(p, &[view, own(0)], fluid.dispatch_bound()),
            Stage::Plan => k.plan.dispatch_groups_one(p, &[view, own(1)]),
            Stage::Field => k
                .field
                .dispatch_indirect(p, &[view, own(2)], &f.dispatch, 12),
            Stage::Classify => k
                .classify
                .dispatch_indirect(p, &[view, own(3)], &f.dispatch, 0),
            Stage::Scan => {
                self.vscan.encode(p);
                self.tscan.encode(p);
            }
            Stage::Emit => k.emit.dispatch_indirect(p, &[view, own(4)], &f.dispatch, 0),
            Stage::Finish => k.finish.dispatch_groups_one(p, &[view, own(5)]),
        }
    }
}
