//! Non-blocking read-back of the GPU counters through a ring of staging buffers.

use super::buffers::StateGpu;
use crate::gpu::Gpu;
use std::sync::Arc;
use std::sync::atomic::{AtomicU8, Ordering};

const FREE: u8 = 0;
const PENDING: u8 = 1;
const READY: u8 = 2;
const SIZE: u64 = std::mem::size_of::<StateGpu>() as u64;

struct Slot {
    buffer: wgpu::Buffer,
    status: Arc<AtomicU8>,
    serial: u64,
}

/// A few staging buffers; each step copies the state into a free one and maps it. The
/// newest mapped copy is taken at the next [`StatsRing::harvest`], so statistics lag the GPU
/// by about a frame and the per-frame path never waits.
pub struct StatsRing {
    slots: Vec<Slot>,
    serial: u64,
    newest: u64,
}

impl StatsRing {
    pub fn new(gpu: &Gpu, n: usize) -> Self {
        let slots = (0..n)
            .map(|_| Slot {
                buffer: gpu.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("cascata stats ring"),
                    size: SIZE,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }),
                status: Arc::new(AtomicU8::new(FREE)),
                serial: 0,
            })
            .collect();
        Self {
            slots,
            serial: 0,
            newest: 0,
        }
    }

    /// Records a copy of `state` into a free slot; returns the slot to map after submit.
    pub fn record(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        state: &wgpu::Buffer,
    ) -> Option<usize> {
        let i = self
            .slots
            .iter()
            .position(|s| s.status.load(Ordering::Acquire) == FREE)?;
        enc.copy_buffer_to_buffer(state, 0, &self.slots[i].buffer, 0, SIZE);
        self.serial += 1;
        self.slots[i].serial = self.serial;
        self.slots[i].status.store(PENDING, Ordering::Release);
        Some(i)
    }

    /// Starts mapping slot `i` (call after the submit that fills it).
    pub fn map(&self, i: usize) {
        let st = self.slots[i].status.clone();
        self.slots[i]
            .buffer
            .slice(..)
            .map_async(wgpu::MapMode::Read, move |r| {
                st.store(if r.is_ok() { READY } else { FREE }, Ordering::Release);
            });
    }

    /// The newest copy that finished mapping since the last call, if any.
    pub fn harvest(&mut self) -> Option<StateGpu> {
        let mut best: Option<(u64, StateGpu)> = None;
        for s in &mut self.slots {
            if s.status.load(Ordering::Acquire) != READY {
                continue;
            }
            let v: StateGpu =
                bytemuck::pod_read_unaligned(&s.buffer.slice(..).get_mapped_range()[..]);
            s.buffer.unmap();
            s.status.store(FREE, Ordering::Release);
            if s.serial > self.newest && best.is_none_or(|(b, _)| s.serial > b) {
                best = Some((s.serial, v));
            }
        }
        let (serial, v) = best?;
        self.newest = serial;
        Some(v)
    }
}
