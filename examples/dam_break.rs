//! Headless dam break: a column of water collapses in a closed box. Prints per-frame
//! statistics (particle count, kinetic energy, max speed, substeps, ms/frame).
//!
//! `cargo run --release --example dam_break -- [frames] [particles]`

use cascata::{Domain, FluidParams, Gpu, GpuFluid};
use glam::Vec3;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("info")).init();
    let args: Vec<String> = std::env::args().collect();
    let frames: u32 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(120);
    let target: u32 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(8000);
    let side = ((target as f64 / 4.0).cbrt().round() as u32).max(2);
    let s = 0.02f32;
    let params = FluidParams {
        domain: Domain::new(
            Vec3::ZERO,
            Vec3::new(
                4.0 * side as f32 * s,
                5.0 * side as f32 * s,
                side as f32 * s,
            ),
        ),
        capacity: side * side * side * 4,
        ..Default::default()
    };
    let gpu = Gpu::new()?;
    println!("adapter: {}", gpu.adapter_name());
    let mut water = GpuFluid::new(&gpu, params)?;
    water.spawn_block(Vec3::ZERO, [side, 4 * side, side])?;
    let mass = params.particle_mass();
    println!(
        "{:>6} {:>8} {:>12} {:>10} {:>9} {:>10}",
        "frame", "count", "KE (J)", "vmax m/s", "substeps", "ms/frame"
    );
    let mut last_substeps = 0;
    for f in 0..frames {
        let t = Instant::now();
        water.step(1.0 / 60.0)?;
        let st = water.stats_sync()?;
        let ms = t.elapsed().as_secs_f64() * 1e3;
        if f % 10 == 0 || f + 1 == frames {
            let p = water.particles()?;
            println!(
                "{:>6} {:>8} {:>12.5} {:>10.3} {:>9} {:>10.2}",
                f,
                st.alive,
                p.kinetic_energy(mass),
                p.max_speed(),
                st.substeps - last_substeps,
                ms
            );
        }
        last_substeps = st.substeps;
    }
    Ok(())
}
