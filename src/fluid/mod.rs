//! The GPU solver (Müller 2003). A frame is recorded as one flat list of named stages
//! ([`frame`]): plan -> neighbour grid -> density -> forces -> integrate per substep. The
//! solver's stages are public so that a coupling records its own work between them
//! ([`crate::coupling::WaterWorld::step`]); the solver names none of the coupling's stages.

pub(crate) mod buffers;
pub mod frame;
pub(crate) mod passes;
pub mod queries;
pub mod sources;

pub use buffers::{FluidGroups, StepMode};
pub use frame::{Frame, Stage};
pub use passes::{LANES, Rows};
pub use queries::Answers;
pub use sources::{FaucetId, SinkId};

use crate::error::{CascataError, Result};
use crate::gpu::{Gpu, Profiler, ReadbackRing, Requirements, TimingTable};
use crate::params::{FluidParams, Solver};
use crate::particles::{FluidStats, Particles, block_positions, check_spawn};
use crate::sph::pbf2013;
use buffers::{FluidBuffers, StateGpu};
use glam::Vec3;
use passes::*;
use sources::Sources;
use std::collections::VecDeque;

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
    pub state: buffers::StateGpu,
    /// PBF: each particle's neighbour list (its kept entries) and full count; empty under
    /// WCSPH.
    pub lists: Vec<Vec<u32>>,
    pub list_counts: Vec<u32>,
    /// PBF: whether each particle's list was packed in 16-bit entries
    /// ([`crate::sph::pbf2013::LIST_PACKED`]).
    pub list_packed: Vec<bool>,
    /// PBF: each particle's lambda (empty under WCSPH).
    pub lambda: Vec<f32>,
}

/// SPH water simulated entirely on the GPU (Müller 2003). Particle data never leaves the GPU
/// on the per-frame path; statistics come back a frame late through a read-back ring.
pub struct GpuFluid {
    gpu: Gpu,
    params: FluidParams,
    bufs: FluidBuffers,
    groups: FluidGroups,
    plan: PlanPass,
    grid: GridPass,
    density: RowPass,
    forces: RowPass,
    integrate: IntegratePass,
    /// The position-based solver's passes, when it is the model.
    pbf: Option<PbfPasses>,
    /// PBF: the grid was rebuilt since the neighbour lists were written (the next density
    /// sweep writes them).
    lists_stale: bool,
    /// PBF: the predict recorded since the last grid counted the particles into the cells
    /// (the cell counts are not zero: the grid must follow, and starts from its scan).
    counted: bool,
    /// PBF: corrections recorded since the grid (the substep's last one writes the raw
    /// velocities).
    corrections: u32,
    /// PBF: the last stage was the substep's last correction, so the raw velocities are
    /// current and the velocity update reads them.
    raw_ready: bool,
    spawner: SpawnPass,
    sources: Sources,
    queries: queries::Queries,
    /// Particles appended by frames and spawns whose statistics have not come back yet, by
    /// the serial of the frame they are part of (they tighten the dispatch bound later).
    appended: VecDeque<(u32, u32)>,
    /// Which of the double-buffered particle arrays holds the latest data.
    cur: usize,
    /// Upper bound on the GPU particle count (dispatch size).
    upper: u32,
    next_id: u32,
    serial: u32,
    known: StateGpu,
    ring: ReadbackRing<u32>,
    profiler: Option<Profiler>,
    profiling: bool,
    profiled_steps: u64,
    rows: Option<Rows>,
}

/// What the device must allow for a fluid of `params` with its coupling: storage buffers per
/// stage and the largest storage binding (bytes).
pub fn required_limits(params: &FluidParams) -> Requirements {
    Requirements {
        storage_binding: FluidBuffers::largest_binding(params),
        storage_buffers_per_stage: STORAGE_BUFFERS_PER_STAGE
            .max(crate::coupling::world::STORAGE_BUFFERS_PER_STAGE),
    }
}

/// Below this many particles the neighbour sweeps use several invocations per particle
/// ([`Rows::Split`]).
pub const SPLIT_BELOW: u32 = 400_000;

/// Storage buffers the fluid's passes bind in one stage at most (the grid's permutation under
/// PBF, which carries the start positions too).
pub const STORAGE_BUFFERS_PER_STAGE: u32 = 11;

impl GpuFluid {
    /// Validates `params`, checks the device limits, allocates and builds the pipelines.
    pub fn new(gpu: &Gpu, params: FluidParams) -> Result<Self> {
        params.validate()?;
        gpu.check(&Requirements {
            storage_binding: FluidBuffers::largest_binding(&params),
            storage_buffers_per_stage: STORAGE_BUFFERS_PER_STAGE,
        })?;
        let scope = gpu.scope();
        let bufs = FluidBuffers::new(gpu, &params);
        let fluid = Self {
            plan: PlanPass::new(gpu, &bufs),
            grid: GridPass::new(gpu, &bufs, matches!(params.solver, Solver::Pbf(_))),
            density: density_pass(gpu, &bufs),
            forces: forces_pass(gpu, &bufs),
            integrate: IntegratePass::new(gpu, &bufs),
            pbf: match &params.solver {
                crate::params::Solver::Pbf(s) => Some(PbfPasses::new(
                    gpu,
                    &bufs,
                    s,
                    pbf2013::ListLayout::new(&params),
                )),
                crate::params::Solver::Wcsph => None,
            },
            lists_stale: true,
            counted: false,
            corrections: 0,
            raw_ready: false,
            spawner: SpawnPass::new(gpu),
            sources: Sources::new(gpu),
            queries: queries::Queries::new(gpu, &bufs),
            appended: VecDeque::new(),
            groups: FluidGroups::new(gpu, &bufs),
            ring: ReadbackRing::new(
                "cascata stats ring",
                std::mem::size_of::<StateGpu>() as u64,
                3,
            ),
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
            rows: None,
        };
        scope.finish("creating the fluid")?;
        Ok(fluid)
    }

    /// Serial of the frame being recorded, or of the last one (one more each frame, wrapping).
    pub fn frame_serial(&self) -> u32 {
        self.serial
    }

    /// Parameters.
    pub fn params(&self) -> &FluidParams {
        &self.params
    }

    /// Forces the density and force passes to one invocation per particle or nine, or lets the
    /// count decide (`None`: [`Rows::Split`] below [`SPLIT_BELOW`] particles).
    pub fn set_rows(&mut self, rows: Option<Rows>) {
        self.rows = rows;
    }

    fn rows(&self) -> Rows {
        self.rows.unwrap_or(if self.upper < SPLIT_BELOW {
            Rows::Split
        } else {
            Rows::Whole
        })
    }

    /// Upper bound on the particle count used for dispatch sizes.
    pub fn dispatch_bound(&self) -> u32 {
        self.upper
    }

    /// The GPU context.
    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    /// The fluid's bind groups for passes of other modules (group 0 of their pipelines).
    pub fn groups(&self) -> &FluidGroups {
        &self.groups
    }

    /// The read-only group over the particle arrays holding the latest data.
    pub fn read_group(&self) -> &wgpu::BindGroup {
        self.groups.read(self.cur)
    }

    /// The read-write group over the particle arrays holding the latest data.
    pub fn access_group(&self) -> &wgpu::BindGroup {
        self.groups.access(self.cur)
    }

    /// Sorted particle positions (`vec4<f32>`: xyz in m, w the flag, 0 alive), the first
    /// [`GpuFluid::dispatch_bound`] entries valid; for drawing particles. Read only.
    pub fn positions(&self) -> &wgpu::Buffer {
        self.bufs.pos[self.cur].raw()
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
        let mut enc = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("cascata spawn"),
            });
        self.spawner
            .encode(&self.gpu, &mut enc, &self.bufs, self.cur, &batch);
        self.gpu.submit([enc.finish()]);
        scope.finish("spawn")?;
        self.next_id += n as u32;
        self.grow_bound_after(n as u32, self.serial.wrapping_add(1));
        Ok(first)
    }

    /// Spawns a block of `counts` particles at the rest spacing from corner `min`, at rest.
    pub fn spawn_block(&mut self, min: Vec3, counts: [u32; 3]) -> Result<u32> {
        let pos = block_positions(min, counts, self.params.spacing);
        let vel = vec![Vec3::ZERO; pos.len()];
        self.spawn(&pos, &vel)
    }

    fn harvest(&mut self) -> Result<()> {
        self.gpu.poll()?;
        if let Some((serial, bytes)) = self.ring.newest() {
            self.known = bytemuck::pod_read_unaligned(&bytes);
            // The count at the end of frame `serial`, plus what later frames and spawns append,
            // bounds the count now.
            self.appended
                .retain(|&(s, _)| s.wrapping_sub(serial) as i32 > 0);
            let later: u64 = self.appended.iter().map(|&(_, n)| n as u64).sum();
            let bound = (self.known.count as u64 + later).min(self.params.capacity as u64);
            self.upper = self.upper.min(bound as u32);
        }
        Ok(())
    }

    /// Raises the dispatch bound by `n` particles appended in this frame.
    fn grow_bound(&mut self, n: u32) {
        self.grow_bound_after(n, self.serial);
    }

    fn grow_bound_after(&mut self, n: u32, serial: u32) {
        if n == 0 {
            return;
        }
        self.upper = (self.upper as u64 + n as u64).min(self.params.capacity as u64) as u32;
        self.appended.push_back((serial, n));
    }

    fn sync_state(&mut self) -> Result<()> {
        let s = self.bufs.state.read(&self.gpu, 1)?[0];
        self.known = s;
        self.upper = s.count;
        self.appended.clear();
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

    /// Waits for this crate's submitted work (not the rest of a shared device's).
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

    /// While profiling ([`GpuFluid::set_profiling`]), time whole frames instead of stages:
    /// the frame's stages in one compute pass, as an unprofiled frame records them, timed as
    /// a whole (`frame` in [`GpuFluid::timings`]; the coupling's render passes keep their own
    /// rows). Returns false when there is no profiler.
    pub fn set_profile_whole_frames(&mut self, on: bool) -> bool {
        match &mut self.profiler {
            Some(p) => {
                p.set_whole_frames(on);
                true
            }
            None => false,
        }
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

    /// Sets the gravity g (m/s^2) the water falls under from the next step on, as a game that
    /// changes its physics world's gravity does (a `WaterWorld` predicts its bodies' support
    /// from it too). A non-finite component is a typed error naming it, and nothing changes.
    pub fn set_gravity(&mut self, g: Vec3) -> Result<()> {
        // Called every tick by the bevy plugin: the same gravity costs one compare.
        if g == self.params.gravity {
            return Ok(());
        }
        let p = FluidParams {
            gravity: g,
            ..self.params
        };
        p.validate()?;
        self.params = p;
        self.bufs
            .params
            .write(&self.gpu, 0, &[buffers::SimParamsGpu::new(&p)]);
        Ok(())
    }

    /// Drops the simulated time carried into the next frame ([`FluidStats::time_debt`]), as a
    /// game does after a pause or a loading screen.
    pub fn clear_time_debt(&mut self) {
        self.gpu.write_buffer(
            self.bufs.state.raw(),
            buffers::REMAINING_OFFSET,
            bytemuck::bytes_of(&0.0f32),
        );
        self.known.remaining = 0.0;
    }

    /// Test hook: where lists may pack ([`pbf2013::PACK_FROM`] particles of capacity), they
    /// pack where their candidates lie within `reach` of the particle in the sorted order
    /// ([`pbf2013::LIST_REACH`] by default; 0: never), so that tests run both encodings in
    /// one build of the passes.
    #[doc(hidden)]
    pub fn debug_set_list_reach(&mut self, reach: u32) {
        self.gpu.write_buffer(
            self.bufs.params.raw(),
            std::mem::offset_of!(buffers::SimParamsGpu, list_reach) as u64,
            bytemuck::bytes_of(&reach),
        );
    }

    /// Test hook: reads the raw sorted arrays.
    #[doc(hidden)]
    pub fn debug_read(&mut self) -> Result<DebugArrays> {
        self.sync_state()?;
        let n = self.known.count as u64;
        let c = self.cur;
        let g = &self.gpu;
        let (mut lists, mut list_counts, mut lambda) = (Vec::new(), Vec::new(), Vec::new());
        let mut list_packed = Vec::new();
        if self.pbf.is_some() {
            lambda = self
                .bufs
                .pos_lambda
                .read(g, n)?
                .iter()
                .map(|l| l[3])
                .collect();
            let (len, stride) = (
                pbf2013::list_len(&self.params) as usize,
                self.params.capacity as usize,
            );
            let shift = pbf2013::list_shift(&self.params);
            let all = self.bufs.list.read(g, self.bufs.list.len())?;
            let words = self.bufs.list_count.read(g, n)?;
            lists = (0..n as usize)
                .map(|i| {
                    let kept = (pbf2013::list_total(words[i]) as usize).min(len);
                    (0..kept)
                        .map(|k| pbf2013::list_entry(&all, i, k, words[i], stride, shift) as u32)
                        .collect()
                })
                .collect();
            list_counts = words.iter().map(|&w| pbf2013::list_total(w)).collect();
            list_packed = words
                .iter()
                .map(|&w| w & pbf2013::LIST_PACKED != 0)
                .collect();
        }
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
            lists,
            list_counts,
            list_packed,
            lambda,
        })
    }
}
