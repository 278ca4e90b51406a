//! What a game does that no other test names: bodies of random shapes, sizes, densities and
//! orientations dropped into a pool at once, as a player would drop them, under the default
//! solver and the default (async) read-back. Nothing may blow up: the water keeps every
//! particle, finite and inside the domain; no body is thrown faster than it could fall or out
//! of the pool, and the water and the bodies together gain no energy.

mod common;
use cascata::coupling::{CouplingParams, Readback, WaterWorld};
use cascata::{Domain, FluidParams};
use common::world::World;
use glam::Vec3;
use rand::Rng;
use rand::rngs::StdRng;
use rapier3d::prelude::*;

/// A random collider of about `a` (m) in size: one of every kind a game drops (ball, box,
/// thin plank, capsule, cylinder, cone, convex hull, round box, an L of two boxes).
fn random_shape(r: &mut StdRng, a: f32, s: f32) -> (ColliderBuilder, &'static str) {
    let mut u = |lo: f32, hi: f32| r.random_range(lo..hi);
    match (u(0.0, 9.0)) as u32 {
        0 => (ColliderBuilder::ball(a), "ball"),
        1 => (
            ColliderBuilder::cuboid(a, u(0.4, 1.0) * a, u(0.4, 1.0) * a),
            "box",
        ),
        2 => (ColliderBuilder::cuboid(a, u(0.3, 0.8) * s, a), "plank"),
        3 => (ColliderBuilder::capsule_y(0.5 * a, 0.5 * a), "capsule"),
        4 => (ColliderBuilder::cylinder(0.5 * a, a), "cylinder"),
        5 => (ColliderBuilder::cone(0.5 * a, a), "cone"),
        6 => {
            let points: Vec<Vector> = (0..10)
                .map(|_| Vector::new(u(-a, a), u(-a, a), u(-a, a)))
                .collect();
            let hull = ColliderBuilder::convex_hull(&points)
                .unwrap_or_else(|| ColliderBuilder::cuboid(a, a, a));
            (hull, "convex hull")
        }
        7 => (
            ColliderBuilder::round_cuboid(0.7 * a, 0.5 * a, 0.7 * a, 0.3 * a),
            "round box",
        ),
        _ => {
            let l = a * 0.5;
            let parts = vec![
                (
                    Pose::translation(-l, 0.0, 0.0),
                    SharedShape::cuboid(l, l, l),
                ),
                (
                    Pose::translation(l, 0.0, 0.0),
                    SharedShape::cuboid(l, 2.0 * l, l),
                ),
            ];
            (ColliderBuilder::compound(parts), "compound")
        }
    }
}

/// Still water 6 spacings deep (s = 0.025 m) in a 0.6 m basin, under the defaults and the
/// async read-back, settled for 20 frames: the world, the water, its particle count.
fn settled_pool(gpu: &cascata::Gpu) -> (World, WaterWorld, u32) {
    let (side, height, s) = (SIDE, 0.6f32, SPACING);
    let mut w = World::new(Vector::new(0.0, -9.81, 0.0));
    common::world::basin(&mut w, side, 0.6);
    let p = FluidParams {
        spacing: s,
        h: 2.0 * s,
        domain: Domain::new(Vec3::ZERO, Vec3::new(side, height, side)),
        capacity: 24 * 24 * LAYERS,
        ..Default::default()
    };
    let cp = CouplingParams {
        resolution: [96, 96],
        readback: Readback::Async,
        ..Default::default()
    };
    let mut water = WaterWorld::new(gpu, p, cp).unwrap();
    water
        .fluid
        .spawn_block(Vec3::ZERO, [24, LAYERS, 24])
        .unwrap();
    let n = water.fluid.stats_sync().unwrap().alive;
    for _ in 0..20 {
        water.step(&mut w.bodies, &w.colliders, &w.ip).unwrap();
        w.step();
    }
    (w, water, n)
}

const SIDE: f32 = 0.6;
const SPACING: f32 = 0.025;
const LAYERS: u32 = 6;

/// Drops a body of `builder`'s shape (about `a` m in size) and density `density` (raised to
/// four particle masses at least) over quarter `q` of the pool, turned at random, at rest with
/// its lowest point one to five spacings above the still water. Returns it and its height.
fn drop_over_quarter(
    w: &mut World,
    r: &mut StdRng,
    builder: ColliderBuilder,
    density: f32,
    q: u32,
    particle_mass: f32,
) -> (RigidBodyHandle, f32) {
    let s = SPACING;
    let level = LAYERS as f32 * s;
    let rot = Vector::new(
        r.random_range(-3.1..3.1),
        r.random_range(-3.1..3.1),
        r.random_range(-3.1..3.1),
    );
    let (cx, cz) = (0.15 + 0.3 * (q % 2) as f32, 0.15 + 0.3 * (q / 2) as f32);
    // At least four particle masses: a body lighter than a few particles is thrown about
    // by single particles' corrections (README, limits of the coupling).
    let volume = builder.shape.mass_properties(1.0).mass();
    let density = density.max(4.0 * particle_mass / volume);
    let collider = builder.density(density).build();
    let aabb = collider.shared_shape().compute_aabb(&Pose::rotation(rot));
    let y = level + r.random_range(1.0..5.0) * s - aabb.mins.y;
    let b = w.bodies.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(cx, y, cz))
            .rotation(rot)
            .can_sleep(false),
    );
    w.colliders.insert_with_parent(collider, b, &mut w.bodies);
    eprintln!("density {density:.0} kg/m^3, released at y = {y:.3} m");
    (b, y)
}

#[test]
fn bodies_of_every_shape_dropped_into_a_pool_stay_sound() {
    let gpu = common::gpu();
    let mut r = common::rng("bodies_of_every_shape_dropped_into_a_pool_stay_sound");
    let (side, height, s) = (SIDE, 0.6f32, SPACING);
    let (mut w, mut water, n) = settled_pool(&gpu);
    let p = *water.fluid.params();
    // Inside the domain: the contact pass keeps what it reflects inside the closed walls.
    let inside = |x: Vec3| p.domain.contains(x);
    let g = 9.81f32;
    let m = p.particle_mass();
    // Kinetic plus potential energy (J, potential from y = 0) of the water and of the bodies.
    let water_energy = |water: &mut WaterWorld| -> f64 {
        let ps = water.fluid.particles().unwrap();
        ps.positions
            .iter()
            .zip(&ps.velocities)
            .map(|(x, v)| (m * (0.5 * v.length_squared() + g * x.y)) as f64)
            .sum()
    };
    let bodies_energy = |w: &World| -> f64 {
        w.bodies
            .iter()
            .filter(|(_, b)| b.is_dynamic())
            .map(|(_, b)| (b.kinetic_energy() + b.mass() * g * b.center_of_mass().y) as f64)
            .sum()
    };
    // Four bodies, one over each quarter of the pool, each between 1.5 and 3.4 spacings in
    // size a (its bounding sphere, at most sqrt(3) a = 0.147 m for a box or a hull, within
    // its quarter's 0.15 m: they never overlap nor start inside a wall; up to 3.5 spacings a
    // box turned corner-first could start 1.6 mm inside one), 100 to 3000 kg/m^3
    // (log-uniform; raised where the body would weigh under four particles), turned at
    // random, released at rest with their lowest point one to five spacings above the still
    // water.
    let mut drops = Vec::new();
    for q in 0..4 {
        let a = r.random_range(1.5..3.4) * s;
        let (builder, kind) = random_shape(&mut r, a, s);
        let density = 10f32.powf(r.random_range(2.0f32..3.477));
        eprintln!("{kind} of {a:.3} m:");
        let (b, y) = drop_over_quarter(&mut w, &mut r, builder, density, q, m);
        drops.push((b, kind, y));
    }
    // The water and the bodies only lose energy from here on (viscosity, friction, inelastic
    // contacts). What the water's own compression moves, about 0.1 J of its 40 J of potential
    // energy per 0.25 % of density, and a tenth of the bodies' own potential energy, is the
    // slack: a gain over it is reported (one seed of 25 gained 0.87 J against 0.5 J, README,
    // limits of the coupling), over four times it fails. The caught water thrown up to the
    // ceiling (fixed, `tests/contact.rs`) gained 2.8 J against 1.05 J; a body thrown out as
    // bodies once were (to tens of metres) gains far more.
    let e0 = water_energy(&mut water) + bodies_energy(&w);
    let slack = 0.1 + 0.1 * bodies_energy(&w);
    eprintln!("energy at release {e0:.4} J (slack {slack:.4} J)");
    // Free fall from at most five spacings ends under 1.6 m/s at the water; the densest body
    // falling on through the 0.15 m of water to the floor (2/3 g net, no drag) under 2.1 m/s.
    // A body faster than that was given energy it never had: over 3 m/s is reported, over
    // 6 m/s fails.
    for frame in 0..120 {
        water.step(&mut w.bodies, &w.colliders, &w.ip).unwrap();
        w.step();
        for &(b, kind, y0) in &drops {
            let rb = &w.bodies[b];
            let (x, v, om) = (rb.translation(), rb.linvel(), rb.angvel());
            assert!(
                x.is_finite() && v.is_finite() && om.is_finite(),
                "frame {frame}: the {kind} is not finite: x {x:?}, v {v:?}, w {om:?}"
            );
            assert!(
                v.length() < 6.0,
                "frame {frame}: the {kind} was thrown at {:.2} m/s",
                v.length()
            );
            if v.length() > 3.0 {
                eprintln!("frame {frame}: the {kind} at {:.2} m/s", v.length());
            }
            assert!(
                x.y < height,
                "frame {frame}: the {kind} was thrown out of the pool to {:.3} m (released at \
                 {y0:.3} m)",
                x.y
            );
            assert!(
                (-0.02..side + 0.02).contains(&x.x) && (-0.02..side + 0.02).contains(&x.z),
                "frame {frame}: the {kind} left the basin: {x:?}"
            );
        }
        if frame % 20 == 19 {
            let ps = water.fluid.particles().unwrap();
            assert_eq!(ps.len() as u32, n, "frame {frame}: particles lost");
            let bad = ps
                .positions
                .iter()
                .zip(&ps.velocities)
                .filter(|(x, v)| !(x.is_finite() && v.is_finite() && inside(**x)))
                .count();
            assert_eq!(
                bad, 0,
                "frame {frame}: {bad} particles non-finite or outside"
            );
            // A splash's jets can outrun what hit the water (the bodies fall at under 2.1
            // m/s), but not by much here; a blow-up runs to hundreds of m/s.
            let vmax = ps.velocities.iter().map(|v| v.length()).fold(0.0, f32::max);
            assert!(vmax < 8.0, "frame {frame}: water at {vmax:.2} m/s");
            let e = water_energy(&mut water) + bodies_energy(&w);
            eprintln!(
                "frame {frame}: energy {e:.4} J ({:+.4} J), water up to {vmax:.2} m/s",
                e - e0
            );
            assert!(
                e < e0 + 4.0 * slack,
                "frame {frame}: the water and the bodies gained {:.4} J",
                e - e0
            );
            if e > e0 + slack {
                eprintln!(
                    "frame {frame}: the water and the bodies gained {:.4} J",
                    e - e0
                );
            }
        }
    }
}

#[test]
fn light_bodies_dropped_into_still_water_gain_no_energy() {
    // Four light bodies (100 to 300 kg/m^3, at least four particle masses) of random shapes
    // and turns, dropped at once as in the test above. A body let go at rest above still
    // water has, from then on, at most the energy it had: kinetic (with its spin) plus
    // potential, E = 1/2 m v^2 + 1/2 w.I w + m g y_com. The water's buoyancy returns what the
    // plunge stored, less what the water carries off. A light body took the whole push the
    // water was given as if the body were immovable, J / m, where the water itself saw it
    // share the change (body_update.wgsl): a 62 g cone entering at 1.5 m/s left at 3.2 m/s
    // spinning at 40 rad/s, to twice its release height above the water. Allowed: a tenth
    // of the energy of its fall to the water's level, m g (y0 - level), for the splashes of
    // the other three.
    let gpu = common::gpu();
    let mut r = common::rng("light_bodies_dropped_into_still_water_gain_no_energy");
    let (mut w, mut water, _) = settled_pool(&gpu);
    let m = water.fluid.params().particle_mass();
    let (g, level) = (9.81f32, LAYERS as f32 * SPACING);
    let energy = |rb: &RigidBody| rb.kinetic_energy() + rb.mass() * g * rb.center_of_mass().y;
    let mut drops = Vec::new();
    for q in 0..4 {
        let a = r.random_range(2.0..3.4) * SPACING;
        let (builder, kind) = random_shape(&mut r, a, SPACING);
        let density = r.random_range(100.0..300.0);
        eprintln!("{kind} of {a:.3} m:");
        let (b, _) = drop_over_quarter(&mut w, &mut r, builder, density, q, m);
        let rb = &w.bodies[b];
        let (e0, fall) = (energy(rb), rb.mass() * g * (rb.center_of_mass().y - level));
        drops.push((b, kind, e0, fall, f32::MIN));
    }
    for _ in 0..60 {
        water.step(&mut w.bodies, &w.colliders, &w.ip).unwrap();
        w.step();
        for (b, _, e0, _, gain) in &mut drops {
            *gain = gain.max(energy(&w.bodies[*b]) - *e0);
        }
    }
    for (_, kind, _, fall, gain) in drops {
        eprintln!("{kind}: fall to the water {fall:.4} J, largest gain {gain:.4} J");
        assert!(fall > 0.0, "the {kind} was released under the water");
        assert!(
            gain < 0.1 * fall,
            "the {kind} gained {gain:.4} J after its release (its fall to the water: {fall:.4} J)"
        );
    }
}
