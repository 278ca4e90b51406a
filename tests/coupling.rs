//! Two-way coupling with a rapier world: momentum exchange, floating and sinking, removal.

mod common;
use cascata::coupling::gpu_bodies::WaterShare;
use cascata::coupling::{CouplingParams, Readback, WaterWorld};
use cascata::heightmap::Layer;
use cascata::{Domain, FluidParams, Solver};
use common::world::World;
use glam::{DVec3, Vec3};
use rapier3d::prelude::*;

/// A blob of water thrown at a free box in zero gravity, at its side (`from_above` false: the
/// contact pass alone meets it) or down onto its top (PBF's support terms meet it too): returns
/// the momentum before and after 15 frames, along the throw.
fn throw_a_blob_at_a_free_box(solver: Solver, from_above: bool) -> (f64, f64) {
    let gpu = common::gpu();
    let mut w = World::new(Vector::ZERO);
    let body = w.bodies.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(0.7, 0.4, 0.4))
            .can_sleep(false),
    );
    w.colliders.insert_with_parent(
        ColliderBuilder::cuboid(0.1, 0.1, 0.1).density(300.0),
        body,
        &mut w.bodies,
    );
    let p = FluidParams {
        solver,
        gravity: Vec3::ZERO,
        domain: Domain::new(Vec3::ZERO, Vec3::new(1.4, 0.8, 0.8)),
        capacity: 2000,
        ..Default::default()
    };
    let cp = CouplingParams {
        resolution: [256, 128],
        readback: Readback::Sync,
        ..Default::default()
    };
    let mut water = WaterWorld::new(&gpu, p, cp).unwrap();
    // A blob flying at the body along +x or -y, well away from the walls.
    let s = p.spacing;
    let (corner, v0) = match from_above {
        false => (Vec3::new(0.3, 0.35, 0.35), Vec3::new(2.0, 0.0, 0.0)),
        true => (Vec3::new(0.65, 0.6, 0.35), Vec3::new(0.0, -2.0, 0.0)),
    };
    let mut pos = Vec::new();
    for x in 0..6 {
        for y in 0..6 {
            for z in 0..6 {
                pos.push(corner + Vec3::new(x as f32, y as f32, z as f32) * s);
            }
        }
    }
    water.fluid.spawn(&pos, &vec![v0; pos.len()]).unwrap();
    let m = p.particle_mass() as f64;
    let momentum = |water: &mut WaterWorld, w: &World| -> DVec3 {
        let ps = water.fluid.particles().unwrap();
        let fluid: DVec3 = ps.velocities.iter().map(|v| v.as_dvec3() * m).sum();
        let rb = &w.bodies[body];
        fluid + rb.linvel().as_dvec3() * rb.mass() as f64
    };
    let before = momentum(&mut water, &w);
    for _ in 0..15 {
        water.step(&mut w.bodies, &w.colliders, &w.ip).unwrap();
        w.step();
    }
    let after = momentum(&mut water, &w);
    let rb = &w.bodies[body];
    assert!(
        rb.linvel().dot(v0) > 0.1,
        "the body was not pushed: {}",
        rb.linvel()
    );
    assert_eq!(water.fluid.stats_sync().unwrap().alive, pos.len() as u32);
    // Along the throw (no other component is pushed more than 1 % of it).
    let u = v0.as_dvec3().normalize();
    let across = ((after - before) - (after - before).dot(u) * u).length();
    assert!(across < 0.01 * before.length(), "{before} -> {after}");
    (before.dot(u), after.dot(u))
}

fn momentum_is_conserved_through_a_collision_with_a_free_body(solver: Solver) {
    // The water and the body together keep their momentum, under both solvers: the contact
    // pass pushes the water as if the body were immovable and the water keeps its share of
    // that push, the body taking what the water lost (body_update.wgsl; with the water
    // keeping all of it and the body its share, PBF lost 6.4 % here, and with the lagged
    // share alone 3 %, until the body was paid what it is owed). A gain or a loss above 1 %
    // fails.
    let (before, after) = throw_a_blob_at_a_free_box(solver, false);
    let lost = (before - after) / before;
    eprintln!("momentum {before} -> {after}: {:.3} % lost", lost * 100.0);
    assert!(
        lost.abs() < 0.01,
        "momentum {before} -> {after} ({:.3} % lost)",
        lost * 100.0
    );
}

fn momentum_is_kept_by_a_free_body_met_from_above(solver: Solver) {
    // Thrown down onto the top, where under PBF the support terms meet the water first: the
    // water keeps the whole of their correction and the body takes its share (as at rest,
    // where the water must carry the body's whole weight), so some momentum is lost there
    // (measured: 2.4 % under PBF, none under WCSPH). A gain fails, and a loss above 1 % under
    // WCSPH, 4 % under PBF.
    let (before, after) = throw_a_blob_at_a_free_box(solver, true);
    let lost = (before - after) / before;
    eprintln!("momentum {before} -> {after}: {:.3} % lost", lost * 100.0);
    let allowed = match solver {
        Solver::Wcsph => 0.01,
        Solver::Pbf(_) => 0.04,
    };
    assert!(
        lost > -0.01 && lost < allowed,
        "momentum {before} -> {after} ({:.3} % lost, allowed {:.0} %)",
        lost * 100.0,
        allowed * 100.0
    );
}

fn a_removed_body_leaves_the_heightmap_next_frame(solver: Solver) {
    let gpu = common::gpu();
    let mut w = World::new(Vector::new(0.0, -9.81, 0.0));
    let body = w
        .bodies
        .insert(RigidBodyBuilder::fixed().translation(Vector::new(0.4, 0.2, 0.4)));
    w.colliders
        .insert_with_parent(ColliderBuilder::ball(0.1), body, &mut w.bodies);
    let p = FluidParams {
        solver,
        domain: Domain::new(Vec3::ZERO, Vec3::new(0.8, 0.6, 0.8)),
        capacity: 100,
        ..Default::default()
    };
    let cp = CouplingParams {
        resolution: [64, 64],
        readback: Readback::Sync,
        ..Default::default()
    };
    let mut water = WaterWorld::new(&gpu, p, cp).unwrap();
    water.step(&mut w.bodies, &w.colliders, &w.ip).unwrap();
    let centre = (32 * 64 + 32) as usize;
    let g = water.heightmap().read_layer(Layer::Ground).unwrap();
    assert!(
        (g[centre].height - 0.3).abs() < 2e-3,
        "ball top {}",
        g[centre].height
    );
    w.bodies.remove(
        body,
        &mut w.islands,
        &mut w.colliders,
        &mut w.joints,
        &mut w.multibody,
        true,
    );
    water.step(&mut w.bodies, &w.colliders, &w.ip).unwrap();
    let g = water.heightmap().read_layer(Layer::Ground).unwrap();
    assert!(
        g.iter().all(|t| t.owner == 0 && t.height < -1e29),
        "the ball is still in the heightmap"
    );
}

fn rain_on_solids_and_a_moving_box_leaves_no_particle_inside(solver: Solver) {
    use cascata::heightmap::{HeightmapSpec, Layers};
    let gpu = common::gpu();
    let mut r = common::rng("rain_on_solids_and_a_moving_box_leaves_no_particle_inside");
    let mut w = World::new(Vector::new(0.0, -9.81, 0.0));
    let b = w.bodies.insert(
        RigidBodyBuilder::fixed()
            .translation(Vector::new(0.25, 0.1, 0.25))
            .rotation(Vector::new(0.3, 0.7, 0.2)),
    );
    w.colliders
        .insert_with_parent(ColliderBuilder::cuboid(0.1, 0.05, 0.08), b, &mut w.bodies);
    let b = w
        .bodies
        .insert(RigidBodyBuilder::fixed().translation(Vector::new(0.55, 0.08, 0.25)));
    w.colliders
        .insert_with_parent(ColliderBuilder::ball(0.08), b, &mut w.bodies);
    w.colliders.insert(
        ColliderBuilder::trimesh(
            vec![
                Vector::new(0.05, 0.0, 0.45),
                Vector::new(0.4, 0.2, 0.45),
                Vector::new(0.4, 0.2, 0.75),
                Vector::new(0.05, 0.0, 0.75),
            ],
            vec![[0, 1, 2], [0, 2, 3]],
        )
        .unwrap(),
    );
    // A kinematic box sweeping down into the pool.
    let kin = w.bodies.insert(
        RigidBodyBuilder::kinematic_velocity_based()
            .translation(Vector::new(0.6, 0.25, 0.6))
            .linvel(Vector::new(0.0, -0.6, 0.0)),
    );
    w.colliders.insert_with_parent(
        ColliderBuilder::cuboid(0.08, 0.04, 0.08),
        kin,
        &mut w.bodies,
    );
    let p = FluidParams {
        solver,
        domain: Domain::new(Vec3::ZERO, Vec3::new(0.8, 0.5, 0.8)),
        capacity: 3000,
        ..Default::default()
    };
    let res = [128, 128];
    let cp = CouplingParams {
        resolution: res,
        readback: Readback::Sync,
        ..Default::default()
    };
    let mut water = WaterWorld::new(&gpu, p, cp).unwrap();
    // Still water in a corner pool and rain everywhere.
    water
        .fluid
        .spawn_block(Vec3::new(0.45, 0.0, 0.45), [15, 3, 15])
        .unwrap();
    let rain = common::random_points(
        &mut r,
        2000,
        Vec3::new(0.02, 0.3, 0.02),
        Vec3::new(0.78, 0.48, 0.78),
    );
    let vel: Vec<Vec3> = (0..rain.len()).map(|_| Vec3::new(0.0, -2.0, 0.0)).collect();
    water.fluid.spawn(&rain, &vel).unwrap();
    let spec = HeightmapSpec {
        domain: p.domain,
        resolution: res,
        y_margin: 10.0 + p.domain.extent().y,
    };
    for frame in 0..12 {
        water.step(&mut w.bodies, &w.colliders, &w.ip).unwrap();
        w.step();
        let hm = water.heightmap();
        let (g, t, b) = (
            hm.read_layer(Layer::Ground).unwrap(),
            hm.read_layer(Layer::MovingTop).unwrap(),
            hm.read_layer(Layer::MovingBottom).unwrap(),
        );
        // The bodies where the water saw them last (moved since the heightmap was drawn).
        let c = water.gpu_bodies();
        let seen = c.read_bodies(&gpu).unwrap();
        let layers = Layers {
            spec: &spec,
            ground: &g,
            top: &t,
            bottom: &b,
            bodies: &seen,
            radius: c.params().radius,
        };
        let ps = water.fluid.particles().unwrap();
        assert_eq!(ps.len(), 2675, "frame {frame}");
        let inside = ps
            .positions
            .iter()
            .filter(|x| layers.solid_at(**x) != 0)
            .count();

        assert_eq!(
            inside, 0,
            "frame {frame}: {inside} particles inside a solid"
        );
    }
}

fn a_kinematic_paddle_pushes_the_water_along(solver: Solver) {
    let gpu = common::gpu();
    let mut w = World::new(Vector::new(0.0, -9.81, 0.0));
    // A 0.02 x 0.2 x 0.3 m paddle standing in 0.1 m of still water, 1 cm above the floor.
    let paddle = w.bodies.insert(
        RigidBodyBuilder::kinematic_velocity_based().translation(Vector::new(0.06, 0.11, 0.2)),
    );
    w.colliders.insert_with_parent(
        ColliderBuilder::cuboid(0.01, 0.1, 0.15),
        paddle,
        &mut w.bodies,
    );
    let p = FluidParams {
        solver,
        // Long enough that the wave it pushes does not reach the far wall within 0.5 s.
        domain: Domain::new(Vec3::ZERO, Vec3::new(1.2, 0.3, 0.4)),
        capacity: 6000,
        ..Default::default()
    };
    let cp = CouplingParams {
        resolution: [384, 128],
        readback: Readback::Sync,
        ..Default::default()
    };
    let mut water = WaterWorld::new(&gpu, p, cp).unwrap();
    water
        .fluid
        .spawn_block(Vec3::new(0.08, 0.0, 0.0), [56, 5, 20])
        .unwrap();
    for _ in 0..12 {
        water.step(&mut w.bodies, &w.colliders, &w.ip).unwrap();
        w.step();
    }
    let m = p.particle_mass() as f64;
    let momentum = |water: &mut WaterWorld| -> f64 {
        let ps = water.fluid.particles().unwrap();
        ps.velocities.iter().map(|v| v.x as f64 * m).sum()
    };
    let before = momentum(&mut water);
    let speed = 0.4;
    w.bodies[paddle].set_linvel(Vector::new(speed, 0.0, 0.0), true);
    let frames = 30;
    for _ in 0..frames {
        water.step(&mut w.bodies, &w.colliders, &w.ip).unwrap();
        w.step();
    }
    let gained = momentum(&mut water) - before;
    // The paddle's swept volume times its speed: rho0 (wet area) (distance) v.
    let t = frames as f32 * w.ip.dt;
    let swept = (p.rest_density * (0.1 * 0.3) * speed * t * speed) as f64;
    eprintln!("water momentum gained {gained:.3} N s, swept-volume momentum {swept:.3} N s");
    assert!(
        gained >= 0.25 * swept,
        "the water gained {gained:.3} N s along the paddle's motion, want >= 25 % of {swept:.3}"
    );
}

fn a_stream_falling_off_centre_pushes_a_ball_away(solver: Solver) {
    let gpu = common::gpu();
    let mut w = World::new(Vector::new(0.0, -9.81, 0.0));
    w.colliders
        .insert(ColliderBuilder::cuboid(0.5, 0.05, 0.5).translation(Vector::new(0.3, -0.05, 0.2)));
    let r = 0.06;
    let ball = w.bodies.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(0.3, r, 0.2))
            .can_sleep(false),
    );
    w.colliders
        .insert_with_parent(ColliderBuilder::ball(r).density(300.0), ball, &mut w.bodies);
    let p = FluidParams {
        solver,
        domain: Domain::new(Vec3::ZERO, Vec3::new(0.6, 0.4, 0.4)),
        capacity: 4000,
        ..Default::default()
    };
    let cp = CouplingParams {
        resolution: [192, 128],
        readback: Readback::Sync,
        ..Default::default()
    };
    let mut water = WaterWorld::new(&gpu, p, cp).unwrap();
    // A 3 x 3 stream at 1.5 m/s, centred 2/3 of a radius to the ball's -x side.
    let s = p.spacing;
    let x0 = w.bodies[ball].translation().x;
    for _ in 0..30 {
        let pos: Vec<Vec3> = (0..9)
            .map(|k| {
                Vec3::new(
                    x0 - 2.0 * r / 3.0 + (k % 3) as f32 * s - s,
                    0.3,
                    0.2 + (k / 3) as f32 * s - s,
                )
            })
            .collect();
        water
            .fluid
            .spawn(&pos, &vec![Vec3::new(0.0, -1.5, 0.0); pos.len()])
            .unwrap();
        water.step(&mut w.bodies, &w.colliders, &w.ip).unwrap();
        w.step();
    }
    let dx = w.bodies[ball].translation().x - x0;
    eprintln!("ball moved {dx:.4} m along x");
    assert!(
        dx > 0.005,
        "the ball moved {dx:.4} m along x, want it pushed away from the stream (+x)"
    );
}

fn body_buffers_grow_past_their_first_capacity(solver: Solver) {
    let gpu = common::gpu();
    let mut w = World::new(Vector::ZERO);
    // Five free boxes, buffers made for two: every box must still be pushed by the rain.
    let boxes: Vec<_> = (0..5)
        .map(|k| {
            let b = w.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .translation(Vector::new(0.1 + 0.15 * k as f32, 0.2, 0.2))
                    .can_sleep(false),
            );
            w.colliders.insert_with_parent(
                ColliderBuilder::cuboid(0.05, 0.05, 0.05).density(300.0),
                b,
                &mut w.bodies,
            );
            b
        })
        .collect();
    let p = FluidParams {
        solver,
        gravity: Vec3::ZERO,
        domain: Domain::new(Vec3::ZERO, Vec3::new(0.8, 0.5, 0.4)),
        capacity: 2000,
        ..Default::default()
    };
    let cp = CouplingParams {
        resolution: [128, 64],
        readback: Readback::Sync,
        max_bodies: 2,
        ..Default::default()
    };
    let mut water = WaterWorld::new(&gpu, p, cp).unwrap();
    let mut pos = Vec::new();
    for &b in &boxes {
        let c = w.bodies[b].translation();
        for i in 0..4 {
            for j in 0..4 {
                pos.push(Vec3::new(
                    c.x - 0.03 + 0.02 * i as f32,
                    0.35,
                    c.z - 0.03 + 0.02 * j as f32,
                ));
            }
        }
    }
    water
        .fluid
        .spawn(&pos, &vec![Vec3::new(0.0, -2.0, 0.0); pos.len()])
        .unwrap();
    for _ in 0..10 {
        water.step(&mut w.bodies, &w.colliders, &w.ip).unwrap();
        w.step();
    }
    assert!(water.gpu_bodies().capacity() >= 5);
    for (k, &b) in boxes.iter().enumerate() {
        let v = w.bodies[b].linvel();
        assert!(v.y < -0.01, "box {k} was not pushed down: {v}");
    }
}

fn growing_body_buffers_keep_the_shares_the_water_owes(solver: Solver) {
    // A body keeps its id through a growth of the body buffers, so it keeps its water share
    // (what the water still owes it, `WaterShare`); the new ids start at FULL. Random shares
    // for the first two bodies, then three bodies more than the buffers hold.
    let gpu = common::gpu();
    let mut r = common::rng("growing_body_buffers_keep_the_shares_the_water_owes");
    let mut w = World::new(Vector::ZERO);
    let add_box = |w: &mut World, k: usize| {
        let b = w
            .bodies
            .insert(RigidBodyBuilder::dynamic().translation(Vector::new(
                0.1 + 0.12 * k as f32,
                0.2,
                0.2,
            )));
        w.colliders
            .insert_with_parent(ColliderBuilder::cuboid(0.04, 0.04, 0.04), b, &mut w.bodies);
    };
    let p = FluidParams {
        solver,
        domain: Domain::new(Vec3::ZERO, Vec3::new(0.8, 0.5, 0.4)),
        capacity: 500,
        ..Default::default()
    };
    let cp = CouplingParams {
        resolution: [64, 32],
        readback: Readback::Sync,
        max_bodies: 2,
        ..Default::default()
    };
    let mut water = WaterWorld::new(&gpu, p, cp).unwrap();
    for k in 0..2 {
        add_box(&mut w, k);
    }
    water.rasterize(&w.bodies, &w.colliders).unwrap();
    assert_eq!(water.gpu_bodies().capacity(), 2);
    let owed = common::bodies::random_shares(&mut r, 2);
    water.gpu_bodies().upload_shares(&gpu, &owed);
    for k in 2..5 {
        add_box(&mut w, k);
    }
    water.rasterize(&w.bodies, &w.colliders).unwrap();
    let kept = water.gpu_bodies().read_shares(&gpu).unwrap();
    assert!(kept.len() >= 5, "the buffers hold {} bodies", kept.len());
    assert_eq!(&kept[..2], &owed[..], "the first two bodies' shares");
    for (id, s) in kept.iter().enumerate().skip(2) {
        assert_eq!(*s, WaterShare::FULL, "body {id} starts at FULL");
    }
}

common::both_solvers!(
    growing_body_buffers_keep_the_shares_the_water_owes,
    momentum_is_conserved_through_a_collision_with_a_free_body,
    momentum_is_kept_by_a_free_body_met_from_above,
    a_removed_body_leaves_the_heightmap_next_frame,
    rain_on_solids_and_a_moving_box_leaves_no_particle_inside,
    a_kinematic_paddle_pushes_the_water_along,
    a_stream_falling_off_centre_pushes_a_ball_away,
    body_buffers_grow_past_their_first_capacity,
);

/// `WaterWorld::last_timings`: every stage of a frame with a body in the water is timed, and
/// the stages add up to no more than the call took.
#[test]
fn a_frame_reports_where_its_cpu_time_went() {
    // A context of its own: the shared one's poll time counts the other tests' polls too
    // (they run in parallel), which made `polls` exceed this call's stages.
    common::gpu();
    let gpu = cascata::Gpu::new().unwrap();
    let mut w = World::new(Vector::new(0.0, -9.81, 0.0));
    let body = w.bodies.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(0.2, 0.1, 0.2))
            .can_sleep(false),
    );
    w.colliders
        .insert_with_parent(ColliderBuilder::ball(0.05), body, &mut w.bodies);
    let p = FluidParams {
        domain: Domain::new(Vec3::ZERO, Vec3::new(0.4, 0.3, 0.4)),
        capacity: 1000,
        ..Default::default()
    };
    let cp = CouplingParams {
        resolution: [64, 64],
        ..Default::default()
    };
    let mut water = WaterWorld::new(&gpu, p, cp).unwrap();
    water
        .fluid
        .spawn_block(Vec3::splat(0.02), [10, 5, 10])
        .unwrap();
    assert_eq!(water.last_timings().total(), std::time::Duration::ZERO);
    for _ in 0..3 {
        let t = std::time::Instant::now();
        water.step(&mut w.bodies, &w.colliders, &w.ip).unwrap();
        let call = t.elapsed();
        w.step();
        let s = water.last_timings();
        assert!(s.total() <= call, "stages {s:?} past the call's {call:?}");
        // The polls are part of the stages (the call polls at least once, for the sums).
        assert!(
            s.polls > std::time::Duration::ZERO && s.polls <= s.total(),
            "polls {s:?}"
        );
        for (name, d) in [
            ("impulses in", s.impulses_in),
            ("answers in", s.answers_in),
            ("bodies to GPU", s.bodies_to_gpu),
            ("begin", s.begin),
            ("raster", s.raster),
            ("stages", s.stages),
            ("submit", s.submit),
        ] {
            assert!(d > std::time::Duration::ZERO, "{name} not timed: {s:?}");
        }
    }
}
