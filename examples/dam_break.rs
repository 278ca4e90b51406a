//! Main demo, headless: a column of water collapses in a closed box. Prints per-frame
//! statistics (particle count, kinetic energy, max speed, substeps, ms/frame) and writes
//! rendered frames (PNG) and the final water surface (PLY, OBJ) and particles (PLY) to
//! `out/dam_break/`.
//!
//! `cargo run --release --example dam_break -- [frames] [particles]`

use cascata::render::{Camera, Renderer, SolidMesh};
use cascata::surface::{GpuSurface, SurfaceParams, export};
use cascata::{Domain, FluidParams, Gpu, GpuFluid};
use glam::Vec3;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("info")).init();
    let args: Vec<String> = std::env::args().collect();
    let frames: u32 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(90);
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
    let out = std::path::Path::new("out/dam_break");
    std::fs::create_dir_all(out)?;
    let gpu = Gpu::new()?;
    println!("adapter: {}", gpu.adapter_name());
    let mut water = GpuFluid::new(&gpu, params)?;
    water.spawn_block(Vec3::ZERO, [side, 4 * side, side])?;
    let mut surface = GpuSurface::new(&water, SurfaceParams::for_fluid(&params))?;
    let mut renderer = Renderer::new(&gpu, 640, 400)?;
    let d = params.domain;
    let floor = SolidMesh::cuboid(
        d.min - Vec3::new(0.05, 0.03, 0.05),
        Vec3::new(d.max.x + 0.05, d.min.y, d.max.z + 0.05),
        [0.55, 0.5, 0.45, 1.0],
    );
    let back = SolidMesh::cuboid(
        Vec3::new(d.min.x - 0.05, d.min.y, d.min.z - 0.03),
        Vec3::new(d.max.x + 0.05, d.max.y * 0.6, d.min.z),
        [0.7, 0.7, 0.72, 1.0],
    );
    let camera = Camera::overlooking(d.min, d.max);
    let mass = params.particle_mass();
    println!(
        "{:>6} {:>8} {:>12} {:>10} {:>9} {:>10} {:>10}",
        "frame", "count", "KE (J)", "vmax m/s", "substeps", "triangles", "ms/frame"
    );
    let mut last_substeps = 0;
    for f in 0..frames {
        let t = Instant::now();
        water.step(1.0 / 60.0)?;
        surface.update(&water)?;
        let st = water.stats_sync()?;
        let ms = t.elapsed().as_secs_f64() * 1e3;
        if f % 10 == 0 || f + 1 == frames {
            let p = water.particles()?;
            let tris = surface.state_sync()?.triangles;
            println!(
                "{:>6} {:>8} {:>12.5} {:>10.3} {:>9} {:>10} {:>10.2}",
                f,
                st.alive,
                p.kinetic_energy(mass),
                p.max_speed(),
                st.substeps - last_substeps,
                tris,
                ms
            );
            let img = renderer.render(&camera, &[floor.clone(), back.clone()], Some(&surface))?;
            img.save(out.join(format!("frame_{f:04}.png")))?;
        }
        last_substeps = st.substeps;
    }
    // The last frame's mesh, grown and redone if that frame outgrew the buffers.
    let mesh = surface.update_exact(&water)?;
    export::write_ply(
        &mesh,
        std::io::BufWriter::new(std::fs::File::create(out.join("surface.ply"))?),
    )?;
    export::write_obj(
        &mesh,
        std::io::BufWriter::new(std::fs::File::create(out.join("surface.obj"))?),
    )?;
    let p = water.particles()?;
    export::write_particles_ply(
        &p.positions,
        &p.velocities,
        std::io::BufWriter::new(std::fs::File::create(out.join("particles.ply"))?),
    )?;
    println!(
        "wrote {} (PNG frames, surface.ply, surface.obj, particles.ply)",
        out.display()
    );
    Ok(())
}
