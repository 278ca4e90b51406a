//! Headless renderer: solids and the GPU water mesh into an offscreen texture, saved as PNG.
//! The water is drawn straight from [`GpuSurface`]'s buffers with `draw_indexed_indirect`.

mod mesh;

pub use mesh::SolidMesh;

use crate::error::{CascataError, Result};
use crate::gpu::Gpu;
use crate::surface::{GpuSurface, VERTEX_STRIDE};
use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3};

const COLOR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// A perspective camera (right-handed, Y up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Eye position (m).
    pub eye: Vec3,
    /// Point looked at (m).
    pub target: Vec3,
    /// Vertical field of view (radians).
    pub fov_y: f32,
    /// Near plane (m).
    pub near: f32,
    /// Far plane (m).
    pub far: f32,
}

impl Camera {
    /// A camera looking at the centre of a box from above one corner.
    pub fn overlooking(min: Vec3, max: Vec3) -> Self {
        let c = (min + max) * 0.5;
        let r = (max - min).length();
        Self {
            eye: c + Vec3::new(0.9, 0.7, 1.2).normalize() * r * 1.3,
            target: c,
            fov_y: 45f32.to_radians(),
            near: 0.02 * r,
            far: 5.0 * r,
        }
    }

    /// World to clip space for an image of the given aspect ratio.
    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        Mat4::perspective_rh(self.fov_y, aspect, self.near, self.far)
            * Mat4::look_at_rh(self.eye, self.target, Vec3::Y)
    }
}

/// `Globals` of `shaders/render/prelude.wgsl` (uniform).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub(crate) struct Globals {
    pub(crate) view_proj: [[f32; 4]; 4],
    pub(crate) eye: [f32; 4],
    pub(crate) light_dir: [f32; 4],
    pub(crate) shallow: [f32; 4],
    pub(crate) deep: [f32; 4],
    pub(crate) near_far: [f32; 4],
}

/// The renderer's WGSL: its prelude, then each pipeline's.
pub(crate) const PRELUDE: &str = include_str!("../../shaders/render/prelude.wgsl");
pub(crate) const SOLID: &str = include_str!("../../shaders/render/solid.wgsl");
pub(crate) const WATER: &str = include_str!("../../shaders/render/water.wgsl");

/// Solids' vertex data and indices with their GPU buffers.
type UploadedSolids = (
    Vec<f32>,
    Vec<u32>,
    crate::gpu::GpuArray<f32>,
    crate::gpu::GpuArray<u32>,
);

/// Offscreen renderer of a fixed size.
pub struct Renderer {
    gpu: Gpu,
    width: u32,
    height: u32,
    color: wgpu::Texture,
    depth: wgpu::Texture,
    depth_copy: wgpu::Texture,
    globals: wgpu::Buffer,
    solid: wgpu::RenderPipeline,
    water: wgpu::RenderPipeline,
    solid_group: wgpu::BindGroup,
    water_group: wgpu::BindGroup,
    /// The last solids drawn (vertex data, indices) and their GPU buffers.
    solids: Option<UploadedSolids>,
    reader: crate::gpu::TextureReader,
}

impl Renderer {
    /// Creates the targets and pipelines for `width` x `height` images.
    pub fn new(gpu: &Gpu, width: u32, height: u32) -> Result<Self> {
        if width == 0 || height == 0 || width > 8192 || height > 8192 {
            return Err(CascataError::OutOfRange {
                field: "image size",
                value: width.max(height) as f32,
                min: 1.0,
                max: 8192.0,
            });
        }
        let scope = gpu.scope();
        let d = &gpu.device;
        let tex = |label, format, usage| {
            d.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        use wgpu::TextureUsages as U;
        let color = tex("render color", COLOR, U::RENDER_ATTACHMENT | U::COPY_SRC);
        let depth = tex("render depth", DEPTH, U::RENDER_ATTACHMENT | U::COPY_SRC);
        let depth_copy = tex("render depth copy", DEPTH, U::TEXTURE_BINDING | U::COPY_DST);
        let globals = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("render globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let uniform_entry = wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let solid_layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("solid"),
            entries: &[uniform_entry],
        });
        let water_layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("water"),
            entries: &[
                uniform_entry,
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
            ],
        });
        let depth_view = depth_copy.create_view(&Default::default());
        let solid_group = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("solid"),
            layout: &solid_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: globals.as_entire_binding(),
            }],
        });
        let water_group = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("water"),
            layout: &water_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: globals.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&depth_view),
                },
            ],
        });
        let pipeline = |label,
                        src: &str,
                        layout: &wgpu::BindGroupLayout,
                        vs,
                        fs,
                        buffers: &[wgpu::VertexBufferLayout],
                        blend| {
            let module = d.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(format!("{PRELUDE}\n{src}").into()),
            });
            let pl = d.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(label),
                bind_group_layouts: &[Some(layout)],
                immediate_size: 0,
            });
            d.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&pl),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers,
                },
                primitive: wgpu::PrimitiveState {
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::Less),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: COLOR,
                        blend,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let solid = pipeline(
            "render_solid",
            SOLID,
            &solid_layout,
            "solid_vs",
            "solid_fs",
            &[wgpu::VertexBufferLayout {
                array_stride: 40,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4],
            }],
            None,
        );
        let water = pipeline(
            "render_water",
            WATER,
            &water_layout,
            "water_vs",
            "water_fs",
            &[wgpu::VertexBufferLayout {
                array_stride: VERTEX_STRIDE,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32x4],
            }],
            Some(wgpu::BlendState::ALPHA_BLENDING),
        );
        scope.finish("creating the renderer")?;
        Ok(Self {
            gpu: gpu.clone(),
            width,
            height,
            color,
            depth,
            depth_copy,
            globals,
            solid,
            water,
            solid_group,
            water_group,
            solids: None,
            reader: Default::default(),
        })
    }

    /// Image size (width, height) in pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Renders the solids, then the water (if any), and reads the image back.
    pub fn render(
        &mut self,
        camera: &Camera,
        solids: &[SolidMesh],
        water: Option<&GpuSurface>,
    ) -> Result<image::RgbaImage> {
        let scope = self.gpu.scope();
        let g = Globals {
            view_proj: camera
                .view_proj(self.width as f32 / self.height as f32)
                .to_cols_array_2d(),
            eye: camera.eye.extend(1.0).into(),
            light_dir: Vec3::new(0.3, 1.0, 0.45).normalize().extend(0.0).into(),
            shallow: [0.35, 0.65, 0.8, 1.0],
            deep: [0.02, 0.12, 0.3, 1.0],
            near_far: [camera.near, camera.far, 6.0, 0.0],
        };
        self.gpu
            .write_buffer(&self.globals, 0, bytemuck::bytes_of(&g));
        let vertices: Vec<f32> = solids.iter().flat_map(|m| m.vertex_data()).collect();
        let mut indices: Vec<u32> = Vec::new();
        let mut base = 0u32;
        for m in solids {
            indices.extend(m.indices.iter().map(|&i| i + base));
            base += m.positions.len() as u32;
        }
        // Uploaded again only when the solids change.
        if self
            .solids
            .as_ref()
            .is_none_or(|c| c.0 != vertices || c.1 != indices)
        {
            let vb = crate::gpu::GpuArray::from_slice(
                &self.gpu,
                "solid vertices",
                &vertices,
                wgpu::BufferUsages::VERTEX,
            );
            let ib = crate::gpu::GpuArray::from_slice(
                &self.gpu,
                "solid indices",
                &indices,
                wgpu::BufferUsages::INDEX,
            );
            self.solids = Some((vertices, indices.clone(), vb, ib));
        }
        let (_, _, vb, ib) = self.solids.as_ref().unwrap();
        let color_view = self.color.create_view(&Default::default());
        let depth_view = self.depth.create_view(&Default::default());
        let mut enc = self.gpu.device.create_command_encoder(&Default::default());
        {
            let mut rp = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("solids"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &color_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: 0.78,
                            g: 0.82,
                            b: 0.86,
                            a: 1.0,
                        }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            if !indices.is_empty() {
                rp.set_pipeline(&self.solid);
                rp.set_bind_group(0, &self.solid_group, &[]);
                rp.set_vertex_buffer(0, vb.buffer.slice(..));
                rp.set_index_buffer(ib.buffer.slice(..), wgpu::IndexFormat::Uint32);
                rp.draw_indexed(0..indices.len() as u32, 0, 0..1);
            }
        }
        let size = wgpu::Extent3d {
            width: self.width,
            height: self.height,
            depth_or_array_layers: 1,
        };
        enc.copy_texture_to_texture(
            self.depth.as_image_copy(),
            self.depth_copy.as_image_copy(),
            size,
        );
        if let Some(w) = water {
            let mut rp = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("water"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &color_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Load,
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Load,
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            rp.set_pipeline(&self.water);
            rp.set_bind_group(0, &self.water_group, &[]);
            rp.set_vertex_buffer(0, w.vertices().slice(..));
            rp.set_index_buffer(w.indices().slice(..), wgpu::IndexFormat::Uint32);
            rp.draw_indexed_indirect(w.draw_args(), 0);
        }
        self.gpu.submit([enc.finish()]);
        let px: Vec<[u8; 4]> =
            self.reader
                .read(&self.gpu, &self.color, self.width, self.height, 4)?;
        scope.finish("render")?;
        let img =
            image::RgbaImage::from_raw(self.width, self.height, bytemuck::cast_slice(&px).to_vec())
                .ok_or(CascataError::Gpu {
                    context: "render read back",
                    message: "short image".into(),
                })?;
        Ok(img)
    }
}
