//! Shared set-up of the benchmarks: the device, the sizes asked for, the dam-break column.
#![allow(dead_code)]

use cascata::{Domain, FluidParams, Gpu};
use glam::Vec3;
use rapier3d::prelude::*;

/// The device (logging warnings) and whether it is a CPU adapter (lavapipe).
pub fn device() -> (Gpu, bool) {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let gpu = Gpu::new().expect("GPU");
    let cpu = gpu
        .adapter_info()
        .is_some_and(|i| i.device_type == wgpu::DeviceType::Cpu);
    println!("adapter: {}", gpu.adapter_name());
    (gpu, cpu)
}

/// Particle counts from the command line, else `on_cpu` or `on_gpu`.
pub fn sizes(cpu: bool, on_cpu: &[u32], on_gpu: &[u32]) -> Vec<u32> {
    let s: Vec<u32> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    if !s.is_empty() {
        s
    } else if cpu {
        on_cpu.to_vec()
    } else {
        on_gpu.to_vec()
    }
}

/// The dam-break column of about `n` particles: side x 9 side x side at s = 0.02 m,
/// side = round((n/9)^(1/3)), in a closed box 4 side s + 0.2 m wide and 9 side s + 0.4 m high.
/// Returns the parameters, side, and the column's corner (0.1 m from a corner of the box).
pub fn column(n: u32) -> (FluidParams, u32, Vec3) {
    let c = Column::new(n, Shape::Tower);
    (c.params, c.counts[0], c.corner)
}

/// How a benchmark column of N particles is shaped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// side x 9 side x side: the tower grows with N (8.8 m at 1M), and so does the speed of its
    /// collapse, sqrt(2 g H) (13 m/s at 1M).
    Tower,
    /// A 1 m high column (50 particles) of side x 50 x side, side = round(sqrt(N / 50)), in a
    /// tank 1.5 side s + 0.2 m wide and 1.4 m high: N grows the footprint, not the height, so the
    /// collapse runs at game speeds (sqrt(2 g H) = 4.4 m/s) into a pool about 0.4 m deep.
    Pool,
}

impl Shape {
    /// The name a benchmark's rows give it.
    pub fn name(self) -> &'static str {
        match self {
            Shape::Tower => "tower",
            Shape::Pool => "pool",
        }
    }
}

/// A dam-break column: the parameters of its closed box, its particle counts along x, y, z and
/// its corner (0.1 m from a corner of the box).
pub struct Column {
    pub params: FluidParams,
    pub counts: [u32; 3],
    pub corner: Vec3,
}

impl Column {
    pub fn new(n: u32, shape: Shape) -> Self {
        let s = 0.02f32;
        let (counts, w, height) = match shape {
            Shape::Tower => {
                let side = ((n as f64 / 9.0).cbrt().round() as u32).max(1);
                let w = 4.0 * side as f32 * s + 0.2;
                ([side, 9 * side, side], w, 9.0 * side as f32 * s + 0.4)
            }
            Shape::Pool => {
                let side = ((n as f64 / 50.0).sqrt().round() as u32).max(1);
                ([side, 50, side], 1.5 * side as f32 * s + 0.2, 1.4)
            }
        };
        let params = FluidParams {
            spacing: s,
            h: 0.04,
            stiffness: 1600.0,
            domain: Domain::new(Vec3::ZERO, Vec3::new(w, height, w)),
            capacity: counts.iter().product(),
            // `CASCATA_GRID_SPLIT=k`: the neighbour grid's cells a cell size in x (default:
            // the automatic choice, `FluidParams::grid_split`).
            grid_split_x: std::env::var("CASCATA_GRID_SPLIT")
                .ok()
                .and_then(|v| v.parse().ok()),
            ..Default::default()
        };
        Self {
            params,
            counts,
            corner: Vec3::new(0.1, 0.0, 0.1),
        }
    }

    /// Its particle count.
    pub fn n(&self) -> u32 {
        self.counts.iter().product()
    }
}

/// The dam-break column of `column(n)` with `bodies_n` dynamic boxes on a grid above and in the
/// water, and one fixed box in the far corner (so the ground support passes run as with
/// terrain).
pub fn scene(n: u32, bodies_n: u32) -> (FluidParams, u32, Vec3, RigidBodySet, ColliderSet) {
    let c = Column::new(n, Shape::Tower);
    let (bodies, colliders) = bodies_in(&c, bodies_n);
    (c.params, c.counts[0], c.corner, bodies, colliders)
}

/// `bodies_n` dynamic boxes on a grid at 0.3 m over the box of `c` (in and above the water),
/// and one fixed box in the far corner (so the ground support passes run as with terrain).
pub fn bodies_in(c: &Column, bodies_n: u32) -> (RigidBodySet, ColliderSet) {
    let w = c.params.domain.extent().x;
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    let k = (bodies_n as f32).sqrt().ceil() as u32;
    for i in 0..bodies_n {
        let (x, z) = ((i % k) as f32 + 0.5, (i / k) as f32 + 0.5);
        let b = bodies.insert(RigidBodyBuilder::dynamic().translation(Vector::new(
            x * w / k as f32,
            0.3,
            z * w / k as f32,
        )));
        let hs = (0.3 * w / k as f32).min(0.1);
        colliders.insert_with_parent(
            ColliderBuilder::cuboid(hs, hs * 0.5, hs).density(500.0),
            b,
            &mut bodies,
        );
    }
    // A fixed rock in the far corner, so the ground support passes run as with terrain.
    colliders.insert(
        ColliderBuilder::cuboid(0.1 * w, 0.05, 0.1 * w).translation(Vector::new(
            0.85 * w,
            0.05,
            0.85 * w,
        )),
    );
    (bodies, colliders)
}
