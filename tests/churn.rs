//! Bodies spawned and removed as a game's debris are: the coupling's body ids, GPU body slots
//! and read-back bytes stay as many as the bodies alive at once, and a body given an id that
//! another body had is held up by the water like any other.

mod common;
use cascata::coupling::{CouplingParams, WaterWorld};
use cascata::{Domain, FluidParams, Solver};
use common::world::World;
use glam::Vec3;
use rand::Rng;
use rapier3d::prelude::*;

fn churned_bodies_reuse_their_ids(solver: Solver) {
    let gpu = common::gpu();
    let mut r = common::rng("churned_bodies_reuse_their_ids");
    let mut w = World::new(Vector::new(0.0, -9.81, 0.0));
    let side = 0.5;
    common::world::basin(&mut w, side, 0.4);
    let s = 0.025;
    let layers = 5;
    let level = layers as f32 * s;
    let p = FluidParams {
        solver,
        spacing: s,
        h: 2.0 * s,
        domain: Domain::new(Vec3::ZERO, Vec3::new(side, 0.5, side)),
        capacity: 20 * 20 * layers,
        ..Default::default()
    };
    let cp = CouplingParams {
        resolution: [64, 64],
        max_bodies: 4,
        ..Default::default()
    };
    let mut water = WaterWorld::new(&gpu, p, cp).unwrap();
    water
        .fluid
        .spawn_block(Vec3::ZERO, [20, layers, 20])
        .unwrap();
    // Four spots over the water, 0.2 m apart (the boxes are 0.1 m wide): a new box goes to the
    // next spot, jittered, and at most three are alive, so they never land on each other.
    let spots = [(0.15, 0.15), (0.35, 0.15), (0.15, 0.35), (0.35, 0.35)];
    let (mut alive, mut made) = (std::collections::VecDeque::new(), 0);
    let half = 0.05;
    // The bottom of each box alive once the churn stops, averaged over the last 30 frames.
    let mut bottoms = std::collections::HashMap::new();
    for f in 0..150 {
        if f % 6 == 0 && f < 120 {
            if alive.len() == 3 {
                let old = alive.pop_front().unwrap();
                w.bodies.remove(
                    old,
                    &mut w.islands,
                    &mut w.colliders,
                    &mut w.joints,
                    &mut w.multibody,
                    true,
                );
            }
            let (x, z) = spots[made % 4];
            let j = Vec3::new(
                r.random_range(-0.02..0.02),
                0.0,
                r.random_range(-0.02..0.02),
            );
            let b = w.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .translation(Vector::new(x + j.x, level + 0.03 + half, z + j.z))
                    .can_sleep(false),
            );
            w.colliders.insert_with_parent(
                ColliderBuilder::cuboid(half, 0.5 * half, half).density(500.0),
                b,
                &mut w.bodies,
            );
            alive.push_back(b);
            made += 1;
        }
        water.step(&mut w.bodies, &w.colliders, &w.ip).unwrap();
        w.step();
        if f >= 120 {
            for &b in &alive {
                let y = w.bodies[b].translation().y - 0.5 * half;
                *bottoms.entry(b).or_insert(0.0) += y / 30.0;
            }
        }
    }
    // 20 bodies made, at most three alive, ids freed a frame after their bodies went: without
    // reuse the GPU's body slots grow to 32.
    let slots = water.gpu_bodies().capacity();
    eprintln!("{solver:?}: {made} bodies made, {slots} GPU body slots");
    assert_eq!(made, 20);
    assert!(
        slots <= 8,
        "{slots} body slots for at most 3 bodies at once"
    );
    // The last three (ids other bodies had) float: held off the floor by the water, not thrown
    // out (a box of 500 kg/m^3, 0.05 m high, floats with its bottom 0.025 m under the level;
    // without the water's push it would lie on the floor). Their mean over the last half
    // second: a box dropped 0.6 s before the end still bobs by a few centimetres under WCSPH.
    for b in alive {
        let bottom = bottoms[&b];
        eprintln!("mean bottom {bottom:.4} m (level {level:.4} m)");
        assert!(
            bottom > 2.0 * s && bottom < level + 0.05,
            "a box with a reused id: bottom at {bottom:.4} m, water level {level:.4} m"
        );
    }
    let st = water.fluid.stats_sync().unwrap();
    assert_eq!(st.alive, 20 * 20 * layers, "particles lost: {st:?}");
}

common::both_solvers!(churned_bodies_reuse_their_ids);
