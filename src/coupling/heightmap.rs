//! The collision heightmap: three layers rasterized on the GPU every frame from the rapier
//! colliders, and its CPU twin from parry ray casts.
//!
//! - **ground**: top surface of colliders on fixed bodies (or with no body), one-sided;
//! - **moving top / moving bottom**: highest and lowest surface of dynamic and kinematic
//!   bodies, so water can sit under a floating body and push it up.
//!
//! A point is inside the solid when it is below the ground, or between a moving body's bottom
//! and top at its texel. This cannot represent stacked moving bodies or hollow ones in one
//! column (only the outermost interval is kept), nor overhangs of fixed geometry (the space
//! under a fixed overhang counts as solid).

use super::shapes::{ShapeMesh, tessellate};
use crate::error::{CascataError, Result};
use crate::gpu::Gpu;
use crate::params::Domain;
use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3};
use rapier3d::prelude::{
    ColliderHandle, ColliderSet, InteractionGroups, RigidBodyHandle, RigidBodySet,
};
use std::collections::HashMap;

/// Which layer a collider is drawn into.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layer {
    /// Fixed geometry, top surface.
    Ground = 0,
    /// Dynamic / kinematic bodies, top surface.
    MovingTop = 1,
    /// Dynamic / kinematic bodies, bottom surface.
    MovingBottom = 2,
}

/// One heightmap texel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Texel {
    /// Surface normal (m): up for ground and tops, down for bottoms.
    pub normal: Vec3,
    /// Surface height (m); [`NO_SURFACE`] (ground, top) or [`NO_BOTTOM`] (bottom) if none.
    pub height: f32,
    /// Body id + 1 (see [`BodyTable`]); 0 if none.
    pub owner: u32,
}

/// Height of an empty ground or top texel.
pub const NO_SURFACE: f32 = -1.0e30;
/// Height of an empty bottom texel.
pub const NO_BOTTOM: f32 = 1.0e30;

/// Heightmap geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeightmapSpec {
    /// Footprint: the domain's XZ extent; its y range (padded by `y_margin`) bounds the depth.
    pub domain: Domain,
    /// Texels along x and z.
    pub resolution: [u32; 2],
    /// Margin of the depth range above and below the domain (m).
    pub y_margin: f32,
}

impl HeightmapSpec {
    /// Texel size along x and z (m).
    pub fn texel(&self) -> glam::Vec2 {
        let e = self.domain.extent();
        glam::Vec2::new(
            e.x / self.resolution[0] as f32,
            e.z / self.resolution[1] as f32,
        )
    }
    /// World x, z of texel (i, k)'s centre.
    pub fn texel_centre(&self, i: u32, k: u32) -> glam::Vec2 {
        let t = self.texel();
        glam::Vec2::new(
            self.domain.min.x + (i as f32 + 0.5) * t.x,
            self.domain.min.z + (k as f32 + 0.5) * t.y,
        )
    }
    fn y_range(&self) -> (f32, f32) {
        (
            self.domain.min.y - self.y_margin,
            self.domain.max.y + self.y_margin,
        )
    }
    /// Checks the resolution (1..=8192 per axis).
    pub fn validate(&self) -> Result<()> {
        for r in self.resolution {
            if r == 0 || r > 8192 {
                return Err(CascataError::OutOfRange {
                    field: "heightmap resolution",
                    value: r as f32,
                    min: 1.0,
                    max: 8192.0,
                });
            }
        }
        Ok(())
    }
}

/// Compact ids of the bodies the water sees this frame; texel owners are id + 1.
#[derive(Debug, Clone, Default)]
pub struct BodyTable {
    /// Body of each id.
    pub handles: Vec<RigidBodyHandle>,
    index: HashMap<RigidBodyHandle, u32>,
}

impl BodyTable {
    /// Id of `h`, adding it if new.
    pub fn id(&mut self, h: RigidBodyHandle) -> u32 {
        if let Some(&i) = self.index.get(&h) {
            return i;
        }
        let i = self.handles.len() as u32;
        self.handles.push(h);
        self.index.insert(h, i);
        i
    }
    /// Id of `h` if present.
    pub fn get(&self, h: RigidBodyHandle) -> Option<u32> {
        self.index.get(&h).copied()
    }
}

/// A collider the water sees: its layer(s), owner, world pose.
#[derive(Debug, Clone, Copy)]
pub struct Visible {
    pub handle: ColliderHandle,
    pub moving: bool,
    pub owner: u32,
    pub pose: Mat4,
}

/// The colliders the water sees (not sensors, enabled, collision groups passing `groups`),
/// with body ids assigned in `table` (fixed bodies get ids too, for owners).
pub fn visible_colliders(
    bodies: &RigidBodySet,
    colliders: &ColliderSet,
    groups: InteractionGroups,
    table: &mut BodyTable,
) -> Vec<Visible> {
    let mut out = Vec::new();
    for (h, c) in colliders.iter() {
        if c.is_sensor() || !c.is_enabled() || !c.collision_groups().test(groups) {
            continue;
        }
        // The pose from the parent body's, which is current even when the body was moved since
        // rapier's last step (the collider's own pose is updated only by the next step).
        let (moving, owner, pose) = match (c.parent(), c.parent().and_then(|b| bodies.get(b))) {
            (Some(b), Some(rb)) => {
                let local = c.position_wrt_parent().copied().unwrap_or_default();
                (!rb.is_fixed(), table.id(b) + 1, *rb.position() * local)
            }
            (Some(b), None) => (false, table.id(b) + 1, *c.position()),
            (None, _) => (false, 0, *c.position()),
        };
        out.push(Visible {
            handle: h,
            moving,
            owner,
            pose: pose.to_mat4(),
        });
    }
    out
}

/// CPU twin of the rasterizer: per texel centre, parry ray casts straight down (ground,
/// moving tops) and up (moving bottoms).
pub fn cpu_heightmap(
    spec: &HeightmapSpec,
    colliders: &ColliderSet,
    visible: &[Visible],
    layer: Layer,
) -> Vec<Texel> {
    use rapier3d::parry::query::Ray;
    let (lo, hi) = spec.y_range();
    let [nx, nz] = spec.resolution;
    let mut out = Vec::with_capacity((nx * nz) as usize);
    for k in 0..nz {
        for i in 0..nx {
            let c = spec.texel_centre(i, k);
            let (origin, dir) = match layer {
                Layer::MovingBottom => (Vec3::new(c.x, lo, c.y), Vec3::Y),
                _ => (Vec3::new(c.x, hi, c.y), Vec3::NEG_Y),
            };
            let ray = Ray::new(origin, dir);
            let mut best = Texel {
                normal: Vec3::ZERO,
                height: if layer == Layer::MovingBottom {
                    NO_BOTTOM
                } else {
                    NO_SURFACE
                },
                owner: 0,
            };
            let mut best_t = f32::MAX;
            for v in visible
                .iter()
                .filter(|v| v.moving == (layer != Layer::Ground))
            {
                let col = &colliders[v.handle];
                if let Some(hit) =
                    col.shape()
                        .cast_ray_and_get_normal(col.position(), &ray, hi - lo, true)
                    && hit.time_of_impact < best_t
                {
                    let (toi, mut n) = refine_hit(col, &ray, hit.time_of_impact, hit.normal);
                    best_t = toi;
                    if (layer == Layer::MovingBottom) != (n.y < 0.0) {
                        n = -n;
                    }
                    best = Texel {
                        normal: n,
                        height: ray.point_at(toi).y,
                        owner: v.owner,
                    };
                }
            }
            out.push(best);
        }
    }
    out
}

type Inside = Box<dyn Fn(Vec3) -> bool>;
type NormalAt = Box<dyn Fn(Vec3) -> Vec3>;

/// parry's ray casts on capsules and round shapes stop within a few millimetres of the
/// surface (iterative GJK tolerance). For those, bisect the entry point on exact containment
/// (within the radius of the inner shape, whose point projection is exact) and take the
/// normal from the inner shape's projection. Returns (time of impact, world normal).
fn refine_hit(
    col: &rapier3d::prelude::Collider,
    ray: &rapier3d::parry::query::Ray,
    t: f32,
    normal: Vec3,
) -> (f32, Vec3) {
    use rapier3d::parry::query::PointQuery;
    use rapier3d::parry::shape::TypedShape;
    let pose = col.position();
    let rounded: Option<(&dyn PointQuery, f32)> = match col.shape().as_typed_shape() {
        TypedShape::Capsule(c) => Some((&c.segment, c.radius)),
        TypedShape::RoundCuboid(r) => Some((&r.inner_shape, r.border_radius)),
        TypedShape::RoundCylinder(r) => Some((&r.inner_shape, r.border_radius)),
        TypedShape::RoundCone(r) => Some((&r.inner_shape, r.border_radius)),
        TypedShape::RoundTriangle(r) => Some((&r.inner_shape, r.border_radius)),
        TypedShape::RoundConvexPolyhedron(r) => Some((&r.inner_shape, r.border_radius)),
        _ => None,
    };
    let local = |s: f32| pose.inverse_transform_point(ray.point_at(s));
    // Cylinders and cones: exact containment and normals (parry's ray casts on them are
    // iterative too).
    let analytic: Option<(Inside, NormalAt)> = match col.shape().as_typed_shape() {
        TypedShape::Cylinder(c) => {
            let (hh, r) = (c.half_height, c.radius);
            Some((
                Box::new(move |p: Vec3| p.y.abs() <= hh && (p.x * p.x + p.z * p.z).sqrt() <= r),
                Box::new(move |p: Vec3| {
                    let radial = (p.x * p.x + p.z * p.z).sqrt();
                    if hh - p.y.abs() < r - radial {
                        Vec3::new(0.0, p.y.signum(), 0.0)
                    } else {
                        Vec3::new(p.x, 0.0, p.z).normalize_or_zero()
                    }
                }),
            ))
        }
        TypedShape::Cone(c) => {
            let (hh, r) = (c.half_height, c.radius);
            Some((
                Box::new(move |p: Vec3| {
                    p.y.abs() <= hh && (p.x * p.x + p.z * p.z).sqrt() <= r * (hh - p.y) / (2.0 * hh)
                }),
                Box::new(move |p: Vec3| {
                    let radial = (p.x * p.x + p.z * p.z).sqrt();
                    let side = Vec3::new(
                        p.x / radial.max(1e-12) * 2.0 * hh,
                        r,
                        p.z / radial.max(1e-12) * 2.0 * hh,
                    )
                    .normalize();
                    // Distance to the base plane vs to the lateral surface.
                    let to_base = p.y + hh;
                    let to_side = (r * (hh - p.y) / (2.0 * hh) - radial) * side.x.hypot(side.z);
                    if to_base < to_side { Vec3::NEG_Y } else { side }
                }),
            ))
        }
        _ => None,
    };
    if let Some((inside, normal_at)) = analytic {
        let (mut a, mut b) = ((t - 0.02).max(0.0), t + 0.02);
        if inside(local(a)) || !inside(local(b)) {
            return (t, normal);
        }
        for _ in 0..40 {
            let m = 0.5 * (a + b);
            if inside(local(m)) {
                b = m;
            } else {
                a = m;
            }
        }
        return (b, pose.transform_vector(normal_at(local(b))));
    }
    let Some((inner, radius)) = rounded else {
        return (t, normal);
    };
    let inside = |s: f32| inner.distance_to_local_point(local(s), true) <= radius;
    let (mut a, mut b) = ((t - 0.02).max(0.0), t + 0.02);
    if inside(a) || !inside(b) {
        return (t, normal);
    }
    for _ in 0..40 {
        let m = 0.5 * (a + b);
        if inside(m) {
            b = m;
        } else {
            a = m;
        }
    }
    let p = local(b);
    let n = (p - inner.project_local_point(p, true).point).normalize_or_zero();
    (b, pose.transform_vector(n))
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct RasterParams {
    min_xz: [f32; 2],
    inv_size: [f32; 2],
    y_lo: f32,
    y_hi: f32,
    mode: u32,
    _p: u32,
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Instance {
    model: [[f32; 4]; 4],
    owner: u32,
    _p: [u32; 3],
}

/// Per collider: the shape it was tessellated from, and its range in the vertex buffer.
struct Cached {
    shape: usize,
    first: u32,
    count: u32,
}

/// GPU rasterizer of the three layers.
pub struct HeightmapRaster {
    gpu: Gpu,
    spec: HeightmapSpec,
    pipeline: wgpu::RenderPipeline,
    groups: [wgpu::BindGroup; 3],
    /// Per layer: surface (normal, height) and owner.
    pub surface: [wgpu::Texture; 3],
    pub owner: [wgpu::Texture; 3],
    /// Views of the layers (surface, owner) and of the depth buffer, made once.
    views: Vec<(wgpu::TextureView, wgpu::TextureView)>,
    depth_view: wgpu::TextureView,
    cache: HashMap<ColliderHandle, Cached>,
    vertices: Option<wgpu::Buffer>,
    instances: Option<wgpu::Buffer>,
    skipped: Vec<(ColliderHandle, &'static str)>,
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
        let tex = |label, format| {
            d.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width: nx,
                    height: nz,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::TEXTURE_BINDING
                    | wgpu::TextureUsages::COPY_SRC,
                view_formats: &[],
            })
        };
        let surface = [0, 1, 2].map(|_| tex("heightmap surface", SURFACE));
        let owner = [0, 1, 2].map(|_| tex("heightmap owner", OWNER));
        let depth = tex("heightmap depth", wgpu::TextureFormat::Depth32Float);
        let layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("heightmap"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let e = spec.domain.extent();
        let (y_lo, y_hi) = spec.y_range();
        let groups = [0u32, 1, 2].map(|mode| {
            let p = RasterParams {
                min_xz: [spec.domain.min.x, spec.domain.min.z],
                inv_size: [1.0 / e.x, 1.0 / e.z],
                y_lo,
                y_hi,
                mode,
                _p: 0,
            };
            let b = crate::gpu::GpuArray::from_slice(
                gpu,
                "raster params",
                &[p],
                wgpu::BufferUsages::UNIFORM,
            );
            d.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("heightmap"),
                layout: &layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: b.buffer.as_entire_binding(),
                }],
            })
        });
        let module = d.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("heightmap"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/heightmap.wgsl").into()),
        });
        let pl = d.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("heightmap"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = d.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("heightmap"),
            layout: Some(&pl),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("raster_vs"),
                compilation_options: Default::default(),
                buffers: &[
                    wgpu::VertexBufferLayout {
                        array_stride: 24,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3],
                    },
                    wgpu::VertexBufferLayout {
                        array_stride: std::mem::size_of::<Instance>() as u64,
                        step_mode: wgpu::VertexStepMode::Instance,
                        attributes: &wgpu::vertex_attr_array![2 => Float32x4, 3 => Float32x4, 4 => Float32x4, 5 => Float32x4, 6 => Uint32],
                    },
                ],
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
        let views = (0..3)
            .map(|l| (view(&surface[l]), view(&owner[l])))
            .collect();
        Ok(Self {
            gpu: gpu.clone(),
            spec,
            pipeline,
            groups,
            views,
            depth_view: view(&depth),
            surface,
            owner,
            cache: HashMap::new(),
            vertices: None,
            instances: None,
            skipped: Vec::new(),
        })
    }

    /// Geometry.
    pub fn spec(&self) -> &HeightmapSpec {
        &self.spec
    }

    /// Colliders skipped (shape types with no volume) at the last update, with the reason.
    pub fn skipped(&self) -> &[(ColliderHandle, &'static str)] {
        &self.skipped
    }

    /// Tessellates new or changed shapes (cached while unchanged, dropped with the collider).
    fn refresh_cache(&mut self, colliders: &ColliderSet, visible: &[Visible]) {
        let stale = self.cache.len() != visible.len()
            || visible.iter().any(|v| {
                let key = shape_key(colliders, v.handle);
                self.cache.get(&v.handle).is_none_or(|c| c.shape != key)
            });
        if !stale && self.vertices.is_some() {
            return;
        }
        self.cache.clear();
        self.skipped.clear();
        let mut data: Vec<f32> = Vec::new();
        for v in visible {
            let col = &colliders[v.handle];
            let mut m = ShapeMesh::default();
            if let Err(why) = tessellate(col.shape(), &rapier3d::math::Pose::IDENTITY, &mut m) {
                log::warn!(
                    "cascata: collider {:?} skipped by the heightmap: {why}",
                    v.handle
                );
                self.skipped.push((v.handle, why));
            }
            let first = (data.len() / 6) as u32;
            for (p, n) in m.positions.iter().zip(&m.normals) {
                data.extend([p.x, p.y, p.z, n.x, n.y, n.z]);
            }
            self.cache.insert(
                v.handle,
                Cached {
                    shape: shape_key(colliders, v.handle),
                    first,
                    count: m.positions.len() as u32,
                },
            );
        }
        if data.is_empty() {
            data.extend([0.0; 6]);
        }
        self.vertices = Some(
            crate::gpu::GpuArray::from_slice(
                &self.gpu,
                "heightmap meshes",
                &data,
                wgpu::BufferUsages::VERTEX,
            )
            .buffer,
        );
    }

    /// Records the three layer passes for this frame's colliders.
    pub fn encode(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        colliders: &ColliderSet,
        visible: &[Visible],
    ) {
        self.refresh_cache(colliders, visible);
        let inst: Vec<Instance> = visible
            .iter()
            .map(|v| Instance {
                model: v.pose.to_cols_array_2d(),
                owner: v.owner,
                _p: [0; 3],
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
            self.gpu
                .queue
                .write_buffer(ib, 0, bytemuck::cast_slice(&inst));
        }
        let vb = self.vertices.as_ref().unwrap();
        for layer in 0..3 {
            let (sv, ov) = &self.views[layer];
            let empty = if layer == 2 { NO_BOTTOM } else { NO_SURFACE } as f64;
            let mut rp = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("heightmap layer"),
                color_attachments: &[
                    Some(wgpu::RenderPassColorAttachment {
                        view: sv,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color {
                                r: 0.0,
                                g: 0.0,
                                b: 0.0,
                                a: empty,
                            }),
                            store: wgpu::StoreOp::Store,
                        },
                    }),
                    Some(wgpu::RenderPassColorAttachment {
                        view: ov,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                            store: wgpu::StoreOp::Store,
                        },
                    }),
                ],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            rp.set_pipeline(&self.pipeline);
            rp.set_bind_group(0, &self.groups[layer], &[]);
            rp.set_vertex_buffer(0, vb.slice(..));
            rp.set_vertex_buffer(1, ib.slice(..));
            for (k, v) in visible.iter().enumerate() {
                if v.moving != (layer != 0) {
                    continue;
                }
                let c = &self.cache[&v.handle];
                if c.count > 0 {
                    rp.draw(c.first..c.first + c.count, k as u32..k as u32 + 1);
                }
            }
        }
    }

    /// Reads one layer back (blocking; tests and debugging).
    pub fn read_layer(&self, layer: Layer) -> Result<Vec<Texel>> {
        let [nx, nz] = self.spec.resolution;
        let surf: Vec<[f32; 4]> =
            crate::gpu::read_texture(&self.gpu, &self.surface[layer as usize], nx, nz, 16)?;
        let own: Vec<u32> =
            crate::gpu::read_texture(&self.gpu, &self.owner[layer as usize], nx, nz, 4)?;
        Ok(surf
            .iter()
            .zip(own)
            .map(|(s, o)| Texel {
                normal: Vec3::new(s[0], s[1], s[2]),
                height: s[3],
                owner: o,
            })
            .collect())
    }
}

fn shape_key(colliders: &ColliderSet, h: ColliderHandle) -> usize {
    std::sync::Arc::as_ptr(&colliders[h].shared_shape().0) as *const () as usize
}
