//! Typed errors. Every fallible call in the crate returns [`Result`]; no bad input panics.

use thiserror::Error;

/// Everything that can go wrong in cascata, each variant naming the offending value.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CascataError {
    /// A parameter is NaN or infinite.
    #[error("parameter `{field}` must be finite, got {value}")]
    NotFinite { field: &'static str, value: f32 },
    /// A parameter that must be strictly positive is zero or negative.
    #[error("parameter `{field}` must be > 0, got {value}")]
    NotPositive { field: &'static str, value: f32 },
    /// A parameter is outside its documented range.
    #[error("parameter `{field}` = {value} is outside [{min}, {max}]")]
    OutOfRange {
        field: &'static str,
        value: f32,
        min: f32,
        max: f32,
    },
    /// The smoothing radius is smaller than the particle spacing.
    #[error("smoothing radius h = {h} m must be >= particle spacing s = {spacing} m")]
    SmoothingBelowSpacing { h: f32, spacing: f32 },
    /// The domain box has no volume along some axis.
    #[error("domain is empty along {axis}: min {min} m >= max {max} m")]
    EmptyDomain { axis: char, min: f32, max: f32 },
    /// The neighbour grid would have too many cells.
    #[error(
        "neighbour grid of {cells} cells exceeds the limit of {limit} cells (domain / h too large)"
    )]
    GridTooLarge { cells: u64, limit: u64 },
    /// Capacity is zero or larger than the crate supports.
    #[error("capacity {requested} is outside [1, {max}]")]
    Capacity { requested: u64, max: u64 },
    /// Spawning more particles than fit.
    #[error("cannot spawn {requested} particles: only {available} of the capacity are free")]
    CapacityExceeded { requested: u64, available: u64 },
    /// A spawned particle is non-finite or outside the domain.
    #[error("spawned particle {index} at ({x}, {y}, {z}) is non-finite or outside the domain")]
    BadParticle {
        index: usize,
        x: f32,
        y: f32,
        z: f32,
    },
    /// Time step is zero, negative or not finite.
    #[error("time step dt = {dt} s must be finite and > 0")]
    BadTimeStep { dt: f32 },
    /// The device cannot hold what the simulation needs.
    #[error("device limit `{limit}` is {available}, the simulation needs {required}")]
    DeviceLimit {
        limit: &'static str,
        required: u64,
        available: u64,
    },
    /// No adapter / device could be created.
    #[error("no GPU device: {0}")]
    NoDevice(String),
    /// wgpu reported a validation or out-of-memory error.
    #[error("GPU error in {context}: {message}")]
    Gpu {
        context: &'static str,
        message: String,
    },
    /// The last surface update needed more room than the buffers had: it drew the mesh before
    /// it, and the buffers grow for the next update.
    #[error(
        "surface frame overflowed its buffers: needs {nodes} nodes, {vertices} vertices, \
         {triangles} triangles; capacities {capacities:?}"
    )]
    SurfaceOverflow {
        nodes: u32,
        vertices: u32,
        triangles: u32,
        capacities: [u32; 3],
    },
    /// The device was lost (driver reset, removal).
    #[error("GPU device lost: {0}")]
    DeviceLost(String),
    /// More of something than a fluid holds.
    #[error("at most {max} {what} per fluid")]
    TooMany { what: &'static str, max: u32 },
    /// A handle that names nothing (removed, or from another fluid).
    #[error("no {what} with handle {id}")]
    UnknownHandle { what: &'static str, id: u32 },
    /// A scene file that cannot be read: bad syntax, a missing or unknown field, or a value
    /// out of range on its own.
    #[error("{file}:{line}:{column}: {message}")]
    SceneSyntax {
        file: String,
        line: usize,
        column: usize,
        message: String,
    },
    /// A scene value that is wrong beside the others (`place` names it, e.g. `faucets[1]`).
    #[error("scene {place}: {message}")]
    SceneValue { place: String, message: String },
    /// A setting this part of the crate does not support.
    #[error("{what} is not supported by {by}")]
    Unsupported {
        what: &'static str,
        by: &'static str,
    },
}

/// Crate-wide result type.
pub type Result<T> = std::result::Result<T, CascataError>;
