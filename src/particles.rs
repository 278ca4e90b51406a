//! Particle read-backs, spawning helpers and statistics shared by the GPU and CPU solvers.

use crate::params::FluidParams;
use glam::Vec3;

/// Particle state read back to the CPU, sorted by stable id.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Particles {
    /// Stable ids (ascending).
    pub ids: Vec<u32>,
    /// Positions (m).
    pub positions: Vec<Vec3>,
    /// Velocities (m/s).
    pub velocities: Vec<Vec3>,
    /// Densities (kg/m^3) from the last density pass; 0 for particles spawned since.
    pub densities: Vec<f32>,
}

impl Particles {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.ids.len()
    }
    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }
    /// Kinetic energy sum 1/2 m |v|^2 (J).
    pub fn kinetic_energy(&self, mass: f32) -> f64 {
        self.velocities
            .iter()
            .map(|v| 0.5 * mass as f64 * v.length_squared() as f64)
            .sum()
    }
    /// Largest speed (m/s).
    pub fn max_speed(&self) -> f32 {
        self.velocities
            .iter()
            .map(|v| v.length())
            .fold(0.0, f32::max)
    }

    /// Sorts the parallel arrays by id.
    pub(crate) fn sort_by_id(&mut self) {
        let mut idx: Vec<usize> = (0..self.ids.len()).collect();
        idx.sort_unstable_by_key(|&i| self.ids[i]);
        self.ids = idx.iter().map(|&i| self.ids[i]).collect();
        self.positions = idx.iter().map(|&i| self.positions[i]).collect();
        self.velocities = idx.iter().map(|&i| self.velocities[i]).collect();
        self.densities = idx.iter().map(|&i| self.densities[i]).collect();
    }
}

/// Counters and reductions of a solver.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FluidStats {
    /// Particles alive.
    pub alive: u32,
    /// Particles removed since creation because their state became non-finite (quarantine).
    pub removed_non_finite: u32,
    /// Particles removed since creation because they left through an open side.
    pub removed_escaped: u32,
    /// Largest |v| of the last substep (m/s); under PBF of the particles with a neighbour
    /// within h, what the speed rule follows (a lone drop in flight is left out).
    pub v_max: f32,
    /// Largest |a| of the last substep (m/s^2).
    pub a_max: f32,
    /// Deepest penetration past a closed wall before the wall response, since the last
    /// `step` began (m). A healthy time step keeps it well under h.
    pub max_wall_penetration: f32,
    /// Last substep length (s).
    pub last_dt: f32,
    /// Substeps run since creation.
    pub substeps: u64,
    /// Simulated time not yet covered because `max_substeps` was reached (s); the next step
    /// takes it on.
    pub time_debt: f32,
    /// Particles emitted by faucets since creation.
    pub emitted: u64,
    /// Particles removed by sinks since creation.
    pub drained: u64,
    /// Faucets that paused in the last frame because the capacity was full (they resume when
    /// sinks, escapes or removals free room; never an error).
    pub faucets_paused: u32,
    /// PBF: the most neighbours within h (itself excluded) any particle had in the last frame
    /// (about 32 at rest at h = 2 s; 0 under WCSPH). Past
    /// [`crate::sph::pbf2013::list_len`] the extra neighbours were left out of its sums.
    pub max_neighbours: u32,
}

/// Positions of a block of `counts` particles at pitch `spacing` from corner `min` (the first
/// particle sits half a spacing inside the corner).
pub fn block_positions(min: Vec3, counts: [u32; 3], spacing: f32) -> Vec<Vec3> {
    let mut v = Vec::with_capacity((counts[0] * counts[1] * counts[2]) as usize);
    for z in 0..counts[2] {
        for y in 0..counts[1] {
            for x in 0..counts[0] {
                v.push(min + (Vec3::new(x as f32, y as f32, z as f32) + 0.5) * spacing);
            }
        }
    }
    v
}

/// Validates explicit spawns: finite positions inside the domain, finite velocities.
pub(crate) fn check_spawn(
    p: &FluidParams,
    positions: &[Vec3],
    velocities: &[Vec3],
) -> crate::Result<()> {
    if positions.len() != velocities.len() {
        return Err(crate::CascataError::OutOfRange {
            field: "velocities.len()",
            value: velocities.len() as f32,
            min: positions.len() as f32,
            max: positions.len() as f32,
        });
    }
    for (i, (x, v)) in positions.iter().zip(velocities).enumerate() {
        if !x.is_finite() || !v.is_finite() || !p.domain.contains(*x) {
            return Err(crate::CascataError::BadParticle {
                index: i,
                x: x.x,
                y: x.y,
                z: x.z,
            });
        }
    }
    Ok(())
}
