//! Shared set-up of the benchmarks: the device, the sizes asked for, the dam-break column.
#![allow(dead_code)]

use cascata::{Domain, FluidParams, Gpu};
use glam::Vec3;
use rapier3d::prelude::*;

/// The device (logging warnings) and whether it is a CPU adapter (lavapipe).
pub fn device() -> (Gpu, bool) {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let gpu = Gpu::new().expect("GPU");
    let cpu = gpu
        .adapter_info()
        .is_some_and(|i| i.device_type == wgpu::DeviceType::Cpu);
    println!("adapter: {}", gpu.adapter_name());
    (gpu, cpu)
}

/// Particle counts from the command line, else `on_cpu` or `on_gpu`.
pub fn sizes(cpu: bool, on_cpu: &[u32], on_gpu: &[u32]) -> Vec<u32> {
    let s: Vec<u32> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    if !s.is_empty() {
        s
    } else if cpu {
        on_cpu.to_vec()
    } else {
        on_gpu.to_vec()
    }
}

/// The dam-break column of about `n` particles: side x 9 side x side at s = 0.02 m,
/// side = round((n/9)^(1/3)), in a closed box 4 side s + 0.2 m wide and 9 side s + 0.4 m high.
/// Returns the parameters, side, and the column's corner (0.1 m from a corner of the box).
pub fn column(n: u32) -> (FluidParams, u32, Vec3) {
    let side = ((n as f64 / 9.0).cbrt().round() as u32).max(1);
    let s = 0.02f32;
    let w = 4.0 * side as f32 * s + 0.2;
    let params = FluidParams {
        spacing: s,
        h: 0.04,
        stiffness: 1600.0,
        domain: Domain::new(Vec3::ZERO, Vec3::new(w, 9.0 * side as f32 * s + 0.4, w)),
        capacity: side * side * side * 9,
        ..Default::default()
    };
    (params, side, Vec3::new(0.1, 0.0, 0.1))
}

/// The dam-break column of `column(n)` with `bodies_n` dynamic boxes on a grid above and in the
/// water, and one fixed box in the far corner (so the ground support passes run as with
/// terrain).
pub fn scene(n: u32, bodies_n: u32) -> (FluidParams, u32, Vec3, RigidBodySet, ColliderSet) {
    let (params, side, corner) = column(n);
    let w = params.domain.extent().x;
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    let k = (bodies_n as f32).sqrt().ceil() as u32;
    for i in 0..bodies_n {
        let (x, z) = ((i % k) as f32 + 0.5, (i / k) as f32 + 0.5);
        let b = bodies.insert(RigidBodyBuilder::dynamic().translation(Vector::new(
            x * w / k as f32,
            0.3,
            z * w / k as f32,
        )));
        let hs = (0.3 * w / k as f32).min(0.1);
        colliders.insert_with_parent(
            ColliderBuilder::cuboid(hs, hs * 0.5, hs).density(500.0),
            b,
            &mut bodies,
        );
    }
    // A fixed rock in the far corner, so the ground support passes run as with terrain.
    colliders.insert(
        ColliderBuilder::cuboid(0.1 * w, 0.05, 0.1 * w).translation(Vector::new(
            0.85 * w,
            0.05,
            0.85 * w,
        )),
    );
    (params, side, corner, bodies, colliders)
}
