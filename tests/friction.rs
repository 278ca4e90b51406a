//! The water's friction on moving bodies (`body_friction.wgsl`) against its CPU twin, with
//! bodies and water in motion, and the pass that runs it inside the contact pass against the
//! two passes.

mod common;
use cascata::coupling::contact::{ContactPass, ContactSettings};
use cascata::coupling::friction::{FrictionPass, body_friction};
use cascata::fluid::Stage;
use glam::Vec3;
use rand::Rng;

/// One friction pass over the scene of `common::bodies::slab_box_and_ball` with random body
/// and water velocities and a random rate and substep: each particle's new velocity within
/// 1e-5 m/s of the twin's (f32 against f32, velocities about 1 m/s), and each body's summed
/// impulse and angular impulse within the rounding of its adds.
#[test]
fn body_friction_matches_cpu() {
    let gpu = common::gpu();
    let mut r = common::rng("body_friction_matches_cpu");
    // k dt Phi up to 0.6: the share a substep takes stays below the whole (no clamp), and
    // some rates take most of it.
    let dt = r.random_range(1e-3..4e-3);
    let rate = r.random_range(5.0..150.0);
    let settings = ContactSettings {
        friction: Some(rate),
        ..Default::default()
    };
    let (scene, mut f) = common::bodies::slab_box_and_ball(&gpu, &mut r, true, &settings);
    let (p, layers) = (scene.params, scene.layers());
    let (raster, bodies) = (&scene.raster, &scene.bodies);
    assert_eq!(bodies.params().friction, rate);
    let pass = FrictionPass::new(&f, raster, bodies);
    f.debug_stages(dt, &[Stage::Grid]).unwrap();
    let t0 = f.debug_read().unwrap();
    common::once(&mut f, dt, |f, frame| {
        pass.drag_bodies(frame, f, raster, bodies)
    });
    let t1 = f.debug_read().unwrap();
    let v3 = |a: &[f32; 4]| Vec3::new(a[0], a[1], a[2]);
    let n = t0.count as usize;
    let mass = p.particle_mass();
    let k = scene.body_data.len();
    let (mut want, mut adds, mut largest) = (vec![[0.0f64; 6]; k], vec![0u32; k], vec![0.0f64; k]);
    let (mut touched, mut agree) = (0, 0);
    for i in 0..n {
        let (x, v) = (v3(&t0.pos[i]), v3(&t0.vel[i]));
        let cpu = body_friction(&layers, &p, rate, mass, dt, x, v);
        touched += !cpu.impulses.is_empty() as usize;
        for (owner, j, tq) in &cpu.impulses {
            let b = *owner as usize - 1;
            for a in 0..3 {
                want[b][a] += j[a] as f64;
                want[b][3 + a] += tq[a] as f64;
            }
            largest[b] = largest[b].max((j.length() + tq.length()) as f64);
            adds[b] += 1;
        }
        agree += ((v3(&t1.vel[i]) - cpu.vel).length() <= 1e-5) as usize;
    }
    eprintln!(
        "{touched} of {n} particles near the bodies; drags per body {adds:?}, rate {rate} /s"
    );
    assert!(touched > 200, "only {touched} particles near the bodies");
    // A texel lookup right at a texel edge may round the other way: 0.5 % may differ.
    assert!(
        agree as f64 >= 0.995 * n as f64,
        "velocities: {agree} of {n} agree"
    );
    let got = bodies.read_impulses(&gpu).unwrap();
    for b in 0..k {
        assert!(
            adds[b] > 20,
            "body {b}: only {} particles drag on it",
            adds[b]
        );
        // Each add rounds to 1 / FIXED_SCALE (1e-6 N s); a particle that disagrees (a texel
        // edge) may add its whole share to one side only.
        let tol = (n - agree + 1) as f64 * largest[b] + adds[b] as f64 * 2e-6;
        for a in 0..6 {
            assert!(
                (got[b][a] - want[b][a]).abs() <= tol,
                "body {b} sum {a}: GPU {} vs CPU {} (tolerance {tol})",
                got[b][a],
                want[b][a]
            );
        }
    }
}

/// The contact pass with the bodies' friction in it (`contact_friction`, what a world with
/// moving bodies records each substep) against the contact pass and then the friction pass,
/// on twin fluids built from the same draws, the particles moved by a predicted substep, some
/// inside the solids: the same positions and
/// velocities bit for bit, and the same impulse sums (integer adds, in any order).
#[test]
fn contact_with_friction_is_the_two_passes() {
    let gpu = common::gpu();
    let mut r = common::rng("contact_with_friction_is_the_two_passes");
    let dt = r.random_range(2e-3..4e-3);
    let settings = ContactSettings {
        friction: Some(r.random_range(5.0..150.0)),
        ..Default::default()
    };
    let mut draws = r.clone();
    let (a, mut fa) = common::bodies::slab_box_and_ball(&gpu, &mut r, true, &settings);
    let (b, mut fb) = common::bodies::slab_box_and_ball(&gpu, &mut draws, true, &settings);
    // And particles inside the solids (as where a body moved into the water), which the
    // contact pushes out, the same in both.
    let (layers, d) = (a.layers(), a.params.domain);
    let inside: Vec<Vec3> = (0..20_000)
        .map(|_| {
            let t = Vec3::new(r.random(), r.random(), r.random());
            d.min + t * (d.max - d.min)
        })
        .filter(|x| layers.solid_at(*x) != 0)
        .take(200)
        .collect();
    assert!(inside.len() >= 100, "only {} points inside", inside.len());
    let still = vec![Vec3::ZERO; inside.len()];
    fa.spawn(&inside, &still).unwrap();
    fb.spawn(&inside, &still).unwrap();
    let contact = ContactPass::new(&fa, &a.raster, &a.bodies);
    let friction = FrictionPass::new(&fa, &a.raster, &a.bodies);
    let fused = ContactPass::new(&fb, &b.raster, &b.bodies);
    fa.debug_stages(dt, &[Stage::Predict, Stage::Grid]).unwrap();
    fb.debug_stages(dt, &[Stage::Predict, Stage::Grid]).unwrap();
    let t0 = fa.debug_read().unwrap();
    assert_eq!(t0.pos, fb.debug_read().unwrap().pos, "the twins differ");
    common::once(&mut fa, dt, |f, frame| {
        contact.resolve_contacts(frame, f, &a.raster, &a.bodies)
    });
    let contacted = fa.debug_read().unwrap();
    common::once(&mut fa, dt, |f, frame| {
        friction.drag_bodies(frame, f, &a.raster, &a.bodies)
    });
    let two = fa.debug_read().unwrap();
    common::once(&mut fb, dt, |f, frame| {
        fused.resolve_contacts_with_friction(frame, f, &b.raster, &b.bodies)
    });
    let one = fb.debug_read().unwrap();
    let n = t0.count as usize;
    let moved = (0..n).filter(|&i| contacted.pos[i] != t0.pos[i]).count();
    let dragged = (0..n).filter(|&i| two.vel[i] != contacted.vel[i]).count();
    eprintln!("of {n} particles {moved} met a solid, {dragged} were dragged");
    assert!(
        moved >= inside.len() / 2,
        "only {moved} particles met a solid"
    );
    assert!(dragged > 200, "only {dragged} particles were dragged");
    assert!(one.pos == two.pos, "positions differ");
    assert!(one.vel == two.vel, "velocities differ");
    let (ja, jb) = (
        a.bodies.read_impulses(&gpu).unwrap(),
        b.bodies.read_impulses(&gpu).unwrap(),
    );
    assert!(ja.iter().any(|j| j.iter().any(|&x| x != 0.0)), "no impulse");
    assert_eq!(ja, jb, "impulse sums differ");
}
