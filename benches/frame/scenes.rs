//! The frame benchmark's set-ups: the fluid alone (and with the surface), and the fluid
//! coupled to a rapier world, behind one [`Scene`] trait; `CASCATA_TRACE`'s per-frame print.

use cascata::GpuFluid;
use cascata::coupling::{StepTimings, WaterWorld};
use cascata::scene::RapierWorld;
use cascata::surface::GpuSurface;
use std::time::Instant;

/// `CASCATA_TRACE=1` prints each warm-up and timed frame's statistics as it ends (substeps so
/// far, v_max, most neighbours, particles removed as non-finite, time debt): where a row's
/// water runs away, and when (BENCHMARKS run 27's blow-up). `CASCATA_TRACE=2` adds where: the
/// fastest particle (position, velocity, density, its distance to the nearest body's centre)
/// and the fastest body, and how many particles are faster than 5, 7, 10 and 15 m/s. The read-backs it takes do not change the frames, which wait for each
/// other anyway.
pub fn trace(s: &mut dyn Scene, frame: u32) -> cascata::Result<()> {
    let level = std::env::var("CASCATA_TRACE").map_or(0, |v| v.parse().unwrap_or(0));
    if level >= 1 {
        let st = s.fluid().stats_sync()?;
        println!(
            "trace frame {frame}: substeps {}, v_max {:.2} m/s, most neighbours {}, \
             non-finite {}, time debt {:.4} s",
            st.substeps, st.v_max, st.max_neighbours, st.removed_non_finite, st.time_debt
        );
    }
    if level >= 2 {
        let p = s.fluid().particles()?;
        let fastest = (0..p.len()).max_by(|&a, &b| {
            p.velocities[a]
                .length()
                .total_cmp(&p.velocities[b].length())
        });
        let above = |v: f32| p.velocities.iter().filter(|u| u.length() > v).count();
        println!(
            "  particles faster than 5 / 7 / 10 / 15 m/s: {} / {} / {} / {}",
            above(5.0),
            above(7.0),
            above(10.0),
            above(15.0)
        );
        if let Some(k) = fastest {
            let (x, v) = (p.positions[k], p.velocities[k]);
            let near = s
                .body_centres()
                .iter()
                .map(|c| c.distance(x))
                .fold(f32::INFINITY, f32::min);
            println!(
                "  fastest particle {}: x {x:.3}, v {v:.2} ({:.2} m/s), rho {:.1}, \
                 nearest body centre {near:.3} m",
                p.ids[k],
                v.length(),
                p.densities[k]
            );
        }
        if let Some(b) = s.fastest_body() {
            println!("  {b}");
        }
    }
    Ok(())
}
pub const DT: f32 = 1.0 / 60.0;

/// What one frame's call spent apart from its own work (s).
#[derive(Default)]
pub struct Apart {
    pub wait: f64,
    pub rapier: f64,
    /// The coupled call's CPU time by stage.
    pub stages: Option<StepTimings>,
}

/// One set-up's frame and its fluid.
pub trait Scene {
    fn frame(&mut self) -> cascata::Result<Apart>;
    fn fluid(&mut self) -> &mut GpuFluid;
    /// The bodies' centres of mass (m), for `CASCATA_TRACE=2`.
    fn body_centres(&self) -> Vec<glam::Vec3> {
        Vec::new()
    }
    /// The fastest body, in words, for `CASCATA_TRACE=2`.
    fn fastest_body(&self) -> Option<String> {
        None
    }
    /// Timestamps on or off for every GPU module of the set-up; false when not available.
    fn set_profiling(&mut self, on: bool) -> bool {
        self.fluid().set_profiling(on)
    }
    fn reset_timings(&mut self) {
        self.fluid().reset_timings();
    }
    /// The per-pass tables since the reset, and their total GPU ms.
    fn timings(&mut self) -> (String, f64) {
        let t = self.fluid().timings();
        (t.to_string(), t.total_ms())
    }
}

pub struct Fluid {
    pub f: GpuFluid,
    pub surface: Option<GpuSurface>,
}

impl Scene for Fluid {
    fn frame(&mut self) -> cascata::Result<Apart> {
        self.f.step(DT)?;
        if let Some(s) = &mut self.surface {
            s.update(&self.f)?;
        }
        Ok(Apart::default())
    }
    fn fluid(&mut self) -> &mut GpuFluid {
        &mut self.f
    }
    fn set_profiling(&mut self, on: bool) -> bool {
        let f = self.f.set_profiling(on);
        match &mut self.surface {
            Some(s) => f && s.set_profiling(on),
            None => f,
        }
    }
    fn reset_timings(&mut self) {
        self.f.reset_timings();
        // GpuSurface has no reset of its own: off and on again gives it a fresh profiler.
        if let Some(s) = &mut self.surface {
            s.set_profiling(false);
            s.set_profiling(true);
        }
    }
    fn timings(&mut self) -> (String, f64) {
        let t = self.f.timings();
        let (mut text, mut total) = (t.to_string(), t.total_ms());
        if let Some(s) = &self.surface {
            let st = s.timings();
            text += &format!("\nsurface passes:\n{st}");
            total += st.total_ms();
        }
        (text, total)
    }
}

pub struct Coupled {
    pub water: WaterWorld,
    pub rapier: RapierWorld,
}

impl Scene for Coupled {
    fn frame(&mut self) -> cascata::Result<Apart> {
        let r = &mut self.rapier;
        self.water.step(&mut r.bodies, &r.colliders, &r.ip)?;
        let t = Instant::now();
        r.step();
        Ok(Apart {
            wait: self.water.last_wait().as_secs_f64(),
            rapier: t.elapsed().as_secs_f64(),
            stages: Some(self.water.last_timings()),
        })
    }
    fn fluid(&mut self) -> &mut GpuFluid {
        &mut self.water.fluid
    }
    fn body_centres(&self) -> Vec<glam::Vec3> {
        let b = self.rapier.bodies.iter().filter(|(_, b)| b.is_dynamic());
        b.map(|(_, b)| glam::Vec3::from(b.center_of_mass().to_array()))
            .collect()
    }
    fn fastest_body(&self) -> Option<String> {
        let b = || self.rapier.bodies.iter().filter(|(_, b)| b.is_dynamic());
        let (h, fast) =
            b().max_by(|a, b| a.1.linvel().length().total_cmp(&b.1.linvel().length()))?;
        let spin = b().map(|(_, b)| b.angvel().length()).fold(0.0, f32::max);
        let d = self.water.fluid.params().domain;
        let out = b()
            .filter(|(_, b)| {
                let c = b.center_of_mass();
                c.cmplt(d.min).any() || c.cmpgt(d.max).any()
            })
            .count();
        Some(format!(
            "fastest body {:?}: centre {:.3?}, linvel {:.2?} ({:.2} m/s), angvel {:.2} rad/s; \
             fastest spin {spin:.2} rad/s; {out} bodies' centres outside the domain",
            h.into_raw_parts(),
            fast.center_of_mass().to_array(),
            fast.linvel().to_array(),
            fast.linvel().length(),
            fast.angvel().length()
        ))
    }
}
