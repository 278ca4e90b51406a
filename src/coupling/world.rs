//! The frame API for raw-rapier users: [`WaterWorld::step`] is the whole coupled frame, one
//! flat list of named stages recorded into one GPU submission.

use super::bodies::{
    Batch, ImpulseApplier, Quarantine, Visible, pack_body, solids, visible_colliders,
};
use super::contact::{ContactPass, ContactSettings};
use super::gpu_bodies::{BodyBuffers, BodyGpu, WORDS_PER_BODY, decode_impulses};
use super::support::SupportPass;
use super::table::BodyTable;
use super::timings::{Lap, StepTimings};
use super::water_data::{BodyWater, ByOwner, WaterData, WaterEvent};
use crate::error::Result;
use crate::fluid::Answers;
use crate::fluid::GpuFluid;
use crate::gpu::{Gpu, ReadbackRing, Requirements};
use crate::heightmap::{HeightmapRaster, HeightmapSpec, Solid};
use crate::params::{FluidParams, Solver};
use crate::queries::WaterQuery;
use rapier3d::prelude::{
    ColliderSet, IntegrationParameters, InteractionGroups, RigidBodyHandle, RigidBodySet,
};
use std::time::{Duration, Instant};

/// How the impulse sums come back from the GPU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Readback {
    /// Through the read-back ring, applied at the next call, a frame late, with the previous
    /// frame's impulses applied ahead as a prediction (see `coupling::bodies::ImpulseApplier`).
    /// If the GPU has not finished the previous frame by then, the call waits for it: with
    /// more latency the water keeps stopping a body that rapier has not slowed yet. A game
    /// that is not GPU-bound never waits.
    Async,
    /// Waits at the end of every step and applies them at once (tests).
    Sync,
}

/// Coupling settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CouplingParams {
    /// Heightmap texels along x and z (1..=8192 each).
    pub resolution: [u32; 2],
    /// The water sees a collider when `collider.collision_groups().test(groups)`.
    pub groups: InteractionGroups,
    /// Contact search and response.
    pub contact: ContactSettings,
    /// Bodies the GPU buffers hold at first (they grow).
    pub max_bodies: u32,
    /// Impulse read-back mode.
    pub readback: Readback,
    /// Probe the water beside every moving body the water sees (its colliders that are not
    /// sensors, enabled and in `groups`) for its submerged fraction and enter/leave
    /// events ([`WaterWorld::body_water`]): 4 column queries per body on the GPU, about 0.2 us
    /// per body of CPU time. Forces are reported either way.
    pub probe_bodies: bool,
}

impl Default for CouplingParams {
    fn default() -> Self {
        Self {
            resolution: [512, 512],
            groups: InteractionGroups::all(),
            contact: ContactSettings::default(),
            max_bodies: 1024,
            readback: Readback::Async,
            probe_bodies: true,
        }
    }
}

/// Storage buffers the coupling's passes bind in one stage: the fluid's read-write group (8)
/// and the bodies' group (4).
pub const STORAGE_BUFFERS_PER_STAGE: u32 = 12;

/// SPH water coupled to a rapier world.
pub struct WaterWorld {
    /// The water.
    pub fluid: GpuFluid,
    raster: HeightmapRaster,
    support: SupportPass,
    contact: ContactPass,
    bodies: BodyBuffers,
    table: BodyTable,
    params: CouplingParams,
    ring: ReadbackRing<Batch>,
    impulses: ImpulseApplier,
    quarantine: Quarantine,
    /// Whether the ground layer holds a collider this frame (else its support is skipped).
    ground: bool,
    /// Whether any moving body is visible this frame (else the bodies' support is skipped).
    moving: bool,
    /// Frames stepped so far.
    frame: u64,
    water_data: WaterData,
    /// Time the last `step` spent blocked on the GPU.
    waited: Duration,
    /// The last `step`'s CPU time by stage.
    timings: StepTimings,
}

impl WaterWorld {
    /// Creates the water (over `fluid.domain`, which the heightmap covers) and the coupling.
    pub fn new(gpu: &Gpu, fluid: FluidParams, params: CouplingParams) -> Result<Self> {
        params.contact.validate()?;
        gpu.check(&Requirements {
            storage_binding: 0,
            storage_buffers_per_stage: STORAGE_BUFFERS_PER_STAGE,
        })?;
        let f = GpuFluid::new(gpu, fluid)?;
        let scope = gpu.scope();
        let raster = HeightmapRaster::new(
            gpu,
            HeightmapSpec {
                domain: fluid.domain,
                resolution: params.resolution,
                y_margin: 10.0 + fluid.domain.extent().y,
            },
        )?;
        let bodies = BodyBuffers::new(&f, &raster, &params.contact, params.max_bodies)?;
        let world = Self {
            support: SupportPass::new(&f, &raster, &bodies),
            contact: ContactPass::new(&f, &raster, &bodies),
            ring: ReadbackRing::new("cascata impulse ring", bodies.sums_bytes(), 3),
            fluid: f,
            raster,
            bodies,
            table: BodyTable::default(),
            params,
            impulses: ImpulseApplier::default(),
            quarantine: Quarantine::default(),
            ground: false,
            moving: false,
            frame: 0,
            water_data: WaterData::default(),
            waited: Duration::ZERO,
            timings: StepTimings::default(),
        };
        scope.finish("creating the coupling")?;
        Ok(world)
    }

    /// The heightmap rasterizer (layers for debugging and tests).
    pub fn heightmap(&self) -> &HeightmapRaster {
        &self.raster
    }

    /// The bodies' GPU buffers (for tests and debugging).
    pub fn gpu_bodies(&self) -> &BodyBuffers {
        &self.bodies
    }

    /// Impulse batches applied to bodies so far.
    pub fn applied_batches(&self) -> u64 {
        self.impulses.applied
    }

    /// Time the last [`WaterWorld::step`] spent blocked on the GPU (waiting for the previous
    /// frame's impulses in `Readback::Async`, for this frame's in `Readback::Sync`). Zero in
    /// a game whose GPU keeps up; the rest of the call's time is the CPU's own work.
    pub fn last_wait(&self) -> Duration {
        self.waited
    }

    /// The last [`WaterWorld::step`]'s CPU time by stage (what a game's main thread paid).
    pub fn last_timings(&self) -> StepTimings {
        self.timings
    }

    /// Bodies left out of the last frame because their pose, velocity or mass properties were
    /// not finite (they are warned about once, and come back when they are finite again).
    pub fn quarantined(&self) -> &[RigidBodyHandle] {
        self.quarantine.bodies()
    }

    /// One frame, in one GPU submission, as rapier's `PhysicsPipeline::step` reads: call it
    /// once per frame, before (or after) the physics step, with rapier's `ip.dt`.
    pub fn step(
        &mut self,
        bodies: &mut RigidBodySet,
        colliders: &ColliderSet,
        ip: &IntegrationParameters,
    ) -> Result<()> {
        self.waited = Duration::ZERO;
        let mut t = StepTimings::default();
        let polled = self.fluid.gpu().poll_time();
        let mut lap = Lap::start();
        // Impulses in: the sums that came back, applied to the bodies.
        self.impulses_in(bodies, ip.dt)?;
        lap.lap(&mut t.impulses_in);
        // The bodies the water sees this frame, as plain data: the colliders, the heightmap's
        // solids (each body id's listed), the bodies' GPU state.
        let (visible, packed) = self.visible_bodies(bodies, colliders)?;
        let solids = solids(colliders, &visible);
        let owners = ByOwner::new(&solids, self.table.len());
        lap.lap(&mut t.bodies_to_gpu);
        // The answers that came back, read into the bodies' water data.
        self.answers_in(bodies, (&solids, &visible, &owners))?;
        lap.lap(&mut t.answers_in);
        let batch = self.batch(bodies, ip.dt);
        lap.lap(&mut t.bodies_to_gpu);
        let mut frame = match self.fluid.begin_frame(ip.dt) {
            Ok(f) => f,
            Err(e) => {
                // The last frame's submit may have failed with its heightmap passes.
                self.raster.redraw_ground();
                return Err(e);
            }
        };
        self.bodies.upload(frame.recorder(), &packed);
        let reused = self.table.take_reused();
        self.bodies.start_shares(frame.recorder(), &reused);
        // The queries this frame answers: the game's, then probes beside the moving bodies.
        let h = self.fluid.params().h;
        let queries = self.water_data.queries(
            self.fluid.frame_serial(),
            (&solids, &owners),
            self.table.handles(),
            h,
            self.params.probe_bodies,
        );
        self.fluid.set_frame_queries(&mut frame, &queries)?;
        // Sinks and faucets.
        self.fluid.run_sources(&mut frame);
        lap.lap(&mut t.begin);
        // Rasterize the world: planned here, recorded first in the frame (on the submit thread
        // unless the frame is timed).
        let passes = self.raster.plan(&solids, frame.recorder());
        let rec = frame.recorder();
        if rec.profiling() {
            let (enc, profiler) = rec.render_parts();
            passes.record(enc, profiler);
        } else {
            rec.first(Box::new(move |enc| passes.record(enc, None)));
        }
        lap.lap(&mut t.raster);
        let (f, r, b) = (&mut self.fluid, &self.raster, &self.bodies);
        let solver = f.params().solver;
        let drag = self.moving && b.params().friction > 0.0;
        for _ in 0..frame.substeps() {
            match solver {
                Solver::Pbf(_) => {
                    f.plan_substep(&mut frame);
                    f.predict_positions(&mut frame);
                    f.build_grid(&mut frame);
                    for _ in 0..frame.iterations() {
                        f.compute_density(&mut frame);
                        if self.ground || self.moving {
                            let (g, m) = (self.ground, self.moving);
                            self.support
                                .add_solid_constraints(&mut frame, f, r, b, g, m);
                        }
                        f.correct_positions(&mut frame);
                    }
                    f.update_velocities(&mut frame);
                }
                Solver::Wcsph => {
                    f.plan_substep(&mut frame);
                    f.build_grid(&mut frame);
                    f.compute_density(&mut frame);
                    if self.ground {
                        self.support.add_solid_density(&mut frame, f, r);
                    }
                    f.compute_forces(&mut frame);
                    if self.ground {
                        self.support.add_solid_forces(&mut frame, f, r);
                    }
                    f.integrate(&mut frame);
                }
            }
            // Both solvers: the bodies to the end of the substep, then the contacts (with the
            // bodies' friction in the same pass when it is on).
            b.update_bodies(&mut frame, f, r);
            if drag {
                self.contact
                    .resolve_contacts_with_friction(&mut frame, f, r, b);
            } else {
                self.contact.resolve_contacts(&mut frame, f, r, b);
            }
        }
        // The last substep's contacts' sums shared with the water they met, as every other
        // substep's were, before the sums go out.
        b.share_sums(&mut frame, f, r);
        lap.lap(&mut t.stages);
        // Water queries.
        f.answer_queries(&mut frame);
        // Impulses out: the frame's sums into the read-back ring (when all slots are in flight
        // they stay on the GPU and keep accumulating).
        let enc = frame.recorder().tail();
        let predicted = batch.predicted.clone();
        // Only the ids this frame's bodies hold come back.
        let used = batch.handles.len() as u64 * WORDS_PER_BODY * 4;
        if self.ring.record_prefix(f.gpu(), enc, b.sums(), used, batch) {
            b.clear_sums(enc);
            self.table.sums_cleared(self.frame);
        }
        frame.after_submit(self.ring.map_after_submit());
        if let Err(e) = f.end_frame(frame) {
            // The frame may not have drawn what the raster recorded.
            self.raster.redraw_ground();
            return Err(e);
        }
        match self.params.readback {
            Readback::Async => {
                self.impulses
                    .predict(bodies, self.table.handles(), &predicted, ip.dt);
            }
            Readback::Sync => {
                self.wait_gpu()?;
                self.impulses_in(bodies, ip.dt)?;
            }
        }
        lap.lap(&mut t.submit);
        t.polls = self.fluid.gpu().poll_time().saturating_sub(polled);
        self.timings = t;
        self.frame += 1;
        Ok(())
    }

    /// This frame's read-back batch: its frame, bodies, and (in `Async`) the prediction.
    fn batch(&self, bodies: &RigidBodySet, dt: f32) -> Batch {
        let handles = self.table.handles().to_vec();
        let g = self.fluid.params().gravity;
        let predicted = match self.params.readback {
            Readback::Async => self.impulses.prediction(bodies, &handles, g, dt),
            Readback::Sync => Vec::new(),
        };
        Batch {
            frame: self.frame,
            handles,
            predicted,
        }
    }

    /// Blocks until the GPU has finished this crate's work, adding the time to `waited`.
    fn wait_gpu(&mut self) -> Result<()> {
        let t = Instant::now();
        let r = self.fluid.gpu().wait();
        self.waited += t.elapsed();
        r
    }

    /// Applies every batch of sums that came back. The previous frame's must be in before
    /// its successor sees the bodies: if it is still on the GPU, this waits for it.
    fn impulses_in(&mut self, bodies: &mut RigidBodySet, dt: f32) -> Result<()> {
        if self.ring.in_flight() {
            // The wait for the map callbacks counts as waiting too.
            let t = Instant::now();
            let gpu = self.fluid.gpu();
            let r = gpu.wait().and_then(|_| self.ring.settle(gpu));
            self.waited += t.elapsed();
            r?;
        } else {
            self.fluid.gpu().poll()?;
        }
        let (frame, applier, data) = (self.frame, &mut self.impulses, &mut self.water_data);
        self.ring.drain(|batch, bytes| {
            // Rapier stepped the frames since the batch's without it.
            let late = frame.saturating_sub(batch.frame) as f32 * dt;
            let words: std::borrow::Cow<[u32]> = match bytemuck::try_cast_slice(bytes) {
                Ok(w) => w.into(),
                Err(_) => bytemuck::pod_collect_to_vec(bytes).into(),
            };
            let impulses = decode_impulses(&words);
            data.set_impulses(&batch.handles, &impulses, dt);
            applier.correct(bodies, &batch, &impulses, late);
        });
        Ok(())
    }

    /// Takes the newest query answers that came back: the bodies' water levels and fractions
    /// (of this frame's solids).
    fn answers_in(
        &mut self,
        bodies: &RigidBodySet,
        solids: (&[Solid], &[Visible], &ByOwner),
    ) -> Result<()> {
        if let Some(a) = self.fluid.answers()? {
            self.water_data
                .take_answers((a.frame, &a.answers), solids, &self.table, bodies);
        }
        Ok(())
    }

    /// Sets the game's water queries ([`crate::queries`]); each frame answers them a frame
    /// late ([`WaterWorld::answers`]). With a `WaterWorld`, set them here, not on the fluid:
    /// the world adds its own probes beside the bodies.
    pub fn set_queries(&mut self, queries: &[WaterQuery]) -> Result<()> {
        if queries.len() > crate::queries::MAX_QUERIES {
            return Err(crate::CascataError::TooMany {
                what: "queries",
                max: crate::queries::MAX_QUERIES as u32,
            });
        }
        self.water_data.user = queries.to_vec();
        Ok(())
    }

    /// The newest answers to the game's queries (about a frame old), without waiting.
    pub fn answers(&mut self) -> Result<Option<Answers>> {
        let n = self.water_data.user.len();
        Ok(self.fluid.answers()?.map(|a| Answers {
            frame: a.frame,
            queries: a.queries.iter().take(n).copied().collect(),
            answers: a.answers.iter().take(n).copied().collect(),
        }))
    }

    /// What the water does to body `h` (force, torque, submerged fraction; a frame late), once
    /// known.
    pub fn body_water(&self, h: RigidBodyHandle) -> Option<BodyWater> {
        self.water_data.get(h)
    }

    /// Bodies that entered or left the water since the last call.
    pub fn water_events(&mut self) -> Vec<WaterEvent> {
        self.water_data.take_events()
    }

    /// Uploads the bodies and draws the heightmap in a submission of its own (the first part
    /// of [`WaterWorld::step`], public for benchmarks and tools).
    pub fn rasterize(&mut self, bodies: &RigidBodySet, colliders: &ColliderSet) -> Result<()> {
        let visible = self.bodies_to_gpu(bodies, colliders)?;
        let gpu = self.fluid.gpu().clone();
        let scope = gpu.scope();
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        self.raster.encode(&mut enc, &solids(colliders, &visible));
        gpu.submit([enc.finish()]);
        scope.finish("heightmap")
    }

    /// Writes the state of the bodies the water sees (growing the buffers first if needed)
    /// and returns the colliders to draw.
    fn bodies_to_gpu(
        &mut self,
        bodies: &RigidBodySet,
        colliders: &ColliderSet,
    ) -> Result<Vec<Visible>> {
        let (visible, packed) = self.visible_bodies(bodies, colliders)?;
        self.bodies.upload(&mut self.fluid.gpu(), &packed);
        let reused = self.table.take_reused();
        self.bodies.start_shares(&mut self.fluid.gpu(), &reused);
        Ok(visible)
    }

    /// The colliders to draw and the state of the bodies the water sees, packed for the GPU
    /// (the buffers grown first if needed).
    fn visible_bodies(
        &mut self,
        bodies: &RigidBodySet,
        colliders: &ColliderSet,
    ) -> Result<(Vec<Visible>, Vec<BodyGpu>)> {
        self.table.begin(self.frame);
        let quarantined = self.quarantine.begin();
        let visible = visible_colliders(
            bodies,
            colliders,
            self.params.groups,
            &mut self.table,
            quarantined,
        );
        self.table.release_gone(bodies);
        self.quarantine.report();
        if self.table.len() as u32 > self.bodies.capacity() && !self.ring.in_flight() {
            self.grow()?;
        }
        let n = (self.table.len() as u32).min(self.bodies.capacity());
        let gravity = self.fluid.params().gravity;
        let data: Vec<BodyGpu> = self.table.handles()[..n as usize]
            .iter()
            .map(|&h| pack_body(bodies, h, gravity))
            .collect();
        // Colliders of bodies past the buffers' capacity wait for the next growth.
        let visible: Vec<_> = visible.into_iter().filter(|v| v.owner <= n).collect();
        self.ground = visible.iter().any(|v| !v.moving);
        self.moving = visible.iter().any(|v| v.moving);
        Ok((visible, data))
    }

    fn grow(&mut self) -> Result<()> {
        let want = (self.table.len() as u32).next_power_of_two();
        log::info!("cascata: coupling grows to {want} bodies");
        let (f, r, s) = (&self.fluid, &self.raster, &self.params.contact);
        self.bodies = self.bodies.grown(f, r, s, want)?;
        self.contact = ContactPass::new(&self.fluid, &self.raster, &self.bodies);
        self.ring.resize(want as u64 * WORDS_PER_BODY * 4);
        Ok(())
    }
}
