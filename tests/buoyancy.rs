//! Water holding bodies up: a light flat box floats at Archimedes' draft, a dense one sinks.

mod common;
use cascata::coupling::{CouplingParams, Readback, WaterWorld};
use cascata::{Domain, FluidParams, Solver};
use common::world::World;
use glam::Vec3;
use rapier3d::prelude::*;

/// A 0.6 x 0.6 m basin with 0.16 m of water (s = 0.025 m) and a flat 0.4 x 0.1 x 0.4 m box of
/// `density` released at rest, after the water settled for 0.5 s, with its bottom on the water. Returns the box's bottom height
/// (m) over the last `average` of `seconds`, and the water's still level without the box (m).
fn drop_box(solver: Solver, density: f32, seconds: f32, average: f32) -> (f32, f32, FluidParams) {
    let r = drop_box_with(
        solver,
        density,
        seconds,
        average,
        Readback::Sync,
        Vec3::ZERO,
    );
    (r.mean_bottom, r.level, r.params)
}

struct Drop {
    mean_bottom: f32,
    highest_after_entry: f32,
    level: f32,
    params: FluidParams,
    /// The body's vertical velocity (m/s) in each of the last `average` frames, as rapier
    /// reports it after its step (what game code reads).
    vy: Vec<f32>,
    /// The body's bottom height (m) in each of the last `average` frames.
    bottoms: Vec<f32>,
    /// The largest |angvel| (rad/s) and horizontal |linvel| (m/s) over those frames.
    worst_spin: f32,
    worst_drift: f32,
}

/// `drop_box` with the read-back mode and the release point: `release.y` above the water,
/// `release.x` and `.z` off the basin's centre (m).
fn drop_box_with(
    solver: Solver,
    density: f32,
    seconds: f32,
    average: f32,
    readback: Readback,
    release: Vec3,
) -> Drop {
    let plate = SharedShape::cuboid(0.2, 0.05, 0.2);
    drop_body(
        solver, plate, 0.05, density, seconds, average, readback, release,
    )
}

/// `drop_box_with` for any shape of half-height `half` (m) about its centre.
#[allow(clippy::too_many_arguments)] // one trial's settings, named at each call
fn drop_body(
    solver: Solver,
    shape: SharedShape,
    half: f32,
    density: f32,
    seconds: f32,
    average: f32,
    readback: Readback,
    release: Vec3,
) -> Drop {
    let gpu = common::gpu();
    let mut w = World::new(Vector::new(0.0, -9.81, 0.0));
    let (side, height) = (0.6, 0.5);
    common::world::basin(&mut w, side, 0.5);
    let s = 0.025;
    let layers = 7;
    let level = layers as f32 * s;
    let p = FluidParams {
        solver,
        spacing: s,
        h: 2.0 * s,
        stiffness: 400.0,
        domain: Domain::new(Vec3::ZERO, Vec3::new(side, height, side)),
        capacity: 24 * 24 * layers,
        ..Default::default()
    };
    let cp = CouplingParams {
        resolution: [96, 96],
        readback,
        ..Default::default()
    };
    let mut water = WaterWorld::new(&gpu, p, cp).unwrap();
    water
        .fluid
        .spawn_block(Vec3::ZERO, [24, layers, 24])
        .unwrap();
    // The water settles first (a lattice start is not hydrostatic), then the box is released
    // at rest just above it (one spacing above the still level: the surface particles stand
    // a little above the level, and water spawned inside a body splashes).
    for _ in 0..30 {
        water.step(&mut w.bodies, &w.colliders, &w.ip).unwrap();
        w.step();
    }
    let body = w.bodies.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(
                0.3 + release.x,
                level + s + release.y + half,
                0.3 + release.z,
            ))
            .can_sleep(false),
    );
    w.colliders.insert_with_parent(
        ColliderBuilder::new(shape).density(density).friction(0.0),
        body,
        &mut w.bodies,
    );
    let frames = (seconds / w.ip.dt).round() as u32;
    let last = (average / w.ip.dt).round() as u32;
    let mut sum = 0.0;
    let mut highest = f32::MIN;
    let mut entered = false;
    let mut vy = Vec::new();
    let mut bottoms = Vec::new();
    let (mut worst_spin, mut worst_drift) = (0.0f32, 0.0f32);
    for f in 0..frames {
        water.step(&mut w.bodies, &w.colliders, &w.ip).unwrap();
        w.step();
        let y = w.bodies[body].translation().y - half;
        if f % 10 == 0 {
            eprintln!("frame {f}: box bottom {y:.4} m");
        }
        entered |= y < level;
        if entered {
            highest = highest.max(y);
        }
        if f >= frames - last {
            sum += y;
            let rb = &w.bodies[body];
            vy.push(rb.linvel().y);
            worst_spin = worst_spin.max(rb.angvel().length());
            worst_drift = worst_drift.max(Vec3::new(rb.linvel().x, 0.0, rb.linvel().z).length());
            bottoms.push(y);
        }
    }
    let stats = water.fluid.stats_sync().unwrap();
    eprintln!(
        "{:.2} substeps a frame over {} frames",
        stats.substeps as f64 / (frames + 30) as f64,
        frames + 30
    );
    assert_eq!(stats.alive, 24 * 24 * layers, "particles lost: {stats:?}");
    Drop {
        mean_bottom: sum / last as f32,
        highest_after_entry: highest,
        level,
        params: p,
        vy,
        bottoms,
        worst_spin,
        worst_drift,
    }
}

/// Archimedes' draft from the box's bottom (m), the still level without the box (m) and the
/// basin and box areas: the level rises by a D / A as the box displaces water, so
/// D = (L0 - bottom) / (1 - a / A).
fn draft(bottom: f32, level: f32) -> f32 {
    let (a, area) = (0.16, 0.36);
    (level - bottom) / (1.0 - a / area)
}

fn a_light_box_floats_at_half_its_height(solver: Solver) {
    // Archimedes: a box of density 500 kg/m^3 floats with half of its 0.1 m height under the
    // water line.
    let (bottom, level, _) = drop_box(solver, 500.0, 1.5, 0.5);
    let d = draft(bottom, level);
    eprintln!("bottom {bottom:.4} m, still level {level:.4} m, draft {d:.4} m (Archimedes 0.05 m)");
    // Within 10 % of its size (its 0.1 m height), the criterion every floating shape is held
    // to (the ball below): measured 0.053 m under PBF (its bodies' virtual fluid, begun a
    // quarter spacing behind the faces; 0.042-0.044 m with it at the faces and the water
    // keeping its whole push), 0.046 m under WCSPH (contacts alone).
    assert!(
        (d - 0.05).abs() <= 0.1 * 0.1,
        "submerged depth {d:.4} m, want 0.05 m +- 0.01 m"
    );
}

fn a_dense_box_sinks_to_the_floor(solver: Solver) {
    let (bottom, _, p) = drop_box(solver, 2000.0, 1.5, 0.1);
    // Water squeezed out from under a 0.4 m plate drains slowly at the last layers: "on the
    // floor" is within two particle spacings of it.
    assert!(
        bottom < 2.0 * p.spacing,
        "the box's bottom stays at {bottom:.4} m"
    );
}

fn a_box_dropped_with_async_readback_is_not_thrown_out(solver: Solver) {
    // Impulses one frame late: the body must still not overrun the water and be thrown back.
    let above = 0.1;
    let d = drop_box_with(
        solver,
        500.0,
        1.0,
        0.3,
        Readback::Async,
        Vec3::new(0.0, above, 0.0),
    );
    let release = d.level + d.params.spacing + above;
    eprintln!(
        "highest after entry {:.4} m (released at {release:.4} m), mean bottom {:.4} m",
        d.highest_after_entry, d.mean_bottom
    );
    assert!(
        d.highest_after_entry < d.level + d.params.spacing,
        "thrown out: bottom rose to {:.4} m after entering the water",
        d.highest_after_entry
    );
    assert!(
        d.mean_bottom > 2.0 * d.params.spacing && d.mean_bottom < d.level,
        "not afloat: bottom {:.4} m",
        d.mean_bottom
    );
}

fn a_floating_box_reads_at_rest_with_async_readback(solver: Solver) {
    // In Async the frame-late sums are predicted and applied as a force over rapier's step, as
    // gravity is (coupling::bodies::ImpulseApplier). Without the prediction a body at rest read
    // -g dt every frame; an impulse at the start of the step reads -3/8 g dt after rapier's
    // four substeps, as Sync (true sums as impulses) does. Mean vertical velocity over the
    // last second, against g dt = 0.16 m/s, in every trial.
    //
    // Frame by frame what is left is the water's own noise: on a box held still at its draft
    // the water's force varies by 11 % (std) from frame to frame under PBF, 0.018 m/s of this
    // 8 kg box's velocity, and the box's rocking, which is chaotic: any change to the water's
    // rounding, or a release a millimetre aside, gives another trajectory. Over 14 releases
    // 0-6 mm aside (two builds, session 31) the largest |v_y| of a trial's last second spread
    // over 0.041-0.094 m/s, its mean |v_y| over 0.012-0.025 and its spin over 0.31-0.67
    // rad/s, so a trial's largest frame (an extreme of 60) is no bound. Five releases, 0-4
    // mm aside, and the frames of all five pooled: the 95th percentile of |v_y| and the mean
    // |v_y|, and the median trial's spin, against bounds 1.5x what they read (p95 0.041 m/s,
    // mean 0.016 m/s, spin 0.44 rad/s; with XSPH one iteration behind the final positions,
    // tried and dropped: 0.057, 0.021, 0.54, BENCHMARKS run 50). Under PBF
    // the bodies' friction (coupling::friction) keeps the box from drifting into the basin's
    // wall: without it the box hit the wall, whose squeezed water threw it up (0.30 m/s).
    // WCSPH, with no friction by default: 0.092 m/s largest, mean |v_y| 0.035, for the centre
    // release (before the contacts' water carried its share of the weight: 0.103, 0.031;
    // earlier 0.155, 0.044).
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
    let shifts: &[f32] = match solver {
        Solver::Pbf(_) => &[0.0, 0.001, 0.002, 0.003, 0.004],
        Solver::Wcsph => &[0.0],
    };
    let (mut speeds, mut spins) = (Vec::new(), Vec::new());
    for &dx in shifts {
        let late = drop_box_with(solver, 500.0, 2.0, 1.0, Readback::Async, Vec3::X * dx);
        let a = mean(&late.vy);
        let abs: Vec<f32> = late.vy.iter().map(|v| v.abs()).collect();
        eprintln!(
            "{solver:?}, released {dx} m aside: vertical velocity over the last second: mean \
             {a:.4} m/s, mean |v| {:.4} m/s, largest |v| {:.4} m/s; largest sideways {:.4} m/s, \
             spin {:.3} rad/s",
            mean(&abs),
            abs.iter().fold(0.0f32, |m, &v| m.max(v)),
            late.worst_drift,
            late.worst_spin
        );
        assert!(a.abs() < 0.02, "Async: a box at rest reads {a:.4} m/s");
        speeds.extend(abs);
        spins.push(late.worst_spin);
    }
    if let Solver::Pbf(_) = solver {
        speeds.sort_by(f32::total_cmp);
        spins.sort_by(f32::total_cmp);
        let p95 = speeds[speeds.len() * 95 / 100];
        let typical = mean(&speeds);
        let spin = spins[spins.len() / 2];
        eprintln!(
            "pooled: p95 |v_y| {p95:.4} m/s, mean |v_y| {typical:.4} m/s, median spin {spin:.3} rad/s"
        );
        assert!(p95 < 0.062, "95 % of frames read under {p95:.4} m/s");
        assert!(typical < 0.024, "mean |v_y| {typical:.4} m/s");
        assert!(spin < 0.66, "spins at {spin:.3} rad/s (median trial)");
    }
}

/// A ball of radius r and density `ratio` x rho0 floats with the cap of height u r under the
/// water line for which u^2 (3 - u) / 4 = ratio (cap volume pi (u r)^2 (3r - u r) / 3); the
/// level over the basin's area A rises by ratio V / A.
fn ball_draft(r: f32, ratio: f32) -> f32 {
    let (mut lo, mut hi) = (0.0f32, 2.0f32);
    for _ in 0..60 {
        let u = 0.5 * (lo + hi);
        if u * u * (3.0 - u) / 4.0 < ratio {
            lo = u;
        } else {
            hi = u;
        }
    }
    0.5 * (lo + hi) * r
}

#[test]
fn a_ball_holds_its_draft_for_five_seconds() {
    // Three spacings' radius, 800 kg/m^3: Archimedes' cap is 1.43 r deep. Released at rest on
    // the water; from 2 s after release on, for 5 s, the depth of its bottom under the risen
    // level stays within 10 % of its size (its diameter) of that draft. (Released one spacing
    // above the water, 0.13 m above its equilibrium, it first plunges to the floor 0.07 m
    // below that equilibrium, as an undamped heave would; README, limits of the coupling; the
    // bodies' friction slows its way back up: 1 s after release it was still 0.019 m too deep.
    // How long the way back takes varies with rounding: with the PBF sweeps' sums added in
    // another order (Rows::Split) it was still 0.016 m too deep 1.5 s after release, against
    // 0.010 m with one invocation a particle; from 2 s on both bob by about 4 mm on PBF's
    // resting jitter.) Under PBF, whose
    // bodies' virtual fluid carries the water's pressure on tilted faces; under WCSPH the
    // contact pass alone carries it and a ball sinks (README, limits of the coupling).
    let solver = Solver::Pbf(Default::default());
    let r = 0.075;
    let ratio = 0.8;
    let d = drop_body(
        solver,
        SharedShape::ball(r),
        r,
        ratio * 1000.0,
        7.0,
        5.0,
        Readback::Sync,
        Vec3::ZERO,
    );
    let volume = 4.0 / 3.0 * std::f32::consts::PI * r * r * r;
    let level = d.level + ratio * volume / 0.36;
    let want = ball_draft(r, ratio);
    let depths: Vec<f32> = d.bottoms.iter().map(|b| level - b).collect();
    let (lo, hi) = depths
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    eprintln!("{solver:?}: ball draft {lo:.4}..{hi:.4} m over 5 s (Archimedes {want:.4} m)");
    assert!(
        lo >= want - 0.2 * r && hi <= want + 0.2 * r,
        "ball draft {lo:.4}..{hi:.4} m, want {want:.4} +- {:.4} m",
        0.2 * r
    );
}

common::both_solvers!(
    a_light_box_floats_at_half_its_height,
    a_dense_box_sinks_to_the_floor,
    a_box_dropped_with_async_readback_is_not_thrown_out,
    a_floating_box_reads_at_rest_with_async_readback,
);
