//! The bevy plugin without a renderer (MinimalPlugins + bevy_rapier3d's plugin, fixed time
//! steps): a light box floats and a heavy ball sinks through the plugin's systems; bodies the
//! water touches get `InWater`, and `WaterContact` messages say they entered.
#![cfg(feature = "bevy")]

use bevy::prelude::*;
use bevy_rapier3d::prelude::{
    Collider, ColliderMassProperties, NoUserData, RapierPhysicsPlugin, RigidBody, TimestepMode,
};
use cascata::bevy::{CascataPlugin, InWater, Water, WaterContact, WaterStats, WaterVolume};
use cascata::{Domain, FluidParams, PbfParams, Solver};

#[derive(Resource, Default)]
struct Entered(Vec<Entity>);

fn collect(mut read: MessageReader<WaterContact>, mut seen: ResMut<Entered>) {
    for m in read.read() {
        if m.entered {
            seen.0.push(m.body);
        }
    }
}

#[test]
fn light_box_floats_heavy_ball_sinks() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        // SAFETY: set before any thread of the app reads the environment.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", std::env::temp_dir()) };
    }
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        TransformPlugin,
        RapierPhysicsPlugin::<NoUserData>::default(),
        CascataPlugin::default(),
    ))
    .insert_resource(TimestepMode::Fixed {
        dt: 1.0 / 60.0,
        substeps: 1,
    })
    .init_resource::<Entered>()
    .add_systems(PostUpdate, collect);
    let s = 0.02;
    let (w, d) = (0.4f32, 0.16f32);
    app.world_mut().spawn(WaterVolume {
        fluid: FluidParams {
            domain: Domain::new(Vec3::ZERO, Vec3::new(w, 0.4, w)),
            capacity: 8000,
            solver: Solver::Pbf(PbfParams::default()),
            ..Default::default()
        },
        blocks: vec![(Vec3::ZERO, [20, (d / s) as u32, 20])],
        ..Default::default()
    });
    // The basin: a floor with its top at y = 0 and walls around the domain.
    app.world_mut().spawn((
        Collider::cuboid(0.5, 0.05, 0.5),
        Transform::from_xyz(0.2, -0.05, 0.2),
    ));
    for (x, z, hx, hz) in [
        (-0.05, 0.2, 0.05, 0.3),
        (0.45, 0.2, 0.05, 0.3),
        (0.2, -0.05, 0.3, 0.05),
        (0.2, 0.45, 0.3, 0.05),
    ] {
        app.world_mut().spawn((
            Collider::cuboid(hx, 0.3, hz),
            Transform::from_xyz(x, 0.3, z),
        ));
    }
    let light = app
        .world_mut()
        .spawn((
            RigidBody::Dynamic,
            Collider::cuboid(0.06, 0.03, 0.06),
            ColliderMassProperties::Density(400.0),
            Transform::from_xyz(0.12, 0.24, 0.2),
        ))
        .id();
    let heavy = app
        .world_mut()
        .spawn((
            RigidBody::Dynamic,
            Collider::ball(0.04),
            ColliderMassProperties::Density(3000.0),
            Transform::from_xyz(0.29, 0.24, 0.2),
        ))
        .id();
    for _ in 0..150 {
        app.update();
    }
    let world = app.world_mut();
    let y = |world: &World, e: Entity| world.get::<Transform>(e).unwrap().translation.y;
    let (yl, yh) = (y(world, light), y(world, heavy));
    let stats = world.query::<&WaterStats>().single(world).unwrap().0;
    assert!(world.query::<&Water>().single(world).is_ok());
    eprintln!("light box y {yl}, heavy ball y {yh}, water {stats:?}");
    assert_eq!(stats.removed_non_finite, 0);
    assert_eq!(stats.alive, 20 * 8 * 20, "water lost: {stats:?}");
    // Floating: its centre within a box height of the surface (d); sunk: on the floor.
    assert!((yl - d).abs() < 0.06, "light box at y {yl}, surface at {d}");
    assert!(yh < 0.04 + 0.03, "heavy ball at y {yh}");
    let wet = world
        .get::<InWater>(light)
        .expect("InWater on the light box")
        .0;
    assert!(wet.submerged > 0.1 && wet.submerged < 0.9, "{wet:?}");
    let entered = &world.resource::<Entered>().0;
    assert!(
        entered.contains(&light) && entered.contains(&heavy),
        "{entered:?}"
    );
}
