//! One wrapper per GPU pass of the solver: its kernel(s), declared once, and its bind groups
//! for both buffer parities (`[cur]` = the array holding the latest particle data).

mod density;
mod forces;
mod grid;
mod integrate;
mod pbf;
mod plan;
mod rows;
mod spawn;

pub(crate) use density::density_pass;
pub(crate) use forces::forces_pass;
pub(crate) use grid::GridPass;
pub(crate) use integrate::IntegratePass;
pub use pbf::LANES;
#[cfg(test)]
pub(crate) use pbf::PER_LANE_GROUP;
pub(crate) use pbf::PbfPasses;
pub(crate) use plan::PlanPass;
pub(crate) use rows::RowPass;
#[cfg(test)]
pub(crate) use rows::{PER_ROW_GROUP, ROWS};
#[cfg(test)]
pub(crate) use spawn::SpawnBatchGpu;
pub(crate) use spawn::{SpawnBatch, SpawnPass};

/// The fluid's WGSL prelude (`shaders/fluid/prelude.wgsl`): its structs and helpers.
pub const PRELUDE: &str = include_str!("../../../shaders/fluid/prelude.wgsl");

/// How the neighbour sweeps spread their work.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rows {
    /// One invocation per particle.
    Whole,
    /// Several invocations per particle: WCSPH's density and force passes take nine, one per
    /// neighbour row; PBF's later density sweeps, its correction and its velocity update take
    /// [`LANES`], each over every LANES-th entry of the particle's neighbour list (PBF's
    /// listing sweep stays whole: BENCHMARKS run 26). Faster below about 400k particles on
    /// an H100 (BENCHMARKS runs 11 and 24).
    Split,
}

/// The solver's passes (`shaders/fluid/NAME.wgsl`), by name.
pub(crate) const SOURCES: [(&str, &str); 16] = [
    ("query", include_str!("../../../shaders/fluid/query.wgsl")),
    (
        "emit_reserve",
        include_str!("../../../shaders/fluid/emit_reserve.wgsl"),
    ),
    ("emit", include_str!("../../../shaders/fluid/emit.wgsl")),
    ("drain", include_str!("../../../shaders/fluid/drain.wgsl")),
    (
        "plan",
        concat!(
            include_str!("../../../shaders/fluid/plan_rule.wgsl"),
            include_str!("../../../shaders/fluid/plan.wgsl")
        ),
    ),
    ("grid", include_str!("../../../shaders/fluid/grid.wgsl")),
    (
        "grid_scatter",
        include_str!("../../../shaders/fluid/grid_scatter.wgsl"),
    ),
    (
        "density",
        include_str!("../../../shaders/fluid/density.wgsl"),
    ),
    ("forces", include_str!("../../../shaders/fluid/forces.wgsl")),
    (
        "integrate",
        include_str!("../../../shaders/fluid/integrate.wgsl"),
    ),
    ("spawn", include_str!("../../../shaders/fluid/spawn.wgsl")),
    (
        "pbf_predict",
        concat!(
            include_str!("../../../shaders/fluid/plan_rule.wgsl"),
            include_str!("../../../shaders/fluid/pbf_predict.wgsl")
        ),
    ),
    (
        "grid_rank",
        concat!(
            include_str!("../../../shaders/fluid/plan_rule.wgsl"),
            include_str!("../../../shaders/fluid/grid_rank.wgsl")
        ),
    ),
    (
        "pbf_density",
        include_str!("../../../shaders/fluid/pbf_density.wgsl"),
    ),
    (
        "pbf_correct",
        include_str!("../../../shaders/fluid/pbf_correct.wgsl"),
    ),
    (
        "pbf_velocity",
        include_str!("../../../shaders/fluid/pbf_velocity.wgsl"),
    ),
];

/// The WGSL of solver pass `name` (one of [`SOURCES`]).
pub(crate) fn source(name: &str) -> &'static str {
    SOURCES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, s)| *s)
        .expect("a solver pass of SOURCES")
}

/// Compiles a solver pass: [`crate::gpu::PRELUDE`], the fluid prelude, `src`.
pub(crate) fn shader(gpu: &crate::gpu::Gpu, label: &str, src: &str) -> wgpu::ShaderModule {
    crate::gpu::shader_module(gpu, label, &[PRELUDE, src])
}
