//! SPH on the CPU: kernels, the neighbour grid, the Müller 2003 model and a full solver, and
//! the position-based model of Macklin and Müller 2013 (the reference of the next solver).

pub mod cpu;
pub mod grid;
pub mod kernels;
pub mod muller2003;
pub mod pbf2013;
pub mod timestep;
pub mod walls;
