//! Gravity changed while the water runs (`GpuFluid::set_gravity`), as a game changes its
//! physics world's: the water falls the new way from the next step on; a non-finite one is a
//! typed error naming its component, and nothing changes.

mod common;
use cascata::{CascataError, Domain, FluidParams, GpuFluid, PbfParams, Solver};
use glam::Vec3;
use rand::Rng;

#[test]
fn water_falls_the_way_gravity_is_set() {
    let gpu = common::gpu();
    let mut r = common::rng("water_falls_the_way_gravity_is_set");
    let p = FluidParams {
        solver: Solver::Pbf(PbfParams::default()),
        domain: Domain::new(Vec3::ZERO, Vec3::splat(1.0)),
        capacity: 512,
        ..Default::default()
    };
    let mut f = GpuFluid::new(&gpu, p).unwrap();
    // A block in free flight in the middle of the domain: 6 frames at |g| <= 5 m/s^2 move it
    // at most 2.5 cm, far from every wall.
    f.spawn_block(Vec3::splat(0.42), [8, 8, 8]).unwrap();
    let g = Vec3::new(
        r.random_range(-3.0..3.0),
        r.random_range(-3.0..3.0),
        r.random_range(-3.0..3.0),
    );
    f.set_gravity(g).unwrap();
    assert_eq!(f.params().gravity, g);
    let dt = 1.0 / 60.0;
    let frames = 6;
    for _ in 0..frames {
        f.step(dt).unwrap();
    }
    // The internal corrections cancel in the mean: mean v = g t (f32 sums: 1e-3 m/s).
    let v = f.particles().unwrap().velocities;
    let mean = v.iter().sum::<Vec3>() / v.len() as f32;
    let want = g * (frames as f32 * dt);
    assert!(
        (mean - want).length() < 1e-3 + 0.01 * want.length(),
        "mean velocity {mean}, g t = {want}"
    );
    // Refused, named, and the old gravity kept.
    let bad = Vec3::new(g.x, f32::NAN, g.z);
    match f.set_gravity(bad) {
        Err(CascataError::NotFinite { field, .. }) => assert_eq!(field, "gravity.y"),
        other => panic!("expected NotFinite for gravity.y, got {other:?}"),
    }
    assert_eq!(f.params().gravity, g);
}
