//! Water under the position-based solver, measured on the CPU from read-back positions:
//! a settled column's compressibility and height, a dam break's stability over 20 s, and the
//! frame's substep and iteration counts.

mod common;
use cascata::sph::grid::{GridSpec, NeighbourGrid};
use cascata::sph::{muller2003, pbf2013};
use cascata::{Domain, FluidParams, GpuFluid, PbfParams, Solver};
use glam::Vec3;
use rand::Rng;

/// A column `cols` x `depth` x `cols` at rest spacing in a box as wide, settled for `secs`:
/// (interior rho / rho0 sorted, height from the centroid, height of the particles' volume at
/// rho0, mean v^2).
fn settle(cols: u32, depth: u32, s: PbfParams, secs: f32) -> (Vec<f32>, f32, f32, f32) {
    let gpu = common::gpu();
    let sp = 0.02;
    let w = cols as f32 * sp;
    let p = FluidParams {
        solver: Solver::Pbf(s),
        domain: Domain::new(Vec3::ZERO, Vec3::new(w, depth as f32 * sp * 1.5, w)),
        capacity: cols * cols * depth,
        ..Default::default()
    };
    let mut f = GpuFluid::new(&gpu, p).unwrap();
    f.spawn_block(Vec3::ZERO, [cols, depth, cols]).unwrap();
    for _ in 0..(secs * 60.0) as u32 {
        f.step(1.0 / 60.0).unwrap();
    }
    let parts = f.particles().unwrap();
    let x = &parts.positions;
    assert_eq!(x.len() as u32, cols * cols * depth, "particles lost");
    assert!(x.iter().all(|v| v.is_finite() && p.domain.contains(*v)));
    let grid = NeighbourGrid::build(GridSpec::new(&p), x);
    let sorted: Vec<Vec3> = grid.order.iter().map(|&i| x[i as usize]).collect();
    let (rho, _) = muller2003::density(&grid, &sorted, &p);
    let top = sorted.iter().map(|v| v.y).fold(0.0f32, f32::max);
    // The interior: deeper than h below the free surface, whose kernels are cut.
    let mut inner: Vec<f32> = sorted
        .iter()
        .zip(&rho)
        .filter(|(v, _)| v.y < top - p.h)
        .map(|(_, r)| r / p.rest_density)
        .collect();
    inner.sort_by(f32::total_cmp);
    // A column of uniform density from the floor to H has its centroid at H / 2.
    let height = 2.0 * x.iter().map(|v| v.y).sum::<f32>() / x.len() as f32;
    let want = x.len() as f32 * p.particle_mass() / p.rest_density / (w * w);
    let v2 = parts
        .velocities
        .iter()
        .map(|v| v.length_squared())
        .sum::<f32>()
        / x.len() as f32;
    (inner, height, want, v2)
}

#[test]
fn a_settled_column_thirty_deep_is_incompressible() {
    // Jacobi PBF leaves a compression that grows with depth and shrinks with substeps^2 x
    // iterations (measured at 30 deep: mean +1.8 %, p95 +6 % at 3 x 3; +0.8 % / +3.7 % at
    // 4 x 4; -0.4 % / +1.6 % at 6 x 4): deep water needs more of them than the default.
    // The height needs the walls' virtual fluid begun in front of them (see below).
    let s = PbfParams {
        substeps: 6,
        iterations: 4,
        xsph: 0.05,
        boundary_shift: 0.035,
        ..Default::default()
    };
    let (rho, height, want, v2) = settle(4, 30, s, 4.0);
    let mean = rho.iter().sum::<f32>() / rho.len() as f32;
    let p95 = rho[rho.len() * 95 / 100];
    eprintln!(
        "rho/rho0: mean {mean:.4}, p95 {p95:.4}; height {height:.4} m of {want:.4} m; v^2 {v2:.2e}"
    );
    assert!((mean - 1.0).abs() <= 0.01, "mean density {mean} rho0");
    assert!(p95 <= 1.03, "95th percentile density {p95} rho0");
    // The height: with the boundaries' virtual fluid at the faces (the default) the first
    // layer of this disordered packing sinks about 0.05 s into each wall and the column stands
    // 3.1 % short; begun 0.035 s in front of them (`PbfParams::boundary_shift`) it stands
    // 0.23 % short.
    assert!(
        (height / want - 1.0).abs() <= 0.01,
        "height {height} m against {want} m"
    );
    // At rest: mean v^2 below (0.05 m/s)^2.
    assert!(v2 < 2.5e-3, "still moving: mean v^2 {v2}");
}

#[test]
fn a_dam_break_stays_sound_for_twenty_seconds() {
    // Default settings: every particle finite and inside, none lost, and the kinetic energy
    // falls once the water has come to rest.
    let gpu = common::gpu();
    let mut r = common::rng("a_dam_break_stays_sound_for_twenty_seconds");
    let p = FluidParams {
        solver: Solver::Pbf(Default::default()),
        domain: Domain::new(Vec3::ZERO, Vec3::new(0.5, 0.5, 0.2)),
        capacity: 1200,
        ..Default::default()
    };
    let mut f = GpuFluid::new(&gpu, p).unwrap();
    let (nx, ny, nz) = (r.random_range(6..9), r.random_range(12..16), 8);
    f.spawn_block(Vec3::ZERO, [nx, ny, nz]).unwrap();
    let n = nx * ny * nz;
    let ke = |f: &mut GpuFluid| -> f32 {
        let v = f.particles().unwrap().velocities;
        0.5 * p.particle_mass() * v.iter().map(|v| v.length_squared()).sum::<f32>()
    };
    let mut peak = 0.0f32;
    let (mut mid, mut late) = (Vec::new(), Vec::new());
    for frame in 0..1200 {
        f.step(1.0 / 60.0).unwrap();
        if frame % 60 == 59 {
            let e = ke(&mut f);
            peak = peak.max(e);
            if frame >= 900 {
                late.push(e);
            } else if frame >= 300 {
                mid.push(e);
            }
            let parts = f.particles().unwrap();
            assert_eq!(parts.len() as u32, n, "frame {frame}: particles lost");
            assert!(
                parts
                    .positions
                    .iter()
                    .all(|x| x.is_finite() && p.domain.contains(*x)),
                "frame {frame}: a particle non-finite or outside"
            );
        }
    }
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
    eprintln!("kinetic energy: peak {peak:.3e} J, 5-15 s {mid:?}, 15-20 s {late:?}");
    // By 5 s the water has come to rest but for a jitter that stays: the particles' rms speed
    // sqrt(2 E / M) reads 0.020-0.032 m/s in every sample of the last 5 s, measured over all 12 of
    // the column sizes drawn here (it swings 2-5x in energy from second to second and is largest in
    // the particles next to the walls, 0.05-0.18 m/s there; a sloshing pool reads 0.18-0.29 m/s in
    // the sample at its peak). Its level is absolute, not a fraction of the peak: the smallest
    // column's plateau is 3 % of its peak, the largest's 0.7 %. So: every sample of the last 5 s
    // under 0.06 m/s rms (1 mm a frame, 0.05 spacings), and their mean not above twice the 5-15 s
    // mean plus 0.2 % of the peak (not rising; measured late / mid: 0.32-1.68). A rise of the
    // plateau within 0.2 % of the peak, under the noise of five samples, is not looked for.
    let mass = n as f32 * p.particle_mass();
    let rms = |e: f32| (2.0 * e / mass).sqrt();
    let worst = late.iter().copied().fold(0.0f32, f32::max);
    assert!(
        peak > 0.0 && rms(worst) < 0.06,
        "not at rest after 15 s: rms {:.3} m/s, energies {late:?}",
        rms(worst)
    );
    assert!(
        mean(&late) <= 2.0 * mean(&mid) + 2e-3 * peak,
        "energy rising: {mid:?} then {late:?}"
    );
}

#[test]
fn a_frames_substeps_and_iterations_follow_the_parameters_and_the_speed_rule() {
    let gpu = common::gpu();
    let mut r =
        common::rng("a_frames_substeps_and_iterations_follow_the_parameters_and_the_speed_rule");
    let s = PbfParams {
        substeps: r.random_range(1..4),
        iterations: r.random_range(1..5),
        ..Default::default()
    };
    let p = FluidParams {
        solver: Solver::Pbf(s),
        domain: Domain::new(Vec3::ZERO, Vec3::splat(1.0)),
        capacity: 600,
        ..Default::default()
    };
    let mut f = GpuFluid::new(&gpu, p).unwrap();
    // Fast particles: the speed rule must raise the count above the minimum. It does once
    // v_max dt > substeps max_move h; the velocities' components span +-speed, so among 500
    // some particle is faster than 0.9 speed (all slower: 0.9^500), and speed is 1.3-2 x
    // the threshold for any drawn substeps (a fixed 3-8 m/s missed it at 3 substeps after
    // max_move went to 1).
    let pos = common::random_points(&mut r, 500, Vec3::splat(0.2), Vec3::splat(0.8));
    let threshold = s.substeps as f32 * s.max_move * p.h / (1.0 / 60.0);
    let speed = threshold * r.random_range(1.3..2.0);
    let vel = common::random_velocities(&mut r, 500, speed);
    f.spawn(&pos, &vel).unwrap();
    let dt = 1.0 / 60.0;
    let mut raised = false;
    for _ in 0..6 {
        let before = f.stats_sync().unwrap();
        // The frame covers dt and what the last one carried (within the debt cap).
        let owed = dt + before.time_debt.min(p.max_time_debt);
        let want = pbf2013::substeps_for(before.v_max, owed, &p, &s);
        assert_eq!(f.planned_substeps(dt), want);
        let mut frame = f.begin_frame(dt).unwrap();
        assert_eq!(frame.substeps(), want);
        assert_eq!(frame.iterations(), s.iterations);
        for _ in 0..frame.substeps() {
            f.substep(&mut frame);
        }
        f.end_frame(frame).unwrap();
        // The frame ran exactly those substeps. The GPU caps each substep by the same rule
        // from the last substep's v_max (particles can speed up within the frame beyond the
        // CPU's one-frame-old estimate): what that leaves is carried, within the debt cap.
        let after = f.stats_sync().unwrap();
        assert_eq!(after.substeps - before.substeps, want as u64);
        assert!(
            after.time_debt <= p.max_time_debt + 1e-6,
            "debt {}",
            after.time_debt
        );
        raised |= want > s.substeps;
    }
    assert!(raised, "the speed rule never raised the substeps");
}

/// The speed rule follows the fastest particle with a neighbour within h: a lone fast drop in
/// flight leaves the next frame at the minimum substeps while it flies on at its speed, and the
/// same drop with a companion within h raises them. Speeds 1.5-2.5x what raises the count,
/// random heights, headings and companion offsets (0.3-0.6 h: the pair is not compressed, so
/// it flies as one); a settled-from-lattice block rests far from the flight path.
#[test]
fn a_lone_fast_drop_does_not_raise_the_substeps() {
    let gpu = common::gpu();
    let mut r = common::rng("a_lone_fast_drop_does_not_raise_the_substeps");
    let s = PbfParams {
        substeps: r.random_range(1..4),
        ..Default::default()
    };
    let p = FluidParams {
        solver: Solver::Pbf(s),
        domain: Domain::new(Vec3::ZERO, Vec3::splat(1.0)),
        capacity: 200,
        ..Default::default()
    };
    let dt = 1.0 / 60.0;
    let threshold = s.substeps as f32 * s.max_move * p.h / dt;
    let speed = threshold * r.random_range(1.5..2.5);
    // Along +x within 0.2 rad: at most 0.3 m in the frame, from x = 0.15 (the block lies at
    // x >= 0.6 below y = 0.1, the drop flies at y >= 0.6).
    let turn = r.random_range(-0.2f32..0.2);
    let v = Vec3::new(turn.cos(), 0.0, turn.sin()) * speed;
    let x = Vec3::new(0.15, r.random_range(0.6..0.8), r.random_range(0.4..0.6));
    let dir = (Vec3::new(r.random(), r.random(), r.random()) - 0.5).normalize_or(Vec3::Y);
    let companion = x + dir * p.h * r.random_range(0.3..0.6);
    for pair in [false, true] {
        let mut f = GpuFluid::new(&gpu, p).unwrap();
        f.spawn_block(Vec3::new(0.6, 0.0, 0.4), [5, 3, 5]).unwrap();
        let (xs, vs) = if pair {
            (vec![x, companion], vec![v, v])
        } else {
            (vec![x], vec![v])
        };
        f.spawn(&xs, &vs).unwrap();
        f.step(dt).unwrap();
        let st = f.stats_sync().unwrap();
        let fastest = f
            .particles()
            .unwrap()
            .velocities
            .iter()
            .map(|u| u.length())
            .fold(0.0f32, f32::max);
        let planned = f.planned_substeps(dt);
        eprintln!(
            "pair {pair}: drop at {speed:.2} m/s (raises past {threshold:.2}), fastest read \
             back {fastest:.2}, the rule's v_max {:.3}, next frame {planned} substeps (minimum \
             {})",
            st.v_max, s.substeps
        );
        assert!(fastest > threshold, "the drop slowed to {fastest} m/s");
        if pair {
            assert!(st.v_max > threshold, "the pair's v_max {}", st.v_max);
            assert!(planned > s.substeps, "the pair left {planned} substeps");
        } else {
            assert!(
                st.v_max < 0.5 * threshold,
                "a lone drop's v_max {}",
                st.v_max
            );
            assert_eq!(planned, s.substeps, "a lone drop raised the substeps");
        }
    }
}

#[test]
fn a_speed_limit_bounds_the_water_speed_and_the_frames_substeps() {
    // The scene of the test above, with fast particles, under a speed limit the free water
    // exceeds: every frame's v_max stays at the limit and its substeps at what the speed rule
    // gives for the limit, never what the free particles would ask for.
    let gpu = common::gpu();
    let mut r = common::rng("a_speed_limit_bounds_the_water_speed_and_the_frames_substeps");
    let base = PbfParams {
        substeps: r.random_range(1..4),
        ..Default::default()
    };
    let p0 = FluidParams {
        domain: Domain::new(Vec3::ZERO, Vec3::splat(1.0)),
        capacity: 600,
        ..Default::default()
    };
    let dt = 1.0f32 / 60.0;
    let threshold = base.substeps as f32 * base.max_move * p0.h / dt;
    // Under the threshold less the frame's fall, so that the limit's count is the minimum;
    // the particles start 1.3-2 x over it (as above, one of 500 is past 0.9 of the speed).
    let limit = (threshold - 9.81 * dt) * r.random_range(0.3..0.95);
    let s = PbfParams {
        max_speed: Some(limit),
        ..base
    };
    let p = FluidParams {
        solver: Solver::Pbf(s),
        ..p0
    };
    let free = pbf2013::substeps_for(1.3 * 0.9 * threshold, dt, &p, &s);
    assert!(
        free > s.substeps,
        "the free water would not raise the count"
    );
    let mut f = GpuFluid::new(&gpu, p).unwrap();
    let pos = common::random_points(&mut r, 500, Vec3::splat(0.2), Vec3::splat(0.8));
    let speed = threshold * r.random_range(1.3..2.0);
    let vel = common::random_velocities(&mut r, 500, speed);
    f.spawn(&pos, &vel).unwrap();
    for frame in 0..6 {
        let before = f.stats_sync().unwrap();
        let owed = dt + before.time_debt.min(p.max_time_debt);
        let bound = pbf2013::substeps_for(limit, owed, &p, &s);
        f.step(dt).unwrap();
        let after = f.stats_sync().unwrap();
        let taken = after.substeps - before.substeps;
        assert!(
            taken <= bound as u64,
            "frame {frame}: {taken} substeps, the limit's {bound}"
        );
        assert!(
            after.v_max <= limit * (1.0 + 1e-5),
            "frame {frame}: v_max {} over the limit {limit}",
            after.v_max
        );
    }
}

#[test]
fn the_default_speed_guard_holds_a_runaway_to_fifty_metres_a_second() {
    // Particles thrown at up to 1.5-4 x the default guard (PbfParams::max_speed's default):
    // after one frame at the default settings none is faster than the guard, the clamp being
    // the velocity update's last step (f32 rounding of v * (max / |v|): 1e-5 of it).
    let gpu = common::gpu();
    let mut r = common::rng("the_default_speed_guard_holds_a_runaway_to_fifty_metres_a_second");
    let guard = pbf2013::DEFAULT_MAX_SPEED;
    assert_eq!(PbfParams::default().max_speed, Some(guard));
    let p = FluidParams {
        solver: Solver::Pbf(PbfParams::default()),
        domain: Domain::new(Vec3::ZERO, Vec3::splat(1.0)),
        capacity: 300,
        ..Default::default()
    };
    let mut f = GpuFluid::new(&gpu, p).unwrap();
    let pos = common::random_points(&mut r, 300, Vec3::splat(0.2), Vec3::splat(0.8));
    // Components within +-speed: among 300 some particle is past 0.9 speed >= 1.35 x guard.
    let speed = guard * r.random_range(1.5..4.0);
    let vel = common::random_velocities(&mut r, 300, speed);
    let fastest = vel.iter().map(|v| v.length()).fold(0.0f32, f32::max);
    assert!(fastest > guard, "nothing over the guard: {fastest} m/s");
    f.spawn(&pos, &vel).unwrap();
    f.step(1.0 / 60.0).unwrap();
    let parts = f.particles().unwrap();
    assert_eq!(parts.velocities.len(), 300, "particles lost");
    let after = parts
        .velocities
        .iter()
        .map(|v| v.length())
        .fold(0.0f32, f32::max);
    assert!(
        after.is_finite() && after <= guard * (1.0 + 1e-5),
        "{after} m/s"
    );
}

/// Resting water whose substeps the speed rule raises (a small max_move) is as quiet as at
/// the nominal count: s_corr, which moves particles the same distance a substep whatever its
/// length, is weighed by (dt / nominal)^2 (`pbf2013::scorr_scale`). Without the weight this
/// pool (16 x 8 x 16, settling from a lattice for 1 s) boiled, and the noise raised its
/// substeps further: rms 2.4 m/s at 53 substeps a frame against 0.065 m/s at the nominal 3 (on
/// lavapipe; with the weight 0.081 m/s at 12).
#[test]
fn resting_water_stays_quiet_when_the_speed_rule_raises_its_substeps() {
    let quiet = |s: PbfParams| {
        let gpu = common::gpu();
        let (cols, depth, sp) = (16u32, 8u32, 0.02f32);
        let w = cols as f32 * sp;
        let p = FluidParams {
            solver: Solver::Pbf(s),
            domain: Domain::new(Vec3::ZERO, Vec3::new(w, 2.0 * depth as f32 * sp, w)),
            capacity: cols * cols * depth,
            ..Default::default()
        };
        let mut f = GpuFluid::new(&gpu, p).unwrap();
        f.spawn_block(Vec3::ZERO, [cols, depth, cols]).unwrap();
        let (mut sum, mut n) = (0.0f64, 0);
        for k in 0..60 {
            f.step(1.0 / 60.0).unwrap();
            if k >= 30 && k % 5 == 4 {
                let v = f.particles().unwrap().velocities;
                sum += v.iter().map(|v| v.length_squared() as f64).sum::<f64>() / v.len() as f64;
                n += 1;
            }
        }
        let substeps = f.stats_sync().unwrap().substeps as f64 / 60.0;
        ((sum / n as f64).sqrt(), substeps)
    };
    let (nominal, k0) = quiet(PbfParams::default());
    let (raised, k1) = quiet(PbfParams {
        max_move: 0.015,
        ..Default::default()
    });
    eprintln!(
        "rms speed over the last 0.5 s: {nominal:.4} m/s at {k0:.1} substeps a frame, \
         {raised:.4} m/s at {k1:.1}"
    );
    assert!(
        k1 >= 2.0 * k0,
        "the speed rule did not raise the substeps ({k1:.1} a frame)"
    );
    assert!(
        raised <= 1.5 * nominal + 0.01,
        "raised substeps: rms {raised:.4} m/s against {nominal:.4} at the nominal count"
    );
}
