//! Deterministic on one GPU: the same coupled scene run twice in one process gives
//! bit-identical particles and bodies (whose states integrate the water's impulses).

mod common;
use cascata::coupling::{CouplingParams, Readback, WaterWorld};
use cascata::{Domain, FluidParams, Particles, Solver};
use common::world::World;
use glam::Vec3;
use rapier3d::prelude::*;

/// Water in a basin with a fixed ramp, a box and a ball dropped in; after `frames` frames:
/// the particles and each body's (translation, rotation, linvel, angvel) as raw bits.
fn run(solver: Solver, frames: u32) -> (Particles, Vec<Vec<u32>>) {
    run_on(&common::gpu(), solver, frames, Readback::Sync)
}

fn run_on(
    gpu: &cascata::Gpu,
    solver: Solver,
    frames: u32,
    readback: Readback,
) -> (Particles, Vec<Vec<u32>>) {
    let mut w = World::new(Vector::new(0.0, -9.81, 0.0));
    w.colliders.insert(
        ColliderBuilder::cuboid(0.12, 0.02, 0.1)
            .translation(Vector::new(0.35, 0.06, 0.25))
            .rotation(Vector::new(0.0, 0.0, 0.3)),
    );
    for (shape, at) in [
        (
            SharedShape::cuboid(0.06, 0.03, 0.05),
            Vector::new(0.15, 0.3, 0.2),
        ),
        (SharedShape::ball(0.05), Vector::new(0.3, 0.32, 0.3)),
    ] {
        let b = w.bodies.insert(RigidBodyBuilder::dynamic().translation(at));
        w.colliders.insert_with_parent(
            ColliderBuilder::new(shape).density(600.0),
            b,
            &mut w.bodies,
        );
    }
    let p = FluidParams {
        solver,
        domain: Domain::new(Vec3::ZERO, Vec3::new(0.5, 0.4, 0.5)),
        capacity: 1200,
        ..Default::default()
    };
    let cp = CouplingParams {
        resolution: [64, 64],
        readback,
        ..Default::default()
    };
    let mut water = WaterWorld::new(gpu, p, cp).unwrap();
    water
        .fluid
        .spawn_block(Vec3::new(0.02, 0.0, 0.02), [12, 7, 12])
        .unwrap();
    for _ in 0..frames {
        water.step(&mut w.bodies, &w.colliders, &w.ip).unwrap();
        w.step();
    }
    let bodies = w
        .bodies
        .iter()
        .map(|(_, rb)| {
            let q = rb.rotation();
            [
                rb.translation().to_array(),
                [q.x, q.y, q.z],
                rb.linvel().to_array(),
                rb.angvel().to_array(),
            ]
            .concat()
            .iter()
            .map(|x| x.to_bits())
            .collect()
        })
        .collect();
    (water.fluid.particles().unwrap(), bodies)
}

fn bits(v: &[Vec3]) -> Vec<[u32; 3]> {
    v.iter()
        .map(|x| [x.x.to_bits(), x.y.to_bits(), x.z.to_bits()])
        .collect()
}

fn same_scene_twice_is_bit_identical(solver: Solver) {
    let frames = match solver {
        Solver::Pbf(_) => 100,
        // 60 substeps a frame: 20 frames are over a thousand substeps.
        Solver::Wcsph => 20,
    };
    let a = run(solver, frames);
    let b = run(solver, frames);
    assert_same(&a, &b);
}

/// Two runs' particles and bodies bit for bit, and the water did something: the bodies moved.
fn assert_same((a, ab): &(Particles, Vec<Vec<u32>>), (b, bb): &(Particles, Vec<Vec<u32>>)) {
    assert_eq!(a.len(), b.len());
    assert_eq!(a.ids, b.ids);
    assert!(bits(&a.positions) == bits(&b.positions), "positions differ");
    assert!(
        bits(&a.velocities) == bits(&b.velocities),
        "velocities differ"
    );
    assert_eq!(ab, bb, "body states differ");
    assert!(ab.iter().any(|s| s[7] != 0), "the bodies never moved");
}

common::both_solvers!(same_scene_twice_is_bit_identical);

/// The frames handed to the submit thread (`Gpu::submit_later`) run exactly as frames
/// submitted on the caller's thread: the writes of each frame land after the one before, the
/// read-backs come back in the same frames. The scene with the asynchronous read-back (the
/// game's set-up: impulses and answers a frame late), on a device of its own so that no other
/// test's frames share its submit thread; both runs must also move the bodies.
#[test]
fn the_submit_thread_changes_no_bit() {
    let gpu = cascata::Gpu::new().unwrap();
    let solver = Solver::Pbf(Default::default());
    let a = run_on(&gpu, solver, 60, Readback::Async);
    gpu.set_submit_thread(false);
    let b = run_on(&gpu, solver, 60, Readback::Async);
    assert_same(&a, &b);
}
