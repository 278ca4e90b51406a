//! The GPU solver. One substep reads like the paper:
//! plan -> neighbour grid -> density -> forces -> integrate (+ walls); with a coupling hook,
//! the fixed solids' density and force terms follow density and forces, and the contact search
//! follows integrate.

pub mod buffers;
pub mod passes;
mod readback;

use crate::error::{CascataError, Result};
use crate::gpu::{Gpu, Profiler, Requirements, TimingTable, compute_pass};
use crate::params::{FluidParams, validate_dt};
use crate::particles::{FluidStats, Particles, block_positions, check_spawn};
use crate::sph::timestep::{substep_limit, substeps_for};
use buffers::{FluidBuffers, FrameGpu, StateGpu};
use glam::Vec3;
use passes::*;
use readback::StatsRing;

/// Stages of a substep, for tests that run them one by one.
#[doc(hidden)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Grid,
    Density,
    /// The coupling's share of density (fixed solids as virtual fluid).
    GroundDensity,
    Forces,
    /// The coupling's pressure force from fixed solids.
    GroundForces,
    Integrate,
    Contact,
}

/// Every stage of a substep, in order.
const ALL_STAGES: [Stage; 7] = [
    Stage::Grid,
    Stage::Density,
    Stage::GroundDensity,
    Stage::Forces,
    Stage::GroundForces,
    Stage::Integrate,
    Stage::Contact,
];

/// Work a coupling adds to every substep: after density and after forces (the fixed solids'
/// share of density and their pressure force), and after integrate (the contact search against the
/// world). `cur` is the particle array holding the latest data, `upper` the dispatch bound.
pub trait SubstepHook {
    /// After density: adds to each particle's density.
    fn encode_density(&self, _pass: &mut wgpu::ComputePass<'_>, _cur: usize, _upper: u32) {}
    /// After forces: adds to each particle's acceleration.
    fn encode_forces(&self, _pass: &mut wgpu::ComputePass<'_>, _cur: usize, _upper: u32) {}
    /// After integrate: moves particles out of solids.
    fn encode_contact(&self, pass: &mut wgpu::ComputePass<'_>, cur: usize, upper: u32);
}

/// Raw sorted GPU arrays, for tests that compare passes with their CPU twins.
#[doc(hidden)]
#[derive(Debug, Clone)]
pub struct DebugArrays {
    pub count: u32,
    pub pos: Vec<[f32; 4]>,
    pub vel: Vec<[f32; 4]>,
    pub ids: Vec<u32>,
    pub density: Vec<f32>,
    pub neighbours: Vec<u32>,
    pub accel: Vec<[f32; 4]>,
    pub prev: Vec<[f32; 4]>,
    pub cell_start: Vec<u32>,
    pub state: StateGpu,
}

/// SPH water simulated entirely on the GPU (Müller 2003). Particle data never leaves the GPU
/// on the per-frame path; statistics come back a frame late through a staging ring.
pub struct GpuFluid {
    gpu: Gpu,
    params: FluidParams,
    bufs: FluidBuffers,
    plan: PlanPass,
    grid: GridPass,
    density: DensityPass,
    forces: ForcesPass,
    integrate: IntegratePass,
    spawner: SpawnPass,
    /// Which of the double-buffered particle arrays holds the latest data.
    cur: usize,
    /// Upper bound on the GPU particle count (dispatch size).
    upper: u32,
    next_id: u32,
    serial: u32,
    known: StateGpu,
    ring: StatsRing,
    profiler: Option<Profiler>,
    profiling: bool,
    profiled_steps: u64,
    hook: Option<std::sync::Arc<dyn SubstepHook>>,
    split: Option<bool>,
}

/// Below this many particles the density and force passes use nine invocations per particle.
pub const SPLIT_BELOW: u32 = 400_000;

impl GpuFluid {
    /// Validates `params`, checks the device limits, allocates and builds the pipelines.
    pub fn new(gpu: &Gpu, params: FluidParams) -> Result<Self> {
        params.validate()?;
        gpu.check(&Requirements {
            storage_binding: FluidBuffers::largest_binding(&params),
            storage_buffers_per_stage: 8,
        })?;
        let scope = gpu.scope();
        let bufs = FluidBuffers::new(gpu, &params);
        let fluid = Self {
            plan: PlanPass::new(gpu, &bufs),
            grid: GridPass::new(gpu, &bufs),
            density: DensityPass::new(gpu, &bufs),
            forces: ForcesPass::new(gpu, &bufs),
            integrate: IntegratePass::new(gpu, &bufs),
            spawner: SpawnPass::new(gpu),
            ring: StatsRing::new(gpu, 3),
            profiler: None,
            bufs,
            gpu: gpu.clone(),
            params,
            cur: 0,
            upper: 0,
            next_id: 0,
            serial: 0,
            known: StateGpu {
                a_max: params.gravity.length(),
                ..Default::default()
            },
            profiling: false,
            profiled_steps: 0,
            hook: None,
            split: None,
        };
        scope.finish("creating the fluid")?;
        Ok(fluid)
    }

    /// Parameters.
    pub fn params(&self) -> &FluidParams {
        &self.params
    }

    /// Sets the work run after integrate in every substep (a coupling's contact search).
    pub fn set_hook(&mut self, hook: Option<std::sync::Arc<dyn SubstepHook>>) {
        self.hook = hook;
    }

    /// Forces the density and force passes to one invocation per particle (`Some(false)`), nine
    /// per particle (`Some(true)`), or lets the count decide (`None`: split below
    /// [`SPLIT_BELOW`] particles).
    pub fn set_split_rows(&mut self, split: Option<bool>) {
        self.split = split;
    }

    fn split_rows(&self) -> bool {
        self.split.unwrap_or(self.upper < SPLIT_BELOW)
    }

    /// Upper bound on the particle count used for dispatch sizes.
    pub fn dispatch_bound(&self) -> u32 {
        self.upper
    }

    /// The GPU context.
    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    /// The buffers (positions for rendering, say: `buffers().pos[current()]`).
    pub fn buffers(&self) -> &FluidBuffers {
        &self.bufs
    }

    /// Index of the particle arrays holding the latest data.
    pub fn current(&self) -> usize {
        self.cur
    }

    /// Spawns particles; returns the id of the first. Ids are stable for a particle's life.
    pub fn spawn(&mut self, positions: &[Vec3], velocities: &[Vec3]) -> Result<u32> {
        check_spawn(&self.params, positions, velocities)?;
        let n = positions.len() as u64;
        let cap = self.params.capacity as u64;
        if self.upper as u64 + n > cap {
            // The bound may be stale after removals: ask the GPU for the exact count.
            self.sync_state()?;
            let alive = self.known.count as u64;
            if alive + n > cap {
                return Err(CascataError::CapacityExceeded {
                    requested: n,
                    available: cap - alive,
                });
            }
        }
        if n == 0 {
            return Ok(self.next_id);
        }
        if self.next_id as u64 + n > u32::MAX as u64 {
            return Err(CascataError::CapacityExceeded {
                requested: n,
                available: (u32::MAX - self.next_id) as u64,
            });
        }
        let first = self.next_id;
        let batch = SpawnBatch {
            pos: positions.iter().map(|p| [p.x, p.y, p.z, 0.0]).collect(),
            vel: velocities.iter().map(|v| [v.x, v.y, v.z, 0.0]).collect(),
            ids: (first..first + n as u32).collect(),
        };
        let scope = self.gpu.scope();
        let mut enc = self.encoder();
        self.spawner
            .encode(&self.gpu, &mut enc, &self.bufs, self.cur, &batch);
        self.gpu.queue.submit([enc.finish()]);
        scope.finish("spawn")?;
        self.next_id += n as u32;
        self.upper += n as u32;
        Ok(first)
    }

    /// Spawns a block of `counts` particles at the rest spacing from corner `min`, at rest.
    pub fn spawn_block(&mut self, min: Vec3, counts: [u32; 3]) -> Result<u32> {
        let pos = block_positions(min, counts, self.params.spacing);
        let vel = vec![Vec3::ZERO; pos.len()];
        self.spawn(&pos, &vel)
    }

    /// Advances by `dt` seconds in adaptive substeps: each substep takes
    /// dt_sub = min(lambda h / (c + v_max), 0.25 sqrt(h / a_max), remaining / substeps_left),
    /// chosen on the GPU from the previous substep's reductions. The substep count is estimated
    /// on the CPU from the latest (one frame old) statistics, capped by `max_substeps`; time a
    /// frame could not cover is carried into the next ([`FluidStats::time_debt`]).
    pub fn step(&mut self, dt: f32) -> Result<()> {
        self.step_with(dt, &mut |_| {}, &mut |_| {})
    }

    /// [`GpuFluid::step`] with more work in the same submission: `before` records into the
    /// encoder ahead of the substeps (a heightmap draw, say) and `after` behind them (copies
    /// for read-back). One submission per frame saves the caller a queue submit each.
    pub fn step_with(
        &mut self,
        dt: f32,
        before: &mut dyn FnMut(&mut wgpu::CommandEncoder),
        after: &mut dyn FnMut(&mut wgpu::CommandEncoder),
    ) -> Result<()> {
        validate_dt(dt)?;
        self.harvest()?;
        let limit = substep_limit(&self.params, self.known.v_max, self.known.a_max);
        let n = substeps_for(dt + self.known.remaining, limit, self.params.max_substeps);
        self.run(dt, n, 0, None, before, after)
    }

    /// Advances exactly one substep of `dt` seconds, with no stability limit (benchmarks).
    pub fn step_fixed(&mut self, dt: f32) -> Result<()> {
        validate_dt(dt)?;
        self.harvest()?;
        self.run(dt, 1, 1, None, &mut |_| {}, &mut |_| {})
    }

    /// Advances `n` substeps of `dt` seconds each in one submission, with no stability limit
    /// (benchmarks: amortises the per-submit cost).
    pub fn step_substeps(&mut self, dt: f32, n: u32) -> Result<()> {
        validate_dt(dt)?;
        self.harvest()?;
        self.run(dt, n, 1, None, &mut |_| {}, &mut |_| {})
    }

    /// Substeps the next `step(dt)` would take, from the latest statistics.
    pub fn planned_substeps(&self, dt: f32) -> u32 {
        let limit = substep_limit(&self.params, self.known.v_max, self.known.a_max);
        substeps_for(dt + self.known.remaining, limit, self.params.max_substeps)
    }

    fn encoder(&self) -> wgpu::CommandEncoder {
        self.gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("cascata step"),
            })
    }

    fn run(
        &mut self,
        dt: f32,
        substeps: u32,
        mode: u32,
        stages: Option<&[Stage]>,
        before: &mut dyn FnMut(&mut wgpu::CommandEncoder),
        after: &mut dyn FnMut(&mut wgpu::CommandEncoder),
    ) -> Result<()> {
        self.serial = self.serial.wrapping_add(1);
        let frame = FrameGpu {
            dt,
            substeps,
            serial: self.serial,
            mode,
        };
        let scope = self.gpu.scope();
        self.bufs.frame.write(&self.gpu, 0, &[frame]);
        let mut enc = self.encoder();
        before(&mut enc);
        let mut prof = if self.profiling {
            self.profiler.take()
        } else {
            None
        };
        if prof.is_some() {
            // One compute pass per stage, each timed.
            for _ in 0..substeps {
                self.encode_substep(&mut enc, &mut prof, stages);
            }
        } else {
            // The whole step in one compute pass: wgpu still orders the dispatches (a barrier
            // between dependent ones) but pass boundaries cost about 15 us each on an H100.
            let mut pass = compute_pass(&mut enc, None, "step");
            for _ in 0..substeps {
                self.encode_stages(&mut pass, true, stages);
            }
        }
        after(&mut enc);
        let slot = self.ring.record(&mut enc, &self.bufs.state.buffer);
        if let Some(p) = &prof {
            p.resolve(&mut enc);
        }
        self.gpu.queue.submit([enc.finish()]);
        if let Some(i) = slot {
            self.ring.map(i);
        }
        if let Some(mut p) = prof {
            let r = p.collect(&self.gpu);
            self.profiler = Some(p);
            r?;
            self.profiled_steps += 1;
        }
        scope.finish("step")
    }

    /// One substep in timed passes (one per stage).
    fn encode_substep(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        prof: &mut Option<Profiler>,
        stages: Option<&[Stage]>,
    ) {
        let upper = self.upper;
        compute_pass(enc, prof.as_mut(), "plan").pipeline_and(|p| self.plan.encode(p));
        for &stage in stages.unwrap_or(&ALL_STAGES) {
            if stage == Stage::Grid {
                // Three timed parts; the order and dispatches are those of `encode_stages`.
                compute_pass(enc, prof.as_mut(), "grid_count").pipeline_and(|p| {
                    self.grid.encode_clear(p);
                    self.grid.encode_count(p, self.cur, upper)
                });
                compute_pass(enc, prof.as_mut(), "grid_scan")
                    .pipeline_and(|p| self.grid.scan.encode(p));
                compute_pass(enc, prof.as_mut(), "grid_scatter")
                    .pipeline_and(|p| self.grid.encode_scatter(p, self.cur, upper));
                self.cur = 1 - self.cur;
                continue;
            }
            let coupled = matches!(
                stage,
                Stage::GroundDensity | Stage::GroundForces | Stage::Contact
            );
            if coupled && self.hook.is_none() {
                continue;
            }
            let name = match stage {
                Stage::Density => "density",
                Stage::GroundDensity => "ground density",
                Stage::Forces => "forces",
                Stage::GroundForces => "ground forces",
                Stage::Integrate => "integrate",
                _ => "contact",
            };
            let mut p = compute_pass(enc, prof.as_mut(), name);
            self.encode_stages(&mut p, false, Some(&[stage]));
        }
    }

    /// One substep, as the paper: plan -> neighbour grid -> density (+ ground) -> forces
    /// (+ ground) -> integrate -> contact (the last three parts when coupled), into `pass`.
    fn encode_stages(
        &mut self,
        pass: &mut wgpu::ComputePass<'_>,
        plan: bool,
        stages: Option<&[Stage]>,
    ) {
        let upper = self.upper;
        let list = stages.unwrap_or(&ALL_STAGES);
        if plan {
            self.plan.encode(pass);
        }
        for &stage in list {
            match stage {
                Stage::Grid => {
                    self.grid.encode_clear(pass);
                    self.grid.encode_count(pass, self.cur, upper);
                    self.grid.scan.encode(pass);
                    self.grid.encode_scatter(pass, self.cur, upper);
                    self.cur = 1 - self.cur;
                }
                Stage::Density => self
                    .density
                    .encode(pass, self.cur, upper, self.split_rows()),
                Stage::Forces => self.forces.encode(pass, self.cur, upper, self.split_rows()),
                Stage::Integrate => self.integrate.encode(pass, self.cur, upper),
                Stage::GroundDensity | Stage::GroundForces | Stage::Contact => {
                    if let Some(h) = &self.hook {
                        match stage {
                            Stage::GroundDensity => h.encode_density(pass, self.cur, upper),
                            Stage::GroundForces => h.encode_forces(pass, self.cur, upper),
                            _ => h.encode_contact(pass, self.cur, upper),
                        }
                    }
                }
            }
        }
    }

    fn harvest(&mut self) -> Result<()> {
        self.gpu.poll()?;
        if let Some(s) = self.ring.harvest() {
            self.known = s;
        }
        Ok(())
    }

    fn sync_state(&mut self) -> Result<()> {
        let s = self.bufs.state.read(&self.gpu, 1)?[0];
        self.known = s;
        self.upper = s.count;
        Ok(())
    }

    /// Latest statistics without waiting (about one frame old).
    pub fn stats(&mut self) -> Result<FluidStats> {
        self.harvest()?;
        Ok(self.known.stats())
    }

    /// Statistics after all submitted work, waiting for the GPU.
    pub fn stats_sync(&mut self) -> Result<FluidStats> {
        self.sync_state()?;
        Ok(self.known.stats())
    }

    /// Waits for all submitted work.
    pub fn wait(&self) -> Result<()> {
        self.gpu.wait()
    }

    /// Alive particles read back to the CPU (blocking), sorted by id.
    pub fn particles(&mut self) -> Result<Particles> {
        self.sync_state()?;
        let n = self.known.count as u64;
        let c = self.cur;
        let pos = self.bufs.pos[c].read(&self.gpu, n)?;
        let vel = self.bufs.vel[c].read(&self.gpu, n)?;
        let ids = self.bufs.ids[c].read(&self.gpu, n)?;
        let rho = self.bufs.density.read(&self.gpu, n)?;
        let mut out = Particles::default();
        for i in 0..n as usize {
            if pos[i][3] == crate::sph::muller2003::flag::ALIVE {
                out.ids.push(ids[i]);
                out.positions.push(Vec3::from_slice(&pos[i][..3]));
                out.velocities.push(Vec3::from_slice(&vel[i][..3]));
                out.densities.push(rho[i]);
            }
        }
        out.sort_by_id();
        Ok(out)
    }

    /// Turns per-pass GPU timestamps on or off. Returns false (and stays off) when the device
    /// has no `TIMESTAMP_QUERY`. While on, each step waits for its timestamps.
    pub fn set_profiling(&mut self, on: bool) -> bool {
        if on && self.profiler.is_none() {
            self.profiler = Profiler::new(&self.gpu, 2048);
        }
        self.profiling = on && self.profiler.is_some();
        self.profiling
    }

    /// Per-pass GPU times accumulated while profiling.
    pub fn timings(&self) -> TimingTable {
        self.profiler
            .as_ref()
            .map(|p| p.table(self.profiled_steps))
            .unwrap_or_default()
    }

    /// Clears the accumulated timings.
    pub fn reset_timings(&mut self) {
        if let Some(p) = &mut self.profiler {
            p.reset();
        }
        self.profiled_steps = 0;
    }

    /// Test hook: makes the velocity of particle `id` NaN. Returns false if it is not alive.
    #[doc(hidden)]
    pub fn poison_particle(&mut self, id: u32) -> Result<bool> {
        self.sync_state()?;
        let n = self.known.count as u64;
        let ids = self.bufs.ids[self.cur].read(&self.gpu, n)?;
        match ids.iter().position(|&i| i == id) {
            Some(i) => {
                self.bufs.vel[self.cur].write(&self.gpu, i as u64, &[[f32::NAN; 4]]);
                Ok(true)
            }
            None => Ok(false),
        }
    }

    /// Test hook: runs `plan` (fixed dt) then the given stages once.
    #[doc(hidden)]
    pub fn debug_stages(&mut self, dt: f32, stages: &[Stage]) -> Result<()> {
        validate_dt(dt)?;
        self.run(dt, 1, 1, Some(stages), &mut |_| {}, &mut |_| {})
    }

    /// Test hook: reads the raw sorted arrays.
    #[doc(hidden)]
    pub fn debug_read(&mut self) -> Result<DebugArrays> {
        self.sync_state()?;
        let n = self.known.count as u64;
        let c = self.cur;
        let g = &self.gpu;
        Ok(DebugArrays {
            count: self.known.count,
            pos: self.bufs.pos[c].read(g, n)?,
            vel: self.bufs.vel[c].read(g, n)?,
            ids: self.bufs.ids[c].read(g, n)?,
            density: self.bufs.density.read(g, n)?,
            neighbours: self.bufs.neighbours.read(g, n)?,
            accel: self.bufs.accel.read(g, n)?,
            prev: self.bufs.prev.read(g, n)?,
            cell_start: self.bufs.cells.read(g, self.bufs.cells.len())?,
            state: self.known,
        })
    }
}

trait PassExt {
    fn pipeline_and(self, f: impl FnOnce(&mut Self));
}

impl PassExt for wgpu::ComputePass<'_> {
    fn pipeline_and(mut self, f: impl FnOnce(&mut Self)) {
        f(&mut self);
    }
}
