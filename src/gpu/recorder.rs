//! Records a frame's stages into one command encoder: every stage into one compute pass (pass
//! boundaries cost about 15 us each on an H100; wgpu still puts a barrier between dependent
//! dispatches), or, while profiling, each stage into a timed pass of its own (or, profiling
//! whole frames, the one pass timed). The stages' commands are kept as owned data
//! ([`PassCommands`]) and go into that compute pass only when the encoder is next needed
//! (a copy between stages) or when the frame is finished: on the submit thread for a frame
//! handed over ([`Gpu::submit_later`]), which also ends the pass, with the commands it holds
//! encoded for the driver (wgpu does that work when a pass ends). The frame's read-back
//! copies go into a second encoder, the tail, submitted after the first.

use super::{Gpu, PassCommands, Profiler};
use crate::error::Result;

/// One frame's command encoder and the compute pass open in it.
pub struct Recorder {
    device: wgpu::Device,
    /// Where the encoders come from (made ahead on the submit thread when it has some).
    submitter: std::sync::Arc<super::submit::Submitter>,
    enc: wgpu::CommandEncoder,
    /// The commands of the frame's open compute pass, not yet in `enc`.
    pass: PassCommands,
    /// Whether a stage opened that pass (it is recorded even when it holds no dispatch, as a
    /// timed pass must be).
    open: bool,
    /// Copies that run after every command of `enc` (the frame's read-backs).
    tail: Option<wgpu::CommandEncoder>,
    /// Passes recorded into an encoder of their own submitted before `enc`, when the frame is
    /// finished (on the submit thread: [`Recorder::first`]).
    head: Vec<super::Head>,
    /// Buffer writes queued with the frame ([`Recorder::upload`]).
    writes: Vec<super::submit::Write>,
    profiler: Option<Profiler>,
}

impl Recorder {
    /// A new encoder (one the submit thread made ahead, when it has one: `label` names only
    /// those made here); with a profiler, every stage is timed.
    pub fn new(gpu: &Gpu, label: &'static str, profiler: Option<Profiler>) -> Self {
        let enc = gpu.submitter.encoder(&gpu.device, label);
        Self {
            device: gpu.device.clone(),
            submitter: gpu.submitter.clone(),
            enc,
            // A coupled PBF frame records about 200 commands.
            pass: PassCommands::with_capacity(256),
            open: false,
            tail: None,
            head: Vec::new(),
            writes: Vec::new(),
            profiler,
        }
    }

    /// True when stages are timed.
    pub fn profiling(&self) -> bool {
        self.profiler.is_some()
    }

    /// Records stage `name`: `f` dispatches into the open compute pass, or, while profiling,
    /// into a timed pass of its own.
    pub fn stage(&mut self, name: &'static str, f: impl FnOnce(&mut PassCommands)) {
        match self.profiler.as_mut() {
            Some(p) if !p.whole_frames() => {
                self.end_pass();
                let mut commands = PassCommands::default();
                f(&mut commands);
                let p = self.profiler.as_mut();
                commands.record(&mut self.enc, p, name);
            }
            // One pass for the frame's stages, timed as a whole while profiling whole frames.
            _ => {
                self.open = true;
                f(&mut self.pass);
            }
        }
    }

    /// Records the open compute pass's commands into the encoder, as one pass ("frame", timed
    /// as a whole while profiling whole frames).
    fn end_pass(&mut self) {
        if std::mem::take(&mut self.open) {
            let prof = self.profiler.as_mut();
            self.pass.record(&mut self.enc, prof, "frame");
        }
    }

    /// The encoder, for copies and render passes (the open compute pass is ended first).
    pub fn encoder(&mut self) -> &mut wgpu::CommandEncoder {
        self.end_pass();
        &mut self.enc
    }

    /// Records `f`'s passes before everything else of the frame, when the frame is finished:
    /// on the submit thread for a frame handed over ([`Recorder::submit_later`]). For passes
    /// planned as owned data whose recording costs the caller's thread (the heightmap's
    /// render passes, which wgpu encodes when they end).
    pub fn first(&mut self, f: super::Head) {
        self.head.push(f);
    }

    /// Writes `data` into `buffer` at byte `offset` before every command of the frame: the
    /// bytes are kept and written to the queue where the frame is submitted (on the submit
    /// thread for a frame handed over). A frame dropped unsubmitted writes nothing. Writes
    /// made through [`Gpu::write_buffer`] while the frame is recorded land before these.
    pub fn upload(&mut self, buffer: &wgpu::Buffer, offset: u64, data: &[u8]) {
        self.writes
            .push(super::submit::Write::new(buffer, offset, data));
    }

    /// The tail encoder, for copies that run after everything the frame records (its
    /// read-backs): unlike [`Recorder::encoder`], it leaves the compute pass open.
    pub fn tail(&mut self) -> &mut wgpu::CommandEncoder {
        let (device, submitter) = (&self.device, &self.submitter);
        self.tail
            .get_or_insert_with(|| submitter.encoder(device, "cascata read-backs"))
    }

    /// The encoder and, while profiling, the profiler, for render passes that are timed too
    /// ([`Profiler::render_writes`]; the open compute pass is ended first).
    pub fn render_parts(&mut self) -> (&mut wgpu::CommandEncoder, Option<&mut Profiler>) {
        self.end_pass();
        (&mut self.enc, self.profiler.as_mut())
    }

    /// Ends the frame: resolves the timestamps and returns the commands (the tail's last) and
    /// the profiler.
    fn finish(mut self) -> (Vec<wgpu::CommandBuffer>, Option<Profiler>) {
        self.end_pass();
        if let Some(p) = &self.profiler {
            p.resolve(&mut self.enc);
        }
        let mut commands: Vec<_> = super::submit::record_heads(&self.device, self.head)
            .into_iter()
            .collect();
        commands.push(self.enc.finish());
        commands.extend(self.tail.map(|t| t.finish()));
        (commands, self.profiler)
    }

    /// Ends the frame and hands it to the submit thread ([`Gpu::submit_later`]), which
    /// finishes and submits it and then runs `after`. While profiling, submits it here
    /// instead, runs `after`, waits for the timestamps, adds them to the profiler and puts it
    /// back into `home`; returns true when timestamps were taken.
    pub fn submit_later(
        mut self,
        gpu: &Gpu,
        home: &mut Option<Profiler>,
        after: Vec<super::AfterSubmit>,
    ) -> Result<bool> {
        if self.profiler.is_some() {
            for w in std::mem::take(&mut self.writes) {
                gpu.write_buffer(&w.buffer, w.offset, &w.data);
            }
            let (commands, prof) = self.finish();
            gpu.submit(commands);
            for f in after {
                f();
            }
            return match prof {
                Some(mut p) => {
                    let r = p.collect(gpu);
                    *home = Some(p);
                    r.map(|_| true)
                }
                None => Ok(false),
            };
        }
        gpu.submit_later(
            super::Commands {
                writes: self.writes,
                head: self.head,
                pass: self.open.then_some(self.pass),
                encoder: self.enc,
                tail: self.tail,
            },
            after,
        );
        Ok(false)
    }
}

impl super::Upload for Recorder {
    fn upload(&mut self, buffer: &wgpu::Buffer, offset: u64, data: &[u8]) {
        Recorder::upload(self, buffer, offset, data);
    }
}
