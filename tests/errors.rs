//! Bad input gets a typed error naming the value, never a panic.

mod common;
use cascata::gpu::Requirements;
use cascata::{CascataError, CpuFluid, Domain, FluidParams, GpuFluid};
use glam::Vec3;

fn rejects(p: FluidParams, field: &str) {
    let e = p.validate().expect_err(field);
    let text = e.to_string();
    assert!(
        text.contains(field),
        "error for {field} does not name it: {text}"
    );
    assert_eq!(CpuFluid::new(p).unwrap_err().to_string(), text);
}

#[test]
fn every_parameter_is_validated() {
    let d = FluidParams::default();
    rejects(
        FluidParams {
            spacing: f32::NAN,
            ..d
        },
        "spacing",
    );
    rejects(FluidParams { spacing: 0.0, ..d }, "spacing");
    // The grid's split in x: 1..=8, and the split grid within MAX_GRID_CELLS (a 10 m cube at
    // h = 0.04 m has 250^3 cells, 8 x that is past 2^26).
    for k in [0, 9] {
        rejects(
            FluidParams {
                grid_split_x: Some(k),
                ..d
            },
            "grid_split_x",
        );
    }
    rejects(
        FluidParams {
            grid_split_x: Some(8),
            domain: cascata::Domain::new(glam::Vec3::ZERO, glam::Vec3::splat(10.0)),
            ..d
        },
        "cells",
    );
    let k1 = FluidParams {
        grid_split_x: Some(1),
        domain: cascata::Domain::new(glam::Vec3::ZERO, glam::Vec3::splat(10.0)),
        ..d
    };
    assert!(k1.validate().is_ok(), "{:?}", k1.validate());
    rejects(FluidParams { h: -1.0, ..d }, "`h`");
    rejects(FluidParams { h: 0.01, ..d }, "h = 0.01");
    rejects(
        FluidParams {
            rest_density: 0.0,
            ..d
        },
        "rest_density",
    );
    rejects(
        FluidParams {
            mass: Some(-1.0),
            ..d
        },
        "mass",
    );
    rejects(
        FluidParams {
            stiffness: f32::INFINITY,
            ..d
        },
        "stiffness",
    );
    rejects(
        FluidParams {
            negative_pressure_scale: 2.0,
            ..d
        },
        "negative_pressure_scale",
    );
    rejects(
        FluidParams {
            viscosity: -1.0,
            ..d
        },
        "viscosity",
    );
    rejects(
        FluidParams {
            gravity: Vec3::new(0.0, f32::NAN, 0.0),
            ..d
        },
        "gravity.y",
    );
    rejects(
        FluidParams {
            wall_restitution: 1.5,
            ..d
        },
        "wall_restitution",
    );
    rejects(FluidParams { courant: 0.0, ..d }, "courant");
    rejects(
        FluidParams {
            max_substeps: 0,
            ..d
        },
        "max_substeps",
    );
    rejects(
        FluidParams {
            domain: Domain::new(Vec3::ZERO, Vec3::new(1.0, 0.0, 1.0)),
            ..d
        },
        "along y",
    );
    rejects(
        FluidParams {
            domain: Domain::new(Vec3::ZERO, Vec3::new(1.0, 1.0, f32::NAN)),
            ..d
        },
        "domain.max.z",
    );
    rejects(
        FluidParams {
            domain: Domain::new(Vec3::ZERO, Vec3::splat(100.0)),
            ..d
        },
        "cells",
    );
    rejects(FluidParams { capacity: 0, ..d }, "capacity 0");
    rejects(
        FluidParams {
            capacity: u32::MAX,
            ..d
        },
        "capacity 4294967295",
    );
    // Under PBF the neighbour lists (capacity x list_len u32 words) bound the capacity below
    // MAX_CAPACITY: 2^26 particles x 68 entries at h = 2 s pass 2^32.
    let most = cascata::params::MAX_CAPACITY as u32;
    let len = cascata::sph::pbf2013::list_len(&d);
    assert!(most as u64 * len as u64 > u32::MAX as u64);
    rejects(
        FluidParams {
            capacity: most,
            ..d
        },
        &format!("capacity {most}"),
    );
    let wcsph = FluidParams {
        capacity: most,
        solver: cascata::Solver::Wcsph,
        ..d
    };
    assert!(wcsph.validate().is_ok());
    let fits = u32::MAX / len;
    assert!(
        FluidParams {
            capacity: fits,
            ..d
        }
        .validate()
        .is_ok()
    );
    assert!(
        FluidParams {
            capacity: fits + 1,
            ..d
        }
        .validate()
        .is_err()
    );
    assert!(FluidParams::default().validate().is_ok());
}

#[test]
fn spawning_past_capacity_is_an_error() {
    let gpu = common::gpu();
    let p = common::box_params(Vec3::splat(0.5), 100);
    let mut g = GpuFluid::new(&gpu, p).unwrap();
    let mut c = CpuFluid::new(p).unwrap();
    g.spawn_block(Vec3::ZERO, [4, 4, 4]).unwrap();
    c.spawn_block(Vec3::ZERO, [4, 4, 4]).unwrap();
    let want = CascataError::CapacityExceeded {
        requested: 64,
        available: 36,
    };
    assert_eq!(g.spawn_block(Vec3::ZERO, [4, 4, 4]).unwrap_err(), want);
    assert_eq!(c.spawn_block(Vec3::ZERO, [4, 4, 4]).unwrap_err(), want);
    assert_eq!(g.stats_sync().unwrap().alive, 64);
    // Outside the domain, or non-finite.
    let bad = [Vec3::new(0.1, 0.6, 0.1)];
    assert!(matches!(
        g.spawn(&bad, &[Vec3::ZERO]),
        Err(CascataError::BadParticle { index: 0, .. })
    ));
    assert!(matches!(
        c.spawn(&[Vec3::splat(0.1)], &[Vec3::new(f32::NAN, 0.0, 0.0)]),
        Err(CascataError::BadParticle { .. })
    ));
}

#[test]
fn bad_time_steps_are_errors() {
    let gpu = common::gpu();
    let p = common::box_params(Vec3::splat(0.5), 100);
    let mut g = GpuFluid::new(&gpu, p).unwrap();
    let mut c = CpuFluid::new(p).unwrap();
    for dt in [0.0, -1.0, f32::NAN, f32::INFINITY] {
        let want = CascataError::BadTimeStep { dt };
        let same = |e: CascataError| e.to_string() == want.to_string();
        assert!(same(g.step(dt).unwrap_err()), "gpu step({dt})");
        assert!(same(g.step_fixed(dt).unwrap_err()), "gpu step_fixed({dt})");
        assert!(same(c.step(dt).unwrap_err()), "cpu step({dt})");
    }
}

#[test]
fn device_limits_and_gpu_errors_surface_as_err() {
    let gpu = common::gpu();
    let too_big = Requirements {
        storage_binding: u64::MAX,
        storage_buffers_per_stage: 8,
    };
    assert!(matches!(
        gpu.check(&too_big),
        Err(CascataError::DeviceLimit {
            required: u64::MAX,
            ..
        })
    ));
    // A wgpu validation error becomes an Err.
    let scope = gpu.scope();
    invalid_buffer(&gpu);
    assert!(matches!(
        scope.finish("test"),
        Err(CascataError::Gpu {
            context: "test",
            ..
        })
    ));
}

/// A scope abandoned by an early error return (dropped, not finished) pops cleanly, inside
/// another scope too: the outer scope still catches its own errors afterwards, and nothing
/// panics (wgpu requires scopes popped in the reverse of their push order).
#[test]
fn an_abandoned_error_scope_unwinds_cleanly() {
    let gpu = common::gpu();
    let outer = gpu.scope();
    for _ in 0..3 {
        let inner = gpu.scope();
        drop(inner);
    }
    invalid_buffer(&gpu);
    assert!(matches!(
        outer.finish("outer"),
        Err(CascataError::Gpu {
            context: "outer",
            ..
        })
    ));
    assert!(gpu.scope().finish("after").is_ok());
}

/// An error outside every scope is counted (and logged), on a device of its own so that no
/// other test's work is in the count.
#[test]
fn an_uncaptured_error_is_counted() {
    let gpu = cascata::Gpu::new().unwrap();
    assert_eq!(gpu.uncaptured_errors(), 0);
    invalid_buffer(&gpu);
    gpu.wait().unwrap();
    assert_eq!(gpu.uncaptured_errors(), 1);
    assert_eq!(gpu.clone().uncaptured_errors(), 1, "clones share the count");
}

/// Makes a wgpu validation error: MAP_READ may only pair with COPY_DST.
fn invalid_buffer(gpu: &cascata::Gpu) {
    let _b = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: 16,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    });
}

/// A device of its own on the first Vulkan adapter (lavapipe here) with the adapter's limits,
/// but only `storage` storage buffers per shader stage.
fn device_with_storage_buffers(storage: u32) -> cascata::Gpu {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()))
        .into_iter()
        .min_by_key(|a| (a.get_info().backend != wgpu::Backend::Vulkan) as u32)
        .expect("no adapter");
    let limits = wgpu::Limits {
        max_storage_buffers_per_shader_stage: storage,
        ..adapter.limits()
    };
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("storage-buffer limit"),
        required_features: wgpu::Features::empty(),
        required_limits: limits,
        experimental_features: wgpu::ExperimentalFeatures::disabled(),
        memory_hints: wgpu::MemoryHints::Performance,
        trace: wgpu::Trace::Off,
    }))
    .unwrap();
    cascata::Gpu::from_device(device, queue)
}

/// The storage-buffer counts the crate asks of a device are what its passes bind: on a device
/// with exactly `fluid::STORAGE_BUFFERS_PER_STAGE` the water alone builds and steps, and with
/// `coupling::world::STORAGE_BUFFERS_PER_STAGE` a world with fixed and moving solids (every
/// coupling pass) does; one fewer is refused by the check, naming the limit. A pass that binds
/// more than its module declares fails here (wgpu refuses its pipeline layout).
fn declared_storage_buffers_suffice(solver: cascata::Solver) {
    use cascata::coupling::{CouplingParams, Readback, WaterWorld};
    use rapier3d::prelude::*;
    let p = FluidParams {
        solver,
        domain: Domain::new(Vec3::ZERO, Vec3::splat(0.3)),
        capacity: 600,
        ..Default::default()
    };
    let fluid_need = cascata::fluid::STORAGE_BUFFERS_PER_STAGE;
    let gpu = device_with_storage_buffers(fluid_need);
    let mut f = GpuFluid::new(&gpu, p).unwrap();
    f.spawn_block(Vec3::splat(0.03), [6, 6, 6]).unwrap();
    for _ in 0..3 {
        f.step(1.0 / 60.0).unwrap();
    }
    assert_eq!(f.particles().unwrap().len(), 216);

    let world_need = cascata::coupling::world::STORAGE_BUFFERS_PER_STAGE;
    let mut w = common::world::World::new(Vector::new(0.0, -9.81, 0.0));
    w.colliders.insert(
        ColliderBuilder::cuboid(0.05, 0.02, 0.05).translation(Vector::new(0.22, 0.02, 0.22)),
    );
    let b = w
        .bodies
        .insert(RigidBodyBuilder::dynamic().translation(Vector::new(0.1, 0.15, 0.1)));
    w.colliders.insert_with_parent(
        ColliderBuilder::cuboid(0.03, 0.02, 0.03).density(500.0),
        b,
        &mut w.bodies,
    );
    let cp = CouplingParams {
        resolution: [32, 32],
        readback: Readback::Sync,
        ..Default::default()
    };
    let few = device_with_storage_buffers(world_need - 1);
    let e = WaterWorld::new(&few, p, cp)
        .err()
        .expect("too few storage buffers");
    assert!(
        e.to_string()
            .contains("max_storage_buffers_per_shader_stage"),
        "{e}"
    );
    let gpu = device_with_storage_buffers(world_need);
    let mut water = WaterWorld::new(&gpu, p, cp).unwrap();
    water
        .fluid
        .spawn_block(Vec3::new(0.03, 0.0, 0.03), [8, 6, 8])
        .unwrap();
    for _ in 0..3 {
        water.step(&mut w.bodies, &w.colliders, &w.ip).unwrap();
        w.step();
    }
    assert_eq!(water.fluid.particles().unwrap().len(), 384);
}

common::both_solvers!(declared_storage_buffers_suffice);

/// The submit thread keeps the queue's order: a buffer written right after a frame that copies
/// it is written after that copy (the write waits for the frame's submit); a write queued with
/// the frame (`Commands::writes`, `Recorder::upload`) lands after the writes made before the
/// frame was handed over and before its copy (odd frames); and an error that the frame's
/// finish raises comes back from the next flush, naming the submit.
#[test]
fn the_submit_thread_keeps_order_and_reports_errors() {
    use wgpu::BufferUsages as U;
    let gpu = cascata::Gpu::new().unwrap();
    let mut r = common::rng("the_submit_thread_keeps_order_and_reports_errors");
    let words: Vec<u32> = (0..64).map(|_| rand::Rng::random(&mut r)).collect();
    let later: Vec<u32> = words.iter().map(|w| !w).collect();
    let buffer = |usage| {
        gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: None,
            size: 256,
            usage,
            mapped_at_creation: false,
        })
    };
    let (src, dst) = (
        buffer(U::COPY_SRC | U::COPY_DST),
        buffer(U::COPY_SRC | U::COPY_DST),
    );
    for frame in 0..20 {
        let with_frame = frame % 2 == 1;
        let before = if with_frame { &later } else { &words };
        gpu.write_buffer(&src, 0, bytemuck::cast_slice(before));
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(&src, 0, &dst, 0, 256);
        let writes = match with_frame {
            true => vec![cascata::gpu::Write::new(
                &src,
                0,
                bytemuck::cast_slice(&words),
            )],
            false => Vec::new(),
        };
        gpu.submit_later(
            cascata::gpu::Commands {
                writes,
                head: Vec::new(),
                pass: None,
                encoder: enc,
                tail: None,
            },
            Vec::new(),
        );
        // Meant for the next frame: it must not reach the copy above.
        gpu.write_buffer(&src, 0, bytemuck::cast_slice(&later));
        let got: Vec<u32> =
            bytemuck::pod_collect_to_vec(&cascata::gpu::read_buffer(&gpu, &dst, 0, 256).unwrap());
        assert_eq!(got, words, "frame {frame}: the copy saw the later write");
    }
    gpu.flush().unwrap();
    // A copy from a buffer without COPY_SRC fails when the encoder is finished, on the thread.
    let mut enc = gpu.device.create_command_encoder(&Default::default());
    enc.copy_buffer_to_buffer(&buffer(U::COPY_DST), 0, &dst, 0, 256);
    let cmds = cascata::gpu::Commands {
        writes: Vec::new(),
        head: Vec::new(),
        pass: None,
        encoder: enc,
        tail: None,
    };
    gpu.submit_later(cmds, Vec::new());
    assert!(matches!(
        gpu.flush(),
        Err(CascataError::Gpu {
            context: "frame submit",
            ..
        })
    ));
    assert!(gpu.flush().is_ok(), "an error is returned once");
    assert_eq!(gpu.uncaptured_errors(), 0, "the thread's scopes caught it");
}

#[test]
fn the_device_is_sought_on_the_primary_backends_unless_wgpu_backend_says_otherwise() {
    // Without WGPU_BACKEND: Vulkan, Metal, DX12 and never GL (wgpu's GL adapter on a machine
    // with no Vulkan driver panicked inside wgpu-hal instead of giving Gpu::new's error).
    let default = cascata::gpu::instance_backends(None);
    assert_eq!(default, wgpu::Backends::PRIMARY);
    assert!(!default.contains(wgpu::Backends::GL));
    // WGPU_BACKEND's list, parsed as wgpu parses it, is taken as it is.
    let gl = wgpu::Backends::from_comma_list("gl");
    assert_eq!(
        cascata::gpu::instance_backends(Some(gl)),
        wgpu::Backends::GL
    );
    let both = wgpu::Backends::from_comma_list("vulkan, gl");
    assert_eq!(cascata::gpu::instance_backends(Some(both)), both);
}
