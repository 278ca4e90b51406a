//! Faucets and sinks on the GPU ([`crate::sources`] holds their plain data and CPU twins).
//! Per frame the CPU advances each faucet's clock and writes one small record per faucet and
//! sink; the GPU drains the sinks, reserves whole faucets' slots while they fit
//! (`emit_reserve.wgsl`) and writes the new particles (`emit.wgsl`). No read-back, and no
//! allocation per frame (the lattice buffer grows only when a faucet is added or reshaped).

use super::passes::{shader, source};
use super::{Frame, GpuFluid};
use crate::error::{CascataError, Result};
use crate::fluid::buffers::{FluidBuffers, SimParamsGpu, StateGpu};
use crate::gpu::{ComputeKernel, Gpu, GpuArray, Slot, Upload};
use crate::params::FluidParams;
use crate::sources::{Faucet, FaucetClock, MAX_FAUCETS, MAX_SINKS, Sink};
use bytemuck::{Pod, Zeroable};

/// `SinkGpu::kind` of a sphere (a box is 0).
pub const SINK_SPHERE: u32 = 1;

/// `EmitFrame` of the fluid prelude (uniform).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, Default)]
pub struct EmitFrame {
    pub faucets: u32,
    pub requested: u32,
    pub sinks: u32,
    pub _e0: u32,
}

/// `FaucetGpu` of the fluid prelude: one faucet's emission this frame.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, Default)]
pub struct FaucetGpu {
    pub origin: [f32; 3],
    pub speed: f32,
    pub dir: [f32; 3],
    pub age0: f32,
    pub period: f32,
    pub layers: u32,
    pub lattice_start: u32,
    pub lattice_len: u32,
    pub request_start: u32,
    pub id_base: u32,
    pub _f0: u32,
    pub _f1: u32,
}

/// `SinkGpu` of the fluid prelude.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, Default)]
pub struct SinkGpu {
    pub kind: u32,
    pub _k0: u32,
    pub _k1: u32,
    pub _k2: u32,
    pub a: [f32; 4],
    pub b: [f32; 4],
}

impl SinkGpu {
    fn new(s: &Sink) -> Self {
        match *s {
            Sink::Box { min, max } => Self {
                a: min.extend(0.0).into(),
                b: max.extend(0.0).into(),
                ..Default::default()
            },
            Sink::Sphere { center, radius } => Self {
                kind: SINK_SPHERE,
                a: center.extend(radius).into(),
                ..Default::default()
            },
        }
    }
}

/// Handle of a faucet of one fluid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FaucetId(u32);

/// Handle of a sink of one fluid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SinkId(u32);

struct FaucetEntry {
    id: FaucetId,
    faucet: Faucet,
    lattice: Vec<glam::Vec3>,
    period: f64,
    clock: FaucetClock,
}

/// The faucets and sinks of one fluid, and their passes.
pub(crate) struct Sources {
    faucets: Vec<FaucetEntry>,
    sinks: Vec<(SinkId, Sink)>,
    next_handle: u32,
    /// The last frame's dt: its layers are emitted at the start of the next frame.
    last_dt: f64,
    frame: GpuArray<EmitFrame>,
    records: GpuArray<FaucetGpu>,
    grants: GpuArray<[u32; 2]>,
    sink_records: GpuArray<SinkGpu>,
    lattice: GpuArray<[f32; 4]>,
    lattice_dirty: bool,
    reserve: ComputeKernel,
    emit: ComputeKernel,
    drain: ComputeKernel,
    groups: Option<[[wgpu::BindGroup; 3]; 2]>,
    /// Particles requested this frame.
    requested: u32,
    /// This frame's faucet and sink records before upload (kept: no allocation a frame).
    scratch: (Vec<FaucetGpu>, Vec<SinkGpu>),
}

impl Sources {
    pub(crate) fn new(gpu: &Gpu) -> Self {
        let reserve = ComputeKernel::new(
            gpu,
            &shader(gpu, "emit_reserve", source("emit_reserve")),
            "emit_reserve",
            &[
                Slot::uniform::<EmitFrame>(),
                Slot::read_write::<StateGpu>(),
                Slot::read::<FaucetGpu>(),
                Slot::read_write::<[u32; 2]>(),
                Slot::read::<u32>(),
            ],
        );
        let v4 = Slot::read_write::<[f32; 4]>();
        let emit = ComputeKernel::new(
            gpu,
            &shader(gpu, "emit", source("emit")),
            "emit",
            &[
                Slot::uniform::<SimParamsGpu>(),
                Slot::uniform::<EmitFrame>(),
                Slot::read::<FaucetGpu>(),
                Slot::read::<[f32; 4]>(),
                Slot::read::<[u32; 2]>(),
                v4,
                v4,
                Slot::read_write::<u32>(),
                Slot::read_write::<f32>(),
            ],
        );
        let drain = ComputeKernel::new(
            gpu,
            &shader(gpu, "drain", source("drain")),
            "drain",
            &[
                Slot::uniform::<EmitFrame>(),
                Slot::read_write::<StateGpu>(),
                Slot::read::<SinkGpu>(),
                v4,
            ],
        );
        let none = wgpu::BufferUsages::empty();
        Self {
            faucets: Vec::new(),
            sinks: Vec::new(),
            next_handle: 0,
            last_dt: 0.0,
            frame: GpuArray::new(gpu, "emit frame", 1, wgpu::BufferUsages::UNIFORM),
            records: GpuArray::new(gpu, "faucets", MAX_FAUCETS as u64, none),
            grants: GpuArray::new(gpu, "faucet grants", MAX_FAUCETS as u64, none),
            sink_records: GpuArray::new(gpu, "sinks", MAX_SINKS as u64, none),
            lattice: GpuArray::new(gpu, "faucet lattice", 1, none),
            lattice_dirty: false,
            reserve,
            emit,
            drain,
            groups: None,
            requested: 0,
            scratch: (Vec::new(), Vec::new()),
        }
    }

    fn handle(&mut self) -> u32 {
        self.next_handle += 1;
        self.next_handle
    }

    fn active(&self) -> bool {
        !self.faucets.is_empty() || !self.sinks.is_empty()
    }

    /// Writes the lattices (growing their buffer) and rebinds when faucets changed shape.
    fn upload_lattices(&mut self, gpu: &Gpu, b: &FluidBuffers) {
        let all: Vec<[f32; 4]> = self
            .faucets
            .iter()
            .flat_map(|f| f.lattice.iter().map(|o| o.extend(0.0).into()))
            .collect();
        if all.len() as u64 > self.lattice.len() {
            let n = (all.len() as u64).next_power_of_two();
            self.lattice = GpuArray::new(gpu, "faucet lattice", n, wgpu::BufferUsages::empty());
            self.groups = None;
        }
        if !all.is_empty() {
            self.lattice.write(gpu, 0, &all);
        }
        if self.groups.is_none() {
            self.groups = Some([0, 1].map(|c| self.bind(gpu, b, c)));
        }
        self.lattice_dirty = false;
    }

    fn bind(&self, gpu: &Gpu, b: &FluidBuffers, c: usize) -> [wgpu::BindGroup; 3] {
        [
            self.reserve.bind(
                gpu,
                &[
                    self.frame.raw(),
                    b.state.raw(),
                    self.records.raw(),
                    self.grants.raw(),
                    b.ids[c].raw(),
                ],
            ),
            self.emit.bind(
                gpu,
                &[
                    b.params.raw(),
                    self.frame.raw(),
                    self.records.raw(),
                    self.lattice.raw(),
                    self.grants.raw(),
                    b.pos[c].raw(),
                    b.vel[c].raw(),
                    b.ids[c].raw(),
                    b.density.raw(),
                ],
            ),
            self.drain.bind(
                gpu,
                &[
                    self.frame.raw(),
                    b.state.raw(),
                    self.sink_records.raw(),
                    b.pos[c].raw(),
                ],
            ),
        ]
    }

    /// Advances the faucets' clocks by the last frame's dt and writes this frame's records;
    /// returns the particles requested (ids from `first_id` on, wrapping).
    fn plan(
        &mut self,
        gpu: &Gpu,
        up: &mut impl Upload,
        b: &FluidBuffers,
        dt: f32,
        first_id: u32,
    ) -> u32 {
        if !self.active() {
            self.requested = 0;
            return 0;
        }
        if self.lattice_dirty || self.groups.is_none() {
            self.upload_lattices(gpu, b);
        }
        let last = std::mem::replace(&mut self.last_dt, dt as f64);
        let (mut start, mut lattice_start) = (0u32, 0u32);
        let (records, sinks) = &mut self.scratch;
        records.clear();
        for f in &mut self.faucets {
            let layers = f.clock.advance(last, f.period);
            let n = f.lattice.len() as u32;
            let d = f.faucet.direction.normalize();
            records.push(FaucetGpu {
                origin: f.faucet.position.into(),
                speed: f.faucet.speed,
                dir: d.into(),
                age0: layers.newest as f32,
                period: f.period as f32,
                layers: layers.count,
                lattice_start,
                lattice_len: n,
                request_start: start,
                id_base: first_id.wrapping_add(start),
                ..Default::default()
            });
            start += layers.count * n;
            lattice_start += n;
        }
        if !records.is_empty() {
            self.records.upload(up, 0, records);
        }
        sinks.clear();
        sinks.extend(self.sinks.iter().map(|(_, s)| SinkGpu::new(s)));
        if !sinks.is_empty() {
            self.sink_records.upload(up, 0, sinks);
        }
        self.frame.upload(
            up,
            0,
            &[EmitFrame {
                faucets: records.len() as u32,
                requested: start,
                sinks: sinks.len() as u32,
                _e0: 0,
            }],
        );
        self.requested = start;
        start
    }
}

impl GpuFluid {
    /// Adds a faucet ([`Faucet::validate`]; at most [`MAX_FAUCETS`]). It starts pouring with
    /// the next frame.
    pub fn add_faucet(&mut self, faucet: Faucet) -> Result<FaucetId> {
        faucet.validate(&self.params)?;
        if self.sources.faucets.len() >= MAX_FAUCETS {
            return Err(CascataError::TooMany {
                what: "faucets",
                max: MAX_FAUCETS as u32,
            });
        }
        let id = FaucetId(self.sources.handle());
        self.sources
            .faucets
            .push(entry(id, faucet, &self.params, FaucetClock::default()));
        self.sources.lattice_dirty = true;
        Ok(id)
    }

    /// Moves or reshapes a faucet, or changes its flow (its clock carries on).
    pub fn set_faucet(&mut self, id: FaucetId, faucet: Faucet) -> Result<()> {
        faucet.validate(&self.params)?;
        let params = self.params;
        let e = self.faucet_entry(id)?;
        let reshaped = e.faucet.radius != faucet.radius || e.faucet.direction != faucet.direction;
        *e = entry(id, faucet, &params, e.clock);
        self.sources.lattice_dirty |= reshaped;
        Ok(())
    }

    /// Removes a faucet and returns it.
    pub fn remove_faucet(&mut self, id: FaucetId) -> Result<Faucet> {
        let i = self.faucet_index(id)?;
        self.sources.lattice_dirty = true;
        Ok(self.sources.faucets.remove(i).faucet)
    }

    /// The faucets, in the order they were added.
    pub fn faucets(&self) -> Vec<(FaucetId, Faucet)> {
        self.sources
            .faucets
            .iter()
            .map(|f| (f.id, f.faucet))
            .collect()
    }

    /// Adds a sink ([`Sink::validate`]; at most [`MAX_SINKS`]).
    pub fn add_sink(&mut self, sink: Sink) -> Result<SinkId> {
        sink.validate()?;
        if self.sources.sinks.len() >= MAX_SINKS {
            return Err(CascataError::TooMany {
                what: "sinks",
                max: MAX_SINKS as u32,
            });
        }
        let id = SinkId(self.sources.handle());
        self.sources.sinks.push((id, sink));
        Ok(id)
    }

    /// Removes a sink and returns it.
    pub fn remove_sink(&mut self, id: SinkId) -> Result<Sink> {
        let i = self
            .sources
            .sinks
            .iter()
            .position(|(s, _)| *s == id)
            .ok_or(CascataError::UnknownHandle {
                what: "sink",
                id: id.0,
            })?;
        Ok(self.sources.sinks.remove(i).1)
    }

    /// The sinks, in the order they were added.
    pub fn sinks(&self) -> Vec<(SinkId, Sink)> {
        self.sources.sinks.clone()
    }

    fn faucet_index(&self, id: FaucetId) -> Result<usize> {
        self.sources
            .faucets
            .iter()
            .position(|f| f.id == id)
            .ok_or(CascataError::UnknownHandle {
                what: "faucet",
                id: id.0,
            })
    }

    fn faucet_entry(&mut self, id: FaucetId) -> Result<&mut FaucetEntry> {
        let i = self.faucet_index(id)?;
        Ok(&mut self.sources.faucets[i])
    }

    /// Stage: sinks, then faucets (drain -> reserve -> emit), at the start of a frame. Particles
    /// inside a sink are flagged for removal at the next grid build; the layers the faucets
    /// poured during the last frame are appended where their flight has taken them. Nothing is
    /// recorded while the fluid has neither.
    pub fn run_sources(&mut self, frame: &mut Frame) {
        let time = frame.time();
        let n = self
            .sources
            .plan(&self.gpu, frame.recorder(), &self.bufs, time, self.next_id);
        self.next_id = self.next_id.wrapping_add(n);
        self.grow_bound(n);
        let s = &self.sources;
        let Some(groups) = &s.groups else {
            return;
        };
        if !s.active() {
            return;
        }
        let g = &groups[self.cur];
        let upper = self.upper;
        if !s.sinks.is_empty() {
            frame
                .recorder()
                .stage("drain", |p| s.drain.dispatch(p, &g[2], upper));
        }
        frame
            .recorder()
            .stage("emit_reserve", |p| s.reserve.dispatch_one(p, &g[0]));
        if s.requested > 0 {
            frame
                .recorder()
                .stage("emit", |p| s.emit.dispatch(p, &g[1], s.requested));
        }
    }
}

fn entry(id: FaucetId, faucet: Faucet, p: &FluidParams, clock: FaucetClock) -> FaucetEntry {
    FaucetEntry {
        id,
        faucet,
        lattice: faucet.lattice(p.spacing),
        period: faucet.period(p.spacing),
        clock,
    }
}
