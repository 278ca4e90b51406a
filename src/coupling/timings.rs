//! Where [`crate::coupling::WaterWorld::step`]'s CPU time went, stage by stage: plain data a
//! game can show in its diagnostics overlay (bevy's `DiagnosticsStore`, a profiler's
//! counters).

use std::time::{Duration, Instant};

/// The CPU time of the last [`crate::coupling::WaterWorld::step`] by stage, in the order the
/// call runs them but for `bodies_to_gpu`, which runs before and after `answers_in`
/// (wall-clock time on the calling thread).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepTimings {
    /// The impulse sums that came back decoded and applied to the bodies (any wait for them
    /// included: see [`crate::coupling::WaterWorld::last_wait`]).
    pub impulses_in: Duration,
    /// The bodies' water data read from the query answers that came back.
    pub answers_in: Duration,
    /// The visible colliders packed into the GPU's body table and the heightmap's solids,
    /// and the frame's read-back batch.
    pub bodies_to_gpu: Duration,
    /// The frame opened, the queries and the probes beside the bodies set, sinks and faucets.
    pub begin: Duration,
    /// The heightmap's render passes recorded.
    pub raster: Duration,
    /// The substeps' compute stages recorded.
    pub stages: Duration,
    /// The queries' answers and the impulse sums into the read-back rings, the frame's
    /// command buffer finished and submitted (`wgpu::CommandEncoder::finish` replays the
    /// frame into the driver's commands here), and the impulse prediction.
    pub submit: Duration,
    /// Of the stages above, the time in the device's polls ([`crate::Gpu::poll_time`]: the
    /// read-backs' callbacks, and wgpu freeing what finished frames held).
    pub polls: Duration,
}

impl StepTimings {
    /// The whole call.
    pub fn total(&self) -> Duration {
        self.impulses_in
            + self.answers_in
            + self.bodies_to_gpu
            + self.begin
            + self.raster
            + self.stages
            + self.submit
    }
}

/// A stopwatch that adds the time since its last lap to a stage.
pub(crate) struct Lap(Instant);

impl Lap {
    pub(crate) fn start() -> Self {
        Self(Instant::now())
    }

    /// The time since the last lap into `stage`.
    pub(crate) fn lap(&mut self, stage: &mut Duration) {
        let now = Instant::now();
        *stage += now - self.0;
        self.0 = now;
    }
}
