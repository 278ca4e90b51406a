//! A rapier world of bodies over a tilted slab, drawn into a heightmap, with water around them
//! and the bodies on the GPU: the scene of the tests that compare the moving bodies' passes
//! (`body_support.wgsl`, `body_friction.wgsl`) with their CPU twins.

use cascata::coupling::contact::ContactSettings;
use cascata::coupling::gpu_bodies::{BodyBuffers, BodyGpu, WaterShare};
use cascata::gpu::Gpu;
use cascata::heightmap::{HeightmapRaster, HeightmapSpec, Layers, Texel};
use cascata::{Domain, FluidParams, GpuFluid, Solver};
use glam::Vec3;
use rand::Rng;
use rand::rngs::StdRng;
use rapier3d::prelude::*;

/// The scene (its water is the `GpuFluid` returned beside it); [`BodyScene::layers`] reads its heightmap as the CPU twins do.
pub struct BodyScene {
    pub raster: HeightmapRaster,
    pub spec: HeightmapSpec,
    pub params: FluidParams,
    pub bodies: BodyBuffers,
    pub body_data: Vec<BodyGpu>,
    /// The water's shares of the bodies' pushes, as uploaded ([`random_shares`]).
    pub shares: Vec<WaterShare>,
    /// Ground, moving top and moving bottom layers.
    pub texels: [Vec<Texel>; 3],
}

impl BodyScene {
    pub fn layers(&self) -> Layers<'_> {
        Layers {
            spec: &self.spec,
            ground: &self.texels[0],
            top: &self.texels[1],
            bottom: &self.texels[2],
            bodies: &self.body_data,
            radius: self.bodies.params().radius,
        }
    }
}

/// A tilted fixed slab as ground, a rotated box and above it a ball whose footprint overlaps
/// the box's (so they take two slots and the water between them sees both), both moved a
/// little since the heightmap was drawn, in jittered water a little denser than the rest
/// lattice (so that many particles have C > 0 and push on the bodies), under PBF. With
/// `moving`, the bodies have random linear (up to 0.5 m/s) and angular (up to 2 rad/s)
/// velocities and the water random velocities up to 0.5 m/s; else all are at rest. The
/// bodies' GPU group takes `settings`.
pub fn slab_box_and_ball(
    gpu: &Gpu,
    r: &mut StdRng,
    moving: bool,
    settings: &ContactSettings,
) -> (BodyScene, GpuFluid) {
    let domain = Domain::new(Vec3::ZERO, Vec3::new(0.6, 0.5, 0.6));
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    colliders.insert(
        ColliderBuilder::cuboid(0.3, 0.03, 0.3)
            .translation(Vector::new(0.3, 0.0, 0.3))
            .rotation(Vector::new(r.random_range(-0.2..0.2), 0.0, 0.1)),
    );
    let half = Vec3::new(
        r.random_range(0.08..0.11),
        r.random_range(0.03..0.05),
        r.random_range(0.08..0.11),
    );
    let ball = r.random_range(0.07..0.09);
    let (c, o) = (0.3, 0.05);
    for (shape, at) in [
        (
            SharedShape::cuboid(half.x, half.y, half.z),
            Vec3::new(c, 0.17, c),
        ),
        (
            SharedShape::ball(ball),
            Vec3::new(c + r.random_range(-o..o), 0.36, c + r.random_range(-o..o)),
        ),
    ] {
        let b = bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(at)
                .rotation(Vector::new(
                    r.random_range(-0.3..0.3),
                    r.random_range(-1.0..1.0),
                    0.0,
                )),
        );
        colliders.insert_with_parent(ColliderBuilder::new(shape), b, &mut bodies);
    }
    let super::heightmap::Drawn {
        raster,
        spec,
        table,
    } = super::heightmap::draw(gpu, &bodies, &colliders, domain, [96, 96]);
    let params = FluidParams {
        domain,
        capacity: 12000,
        solver: Solver::Pbf(Default::default()),
        ..Default::default()
    };
    let mut fluid = GpuFluid::new(gpu, params).unwrap();
    let gpu_bodies = BodyBuffers::new(&fluid, &raster, settings, table.len() as u32).unwrap();
    let mut random3 = |a: f32| -> [f32; 4] {
        [
            r.random_range(-a..a),
            r.random_range(-a..a),
            r.random_range(-a..a),
            0.0,
        ]
    };
    let (v, w) = if moving { (0.5, 2.0) } else { (0.0, 0.0) };
    let body_data: Vec<BodyGpu> = table
        .handles()
        .iter()
        .map(|&h| {
            let rb = &bodies[h];
            BodyGpu {
                linvel: if moving { random3(v) } else { [0.0; 4] },
                angvel: if moving { random3(w) } else { [0.0; 4] },
                com: rb.center_of_mass().extend(0.0).into(),
                inv_mass: [1.0 / rb.mass(); 4],
                inv_inertia_a: [1.0, 0.0, 0.0, 1.0],
                inv_inertia_b: [0.0, 1.0, 0.0, 0.0],
                gravity: [0.0, -9.81, 0.0, 0.0],
                offset: random3(0.005),
            }
        })
        .collect();
    gpu_bodies.upload(&mut &*gpu, &body_data);
    let shares = random_shares(r, body_data.len());
    gpu_bodies.upload_shares(gpu, &shares);
    let texels = super::heightmap::read(&raster);
    let scene = BodyScene {
        raster,
        spec,
        params,
        bodies: gpu_bodies,
        body_data,
        shares,
        texels,
    };
    // Water over the slab and around the bodies, outside them.
    let s = params.spacing * r.random_range(0.88..0.95);
    let layers = scene.layers();
    let pos: Vec<Vec3> =
        super::jittered_block(r, Vec3::new(0.12, 0.01, 0.12), [20, 24, 20], s, 0.3)
            .into_iter()
            .filter(|x| {
                let g = layers.at(layers.ground, layers.texel_of(*x)).height;
                domain.contains(*x) && x.y > g + 0.25 * params.spacing && layers.solid_at(*x) == 0
            })
            .take(params.capacity as usize)
            .collect();
    let vel = if moving {
        super::random_velocities(r, pos.len(), v)
    } else {
        vec![Vec3::ZERO; pos.len()]
    };
    fluid.spawn(&pos, &vel).unwrap();
    (scene, fluid)
}

/// Water shares for `n` bodies as a body update (or a frame's closing pass) leaves them: each
/// a random 0.3..1 per axis and for the spin (a body that met water of up to about twice its
/// mass), owing up to 5 mN s per axis, carrying up to 50 g of water into the next update.
pub fn random_shares(r: &mut StdRng, n: usize) -> Vec<WaterShare> {
    (0..n)
        .map(|_| WaterShare {
            linear: std::array::from_fn(|_| r.random_range(0.3..1.0)),
            spin: r.random_range(0.3..1.0),
            owed: std::array::from_fn(|_| r.random_range(-0.005..0.005)),
            carried: r.random_range(0.0..0.05),
        })
        .collect()
}

/// Whether shares the GPU left agree with the CPU twin's: the shares to 1e-6 (the same f32
/// formula), the owed impulse to 2e-6 N s plus 1e-5 of `scale` (N s: the impulses it comes
/// from, read back from 64-bit sums as f32), the carried water to 1e-6 of itself.
pub fn shares_agree(got: &WaterShare, want: &WaterShare, scale: f32) -> bool {
    let v = |a: [f32; 3]| Vec3::from_array(a);
    (v(got.linear) - v(want.linear)).abs().max_element() <= 1e-6
        && (got.spin - want.spin).abs() <= 1e-6
        && (v(got.owed) - v(want.owed)).abs().max_element() <= 2e-6 + 1e-5 * scale
        && (got.carried - want.carried).abs() <= 1e-6 * (1.0 + want.carried)
}
