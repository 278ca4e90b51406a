//! The frame loop with a raw rapier world (headless): a light box and a heavy ball dropped
//! into a basin of water, beside a fixed wedge (a ramp standing on the floor). Each frame `water.step(...)` uploads the bodies, rasterizes the heightmap,
//! steps the water and applies its impulses; then rapier's own pipeline steps. Prints the
//! bodies' positions.
//!
//! `cargo run --release --example raw_rapier -- [frames]`

use cascata::coupling::{CouplingParams, WaterWorld};
use cascata::{Domain, FluidParams, Gpu};
use glam::Vec3;
use rapier3d::prelude::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("info")).init();
    let frames: u32 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(120);
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    let light = bodies.insert(RigidBodyBuilder::dynamic().translation(Vector::new(0.3, 0.45, 0.3)));
    colliders.insert_with_parent(
        ColliderBuilder::cuboid(0.1, 0.04, 0.1).density(500.0),
        light,
        &mut bodies,
    );
    let heavy = bodies.insert(RigidBodyBuilder::dynamic().translation(Vector::new(0.5, 0.45, 0.7)));
    colliders.insert_with_parent(
        ColliderBuilder::ball(0.06).density(2000.0),
        heavy,
        &mut bodies,
    );
    // The basin for rapier: a floor with its top at y = 0 and walls just outside the water's
    // domain, so the bodies stay where the water is.
    colliders
        .insert(ColliderBuilder::cuboid(1.0, 0.05, 1.0).translation(Vector::new(0.5, -0.05, 0.5)));
    for (x, z, hx, hz) in [
        (-0.05, 0.5, 0.05, 0.6),
        (1.05, 0.5, 0.05, 0.6),
        (0.5, -0.05, 0.6, 0.05),
        (0.5, 1.05, 0.6, 0.05),
    ] {
        colliders.insert(ColliderBuilder::cuboid(hx, 0.5, hz).translation(Vector::new(x, 0.5, z)));
    }
    // A fixed wedge on the floor beside the water. It is solid down to the floor: the heightmap
    // cannot represent a fixed overhang (water under one would be pushed on top of it).
    let wedge: Vec<Vector> = [(0.7, 0.0), (0.98, 0.0), (0.98, 0.2)]
        .iter()
        .flat_map(|&(x, y)| [Vector::new(x, y, 0.05), Vector::new(x, y, 0.95)])
        .collect();
    colliders.insert(ColliderBuilder::convex_hull(&wedge).expect("a wedge"));
    let gpu = Gpu::new()?;
    println!("adapter: {}", gpu.adapter_name());
    let params = FluidParams {
        domain: Domain::new(Vec3::ZERO, Vec3::new(1.0, 0.6, 1.0)),
        capacity: 20_000,
        ..Default::default()
    };
    let mut water = WaterWorld::new(&gpu, params, CouplingParams::default())?;
    water.fluid.spawn_block(Vec3::ZERO, [34, 6, 50])?;
    let mut pipeline = PhysicsPipeline::new();
    let mut islands = IslandManager::new();
    let mut broad = DefaultBroadPhase::new();
    let mut narrow = NarrowPhase::new();
    let mut joints = ImpulseJointSet::new();
    let mut multibody = MultibodyJointSet::new();
    let mut ccd = CCDSolver::new();
    let ip = IntegrationParameters::default();
    let gravity = Vector::new(0.0, -9.81, 0.0);
    println!(
        "{:>6} {:>28} {:>28}",
        "frame", "light box (m)", "heavy ball (m)"
    );
    for f in 0..frames {
        water.step(&mut bodies, &colliders, &ip)?;
        pipeline.step(
            gravity,
            &ip,
            &mut islands,
            &mut broad,
            &mut narrow,
            &mut bodies,
            &mut colliders,
            &mut joints,
            &mut multibody,
            &mut ccd,
            &(),
            &(),
        );
        if f % 10 == 0 || f + 1 == frames {
            let (a, b) = (bodies[light].translation(), bodies[heavy].translation());
            println!(
                "{f:>6} ({:>7.3}, {:>7.3}, {:>7.3}) ({:>7.3}, {:>7.3}, {:>7.3})",
                a.x, a.y, a.z, b.x, b.y, b.z
            );
        }
    }
    println!("water: {:?}", water.fluid.stats_sync()?);
    Ok(())
}
