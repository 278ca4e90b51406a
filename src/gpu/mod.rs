//! GPU context: owns or borrows a wgpu device, checks its limits, turns wgpu errors into
//! [`CascataError`]s.

mod buffer;
mod kernel;
mod layout;
mod pass;
mod readback;
mod recorder;
pub(crate) mod scan;
mod submit;
mod timer;

pub use buffer::{GpuArray, TextureReader, Upload, read_buffer};
pub use kernel::{ComputeKernel, PRELUDE, dispatch_grid, shader_module, shader_source};
pub use layout::{GroupLayout, Slot};
pub use pass::PassCommands;
pub use readback::ReadbackRing;
pub use recorder::Recorder;
pub use scan::PrefixScan;
pub use submit::{AfterSubmit, Commands, Head, Write};
pub use timer::{PassTiming, Profiler, TimingTable, compute_pass};

use crate::error::{CascataError, Result};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

/// Workgroup size of every 1-D compute pass.
pub const WORKGROUP: u32 = 256;

/// Workgroup memory the crate's kernels need at most (bytes): PBF's correction by lanes
/// keeps its lanes' partial sums there (8 KB, the most of any kernel; the contract test
/// checks every one); half of WebGPU's guaranteed 16 KB.
pub const WORKGROUP_STORAGE: u32 = 8192;

/// What the simulation needs from a device, checked against its actual `limits()`.
#[derive(Debug, Clone, Copy)]
pub struct Requirements {
    /// Largest storage binding in bytes.
    pub storage_binding: u64,
    /// Storage buffers bound in one stage.
    pub storage_buffers_per_stage: u32,
}

/// A wgpu device and queue, created headless or borrowed from the caller (e.g. bevy's).
/// Clones share the device and the record of this crate's latest submission, so
/// [`Gpu::wait`] waits for the crate's own work only, never for the whole device (on a shared
/// device, the game's rendering goes on).
#[derive(Clone)]
pub struct Gpu {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    info: Option<wgpu::AdapterInfo>,
    lost: Arc<Mutex<Option<String>>>,
    uncaptured: Arc<AtomicU64>,
    last: Arc<Mutex<Option<wgpu::SubmissionIndex>>>,
    submitter: Arc<submit::Submitter>,
    /// Nanoseconds spent in [`Gpu::poll`] so far (by any clone).
    polled: Arc<AtomicU64>,
}

impl std::fmt::Debug for Gpu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Gpu").field("adapter", &self.info).finish()
    }
}

/// The backends [`Gpu::new`] asks wgpu for: those `WGPU_BACKEND` names (`from_env`, as
/// [`wgpu::Backends::from_env`] reads it), else the primary ones (Vulkan, Metal, DX12).
pub fn instance_backends(from_env: Option<wgpu::Backends>) -> wgpu::Backends {
    from_env.unwrap_or(wgpu::Backends::PRIMARY)
}

fn adapter_rank(info: &wgpu::AdapterInfo) -> u32 {
    match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

impl Gpu {
    /// Creates a headless device: a discrete GPU if there is one, else any adapter (lavapipe
    /// included). `CASCATA_ADAPTER=<substring>` picks an adapter by name. Requests the
    /// adapter's own limits and `TIMESTAMP_QUERY` where available.
    ///
    /// Only wgpu's primary backends (Vulkan, Metal, DX12) are tried unless `WGPU_BACKEND`
    /// names others ([`instance_backends`]): on a machine with no Vulkan driver wgpu's GL
    /// adapter is all that is left, and a headless GL context there panics inside wgpu; the
    /// error says what to install instead.
    pub fn new() -> Result<Self> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        desc.backends = instance_backends(wgpu::Backends::from_env());
        let backends = desc.backends;
        let instance = wgpu::Instance::new(desc);
        let mut adapters = pollster::block_on(instance.enumerate_adapters(backends));
        if adapters.is_empty() {
            return Err(CascataError::NoDevice(format!(
                "no wgpu adapter for the backends {backends:?} (no Vulkan driver? on Debian \
                 `apt install mesa-vulkan-drivers` gives lavapipe, Vulkan on the CPU; \
                 WGPU_BACKEND=gl tries OpenGL, untested here)"
            )));
        }
        let wanted = std::env::var("CASCATA_ADAPTER")
            .ok()
            .map(|s| s.to_lowercase());
        adapters.sort_by_key(|a| {
            let info = a.get_info();
            let name_miss = match &wanted {
                Some(w) => !info.name.to_lowercase().contains(w.as_str()) as u32,
                None => 0,
            };
            // Vulkan first: it is the backend tested here.
            let backend = (info.backend != wgpu::Backend::Vulkan) as u32;
            (name_miss, adapter_rank(&info), backend)
        });
        let adapter = adapters.swap_remove(0);
        let info = adapter.get_info();
        log::info!(
            "cascata: adapter {} ({:?}, {:?}, driver {} {})",
            info.name,
            info.device_type,
            info.backend,
            info.driver,
            info.driver_info
        );
        let features = adapter.features() & wgpu::Features::TIMESTAMP_QUERY;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("cascata"),
            required_features: features,
            required_limits: adapter.limits(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| CascataError::NoDevice(e.to_string()))?;
        let lost = Arc::new(Mutex::new(None));
        let l = lost.clone();
        device.set_device_lost_callback(move |reason, msg| {
            log::error!("cascata: device lost ({reason:?}): {msg}");
            *l.lock().unwrap() = Some(format!("{reason:?}: {msg}"));
        });
        let uncaptured = Arc::new(AtomicU64::new(0));
        let u = uncaptured.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            u.fetch_add(1, Ordering::Relaxed);
            log::error!("cascata: uncaptured wgpu error: {e}");
        }));
        Ok(Self {
            device,
            queue,
            info: Some(info),
            lost,
            uncaptured,
            last: Arc::default(),
            submitter: Arc::default(),
            polled: Arc::default(),
        })
    }

    /// Wraps a device the caller already has (bevy's, say). Its features and limits are
    /// whatever the caller requested; [`Gpu::check`] compares them with what is needed. No
    /// device-lost or uncaptured-error callback is installed on a device the caller owns.
    pub fn from_device(device: wgpu::Device, queue: wgpu::Queue) -> Self {
        Self {
            device,
            queue,
            info: None,
            lost: Arc::new(Mutex::new(None)),
            uncaptured: Arc::default(),
            last: Arc::default(),
            submitter: Arc::default(),
            polled: Arc::default(),
        }
    }

    /// wgpu errors raised outside every error scope on a device this context created (each
    /// also logged as it comes): 0 while all is well. A device from [`Gpu::from_device`] has
    /// no callback of this crate's, so its count stays 0; its owner sees the errors.
    pub fn uncaptured_errors(&self) -> u64 {
        self.uncaptured.load(Ordering::Relaxed)
    }

    /// Submits command buffers and remembers the submission, for [`Gpu::wait`] (after the
    /// frames handed to the submit thread, [`Gpu::submit_later`]).
    pub fn submit(&self, commands: impl IntoIterator<Item = wgpu::CommandBuffer>) {
        self.submitter.join();
        // Held across the submit, so that the index kept is always the latest of this crate's
        // submissions (threads submitting at once would otherwise store them out of order).
        let mut last = self.last.lock().unwrap();
        *last = Some(self.queue.submit(commands));
    }

    /// Hands a frame's commands to this context's submit thread, which ends its compute pass,
    /// finishes and submits them and then runs `after` (mapping its read-back copies): the caller's thread does not pay
    /// for `CommandEncoder::finish`. Every later submit, write, wait or poll through this
    /// context waits for it first; an error of its finish or submit comes back from the next
    /// [`Gpu::flush`].
    pub fn submit_later(&self, commands: Commands, after: Vec<AfterSubmit>) {
        self.submitter
            .submit_later(&self.device, &self.queue, &self.last, commands, after);
    }

    /// Frames handed over by [`Gpu::submit_later`] are finished and submitted on this
    /// context's submit thread (`true`, the default), or on the caller's thread (`false`: for
    /// a single-threaded target, debugging, or a program that measures the whole frame on one
    /// thread). Shared by the context's clones.
    pub fn set_submit_thread(&self, on: bool) {
        self.submitter.set_thread(on);
    }

    /// Waits until the frames handed to the submit thread are submitted; returns the first
    /// error their finish or submit raised.
    pub fn flush(&self) -> Result<()> {
        self.submitter.flush()
    }

    /// The submit thread's time on the last frame it finished and submitted
    /// ([`Gpu::submit_later`]): CPU time of the frame that the caller's thread did not pay.
    pub fn last_submit_cpu(&self) -> std::time::Duration {
        self.submitter.last_cpu()
    }

    /// `queue.write_buffer` after the frames handed to the submit thread are submitted, so
    /// that the write lands after them, before the next submission.
    pub fn write_buffer(&self, buffer: &wgpu::Buffer, offset: u64, data: &[u8]) {
        self.submitter.join();
        self.queue.write_buffer(buffer, offset, data);
    }

    /// Adapter description, when this context created the device.
    pub fn adapter_info(&self) -> Option<&wgpu::AdapterInfo> {
        self.info.as_ref()
    }

    /// Short adapter name for logs and benchmark tables.
    pub fn adapter_name(&self) -> String {
        self.info
            .as_ref()
            .map(|i| format!("{} ({:?})", i.name, i.backend))
            .unwrap_or_else(|| "shared device".into())
    }

    /// True when GPU timestamps can be recorded.
    pub fn has_timestamps(&self) -> bool {
        self.device
            .features()
            .contains(wgpu::Features::TIMESTAMP_QUERY)
    }

    /// Checks the device's actual limits against `req` and the crate's fixed needs.
    pub fn check(&self, req: &Requirements) -> Result<()> {
        let l = self.device.limits();
        let checks: [(&'static str, u64, u64); 6] = [
            (
                "max_storage_buffer_binding_size",
                req.storage_binding,
                l.max_storage_buffer_binding_size,
            ),
            ("max_buffer_size", req.storage_binding, l.max_buffer_size),
            (
                "max_storage_buffers_per_shader_stage",
                req.storage_buffers_per_stage as u64,
                l.max_storage_buffers_per_shader_stage as u64,
            ),
            (
                "max_compute_invocations_per_workgroup",
                WORKGROUP as u64,
                l.max_compute_invocations_per_workgroup as u64,
            ),
            (
                "max_compute_workgroup_size_x",
                WORKGROUP as u64,
                l.max_compute_workgroup_size_x as u64,
            ),
            (
                "max_compute_workgroup_storage_size",
                WORKGROUP_STORAGE as u64,
                l.max_compute_workgroup_storage_size as u64,
            ),
        ];
        for (limit, required, available) in checks {
            if required > available {
                return Err(CascataError::DeviceLimit {
                    limit,
                    required,
                    available,
                });
            }
        }
        Ok(())
    }

    /// Starts capturing wgpu errors; [`ErrorScope::finish`] returns the first as an `Err`.
    pub fn scope(&self) -> ErrorScope {
        ErrorScope {
            oom: Some(self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory)),
            validation: Some(self.device.push_error_scope(wgpu::ErrorFilter::Validation)),
            lost: self.lost.clone(),
        }
    }

    /// Blocks until this crate's latest submission (through any clone of this context) has
    /// finished, and runs the callbacks of finished work. Work submitted by others after it
    /// is not waited for.
    pub fn wait(&self) -> Result<()> {
        self.flush()?;
        let Some(index) = self.last.lock().unwrap().clone() else {
            return self.poll();
        };
        self.device
            .poll(wgpu::PollType::Wait {
                submission_index: Some(index),
                timeout: None,
            })
            .map(|_| ())
            .map_err(|e| self.poll_error(e))
    }

    /// Processes finished work without blocking (map callbacks), and returns an error the
    /// submit thread met (without waiting for the frames it still holds).
    pub fn poll(&self) -> Result<()> {
        self.submitter.take_error()?;
        let t = std::time::Instant::now();
        let r = self.device.poll(wgpu::PollType::Poll);
        let ns = t.elapsed().as_nanos() as u64;
        self.polled
            .fetch_add(ns, std::sync::atomic::Ordering::Relaxed);
        r.map(|_| ()).map_err(|e| self.poll_error(e))
    }

    /// The time this context (all its clones) has spent in [`Gpu::poll`] so far: wgpu
    /// delivers the map callbacks of finished read-backs and frees what finished submissions
    /// held (the staging buffers of their writes among them) there.
    pub fn poll_time(&self) -> std::time::Duration {
        std::time::Duration::from_nanos(self.polled.load(std::sync::atomic::Ordering::Relaxed))
    }

    fn poll_error(&self, e: wgpu::PollError) -> CascataError {
        match self.lost.lock().unwrap().clone() {
            Some(m) => CascataError::DeviceLost(m),
            None => CascataError::Gpu {
                context: "poll",
                message: e.to_string(),
            },
        }
    }
}

/// Error scopes pushed by [`Gpu::scope`].
pub struct ErrorScope {
    oom: Option<wgpu::ErrorScopeGuard>,
    validation: Option<wgpu::ErrorScopeGuard>,
    lost: Arc<Mutex<Option<String>>>,
}

impl Drop for ErrorScope {
    /// A scope dropped unfinished (an early `?` return) pops its two scopes in the reverse of
    /// their push order, as wgpu requires, dropping what they caught: the error being returned
    /// is the one the caller sees.
    fn drop(&mut self) {
        drop(self.validation.take());
        drop(self.oom.take());
    }
}

impl ErrorScope {
    /// Pops the scopes; the first captured error (or a lost device) becomes an `Err`.
    pub fn finish(mut self, context: &'static str) -> Result<()> {
        let v = self.validation.take().map(|g| pollster::block_on(g.pop()));
        let o = self.oom.take().map(|g| pollster::block_on(g.pop()));
        if let Some(m) = self.lost.lock().unwrap().clone() {
            return Err(CascataError::DeviceLost(m));
        }
        match v.flatten().or(o.flatten()) {
            Some(e) => Err(CascataError::Gpu {
                context,
                message: e.to_string(),
            }),
            None => Ok(()),
        }
    }
}
