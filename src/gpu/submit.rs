//! The submit thread: a frame's commands ended, finished and submitted off the caller's
//! thread. wgpu encodes a compute pass's commands for the driver when the pass ends (on an
//! H100 about 350 us of a coupled frame's ~500 us call: BENCHMARKS run 24), so a game's main
//! thread hands the open pass and its encoder over and goes on, as bevy's pipelined rendering
//! does.
//!
//! Order is kept by joining: every other use of the queue through [`super::Gpu`] (a submit, a
//! buffer write or a wait) first waits until the handed-over frames are submitted, so writes
//! meant for the next frame never land before this one's commands; frames handed over run in
//! the order they came. Errors that the finish or the submit raise are caught on the submit
//! thread and returned by the next [`super::Gpu::flush`], wait or poll (the next frame's
//! start).

use crate::error::{CascataError, Result};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Sender, channel};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// What runs on the submit thread once a frame is submitted (mapping its read-back copies).
pub type AfterSubmit = Box<dyn FnOnce() + Send>;

/// Records passes into an encoder of its own (see [`Commands::head`]).
pub type Head = Box<dyn FnOnce(&mut wgpu::CommandEncoder) + Send>;

/// A buffer write queued with a frame ([`super::Recorder::upload`]).
pub struct Write {
    pub(super) buffer: wgpu::Buffer,
    pub(super) offset: u64,
    pub(super) data: Vec<u8>,
}

impl Write {
    /// `data` for `buffer` at byte `offset`.
    pub fn new(buffer: &wgpu::Buffer, offset: u64, data: &[u8]) -> Self {
        Self {
            buffer: buffer.clone(),
            offset,
            data: data.to_vec(),
        }
    }

    /// Writes it to `queue` (before the queue's next submit).
    pub(crate) fn apply(&self, queue: &wgpu::Queue) {
        queue.write_buffer(&self.buffer, self.offset, &self.data);
    }
}

/// A frame's commands as recorded: the commands of its last compute pass, not yet in its
/// encoder (recorded into a pass and the pass ended on the submit thread, where wgpu encodes
/// what it holds), and the tail encoder submitted after it.
pub struct Commands {
    /// Buffer writes that land before every command of the frame.
    pub writes: Vec<Write>,
    /// Passes recorded first, into an encoder submitted before `encoder`.
    pub head: Vec<Head>,
    /// The commands of the open compute pass, if a stage opened one: recorded last into
    /// `encoder`.
    pub pass: Option<super::PassCommands>,
    /// The frame's encoder.
    pub encoder: wgpu::CommandEncoder,
    /// Copies that run after the encoder's commands.
    pub tail: Option<wgpu::CommandEncoder>,
}

struct Job {
    commands: Commands,
    after: Vec<AfterSubmit>,
}

/// What the submit thread has left and what it found.
#[derive(Default)]
struct Progress {
    /// Frames handed over and not yet submitted.
    pending: u32,
    /// The first error of a finish or submit since the last flush.
    error: Option<CascataError>,
    /// The submit thread's time on the last frame.
    last_cpu: Duration,
    /// Encoders the submit thread made for the next frames ([`Submitter::encoder`]).
    spare: Vec<wgpu::CommandEncoder>,
}

/// Encoders the submit thread keeps made ahead: a frame takes two (its own and the tail of
/// its read-backs), each about 10 us of the caller's thread to create (a lavapipe profile of
/// the coupled frame call, `BENCHMARKS.md` run 37).
const SPARE_ENCODERS: usize = 2;

/// The submit thread of one device context (shared by its clones), started on first use and
/// ended when the last clone drops.
#[derive(Default)]
pub(crate) struct Submitter {
    /// Submit on the caller's thread instead ([`super::Gpu::set_submit_thread`]).
    inline: AtomicBool,
    jobs: Mutex<Option<Sender<Job>>>,
    thread: Mutex<Option<JoinHandle<()>>>,
    progress: Arc<(Mutex<Progress>, Condvar)>,
}

impl Drop for Submitter {
    /// Ends the submit thread and waits for it, so that its device handles are dropped before
    /// the caller goes on (a thread still dropping the device while the process exits crashes
    /// the driver's teardown).
    fn drop(&mut self) {
        drop(self.jobs.get_mut().map(Option::take));
        if let Ok(t) = self.thread.get_mut()
            && let Some(t) = t.take()
        {
            let _ = t.join();
        }
    }
}

impl Submitter {
    /// Hands `encoder` to the submit thread: it is finished and submitted there, the index
    /// stored in `last`, then `after` runs.
    pub(crate) fn submit_later(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        last: &Arc<Mutex<Option<wgpu::SubmissionIndex>>>,
        commands: Commands,
        after: Vec<AfterSubmit>,
    ) {
        if self.inline.load(Ordering::Relaxed) {
            // After the frames handed over before, in order.
            self.join();
            lock(&self.progress.0).pending += 1;
            run(device, queue, last, &self.progress, Job { commands, after });
            return;
        }
        lock(&self.progress.0).pending += 1;
        let mut jobs = self.jobs.lock().unwrap();
        let tx = jobs.get_or_insert_with(|| {
            let progress = self.progress.clone();
            let (tx, thread) = spawn(device.clone(), queue.clone(), last.clone(), progress);
            *self.thread.lock().unwrap() = Some(thread);
            tx
        });
        if let Err(e) = tx.send(Job { commands, after }) {
            // The thread is gone (it panicked): submit here instead.
            *jobs = None;
            drop(jobs);
            let job = e.0;
            run(device, queue, last, &self.progress, job);
        }
    }

    /// Frames go to the submit thread (`on`), or are submitted on the caller's thread.
    pub(crate) fn set_thread(&self, on: bool) {
        self.inline.store(!on, Ordering::Relaxed);
    }

    /// Blocks until every frame handed over is submitted.
    pub(crate) fn join(&self) {
        let (m, cv) = &*self.progress;
        let mut p = lock(m);
        while p.pending > 0 {
            p = cv.wait(p).unwrap_or_else(|e| e.into_inner());
        }
    }

    /// [`Submitter::join`], then the first error the submit thread caught since the last call.
    pub(crate) fn flush(&self) -> Result<()> {
        self.join();
        self.take_error()
    }

    /// The first error the submit thread caught since the last call, without waiting.
    pub(crate) fn take_error(&self) -> Result<()> {
        match lock(&self.progress.0).error.take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// The submit thread's time on the last frame it submitted.
    pub(crate) fn last_cpu(&self) -> Duration {
        lock(&self.progress.0).last_cpu
    }

    /// A command encoder: one the submit thread made ahead, or a new one labelled `label`.
    pub(crate) fn encoder(
        &self,
        device: &wgpu::Device,
        label: &'static str,
    ) -> wgpu::CommandEncoder {
        let spare = lock(&self.progress.0).spare.pop();
        spare.unwrap_or_else(|| {
            device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) })
        })
    }
}

fn spawn(
    device: wgpu::Device,
    queue: wgpu::Queue,
    last: Arc<Mutex<Option<wgpu::SubmissionIndex>>>,
    progress: Arc<(Mutex<Progress>, Condvar)>,
) -> (Sender<Job>, JoinHandle<()>) {
    let (tx, rx) = channel::<Job>();
    let thread = std::thread::Builder::new()
        .name("cascata submit".into())
        .spawn(move || {
            for job in rx {
                run(&device, &queue, &last, &progress, job);
                refill(&device, &progress);
            }
        })
        .expect("spawning the cascata submit thread");
    (tx, thread)
}

/// Finishes and submits one frame under error scopes of this thread (wgpu's are
/// thread-local), keeps the first error, runs the frame's `after`, and counts it done.
fn run(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    last: &Mutex<Option<wgpu::SubmissionIndex>>,
    progress: &(Mutex<Progress>, Condvar),
    job: Job,
) {
    let t = Instant::now();
    let done = Done(progress);
    let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let Commands {
        writes,
        head,
        pass,
        encoder,
        tail,
    } = job.commands;
    for w in &writes {
        w.apply(queue);
    }
    let mut buffers: Vec<_> = record_heads(device, head).into_iter().collect();
    let mut encoder = encoder;
    if let Some(mut pass) = pass {
        pass.record(&mut encoder, None, "frame");
    }
    buffers.push(encoder.finish());
    buffers.extend(tail.map(|t| t.finish()));
    {
        // Held across the submit, as `Gpu::submit` does.
        let mut l = last.lock().unwrap();
        *l = Some(queue.submit(buffers));
    }
    let v = pollster::block_on(validation.pop());
    let o = pollster::block_on(oom.pop());
    for f in job.after {
        f();
    }
    let mut p = lock(&progress.0);
    if let Some(e) = v.or(o)
        && p.error.is_none()
    {
        p.error = Some(CascataError::Gpu {
            context: "frame submit",
            message: e.to_string(),
        });
    }
    p.last_cpu = t.elapsed();
    drop(p);
    drop(done);
}

/// Tops the spare encoders up to [`SPARE_ENCODERS`], made outside the lock.
fn refill(device: &wgpu::Device, progress: &(Mutex<Progress>, Condvar)) {
    let have = lock(&progress.0).spare.len();
    let made: Vec<_> = (have..SPARE_ENCODERS)
        .map(|_| {
            // Taken for a frame or its read-backs, whichever asks first.
            device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("cascata encoder made ahead"),
            })
        })
        .collect();
    lock(&progress.0).spare.extend(made);
}

/// Counts a frame done when dropped, also when its submit panicked (then as an error), so
/// that a join never waits for a frame that will not come.
struct Done<'a>(&'a (Mutex<Progress>, Condvar));

impl Drop for Done<'_> {
    fn drop(&mut self) {
        let (m, cv) = self.0;
        let mut p = lock(m);
        if std::thread::panicking() && p.error.is_none() {
            p.error = Some(CascataError::Gpu {
                context: "frame submit",
                message: "the submit thread panicked".into(),
            });
        }
        p.pending = p.pending.saturating_sub(1);
        cv.notify_all();
    }
}

/// The heads' passes recorded into one encoder of their own, finished (none when there are no
/// heads).
pub(crate) fn record_heads(device: &wgpu::Device, heads: Vec<Head>) -> Option<wgpu::CommandBuffer> {
    if heads.is_empty() {
        return None;
    }
    let mut enc = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("cascata first passes"),
    });
    for f in heads {
        f(&mut enc);
    }
    Some(enc.finish())
}

/// The lock of `m`, also after a panic on the submit thread poisoned it (what it guards stays
/// sound: counts and the first error).
fn lock(m: &Mutex<Progress>) -> std::sync::MutexGuard<'_, Progress> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}
