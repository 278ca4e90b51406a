//! The scene runner: `cascata run scenes/faucet.ron --frames N [--png DIR] [--every K]
//! [--metrics FILE.json] [--export-ply DIR] [--size WxH]`. Headless: it writes PNG frames,
//! per-frame metrics (JSON) and the last frame's surface and particles (PLY). `cascata view
//! FILE` plays it in a window (feature `window`); `cascata view FILE --headless --frames N
//! --out DIR` runs it without one, writing PNG frames.

use cascata::scene::{BodySpec, FrameMetrics, Scene, SceneRun};
use cascata::surface::export;
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "cascata",
    version,
    about = "Runs cascata water scenes: headless (run), or in a window (view, feature `window`)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Runs a scene file (RON).
    Run {
        /// The scene file.
        scene: PathBuf,
        /// Frames to run.
        #[arg(long, default_value_t = 120)]
        frames: u64,
        /// Writes rendered frames (PNG) into this directory.
        #[arg(long, visible_alias = "out")]
        png: Option<PathBuf>,
        /// Renders every K-th frame (and the last).
        #[arg(long, default_value_t = 1)]
        every: u64,
        /// Image size, WIDTHxHEIGHT.
        #[arg(long, default_value = "640x400")]
        size: String,
        /// Writes per-frame metrics (a JSON array) to this file.
        #[arg(long)]
        metrics: Option<PathBuf>,
        /// Writes the last frame's surface and particles (PLY) into this directory.
        #[arg(long)]
        export_ply: Option<PathBuf>,
        /// Drops a body under the first faucet every this many simulated seconds (as the
        /// viewer's Space key does).
        #[arg(long)]
        drop_every: Option<f32>,
    },
    /// Plays a scene in a window: orbit camera, on-screen figures, drops on Space and right
    /// click (needs the `window` feature: `cargo run --release --features window --bin cascata
    /// -- view FILE`).
    View {
        /// The scene file.
        scene: PathBuf,
        /// Quits after this many frames (default: when the window closes).
        #[arg(long)]
        frames: Option<u64>,
        /// Saves the window to this PNG before quitting after --frames.
        #[arg(long)]
        screenshot: Option<PathBuf>,
        /// Drops a body under the first faucet every this many simulated seconds.
        #[arg(long)]
        drop_every: Option<f32>,
        /// Window size, WIDTHxHEIGHT.
        #[arg(long, default_value = "1280x800")]
        size: String,
        /// No window: runs the scene as `run` does (its --frames, default 120), writing PNG
        /// frames into --out.
        #[arg(long)]
        headless: bool,
        /// With --headless: the directory for the PNG frames.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Checks a scene file and prints it back as read.
    Check {
        /// The scene file.
        scene: PathBuf,
    },
}

fn main() {
    let cli = Cli::parse();
    if !matches!(cli.command, Command::View { .. }) {
        // The viewer logs through bevy's own logger.
        env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    }
    if let Err(e) = run(cli) {
        eprintln!("cascata: {e}");
        std::process::exit(1);
    }
}

/// A scene value's error with the file and line of its place, as syntax errors have them.
fn placed(e: cascata::CascataError, file: &std::path::Path) -> Box<dyn std::error::Error> {
    if let cascata::CascataError::SceneValue { place, .. } = &e
        && let Ok(text) = std::fs::read_to_string(file)
        && let Some(line) = cascata::scene::line_of(&text, place)
    {
        return format!("{}:{line}: {e}", file.display()).into();
    }
    e.into()
}

fn size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once('x')
        .ok_or_else(|| format!("--size {s}: expected WIDTHxHEIGHT"))?;
    let p = |v: &str| v.parse::<u32>().map_err(|e| format!("--size {s}: {e}"));
    Ok((p(w)?, p(h)?))
}

fn run(cli: Cli) -> Result<(), Box<dyn std::error::Error>> {
    match cli.command {
        Command::Check { scene } => {
            print!("{}", Scene::load(&scene)?.to_ron());
            Ok(())
        }
        Command::View {
            scene,
            frames,
            drop_every,
            headless: true,
            out,
            ..
        } => run(Cli {
            command: Command::Run {
                scene,
                frames: frames.unwrap_or(120),
                png: out,
                every: 1,
                size: "640x400".into(),
                metrics: None,
                export_ply: None,
                drop_every,
            },
        }),
        Command::View {
            scene,
            frames,
            screenshot,
            drop_every,
            size: s,
            ..
        } => view(scene, frames, screenshot, drop_every, size(&s)?),
        Command::Run {
            scene,
            frames,
            png,
            every,
            size: s,
            metrics,
            export_ply,
            drop_every,
        } => {
            let (w, h) = size(&s)?;
            let spec = Scene::load(&scene)?;
            let gpu = cascata::Gpu::new()?;
            eprintln!("adapter: {}", gpu.adapter_name());
            let mut run = SceneRun::new(&gpu, &spec).map_err(|e| placed(e, &scene))?;
            if metrics.is_some() {
                run.set_profiling(true);
            }
            for dir in [&png, &export_ply].into_iter().flatten() {
                std::fs::create_dir_all(dir)?;
            }
            let bar = ProgressBar::new(frames);
            bar.set_style(ProgressStyle::with_template(
                "{bar:40} {pos}/{len} frames {elapsed_precise} ({eta} left) {msg}",
            )?);
            let mut log: Vec<FrameMetrics> = Vec::new();
            let mut next_drop = 0.0;
            let mut dropped = 0;
            for f in 0..frames {
                if let Some(every) = drop_every
                    && run.clock().1 >= next_drop
                {
                    next_drop = run.clock().1 + every as f64;
                    if let Some(at) = run.faucet_drop_point() {
                        run.add_body(BodySpec::dropped(
                            dropped,
                            at,
                            run.water().fluid.params().spacing,
                        ))?;
                        dropped += 1;
                    }
                }
                run.step()?;
                if metrics.is_some() {
                    let m = run.metrics()?;
                    bar.set_message(format!("{} particles", m.particles));
                    log.push(m);
                }
                if let Some(dir) = &png
                    && (f % every.max(1) == 0 || f + 1 == frames)
                {
                    run.render(w, h)?
                        .save(dir.join(format!("frame_{f:05}.png")))?;
                }
                bar.inc(1);
            }
            bar.finish();
            if let Some(file) = &metrics {
                std::fs::write(file, serde_json::to_string_pretty(&log)?)?;
                println!("metrics: {}", file.display());
            }
            if let Some(dir) = &export_ply {
                let mesh = match run.surface() {
                    Some(s) => Some(s.read_mesh()?),
                    None => None,
                };
                if let Some(mesh) = mesh {
                    let f = std::fs::File::create(dir.join("surface.ply"))?;
                    export::write_ply(&mesh, std::io::BufWriter::new(f))?;
                }
                let p = run.water_mut().fluid.particles()?;
                let f = std::fs::File::create(dir.join("particles.ply"))?;
                export::write_particles_ply(
                    &p.positions,
                    &p.velocities,
                    std::io::BufWriter::new(f),
                )?;
                println!("PLY: {}", dir.display());
            }
            if let Some(dir) = &png {
                println!("PNG frames: {}", dir.display());
            }
            let st = run.water_mut().fluid.stats_sync()?;
            println!(
                "{} frames: {} particles, {} emitted, {} drained",
                frames, st.alive, st.emitted, st.drained
            );
            Ok(())
        }
    }
}

#[cfg(feature = "window")]
fn view(
    scene: PathBuf,
    frames: Option<u64>,
    screenshot: Option<PathBuf>,
    drop_every: Option<f32>,
    size: (u32, u32),
) -> Result<(), Box<dyn std::error::Error>> {
    use cascata::bevy::viewer::{ViewerOptions, run};
    let spec = Scene::load(&scene)?;
    spec.fluid_params()?;
    let options = ViewerOptions {
        frames,
        screenshot: screenshot.clone(),
        drop_every,
        size: Some(size),
        title: Some(format!("cascata: {}", scene.display())),
    };
    match run(spec, options) {
        bevy::app::AppExit::Success => {
            if let Some(p) = screenshot {
                println!("screenshot: {}", p.display());
            }
            Ok(())
        }
        bevy::app::AppExit::Error(code) => Err(format!("the viewer exited with {code}").into()),
    }
}

#[cfg(not(feature = "window"))]
fn view(
    _: PathBuf,
    _: Option<u64>,
    _: Option<PathBuf>,
    _: Option<f32>,
    _: (u32, u32),
) -> Result<(), Box<dyn std::error::Error>> {
    Err("this cascata was built without the window feature: \
         cargo run --release --features window --bin cascata -- view FILE"
        .into())
}
