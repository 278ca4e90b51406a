//! The default solver against experiment: the surge front of a collapsing column a wide and
//! 2a high (Koshizuka and Oka 1996, MPS paper, Fig. of the front Z = z / a against
//! T = t sqrt(2 g / a); Martin and Moyce 1952, Phil. Trans. R. Soc. A 244, n^2 = 2, a = 2.25 in).
//! The points are read off the published figures (as tabulated by PySPH's
//! `examples/db_exp_data.py`).

mod common;
use cascata::{Domain, FluidParams, GpuFluid, Solver};
use glam::Vec3;

/// (T, Z) of Koshizuka and Oka (1996).
const KOSHIZUKA_OKA: [(f32, f32); 8] = [
    (0.381, 1.111),
    (0.769, 1.252),
    (1.153, 1.505),
    (1.537, 1.892),
    (1.935, 2.241),
    (2.323, 2.615),
    (2.719, 3.003),
    (3.096, 3.624),
];

/// (T, Z) of Martin and Moyce (1952), n^2 = 2, a = 2.25 in.
const MARTIN_MOYCE: [(f32, f32); 4] = [
    (0.832, 1.217),
    (1.219, 1.474),
    (1.997, 2.292),
    (2.547, 2.995),
];

/// Linear interpolation of the (T, Z) samples at `t`.
fn at(samples: &[(f32, f32)], t: f32) -> f32 {
    let k = samples
        .windows(2)
        .position(|w| t <= w[1].0)
        .unwrap_or(samples.len() - 2);
    let ((t0, z0), (t1, z1)) = (samples[k], samples[k + 1]);
    z0 + (z1 - z0) * (t - t0) / (t1 - t0)
}

#[test]
fn the_dam_break_front_follows_the_experiments() {
    // A quasi-2D column (4 particles deep between closed walls), a = 20 spacings, 40 high, on
    // the floor of a tank 4.5 a long; the default solver (PBF) and frames of 1/60 s.
    let gpu = common::gpu();
    let s = 0.02;
    let (na, depth) = (20u32, 4u32);
    let a = na as f32 * s;
    let p = FluidParams {
        domain: Domain::new(Vec3::ZERO, Vec3::new(4.5 * a, 2.5 * a, depth as f32 * s)),
        capacity: na * 2 * na * depth,
        ..Default::default()
    };
    assert!(matches!(p.solver, Solver::Pbf(_)), "not the default solver");
    let mut f = GpuFluid::new(&gpu, p).unwrap();
    f.spawn_block(Vec3::ZERO, [na, 2 * na, depth]).unwrap();
    let scale = (2.0 * 9.81 / a).sqrt();
    // The front: the farthest particle on the floor (within 2 s of it, the surge's toe; the
    // second farthest, so that one stray drop does not count), plus a particle radius (the
    // column's face at t = 0 is at x = a).
    let front = |f: &mut GpuFluid| -> f32 {
        let mut x: Vec<f32> = f
            .particles()
            .unwrap()
            .positions
            .iter()
            .filter(|v| v.y < 2.0 * s)
            .map(|v| v.x)
            .collect();
        x.sort_by(f32::total_cmp);
        (x[x.len() - 2] + 0.5 * s) / a
    };
    let mut curve = vec![(0.0, front(&mut f))];
    let dt = 1.0 / 60.0;
    let mut t = 0.0;
    while t * scale < 3.0 {
        f.step(dt).unwrap();
        t += dt;
        curve.push((t * scale, front(&mut f)));
    }
    eprintln!("simulated (T, Z): {curve:?}");
    let mut worst = (0.0f32, "", 0.0f32);
    for (name, data) in [
        ("Koshizuka and Oka", &KOSHIZUKA_OKA[..]),
        ("Martin and Moyce", &MARTIN_MOYCE[..]),
    ] {
        for &(tt, z) in data.iter().filter(|(tt, _)| *tt <= 3.0) {
            let sim = at(&curve, tt);
            eprintln!(
                "{name}: T {tt:.3}: experiment {z:.3}, simulated {sim:.3} ({:+.1} %)",
                (sim / z - 1.0) * 100.0
            );
            if (sim / z - 1.0).abs() > worst.0.abs() {
                worst = (sim / z - 1.0, name, tt);
            }
        }
    }
    assert!(
        worst.0.abs() <= 0.10,
        "front {:+.1} % off {} at T = {}",
        worst.0 * 100.0,
        worst.1,
        worst.2
    );
}
