//! Records a frame's stages into one command encoder: every stage into one compute pass (pass
//! boundaries cost about 15 us each on an H100; wgpu still puts a barrier between dependent
//! dispatches), or, while profiling, each stage into a timed pass of its own.

use super::{Gpu, Profiler, compute_pass};
use crate::error::Result;

/// One frame's command encoder and the compute pass open in it.
pub struct Recorder {
    enc: wgpu::CommandEncoder,
    pass: Option<wgpu::ComputePass<'static>>,
    profiler: Option<Profiler>,
}

impl Recorder {
    /// A new encoder; with a profiler, every stage is timed.
    pub fn new(gpu: &Gpu, label: &'static str, profiler: Option<Profiler>) -> Self {
        let enc = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) });
        Self {
            enc,
            pass: None,
            profiler,
        }
    }

    /// True when stages are timed.
    pub fn profiling(&self) -> bool {
        self.profiler.is_some()
    }

    /// Records stage `name`: `f` dispatches into the open compute pass, or, while profiling,
    /// into a timed pass of its own.
    pub fn stage(&mut self, name: &'static str, f: impl FnOnce(&mut wgpu::ComputePass<'_>)) {
        if let Some(p) = self.profiler.as_mut() {
            self.pass = None;
            let mut pass = compute_pass(&mut self.enc, Some(p), name);
            f(&mut pass);
        } else {
            let pass = self.pass.get_or_insert_with(|| {
                compute_pass(&mut self.enc, None, "cascata").forget_lifetime()
            });
            f(pass);
        }
    }

    /// The encoder, for copies and render passes (the open compute pass is ended first).
    pub fn encoder(&mut self) -> &mut wgpu::CommandEncoder {
        self.pass = None;
        &mut self.enc
    }

    /// The encoder and, while profiling, the profiler, for render passes that are timed too
    /// ([`Profiler::render_writes`]; the open compute pass is ended first).
    pub fn render_parts(&mut self) -> (&mut wgpu::CommandEncoder, Option<&mut Profiler>) {
        self.pass = None;
        (&mut self.enc, self.profiler.as_mut())
    }

    /// Ends the frame: resolves the timestamps and returns the commands and the profiler.
    pub fn finish(mut self) -> (wgpu::CommandBuffer, Option<Profiler>) {
        self.pass = None;
        if let Some(p) = &self.profiler {
            p.resolve(&mut self.enc);
        }
        (self.enc.finish(), self.profiler)
    }

    /// Ends the frame and submits it. While profiling, waits for the timestamps, adds them to
    /// the profiler and puts it back into `home`; returns true when timestamps were taken.
    pub fn submit(self, gpu: &Gpu, home: &mut Option<Profiler>) -> Result<bool> {
        let (commands, prof) = self.finish();
        gpu.submit([commands]);
        match prof {
            Some(mut p) => {
                let r = p.collect(gpu);
                *home = Some(p);
                r.map(|_| true)
            }
            None => Ok(false),
        }
    }
}
