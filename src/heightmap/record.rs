//! The heightmap's passes of one frame as owned data: the layers' clears and render passes
//! with the handles they use and their draw calls, planned on the caller's thread
//! ([`super::HeightmapRaster::plan`]) and recorded into an encoder there or later on the
//! submit thread ([`crate::gpu::Gpu::submit_later`]): wgpu encodes a render pass for the
//! driver when the pass ends, about 10 us a pass on an H100's host (`BENCHMARKS.md` run 24).

use super::passes::{Draw, PassOf};
use crate::gpu::{Profiler, compute_pass};

/// One compute dispatch of the heightmap's: a layer's slots cleared, or the occupancy built.
pub(super) struct ComputeJob {
    pub(super) pipeline: wgpu::ComputePipeline,
    pub(super) group: wgpu::BindGroup,
    pub(super) workgroups: [u32; 3],
}

/// One layer pass: the slot's surface and owner views, the layer's bind group, the solids
/// it draws and its depth band ([`super::passes::depth_band`]).
pub(super) struct LayerPass {
    pub(super) surface: wgpu::TextureView,
    pub(super) owner: wgpu::TextureView,
    pub(super) layer: usize,
    pub(super) of: PassOf,
    pub(super) band: (f32, f32),
}

/// A frame's heightmap passes, ready to record.
pub struct FramePasses {
    pub(super) clears: Vec<ComputeJob>,
    pub(super) pipeline: wgpu::RenderPipeline,
    pub(super) groups: [wgpu::BindGroup; 3],
    pub(super) meshes: wgpu::BindGroup,
    pub(super) instances: wgpu::Buffer,
    pub(super) depth: wgpu::TextureView,
    pub(super) resolution: [u32; 2],
    pub(super) passes: Vec<LayerPass>,
    pub(super) draws: Vec<Draw>,
    /// What each texel holds, built after the passes (`occupancy.rs`).
    pub(super) occupancy: ComputeJob,
}

impl FramePasses {
    /// Records the clears, then the layer passes in order (the first clears the depth
    /// attachment, the last discards it), then the occupancy, each timed as
    /// `heightmap_clear` / `heightmap` / `heightmap_occupancy` by `profiler` when one is given.
    pub fn record(&self, enc: &mut wgpu::CommandEncoder, mut profiler: Option<&mut Profiler>) {
        for c in &self.clears {
            c.record(enc, profiler.as_deref_mut(), "heightmap_clear");
        }
        let count = self.passes.len();
        let keep = |load| wgpu::Operations {
            load,
            store: wgpu::StoreOp::Store,
        };
        for (k, p) in self.passes.iter().enumerate() {
            let mut rp = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("heightmap layer"),
                color_attachments: &[&p.surface, &p.owner].map(|view| {
                    Some(wgpu::RenderPassColorAttachment {
                        view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: keep(wgpu::LoadOp::Load),
                    })
                }),
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.depth,
                    // One clear a frame: each pass draws in a depth band nearer than every
                    // earlier pass's ([`super::passes::depth_band`]), so what they left never
                    // hides it.
                    depth_ops: Some(wgpu::Operations {
                        load: if k == 0 {
                            wgpu::LoadOp::Clear(1.0)
                        } else {
                            wgpu::LoadOp::Load
                        },
                        store: if k + 1 == count {
                            wgpu::StoreOp::Discard
                        } else {
                            wgpu::StoreOp::Store
                        },
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: profiler
                    .as_deref_mut()
                    .and_then(|p| p.render_writes("heightmap")),
                occlusion_query_set: None,
                multiview_mask: None,
            });
            let [nx, nz] = self.resolution;
            let (near, far) = p.band;
            rp.set_viewport(0.0, 0.0, nx as f32, nz as f32, near, far);
            rp.set_pipeline(&self.pipeline);
            rp.set_bind_group(0, &self.groups[p.layer], &[]);
            rp.set_bind_group(1, &self.meshes, &[]);
            rp.set_vertex_buffer(0, self.instances.slice(..));
            for d in self.draws.iter().filter(|d| d.pass == p.of) {
                rp.draw(0..d.vertices, d.instances.clone());
            }
        }
        self.occupancy.record(enc, profiler, "heightmap_occupancy");
    }
}

impl ComputeJob {
    /// Records the dispatch in a compute pass of its own, timed as `name` by `profiler`.
    fn record(
        &self,
        enc: &mut wgpu::CommandEncoder,
        profiler: Option<&mut Profiler>,
        name: &'static str,
    ) {
        let mut pass = compute_pass(enc, profiler, name);
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.group, &[]);
        let [x, y, z] = self.workgroups;
        pass.dispatch_workgroups(x, y, z);
    }
}
