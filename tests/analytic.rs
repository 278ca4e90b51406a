//! Checks the CPU twin cannot share an error with: direct lattice sums and Newton's third law.

mod common;
use cascata::sph::grid::{GridSpec, NeighbourGrid};
use cascata::sph::muller2003;
use cascata::{Domain, FluidParams};
use glam::Vec3;
use rand::Rng;

#[test]
fn lattice_density_equals_direct_summation() {
    let s = 0.02f32;
    let p = FluidParams {
        spacing: s,
        h: 2.0 * s,
        domain: Domain::new(Vec3::splat(-1.0), Vec3::splat(1.0)),
        capacity: 10_000,
        ..Default::default()
    };
    // Direct sum in f64 over the infinite lattice: m sum_{|n s| < h} 315/(64 pi h^9) (h^2 - r^2)^3.
    let h = p.h as f64;
    let m = p.rest_density as f64 * (s as f64).powi(3);
    let mut direct = 0.0;
    for x in -3i32..=3 {
        for y in -3i32..=3 {
            for z in -3i32..=3 {
                let r2 = ((x * x + y * y + z * z) as f64) * (s as f64).powi(2);
                if r2 < h * h {
                    direct += m * 315.0 / (64.0 * std::f64::consts::PI * h.powi(9))
                        * (h * h - r2).powi(3);
                }
            }
        }
    }
    assert!(
        (direct / p.rest_density as f64 - 1.0098).abs() < 5e-4,
        "direct sum {direct}"
    );
    let pos = cascata::block_positions(Vec3::splat(-0.1), [10, 10, 10], s);
    let grid = NeighbourGrid::build(GridSpec::new(&p), &pos);
    let sorted: Vec<Vec3> = grid.order.iter().map(|&i| pos[i as usize]).collect();
    let (rho, _) = muller2003::density(&grid, &sorted, &p);
    let centre = Vec3::splat(-0.1 + 5.0 * s + 0.5 * s);
    let i = sorted
        .iter()
        .position(|&x| (x - centre).length() < 1e-6)
        .unwrap();
    let rel = (rho[i] as f64 - direct).abs() / direct;
    assert!(rel < 1e-4, "solver {} vs direct {direct}", rho[i]);
}

#[test]
fn the_grid_visits_every_neighbour_whatever_its_split() {
    // Random points in a random box, some on the walls and outside it (clamped into the
    // border cells), some pairs at r just under h: for every split k in x the sweep visits
    // exactly the pairs a direct search over all pairs finds, each once.
    let mut r = common::rng("the_grid_visits_every_neighbour_whatever_its_split");
    let ext = Vec3::new(
        r.random_range(0.1..0.5),
        r.random_range(0.1..0.5),
        r.random_range(0.1..0.5),
    );
    let mut p = FluidParams {
        domain: Domain::new(Vec3::ZERO, ext),
        capacity: 1000,
        ..Default::default()
    };
    let h2 = p.h * p.h;
    let mut pos = common::random_points(&mut r, 400, -0.05 * ext, 1.05 * ext);
    for k in 0..200 {
        // Half of them across the y-z diagonals, where the sweep cuts the corner rows.
        let mut dir = common::random_points(&mut r, 1, Vec3::splat(-1.0), Vec3::ONE)[0];
        if k % 2 == 1 {
            dir = Vec3::new(0.2 * dir.x, dir.y.signum(), dir.z.signum());
        }
        let dir = dir.try_normalize().unwrap_or(Vec3::X);
        pos.push(pos[k] + dir * p.h * r.random_range(0.999..0.99999));
    }
    let mut want: Vec<Vec<usize>> = pos
        .iter()
        .map(|&a| {
            (0..pos.len())
                .filter(|&j| (a - pos[j]).length_squared() < h2)
                .collect()
        })
        .collect();
    want.iter_mut().for_each(|v| v.sort());
    for split in [None, Some(1), Some(2), Some(3), Some(4), Some(8)] {
        p.grid_split_x = split;
        let grid = NeighbourGrid::build(GridSpec::new(&p), &pos);
        let sorted: Vec<Vec3> = grid.order.iter().map(|&i| pos[i as usize]).collect();
        for (i, &a) in pos.iter().enumerate() {
            let mut got = Vec::new();
            grid.for_each_neighbour(&sorted, a, h2, |j, _, _| got.push(grid.order[j] as usize));
            got.sort();
            assert_eq!(got, want[i], "particle {i} at {a}, split {split:?}");
        }
    }
}

#[test]
fn the_sweep_cuts_its_rows_to_the_sphere_of_radius_h() {
    // The sweep's cells (`row_near`) against the whole 3 x 3 rows of 2k + 1 cells, over random
    // points inside a box: the sphere of radius h touches on average 76 % / 73.5 % / 71.6 % of
    // the box's volume at k = 1 / 2 / 4 (a Monte Carlo of the cut). The mean over 4000 points
    // has a standard error under 0.3 %, so the bounds hold for every seed; the whole rows
    // (no cut) give 100 %.
    let mut r = common::rng("the_sweep_cuts_its_rows_to_the_sphere_of_radius_h");
    let ext = Vec3::splat(r.random_range(0.4..0.8));
    for (k, want) in [(1, 0.764), (2, 0.735), (4, 0.716)] {
        let p = FluidParams {
            domain: Domain::new(Vec3::ZERO, ext),
            capacity: 1000,
            grid_split_x: Some(k),
            ..Default::default()
        };
        let spec = GridSpec::new(&p);
        let inner = common::random_points(&mut r, 4000, Vec3::splat(0.1), ext - 0.1);
        let mut kept = 0u64;
        for &a in &inner {
            let c = spec.coords(a);
            for (dy, dz) in (-1..=1).flat_map(|z| (-1..=1).map(move |y| (y, z))) {
                if let Some((first, end)) = spec.row_near(a, c, dy, dz, p.h * p.h) {
                    kept += (end - first) as u64;
                }
            }
        }
        let whole = inner.len() as u64 * 9 * (2 * k as u64 + 1);
        let share = kept as f64 / whole as f64;
        assert!(
            (share - want).abs() < 0.015,
            "k = {k}: {share:.4} of the cells kept"
        );
    }
}

#[test]
fn internal_forces_sum_to_zero() {
    let mut r = common::rng("internal_forces_sum_to_zero");
    let p = FluidParams {
        gravity: Vec3::ZERO,
        domain: Domain::new(Vec3::ZERO, Vec3::ONE),
        capacity: 4096,
        ..Default::default()
    };
    // A compressed jittered blob far from the walls (no wall terms).
    let pos = common::jittered_block(&mut r, Vec3::splat(0.4), [10, 10, 10], 0.9 * p.spacing, 0.3);
    let vel = common::random_velocities(&mut r, pos.len(), 1.0);
    let grid = NeighbourGrid::build(GridSpec::new(&p), &pos);
    let sp: Vec<Vec3> = grid.order.iter().map(|&i| pos[i as usize]).collect();
    let sv: Vec<Vec3> = grid.order.iter().map(|&i| vel[i as usize]).collect();
    let (rho, _) = muller2003::density(&grid, &sp, &p);
    let (acc, scale) = muller2003::accelerations(&grid, &sp, &sv, &rho, &p);
    let m = p.particle_mass();
    let total: glam::DVec3 = acc.iter().map(|a| (*a * m).as_dvec3()).sum();
    let mag: f64 = scale.iter().map(|&s| (s * m) as f64).sum();
    assert!(mag > 0.0);
    assert!(
        total.length() / mag < 1e-5,
        "net internal force {total} vs sum |f_ij| {mag}"
    );
}
