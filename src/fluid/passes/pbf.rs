//! The position-based solver's passes (Macklin and Müller 2013, `shaders/fluid/pbf_*.wgsl`;
//! CPU twins in [`crate::sph::pbf2013`]): predict (the grid carries the start positions into
//! sorted order, [`super::GridPass`]), the density constraint (the substep's first sweep
//! writing the neighbour lists the others read), the position correction and the velocity
//! update.

use super::{Rows, shader, source};
use crate::fluid::buffers::{FluidBuffers, SimParamsGpu, StateGpu};
use crate::gpu::{ComputeKernel, Gpu, Slot, WORKGROUP};
use crate::sph::pbf2013::{ListLayout, PbfParams};

/// Invocations a particle of the list sweeps' `_lanes` entry points (WGSL `LANES`).
pub const LANES: u32 = 4;
/// Particles a workgroup of the `_lanes` entry points cover (WGSL `PER_LANE_GROUP`).
pub(crate) const PER_LANE_GROUP: u32 = WORKGROUP / LANES;

/// One kernel over the particles with its bind groups for both parities, and, for the list
/// sweeps, the same sweep with several invocations a particle ([`Rows::Split`]).
struct ParticlePass {
    kernel: ComputeKernel,
    /// The spread kernel and the particles one of its workgroups covers.
    spread: Option<(ComputeKernel, u32)>,
    groups: [wgpu::BindGroup; 2],
}

impl ParticlePass {
    fn new<'b>(
        gpu: &Gpu,
        name: &'static str,
        slots: &[Slot],
        buffers: impl Fn(usize) -> Vec<&'b wgpu::Buffer>,
    ) -> Self {
        Self::with_constants(gpu, name, (name, None), slots, &[], buffers)
    }

    /// Entry point `entries.0` of the pass file `name`, and its spread twin `entries.1` (entry
    /// point, particles a workgroup), their pipeline constants set.
    fn with_constants<'b>(
        gpu: &Gpu,
        name: &'static str,
        entries: (&'static str, Option<(&'static str, u32)>),
        slots: &[Slot],
        constants: &[(&str, f64)],
        buffers: impl Fn(usize) -> Vec<&'b wgpu::Buffer>,
    ) -> Self {
        let m = shader(gpu, name, source(name));
        let kernel = ComputeKernel::with_constants(gpu, &m, entries.0, slots, constants);
        let spread = entries.1.map(|(entry, per_group)| {
            let k = ComputeKernel::with_constants(gpu, &m, entry, slots, constants);
            (k, per_group)
        });
        let groups = [0, 1].map(|c| kernel.bind(gpu, &buffers(c)));
        Self {
            kernel,
            spread,
            groups,
        }
    }

    fn encode(&self, pass: &mut crate::gpu::PassCommands, cur: usize, upper: u32) {
        self.encode_over(pass, cur, upper, Rows::Whole);
    }

    /// [`ParticlePass::encode`] through the spread kernel under [`Rows::Split`] where the pass
    /// has one.
    fn encode_over(&self, pass: &mut crate::gpu::PassCommands, cur: usize, upper: u32, rows: Rows) {
        let groups = &self.groups[cur];
        match (&self.spread, rows) {
            (Some((k, per_group)), Rows::Split) => {
                k.dispatch(pass, groups, upper.div_ceil(*per_group) * WORKGROUP)
            }
            _ => self.kernel.dispatch(pass, groups, upper),
        }
    }
}

/// Every pass of the position-based solver.
pub(crate) struct PbfPasses {
    predict: ParticlePass,
    listing: ParticlePass,
    density: ParticlePass,
    correct: ParticlePass,
    /// The substep's last correction, which writes the raw velocities too.
    correct_last: ParticlePass,
    velocity: ParticlePass,
    /// The same reading the raw velocities the last correction wrote.
    velocity_raw: ParticlePass,
}

impl PbfPasses {
    /// The passes for the settings `s` and the lists' layout (the exponent of s_corr, the
    /// chunks' shift and whether lists pack are compiled in).
    pub(crate) fn new(gpu: &Gpu, b: &FluidBuffers, s: &PbfParams, lists: ListLayout) -> Self {
        let (shift, pack) = (lists.shift as f64, lists.pack as u8 as f64);
        let uniform = Slot::uniform::<SimParamsGpu>();
        let state = Slot::read_write::<StateGpu>();
        let (r4, w4) = (Slot::read::<[f32; 4]>(), Slot::read_write::<[f32; 4]>());
        let (ru, wu) = (Slot::read::<u32>(), Slot::read_write::<u32>());
        let (rf, wf) = (Slot::read::<f32>(), Slot::read_write::<f32>());
        // Both density sweeps bind the same: the listing one writes the lists and the state;
        // both write lambda.
        let density = |entries| {
            ParticlePass::with_constants(
                gpu,
                "pbf_density",
                entries,
                &[uniform, ru, r4, wf, wu, w4, wu, wu, state, w4],
                &[("LIST_SHIFT", shift), ("LIST_PACK", pack)],
                |c| {
                    vec![
                        b.params.raw(),
                        b.cells.raw(),
                        b.pos[c].raw(),
                        b.density.raw(),
                        b.neighbours.raw(),
                        b.accel.raw(),
                        b.list.raw(),
                        b.list_count.raw(),
                        b.state.raw(),
                        b.pos_lambda.raw(),
                    ]
                },
            )
        };
        // The substep's last correction (`raw`) writes the raw velocities too.
        let correct_with = |raw: bool| {
            ParticlePass::with_constants(
                gpu,
                "pbf_correct",
                ("pbf_correct", Some(("pbf_correct_lanes", PER_LANE_GROUP))),
                &[
                    uniform,
                    ru,
                    w4,
                    r4,
                    r4,
                    ru,
                    ru,
                    state,
                    r4,
                    rf,
                    Slot::read_write::<[u32; 2]>(),
                ],
                &[
                    ("SCORR_N", s.scorr_n as f64),
                    ("RAW", raw as u8 as f64),
                    ("LIST_SHIFT", shift),
                    ("LIST_PACK", pack),
                ],
                |c| {
                    vec![
                        b.params.raw(),
                        b.cells.raw(),
                        b.pos[c].raw(),
                        b.pos_lambda.raw(),
                        b.accel.raw(),
                        b.list.raw(),
                        b.list_count.raw(),
                        b.state.raw(),
                        b.prev.raw(),
                        b.density.raw(),
                        b.raw.raw(),
                    ]
                },
            )
        };
        // After the last correction (`raw`) the velocity update reads the raw velocities.
        let velocity_with = |raw: bool| {
            ParticlePass::with_constants(
                gpu,
                "pbf_velocity",
                ("pbf_velocity", Some(("pbf_velocity_lanes", PER_LANE_GROUP))),
                &[
                    uniform,
                    state,
                    ru,
                    w4,
                    r4,
                    rf,
                    w4,
                    ru,
                    ru,
                    Slot::read::<[u32; 2]>(),
                ],
                &[
                    ("RAW", raw as u8 as f64),
                    ("LIST_SHIFT", shift),
                    ("LIST_PACK", pack),
                ],
                |c| {
                    vec![
                        b.params.raw(),
                        b.state.raw(),
                        b.cells.raw(),
                        b.pos[c].raw(),
                        b.prev.raw(),
                        b.density.raw(),
                        b.vel[c].raw(),
                        b.list.raw(),
                        b.list_count.raw(),
                        b.raw.raw(),
                    ]
                },
            )
        };
        Self {
            predict: ParticlePass::new(
                gpu,
                "pbf_predict",
                &[
                    uniform,
                    state,
                    w4,
                    w4,
                    w4,
                    wu,
                    Slot::read_write::<[u32; 2]>(),
                    Slot::uniform::<crate::fluid::buffers::FrameGpu>(),
                ],
                |c| {
                    vec![
                        b.params.raw(),
                        b.state.raw(),
                        b.pos[c].raw(),
                        b.vel[c].raw(),
                        b.scratch.raw(),
                        b.counts.raw(),
                        b.cellrank.raw(),
                        b.frame.raw(),
                    ]
                },
            ),
            listing: density(("pbf_density_listing", None)),
            density: density(("pbf_density", Some(("pbf_density_lanes", PER_LANE_GROUP)))),
            correct: correct_with(false),
            correct_last: correct_with(true),
            velocity: velocity_with(false),
            velocity_raw: velocity_with(true),
        }
    }

    /// x* = x + dt (v + dt g) of particles `[cur]`, the start kept aside, and the grid's count
    /// at x* (the grid then starts from its scan: [`super::grid::GridPass::encode_scan`]).
    pub(crate) fn encode_predict(
        &self,
        pass: &mut crate::gpu::PassCommands,
        cur: usize,
        upper: u32,
    ) {
        self.predict.encode(pass, cur, upper);
    }

    /// Density and constraint gradients of particles `[cur]`: with `listing`, from the grid,
    /// writing the neighbour lists (the first sweep after the grid); else over the lists.
    pub(crate) fn encode_density(
        &self,
        pass: &mut crate::gpu::PassCommands,
        cur: usize,
        upper: u32,
        listing: bool,
        rows: Rows,
    ) {
        let p = if listing {
            &self.listing
        } else {
            &self.density
        };
        p.encode_over(pass, cur, upper, rows);
    }

    /// Corrected positions of particles `[cur]`, in place; with `last` (the substep's last
    /// correction) the raw velocities and densities too.
    pub(crate) fn encode_correct(
        &self,
        pass: &mut crate::gpu::PassCommands,
        cur: usize,
        upper: u32,
        last: bool,
        rows: Rows,
    ) {
        let p = if last {
            &self.correct_last
        } else {
            &self.correct
        };
        p.encode_over(pass, cur, upper, rows);
    }

    /// Velocities from the substep's displacement, with XSPH; with `raw`, from the raw
    /// velocities the substep's last correction wrote.
    pub(crate) fn encode_velocity(
        &self,
        pass: &mut crate::gpu::PassCommands,
        cur: usize,
        upper: u32,
        raw: bool,
        rows: Rows,
    ) {
        let p = if raw {
            &self.velocity_raw
        } else {
            &self.velocity
        };
        p.encode_over(pass, cur, upper, rows);
    }
}
