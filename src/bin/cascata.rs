//! The scene runner: `cascata run scenes/faucet.ron --frames N [--png DIR] [--every K]
//! [--metrics FILE.json] [--export-ply DIR] [--size WxH]`. Headless: it writes PNG frames,
//! per-frame metrics (JSON) and the last frame's surface and particles (PLY).

use cascata::scene::{FrameMetrics, Scene, SceneRun};
use cascata::surface::export;
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "cascata",
    version,
    about = "Runs cascata water scenes headless"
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
        #[arg(long)]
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
    },
    /// Checks a scene file and prints it back as read.
    Check {
        /// The scene file.
        scene: PathBuf,
    },
}

fn main() {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    if let Err(e) = run(Cli::parse()) {
        eprintln!("cascata: {e}");
        std::process::exit(1);
    }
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
        Command::Run {
            scene,
            frames,
            png,
            every,
            size: s,
            metrics,
            export_ply,
        } => {
            let (w, h) = size(&s)?;
            let spec = Scene::load(&scene)?;
            let gpu = cascata::Gpu::new()?;
            eprintln!("adapter: {}", gpu.adapter_name());
            let mut run = SceneRun::new(&gpu, &spec)?;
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
            for f in 0..frames {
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
