//! Shared test helpers: one GPU per test binary, seeded random inputs (seeds are printed).
#![allow(dead_code)]

pub mod bodies;
pub mod heightmap;
pub mod world;

use cascata::fluid::DebugArrays;
use cascata::sph::pbf2013::ConstraintTerms;
use cascata::{Domain, FluidParams, Gpu, GpuFluid, OpenSides, Solver};
use glam::Vec3;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::sync::OnceLock;

/// Runs each named test function `fn name(solver: Solver)` under both solvers, as the tests
/// `name::wcsph` and `name::pbf` (the default PBF settings).
#[macro_export]
macro_rules! both_solvers {
    ($($name:ident),* $(,)?) => {
        $(
            mod $name {
                #[test]
                fn wcsph() {
                    super::$name(cascata::Solver::Wcsph)
                }
                #[test]
                fn pbf() {
                    super::$name(cascata::Solver::Pbf(Default::default()))
                }
            }
        )*
    };
}
#[allow(unused_imports)]
pub use both_solvers;

/// The test binary's GPU (lavapipe in CI).
pub fn gpu() -> Gpu {
    static GPU: OnceLock<Gpu> = OnceLock::new();
    GPU.get_or_init(|| {
        if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
            // SAFETY: set once, before any other thread reads the environment here.
            unsafe { std::env::set_var("XDG_RUNTIME_DIR", std::env::temp_dir()) };
        }
        let g = Gpu::new().expect("a wgpu adapter (lavapipe in CI)");
        eprintln!("test GPU: {}", g.adapter_name());
        g
    })
    .clone()
}

/// A fresh RNG; the seed comes from `CASCATA_SEED` or the clock and is printed.
pub fn rng(test: &str) -> StdRng {
    let seed = std::env::var("CASCATA_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .unwrap()
                .as_nanos() as u64
        });
    eprintln!("{test}: seed {seed} (rerun with CASCATA_SEED={seed})");
    StdRng::seed_from_u64(seed)
}

/// Unit-ish box params with a small capacity, under WCSPH (the model these tests were written
/// for, and the one `CpuFluid` twins; tests that want PBF set it).
pub fn box_params(extent: Vec3, capacity: u32) -> FluidParams {
    FluidParams {
        solver: Solver::Wcsph,
        domain: Domain::new(Vec3::ZERO, extent),
        capacity,
        ..Default::default()
    }
}

/// The scene files of `scenes/`, sorted.
pub fn scene_files() -> Vec<std::path::PathBuf> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    v.sort();
    v
}

/// `n` random points in [lo, hi].
pub fn random_points(r: &mut StdRng, n: usize, lo: Vec3, hi: Vec3) -> Vec<Vec3> {
    (0..n)
        .map(|_| {
            Vec3::new(
                r.random_range(lo.x..=hi.x),
                r.random_range(lo.y..=hi.y),
                r.random_range(lo.z..=hi.z),
            )
        })
        .collect()
}

/// A jittered lattice blob: spacing `s` with jitter up to `jitter * s`, so densities vary
/// around rho0 like a real fluid's.
pub fn jittered_block(
    r: &mut StdRng,
    min: Vec3,
    counts: [u32; 3],
    s: f32,
    jitter: f32,
) -> Vec<Vec3> {
    cascata::block_positions(min, counts, s)
        .into_iter()
        .map(|p| {
            p + Vec3::new(
                r.random_range(-jitter..=jitter),
                r.random_range(-jitter..=jitter),
                r.random_range(-jitter..=jitter),
            ) * s
        })
        .collect()
}

/// Random velocities with components in [-v, v].
pub fn random_velocities(r: &mut StdRng, n: usize, v: f32) -> Vec<Vec3> {
    random_points(r, n, Vec3::splat(-v), Vec3::splat(v))
}

/// Lattice points at spacing `s` within `radius` of `centre` (a ball of particles).
pub fn ball_lattice(centre: Vec3, radius: f32, s: f32) -> Vec<Vec3> {
    let n = (radius / s).ceil() as i32 + 1;
    let mut pos = Vec::new();
    for x in -n..=n {
        for y in -n..=n {
            for z in -n..=n {
                let o = Vec3::new(x as f32, y as f32, z as f32) * s;
                if o.length() <= radius {
                    pos.push(centre + o);
                }
            }
        }
    }
    pos
}

/// Runs `stages` once in a fixed frame of `dt` (after the plan stage, which sets the
/// substep's dt on the GPU), for the tests that compare single passes with their CPU twins.
pub fn once(
    f: &mut cascata::GpuFluid,
    dt: f32,
    stages: impl FnOnce(&mut cascata::GpuFluid, &mut cascata::fluid::Frame),
) {
    let mut frame = f.begin_fixed(dt, 1).unwrap();
    f.plan_substep(&mut frame);
    stages(f, &mut frame);
    f.end_frame(frame).unwrap();
}

/// Random particles in a small box, some near the walls, with velocities.
pub fn random_fluid(
    test: &str,
    n: usize,
    open: OpenSides,
    solver: Solver,
) -> (GpuFluid, FluidParams, Vec<Vec3>, Vec<Vec3>) {
    // A capacity just over the particles, or past `pbf2013::PACK_FROM`, where the PBF
    // neighbour lists may pack, or past `fluid::SPLIT_BELOW`, where they are kept in chunks
    // of 4 words too (`pbf2013::ListLayout`).
    let capacity = match rng(&format!("{test} capacity")).random_range(0..3) {
        0 => n as u32 + 16,
        1 => cascata::sph::pbf2013::PACK_FROM,
        _ => cascata::fluid::SPLIT_BELOW,
    };
    random_fluid_in(test, n, open, solver, capacity)
}

/// [`random_fluid`] with a given capacity (at least n; a random few hundred more are added).
pub fn random_fluid_in(
    test: &str,
    n: usize,
    open: OpenSides,
    solver: Solver,
    capacity: u32,
) -> (GpuFluid, FluidParams, Vec<Vec3>, Vec<Vec3>) {
    let gpu = gpu();
    let mut r = rng(test);
    let capacity = capacity.max(n as u32) + r.random_range(16..1000);
    let mut p = box_params(Vec3::new(0.3, 0.25, 0.2), capacity);
    p.open = open;
    p.solver = solver;
    // Densities above and below rho0: a jittered lattice at 0.85-1.1 x spacing, plus strays.
    let s = p.spacing * r.random_range(0.85..1.1);
    let mut pos = jittered_block(&mut r, Vec3::splat(0.005), [12, 10, 8], s, 0.35);
    pos.truncate(n);
    let extra = n - pos.len();
    pos.extend(random_points(&mut r, extra, Vec3::ZERO, p.domain.max));
    for x in &mut pos {
        *x = x.clamp(p.domain.min, p.domain.max);
    }
    let vel = random_velocities(&mut r, n, 2.0);
    // The grid's split in x: automatic or any k (every k must give the same neighbours).
    p.grid_split_x = match r.random_range(0..=8) {
        0 => None,
        k => Some(k),
    };
    let mut f = GpuFluid::new(&gpu, p).unwrap();
    f.spawn(&pos, &vel).unwrap();
    (f, p, pos, vel)
}

/// Every particle's lambda in `d` is the one its stored terms give (the CPU's formula on the
/// GPU's density and terms, within 1e-5 of it: the same f32 operations but for a fused
/// multiply-add).
pub fn lambdas_match_terms(d: &DebugArrays, p: &FluidParams) {
    let Solver::Pbf(s) = &p.solver else {
        panic!("lambda is PBF's");
    };
    let eps = cascata::sph::pbf2013::epsilon(p, s);
    for i in 0..d.count as usize {
        let t = &d.accel[i];
        let own = ConstraintTerms {
            rho: d.density[i],
            grad: Vec3::new(t[0], t[1], t[2]),
            others: t[3],
            neighbours: d.neighbours[i],
        }
        .lambda(p.rest_density, eps);
        assert!(
            (d.lambda[i] - own).abs() <= 1e-5 * own.abs() + 1e-12,
            "lambda of {i}: gpu {} from its terms {own}",
            d.lambda[i]
        );
    }
}

/// Every particle's lambda after a solids pass is the one its stored terms give, the pass
/// having written it again where it added to them (the correction reads lambda, not the
/// terms; [`lambdas_match_terms`]). Returns how many lambdas the pass changed.
pub fn lambdas_follow_terms(before: &DebugArrays, after: &DebugArrays, p: &FluidParams) -> usize {
    assert_eq!(after.lambda.len(), before.lambda.len());
    lambdas_match_terms(after, p);
    (0..after.count as usize)
        .filter(|&i| after.lambda[i] != before.lambda[i])
        .count()
}
