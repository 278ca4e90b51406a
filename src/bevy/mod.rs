//! The bevy 0.19 plugin (feature `bevy`, with bevy_rapier3d 0.36: the same wgpu 29, rapier and
//! glam as the crate). The water lives in the main world beside bevy_rapier's sets:
//!
//! ```text
//! PhysicsSet::SyncBackend                 bevy_rapier: components -> rapier sets
//! WaterSet::Setup                         new water volumes, faucets, sinks and probes synced
//! WaterSet::Step                          WaterWorld::step on the context's rapier sets
//! WaterSet::Writeback                     stats, body water data, enter/leave messages,
//!                                         probe answers
//! PhysicsSet::StepSimulation              bevy_rapier steps rapier
//! ```
//!
//! all in the schedule given to [`CascataPlugin`] (bevy_rapier's default, `PostUpdate`; pass
//! the same one as to `RapierPhysicsPlugin`). One water volume per rapier context (the
//! default context is used).
//!
//! **dt** comes from bevy_rapier's [`TimestepMode`]: `Fixed { dt, .. }` steps the water by
//! `dt` every tick, as rapier does; `Variable { max_dt, time_scale, .. }` by
//! `min(max_dt, delta * time_scale)`, as rapier does; under `Interpolated { dt, time_scale, .. }`
//! rapier takes whole steps of `dt` when real time has caught up, zero or more per tick,
//! while the water advances every tick by `delta * time_scale` (its frames are adaptive): the
//! two clocks agree over time but a body may be up to one `dt` ahead of or behind the water,
//! and impulses are applied per tick.
//!
//! **Gravity** is the context's `RapierConfiguration::gravity`, followed every tick (a game
//! that changes it changes the water's too).
//!
//! **Queries**: a [`WaterProbe`] on any entity is answered on the GPU each frame and the
//! answer lands on the entity as [`WaterProbeAnswer`] about a frame later, never blocking.
//!
//! **Drawing**: with bevy's renderer in the app, each volume's surface is rebuilt on the GPU
//! during bevy's extract and drawn in the transparent 3D phase from the crate's own buffers
//! (see [`render`]); the water waits for bevy's device before it is created. Without a
//! renderer (`MinimalPlugins`) no surface is built.
//!
//! **The GPU** is bevy's when a `RenderDevice` exists (`Gpu::from_device`: no device-lost or
//! uncaptured-error callback is installed on it); else the plugin makes its own headless
//! device. [`CascataPlugin`] checks the limits the water needs when it is created and logs
//! [`required_limits`] for the `WgpuSettings` a game should pass when bevy's are too low.

pub mod render;
#[cfg(feature = "window")]
pub mod viewer;

use crate::coupling::{BodyWater, CouplingParams, WaterEvent, WaterWorld};
use crate::error::Result;
use crate::gpu::Gpu;
use crate::params::FluidParams;
use crate::queries::{MAX_QUERIES, WaterAnswer, WaterQuery};
use crate::sources::{Faucet, Sink};
use crate::surface::{GpuSurface, SurfaceParams};
use crate::{FaucetId, FluidStats, SinkId};
use ::bevy::ecs::intern::Interned;
use ::bevy::ecs::schedule::ScheduleLabel;
use ::bevy::prelude::*;
use bevy_rapier3d::plugin::context::{RapierContextColliders, RapierRigidBodySet};
use bevy_rapier3d::plugin::{PhysicsSet, RapierConfiguration, TimestepMode};
use bevy_rapier3d::prelude::RapierRigidBodyHandle;
use rapier3d::prelude::IntegrationParameters;
use render::{WaterRendering, WaterSurface};
use std::collections::HashMap;

pub use render::WaterLook;

/// The plugin. Add it after `RapierPhysicsPlugin`, with the same schedule.
pub struct CascataPlugin {
    /// The schedule the water's systems run in (bevy_rapier's).
    pub schedule: Interned<dyn ScheduleLabel>,
}

impl Default for CascataPlugin {
    fn default() -> Self {
        Self {
            schedule: PostUpdate.intern(),
        }
    }
}

/// The water's system sets, in order, between bevy_rapier's `SyncBackend` and
/// `StepSimulation`.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum WaterSet {
    /// New water volumes are created; faucets and sinks follow their components.
    Setup,
    /// The water steps, coupled to the rapier sets.
    Step,
    /// Statistics, body water data and messages are written.
    Writeback,
}

impl Plugin for CascataPlugin {
    fn build(&self, app: &mut App) {
        app.add_message::<WaterContact>()
            .init_resource::<WaterGpu>()
            .configure_sets(
                self.schedule,
                (WaterSet::Setup, WaterSet::Step, WaterSet::Writeback)
                    .chain()
                    .after(PhysicsSet::SyncBackend)
                    .before(PhysicsSet::StepSimulation),
            )
            .add_systems(
                self.schedule,
                (
                    (create_water, sync_faucets, sync_sinks, sync_probes)
                        .chain()
                        .in_set(WaterSet::Setup),
                    step_water.in_set(WaterSet::Step),
                    write_back.in_set(WaterSet::Writeback),
                ),
            );
    }

    fn finish(&self, app: &mut App) {
        render::add_render(app);
    }
}

/// A body of water: spawn an entity with this; the plugin adds [`Water`] and [`WaterStats`].
#[derive(Component, Debug, Clone, PartialEq, Default)]
pub struct WaterVolume {
    /// Fluid parameters (its gravity is replaced by rapier's).
    pub fluid: FluidParams,
    /// Coupling parameters.
    pub coupling: CouplingParams,
    /// Blocks of water at rest to start with: corner (m) and particle counts.
    pub blocks: Vec<(Vec3, [u32; 3])>,
    /// Surface settings (`None`: [`SurfaceParams::for_fluid`]); used when the app renders.
    pub surface: Option<SurfaceParams>,
    /// How the water is drawn.
    pub look: WaterLook,
}

/// The simulation of a [`WaterVolume`] (its GPU state; `Send + Sync`).
#[derive(Component)]
pub struct Water(pub WaterWorld);

/// The water's latest statistics (about a frame old).
#[derive(Component, Debug, Clone, Copy, Default, PartialEq)]
pub struct WaterStats(pub FluidStats);

/// A faucet of the (first) water volume: add, change or remove the component.
#[derive(Component, Debug, Clone, Copy, PartialEq)]
pub struct WaterFaucet(pub Faucet);

/// A sink of the (first) water volume.
#[derive(Component, Debug, Clone, Copy, PartialEq)]
pub struct WaterSink(pub Sink);

/// What the water does to a rapier body: inserted on rigid-body entities the water touches.
#[derive(Component, Debug, Clone, Copy, Default, PartialEq)]
pub struct InWater(pub BodyWater);

/// A question about the (first) water volume's water, on any entity: a column's surface and
/// depth, or the water's volume fraction and velocity at a point ([`WaterQuery`]). Its answer
/// arrives on the same entity as [`WaterProbeAnswer`] about a frame later. At most
/// [`MAX_QUERIES`] probes are answered (by entity order).
#[derive(Component, Debug, Clone, Copy, PartialEq)]
pub struct WaterProbe(pub WaterQuery);

/// The latest answer to the entity's [`WaterProbe`], and the serial of the water frame it
/// describes.
#[derive(Component, Debug, Clone, Copy, PartialEq)]
pub struct WaterProbeAnswer {
    pub answer: WaterAnswer,
    pub frame: u32,
}

/// The probes whose queries the water answers now: entities and their queries, in order.
#[derive(Component, Default)]
struct Probes(Vec<Entity>, Vec<WaterQuery>);

/// A body entered (`entered`) or left the water.
#[derive(Message, Debug, Clone, Copy, PartialEq, Eq)]
pub struct WaterContact {
    pub body: Entity,
    pub entered: bool,
}

/// The water's GPU context, shared by the volumes.
#[derive(Resource, Default)]
pub struct WaterGpu(pub Option<Gpu>);

/// The limits a `WgpuSettings` should ask for so that bevy's device can run the water of
/// `fluid` (storage buffers per stage and the largest storage binding).
pub fn required_limits(fluid: &FluidParams) -> wgpu::Limits {
    let need = crate::fluid::required_limits(fluid);
    let base = wgpu::Limits::default();
    wgpu::Limits {
        max_storage_buffers_per_shader_stage: need
            .storage_buffers_per_stage
            .max(base.max_storage_buffers_per_shader_stage),
        max_storage_buffer_binding_size: need
            .storage_binding
            .max(base.max_storage_buffer_binding_size),
        // A binding is at most its buffer: the largest buffer is as large.
        max_buffer_size: need.storage_binding.max(base.max_buffer_size),
        ..base
    }
}

/// `WgpuSettings` for bevy's `RenderPlugin` whose device can run the water of `fluid`
/// (bevy's defaults with [`required_limits`]):
/// `RenderPlugin { render_creation: wgpu_settings(&fluid).into(), ..default() }`.
pub fn wgpu_settings(fluid: &FluidParams) -> ::bevy::render::settings::WgpuSettings {
    ::bevy::render::settings::WgpuSettings {
        limits: required_limits(fluid),
        ..Default::default()
    }
}

fn gpu(world_gpu: &mut WaterGpu, device: Option<Gpu>) -> Result<Gpu> {
    if let Some(g) = &world_gpu.0 {
        return Ok(g.clone());
    }
    let g = match device {
        Some(g) => g,
        None => Gpu::new()?,
    };
    world_gpu.0 = Some(g.clone());
    Ok(g)
}

fn bevy_device(world: &World) -> Option<Gpu> {
    let d = world.get_resource::<::bevy::render::renderer::RenderDevice>()?;
    let q = world.get_resource::<::bevy::render::renderer::RenderQueue>()?;
    Some(Gpu::from_device(d.wgpu_device().clone(), (**q.0).clone()))
}

/// Creates the simulation of each new [`WaterVolume`].
fn create_water(world: &mut World) {
    let mut new = world.query_filtered::<(Entity, &WaterVolume), Without<Water>>();
    let volumes: Vec<(Entity, WaterVolume)> =
        new.iter(world).map(|(e, v)| (e, v.clone())).collect();
    if volumes.is_empty() {
        return;
    }
    let gravity = world
        .query::<&RapierConfiguration>()
        .iter(world)
        .next()
        .map(|c| c.gravity);
    let device = bevy_device(world);
    let rendering = world.get_resource::<WaterRendering>().is_some_and(|r| r.0);
    if rendering && device.is_none() {
        // bevy's device is still being made: the water must live on it to be drawn.
        return;
    }
    let mut res = world.resource_mut::<WaterGpu>();
    let g = match gpu(&mut res, device) {
        Ok(g) => g,
        Err(e) => {
            error!("cascata: no GPU for the water: {e}");
            return;
        }
    };
    for (e, v) in volumes {
        let mut fluid = v.fluid;
        if let Some(g) = gravity {
            fluid.gravity = g;
        }
        let made = WaterWorld::new(&g, fluid, v.coupling).and_then(|mut w| {
            for (min, counts) in &v.blocks {
                w.fluid.spawn_block(*min, *counts)?;
            }
            let surface = if rendering && v.look.visible {
                let s = v
                    .surface
                    .unwrap_or_else(|| SurfaceParams::for_fluid(&fluid));
                Some(GpuSurface::new(&w.fluid, s)?)
            } else {
                None
            };
            Ok((w, surface))
        });
        match made {
            Ok((w, surface)) => {
                let mut ent = world.entity_mut(e);
                ent.insert((
                    Water(w),
                    WaterStats::default(),
                    Sources::default(),
                    Probes::default(),
                ));
                if let Some(s) = surface {
                    ent.insert(WaterSurface(s));
                }
            }
            Err(err) => {
                error!(
                    "cascata: water volume {e} not created: {err} (if bevy's device is short of \
                     limits, pass RenderPlugin {{ render_creation: \
                     cascata::bevy::wgpu_settings(&fluid).into(), .. }}; the limits: {:?})",
                    required_limits(&fluid)
                );
                world.entity_mut(e).remove::<WaterVolume>();
            }
        }
    }
}

/// The faucet and sink handles of one volume, by entity.
#[derive(Component, Default)]
struct Sources {
    faucets: HashMap<Entity, (FaucetId, Faucet)>,
    sinks: HashMap<Entity, (SinkId, Sink)>,
}

fn sync_faucets(
    faucets: Query<(Entity, &WaterFaucet)>,
    mut volumes: Query<(&mut Water, &mut Sources)>,
) {
    let Some((mut water, mut src)) = volumes.iter_mut().next() else {
        return;
    };
    let fluid = &mut water.0.fluid;
    let mut seen = Vec::new();
    for (e, f) in &faucets {
        seen.push(e);
        match src.faucets.get(&e).copied() {
            Some((_, old)) if old == f.0 => {}
            Some((id, _)) => match fluid.set_faucet(id, f.0) {
                Ok(()) => {
                    src.faucets.insert(e, (id, f.0));
                }
                Err(err) => warn!("cascata: faucet {e}: {err}"),
            },
            None => match fluid.add_faucet(f.0) {
                Ok(id) => {
                    src.faucets.insert(e, (id, f.0));
                }
                Err(err) => warn!("cascata: faucet {e}: {err}"),
            },
        }
    }
    src.faucets.retain(|e, (id, _)| {
        let keep = seen.contains(e);
        if !keep {
            let _ = fluid.remove_faucet(*id);
        }
        keep
    });
}

fn sync_sinks(sinks: Query<(Entity, &WaterSink)>, mut volumes: Query<(&mut Water, &mut Sources)>) {
    let Some((mut water, mut src)) = volumes.iter_mut().next() else {
        return;
    };
    let fluid = &mut water.0.fluid;
    let mut seen = Vec::new();
    for (e, s) in &sinks {
        seen.push(e);
        let known = src.sinks.get(&e).copied();
        if known.is_some_and(|(_, old)| old == s.0) {
            continue;
        }
        if let Some((id, _)) = known {
            let _ = fluid.remove_sink(id);
            src.sinks.remove(&e);
        }
        match fluid.add_sink(s.0) {
            Ok(id) => {
                src.sinks.insert(e, (id, s.0));
            }
            Err(err) => warn!("cascata: sink {e}: {err}"),
        }
    }
    src.sinks.retain(|e, (id, _)| {
        let keep = seen.contains(e);
        if !keep {
            let _ = fluid.remove_sink(*id);
        }
        keep
    });
}

fn sync_probes(
    probes: Query<(Entity, &WaterProbe)>,
    mut volumes: Query<(&mut Water, &mut Probes)>,
) {
    let Some((mut water, mut known)) = volumes.iter_mut().next() else {
        return;
    };
    if probes.is_empty() && known.0.is_empty() {
        return;
    }
    let mut list: Vec<(Entity, WaterQuery)> = probes.iter().map(|(e, p)| (e, p.0)).collect();
    list.sort_by_key(|(e, _)| *e);
    if list.len() > MAX_QUERIES {
        warn!(
            "cascata: {} water probes, the first {MAX_QUERIES} answered",
            list.len()
        );
        list.truncate(MAX_QUERIES);
    }
    let same = list.len() == known.0.len()
        && list
            .iter()
            .zip(known.0.iter().zip(&known.1))
            .all(|((e, q), (ke, kq))| e == ke && q == kq);
    if same {
        return;
    }
    let (entities, queries): (Vec<Entity>, Vec<WaterQuery>) = list.into_iter().unzip();
    match water.0.set_queries(&queries) {
        Ok(()) => *known = Probes(entities, queries),
        Err(e) => warn!("cascata: water probes: {e}"),
    }
}

/// The water's dt this tick under bevy_rapier's timestep mode (see the module docs).
pub fn water_dt(mode: &TimestepMode, delta: f32) -> f32 {
    match *mode {
        TimestepMode::Fixed { dt, .. } => dt,
        TimestepMode::Variable {
            max_dt, time_scale, ..
        } => (delta * time_scale).min(max_dt),
        TimestepMode::Interpolated { time_scale, .. } => delta * time_scale,
    }
}

fn step_water(
    mut volumes: Query<&mut Water>,
    mut context: Query<(
        &mut RapierRigidBodySet,
        &RapierContextColliders,
        Option<&RapierConfiguration>,
    )>,
    mode: Res<TimestepMode>,
    time: Res<Time>,
) {
    let dt = water_dt(&mode, time.delta_secs());
    if dt <= 0.0 {
        return;
    }
    let Some((mut set, colliders, config)) = context.iter_mut().next() else {
        return;
    };
    // The water falls as the context's bodies do, also after the game changes gravity.
    if let Some(c) = config {
        for mut water in &mut volumes {
            if let Err(e) = water.0.fluid.set_gravity(c.gravity) {
                error!("cascata: gravity {}: {e}", c.gravity);
            }
        }
    }
    let ip = IntegrationParameters {
        dt,
        ..Default::default()
    };
    for mut water in &mut volumes {
        if let Err(e) = water.0.step(&mut set.bodies, &colliders.colliders, &ip) {
            error!("cascata: water step failed: {e}");
        }
    }
}

fn write_back(
    mut commands: Commands,
    mut volumes: Query<(&mut Water, &mut WaterStats, &Probes)>,
    bodies: Query<(Entity, &RapierRigidBodyHandle)>,
    mut messages: MessageWriter<WaterContact>,
) {
    for (mut water, mut stats, probes) in &mut volumes {
        if let Ok(s) = water.0.fluid.stats() {
            stats.0 = s;
        }
        if let Ok(Some(a)) = water.0.answers() {
            // Answers to the queries as they were set a frame ago: by index while they are
            // today's, else by the query itself.
            for (k, (&e, q)) in probes.0.iter().zip(&probes.1).enumerate() {
                let i = if a.queries.get(k) == Some(q) {
                    Some(k)
                } else {
                    a.queries.iter().position(|x| x == q)
                };
                if let Some(&answer) = i.and_then(|i| a.answers.get(i)) {
                    commands.entity(e).try_insert(WaterProbeAnswer {
                        answer,
                        frame: a.frame,
                    });
                }
            }
        }
        let events = water.0.water_events();
        let by_handle: HashMap<_, _> = bodies.iter().map(|(e, h)| (h.0, e)).collect();
        for ev in events {
            let (h, entered) = match ev {
                WaterEvent::Entered(h) => (h, true),
                WaterEvent::Left(h) => (h, false),
            };
            if let Some(&body) = by_handle.get(&h) {
                messages.write(WaterContact { body, entered });
            }
        }
        for (e, h) in &bodies {
            if let Some(w) = water.0.body_water(h.0) {
                commands.entity(e).insert(InWater(w));
            }
        }
    }
}
