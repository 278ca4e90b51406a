//! # cascata
//!
//! Real-time GPU water for rapier3d games: SPH (Müller et al. 2003) on wgpu compute shaders,
//! following the method of `paper.md` (GraphiCon 2012):
//! - [`GpuFluid`] (GPU) and its CPU twin [`CpuFluid`], with the same stages: neighbour grid
//!   (counting sort) -> density (poly6) -> forces (spiky pressure, viscosity Laplacian,
//!   gravity) -> symplectic Euler + walls (-> contact search, when coupled);
//! - [`surface::GpuSurface`]: the water surface by marching cubes on the GPU, into buffers a
//!   renderer draws directly; [`render::Renderer`]: a headless renderer (PNG);
//! - [`coupling::WaterWorld`]: the rapier world rasterized into a GPU heightmap every frame,
//!   fixed colliders supporting the water as a virtual fluid, particles colliding with every
//!   solid, their impulses applied back to the bodies (buoyancy, pushing, carrying).
//!
//! Units are SI (m, kg, s); Y is up.
//!
//! ```no_run
//! use cascata::{FluidParams, Gpu, GpuFluid};
//! let gpu = Gpu::new()?;
//! let mut water = GpuFluid::new(&gpu, FluidParams::default())?;
//! water.spawn_block(glam::Vec3::new(0.1, 0.1, 0.1), [10, 20, 10])?;
//! for _ in 0..60 {
//!     water.step(1.0 / 60.0)?;
//! }
//! println!("{:?}", water.stats_sync()?);
//! # Ok::<(), cascata::CascataError>(())
//! ```

#[cfg(feature = "bevy")]
pub mod bevy;
pub mod coupling;
pub mod error;
pub mod fluid;
pub mod gpu;
pub mod heightmap;
pub mod params;
pub mod particles;
pub mod queries;
pub mod render;
pub mod scene;
pub mod sources;
pub mod sph;
pub mod surface;

#[cfg(test)]
mod contract;

pub use error::{CascataError, Result};
pub use fluid::{FaucetId, GpuFluid, SinkId};
pub use gpu::Gpu;
pub use params::{Domain, FluidParams, OpenSides, PbfParams, Solver};
pub use particles::{FluidStats, Particles, block_positions};
pub use sources::{Faucet, Sink};
pub use sph::cpu::CpuFluid;

/// The types a bevy resource (or any other thread) holds are `Send + Sync`: checked when the
/// crate compiles.
const _: fn() = || {
    fn send_sync<T: Send + Sync>() {}
    send_sync::<Gpu>();
    send_sync::<GpuFluid>();
    send_sync::<coupling::WaterWorld>();
    send_sync::<surface::GpuSurface>();
    send_sync::<render::Renderer>();
};
