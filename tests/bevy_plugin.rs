//! The bevy plugin without a renderer (MinimalPlugins + bevy_rapier3d's plugin, fixed time
//! steps): a light box floats and a heavy ball sinks through the plugin's systems; bodies the
//! water touches get `InWater`, and `WaterContact` messages say they entered and, lifted out,
//! left; the water follows the context's gravity when the game changes it; the water's dt
//! under each `TimestepMode`; the limits and `WgpuSettings` offered to a game; faucet and sink
//! components pour and drain, and a despawned faucet stops.
#![cfg(feature = "bevy")]

use bevy::prelude::*;
use bevy_rapier3d::prelude::{
    Collider, ColliderMassProperties, NoUserData, RapierConfiguration, RapierPhysicsPlugin,
    RigidBody, TimestepMode, Velocity,
};
use cascata::bevy::{
    CascataPlugin, InWater, Water, WaterContact, WaterFaucet, WaterProbe, WaterProbeAnswer,
    WaterSink, WaterStats, WaterVolume, required_limits, water_dt, wgpu_settings,
};
use cascata::queries::{WaterAnswer, WaterQuery};
use cascata::{Domain, Faucet, FluidParams, PbfParams, Sink, Solver};

/// Bodies that entered and that left the water, in message order.
#[derive(Resource, Default)]
struct Entered(Vec<Entity>, Vec<Entity>);

fn collect(mut read: MessageReader<WaterContact>, mut seen: ResMut<Entered>) {
    for m in read.read() {
        if m.entered {
            seen.0.push(m.body);
        } else {
            seen.1.push(m.body);
        }
    }
}

/// An app of the plugin beside bevy_rapier3d's, stepping 1/60 s a frame.
fn water_app() -> App {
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
    });
    app
}

#[test]
fn light_box_floats_heavy_ball_sinks() {
    let mut app = water_app();
    app.init_resource::<Entered>()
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
    // Probes away from the bodies: the column's surface, a point in the water, one above it.
    let probes = [
        WaterQuery::Column { x: 0.2, z: 0.33 },
        WaterQuery::Point(Vec3::new(0.2, 0.05, 0.33)),
        WaterQuery::Point(Vec3::new(0.2, 0.35, 0.33)),
    ]
    .map(|q| app.world_mut().spawn(WaterProbe(q)).id());
    for _ in 0..150 {
        app.update();
    }
    let world = app.world_mut();
    let answer = |world: &World, e: Entity| {
        world
            .get::<WaterProbeAnswer>(e)
            .expect("a probe without an answer")
            .answer
    };
    match answer(world, probes[0]) {
        WaterAnswer::Column { surface, .. } => {
            assert!(
                (surface - d).abs() < 0.03,
                "column surface {surface}, pool {d}"
            )
        }
        other => panic!("column probe: {other:?}"),
    }
    match answer(world, probes[1]) {
        WaterAnswer::Point { fraction, velocity } => {
            assert!(
                fraction > 0.5 && velocity.length() < 0.5,
                "{fraction} {velocity}"
            )
        }
        other => panic!("point probe: {other:?}"),
    }
    match answer(world, probes[2]) {
        WaterAnswer::Point { fraction, .. } => assert!(fraction < 0.05, "dry point: {fraction}"),
        other => panic!("point probe: {other:?}"),
    }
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
    // The game turns gravity off and lifts the box well clear of the water: the water falls
    // no more, and the box is said to have left it.
    world
        .query::<&mut RapierConfiguration>()
        .single_mut(world)
        .unwrap()
        .gravity = Vec3::ZERO;
    world
        .entity_mut(light)
        .insert((Transform::from_xyz(0.12, 0.34, 0.2), Velocity::zero()));
    for _ in 0..20 {
        app.update();
    }
    let world = app.world_mut();
    let water = world.query::<&Water>().single(world).unwrap();
    assert_eq!(water.0.fluid.params().gravity, Vec3::ZERO);
    let left = &world.resource::<Entered>().1;
    assert!(
        left.contains(&light),
        "no left message for the box: {left:?}"
    );
    assert!(
        !left.contains(&heavy),
        "the sunk ball left the water: {left:?}"
    );
}

/// A faucet entity pours at its flow into an empty volume and a sink entity on the floor
/// drains what arrives; once the faucet is despawned nothing more is emitted.
#[test]
fn faucet_and_sink_components_pour_and_drain() {
    let mut app = water_app();
    let p = FluidParams {
        domain: Domain::new(Vec3::ZERO, Vec3::splat(0.3)),
        capacity: 4000,
        ..Default::default()
    };
    app.world_mut().spawn(WaterVolume {
        fluid: p,
        ..Default::default()
    });
    let faucet = Faucet {
        position: Vec3::new(0.15, 0.25, 0.15),
        direction: Vec3::NEG_Y,
        radius: 0.03,
        flow: 0.5,
        speed: 1.0,
    };
    let tap = app.world_mut().spawn(WaterFaucet(faucet)).id();
    app.world_mut().spawn(WaterSink(Sink::Box {
        min: Vec3::new(-1.0, -1.0, -1.0),
        max: Vec3::new(2.0, 0.03, 2.0),
    }));
    let stats = |app: &mut App| {
        let world = app.world_mut();
        world.query::<&WaterStats>().single(world).unwrap().0
    };
    for _ in 0..120 {
        app.update();
    }
    let a = stats(&mut app);
    // 2 s at 0.5 L/s of particles of s^3 each; the statistics are a frame or two old and
    // whole layers of the nozzle's lattice are emitted, so within a fifth.
    let want = 2.0 * faucet.flow * 1e-3 / p.spacing.powi(3);
    assert!(
        (a.emitted as f32 - want).abs() < 0.2 * want,
        "emitted {} of {want}: {a:?}",
        a.emitted
    );
    assert!(a.drained > 0, "nothing drained: {a:?}");
    assert_eq!(a.alive as u64, a.emitted - a.drained, "{a:?}");
    app.world_mut().despawn(tap);
    for _ in 0..3 {
        app.update();
    }
    let b = stats(&mut app);
    for _ in 0..30 {
        app.update();
    }
    let c = stats(&mut app);
    eprintln!("after 2 s: {a:?} (want {want} emitted); faucet gone: {b:?} then {c:?}");
    assert_eq!(
        c.emitted, b.emitted,
        "the despawned faucet still pours: {b:?} {c:?}"
    );
    assert!(c.drained >= b.drained, "{b:?} {c:?}");
}

#[test]
fn water_dt_follows_the_timestep_mode() {
    let fixed = TimestepMode::Fixed {
        dt: 0.01,
        substeps: 2,
    };
    assert_eq!(water_dt(&fixed, 0.5), 0.01);
    let variable = TimestepMode::Variable {
        max_dt: 1.0 / 30.0,
        time_scale: 0.5,
        substeps: 1,
    };
    assert_eq!(water_dt(&variable, 0.02), 0.01);
    assert_eq!(water_dt(&variable, 1.0), 1.0 / 30.0);
    let interpolated = TimestepMode::Interpolated {
        dt: 1.0 / 60.0,
        time_scale: 2.0,
        substeps: 1,
    };
    assert_eq!(water_dt(&interpolated, 0.004), 0.008);
}

#[test]
fn the_limits_offered_hold_the_water() {
    // For fluids up to 4M particles: what the water needs of the device fits the limits
    // offered (a binding within its buffer), and nothing is asked below wgpu's defaults.
    let base = wgpu::Limits::default();
    for capacity in [1000, 1 << 20, 1 << 22] {
        let fluid = FluidParams {
            capacity,
            ..Default::default()
        };
        let need = cascata::fluid::required_limits(&fluid);
        let l = required_limits(&fluid);
        assert!(l.max_storage_buffer_binding_size >= need.storage_binding);
        assert!(l.max_buffer_size >= need.storage_binding);
        assert!(l.max_storage_buffers_per_shader_stage >= need.storage_buffers_per_stage);
        assert!(l.max_buffer_size >= base.max_buffer_size);
        assert!(l.max_storage_buffer_binding_size >= base.max_storage_buffer_binding_size);
        assert_eq!(wgpu_settings(&fluid).limits, l);
    }
}
