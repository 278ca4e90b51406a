//! The windowed scene viewer (feature `window`; `cascata view scenes/faucet.ron`): a scene file
//! played in a bevy window through [`CascataPlugin`] beside bevy_rapier3d, as a game would run
//! it. The water is the plugin's (simulated and drawn on bevy's device); the bodies and the
//! basin are bevy PBR meshes of the shapes the water sees ([`SolidMesh::from_collider`]); an
//! orbit camera; on-screen fps, particle count, substeps and per-stage GPU times; bodies
//! dropped on a key or a click.
//!
//! Controls: drag with the left mouse button to orbit, the wheel to zoom; Space drops a body
//! under the first faucet (over the domain's centre without one); a right click drops one where
//! the cursor points; Escape quits. The scene's clock is the water's: rapier and the water step
//! `1 / fps` of simulated time per frame (bevy_rapier's `TimestepMode::Fixed`), so a slow GPU
//! plays the scene in slow motion rather than with larger steps.

use super::{CascataPlugin, Water, WaterFaucet, WaterSink, WaterStats, WaterVolume, water_dt};
use crate::coupling::CouplingParams;
use crate::render::SolidMesh;
use crate::scene::{BodyKind, BodySpec, Scene, drop_point};
use ::bevy::asset::RenderAssetUsages;
use ::bevy::camera::PerspectiveProjection;
use ::bevy::core_pipeline::tonemapping::Tonemapping;
use ::bevy::diagnostic::{DiagnosticsStore, FrameTimeDiagnosticsPlugin};
use ::bevy::input::mouse::{AccumulatedMouseMotion, AccumulatedMouseScroll, MouseScrollUnit};
use ::bevy::mesh::{Indices, PrimitiveTopology};
use ::bevy::prelude::*;
use ::bevy::render::RenderPlugin;
use ::bevy::render::settings::{Backends, WgpuSettings};
use ::bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured, save_to_disk};
use ::bevy::window::PrimaryWindow;
use bevy_rapier3d::prelude::{
    Collider, ColliderMassProperties, NoUserData, RapierConfiguration, RapierPhysicsPlugin,
    RigidBody, TimestepMode, Velocity,
};
use std::path::PathBuf;

/// How a viewer run ends and what it does by itself.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ViewerOptions {
    /// Quit after this many frames of water (`None`: when the window closes).
    pub frames: Option<u64>,
    /// Save the window to this PNG before quitting after `frames`.
    pub screenshot: Option<PathBuf>,
    /// Drop a body every this many simulated seconds, as Space does.
    pub drop_every: Option<f32>,
    /// Window size in logical pixels (default 1280 x 800).
    pub size: Option<(u32, u32)>,
    /// The window's title (default "cascata").
    pub title: Option<String>,
}

/// Plays `scene` in the app: the water volume, faucets, sinks, basin, bodies, camera, figures
/// and controls. Needs `DefaultPlugins`, bevy_rapier3d's plugin and [`CascataPlugin`] (as
/// [`run`] adds them).
pub struct ViewerPlugin {
    pub scene: Scene,
    pub options: ViewerOptions,
}

/// Runs `scene` in a window until it closes (or `options.frames`).
pub fn run(scene: Scene, options: ViewerOptions) -> AppExit {
    let (w, h) = options.size.unwrap_or((1280, 800));
    let title = options.title.clone().unwrap_or_else(|| "cascata".into());
    let dt = 1.0 / scene.fps.0;
    // bevy's device with the limits the scene's water needs.
    let limits = match scene.fluid_params() {
        Ok(fluid) => super::wgpu_settings(&fluid),
        Err(_) => WgpuSettings::default(),
    };
    App::new()
        .add_plugins((
            DefaultPlugins
                .set(WindowPlugin {
                    primary_window: Some(Window {
                        title,
                        resolution: (w, h).into(),
                        ..Default::default()
                    }),
                    ..Default::default()
                })
                // Vulkan, Metal or DX12 unless WGPU_BACKEND says otherwise: probing GL's EGL
                // on an X display without a GL driver logs an error for nothing.
                .set(RenderPlugin {
                    render_creation: WgpuSettings {
                        backends: Some(Backends::from_env().unwrap_or(Backends::PRIMARY)),
                        ..limits
                    }
                    .into(),
                    ..Default::default()
                }),
            RapierPhysicsPlugin::<NoUserData>::default(),
            CascataPlugin::default(),
            FrameTimeDiagnosticsPlugin::default(),
            ViewerPlugin { scene, options },
        ))
        .insert_resource(TimestepMode::Fixed { dt, substeps: 1 })
        .insert_resource(ClearColor(Color::srgb(0.8, 0.78, 0.74)))
        .run()
}

impl Plugin for ViewerPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(Viewer {
            scene: self.scene.clone(),
            options: self.options.clone(),
            spawned: vec![false; self.scene.bodies.len()],
            clock: 0.0,
            frames: 0,
            dropped: 0,
            next_drop: 0.0,
            substeps_then: 0,
            frames_then: 0,
            since_figures: 0.0,
            quitting: false,
            failed: false,
            quit_wait: 0,
        })
        .add_systems(Startup, setup)
        .add_systems(
            Update,
            (
                follow_gravity,
                tick,
                spawn_due,
                drive_kinematic,
                orbit,
                drops,
                figures,
            )
                .chain(),
        );
    }
}

#[derive(Resource)]
struct Viewer {
    scene: Scene,
    options: ViewerOptions,
    /// Per scene body: inserted yet.
    spawned: Vec<bool>,
    /// Simulated time (s) and frames since the water was created.
    clock: f64,
    frames: u64,
    /// Bodies dropped so far, and when the next automatic drop is due (s).
    dropped: u32,
    next_drop: f64,
    /// Substeps at the last figures update, and the frames since.
    substeps_then: u64,
    frames_then: u64,
    since_figures: f32,
    quitting: bool,
    failed: bool,
    quit_wait: u32,
}

/// A scene body's index in the viewer's scene.
#[derive(Component)]
struct SceneBody(usize);

/// The orbit camera: yaw and pitch (rad) about `target` at `distance` (m).
#[derive(Component)]
struct Orbit {
    target: Vec3,
    yaw: f32,
    pitch: f32,
    distance: f32,
}

impl Orbit {
    fn transform(&self) -> Transform {
        let dir = Vec3::new(
            self.pitch.cos() * self.yaw.sin(),
            self.pitch.sin(),
            self.pitch.cos() * self.yaw.cos(),
        );
        Transform::from_translation(self.target + self.distance * dir)
            .looking_at(self.target, Vec3::Y)
    }
}

#[derive(Component)]
struct Figures;

fn setup(
    mut commands: Commands,
    mut viewer: ResMut<Viewer>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    let scene = viewer.scene.clone();
    let fluid = match scene.fluid_params() {
        Ok(p) => p,
        Err(e) => {
            error!("cascata viewer: {e}");
            viewer.quitting = true;
            viewer.failed = true;
            viewer.options.screenshot = None;
            return;
        }
    };
    let d = fluid.domain;
    let (eye, target, fov) = match scene.camera {
        Some(c) => (c.eye.into(), c.target.into(), c.fov.0),
        None => {
            let c = (d.min + d.max) * 0.5;
            let e = d.max - d.min;
            (c + Vec3::new(0.6, 0.9, 1.4) * e.max_element(), c, 45.0)
        }
    };
    let off: Vec3 = eye - target;
    let orbit = Orbit {
        target,
        yaw: off.x.atan2(off.z),
        pitch: (off.y / off.length()).asin(),
        distance: off.length(),
    };
    commands.spawn((
        Camera3d::default(),
        Projection::Perspective(PerspectiveProjection {
            fov: fov.to_radians(),
            near: 0.01,
            ..Default::default()
        }),
        Tonemapping::ReinhardLuminance,
        orbit.transform(),
        orbit,
    ));
    commands.spawn((
        DirectionalLight {
            illuminance: 6000.0,
            shadow_maps_enabled: false,
            ..Default::default()
        },
        Transform::from_xyz(0.3, 1.0, 0.5).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    commands.insert_resource(GlobalAmbientLight {
        brightness: 400.0,
        ..Default::default()
    });
    commands.spawn((
        Text::new("cascata"),
        TextFont::from_font_size(15.0),
        TextColor(Color::srgb(0.05, 0.05, 0.1)),
        Node {
            position_type: PositionType::Absolute,
            top: Val::Px(8.0),
            left: Val::Px(10.0),
            ..Default::default()
        },
        Figures,
    ));

    commands.spawn(WaterVolume {
        fluid,
        coupling: CouplingParams {
            resolution: scene.resolution,
            ..Default::default()
        },
        blocks: scene.block_counts(&fluid),
        ..Default::default()
    });
    match scene.faucets(&fluid) {
        Ok(f) => f.into_iter().for_each(|f| {
            commands.spawn(WaterFaucet(f));
        }),
        Err(e) => error!("cascata viewer: {e}"),
    }
    match scene.sinks() {
        Ok(s) => s.into_iter().for_each(|s| {
            commands.spawn(WaterSink(s));
        }),
        Err(e) => error!("cascata viewer: {e}"),
    }
    // The basin: an opaque floor, see-through walls (the camera orbits).
    for slab in Scene::basin(&fluid) {
        let floor = slab.centre.y < d.min.y;
        let alpha = if floor { 1.0 } else { 0.18 };
        let material = materials.add(StandardMaterial {
            base_color: Color::srgba(0.62, 0.6, 0.56, alpha),
            alpha_mode: if floor {
                AlphaMode::Opaque
            } else {
                AlphaMode::Blend
            },
            perceptual_roughness: 0.9,
            ..Default::default()
        });
        let half = slab.half;
        commands.spawn((
            Collider::cuboid(half.x, half.y, half.z),
            Mesh3d(meshes.add(Cuboid::new(2.0 * half.x, 2.0 * half.y, 2.0 * half.z))),
            MeshMaterial3d(material),
            Transform::from_translation(slab.centre),
        ));
    }
}

/// Water gravity follows rapier's: the scene's gravity goes to the rapier context.
fn follow_gravity(viewer: Res<Viewer>, mut configs: Query<&mut RapierConfiguration>) {
    let g = viewer
        .scene
        .fluid
        .gravity
        .map_or(crate::params::FluidParams::default().gravity, Vec3::from);
    for mut c in &mut configs {
        if c.gravity != g {
            c.gravity = g;
        }
    }
}

/// The scene's clock: it runs once the water exists, by the water's dt.
fn tick(
    mut viewer: ResMut<Viewer>,
    water: Query<(), With<Water>>,
    mode: Res<TimestepMode>,
    time: Res<Time>,
    mut commands: Commands,
    mut exit: MessageWriter<AppExit>,
) {
    if viewer.quitting && viewer.options.screenshot.is_none() {
        exit.write(if viewer.failed {
            AppExit::error()
        } else {
            AppExit::Success
        });
        return;
    }
    if viewer.quitting {
        // Waiting for the screenshot; a window that never presents gives up after 300 frames.
        viewer.quit_wait += 1;
        if viewer.quit_wait > 300 {
            error!("cascata viewer: the screenshot never came");
            exit.write(AppExit::error());
        }
        return;
    }
    if water.is_empty() {
        return;
    }
    viewer.clock += water_dt(&mode, time.delta_secs()) as f64;
    viewer.frames += 1;
    if viewer.options.frames.is_some_and(|n| viewer.frames >= n) {
        viewer.quitting = true;
        match viewer.options.screenshot.clone() {
            Some(path) => {
                commands
                    .spawn(Screenshot::primary_window())
                    .observe(save_to_disk(path))
                    .observe(
                        |_: On<ScreenshotCaptured>, mut exit: MessageWriter<AppExit>| {
                            exit.write(AppExit::Success);
                        },
                    );
            }
            None => {
                exit.write(AppExit::Success);
            }
        }
    }
}

/// A bevy mesh of the solid (flat-shaded triangles).
fn bevy_mesh(m: &SolidMesh) -> Mesh {
    let positions: Vec<[f32; 3]> = m.positions.iter().map(|p| p.to_array()).collect();
    let normals: Vec<[f32; 3]> = m.normals.iter().map(|n| n.to_array()).collect();
    Mesh::new(
        PrimitiveTopology::TriangleList,
        RenderAssetUsages::default(),
    )
    .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, positions)
    .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, normals)
    .with_inserted_indices(Indices::U32(m.indices.clone()))
}

/// Inserts scene body `index` as a bevy_rapier body with its mesh.
fn spawn_body(
    commands: &mut Commands,
    meshes: &mut Assets<Mesh>,
    materials: &mut Assets<StandardMaterial>,
    spec: &BodySpec,
    index: usize,
) {
    let builder = match spec.collider() {
        Ok(b) => b,
        Err(e) => {
            error!("cascata viewer: body {index}: {e}");
            return;
        }
    };
    let color = spec.display_color();
    let mesh = match SolidMesh::from_collider(&builder.clone().build(), color) {
        Ok(m) => m,
        Err(e) => {
            error!("cascata viewer: body {index}: {e}");
            return;
        }
    };
    let [r, g, b, a] = color;
    let material = materials.add(StandardMaterial {
        base_color: Color::linear_rgba(r, g, b, a),
        perceptual_roughness: 0.7,
        cull_mode: None,
        double_sided: true,
        ..Default::default()
    });
    let kind = match spec.kind {
        BodyKind::Dynamic => RigidBody::Dynamic,
        BodyKind::Fixed => RigidBody::Fixed,
        BodyKind::Kinematic { .. } => RigidBody::KinematicPositionBased,
    };
    commands.spawn((
        kind,
        Collider::from(builder.shape),
        ColliderMassProperties::Density(spec.density.0),
        Velocity::linear(spec.velocity.into()),
        Mesh3d(meshes.add(bevy_mesh(&mesh))),
        MeshMaterial3d(material),
        Transform::from_translation(spec.position.into()).with_rotation(spec.rotation_quat()),
        SceneBody(index),
    ));
}

/// The scene's bodies whose time has come appear.
fn spawn_due(
    mut viewer: ResMut<Viewer>,
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    if viewer.frames == 0 {
        return;
    }
    let v = &mut *viewer;
    for (i, spec) in v.scene.bodies.iter().enumerate() {
        if !v.spawned[i] && spec.at as f64 <= v.clock + 1e-9 {
            v.spawned[i] = true;
            spawn_body(&mut commands, &mut meshes, &mut materials, spec, i);
        }
    }
}

/// Kinematic bodies take their path's position at the scene's time.
fn drive_kinematic(viewer: Res<Viewer>, mut bodies: Query<(&SceneBody, &mut Transform)>) {
    for (b, mut t) in &mut bodies {
        let spec = &viewer.scene.bodies[b.0];
        if let Some(x) = spec.kind.position_at(viewer.clock as f32) {
            t.translation = x;
        }
    }
}

/// Left drag orbits, the wheel zooms.
fn orbit(
    buttons: Res<ButtonInput<MouseButton>>,
    motion: Res<AccumulatedMouseMotion>,
    scroll: Res<AccumulatedMouseScroll>,
    mut cameras: Query<(&mut Orbit, &mut Transform)>,
) {
    for (mut o, mut t) in &mut cameras {
        if buttons.pressed(MouseButton::Left) {
            o.yaw -= motion.delta.x * 0.005;
            o.pitch = (o.pitch + motion.delta.y * 0.005).clamp(-0.2, 1.5);
        }
        let lines = match scroll.unit {
            MouseScrollUnit::Line => scroll.delta.y,
            MouseScrollUnit::Pixel => scroll.delta.y / 40.0,
        };
        o.distance = (o.distance * (1.0 - 0.1 * lines)).clamp(0.05, 50.0);
        *t = o.transform();
    }
}

/// Space drops a body under the first faucet, a right click where the cursor points, and the
/// automatic drops fall on their schedule; Escape quits.
#[allow(clippy::too_many_arguments)] // one system's inputs, as bevy passes them
fn drops(
    mut viewer: ResMut<Viewer>,
    keys: Res<ButtonInput<KeyCode>>,
    buttons: Res<ButtonInput<MouseButton>>,
    windows: Query<&Window, With<PrimaryWindow>>,
    cameras: Query<(&Camera, &GlobalTransform)>,
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    if keys.just_pressed(KeyCode::Escape) {
        viewer.quitting = true;
        viewer.options.screenshot = None;
    }
    let Ok(fluid) = viewer.scene.fluid_params() else {
        return;
    };
    if viewer.frames == 0 {
        return;
    }
    let under_faucet = viewer.scene.drop_under_faucet(&fluid);
    let mut at = Vec::new();
    if keys.just_pressed(KeyCode::Space) {
        at.push(under_faucet);
    }
    if let Some(every) = viewer.options.drop_every
        && viewer.clock >= viewer.next_drop
    {
        viewer.next_drop = viewer.clock + every as f64;
        at.push(under_faucet);
    }
    if buttons.just_pressed(MouseButton::Right)
        && let Ok(window) = windows.single()
        && let Some(cursor) = window.cursor_position()
        && let Some((camera, place)) = cameras.iter().next()
        && let Ok(ray) = camera.viewport_to_world(place, cursor)
    {
        at.push(drop_point(ray.origin, *ray.direction, &fluid));
    }
    for point in at.into_iter().flatten() {
        let n = viewer.dropped;
        viewer.dropped += 1;
        let mut spec = BodySpec::dropped(n, point, fluid.spacing);
        spec.at = viewer.clock as f32;
        let index = viewer.scene.bodies.len();
        viewer.scene.bodies.push(spec.clone());
        viewer.spawned.push(true);
        spawn_body(&mut commands, &mut meshes, &mut materials, &spec, index);
    }
}

/// The on-screen figures, twice a second.
fn figures(
    mut viewer: ResMut<Viewer>,
    time: Res<Time>,
    diagnostics: Res<DiagnosticsStore>,
    mut water: Query<(&mut Water, &WaterStats)>,
    bodies: Query<(), With<SceneBody>>,
    mut text: Query<&mut Text, With<Figures>>,
) {
    viewer.since_figures += time.delta_secs();
    let Some((mut water, stats)) = water.iter_mut().next() else {
        return;
    };
    let profiling = water.0.fluid.set_profiling(true);
    if viewer.since_figures < 0.5 {
        return;
    }
    viewer.since_figures = 0.0;
    let s = stats.0;
    let frames = (viewer.frames - viewer.frames_then).max(1);
    let substeps = s.substeps.saturating_sub(viewer.substeps_then) as f64 / frames as f64;
    viewer.substeps_then = s.substeps;
    viewer.frames_then = viewer.frames;
    let fps = diagnostics
        .get(&FrameTimeDiagnosticsPlugin::FPS)
        .and_then(|d| d.smoothed())
        .unwrap_or(0.0);
    let capacity = water.0.fluid.params().capacity;
    let mut lines = vec![
        format!(
            "fps {fps:.1}   frame {}   t {:.2} s",
            viewer.frames, viewer.clock
        ),
        format!(
            "particles {} / {capacity}   emitted {}   drained {}   faucets paused {}",
            s.alive, s.emitted, s.drained, s.faucets_paused
        ),
        format!(
            "substeps per frame {substeps:.1}   bodies {}",
            bodies.iter().count()
        ),
    ];
    if profiling {
        let t = water.0.fluid.timings();
        let steps = t.steps.max(1) as f64;
        let mut passes: Vec<_> = t.passes.iter().collect();
        passes.sort_by(|a, b| b.total_ms.total_cmp(&a.total_ms));
        let total = t.total_ms() / steps;
        let top: Vec<String> = passes
            .iter()
            .take(6)
            .map(|p| format!("{} {:.2}", p.name, p.total_ms / steps))
            .collect();
        lines.push(format!("GPU ms per frame {total:.2}: {}", top.join("  ")));
        water.0.fluid.reset_timings();
    } else {
        lines.push("GPU ms per frame: no timestamps on this device".into());
    }
    lines.push(
        "drag: orbit   wheel: zoom   Space: drop under the faucet   right click: drop at the cursor   Esc: quit"
            .into(),
    );
    for mut t in &mut text {
        t.0 = lines.join("\n");
    }
}
