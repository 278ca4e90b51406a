//! Macklin and Müller 2013, "Position Based Fluids": the CPU reference of the position-based
//! incompressible solver (the GPU passes are to follow it stage by stage). All arrays are in
//! grid-sorted order (see [`NeighbourGrid`]); positions are the predicted x* of the substep.
//!
//! Per substep of dt:
//! - predict: v* = v + dt a_ext, x* = x + dt v*;
//! - per iteration, on x*:
//!   - density rho_i = sum_j m W_poly6(|x_i - x_j|, h) + rho_walls(x_i) (kg/m^3), constraint
//!     C_i = max(rho_i / rho0 - 1, 0): unilateral, as most implementations make it. The
//!     paper's bilateral C pulls a free-surface particle (rho < rho0, few neighbours, so a
//!     small denominator) into its neighbours with a huge lambda: a block of water flew apart
//!     by 0.3 m in one iteration in the test;
//!   - gradients: d C_i / d x_j = -(m / rho0) grad W_spiky(x_i - x_j) for j != i,
//!     d C_i / d x_i = (m / rho0) sum_j grad W_spiky(x_i - x_j) - sum_walls Phi'(d) n (1/m);
//!   - lambda_i = -C_i / (sum_k |d C_i / d x_k|^2 + epsilon) (m^2);
//!   - dx_i = (m / rho0) sum_j (lambda_i + lambda_j + s_corr) grad W_spiky(x_i - x_j) -
//!     lambda_i sum_walls Phi'(d) n (m), with the tensile term s_corr = -k (W_poly6(r) /
//!     W_poly6(dq))^n / S0 (m^2, as lambda), S0 = [`rest_gradient_sum`]: the paper's k is
//!     relative to a unit constraint violation;
//! - v = (x* - x) / dt, then XSPH: v_i += c sum_j (m / rho_j) (v_j - v_i) W_poly6(r).
//!
//! The closed walls count as the virtual fluid they are for the Müller 2003 model
//! ([`super::walls`]), so particles next to a wall are not pulled into it.

use super::grid::NeighbourGrid;
use super::kernels::SmoothingKernels;
use super::muller2003::{COINCIDENT, COINCIDENT_DIR};
use super::walls::{boundary_slope, wall_density};
use crate::error::Result;
use crate::params::{FluidParams, in_range};
use glam::Vec3;

mod velocity;
pub use velocity::{capped_velocities, clamp_speed, half_raw, velocities, xsph};

/// Settings of the position-based solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PbfParams {
    /// Substeps per frame at least; the speed rule raises it ([`substeps_for`]).
    pub substeps: u32,
    /// Constraint iterations per substep.
    pub iterations: u32,
    /// Speed rule: the fastest particle with a neighbour within h moves at most this fraction
    /// of h in one substep (0.01..=2; a lone drop in flight has no constraint a long move
    /// could break, and is left out: in the 1M benchmark pool one lone drop at 11 m/s,
    /// thrown off a wall, held every frame of its traced flight at 5 substeps, `BENCHMARKS.md`
    /// run 38b). Neighbours are found at the predicted positions and the contact search
    /// follows each particle's whole segment, so a move of h loses neither; what a longer
    /// move costs is compression in fast water (the frame benchmark's density error). The
    /// speed the corrections may add is capped apart ([`correction_reach`]).
    pub max_move: f32,
    /// Relaxation epsilon of lambda, as a fraction of sum_k |dC/dx_k|^2 of a particle in a
    /// full neighbourhood at rest ([`rest_gradient_sum`]); Macklin and Müller's epsilon is
    /// about 0.01 of it.
    pub relaxation: f32,
    /// Tensile-instability term s_corr = -k (W(r) / W(dq))^n: k, at the nominal substep; in
    /// a substep the speed rule shortened it is weighed by [`scorr_scale`] (dt / nominal)^2.
    pub scorr_k: f32,
    /// Its exponent n.
    pub scorr_n: u32,
    /// Its reference distance dq as a fraction of h.
    pub scorr_dq: f32,
    /// XSPH viscosity c (dimensionless, about 0.01).
    pub xsph: f32,
    /// Over-relaxation omega of the Jacobi correction: each iteration moves a particle by
    /// omega dx (1 is the paper's; up to about 1.5 converges faster and stays stable).
    pub over_relaxation: f32,
    /// Friction rate k of the closed domain walls (1/s): within h of a wall the velocity along
    /// it loses k Phi(d) dt a substep ([`crate::sph::walls::wall_friction`]). 0 is free slip;
    /// the default is calibrated so that a dam break's surge front follows Koshizuka and Oka
    /// (1996) and Martin and Moyce (1952) within 10 % (`tests/dam_break.rs`).
    pub wall_friction: f32,
    /// How far in front of the fixed boundaries' faces (the closed walls, the ground) their
    /// virtual fluid begins, as a fraction of the spacing: their terms are taken at d - shift
    /// ([`crate::sph::walls::boundary_fraction`]). 0 (the default) puts it at the face, where
    /// the first layer of a settled, disordered packing sinks about 0.05 s into each face: a
    /// column 4 spacings wide and 30 deep stands 3.1 % short of its volume at rest density
    /// (8 wide: 2.2 %). 0.035 holds it within 1 % (0.23 % short;
    /// `tests/pbf_column.rs`), but the walls' friction is calibrated at 0: with 0.035 a
    /// quasi-2D dam break 4 particles deep runs 12 % ahead of Martin and Moyce early on, and
    /// the 18 /s that brings it back within 10 % unsettles a floating box (README, model and
    /// limits). Moving bodies' faces have their own, [`PbfParams::body_shift`].
    pub boundary_shift: f32,
    /// How far behind a moving body's faces its virtual fluid begins, as a fraction of the
    /// spacing (0..=1): its terms are taken at d + shift (`coupling::support::body_terms`), so
    /// that the water meets the face itself. 0.25 (the default) floats the 500 kg/m^3 box of
    /// `tests/buoyancy.rs` at 0.053 m against Archimedes' 0.05 and its 800 kg/m^3 ball
    /// within 0.014 m of its draft (before the contacts' water carried its share of a body's
    /// weight, 0.5 floated the box 0.006 m deeper than 0.25, and 0.25 the ball 0.005 m
    /// shallower than 0.5).
    pub body_shift: f32,
    /// Speed limit (m/s; 0.01..=1e4): each substep's final velocity is clamped to |v| <=
    /// max_speed ([`clamp_speed`], last in `pbf_velocity.wgsl`). The default,
    /// [`DEFAULT_MAX_SPEED`], is a guard far above what game water reaches (the benchmark
    /// pools' fastest spray: 4-15 m/s), so it leaves such water bit for bit as it is; `None`
    /// leaves the water free. With a limit the speed rule never asks for more than
    /// [`substeps_for`]`(max_speed, ..)` substeps a frame: a bound on what a frame costs where
    /// spray is fast (a tall column's collapse, a body dropped from high), at the price of
    /// spray slower than ballistic (FleX's `maxSpeed` does the same).
    pub max_speed: Option<f32>,
}

/// Default [`PbfParams::max_speed`] (m/s): a guard against a runaway, not a look. Without it
/// the 262k coupled benchmark pool (100 boxes squeezing water, no limit) blew up on an H200
/// when `max_move` went from 1 to 0.999 (v_max 25 000 m/s, density error 21 %); with 50 (or
/// 20) m/s the same run stayed sound, fastest particle 12.9 m/s (BENCHMARKS run 27).
pub const DEFAULT_MAX_SPEED: f32 = 50.0;

/// Default [`PbfParams::wall_friction`] (1/s).
pub const WALL_FRICTION: f32 = 12.0;

impl Default for PbfParams {
    fn default() -> Self {
        Self {
            substeps: 3,
            iterations: 3,
            max_move: 1.0,
            relaxation: 0.01,
            scorr_k: 0.1,
            scorr_n: 4,
            scorr_dq: 0.2,
            xsph: 0.01,
            over_relaxation: 1.0,
            wall_friction: WALL_FRICTION,
            boundary_shift: 0.0,
            body_shift: 0.25,
            max_speed: Some(DEFAULT_MAX_SPEED),
        }
    }
}

impl PbfParams {
    /// Checks the fields.
    pub fn validate(&self) -> Result<()> {
        in_range("pbf.substeps", self.substeps as f32, 1.0, 256.0)?;
        in_range("pbf.iterations", self.iterations as f32, 1.0, 64.0)?;
        in_range("pbf.max_move", self.max_move, 0.01, 2.0)?;
        in_range("pbf.relaxation", self.relaxation, 1e-6, 10.0)?;
        in_range("pbf.scorr_k", self.scorr_k, 0.0, 1.0)?;
        in_range("pbf.scorr_n", self.scorr_n as f32, 1.0, 8.0)?;
        in_range("pbf.scorr_dq", self.scorr_dq, 0.01, 0.9)?;
        in_range("pbf.xsph", self.xsph, 0.0, 1.0)?;
        in_range("pbf.over_relaxation", self.over_relaxation, 0.1, 2.0)?;
        in_range("pbf.boundary_shift", self.boundary_shift, 0.0, 0.5)?;
        in_range("pbf.body_shift", self.body_shift, 0.0, 1.0)?;
        if let Some(v) = self.max_speed {
            in_range("pbf.max_speed", v, 0.01, 1.0e4)?;
        }
        in_range("pbf.wall_friction", self.wall_friction, 0.0, 1.0e4)
    }
}

/// Most a substep's position corrections may move a particle, min(max_move, 0.5) h (m): the
/// part of a particle's velocity the corrections add is capped at this over the frame's
/// nominal substep (`pbf_velocity.wgsl`, [`capped_velocities`]), so that a correction that
/// does not shrink with the substep (a contact pushing water into water) does not turn into
/// speed. Half a kernel radius whatever the speed rule allows: that is the cap the contacts,
/// the faucet scenes and the floating bodies were tested with before the speed rule was
/// loosened to `max_move` 1 (a longer cap is untested).
pub fn correction_reach(p: &FluidParams, s: &PbfParams) -> f32 {
    s.max_move.min(CORRECTION_REACH) * p.h
}

/// [`correction_reach`]'s bound, a fraction of h.
pub const CORRECTION_REACH: f32 = 0.5;

/// The neighbour lists' chunks are 2^list_shift entries: 4 (shift 2) from
/// [`crate::fluid::SPLIT_BELOW`] particles of capacity, where the listing's scattered writes
/// cost the most (1M: 6 % off the frame, `BENCHMARKS.md` run 36), 1 below (62k: 2 % more with
/// chunks of 4, the readers' lines spread).
pub fn list_shift(p: &FluidParams) -> u32 {
    if p.capacity >= crate::fluid::SPLIT_BELOW {
        2
    } else {
        0
    }
}

/// The word of entry k of particle i in the neighbour lists of `stride` (the capacity)
/// particles in chunks of c = 2^shift entries: chunk k / c of particle i at
/// ((k / c) stride + i) c, entry k within it (WGSL `list_word`).
pub fn list_word(i: usize, k: usize, stride: usize, shift: u32) -> usize {
    let c = 1usize << shift;
    ((k / c) * stride + i) * c + k % c
}

/// Flag of a list's count word (`list_count`): its entries are packed two to a word, as
/// j - i in 16 bits (WGSL `LIST_PACKED`).
pub const LIST_PACKED: u32 = 1 << 31;

/// A particle packs its list where every candidate of its listing (the cells from
/// (x - k, y - 1, z - 1) to (x + k, y + 1, z + 1) about its own) lies within this of its index
/// in the sorted order: j - i then fits 16 bits.
pub const LIST_REACH: u32 = 1 << 15;

/// Capacity from which the lists may pack: below it they fit the H100's L2 and the packing's
/// arithmetic costs more than its bytes save (62k packed: 4-5 % slower), past it packing saves
/// 8 % of a 262k frame and 5 % of a 1M one (`BENCHMARKS.md` run 53).
pub const PACK_FROM: u32 = 1 << 17;

/// How the neighbour lists are laid out, compiled into the passes that read or write them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ListLayout {
    /// Chunks of 2^shift words ([`list_shift`], [`list_word`]).
    pub shift: u32,
    /// Whether a particle's list may pack ([`PACK_FROM`] particles of capacity and more;
    /// [`LIST_PACKED`]).
    pub pack: bool,
}

impl ListLayout {
    /// The layout of a fluid's lists, from its capacity.
    pub fn new(p: &FluidParams) -> Self {
        Self {
            shift: list_shift(p),
            pack: p.capacity >= PACK_FROM,
        }
    }
}

/// Whether sorted particle i at x packs its list: every candidate of its listing
/// ([`NeighbourGrid::candidate_range`]) within `reach` of it (WGSL `list_packs`).
pub fn list_packs(grid: &NeighbourGrid, i: usize, x: Vec3, reach: u32) -> bool {
    let (lo, hi) = grid.candidate_range(x);
    (i as u32).wrapping_sub(lo) <= reach && hi.wrapping_sub(i as u32) <= reach
}

/// The neighbours a list's count word names (WGSL `list_total`).
pub fn list_total(count: u32) -> u32 {
    count & !LIST_PACKED
}

/// Entry k of particle i's list from the lists' words and its count word: j in word k, or
/// packed, j - i in the low (k even) or high (k odd) 16 bits of word k / 2 (WGSL
/// `packed_pair`; words placed by [`list_word`]).
pub fn list_entry(
    words: &[u32],
    i: usize,
    k: usize,
    count: u32,
    stride: usize,
    shift: u32,
) -> usize {
    if count & LIST_PACKED == 0 {
        return words[list_word(i, k, stride, shift)] as usize;
    }
    let w = words[list_word(i, k / 2, stride, shift)];
    let half = if k % 2 == 1 { w >> 16 } else { w & 0xffff } as u16 as i16;
    (i as i64 + half as i64) as usize
}

/// Entries of each particle's neighbour list: twice the neighbours a particle has within h
/// at rest, rounded up to a multiple of 4, whole chunks ([`list_shift`]) (68 at h = 2 s: 272 bytes a particle). At rest
/// means the larger of a cubic lattice's count and (4/3) pi h^3 / a^3 (about 34 at h = 2 s),
/// at the pitch a = min(s, (m / rho0)^(1/3)) (the spawn spacing, or the one at which the
/// particles' mass gives rho0). A particle with more neighbours than this (water squeezed to
/// twice its rest density, which the density constraint does not let stand) keeps the first
/// ones in grid order and leaves the rest out of its sums; [`crate::FluidStats::max_neighbours`]
/// reports the most any particle had.
pub fn list_len(p: &FluidParams) -> u32 {
    let a = p.spacing.min((p.particle_mass() / p.rest_density).cbrt());
    let ratio = (p.h / a) as f64;
    let ball = 4.0 / 3.0 * std::f64::consts::PI * ratio.powi(3);
    let n = ratio.ceil().min(64.0) as i32;
    let mut lattice = 0u64;
    for x in -n..=n {
        for y in -n..=n {
            for z in -n..=n {
                let r2 = (x * x + y * y + z * z) as f64;
                lattice += (r2 > 0.0 && r2 < ratio * ratio) as u64;
            }
        }
    }
    let rest = ball.max(lattice as f64);
    ((2.0 * rest / 4.0).ceil().clamp(2.0, 1.0e8) as u32) * 4
}

/// The neighbour lists the substep's passes read (written by `pbf_density.wgsl`'s listing
/// sweep): for every particle of `sorted` (positions in grid order), the sorted indices j != i
/// with |x_i - x_j| < h, in
/// the grid's visiting order ([`NeighbourGrid::for_each_neighbour`]). Uncapped: the GPU keeps
/// the first [`list_len`].
pub fn neighbour_lists(grid: &NeighbourGrid, sorted: &[Vec3], p: &FluidParams) -> Vec<Vec<u32>> {
    let h2 = p.h * p.h;
    sorted
        .iter()
        .enumerate()
        .map(|(i, &xi)| {
            let mut l = Vec::new();
            grid.for_each_neighbour(sorted, xi, h2, |j, _, _| {
                if j != i {
                    l.push(j as u32);
                }
            });
            l
        })
        .collect()
}

/// Substeps of a frame of `dt` seconds (s) when the fastest particle with a neighbour within
/// h moves at `v_max` (m/s; `FluidStats::v_max` under PBF):
/// at least `s.substeps`, and enough that (v_max + |g| dt) dt_sub <= max_move h; at most
/// `max_substeps`.
pub fn substeps_for(v_max: f32, dt: f32, p: &FluidParams, s: &PbfParams) -> u32 {
    let v = v_max.max(0.0) + p.gravity.length() * dt;
    let need = (v * dt / (s.max_move * p.h)).ceil();
    let need = if need.is_finite() {
        need as u32
    } else {
        u32::MAX
    };
    need.max(s.substeps).min(p.max_substeps)
}

/// sum_k |d C_i / d x_k|^2 (1/m^2) of a particle inside a rest lattice of the fluid's spacing:
/// the scale of lambda's denominator, which `relaxation` is relative to.
pub fn rest_gradient_sum(p: &FluidParams) -> f32 {
    let k = SmoothingKernels::new(p.h);
    let scale = p.particle_mass() / p.rest_density;
    let n = (p.h / p.spacing).ceil() as i32;
    let (mut own, mut others) = (Vec3::ZERO, 0.0f32);
    for x in -n..=n {
        for y in -n..=n {
            for z in -n..=n {
                let d = Vec3::new(x as f32, y as f32, z as f32) * p.spacing;
                let r = d.length();
                if r > 0.0 && r < p.h {
                    let g = scale * k.spiky_dr(r) * d / r;
                    own += g;
                    others += g.length_squared();
                }
            }
        }
    }
    own.length_squared() + others
}

/// x* = x + dt (v + dt a) and v* = v + dt a, for every particle (`a` the external
/// acceleration: gravity and the coupling's).
pub fn predict(pos: &[Vec3], vel: &[Vec3], a: Vec3, dt: f32) -> (Vec<Vec3>, Vec<Vec3>) {
    pos.iter()
        .zip(vel)
        .map(|(&x, &v)| {
            let v = v + dt * a;
            (x + dt * v, v)
        })
        .unzip()
}

/// -sum_walls Phi'(d) n at `x`: d C / d x of the closed walls' virtual fluid (1/m).
fn wall_gradient(x: Vec3, p: &FluidParams) -> Vec3 {
    let open = p.open.mask();
    let mut g = Vec3::ZERO;
    for a in 0..3 {
        let mut n = Vec3::ZERO;
        n[a] = 1.0;
        if open & (1 << (2 * a)) == 0 {
            g -= boundary_slope(x[a] - p.domain.min[a], p) * n;
        }
        if open & (1 << (2 * a + 1)) == 0 {
            g += boundary_slope(p.domain.max[a] - x[a], p) * n;
        }
    }
    g
}

/// The unit direction from j to i: (x_i - x_j) / r, or +-[`COINCIDENT_DIR`] by sorted order
/// when the two (nearly) coincide, as the Müller 2003 forces take it.
fn pair_dir(i: usize, j: usize, d: Vec3, r: f32, p: &FluidParams) -> Vec3 {
    if r > COINCIDENT * p.h {
        d / r
    } else if i > j {
        COINCIDENT_DIR
    } else {
        -COINCIDENT_DIR
    }
}

/// What one particle's density constraint needs, from one sweep over its neighbours.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ConstraintTerms {
    /// rho_i (kg/m^3), walls (and solids, on the GPU) included.
    pub rho: f32,
    /// d C_i / d x_i (1/m): the neighbours' (m / rho0) sum_j grad W_spiky plus the walls'
    /// (and solids') gradient.
    pub grad: Vec3,
    /// sum_j |d C_i / d x_j|^2 over the neighbours j != i (1/m^2).
    pub others: f32,
    /// Neighbours within h, i included.
    pub neighbours: u32,
}

impl ConstraintTerms {
    /// lambda_i = -C_i / (|grad|^2 + others + epsilon) (m^2), C_i = max(rho_i / rho0 - 1, 0).
    pub fn lambda(&self, rest_density: f32, epsilon: f32) -> f32 {
        let c = (self.rho / rest_density - 1.0).max(0.0);
        -c / (self.grad.length_squared() + self.others + epsilon)
    }
}

/// Relaxation epsilon of lambda's denominator (1/m^2).
pub fn epsilon(p: &FluidParams, s: &PbfParams) -> f32 {
    s.relaxation * rest_gradient_sum(p)
}

/// Density and constraint gradients of every particle at the positions `pos`, over the pairs
/// of `lists` ([`neighbour_lists`], on the GPU the substep's) still within h; the particle
/// itself first.
pub fn constraint_terms(lists: &[Vec<u32>], pos: &[Vec3], p: &FluidParams) -> Vec<ConstraintTerms> {
    let k = SmoothingKernels::new(p.h);
    let (m, h2) = (p.particle_mass(), p.h * p.h);
    let scale = m / p.rest_density;
    pos.iter()
        .enumerate()
        .map(|(i, &xi)| {
            let mut t = ConstraintTerms {
                rho: m * k.poly6(0.0),
                neighbours: 1,
                ..Default::default()
            };
            for &j in &lists[i] {
                let j = j as usize;
                let d = xi - pos[j];
                let r2 = d.length_squared();
                if r2 < h2 {
                    t.rho += m * k.poly6(r2);
                    t.neighbours += 1;
                    let r = r2.sqrt();
                    let g = scale * k.spiky_dr(r) * pair_dir(i, j, d, r, p);
                    t.grad += g;
                    t.others += g.length_squared();
                }
            }
            t.rho += wall_density(xi, p);
            t.grad += wall_gradient(xi, p);
            t
        })
        .collect()
}

/// Density (kg/m^3) and lambda (m^2) of every particle at the positions `pos`, over `lists`.
pub fn lambdas(
    lists: &[Vec<u32>],
    pos: &[Vec3],
    p: &FluidParams,
    s: &PbfParams,
) -> (Vec<f32>, Vec<f32>) {
    let eps = epsilon(p, s);
    constraint_terms(lists, pos, p)
        .iter()
        .map(|t| (t.rho, t.lambda(p.rest_density, eps)))
        .unzip()
}

/// Position correction dx_i (m) of every particle from the lambdas:
/// omega ((m / rho0) sum_j (lambda_i + lambda_j + w s_corr) grad W_spiky + lambda_i g_b), where
/// the boundary's gradient g_b is what `terms.grad` holds beyond the neighbours' own sum (the
/// walls', and on the GPU the solids'); over the pairs of `lists` still within h. `w` is the
/// substep's [`scorr_scale`] (1 at the nominal substep).
pub fn corrections(
    lists: &[Vec<u32>],
    pos: &[Vec3],
    terms: &[ConstraintTerms],
    p: &FluidParams,
    s: &PbfParams,
    w: f32,
) -> Vec<Vec3> {
    let k = SmoothingKernels::new(p.h);
    let h2 = p.h * p.h;
    let scale = p.particle_mass() / p.rest_density;
    let eps = epsilon(p, s);
    let lambda: Vec<f32> = terms
        .iter()
        .map(|t| t.lambda(p.rest_density, eps))
        .collect();
    let dq = s.scorr_dq * p.h;
    let inv_dq = 1.0 / (h2 - dq * dq);
    let unit = s.scorr_k * w / rest_gradient_sum(p);
    pos.iter()
        .enumerate()
        .map(|(i, &xi)| {
            let (mut dx, mut own) = (Vec3::ZERO, Vec3::ZERO);
            for &j in &lists[i] {
                let j = j as usize;
                let d = xi - pos[j];
                let r2 = d.length_squared();
                if r2 >= h2 {
                    continue;
                }
                let r = r2.sqrt();
                let g = scale * k.spiky_dr(r) * pair_dir(i, j, d, r, p);
                let ratio = ((h2 - r2) * inv_dq).powi(3);
                let scorr = -unit * ratio.powi(s.scorr_n as i32);
                dx += (lambda[i] + lambda[j] + scorr) * g;
                own += g;
            }
            s.over_relaxation * (dx + lambda[i] * (terms[i].grad - own))
        })
        .collect()
}

/// The weight of s_corr in a substep of `dt` seconds when the frame's nominal substep is
/// `nominal` (s): min(dt / nominal, 1)^2 (`plan.wgsl`'s `state.scorr_scale`). s_corr moves a
/// particle by the same distance every iteration whatever the substep's length, so as a
/// pressure it acts as (that distance) / dt^2: in a substep the speed rule shortened it would
/// push dt^-2 harder than at the nominal substep it was tuned at (a resting pool whose
/// substeps the rule raised 4-8x boiled at 6x the velocity noise, and the noise raised the
/// substeps further). Weighed so, it stays the same pressure.
pub fn scorr_scale(dt: f32, nominal: f32) -> f32 {
    let short = (dt / nominal).min(1.0);
    short * short
}

/// `x` moved back inside the closed faces of the domain (m).
pub fn clamp_to_walls(x: Vec3, p: &FluidParams) -> Vec3 {
    let open = p.open.mask();
    let mut y = x;
    for a in 0..3 {
        if open & (1 << (2 * a)) == 0 {
            y[a] = y[a].max(p.domain.min[a]);
        }
        if open & (1 << (2 * a + 1)) == 0 {
            y[a] = y[a].min(p.domain.max[a]);
        }
    }
    y
}
