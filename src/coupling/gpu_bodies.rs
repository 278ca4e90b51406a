//! The bodies as the GPU sees them (group 2 of the coupling's passes,
//! `shaders/coupling/prelude.wgsl`): contact settings, per-body state, the 64-bit impulse sums,
//! and the per-substep body update (`shaders/coupling/body_update.wgsl`) with its CPU twin
//! ([`BodyGpu::apply`]).

use super::contact::ContactSettings;
use crate::error::Result;
use crate::fluid::GpuFluid;
use crate::fluid::frame::Frame;
use crate::gpu::{ComputeKernel, Gpu, GpuArray, GroupLayout, Slot, Upload};
use crate::heightmap::HeightmapRaster;
use crate::params::{FluidParams, Solver};
use bytemuck::{Pod, Zeroable};
use glam::Vec3;

/// Fixed-point units per N s (and N m s) of the impulse sums: 2^20, so one contact carries
/// up to 2^31 / 2^20 = 2048 N s and a frame's sum up to 2^63 / 2^20, about 8.8e12 N s.
pub const FIXED_SCALE: f32 = (1u32 << 20) as f32;

/// `ContactParams` of the coupling prelude (uniform).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct ContactParams {
    pub restitution: f32,
    pub skin: f32,
    /// Particle mass (kg).
    pub mass: f32,
    /// [`FIXED_SCALE`].
    pub scale: f32,
    pub bisect: u32,
    pub max_steps: u32,
    /// Particle radius kept off moving bodies (m).
    pub radius: f32,
    /// Friction rate k of the water on moving bodies (1/s; `body_friction.wgsl`).
    pub friction: f32,
    /// Weight of one of PBF's body-support terms in the water a body meets in a substep:
    /// 1 / iterations (each iteration counts the particles supporting the body again); 0 under
    /// WCSPH, which has none.
    pub support_share: f32,
}

impl ContactParams {
    /// Packs validated settings for fluid `p`.
    pub fn new(s: &ContactSettings, p: &FluidParams) -> Self {
        Self {
            restitution: s.restitution,
            skin: s.skin,
            mass: p.particle_mass(),
            scale: FIXED_SCALE,
            bisect: s.bisection,
            max_steps: s.max_steps,
            radius: s.radius.unwrap_or(match p.solver {
                Solver::Wcsph => 0.5 * p.spacing,
                Solver::Pbf(_) => 0.0,
            }),
            friction: s.friction.unwrap_or(match p.solver {
                Solver::Wcsph => 0.0,
                Solver::Pbf(_) => super::contact::BODY_FRICTION,
            }),
            support_share: match p.solver {
                Solver::Wcsph => 0.0,
                Solver::Pbf(s) => 1.0 / s.iterations.max(1) as f32,
            },
        }
    }
}

/// u32 words of one body's impulse sums: 6 components (J, then T), 64-bit (lo, hi) each, then
/// the contact count (particles the contact pass stopped) and the support count (PBF's
/// virtual-fluid terms that pushed on the body, one a particle an iteration).
pub const WORDS_PER_BODY: u64 = 14;
/// The word of a body's sums that holds its contact count.
pub const CONTACT_WORD: u32 = 12;
/// The word of a body's sums that holds its support count.
pub const SUPPORT_WORD: u32 = 13;

/// Per body (id = owner - 1): velocities and centre of mass, world frame.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, Default, PartialEq)]
pub struct BodyGpu {
    /// Linear velocity (m/s), w unused.
    pub linvel: [f32; 4],
    /// Angular velocity (rad/s), w unused.
    pub angvel: [f32; 4],
    /// Centre of mass (m) when the frame's heightmap was drawn, w unused; where it is now is
    /// [`BodyGpu::centre`].
    pub com: [f32; 4],
    /// Inverse mass per axis (1/kg); 0 for fixed and kinematic bodies.
    pub inv_mass: [f32; 4],
    /// World inverse inertia (1/(kg m^2)): m11 m12 m13 m22.
    pub inv_inertia_a: [f32; 4],
    /// m23 m33 (then unused).
    pub inv_inertia_b: [f32; 4],
    /// Acceleration besides the water's (m/s^2): gravity times the body's gravity scale for
    /// dynamic bodies, 0 otherwise; w unused.
    pub gravity: [f32; 4],
    /// Displacement since the frame's heightmap (m), advanced on the GPU every substep; upload
    /// 0. w unused.
    pub offset: [f32; 4],
}

impl BodyGpu {
    /// CPU twin of `shaders/coupling/body_update.wgsl` over a substep `dt` (s), for an impulse
    /// `j` (N s) and angular impulse `t` (N m s) from water of total mass `water` (kg): the
    /// particles its contacts stopped plus, under PBF, its support terms times
    /// [`ContactParams::support_share`]. The body and that water share the change, as in an
    /// inelastic collision, v += (J / m + g dt) / (1 + m_w / m), w += I^-1 T / (1 + m_w / m_min),
    /// then offset += v dt. (The contact pass stops each particle as if the body were
    /// immovable; a body lighter than the water it meets in one substep would otherwise take
    /// J / m > the water's own speed and throw it back harder each substep.)
    ///
    /// Returns what the body received, the impulse and angular impulse the GPU writes back
    /// into its sums in place of `j` and `t`: J' = (J - m_w g dt) / (1 + m_w / m) per axis
    /// (so m (v' - v) = J' + m g dt) and T' = T / (1 + m_w / m_min). Equal to `j`, `t` for a
    /// body that met no water and for fixed and kinematic bodies.
    pub fn apply(&mut self, j: Vec3, t: Vec3, water: f32, dt: f32) -> (Vec3, Vec3) {
        let (a, b) = (self.inv_inertia_a, self.inv_inertia_b);
        let w = Vec3::new(
            a[0] * t.x + a[1] * t.y + a[2] * t.z,
            a[1] * t.x + a[3] * t.y + b[0] * t.z,
            a[2] * t.x + b[0] * t.y + b[1] * t.z,
        );
        let received = self.received(j, t, water, dt);
        let (share, share_w) = self.shares(water);
        for k in 0..3 {
            self.linvel[k] += (j[k] * self.inv_mass[k] + self.gravity[k] * dt) * share[k];
            self.angvel[k] += w[k] * share_w;
            self.offset[k] += self.linvel[k] * dt;
        }
        received
    }

    /// What the body receives of impulse `j` and angular impulse `t` met with water of mass
    /// `water` over a substep `dt` ([`BodyGpu::apply`]; the body itself unchanged): CPU twin of
    /// `body_update.wgsl`'s `write_received`, and of the `body_sums` pass after a frame's last
    /// contacts.
    pub fn received(&self, j: Vec3, t: Vec3, water: f32, dt: f32) -> (Vec3, Vec3) {
        let (share, share_w) = self.shares(water);
        let g = Vec3::from_slice(&self.gravity[..3]);
        ((j - water * g * dt) * share, t * share_w)
    }

    /// The body's shares of a change made with water of mass `water` (kg): per axis
    /// 1 / (1 + m_w / m), and for the spin 1 / (1 + m_w / m_min).
    fn shares(&self, water: f32) -> (Vec3, f32) {
        let im = Vec3::from_slice(&self.inv_mass[..3]);
        (
            Vec3::ONE / (Vec3::ONE + water * im),
            1.0 / (1.0 + water * im.max_element()),
        )
    }

    /// Where the centre of mass is now (m): `com` moved by `offset`, as the body's layers are
    /// (`centre_of` of the coupling prelude).
    pub fn centre(&self) -> Vec3 {
        Vec3::from_slice(&self.com[..3]) + Vec3::from_slice(&self.offset[..3])
    }

    /// Velocity of the body at world point `p` (m/s), about its [`BodyGpu::centre`].
    pub fn velocity_at(&self, p: Vec3) -> Vec3 {
        Vec3::from_slice(&self.linvel[..3])
            + Vec3::from_slice(&self.angvel[..3]).cross(p - self.centre())
    }
}

/// The GPU side of the bodies: the coupling's group (group 2) and the body update pass.
pub struct BodyBuffers {
    layout: GroupLayout,
    group: wgpu::BindGroup,
    params: ContactParams,
    _uniform: GpuArray<ContactParams>,
    bodies: GpuArray<BodyGpu>,
    accum: GpuArray<u32>,
    seen: GpuArray<u32>,
    update: ComputeKernel,
    sums: ComputeKernel,
}

impl BodyBuffers {
    /// Buffers for up to `max_bodies` bodies of a coupling of `fluid` with settings `s`.
    pub fn new(
        fluid: &GpuFluid,
        raster: &HeightmapRaster,
        s: &ContactSettings,
        max_bodies: u32,
    ) -> Result<Self> {
        s.validate()?;
        let gpu = fluid.gpu();
        let p = fluid.params();
        let params = ContactParams::new(s, p);
        let layout = GroupLayout::new(
            gpu,
            "coupling bodies",
            &[
                Slot::uniform::<ContactParams>(),
                Slot::read_write::<BodyGpu>(),
                Slot::read_write::<u32>(),
                Slot::read_write::<u32>(),
            ],
        );
        let none = wgpu::BufferUsages::empty();
        let n = max_bodies.max(1) as u64;
        let uniform = GpuArray::from_slice(
            gpu,
            "contact params",
            &[params],
            wgpu::BufferUsages::UNIFORM,
        );
        let bodies = GpuArray::new(gpu, "coupling bodies", n, none);
        let accum = GpuArray::new(gpu, "coupling impulse sums", n * WORDS_PER_BODY, none);
        let seen = GpuArray::new(gpu, "coupling impulse sums seen", n * WORDS_PER_BODY, none);
        let group =
            layout.bind_buffers(gpu, &[uniform.raw(), bodies.raw(), accum.raw(), seen.raw()]);
        let m = super::shader(
            gpu,
            "body_update",
            include_str!("../../shaders/coupling/body_update.wgsl"),
        );
        // The heightmap's group is not read, but it is in the layout: every coupling pipeline
        // has the same groups 0..2, so switching between them keeps the groups bound (a gap in
        // a pipeline layout makes Vulkan treat the groups after it as incompatible).
        let groups = [
            Some(fluid.groups().access_layout()),
            Some(raster.layout()),
            Some(&layout),
        ];
        let update = ComputeKernel::with_groups(gpu, &m, "body_update", &groups);
        let sums = ComputeKernel::with_groups(gpu, &m, "body_sums", &groups);
        Ok(Self {
            layout,
            group,
            params,
            _uniform: uniform,
            bodies,
            accum,
            seen,
            update,
            sums,
        })
    }

    /// The group's layout (group 2 of the coupling's passes).
    pub fn layout(&self) -> &GroupLayout {
        &self.layout
    }

    /// The group.
    pub fn group(&self) -> &wgpu::BindGroup {
        &self.group
    }

    /// The contact parameters as packed.
    pub fn params(&self) -> &ContactParams {
        &self.params
    }

    /// Bodies the buffers hold.
    pub fn capacity(&self) -> u32 {
        self.bodies.len() as u32
    }

    /// Writes the bodies' state for this frame (ids 0..n; `offset` 0) through `up` (with the
    /// frame, or the queue now).
    pub fn upload(&self, up: &mut impl Upload, bodies: &[BodyGpu]) {
        self.bodies.upload(up, 0, bodies);
    }

    /// The impulse sums buffer (12 u32 per body), for the read-back copy.
    pub fn sums(&self) -> &wgpu::Buffer {
        self.accum.raw()
    }

    /// Bytes of the impulse sums.
    pub fn sums_bytes(&self) -> u64 {
        self.accum.len() * 4
    }

    /// Zeroes the sums and their last-seen copy (after they were copied out).
    pub fn clear_sums(&self, enc: &mut wgpu::CommandEncoder) {
        enc.clear_buffer(self.accum.raw(), 0, None);
        enc.clear_buffer(self.seen.raw(), 0, None);
    }

    /// Stage: the body update after the substep's contacts (v += J / m + g dt, w += I^-1 T,
    /// offset += v dt, shared with the water met), its sums rewritten to what it received
    /// ([`BodyGpu::apply`]).
    pub fn update_bodies(&self, frame: &mut Frame, fluid: &GpuFluid, raster: &HeightmapRaster) {
        self.stage(frame, fluid, raster, "body_update", &self.update);
    }

    /// Stage: after the frame's last contacts, their sums rewritten to what the bodies
    /// received as [`BodyBuffers::update_bodies`] would, the bodies left as they are
    /// ([`BodyGpu::received`]).
    pub fn share_sums(&self, frame: &mut Frame, fluid: &GpuFluid, raster: &HeightmapRaster) {
        self.stage(frame, fluid, raster, "body_sums", &self.sums);
    }

    fn stage(
        &self,
        frame: &mut Frame,
        fluid: &GpuFluid,
        raster: &HeightmapRaster,
        name: &'static str,
        kernel: &ComputeKernel,
    ) {
        frame.recorder().stage(name, |p| {
            kernel.dispatch_groups(
                p,
                &[
                    Some(fluid.access_group()),
                    Some(raster.group()),
                    Some(&self.group),
                ],
                self.capacity(),
            )
        });
    }

    /// Reads the bodies back (blocking; tests and debugging).
    pub fn read_bodies(&self, gpu: &Gpu) -> Result<Vec<BodyGpu>> {
        self.bodies.read(gpu, self.bodies.len())
    }

    /// Reads the impulse sums back (blocking; tests and debugging).
    pub fn read_impulses(&self, gpu: &Gpu) -> Result<Vec<[f64; 6]>> {
        Ok(decode_impulses(&self.accum.read(gpu, self.accum.len())?))
    }

    /// Contacts counted per body since the sums were last cleared (blocking).
    pub fn read_contacts(&self, gpu: &Gpu) -> Result<Vec<u32>> {
        Ok(decode_contacts(&self.accum.read(gpu, self.accum.len())?))
    }

    /// PBF's support terms counted per body since the sums were last cleared (blocking).
    pub fn read_supports(&self, gpu: &Gpu) -> Result<Vec<u32>> {
        Ok(decode_word(
            &self.accum.read(gpu, self.accum.len())?,
            SUPPORT_WORD,
        ))
    }
}

/// Decodes the GPU impulse sums ([`WORDS_PER_BODY`] u32 per body: six 64-bit sums, then the
/// contact and support counts) into (impulse, angular impulse) per body.
pub fn decode_impulses(words: &[u32]) -> Vec<[f64; 6]> {
    words
        .chunks_exact(WORDS_PER_BODY as usize)
        .map(|w| {
            let mut out = [0.0; 6];
            for (k, o) in out.iter_mut().enumerate() {
                let v = ((w[2 * k + 1] as u64) << 32 | w[2 * k] as u64) as i64;
                *o = v as f64 / FIXED_SCALE as f64;
            }
            out
        })
        .collect()
}

/// The contact count of each body from the GPU sums (see [`decode_impulses`]).
pub fn decode_contacts(words: &[u32]) -> Vec<u32> {
    decode_word(words, CONTACT_WORD)
}

/// Word `k` of each body's sums.
fn decode_word(words: &[u32], k: u32) -> Vec<u32> {
    words
        .chunks_exact(WORDS_PER_BODY as usize)
        .map(|w| w[k as usize])
        .collect()
}
