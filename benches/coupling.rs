//! Coupling cost: particles (65k, 262k, 1M) x bodies (1, 100, 1000) x heightmap resolution
//! (256^2, 1024^2). Water: a dam-break column as in `benches/sph.rs`; bodies: boxes on a grid
//! above and in the water, and one fixed box in the far corner. Reports ms per frame of `WaterWorld::step` (one 1/60 s frame with
//! its adaptive substeps, waited for) against `GpuFluid::step` alone, the substeps per frame
//! of each (fluid / coupled), the coupling's share per substep (the bodies stir the water, which
//! then takes more substeps),
//! and the CPU time the frame call itself takes (measured without waiting) against
//! `GpuFluid::step`'s alone (recording ~90 substeps of ~14 dispatches). Per stage: the
//! heightmap draw alone (wall ms, waited for; its CPU us), and from one profiled frame the GPU
//! ms of the support passes (ground density + ground forces) and of the contact pass (with the
//! per-body update and the impulse sums); the impulse read-back is one copy of 96 B per body.
//! "own": the share per substep against the same stirred water stepped with the coupling
//! detached, so only the coupling's own passes count; "own CPU": the frame call's CPU time
//! beyond recording as many fluid substeps.
//!
//! `cargo bench --bench coupling -- [N ...]` (default 8192 with 1 and 100 bodies at 256^2 on a
//! CPU adapter).

mod common;

use cascata::GpuFluid;
use cascata::coupling::{CouplingParams, WaterWorld};
use glam::Vec3;
use rapier3d::prelude::IntegrationParameters;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (gpu, cpu_adapter) = common::device();
    let sizes = common::sizes(cpu_adapter, &[8192], &[65536, 262144, 1048576]);
    let (body_counts, resolutions): (&[u32], &[u32]) = if cpu_adapter {
        (&[1, 100], &[256])
    } else {
        (&[1, 100, 1000], &[256, 1024])
    };
    println!("adapter: {}", gpu.adapter_name());
    println!(
        "{:>9} {:>7} {:>6} {:>9} {:>10} {:>9} {:>8} {:>6} {:>9} {:>9} {:>9} {:>9} {:>10} {:>10} {:>10}",
        "N",
        "bodies",
        "res",
        "fluid ms",
        "coupled ms",
        "substeps",
        "coupling",
        "own",
        "raster ms",
        "support",
        "contact",
        "CPU us",
        "fluid CPU",
        "own CPU",
        "raster CPU"
    );
    let ip = IntegrationParameters::default();
    let frames = 5;
    for &n in &sizes {
        // The fluid alone.
        let (params, side, corner, _, _) = common::scene(n, 1);
        let mut f = GpuFluid::new(&gpu, params)?;
        f.spawn_block(corner, [side, 9 * side, side])?;
        f.step(ip.dt)?;
        let s0 = f.stats_sync()?.substeps;
        let (mut fluid_cpu, t) = (0.0, Instant::now());
        for _ in 0..frames {
            let c = Instant::now();
            f.step(ip.dt)?;
            fluid_cpu += c.elapsed().as_secs_f64();
        }
        f.wait()?;
        let fluid_ms = t.elapsed().as_secs_f64() * 1e3 / frames as f64;
        let fluid_sub = (f.stats_sync()?.substeps - s0) as f64 / frames as f64;
        let fluid_cpu = fluid_cpu * 1e6 / frames as f64;
        drop(f);
        for &nb in body_counts {
            for &res in resolutions {
                let (params, _, _, mut bodies, colliders) = common::scene(n, nb);
                let cp = CouplingParams {
                    resolution: [res, res],
                    ..Default::default()
                };
                let mut water = WaterWorld::new(&gpu, params, cp)?;
                water
                    .fluid
                    .spawn_block(Vec3::new(0.1, 0.0, 0.1), [side, 9 * side, side])?;
                water.step(&mut bodies, &colliders, &ip)?;
                let s0 = water.fluid.stats_sync()?.substeps;
                let (mut cpu, t) = (0.0, Instant::now());
                for _ in 0..frames {
                    let c = Instant::now();
                    water.step(&mut bodies, &colliders, &ip)?;
                    cpu += c.elapsed().as_secs_f64();
                    water.fluid.wait()?;
                }
                let ms = t.elapsed().as_secs_f64() * 1e3 / frames as f64;
                let sub = (water.fluid.stats_sync()?.substeps - s0) as f64 / frames as f64;
                // The bodies stir the water, which may then take more substeps: the coupling's
                // share is taken per substep.
                let share = 1.0 - (fluid_ms / fluid_sub) / (ms / sub);
                // Stages: the heightmap alone (wall time, waited for), and the coupled passes'
                // GPU time over one profiled frame (support = ground density + ground forces;
                // contact includes the per-body update and the impulse sums).
                let (mut raster_cpu, t) = (0.0, Instant::now());
                for _ in 0..frames {
                    let c = Instant::now();
                    water.rasterize(&bodies, &colliders)?;
                    raster_cpu += c.elapsed().as_secs_f64();
                }
                water.fluid.wait()?;
                let raster_ms = t.elapsed().as_secs_f64() * 1e3 / frames as f64;
                let (mut support, mut contact) = (f64::NAN, f64::NAN);
                if water.fluid.set_profiling(true) {
                    water.fluid.reset_timings();
                    water.step(&mut bodies, &colliders, &ip)?;
                    let tt = water.fluid.timings();
                    support = tt.get("ground_density") + tt.get("ground_forces");
                    contact = tt.get("contact") + tt.get("body_update");
                    water.fluid.set_profiling(false);
                }
                // The same stirred water without the coupling's passes: their own cost.
                water.fluid.step(ip.dt)?;
                let s0 = water.fluid.stats_sync()?.substeps;
                let (mut alone_cpu, t) = (0.0, Instant::now());
                for _ in 0..frames {
                    let c = Instant::now();
                    water.fluid.step(ip.dt)?;
                    alone_cpu += c.elapsed().as_secs_f64();
                    water.fluid.wait()?;
                }
                let alone_ms = t.elapsed().as_secs_f64() * 1e3 / frames as f64;
                let alone_sub = (water.fluid.stats_sync()?.substeps - s0) as f64 / frames as f64;
                let own = 1.0 - (alone_ms / alone_sub) / (ms / sub);
                // The frame call's CPU time beyond recording the same number of fluid substeps.
                let own_cpu = (cpu - alone_cpu * sub / alone_sub) * 1e6 / frames as f64;
                println!(
                    "{:>9} {:>7} {:>6} {:>9.3} {:>10.3} {:>4.0}/{:<4.0} {:>7.1}% {:>5.1}% {:>9.3} {:>9.3} {:>9.3} {:>9.1} {:>10.1} {:>10.1} {:>10.1}",
                    side * side * side * 9,
                    nb,
                    res,
                    fluid_ms,
                    ms,
                    fluid_sub,
                    sub,
                    share * 100.0,
                    own * 100.0,
                    raster_ms,
                    support,
                    contact,
                    cpu * 1e6 / frames as f64,
                    fluid_cpu,
                    own_cpu,
                    raster_cpu * 1e6 / frames as f64
                );
            }
        }
    }
    Ok(())
}
