//! The GPU rasterizer of the layers (`shaders/heightmap/raster.wgsl`): the ground, and the
//! moving tops and bottoms in [`MOVING_SLOTS`] slots (array layers), and the group through
//! which compute passes read them (`shaders/heightmap/sample.wgsl`, group 1).

use super::clear::LayerClear;
use super::occupancy::{self, OccupancyPass};
use super::passes::{PassOf, depth_band, plan_draws};
use super::record::{FramePasses, LayerPass};
use super::shapes::{ShapeMesh, tessellate};
use super::{HeightmapSpec, Layer, MOVING_SLOTS, Solid, Texel, moving_slots};
use crate::error::Result;
use crate::gpu::{Gpu, GpuArray, GroupLayout, Slot, TextureReader, Upload};
use bytemuck::{Pod, Zeroable};
use foldhash::HashMap;
use glam::Vec3;

/// `shaders/heightmap/raster.wgsl`.
pub(crate) const SOURCE: &str = include_str!("../../shaders/heightmap/raster.wgsl");

/// `HeightmapGrid` of `shaders/heightmap/sample.wgsl`: the texel lookup.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct HeightmapGrid {
    pub min_xz: [f32; 2],
    pub texel: [f32; 2],
    pub res: [u32; 2],
    /// Moving slots in use this frame (1..=[`MOVING_SLOTS`]).
    pub slots: u32,
    pub _h1: u32,
}

/// `RasterParams` of `shaders/heightmap/raster.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct RasterParams {
    pub min_xz: [f32; 2],
    pub inv_size: [f32; 2],
    pub y_lo: f32,
    pub y_hi: f32,
    /// The [`Layer`] drawn.
    pub mode: u32,
    pub _p: u32,
}

/// Per-solid instance data of the rasterizer: model matrix, owner, and its mesh's range in
/// the mesh buffer (first vertex, vertex count), which the vertex shader reads itself.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct Instance {
    pub model: [[f32; 4]; 4],
    pub owner: u32,
    pub first: u32,
    pub count: u32,
    pub _p: u32,
}

/// A fixed solid as the ground layer sees it: shape key, owner, model matrix.
type GroundSolid = (u64, u32, [[f32; 4]; 4]);

/// Per shape key: its range in the vertex buffer.
struct Cached {
    first: u32,
    count: u32,
}

/// GPU rasterizer of the layers.
pub struct HeightmapRaster {
    gpu: Gpu,
    spec: HeightmapSpec,
    pipeline: wgpu::RenderPipeline,
    groups: [wgpu::BindGroup; 3],
    /// Per layer: surface (normal, height) and owner; the moving ones have
    /// [`MOVING_SLOTS`] array layers.
    surface: [wgpu::Texture; 3],
    owner: [wgpu::Texture; 3],
    /// Render views of each layer's slots (surface, owner) and of the depth buffer, made once.
    views: [Vec<(wgpu::TextureView, wgpu::TextureView)>; 3],
    depth_view: wgpu::TextureView,
    /// The grid uniform (its `slots` is written each frame) and the slots in use.
    grid: wgpu::Buffer,
    used: u32,
    cache: HashMap<u64, Cached>,
    /// The meshes' vertices (`raster.wgsl`'s `meshes`) and their group, made with the cache.
    mesh_layout: GroupLayout,
    meshes: Option<wgpu::BindGroup>,
    instances: Option<wgpu::Buffer>,
    skipped: Vec<(u64, &'static str)>,
    /// The fixed solids (key, owner, model matrix) the ground layer was last drawn from: while
    /// they stay the same the ground pass is skipped (fixed colliders rarely move).
    ground_drawn: Option<Vec<GroundSolid>>,
    ground_draws: u64,
    clear: LayerClear,
    /// What each texel holds (`occupancy.rs`), built after the layer passes.
    occupied: wgpu::Texture,
    occupancy: OccupancyPass,
    sample_layout: GroupLayout,
    sample_group: wgpu::BindGroup,
    reader: TextureReader,
}

const SURFACE: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
const OWNER: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;

impl HeightmapRaster {
    /// Creates the textures and the pipeline.
    pub fn new(gpu: &Gpu, spec: HeightmapSpec) -> Result<Self> {
        spec.validate()?;
        let scope = gpu.scope();
        let d = &gpu.device;
        let [nx, nz] = spec.resolution;
        let tex = |label, format, layers, usage| {
            d.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width: nx,
                    height: nz,
                    depth_or_array_layers: layers,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::TEXTURE_BINDING
                    | wgpu::TextureUsages::COPY_SRC
                    | usage,
                view_formats: &[],
            })
        };
        let slots = [1, MOVING_SLOTS, MOVING_SLOTS];
        // Surface and owner are cleared by compute (`clear.rs`), hence storage.
        let storage = wgpu::TextureUsages::STORAGE_BINDING;
        let surface = slots.map(|n| tex("heightmap surface", SURFACE, n, storage));
        let owner = slots.map(|n| tex("heightmap owner", OWNER, n, storage));
        let depth = tex(
            "heightmap depth",
            wgpu::TextureFormat::Depth32Float,
            1,
            wgpu::TextureUsages::empty(),
        );
        let clear = LayerClear::new(gpu, &surface, &owner);
        let layout = GroupLayout::for_stages(
            gpu,
            "heightmap",
            &[Slot::uniform::<RasterParams>()],
            wgpu::ShaderStages::VERTEX_FRAGMENT,
        );
        // Every mesh's vertices, 6 floats each (position, normal).
        let mesh_layout = GroupLayout::for_stages(
            gpu,
            "heightmap meshes",
            &[Slot::read::<[f32; 6]>()],
            wgpu::ShaderStages::VERTEX,
        );
        let e = spec.domain.extent();
        let (y_lo, y_hi) = spec.y_range();
        let groups = [Layer::Ground, Layer::MovingTop, Layer::MovingBottom].map(|layer| {
            let p = RasterParams {
                min_xz: [spec.domain.min.x, spec.domain.min.z],
                inv_size: [1.0 / e.x, 1.0 / e.z],
                y_lo,
                y_hi,
                mode: layer as u32,
                _p: 0,
            };
            let b = GpuArray::from_slice(gpu, "raster params", &[p], wgpu::BufferUsages::UNIFORM);
            layout.bind_buffers(gpu, &[b.raw()])
        });
        let module = d.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("heightmap"),
            source: wgpu::ShaderSource::Wgsl(SOURCE.into()),
        });
        let pl = d.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("heightmap"),
            bind_group_layouts: &[Some(layout.raw()), Some(mesh_layout.raw())],
            immediate_size: 0,
        });
        let pipeline = d.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("heightmap"),
            layout: Some(&pl),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("raster_vs"),
                compilation_options: Default::default(),
                buffers: &[wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<Instance>() as u64,
                    step_mode: wgpu::VertexStepMode::Instance,
                    attributes: &wgpu::vertex_attr_array![2 => Float32x4, 3 => Float32x4, 4 => Float32x4, 5 => Float32x4, 6 => Uint32, 7 => Uint32x2],
                }],
            },
            primitive: wgpu::PrimitiveState {
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: wgpu::TextureFormat::Depth32Float,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("raster_fs"),
                compilation_options: Default::default(),
                targets: &[
                    Some(wgpu::ColorTargetState {
                        format: SURFACE,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    }),
                    Some(wgpu::ColorTargetState {
                        format: OWNER,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    }),
                ],
            }),
            multiview_mask: None,
            cache: None,
        });
        scope.finish("creating the heightmap rasterizer")?;
        let view = |t: &wgpu::Texture| t.create_view(&Default::default());
        let slice = |t: &wgpu::Texture, k: u32| {
            t.create_view(&wgpu::TextureViewDescriptor {
                dimension: Some(wgpu::TextureViewDimension::D2),
                base_array_layer: k,
                array_layer_count: Some(1),
                ..Default::default()
            })
        };
        let views = [0, 1, 2].map(|l| {
            (0..slots[l])
                .map(|k| (slice(&surface[l], k), slice(&owner[l], k)))
                .collect::<Vec<_>>()
        });
        let array = |t: &wgpu::Texture| {
            t.create_view(&wgpu::TextureViewDescriptor {
                dimension: Some(wgpu::TextureViewDimension::D2Array),
                ..Default::default()
            })
        };
        let t = spec.texel();
        let grid = GpuArray::from_slice(
            gpu,
            "heightmap grid",
            &[HeightmapGrid {
                min_xz: [spec.domain.min.x, spec.domain.min.z],
                texel: t.into(),
                res: spec.resolution,
                slots: 1,
                _h1: 0,
            }],
            wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        );
        let occupied = tex(
            "heightmap occupancy",
            occupancy::FORMAT,
            1,
            wgpu::TextureUsages::STORAGE_BINDING,
        );
        let occupancy = OccupancyPass::new(
            gpu,
            grid.binding(),
            &view(&surface[0]),
            &array(&owner[1]),
            &view(&occupied),
            spec.resolution,
        );
        let (ft, ut) = (Slot::FloatTexture, Slot::UintTexture);
        let (fa, ua) = (Slot::FloatTextureArray, Slot::UintTextureArray);
        let sample_layout = GroupLayout::new(
            gpu,
            "heightmap sample",
            &[Slot::uniform::<HeightmapGrid>(), ft, fa, fa, ut, ua, ut],
        );
        let tv = wgpu::BindingResource::TextureView;
        let sampled = [
            view(&surface[0]),
            array(&surface[1]),
            array(&surface[2]),
            view(&owner[0]),
            array(&owner[1]),
            view(&occupied),
        ];
        let mut entries = vec![grid.binding()];
        entries.extend(sampled.iter().map(tv));
        let sample_group = sample_layout.bind(gpu, entries);
        Ok(Self {
            gpu: gpu.clone(),
            spec,
            pipeline,
            groups,
            views,
            depth_view: view(&depth),
            grid: grid.buffer,
            used: 1,
            surface,
            owner,
            cache: HashMap::default(),
            mesh_layout,
            meshes: None,
            instances: None,
            skipped: Vec::new(),
            ground_drawn: None,
            ground_draws: 0,
            clear,
            occupied,
            occupancy,
            sample_layout,
            sample_group,
            reader: TextureReader::default(),
        })
    }

    /// The layout of the group compute passes read the layers through (group 1,
    /// `shaders/heightmap/sample.wgsl`).
    pub fn layout(&self) -> &GroupLayout {
        &self.sample_layout
    }

    /// The group compute passes read the layers through.
    pub fn group(&self) -> &wgpu::BindGroup {
        &self.sample_group
    }

    /// Geometry.
    pub fn spec(&self) -> &HeightmapSpec {
        &self.spec
    }

    /// Shape keys skipped (shape types with no volume) at the last tessellation, with the
    /// reason.
    pub fn skipped(&self) -> &[(u64, &'static str)] {
        &self.skipped
    }

    /// Tessellates the shapes again when the set of keys drawn changed (meshes are kept while
    /// their keys are drawn).
    fn refresh_cache(&mut self, solids: &[Solid]) {
        let mut keys: Vec<u64> = solids.iter().map(|s| s.key).collect();
        keys.sort_unstable();
        keys.dedup();
        let stale =
            self.cache.len() != keys.len() || keys.iter().any(|k| !self.cache.contains_key(k));
        if !stale && self.meshes.is_some() {
            return;
        }
        self.cache.clear();
        self.skipped.clear();
        let mut data: Vec<f32> = Vec::new();
        // The meshes are one storage binding: what does not fit the device's is skipped.
        let room = self.gpu.device.limits().max_storage_buffer_binding_size / 4;
        for v in solids {
            if self.cache.contains_key(&v.key) {
                continue;
            }
            let mut m = ShapeMesh::default();
            if let Err(why) = tessellate(v.shape, &rapier3d::math::Pose::IDENTITY, &mut m) {
                log::warn!(
                    "cascata: shape {:#x} skipped by the heightmap: {why}",
                    v.key
                );
                self.skipped.push((v.key, why));
            }
            if (data.len() + 6 * m.positions.len()) as u64 > room {
                let why = "its mesh passes the device's max_storage_buffer_binding_size";
                log::warn!(
                    "cascata: shape {:#x} skipped by the heightmap: {why}",
                    v.key
                );
                self.skipped.push((v.key, why));
                m = ShapeMesh::default();
            }
            let first = (data.len() / 6) as u32;
            for (p, n) in m.positions.iter().zip(&m.normals) {
                data.extend([p.x, p.y, p.z, n.x, n.y, n.z]);
            }
            self.cache.insert(
                v.key,
                Cached {
                    first,
                    count: m.positions.len() as u32,
                },
            );
        }
        if data.is_empty() {
            data.extend([0.0; 6]);
        }
        let vertices = GpuArray::from_slice(
            &self.gpu,
            "heightmap meshes",
            &data,
            wgpu::BufferUsages::empty(),
        );
        self.meshes = Some(self.mesh_layout.bind_buffers(&self.gpu, &[vertices.raw()]));
    }

    /// Moving slots in use at the last [`HeightmapRaster::encode`].
    pub fn slots(&self) -> u32 {
        self.used
    }

    /// Records the layer passes for this frame's solids: the ground, then each moving slot in
    /// use ([`moving_slots`]), top and bottom. The ground pass is left out while the fixed
    /// solids (keys, owners, poses, in order) are those it was last recorded with: the
    /// recorded commands must be submitted (a frame dropped unsubmitted leaves the ground
    /// layer behind its record; [`HeightmapRaster::redraw_ground`] forgets it).
    pub fn encode(&mut self, enc: &mut wgpu::CommandEncoder, solids: &[Solid]) {
        let gpu = self.gpu.clone();
        self.plan(solids, &mut &gpu).record(enc, None);
    }

    /// How many times the ground layer's pass was recorded (diagnostics and tests).
    pub fn ground_draws(&self) -> u64 {
        self.ground_draws
    }

    /// Makes the next [`HeightmapRaster::encode`] draw the ground layer whatever it holds.
    pub fn redraw_ground(&mut self) {
        self.ground_drawn = None;
    }

    /// The frame's passes over `solids` as owned data, to record here or on the submit thread
    /// ([`FramePasses::record`]): the CPU work of [`HeightmapRaster::encode`] (the meshes
    /// cached, the moving slots, the draw calls planned) is done now, the instances and the
    /// slots written through `up` (with the frame: [`crate::gpu::Recorder::upload`]).
    pub fn plan(&mut self, solids: &[Solid], up: &mut impl Upload) -> FramePasses {
        self.refresh_cache(solids);
        let (slot_of, used) = moving_slots(&self.spec, solids);
        self.used = used;
        let slots_offset = std::mem::offset_of!(HeightmapGrid, slots) as u64;
        up.upload(&self.grid, slots_offset, bytemuck::bytes_of(&used));
        // The instances in the order of the draw calls: by pass, then by mesh size.
        let classes: Vec<(PassOf, u32)> = (solids.iter().zip(&slot_of))
            .map(|(v, &slot)| {
                let pass = [PassOf::Ground, PassOf::Slot(slot)][v.moving as usize];
                (pass, self.cache[&v.key].count)
            })
            .collect();
        let (order, draws) = plan_draws(&classes);
        let model = |v: &Solid| v.pose.to_mat4().to_cols_array_2d();
        let inst: Vec<Instance> = order
            .iter()
            .map(|&k| {
                let (v, c) = (&solids[k], &self.cache[&solids[k].key]);
                Instance {
                    model: model(v),
                    owner: v.owner,
                    first: c.first,
                    count: c.count,
                    _p: 0,
                }
            })
            .collect();
        let bytes = (inst.len().max(1) * std::mem::size_of::<Instance>()) as u64;
        if self.instances.as_ref().is_none_or(|b| b.size() < bytes) {
            self.instances = Some(self.gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("heightmap instances"),
                size: bytes.next_power_of_two(),
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
        }
        let ib = self.instances.as_ref().unwrap();
        if !inst.is_empty() {
            up.upload(ib, 0, bytemuck::cast_slice(&inst));
        }
        let meshes = self.meshes.as_ref().unwrap();
        // The ground layer only where its fixed solids changed since it was last drawn.
        let ground: Vec<GroundSolid> = solids
            .iter()
            .filter(|v| !v.moving)
            .map(|v| (v.key, v.owner, model(v)))
            .collect();
        let ground_passes = if self.ground_drawn.as_ref() == Some(&ground) {
            0
        } else {
            self.ground_drawn = Some(ground);
            self.ground_draws += 1;
            1
        };
        // The layers' slots cleared by compute; their passes then load them.
        let clears = [
            (Layer::Ground, ground_passes),
            (Layer::MovingTop, used),
            (Layer::MovingBottom, used),
        ]
        .into_iter()
        .filter_map(|(layer, n)| self.clear.job(layer, n))
        .collect();
        let layers: Vec<(usize, u32)> = (0..3)
            .flat_map(|l| (0..if l == 0 { ground_passes } else { used }).map(move |k| (l, k)))
            .collect();
        let count = layers.len();
        let passes = (layers.iter().enumerate())
            .map(|(k, &(layer, slot))| {
                let (surface, owner) = self.views[layer][slot as usize].clone();
                LayerPass {
                    surface,
                    owner,
                    layer,
                    of: [PassOf::Ground, PassOf::Slot(slot)][(layer != 0) as usize],
                    band: depth_band(k, count),
                }
            })
            .collect();
        FramePasses {
            clears,
            pipeline: self.pipeline.clone(),
            groups: self.groups.clone(),
            meshes: meshes.clone(),
            instances: ib.clone(),
            depth: self.depth_view.clone(),
            resolution: self.spec.resolution,
            passes,
            draws,
            occupancy: self.occupancy.job(),
        }
    }

    /// Reads one layer back (blocking; tests and debugging): for the moving layers, the
    /// slots in use one after another (slot-major, as [`super::cpu_heightmap`] gives them).
    pub fn read_layer(&self, layer: Layer) -> Result<Vec<Texel>> {
        let [nx, nz] = self.spec.resolution;
        let l = layer as usize;
        let slots = if layer == Layer::Ground { 1 } else { self.used };
        let mut out = Vec::with_capacity((slots * nx * nz) as usize);
        for k in 0..slots {
            let r = &self.reader;
            let surf: Vec<[f32; 4]> = r.read_layer(&self.gpu, &self.surface[l], k, nx, nz, 16)?;
            let own: Vec<u32> = r.read_layer(&self.gpu, &self.owner[l], k, nx, nz, 4)?;
            out.extend(surf.iter().zip(own).map(|(s, o)| Texel {
                normal: Vec3::new(s[0], s[1], s[2]),
                height: s[3],
                owner: o,
            }));
        }
        Ok(out)
    }

    /// Reads the occupancy back (blocking; tests and debugging): row-major, as
    /// [`super::occupancy()`] gives it.
    pub fn read_occupancy(&self) -> Result<Vec<u32>> {
        let [nx, nz] = self.spec.resolution;
        self.reader
            .read_layer(&self.gpu, &self.occupied, 0, nx, nz, 4)
    }
}
