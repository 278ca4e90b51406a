//! The windowed viewer (feature `window`) in a real window on a virtual X display (Xvfb):
//! `cascata view scenes/faucet.ron` plays the faucet scene through the bevy plugin for a few
//! frames, dropping bodies as Space does, saves the window and quits cleanly; nothing is
//! logged at error level (wgpu validation errors included), and the window shows water and
//! bodies. Needs `Xvfb` (Debian `xvfb`; `.ci/run` installs it).
#![cfg(feature = "window")]

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

/// A virtual X display: the server and its name (":N").
struct Display(std::process::Child, String);

impl Drop for Display {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn xvfb() -> Display {
    let mut child = Command::new("Xvfb")
        .args([
            "-displayfd",
            "1",
            "-screen",
            "0",
            "800x600x24",
            "-nolisten",
            "tcp",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("Xvfb is needed for the window test (apt-get install xvfb)");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let n: u32 = line.trim().parse().expect("Xvfb gave no display number");
    Display(child, format!(":{n}"))
}

#[test]
fn the_viewer_shows_the_faucet_scene_in_a_window() {
    let display = xvfb();
    let dir = std::env::temp_dir().join(format!("cascata-window-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let shot = dir.join("faucet.png");
    let _ = std::fs::remove_file(&shot);
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/faucet.ron");
    let out = Command::new(env!("CARGO_BIN_EXE_cascata"))
        .args([
            "view",
            scene,
            "--frames",
            "40",
            "--drop-every",
            "0.25",
            "--size",
            "480x320",
        ])
        .arg("--screenshot")
        .arg(&shot)
        .env("DISPLAY", &display.1)
        .env_remove("WAYLAND_DISPLAY")
        .env("RUST_LOG", "warn")
        .env(
            "XDG_RUNTIME_DIR",
            std::env::var_os("XDG_RUNTIME_DIR").unwrap_or_else(|| dir.clone().into()),
        )
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "the viewer failed: {err}");
    let errors: Vec<&str> = err.lines().filter(|l| l.contains("ERROR")).collect();
    assert!(errors.is_empty(), "the viewer logged errors: {errors:#?}");
    let img = image::open(&shot)
        .unwrap_or_else(|e| panic!("no screenshot {shot:?}: {e}; stderr: {err}"))
        .to_rgb8();
    let (w, h) = img.dimensions();
    assert!(w >= 400 && h >= 260, "screenshot of {w} x {h}");
    // Water is the blue of `WaterLook`, bodies lighter than water wood-brown; the clear colour
    // and the basin are grey.
    let (mut water, mut wood) = (0u32, 0u32);
    for p in img.pixels() {
        let [r, g, b] = p.0.map(i32::from);
        water += (b > r + 25 && b >= g) as u32;
        wood += (r > b + 40 && r > g + 10) as u32;
    }
    let n = w * h;
    eprintln!("{water} water and {wood} wood pixels of {n}");
    assert!(water > n / 50, "only {water} of {n} pixels are water");
    assert!(wood > 20, "only {wood} pixels of a light body");
}
