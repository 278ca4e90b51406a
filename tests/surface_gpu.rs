//! GPU surface against its CPU twin, closed meshes, empty input and buffer growth.

mod common;
use cascata::fluid::Stage;
use cascata::surface::{GpuSurface, SurfaceParams, cpu};
use cascata::{FluidParams, GpuFluid};
use glam::Vec3;
use rand::Rng;

fn fluid_with(pos: &[Vec3], capacity: u32) -> (GpuFluid, FluidParams) {
    let p = common::box_params(Vec3::splat(0.6), capacity);
    let mut f = GpuFluid::new(&common::gpu(), p).unwrap();
    f.spawn(pos, &vec![Vec3::ZERO; pos.len()]).unwrap();
    // Densities for the field: grid + density, no motion.
    f.debug_stages(1e-4, &[Stage::Grid, Stage::Density])
        .unwrap();
    (f, p)
}

/// The domain, which the GPU clamps the mesh into.
fn clip(p: &FluidParams) -> Option<(Vec3, Vec3)> {
    Some((p.domain.min, p.domain.max))
}

fn random_clusters(r: &mut rand::rngs::StdRng) -> Vec<Vec3> {
    let mut pos = Vec::new();
    for _ in 0..r.random_range(2..5) {
        let c = Vec3::new(
            r.random_range(0.15..0.45),
            r.random_range(0.1..0.45),
            r.random_range(0.15..0.45),
        );
        let rad = r.random_range(0.02..0.08);
        let n = r.random_range(20..400);
        pos.extend(common::random_points(r, n, c - rad, c + rad));
    }
    pos
}

#[test]
fn field_and_marching_cubes_match_cpu() {
    let mut r = common::rng("field_and_marching_cubes_match_cpu");
    for _ in 0..3 {
        let pos = random_clusters(&mut r);
        let (mut f, p) = fluid_with(&pos, pos.len() as u32);
        let iso = r.random_range(0.3..0.7);
        let mut s = GpuSurface::new(
            &f,
            SurfaceParams {
                iso,
                ..Default::default()
            },
        )
        .unwrap();
        s.update(&f).unwrap();
        let (grid, phi_gpu) = s.read_field().unwrap();
        let gm = s.read_mesh().unwrap();
        let ps = f.particles().unwrap();
        // Field pass: same grid, node values within 1e-4 of the field's scale (f32 sums).
        let cpu_grid = {
            let (lo, hi) = ps
                .positions
                .iter()
                .fold((Vec3::MAX, Vec3::MIN), |(l, h), &x| (l.min(x), h.max(x)));
            cascata::surface::FieldGrid::around(lo, hi, p.h, 0.7 * p.spacing)
        };
        assert_eq!(grid.dims, cpu_grid.dims);
        assert!((grid.origin - cpu_grid.origin).length() < 1e-5);
        let phi_cpu = cpu::field(&grid, &ps.positions, &ps.densities, &p);
        let scale = phi_cpu.iter().cloned().fold(0.0, f32::max);
        for (i, (a, b)) in phi_gpu.iter().zip(&phi_cpu).enumerate() {
            assert!((a - b).abs() <= 1e-4 * scale, "node {i}: gpu {a} cpu {b}");
        }
        // Classification, scan and emission: exactly the CPU mesh of the GPU's field.
        let cm = cpu::marching_cubes(&grid, &phi_gpu, iso, clip(&p));
        assert_eq!(gm.indices, cm.indices);
        assert_eq!(gm.positions.len(), cm.positions.len());
        for (a, b) in gm.positions.iter().zip(&cm.positions) {
            assert!((*a - *b).length() < 1e-5, "vertex {a} vs {b}");
        }
        for (a, b) in gm.normals.iter().zip(&cm.normals) {
            assert!((*a - *b).length() < 1e-3, "normal {a} vs {b}");
        }
        // Whole pipeline against the all-CPU mesh: equal unless a node sits in the guard band
        // |phi - iso| < 1e-4 scale, where the two fields may classify it differently.
        let full = cpu::marching_cubes(&grid, &phi_cpu, iso, clip(&p));
        let guard = phi_cpu
            .iter()
            .filter(|&&v| (v - iso).abs() < 1e-4 * scale)
            .count();
        if guard == 0 {
            assert_eq!(full.indices, gm.indices);
        } else {
            let diff = full.triangles().abs_diff(gm.triangles());
            assert!(
                diff <= 12 * guard,
                "{diff} triangles differ with {guard} guard-band nodes"
            );
        }
        gm.check_closed_manifold()
            .expect("GPU mesh closed and manifold");
    }
}

#[test]
fn gpu_ball_is_closed_with_the_right_volume() {
    let p = common::box_params(Vec3::splat(0.6), 20_000);
    let c = Vec3::splat(0.3);
    let rad = 8.0 * p.spacing;
    let pos = common::ball_lattice(c, rad, p.spacing);
    let (f, _) = fluid_with(&pos, pos.len() as u32);
    let mut s = GpuSurface::new(&f, SurfaceParams::default()).unwrap();
    s.update(&f).unwrap();
    let m = s.read_mesh().unwrap();
    m.check_closed_manifold().expect("closed manifold");
    let v_ref = pos.len() as f64 * (p.spacing as f64).powi(3);
    let r_ref = (v_ref * 3.0 / (4.0 * std::f64::consts::PI)).cbrt();
    let r_mean = m
        .positions
        .iter()
        .map(|x| (*x - c).length() as f64)
        .sum::<f64>()
        / m.positions.len() as f64;
    assert!(
        (m.volume() / v_ref - 1.0).abs() < 0.10,
        "volume {} vs {v_ref}",
        m.volume()
    );
    assert!(
        (r_mean / r_ref - 1.0).abs() < 0.05,
        "radius {r_mean} vs {r_ref}"
    );
}

#[test]
fn no_fluid_gives_an_empty_mesh_and_no_error() {
    let p = common::box_params(Vec3::splat(0.6), 100);
    let f = GpuFluid::new(&common::gpu(), p).unwrap();
    let mut s = GpuSurface::new(&f, SurfaceParams::default()).unwrap();
    s.update(&f).unwrap();
    let st = s.state_sync().unwrap();
    assert_eq!((st.node_count, st.triangles, st.overflow), (0, 0, 0));
    assert_eq!(s.read_mesh().unwrap().triangles(), 0);
}

#[test]
fn overflow_keeps_the_last_mesh_and_the_next_frame_holds_the_whole_mesh() {
    let mut r = common::rng("overflow_keeps_the_last_mesh_and_the_next_frame_holds_the_whole_mesh");
    let pos = random_clusters(&mut r);
    let (mut f, p) = fluid_with(&pos, pos.len() as u32 + 2000);
    // Buffers far too small for the first frame: with no mesh drawn yet, the update grows
    // them and redoes the frame at once, so even the first frame has water.
    let small = SurfaceParams {
        max_nodes: 64,
        max_vertices: 16,
        max_triangles: 16,
        ..Default::default()
    };
    let mut s = GpuSurface::new(&f, small).unwrap();
    s.update(&f).unwrap();
    assert!(s.overflows() >= 1, "the first frame did not overflow");
    let (grid, phi) = s.read_field().unwrap();
    let want = cpu::marching_cubes(&grid, &phi, 0.5, clip(&p));
    assert!(want.triangles() > 16);
    assert_eq!(s.read_mesh().unwrap().indices, want.indices);
    assert_eq!(s.drawn_indices().unwrap() as usize, want.indices.len());
    // Water splashes out (a second, distant blob): the frame overflows the grown buffers.
    // The buffers and the draw arguments keep the last mesh, and the overflow is explicit.
    let far = common::ball_lattice(Vec3::new(0.52, 0.52, 0.52), 0.05, p.spacing);
    let near = common::ball_lattice(Vec3::new(0.08, 0.08, 0.08), 0.05, p.spacing);
    let splash = [far, near].concat();
    f.spawn(&splash, &vec![Vec3::ZERO; splash.len()]).unwrap();
    f.debug_stages(1e-4, &[Stage::Grid, Stage::Density])
        .unwrap();
    let before = s.overflows();
    s.update(&f).unwrap();
    let st = s.state_sync().unwrap();
    assert_ne!(
        st.overflow,
        0,
        "the splash fitted: {st:?}, {:?}",
        s.capacities()
    );
    assert_eq!(s.overflows(), before + 1);
    assert_eq!(s.drawn_indices().unwrap() as usize, want.indices.len());
    assert!(matches!(
        s.read_mesh(),
        Err(cascata::CascataError::SurfaceOverflow { .. })
    ));
    // The next frames grow (nodes first, then the vertices and triangles that a larger grid
    // reveals), keeping the last mesh drawn until one fits.
    let mut frames = 0;
    loop {
        s.update(&f).unwrap();
        frames += 1;
        let st = s.state_sync().unwrap();
        if st.overflow == 0 {
            break;
        }
        assert_eq!(s.drawn_indices().unwrap() as usize, want.indices.len());
        assert!(frames < 3, "{st:?} with capacities {:?}", s.capacities());
    }
    let (grid, phi) = s.read_field().unwrap();
    let want = cpu::marching_cubes(&grid, &phi, 0.5, clip(&p));
    assert_eq!(s.read_mesh().unwrap().indices, want.indices);
    assert_eq!(s.update_exact(&f).unwrap().indices, want.indices);
}

#[test]
fn a_growing_splash_never_draws_an_empty_frame_and_stays_in_the_domain() {
    // A dam break spreading over the floor from small buffers: every frame's draw arguments
    // hold a mesh, and no vertex lies outside the domain (the field's padding would put the
    // mesh up to a cell below the floor).
    let p = common::box_params(Vec3::new(0.8, 0.4, 0.4), 3000);
    let mut f = GpuFluid::new(&common::gpu(), p).unwrap();
    f.spawn_block(Vec3::splat(0.0), [10, 14, 18]).unwrap();
    let mut s = GpuSurface::new(
        &f,
        SurfaceParams {
            max_nodes: 4096,
            max_vertices: 256,
            max_triangles: 512,
            ..Default::default()
        },
    )
    .unwrap();
    let mut lowest = f32::MAX;
    for frame in 0..24 {
        f.step(1.0 / 60.0).unwrap();
        s.update(&f).unwrap();
        let drawn = s.drawn_indices().unwrap();
        assert!(drawn > 0, "frame {frame} drew no water");
        if let Ok(m) = s.read_mesh() {
            for x in &m.positions {
                assert!(
                    p.domain.contains(*x)
                        || (x.clamp(p.domain.min, p.domain.max) - *x).length() < 1e-6,
                    "frame {frame}: vertex {x} outside the domain"
                );
                lowest = lowest.min(x.y);
            }
        }
    }
    assert!(s.overflows() >= 1, "the splash never outgrew the buffers");
    assert!(
        lowest <= p.domain.min.y + 1e-5,
        "the mesh never reached the floor: {lowest}"
    );
}

/// Connected pieces of a welded mesh (triangles sharing a vertex are connected).
fn components(m: &cascata::surface::SurfaceMesh) -> usize {
    let n = m.positions.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for t in m.indices.chunks_exact(3) {
        let a = find(&mut parent, t[0] as usize);
        for &v in &t[1..] {
            let b = find(&mut parent, v as usize);
            parent[b] = a;
        }
    }
    let used: std::collections::BTreeSet<usize> = m
        .indices
        .iter()
        .map(|&v| find(&mut parent, v as usize))
        .collect();
    used.len()
}

/// A one-particle-wide falling stream (a column of particles whose gaps grow from s to a
/// random 1.3-1.38 h, as gravity stretches a poured stream) gives one connected surface; a
/// random lateral wobble of up to 0.1 s keeps it off the grid lines. Without the sparse-particle
/// volume boost the mesh falls apart into one blob per particle past gaps of 1.22 h.
#[test]
fn falling_stream_stays_one_surface() {
    let mut r = common::rng("falling_stream_stays_one_surface");
    let p0 = FluidParams::default();
    let (s, h) = (p0.spacing, p0.h);
    let widest = r.random_range(1.3..1.38) * h;
    let mut pos = Vec::new();
    let mut y = 0.55;
    let n = 10;
    for k in 0..n {
        let wobble = Vec3::new(r.random_range(-0.1..0.1), 0.0, r.random_range(-0.1..0.1)) * s;
        pos.push(Vec3::new(0.3, y, 0.3) + wobble);
        y -= s + (widest - s) * k as f32 / (n - 1) as f32;
    }
    assert!(y > 0.02, "the stream fits the domain");
    let (f, _) = fluid_with(&pos, 64);
    let mut surf = GpuSurface::new(&f, SurfaceParams::default()).unwrap();
    surf.update(&f).unwrap();
    let mesh = surf.read_mesh().unwrap();
    assert!(mesh.triangles() > 0);
    assert_eq!(components(&mesh), 1, "the stream broke into pieces");
}

/// `SurfaceParams::for_fluid` sizes the buffers from the domain: a 0.4 m deep pool filling a
/// 0.6 m basin (which the defaults' 65536 nodes cannot hold) meshes on its first update.
#[test]
fn buffers_sized_from_the_domain_do_not_overflow() {
    let p = FluidParams {
        capacity: 20_000,
        ..common::box_params(Vec3::new(0.6, 0.5, 0.6), 0)
    };
    let mut f = GpuFluid::new(&common::gpu(), p).unwrap();
    f.spawn_block(Vec3::ZERO, [30, 20, 30]).unwrap();
    f.debug_stages(1e-4, &[Stage::Grid, Stage::Density])
        .unwrap();
    // The defaults are too small: their first frame grows the buffers (and is redone).
    let mut defaults = GpuSurface::new(&f, SurfaceParams::default()).unwrap();
    let before = defaults.capacities();
    defaults.update(&f).unwrap();
    defaults.state_sync().unwrap();
    assert_ne!(
        defaults.capacities(),
        before,
        "the defaults fit: the test tests nothing"
    );
    // Sized from the domain, the first frame fits as it is.
    let mut s = GpuSurface::new(&f, SurfaceParams::for_fluid(&p)).unwrap();
    let before = s.capacities();
    s.update(&f).unwrap();
    let st = s.state_sync().unwrap();
    assert_eq!(s.capacities(), before, "{st:?}");
    assert_eq!(s.overflows(), 0, "{st:?}");
    assert!(st.triangles > 0);
}

/// Capacities past what one storage binding of the device holds are held to it (a frame that
/// needs more overflows and keeps its last mesh): a surface asked for 2^28 vertices and
/// triangles, 8 GiB and 3 GiB of buffers, is created within the device's limits, and meshes.
#[test]
fn capacities_past_the_device_limits_are_held_to_them() {
    let gpu = common::gpu();
    let p = FluidParams {
        capacity: 2000,
        ..common::box_params(Vec3::new(0.3, 0.3, 0.3), 0)
    };
    let mut f = GpuFluid::new(&gpu, p).unwrap();
    f.spawn_block(Vec3::ZERO, [10, 5, 10]).unwrap();
    f.debug_stages(1e-4, &[Stage::Grid, Stage::Density])
        .unwrap();
    let huge = SurfaceParams {
        max_vertices: 1 << 28,
        max_triangles: 1 << 28,
        ..SurfaceParams::for_fluid(&p)
    };
    let mut s = GpuSurface::new(&f, huge).unwrap();
    let l = gpu.device.limits();
    let bytes = l.max_storage_buffer_binding_size.min(l.max_buffer_size);
    let [nodes, vertices, triangles] = s.capacities();
    eprintln!(
        "binding limit {bytes} B: capacities {nodes} nodes, {vertices} vertices, {triangles} triangles"
    );
    assert!(vertices as u64 * cascata::surface::VERTEX_STRIDE <= bytes);
    assert!(triangles as u64 * 12 <= bytes);
    assert!(vertices < 1 << 28 && triangles < 1 << 28);
    s.update(&f).unwrap();
    let st = s.state_sync().unwrap();
    assert_eq!(st.overflow, 0, "{st:?}");
    assert!(st.triangles > 0, "{st:?}");
}
