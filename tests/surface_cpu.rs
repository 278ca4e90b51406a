//! CPU marching cubes: closed manifold meshes with the right volume.

mod common;
use cascata::surface::{SurfaceParams, cpu};
use cascata::{Domain, FluidParams};
use glam::Vec3;
use rand::Rng;

fn params() -> FluidParams {
    FluidParams {
        domain: Domain::new(Vec3::ZERO, Vec3::splat(1.0)),
        capacity: 100_000,
        ..Default::default()
    }
}

/// Lattice points of a ball, with their SPH densities.
pub fn ball(p: &FluidParams, centre: Vec3, radius: f32) -> (Vec<Vec3>, Vec<f32>) {
    let pos = common::ball_lattice(centre, radius, p.spacing);
    let rho = densities(p, &pos);
    (pos, rho)
}

pub fn densities(p: &FluidParams, pos: &[Vec3]) -> Vec<f32> {
    use cascata::sph::grid::{GridSpec, NeighbourGrid};
    let g = NeighbourGrid::build(GridSpec::new(p), pos);
    let sorted: Vec<Vec3> = g.order.iter().map(|&i| pos[i as usize]).collect();
    let (rho_sorted, _) = cascata::sph::muller2003::density(&g, &sorted, p);
    let mut rho = vec![0.0; pos.len()];
    for (k, &i) in g.order.iter().enumerate() {
        rho[i as usize] = rho_sorted[k];
    }
    rho
}

#[test]
fn ball_gives_closed_manifold_with_right_volume_and_radius() {
    let p = params();
    let r = 10.0 * p.spacing;
    let c = Vec3::splat(0.5);
    let (pos, rho) = ball(&p, c, r);
    let m = cpu::extract(&pos, &rho, &p, &SurfaceParams::default());
    assert!(m.triangles() > 100);
    m.check_closed_manifold().expect("closed manifold");
    // The particles stand for N s^3 of water.
    let v_ref = pos.len() as f64 * (p.spacing as f64).powi(3);
    let r_ref = (v_ref * 3.0 / (4.0 * std::f64::consts::PI)).cbrt();
    let v = m.volume();
    let r_mean = m
        .positions
        .iter()
        .map(|x| (*x - c).length() as f64)
        .sum::<f64>()
        / m.positions.len() as f64;
    eprintln!("volume {v} vs {v_ref}, mean radius {r_mean} vs {r_ref}");
    assert!((v / v_ref - 1.0).abs() < 0.10, "volume {v} vs {v_ref}");
    assert!(
        (r_mean / r_ref - 1.0).abs() < 0.05,
        "radius {r_mean} vs {r_ref}"
    );
    // Normals point outward.
    let out = m
        .positions
        .iter()
        .zip(&m.normals)
        .filter(|(x, n)| (**x - c).dot(**n) > 0.0)
        .count();
    assert_eq!(out, m.positions.len());
}

#[test]
fn irregular_inputs_give_closed_manifolds() {
    let p = params();
    let mut r = common::rng("irregular_inputs_give_closed_manifolds");
    for trial in 0..12 {
        let mut pos = Vec::new();
        // Random clusters of random size ...
        for _ in 0..r.random_range(1..6) {
            let c = Vec3::new(
                r.random_range(0.2..0.8),
                r.random_range(0.2..0.8),
                r.random_range(0.2..0.8),
            );
            let rad = r.random_range(0.005..0.08);
            let k = r.random_range(1..200);
            pos.extend(common::random_points(&mut r, k, c - rad, c + rad));
        }
        // ... and a thin sheet, one particle thick.
        let y = r.random_range(0.2..0.8);
        for i in 0..15 {
            for k in 0..15 {
                pos.push(Vec3::new(0.2 + i as f32 * 0.02, y, 0.2 + k as f32 * 0.02));
            }
        }
        let rho = densities(&p, &pos);
        let iso = r.random_range(0.2..0.8);
        let s = SurfaceParams {
            iso,
            ..Default::default()
        };
        let m = cpu::extract(&pos, &rho, &p, &s);
        assert!(m.triangles() > 0, "trial {trial}");
        if let Err(e) = m.check_closed_manifold() {
            panic!("trial {trial} (iso {iso}): open or non-manifold edge {e:?}");
        }
        assert!(m.volume() > 0.0, "trial {trial}: inside-out mesh");
    }
}

#[test]
fn no_fluid_gives_an_empty_mesh() {
    let p = params();
    let m = cpu::extract(&[], &[], &p, &SurfaceParams::default());
    assert_eq!(m.triangles(), 0);
}

#[test]
fn random_fields_give_closed_manifolds() {
    // Independent random node values hit every case and every ambiguous face.
    let mut r = common::rng("random_fields_give_closed_manifolds");
    let grid = cascata::surface::FieldGrid {
        origin: Vec3::ZERO,
        cell: 0.01,
        dims: [9, 8, 7],
    };
    for trial in 0..200 {
        let [nx, ny, nz] = grid.dims;
        let mut phi = Vec::new();
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    let border =
                        x == 0 || y == 0 || z == 0 || x == nx - 1 || y == ny - 1 || z == nz - 1;
                    phi.push(if border {
                        0.0
                    } else {
                        r.random_range(0.0..1.0f32)
                    });
                }
            }
        }
        let m = cpu::marching_cubes(&grid, &phi, 0.5, None);
        if let Err(e) = m.check_closed_manifold() {
            panic!("trial {trial}: open or non-manifold edge {e:?}");
        }
    }
}

#[test]
fn exports_write_every_vertex_and_face() {
    use cascata::surface::export;
    let p = params();
    let (pos, rho) = ball(&p, Vec3::splat(0.5), 5.0 * p.spacing);
    let m = cpu::extract(&pos, &rho, &p, &SurfaceParams::default());
    let mut ply = Vec::new();
    export::write_ply(&m, &mut ply).unwrap();
    let ply = String::from_utf8(ply).unwrap();
    assert!(ply.contains(&format!("element vertex {}", m.positions.len())));
    assert!(ply.contains(&format!("element face {}", m.triangles())));
    let body = ply.split("end_header\n").nth(1).unwrap();
    assert_eq!(body.lines().count(), m.positions.len() + m.triangles());
    let mut obj = Vec::new();
    export::write_obj(&m, &mut obj).unwrap();
    let obj = String::from_utf8(obj).unwrap();
    assert_eq!(
        obj.lines().filter(|l| l.starts_with("v ")).count(),
        m.positions.len()
    );
    assert_eq!(
        obj.lines().filter(|l| l.starts_with("f ")).count(),
        m.triangles()
    );
    // OBJ indices are 1-based and in range.
    let max = obj
        .lines()
        .filter(|l| l.starts_with("f "))
        .flat_map(|l| {
            l[2..]
                .split(' ')
                .map(|t| t.split("//").next().unwrap().parse::<usize>().unwrap())
        })
        .max()
        .unwrap();
    assert_eq!(max, m.positions.len());
    let mut pts = Vec::new();
    export::write_particles_ply(&pos, &[], &mut pts).unwrap();
    assert!(
        String::from_utf8(pts)
            .unwrap()
            .contains(&format!("element vertex {}", pos.len()))
    );
}
