//! A faucet pouring into a basin with a drain, in a raw rapier world (headless), written the
//! way a game would: a faucet and a sink on the water, bodies of several shapes and densities
//! dropped under the stream one after another, the water queried for gameplay (the surface
//! under the faucet, each body's submerged fraction and the water's force on it, enter / leave
//! events), and frames rendered with the rapier world the water sees. The scene file
//! `scenes/faucet.ron` is the same idea for the scene runner (`cascata run`).
//!
//! `cargo run --release --example faucet -- [frames]` (PNGs in `out/faucet_example/`)

use cascata::coupling::{CouplingParams, WaterEvent, WaterWorld};
use cascata::queries::{WaterAnswer, WaterQuery};
use cascata::render::{Camera, Renderer, SolidMesh};
use cascata::scene::{RapierWorld, Scene};
use cascata::surface::{GpuSurface, SurfaceParams};
use cascata::{Domain, Faucet, FluidParams, Gpu, Sink};
use glam::Vec3;
use rapier3d::prelude::*;

/// The bodies dropped under the stream, one every `DROP_EVERY` frames: name, collider, density
/// (kg/m^3).
fn drops() -> Vec<(&'static str, ColliderBuilder)> {
    let hull: Vec<Vector> = [(-1.0, -1.0, -1.0), (1.0, -1.0, -1.0), (0.0, 1.0, -1.0)]
        .iter()
        .flat_map(|&(x, y, z)| [Vector::new(x, y, z) * 0.04, Vector::new(x, y, -z) * 0.04])
        .collect();
    vec![
        (
            "light box",
            ColliderBuilder::cuboid(0.05, 0.025, 0.04).density(400.0),
        ),
        ("heavy ball", ColliderBuilder::ball(0.035).density(2500.0)),
        (
            "capsule",
            ColliderBuilder::capsule_x(0.04, 0.02).density(600.0),
        ),
        (
            "cylinder",
            ColliderBuilder::cylinder(0.03, 0.03).density(900.0),
        ),
        (
            "wedge hull",
            ColliderBuilder::convex_hull(&hull)
                .expect("a hull")
                .density(500.0),
        ),
    ]
}

const DROP_EVERY: u32 = 25;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("info")).init();
    let frames: u32 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(180);
    let out = std::path::Path::new("out/faucet_example");
    std::fs::create_dir_all(out)?;
    let domain = Domain::new(Vec3::ZERO, Vec3::new(0.6, 0.5, 0.4));
    let params = FluidParams {
        domain,
        capacity: 24_000,
        ..Default::default()
    };
    // The game's rapier world (the crate's `RapierWorld`: rapier's sets and pipeline) and a
    // basin for it, slabs just outside the water's domain (`Scene::basin`, the scene runner's);
    // the walls are left out of the pictures, which look in over them.
    let mut rapier = RapierWorld::new(Vector::new(0.0, -9.81, 0.0));
    let mut walls = Vec::new();
    for slab in Scene::basin(&params) {
        let (c, e) = (slab.centre, slab.half);
        let h = rapier
            .colliders
            .insert(ColliderBuilder::cuboid(e.x, e.y, e.z).translation(c));
        if c.y >= domain.min.y {
            walls.push(h);
        }
    }
    let gpu = Gpu::new()?;
    println!("adapter: {}", gpu.adapter_name());
    let mut water = WaterWorld::new(&gpu, params, CouplingParams::default())?;
    // A pool 12 cm deep to begin with, the faucet over its left half, a drain in the far
    // corner of the floor.
    water.fluid.spawn_block(Vec3::ZERO, [30, 6, 20])?;
    let nozzle = Vec3::new(0.18, 0.42, 0.2);
    water.fluid.add_faucet(Faucet {
        position: nozzle,
        direction: Vec3::NEG_Y,
        radius: 0.03,
        flow: 1.0,
        speed: 0.8,
    })?;
    water.fluid.add_sink(Sink::Box {
        min: Vec3::new(0.54, -1.0, 0.34),
        max: Vec3::new(1.0, 0.02, 1.0),
    })?;
    // Gameplay questions, answered on the GPU a frame late: the pool's surface under the
    // stream and beside it.
    water.set_queries(&[
        WaterQuery::Column { x: 0.18, z: 0.2 },
        WaterQuery::Column { x: 0.45, z: 0.2 },
    ])?;
    let mut surface = GpuSurface::new(&water.fluid, SurfaceParams::for_fluid(&params))?;
    let mut renderer = Renderer::new(&gpu, 640, 400)?;
    let camera = Camera::overlooking(domain.min, domain.max);
    let mut to_drop = drops().into_iter();
    let mut dropped: Vec<(&str, RigidBodyHandle)> = Vec::new();
    for f in 0..frames {
        if f % DROP_EVERY == 0
            && let Some((name, collider)) = to_drop.next()
        {
            // Beside the stream, near enough that its spreading water pushes the body on.
            let at = Vector::new(nozzle.x + 0.09, 0.25, nozzle.z + 0.02);
            let h = rapier
                .bodies
                .insert(RigidBodyBuilder::dynamic().translation(at));
            rapier
                .colliders
                .insert_with_parent(collider, h, &mut rapier.bodies);
            dropped.push((name, h));
        }
        water.step(&mut rapier.bodies, &rapier.colliders, &rapier.ip)?;
        rapier.step();
        for e in water.water_events() {
            let (what, h) = match e {
                WaterEvent::Entered(h) => ("enters", h),
                WaterEvent::Left(h) => ("leaves", h),
            };
            if let Some((name, _)) = dropped.iter().find(|(_, b)| *b == h) {
                println!("frame {f}: the {name} {what} the water");
            }
        }
        if f % 30 == 29 || f + 1 == frames {
            report(f, &mut water, &rapier.bodies, &dropped)?;
            surface.update(&water.fluid)?;
            let solids: Vec<SolidMesh> = rapier
                .colliders
                .iter()
                .filter(|(h, _)| !walls.contains(h))
                .filter_map(|(_, c)| {
                    let color = if c.parent().is_some() {
                        [0.85, 0.45, 0.25, 1.0]
                    } else {
                        [0.6, 0.58, 0.55, 1.0]
                    };
                    SolidMesh::from_collider(c, color).ok()
                })
                .collect();
            let img = renderer.render(&camera, &solids, Some(&surface))?;
            img.save(out.join(format!("frame_{f:04}.png")))?;
        }
    }
    println!("wrote {} (PNG frames)", out.display());
    Ok(())
}

/// Prints the water's statistics, the surface under and beside the stream, and each body's
/// height, submerged fraction and the water's vertical force on it.
fn report(
    f: u32,
    water: &mut WaterWorld,
    bodies: &RigidBodySet,
    dropped: &[(&str, RigidBodyHandle)],
) -> Result<(), Box<dyn std::error::Error>> {
    let st = water.fluid.stats()?;
    let level = |a: Option<&WaterAnswer>| match a {
        Some(WaterAnswer::Column { surface, .. }) => format!("{surface:.3} m"),
        _ => "dry".to_string(),
    };
    let (under, beside) = match water.answers()? {
        Some(a) => (level(a.answers.first()), level(a.answers.get(1))),
        None => ("-".into(), "-".into()),
    };
    println!(
        "frame {f}: {} particles, {} emitted, {} drained; water's top under the nozzle \
         {under} (the stream's, while it pours), the pool's surface beside it {beside}",
        st.alive, st.emitted, st.drained
    );
    for (name, h) in dropped {
        let y = bodies[*h].translation().y;
        let wet = water.body_water(*h).unwrap_or_default();
        println!(
            "    {name:<10} y {y:6.3} m  submerged {:4.0} %  water force {:7.2} N up",
            100.0 * wet.submerged,
            wet.force.y
        );
    }
    Ok(())
}
