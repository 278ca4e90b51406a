//! Scene files: every scene in `scenes/` runs headless for a few frames (stepping, metrics,
//! a rendered frame) with no GPU error; every example runs; a scene round-trips through RON;
//! each kind of bad scene gives its error, with the line where the file is at fault.

mod common;

use cascata::CascataError;
use cascata::scene::{Scene, SceneRun};
use std::path::Path;

#[test]
fn every_scene_runs_headless() {
    let files = common::scene_files();
    assert!(files.len() >= 3, "scenes: {files:?}");
    let g = common::gpu();
    for f in files {
        let scene = Scene::load(&f).unwrap();
        let mut run = SceneRun::new(&g, &scene).unwrap_or_else(|e| panic!("{f:?}: {e}"));
        for _ in 0..3 {
            run.step().unwrap_or_else(|e| panic!("{f:?}: {e}"));
        }
        let m = run.metrics().unwrap();
        assert!(m.particles > 0, "{f:?}: no water");
        assert_eq!(m.non_finite, 0, "{f:?}");
        let img = run.render(96, 64).unwrap();
        assert_eq!(img.dimensions(), (96, 64));
    }
    g.wait().unwrap();
    assert_eq!(
        g.uncaptured_errors(),
        0,
        "wgpu errors outside the crate's scopes"
    );
}

#[test]
fn scenes_round_trip() {
    for f in common::scene_files() {
        let a = Scene::load(&f).unwrap();
        let b = Scene::parse(&a.to_ron(), "round trip").unwrap();
        assert_eq!(a, b, "{f:?}");
    }
}

fn syntax_error(text: &str) -> (usize, String) {
    match Scene::parse(text, "bad.ron") {
        Err(CascataError::SceneSyntax { line, message, .. }) => (line, message),
        other => panic!("expected a syntax error, got {other:?}"),
    }
}

const GOOD: &str = "Scene(
    domain: (min: (0.0, 0.0, 0.0), max: (0.4, 0.3, 0.3)),
    fluid: (capacity: 4000),
    blocks: [(min: (0.0, 0.0, 0.0), max: (0.2, 0.1, 0.3))],
    faucets: [(position: (0.2, 0.25, 0.15), radius: 0.02, flow: 0.5, speed: 2.0)],
    bodies: [(shape: Ball(radius: 0.03), position: (0.2, 0.2, 0.15), density: 500.0)],
)";

#[test]
fn bad_scenes_name_field_and_line() {
    let g = common::gpu();
    Scene::parse(GOOD, "good").unwrap();
    // A value out of range on its own: refused while reading, at its line.
    let (line, msg) = syntax_error(&GOOD.replace("radius: 0.03", "radius: -0.03"));
    assert_eq!(line, 6, "{msg}");
    assert!(msg.contains("> 0"), "{msg}");
    // An unknown field, named.
    let (line, msg) = syntax_error(&GOOD.replace("speed: 2.0", "speed: 2.0, sped: 1.0"));
    assert_eq!(line, 5, "{msg}");
    assert!(msg.contains("sped"), "{msg}");
    // A missing field, named.
    let (_, msg) = syntax_error(&GOOD.replace("radius: 0.02, ", ""));
    assert!(msg.contains("radius"), "{msg}");
    // Bad syntax.
    let (line, _) = syntax_error(&GOOD.replace(
        "(min: (0.0, 0.0, 0.0), max: (0.2",
        "(min: (0.0, 0.0 0.0), max: (0.2",
    ));
    assert_eq!(line, 4);
    // A NaN coordinate.
    let (line, msg) =
        syntax_error(&GOOD.replace("position: (0.2, 0.2, 0.15)", "position: (0.2, NaN, 0.15)"));
    assert_eq!(line, 6, "{msg}");
    // Values wrong only beside others: refused when built, naming their place.
    for (text, place) in [
        (GOOD.replace("flow: 0.5", "flow: 50.0"), "faucets[0]"),
        (
            GOOD.replace("position: (0.2, 0.25, 0.15)", "position: (0.9, 0.25, 0.15)"),
            "faucets[0]",
        ),
        (GOOD.replace("capacity: 4000", "capacity: 10"), "blocks[0]"),
        (
            GOOD.replace(
                "Ball(radius: 0.03)",
                "ConvexHull(points: [(0.0, 0.0, 0.0)])",
            ),
            "bodies[0]",
        ),
    ] {
        let scene = Scene::parse(&text, "bad.ron").unwrap();
        match SceneRun::new(&g, &scene) {
            Err(CascataError::SceneValue { place: p, .. }) => {
                assert_eq!(p, place);
                // And its line: the entry's, as the runner names it.
                let want = text
                    .lines()
                    .position(|l| l.contains(&place[..place.len() - 3]));
                assert_eq!(
                    cascata::scene::line_of(&text, &p),
                    want.map(|l| l + 1),
                    "{p}"
                );
            }
            Err(e) => panic!("{place}: expected a SceneValue error, got {e}"),
            Ok(_) => panic!("{place}: accepted"),
        }
    }
    // A file that is not there.
    assert!(matches!(
        Scene::load("no/such/scene.ron"),
        Err(CascataError::SceneSyntax { .. })
    ));
}

/// The examples, built by `cargo test` beside this test, run for a few frames.
#[test]
fn every_example_runs() {
    let exe = std::env::current_exe().unwrap();
    let dir = exe.parent().unwrap().parent().unwrap().join("examples");
    for (name, args) in [
        ("dam_break", vec!["3", "500"]),
        ("raw_rapier", vec!["3"]),
        ("faucet", vec!["3"]),
    ] {
        let path = dir.join(name);
        assert!(path.exists(), "{path:?} not built");
        let out = std::process::Command::new(&path)
            .args(&args)
            .current_dir(std::env::temp_dir())
            .env("RUST_LOG", "warn")
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("rror"), "{name} logged an error: {err}");
    }
}

/// Where a dropped body appears: on the drop plane (80 % of the domain's height), inside the
/// domain at least 4 spacings from the side walls, on the ray wherever the ray crosses the
/// plane inside that margin; `None` only for rays parallel to the plane or pointing away.
#[test]
fn drop_points_lie_on_the_ray_inside_the_domain() {
    use cascata::scene::drop_point;
    use glam::Vec3;
    use rand::Rng;
    let mut r = common::rng("drop_points_lie_on_the_ray_inside_the_domain");
    let p = Scene::load(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/faucet.ron"))
        .unwrap()
        .fluid_params()
        .unwrap();
    let d = p.domain;
    let top = d.min.y + 0.8 * (d.max.y - d.min.y);
    let m = 4.0 * p.spacing;
    let (mut hits, mut on_ray) = (0, 0);
    for k in 0..500 {
        // Origins never within 1 cm of the plane's height (a ray from there grazes it).
        let origin = loop {
            let o = Vec3::new(
                r.random_range(-1.0..1.5),
                r.random_range(-0.5..1.5),
                r.random_range(-1.0..1.5),
            );
            if (o.y - top).abs() > 0.01 {
                break o;
            }
        };
        // Every other ray aims at a point of the plane inside the margin (it must give that
        // point); the others point anywhere (a random point of a sphere shell).
        let aim = (k % 2 == 1).then(|| {
            Vec3::new(
                r.random_range(d.min.x + m + 1e-3..d.max.x - m - 1e-3),
                top,
                r.random_range(d.min.z + m + 1e-3..d.max.z - m - 1e-3),
            )
        });
        let dir = match aim {
            Some(a) => (a - origin).normalize(),
            None => loop {
                let v = Vec3::new(
                    r.random_range(-1.0..1.0),
                    r.random_range(-1.0..1.0),
                    r.random_range(-1.0..1.0),
                );
                if v.length() > 0.1 {
                    break v.normalize();
                }
            },
        };
        if let Some(a) = aim {
            let x = drop_point(origin, dir, &p).expect("a ray aimed inside the margin");
            assert!((x - a).length() < 1e-4, "aimed at {a}, got {x}");
        }
        let t = (top - origin.y) / dir.y;
        match drop_point(origin, dir, &p) {
            Some(x) => {
                hits += 1;
                assert!(t >= 0.0, "a point for a ray pointing away: {origin} {dir}");
                assert!((x.y - top).abs() < 1e-5, "off the drop plane: {x}");
                assert!(
                    x.x >= d.min.x + m - 1e-5
                        && x.x <= d.max.x - m + 1e-5
                        && x.z >= d.min.z + m - 1e-5
                        && x.z <= d.max.z - m + 1e-5,
                    "outside the margin: {x}"
                );
                let cross = origin + t * dir;
                if cross.x > d.min.x + m
                    && cross.x < d.max.x - m
                    && cross.z > d.min.z + m
                    && cross.z < d.max.z - m
                {
                    on_ray += 1;
                    assert!(
                        (cross - x).length() < 1e-4,
                        "not on the ray: {x} vs {cross}"
                    );
                }
            }
            None => assert!(
                t < 0.0 || t.is_nan() || dir.y.abs() < 1e-6,
                "no point for a ray crossing the plane: {origin} {dir}"
            ),
        }
    }
    // Straight down from above the domain always gives a point, on the ray.
    let above = Vec3::new(
        0.5 * (d.min.x + d.max.x),
        d.max.y + 1.0,
        0.5 * (d.min.z + d.max.z),
    );
    assert_eq!(
        drop_point(above, Vec3::NEG_Y, &p),
        Some(Vec3::new(above.x, top, above.z))
    );
    assert!(
        hits >= 250 && on_ray >= 250,
        "{hits} hits, {on_ray} on the ray"
    );
    assert_eq!(
        drop_point(above, Vec3::X, &p),
        None,
        "a ray parallel to the plane"
    );
}

/// Dropped bodies: every shape builds a collider with volume, light and heavy in turn; dropped
/// under the faucet of the faucet scene, a heavy one sinks below the water's top and a light
/// one stays above the floor (headless, the `--drop-every` path).
#[test]
fn dropped_bodies_build_and_fall_into_the_water() {
    use cascata::scene::BodySpec;
    use glam::Vec3;
    for n in 0..10 {
        let b = BodySpec::dropped(n, Vec3::new(0.2, 0.3, 0.2), 0.02);
        let c = b
            .collider()
            .unwrap_or_else(|e| panic!("body {n}: {e}"))
            .build();
        let v = c.shape().mass_properties(1.0).mass();
        assert!(v > 1e-6, "body {n}: volume {v}");
        let light = b.density.0 < 1000.0;
        assert_eq!(
            light,
            matches!(n % 5, 0 | 2 | 3),
            "body {n}: {}",
            b.density.0
        );
    }
    let g = common::gpu();
    let mut scene =
        Scene::load(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/faucet.ron")).unwrap();
    // Only the two dropped bodies: none of the scene's own to land on.
    scene.bodies.clear();
    let mut run = SceneRun::new(&g, &scene).unwrap();
    let at = run
        .faucet_drop_point()
        .expect("the faucet scene's drop point");
    let s = run.water().fluid.params().spacing;
    let heavy = run.add_body(BodySpec::dropped(1, at, s)).unwrap();
    let light = run
        .add_body(BodySpec::dropped(0, at + Vec3::new(0.2, 0.0, 0.0), s))
        .unwrap();
    for _ in 0..45 {
        run.step().unwrap();
    }
    let (y_heavy, y_light) = (
        run.body(heavy).unwrap().translation().y,
        run.body(light).unwrap().translation().y,
    );
    eprintln!(
        "after 0.75 s: heavy ball at {y_heavy:.3} m, light box at {y_light:.3} m (water top 0.08 m)"
    );
    assert!(
        y_heavy < 0.08,
        "the heavy ball did not reach the water: {y_heavy}"
    );
    assert!(y_light > 0.0 && y_light < at.y, "the light box: {y_light}");
    assert_eq!(run.metrics().unwrap().non_finite, 0);
}

/// A kinematic path: at each waypoint its position, half-way between two their mean, held
/// before the first and after the last, or repeating with the path's span.
#[test]
fn kinematic_paths_pass_their_waypoints() {
    use cascata::scene::{BodyKind, Waypoint};
    use glam::Vec3;
    use rand::Rng;
    let mut r = common::rng("kinematic_paths_pass_their_waypoints");
    let mut t = r.random_range(-1.0..1.0f32);
    let path: Vec<Waypoint> = (0..r.random_range(2..6))
        .map(|_| {
            t += r.random_range(0.1..2.0);
            let p = Vec3::new(
                r.random_range(-1.0..1.0),
                r.random_range(-1.0..1.0),
                r.random_range(-1.0..1.0),
            );
            Waypoint {
                t,
                position: p.into(),
            }
        })
        .collect();
    let close = |a: Vec3, b: Vec3| (a - b).length() < 1e-4;
    let at = |repeat: bool, t: f32| {
        BodyKind::Kinematic {
            path: path.clone(),
            repeat,
        }
        .position_at(t)
        .unwrap()
    };
    let (first, last) = (path[0], *path.last().unwrap());
    for w in path.windows(2) {
        let (a, b) = (Vec3::from(w[0].position), Vec3::from(w[1].position));
        assert!(close(at(false, w[0].t), a) && close(at(false, w[1].t), b));
        assert!(close(at(false, 0.5 * (w[0].t + w[1].t)), 0.5 * (a + b)));
    }
    assert!(close(at(false, first.t - 5.0), first.position.into()));
    assert!(close(at(false, last.t + 5.0), last.position.into()));
    let span = last.t - first.t;
    for _ in 0..20 {
        // Clear of the ends, where t + span rounds onto the wrap (the path's end, not its start).
        let t = r.random_range(first.t + 1e-3..last.t - 1e-3);
        assert!(close(at(true, t + span), at(false, t)), "t {t}");
        assert!(close(at(true, t), at(false, t)));
    }
    assert_eq!(BodyKind::Dynamic.position_at(1.0), None);
}

/// The road scene: the kinematic box follows its path frame by frame, and the water spreads
/// down the road from its block.
#[test]
fn the_road_scene_drives_its_box_and_spreads_its_water() {
    let g = common::gpu();
    let scene = Scene::load(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/road.ron")).unwrap();
    let k = scene
        .bodies
        .iter()
        .position(|b| b.kind.position_at(0.0).is_some())
        .expect("a kinematic body in the road scene");
    let front = |run: &mut SceneRun| {
        let x = run.water_mut().fluid.particles().unwrap().positions;
        x.iter().map(|p| p.x).fold(f32::MIN, f32::max)
    };
    let mut run = SceneRun::new(&g, &scene).unwrap();
    let start = front(&mut run);
    for _ in 0..20 {
        run.step().unwrap();
        let want = scene.bodies[k]
            .kind
            .position_at(run.clock().1 as f32)
            .unwrap();
        let at = run.body(k).expect("the box").translation();
        assert!((at - want).length() < 1e-4, "box at {at}, path {want}");
    }
    let now = front(&mut run);
    assert!(
        now > start + 0.1,
        "the water's front moved from {start} to {now} m"
    );
    assert_eq!(run.metrics().unwrap().non_finite, 0);
}

/// The line of a place in a scene file: a field, or the k-th entry of a list written over
/// several lines (after comments and strings that hold brackets and commas).
#[test]
fn places_have_their_lines() {
    use cascata::scene::line_of;
    let text = "// a (comment, with [brackets]\nScene(\n    domain: (min: (0.0, 0.0, 0.0), max: (1.0, 1.0, 1.0)),\n    faucets: [\n        (position: (0.1, 0.2, 0.3)),\n        // (not, one)\n        (position: (0.4, 0.5, 0.6)), (position: (0.7, 0.8, 0.9)),\n    ],\n    fluid: (capacity: 10),\n)";
    assert_eq!(line_of(text, "domain"), Some(3));
    assert_eq!(line_of(text, "faucets[0]"), Some(5));
    assert_eq!(line_of(text, "faucets[1]"), Some(7));
    assert_eq!(line_of(text, "faucets[2]"), Some(7));
    assert_eq!(line_of(text, "faucets[3]"), None);
    assert_eq!(line_of(text, "fluid"), Some(9));
    assert_eq!(line_of(text, "sinks[0]"), None);
    assert_eq!(line_of(text, "min"), None);
}
