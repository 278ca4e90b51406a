//! What a game pays per 1/60 s frame, for both solvers in one run: a dam-break column of about
//! N particles (s = 0.02 m, h = 0.04 m) stepped in adaptive frames of 1/60 s after 20 warm-up
//! frames (the column is collapsing: the water moves), then 30 measured frames, in two scenes
//! (`common::Shape`): `tower`, the column of `benches/sph.rs` (side x 9 side x side: 8.8 m high
//! at 1M, so its collapse, and the substeps the speed rule needs, grow with N), and `pool`, a
//! column 1 m high whose footprint grows with N (the collapse runs at game speeds whatever N),
//! and three set-ups:
//! - `fluid`: `GpuFluid::step` alone;
//! - `coupled`: `WaterWorld::step` with 100 dynamic boxes at a 1024^2 heightmap (256^2 on a CPU
//!   adapter), rapier stepped each frame;
//! - `surface`: the fluid plus `GpuSurface::update` each frame (N <= 1M).
//!
//! `GPU ms/frame, timed whole`: PROFILED more frames with their stages in one compute pass
//! timed as a whole, as unprofiled frames record them (`GPU ms/frame` is the sum of the
//! per-stage passes, each with its pass boundary; the coupling's render passes are timed apart
//! in both), with their own substeps per frame (`substeps, timed whole`: GPU ms per substep
//! compares across builds whose splash took another course).
//! Columns: substeps x iterations per frame (mean over the 5 profiled frames; PBF iterations per
//! substep, WCSPH none); GPU ms per frame, the sum of the per-pass timestamps of those 5 frames
//! (the surface's passes included) where the device has timestamps, else wall time; wall ms
//! per frame of the 30 timed frames, each waited for before the next is planned (so that the
//! speed rule reads fresh statistics and no time is dropped: the row reports any time debt),
//! with their own substeps per frame (`timed substeps`: the column is collapsing, so they
//! differ from the profiled frames'); CPU us of the frame call itself in
//! those frames, recording and submitting, without the time it waited for the GPU
//! ([`WaterWorld::last_wait`], shown apart as `wait us`) and without rapier's step (`rapier
//! us`); density error of the interior
//! (particles with at least 26 neighbours within h, against 33 in a rest lattice), |rho / rho0 -
//! 1| with rho recomputed on the CPU from the read-back positions, mean and 95th percentile, in %.
//! Each row's line and JSON also give the fastest particle (v_max, what the speed rule follows),
//! the time debt and, under PBF, the most neighbours a particle had (past `pbf2013::list_len`
//! its neighbour list was cut).
//!
//! `cargo bench --bench frame -- [N ...]` (default 8192 on a CPU adapter, else 65536 262144
//! 1048576 4194304); `CASCATA_SOLVERS=pbf|wcsph`, `CASCATA_SCENES=tower,pool`, `CASCATA_SETUPS=fluid,coupled,surface` and
//! `CASCATA_BODIES=n` narrow it, `CASCATA_RESOLUTION=n` sets the coupled rows' heightmap to n^2; `CASCATA_MAX_MOVE`, `CASCATA_ITERATIONS`,
//! `CASCATA_SUBSTEPS` and `CASCATA_OVER_RELAXATION` override the PBF defaults, `CASCATA_SPLIT=0|1` forces one invocation a particle or several in the neighbour sweeps, `CASCATA_GRID_SPLIT=k` sets the grid's cells a cell size in x (`FluidParams::grid_split_x`), `CASCATA_MAX_SPEED` sets a speed limit other than the default guard (`none`: no limit; the solver column then names them), `CASCATA_FRAMES=n` times n frames instead of 30 (for a CPU profile), `CASCATA_TRACE=1` prints every frame's statistics (`2`: and where the fastest particle and body are), `CASCATA_READBACK=sync` makes the coupled rows wait for each frame's impulses. Prints each row's per-pass GPU table as it goes, the table last,
//! then one JSON line per row.

mod common;
#[path = "frame/scenes.rs"]
mod scenes;

use common::{Column, Shape};
use scenes::{Coupled, Fluid, Scene, trace};

use cascata::coupling::{CouplingParams, Readback, StepTimings, WaterWorld};
use cascata::fluid::Rows;
use cascata::scene::RapierWorld;
use cascata::sph::grid::{GridSpec, NeighbourGrid};
use cascata::sph::muller2003;
use cascata::surface::{GpuSurface, SurfaceParams};
use cascata::{FluidParams, GpuFluid, PbfParams, Solver};
use rapier3d::prelude::*;
use std::time::Instant;

struct Row {
    solver: String,
    scene: &'static str,
    setup: &'static str,
    n: u32,
    bodies: u32,
    substeps: f64,
    iterations: u32,
    gpu_ms: f64,
    frame_ms: f64,
    whole_substeps: f64,
    wall_ms: f64,
    timed_substeps: f64,
    cpu_us: f64,
    wait_us: f64,
    rapier_us: f64,
    v_max: f32,
    debt: f32,
    most_neighbours: u32,
    err_mean: f64,
    err_p95: f64,
}

const WARM: u32 = 20;
/// Timed frames a row (`CASCATA_FRAMES`, default 30; more for a CPU profile).
fn frames() -> u32 {
    env_or("CASCATA_FRAMES", 30)
}
const PROFILED: u32 = 5;

/// `CASCATA_SPLIT=0/1` forces one invocation a particle or several in the neighbour sweeps
/// ([`Rows`]); unset, the particle count decides.
fn forced_rows() -> Option<Rows> {
    std::env::var("CASCATA_SPLIT")
        .ok()
        .map(|v| if v == "1" { Rows::Split } else { Rows::Whole })
}

/// Interior density error (mean, p95) in %, recomputed on the CPU.
fn density_error(f: &mut GpuFluid, p: &FluidParams) -> cascata::Result<(f64, f64)> {
    let x = f.particles()?.positions;
    let grid = NeighbourGrid::build(GridSpec::new(p), &x);
    let sorted: Vec<_> = grid.order.iter().map(|&i| x[i as usize]).collect();
    let (rho, nbr) = muller2003::density(&grid, &sorted, p);
    let mut e: Vec<f64> = rho
        .iter()
        .zip(&nbr)
        .filter(|(_, n)| **n >= 26)
        .map(|(r, _)| ((r / p.rest_density) as f64 - 1.0).abs() * 100.0)
        .collect();
    if e.is_empty() {
        return Ok((f64::NAN, f64::NAN));
    }
    e.sort_by(f64::total_cmp);
    let mean = e.iter().sum::<f64>() / e.len() as f64;
    Ok((mean, e[e.len() * 95 / 100]))
}

/// What [`measure`] measured.
struct Measured {
    substeps: f64,
    timed_substeps: f64,
    wall_ms: f64,
    cpu_us: f64,
    wait_us: f64,
    rapier_us: f64,
    gpu_ms: f64,
    /// GPU ms of PROFILED more frames timed whole: their stages in one compute pass, as
    /// unprofiled frames record them (0 without timestamps).
    frame_ms: f64,
    /// Substeps a frame of those frames timed whole.
    whole_substeps: f64,
    /// Fastest particle seen after a profiled frame (m/s), what the speed rule follows.
    v_max: f32,
    /// PBF: the most neighbours within h a particle had in those frames
    /// ([`cascata::FluidStats::max_neighbours`]; past `pbf2013::list_len` its list was cut).
    most_neighbours: u32,
    /// Simulated time the timed frames could not cover (s, [`cascata::FluidStats::time_debt`]).
    debt: f32,
}

/// Runs WARM + [`frames`] frames (timing the last of them), then PROFILED with timestamps on, and
/// prints the profiled frames' per-pass table.
fn measure(s: &mut dyn Scene) -> cascata::Result<Measured> {
    // The warm-up frames are waited for one by one too, as the timed ones: each is planned
    // from the last frame's statistics, so a row comes out the same run after run (frames
    // queued ahead are planned from whatever statistics are back, which depends on timing).
    for k in 0..WARM {
        s.frame()?;
        s.fluid().wait()?;
        trace(s, k)?;
    }
    let s0 = s.fluid().stats_sync()?.substeps;
    let (mut cpu, mut wait, mut rapier, t) = (0.0, 0.0, 0.0, Instant::now());
    let frames = frames();
    let (mut per_frame, mut stages, mut submit_thread) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..frames {
        let c = Instant::now();
        let apart = s.frame()?;
        let e = c.elapsed().as_secs_f64();
        cpu += e - apart.wait - apart.rapier;
        per_frame.push(e - apart.wait - apart.rapier);
        stages.extend(apart.stages);
        wait += apart.wait;
        rapier += apart.rapier;
        // Each frame finished before the next is planned: its speed rule then reads the last
        // frame's statistics, as in a game whose GPU keeps up. Frames queued ahead of a busy GPU
        // plan from older ones, too few substeps for a collapsing column, and carry the time
        // they could not cover as debt that the next frames pay back.
        s.fluid().wait()?;
        submit_thread.push(s.fluid().gpu().last_submit_cpu().as_secs_f64());
        trace(s, WARM + k)?;
    }
    let wall = t.elapsed().as_secs_f64() * 1e3 / frames as f64;
    print_cpu(&mut per_frame, &mut submit_thread, &stages);
    let st = s.fluid().stats_sync()?;
    let (s1, debt) = (st.substeps, st.time_debt);
    let (mut v_max, mut most_neighbours) = (st.v_max, st.max_neighbours);
    let timed = (s1 - s0) as f64 / frames as f64;
    let (mut gpu, mut sub, mut frame, mut whole) = (wall, timed, 0.0, 0.0);
    if s.set_profiling(true) {
        s.reset_timings();
        for _ in 0..PROFILED {
            s.frame()?;
            // Profiled frames wait for their timestamps: the statistics are this frame's.
            let st = s.fluid().stats_sync()?;
            v_max = v_max.max(st.v_max);
            most_neighbours = most_neighbours.max(st.max_neighbours);
        }
        s.fluid().wait()?;
        sub = (s.fluid().stats_sync()?.substeps - s1) as f64 / PROFILED as f64;
        let (text, total) = s.timings();
        gpu = total / PROFILED as f64;
        println!("passes of {PROFILED} profiled frames:\n{text}");
        // As many frames more timed whole, their stages in one pass as a game records them:
        // the per-stage sum above holds each stage's pass boundary too.
        if s.fluid().set_profile_whole_frames(true) {
            s.reset_timings();
            let s2 = s.fluid().stats_sync()?.substeps;
            for _ in 0..PROFILED {
                s.frame()?;
                s.fluid().stats_sync()?;
            }
            s.fluid().wait()?;
            let (text, total) = s.timings();
            frame = total / PROFILED as f64;
            whole = (s.fluid().stats_sync()?.substeps - s2) as f64 / PROFILED as f64;
            println!("{PROFILED} frames timed whole:\n{text}");
            s.fluid().set_profile_whole_frames(false);
        }
        s.set_profiling(false);
    }
    let us = 1e6 / frames as f64;
    Ok(Measured {
        substeps: sub,
        timed_substeps: timed,
        wall_ms: wall,
        cpu_us: cpu * us,
        wait_us: wait * us,
        rapier_us: rapier * us,
        gpu_ms: gpu,
        frame_ms: frame,
        whole_substeps: whole,
        v_max,
        most_neighbours,
        debt,
    })
}

/// The frame call's CPU us per frame (median, 90th percentile), the submit thread's
/// ([`cascata::Gpu::last_submit_cpu`]: finishing and submitting the frame off the caller's
/// thread) and, for a coupled row, the mean of each of the call's stages ([`StepTimings`]).
fn print_cpu(per_frame: &mut [f64], submit_thread: &mut [f64], stages: &[StepTimings]) {
    let at = |v: &mut [f64], q: usize| {
        v.sort_by(f64::total_cmp);
        v.get(v.len() * q / 100).map_or(0.0, |x| x * 1e6)
    };
    let mut line = format!(
        "CPU us per frame: median {:.0}, p90 {:.0}; submit thread median {:.0}, p90 {:.0}",
        at(per_frame, 50),
        at(per_frame, 90),
        at(submit_thread, 50),
        at(submit_thread, 90)
    );
    if !stages.is_empty() {
        let mean = |f: fn(&StepTimings) -> std::time::Duration| {
            stages.iter().map(|t| f(t).as_secs_f64()).sum::<f64>() * 1e6 / stages.len() as f64
        };
        line += &format!(
            "; stages (mean): impulses in {:.0}, answers in {:.0}, bodies to GPU {:.0}, begin {:.0}, raster {:.0}, stages {:.0}, submit {:.0}, polls {:.1}",
            mean(|t| t.impulses_in),
            mean(|t| t.answers_in),
            mean(|t| t.bodies_to_gpu),
            mean(|t| t.begin),
            mean(|t| t.raster),
            mean(|t| t.stages),
            mean(|t| t.submit),
            mean(|t| t.polls)
        );
    }
    println!("{line}");
}

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// The solver, with the PBF defaults overridden from the environment, and its row name.
fn solver_of(name: &str) -> (Solver, String) {
    match name {
        "wcsph" => (Solver::Wcsph, name.to_string()),
        _ => {
            let d = PbfParams::default();
            let p = PbfParams {
                max_move: env_or("CASCATA_MAX_MOVE", d.max_move),
                iterations: env_or("CASCATA_ITERATIONS", d.iterations),
                substeps: env_or("CASCATA_SUBSTEPS", d.substeps),
                over_relaxation: env_or("CASCATA_OVER_RELAXATION", d.over_relaxation),
                // `CASCATA_MAX_SPEED=none` takes the default guard away.
                max_speed: match std::env::var("CASCATA_MAX_SPEED") {
                    Ok(v) if v == "none" => None,
                    Ok(v) => v.parse().ok().or(d.max_speed),
                    Err(_) => d.max_speed,
                },
                ..d
            };
            let label = if p == d {
                name.to_string()
            } else {
                let limit = p
                    .max_speed
                    .map_or(String::new(), |v| format!(", {v} m/s at most"));
                let omega = if p.over_relaxation == d.over_relaxation {
                    String::new()
                } else {
                    format!(", omega {}", p.over_relaxation)
                };
                format!(
                    "{name} (max_move {}, {} x {} at least{limit}{omega})",
                    p.max_move, p.substeps, p.iterations
                )
            };
            (Solver::Pbf(p), label)
        }
    }
}

fn iterations(s: Solver) -> u32 {
    match s {
        Solver::Wcsph => 0,
        Solver::Pbf(p) => p.iterations,
    }
}

fn run(
    gpu: &cascata::Gpu,
    name: &'static str,
    shape: Shape,
    setup: &'static str,
    n: u32,
    cpu_adapter: bool,
) -> cascata::Result<Row> {
    let (solver, label) = solver_of(name);
    let bodies_n = if setup == "coupled" {
        std::env::var("CASCATA_BODIES").map_or(100, |v| v.parse().unwrap())
    } else {
        0
    };
    let column = Column::new(n, shape);
    let (bodies, colliders) = common::bodies_in(&column, bodies_n.max(1));
    let (mut params, counts, corner) = (column.params, column.counts, column.corner);
    params.solver = solver;
    let mut row = Row {
        solver: label,
        scene: shape.name(),
        setup,
        n: column.n(),
        bodies: bodies_n,
        substeps: 0.0,
        iterations: iterations(solver),
        gpu_ms: 0.0,
        frame_ms: 0.0,
        whole_substeps: 0.0,
        wall_ms: 0.0,
        timed_substeps: 0.0,
        cpu_us: 0.0,
        wait_us: 0.0,
        rapier_us: 0.0,
        v_max: 0.0,
        debt: 0.0,
        most_neighbours: 0,
        err_mean: 0.0,
        err_p95: 0.0,
    };
    let mut scene: Box<dyn Scene> = match setup {
        "coupled" => {
            let res = env_or("CASCATA_RESOLUTION", if cpu_adapter { 256 } else { 1024 });
            let cp = CouplingParams {
                resolution: [res, res],
                // `CASCATA_READBACK=sync` waits for each frame's impulses (for comparison).
                readback: match std::env::var("CASCATA_READBACK").as_deref() {
                    Ok("sync") => Readback::Sync,
                    _ => Readback::Async,
                },
                ..Default::default()
            };
            let mut water = WaterWorld::new(gpu, params, cp)?;
            water.fluid.set_rows(forced_rows());
            water.fluid.spawn_block(corner, counts)?;
            Box::new(Coupled {
                water,
                rapier: RapierWorld {
                    bodies,
                    colliders,
                    ..RapierWorld::new(Vector::new(0.0, -9.81, 0.0))
                },
            })
        }
        _ => {
            let mut f = GpuFluid::new(gpu, params)?;
            f.set_rows(forced_rows());
            f.spawn_block(corner, counts)?;
            // Sized as the crate's own users size it (the examples, the scene runner and the
            // bevy plugin): the field grid over the whole domain.
            let surface = if setup == "surface" {
                Some(GpuSurface::new(&f, SurfaceParams::for_fluid(&params))?)
            } else {
                None
            };
            Box::new(Fluid { f, surface })
        }
    };
    println!(
        "== {} {} {setup} N={} bodies={bodies_n}",
        row.solver, row.scene, row.n
    );
    let m = measure(scene.as_mut())?;
    (row.substeps, row.timed_substeps, row.wall_ms) = (m.substeps, m.timed_substeps, m.wall_ms);
    (row.cpu_us, row.wait_us, row.rapier_us, row.gpu_ms) =
        (m.cpu_us, m.wait_us, m.rapier_us, m.gpu_ms);
    (row.frame_ms, row.whole_substeps) = (m.frame_ms, m.whole_substeps);
    (row.v_max, row.debt, row.most_neighbours) = (m.v_max, m.debt, m.most_neighbours);
    (row.err_mean, row.err_p95) = density_error(scene.fluid(), &params)?;
    let st = scene.fluid().stats_sync()?;
    if st.alive != row.n {
        println!(
            "{} {} {setup} N={}: {} particles left ({st:?})",
            row.solver, row.scene, row.n, st.alive
        );
    }
    Ok(row)
}

/// The row's line as it is measured.
fn print_row(r: &Row) {
    println!(
        "{} {} {} N={} bodies={}: {:.1} x {} per frame, GPU {:.3} ms (timed whole {:.3} at {:.1} substeps), wall {:.3} ms ({:.1} substeps), CPU {:.0} us (+ {:.0} us waiting, {:.0} us rapier), density error {:.2} % / {:.2} %, v_max {:.1} m/s, time debt {:.4} s, most neighbours {}",
        r.solver,
        r.scene,
        r.setup,
        r.n,
        r.bodies,
        r.substeps,
        r.iterations,
        r.gpu_ms,
        r.frame_ms,
        r.whole_substeps,
        r.wall_ms,
        r.timed_substeps,
        r.cpu_us,
        r.wait_us,
        r.rapier_us,
        r.err_mean,
        r.err_p95,
        r.v_max,
        r.debt,
        r.most_neighbours
    );
}

fn main() {
    let (gpu, cpu_adapter) = common::device();
    let sizes = common::sizes(cpu_adapter, &[8192], &[65536, 262144, 1048576, 4194304]);
    let solvers: Vec<&'static str> = match std::env::var("CASCATA_SOLVERS") {
        Ok(s) if s == "pbf" => vec!["pbf"],
        Ok(s) if s == "wcsph" => vec!["wcsph"],
        _ => vec!["pbf", "wcsph"],
    };
    let shapes: Vec<Shape> = [Shape::Tower, Shape::Pool]
        .into_iter()
        .filter(|s| std::env::var("CASCATA_SCENES").map_or(true, |v| v.contains(s.name())))
        .collect();
    let mut rows = Vec::new();
    for &n in &sizes {
        for &shape in &shapes {
            for setup in ["fluid", "coupled", "surface"] {
                let wanted = std::env::var("CASCATA_SETUPS").map_or(true, |v| v.contains(setup));
                if !wanted || setup == "surface" && n > 1 << 20 {
                    continue;
                }
                for &s in &solvers {
                    match run(&gpu, s, shape, setup, n, cpu_adapter) {
                        Ok(r) => {
                            print_row(&r);
                            rows.push(r);
                        }
                        Err(e) => println!("{s} {} {setup} N={n}: error {e}", shape.name()),
                    }
                }
            }
        }
    }
    println!("\nadapter: {}", gpu.adapter_name());
    println!(
        "| solver | scene | setup | N | bodies | substeps x iterations | GPU ms/frame | GPU ms/frame, timed whole | substeps, timed whole | wall ms/frame | timed substeps | CPU us/frame | wait us | rapier us | density error mean % | density error p95 % |"
    );
    println!("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in &rows {
        println!(
            "| {} | {} | {} | {} | {} | {:.1} x {} | {:.3} | {:.3} | {:.1} | {:.3} | {:.1} | {:.0} | {:.0} | {:.0} | {:.2} | {:.2} |",
            r.solver,
            r.scene,
            r.setup,
            r.n,
            r.bodies,
            r.substeps,
            r.iterations,
            r.gpu_ms,
            r.frame_ms,
            r.whole_substeps,
            r.wall_ms,
            r.timed_substeps,
            r.cpu_us,
            r.wait_us,
            r.rapier_us,
            r.err_mean,
            r.err_p95
        );
    }
    for r in &rows {
        println!(
            "{{\"adapter\":\"{}\",\"solver\":\"{}\",\"scene\":\"{}\",\"setup\":\"{}\",\"particles\":{},\"bodies\":{},\"substeps\":{:.2},\"iterations\":{},\"gpu_ms\":{:.4},\"frame_ms\":{:.4},\"whole_substeps\":{:.2},\"wall_ms\":{:.4},\"timed_substeps\":{:.2},\"cpu_us\":{:.1},\"wait_us\":{:.1},\"rapier_us\":{:.1},\"density_error_mean\":{:.3},\"density_error_p95\":{:.3},\"v_max\":{:.2},\"time_debt\":{:.5},\"most_neighbours\":{}}}",
            gpu.adapter_name(),
            r.solver,
            r.scene,
            r.setup,
            r.n,
            r.bodies,
            r.substeps,
            r.iterations,
            r.gpu_ms,
            r.frame_ms,
            r.whole_substeps,
            r.wall_ms,
            r.timed_substeps,
            r.cpu_us,
            r.wait_us,
            r.rapier_us,
            r.err_mean,
            r.err_p95,
            r.v_max,
            r.debt,
            r.most_neighbours
        );
    }
}
