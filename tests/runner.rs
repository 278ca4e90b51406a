//! The scene runner binary as a user calls it (the README's first command runs it):
//! `cascata run` writes PNG frames, per-frame metrics and PLY files and logs no error;
//! `cascata view --headless --out` writes PNG frames without a window; `cascata check` prints
//! a scene that reads back the same; a bad file fails with its line.

mod common;
use cascata::scene::Scene;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn cascata(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cascata"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("RUST_LOG", "warn")
        .output()
        .unwrap()
}

fn fresh_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cascata-runner-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn run_writes_frames_metrics_and_ply() {
    let dir = fresh_dir("run");
    let (png, ply, metrics) = (dir.join("png"), dir.join("ply"), dir.join("metrics.json"));
    let frames = 4;
    let out = cascata(&[
        "run",
        "scenes/faucet.ron",
        "--frames",
        &frames.to_string(),
        "--png",
        png.to_str().unwrap(),
        "--every",
        "2",
        "--size",
        "96x64",
        "--metrics",
        metrics.to_str().unwrap(),
        "--export-ply",
        ply.to_str().unwrap(),
        "--drop-every",
        "0.03",
    ]);
    let (so, se) = (text(&out.stdout), text(&out.stderr));
    assert!(out.status.success(), "cascata run failed: {se}");
    assert!(!se.contains("rror"), "cascata run logged an error: {se}");
    assert!(
        so.contains(&format!("PNG frames: {}", png.display())),
        "where the PNGs went is not said: {so}"
    );
    // Every second frame and the last.
    for f in [0, 2, 3] {
        let p = png.join(format!("frame_{f:05}.png"));
        let img = image::open(&p).unwrap_or_else(|e| panic!("{p:?}: {e}"));
        assert_eq!((img.width(), img.height()), (96, 64), "{p:?}");
    }
    assert!(!png.join("frame_00001.png").exists(), "--every 2 ignored");
    let log: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&metrics).unwrap()).unwrap();
    let log = log.as_array().unwrap();
    assert_eq!(log.len(), frames, "one metrics entry a frame");
    let last = &log[frames - 1];
    let num = |k: &str| {
        last[k]
            .as_f64()
            .unwrap_or_else(|| panic!("metrics field {k}: {last}"))
    };
    assert!(num("particles") > 0.0 && num("emitted") > 0.0, "{last}");
    for k in ["drained", "escaped", "faucets_paused", "non_finite"] {
        assert!(num(k) >= 0.0, "{k}");
    }
    assert_eq!(num("non_finite"), 0.0);
    assert!(num("substeps") >= 1.0 && num("time") > 0.0);
    assert!(
        num("kinetic_energy") > 0.0 && num("max_speed") > 0.0,
        "{last}"
    );
    let bodies = last["bodies"].as_array().unwrap();
    assert!(!bodies.is_empty(), "no body dropped: {last}");
    for b in bodies {
        let p = b["position"].as_array().unwrap();
        assert!(p.len() == 3 && p.iter().all(|x| x.as_f64().unwrap().is_finite()));
    }
    let stages = last["gpu_ms"].as_array().unwrap();
    assert!(!stages.is_empty(), "no per-stage GPU time");
    for s in stages {
        let ms = s[1].as_f64().unwrap();
        assert!(s[0].is_string() && ms.is_finite() && ms >= 0.0, "{s}");
    }
    for name in ["surface.ply", "particles.ply"] {
        let head = std::fs::read(ply.join(name)).unwrap();
        assert!(head.starts_with(b"ply\n"), "{name} is not a PLY file");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn view_headless_writes_png_frames() {
    // No window (and no `window` feature needed): every scene runs and its frames go to --out,
    // with nothing logged as an error.
    let files = common::scene_files();
    assert!(files.len() >= 3, "{files:?}");
    for file in files {
        let dir = fresh_dir("view");
        let out = cascata(&[
            "view",
            file.to_str().unwrap(),
            "--headless",
            "--frames",
            "2",
            "--out",
            dir.to_str().unwrap(),
        ]);
        let err = text(&out.stderr);
        assert!(out.status.success(), "{file:?}: {err}");
        assert!(!err.contains("rror"), "{file:?} logged an error: {err}");
        for f in 0..2 {
            let p = dir.join(format!("frame_{f:05}.png"));
            assert!(image::open(&p).is_ok(), "{file:?}: {p:?}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn check_prints_the_scene_as_read() {
    let out = cascata(&["check", "scenes/road.ron"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let printed = Scene::parse(&text(&out.stdout), "printed").unwrap();
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/road.ron");
    assert_eq!(printed, Scene::load(&file).unwrap());
}

#[test]
fn a_bad_scene_fails_with_its_line() {
    let dir = fresh_dir("bad");
    let file = dir.join("bad.ron");
    let good =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/faucet.ron"))
            .unwrap();
    // An unknown field on a line of its own, the scene's first.
    let mut lines: Vec<&str> = good.lines().collect();
    let at = 1 + lines.iter().position(|l| l.starts_with("Scene(")).unwrap();
    lines.insert(at, "    no_such_field: 1,");
    std::fs::write(&file, lines.join("\n")).unwrap();
    let out = cascata(&["run", file.to_str().unwrap(), "--frames", "1"]);
    let se = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{se}");
    assert!(se.contains("no_such_field"), "the field is not named: {se}");
    assert!(
        se.contains(&format!("{}", at + 1)),
        "line {} is not named: {se}",
        at + 1
    );
    // A value wrong only beside the others (more flow than the nozzle carries): its place and
    // line.
    let bad = good.replace("flow: 2.5", "flow: 500.0");
    assert_ne!(bad, good);
    std::fs::write(&file, &bad).unwrap();
    let line = 1 + bad.lines().position(|l| l.contains("flow: 500.0")).unwrap();
    let out = cascata(&["run", file.to_str().unwrap(), "--frames", "1"]);
    let se = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{se}");
    assert!(
        se.contains(&format!("bad.ron:{line}: scene faucets[0]")),
        "place and line {line} not named: {se}"
    );
    let out = cascata(&["run", "no/such/scene.ron"]);
    let se = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{se}");
    assert!(
        se.contains("no/such/scene.ron"),
        "the file is not named: {se}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
