//! GPU structs (mirrors of `shaders/fluid/prelude.wgsl`, checked by the shader contract
//! test), the buffers of one fluid, and the bind groups through which passes of other modules
//! see them ([`FluidGroups`]).

use crate::gpu::{Gpu, GpuArray, GroupLayout, Slot};
use crate::params::{FluidParams, PbfParams, Solver};
use crate::sph::grid::GridSpec;
use crate::sph::kernels::SmoothingKernels;
use crate::sph::muller2003::COINCIDENT;
use crate::sph::pbf2013;
use bytemuck::{Pod, Zeroable};

/// `SimParams` of the fluid prelude: simulation constants (uniform).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct SimParamsGpu {
    pub domain_min: [f32; 3],
    pub h: f32,
    pub domain_max: [f32; 3],
    pub mass: f32,
    pub gravity: [f32; 3],
    pub rest_density: f32,
    pub dims: [u32; 3],
    pub num_cells: u32,
    pub inv_cell: f32,
    pub stiffness: f32,
    pub viscosity: f32,
    pub restitution: f32,
    pub poly6: f32,
    pub spiky_grad: f32,
    pub visc_lap: f32,
    pub h2: f32,
    pub open_mask: u32,
    pub courant: f32,
    pub sound_speed: f32,
    pub coincident: f32,
    pub negative_scale: f32,
    pub max_debt: f32,
    /// 0 [`Solver::Wcsph`], 1 [`Solver::Pbf`].
    pub solver: u32,
    pub pbf_eps: f32,
    pub scorr_k: f32,
    pub scorr_n: u32,
    pub scorr_inv: f32,
    pub xsph: f32,
    pub omega: f32,
    pub pbf_reach: f32,
    pub pbf_substeps: u32,
    pub wall_friction: f32,
    /// [`FluidParams::boundary_shift`] (m).
    pub boundary_shift: f32,
    /// [`pbf2013::correction_reach`] (m).
    pub pbf_cap_reach: f32,
    /// PBF: entries of each particle's neighbour list ([`pbf2013::list_len`]).
    pub list_len: u32,
    /// PBF: the lists' stride, the capacity, in chunks ([`pbf2013::list_word`]).
    pub list_stride: u32,
    /// PBF: [`PbfParams::max_speed`] (m/s; f32::MAX without one).
    pub pbf_max_speed: f32,
    /// Grid cells per cell size in x, k ([`FluidParams::grid_split`]).
    pub split_x: u32,
    /// k / cell size (1/m): the x coordinate's scale.
    pub inv_cell_x: f32,
    /// PBF: where the lists may pack ([`pbf2013::ListLayout`]), a particle packs its list
    /// where its candidates lie this close to it in the sorted order ([`pbf2013::LIST_REACH`];
    /// 0: never; [`pbf2013::list_entry`]).
    pub list_reach: u32,
}

impl SimParamsGpu {
    /// Packs validated parameters.
    pub fn new(p: &FluidParams) -> Self {
        let k = SmoothingKernels::new(p.h);
        // The grid's geometry as its CPU twin has it (the same cell for the same position).
        let grid = GridSpec::new(p);
        let dims = grid.dims;
        let (solver, s) = match p.solver {
            Solver::Wcsph => (0, PbfParams::default()),
            Solver::Pbf(s) => (1, s),
        };
        let dq = s.scorr_dq * p.h;
        Self {
            domain_min: p.domain.min.into(),
            h: p.h,
            domain_max: p.domain.max.into(),
            mass: p.particle_mass(),
            gravity: p.gravity.into(),
            rest_density: p.rest_density,
            dims,
            num_cells: dims[0] * dims[1] * dims[2],
            inv_cell: grid.inv_cell,
            stiffness: p.stiffness,
            viscosity: p.viscosity,
            restitution: p.wall_restitution,
            poly6: k.poly6,
            spiky_grad: k.spiky_grad,
            visc_lap: k.visc_lap,
            h2: p.h * p.h,
            open_mask: p.open.mask(),
            courant: p.courant,
            sound_speed: p.sound_speed(),
            coincident: COINCIDENT * p.h,
            negative_scale: p.negative_pressure_scale,
            max_debt: p.max_time_debt,
            solver,
            pbf_eps: pbf2013::epsilon(p, &s),
            scorr_k: s.scorr_k / pbf2013::rest_gradient_sum(p),
            scorr_n: s.scorr_n,
            scorr_inv: 1.0 / (p.h * p.h - dq * dq),
            xsph: s.xsph,
            omega: s.over_relaxation,
            pbf_reach: s.max_move * p.h,
            pbf_substeps: s.substeps.max(1),
            wall_friction: s.wall_friction,
            boundary_shift: p.boundary_shift(),
            pbf_cap_reach: pbf2013::correction_reach(p, &s),
            list_len: pbf2013::list_len(p),
            list_stride: p.capacity,
            pbf_max_speed: s.max_speed.unwrap_or(f32::MAX),
            split_x: grid.split_x,
            inv_cell_x: grid.inv_cell_x,
            list_reach: pbf2013::LIST_REACH,
        }
    }
}

/// How a step call picks its substeps' dt.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum StepMode {
    /// dt_sub from the stability limit, covering the frame's dt (and the carried debt).
    Adaptive = 0,
    /// Every substep takes the requested dt, with no stability limit (tests, benchmarks).
    Fixed = 1,
}

/// `FrameParams` of the fluid prelude: what one step call asks for (uniform).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, Default)]
pub struct FrameGpu {
    pub dt: f32,
    pub substeps: u32,
    pub serial: u32,
    /// A [`StepMode`].
    pub mode: u32,
}

/// `SimState` of the fluid prelude: counters and reductions kept on the GPU. `v_max`, `a_max`
/// and `penetration` are f32s (their bits atomic u32s on the GPU).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, Default, PartialEq)]
pub struct StateGpu {
    pub count: u32,
    pub pending: u32,
    pub removed_non_finite: u32,
    pub removed_escaped: u32,
    pub v_max: f32,
    pub a_max: f32,
    pub penetration: f32,
    pub substeps_left: u32,
    pub dt: f32,
    pub remaining: f32,
    pub v_max_prev: f32,
    pub a_max_prev: f32,
    pub serial: u32,
    pub substeps_lo: u32,
    pub substeps_hi: u32,
    pub drained_new: u32,
    pub emitted_lo: u32,
    pub emitted_hi: u32,
    pub drained_lo: u32,
    pub drained_hi: u32,
    pub paused: u32,
    pub v_cap: f32,
    /// PBF: the most neighbours within h (self excluded) a particle had in the frame.
    pub max_neighbours: u32,
    /// PBF: s_corr's weight this substep, (dt / nominal dt)^2 at most 1.
    pub scorr_scale: f32,
}

impl StateGpu {
    /// As the public statistics.
    pub fn stats(&self) -> crate::FluidStats {
        crate::FluidStats {
            alive: self.count.saturating_sub(self.pending),
            removed_non_finite: self.removed_non_finite,
            removed_escaped: self.removed_escaped,
            v_max: self.v_max,
            a_max: self.a_max,
            max_wall_penetration: self.penetration,
            last_dt: self.dt,
            substeps: ((self.substeps_hi as u64) << 32) | self.substeps_lo as u64,
            time_debt: self.remaining,
            emitted: ((self.emitted_hi as u64) << 32) | self.emitted_lo as u64,
            drained: (((self.drained_hi as u64) << 32) | self.drained_lo as u64)
                + self.drained_new as u64,
            faucets_paused: self.paused,
            max_neighbours: self.max_neighbours,
        }
    }
}

/// Byte offset of [`StateGpu::remaining`], for clearing the time debt in place.
pub(crate) const REMAINING_OFFSET: u64 = std::mem::offset_of!(StateGpu, remaining) as u64;

/// Every buffer of one fluid. Particle arrays are double-buffered: the grid pass moves
/// `[cur]` into `[1 - cur]` in cell order, and the two swap. Only the fluid's own passes bind
/// these directly; other modules go through [`FluidGroups`].
pub(crate) struct FluidBuffers {
    pub(crate) params: GpuArray<SimParamsGpu>,
    pub(crate) frame: GpuArray<FrameGpu>,
    pub(crate) state: GpuArray<StateGpu>,
    /// xyz position (m), w flag.
    pub(crate) pos: [GpuArray<[f32; 4]>; 2],
    /// xyz velocity (m/s).
    pub(crate) vel: [GpuArray<[f32; 4]>; 2],
    /// Stable particle ids.
    pub(crate) ids: [GpuArray<u32>; 2],
    /// Density (kg/m^3) in sorted order.
    pub(crate) density: GpuArray<f32>,
    /// Neighbour count (r < h, self included) in sorted order.
    pub(crate) neighbours: GpuArray<u32>,
    /// Acceleration (m/s^2) in sorted order (Müller 2003); under PBF the constraint terms of
    /// the current iteration: d C_i / d x_i (1/m) and sum_j |d C_i / d x_j|^2 (1/m^2).
    pub(crate) accel: GpuArray<[f32; 4]>,
    /// PBF: the substep's start positions before the grid (unsorted, m).
    pub(crate) scratch: GpuArray<[f32; 4]>,
    /// PBF: each particle's position x*_i (m) and, in w, its lambda_i of the current iteration
    /// (m^2, from `density` and `accel`), written by the density sweep, so that the
    /// correction takes a neighbour's position and multiplier in one load.
    pub(crate) pos_lambda: GpuArray<[f32; 4]>,
    /// PBF: each particle's raw velocity (x* - x) / dt (m/s) and its density (kg/m^3) as the
    /// substep's last correction left them, for the velocity update's neighbour loads, in
    /// half precision: (v_x, v_y) and (v_z, rho) packed two to a word (WGSL `pack2x16float`).
    pub(crate) raw: GpuArray<[u32; 2]>,
    /// PBF: each particle's neighbours within h at the substep's predicted positions (sorted
    /// indices, entry k of particle i at [`pbf2013::list_word`]; [`pbf2013::list_len`] entries
    /// each).
    pub(crate) list: GpuArray<u32>,
    /// PBF: the number of those neighbours (uncapped).
    pub(crate) list_count: GpuArray<u32>,
    /// Position before the last integrate (m): the start A of each particle's segment A -> B
    /// for the contact search.
    pub(crate) prev: GpuArray<[f32; 4]>,
    /// (cell, rank in cell) of each unsorted particle.
    pub(crate) cellrank: GpuArray<[u32; 2]>,
    /// Index before the scatter of each scattered particle (`grid_scatter.wgsl`).
    pub(crate) origin: GpuArray<u32>,
    /// Id of each scattered particle (`grid_scatter.wgsl`), the key of the rank's order.
    pub(crate) keys: GpuArray<u32>,
    /// Cell counts of the grid being built (num_cells + 1 entries), zero between builds: the
    /// scan into `cells` zeroes them.
    pub(crate) counts: GpuArray<u32>,
    /// Cell starts (num_cells + 1 entries): cell c holds sorted particles
    /// `cells[c]..cells[c + 1]`.
    pub(crate) cells: GpuArray<u32>,
}

impl FluidBuffers {
    /// Allocates for `p.capacity` particles.
    pub(crate) fn new(gpu: &Gpu, p: &FluidParams) -> Self {
        let cap = p.capacity as u64;
        let none = wgpu::BufferUsages::empty();
        let sp = SimParamsGpu::new(p);
        let vec4 = |l: &str| GpuArray::<[f32; 4]>::new(gpu, l, cap, none);
        // PBF's own arrays: a placeholder entry under WCSPH.
        let pbf_len = if matches!(p.solver, Solver::Pbf(_)) {
            cap
        } else {
            1
        };
        let state = StateGpu {
            a_max: p.gravity.length(),
            ..Default::default()
        };
        Self {
            params: GpuArray::from_slice(gpu, "params", &[sp], wgpu::BufferUsages::UNIFORM),
            frame: GpuArray::from_slice(
                gpu,
                "frame",
                &[FrameGpu::default()],
                wgpu::BufferUsages::UNIFORM,
            ),
            state: GpuArray::from_slice(gpu, "state", &[state], none),
            pos: [vec4("pos a"), vec4("pos b")],
            vel: [vec4("vel a"), vec4("vel b")],
            ids: [
                GpuArray::new(gpu, "ids a", cap, none),
                GpuArray::new(gpu, "ids b", cap, none),
            ],
            density: GpuArray::new(gpu, "density", cap, none),
            neighbours: GpuArray::new(gpu, "neighbours", cap, none),
            accel: vec4("accel"),
            prev: vec4("prev"),
            scratch: GpuArray::new(gpu, "scratch", pbf_len, none),
            pos_lambda: GpuArray::new(gpu, "positions and lambdas", pbf_len, none),
            raw: GpuArray::new(gpu, "raw velocities", pbf_len, none),
            list: GpuArray::new(gpu, "neighbour lists", list_entries(p).max(1), none),
            list_count: GpuArray::new(gpu, "neighbour counts", pbf_len, none),
            cellrank: GpuArray::new(gpu, "cellrank", cap, none),
            origin: GpuArray::new(gpu, "origin", cap, none),
            keys: GpuArray::new(gpu, "scattered ids", cap, none),
            counts: GpuArray::new(gpu, "cell counts", sp.num_cells as u64 + 1, none),
            cells: GpuArray::new(gpu, "cells", sp.num_cells as u64 + 1, none),
        }
    }

    /// Largest single binding (bytes), for the device-limit check.
    pub(crate) fn largest_binding(p: &FluidParams) -> u64 {
        let cap = p.capacity as u64 * 16;
        cap.max((p.grid_cells() + 1) * 4).max(list_entries(p) * 4)
    }
}

/// Words of the PBF neighbour lists, capacity x [`pbf2013::list_len`] (0 under WCSPH).
fn list_entries(p: &FluidParams) -> u64 {
    match p.solver {
        Solver::Pbf(_) => p.capacity as u64 * pbf2013::list_len(p) as u64,
        Solver::Wcsph => 0,
    }
}

/// The fluid's group 0 for passes of other modules, at both parities:
/// - **read** (`shaders/fluid/view.wgsl`, read-only): params, cell starts, positions,
///   densities; for passes that only look (the surface);
/// - **access** (`shaders/fluid/access.wgsl`, read-write): params, state, cell starts,
///   positions, velocities, previous positions, densities, accelerations (PBF: constraint
///   terms), lambda (PBF); for passes that act on the particles inside a substep (the
///   coupling).
pub struct FluidGroups {
    read_layout: GroupLayout,
    access_layout: GroupLayout,
    read: [wgpu::BindGroup; 2],
    access: [wgpu::BindGroup; 2],
}

impl FluidGroups {
    pub(crate) fn new(gpu: &Gpu, b: &FluidBuffers) -> Self {
        let read_layout = GroupLayout::new(
            gpu,
            "fluid view",
            &[
                Slot::uniform::<SimParamsGpu>(),
                Slot::read::<u32>(),
                Slot::read::<[f32; 4]>(),
                Slot::read::<f32>(),
            ],
        );
        let v4 = Slot::read_write::<[f32; 4]>();
        let access_layout = GroupLayout::new(
            gpu,
            "fluid access",
            &[
                Slot::uniform::<SimParamsGpu>(),
                Slot::read_write::<StateGpu>(),
                Slot::read_write::<u32>(),
                v4,
                v4,
                v4,
                Slot::read_write::<f32>(),
                v4,
                v4,
            ],
        );
        let read = [0, 1].map(|c| {
            read_layout.bind_buffers(
                gpu,
                &[
                    b.params.raw(),
                    b.cells.raw(),
                    b.pos[c].raw(),
                    b.density.raw(),
                ],
            )
        });
        let access = [0, 1].map(|c| {
            access_layout.bind_buffers(
                gpu,
                &[
                    b.params.raw(),
                    b.state.raw(),
                    b.cells.raw(),
                    b.pos[c].raw(),
                    b.vel[c].raw(),
                    b.prev.raw(),
                    b.density.raw(),
                    b.accel.raw(),
                    b.pos_lambda.raw(),
                ],
            )
        });
        Self {
            read_layout,
            access_layout,
            read,
            access,
        }
    }

    /// The read-only layout.
    pub fn read_layout(&self) -> &GroupLayout {
        &self.read_layout
    }

    /// The read-write layout.
    pub fn access_layout(&self) -> &GroupLayout {
        &self.access_layout
    }

    /// The read-only group over particle array `cur`.
    pub(crate) fn read(&self, cur: usize) -> &wgpu::BindGroup {
        &self.read[cur]
    }

    /// The read-write group over particle array `cur`.
    pub(crate) fn access(&self, cur: usize) -> &wgpu::BindGroup {
        &self.access[cur]
    }
}
