//! SPH step benchmark: a dam-break column of side x 9 side x side particles,
//! side = round((N/9)^(1/3)), s = 0.02 m, h = 0.04 m, m = rho0 s^3, k = 1600 m^2/s^2
//! (c = 40 m/s), in a closed box of 4 side s + 0.2 m (x, z) by 9 side s + 0.4 m (y), the column
//! 0.1 m from a corner, fixed dt = 4e-4 s. One step = grid build + density + forces +
//! integrate and walls.
//!
//! `cargo bench --bench sph -- [N ...]` (default 8192 on a CPU adapter, else
//! 8192 65536 262144 1048576 4194304). Prints a table per size, then one JSON line per size.

mod common;

use cascata::fluid::Rows;
use cascata::{Gpu, GpuFluid};
use std::time::Instant;

struct Row {
    n: u32,
    ms_step: f64,
    passes: Vec<(&'static str, f64)>,
    substeps_per_frame: u32,
}

fn bench(gpu: &Gpu, target: u32, rows: Option<Rows>) -> Result<Row, cascata::CascataError> {
    let (params, side, corner) = common::column(target);
    let mut f = GpuFluid::new(gpu, params)?;
    f.set_rows(rows);
    f.spawn_block(corner, [side, 9 * side, side])?;
    let n = f.stats_sync()?.alive;
    let dt = 4e-4;
    let batch = 10;
    f.step_substeps(dt, 2 * batch)?;
    f.wait()?;
    // Wall time over batches of steps in one submission each.
    let batches = (2_000_000 / n).clamp(3, 50);
    let t = Instant::now();
    for _ in 0..batches {
        f.step_substeps(dt, batch)?;
    }
    f.wait()?;
    let ms_step = t.elapsed().as_secs_f64() * 1e3 / (batches * batch) as f64;
    // Per-pass GPU time.
    let mut passes = Vec::new();
    if f.set_profiling(true) {
        f.reset_timings();
        for _ in 0..10 {
            f.step_fixed(dt)?;
        }
        let t = f.timings();
        passes = t
            .passes
            .iter()
            .map(|p| (p.name, p.total_ms / 10.0))
            .collect();
        println!("{t}");
        f.set_profiling(false);
    }
    f.stats_sync()?;
    let substeps_per_frame = f.planned_substeps(1.0 / 60.0);
    Ok(Row {
        n,
        ms_step,
        passes,
        substeps_per_frame,
    })
}

fn main() {
    let (gpu, cpu) = common::device();
    let sizes = common::sizes(cpu, &[8192], &[8192, 65536, 262144, 1048576, 4194304]);
    let mut rows = Vec::new();
    // CASCATA_SPLIT=0/1 forces one or nine invocations per particle in density and forces.
    let split = std::env::var("CASCATA_SPLIT")
        .ok()
        .map(|v| if v == "1" { Rows::Split } else { Rows::Whole });
    for &n in &sizes {
        match bench(&gpu, n, split) {
            Ok(r) => {
                println!(
                    "N = {}: {:.4} ms/step, {:.3} ns/particle/step, {} adaptive substeps per 1/60 s frame\n",
                    r.n,
                    r.ms_step,
                    r.ms_step * 1e6 / r.n as f64,
                    r.substeps_per_frame
                );
                rows.push(r);
            }
            Err(e) => println!("N = {n}: error {e}"),
        }
    }
    println!(
        "{:>9} {:>10} {:>10} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "N", "ms/step", "ns/p/step", "grid ms", "dens ms", "force ms", "integ ms", "substeps"
    );
    for r in &rows {
        let get = |names: &[&str]| -> f64 {
            r.passes
                .iter()
                .filter(|(n, _)| names.contains(n))
                .map(|(_, t)| t)
                .sum()
        };
        println!(
            "{:>9} {:>10.4} {:>10.3} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>9}",
            r.n,
            r.ms_step,
            r.ms_step * 1e6 / r.n as f64,
            get(&["grid_count", "grid_scan", "grid_scatter"]),
            get(&["density"]),
            get(&["forces"]),
            get(&["integrate"]),
            r.substeps_per_frame
        );
    }
    for r in &rows {
        let passes: Vec<String> = r
            .passes
            .iter()
            .map(|(n, t)| format!("\"{n}\":{t:.6}"))
            .collect();
        println!(
            "{{\"adapter\":\"{}\",\"particles\":{},\"ms_per_step\":{:.6},\"ns_per_particle_step\":{:.4},\"substeps_per_frame\":{},\"passes_ms\":{{{}}}}}",
            gpu.adapter_name(),
            r.n,
            r.ms_step,
            r.ms_step * 1e6 / r.n as f64,
            r.substeps_per_frame,
            passes.join(",")
        );
    }
}
