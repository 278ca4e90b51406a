//! Whole-solver behaviour of WCSPH on the GPU (lavapipe in CI): conservation of the particle count,
//! walls, hydrostatic rest, quarantine, open sides, and agreement with the CPU solver.

mod common;
use cascata::{CpuFluid, Domain, FluidParams, GpuFluid, OpenSides, Solver};
use glam::Vec3;
use rand::Rng;

#[test]
fn closed_box_run_keeps_every_particle_inside() {
    let gpu = common::gpu();
    let mut r = common::rng("closed_box_run_keeps_every_particle_inside");
    let p = FluidParams {
        wall_restitution: r.random_range(0.0..1.0),
        ..common::box_params(Vec3::new(0.32, 0.3, 0.12), 1024)
    };
    let mut f = GpuFluid::new(&gpu, p).unwrap();
    let pos = common::jittered_block(&mut r, Vec3::ZERO, [6, 12, 6], p.spacing, 0.2);
    let vel = common::random_velocities(&mut r, pos.len(), 0.5);
    f.spawn(&pos, &vel).unwrap();
    let n = pos.len() as u32;
    let mut worst_pen = 0.0f32;
    for step in 0..2000 {
        f.step_fixed(2e-4).unwrap();
        // Penetration is measured before the wall response: clamping cannot hide it.
        let st = f.stats_sync().unwrap();
        worst_pen = worst_pen.max(st.max_wall_penetration);
        assert_eq!(st.alive, n, "step {step}");
        assert_eq!(st.removed_escaped + st.removed_non_finite, 0, "step {step}");
        if step % 250 == 249 {
            let ps = f.particles().unwrap();
            assert_eq!(ps.len(), n as usize);
            for x in &ps.positions {
                assert!(x.is_finite() && p.domain.contains(*x), "step {step}: {x}");
            }
        }
    }
    assert!(worst_pen > 0.0, "the fluid should touch the walls");
    assert!(
        worst_pen < 0.1 * p.h,
        "penetration {worst_pen} m before the wall response"
    );
}

/// Settles a column filling the box floor for `seconds`; returns (height / expected,
/// interior mean density / expected, final KE / peak KE, final KE / (M g H)).
fn settle_column(stiffness: f32, seconds: f32) -> (f32, f32, f64, f64) {
    let gpu = common::gpu();
    let s = 0.02;
    let (nx, ny) = (8u32, 16u32);
    let p = FluidParams {
        stiffness,
        ..common::box_params(Vec3::new(nx as f32 * s, 0.6, nx as f32 * s), nx * ny * nx)
    };
    let mut f = GpuFluid::new(&gpu, p).unwrap();
    f.spawn_block(Vec3::ZERO, [nx, ny, nx]).unwrap();
    let m = p.particle_mass();
    let frames = (seconds * 60.0) as u32;
    let mut peak = 0.0f64;
    let mut ke = 0.0;
    for k in 0..frames {
        f.step(1.0 / 60.0).unwrap();
        if k % 6 == 5 || k + 1 == frames {
            ke = f.particles().unwrap().kinetic_energy(m);
            peak = peak.max(ke);
        }
    }
    let ps = f.particles().unwrap();
    let g = p.gravity.length();
    // Hydrostatic: rho(depth) = rho0 (1 + g depth / k), so the column of mass M over area A
    // has mean density rho0 (1 + g H / 2k) and height M / (A rho_mean).
    let area = p.domain.extent().x * p.domain.extent().z;
    let mass = m * ps.len() as f32;
    let h0 = mass / (area * p.rest_density);
    let h_exp = h0 / (1.0 + g * h0 / (2.0 * stiffness));
    // A column of uniform density has its particles' mean height at H / 2.
    let h_meas = 2.0 * ps.positions.iter().map(|x| x.y).sum::<f32>() / ps.len() as f32;
    let (mut sum, mut want, mut cnt) = (0.0f32, 0.0f32, 0);
    for (x, rho) in ps.positions.iter().zip(&ps.densities) {
        if x.y < h_meas - p.h {
            sum += rho;
            want += p.rest_density * (1.0 + g * (h_meas - x.y) / stiffness);
            cnt += 1;
        }
    }
    let rho_ratio = if cnt > 0 { sum / want } else { 0.0 };
    let ke_pot = (mass * g * h_exp) as f64;
    eprintln!(
        "k {stiffness}: height {h_meas:.4} (expected {h_exp:.4}), density ratio {rho_ratio:.4}, KE {ke:.3e} J (peak {peak:.3e})"
    );
    (h_meas / h_exp, rho_ratio, ke / peak.max(1e-30), ke / ke_pot)
}

#[test]
fn resting_column_settles_to_hydrostatic_height_and_density() {
    let (h, rho, decay, ke) = settle_column(1600.0, 1.5);
    assert!((h - 1.0).abs() < 0.03, "height ratio {h}");
    assert!((rho - 1.0).abs() < 0.03, "density ratio {rho}");
    assert!(
        decay < 0.2,
        "kinetic energy did not decay: final / peak = {decay}"
    );
    // The settled column keeps a residual slosh: over 10 runs (GPU sort order varies) its KE was
    // 0.05 to 0.4 % of M g H, at 1.5 s and at 2 s alike, against about 5 % at the release's
    // peak (the decay check above).
    assert!(ke < 1e-2, "kinetic energy {ke} of M g H still");
    // Negative control: without pressure the same criteria must fail.
    let (h, rho, _, _) = settle_column(1.0, 0.5);
    assert!(
        (h - 1.0).abs() > 0.03 || (rho - 1.0).abs() > 0.03,
        "a pressureless column passed the hydrostatic check: height {h}, density {rho}"
    );
}

#[test]
fn quarantine_removes_a_non_finite_particle() {
    let gpu = common::gpu();
    let mut r = common::rng("quarantine_removes_a_non_finite_particle");
    let p = common::box_params(Vec3::new(0.3, 0.3, 0.3), 2000);
    let mut f = GpuFluid::new(&gpu, p).unwrap();
    f.spawn_block(Vec3::splat(0.02), [8, 8, 8]).unwrap();
    f.step(1.0 / 60.0).unwrap();
    let victim = r.random_range(0..512);
    assert!(f.poison_particle(victim).unwrap());
    f.step(1.0 / 60.0).unwrap();
    let st = f.stats_sync().unwrap();
    assert_eq!(st.removed_non_finite, 1);
    assert_eq!(st.alive, 511);
    let ps = f.particles().unwrap();
    assert_eq!(ps.len(), 511);
    assert!(!ps.ids.contains(&victim));
    for (x, v) in ps.positions.iter().zip(&ps.velocities) {
        assert!(x.is_finite() && v.is_finite());
    }
    // The CPU solver does the same.
    let mut c = CpuFluid::new(p).unwrap();
    c.spawn_block(Vec3::splat(0.02), [8, 8, 8]).unwrap();
    assert!(c.poison_particle(victim));
    c.step(1.0 / 60.0).unwrap();
    assert_eq!(c.stats().removed_non_finite, 1);
    assert_eq!(c.particles().len(), 511);
}

#[test]
fn open_sides_remove_and_count_leaving_particles() {
    let gpu = common::gpu();
    let mut r = common::rng("open_sides_remove_and_count_leaving_particles");
    let p = FluidParams {
        gravity: Vec3::ZERO,
        open: OpenSides {
            pos_x: true,
            ..Default::default()
        },
        ..common::box_params(Vec3::new(0.4, 0.2, 0.2), 1000)
    };
    let mut f = GpuFluid::new(&gpu, p).unwrap();
    let pos = common::random_points(&mut r, 800, Vec3::splat(0.01), Vec3::new(0.39, 0.19, 0.19));
    let vel: Vec<Vec3> = (0..800)
        .map(|_| Vec3::new(r.random_range(0.5..3.0), r.random_range(-0.2..0.2), 0.0))
        .collect();
    f.spawn(&pos, &vel).unwrap();
    for _ in 0..6 {
        f.step(1.0 / 60.0).unwrap();
    }
    let st = f.stats_sync().unwrap();
    let ps = f.particles().unwrap();
    assert!(st.removed_escaped > 100, "escaped {}", st.removed_escaped);
    assert_eq!(st.alive + st.removed_escaped, 800);
    assert_eq!(ps.len() as u32, st.alive);
    assert!(ps.positions.iter().all(|x| p.domain.contains(*x)));
    // Freed capacity can be used again.
    let again = common::random_points(
        &mut r,
        st.removed_escaped as usize,
        Vec3::splat(0.05),
        Vec3::splat(0.15),
    );
    f.spawn(&again, &vec![Vec3::ZERO; again.len()]).unwrap();
    assert_eq!(f.stats_sync().unwrap().alive, 800);
}

#[test]
fn adaptive_gpu_frame_matches_cpu_frame() {
    let gpu = common::gpu();
    let p = FluidParams {
        solver: Solver::Wcsph,
        domain: Domain::new(Vec3::ZERO, Vec3::new(0.4, 0.4, 0.12)),
        capacity: 800,
        ..Default::default()
    };
    let mut g = GpuFluid::new(&gpu, p).unwrap();
    let mut c = CpuFluid::new(p).unwrap();
    g.spawn_block(Vec3::ZERO, [6, 12, 6]).unwrap();
    c.spawn_block(Vec3::ZERO, [6, 12, 6]).unwrap();
    for frame in 0..2 {
        g.step(1.0 / 60.0).unwrap();
        c.step(1.0 / 60.0).unwrap();
        let (gs, cs) = (g.stats_sync().unwrap(), c.stats());
        assert_eq!(gs.substeps, cs.substeps, "frame {frame}");
        assert!((gs.time_debt - cs.time_debt).abs() < 1e-6);
        let (gp, cp) = (g.particles().unwrap(), c.particles());
        assert_eq!(gp.ids, cp.ids);
        let worst = gp
            .positions
            .iter()
            .zip(&cp.positions)
            .map(|(a, b)| (*a - *b).length())
            .fold(0.0, f32::max);
        assert!(worst < 1e-4, "frame {frame}: positions differ by {worst} m");
    }
    // The Courant limit holds: c = 40 m/s, h = 0.04 m, lambda = 0.2 -> <= 2e-4 s.
    assert!(c.stats().last_dt <= 0.2 * 0.04 / 40.0 + 1e-9);
}
