//! Clears the heightmap's layers by compute (`shaders/heightmap/clear.wgsl`) before their
//! render passes draw into them: a render pass's clear goes through the raster units, which
//! the H100 has few of (a 1024^2 Rgba32Float + R32Uint + depth pass costs 0.45 ms whether it
//! draws or not, `benches/layers.rs`, `BENCHMARKS.md` run 21), while a storage write runs on
//! every SM. The depth attachment is still cleared by its pass.

use super::record::ComputeJob;
use super::{Layer, NO_BOTTOM, NO_SURFACE};
use crate::gpu::{Gpu, GpuArray};

/// `ClearParams` of `shaders/heightmap/clear.wgsl` (uniform).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ClearParams {
    pub empty: f32,
    pub _p: [u32; 3],
}

/// `shaders/heightmap/clear.wgsl`.
pub(crate) const SOURCE: &str = include_str!("../../shaders/heightmap/clear.wgsl");

const TILE: u32 = 16;

/// The clear pipeline and one bind group per layer (its surface and owner textures).
pub(crate) struct LayerClear {
    pipeline: wgpu::ComputePipeline,
    groups: [wgpu::BindGroup; 3],
    _params: [GpuArray<ClearParams>; 3],
    size: [u32; 2],
}

impl LayerClear {
    /// For the layers' `surface` (Rgba32Float) and `owner` (R32Uint) 2-D array textures, made
    /// with `STORAGE_BINDING`.
    pub(crate) fn new(gpu: &Gpu, surface: &[wgpu::Texture; 3], owner: &[wgpu::Texture; 3]) -> Self {
        let d = &gpu.device;
        let storage = |binding, format| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::StorageTexture {
                access: wgpu::StorageTextureAccess::WriteOnly,
                format,
                view_dimension: wgpu::TextureViewDimension::D2Array,
            },
            count: None,
        };
        let layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("heightmap clear"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                storage(1, wgpu::TextureFormat::Rgba32Float),
                storage(2, wgpu::TextureFormat::R32Uint),
            ],
        });
        let params = [Layer::Ground, Layer::MovingTop, Layer::MovingBottom].map(|l| {
            let empty = if l == Layer::MovingBottom {
                NO_BOTTOM
            } else {
                NO_SURFACE
            };
            GpuArray::from_slice(
                gpu,
                "heightmap clear params",
                &[ClearParams { empty, _p: [0; 3] }],
                wgpu::BufferUsages::UNIFORM,
            )
        });
        let array = |t: &wgpu::Texture| {
            t.create_view(&wgpu::TextureViewDescriptor {
                dimension: Some(wgpu::TextureViewDimension::D2Array),
                ..Default::default()
            })
        };
        let groups = [0, 1, 2].map(|l| {
            let (s, o) = (array(&surface[l]), array(&owner[l]));
            d.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("heightmap clear"),
                layout: &layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: params[l].binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(&s),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: wgpu::BindingResource::TextureView(&o),
                    },
                ],
            })
        });
        let module = d.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("heightmap clear"),
            source: wgpu::ShaderSource::Wgsl(SOURCE.into()),
        });
        let pl = d.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("heightmap clear"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = d.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("heightmap clear"),
            layout: Some(&pl),
            module: &module,
            entry_point: Some("heightmap_clear"),
            compilation_options: Default::default(),
            cache: None,
        });
        let size = surface[0].size();
        Self {
            pipeline,
            groups,
            _params: params,
            size: [size.width, size.height],
        }
    }

    /// Clears slots `0..slots` of `layer` (none: nothing recorded), timed as
    /// `heightmap_clear` by `profiler` when one is given.
    /// The dispatch that clears `slots` slots of `layer` (none for 0).
    pub(super) fn job(&self, layer: Layer, slots: u32) -> Option<ComputeJob> {
        (slots > 0).then(|| ComputeJob {
            pipeline: self.pipeline.clone(),
            group: self.groups[layer as usize].clone(),
            workgroups: [
                self.size[0].div_ceil(TILE),
                self.size[1].div_ceil(TILE),
                slots,
            ],
        })
    }
}
