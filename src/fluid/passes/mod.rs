//! One wrapper per GPU pass: its kernel(s), declared once, and its bind groups for both
//! buffer parities (`[cur]` = the array holding the latest particle data).

mod density;
mod forces;
mod grid;
mod integrate;
mod plan;
mod spawn;

pub use density::DensityPass;
pub use forces::ForcesPass;
pub use grid::GridPass;
pub use integrate::IntegratePass;
pub use plan::PlanPass;
pub use spawn::{SpawnBatch, SpawnPass};
