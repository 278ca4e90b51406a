//! The moving bodies' faces as PBF virtual fluid (`body_support.wgsl`) against their CPU twin
//! (`coupling::support::body_terms`): the terms, the impulses, the support counts, the shift of
//! each particle's x_prev and the body update from those sums.

mod common;
use cascata::Solver;
use cascata::coupling::gpu_bodies::{BodyGpu, Met};
use cascata::coupling::support::{SupportPass, body_terms};
use cascata::fluid::Stage;
use cascata::heightmap::Layers;
use cascata::sph::pbf2013::ConstraintTerms;
use glam::Vec3;

#[test]
fn body_support_matches_cpu() {
    // Under PBF the moving bodies' faces as virtual fluid (`body_support.wgsl`), in the scene
    // of `common::bodies::slab_box_and_ball` (bodies at rest).
    let gpu = common::gpu();
    let mut r = common::rng("body_support_matches_cpu");
    let (scene, mut f) =
        common::bodies::slab_box_and_ball(&gpu, &mut r, false, &Default::default());
    let (p, layers) = (scene.params, scene.layers());
    let (raster, gpu_bodies, body_data) = (&scene.raster, &scene.bodies, &scene.body_data);
    let support = SupportPass::new(&f, raster, gpu_bodies);
    let dt = 2e-4;
    f.debug_stages(dt, &[Stage::Grid, Stage::Density]).unwrap();
    let swept = f.debug_read().unwrap();
    common::once(&mut f, dt, |f, frame| {
        support.add_solid_density(frame, f, raster)
    });
    let t0 = f.debug_read().unwrap();
    let changed = common::lambdas_follow_terms(&swept, &t0, &p);
    eprintln!("the ground changed {changed} lambdas");
    assert!(changed > 50, "the ground changed only {changed} lambdas");
    // For this pass the bodies weigh 1000 times as much: the water's share of a body's weight,
    // s g dt^2 / iterations, then moves x_prev by about 1e-4 m, far above its f32 rounding
    // (nothing else in the pass reads a body's gravity). The bodies are restored after it.
    let heavy: Vec<BodyGpu> = body_data
        .iter()
        .map(|b| BodyGpu {
            gravity: b.gravity.map(|g| 1000.0 * g),
            ..*b
        })
        .collect();
    gpu_bodies.upload(&mut &gpu, &heavy);
    common::once(&mut f, dt, |f, frame| {
        support.add_body_constraint(frame, f, raster, gpu_bodies)
    });
    gpu_bodies.upload(&mut &gpu, body_data);
    let t1 = f.debug_read().unwrap();
    let heavy_layers = Layers {
        bodies: &heavy,
        ..layers
    };
    let v3 = |a: &[f32; 4]| Vec3::new(a[0], a[1], a[2]);
    let n = t0.count as usize;
    let mass = p.particle_mass();
    let mut want = vec![[0.0f64; 6]; body_data.len()];
    let mut scale = vec![0.0f64; body_data.len()];
    let mut adds = vec![0u32; body_data.len()];
    let mut largest = vec![0.0f64; body_data.len()];
    let (mut touched, mut agree, mut moved_prev) = (0, 0, 0);
    for i in 0..n {
        let x = v3(&t0.pos[i]);
        let before = ConstraintTerms {
            rho: t0.density[i],
            grad: v3(&t0.accel[i]),
            others: t0.accel[i][3],
            neighbours: t0.neighbours[i],
        };
        let cpu = body_terms(&heavy_layers, &p, &scene.shares, (mass, dt), x, before);
        touched += (cpu.terms.grad != before.grad) as usize;
        for (owner, j, tq) in &cpu.impulses {
            let k = *owner as usize - 1;
            for a in 0..3 {
                want[k][a] += j[a] as f64;
                want[k][3 + a] += tq[a] as f64;
            }
            scale[k] += (j.length() + tq.length()) as f64;
            largest[k] = largest[k].max((j.length() + tq.length()) as f64);
            adds[k] += 1;
        }
        // f32 rounding, as for the ground's terms: 1e-3 of rho0 and of the gradient. The start
        // x_prev moved by the water's kept share of the push and its share of the body's
        // weight: x_prev + shift rounds to 6e-8 m a component in this 1 m domain, and the
        // weight's share alone moves it by 1e-4 m.
        let shift = v3(&t1.prev[i]) - v3(&t0.prev[i]);
        moved_prev += (shift != Vec3::ZERO) as usize;
        if (t1.density[i] - cpu.terms.rho).abs() <= 1e-3 * p.rest_density
            && (v3(&t1.accel[i]) - cpu.terms.grad).length()
                <= 1e-3 * (1.0 + cpu.terms.grad.length())
            && t1.accel[i][3] == before.others
            && (shift - cpu.prev_shift).length() <= 1.1e-7 + 1e-3 * cpu.prev_shift.length()
        {
            agree += 1;
        }
    }
    eprintln!(
        "{touched} of {n} particles near the bodies, {moved_prev} starts moved; pushes per body \
         {adds:?}"
    );
    assert!(touched > 200, "only {touched} particles near the bodies");
    assert!(
        moved_prev > 100,
        "only {moved_prev} particles' starts moved"
    );
    let changed = common::lambdas_follow_terms(&t0, &t1, &p);
    eprintln!("the bodies changed {changed} lambdas");
    assert!(changed > 100, "the bodies changed only {changed} lambdas");
    // A texel lookup right at a texel edge may round the other way: 0.5 % may differ.
    assert!(
        agree as f64 >= 0.995 * n as f64,
        "body terms: {agree} of {n} agree"
    );
    let got = gpu_bodies.read_impulses(&gpu).unwrap();
    // Each push counted once in its body's support count, the water body_update.wgsl weighs;
    // a particle whose terms disagree (a texel edge) may count on one side only.
    let supports = gpu_bodies.read_supports(&gpu).unwrap();
    for k in 0..body_data.len() {
        assert!(
            supports[k].abs_diff(adds[k]) as usize <= n - agree,
            "body {k}: {} support terms counted, CPU {}",
            supports[k],
            adds[k]
        );
    }
    // The fused pass (ground, then bodies, one dispatch) from the same density: the same terms
    // bit for bit, and the same impulses again (integer sums: exactly twice the first's).
    f.debug_stages(dt, &[Stage::Grid, Stage::Density]).unwrap();
    let t2 = f.debug_read().unwrap();
    assert_eq!(t2.pos, t0.pos, "the particles moved between the passes");
    common::once(&mut f, dt, |f, frame| {
        support.add_solid_constraints(frame, f, raster, gpu_bodies, true, true)
    });
    let t3 = f.debug_read().unwrap();
    assert_eq!(t3.density, t1.density, "fused pass: densities differ");
    assert_eq!(t3.accel, t1.accel, "fused pass: constraint terms differ");
    assert_eq!(t3.lambda, t1.lambda, "fused pass: lambdas differ");
    let twice = gpu_bodies.read_impulses(&gpu).unwrap();
    let counted = gpu_bodies.read_supports(&gpu).unwrap();
    for k in 0..body_data.len() {
        assert_eq!(
            counted[k],
            2 * supports[k],
            "fused pass: body {k}'s support count"
        );
        for a in 0..6 {
            assert_eq!(twice[k][a], 2.0 * got[k][a], "fused pass: body {k} sum {a}");
        }
    }
    for k in 0..body_data.len() {
        assert!(
            adds[k] > 20,
            "body {k}: only {} particles push on it",
            adds[k]
        );
        // Each add rounds to 1 / FIXED_SCALE (1e-6 N s); a particle whose terms disagree (a
        // texel edge) may add its whole share to one side only; f32 lambdas differ by ~1e-5.
        let tol = (n - agree + 1) as f64 * largest[k] + 1e-4 * scale[k] + adds[k] as f64 * 1e-6;
        for a in 0..6 {
            assert!(
                (got[k][a] - want[k][a]).abs() <= tol,
                "body {k} sum {a}: GPU {} vs CPU {} (tolerance {tol})",
                got[k][a],
                want[k][a]
            );
        }
    }
    // The body update from these sums (both passes'): the support terms count as water the
    // body met, 1 / iterations of a particle each, v += (J / m + g dt) / (1 + m_w / m).
    common::once(&mut f, dt, |f, frame| {
        gpu_bodies.update_bodies(frame, f, raster)
    });
    let moved = gpu_bodies.read_bodies(&gpu).unwrap();
    let kept = gpu_bodies.read_shares(&gpu).unwrap();
    let Solver::Pbf(s) = p.solver else {
        unreachable!("a PBF scene")
    };
    for (k, (b, g)) in body_data.iter().zip(&moved).enumerate() {
        let mut want = *b;
        let j = twice[k].map(|x| x as f32);
        let water = counted[k] as f32 / s.iterations as f32 * mass;
        // Only support terms ran: the contacts' sums are empty.
        let met = Met {
            support_j: Vec3::new(j[0], j[1], j[2]),
            support_t: Vec3::new(j[3], j[4], j[5]),
            water,
            ..Default::default()
        };
        let (_, _, now) = want.apply(met, scene.shares[k], dt);
        let scale =
            Vec3::new(j[0], j[1], j[2]).length() + Vec3::from_array(scene.shares[k].owed).length();
        assert!(
            common::bodies::shares_agree(&kept[k], &now, scale),
            "body {k}: the update left shares {:?}, the CPU {now:?}",
            kept[k]
        );
        for (w, g) in [(want.linvel, g.linvel), (want.angvel, g.angvel)] {
            let (w, g) = (Vec3::from_slice(&w[..3]), Vec3::from_slice(&g[..3]));
            assert!(
                (w - g).length() <= 1e-5 * (1.0 + w.length()),
                "body {k} after the update: GPU {g} vs CPU {w}"
            );
        }
    }
    // The terms once more (the bodies moved a little in the update), then the frame's
    // closing pass: the new sums rewritten to what each body received, the bodies left as
    // they are, from shares drawn afresh (the water met here, one pass's support terms, may
    // be more or less than the shares were made with: the bodies take part of what the water
    // lost, or pay off some of what they owe).
    let kept = common::bodies::random_shares(&mut r, body_data.len());
    gpu_bodies.upload_shares(&gpu, &kept);
    let after_update = gpu_bodies.read_impulses(&gpu).unwrap();
    let counted_before = gpu_bodies.read_supports(&gpu).unwrap();
    common::once(&mut f, dt, |f, frame| {
        support.add_solid_constraints(frame, f, raster, gpu_bodies, true, true)
    });
    let met = gpu_bodies.read_impulses(&gpu).unwrap();
    let counted_now = gpu_bodies.read_supports(&gpu).unwrap();
    common::once(&mut f, dt, |f, frame| {
        gpu_bodies.share_sums(frame, f, raster)
    });
    assert_eq!(
        gpu_bodies.read_bodies(&gpu).unwrap(),
        moved,
        "share_sums moved the bodies"
    );
    let closed = gpu_bodies.read_impulses(&gpu).unwrap();
    let left = gpu_bodies.read_shares(&gpu).unwrap();
    let mut shared = 0;
    for (k, b) in moved.iter().enumerate() {
        let j: [f32; 6] = std::array::from_fn(|a| (met[k][a] - after_update[k][a]) as f32);
        let water = (counted_now[k] - counted_before[k]) as f32 / s.iterations as f32 * mass;
        let met = Met {
            support_j: Vec3::new(j[0], j[1], j[2]),
            support_t: Vec3::new(j[3], j[4], j[5]),
            water,
            ..Default::default()
        };
        let (rj, rt, want) = b.received(met, kept[k], dt);
        // The shares unchanged, what stays owed, the water met carried into the next update.
        let scale = Vec3::new(j[0], j[1], j[2]).length() + Vec3::from_array(kept[k].owed).length();
        assert!(
            left[k].linear == kept[k].linear
                && left[k].spin == kept[k].spin
                && common::bodies::shares_agree(&left[k], &want, scale),
            "body {k}: share_sums left shares {:?}, the CPU {want:?}",
            left[k]
        );
        let want: Vec<f32> = rj.to_array().into_iter().chain(rt.to_array()).collect();
        for a in 0..6 {
            let (w, g) = (want[a] as f64, closed[k][a] - after_update[k][a]);
            // Rounded to 1 / FIXED_SCALE (1e-6 N s) once more, f32 to 1e-7 of the change.
            assert!(
                (w - g).abs() <= 2e-6 + 1e-5 * w.abs(),
                "body {k} sum {a}: the closing pass gave {g}, the CPU {w} (met {})",
                j[a]
            );
        }
        shared += (water > 0.0
            && b.inv_mass[0] > 0.0
            && (rj - Vec3::new(j[0], j[1], j[2])).length() > 1e-4) as usize;
    }
    assert!(shared > 0, "no body's sums changed in the closing pass");
}
