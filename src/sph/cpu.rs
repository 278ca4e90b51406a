//! The whole solver on the CPU: reference for the tests and a fallback without a GPU.
//! Same stages and the same substep rule as [`crate::GpuFluid`].

use super::grid::{GridSpec, NeighbourGrid};
use super::muller2003::{self, flag};
use super::timestep::{substep_limit, substeps_for};
use crate::error::{CascataError, Result};
use crate::params::{FluidParams, validate_dt};
use crate::particles::{FluidStats, Particles, block_positions, check_spawn};
use glam::Vec3;

/// CPU SPH solver (Müller 2003).
#[derive(Debug, Clone)]
pub struct CpuFluid {
    params: FluidParams,
    spec: GridSpec,
    pos: Vec<Vec3>,
    vel: Vec<Vec3>,
    ids: Vec<u32>,
    flags: Vec<f32>,
    density: Vec<f32>,
    next_id: u32,
    stats: FluidStats,
}

impl CpuFluid {
    /// Validates `params` and creates an empty fluid. The whole-solver twin is of the Müller
    /// 2003 model only: `Solver::Pbf` is [`CascataError::Unsupported`] (its passes' CPU twins
    /// are the functions of [`crate::sph::pbf2013`]).
    pub fn new(params: FluidParams) -> Result<Self> {
        params.validate()?;
        if let crate::params::Solver::Pbf(_) = params.solver {
            return Err(CascataError::Unsupported {
                what: "Solver::Pbf",
                by: "CpuFluid",
            });
        }
        Ok(Self {
            spec: GridSpec::new(&params),
            params,
            pos: Vec::new(),
            vel: Vec::new(),
            ids: Vec::new(),
            flags: Vec::new(),
            density: Vec::new(),
            next_id: 0,
            stats: FluidStats {
                a_max: params.gravity.length(),
                ..Default::default()
            },
        })
    }

    /// Parameters.
    pub fn params(&self) -> &FluidParams {
        &self.params
    }

    /// Spawns particles with the given velocities; returns the first new id.
    pub fn spawn(&mut self, positions: &[Vec3], velocities: &[Vec3]) -> Result<u32> {
        check_spawn(&self.params, positions, velocities)?;
        let alive = self.pos.len() as u64;
        let free = self.params.capacity as u64 - alive;
        if positions.len() as u64 > free {
            return Err(CascataError::CapacityExceeded {
                requested: positions.len() as u64,
                available: free,
            });
        }
        let first = self.next_id;
        for (x, v) in positions.iter().zip(velocities) {
            self.pos.push(*x);
            self.vel.push(*v);
            self.ids.push(self.next_id);
            self.flags.push(flag::ALIVE);
            self.density.push(0.0);
            self.next_id += 1;
        }
        self.stats.alive = self.pos.len() as u32;
        Ok(first)
    }

    /// Spawns a block of `counts` particles at rest spacing from corner `min`.
    pub fn spawn_block(&mut self, min: Vec3, counts: [u32; 3]) -> Result<u32> {
        let pos = block_positions(min, counts, self.params.spacing);
        let vel = vec![Vec3::ZERO; pos.len()];
        self.spawn(&pos, &vel)
    }

    /// Advances by `dt` seconds in adaptive substeps (see [`substep_limit`]).
    pub fn step(&mut self, dt: f32) -> Result<()> {
        validate_dt(dt)?;
        let mut remaining = dt + self.stats.time_debt.min(self.params.max_time_debt);
        self.stats.max_wall_penetration = 0.0;
        let n = substeps_for(
            remaining,
            substep_limit(&self.params, self.stats.v_max, self.stats.a_max),
            self.params.max_substeps,
        );
        for k in 0..n {
            let limit = substep_limit(&self.params, self.stats.v_max, self.stats.a_max);
            let h = limit.min(remaining / (n - k) as f32);
            remaining -= h;
            self.substep(h);
        }
        self.stats.time_debt = remaining.max(0.0);
        Ok(())
    }

    /// Advances exactly one substep of `dt` seconds, with no stability limit.
    pub fn step_fixed(&mut self, dt: f32) -> Result<()> {
        validate_dt(dt)?;
        self.stats.max_wall_penetration = 0.0;
        self.substep(dt);
        Ok(())
    }

    fn substep(&mut self, dt: f32) {
        self.remove_flagged();
        let grid = self.build_grid();
        let (rho, _) = muller2003::density(&grid, &self.pos, &self.params);
        let (acc, _) = muller2003::accelerations(&grid, &self.pos, &self.vel, &rho, &self.params);
        self.stats.a_max = acc.iter().map(|a| a.length()).fold(0.0, f32::max);
        let rep = muller2003::integrate(
            &mut self.pos,
            &mut self.vel,
            &mut self.flags,
            &acc,
            dt,
            &self.params,
        );
        self.density = rho;
        self.stats.v_max = rep.v_max;
        self.stats.max_wall_penetration = self.stats.max_wall_penetration.max(rep.max_penetration);
        self.stats.removed_escaped += rep.escaped;
        self.stats.removed_non_finite += rep.non_finite;
        self.stats.alive = self.flags.iter().filter(|&&f| f == flag::ALIVE).count() as u32;
        self.stats.last_dt = dt;
        self.stats.substeps += 1;
    }

    /// Quarantine and open-side removal, before the grid build.
    fn remove_flagged(&mut self) {
        let mut k = 0;
        for i in 0..self.pos.len() {
            let mut f = self.flags[i];
            if f == flag::ALIVE && !(self.pos[i].is_finite() && self.vel[i].is_finite()) {
                f = flag::NON_FINITE;
                self.stats.removed_non_finite += 1;
            }
            if f == flag::ALIVE {
                self.pos[k] = self.pos[i];
                self.vel[k] = self.vel[i];
                self.ids[k] = self.ids[i];
                self.density[k] = self.density[i];
                self.flags[k] = flag::ALIVE;
                k += 1;
            }
        }
        for v in [&mut self.pos, &mut self.vel] {
            v.truncate(k);
        }
        self.ids.truncate(k);
        self.density.truncate(k);
        self.flags.truncate(k);
    }

    fn build_grid(&mut self) -> NeighbourGrid {
        let grid = NeighbourGrid::build(self.spec, &self.pos);
        let o = &grid.order;
        self.pos = o.iter().map(|&i| self.pos[i as usize]).collect();
        self.vel = o.iter().map(|&i| self.vel[i as usize]).collect();
        self.ids = o.iter().map(|&i| self.ids[i as usize]).collect();
        self.density = o.iter().map(|&i| self.density[i as usize]).collect();
        grid
    }

    /// Alive particles, sorted by id.
    pub fn particles(&self) -> Particles {
        let mut p = Particles::default();
        for i in 0..self.pos.len() {
            if self.flags[i] == flag::ALIVE {
                p.ids.push(self.ids[i]);
                p.positions.push(self.pos[i]);
                p.velocities.push(self.vel[i]);
                p.densities.push(self.density[i]);
            }
        }
        p.sort_by_id();
        p
    }

    /// Drops the simulated time carried into the next step (as
    /// [`crate::GpuFluid::clear_time_debt`]).
    pub fn clear_time_debt(&mut self) {
        self.stats.time_debt = 0.0;
    }

    /// Counters and reductions.
    pub fn stats(&self) -> FluidStats {
        self.stats
    }

    /// Test hook: makes the particle with `id` non-finite. Returns false if no such particle.
    #[doc(hidden)]
    pub fn poison_particle(&mut self, id: u32) -> bool {
        match self.ids.iter().position(|&i| i == id) {
            Some(i) => {
                self.vel[i] = Vec3::NAN;
                true
            }
            None => false,
        }
    }
}
