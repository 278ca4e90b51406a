//! Per-pass GPU timestamps (when the device has `TIMESTAMP_QUERY`), readable as a table.

use super::{Gpu, read_buffer};
use crate::error::Result;
use std::fmt;

/// Records a begin/end timestamp around each compute pass (and render pass, through
/// [`Profiler::render_writes`]) and sums them per label.
pub struct Profiler {
    query_set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    capacity: u32,
    used: Vec<&'static str>,
    period_ns: f64,
    totals: Vec<PassTiming>,
    dropped: u64,
    /// Whole frames instead of stages: a frame's stages share one timed compute pass, as
    /// untimed frames record them ([`Profiler::set_whole_frames`]).
    whole_frames: bool,
}

/// Accumulated time of one pass label.
#[derive(Debug, Clone, PartialEq)]
pub struct PassTiming {
    /// Pass label.
    pub name: &'static str,
    /// Sum of GPU time (ms).
    pub total_ms: f64,
    /// Number of timed passes.
    pub calls: u64,
}

/// Per-pass timings, printable as a table.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TimingTable {
    /// One row per pass label, in first-recorded order.
    pub passes: Vec<PassTiming>,
    /// Steps the totals were accumulated over (for the per-step column).
    pub steps: u64,
}

impl TimingTable {
    /// Sum of all passes (ms).
    pub fn total_ms(&self) -> f64 {
        self.passes.iter().map(|p| p.total_ms).sum()
    }
    /// Time of one pass label (ms), 0 when absent.
    pub fn get(&self, name: &str) -> f64 {
        self.passes
            .iter()
            .filter(|p| p.name == name)
            .map(|p| p.total_ms)
            .sum()
    }
}

impl fmt::Display for TimingTable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let steps = self.steps.max(1) as f64;
        writeln!(
            f,
            "{:<16} {:>8} {:>12} {:>12}",
            "pass", "calls", "total ms", "ms/step"
        )?;
        for p in &self.passes {
            writeln!(
                f,
                "{:<16} {:>8} {:>12.4} {:>12.5}",
                p.name,
                p.calls,
                p.total_ms,
                p.total_ms / steps
            )?;
        }
        write!(
            f,
            "{:<16} {:>8} {:>12.4} {:>12.5}",
            "all",
            "",
            self.total_ms(),
            self.total_ms() / steps
        )
    }
}

impl Profiler {
    /// `None` when the device has no timestamp queries. Holds up to `max_passes` timed passes
    /// between two [`Profiler::collect`] calls; later ones run untimed and are counted.
    pub fn new(gpu: &Gpu, max_passes: u32) -> Option<Self> {
        if !gpu.has_timestamps() {
            return None;
        }
        let capacity = (max_passes * 2).clamp(2, 4096);
        let query_set = gpu.device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("cascata timestamps"),
            ty: wgpu::QueryType::Timestamp,
            count: capacity,
        });
        let resolve = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cascata timestamp resolve"),
            size: capacity as u64 * 8,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        Some(Self {
            query_set,
            resolve,
            capacity,
            used: Vec::new(),
            period_ns: gpu.queue.get_timestamp_period() as f64,
            totals: Vec::new(),
            dropped: 0,
            whole_frames: false,
        })
    }

    /// With `on`, a frame's stages go into one compute pass timed as a whole (labelled
    /// `frame`; the render passes keep their own timestamps): the GPU time of a frame recorded
    /// as without a profiler, with no pass boundary between its stages. Off, each stage is a
    /// timed pass of its own (a per-stage table, whose sum also holds the boundaries' cost).
    pub fn set_whole_frames(&mut self, on: bool) {
        self.whole_frames = on;
    }

    /// True when frames are timed as a whole ([`Profiler::set_whole_frames`]).
    pub fn whole_frames(&self) -> bool {
        self.whole_frames
    }

    fn reserve(&mut self, label: &'static str) -> Option<u32> {
        let i = self.used.len() as u32 * 2;
        if i + 2 > self.capacity {
            self.dropped += 1;
            return None;
        }
        self.used.push(label);
        Some(i)
    }

    /// Begin and end timestamps for a render pass labelled `label` (`None` once the query set
    /// is full: the pass runs untimed and is counted in [`Profiler::dropped`]).
    pub fn render_writes(
        &mut self,
        label: &'static str,
    ) -> Option<wgpu::RenderPassTimestampWrites<'_>> {
        let i = self.reserve(label)?;
        Some(wgpu::RenderPassTimestampWrites {
            query_set: &self.query_set,
            beginning_of_pass_write_index: Some(i),
            end_of_pass_write_index: Some(i + 1),
        })
    }

    /// Resolves the recorded queries into the resolve buffer (call before finishing `enc`).
    pub fn resolve(&self, enc: &mut wgpu::CommandEncoder) {
        let n = self.used.len() as u32 * 2;
        if n > 0 {
            enc.resolve_query_set(&self.query_set, 0..n, &self.resolve, 0);
        }
    }

    /// Reads the resolved timestamps (blocking) and adds them to the totals.
    pub fn collect(&mut self, gpu: &Gpu) -> Result<()> {
        let n = self.used.len() as u64 * 2;
        if n == 0 {
            return Ok(());
        }
        let bytes = read_buffer(gpu, &self.resolve, 0, n * 8)?;
        let ts: Vec<u64> = bytemuck::pod_collect_to_vec(&bytes);
        for (k, label) in self.used.drain(..).enumerate() {
            let ms = ts[2 * k + 1].saturating_sub(ts[2 * k]) as f64 * self.period_ns * 1e-6;
            match self.totals.iter_mut().find(|p| p.name == label) {
                Some(p) => {
                    p.total_ms += ms;
                    p.calls += 1;
                }
                None => self.totals.push(PassTiming {
                    name: label,
                    total_ms: ms,
                    calls: 1,
                }),
            }
        }
        Ok(())
    }

    /// The totals since the last [`Profiler::reset`].
    pub fn table(&self, steps: u64) -> TimingTable {
        TimingTable {
            passes: self.totals.clone(),
            steps,
        }
    }

    /// Clears the totals.
    pub fn reset(&mut self) {
        self.totals.clear();
        self.used.clear();
        self.dropped = 0;
    }

    /// Passes that ran untimed because the query set was full.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }
}

/// Begins a compute pass labelled `label`, timed when a profiler is given.
pub fn compute_pass<'e>(
    enc: &'e mut wgpu::CommandEncoder,
    profiler: Option<&mut Profiler>,
    label: &'static str,
) -> wgpu::ComputePass<'e> {
    let slot = profiler.and_then(|p| p.reserve(label).map(|i| (i, &p.query_set)));
    let writes = slot.map(|(i, qs)| wgpu::ComputePassTimestampWrites {
        query_set: qs,
        beginning_of_pass_write_index: Some(i),
        end_of_pass_write_index: Some(i + 1),
    });
    enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
        label: Some(label),
        timestamp_writes: writes,
    })
}
