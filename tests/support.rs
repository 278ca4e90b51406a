//! The fixed solids' density and pressure terms (`ground_support.wgsl`) and the per-substep
//! body update (`body_update.wgsl`) against their CPU twins, with bodies moved since the
//! heightmap was drawn.

mod common;
use cascata::coupling::contact::*;
use cascata::coupling::gpu_bodies::{BodyBuffers, BodyGpu, Met};
use cascata::coupling::support::{
    SupportPass, support_acceleration, support_density, support_gradient,
};
use cascata::fluid::Stage;
use cascata::heightmap::{Layers, NO_SURFACE};
use cascata::{Domain, FluidParams, GpuFluid, Solver};
use glam::Vec3;
use rand::Rng;
use rapier3d::prelude::*;

#[test]
fn support_terms_and_body_update_match_cpu() {
    let gpu = common::gpu();
    let mut r = common::rng("support_terms_and_body_update_match_cpu");
    let domain = Domain::new(Vec3::ZERO, Vec3::new(0.6, 0.5, 0.6));
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    // A fixed tilted slab as ground, a rotated dynamic box and a dynamic ball above it.
    colliders.insert(
        ColliderBuilder::cuboid(0.3, 0.05, 0.3)
            .translation(Vector::new(0.3, 0.02, 0.3))
            .rotation(Vector::new(r.random_range(-0.3..0.3), 0.0, 0.2)),
    );
    for (shape, at) in [
        (
            SharedShape::cuboid(0.12, 0.04, 0.1),
            Vec3::new(0.2, 0.25, 0.3),
        ),
        (SharedShape::ball(0.08), Vec3::new(0.45, 0.3, 0.4)),
    ] {
        let b = bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(at)
                .rotation(Vector::new(r.random_range(-0.4..0.4), 0.3, 0.0)),
        );
        colliders.insert_with_parent(ColliderBuilder::new(shape), b, &mut bodies);
    }
    let common::heightmap::Drawn {
        raster,
        spec,
        table,
    } = common::heightmap::draw(&gpu, &bodies, &colliders, domain, [96, 96]);
    let p = FluidParams {
        domain,
        capacity: 4000,
        ..Default::default()
    };
    let mut f = GpuFluid::new(&gpu, p).unwrap();
    // Jittered water in a band 0.2 m deep over the slab, whatever its tilt, so that about a
    // fifth of the particles lie within h of the ground (the terms under test), and densities
    // (and pressures) vary.
    let [ground, top, bottom] = common::heightmap::read(&raster);
    let ground_only = Layers {
        spec: &spec,
        ground: &ground,
        top: &top,
        bottom: &bottom,
        bodies: &[],
        radius: 0.0,
    };
    let over_slab = |x: &Vec3| {
        let g = ground_only.at(&ground, ground_only.texel_of(*x)).height;
        g > 0.1 * NO_SURFACE && x.y > g + 0.25 * p.spacing && x.y < g + 0.2
    };
    let band: Vec<Vec3> = common::jittered_block(
        &mut r,
        Vec3::new(0.02, 0.02, 0.02),
        [28, 24, 28],
        p.spacing,
        0.3,
    )
    .into_iter()
    .filter(|x| domain.contains(*x) && over_slab(x))
    .collect();
    let pos: Vec<Vec3> = band
        .iter()
        .step_by(band.len().div_ceil(4000))
        .copied()
        .collect();
    f.spawn(&pos, &vec![Vec3::ZERO; pos.len()]).unwrap();
    let gpu_bodies =
        BodyBuffers::new(&f, &raster, &Default::default(), table.len() as u32).unwrap();
    let pass = ContactPass::new(&f, &raster, &gpu_bodies);
    let support = SupportPass::new(&f, &raster, &gpu_bodies);
    // Bodies that moved a little since the heightmap was drawn.
    let body_data: Vec<BodyGpu> = table
        .handles()
        .iter()
        .map(|&h| {
            let rb = &bodies[h];
            let rnd = |r: &mut rand::rngs::StdRng, a: f32| {
                Vec3::new(
                    r.random_range(-a..a),
                    r.random_range(-a..a),
                    r.random_range(-a..a),
                )
                .extend(0.0)
                .into()
            };
            BodyGpu {
                linvel: rnd(&mut r, 0.5),
                angvel: rnd(&mut r, 1.0),
                com: rb.center_of_mass().extend(0.0).into(),
                inv_mass: [1.0 / rb.mass().max(1e-3); 4],
                inv_inertia_a: [2.0, 0.1, 0.0, 3.0],
                inv_inertia_b: [0.2, 1.5, 0.0, 0.0],
                gravity: [0.0, -9.81, 0.0, 0.0],
                offset: if rb.is_dynamic() {
                    rnd(&mut r, 0.006)
                } else {
                    [0.0; 4]
                },
            }
        })
        .collect();
    gpu_bodies.upload(&mut &gpu, &body_data);
    // The shares of their pushes the water keeps, as an earlier update would leave them.
    let shares = common::bodies::random_shares(&mut r, body_data.len());
    gpu_bodies.upload_shares(&gpu, &shares);
    let dt = 2e-4;
    let layers = Layers {
        spec: &spec,
        ground: &ground,
        top: &top,
        bottom: &bottom,
        bodies: &body_data,
        radius: gpu_bodies.params().radius,
    };
    let v3 = |a: &[f32; 4]| Vec3::new(a[0], a[1], a[2]);
    // Density: the pass adds exactly the CPU twin's share.
    f.debug_stages(dt, &[Stage::Grid, Stage::Density]).unwrap();
    let d0 = f.debug_read().unwrap();
    common::once(&mut f, dt, |f, frame| {
        support.add_solid_density(frame, f, &raster)
    });
    let d1 = f.debug_read().unwrap();
    let n = d0.count as usize;
    let (mut touched, mut agree) = (0, 0);
    for i in 0..n {
        let want = support_density(&layers, &p, v3(&d0.pos[i]));
        let got = d1.density[i] - d0.density[i];
        if want > 0.0 {
            touched += 1;
        }
        // f32: the density (~1000) carries about 1e-4 of rounding.
        if (got - want).abs() <= 1e-3 * p.rest_density {
            agree += 1;
        }
    }
    assert!(touched > 300, "only {touched} particles near the ground");
    // A texel lookup right at a texel edge may round the other way: 0.5 % may differ.
    assert!(
        agree as f64 >= 0.995 * n as f64,
        "density: {agree} of {n} agree"
    );
    // Under PBF the same density, and its gradient into the constraint terms.
    let pp = FluidParams {
        solver: Solver::Pbf(Default::default()),
        ..p
    };
    let mut fp = GpuFluid::new(&gpu, pp).unwrap();
    fp.spawn(&pos, &vec![Vec3::ZERO; pos.len()]).unwrap();
    let bodies_pbf =
        BodyBuffers::new(&fp, &raster, &Default::default(), table.len() as u32).unwrap();
    let support_pbf = SupportPass::new(&fp, &raster, &bodies_pbf);
    fp.debug_stages(dt, &[Stage::Grid, Stage::Density]).unwrap();
    let t0 = fp.debug_read().unwrap();
    common::once(&mut fp, dt, |f, frame| {
        support_pbf.add_solid_density(frame, f, &raster)
    });
    let t1 = fp.debug_read().unwrap();
    let (mut touched, mut agree) = (0, 0);
    for i in 0..n {
        let x = v3(&t0.pos[i]);
        let want = (
            support_density(&layers, &pp, x),
            support_gradient(&layers, &pp, x),
        );
        let got = (
            t1.density[i] - t0.density[i],
            v3(&t1.accel[i]) - v3(&t0.accel[i]),
        );
        touched += (want.1 != Vec3::ZERO) as usize;
        // The gradient is up to 315 / (256 h) ~ 31 /m: 1e-3 of it, as the density's share.
        if (got.0 - want.0).abs() <= 1e-3 * p.rest_density
            && (got.1 - want.1).length() <= 1e-3 * (1.0 + want.1.length())
            && t1.accel[i][3] == t0.accel[i][3]
        {
            agree += 1;
        }
    }
    assert!(
        touched > 300,
        "PBF: only {touched} particles near the ground"
    );
    assert!(
        agree as f64 >= 0.995 * n as f64,
        "PBF constraint terms: {agree} of {n} agree"
    );
    // (This band is too sparse to be compressed, so its lambdas stay 0: the ground's lambdas
    // are tested in tests/body_support.rs, whose water is.)
    common::lambdas_follow_terms(&t0, &t1, &pp);
    // Forces: the added acceleration.
    f.debug_stages(dt, &[Stage::Forces]).unwrap();
    let a0 = f.debug_read().unwrap();
    common::once(&mut f, dt, |f, frame| {
        support.add_solid_forces(frame, f, &raster)
    });
    let a1 = f.debug_read().unwrap();
    let mut agree = 0;
    for i in 0..n {
        let want = support_acceleration(&layers, &p, v3(&a0.pos[i]), a0.density[i]);
        let got = v3(&a1.accel[i]) - v3(&a0.accel[i]);
        if (got - want).length() <= 1e-3 * (1.0 + want.length()) {
            agree += 1;
        }
    }
    assert!(
        agree as f64 >= 0.995 * n as f64,
        "forces: {agree} of {n} agree"
    );
    // Contact with bodies moved since the heightmap, then the body update: v += J / m + g dt,
    // w += I^-1 T, offset += v dt with J the contact's sums. The contact's input is a real
    // substep's: each particle's segment from before integrate to after it.
    f.debug_stages(dt, &[Stage::Integrate]).unwrap();
    let moved = f.debug_read().unwrap();
    common::once(&mut f, dt, |f, frame| {
        pass.resolve_contacts(frame, f, &raster, &gpu_bodies)
    });
    let after = f.debug_read().unwrap();
    let mut imp = vec![[0.0f64; 6]; body_data.len()];
    let mut agree = 0;
    for i in 0..n {
        let m = Moved {
            prev: v3(&moved.prev[i]),
            pos: v3(&moved.pos[i]),
            vel: v3(&moved.vel[i]),
            dt,
        };
        let (d, v) = contact_cpu(
            &layers,
            &Default::default(),
            &p,
            &body_data,
            &shares,
            m,
            &mut imp,
        );
        assert_eq!(
            layers.solid_at(v3(&after.pos[i])),
            0,
            "particle {i} left inside: {} -> {} (CPU twin {d})",
            v3(&moved.prev[i]),
            v3(&after.pos[i]),
        );
        if (v3(&after.pos[i]) - d).length() < 1e-5 && (v3(&after.vel[i]) - v).length() < 1e-4 {
            agree += 1;
        }
    }
    assert!(
        agree as f64 >= 0.995 * n as f64,
        "contact: {agree} of {n} agree"
    );
    let sums = gpu_bodies.read_impulses(&gpu).unwrap();
    let contacts = gpu_bodies.read_contacts(&gpu).unwrap();
    let supports = gpu_bodies.read_supports(&gpu).unwrap();
    assert!(contacts.iter().any(|&c| c > 0), "no body was touched");
    // Then the update, and the sums rewritten to what each body received.
    common::once(&mut f, dt, |f, frame| {
        gpu_bodies.update_bodies(frame, f, &raster)
    });
    let got = gpu_bodies.read_bodies(&gpu).unwrap();
    let received = gpu_bodies.read_impulses(&gpu).unwrap();
    let kept = gpu_bodies.read_shares(&gpu).unwrap();
    let mut shared = 0;
    for (k, (b, g)) in body_data.iter().zip(&got).enumerate() {
        let mut want = *b;
        let s = sums[k].map(|x| x as f32);
        // The water it met: the contacts, and PBF's support terms over the iterations.
        let share = match p.solver {
            Solver::Pbf(s) => 1.0 / s.iterations as f32,
            Solver::Wcsph => 0.0,
        };
        let water = (contacts[k] as f32 + supports[k] as f32 * share) * p.particle_mass();
        // Only contacts ran: the support terms' sums are empty.
        let met = Met {
            j: Vec3::new(s[0], s[1], s[2]),
            t: Vec3::new(s[3], s[4], s[5]),
            water,
            ..Default::default()
        };
        let (j, t, now) = want.apply(met, shares[k], dt);
        // The shares the update left: the same f32 formula on the same water.
        let scale =
            Vec3::new(s[0], s[1], s[2]).length() + Vec3::from_array(shares[k].owed).length();
        assert!(
            common::bodies::shares_agree(&kept[k], &now, scale),
            "body {k}: the update left shares {:?}, the CPU {now:?}",
            kept[k]
        );
        for (w, g) in [
            (want.linvel, g.linvel),
            (want.angvel, g.angvel),
            (want.offset, g.offset),
        ] {
            let (w, g) = (Vec3::from_slice(&w[..3]), Vec3::from_slice(&g[..3]));
            assert!(
                (w - g).length() <= 1e-5 * (1.0 + w.length()),
                "body {k}: GPU {g} vs CPU {w}"
            );
        }
        // The rewrite rounds each component to 1 / FIXED_SCALE once more (1e-6 N s) on top
        // of f32's 1e-7 relative of the change.
        let want: Vec<f32> = j.to_array().into_iter().chain(t.to_array()).collect();
        for a in 0..6 {
            let (w, g) = (want[a] as f64, received[k][a]);
            assert!(
                (w - g).abs() <= 2e-6 + 1e-5 * w.abs(),
                "body {k} sum {a}: received {g} on the GPU vs {w} on the CPU (met {})",
                sums[k][a]
            );
        }
        shared += (water > 0.0 && b.inv_mass[0] > 0.0) as usize;
    }
    assert!(shared > 0, "no free body met water: nothing was shared");
}
