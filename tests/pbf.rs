//! The position-based model's CPU reference (Macklin and Müller 2013): conservation and
//! convergence properties that hold for any input.

mod common;
use cascata::sph::grid::{GridSpec, NeighbourGrid};
use cascata::sph::pbf2013::{self, PbfParams};
use cascata::{Domain, FluidParams};
use glam::Vec3;
use rand::Rng;

/// A 1 m box: a blob in its middle is farther than h from every wall.
fn params() -> FluidParams {
    FluidParams {
        domain: Domain::new(Vec3::ZERO, Vec3::ONE),
        capacity: 20_000,
        ..Default::default()
    }
}

/// `pos` sorted into the grid (the order every pass works in) and their neighbour lists.
fn sorted(p: &FluidParams, pos: &[Vec3]) -> (Vec<Vec<u32>>, Vec<Vec3>) {
    let g = NeighbourGrid::build(GridSpec::new(p), pos);
    let s: Vec<Vec3> = g.order.iter().map(|&i| pos[i as usize]).collect();
    (pbf2013::neighbour_lists(&g, &s, p), s)
}

#[test]
fn position_corrections_conserve_momentum() {
    // Pair terms are antisymmetric (lambda_i + lambda_j + s_corr is symmetric, grad W is
    // not): away from the walls the corrections sum to zero, whatever the positions.
    let mut r = common::rng("position_corrections_conserve_momentum");
    let p = params();
    let s = PbfParams {
        scorr_k: r.random_range(0.0..0.3),
        ..Default::default()
    };
    let spacing = p.spacing * r.random_range(0.8..1.1);
    let pos = common::jittered_block(&mut r, Vec3::splat(0.35), [12, 12, 12], spacing, 0.3);
    let (g, x) = sorted(&p, &pos);
    let terms = pbf2013::constraint_terms(&g, &x, &p);
    let dx = pbf2013::corrections(&g, &x, &terms, &p, &s, 1.0);
    let sum: Vec3 = dx.iter().sum();
    let scale: f32 = dx.iter().map(|d| d.length()).sum();
    assert!(scale > 0.0, "no correction at all");
    // f32 sums of ~1700 terms of mixed sign: 1e-4 of the total magnitude.
    assert!(
        sum.length() <= 1e-4 * scale,
        "corrections sum to {sum} of {scale}"
    );
}

#[test]
fn iterations_take_a_compressed_block_to_rest_density() {
    // A block squeezed to 0.85 of the rest spacing (rho about 1.6 rho0): iterations of lambda
    // and correction lower the interior's mean constraint (measured: 0.64 -> 0.04-0.05 in
    // ten), and ten of them take it below a fifth of where it started. The walls are far: this
    // is the model alone.
    let mut r = common::rng("iterations_take_a_compressed_block_to_rest_density");
    let p = params();
    let s = PbfParams::default();
    let mut x = common::jittered_block(
        &mut r,
        Vec3::splat(0.3),
        [16, 16, 16],
        0.85 * p.spacing,
        0.1,
    );
    let centre = Vec3::splat(0.3) + Vec3::splat(8.0 * 0.85 * p.spacing);
    let interior = |x: &Vec3| (*x - centre).abs().max_element() < 4.0 * p.spacing;
    let mean_c = |x: &[Vec3]| {
        let (g, xs) = sorted(&p, x);
        let (rho, _) = pbf2013::lambdas(&g, &xs, &p, &s);
        let c: Vec<f32> = xs
            .iter()
            .zip(&rho)
            .filter(|(x, _)| interior(x))
            .map(|(_, r)| (r / p.rest_density - 1.0).abs())
            .collect();
        c.iter().sum::<f32>() / c.len() as f32
    };
    let start = mean_c(&x);
    assert!(start > 0.3, "the block is not compressed: mean |C| {start}");
    let mut last = start;
    for it in 0..10 {
        let (g, xs) = sorted(&p, &x);
        let terms = pbf2013::constraint_terms(&g, &xs, &p);
        let dx = pbf2013::corrections(&g, &xs, &terms, &p, &s, 1.0);
        x = xs.iter().zip(&dx).map(|(a, d)| *a + *d).collect();
        let now = mean_c(&x);
        // The first two Jacobi steps overshoot where the jitter is, then it falls (measured
        // over 761 seeds: the worst of the first two iterations 1.05x the start in the median,
        // 1.10x at the 99th percentile, 1.17x at most; the 10th 0.06-0.08x). A rise past
        // 1.5x is a diverging iteration, not the overshoot.
        assert!(
            now < 1.5 * start,
            "iteration {it}: mean |C| rose from {start} to {now}"
        );
        assert!(
            x.iter().all(|v| v.is_finite()),
            "iteration {it}: non-finite"
        );
        last = now;
    }
    assert!(
        last < 0.2 * start,
        "mean |C| {start} -> {last} after 10 iterations"
    );
}

#[test]
fn xsph_keeps_a_uniform_flow_and_smooths_a_random_one() {
    let mut r = common::rng("xsph_keeps_a_uniform_flow_and_smooths_a_random_one");
    let p = params();
    let pos = common::jittered_block(&mut r, Vec3::splat(0.35), [10, 10, 10], p.spacing, 0.3);
    let (g, x) = sorted(&p, &pos);
    let (rho, _) = pbf2013::lambdas(&g, &x, &p, &PbfParams::default());
    let u = Vec3::new(r.random_range(-2.0..2.0), 0.5, r.random_range(-2.0..2.0));
    let uniform = vec![u; x.len()];
    let c = r.random_range(0.005..0.1);
    let seen =
        |v: &[Vec3]| -> Vec<(Vec3, f32)> { v.iter().copied().zip(rho.iter().copied()).collect() };
    for v in pbf2013::xsph(&g, &x, &uniform, &seen(&uniform), &p, c) {
        assert!((v - u).length() <= 1e-5 * u.length(), "{v} vs {u}");
    }
    let noisy = common::random_velocities(&mut r, x.len(), 1.0);
    let smooth = pbf2013::xsph(&g, &x, &noisy, &seen(&noisy), &p, c);
    let spread = |v: &[Vec3]| {
        let m: Vec3 = v.iter().sum::<Vec3>() / v.len() as f32;
        v.iter().map(|x| (*x - m).length_squared()).sum::<f32>()
    };
    assert!(
        spread(&smooth) < spread(&noisy),
        "XSPH did not smooth the velocities"
    );
}

#[test]
fn predict_is_a_free_flight_step_and_bad_settings_are_errors() {
    let (x, v) = pbf2013::predict(&[Vec3::ZERO], &[Vec3::X], Vec3::new(0.0, -9.81, 0.0), 0.01);
    assert!((v[0] - Vec3::new(1.0, -0.0981, 0.0)).length() < 1e-6);
    assert!((x[0] - 0.01 * v[0]).length() < 1e-7);
    assert!(PbfParams::default().validate().is_ok());
    for bad in [
        PbfParams {
            iterations: 0,
            ..Default::default()
        },
        PbfParams {
            relaxation: f32::NAN,
            ..Default::default()
        },
        PbfParams {
            xsph: 2.0,
            ..Default::default()
        },
        PbfParams {
            max_speed: Some(0.0),
            ..Default::default()
        },
        PbfParams {
            max_speed: Some(f32::NAN),
            ..Default::default()
        },
    ] {
        let e = bad.validate().expect_err(&format!("{bad:?} accepted"));
        assert!(e.to_string().contains("pbf."), "{e} names no setting");
    }
    // The speed limit: a slower velocity as is, a faster one along itself at the limit.
    let v = Vec3::new(3.0, -4.0, 0.0);
    assert_eq!(pbf2013::clamp_speed(v, None), v);
    assert_eq!(pbf2013::clamp_speed(v, Some(6.0)), v);
    assert!((pbf2013::clamp_speed(v, Some(2.5)) - 0.5 * v).length() < 1e-6);
}

#[test]
fn neighbour_lists_hold_twice_a_rest_lattices_neighbours() {
    // For any h / s (and particle mass), a list has room for twice the neighbours a particle
    // has within h in a cubic lattice at the spawn spacing and at the pitch at which the mass
    // gives rho0, in words of 4.
    let mut r = common::rng("neighbour_lists_hold_twice_a_rest_lattices_neighbours");
    for _ in 0..20 {
        let mut p = params();
        p.h = p.spacing * r.random_range(1.0..3.0);
        p.mass = r
            .random_bool(0.5)
            .then(|| r.random_range(0.5..2.0) * p.particle_mass());
        let len = pbf2013::list_len(&p);
        assert_eq!(len % 4, 0, "{len} entries");
        for pitch in [p.spacing, (p.particle_mass() / p.rest_density).cbrt()] {
            let n = (p.h / pitch).ceil() as i32 + 1;
            let mut count = 0;
            for x in -n..=n {
                for y in -n..=n {
                    for z in -n..=n {
                        let d = Vec3::new(x as f32, y as f32, z as f32) * pitch;
                        count += (d != Vec3::ZERO && d.length() < p.h) as u32;
                    }
                }
            }
            assert!(
                len >= 2 * count,
                "h / pitch {}: {len} entries for {count} neighbours at rest",
                p.h / pitch
            );
        }
    }
}
