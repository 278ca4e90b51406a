//! Surface benchmark: marching cubes (cell = 0.7 particle spacing) over the dam-break column of
//! `benches/sph.rs` after 20 steps, for N particles. Per-stage GPU times and wall ms per update.
//!
//! `cargo bench --bench surface -- [N ...]` (default 8192 on a CPU adapter, else 65536 262144
//! 1048576).

use cascata::surface::{GpuSurface, SurfaceParams};
use cascata::{Domain, FluidParams, Gpu, GpuFluid};
use glam::Vec3;
use std::time::Instant;

fn bench(gpu: &Gpu, target: u32) -> Result<(), cascata::CascataError> {
    let side = ((target as f64 / 9.0).cbrt().round() as u32).max(1);
    let s = 0.02f32;
    let w = 4.0 * side as f32 * s + 0.2;
    let params = FluidParams {
        domain: Domain::new(Vec3::ZERO, Vec3::new(w, 9.0 * side as f32 * s + 0.4, w)),
        capacity: side * side * side * 9,
        ..Default::default()
    };
    let mut f = GpuFluid::new(gpu, params)?;
    f.spawn_block(Vec3::new(0.1, 0.0, 0.1), [side, 9 * side, side])?;
    f.step_substeps(4e-4, 20)?;
    let n = f.stats_sync()?.alive;
    let mut surf = GpuSurface::new(&f, SurfaceParams::default())?;
    for _ in 0..3 {
        surf.update(&f)?;
        surf.state_sync()?;
    }
    let st = surf.state_sync()?;
    let frames = 20;
    let t = Instant::now();
    for _ in 0..frames {
        surf.update(&f)?;
    }
    f.wait()?;
    let wall = t.elapsed().as_secs_f64() * 1e3 / frames as f64;
    let mut gpu_ms = f64::NAN;
    if surf.set_profiling(true) {
        for _ in 0..10 {
            surf.update(&f)?;
        }
        let tt = surf.timings();
        println!("{tt}");
        gpu_ms = tt.total_ms() / 10.0;
        surf.set_profiling(false);
    }
    println!(
        "N = {n}: {} nodes, {} vertices, {} triangles; {wall:.4} ms/update wall, {gpu_ms:.4} ms GPU, {:.2} ns/particle",
        st.node_count,
        st.vertices,
        st.triangles,
        gpu_ms * 1e6 / n as f64
    );
    println!(
        "{{\"adapter\":\"{}\",\"particles\":{n},\"nodes\":{},\"triangles\":{},\"ms_wall\":{wall:.5},\"ms_gpu\":{gpu_ms:.5}}}",
        gpu.adapter_name(),
        st.node_count,
        st.triangles
    );
    Ok(())
}

fn main() {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let gpu = Gpu::new().expect("GPU");
    let cpu_adapter = gpu
        .adapter_info()
        .is_some_and(|i| i.device_type == wgpu::DeviceType::Cpu);
    let mut sizes: Vec<u32> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    if sizes.is_empty() {
        sizes = if cpu_adapter {
            vec![8192]
        } else {
            vec![65536, 262144, 1048576]
        };
    }
    println!("adapter: {}", gpu.adapter_name());
    for n in sizes {
        if let Err(e) = bench(&gpu, n) {
            println!("N = {n}: error {e}");
        }
    }
}
