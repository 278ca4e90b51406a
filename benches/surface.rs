//! Surface benchmark: marching cubes (cell = 0.7 particle spacing) over the dam-break column of
//! `benches/sph.rs` after 20 steps, for N particles. Per-stage GPU times and wall ms per update.
//!
//! `cargo bench --bench surface -- [N ...]` (default 8192 on a CPU adapter, else 65536 262144
//! 1048576).

mod common;

use cascata::surface::{GpuSurface, SurfaceParams};
use cascata::{Gpu, GpuFluid};
use std::time::Instant;

fn bench(gpu: &Gpu, target: u32) -> Result<(), cascata::CascataError> {
    let (params, side, corner) = common::column(target);
    let mut f = GpuFluid::new(gpu, params)?;
    f.spawn_block(corner, [side, 9 * side, side])?;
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
    let (gpu, cpu) = common::device();
    let sizes = common::sizes(cpu, &[8192], &[65536, 262144, 1048576]);
    for n in sizes {
        if let Err(e) = bench(&gpu, n) {
            println!("N = {n}: error {e}");
        }
    }
}
