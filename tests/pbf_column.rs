//! Settled water under the position-based solver: incompressibility and hydrostatic height,
//! measured on the CPU from read-back positions.

mod common;
use cascata::sph::grid::{GridSpec, NeighbourGrid};
use cascata::sph::muller2003;
use cascata::{Domain, FluidParams, GpuFluid, PbfParams, Solver};
use glam::Vec3;

struct Settled {
    mean: f32,
    p95: f32,
    height: f32,
    want_height: f32,
}

/// A column `cols` x `depth` x `cols` particles in a box just as wide, settled for `secs`.
fn settle(cols: u32, depth: u32, s: PbfParams, secs: f32) -> Settled {
    let gpu = common::gpu();
    let sp = 0.02;
    let w = cols as f32 * sp;
    let p = FluidParams {
        solver: Solver::Pbf(s),
        domain: Domain::new(Vec3::ZERO, Vec3::new(w, depth as f32 * sp * 1.5, w)),
        capacity: cols * cols * depth,
        ..Default::default()
    };
    let mut f = GpuFluid::new(&gpu, p).unwrap();
    f.spawn_block(Vec3::ZERO, [cols, depth, cols]).unwrap();
    let frames = (secs * 60.0) as u32;
    for _ in 0..frames {
        f.step(1.0 / 60.0).unwrap();
    }
    let parts = f.particles().unwrap();
    let x = &parts.positions;
    let grid = NeighbourGrid::build(GridSpec::new(&p), x);
    let sorted: Vec<Vec3> = grid.order.iter().map(|&i| x[i as usize]).collect();
    let (rho, _) = muller2003::density(&grid, &sorted, &p);
    let top = sorted.iter().map(|v| v.y).fold(0.0f32, f32::max);
    let mut inner: Vec<f32> = sorted
        .iter()
        .zip(&rho)
        .filter(|(v, _)| v.y < top - p.h)
        .map(|(_, r)| r / p.rest_density)
        .collect();
    inner.sort_by(f32::total_cmp);
    let mean = inner.iter().sum::<f32>() / inner.len() as f32;
    let p95 = inner[inner.len() * 95 / 100];
    // Height of the water from its centroid: a column of uniform density from the floor to H
    // has its mean particle height at H / 2 (a rest lattice's exactly).
    let height = 2.0 * x.iter().map(|v| v.y).sum::<f32>() / x.len() as f32;
    let ke = parts
        .velocities
        .iter()
        .map(|v| v.length_squared())
        .sum::<f32>()
        / x.len() as f32;
    eprintln!("mean v^2 {ke:.2e}, top {top}");
    let mut prof = vec![(0.0f32, 0u32); 40];
    for (v, r) in sorted.iter().zip(&rho) {
        let l = ((v.y / (3.0 * sp)) as usize).min(39);
        prof[l].0 += r / p.rest_density;
        prof[l].1 += 1;
    }
    let line: Vec<String> = prof
        .iter()
        .filter(|a| a.1 > 0)
        .map(|(a, n)| format!("{:.3}/{}", a / *n as f32, n))
        .collect();
    eprintln!("profile (3 s bins from the floor): {}", line.join(" "));
    let want_height = x.len() as f32 * sp * sp * sp / (w * w);
    Settled {
        mean,
        p95,
        height,
        want_height,
    }
}

#[test]
#[ignore]
fn explore() {
    let depth: u32 = std::env::var("DEPTH")
        .map(|v| v.parse().unwrap())
        .unwrap_or(30);
    let omega: f32 = std::env::var("OMEGA")
        .map(|v| v.parse().unwrap())
        .unwrap_or(1.0);
    let cols: u32 = std::env::var("COLS")
        .map(|v| v.parse().unwrap())
        .unwrap_or(4);
    let list: Vec<(u32, u32)> = std::env::var("CASES")
        .unwrap_or("3x3,4x4,6x4".into())
        .split(',')
        .map(|c| {
            let (a, b) = c.split_once('x').unwrap();
            (a.parse().unwrap(), b.parse().unwrap())
        })
        .collect();
    for (n, it) in list {
        let s = PbfParams {
            substeps: n,
            iterations: it,
            over_relaxation: omega,
            xsph: std::env::var("XSPH")
                .map(|v| v.parse().unwrap())
                .unwrap_or(0.01),
            ..Default::default()
        };
        let t = std::time::Instant::now();
        let r = settle(
            cols,
            depth,
            s,
            std::env::var("SECS")
                .map(|v| v.parse().unwrap())
                .unwrap_or(3.0),
        );
        eprintln!(
            "{n}x{it}: mean {:.4} p95 {:.4} height {:.4} want {:.4} ({:.1}s)",
            r.mean,
            r.p95,
            r.height,
            r.want_height,
            t.elapsed().as_secs_f32()
        );
    }
}
