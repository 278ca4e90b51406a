//! Headless renderer on lavapipe: no validation errors, and water changes exactly the pixels
//! inside its projected mesh.

mod common;
use cascata::GpuFluid;
use cascata::fluid::Stage;
use cascata::render::{Camera, Renderer, SolidMesh};
use cascata::surface::{GpuSurface, SurfaceParams};
use glam::Vec3;

#[test]
fn water_changes_only_pixels_inside_its_projected_bounds() {
    let gpu = common::gpu();
    let p = common::box_params(Vec3::new(0.6, 0.4, 0.6), 4000);
    let mut f = GpuFluid::new(&gpu, p).unwrap();
    f.spawn_block(Vec3::new(0.2, 0.0, 0.2), [10, 8, 10])
        .unwrap();
    f.debug_stages(1e-4, &[Stage::Grid, Stage::Density])
        .unwrap();
    let mut surf = GpuSurface::new(&f, SurfaceParams::default()).unwrap();
    surf.update(&f).unwrap();
    let mesh = surf.read_mesh().unwrap();
    assert!(mesh.triangles() > 0);
    let floor = SolidMesh::cuboid(
        Vec3::new(-0.1, -0.05, -0.1),
        Vec3::new(0.7, 0.0, 0.7),
        [0.6, 0.55, 0.5, 1.0],
    );
    let (w, h) = (160, 120);
    let cam = Camera::overlooking(p.domain.min, p.domain.max);
    let mut r = Renderer::new(&gpu, w, h).unwrap();
    let with = r
        .render(&cam, std::slice::from_ref(&floor), Some(&surf))
        .unwrap();
    let without = r.render(&cam, std::slice::from_ref(&floor), None).unwrap();
    // Projected bounds of the water mesh, one pixel of margin.
    let vp = cam.view_proj(w as f32 / h as f32);
    let (mut lo, mut hi) = (glam::Vec2::splat(f32::MAX), glam::Vec2::splat(f32::MIN));
    for x in &mesh.positions {
        let c = vp * x.extend(1.0);
        let ndc = c.truncate() / c.w;
        let px = glam::Vec2::new(
            (ndc.x + 1.0) * 0.5 * w as f32,
            (1.0 - ndc.y) * 0.5 * h as f32,
        );
        lo = lo.min(px);
        hi = hi.max(px);
    }
    let mut changed = 0;
    for (x, y, a) in with.enumerate_pixels() {
        let b = without.get_pixel(x, y);
        if a != b {
            changed += 1;
            let (fx, fy) = (x as f32 + 0.5, y as f32 + 0.5);
            assert!(
                fx >= lo.x - 1.0 && fx <= hi.x + 1.0 && fy >= lo.y - 1.0 && fy <= hi.y + 1.0,
                "pixel ({x}, {y}) changed outside the water's bounds {lo}..{hi}"
            );
        }
    }
    assert!(changed > 100, "water changed only {changed} pixels");
    if let Ok(dir) = std::env::var("CASCATA_RENDER_OUT") {
        with.save(format!("{dir}/render_test.png")).unwrap();
    }
}

#[test]
fn bad_image_size_is_an_error() {
    assert!(Renderer::new(&common::gpu(), 0, 10).is_err());
}

#[test]
fn solid_meshes_of_colliders_are_their_shapes() {
    // Random shapes at random poses: each mesh is closed and outward (its divergence volume
    // is the shape's, within 2 % for the 64 x 32 tessellation of curved shapes, exact for
    // flat ones up to rounding), inside the collider's bounds, with unit normals; a whole set
    // gives one mesh per collider with a volume, and a segment is refused.
    use cascata::CascataError;
    use rand::Rng;
    use rapier3d::prelude::*;
    let mut r = common::rng("solid_meshes_of_colliders_are_their_shapes");
    let mut set = ColliderSet::new();
    let mut u = || r.random_range(0.03..0.2f32);
    let hull: Vec<Vector> = (0..12).map(|_| Vector::new(u(), u(), u())).collect();
    let shapes = [
        ColliderBuilder::ball(u()),
        ColliderBuilder::cuboid(u(), u(), u()),
        ColliderBuilder::capsule_y(u(), u()),
        ColliderBuilder::cylinder(u(), u()),
        ColliderBuilder::cone(u(), u()),
        ColliderBuilder::convex_hull(&hull).unwrap(),
    ];
    for b in shapes {
        let rot = glam::Quat::from_euler(
            glam::EulerRot::XYZ,
            r.random_range(-3.0..3.0),
            r.random_range(-3.0..3.0),
            r.random_range(-3.0..3.0),
        );
        let at = Vector::new(
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
        );
        set.insert(b.position(Pose::from_parts(at, rot)));
    }
    set.insert(ColliderBuilder::segment(
        Vector::ZERO,
        Vector::new(0.1, 0.0, 0.0),
    ));
    for (_, c) in set.iter() {
        let m = match SolidMesh::from_collider(c, [1.0; 4]) {
            Ok(m) => m,
            Err(CascataError::Unsupported { .. }) => {
                assert!(
                    c.shape().as_segment().is_some(),
                    "{:?} refused",
                    c.shape().shape_type()
                );
                continue;
            }
            Err(e) => panic!("{e}"),
        };
        assert!(c.shape().as_segment().is_none(), "a segment gave a mesh");
        assert_eq!(m.indices.len() % 3, 0);
        let mut vol = 0.0f64;
        for t in m.indices.chunks(3) {
            let [a, b, cc] = [0, 1, 2].map(|k| m.positions[t[k] as usize].as_dvec3());
            vol += a.dot(b.cross(cc)) / 6.0;
        }
        let want = c.volume() as f64;
        let curved = c.shape().as_cuboid().is_none() && c.shape().as_convex_polyhedron().is_none();
        let tol = if curved { 0.02 } else { 1e-4 };
        assert!(
            (vol / want - 1.0).abs() < tol,
            "{:?}: mesh volume {vol}, shape {want}",
            c.shape().shape_type()
        );
        let bb = c.compute_aabb();
        let e = Vec3::splat(1e-4);
        for (p, n) in m.positions.iter().zip(&m.normals) {
            assert!(p.cmpge(bb.mins - e).all() && p.cmple(bb.maxs + e).all());
            assert!((n.length() - 1.0).abs() < 1e-3);
        }
    }
    let all = SolidMesh::from_colliders(&set, |_, _| [1.0; 4]);
    assert_eq!(all.len(), set.len() - 1);
}
