//! Two-way coupling of the water with a rapier3d world through a GPU heightmap.

pub mod contact;
pub mod heightmap;
pub mod shapes;
pub mod support;
pub mod world;

pub use world::{CouplingParams, Readback, WaterWorld};
