//! Water queries: the GPU pass against its CPU twins on random input, a resting pool's depth
//! and surface, a body of known volume's submerged fraction, enter and leave events.

mod common;

use cascata::coupling::{CouplingParams, Readback, WaterEvent, WaterWorld};
use cascata::fluid::Stage;
use cascata::queries::{WaterAnswer, WaterQuery, column, point};
use cascata::{FluidParams, GpuFluid, PbfParams, Solver};
use common::{box_params, gpu, rng};
use glam::{Vec2, Vec3, Vec3Swizzles};
use rand::Rng;
use rapier3d::prelude::*;

/// Column and point queries on random particles against `queries::column` / `point`, with
/// the grid and densities of one fixed frame. Column answers are exact (the same particles,
/// max/min of the same floats; particles within 1e-4 m of a column's radius are kept out of
/// the input so that rounding cannot decide); point answers within 1e-4 relative (f32 sums in
/// a different order over at most ~60 terms).
#[test]
fn queries_match_cpu_twins() {
    let mut r = rng("queries_match_cpu_twins");
    let g = gpu();
    let p = box_params(Vec3::new(0.4, 0.3, 0.3), 4096);
    let mut fluid = GpuFluid::new(&g, p).unwrap();
    let queries: Vec<WaterQuery> = (0..24)
        .map(|i| {
            let x = common::random_points(&mut r, 1, Vec3::splat(0.01), p.domain.max - 0.01)[0];
            if i % 2 == 0 {
                WaterQuery::Column { x: x.x, z: x.z }
            } else {
                WaterQuery::Point(x)
            }
        })
        .collect();
    let rc = 0.5 * p.h;
    let near_edge = |x: Vec3| {
        queries.iter().any(|q| match q {
            WaterQuery::Column { x: qx, z: qz } => {
                ((x.xz() - Vec2::new(*qx, *qz)).length() - rc).abs() < 1e-4
            }
            _ => false,
        })
    };
    let mut pos = common::jittered_block(&mut r, Vec3::splat(0.01), [16, 8, 12], p.spacing, 0.3);
    pos.extend(common::random_points(&mut r, 600, Vec3::ZERO, p.domain.max));
    pos.retain(|x| !near_edge(*x) && p.domain.contains(*x));
    let vel = common::random_velocities(&mut r, pos.len(), 1.5);
    fluid.spawn(&pos, &vel).unwrap();
    fluid.set_queries(&queries).unwrap();
    fluid
        .debug_stages(1e-4, &[Stage::Grid, Stage::Density, Stage::Queries])
        .unwrap();
    let parts = fluid.particles().unwrap();
    let got = fluid.answers_sync().unwrap().expect("answers").clone();
    assert_eq!(got.answers.len(), queries.len());
    for (q, a) in queries.iter().zip(&got.answers) {
        let want = match *q {
            WaterQuery::Column { x, z } => column(&parts.positions, &p, x, z),
            WaterQuery::Point(x) => {
                point(&parts.positions, &parts.velocities, &parts.densities, &p, x)
            }
        };
        match (want, *a) {
            (WaterAnswer::Dry, WaterAnswer::Dry) => {}
            (
                WaterAnswer::Column {
                    surface: s0,
                    depth: d0,
                    particles: n0,
                },
                WaterAnswer::Column {
                    surface,
                    depth,
                    particles,
                },
            ) => {
                assert_eq!(n0, particles, "{q:?}");
                assert!(
                    (s0 - surface).abs() < 1e-5 && (d0 - depth).abs() < 1e-5,
                    "{q:?}: {want:?} vs {a:?}"
                );
            }
            (
                WaterAnswer::Point {
                    fraction: f0,
                    velocity: v0,
                },
                WaterAnswer::Point { fraction, velocity },
            ) => {
                assert!(
                    (f0 - fraction).abs() <= 1e-4 * f0.max(1e-3),
                    "{q:?}: {f0} vs {fraction}"
                );
                // The velocity is sum (m/rho) v W / phi: compared as phi v, which stays well
                // conditioned where phi is tiny (a point whose only neighbours lie near r = h,
                // where W ~ (h^2 - r^2)^3 leaves the ratio to the rounding), within the
                // tolerance of phi times |v| plus that of phi v itself.
                let (m0, m) = (f0 * v0, fraction * velocity);
                let tol = 1e-4 * f0.max(1e-3) * v0.length().max(1.0);
                assert!(
                    (m0 - m).length() <= 2.0 * tol,
                    "{q:?}: {v0} vs {velocity} (phi {f0} vs {fraction})"
                );
            }
            _ => panic!("{q:?}: CPU {want:?}, GPU {a:?}"),
        }
    }
}

fn pool_world(depth: u32) -> (WaterWorld, FluidParams) {
    let p = FluidParams {
        capacity: 12_000,
        solver: Solver::Pbf(PbfParams::default()),
        ..box_params(Vec3::new(0.4, 0.4, 0.4), 0)
    };
    let mut w = WaterWorld::new(
        &gpu(),
        p,
        CouplingParams {
            resolution: [128, 128],
            readback: Readback::Sync,
            ..Default::default()
        },
    )
    .unwrap();
    w.fluid.spawn_block(Vec3::ZERO, [20, depth, 20]).unwrap();
    (w, p)
}

/// A resting pool: column queries away from the walls read its surface and depth within
/// s / 2 plus the solver's compression (PBF's settled column is up to 4.5 % short), point
/// queries inside read a volume fraction near 1 and a velocity near 0: the water at rest keeps
/// a jitter, which a point's answer reads as 0.013-0.050 m/s frame by frame (36 frames from
/// 1 to 2.5 s measured, with the list sweeps' both spreads), so each of ten frames' answers
/// under 0.08 m/s and their mean vector under 0.03.
#[test]
fn resting_pool_depth_and_surface() {
    let mut r = rng("resting_pool_depth_and_surface");
    let (mut w, p) = pool_world(9);
    let mut world = common::world::World::new(Vector::new(0.0, -9.81, 0.0));
    let qs: Vec<WaterQuery> = (0..6)
        .map(|_| WaterQuery::Column {
            x: r.random_range(0.1..0.3),
            z: r.random_range(0.1..0.3),
        })
        .chain([WaterQuery::Point(Vec3::new(0.2, 0.08, 0.2))])
        .collect();
    w.set_queries(&qs).unwrap();
    for _ in 0..90 {
        w.step(&mut world.bodies, &world.colliders, &world.ip)
            .unwrap();
        world.step();
    }
    let mut velocities = Vec::new();
    let a = loop {
        w.fluid.wait().unwrap();
        w.step(&mut world.bodies, &world.colliders, &world.ip)
            .unwrap();
        world.step();
        w.fluid.wait().unwrap();
        let a = w.answers().unwrap().expect("answers");
        if let WaterAnswer::Point { velocity, .. } = a.answers[6] {
            assert!(velocity.length() < 0.08, "velocity {velocity}");
            velocities.push(velocity);
        }
        if velocities.len() == 10 {
            break a;
        }
    };
    let h = 9.0 * p.spacing;
    let tol = 0.5 * p.spacing + 0.045 * h;
    for ans in &a.answers[..6] {
        let WaterAnswer::Column { surface, depth, .. } = *ans else {
            panic!("dry column in a pool: {ans:?}");
        };
        assert!((surface - h).abs() < tol, "surface {surface} vs {h}");
        assert!((depth - h).abs() < tol, "depth {depth} vs {h}");
    }
    let WaterAnswer::Point { fraction, .. } = a.answers[6] else {
        panic!("{:?}", a.answers[6]);
    };
    assert!((fraction - 1.0).abs() < 0.15, "fraction {fraction}");
    let mean = velocities.iter().sum::<Vec3>() / velocities.len() as f32;
    assert!(mean.length() < 0.03, "mean velocity {mean}");
}

/// A kinematic box of known volume held across the surface of a resting pool: its submerged
/// fraction is the share of its height below the pool's surface, within (s / 2 + the
/// compression allowance) / its height + 0.05 (the water it displaces raises the level beside
/// it); lowered from above it enters the water, and its water force points up.
#[test]
fn body_of_known_volume_submerged_fraction() {
    let mut r = rng("body_of_known_volume_submerged_fraction");
    let (mut w, p) = pool_world(9);
    let mut world = common::world::World::new(Vector::new(0.0, -9.81, 0.0));
    let h = 9.0 * p.spacing;
    let half = 0.06f32;
    let frac = r.random_range(0.3..0.7f32);
    let y = h - 2.0 * half * frac + half;
    let body = world.bodies.insert(
        RigidBodyBuilder::kinematic_position_based().translation(Vector::new(0.2, 0.35, 0.2)),
    );
    world.colliders.insert_with_parent(
        ColliderBuilder::cuboid(0.05, half, 0.05),
        body,
        &mut world.bodies,
    );
    let mut events = Vec::new();
    for f in 0..120 {
        let t = (f as f32 / 40.0).min(1.0);
        let target = Vector::new(0.2, 0.35 + (y - 0.35) * t, 0.2);
        world.bodies[body].set_next_kinematic_translation(target);
        w.step(&mut world.bodies, &world.colliders, &world.ip)
            .unwrap();
        world.step();
        events.extend(w.water_events());
    }
    let bw = w.body_water(body).expect("water data for the box");
    let tol = (0.5 * p.spacing + 0.045 * h) / (2.0 * half) + 0.05;
    eprintln!("set {frac}, measured {bw:?}");
    assert!(
        (bw.submerged - frac).abs() < tol,
        "{} vs {frac} (tol {tol})",
        bw.submerged
    );
    // Ripples at the moment of entry may flicker it; it must enter first and end inside.
    assert_eq!(
        events.first(),
        Some(&WaterEvent::Entered(body)),
        "{events:?}"
    );
    assert_eq!(
        events.last(),
        Some(&WaterEvent::Entered(body)),
        "{events:?}"
    );
    assert!(bw.force.y > 0.0, "{bw:?}");
}
