//! Input a game hands over that the water must survive: bodies with non-finite state, and the
//! time debt after a hitch.

mod common;
use cascata::coupling::{CouplingParams, Readback, WaterWorld};
use cascata::{Domain, FluidParams, GpuFluid, Solver};
use common::world::World;
use glam::Vec3;
use rapier3d::prelude::*;

fn bodies_with_non_finite_state_are_quarantined_and_the_water_stays_sound(solver: Solver) {
    let gpu = common::gpu();
    let mut w = World::new(Vector::new(0.0, -9.81, 0.0));
    let p = FluidParams {
        solver,
        domain: Domain::new(Vec3::ZERO, Vec3::new(0.6, 0.5, 0.6)),
        capacity: 3000,
        ..Default::default()
    };
    let cp = CouplingParams {
        resolution: [64, 64],
        readback: Readback::Async,
        ..Default::default()
    };
    let mut water = WaterWorld::new(&gpu, p, cp).unwrap();
    water
        .fluid
        .spawn_block(Vec3::splat(0.05), [20, 6, 20])
        .unwrap();
    let n = water.fluid.stats_sync().unwrap().alive;
    // A sound box in the water, and three bodies a game broke: a NaN position, a NaN
    // velocity, an infinite position. Each sits where the water is.
    let add = |w: &mut World, at: Vector| {
        let b = w
            .bodies
            .insert(RigidBodyBuilder::dynamic().translation(at).can_sleep(false));
        w.colliders.insert_with_parent(
            ColliderBuilder::cuboid(0.06, 0.04, 0.06).density(500.0),
            b,
            &mut w.bodies,
        );
        b
    };
    let sound = add(&mut w, Vector::new(0.2, 0.15, 0.2));
    let nan_pos = add(&mut w, Vector::new(0.4, 0.1, 0.4));
    let nan_vel = add(&mut w, Vector::new(0.4, 0.1, 0.2));
    let inf_pos = add(&mut w, Vector::new(0.2, 0.1, 0.4));
    // rapier's own step disables a body whose state is not finite; the water must not wait for
    // it (the game may step the water first, or pause the physics): here rapier is not stepped.
    for frame in 0..8 {
        w.bodies[nan_pos].set_translation(Vector::new(f32::NAN, 0.1, 0.4), false);
        w.bodies[nan_vel].set_linvel(Vector::new(0.0, f32::NAN, 0.0), false);
        w.bodies[inf_pos].set_translation(Vector::new(0.2, f32::INFINITY, 0.4), false);
        water.step(&mut w.bodies, &w.colliders, &w.ip).unwrap();
        let q = water.quarantined();
        assert_eq!(q.len(), 3, "frame {frame}: {q:?}");
        for b in [nan_pos, nan_vel, inf_pos] {
            assert!(q.contains(&b), "frame {frame}: {b:?} not quarantined");
        }
    }
    let stats = water.fluid.stats_sync().unwrap();
    assert_eq!(stats.alive, n, "particles lost: {stats:?}");
    assert_eq!(stats.removed_non_finite, 0, "{stats:?}");
    let ps = water.fluid.particles().unwrap();
    assert!(ps.positions.iter().all(|x| x.is_finite()));
    assert!(ps.velocities.iter().all(|v| v.is_finite()));
    // The sound body still meets the water, and nothing non-finite reached it.
    let rb = &w.bodies[sound];
    assert!(rb.translation().is_finite() && rb.linvel().is_finite());
    assert!(water.applied_batches() > 0);
    // Once finite again, a body comes back.
    w.bodies[nan_pos].set_translation(Vector::new(0.4, 0.1, 0.4), true);
    w.bodies[nan_vel].set_linvel(Vector::ZERO, true);
    w.bodies[inf_pos].set_translation(Vector::new(0.2, 0.1, 0.4), true);
    water.step(&mut w.bodies, &w.colliders, &w.ip).unwrap();
    assert!(water.quarantined().is_empty());
}

fn a_hitch_is_dropped_past_the_debt_cap_and_the_debt_can_be_cleared(solver: Solver) {
    let gpu = common::gpu();
    // A soft fluid (c = 10 m/s: about 21 substeps a frame) so a frame's substeps stay small.
    let p = FluidParams {
        solver,
        domain: Domain::new(Vec3::ZERO, Vec3::new(0.4, 0.4, 0.4)),
        capacity: 1000,
        stiffness: 100.0,
        viscosity: 5.0,
        max_substeps: 64,
        ..Default::default()
    };
    let mut f = GpuFluid::new(&gpu, p).unwrap();
    f.spawn_block(Vec3::splat(0.05), [8, 8, 8]).unwrap();
    let dt = 1.0 / 60.0;
    for _ in 0..3 {
        f.step(dt).unwrap();
    }
    let normal = f.planned_substeps(dt);
    assert!(normal < p.max_substeps, "{normal} substeps a frame already");
    // A 10 s hitch: that frame runs max_substeps and leaves at most max_time_debt owed.
    f.step(10.0).unwrap();
    let s = f.stats_sync().unwrap();
    assert!(
        s.time_debt > 0.0 && s.time_debt <= 10.0,
        "debt after the hitch: {}",
        s.time_debt
    );
    // The next frames pay at most the cap: within a few frames the substeps are back to normal.
    let mut frames_at_max = 0;
    for _ in 0..10 {
        if f.planned_substeps(dt) == p.max_substeps {
            frames_at_max += 1;
        }
        f.step(dt).unwrap();
        f.stats_sync().unwrap();
    }
    let s = f.stats_sync().unwrap();
    assert!(
        s.time_debt <= p.max_time_debt + 1e-6,
        "debt {} above the cap {}",
        s.time_debt,
        p.max_time_debt
    );
    // Without the cap the 10 s would be paid at 64 dt_sub - dt (about 0.035 s) a frame, for
    // hundreds of frames at the max; with 0.05 s it is paid in a few.
    let limit = (p.max_time_debt / dt).ceil() as u32 + 2;
    assert!(
        frames_at_max <= limit,
        "{frames_at_max} frames at max_substeps after the hitch (cap allows {limit})"
    );
    // Clearing drops what is owed at once.
    f.step(10.0).unwrap();
    f.clear_time_debt();
    assert_eq!(f.stats_sync().unwrap().time_debt, 0.0);
    assert!(f.planned_substeps(dt) < p.max_substeps);
    // The CPU twin caps the same way.
    // (The whole-solver CPU twin is of the Müller 2003 model; it refuses PBF by name.)
    if let Solver::Pbf(_) = p.solver {
        assert!(matches!(
            cascata::CpuFluid::new(p),
            Err(cascata::CascataError::Unsupported { .. })
        ));
    }
    let wcsph = FluidParams {
        solver: Solver::Wcsph,
        ..p
    };
    let mut c = cascata::CpuFluid::new(wcsph).unwrap();
    c.spawn_block(Vec3::splat(0.05), [4, 4, 4]).unwrap();
    c.step(10.0).unwrap();
    c.step(dt).unwrap();
    assert!(c.stats().time_debt <= p.max_time_debt + dt);
}

common::both_solvers!(
    bodies_with_non_finite_state_are_quarantined_and_the_water_stays_sound,
    a_hitch_is_dropped_past_the_debt_cap_and_the_debt_can_be_cleared,
);
