//! A raw rapier world and its pipeline, stepped as a game would.

use rapier3d::prelude::*;

/// Everything `PhysicsPipeline::step` needs.
pub struct World {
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
    pub gravity: Vector,
}

impl World {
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
