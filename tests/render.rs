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
