//! Shader contract tests: every WGSL module the crate compiles parses and validates with naga;
//! each struct shared by Rust and WGSL has the size and member offsets of its `#[repr(C)]`
//! Rust mirror (members named alike; `_`-prefixed padding is not compared by name); and the
//! constants shared by Rust and WGSL agree. Every file under `shaders/` is part of some
//! module checked here.

use crate::coupling::gpu_bodies::{BodyGpu, ContactParams, WaterShare};
use crate::fluid::buffers::{FrameGpu, SimParamsGpu, StateGpu};
use crate::fluid::passes::SpawnBatchGpu;
use crate::fluid::queries::QueryFrame;
use crate::fluid::sources::{EmitFrame, FaucetGpu, SinkGpu};
use crate::heightmap::clear::ClearParams;
use crate::heightmap::raster::{HeightmapGrid, RasterParams};
use crate::render::Globals;
use crate::surface::{SurfaceParamsGpu, SurfaceState};
use std::mem::{offset_of, size_of};

/// A Rust mirror: its WGSL struct name, size and named members' offsets.
struct Mirror {
    wgsl: &'static str,
    size: usize,
    fields: Vec<(&'static str, usize)>,
}

macro_rules! mirror {
    ($t:ty, $wgsl:literal, [$($f:ident),* $(,)?]) => {
        Mirror {
            wgsl: $wgsl,
            size: size_of::<$t>(),
            fields: vec![$((stringify!($f), offset_of!($t, $f))),*],
        }
    };
}

fn mirrors() -> Vec<Mirror> {
    vec![
        mirror!(
            SimParamsGpu,
            "SimParams",
            [
                domain_min,
                h,
                domain_max,
                mass,
                gravity,
                rest_density,
                dims,
                num_cells,
                inv_cell,
                stiffness,
                viscosity,
                restitution,
                poly6,
                spiky_grad,
                visc_lap,
                h2,
                open_mask,
                courant,
                sound_speed,
                coincident,
                negative_scale,
                max_debt,
                solver,
                pbf_eps,
                scorr_k,
                scorr_n,
                scorr_inv,
                xsph,
                omega,
                pbf_reach,
                pbf_substeps,
                wall_friction,
                boundary_shift,
                pbf_cap_reach,
                list_len,
                list_stride,
                pbf_max_speed,
                split_x,
                inv_cell_x,
                list_reach,
            ]
        ),
        mirror!(FrameGpu, "FrameParams", [dt, substeps, serial, mode]),
        mirror!(
            StateGpu,
            "SimState",
            [
                count,
                pending,
                removed_non_finite,
                removed_escaped,
                v_max,
                a_max,
                penetration,
                substeps_left,
                dt,
                remaining,
                v_max_prev,
                a_max_prev,
                serial,
                substeps_lo,
                substeps_hi,
                drained_new,
                emitted_lo,
                emitted_hi,
                drained_lo,
                drained_hi,
                paused,
                v_cap,
                max_neighbours,
                scorr_scale,
            ]
        ),
        mirror!(SpawnBatchGpu, "SpawnBatch", [count]),
        mirror!(EmitFrame, "EmitFrame", [faucets, requested, sinks]),
        mirror!(
            FaucetGpu,
            "FaucetGpu",
            [
                origin,
                speed,
                dir,
                age0,
                period,
                layers,
                lattice_start,
                lattice_len,
                request_start,
                id_base,
            ]
        ),
        mirror!(SinkGpu, "SinkGpu", [kind, a, b]),
        mirror!(QueryFrame, "QueryFrame", [count, spacing]),
        mirror!(crate::gpu::scan::ScanParams, "ScanParams", [n]),
        mirror!(
            SurfaceParamsGpu,
            "SurfaceParams",
            [
                clip_min,
                cell,
                clip_max,
                iso,
                max_nodes,
                max_vertices,
                max_triangles,
            ]
        ),
        mirror!(
            SurfaceState,
            "SurfaceState",
            [
                origin,
                node_count,
                dims,
                overflow,
                vertices,
                triangles,
                needed_nodes,
            ]
        ),
        mirror!(
            ContactParams,
            "ContactParams",
            [
                restitution,
                skin,
                mass,
                scale,
                bisect,
                max_steps,
                radius,
                friction,
                support_share,
                body_shift,
            ]
        ),
        mirror!(
            BodyGpu,
            "Body",
            [
                linvel,
                angvel,
                com,
                inv_mass,
                inv_inertia_a,
                inv_inertia_b,
                gravity,
                offset,
            ]
        ),
        mirror!(WaterShare, "WaterShare", [linear, spin, owed, carried]),
        mirror!(HeightmapGrid, "HeightmapGrid", [min_xz, texel, res, slots]),
        mirror!(
            RasterParams,
            "RasterParams",
            [min_xz, inv_size, y_lo, y_hi, mode]
        ),
        mirror!(ClearParams, "ClearParams", [empty]),
        mirror!(
            Globals,
            "Globals",
            [view_proj, eye, light_dir, shallow, deep, near_far]
        ),
        #[cfg(feature = "bevy")]
        mirror!(
            crate::bevy::render::WaterLookUniform,
            "Look",
            [color, sky, light]
        ),
    ]
}

/// Every module the crate compiles, by label, with its full source.
fn modules() -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = crate::fluid::passes::SOURCES
        .iter()
        .map(|(n, s)| {
            let src = crate::gpu::shader_source(&[crate::fluid::passes::PRELUDE, s]);
            (format!("fluid/{n}"), src)
        })
        .collect();
    out.push((
        "gpu/scan".into(),
        crate::gpu::shader_source(&[crate::gpu::scan::SOURCE]),
    ));
    for (n, s) in crate::surface::shader_sources() {
        out.push((format!("surface/{n}"), s));
    }
    for (n, s) in crate::coupling::shader_sources() {
        out.push((format!("coupling/{n}"), s));
    }
    out.push((
        "heightmap/raster".into(),
        crate::heightmap::raster::SOURCE.into(),
    ));
    out.push((
        "heightmap/clear".into(),
        crate::heightmap::clear::SOURCE.into(),
    ));
    use crate::heightmap::occupancy::{GRID, SOURCE};
    out.push((
        "heightmap/occupancy".into(),
        crate::gpu::shader_source(&[GRID, SOURCE]),
    ));
    use crate::render::{PRELUDE, SOLID, WATER};
    out.push(("render/solid".into(), format!("{PRELUDE}\n{SOLID}")));
    out.push(("render/water".into(), format!("{PRELUDE}\n{WATER}")));
    out.push((
        "bevy/water".into(),
        resolve_imports(include_str!("../shaders/bevy/water.wgsl")),
    ));
    out
}

/// bevy's `#import bevy_render::view::View` (resolved by bevy's naga_oil) replaced by the
/// members the water shader reads, so naga alone can check the rest of it.
fn resolve_imports(src: &str) -> String {
    src.replace(
        "#import bevy_render::view::View",
        "struct View { clip_from_world: mat4x4<f32>, world_position: vec3<f32> }",
    )
}

fn parse(label: &str, src: &str) -> naga::Module {
    parse_with_info(label, src).0
}

/// The module and its validation info (which globals each entry point uses).
fn parse_with_info(label: &str, src: &str) -> (naga::Module, naga::valid::ModuleInfo) {
    let module = naga::front::wgsl::parse_str(src)
        .unwrap_or_else(|e| panic!("{label}: {}", e.emit_to_string(src)));
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{label}: {}", e.emit_to_string(src)));
    (module, info)
}

/// (size, named members' (name, offset)) of struct `name` in `m`.
fn wgsl_struct(m: &naga::Module, name: &str) -> Option<(usize, Vec<(String, usize)>)> {
    m.types.iter().find_map(|(_, ty)| match &ty.inner {
        naga::TypeInner::Struct { members, span } if ty.name.as_deref() == Some(name) => Some((
            *span as usize,
            members
                .iter()
                .filter_map(|mb| {
                    let n = mb.name.clone()?;
                    (!n.starts_with('_')).then_some((n, mb.offset as usize))
                })
                .collect(),
        )),
        _ => None,
    })
}

#[test]
fn every_shader_parses_and_validates() {
    let modules = modules();
    for (label, src) in &modules {
        parse(label, src);
    }
    // Every file under shaders/ is in some module checked above.
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut files = Vec::new();
    for dir in std::fs::read_dir(&root).unwrap() {
        for f in std::fs::read_dir(dir.unwrap().path()).unwrap() {
            files.push(f.unwrap().path());
        }
    }
    assert!(files.len() > 20, "found only {} shader files", files.len());
    for f in files {
        let text = resolve_imports(&std::fs::read_to_string(&f).unwrap());
        assert!(
            modules.iter().any(|(_, src)| src.contains(text.trim())),
            "{} is in no checked module",
            f.display()
        );
    }
}

#[test]
fn every_kernel_fits_the_workgroup_memory_the_device_is_asked_for() {
    // `Gpu::check_limits` asks the adapter for WORKGROUP_STORAGE bytes of workgroup memory:
    // every compute entry point's workgroup variables (those it or its callees use) fit.
    let mut largest = (0, String::new());
    for (label, src) in modules() {
        let (m, info) = parse_with_info(&label, &src);
        for (k, ep) in m.entry_points.iter().enumerate() {
            let uses = info.get_entry_point(k);
            let bytes: u32 = m
                .global_variables
                .iter()
                .filter(|(h, g)| g.space == naga::AddressSpace::WorkGroup && !uses[*h].is_empty())
                .map(|(_, g)| m.types[g.ty].inner.size(m.to_ctx()))
                .sum();
            assert!(
                bytes <= crate::gpu::WORKGROUP_STORAGE,
                "{label}::{} uses {bytes} bytes of workgroup memory",
                ep.name
            );
            if bytes > largest.0 {
                largest = (bytes, format!("{label}::{}", ep.name));
            }
        }
    }
    // The largest users, PBF's sweeps by lanes (their partial sums), take 6-8 KB: the sizes
    // are counted, not zero.
    assert!(largest.0 > 6000, "largest {largest:?}");
}

#[test]
fn shared_structs_match_their_rust_mirrors() {
    let parsed: Vec<(String, naga::Module)> = modules()
        .iter()
        .map(|(l, s)| (l.clone(), parse(l, s)))
        .collect();
    for m in mirrors() {
        let mut seen = 0;
        for (label, module) in &parsed {
            let Some((size, members)) = wgsl_struct(module, m.wgsl) else {
                continue;
            };
            seen += 1;
            assert_eq!(size, m.size, "{label}: size of {}", m.wgsl);
            let rust: Vec<(String, usize)> =
                m.fields.iter().map(|(n, o)| (n.to_string(), *o)).collect();
            assert_eq!(members, rust, "{label}: members of {}", m.wgsl);
        }
        assert!(seen > 0, "no module declares {}", m.wgsl);
    }
}

/// The value of WGSL constant `name` in `m`, as f64s (one per component).
fn wgsl_const(m: &naga::Module, name: &str) -> Option<Vec<f64>> {
    use naga::{Expression, Literal};
    let c = m
        .constants
        .iter()
        .find(|(_, c)| c.name.as_deref() == Some(name))?
        .1;
    let lit = |e: &Expression| match e {
        Expression::Literal(Literal::F32(v)) => Some(*v as f64),
        Expression::Literal(Literal::U32(v)) => Some(*v as f64),
        Expression::Literal(Literal::I32(v)) => Some(*v as f64),
        _ => None,
    };
    match &m.global_expressions[c.init] {
        Expression::Compose { components, .. } => components
            .iter()
            .map(|h| lit(&m.global_expressions[*h]))
            .collect(),
        e => lit(e).map(|v| vec![v]),
    }
}

#[test]
fn shared_constants_agree() {
    use crate::sph::muller2003::{COINCIDENT_DIR, flag};
    let d = COINCIDENT_DIR;
    let want: Vec<(&str, Vec<f64>)> = vec![
        ("WG", vec![crate::gpu::WORKGROUP as f64]),
        ("FLAG_ALIVE", vec![flag::ALIVE as f64]),
        ("FLAG_ESCAPED", vec![flag::ESCAPED as f64]),
        ("FLAG_NON_FINITE", vec![flag::NON_FINITE as f64]),
        ("FLAG_DRAINED", vec![flag::DRAINED as f64]),
        ("SPARSE_HI", vec![crate::surface::cpu::SPARSE_HI as f64]),
        ("SPARSE_LO", vec![crate::surface::cpu::SPARSE_LO as f64]),
        (
            "SPARSE_BOOST",
            vec![crate::surface::cpu::SPARSE_BOOST as f64],
        ),
        (
            "QUERY_COLUMN",
            vec![crate::fluid::queries::QUERY_COLUMN as f64],
        ),
        (
            "SINK_SPHERE",
            vec![crate::fluid::sources::SINK_SPHERE as f64],
        ),
        ("COINCIDENT_DIR", vec![d.x as f64, d.y as f64, d.z as f64]),
        ("MIN_NY", vec![crate::coupling::support::MIN_NY as f64]),
        ("MOVING_SLOTS", vec![crate::heightmap::MOVING_SLOTS as f64]),
        ("GROUND_BIT", vec![crate::heightmap::GROUND_BIT as f64]),
        (
            "SQUEEZE_TEXELS",
            vec![crate::coupling::contact::SQUEEZE_TEXELS as f64],
        ),
        (
            "NO_SURFACE_BELOW",
            vec![0.1 * crate::heightmap::NO_SURFACE as f64],
        ),
        (
            "MC_ROW",
            vec![3.0 * crate::surface::tables::MAX_TRIANGLES as f64],
        ),
        ("SCAN_BLOCK", vec![crate::gpu::scan::SCAN_BLOCK as f64]),
        ("LANES", vec![crate::fluid::passes::LANES as f64]),
        (
            "PER_LANE_GROUP",
            vec![crate::fluid::passes::PER_LANE_GROUP as f64],
        ),
        ("ROWS", vec![crate::fluid::passes::ROWS as f64]),
        (
            "PER_ROW_GROUP",
            vec![crate::fluid::passes::PER_ROW_GROUP as f64],
        ),
        (
            "WORDS_PER_BODY",
            vec![crate::coupling::gpu_bodies::WORDS_PER_BODY as f64],
        ),
        (
            "CONTACT_WORD",
            vec![crate::coupling::gpu_bodies::CONTACT_WORD as f64],
        ),
        (
            "SUPPORT_WORD",
            vec![crate::coupling::gpu_bodies::SUPPORT_WORD as f64],
        ),
        (
            "SUPPORT_SUMS",
            vec![crate::coupling::gpu_bodies::SUPPORT_SUMS as f64],
        ),
        (
            "BODY_LANES",
            vec![crate::coupling::gpu_bodies::BODY_LANES as f64],
        ),
    ];
    let parsed: Vec<naga::Module> = modules().iter().map(|(l, s)| parse(l, s)).collect();
    for (name, value) in want {
        let found: Vec<Vec<f64>> = parsed.iter().filter_map(|m| wgsl_const(m, name)).collect();
        assert!(!found.is_empty(), "no module declares {name}");
        for v in found {
            assert_eq!(v.len(), value.len(), "{name}");
            for (a, b) in v.iter().zip(&value) {
                assert!(
                    (a - b).abs() <= 1e-6 * b.abs().max(1.0),
                    "{name}: WGSL {v:?}, Rust {value:?}"
                );
            }
        }
    }
}
