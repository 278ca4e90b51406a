//! A raw rapier world and its pipeline, stepped as a game would (the scene runner's, and the
//! tests').

use rapier3d::prelude::*;

/// Everything `PhysicsPipeline::step` needs, with rapier's own types.
pub struct RapierWorld {
    pub bodies: RigidBodySet,
    pub colliders: ColliderSet,
    pub pipeline: PhysicsPipeline,
    pub islands: IslandManager,
    pub broad: DefaultBroadPhase,
    pub narrow: NarrowPhase,
    pub joints: ImpulseJointSet,
    pub multibody: MultibodyJointSet,
    pub ccd: CCDSolver,
    pub ip: IntegrationParameters,
    /// Gravity (m/s^2).
    pub gravity: Vector,
}

impl RapierWorld {
    /// An empty world under `gravity`, rapier's default integration parameters.
    pub fn new(gravity: Vector) -> Self {
        Self {
            bodies: RigidBodySet::new(),
            colliders: ColliderSet::new(),
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad: DefaultBroadPhase::new(),
            narrow: NarrowPhase::new(),
            joints: ImpulseJointSet::new(),
            multibody: MultibodyJointSet::new(),
            ccd: CCDSolver::new(),
            ip: IntegrationParameters::default(),
            gravity,
        }
    }

    /// One rapier step of `ip.dt`.
    pub fn step(&mut self) {
        self.pipeline.step(
            self.gravity,
            &self.ip,
            &mut self.islands,
            &mut self.broad,
            &mut self.narrow,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.joints,
            &mut self.multibody,
            &mut self.ccd,
            &(),
            &(),
        );
    }
}
