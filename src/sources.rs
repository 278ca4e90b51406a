//! Faucets and sinks as plain data, with the CPU twins of their GPU passes
//! (`shaders/fluid/emit_reserve.wgsl`, `emit.wgsl`, `drain.wgsl`; recorded by
//! [`crate::GpuFluid::run_sources`]).
//!
//! A faucet emits whole *layers*: the points of a square lattice of the rest spacing s across
//! its nozzle disc, n points per layer, each particle of volume s^3 (mass rho0 s^3). A flow of
//! Q m^3/s is a layer every T = n s^3 / Q seconds; at exit speed u the layers leave u T apart,
//! which must be at least s (else the stream would start compressed): Q <= n s^2 u. Layers due
//! during a frame are emitted at the start of the next one, each where ballistic flight from
//! the nozzle puts it by then (age a since it left):
//!
//! x = x0 + o_k + d u a + g a^2 / 2,   v = d u + g a.
//!
//! A sink removes every particle inside it once per frame and counts it
//! ([`crate::FluidStats::drained`]); removed slots are reused by later emission, so a faucet
//! into a drain runs forever within a fixed capacity.

use crate::error::{CascataError, Result};
use crate::params::{FluidParams, finite, positive};
use glam::Vec3;

/// Most faucets one fluid holds.
pub const MAX_FAUCETS: usize = 16;
/// Most sinks one fluid holds.
pub const MAX_SINKS: usize = 16;
/// Most flow time one frame emits (s): a longer frame (a hitch, a paused debugger) drops the
/// rest, as the solver drops time debt past `max_time_debt`.
pub const MAX_EMIT_TIME: f64 = 0.1;

/// A nozzle that pours water.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Faucet {
    /// Centre of the nozzle's exit disc (m); inside the domain.
    pub position: Vec3,
    /// Direction the water leaves in (any length > 0).
    pub direction: Vec3,
    /// Nozzle radius (m): the lattice holds the points within it, the centre always.
    pub radius: f32,
    /// Flow (litres per second; 1 L = 1e-3 m^3), at most [`Faucet::max_flow`].
    pub flow: f32,
    /// Exit speed (m/s).
    pub speed: f32,
}

impl Default for Faucet {
    /// A 2 cm nozzle pouring 0.5 L/s straight down at 2 m/s from (0.3, 0.5, 0.3).
    fn default() -> Self {
        Self {
            position: Vec3::new(0.3, 0.5, 0.3),
            direction: Vec3::NEG_Y,
            radius: 0.02,
            flow: 0.5,
            speed: 2.0,
        }
    }
}

impl Faucet {
    /// The nozzle lattice: offsets from [`Faucet::position`] (m) of the points s apart across
    /// the disc of [`Faucet::radius`] normal to the direction.
    pub fn lattice(&self, spacing: f32) -> Vec<Vec3> {
        let d = self.direction.normalize_or(Vec3::NEG_Y);
        let (u, v) = d.any_orthonormal_pair();
        let r = (self.radius / spacing).floor() as i32;
        let mut out = Vec::new();
        for a in -r..=r {
            for b in -r..=r {
                let o = (u * a as f32 + v * b as f32) * spacing;
                if o.length() <= self.radius.max(0.0) {
                    out.push(o);
                }
            }
        }
        out
    }

    /// Largest flow the nozzle carries at its speed without compressing the stream,
    /// n s^2 u * 1000 (L/s).
    pub fn max_flow(&self, spacing: f32) -> f32 {
        self.lattice(spacing).len() as f32 * spacing * spacing * self.speed * 1000.0
    }

    /// Time between layers, T = n s^3 / Q (s).
    pub fn period(&self, spacing: f32) -> f64 {
        let n = self.lattice(spacing).len() as f64;
        n * (spacing as f64).powi(3) / (self.flow as f64 * 1e-3)
    }

    /// Checks the faucet against the fluid it pours into.
    pub fn validate(&self, p: &FluidParams) -> Result<()> {
        for (name, x) in [
            ("faucet.position", self.position),
            ("faucet.direction", self.direction),
        ] {
            for c in x.to_array() {
                finite(name, c)?;
            }
        }
        if self.direction.length() < 1e-6 {
            return Err(CascataError::NotPositive {
                field: "faucet.direction.length()",
                value: self.direction.length(),
            });
        }
        positive("faucet.radius", self.radius)?;
        positive("faucet.flow", self.flow)?;
        positive("faucet.speed", self.speed)?;
        if !p.domain.contains(self.position) {
            return Err(CascataError::BadParticle {
                index: 0,
                x: self.position.x,
                y: self.position.y,
                z: self.position.z,
            });
        }
        let n = self.lattice(p.spacing).len() as u64;
        if n > p.capacity as u64 {
            return Err(CascataError::CapacityExceeded {
                requested: n,
                available: p.capacity as u64,
            });
        }
        let max = self.max_flow(p.spacing);
        if self.flow > max * (1.0 + 1e-5) {
            return Err(CascataError::OutOfRange {
                field: "faucet.flow",
                value: self.flow,
                min: 0.0,
                max,
            });
        }
        Ok(())
    }
}

/// A volume that removes the water entering it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sink {
    /// Axis-aligned box between two corners (m).
    Box {
        /// Lower corner.
        min: Vec3,
        /// Upper corner.
        max: Vec3,
    },
    /// Ball (m).
    Sphere {
        /// Centre.
        center: Vec3,
        /// Radius.
        radius: f32,
    },
}

impl Sink {
    /// Whether `p` is inside (boundary included): the CPU twin of `drain.wgsl`'s test.
    pub fn contains(&self, p: Vec3) -> bool {
        match *self {
            Sink::Box { min, max } => p.cmpge(min).all() && p.cmple(max).all(),
            Sink::Sphere { center, radius } => (p - center).length_squared() <= radius * radius,
        }
    }

    /// Checks the sink: finite, with volume. It may reach outside the domain. Particles move
    /// up to v / 60 m between two checks at 60 fps: make a sink deeper than that.
    pub fn validate(&self) -> Result<()> {
        match *self {
            Sink::Box { min, max } => {
                for (c, (a, b)) in ['x', 'y', 'z']
                    .into_iter()
                    .zip(min.to_array().into_iter().zip(max.to_array()))
                {
                    finite("sink.min", a)?;
                    finite("sink.max", b)?;
                    if a >= b {
                        return Err(CascataError::EmptyDomain {
                            axis: c,
                            min: a,
                            max: b,
                        });
                    }
                }
                Ok(())
            }
            Sink::Sphere { center, radius } => {
                for c in center.to_array() {
                    finite("sink.center", c)?;
                }
                positive("sink.radius", radius)
            }
        }
    }
}

/// A faucet's emission clock: the time since its last layer, carried across frames in f64 so
/// that the long-run flow is exact.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FaucetClock {
    /// Time since the last layer left (s), in [0, T).
    pub phase: f64,
}

/// The layers one faucet emits in one frame.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Layers {
    /// How many.
    pub count: u32,
    /// Age of the newest (s); layer j is `newest + j T` old.
    pub newest: f64,
}

impl FaucetClock {
    /// Advances by `dt` seconds of a faucet with layer period `period`: the layers that left
    /// meanwhile (at most [`MAX_EMIT_TIME`] of flow, the rest dropped).
    pub fn advance(&mut self, dt: f64, period: f64) -> Layers {
        let t = self.phase + dt;
        let mut count = (t / period).floor();
        let cap = (MAX_EMIT_TIME / period).ceil().max(1.0);
        self.phase = t - count * period;
        if count > cap {
            count = cap;
        }
        Layers {
            count: count as u32,
            newest: self.phase,
        }
    }
}

/// Which faucets pour this frame: the outcome of `emit_reserve.wgsl`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Reservation {
    /// Per faucet, the first slot of its particles, or `None` when it pauses this frame.
    pub slots: Vec<Option<u32>>,
    /// The particle count after the frame's emission.
    pub count: u32,
    /// Particles emitted this frame.
    pub emitted: u32,
    /// Faucets that wanted to pour but did not fit.
    pub paused: u32,
}

/// CPU twin of `emit_reserve.wgsl`: from `count` live particles in a `capacity`, the faucets'
/// requests `needs` (particles, in faucet order) are granted whole, in order, while they fit;
/// one that does not fit pauses (later, smaller ones may still pour). A faucet with nothing to
/// emit this frame is neither granted a slot nor paused.
pub fn reserve(count: u32, capacity: u32, needs: &[u32]) -> Reservation {
    let mut r = Reservation {
        count,
        ..Default::default()
    };
    for &need in needs {
        if need == 0 {
            r.slots.push(None);
        } else if need <= capacity.saturating_sub(r.count) {
            r.slots.push(Some(r.count));
            r.count += need;
            r.emitted += need;
        } else {
            r.slots.push(None);
            r.paused += 1;
        }
    }
    r
}

/// CPU twin of `emit.wgsl`: the particles of `layers` layers of nozzle `lattice` (offsets, m),
/// as (position m, velocity m/s), layer by layer, lattice point by point.
pub fn emitted(
    faucet: &Faucet,
    lattice: &[Vec3],
    layers: Layers,
    period: f64,
    gravity: Vec3,
) -> Vec<(Vec3, Vec3)> {
    let d = faucet.direction.normalize_or(Vec3::NEG_Y);
    let mut out = Vec::with_capacity(layers.count as usize * lattice.len());
    for j in 0..layers.count {
        let a = (layers.newest + j as f64 * period) as f32;
        for o in lattice {
            let x = faucet.position + *o + d * faucet.speed * a + 0.5 * gravity * a * a;
            let v = d * faucet.speed + gravity * a;
            out.push((x, v));
        }
    }
    out
}
