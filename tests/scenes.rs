//! Scene files: every scene in `scenes/` runs headless for a few frames (stepping, metrics,
//! a rendered frame) with no GPU error; every example runs; a scene round-trips through RON;
//! each kind of bad scene gives its error, with the line where the file is at fault.

mod common;

use cascata::CascataError;
use cascata::scene::{Scene, SceneRun};
use std::path::{Path, PathBuf};

fn scene_files() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_scene_runs_headless() {
    let files = scene_files();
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
}

#[test]
fn scenes_round_trip() {
    for f in scene_files() {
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
            Err(CascataError::SceneValue { place: p, .. }) => assert_eq!(p, place),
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
    for (name, args) in [("dam_break", vec!["3", "500"]), ("raw_rapier", vec!["3"])] {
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
