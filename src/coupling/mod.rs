//! Two-way coupling of the water with a rapier3d world through a GPU heightmap.
//!
//! - [`bodies`]: the rapier glue (visible colliders, body packing, quarantine, impulses back);
//! - [`table`]: the bodies' compact ids;
//! - [`gpu_bodies`]: the bodies on the GPU (group 2) and the per-substep body update;
//! - [`support`]: fixed solids (and, under PBF, moving bodies) as a virtual fluid;
//! - [`contact`]: the contact search against the heightmap;
//! - [`friction`]: the water's friction on moving bodies;
//! - [`world`]: [`WaterWorld`], the coupled frame.

pub mod bodies;
pub mod contact;
pub mod friction;
pub mod gpu_bodies;
pub mod support;
pub mod table;
pub mod timings;
pub mod water_data;
pub mod world;

pub use gpu_bodies::BodyGpu;
pub use timings::StepTimings;
pub use water_data::{BodyWater, WaterEvent};
pub use world::{CouplingParams, Readback, WaterWorld};

/// The coupling's WGSL preludes, after the gpu prelude: the fluid's prelude and read-write
/// group (0), the heightmap's group (1), the coupling's structs and group (2).
const PRELUDES: [&str; 5] = [
    crate::fluid::passes::PRELUDE,
    include_str!("../../shaders/fluid/access.wgsl"),
    crate::heightmap::occupancy::GRID,
    include_str!("../../shaders/heightmap/sample.wgsl"),
    include_str!("../../shaders/coupling/prelude.wgsl"),
];

/// Compiles a coupling pass: the preludes, then `src`.
fn shader(gpu: &crate::gpu::Gpu, label: &str, src: &str) -> wgpu::ShaderModule {
    let mut parts = PRELUDES.to_vec();
    parts.push(src);
    crate::gpu::shader_module(gpu, label, &parts)
}

/// A coupling kernel over the three groups every per-particle pass that reaches the bodies
/// binds: the fluid's read-write group (0), the heightmap's (1) and the bodies' (2), one
/// thread per particle.
pub(crate) struct BodyKernel {
    kernel: crate::gpu::ComputeKernel,
}

impl BodyKernel {
    /// Compiles `src` (after the preludes) and builds entry point `entry` for `fluid`,
    /// `raster`'s layers and `bodies`' group.
    pub(crate) fn new(
        fluid: &crate::fluid::GpuFluid,
        raster: &crate::heightmap::HeightmapRaster,
        bodies: &gpu_bodies::BodyBuffers,
        src: &str,
        entry: &'static str,
    ) -> Self {
        let m = shader(fluid.gpu(), entry, src);
        let layouts = [
            Some(fluid.groups().access_layout()),
            Some(raster.layout()),
            Some(bodies.layout()),
        ];
        Self {
            kernel: crate::gpu::ComputeKernel::with_groups(fluid.gpu(), &m, entry, &layouts),
        }
    }

    /// Records the kernel as stage `name` of `frame`, over every live particle.
    pub(crate) fn record(
        &self,
        frame: &mut crate::fluid::frame::Frame,
        name: &'static str,
        fluid: &crate::fluid::GpuFluid,
        raster: &crate::heightmap::HeightmapRaster,
        bodies: &gpu_bodies::BodyBuffers,
    ) {
        frame.recorder().stage(name, |p| {
            self.kernel.dispatch_groups(
                p,
                &[
                    Some(fluid.access_group()),
                    Some(raster.group()),
                    Some(bodies.group()),
                ],
                fluid.dispatch_bound(),
            )
        });
    }
}

/// Every coupling shader's full source (shader contract tests).
#[doc(hidden)]
pub fn shader_sources() -> Vec<(&'static str, String)> {
    let with = |src: &'static str| {
        let mut parts = PRELUDES.to_vec();
        parts.push(src);
        crate::gpu::shader_source(&parts)
    };
    vec![
        (
            "contact",
            with(include_str!("../../shaders/coupling/contact.wgsl")),
        ),
        (
            "ground_support",
            with(include_str!("../../shaders/coupling/ground_support.wgsl")),
        ),
        (
            "body_support",
            with(include_str!("../../shaders/coupling/body_support.wgsl")),
        ),
        (
            "body_friction",
            with(include_str!("../../shaders/coupling/body_friction.wgsl")),
        ),
        (
            "body_update",
            with(include_str!("../../shaders/coupling/body_update.wgsl")),
        ),
    ]
}
