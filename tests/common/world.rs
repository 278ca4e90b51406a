//! A raw rapier world and its pipeline, stepped as a game would: the crate's own.

#[allow(unused_imports)]
pub use cascata::scene::RapierWorld as World;

use rapier3d::prelude::*;

/// The basin for rapier around a domain `side` x `side` with its floor at y = 0: a floor with
/// its top at y = 0 and walls `2 wall` high just outside the domain.
#[allow(dead_code)]
pub fn basin(w: &mut World, side: f32, wall: f32) {
    let c = 0.5 * side;
    w.colliders
        .insert(ColliderBuilder::cuboid(side, 0.05, side).translation(Vector::new(c, -0.05, c)));
    let hw = c + 0.1;
    for (x, z, hx, hz) in [
        (-0.05, c, 0.05, hw),
        (side + 0.05, c, 0.05, hw),
        (c, -0.05, hw, 0.05),
        (c, side + 0.05, hw, 0.05),
    ] {
        w.colliders
            .insert(ColliderBuilder::cuboid(hx, wall, hz).translation(Vector::new(x, wall, z)));
    }
}
