//! Runs a [`Scene`]: a rapier world and the water coupled to it, frame by frame, with the
//! surface, rendered frames and per-frame metrics.

use super::{BodyKind, BodySpec, RapierWorld, Scene};
use crate::coupling::{CouplingParams, WaterWorld};
use crate::error::Result;
use crate::gpu::Gpu;
use crate::render::{Camera, Renderer, SolidMesh};
use crate::surface::{GpuSurface, SurfaceParams};
use glam::Vec3;
use rapier3d::prelude::*;
use serde::Serialize;

/// One body's state in a frame's metrics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BodyMetrics {
    /// Its index in the scene's `bodies`.
    pub index: usize,
    /// Centre (m).
    pub position: [f32; 3],
    /// Rotation quaternion (x, y, z, w).
    pub rotation: [f32; 4],
    /// Linear velocity (m/s).
    pub velocity: [f32; 3],
}

/// What one frame did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameMetrics {
    pub frame: u64,
    /// Simulated time at the end of the frame (s).
    pub time: f64,
    pub particles: u32,
    /// Totals since the start.
    pub emitted: u64,
    pub drained: u64,
    pub escaped: u32,
    pub non_finite: u32,
    /// Faucets paused for want of capacity.
    pub faucets_paused: u32,
    /// Solver substeps of this frame.
    pub substeps: u64,
    /// 1/2 sum m v^2 (J) and the largest speed (m/s), from a read-back of the particles.
    pub kinetic_energy: f64,
    pub max_speed: f32,
    /// The bodies that exist so far.
    pub bodies: Vec<BodyMetrics>,
    /// GPU time per stage (ms, this frame), where the device has timestamps.
    pub gpu_ms: Vec<(String, f64)>,
}

/// A scene being run.
pub struct SceneRun {
    scene: Scene,
    water: WaterWorld,
    surface: Option<GpuSurface>,
    renderer: Option<Renderer>,
    camera: Camera,
    rapier: RapierWorld,
    /// Per scene body: its rapier handle once it has appeared.
    handles: Vec<Option<RigidBodyHandle>>,
    colors: Vec<(ColliderHandle, [f32; 4])>,
    /// The basin's slabs (rendered but for the walls on the camera's side).
    basin: Vec<ColliderHandle>,
    frame: u64,
    time: f64,
    substeps: u64,
}

impl SceneRun {
    /// Builds the water, its sources and the rapier world (with a floor and walls just outside
    /// the domain's closed faces, so that bodies stay over the water).
    pub fn new(gpu: &Gpu, scene: &Scene) -> Result<Self> {
        let p = scene.fluid_params()?;
        let faucets = scene.faucets(&p)?;
        let sinks = scene.sinks()?;
        let coupling = CouplingParams {
            resolution: scene.resolution,
            ..Default::default()
        };
        let mut water =
            WaterWorld::new(gpu, p, coupling).map_err(|e| super::at("resolution", e))?;
        for (i, (lo, counts)) in scene.block_counts(&p).into_iter().enumerate() {
            water
                .fluid
                .spawn_block(lo, counts)
                .map_err(|e| super::at(&format!("blocks[{i}]"), e))?;
        }
        for f in faucets {
            water.fluid.add_faucet(f)?;
        }
        for s in sinks {
            water.fluid.add_sink(s)?;
        }
        let surface = GpuSurface::new(&water.fluid, SurfaceParams::for_fluid(&p))?;
        let d = p.domain;
        let camera = match scene.camera {
            Some(c) => Camera {
                eye: c.eye.into(),
                target: c.target.into(),
                fov_y: c.fov.0.to_radians(),
                ..Camera::overlooking(d.min, d.max)
            },
            None => Camera::overlooking(d.min, d.max),
        };
        let ip = IntegrationParameters {
            dt: 1.0 / scene.fps.0,
            ..Default::default()
        };
        let mut run = Self {
            scene: scene.clone(),
            water,
            surface: Some(surface),
            renderer: None,
            camera,
            rapier: RapierWorld {
                ip,
                ..RapierWorld::new(p.gravity)
            },
            handles: vec![None; scene.bodies.len()],
            colors: Vec::new(),
            basin: Vec::new(),
            frame: 0,
            time: 0.0,
            substeps: 0,
        };
        run.basin();
        for (i, b) in scene.bodies.iter().enumerate() {
            let _ = b
                .collider()
                .map_err(|e| super::at(&format!("bodies[{i}]"), e))?;
        }
        run.spawn_due();
        Ok(run)
    }

    /// The basin's slabs ([`Scene::basin`]), rendered as the basin.
    fn basin(&mut self) {
        for slab in Scene::basin(self.water.fluid.params()) {
            let (c, e) = (slab.centre, slab.half);
            let h = self
                .rapier
                .colliders
                .insert(ColliderBuilder::cuboid(e.x, e.y, e.z).translation(c));
            self.colors.push((h, [0.62, 0.6, 0.56, 1.0]));
            self.basin.push(h);
        }
    }

    /// Inserts the bodies whose time has come.
    fn spawn_due(&mut self) {
        for i in 0..self.scene.bodies.len() {
            if self.handles[i].is_none() && self.scene.bodies[i].at as f64 <= self.time + 1e-9 {
                let spec = self.scene.bodies[i].clone();
                self.handles[i] = Some(self.insert(&spec));
            }
        }
    }

    fn insert(&mut self, b: &BodySpec) -> RigidBodyHandle {
        let rot = b.rotation_quat();
        let rb = match b.kind {
            BodyKind::Dynamic => RigidBodyBuilder::dynamic().linvel(Vec3::from(b.velocity)),
            BodyKind::Fixed => RigidBodyBuilder::fixed(),
            BodyKind::Kinematic { .. } => RigidBodyBuilder::kinematic_position_based(),
        }
        .translation(b.position.into())
        .rotation(rot.to_scaled_axis())
        .build();
        let h = self.rapier.bodies.insert(rb);
        let collider = b
            .collider()
            .expect("checked in SceneRun::new")
            .density(b.density.0);
        let r = &mut self.rapier;
        let c = r.colliders.insert_with_parent(collider, h, &mut r.bodies);
        self.colors.push((c, b.display_color()));
        h
    }

    /// Where a body dropped under the first faucet appears ([`Scene::drop_under_faucet`]).
    pub fn faucet_drop_point(&self) -> Option<Vec3> {
        self.scene.drop_under_faucet(self.water.fluid.params())
    }

    /// Adds a body now (a game drops one on a key press); returns its index.
    pub fn add_body(&mut self, mut spec: BodySpec) -> Result<usize> {
        let _ = spec.collider()?;
        spec.at = self.time as f32;
        self.scene.bodies.push(spec.clone());
        let h = self.insert(&spec);
        self.handles.push(Some(h));
        Ok(self.handles.len() - 1)
    }

    /// One frame: bodies due appear, kinematic bodies take their path's next position, the
    /// water steps (sources, heightmap, substeps, impulses), rapier steps, the surface is
    /// rebuilt.
    pub fn step(&mut self) -> Result<()> {
        self.spawn_due();
        let next = self.time + self.rapier.ip.dt as f64;
        for (i, spec) in self.scene.bodies.iter().enumerate() {
            if let (Some(x), Some(h)) = (spec.kind.position_at(next as f32), self.handles[i]) {
                self.rapier.bodies[h].set_next_kinematic_translation(x);
            }
        }
        let r = &mut self.rapier;
        self.water.step(&mut r.bodies, &r.colliders, &r.ip)?;
        r.step();
        if let Some(s) = &mut self.surface {
            s.update(&self.water.fluid)?;
        }
        self.frame += 1;
        self.time = next;
        Ok(())
    }

    /// The water and its coupling.
    pub fn water(&self) -> &WaterWorld {
        &self.water
    }

    /// The water and its coupling, mutable (faucets, sinks, spawns).
    pub fn water_mut(&mut self) -> &mut WaterWorld {
        &mut self.water
    }

    /// The scene as given (with bodies added since).
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Rapier's bodies and colliders.
    pub fn rapier(&self) -> (&RigidBodySet, &ColliderSet) {
        (&self.rapier.bodies, &self.rapier.colliders)
    }

    /// Scene body `index`, once it has appeared.
    pub fn body(&self, index: usize) -> Option<&RigidBody> {
        self.handles
            .get(index)
            .copied()
            .flatten()
            .map(|h| &self.rapier.bodies[h])
    }

    /// The water surface.
    pub fn surface(&mut self) -> Option<&mut GpuSurface> {
        self.surface.as_mut()
    }

    /// Frames stepped, and the simulated time (s).
    pub fn clock(&self) -> (u64, f64) {
        (self.frame, self.time)
    }

    /// Turns per-stage GPU timestamps on (where the device has them); they then fill
    /// [`FrameMetrics::gpu_ms`]. Returns whether they are on.
    pub fn set_profiling(&mut self, on: bool) -> bool {
        self.water.fluid.set_profiling(on)
    }

    /// The last frame's metrics. Waits for the GPU and reads the particles back.
    pub fn metrics(&mut self) -> Result<FrameMetrics> {
        let st = self.water.fluid.stats_sync()?;
        let p = self.water.fluid.particles()?;
        let mass = self.water.fluid.params().particle_mass();
        let bodies = (0..self.handles.len())
            .filter_map(|i| {
                self.body(i).map(|b| BodyMetrics {
                    index: i,
                    position: b.translation().to_array(),
                    rotation: b.rotation().to_array(),
                    velocity: b.linvel().to_array(),
                })
            })
            .collect();
        let t = self.water.fluid.timings();
        let gpu_ms = t
            .passes
            .iter()
            .map(|p| (p.name.to_string(), p.total_ms / t.steps.max(1) as f64))
            .collect();
        self.water.fluid.reset_timings();
        let m = FrameMetrics {
            frame: self.frame,
            time: self.time,
            particles: st.alive,
            emitted: st.emitted,
            drained: st.drained,
            escaped: st.removed_escaped,
            non_finite: st.removed_non_finite,
            faucets_paused: st.faucets_paused,
            substeps: st.substeps - self.substeps,
            kinetic_energy: p.kinetic_energy(mass),
            max_speed: p.max_speed(),
            bodies,
            gpu_ms,
        };
        self.substeps = st.substeps;
        Ok(m)
    }

    /// The solids as the water sees them, coloured; the basin's walls on the camera's side are
    /// left out so that they do not hide the water.
    pub fn solid_meshes(&self) -> Vec<SolidMesh> {
        let d = self.water.fluid.params().domain;
        let centre = (d.min + d.max) * 0.5;
        let towards = self.camera.eye - centre;
        self.colors
            .iter()
            .filter_map(|&(h, color)| {
                let c = self.rapier.colliders.get(h)?;
                let p = c.translation();
                let near_wall = self.basin.contains(&h)
                    && (p.y > d.min.y)
                    && (p - centre).with_y(0.0).dot(towards.with_y(0.0)) > 0.0;
                if near_wall {
                    return None;
                }
                SolidMesh::from_collider(c, color).ok()
            })
            .collect()
    }

    /// Renders the frame (solids and water) from the scene's camera.
    pub fn render(&mut self, width: u32, height: u32) -> Result<image::RgbaImage> {
        let gpu = self.water.fluid.gpu().clone();
        if self
            .renderer
            .as_ref()
            .is_none_or(|r| r.size() != (width, height))
        {
            self.renderer = Some(Renderer::new(&gpu, width, height)?);
        }
        let solids = self.solid_meshes();
        let r = self.renderer.as_mut().expect("made above");
        r.render(&self.camera, &solids, self.surface.as_ref())
    }
}
