//! GPU heightmap against parry ray casts, for every shape type, rotated.

mod common;
use cascata::coupling::bodies::{solids, visible_colliders};
use cascata::coupling::table::BodyTable;
use cascata::heightmap::*;
use cascata::params::Domain;
use glam::{Quat, Vec3};
use rand::Rng;
use rapier3d::prelude::*;

fn scene(r: &mut rand::rngs::StdRng) -> (RigidBodySet, ColliderSet) {
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    let shapes: Vec<SharedShape> = vec![
        SharedShape::ball(0.12),
        SharedShape::cuboid(0.12, 0.06, 0.09),
        SharedShape::capsule_y(0.06, 0.07),
        SharedShape::cylinder(0.07, 0.1),
        SharedShape::cone(0.08, 0.1),
        SharedShape::round_cuboid(0.08, 0.05, 0.07, 0.03),
        SharedShape::round_cylinder(0.06, 0.08, 0.02),
        SharedShape::round_cone(0.06, 0.08, 0.02),
        SharedShape::convex_hull(&[
            Vector::new(0.0, 0.1, 0.0),
            Vector::new(0.1, -0.05, 0.0),
            Vector::new(-0.08, -0.05, 0.08),
            Vector::new(-0.05, -0.05, -0.1),
        ])
        .unwrap(),
        SharedShape::round_convex_hull(
            &[
                Vector::new(0.0, 0.08, 0.0),
                Vector::new(0.08, -0.04, 0.0),
                Vector::new(-0.06, -0.04, 0.06),
                Vector::new(-0.04, -0.04, -0.08),
            ],
            0.02,
        )
        .unwrap(),
        SharedShape::triangle(
            Vector::new(-0.1, 0.0, -0.1),
            Vector::new(0.1, 0.05, -0.1),
            Vector::new(0.0, 0.1, 0.1),
        ),
        SharedShape::round_triangle(
            Vector::new(-0.08, 0.0, -0.08),
            Vector::new(0.08, 0.04, -0.08),
            Vector::new(0.0, 0.08, 0.08),
            0.02,
        ),
        SharedShape::trimesh(
            vec![
                Vector::new(-0.12, 0.0, -0.1),
                Vector::new(0.12, 0.1, -0.1),
                Vector::new(0.12, 0.1, 0.1),
                Vector::new(-0.12, 0.0, 0.1),
            ],
            vec![[0, 1, 2], [0, 2, 3]],
        )
        .unwrap(),
        SharedShape::compound(vec![
            (
                Pose::from_translation(Vector::new(-0.05, 0.0, 0.0)),
                SharedShape::ball(0.06),
            ),
            (
                Pose::from_translation(Vector::new(0.06, 0.0, 0.0)),
                SharedShape::cuboid(0.05, 0.05, 0.05),
            ),
        ]),
    ];
    // A 4 x 4 layout on a 2 x 2 m domain, 0.5 m apart (no two shapes overlap in x-z); odd
    // slots and the ball are dynamic bodies, the others fixed. The ball's top and bottom are
    // comparable whatever its rotation (see the precondition below).
    for (k, s) in shapes.into_iter().enumerate() {
        let c = Vector::new(
            0.25 + 0.5 * (k % 4) as f32,
            r.random_range(0.3..0.6),
            0.25 + 0.5 * (k / 4) as f32,
        );
        let rot = Quat::from_euler(
            glam::EulerRot::XYZ,
            r.random_range(-1.0..1.0),
            r.random_range(-3.0..3.0),
            r.random_range(-1.0..1.0),
        );
        let body = if k % 2 == 1 || k == 0 {
            RigidBodyBuilder::dynamic()
        } else {
            RigidBodyBuilder::fixed()
        };
        let b = bodies.insert(body.pose(Pose::from_parts(c, rot)));
        colliders.insert_with_parent(ColliderBuilder::new(s), b, &mut bodies);
    }
    // Static terrain and a tilted ground plane (no body), and a sensor the water must not see.
    let hf = Array2::from_fn(9, 9, |i, j| {
        0.05 * ((i as f32 * 0.7).sin() + (j as f32 * 0.5).cos())
    });
    colliders.insert(
        ColliderBuilder::heightfield(hf, Vector::new(0.4, 1.0, 0.4))
            .translation(Vector::new(1.75, 0.2, 1.75)),
    );
    colliders.insert(
        ColliderBuilder::new(SharedShape::halfspace(
            Vector::new(0.1, 1.0, 0.05).normalize(),
        ))
        .translation(Vector::new(0.0, 0.05, 0.0)),
    );
    colliders.insert(
        ColliderBuilder::ball(0.3)
            .sensor(true)
            .translation(Vector::new(1.0, 0.5, 1.0)),
    );
    (bodies, colliders)
}

/// Texels whose height and normal a ray cast pins down. Excluded: the silhouette band, 2
/// texels around an owner change; creases (a cylinder's rim, a box edge), where the normal
/// jumps between texels and either side's normal is right: neighbours' normals more than 20
/// degrees apart; near-vertical surfaces (|n_y| < 0.25), where a tessellation offset of a
/// fraction of a texel moves the height a lot; empty texels.
fn comparable(c: &[Texel], [nx, nz]: [u32; 2]) -> Vec<bool> {
    let at = |i: i32, k: i32| {
        (k.clamp(0, nz as i32 - 1) * nx as i32 + i.clamp(0, nx as i32 - 1)) as usize
    };
    let mut out = vec![false; c.len()];
    for k in 0..nz as i32 {
        for i in 0..nx as i32 {
            let t = at(i, k);
            let edge =
                (-2..=2).any(|dk| (-2..=2).any(|di| c[at(i + di, k + dk)].owner != c[t].owner));
            let crease = (-1..=1)
                .any(|dk| (-1..=1).any(|di| c[at(i + di, k + dk)].normal.dot(c[t].normal) < 0.94));
            out[t] = !(edge
                || crease
                || c[t].owner == 0 && c[t].height.abs() > 1e29
                || c[t].normal.y.abs() < 0.25);
        }
    }
    out
}

/// Compares one layer (every slot in use) of the GPU raster with its ray-cast twin on the
/// comparable texels; returns how many were compared.
fn compare(raster: &HeightmapRaster, spec: &HeightmapSpec, solids: &[Solid], layer: Layer) -> u32 {
    let [nx, nz] = spec.resolution;
    let g = raster.read_layer(layer).unwrap();
    let c = cpu_heightmap(spec, solids, layer);
    let mut compared = 0;
    let mut worst: Vec<f32> = Vec::new();
    assert_eq!(g.len(), c.len(), "{layer:?}: slots in use differ");
    let n = (nx * nz) as usize;
    let mut mask = Vec::new();
    for slot in c.chunks(n) {
        mask.extend(comparable(slot, spec.resolution));
    }
    for t in 0..g.len() {
        let (i, k) = ((t % n) as u32 % nx, (t % n) as u32 / nx);
        {
            if !mask[t] {
                continue;
            }
            assert_eq!(g[t].owner, c[t].owner, "{layer:?} texel ({i}, {k})");
            if std::env::var("HM_DEBUG").is_ok() {
                let e = (g[t].height - c[t].height).abs();
                let o = c[t].owner as usize;
                if worst.len() <= o {
                    worst.resize(o + 1, 0.0f32);
                }
                worst[o] = worst[o].max(e);
                continue;
            }
            assert!(
                (g[t].height - c[t].height).abs() < 1e-3,
                "{layer:?} texel ({i}, {k}): gpu {} cpu {}",
                g[t].height,
                c[t].height
            );
            let ang = g[t]
                .normal
                .normalize()
                .dot(c[t].normal)
                .clamp(-1.0, 1.0)
                .acos()
                .to_degrees();
            assert!(
                ang < 5.0,
                "{layer:?} texel ({i}, {k}): normals {} vs {} ({ang} deg)",
                g[t].normal,
                c[t].normal
            );
            compared += 1;
        }
    }
    if std::env::var("HM_DEBUG").is_ok() {
        eprintln!("{layer:?} worst per owner {worst:?}");
    }
    compared
}

/// The occupancy the GPU built after the layer passes against its CPU twin over the layers
/// read back, texel for texel (exact: both are bits of the same texels). Returns how many
/// texels hold each slot's bit and the ground's.
fn check_occupancy(raster: &HeightmapRaster) -> [usize; MOVING_SLOTS as usize + 1] {
    let g = raster.read_layer(Layer::Ground).unwrap();
    let top = raster.read_layer(Layer::MovingTop).unwrap();
    let cpu = occupancy(&g, &top, raster.slots());
    let gpu = raster.read_occupancy().unwrap();
    assert_eq!(gpu.len(), cpu.len());
    let wrong = gpu.iter().zip(&cpu).filter(|(a, b)| a != b).count();
    assert_eq!(
        wrong, 0,
        "{wrong} texels' occupancy differ from the layers'"
    );
    std::array::from_fn(|k| {
        let bit = if k == MOVING_SLOTS as usize {
            GROUND_BIT
        } else {
            1 << k
        };
        gpu.iter().filter(|&&o| o & bit != 0).count()
    })
}

#[test]
fn gpu_heightmap_matches_ray_casts_for_every_shape() {
    let gpu = common::gpu();
    let mut r = common::rng("gpu_heightmap_matches_ray_casts_for_every_shape");
    let (bodies, colliders) = scene(&mut r);
    let spec = HeightmapSpec {
        domain: Domain::new(Vec3::ZERO, Vec3::new(2.0, 1.0, 2.0)),
        resolution: [256, 256],
        y_margin: 1.0,
    };
    let mut table = BodyTable::default();
    let visible = visible_colliders(
        &bodies,
        &colliders,
        InteractionGroups::all(),
        &mut table,
        &mut Vec::new(),
    );
    assert_eq!(visible.len(), 16, "the sensor is left out");
    let solids = solids(&colliders, &visible);
    let mut raster = HeightmapRaster::new(&gpu, spec).unwrap();
    let scope = gpu.scope();
    let mut enc = gpu.device.create_command_encoder(&Default::default());
    raster.encode(&mut enc, &solids);
    gpu.submit([enc.finish()]);
    scope.finish("raster").unwrap();
    assert!(raster.skipped().is_empty());
    for layer in [Layer::Ground, Layer::MovingTop, Layer::MovingBottom] {
        let compared = compare(&raster, &spec, &solids, layer);
        // Precondition, true for every seed: the ball alone (r = 0.12 m, 15.4 texels) leaves a
        // disc of about 12.9 texels' radius in each moving layer once its |n_y| < 0.25 rim and
        // the 2-texel edge band are cut (about 520 texels); the ground has the tilted plane.
        assert!(compared > 400, "{layer:?}: only {compared} texels compared");
    }
    // The same preconditions hold for the occupancy's bits: the ball's disc in slot 0, the
    // tilted plane in the ground.
    let held = check_occupancy(&raster);
    assert!(
        held[0] > 400 && held[MOVING_SLOTS as usize] > 400,
        "occupancy {held:?}"
    );
}

#[test]
fn the_ground_layer_is_drawn_again_only_when_a_fixed_solid_changes() {
    // The ground pass is left out while the fixed solids are those it was drawn with: the
    // layer must still match the ray casts then, and be drawn again once one moves.
    let gpu = common::gpu();
    let mut r = common::rng("the_ground_layer_is_drawn_again_only_when_a_fixed_solid_changes");
    let (mut bodies, mut colliders) = scene(&mut r);
    let spec = HeightmapSpec {
        domain: Domain::new(Vec3::ZERO, Vec3::new(2.0, 1.0, 2.0)),
        resolution: [256, 256],
        y_margin: 1.0,
    };
    let mut raster = HeightmapRaster::new(&gpu, spec).unwrap();
    let mut table = BodyTable::default();
    let mut frame =
        |raster: &mut HeightmapRaster, bodies: &RigidBodySet, colliders: &ColliderSet| {
            let visible = visible_colliders(
                bodies,
                colliders,
                InteractionGroups::all(),
                &mut table,
                &mut Vec::new(),
            );
            let solids = solids(colliders, &visible);
            let mut enc = gpu.device.create_command_encoder(&Default::default());
            raster.encode(&mut enc, &solids);
            gpu.submit([enc.finish()]);
            let compared = compare(raster, &spec, &solids, Layer::Ground);
            assert!(compared > 400, "only {compared} ground texels compared");
        };
    frame(&mut raster, &bodies, &colliders);
    frame(&mut raster, &bodies, &colliders);
    assert_eq!(
        raster.ground_draws(),
        1,
        "the same fixed solids drawn again"
    );
    // A dynamic body moves: the ground stays.
    let (b, _) = bodies.iter().find(|(_, b)| b.is_dynamic()).unwrap();
    let t = bodies[b].translation() + Vector::new(0.0, 0.1, 0.0);
    bodies[b].set_translation(t, true);
    bodies.propagate_modified_body_positions_to_colliders(&mut colliders);
    frame(&mut raster, &bodies, &colliders);
    assert_eq!(raster.ground_draws(), 1, "a moving body redrew the ground");
    // The terrain (a fixed collider) moves by up to a tenth of a metre: drawn again, and right.
    let (h, _) = colliders
        .iter()
        .find(|(_, c)| c.shape().as_heightfield().is_some())
        .unwrap();
    // Along x by whole texels, so that its triangles' edges fall where they fell at the start
    // (a texel centre on a shallow crease sees either side's normal, which the comparison's
    // 5 degrees do not allow: CI's seed 127466063822929 moved it by a fraction of a texel).
    let texel = spec.domain.extent().x / spec.resolution[0] as f32;
    let texels = r.random_range(1..=12) as f32 * if r.random_bool(0.5) { 1.0 } else { -1.0 };
    let shift = Vector::new(texels * texel, r.random_range(0.01..0.1), 0.0);
    let t = colliders[h].translation() + shift;
    colliders[h].set_translation(t);
    frame(&mut raster, &bodies, &colliders);
    assert_eq!(raster.ground_draws(), 2, "the moved terrain was not drawn");
    raster.redraw_ground();
    frame(&mut raster, &bodies, &colliders);
    assert_eq!(raster.ground_draws(), 3, "redraw_ground was not heeded");
}

/// Asserts that every texel `cpu` leaves empty with nothing within 2 texels is empty in `gpu`
/// (owner 0, height `empty`), slot by slot; returns how many were checked.
fn check_empty(gpu: &[Texel], cpu: &[Texel], [nx, nz]: [u32; 2], layer: Layer, empty: f32) -> u32 {
    let (nx, nz) = (nx as i64, nz as i64);
    let n = (nx * nz) as usize;
    let mut checked = 0;
    for (gs, cs) in gpu.chunks(n).zip(cpu.chunks(n)) {
        for k in 2..nz - 2 {
            for i in 2..nx - 2 {
                let near = |di: i64, dk: i64| cs[((k + dk) * nx + i + di) as usize].owner;
                if (-2..=2).any(|dk| (-2..=2).any(|di| near(di, dk) != 0)) {
                    continue;
                }
                let t = &gs[(k * nx + i) as usize];
                assert!(
                    t.owner == 0 && t.height == empty,
                    "{layer:?} texel ({i}, {k}): owner {}, height {} where nothing is",
                    t.owner,
                    t.height
                );
                checked += 1;
            }
        }
    }
    checked
}

#[test]
fn texels_a_body_left_are_empty_the_next_frame() {
    // The layers are cleared before each frame's passes draw into them: where the moving
    // bodies were last frame and are no longer, the moving layers read empty (owner 0, no
    // surface), as the ray casts of the new poses say.
    let gpu = common::gpu();
    let mut r = common::rng("texels_a_body_left_are_empty_the_next_frame");
    let (mut bodies, mut colliders) = scene(&mut r);
    let spec = HeightmapSpec {
        domain: Domain::new(Vec3::ZERO, Vec3::new(2.0, 1.0, 2.0)),
        resolution: [256, 256],
        y_margin: 1.0,
    };
    let mut raster = HeightmapRaster::new(&gpu, spec).unwrap();
    let mut table = BodyTable::default();
    let mut frame =
        |raster: &mut HeightmapRaster, bodies: &RigidBodySet, colliders: &ColliderSet| {
            let visible = visible_colliders(
                bodies,
                colliders,
                InteractionGroups::all(),
                &mut table,
                &mut Vec::new(),
            );
            let solids = solids(colliders, &visible);
            let mut enc = gpu.device.create_command_encoder(&Default::default());
            raster.encode(&mut enc, &solids);
            gpu.submit([enc.finish()]);
            let (top, bottom) = (
                compare(raster, &spec, &solids, Layer::MovingTop),
                compare(raster, &spec, &solids, Layer::MovingBottom),
            );
            assert!(
                top > 400 && bottom > 400,
                "{top} / {bottom} texels compared"
            );
            // Texels the ray casts leave empty, 2 texels clear of any surface (the
            // tessellation's silhouette band): empty on the GPU too, owner 0 and the layer's
            // empty height (a layer not cleared keeps the last frame's bodies, or zeros).
            let mut checked = 0;
            for (layer, empty) in [
                (Layer::MovingTop, NO_SURFACE),
                (Layer::MovingBottom, NO_BOTTOM),
            ] {
                let g = raster.read_layer(layer).unwrap();
                let c = cpu_heightmap(&spec, &solids, layer);
                checked += check_empty(&g, &c, spec.resolution, layer, empty);
            }
            checked
        };
    let before = frame(&mut raster, &bodies, &colliders);
    // Every dynamic body 0.1-0.12 m along x or z: a strip of its old footprint is left (the
    // shapes are 0.14-0.26 m across), and it stays inside the domain (cells 0.5 m apart, the
    // nearest centre 0.25 m from an edge).
    let moved: Vec<RigidBodyHandle> = bodies
        .iter()
        .filter(|(_, b)| b.is_dynamic())
        .map(|(h, _)| h)
        .collect();
    for h in moved {
        let d = r.random_range(0.1..0.12) * if r.random_bool(0.5) { 1.0 } else { -1.0 };
        let step = if r.random_bool(0.5) {
            Vector::new(d, 0.0, 0.0)
        } else {
            Vector::new(0.0, 0.0, d)
        };
        let t = bodies[h].translation() + step;
        bodies[h].set_translation(t, true);
    }
    bodies.propagate_modified_body_positions_to_colliders(&mut colliders);
    let after = frame(&mut raster, &bodies, &colliders);
    assert!(
        before > 1000 && after > 1000,
        "{before} / {after} empty texels"
    );
}

#[test]
fn bodies_over_one_another_keep_the_water_between_them() {
    // 2..=MOVING_SLOTS moving boxes and balls stacked in one column with gaps of 0.05-0.1 m
    // between them (a pile under a faucet): each is drawn into its own slot, GPU and ray casts
    // agree on every slot, and the gaps are free while every body's inside is solid and owned
    // by that body.
    let gpu = common::gpu();
    let mut r = common::rng("bodies_over_one_another_keep_the_water_between_them");
    let spec = HeightmapSpec {
        domain: Domain::new(Vec3::ZERO, Vec3::new(1.0, 2.0, 1.0)),
        resolution: [128, 128],
        y_margin: 1.0,
    };
    let count = r.random_range(2..=MOVING_SLOTS as usize);
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    let mut y = 0.1;
    let mut spans = Vec::new();
    let mut handles = Vec::new();
    for k in 0..count {
        let half = r.random_range(0.07..0.12f32);
        let shape = if k % 2 == 0 {
            SharedShape::cuboid(half, half * 0.6, half)
        } else {
            SharedShape::ball(half)
        };
        let hy = if k % 2 == 0 { half * 0.6 } else { half };
        let c = Vector::new(
            0.5 + r.random_range(-0.03..0.03),
            y + hy,
            0.5 + r.random_range(-0.03..0.03),
        );
        spans.push((c, hy));
        y += 2.0 * hy + r.random_range(0.05..0.1);
        let b = bodies.insert(RigidBodyBuilder::dynamic().translation(c));
        colliders.insert_with_parent(ColliderBuilder::new(shape), b, &mut bodies);
        handles.push(b);
    }
    let mut table = BodyTable::default();
    let visible = visible_colliders(
        &bodies,
        &colliders,
        InteractionGroups::all(),
        &mut table,
        &mut Vec::new(),
    );
    let solids = solids(&colliders, &visible);
    let (slot_of, used) = moving_slots(&spec, &solids);
    assert_eq!(
        used as usize, count,
        "one slot per body of the pile: {slot_of:?}"
    );
    let mut raster = HeightmapRaster::new(&gpu, spec).unwrap();
    let scope = gpu.scope();
    let mut enc = gpu.device.create_command_encoder(&Default::default());
    raster.encode(&mut enc, &solids);
    gpu.submit([enc.finish()]);
    scope.finish("raster").unwrap();
    assert_eq!(raster.slots(), used);
    for layer in [Layer::MovingTop, Layer::MovingBottom] {
        // Each body's top and bottom: a ball of r >= 0.07 m is a disc of 9 texels' radius,
        // about 6.5 once its steep rim (|n_y| < 0.25) and the 2-texel edge band are cut: about
        // 130 texels; a box's face is larger.
        let compared = compare(&raster, &spec, &solids, layer);
        assert!(
            compared as usize > 30 * count,
            "{layer:?}: only {compared} texels compared"
        );
    }
    // Each slot of the pile holds its body's disc (at least the 30 texels compared above).
    let held = check_occupancy(&raster);
    assert!(held[..count].iter().all(|&n| n > 30), "occupancy {held:?}");
    let [g, top, bottom] = common::heightmap::read(&raster);
    let layers = Layers {
        spec: &spec,
        ground: &g,
        top: &top,
        bottom: &bottom,
        bodies: &[],
        radius: 0.0,
    };
    for (k, (c, hy)) in spans.iter().enumerate() {
        let owner = table.get(handles[k]).unwrap() + 1;
        let inside = Vec3::new(c.x, c.y, c.z);
        assert_eq!(layers.solid_at(inside), 2, "body {k}'s centre is not solid");
        assert_eq!(
            layers.moving_at(inside).top.owner,
            owner,
            "body {k}'s centre owner"
        );
        if k + 1 < count {
            let (n, nh) = spans[k + 1];
            let gap = 0.5 * ((c.y + hy) + (n.y - nh));
            assert_eq!(
                layers.solid_at(Vec3::new(c.x, gap, c.z)),
                0,
                "the gap above body {k} is solid"
            );
        }
    }
}

#[test]
fn each_layer_pass_draws_nearer_than_every_pass_before_it() {
    // The layer passes share one depth clear a frame (`passes::depth_band`): for every pass
    // count a frame can have (a ground pass and two a moving slot), each band lies in [0, 1],
    // is wide, and ends strictly nearer than the previous band begins (every count checked).
    for count in 1..=1 + 2 * MOVING_SLOTS as usize {
        let mut before = f32::INFINITY;
        for pass in 0..count {
            let (near, far) = passes::depth_band(pass, count);
            assert!(
                (0.0..=1.0).contains(&near) && (0.0..=1.0).contains(&far),
                "pass {pass} of {count}: [{near}, {far}]"
            );
            assert!(
                far - near > 0.99 / count as f32,
                "pass {pass} of {count}: narrow"
            );
            assert!(
                far < before,
                "pass {pass} of {count}: {far} not nearer than {before}"
            );
            before = near;
        }
    }
}
