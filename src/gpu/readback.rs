//! The one non-blocking read-back path: a ring of staging buffers. Each frame copies a GPU
//! buffer into a free slot, maps it after the submit, and takes it back a frame or so later,
//! when the mapping has finished, without waiting. The fluid's statistics, the coupling's
//! impulse sums and the surface's counts all come back through it.

use super::Gpu;
use std::sync::Arc;
use std::sync::atomic::{AtomicU8, Ordering};

const FREE: u8 = 0;
const RECORDED: u8 = 1;
const PENDING: u8 = 2;
const READY: u8 = 3;

struct Slot<M> {
    buffer: wgpu::Buffer,
    status: Arc<AtomicU8>,
    /// What the caller attached to this copy (its frame, the bodies it covers, ...).
    meta: Option<M>,
    serial: u64,
    /// Bytes the last copy into this slot filled (a prefix of the slot).
    used: u64,
}

/// A ring of up to `max_slots` staging buffers of `size` bytes, made on first use. A copy is
/// recorded into a free slot ([`ReadbackRing::record`]), mapped after the submit
/// ([`ReadbackRing::submitted`]) and returned, oldest first, by [`ReadbackRing::drain`] once
/// mapped. When every slot is in flight, `record` says so and records nothing: the caller
/// keeps its data on the GPU for a later frame.
pub struct ReadbackRing<M> {
    label: &'static str,
    size: u64,
    max_slots: usize,
    slots: Vec<Slot<M>>,
    serial: u64,
}

impl<M> ReadbackRing<M> {
    /// A ring of slots of `size` bytes (rounded up to 4), at most `max_slots` (>= 1) of them.
    pub fn new(label: &'static str, size: u64, max_slots: usize) -> Self {
        Self {
            label,
            size: size.div_ceil(4).max(1) * 4,
            max_slots: max_slots.max(1),
            slots: Vec::new(),
            serial: 0,
        }
    }

    /// Bytes a slot holds.
    pub fn size(&self) -> u64 {
        self.size
    }

    /// Records a copy of the first [`ReadbackRing::size`] bytes of `src` into a free slot,
    /// tagged with `meta`. Returns false (recording nothing) when every slot is in flight.
    pub fn record(
        &mut self,
        gpu: &Gpu,
        enc: &mut wgpu::CommandEncoder,
        src: &wgpu::Buffer,
        meta: M,
    ) -> bool {
        self.record_prefix(gpu, enc, src, self.size, meta)
    }

    /// [`ReadbackRing::record`] of only the first `bytes` of `src` (rounded up to 4, at most
    /// [`ReadbackRing::size`]): [`ReadbackRing::drain`] then hands back only those, so a ring
    /// sized for the most it may hold costs what it holds this frame.
    pub fn record_prefix(
        &mut self,
        gpu: &Gpu,
        enc: &mut wgpu::CommandEncoder,
        src: &wgpu::Buffer,
        bytes: u64,
        meta: M,
    ) -> bool {
        let used = (bytes.div_ceil(4) * 4).clamp(4, self.size);
        let i = match self.slots.iter().position(|s| s.state() == FREE) {
            Some(i) => i,
            None if self.slots.len() < self.max_slots => {
                self.slots.push(Slot {
                    buffer: gpu.device.create_buffer(&wgpu::BufferDescriptor {
                        label: Some(self.label),
                        size: self.size,
                        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                        mapped_at_creation: false,
                    }),
                    status: Arc::new(AtomicU8::new(FREE)),
                    meta: None,
                    serial: 0,
                    used: 0,
                });
                self.slots.len() - 1
            }
            None => return false,
        };
        enc.copy_buffer_to_buffer(src, 0, &self.slots[i].buffer, 0, used);
        self.serial += 1;
        let s = &mut self.slots[i];
        s.serial = self.serial;
        s.used = used;
        s.meta = Some(meta);
        s.status.store(RECORDED, Ordering::Release);
        true
    }

    /// Starts mapping the slots recorded since the last call (call after the submit that
    /// fills them).
    pub fn submitted(&mut self) {
        self.map_after_submit()();
    }

    /// What maps the slots recorded since the last call, to run once the submit that fills
    /// them is done (on the submit thread: [`Gpu::submit_later`]). The slots count as in
    /// flight from now on.
    pub fn map_after_submit(&mut self) -> super::AfterSubmit {
        let mut maps = Vec::new();
        for s in &self.slots {
            if s.state() != RECORDED {
                continue;
            }
            s.status.store(PENDING, Ordering::Release);
            maps.push((s.buffer.clone(), s.used, s.status.clone()));
        }
        Box::new(move || {
            for (buffer, used, st) in maps {
                buffer
                    .slice(..used)
                    .map_async(wgpu::MapMode::Read, move |r| {
                        st.store(if r.is_ok() { READY } else { FREE }, Ordering::Release);
                    });
            }
        })
    }

    /// True while a copy is recorded or being mapped (not yet drained).
    pub fn in_flight(&self) -> bool {
        self.slots
            .iter()
            .any(|s| matches!(s.state(), RECORDED | PENDING))
    }

    /// After [`Gpu::wait`]: waits until the map callbacks of the copies in flight have run
    /// (another thread's poll may have taken them and not run them yet), for at most a
    /// second.
    pub fn settle(&self, gpu: &Gpu) -> crate::error::Result<()> {
        let start = std::time::Instant::now();
        while self.slots.iter().any(|s| s.state() == PENDING)
            && start.elapsed() < std::time::Duration::from_secs(1)
        {
            gpu.poll()?;
            std::thread::sleep(std::time::Duration::from_micros(50));
        }
        Ok(())
    }

    /// Hands every mapped copy (the bytes its record filled) to `f`, oldest first, and frees
    /// its slot. Call
    /// [`Gpu::poll`] or [`Gpu::wait`] first for the map callbacks to have run.
    pub fn drain(&mut self, mut f: impl FnMut(M, &[u8])) {
        let mut ready: Vec<usize> = (0..self.slots.len())
            .filter(|&i| self.slots[i].state() == READY)
            .collect();
        ready.sort_by_key(|&i| self.slots[i].serial);
        for i in ready {
            let s = &mut self.slots[i];
            let meta = s.meta.take();
            {
                let view = s.buffer.slice(..s.used).get_mapped_range();
                if let Some(m) = meta {
                    f(m, &view);
                }
            }
            s.buffer.unmap();
            s.status.store(FREE, Ordering::Release);
        }
    }

    /// The newest mapped copy (older ones are dropped), if any.
    pub fn newest(&mut self) -> Option<(M, Vec<u8>)> {
        let mut best = None;
        self.drain(|m, bytes| best = Some((m, bytes.to_vec())));
        best
    }

    /// Drops every slot (their copies are lost); for a change of `size`. Only call while none
    /// is in flight.
    pub fn resize(&mut self, size: u64) {
        debug_assert!(!self.in_flight(), "resizing a ring with copies in flight");
        self.slots.clear();
        self.size = size.div_ceil(4).max(1) * 4;
    }
}

impl<M> Slot<M> {
    fn state(&self) -> u8 {
        self.status.load(Ordering::Acquire)
    }
}
