//! Faucets and sinks: the GPU passes against their CPU twins on random input, the flow a
//! faucet delivers, a faucet into a drain for many times the capacity, the pause when the
//! capacity is full, and the typed errors.

mod common;

use cascata::fluid::Stage;
use cascata::sources::{Faucet, FaucetClock, Sink, emitted, reserve};
use cascata::{CascataError, FluidParams, GpuFluid, PbfParams, Solver};
use common::{box_params, gpu, rng};
use glam::Vec3;
use rand::Rng;
use rand::rngs::StdRng;

fn unit(r: &mut StdRng) -> Vec3 {
    loop {
        let v = Vec3::new(
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
        );
        if v.length() > 0.2 && v.length() < 1.0 {
            return v * r.random_range(0.5..3.0);
        }
    }
}

fn random_faucet(r: &mut StdRng, p: &FluidParams) -> Faucet {
    let s = p.spacing;
    let lo = p.domain.min + 0.2 * p.domain.extent();
    let hi = p.domain.max - 0.2 * p.domain.extent();
    let mut f = Faucet {
        position: common::random_points(r, 1, lo, hi)[0],
        direction: unit(r),
        radius: r.random_range(0.3 * s..3.2 * s),
        flow: 1.0,
        speed: r.random_range(0.5..3.0),
    };
    f.flow = f.max_flow(s) * r.random_range(0.2..1.0);
    f
}

/// Emission of two random faucets, one frame's layers, against `sources::emitted`: ids in
/// order, positions within 1e-5 m and velocities within 1e-5 m/s (f32 against the twin's
/// f64 ages; the largest terms are about 1 m). Both faucets have a layer due on every seed:
/// the first frame lasts dt0 = 30-50 ms and each faucet's layer period s / (u q) (u the exit
/// speed, q its flow over its largest) is at most dt0 / 1.2, with u >= 1.6 m/s and q >= 0.5
/// (before, with dt0 5-20 ms and periods up to 200 ms, most seeds emitted nothing).
#[test]
fn emission_matches_cpu_twin() {
    let mut r = rng("emission_matches_cpu_twin");
    let g = gpu();
    let p = box_params(Vec3::splat(1.0), 8192);
    let mut fluid = GpuFluid::new(&g, p).unwrap();
    let (dt0, dt1) = (r.random_range(0.03..0.05), r.random_range(0.01..0.05));
    let faucets = [(); 2].map(|_| {
        let mut f = random_faucet(&mut r, &p);
        let q = r.random_range(0.5..1.0);
        f.speed = r.random_range((1.2 * p.spacing / (dt0 * q)).max(1.6)..3.0);
        f.flow = f.max_flow(p.spacing) * q;
        f
    });
    for f in faucets {
        fluid.add_faucet(f).unwrap();
    }
    // The first frame emits nothing (a frame's layers come out at the start of the next).
    fluid.debug_stages(dt0, &[Stage::Sources]).unwrap();
    assert_eq!(fluid.particles().unwrap().len(), 0);
    fluid.debug_stages(dt1, &[Stage::Sources]).unwrap();
    let got = fluid.particles().unwrap();
    let mut want = Vec::new();
    for f in &faucets {
        let (lattice, period) = (f.lattice(p.spacing), f.period(p.spacing));
        let mut clock = FaucetClock::default();
        clock.advance(0.0, period);
        let layers = clock.advance(dt0 as f64, period);
        assert!(
            layers.count >= 1,
            "no layer due in {dt0} s of period {period} s"
        );
        want.extend(emitted(f, &lattice, layers, period, p.gravity));
    }
    assert_eq!(got.len(), want.len(), "particle count");
    for (i, (x, v)) in want.iter().enumerate() {
        assert_eq!(got.ids[i], i as u32, "ids in emission order");
        let (dx, dv) = (got.positions[i] - *x, got.velocities[i] - *v);
        assert!(
            dx.length() < 1e-5,
            "particle {i}: {} vs {x}",
            got.positions[i]
        );
        assert!(
            dv.length() < 1e-5,
            "particle {i}: {} vs {v}",
            got.velocities[i]
        );
    }
    assert_eq!(fluid.stats_sync().unwrap().emitted, want.len() as u64);
}

/// The slot reservation (`emit_reserve.wgsl`) against `sources::reserve`, exactly: two to six
/// random faucets whose requests do not all fit in the free slots left by a random pre-filled
/// count, but the smallest does (so both granting and pausing are exercised on every seed). The
/// granted faucets' particles sit in their reserved slots with their ids; the paused ones
/// emit nothing; the counts and the stats agree.
#[test]
fn reservation_matches_cpu_twin() {
    let mut r = rng("reservation_matches_cpu_twin");
    let g = gpu();
    let template = box_params(Vec3::splat(1.0), 1);
    let s = template.spacing;
    let faucets: Vec<Faucet> = (0..r.random_range(2..=6))
        .map(|_| random_faucet(&mut r, &template))
        .collect();
    // The first frame's dt is longer than every faucet's layer period: each has layers to
    // emit on the second frame.
    let longest = faucets.iter().map(|f| f.period(s)).fold(0.0, f64::max);
    let dt0 = (1.2 * longest + r.random_range(0.0..0.02)) as f32;
    let needs: Vec<u32> = faucets
        .iter()
        .map(|f| {
            let period = f.period(s);
            let mut clock = FaucetClock::default();
            clock.advance(0.0, period);
            clock.advance(dt0 as f64, period).count * f.lattice(s).len() as u32
        })
        .collect();
    let total: u32 = needs.iter().sum();
    let smallest = *needs.iter().min().unwrap();
    assert!(smallest > 0, "needs {needs:?}");
    let free = r.random_range(smallest..total);
    let cap = total + r.random_range(1..1000);
    let prefill = cap - free;
    let p = box_params(Vec3::splat(1.0), cap);
    let mut fluid = GpuFluid::new(&g, p).unwrap();
    let points =
        common::random_points(&mut r, prefill as usize, Vec3::splat(0.1), Vec3::splat(0.9));
    fluid
        .spawn(&points, &vec![Vec3::ZERO; points.len()])
        .unwrap();
    for f in &faucets {
        fluid.add_faucet(*f).unwrap();
    }
    fluid.debug_stages(dt0, &[Stage::Sources]).unwrap();
    fluid
        .debug_stages(r.random_range(0.01..0.05), &[Stage::Sources])
        .unwrap();
    let want = reserve(prefill, cap, &needs);
    assert!(want.paused > 0 && want.emitted > 0, "{want:?}");
    let st = fluid.stats_sync().unwrap();
    assert_eq!(st.alive, want.count, "count; needs {needs:?}, free {free}");
    assert_eq!(st.emitted, want.emitted as u64);
    assert_eq!(
        st.faucets_paused, want.paused,
        "needs {needs:?}, free {free}"
    );
    let got = fluid.particles().unwrap();
    assert_eq!(got.len(), want.count as usize);
    for (i, x) in points.iter().enumerate() {
        assert_eq!(got.ids[i], i as u32);
        assert!(
            (got.positions[i] - *x).length() < 1e-6,
            "pre-filled particle {i} moved"
        );
    }
    // Ids are handed out for every request in faucet order, granted or not.
    let mut request = prefill;
    for (k, f) in faucets.iter().enumerate() {
        if let Some(slot) = want.slots[k] {
            let period = f.period(s);
            let mut clock = FaucetClock::default();
            clock.advance(0.0, period);
            let layers = clock.advance(dt0 as f64, period);
            let lattice = f.lattice(s);
            for (j, (x, _)) in emitted(f, &lattice, layers, period, p.gravity)
                .iter()
                .enumerate()
            {
                let at = slot as usize + j;
                assert_eq!(got.ids[at], request + j as u32, "faucet {k} particle {j}");
                assert!(
                    (got.positions[at] - *x).length() < 1e-5,
                    "faucet {k} particle {j}"
                );
            }
        }
        request += needs[k];
    }
}

fn random_sink(r: &mut StdRng) -> Sink {
    let c = common::random_points(r, 1, Vec3::splat(0.1), Vec3::splat(0.9))[0];
    if r.random_bool(0.5) {
        let half = Vec3::new(
            r.random_range(0.05..0.3),
            r.random_range(0.05..0.3),
            r.random_range(0.05..0.3),
        );
        Sink::Box {
            min: c - half,
            max: c + half,
        }
    } else {
        Sink::Sphere {
            center: c,
            radius: r.random_range(0.05..0.35),
        }
    }
}

/// The drain pass against `Sink::contains`: exactly the particles inside some sink go, and
/// are counted. Particles closer than 1e-4 m to a sink's boundary are kept out of the input
/// so that rounding cannot decide (the test is exact on the rest).
#[test]
fn drain_matches_cpu_twin() {
    let mut r = rng("drain_matches_cpu_twin");
    let g = gpu();
    let p = box_params(Vec3::splat(1.0), 4096);
    let mut fluid = GpuFluid::new(&g, p).unwrap();
    let sinks: Vec<Sink> = (0..r.random_range(1..5))
        .map(|_| random_sink(&mut r))
        .collect();
    for s in &sinks {
        fluid.add_sink(*s).unwrap();
    }
    let near = |x: Vec3| {
        let d = Vec3::splat(1e-4);
        sinks.iter().any(|s| {
            let a = (0..8).map(|k| {
                let o = Vec3::new(
                    if k & 1 == 0 { -d.x } else { d.x },
                    if k & 2 == 0 { -d.y } else { d.y },
                    if k & 4 == 0 { -d.z } else { d.z },
                );
                s.contains(x + o)
            });
            let inside: Vec<bool> = a.collect();
            inside.iter().any(|&b| b) && !inside.iter().all(|&b| b)
        })
    };
    let pos: Vec<Vec3> = common::random_points(&mut r, 3000, Vec3::splat(0.01), Vec3::splat(0.99))
        .into_iter()
        .filter(|&x| !near(x))
        .collect();
    fluid.spawn(&pos, &vec![Vec3::ZERO; pos.len()]).unwrap();
    fluid
        .debug_stages(0.001, &[Stage::Sources, Stage::Grid])
        .unwrap();
    let got = fluid.particles().unwrap();
    let kept: Vec<u32> = (0..pos.len() as u32)
        .filter(|&i| !sinks.iter().any(|s| s.contains(pos[i as usize])))
        .collect();
    assert_eq!(got.ids, kept);
    let stats = fluid.stats_sync().unwrap();
    assert_eq!(stats.drained, (pos.len() - kept.len()) as u64);
    assert_eq!(stats.alive as usize, kept.len());
}

/// The volume a faucet delivers per second, counted over a window of at least 120 layers
/// (so that the one layer a window may cut is under 1 %), is the set flow within 2 %. A sink
/// on the floor keeps the pool small.
#[test]
fn faucet_delivers_its_flow() {
    let mut r = rng("faucet_delivers_its_flow");
    let g = gpu();
    let mut p = box_params(Vec3::new(0.4, 0.6, 0.4), 16384);
    p.solver = Solver::Pbf(PbfParams::default());
    let mut fluid = GpuFluid::new(&g, p).unwrap();
    let s = p.spacing;
    let mut f = Faucet {
        position: Vec3::new(0.2, 0.5, 0.2),
        direction: Vec3::NEG_Y,
        radius: r.random_range(1.0 * s..2.5 * s),
        flow: 1.0,
        speed: r.random_range(1.5..3.0),
    };
    f.flow = f.max_flow(s) * r.random_range(0.5..1.0);
    fluid.add_faucet(f).unwrap();
    fluid
        .add_sink(Sink::Box {
            min: Vec3::new(-1.0, -1.0, -1.0),
            max: Vec3::new(2.0, 0.15, 2.0),
        })
        .unwrap();
    let dt = 1.0 / 60.0;
    let frames = ((120.0 * f.period(s) / dt as f64).ceil() as u32).max(30);
    for _ in 0..10 {
        fluid.step(dt).unwrap();
    }
    let e0 = fluid.stats_sync().unwrap().emitted;
    for _ in 0..frames {
        fluid.step(dt).unwrap();
    }
    let st = fluid.stats_sync().unwrap();
    let litres = (st.emitted - e0) as f64 * (s as f64).powi(3) * 1000.0;
    let rate = litres / (frames as f64 * dt as f64);
    let err = (rate / f.flow as f64 - 1.0).abs();
    eprintln!(
        "flow {} L/s, measured {rate:.4} L/s ({:.2} %)",
        f.flow,
        100.0 * err
    );
    assert!(err < 0.02, "flow {} L/s measured {rate} L/s", f.flow);
    assert_eq!(st.faucets_paused, 0);
    assert!(st.drained > 0, "the sink removed nothing");
}

/// A faucet into a drain for five times the capacity: no error, never more than the capacity
/// alive, every particle finite and in the domain, and emitted = drained + alive (+ escapes,
/// none here: the domain is closed).
#[test]
fn faucet_into_drain_runs_past_capacity() {
    let mut r = rng("faucet_into_drain_runs_past_capacity");
    let g = gpu();
    let cap = 1024;
    let mut p = box_params(Vec3::new(0.3, 0.5, 0.3), cap);
    p.solver = Solver::Pbf(PbfParams::default());
    let mut fluid = GpuFluid::new(&g, p).unwrap();
    let s = p.spacing;
    let mut f = Faucet {
        position: Vec3::new(0.15, 0.45, 0.15),
        direction: Vec3::new(r.random_range(-0.2..0.2), -1.0, r.random_range(-0.2..0.2)),
        radius: 2.2 * s,
        flow: 1.0,
        speed: 3.0,
    };
    f.flow = f.max_flow(s) * 0.9;
    fluid.add_faucet(f).unwrap();
    fluid
        .add_sink(Sink::Sphere {
            center: Vec3::new(0.15, 0.0, 0.15),
            radius: 0.12,
        })
        .unwrap();
    let dt = 1.0 / 60.0;
    let mut frames = 0;
    loop {
        fluid.step(dt).unwrap();
        frames += 1;
        let st = fluid.stats().unwrap();
        assert!(st.alive <= cap);
        if st.emitted > 5 * cap as u64 || frames > 2000 {
            break;
        }
    }
    let st = fluid.stats_sync().unwrap();
    assert!(
        st.emitted > 5 * cap as u64,
        "emitted {} in {frames} frames",
        st.emitted
    );
    let all = fluid.particles().unwrap();
    assert!(
        all.positions
            .iter()
            .all(|x| x.is_finite() && p.domain.contains(*x))
    );
    assert_eq!(st.removed_non_finite, 0);
    assert_eq!(
        st.emitted,
        st.drained + st.alive as u64 + st.removed_escaped as u64
    );
}

/// With no drain the capacity fills: the faucet pauses (said in the stats), never errs, and
/// the count stays at most the capacity.
#[test]
fn full_capacity_pauses_the_faucet() {
    let g = gpu();
    let cap = 600;
    let mut p = box_params(Vec3::new(0.3, 0.4, 0.3), cap);
    p.solver = Solver::Pbf(PbfParams::default());
    let mut fluid = GpuFluid::new(&g, p).unwrap();
    let mut f = Faucet {
        position: Vec3::new(0.15, 0.3, 0.15),
        radius: 0.05,
        speed: 2.0,
        ..Default::default()
    };
    f.flow = f.max_flow(p.spacing);
    fluid.add_faucet(f).unwrap();
    let mut paused = false;
    for _ in 0..60 {
        fluid.step(1.0 / 60.0).unwrap();
        let st = fluid.stats_sync().unwrap();
        assert!(st.alive <= cap);
        paused |= st.faucets_paused > 0;
    }
    let st = fluid.stats_sync().unwrap();
    assert!(paused, "never paused: {st:?}");
    assert!(st.alive as f32 > 0.8 * cap as f32, "alive {}", st.alive);
    assert_eq!(st.emitted, st.alive as u64);
}

/// Bad faucets and sinks get typed errors naming the value; handles are checked.
#[test]
fn bad_sources_are_typed_errors() {
    let g = gpu();
    let p = box_params(Vec3::splat(1.0), 1024);
    let mut fluid = GpuFluid::new(&g, p).unwrap();
    let ok = Faucet::default();
    let cases = [
        Faucet {
            position: Vec3::new(f32::NAN, 0.5, 0.5),
            ..ok
        },
        Faucet {
            position: Vec3::new(2.0, 0.5, 0.5),
            ..ok
        },
        Faucet {
            direction: Vec3::ZERO,
            ..ok
        },
        Faucet { radius: 0.0, ..ok },
        Faucet { speed: -1.0, ..ok },
        Faucet {
            flow: f32::INFINITY,
            ..ok
        },
        Faucet {
            flow: 2.0 * ok.max_flow(p.spacing),
            ..ok
        },
    ];
    for f in cases {
        assert!(fluid.add_faucet(f).is_err(), "{f:?} accepted");
    }
    assert!(matches!(
        fluid.add_faucet(Faucet { flow: 1e3, ..ok }),
        Err(CascataError::OutOfRange {
            field: "faucet.flow",
            ..
        })
    ));
    let id = fluid.add_faucet(ok).unwrap();
    for _ in 1..cascata::sources::MAX_FAUCETS {
        fluid.add_faucet(ok).unwrap();
    }
    assert!(matches!(
        fluid.add_faucet(ok),
        Err(CascataError::TooMany { .. })
    ));
    fluid.remove_faucet(id).unwrap();
    assert!(matches!(
        fluid.remove_faucet(id),
        Err(CascataError::UnknownHandle { .. })
    ));
    for s in [
        Sink::Box {
            min: Vec3::ONE,
            max: Vec3::ZERO,
        },
        Sink::Sphere {
            center: Vec3::ZERO,
            radius: f32::NAN,
        },
    ] {
        assert!(fluid.add_sink(s).is_err(), "{s:?} accepted");
    }
    // 15 default faucets pour a layer of 5 each 0.08 s.
    for _ in 0..10 {
        fluid.step(1.0 / 60.0).unwrap();
    }
    assert!(fluid.stats_sync().unwrap().emitted > 0);
}
