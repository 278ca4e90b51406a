//! SPH on the CPU: kernels, the neighbour grid, the Müller 2003 model and a full solver.

pub mod cpu;
pub mod grid;
pub mod kernels;
pub mod muller2003;
pub mod timestep;
pub mod walls;
