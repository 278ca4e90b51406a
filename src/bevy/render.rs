//! Drawing the water in bevy's renderer: a phase item in the transparent 3D phase, drawn with
//! `draw_indexed_indirect` straight from [`GpuSurface`]'s vertex, index and indirect buffers
//! (no CPU copy of the mesh).
//!
//! ```text
//! main world    WaterSet::Step       the water steps (mod.rs)
//! ExtractSchedule extract_water      GpuSurface::update on the main world's water (recorded
//!                                    and submitted while the main world is paused, so the
//!                                    mesh cannot change under a frame being drawn), then the
//!                                    buffers' handles and the look go to the render world
//! RenderSystems::Prepare       prepare_water      look uniforms written, pipelines specialised
//! RenderSystems::PrepareBindGroups  bind_water    view and look bind groups
//! RenderSystems::Queue         queue_water        one Transparent3d item per volume and view
//! ```
//!
//! The pipeline is specialised per view on its target format (HDR or not) and MSAA sample
//! count; depth is bevy's reverse-Z (`GreaterEqual`, no depth write: the water is blended over
//! what is behind it and sorted with the other transparent items by its domain's centre).

use super::{Water, WaterVolume};
use crate::surface::{GpuSurface, VERTEX_STRIDE};
use ::bevy::asset::{Handle, uuid_handle};
use ::bevy::core_pipeline::core_3d::{
    CORE_3D_DEPTH_FORMAT, Transparent3d, TransparentSortingInfo3d,
};
use ::bevy::ecs::query::ROQueryItem;
use ::bevy::ecs::system::SystemParamItem;
use ::bevy::ecs::system::lifetimeless::{Read, SRes};
use ::bevy::prelude::*;
use ::bevy::render::mesh::VertexBufferLayout;
use ::bevy::render::render_phase::{
    AddRenderCommand, DrawFunctions, PhaseItem, PhaseItemExtraIndex, RenderCommand,
    RenderCommandResult, SetItemPipeline, TrackedRenderPass, ViewSortedRenderPhases,
};
use ::bevy::render::render_resource::binding_types::{uniform_buffer, uniform_buffer_sized};
use ::bevy::render::render_resource::*;
use ::bevy::render::renderer::{RenderDevice, RenderQueue};
use ::bevy::render::sync_world::MainEntity;
use ::bevy::render::view::{ExtractedView, Msaa, ViewUniform, ViewUniformOffset, ViewUniforms};
use ::bevy::render::{ExtractSchedule, GpuResourceAppExt};
use ::bevy::render::{MainWorld, Render, RenderApp, RenderStartup, RenderSystems};
use ::bevy::shader::Shader;
use bytemuck::{Pod, Zeroable};
use std::collections::HashMap;

const SHADER: Handle<Shader> = uuid_handle!("5b0f3c1e-8f0a-4c55-9a3b-2f6d1c7e9a41");

/// How a water volume is drawn (linear colours).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WaterLook {
    /// Drawn at all (false: no surface is built, which saves its GPU time).
    pub visible: bool,
    /// The water's colour, linear RGB, and its alpha seen head-on.
    pub color: [f32; 4],
    /// The sky's colour reflected at grazing angles (Fresnel), linear RGB.
    pub sky: [f32; 3],
    /// Direction toward the light, for the glint (normalised when drawn).
    pub light: Vec3,
}

impl Default for WaterLook {
    fn default() -> Self {
        Self {
            visible: true,
            color: [0.05, 0.28, 0.45, 0.6],
            sky: [0.75, 0.85, 0.95],
            light: Vec3::new(0.4, 1.0, 0.3),
        }
    }
}

/// The look as the shader reads it (`Look` in `shaders/bevy/water.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable, Debug, PartialEq)]
pub(crate) struct WaterLookUniform {
    pub color: [f32; 4],
    pub sky: [f32; 4],
    pub light: [f32; 4],
}

impl From<&WaterLook> for WaterLookUniform {
    fn from(l: &WaterLook) -> Self {
        let d = l.light.try_normalize().unwrap_or(Vec3::Y);
        Self {
            color: l.color,
            sky: [l.sky[0], l.sky[1], l.sky[2], 1.0],
            light: [d.x, d.y, d.z, 0.0],
        }
    }
}

/// The surface of a [`Water`] (main world; made when the app renders and the look is visible).
#[derive(Component)]
pub struct WaterSurface(pub GpuSurface);

/// Whether the app has bevy's renderer (then the water waits for bevy's device).
#[derive(Resource, Clone, Copy, Default)]
pub(crate) struct WaterRendering(pub bool);

/// Adds the render-world systems; called from `CascataPlugin::finish`.
pub(crate) fn add_render(app: &mut App) {
    let rendering = app.get_sub_app(RenderApp).is_some();
    app.insert_resource(WaterRendering(rendering));
    if !rendering {
        return;
    }
    app.world_mut()
        .resource_mut::<Assets<Shader>>()
        .insert(
            SHADER.id(),
            Shader::from_wgsl(
                include_str!("../../shaders/bevy/water.wgsl"),
                "cascata/shaders/bevy/water.wgsl",
            ),
        )
        .expect("the water shader's handle is free");
    let render = app.sub_app_mut(RenderApp);
    render
        .init_resource::<WaterDraws>()
        .init_resource::<WaterBindGroups>()
        .init_gpu_resource::<SpecializedRenderPipelines<WaterPipeline>>()
        .add_systems(RenderStartup, init_pipeline)
        .add_render_command::<Transparent3d, DrawWaterCommands>()
        .add_systems(ExtractSchedule, extract_water)
        .add_systems(
            Render,
            (
                prepare_water.in_set(RenderSystems::Prepare),
                bind_water.in_set(RenderSystems::PrepareBindGroups),
                queue_water.in_set(RenderSystems::Queue),
            ),
        );
}

/// One volume's mesh for this frame.
struct WaterDraw {
    vertices: Buffer,
    indices: Buffer,
    args: Buffer,
    look: WaterLookUniform,
    centre: Vec3,
}

/// The volumes to draw this frame, by main-world entity.
#[derive(Resource, Default)]
struct WaterDraws(HashMap<MainEntity, WaterDraw>);

/// Updates every visible volume's surface and hands its buffers to the render world.
fn extract_water(mut main: ResMut<MainWorld>, mut draws: ResMut<WaterDraws>) {
    draws.0.clear();
    let world: &mut World = &mut main;
    let mut q = world.query::<(Entity, &Water, &mut WaterSurface, &WaterVolume)>();
    for (e, water, mut surface, volume) in q.iter_mut(world) {
        if !volume.look.visible {
            continue;
        }
        let fluid = &water.0.fluid;
        if let Err(err) = surface.0.update(fluid) {
            warn!("cascata: surface of {e} not updated: {err}");
            continue;
        }
        let s = &surface.0;
        draws.0.insert(
            MainEntity::from(e),
            WaterDraw {
                vertices: Buffer::from(s.vertices().clone()),
                indices: Buffer::from(s.indices().clone()),
                args: Buffer::from(s.draw_args().clone()),
                look: WaterLookUniform::from(&volume.look),
                centre: {
                    let d = fluid.params().domain;
                    0.5 * (d.min + d.max)
                },
            },
        );
    }
}

/// The water's pipeline: the view (group 0) and the look (group 1).
#[derive(Resource)]
struct WaterPipeline {
    view: BindGroupLayoutDescriptor,
    look: BindGroupLayoutDescriptor,
}

fn init_pipeline(mut commands: Commands) {
    commands.insert_resource(WaterPipeline {
        view: BindGroupLayoutDescriptor::new(
            "cascata water view",
            &BindGroupLayoutEntries::single(
                ShaderStages::VERTEX_FRAGMENT,
                uniform_buffer::<ViewUniform>(true),
            ),
        ),
        look: BindGroupLayoutDescriptor::new(
            "cascata water look",
            &BindGroupLayoutEntries::single(
                ShaderStages::FRAGMENT,
                uniform_buffer_sized(false, BufferSize::new(size_of::<WaterLookUniform>() as u64)),
            ),
        ),
    });
}

/// Per-view specialisation: the target's format and the MSAA sample count.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
struct WaterKey {
    format: TextureFormat,
    samples: u32,
}

impl SpecializedRenderPipeline for WaterPipeline {
    type Key = WaterKey;

    fn specialize(&self, key: WaterKey) -> RenderPipelineDescriptor {
        RenderPipelineDescriptor {
            label: Some("cascata water".into()),
            layout: vec![self.view.clone(), self.look.clone()],
            vertex: VertexState {
                shader: SHADER,
                entry_point: Some("vertex".into()),
                buffers: vec![VertexBufferLayout {
                    array_stride: VERTEX_STRIDE,
                    step_mode: VertexStepMode::Vertex,
                    attributes: vec![
                        VertexAttribute {
                            format: VertexFormat::Float32x4,
                            offset: 0,
                            shader_location: 0,
                        },
                        VertexAttribute {
                            format: VertexFormat::Float32x4,
                            offset: 16,
                            shader_location: 1,
                        },
                    ],
                }],
                ..default()
            },
            primitive: PrimitiveState {
                cull_mode: None,
                ..default()
            },
            depth_stencil: Some(DepthStencilState {
                format: CORE_3D_DEPTH_FORMAT,
                depth_write_enabled: Some(false),
                depth_compare: Some(CompareFunction::GreaterEqual),
                stencil: StencilState::default(),
                bias: DepthBiasState::default(),
            }),
            multisample: MultisampleState {
                count: key.samples,
                mask: !0,
                alpha_to_coverage_enabled: false,
            },
            fragment: Some(FragmentState {
                shader: SHADER,
                entry_point: Some("fragment".into()),
                targets: vec![Some(ColorTargetState {
                    format: key.format,
                    blend: Some(BlendState::ALPHA_BLENDING),
                    write_mask: ColorWrites::ALL,
                })],
                ..default()
            }),
            ..default()
        }
    }
}

/// The view bind group and each volume's look buffer and bind group.
#[derive(Resource, Default)]
struct WaterBindGroups {
    view: Option<BindGroup>,
    looks: HashMap<MainEntity, (Buffer, Option<BindGroup>)>,
    pipelines: HashMap<WaterKey, CachedRenderPipelineId>,
}

/// Writes the looks (a buffer per volume, made once) and specialises the pipelines.
fn prepare_water(
    draws: Res<WaterDraws>,
    mut groups: ResMut<WaterBindGroups>,
    (device, queue): (Res<RenderDevice>, Res<RenderQueue>),
    cache: Res<PipelineCache>,
    pipeline: Option<Res<WaterPipeline>>,
    mut pipelines: ResMut<SpecializedRenderPipelines<WaterPipeline>>,
    views: Query<(&ExtractedView, &Msaa)>,
) {
    let Some(pipeline) = pipeline else {
        return;
    };
    groups.looks.retain(|e, _| draws.0.contains_key(e));
    for (e, d) in &draws.0 {
        let (buf, _) = groups.looks.entry(*e).or_insert_with(|| {
            let b = device.create_buffer(&BufferDescriptor {
                label: Some("cascata water look"),
                size: size_of::<WaterLookUniform>() as u64,
                usage: BufferUsages::UNIFORM | BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            (b, None)
        });
        queue.write_buffer(buf, 0, bytemuck::bytes_of(&d.look));
    }
    for (view, msaa) in &views {
        let key = WaterKey {
            format: view.target_format,
            samples: msaa.samples(),
        };
        let id = pipelines.specialize(&cache, &pipeline, key);
        groups.pipelines.insert(key, id);
    }
}

/// Makes the view bind group (every frame: the view uniform buffer may be new) and any
/// missing look bind groups.
fn bind_water(
    mut groups: ResMut<WaterBindGroups>,
    device: Res<RenderDevice>,
    cache: Res<PipelineCache>,
    pipeline: Option<Res<WaterPipeline>>,
    views: Res<ViewUniforms>,
) {
    let Some(pipeline) = pipeline else {
        return;
    };
    groups.view = views.uniforms.binding().map(|b| {
        device.create_bind_group(
            "cascata water view",
            &cache.get_bind_group_layout(&pipeline.view),
            &BindGroupEntries::single(b),
        )
    });
    let layout = cache.get_bind_group_layout(&pipeline.look);
    for (buf, group) in groups.looks.values_mut() {
        if group.is_none() {
            *group = Some(device.create_bind_group(
                "cascata water look",
                &layout,
                &BindGroupEntries::single(buf.as_entire_binding()),
            ));
        }
    }
}

/// One transparent item per volume in every view.
fn queue_water(
    draws: Res<WaterDraws>,
    groups: Res<WaterBindGroups>,
    functions: Res<DrawFunctions<Transparent3d>>,
    mut phases: ResMut<ViewSortedRenderPhases<Transparent3d>>,
    views: Query<(&ExtractedView, &Msaa)>,
) {
    let draw = functions.read().id::<DrawWaterCommands>();
    for (view, msaa) in &views {
        let Some(phase) = phases.get_mut(&view.retained_view_entity) else {
            continue;
        };
        let key = WaterKey {
            format: view.target_format,
            samples: msaa.samples(),
        };
        let Some(&pipeline) = groups.pipelines.get(&key) else {
            continue;
        };
        for (e, d) in &draws.0 {
            phase.add_transient(Transparent3d {
                sorting_info: TransparentSortingInfo3d::Sorted {
                    mesh_center: d.centre,
                    depth_bias: 0.0,
                },
                distance: 0.0,
                pipeline,
                entity: (Entity::PLACEHOLDER, *e),
                draw_function: draw,
                batch_range: 0..1,
                extra_index: PhaseItemExtraIndex::None,
                indexed: true,
            });
        }
    }
}

type DrawWaterCommands = (SetItemPipeline, DrawWater);

/// Binds the view and the look and draws the volume's mesh from its indirect arguments.
struct DrawWater;

impl<P: PhaseItem> RenderCommand<P> for DrawWater {
    type Param = (SRes<WaterDraws>, SRes<WaterBindGroups>);
    type ViewQuery = Read<ViewUniformOffset>;
    type ItemQuery = ();

    fn render<'w>(
        item: &P,
        offset: ROQueryItem<'w, '_, Self::ViewQuery>,
        _: Option<ROQueryItem<'w, '_, Self::ItemQuery>>,
        (draws, groups): SystemParamItem<'w, '_, Self::Param>,
        pass: &mut TrackedRenderPass<'w>,
    ) -> RenderCommandResult {
        let (draws, groups) = (draws.into_inner(), groups.into_inner());
        let e = item.main_entity();
        let Some(d) = draws.0.get(&e) else {
            return RenderCommandResult::Skip;
        };
        let (Some(view), Some((_, Some(look)))) = (&groups.view, groups.looks.get(&e)) else {
            return RenderCommandResult::Skip;
        };
        pass.set_bind_group(0, view, &[offset.offset]);
        pass.set_bind_group(1, look, &[]);
        pass.set_vertex_buffer(0, d.vertices.slice(..));
        pass.set_index_buffer(d.indices.slice(..), IndexFormat::Uint32);
        pass.draw_indexed_indirect(&d.args, 0);
        RenderCommandResult::Success
    }
}
