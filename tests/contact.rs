//! Contact pass against its CPU twin, and no particle left inside a solid.

mod common;
use cascata::coupling::contact::*;
use cascata::coupling::gpu_bodies::{BodyBuffers, BodyGpu};
use cascata::fluid::Stage;
use cascata::heightmap::Layers;
use cascata::{Domain, FluidParams, GpuFluid, Solver};
use glam::{Quat, Vec3};
use rand::Rng;
use rapier3d::prelude::*;

fn contact_matches_cpu_and_leaves_no_particle_inside(solver: Solver) {
    let gpu = common::gpu();
    let mut r = common::rng("contact_matches_cpu_and_leaves_no_particle_inside");
    let domain = Domain::new(Vec3::ZERO, Vec3::new(1.0, 0.8, 1.0));
    // A rotated fixed box, a fixed ball, a trimesh ramp, a moving (dynamic) box and a moving
    // ball over it in the same column (drawn into a second moving slot).
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    let rot = Quat::from_euler(
        glam::EulerRot::XYZ,
        r.random_range(-0.6..0.6),
        r.random_range(-3.0..3.0),
        r.random_range(-0.6..0.6),
    );
    let b = bodies
        .insert(RigidBodyBuilder::fixed().pose(Pose::from_parts(Vector::new(0.3, 0.15, 0.3), rot)));
    colliders.insert_with_parent(ColliderBuilder::cuboid(0.12, 0.08, 0.1), b, &mut bodies);
    let b = bodies.insert(RigidBodyBuilder::fixed().translation(Vector::new(0.7, 0.1, 0.3)));
    colliders.insert_with_parent(ColliderBuilder::ball(0.12), b, &mut bodies);
    colliders.insert(
        ColliderBuilder::trimesh(
            vec![
                Vector::new(0.05, 0.0, 0.6),
                Vector::new(0.5, 0.25, 0.6),
                Vector::new(0.5, 0.25, 0.95),
                Vector::new(0.05, 0.0, 0.95),
            ],
            vec![[0, 1, 2], [0, 2, 3]],
        )
        .unwrap(),
    );
    let moving =
        bodies.insert(RigidBodyBuilder::dynamic().translation(Vector::new(0.75, 0.3, 0.75)));
    colliders.insert_with_parent(ColliderBuilder::cuboid(0.1, 0.05, 0.1), moving, &mut bodies);
    let over = bodies.insert(RigidBodyBuilder::dynamic().translation(Vector::new(
        0.75 + r.random_range(-0.05..0.05),
        0.47,
        0.75 + r.random_range(-0.05..0.05),
    )));
    colliders.insert_with_parent(ColliderBuilder::ball(0.08), over, &mut bodies);
    let drawn = common::heightmap::draw(&gpu, &bodies, &colliders, domain, [128, 128]);
    // Particles raining down everywhere, fast enough to cross surfaces in one substep.
    let p = FluidParams {
        solver,
        domain,
        capacity: 3000,
        ..Default::default()
    };
    let mut f = GpuFluid::new(&gpu, p).unwrap();
    let pos = common::random_points(
        &mut r,
        3000,
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, 0.5, 1.0),
    );
    let vel: Vec<Vec3> = (0..3000)
        .map(|_| {
            Vec3::new(
                r.random_range(-1.0..1.0),
                r.random_range(-6.0..0.0),
                r.random_range(-1.0..1.0),
            )
        })
        .collect();
    f.spawn(&pos, &vel).unwrap();
    let settings = ContactSettings {
        restitution: r.random_range(0.0..1.0),
        ..Default::default()
    };
    let body_vel = |rb: &RigidBody| {
        if rb.is_fixed() {
            (Vec3::ZERO, Vec3::ZERO)
        } else {
            (Vec3::new(0.5, 1.0, -0.3), Vec3::new(0.0, 2.0, 1.0))
        }
    };
    let run = contact_once(
        &gpu,
        &mut f,
        &bodies,
        &drawn,
        &settings,
        body_vel,
        &[Stage::Grid, Stage::Density, Stage::Forces, Stage::Integrate],
    );
    assert!(
        run.hits > 100,
        "only {} particles reached a solid",
        run.hits
    );
}

/// One contact pass over the fluid `f` (its particles spawned, bodies moving at `body_vel`),
/// against the CPU twin: every particle ends outside the solids, 99.5 % agree with the twin
/// (f32 rounding can flip a bisection step right at the surface), and the impulse sums agree
/// within 2 %.
fn contact_once(
    gpu: &cascata::Gpu,
    f: &mut GpuFluid,
    bodies: &RigidBodySet,
    drawn: &common::heightmap::Drawn,
    settings: &ContactSettings,
    body_vel: impl Fn(&RigidBody) -> (Vec3, Vec3),
    stages: &[Stage],
) -> ContactRun {
    let p = *f.params();
    let (raster, spec, table) = (&drawn.raster, &drawn.spec, &drawn.table);
    let gpu_bodies = BodyBuffers::new(f, raster, settings, table.len() as u32).unwrap();
    let pass = ContactPass::new(f, raster, &gpu_bodies);
    let body_data: Vec<BodyGpu> = table
        .handles()
        .iter()
        .map(|&h| {
            let rb = &bodies[h];
            let (lv, av) = body_vel(rb);
            BodyGpu {
                linvel: lv.extend(0.0).into(),
                angvel: av.extend(0.0).into(),
                com: rb.center_of_mass().extend(0.0).into(),
                // The water a body meets takes its share of the body's weight.
                gravity: [0.0, -9.81, 0.0, 0.0],
                ..Default::default()
            }
        })
        .collect();
    gpu_bodies.upload(&mut &*gpu, &body_data);
    let dt = 4e-3;
    f.debug_stages(dt, stages).unwrap();
    let before = f.debug_read().unwrap();
    common::once(f, dt, |f, frame| {
        pass.resolve_contacts(frame, f, raster, &gpu_bodies)
    });
    let after = f.debug_read().unwrap();
    let [ground, top, bottom] = common::heightmap::read(raster);
    let layers = Layers {
        spec,
        ground: &ground,
        top: &top,
        bottom: &bottom,
        bodies: &body_data,
        radius: gpu_bodies.params().radius,
    };
    let mut imp = vec![[0.0f64; 6]; table.len()];
    // Both solvers' substeps end with the same contact (the PBF one after its velocity update).
    let v3 = |a: &[f32; 4]| Vec3::new(a[0], a[1], a[2]);
    let mut run = ContactRun::default();
    let mut close = 0;
    for i in 0..before.count as usize {
        let (b, v) = (v3(&before.pos[i]), v3(&before.vel[i]));
        if layers.solid_at(b) != 0 {
            run.hits += 1;
        }
        let moved = Moved {
            prev: v3(&before.prev[i]),
            pos: b,
            vel: v,
            dt,
        };
        let (d, v1) = contact_cpu(&layers, settings, &p, &body_data, &[], moved, &mut imp);
        let (gd, gv) = (v3(&after.pos[i]), v3(&after.vel[i]));
        assert_eq!(
            layers.solid_at(gd),
            0,
            "particle {i} left inside a solid at {gd}"
        );
        assert!(
            p.domain.contains(gd),
            "particle {i} pushed out of the domain to {gd}"
        );
        if (gd - d).length() < 1e-5 && (gv - v1).length() < 1e-4 * (1.0 + v1.length()) {
            close += 1;
        }
        run.moves.push((moved.prev, b, d, v1));
    }
    assert!(
        close as f64 >= 0.995 * before.count as f64,
        "{close} of {} particles agree",
        before.count
    );
    let gpu_imp = gpu_bodies.read_impulses(gpu).unwrap();
    let scale: f64 = imp.iter().flatten().map(|x| x.abs()).sum();
    let diff: f64 = imp
        .iter()
        .flatten()
        .zip(gpu_imp.iter().flatten())
        .map(|(a, b)| (a - b).abs())
        .sum();
    assert!(
        scale > 0.0 && diff <= 0.02 * scale,
        "impulse sums differ by {diff} of {scale}"
    );
    run
}

/// What a contact pass did: particles inside a solid before it, and per particle (A, B, the
/// CPU twin's new position and velocity).
#[derive(Default)]
struct ContactRun {
    hits: usize,
    moves: Vec<(Vec3, Vec3, Vec3, Vec3)>,
}

fn water_caught_under_a_resting_body_is_squeezed_out_sideways(solver: Solver) {
    // A moving box sunk 5 mm into the domain's floor and one sunk 2 mm into a fixed slab (the
    // ground), each turned at random about y, with particles inside their lowest 30 %: the
    // bottom is the nearer face, but under it is the floor or the ground, so each particle
    // goes sideways, level, to the nearest free column (within 0.085 m here, under the
    // search's 32 texels = 0.25 m).
    let gpu = common::gpu();
    let mut r = common::rng("water_caught_under_a_resting_body_is_squeezed_out_sideways");
    let domain = Domain::new(Vec3::ZERO, Vec3::new(1.0, 0.6, 1.0));
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    let (hx, hy, hz) = (0.06, 0.05, 0.05);
    colliders
        .insert(ColliderBuilder::cuboid(0.15, 0.05, 0.15).translation(Vector::new(0.7, 0.05, 0.7)));
    let mut lows = Vec::new();
    for (c, bottom) in [
        (Vec3::new(0.3, 0.0, 0.3), -0.005),
        (Vec3::new(0.7, 0.1, 0.7), 0.098),
    ] {
        let rot = Quat::from_rotation_y(r.random_range(-3.1..3.1));
        let b = bodies.insert(
            RigidBodyBuilder::dynamic()
                .pose(Pose::from_parts(Vector::new(c.x, bottom + hy, c.z), rot)),
        );
        colliders.insert_with_parent(ColliderBuilder::cuboid(hx, hy, hz), b, &mut bodies);
        lows.push((c, rot, bottom, c.y.max(0.0) + 0.001));
    }
    let drawn = common::heightmap::draw(&gpu, &bodies, &colliders, domain, [128, 128]);
    let mut pos = Vec::new();
    for &(c, rot, bottom, above) in &lows {
        for _ in 0..400 {
            // Inside the box, 1 cm from its sides (clear of the texels its edge cuts).
            let q = Vec3::new(
                r.random_range(-hx + 0.01..hx - 0.01),
                0.0,
                r.random_range(-hz + 0.01..hz - 0.01),
            );
            let y = r.random_range(above..bottom + 0.6 * hy);
            pos.push(Vec3::new(c.x, y, c.z) + rot * q);
        }
    }
    let p = FluidParams {
        solver,
        domain,
        capacity: pos.len() as u32,
        ..Default::default()
    };
    let mut f = GpuFluid::new(&gpu, p).unwrap();
    f.spawn(&pos, &vec![Vec3::ZERO; pos.len()]).unwrap();
    let settings = ContactSettings::default();
    let run = contact_once(
        &gpu,
        &mut f,
        &bodies,
        &drawn,
        &settings,
        |_| (Vec3::new(0.3, -0.2, 0.1), Vec3::ZERO),
        // Packed far denser than water: integrated under gravity alone, so that A and B both
        // stay inside.
        &[Stage::Grid, Stage::Integrate],
    );
    assert_eq!(run.hits, 800, "particles inside a box");
    for (_, b, d, _) in &run.moves {
        assert!(
            (d.y - b.y).abs() < 1e-6 && (d - *b).length() > 1e-4,
            "particle at {b} went to {d}, not sideways"
        );
    }
}

/// Water without gravity (integrate moves each particle along its velocity alone) of the
/// given particles, integrated once and then through one contact pass with still `bodies`
/// (`contact_once`, against the CPU twin).
#[allow(clippy::too_many_arguments)]
fn thrown_at_still_bodies(
    gpu: &cascata::Gpu,
    solver: Solver,
    domain: Domain,
    pos: &[Vec3],
    vel: &[Vec3],
    bodies: &RigidBodySet,
    drawn: &common::heightmap::Drawn,
    settings: &ContactSettings,
) -> ContactRun {
    let p = FluidParams {
        solver,
        domain,
        capacity: pos.len() as u32,
        gravity: Vec3::ZERO,
        ..Default::default()
    };
    let mut f = GpuFluid::new(gpu, p).unwrap();
    f.spawn(pos, vel).unwrap();
    contact_once(
        gpu,
        &mut f,
        bodies,
        drawn,
        settings,
        |_| (Vec3::ZERO, Vec3::ZERO),
        &[Stage::Grid, Stage::Integrate],
    )
}

fn water_reflected_off_a_body_beside_a_wall_stays_inside(solver: Solver) {
    // Water in the gap between a closed wall (x = 0) and a body's side, thrown into the body
    // deeper than the gap is wide: its reflection (restitution 0.8-1) would cross the wall, so
    // the pass leaves it at the wall plane (the walls' rule ran before it).
    let gpu = common::gpu();
    let mut r = common::rng("water_reflected_off_a_body_beside_a_wall_stays_inside");
    let domain = Domain::new(Vec3::ZERO, Vec3::new(1.0, 0.6, 1.0));
    let texel = 1.0 / 128.0;
    let gap = r.random_range(3.0..5.0) * texel;
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    let b =
        bodies.insert(RigidBodyBuilder::dynamic().translation(Vector::new(gap + 0.1, 0.3, 0.5)));
    colliders.insert_with_parent(ColliderBuilder::cuboid(0.1, 0.2, 0.15), b, &mut bodies);
    let drawn = common::heightmap::draw(&gpu, &bodies, &colliders, domain, [128, 128]);
    let dt = 4e-3;
    let (mut pos, mut vel) = (Vec::new(), Vec::new());
    for _ in 0..400 {
        // A in the free texels of the gap, B inside the body far enough behind its face that
        // the reflection crosses the wall wherever the texels put the face (within a texel of
        // x = gap: e (depth - texel) > gap + texel for e >= 0.8), at mid-height (its top and
        // bottom farther than the move).
        let a = Vec3::new(
            r.random_range(0.3 * texel..gap - 1.5 * texel),
            r.random_range(0.27..0.33),
            r.random_range(0.4..0.6),
        );
        let bx = gap + r.random_range(1.5 * gap + 3.0 * texel..2.0 * gap + 4.0 * texel);
        pos.push(a);
        vel.push(Vec3::new((bx - a.x) / dt, 0.0, 0.0));
    }
    let settings = ContactSettings {
        restitution: r.random_range(0.8..1.0),
        ..Default::default()
    };
    let run = thrown_at_still_bodies(&gpu, solver, domain, &pos, &vel, &bodies, &drawn, &settings);
    assert_eq!(run.hits, 400, "particles thrown into the body");
    let at_wall = run.moves.iter().filter(|(_, _, d, _)| d.x == 0.0).count();
    assert!(
        at_wall >= 360,
        "{at_wall} of 400 reflections held at the wall plane"
    );
}

fn water_held_in_a_wedge_under_a_body_keeps_no_speed_into_it(solver: Solver) {
    // A box tilted by 0.3-0.5 rad about a random level axis, its low edge 3 cm into the
    // domain's floor; water in the wedge between its bottom and the floor, moving level
    // towards the edge until it is inside the body where the bottom (less the particle radius)
    // is under the floor. The reflection off the bottom lands under the floor or inside the
    // bottom's texel steps, and no way out through the bottom is left, so many particles are
    // held at their crossing. A held particle did not go where it was heading: it must keep
    // no speed into the body along its path (else it keeps a speed it never spends, and the
    // pressure adds to it every substep: CI's soak saw water at 8.7 m/s stuck under a sunk
    // body, tests/drops.rs seed 88047905671703).
    let gpu = common::gpu();
    let mut r = common::rng("water_held_in_a_wedge_under_a_body_keeps_no_speed_into_it");
    let domain = Domain::new(Vec3::ZERO, Vec3::new(1.0, 0.6, 1.0));
    let texel = 1.0 / 128.0;
    let (hx, hy, hz) = (0.15, 0.04, 0.1);
    let (tilt, turn) = (r.random_range(0.3..0.5f32), r.random_range(-3.1..3.1f32));
    let rot = Quat::from_rotation_y(turn) * Quat::from_rotation_z(tilt);
    let sink = 0.03;
    let c = Vec3::new(0.5, -sink + hx * tilt.sin() + hy * tilt.cos(), 0.5);
    let radius = r.random_range(0.0..0.01);
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    let b = bodies.insert(RigidBodyBuilder::dynamic().pose(Pose::from_parts(c, rot)));
    colliders.insert_with_parent(ColliderBuilder::cuboid(hx, hy, hz), b, &mut bodies);
    let drawn = common::heightmap::draw(&gpu, &bodies, &colliders, domain, [128, 128]);
    let dt = 4e-3;
    let slope = tilt.tan();
    let towards_edge = Quat::from_rotation_y(turn) * Vec3::NEG_X;
    let (mut pos, mut vel) = (Vec::new(), Vec::new());
    for _ in 0..400 {
        // A below the bottom by delta (more than the bottom's texel steps, so A is free), at
        // height y; the bottom (less the radius) is at y + delta there, `dist` from the edge.
        let y = r.random_range(0.001..0.004);
        let delta = texel * (1.5 * slope + r.random_range(0.0..0.5));
        let dist = (y + delta + sink + radius) / slope;
        let on_bottom =
            c + rot * Vec3::new(-hx + dist / tilt.cos(), -hy, r.random_range(-0.08..0.08));
        let a = Vec3::new(on_bottom.x, y, on_bottom.z);
        // B: level towards the edge, to where the bottom less the radius is under the floor
        // by two texel steps, and still a texel inside the footprint.
        let far = (y + delta + 2.0 * slope * texel) / slope + r.random_range(0.0..1.0) * texel;
        let len = far.min(dist - texel);
        pos.push(a);
        vel.push(towards_edge * (len / dt));
    }
    let settings = ContactSettings {
        radius: Some(radius),
        ..Default::default()
    };
    let run = thrown_at_still_bodies(&gpu, solver, domain, &pos, &vel, &bodies, &drawn, &settings);
    assert!(run.hits >= 380, "only {} of 400 reached the body", run.hits);
    // Held: left on its path A -> B (at its crossing, or the skin off it).
    let mut held = 0;
    for &(a, b, d, v) in &run.moves {
        let u = (b - a).normalize();
        let t = (d - a).dot(u).clamp(0.0, (b - a).length());
        if (a + u * t - d).length() < 3.0 * settings.skin {
            held += 1;
            assert!(
                v.dot(u) <= 1e-4 * v.length(),
                "particle held at {d} (from {a} to {b}) keeps {:.3} m/s into the body",
                v.dot(u)
            );
        }
    }
    assert!(held >= 100, "only {held} of 400 held at their crossing");
}

common::both_solvers!(
    water_held_in_a_wedge_under_a_body_keeps_no_speed_into_it,
    contact_matches_cpu_and_leaves_no_particle_inside,
    water_caught_under_a_resting_body_is_squeezed_out_sideways,
    water_reflected_off_a_body_beside_a_wall_stays_inside,
);
