//! Scene files (RON, read with serde): the domain, the solver and fluid parameters, fluid
//! blocks, faucets, sinks, rigid bodies (shape, pose, density, an optional kinematic path, a
//! time to appear) and the camera. [`Scene::load`] reads one; [`SceneRun`] runs it (the
//! `cascata run` binary, the examples and the tests use it). The format is documented in the
//! README; `scenes/` holds the shipped scenes.
//!
//! A value that is out of range on its own (a negative radius, a NaN coordinate) is refused
//! while the file is read, with its line and column; a value that is wrong only beside others
//! (a faucet outside the domain, more flow than its nozzle carries) is refused when the scene
//! is built, naming its place (`faucets[1].flow`).

mod bodies;
mod place;
mod rapier;
mod run;
mod values;

pub use bodies::{Slab, drop_point};
pub use place::line_of;
pub use rapier::RapierWorld;
pub use run::{BodyMetrics, FrameMetrics, SceneRun};
pub use values::{Positive, V3};

use crate::error::{CascataError, Result};
use crate::params::{Domain, FluidParams, OpenSides, PbfParams, Solver};
use crate::sources::{Faucet, Sink};
use glam::Vec3;
use serde::{Deserialize, Serialize};

/// A whole scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// The water's domain box (m).
    pub domain: DomainSpec,
    /// Open faces of the domain (water crossing them is removed).
    #[serde(default)]
    pub open: OpenSides,
    /// The solver (default: the crate's default solver with its default settings).
    #[serde(default)]
    pub solver: SolverSpec,
    /// Fluid parameters that differ from [`FluidParams::default`].
    #[serde(default)]
    pub fluid: FluidSpec,
    /// Blocks of water at rest at the start.
    #[serde(default)]
    pub blocks: Vec<BlockSpec>,
    /// Faucets.
    #[serde(default)]
    pub faucets: Vec<FaucetSpec>,
    /// Sinks.
    #[serde(default)]
    pub sinks: Vec<SinkSpec>,
    /// Rigid bodies (the water sees them all).
    #[serde(default)]
    pub bodies: Vec<BodySpec>,
    /// Heightmap texels along x and z (default 256 x 256).
    #[serde(default = "default_resolution")]
    pub resolution: [u32; 2],
    /// Frames per second of the game loop (default 60).
    #[serde(default = "default_fps")]
    pub fps: Positive,
    /// The camera of the rendered frames (default: overlooking the domain).
    #[serde(default)]
    pub camera: Option<CameraSpec>,
}

fn default_resolution() -> [u32; 2] {
    [256, 256]
}

fn default_fps() -> Positive {
    Positive(60.0)
}

/// The domain box.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DomainSpec {
    /// Lower corner (m).
    pub min: V3,
    /// Upper corner (m).
    pub max: V3,
}

/// The solver: `Pbf(())` with the defaults, `Pbf((substeps: 4, iterations: 3))`, `Wcsph`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum SolverSpec {
    /// Position Based Fluids; fields left out take [`PbfParams::default`].
    Pbf(PbfSpec),
    /// Weakly compressible SPH (Müller 2003).
    Wcsph,
}

impl Default for SolverSpec {
    fn default() -> Self {
        match FluidParams::default().solver {
            Solver::Wcsph => SolverSpec::Wcsph,
            Solver::Pbf(_) => SolverSpec::Pbf(PbfSpec::default()),
        }
    }
}

/// PBF settings that differ from the defaults.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PbfSpec {
    pub substeps: Option<u32>,
    pub iterations: Option<u32>,
    pub xsph: Option<f32>,
    /// The closed walls' friction rate (1/s; 0: free slip).
    pub wall_friction: Option<f32>,
    /// Where the fixed boundaries' virtual fluid begins, in spacings in front of their faces
    /// ([`PbfParams::boundary_shift`]).
    pub boundary_shift: Option<f32>,
    /// Where moving bodies' virtual fluid begins, in spacings behind their faces
    /// ([`PbfParams::body_shift`]).
    pub body_shift: Option<f32>,
    /// Speed limit of the water (m/s, [`PbfParams::max_speed`]; left out: its default,
    /// [`crate::sph::pbf2013::DEFAULT_MAX_SPEED`]).
    pub max_speed: Option<f32>,
}

/// Fluid parameters that differ from [`FluidParams::default`].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FluidSpec {
    /// Rest spacing s (m).
    pub spacing: Option<Positive>,
    /// Smoothing radius h (m).
    pub h: Option<Positive>,
    /// Most particles alive at once.
    pub capacity: Option<u32>,
    /// Viscosity mu (Pa s).
    pub viscosity: Option<f32>,
    /// Gravity (m/s^2); also rapier's.
    pub gravity: Option<V3>,
}

/// A block of water at rest filling the box from `min` to `max` at the rest spacing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BlockSpec {
    pub min: V3,
    pub max: V3,
}

/// A faucet ([`Faucet`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaucetSpec {
    pub position: V3,
    #[serde(default = "down")]
    pub direction: V3,
    pub radius: Positive,
    /// Litres per second.
    pub flow: Positive,
    pub speed: Positive,
}

fn down() -> V3 {
    V3([0.0, -1.0, 0.0])
}

/// A sink ([`Sink`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum SinkSpec {
    Box { min: V3, max: V3 },
    Sphere { center: V3, radius: Positive },
}

/// A rigid body with one collider.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    /// Its collider's shape.
    pub shape: ShapeSpec,
    /// Position of its centre (m).
    pub position: V3,
    /// Rotation, Euler angles about x then y then z (degrees).
    #[serde(default)]
    pub rotation: V3,
    /// How it moves (default `Dynamic`).
    #[serde(default)]
    pub kind: BodyKind,
    /// Density (kg/m^3; default 1000).
    #[serde(default = "default_density")]
    pub density: Positive,
    /// Initial velocity (m/s).
    #[serde(default)]
    pub velocity: V3,
    /// Simulated time at which it appears (s; default 0).
    #[serde(default)]
    pub at: f32,
    /// Linear RGBA colour in the rendered frames (default: by density).
    #[serde(default)]
    pub color: Option<[f32; 4]>,
}

fn default_density() -> Positive {
    Positive(1000.0)
}

/// A collider shape (parry's, centred on the body).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum ShapeSpec {
    /// Box of half extents (m).
    Cuboid {
        half: V3,
    },
    Ball {
        radius: Positive,
    },
    /// Along y.
    Capsule {
        half_height: Positive,
        radius: Positive,
    },
    /// Along y.
    Cylinder {
        half_height: Positive,
        radius: Positive,
    },
    /// Convex hull of points (m, body frame).
    ConvexHull {
        points: Vec<V3>,
    },
    /// Heights (m, before `size.y` scaling): row i along z, column j along x, spanning
    /// `size.x` x `size.z` centred on the body.
    Heightfield {
        heights: Vec<Vec<f32>>,
        size: V3,
    },
}

/// How a body moves.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub enum BodyKind {
    /// Moved by rapier and the water.
    #[default]
    Dynamic,
    /// Never moves.
    Fixed,
    /// Driven along waypoints (linear between them, held after the last; looped when `repeat`).
    Kinematic {
        path: Vec<Waypoint>,
        #[serde(default)]
        repeat: bool,
    },
}

/// A kinematic body's position at a time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Waypoint {
    /// Time (s).
    pub t: f32,
    /// Position of the body's centre (m).
    pub position: V3,
}

/// The camera.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    pub eye: V3,
    pub target: V3,
    /// Vertical field of view (degrees; default 45).
    #[serde(default = "default_fov")]
    pub fov: Positive,
}

fn default_fov() -> Positive {
    Positive(45.0)
}

impl Scene {
    /// Reads a scene from RON text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self> {
        ron::Options::default()
            .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
            .from_str(text)
            .map_err(|e| CascataError::SceneSyntax {
                file: origin.to_string(),
                line: e.span.start.line,
                column: e.span.start.col,
                message: e.code.to_string(),
            })
    }

    /// Reads a scene file.
    pub fn load(path: impl AsRef<std::path::Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| CascataError::SceneSyntax {
            file: path.display().to_string(),
            line: 0,
            column: 0,
            message: e.to_string(),
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    /// As RON text (pretty).
    pub fn to_ron(&self) -> String {
        ron::Options::default()
            .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
            .to_string_pretty(self, ron::ser::PrettyConfig::default())
            .expect("a scene always serializes")
    }

    /// The fluid parameters the scene asks for, validated.
    pub fn fluid_params(&self) -> Result<FluidParams> {
        let d = FluidParams::default();
        let f = &self.fluid;
        let solver = match self.solver {
            SolverSpec::Wcsph => Solver::Wcsph,
            SolverSpec::Pbf(s) => {
                let base = PbfParams::default();
                Solver::Pbf(PbfParams {
                    substeps: s.substeps.unwrap_or(base.substeps),
                    iterations: s.iterations.unwrap_or(base.iterations),
                    xsph: s.xsph.unwrap_or(base.xsph),
                    wall_friction: s.wall_friction.unwrap_or(base.wall_friction),
                    boundary_shift: s.boundary_shift.unwrap_or(base.boundary_shift),
                    body_shift: s.body_shift.unwrap_or(base.body_shift),
                    max_speed: s.max_speed.or(base.max_speed),
                    ..base
                })
            }
        };
        let p = FluidParams {
            domain: Domain::new(self.domain.min.into(), self.domain.max.into()),
            open: self.open,
            spacing: f.spacing.map_or(d.spacing, |v| v.0),
            h: f.h.map_or(d.h, |v| v.0),
            capacity: f.capacity.unwrap_or(d.capacity),
            viscosity: f.viscosity.unwrap_or(d.viscosity),
            gravity: f.gravity.map_or(d.gravity, Vec3::from),
            solver,
            ..d
        };
        p.validate().map_err(|e| at("fluid", e))?;
        Ok(p)
    }

    /// The faucets, checked against the fluid.
    pub fn faucets(&self, p: &FluidParams) -> Result<Vec<Faucet>> {
        self.faucets
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let faucet = Faucet {
                    position: f.position.into(),
                    direction: f.direction.into(),
                    radius: f.radius.0,
                    flow: f.flow.0,
                    speed: f.speed.0,
                };
                faucet
                    .validate(p)
                    .map(|_| faucet)
                    .map_err(|e| at(&format!("faucets[{i}]"), e))
            })
            .collect()
    }

    /// The sinks.
    pub fn sinks(&self) -> Result<Vec<Sink>> {
        self.sinks
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let sink = match *s {
                    SinkSpec::Box { min, max } => Sink::Box {
                        min: min.into(),
                        max: max.into(),
                    },
                    SinkSpec::Sphere { center, radius } => Sink::Sphere {
                        center: center.into(),
                        radius: radius.0,
                    },
                };
                sink.validate()
                    .map(|_| sink)
                    .map_err(|e| at(&format!("sinks[{i}]"), e))
            })
            .collect()
    }
}

/// `e`, placed at `place` of the scene.
pub(crate) fn at(place: &str, e: CascataError) -> CascataError {
    CascataError::SceneValue {
        place: place.to_string(),
        message: e.to_string(),
    }
}
