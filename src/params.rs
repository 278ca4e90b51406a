//! Simulation parameters in SI units (m, kg, s) and their validation.

use crate::error::{CascataError, Result};
use glam::Vec3;

/// Upper bound on the number of neighbour-grid cells (2^26, 512 MiB of cell counts and starts).
pub const MAX_GRID_CELLS: u64 = 1 << 26;
/// Upper bound on the particle capacity (2^26 particles, about 2.5 GiB of GPU memory).
pub const MAX_CAPACITY: u64 = 1 << 26;

/// Axis-aligned simulation domain in metres. Y is up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Domain {
    /// Lower corner (m).
    pub min: Vec3,
    /// Upper corner (m).
    pub max: Vec3,
}

impl Domain {
    /// Box from two corners.
    pub fn new(min: Vec3, max: Vec3) -> Self {
        Self { min, max }
    }
    /// Size of the box (m).
    pub fn extent(&self) -> Vec3 {
        self.max - self.min
    }
    /// True when `p` lies inside the closed box.
    pub fn contains(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }
}

/// Which faces of the domain box are open: particles crossing an open face are removed and
/// counted ([`crate::FluidStats::removed_escaped`]); closed faces reflect them with
/// [`FluidParams::wall_restitution`]. All faces are closed by default.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OpenSides {
    pub neg_x: bool,
    pub pos_x: bool,
    pub neg_y: bool,
    pub pos_y: bool,
    pub neg_z: bool,
    pub pos_z: bool,
}

impl OpenSides {
    /// Bit mask: bit 2*axis for the negative face, bit 2*axis+1 for the positive one.
    pub fn mask(&self) -> u32 {
        [
            self.neg_x, self.pos_x, self.neg_y, self.pos_y, self.neg_z, self.pos_z,
        ]
        .iter()
        .enumerate()
        .map(|(i, &o)| (o as u32) << i)
        .sum()
    }
}

/// Which model advances the water.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Solver {
    /// Weakly compressible SPH (Müller 2003, the paper's model): p = k (rho - rho0), explicit
    /// substeps under the CFL limit (about 87 per 1/60 s with the defaults). Uses
    /// `stiffness`, `viscosity`, `negative_pressure_scale`, `courant` and `wall_restitution`.
    Wcsph,
    /// Position Based Fluids (Macklin and Müller 2013): a fixed number of substeps and
    /// constraint iterations per frame ([`PbfParams`]), raised by the speed rule.
    Pbf(PbfParams),
}

pub use crate::sph::pbf2013::PbfParams;

/// Parameters of the fluid. All SI: m, kg, s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FluidParams {
    /// The model ([`Solver::Pbf`] with [`PbfParams::default`] unless set).
    pub solver: Solver,
    /// Rest spacing of the particles s (m): blocks spawn on a lattice of this pitch.
    pub spacing: f32,
    /// Smoothing (support) radius h (m): kernels vanish for r >= h. Must be >= `spacing`;
    /// h = 2 s gives about 30 neighbours.
    pub h: f32,
    /// Rest density rho0 (kg/m^3).
    pub rest_density: f32,
    /// Particle mass m (kg); `None` means rho0 * s^3.
    pub mass: Option<f32>,
    /// WCSPH: stiffness k of p = k (rho - rho0) (m^2/s^2): the speed of sound is c = sqrt(k).
    pub stiffness: f32,
    /// WCSPH: scale of negative pressures, in [0, 1]: 1 is the paper's p = k (rho - rho0) as is;
    /// 0 (the default) clamps p at 0. Free-surface and wall particles have a deficient kernel
    /// sum, so unscaled negative pressure pulls them together with a force of order k rho0 / h
    /// and a stiff fluid (k = 1600 m^2/s^2) explodes from its first step.
    pub negative_pressure_scale: f32,
    /// WCSPH: dynamic viscosity mu of the symmetrised viscosity force (Pa s = kg/(m s)). It is the
    /// model's only damping: keep mu >= about 0.0125 rho0 c h (an artificial viscosity of
    /// alpha ~ 0.1), 20 Pa s for the defaults, or a stiff fluid boils.
    pub viscosity: f32,
    /// Gravity (m/s^2).
    pub gravity: Vec3,
    /// WCSPH: restitution e in [0, 1] of the domain walls: the reflection uses c = 1 + e (PBF
    /// clamps particles inside, e = 0).
    pub wall_restitution: f32,
    /// Simulation box; it is also the extent of the neighbour grid.
    pub domain: Domain,
    /// Open faces of the box.
    pub open: OpenSides,
    /// Maximum number of particles, fixed at creation.
    pub capacity: u32,
    /// WCSPH: Courant factor lambda of dt <= lambda h / (c + v_max), in (0, 1]. Default 0.2: with
    /// h = 2 s this is the classic 0.4 of the particle spacing.
    pub courant: f32,
    /// Most substeps one `step(dt)` may take (the remainder is carried to the next call).
    pub max_substeps: u32,
    /// Most simulated time carried into the next call when a frame's `max_substeps` could not
    /// cover it (s). A hitch (`step(10.0)` after a debugger pause or a loading screen) is then
    /// dropped past this, not paid back at `max_substeps` a frame for seconds. Default 0.05 s,
    /// three frames at 60 Hz; 0 drops every uncovered remainder. `clear_time_debt` drops it
    /// all at once.
    pub max_time_debt: f32,
    /// Neighbour-grid cells per cell size along x, k in 1..=8 (`None`: automatic). The grid's
    /// cells are h (1 + 1e-4) in y and z and that over k in x, and a neighbour sweep visits
    /// the 3 x 3 rows of 2k + 1 cells about a particle: (2 + 1/k) h by 3h by 3h, against 27 h^3
    /// at k = 1 (each row then cut to the cells within h of the particle, about a quarter
    /// fewer: `sph::grid::GridSpec::row_near`), so k = 4 visits 25 % fewer candidates for k
    /// times the cells (8 bytes each:
    /// counts and starts, and the grid's prefix scan over them every substep). `None` takes
    /// the largest of 4, 2 and 1 that keeps the cells within `capacity` + 2^18, about one a
    /// particle (on the H100, `BENCHMARKS.md` run 33: k = 4 paid at 62k and 262k particles
    /// in a pool, k = 2 at 1M, where k = 4's larger scan cost more than its sweeps saved), so
    /// a large sparse domain keeps k = 1. Every k gives the same neighbours; sums differ in
    /// rounding only (another visiting order).
    pub grid_split_x: Option<u32>,
}

impl Default for FluidParams {
    fn default() -> Self {
        Self {
            solver: Solver::Pbf(PbfParams::default()),
            spacing: 0.02,
            h: 0.04,
            rest_density: 1000.0,
            mass: None,
            stiffness: 1600.0,
            negative_pressure_scale: 0.0,
            viscosity: 20.0,
            gravity: Vec3::new(0.0, -9.81, 0.0),
            wall_restitution: 0.0,
            domain: Domain::new(Vec3::ZERO, Vec3::ONE),
            open: OpenSides::default(),
            capacity: 65536,
            courant: 0.2,
            max_substeps: 256,
            max_time_debt: 0.05,
            grid_split_x: None,
        }
    }
}

pub(crate) fn finite(field: &'static str, v: f32) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(CascataError::NotFinite { field, value: v })
    }
}

pub(crate) fn positive(field: &'static str, v: f32) -> Result<()> {
    finite(field, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(CascataError::NotPositive { field, value: v })
    }
}

pub(crate) fn in_range(field: &'static str, v: f32, min: f32, max: f32) -> Result<()> {
    finite(field, v)?;
    if (min..=max).contains(&v) {
        Ok(())
    } else {
        Err(CascataError::OutOfRange {
            field,
            value: v,
            min,
            max,
        })
    }
}

impl FluidParams {
    /// Distance in front of a fixed boundary's face (walls, ground) where its virtual fluid
    /// begins (m):
    /// [`PbfParams::boundary_shift`] spacings under PBF, 0 under WCSPH (the paper's walls).
    pub fn boundary_shift(&self) -> f32 {
        match self.solver {
            Solver::Pbf(s) => s.boundary_shift * self.spacing,
            Solver::Wcsph => 0.0,
        }
    }

    /// Distance behind a moving body's face where its virtual fluid begins (m):
    /// [`PbfParams::body_shift`] spacings under PBF, 0 under WCSPH (no virtual fluid there).
    pub fn body_shift(&self) -> f32 {
        match self.solver {
            Solver::Pbf(s) => s.body_shift * self.spacing,
            Solver::Wcsph => 0.0,
        }
    }

    /// Water a moving body meets per PBF support term, in particles: 1 / iterations (each
    /// iteration counts the particles supporting the body again); 0 under WCSPH, which has
    /// none.
    pub fn support_share(&self) -> f32 {
        match self.solver {
            Solver::Pbf(s) => 1.0 / s.iterations.max(1) as f32,
            Solver::Wcsph => 0.0,
        }
    }

    /// Particle mass m (kg).
    pub fn particle_mass(&self) -> f32 {
        self.mass
            .unwrap_or(self.rest_density * self.spacing.powi(3))
    }

    /// Speed of sound c = sqrt(k) (m/s) of the equation of state p = k (rho - rho0).
    pub fn sound_speed(&self) -> f32 {
        self.stiffness.sqrt()
    }

    /// Neighbour-grid cell size (m): h enlarged by 1e-4 relative, so that two particles closer
    /// than h are always in adjacent cells despite rounding of the cell index.
    pub fn cell_size(&self) -> f32 {
        self.h * (1.0 + 1e-4)
    }

    /// Cells of [`FluidParams::cell_size`] over the domain, before the split in x (u64: the
    /// count is checked against [`MAX_GRID_CELLS`] before it is used).
    fn coarse_cells(&self) -> u64 {
        let e = (self.domain.extent() / self.cell_size())
            .ceil()
            .max(Vec3::ONE);
        e.x as u64 * e.y as u64 * e.z as u64
    }

    /// Neighbour-grid cells per cell size along x: [`FluidParams::grid_split_x`], or when
    /// `None` the largest of 4, 2, 1 with k x cells <= capacity + 2^18 (and within
    /// [`MAX_GRID_CELLS`]).
    pub fn grid_split(&self) -> u32 {
        if let Some(k) = self.grid_split_x {
            return k;
        }
        let budget = (self.capacity as u64 + (1 << 18)).min(MAX_GRID_CELLS);
        let cells = self.coarse_cells();
        [4, 2]
            .into_iter()
            .find(|&k| k * cells <= budget)
            .unwrap_or(1) as u32
    }

    /// Neighbour-grid dimensions (cells per axis): cell size / [`FluidParams::grid_split`]
    /// in x, cell size in y and z.
    pub fn grid_dims(&self) -> [u32; 3] {
        let e = self.domain.extent() / self.cell_size();
        let k = self.grid_split() as f32;
        [
            ((e.x * k).ceil() as u32).max(1),
            (e.y.ceil() as u32).max(1),
            (e.z.ceil() as u32).max(1),
        ]
    }

    /// Number of grid cells.
    pub fn grid_cells(&self) -> u64 {
        self.grid_dims().iter().map(|&d| d as u64).product()
    }

    /// Checks every field; called before any allocation.
    pub fn validate(&self) -> Result<()> {
        positive("spacing", self.spacing)?;
        positive("h", self.h)?;
        if self.h < self.spacing {
            return Err(CascataError::SmoothingBelowSpacing {
                h: self.h,
                spacing: self.spacing,
            });
        }
        positive("rest_density", self.rest_density)?;
        if let Some(m) = self.mass {
            positive("mass", m)?;
        }
        positive("stiffness", self.stiffness)?;
        in_range(
            "negative_pressure_scale",
            self.negative_pressure_scale,
            0.0,
            1.0,
        )?;
        finite("viscosity", self.viscosity)?;
        if self.viscosity < 0.0 {
            return Err(CascataError::OutOfRange {
                field: "viscosity",
                value: self.viscosity,
                min: 0.0,
                max: f32::INFINITY,
            });
        }
        for (i, name) in ["gravity.x", "gravity.y", "gravity.z"].iter().enumerate() {
            finite(name, self.gravity[i])?;
        }
        in_range("wall_restitution", self.wall_restitution, 0.0, 1.0)?;
        in_range("courant", self.courant, 1e-3, 1.0)?;
        if self.max_substeps == 0 {
            return Err(CascataError::NotPositive {
                field: "max_substeps",
                value: 0.0,
            });
        }
        in_range("max_time_debt", self.max_time_debt, 0.0, 10.0)?;
        if let Solver::Pbf(s) = &self.solver {
            s.validate()?;
        }
        let names = [
            ["domain.min.x", "domain.min.y", "domain.min.z"],
            ["domain.max.x", "domain.max.y", "domain.max.z"],
        ];
        for a in 0..3 {
            finite(names[0][a], self.domain.min[a])?;
            finite(names[1][a], self.domain.max[a])?;
            if self.domain.min[a] >= self.domain.max[a] {
                return Err(CascataError::EmptyDomain {
                    axis: ['x', 'y', 'z'][a],
                    min: self.domain.min[a],
                    max: self.domain.max[a],
                });
            }
        }
        let e = self.domain.extent() / self.cell_size();
        let cells = e.x.ceil() as f64 * e.y.ceil() as f64 * e.z.ceil() as f64;
        if cells > MAX_GRID_CELLS as f64 {
            return Err(CascataError::GridTooLarge {
                cells: cells as u64,
                limit: MAX_GRID_CELLS,
            });
        }
        if let Some(k) = self.grid_split_x {
            in_range("grid_split_x", k as f32, 1.0, 8.0)?;
            let split = cells * k as f64;
            if split > MAX_GRID_CELLS as f64 {
                return Err(CascataError::GridTooLarge {
                    cells: split as u64,
                    limit: MAX_GRID_CELLS,
                });
            }
        }
        if self.capacity == 0 || self.capacity as u64 > MAX_CAPACITY {
            return Err(CascataError::Capacity {
                requested: self.capacity as u64,
                max: MAX_CAPACITY,
            });
        }
        // PBF's neighbour lists are indexed by u32 words (`pbf2013::list_word`).
        if let Solver::Pbf(_) = self.solver {
            let per = crate::sph::pbf2013::list_len(self) as u64;
            let max = u32::MAX as u64 / per;
            if self.capacity as u64 > max {
                return Err(CascataError::Capacity {
                    requested: self.capacity as u64,
                    max,
                });
            }
        }
        Ok(())
    }
}

/// Checks a time step: finite and > 0.
pub fn validate_dt(dt: f32) -> Result<()> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(CascataError::BadTimeStep { dt })
    }
}
