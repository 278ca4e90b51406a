//! A raw rapier world and its pipeline, stepped as a game would: the crate's own.

#[allow(unused_imports)]
pub use cascata::scene::RapierWorld as World;
