//! Shared set-up of the benchmarks: the device, the sizes asked for, the dam-break column.
#![allow(dead_code)]

use cascata::{Domain, FluidParams, Gpu};
use glam::Vec3;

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
