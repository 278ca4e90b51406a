//! The position-based solver's GPU passes against their CPU twins (`sph::pbf2013`) on fresh
//! random input, each pass run on exactly the GPU state its twin is given.

mod common;
use cascata::fluid::{Rows, Stage};
use cascata::sph::grid::{GridSpec, NeighbourGrid};
use cascata::sph::pbf2013::{self, PbfParams};
use cascata::sph::walls;
use cascata::{FluidParams, OpenSides, Solver};
use glam::Vec3;
use rand::Rng;

fn v3(a: &[f32; 4]) -> Vec3 {
    Vec3::new(a[0], a[1], a[2])
}

fn pbf_of(p: &FluidParams) -> PbfParams {
    match p.solver {
        Solver::Pbf(s) => s,
        Solver::Wcsph => unreachable!("a PBF fluid"),
    }
}

/// Random PBF settings around the defaults (the passes must hold for any of them).
fn random_settings(r: &mut rand::rngs::StdRng) -> Solver {
    Solver::Pbf(PbfParams {
        relaxation: r.random_range(0.002..0.05),
        scorr_k: r.random_range(0.0..0.2),
        scorr_n: r.random_range(1..5),
        scorr_dq: r.random_range(0.1..0.3),
        xsph: r.random_range(0.0..0.05),
        over_relaxation: r.random_range(0.8..1.6),
        wall_friction: r.random_range(0.0..400.0),
        // Past 0.5 the cap on the corrections' speed stops following it.
        max_move: r.random_range(0.3..2.0),
        // The random velocities' speeds reach 2 sqrt(3) m/s: a limit under 2.5 bites.
        max_speed: r.random_bool(0.5).then(|| r.random_range(0.5..2.5)),
        ..Default::default()
    })
}

#[test]
fn pbf_passes_match_cpu() {
    // Jittered lattice at 0.85-1.1 of the spacing (compressed and loose regions, lambda both
    // zero and not), strays anywhere, particles against every wall; two closed-wall layouts.
    // The first at one iteration a substep: check_chain's correction is then the substep's
    // last, which writes the raw velocities, and the velocity update reads them; the second at
    // three, where it is not, and the update takes them from the positions.
    for (k, open) in [
        OpenSides::default(),
        OpenSides {
            pos_x: true,
            neg_z: true,
            ..Default::default()
        },
    ]
    .into_iter()
    .enumerate()
    {
        let mut r = common::rng("pbf_passes_match_cpu");
        for _ in 0..k {
            r.random::<u64>();
        }
        let solver = match random_settings(&mut r) {
            Solver::Pbf(s) => Solver::Pbf(PbfParams {
                iterations: [1, 3][k],
                ..s
            }),
            other => other,
        };
        let dt = r.random_range(5e-4..2e-3);
        // Both spreads of the list sweeps: one invocation a particle, and LANES of them; the
        // correction and the velocity update in frames of their own, and in one frame; the
        // lists packed in two of the four (a capacity past PACK_FROM, in chunks of 4 words or
        // not; 1500 particles: every candidate lies within LIST_REACH) and in whole words in
        // the other two (a capacity below PACK_FROM, or past it with no reach), so each reader
        // runs both encodings.
        for rows in [Rows::Whole, Rows::Split] {
            for together in [false, true] {
                let packed = together == (rows == Rows::Whole);
                let large = [pbf2013::PACK_FROM, cascata::fluid::SPLIT_BELOW][r.random_range(0..2)];
                let (capacity, reach) = match (packed, r.random_bool(0.5)) {
                    (true, _) => (large, pbf2013::LIST_REACH),
                    (false, true) => (0, pbf2013::LIST_REACH),
                    (false, false) => (large, 0),
                };
                let (mut f, p, pos, vel) =
                    common::random_fluid_in("pbf_passes_match_cpu", 1500, open, solver, capacity);
                f.set_rows(Some(rows));
                f.debug_set_list_reach(reach);
                let s = pbf_of(&p);
                let got = check_chain(&mut f, &p, &s, dt, &pos, &vel, together);
                assert_eq!(got, packed, "lists packed");
            }
        }
    }
}

/// Checks the GPU's neighbour lists against the CPU twin: the same indices in the same (grid)
/// order, the full count kept, the first `list_len` entries when there are more. A pair within
/// 1e-5 of h^2 may fall either side (the GPU may fuse the multiply-adds of r^2), so those are
/// compared loosely. Returns the most neighbours and how many lists were cut.
fn check_lists(
    d: &cascata::fluid::DebugArrays,
    x: &[Vec3],
    grid: &NeighbourGrid,
    p: &FluidParams,
) -> (u32, usize) {
    let lists = pbf2013::neighbour_lists(grid, x, p);
    let len = pbf2013::list_len(p) as usize;
    let h2 = p.h * p.h;
    let edge = |i: usize, j: u32| ((x[i] - x[j as usize]).length_squared() - h2).abs() < 1e-5 * h2;
    let (mut most, mut cut) = (0, 0);
    for (i, want) in lists.iter().enumerate() {
        let (got, count) = (&d.lists[i], d.list_counts[i] as usize);
        let sure = |l: &[u32]| {
            l.iter()
                .copied()
                .filter(|&j| !edge(i, j))
                .collect::<Vec<_>>()
        };
        let (s_got, s_want) = (sure(got), sure(want));
        if count <= len {
            assert_eq!(s_got, s_want, "neighbour list of {i}");
        } else {
            assert_eq!(
                s_got[..],
                s_want[..s_got.len()],
                "cut neighbour list of {i}"
            );
            cut += 1;
        }
        assert!(
            got.iter().all(|j| want.contains(j) || edge(i, *j)),
            "list of {i}"
        );
        let uncertain = want.iter().filter(|&&j| edge(i, j)).count();
        assert!(
            count.abs_diff(want.len()) <= uncertain,
            "neighbour count of {i}"
        );
        assert_eq!(got.len(), count.min(len), "entries kept of {i}");
        most = most.max(count as u32);
    }
    assert_eq!(d.state.max_neighbours, most, "the frame's most neighbours");
    (most, cut)
}

#[test]
fn a_crowded_particle_keeps_its_first_neighbours() {
    // A block at 0.6 of the spacing (about 4.6 x rho0): every interior particle has more
    // neighbours than its list holds, so the lists are cut; the count stays the full one.
    let gpu = common::gpu();
    let mut r = common::rng("a_crowded_particle_keeps_its_first_neighbours");
    let mut p = common::box_params(Vec3::new(0.3, 0.25, 0.2), pbf2013::PACK_FROM);
    p.solver = Solver::Pbf(PbfParams::default());
    let s = p.spacing * r.random_range(0.55..0.65);
    let pos = common::jittered_block(&mut r, Vec3::splat(0.02), [12, 12, 12], s, 0.2);
    // Both encodings of the lists (a capacity where lists may pack; 1728 particles: all pack
    // unless the reach is 0).
    for reach in [0, pbf2013::LIST_REACH] {
        let mut f = cascata::GpuFluid::new(&gpu, p).unwrap();
        f.debug_set_list_reach(reach);
        f.spawn(&pos, &vec![Vec3::ZERO; pos.len()]).unwrap();
        f.debug_stages(1e-4, &[Stage::Grid, Stage::Density])
            .unwrap();
        let d = f.debug_read().unwrap();
        assert!(d.list_packed.iter().all(|&q| q == (reach > 0)), "packed");
        let x: Vec<Vec3> = d.pos.iter().map(v3).collect();
        let grid = NeighbourGrid::build(GridSpec::new(&p), &x);
        let (most, cut) = check_lists(&d, &x, &grid, &p);
        // The sweep summed the kept neighbours only, as the later ones do.
        let terms = pbf2013::constraint_terms(&d.lists, &x, &p);
        for (i, t) in terms.iter().enumerate() {
            assert!((d.density[i] - t.rho).abs() <= 1e-4 * t.rho, "rho of {i}");
        }
        let len = pbf2013::list_len(&p);
        assert!(
            most > len && cut > 100,
            "{cut} lists cut (most {most} of {len})"
        );
        assert_eq!(f.stats_sync().unwrap().max_neighbours, most);
    }
}

#[test]
fn the_listing_packs_the_lists_its_cpu_twin_packs() {
    // A reach at the median of the particles' candidate spans: about half the lists pack and
    // the rest keep whole words in one dispatch. The listing's choice against
    // `pbf2013::list_packs`, every list against the CPU's, and the later density sweep, which
    // reads both kinds, against the listing's own sums.
    let mut r = common::rng("the_listing_packs_the_lists_its_cpu_twin_packs");
    let solver = random_settings(&mut r);
    for rows in [Rows::Whole, Rows::Split] {
        let test = "the_listing_packs_the_lists_its_cpu_twin_packs";
        let (mut f, p, _, _) =
            common::random_fluid_in(test, 1500, OpenSides::default(), solver, pbf2013::PACK_FROM);
        f.set_rows(Some(rows));
        f.debug_stages(1e-3, &[Stage::Predict, Stage::Grid])
            .unwrap();
        let x: Vec<Vec3> = f.debug_read().unwrap().pos.iter().map(v3).collect();
        let grid = NeighbourGrid::build(GridSpec::new(&p), &x);
        let mut spans: Vec<u32> = (0..x.len())
            .map(|i| {
                let (lo, hi) = grid.candidate_range(x[i]);
                (i as u32 - lo).max(hi - i as u32)
            })
            .collect();
        spans.sort_unstable();
        let reach = spans[spans.len() / 2];
        f.debug_set_list_reach(reach);
        f.debug_stages(1e-3, &[Stage::Density]).unwrap();
        let d = f.debug_read().unwrap();
        let want: Vec<bool> = (0..x.len())
            .map(|i| pbf2013::list_packs(&grid, i, x[i], reach))
            .collect();
        for (i, (&got, &want)) in d.list_packed.iter().zip(&want).enumerate() {
            assert_eq!(got, want, "{rows:?}: list of {i} packed (reach {reach})");
        }
        // Every span up to the median packs: at least half the lists.
        assert!(
            2 * want.iter().filter(|&&q| q).count() > x.len(),
            "{rows:?}"
        );
        check_lists(&d, &x, &grid, &p);
        // The same pairs again from the lists (in another grouping with lanes): 1e-5.
        f.debug_stages(1e-3, &[Stage::Density]).unwrap();
        let again = f.debug_read().unwrap();
        for (i, (a, b)) in d.density.iter().zip(&again.density).enumerate() {
            assert!(
                (a - b).abs() <= 1e-5 * a,
                "{rows:?}: rho of {i}: {a} then {b}"
            );
        }
    }
}

/// The chain predict, grid, density, correction, velocity against the CPU twins; with
/// `together` the correction and the velocity update in one frame. Returns whether the lists
/// were packed.
fn check_chain(
    f: &mut cascata::GpuFluid,
    p: &FluidParams,
    s: &PbfParams,
    dt: f32,
    pos: &[Vec3],
    vel: &[Vec3],
    together: bool,
) -> bool {
    // Predict and the grid: x* and v* per particle, the start carried into sorted order.
    f.debug_stages(dt, &[Stage::Predict, Stage::Grid]).unwrap();
    let d = f.debug_read().unwrap();
    let (xp, vp) = pbf2013::predict(pos, vel, p.gravity, dt);
    assert_eq!(d.count as usize, pos.len());
    for k in 0..d.count as usize {
        let id = d.ids[k] as usize;
        // Same f32 operations; a fused multiply-add may round once less: 1e-6 m.
        assert!((v3(&d.pos[k]) - xp[id]).length() < 1e-6, "x* of {id}");
        assert!((v3(&d.vel[k]) - vp[id]).length() < 1e-5, "v* of {id}");
        assert_eq!(v3(&d.prev[k]), pos[id], "start of {id}");
    }
    let x: Vec<Vec3> = d.pos.iter().map(v3).collect();
    let start: Vec<Vec3> = d.prev.iter().map(v3).collect();
    // The GPU's arrays are in cell order already: the CPU's stable sort keeps them in place.
    let grid = NeighbourGrid::build(GridSpec::new(p), &x);
    assert!(grid.order.iter().enumerate().all(|(k, &i)| k == i as usize));

    // Density constraint terms, the first sweep after the grid writing the neighbour lists.
    f.debug_stages(dt, &[Stage::Density]).unwrap();
    let d = f.debug_read().unwrap();
    // Every list in one encoding (returned): 1500 particles pack unless the reach is 0.
    let packed = d.list_packed[0];
    assert!(
        d.list_packed.iter().all(|&q| q == packed),
        "lists in two encodings"
    );
    let most = check_lists(&d, &x, &grid, p).0;
    assert!(
        most > 20,
        "at most {most} neighbours: the lists were not tested"
    );
    // The twins sum over the GPU's lists (checked just now): a cut list, or a pair at h that
    // the GPU took and the CPU did not, must not change their inputs.
    let lists = d.lists.clone();
    let terms = pbf2013::constraint_terms(&lists, &x, p);
    let mut lambdas = 0;
    for (i, t) in terms.iter().enumerate() {
        // f32 sums over ~30 neighbours in the same order: 1e-4 relative; the gradient's
        // tolerance is 1e-4 of sum_j |g_j| <= sqrt(n others) (it cancels in the bulk).
        assert!(
            (d.density[i] - t.rho).abs() <= 1e-4 * t.rho,
            "rho of {i}: gpu {} cpu {}",
            d.density[i],
            t.rho
        );
        let g = v3(&d.accel[i]);
        let scale = (t.neighbours as f32 * t.others).sqrt() + t.grad.length();
        assert!(
            (g - t.grad).length() <= 1e-4 * scale + 1e-3,
            "grad C of {i}: gpu {g} cpu {}",
            t.grad
        );
        assert!(
            (d.accel[i][3] - t.others).abs() <= 1e-4 * t.others + 1e-3,
            "others of {i}"
        );
        lambdas += (t.lambda(p.rest_density, pbf2013::epsilon(p, s)) < 0.0) as usize;
    }
    assert!(
        lambdas > 100,
        "only {lambdas} compressed particles: the test did not test lambda"
    );
    // The sweep writes lambda from its own terms.
    common::lambdas_match_terms(&d, p);

    // The predicted velocities (no stage since the prediction changed them).
    let predicted: Vec<Vec3> = d.vel.iter().map(v3).collect();
    // Correction: Jacobi dx from the CPU's terms, walls clamped.
    let stages: &[Stage] = if together {
        &[Stage::Correct, Stage::Velocity]
    } else {
        &[Stage::Correct]
    };
    f.debug_stages(dt, stages).unwrap();
    let mut d = f.debug_read().unwrap();
    let dx = pbf2013::corrections(&lists, &x, &terms, p, s, 1.0);
    let largest = dx.iter().map(|v| v.length()).fold(0.0f32, f32::max);
    assert!(largest > 1e-5, "no correction at all ({largest} m)");
    let corrected: Vec<Vec3> = d.pos.iter().map(v3).collect();
    for i in 0..x.len() {
        let want = pbf2013::clamp_to_walls(x[i] + dx[i], p);
        // dx sums ~30 terms of up to `largest`: 1e-3 of it, plus 1e-6 m of rounding of x.
        assert!(
            (corrected[i] - want).length() <= 1e-3 * largest + 1e-6,
            "corrected x of {i}: gpu {} cpu {want}",
            corrected[i]
        );
    }

    // Velocities and XSPH from the corrected positions and the start, the corrections' part
    // capped at reach / dt (a fixed substep: dt is the nominal one).
    if !together {
        f.debug_stages(dt, &[Stage::Velocity]).unwrap();
        d = f.debug_read().unwrap();
    }
    let v = pbf2013::velocities(&corrected, &start, dt);
    // The neighbours as the velocity pass reads them: in half precision.
    let seen: Vec<(Vec3, f32)> = (v.iter().zip(&terms))
        .map(|(&v, t)| pbf2013::half_raw(v, t.rho))
        .collect();
    let smooth = pbf2013::xsph(&lists, &corrected, &v, &seen, p, s.xsph);
    let want: Vec<Vec3> = pbf2013::capped_velocities(
        &v,
        &predicted,
        &smooth,
        pbf2013::correction_reach(p, s) / dt,
    )
    .iter()
    .zip(&corrected)
    .map(|(&v, &x)| walls::wall_friction(x, v, p, s.wall_friction, dt))
    .collect();
    if let Some(m) = s.max_speed {
        let over = want.iter().filter(|v| v.length() > 1.01 * m).count();
        assert!(over >= 10, "only {over} particles over the speed limit {m}");
    }
    let want: Vec<Vec3> = want
        .iter()
        .map(|&v| pbf2013::clamp_speed(v, s.max_speed))
        .collect();
    let vmax = want.iter().map(|v| v.length()).fold(0.0f32, f32::max);
    for i in 0..x.len() {
        let escaped = d.pos[i][3] != 0.0;
        if escaped {
            // Past an open face: flagged, nothing else to compare.
            assert!(!p.domain.contains(corrected[i]), "{i} flagged inside");
            continue;
        }
        // Same subtraction on the same f32s; XSPH's sum: 1e-4 of the fastest (its order, and
        // the GPU's rounding of a neighbour to the half on either side: c 2^-11 of the
        // fastest at most, 2.5e-5 at c = 0.05).
        assert!(
            (v3(&d.vel[i]) - want[i]).length() <= 1e-4 * vmax + 1e-5,
            "v of {i}: gpu {} cpu {}",
            v3(&d.vel[i]),
            want[i]
        );
    }
    packed
}

/// The Jacobi iterations correct the positions in place, each reading its neighbours'
/// positions from the density sweep's copy beside their lambdas: k of them in one frame (k
/// from 2 to 5) against the CPU twin's k iterations over the same neighbour lists. Each iteration
/// carries the single pass's 1e-3 of its largest correction (check_chain), so the bound is
/// 2e-3 of the sum of the iterations' largest corrections, plus 1e-5 m of rounding.
#[test]
fn iterations_in_one_frame_match_cpu() {
    let mut r = common::rng("iterations_in_one_frame_match_cpu");
    let solver = random_settings(&mut r);
    let dt = r.random_range(5e-4..2e-3);
    let k = r.random_range(2..=5);
    for rows in [Rows::Whole, Rows::Split] {
        iterations_match_cpu(solver, dt, k, rows);
    }
}

/// A substep the speed rule shortened weighs s_corr by (dt / nominal)^2 (`plan.wgsl`'s
/// `scorr_scale`, CPU twin `pbf2013::scorr_scale`): the plan of an adaptive frame whose
/// water moves far faster than max_move allows, then the correction, against the CPU twin
/// with that weight. s_corr is made large (k 0.3-0.5) so that the unweighted correction differs
/// by far more than the tolerance: a GPU that left the weight out fails.
#[test]
fn a_shortened_substep_weighs_s_corr_by_its_length_squared() {
    let mut r = common::rng("a_shortened_substep_weighs_s_corr_by_its_length_squared");
    let frame_dt = 1.0 / 60.0;
    let solver = Solver::Pbf(PbfParams {
        scorr_k: r.random_range(0.3..0.5),
        scorr_n: r.random_range(1..5),
        scorr_dq: r.random_range(0.1..0.3),
        // reach = max_move h <= 3.2 mm at this h: a particle at 1.2 m/s already takes
        // substeps under half the nominal 1/180 s (the fastest after the first frame: 3.2-3.6
        // m/s over 10 seeds).
        max_move: r.random_range(0.03..0.08),
        max_speed: None,
        ..Default::default()
    });
    let (mut f, p, _, _) = common::random_fluid(
        "a_shortened_substep_weighs_s_corr_by_its_length_squared",
        1500,
        OpenSides::default(),
        solver,
    );
    let s = pbf_of(&p);
    let nominal = frame_dt / s.substeps as f32;
    // The plan reads the fastest speed of the velocity pass before it: one whole frame first
    // (particles thrown at up to 2 sqrt(3) m/s, strays falling freely).
    f.step(frame_dt).unwrap();
    let fastest = f.debug_read().unwrap().state.v_max;
    // An adaptive frame's first substep up to the density, then its correction alone.
    let mut frame = f.begin_frame(frame_dt).unwrap();
    f.plan_substep(&mut frame);
    f.predict_positions(&mut frame);
    f.build_grid(&mut frame);
    f.compute_density(&mut frame);
    f.end_frame(frame).unwrap();
    let d = f.debug_read().unwrap();
    let dt = d.state.dt;
    eprintln!(
        "fastest {fastest:.3} m/s: substep {dt:.2e} s of the nominal {nominal:.2e} s, s_corr \
         weighed {:.4}",
        d.state.scorr_scale
    );
    assert!(
        dt < 0.5 * nominal,
        "the speed rule did not shorten the substep ({dt} s, fastest {fastest} m/s)"
    );
    let w = pbf2013::scorr_scale(dt, nominal);
    // The same f32 division and product (WGSL's division within 2.5 ulp).
    assert!(
        (d.state.scorr_scale - w).abs() <= 1e-6 * w + 1e-12,
        "s_corr's weight: gpu {} cpu {w}",
        d.state.scorr_scale
    );
    let lists = d.lists.clone();
    let x: Vec<Vec3> = d.pos.iter().map(v3).collect();
    let terms = pbf2013::constraint_terms(&lists, &x, &p);
    let mut frame = f.begin_fixed(frame_dt, 1).unwrap();
    f.correct_positions(&mut frame);
    f.end_frame(frame).unwrap();
    let got: Vec<Vec3> = f.debug_read().unwrap().pos.iter().map(v3).collect();
    let dx = pbf2013::corrections(&lists, &x, &terms, &p, &s, w);
    let unweighed = pbf2013::corrections(&lists, &x, &terms, &p, &s, 1.0);
    let largest = dx.iter().map(|v| v.length()).fold(0.0f32, f32::max);
    let tol = 1e-3 * largest + 1e-6;
    let apart = dx
        .iter()
        .zip(&unweighed)
        .map(|(a, b)| (*a - *b).length())
        .fold(0.0f32, f32::max);
    assert!(
        apart > 20.0 * tol,
        "s_corr too weak to tell the weight ({apart} m against {tol} m)"
    );
    for i in 0..x.len() {
        // As check_chain: dx sums ~30 terms of up to `largest`, 1e-3 of it.
        let want = pbf2013::clamp_to_walls(x[i] + dx[i], &p);
        assert!(
            (got[i] - want).length() <= tol,
            "corrected x of {i}: gpu {} cpu {want}",
            got[i]
        );
    }
}

fn iterations_match_cpu(solver: Solver, dt: f32, k: usize, rows: Rows) {
    let (mut f, p, _, _) = common::random_fluid(
        "iterations_in_one_frame_match_cpu",
        1500,
        OpenSides::default(),
        solver,
    );
    f.set_rows(Some(rows));
    let s = pbf_of(&p);
    f.debug_stages(dt, &[Stage::Predict, Stage::Grid, Stage::Density])
        .unwrap();
    let d = f.debug_read().unwrap();
    let lists = d.lists.clone();
    let mut x: Vec<Vec3> = d.pos.iter().map(v3).collect();
    let mut stages = vec![Stage::Correct];
    for _ in 1..k {
        stages.extend([Stage::Density, Stage::Correct]);
    }
    f.debug_stages(dt, &stages).unwrap();
    let got: Vec<Vec3> = f.debug_read().unwrap().pos.iter().map(v3).collect();
    let mut moved = 0.0f32;
    for _ in 0..k {
        let terms = pbf2013::constraint_terms(&lists, &x, &p);
        let dx = pbf2013::corrections(&lists, &x, &terms, &p, &s, 1.0);
        moved += dx.iter().map(|v| v.length()).fold(0.0f32, f32::max);
        x = x
            .iter()
            .zip(&dx)
            .map(|(&a, &b)| pbf2013::clamp_to_walls(a + b, &p))
            .collect();
    }
    assert!(moved > 1e-5, "no correction at all ({moved} m)");
    for i in 0..x.len() {
        assert!(
            (got[i] - x[i]).length() <= 2e-3 * moved + 1e-5,
            "x of {i} after {k} iterations: gpu {} cpu {}",
            got[i],
            x[i]
        );
    }
}

/// Inside PBF's iterations the solids' passes read the positions the last correction left
/// (`GpuFluid::access_group`): one frame of correction, density and the solids' terms against
/// twin water, built from the same draws, whose frame ends after the correction before the
/// density and the solids' terms: the same positions, densities, terms, lambdas and impulses,
/// bit for bit.
#[test]
fn the_solids_read_the_positions_where_the_correction_left_them() {
    let gpu = common::gpu();
    let mut r = common::rng("the_solids_read_the_positions_where_the_correction_left_them");
    let mut draws = r.clone();
    let (a, mut fa) = common::bodies::slab_box_and_ball(&gpu, &mut r, false, &Default::default());
    let (b, mut fb) =
        common::bodies::slab_box_and_ball(&gpu, &mut draws, false, &Default::default());
    let (sa, sb) = (
        cascata::coupling::support::SupportPass::new(&fa, &a.raster, &a.bodies),
        cascata::coupling::support::SupportPass::new(&fb, &b.raster, &b.bodies),
    );
    let dt = 2e-4;
    fa.debug_stages(dt, &[Stage::Grid, Stage::Density]).unwrap();
    fb.debug_stages(dt, &[Stage::Grid, Stage::Density]).unwrap();
    let before = fa.debug_read().unwrap();
    common::once(&mut fa, dt, |f, frame| {
        f.correct_positions(frame);
        f.compute_density(frame);
        sa.add_solid_constraints(frame, f, &a.raster, &a.bodies, true, true);
    });
    common::once(&mut fb, dt, |f, frame| f.correct_positions(frame));
    common::once(&mut fb, dt, |f, frame| {
        f.compute_density(frame);
        sb.add_solid_constraints(frame, f, &b.raster, &b.bodies, true, true);
    });
    let (ta, tb) = (fa.debug_read().unwrap(), fb.debug_read().unwrap());
    let n = ta.count as usize;
    let moved = (0..n).filter(|&i| ta.pos[i] != before.pos[i]).count();
    assert!(moved > 100, "the correction moved only {moved} particles");
    assert!(ta.pos == tb.pos, "positions differ");
    assert!(ta.density == tb.density, "densities differ");
    assert!(ta.accel == tb.accel, "constraint terms differ");
    assert!(ta.lambda == tb.lambda, "lambdas differ");
    let (ja, jb) = (
        a.bodies.read_impulses(&gpu).unwrap(),
        b.bodies.read_impulses(&gpu).unwrap(),
    );
    assert!(ja.iter().any(|j| j.iter().any(|&x| x != 0.0)), "no impulse");
    assert_eq!(ja, jb, "impulse sums differ");
}
