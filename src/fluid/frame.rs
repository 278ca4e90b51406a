//! A frame of the solver as one flat list of named stages, recorded into one submission:
//!
//! ```text
//! begin_frame                      plan the substeps, open the command encoder
//! run_sources                      sinks drain, faucets emit (when the fluid has any)
//! per substep, Solver::Wcsph (Müller 2003):
//!     plan_substep                 dt_sub on the GPU from the last substep's reductions
//!     build_grid                   counting sort into the other particle array
//!     compute_density              poly6 density
//!     compute_forces               pressure, viscosity, gravity
//!     integrate                    symplectic Euler, walls
//! per substep, Solver::Pbf (Macklin and Müller 2013):
//!     plan_substep                 dt_sub = the frame's dt / substeps
//!     predict_positions            x* = x + dt (v + dt g), and the grid's count at x*
//!     build_grid                   counting sort of x* (the start x carried along)
//!     per iteration:
//!         compute_density          density, constraint gradients and lambda at x*
//!         correct_positions        dx, walls; x* + dx in place; the last also
//!                                  (x* - x) / dt and rho for the velocities
//!     update_velocities            v = (x* - x) / dt, XSPH
//! answer_queries                   water queries, their answers into a read-back ring
//! end_frame                        statistics into the read-back ring, submit
//! ```
//!
//! [`GpuFluid::step`] runs exactly this list; a coupling records the same stages with its own
//! between them ([`crate::coupling::WaterWorld::step`]), binding the fluid's groups
//! ([`GpuFluid::access_group`]) for the particles as they are after the last stage.

use super::GpuFluid;
use super::buffers::{FrameGpu, StepMode};
use crate::error::Result;
use crate::gpu::{AfterSubmit, ErrorScope, Recorder};
#[cfg(doc)]
use crate::gpu::{Gpu, ReadbackRing};
use crate::params::{Solver, validate_dt};
use crate::sph::pbf2013;
use crate::sph::timestep::{substep_limit, substeps_for};

/// One frame being recorded: its command encoder and the substeps it was planned with.
pub struct Frame {
    rec: Recorder,
    time: f32,
    substeps: u32,
    iterations: u32,
    scope: ErrorScope,
    /// What runs once the frame is submitted (other modules' read-back maps).
    after: Vec<AfterSubmit>,
}

impl Frame {
    /// Substeps this frame runs.
    pub fn substeps(&self) -> u32 {
        self.substeps
    }

    /// Simulated time the frame covers (s): the step's dt, or substeps x dt when fixed.
    pub fn time(&self) -> f32 {
        self.time
    }

    /// Constraint iterations per substep (PBF; 0 under WCSPH).
    pub fn iterations(&self) -> u32 {
        self.iterations
    }

    /// Runs `f` once the frame is submitted (on the submit thread: [`Gpu::submit_later`]);
    /// for read-back copies recorded into the frame ([`ReadbackRing::map_after_submit`]).
    pub fn after_submit(&mut self, f: AfterSubmit) {
        self.after.push(f);
    }

    /// The frame's recorder, for the stages of other modules.
    pub fn recorder(&mut self) -> &mut Recorder {
        &mut self.rec
    }
}

/// Solver stages, for tests that run them one by one ([`GpuFluid::debug_stages`]).
#[doc(hidden)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Grid,
    Density,
    Forces,
    Integrate,
    Predict,
    Correct,
    Velocity,
    Sources,
    Queries,
}

impl GpuFluid {
    /// Advances by `dt` seconds in adaptive substeps: each substep takes
    /// dt_sub = min(lambda h / (c + v_max), 0.25 sqrt(h / a_max), remaining / substeps_left),
    /// chosen on the GPU from the previous substep's reductions. The substep count is estimated
    /// on the CPU from the latest (one frame old) statistics, capped by `max_substeps`; time a
    /// frame could not cover is carried into the next ([`crate::FluidStats::time_debt`]), at
    /// most `max_time_debt` of it.
    pub fn step(&mut self, dt: f32) -> Result<()> {
        let mut frame = self.begin_frame(dt)?;
        self.run_sources(&mut frame);
        for _ in 0..frame.substeps() {
            self.substep(&mut frame);
        }
        self.answer_queries(&mut frame);
        self.end_frame(frame)
    }

    /// Advances exactly one substep of `dt` seconds, with no stability limit (benchmarks).
    pub fn step_fixed(&mut self, dt: f32) -> Result<()> {
        self.step_substeps(dt, 1)
    }

    /// Advances `n` substeps of `dt` seconds each in one submission, with no stability limit
    /// (benchmarks: amortises the per-submit cost).
    pub fn step_substeps(&mut self, dt: f32, n: u32) -> Result<()> {
        let mut frame = self.begin_fixed(dt, n)?;
        self.run_sources(&mut frame);
        for _ in 0..n {
            self.substep(&mut frame);
        }
        self.answer_queries(&mut frame);
        self.end_frame(frame)
    }

    /// The solver's substep alone, in order.
    pub fn substep(&mut self, frame: &mut Frame) {
        self.plan_substep(frame);
        match self.params.solver {
            Solver::Wcsph => {
                self.build_grid(frame);
                self.compute_density(frame);
                self.compute_forces(frame);
                self.integrate(frame);
            }
            Solver::Pbf(_) => {
                self.predict_positions(frame);
                self.build_grid(frame);
                for _ in 0..frame.iterations() {
                    self.compute_density(frame);
                    self.correct_positions(frame);
                }
                self.update_velocities(frame);
            }
        }
    }

    /// Substeps the next `step(dt)` would take, from the latest statistics: under WCSPH the
    /// stability limit's, under PBF the speed rule's ([`pbf2013::substeps_for`]).
    pub fn planned_substeps(&self, dt: f32) -> u32 {
        let debt = self.known.remaining.min(self.params.max_time_debt);
        match &self.params.solver {
            Solver::Wcsph => {
                let limit = substep_limit(&self.params, self.known.v_max, self.known.a_max);
                substeps_for(dt + debt, limit, self.params.max_substeps)
            }
            Solver::Pbf(s) => pbf2013::substeps_for(self.known.v_max, dt + debt, &self.params, s),
        }
    }

    /// Starts an adaptive frame of `dt` seconds: takes the latest statistics, plans the
    /// substeps ([`GpuFluid::planned_substeps`]) and opens the frame's command encoder.
    pub fn begin_frame(&mut self, dt: f32) -> Result<Frame> {
        validate_dt(dt)?;
        self.harvest()?;
        let n = self.planned_substeps(dt);
        Ok(self.open(dt, n, StepMode::Adaptive))
    }

    /// Starts a frame of `substeps` fixed substeps of `dt` seconds each.
    pub fn begin_fixed(&mut self, dt: f32, substeps: u32) -> Result<Frame> {
        validate_dt(dt)?;
        self.harvest()?;
        Ok(self.open(dt, substeps, StepMode::Fixed))
    }

    fn open(&mut self, dt: f32, substeps: u32, mode: StepMode) -> Frame {
        self.serial = self.serial.wrapping_add(1);
        // A frame dropped unsubmitted did not count into the cells.
        self.counted = false;
        let scope = self.gpu.scope();
        let frame = FrameGpu {
            dt,
            substeps,
            serial: self.serial,
            mode: mode as u32,
        };
        let prof = if self.profiling {
            self.profiler.take()
        } else {
            None
        };
        let mut rec = Recorder::new(&self.gpu, "cascata frame", prof);
        self.bufs.frame.upload(&mut rec, 0, &[frame]);
        let iterations = match &self.params.solver {
            Solver::Wcsph => 0,
            Solver::Pbf(s) => s.iterations,
        };
        Frame {
            rec,
            time: match mode {
                StepMode::Adaptive => dt,
                StepMode::Fixed => dt * substeps as f32,
            },
            substeps,
            iterations,
            scope,
            after: Vec::new(),
        }
    }

    /// Stage: the substep's dt, on the GPU. Under PBF no dispatch of its own: the predict
    /// takes the dt by the plan's rule and the grid's rank commits the plan
    /// (`shaders/fluid/plan_rule.wgsl`), so [`GpuFluid::predict_positions`] and
    /// [`GpuFluid::build_grid`] must follow it in the substep.
    pub fn plan_substep(&self, frame: &mut Frame) {
        if self.pbf.is_none() {
            frame.rec.stage("plan", |p| self.plan.encode(p));
        }
    }

    /// Stage: the neighbour grid by counting sort, stable within cells (particles sorted by
    /// cell, then id: the same input gives the same order, run after run), moved once from
    /// the particle arrays `[cur]` into `[1 - cur]`, which then become the current ones.
    /// Under PBF the next density sweep writes the substep's neighbour lists, which the later
    /// sweeps, the correction and the velocity update read.
    ///
    /// Under PBF [`GpuFluid::predict_positions`] has counted the particles into the cells
    /// already, and the grid starts from the scan: stages recorded between the two must not
    /// move the particles.
    pub fn build_grid(&mut self, frame: &mut Frame) {
        let (cur, upper) = (self.cur, self.upper);
        if !std::mem::take(&mut self.counted) {
            frame
                .rec
                .stage("grid_count", |p| self.grid.encode_count(p, cur, upper));
        }
        frame.rec.stage("grid_scan", |p| self.grid.encode_scan(p));
        frame
            .rec
            .stage("grid_scatter", |p| self.grid.encode_scatter(p, cur, upper));
        frame
            .rec
            .stage("grid_stable", |p| self.grid.encode_stable(p, cur, upper));
        // The sorted particles are in the other arrays now: the stages recorded from here on
        // (this module's and the coupling's, through the groups of `[cur]`) read those.
        self.cur = 1 - cur;
        if self.pbf.is_some() {
            self.lists_stale = true;
        }
        self.corrections = 0;
        self.raw_ready = false;
    }

    /// Stage: poly6 density and neighbour counts; under PBF also the density constraint's
    /// gradients and lambda, the first sweep after the grid writing the neighbour lists.
    pub fn compute_density(&mut self, frame: &mut Frame) {
        let (cur, upper, rows) = (self.cur, self.upper, self.rows());
        self.raw_ready = false;
        match &self.pbf {
            Some(pbf) if self.lists_stale => {
                self.lists_stale = false;
                frame.rec.stage("pbf_density_listing", |p| {
                    pbf.encode_density(p, cur, upper, true, rows)
                })
            }
            Some(pbf) => frame.rec.stage("pbf_density", |p| {
                pbf.encode_density(p, cur, upper, false, rows)
            }),
            None => frame
                .rec
                .stage("density", |p| self.density.encode(p, cur, upper, rows)),
        }
    }

    /// Stage (PBF): x* = x + dt (v + dt g); the start x is carried through the next grid.
    /// The same pass counts the particles into the grid's cells at x*, so
    /// [`GpuFluid::build_grid`] must come next (a second predict, or the frame's end, builds
    /// the grid of the first first).
    pub fn predict_positions(&mut self, frame: &mut Frame) {
        if self.counted {
            self.build_grid(frame);
        }
        if let Some(pbf) = &self.pbf {
            let (cur, upper) = (self.cur, self.upper);
            frame
                .rec
                .stage("pbf_predict", |p| pbf.encode_predict(p, cur, upper));
            self.counted = true;
        }
    }

    /// Stage (PBF): one Jacobi correction of the density constraints from each particle's
    /// lambda, the walls applied, in place (each particle reads its neighbours' positions
    /// beside their lambdas, where the density sweep wrote them).
    ///
    /// The substep's last correction (its `frame.iterations()`-th since the grid) also writes
    /// each particle's raw velocity and density for [`GpuFluid::update_velocities`], which then
    /// loads one array a neighbour instead of three; stages recorded between the two must not
    /// move or reorder the particles.
    pub fn correct_positions(&mut self, frame: &mut Frame) {
        if let Some(pbf) = &self.pbf {
            let (cur, upper, rows) = (self.cur, self.upper, self.rows());
            self.corrections += 1;
            let last = self.corrections == frame.iterations();
            frame.rec.stage("pbf_correct", |p| {
                pbf.encode_correct(p, cur, upper, last, rows)
            });
            self.raw_ready = last;
        }
    }

    /// Stage (PBF): v = (x* - x) / dt with XSPH, escapes and non-finite particles flagged.
    pub fn update_velocities(&mut self, frame: &mut Frame) {
        if let Some(pbf) = &self.pbf {
            let (cur, upper, rows, raw) = (self.cur, self.upper, self.rows(), self.raw_ready);
            frame.rec.stage("pbf_velocity", |p| {
                pbf.encode_velocity(p, cur, upper, raw, rows)
            });
        }
        self.raw_ready = false;
    }

    /// Stage: pressure, viscosity and gravity accelerations.
    pub fn compute_forces(&self, frame: &mut Frame) {
        let rows = self.rows();
        frame.rec.stage("forces", |p| {
            self.forces.encode(p, self.cur, self.upper, rows)
        });
    }

    /// Stage: symplectic Euler and the domain walls.
    pub fn integrate(&self, frame: &mut Frame) {
        frame.rec.stage("integrate", |p| {
            self.integrate.encode(p, self.cur, self.upper)
        });
    }

    /// Ends the frame: copies the statistics into the read-back ring and hands the frame to
    /// the submit thread ([`Gpu::submit_later`]; submitted here while profiling). An error the
    /// submit thread meets comes back from the next frame's start.
    pub fn end_frame(&mut self, mut frame: Frame) -> Result<()> {
        if self.counted {
            self.build_grid(&mut frame);
        }
        let serial = self.serial;
        self.ring
            .record(&self.gpu, frame.rec.tail(), self.bufs.state.raw(), serial);
        let mut after = std::mem::take(&mut frame.after);
        after.push(self.ring.map_after_submit());
        after.push(self.queries.ring.map_after_submit());
        let timed = frame.rec.submit_later(&self.gpu, &mut self.profiler, after);
        self.profiled_steps += timed? as u64;
        frame.scope.finish("step")
    }

    /// Test hook: runs `plan` (fixed dt) then the given stages once.
    #[doc(hidden)]
    pub fn debug_stages(&mut self, dt: f32, stages: &[Stage]) -> Result<()> {
        let mut frame = self.begin_fixed(dt, 1)?;
        self.plan_substep(&mut frame);
        for s in stages {
            match s {
                Stage::Grid => self.build_grid(&mut frame),
                Stage::Density => self.compute_density(&mut frame),
                Stage::Forces => self.compute_forces(&mut frame),
                Stage::Integrate => self.integrate(&mut frame),
                Stage::Predict => self.predict_positions(&mut frame),
                Stage::Correct => self.correct_positions(&mut frame),
                Stage::Velocity => self.update_velocities(&mut frame),
                Stage::Sources => self.run_sources(&mut frame),
                Stage::Queries => self.answer_queries(&mut frame),
            }
        }
        self.end_frame(frame)
    }
}
