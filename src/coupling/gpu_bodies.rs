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
    /// [`FluidParams::support_share`].
    pub support_share: f32,
    /// Depth behind a moving body's face where its virtual fluid begins (m):
    /// [`FluidParams::body_shift`].
    pub body_shift: f32,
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
            support_share: p.support_share(),
            body_shift: p.body_shift(),
        }
    }
}

/// u32 words of one body's impulse sums: 6 components (J, then T) of the contacts and the
/// friction, 64-bit (lo, hi) each, then the contact count (particles the contact pass stopped)
/// and the support count (PBF's virtual-fluid terms that pushed on the body, one a particle an
/// iteration), then from [`SUPPORT_SUMS`] 6 more sums, the support terms' J and T.
pub const WORDS_PER_BODY: u64 = 26;
/// The word of a body's sums that holds its contact count.
pub const CONTACT_WORD: u32 = 12;
/// The word of a body's sums that holds its support count.
pub const SUPPORT_WORD: u32 = 13;
/// The first word of a body's support-term sums.
pub const SUPPORT_SUMS: u32 = 14;
/// Invocations a body of the body update and the closing sums pass (`body_update.wgsl`): one
/// for each of its twelve sums and two counts, so that its words are loaded at once.
pub const BODY_LANES: u32 = 16;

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

/// What a body met since its last update (`Met` of body_update.wgsl): the impulse (N s) and
/// angular impulse (N m s) the water lost to it through the contacts and the friction, those of
/// the support terms (PBF's virtual fluid), and the mass of the water (kg): the particles its
/// contacts stopped plus, under PBF, its support terms times [`ContactParams::support_share`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Met {
    pub j: Vec3,
    pub t: Vec3,
    pub support_j: Vec3,
    pub support_t: Vec3,
    pub water: f32,
}

impl BodyGpu {
    /// CPU twin of `shaders/coupling/body_update.wgsl` over a substep `dt` (s), for what the
    /// body met, `m` (the water counted with `lag.carried`, what the last frame's closing pass
    /// met). The body and that water share the change as in an inelastic collision,
    /// s = 1 / (1 + m_w / m) per axis (s_w = 1 / (1 + m_w / m_min) for the spin). A contact
    /// pushed the water as if the body were immovable and the water kept `lag` of that push,
    /// so of the contacts' J the body takes what the water lost ([`WaterShare::take`]): all of
    /// it while the water it meets holds steady, never more than s of what an immovable body
    /// would have taken (a body lighter than the water it meets in one substep would otherwise
    /// take J / m beyond the water's own speed and throw it back harder each substep). Of the
    /// support terms' J_s (a position constraint, which the water keeps in full) it takes s J_s.
    /// With J_b the sum, v += J_b / m + s g dt, w += I^-1 T_b, then offset += v dt.
    ///
    /// Returns what the body received, the impulse and angular impulse the GPU writes back
    /// into its sums, J' = J_b - s m_w g dt per axis (so that m (v' - v) = J' + m g dt) and
    /// T_b, and the shares the water keeps from now on ([`WaterShare::kept_by_water`]), with
    /// what stays owed. J' = J + J_s for a body that met no water and for fixed and kinematic
    /// bodies.
    pub fn apply(&mut self, m: Met, lag: WaterShare, dt: f32) -> (Vec3, Vec3, WaterShare) {
        let (now, water, (jb, tb, owed)) = self.take(m, lag);
        let (a, b) = (self.inv_inertia_a, self.inv_inertia_b);
        let w = Vec3::new(
            a[0] * tb.x + a[1] * tb.y + a[2] * tb.z,
            a[1] * tb.x + a[3] * tb.y + b[0] * tb.z,
            a[2] * tb.x + b[0] * tb.y + b[1] * tb.z,
        );
        let jr = self.sums_of(now, water, jb, dt);
        for k in 0..3 {
            self.linvel[k] += jb[k] * self.inv_mass[k] + self.gravity[k] * dt * now.linear[k];
            self.angvel[k] += w[k];
            self.offset[k] += self.linvel[k] * dt;
        }
        let kept = WaterShare {
            linear: now.kept_by_water(lag, m.j, owed),
            owed: owed.to_array(),
            ..now
        };
        (jr, tb, kept)
    }

    /// What the body receives of what it met, `m`, over a substep `dt`, the water having kept
    /// `lag` ([`BodyGpu::apply`]; the body itself unchanged), and the shares it leaves: CPU
    /// twin of the `body_sums` pass after a frame's last contacts, which keeps `lag`'s shares,
    /// with what stays owed, and carries the water met into the next update.
    pub fn received(&self, m: Met, lag: WaterShare, dt: f32) -> (Vec3, Vec3, WaterShare) {
        let (now, water, (jb, tb, owed)) = self.take(m, lag);
        let left = WaterShare {
            owed: owed.to_array(),
            carried: water,
            ..lag
        };
        (self.sums_of(now, water, jb, dt), tb, left)
    }

    /// The shares `m` gives with `lag.carried` counted, that water (kg), and what the body
    /// takes ([`WaterShare::take`]).
    fn take(&self, m: Met, lag: WaterShare) -> (WaterShare, f32, (Vec3, Vec3, Vec3)) {
        let water = m.water + lag.carried;
        let now = WaterShare::of(self, water);
        (now, water, now.take(lag, &m))
    }

    /// The impulse written back into the sums for a taken impulse `jb`: J' = J_b - s m_w g dt.
    fn sums_of(&self, now: WaterShare, water: f32, jb: Vec3, dt: f32) -> Vec3 {
        jb - Vec3::from_array(now.linear) * water * self.g() * dt
    }

    fn g(&self) -> Vec3 {
        Vec3::from_slice(&self.gravity[..3])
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

/// The share of a contact's push on a body that the water keeps (`WaterShare` of the coupling
/// prelude, `shares`, one a body, kept from frame to frame): the contact pass pushes each
/// particle as if the body were immovable, and the particle keeps this share of that change,
/// the body taking what the water lost ([`WaterShare::take`]; the support terms, a position
/// constraint, the water keeps in full). Set by each substep's body
/// update from the water the body met, s = 1 / (1 + m_w / m) per axis and
/// s_w = 1 / (1 + m_w / m_min) for the spin (an inelastic collision's: both end at the common
/// velocity, and the water and the body together keep their momentum), the linear share
/// lowered while the body is owed ([`WaterShare::kept_by_water`]); [`WaterShare::FULL`] for a
/// body that met no water, fixed and kinematic bodies.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct WaterShare {
    /// Per axis, of the change of velocity the water keeps.
    pub linear: [f32; 3],
    /// Of the angular part (kept for the body's side: [`BodyGpu::apply`]).
    pub spin: f32,
    /// Impulse (N s) the water lost and the body was not yet given ([`WaterShare::take`]).
    pub owed: [f32; 3],
    /// Water (kg) the frame's closing pass met ([`BodyBuffers::share_sums`]; its sums are
    /// cleared with the frame's read-back), counted as met by the next update.
    pub carried: f32,
}

impl Default for WaterShare {
    fn default() -> Self {
        Self::FULL
    }
}

impl WaterShare {
    /// The water keeps the whole push: the body is immovable to it.
    pub const FULL: Self = Self {
        linear: [1.0; 3],
        spin: 1.0,
        owed: [0.0; 3],
        carried: 0.0,
    };

    /// The shares of a change the body makes with water of mass `water` (kg): per axis
    /// 1 / (1 + m_w / m), and for the spin 1 / (1 + m_w / m_min).
    pub fn of(body: &BodyGpu, water: f32) -> Self {
        let im = Vec3::from_slice(&body.inv_mass[..3]);
        Self {
            linear: (Vec3::ONE / (Vec3::ONE + water * im)).to_array(),
            spin: 1.0 / (1.0 + water * im.max_element()),
            ..Self::FULL
        }
    }

    /// `v` (a change the water would make against an immovable body) times the linear share.
    pub fn scale(&self, v: Vec3) -> Vec3 {
        Vec3::from_array(self.linear) * v
    }

    /// The share the water keeps of the next pushes, after an update with shares `self` that
    /// met `j` (N s) while the water kept `lag` and left `owed` (`kept_by_water` in
    /// body_update.wgsl): s per axis lowered by |owed| / |J / s_lag| (what is owed over this
    /// substep's push as an immovable body's), down to s / 2 at most, so that the body has room
    /// to take what it is owed in the next update ([`WaterShare::take`]).
    pub fn kept_by_water(&self, lag: WaterShare, j: Vec3, owed: Vec3) -> [f32; 3] {
        let s = Vec3::from_array(self.linear);
        let full = j.abs() / Vec3::from_array(lag.linear);
        let cut = Vec3::select(full.cmpgt(Vec3::ZERO), owed.abs() / full, Vec3::ZERO);
        (s - cut).clamp(0.5 * s, s).to_array()
    }

    /// Of what the body met, `m`, with the water having kept `lag` of the contacts' pushes,
    /// what the body takes now that the shares are `self` (`taken` in body_update.wgsl): of
    /// the contacts' J per axis J r + pay, with r = min(1, s / s_lag) and pay the impulse
    /// `lag.owed` as far as the room below s / s_lag allows, |pay| <= (s / s_lag - 1) |J|, so
    /// that the body never takes more than s of an immovable body's push in one substep and
    /// what it could not take reaches it later (the water it meets grows and shrinks from
    /// substep to substep: without the owed impulse a blob thrown at a free box lost 3 % of its
    /// momentum); of the support terms' J_s, s J_s. Returns that impulse, the angular one
    /// (T r_w + T_s s_w, r_w = min(1, s_w / s_w_lag)), and what stays owed,
    /// owed - pay + (1 - r) J.
    pub fn take(&self, lag: WaterShare, m: &Met) -> (Vec3, Vec3, Vec3) {
        let (s, l) = (Vec3::from_array(self.linear), Vec3::from_array(lag.linear));
        let q = s / l;
        let r = q.min(Vec3::ONE);
        let room = (q - Vec3::ONE).max(Vec3::ZERO) * m.j.abs();
        let owed = Vec3::from_array(lag.owed);
        let pay = owed.clamp(-room, room);
        let kept = m.j * r;
        let t = m.t * (self.spin / lag.spin).min(1.0) + m.support_t * self.spin;
        (kept + pay + s * m.support_j, t, (owed - pay) + (m.j - kept))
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
    shares: GpuArray<WaterShare>,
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
                Slot::read_write::<WaterShare>(),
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
        // Kept from frame to frame (a body's id is kept for its life); a new id's is FULL.
        let shares = GpuArray::from_slice(
            gpu,
            "coupling water shares",
            &vec![WaterShare::FULL; n as usize],
            none,
        );
        let group = layout.bind_buffers(
            gpu,
            &[
                uniform.raw(),
                bodies.raw(),
                accum.raw(),
                seen.raw(),
                shares.raw(),
            ],
        );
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
            shares,
            update,
            sums,
        })
    }

    /// Buffers for `max_bodies` bodies that carry these buffers' water shares over: a body
    /// keeps its id through a growth, so it keeps what the water owes it; the new ids start
    /// at [`WaterShare::FULL`]. The copy is submitted now, after the new buffers' fill.
    pub fn grown(
        &self,
        fluid: &GpuFluid,
        raster: &HeightmapRaster,
        s: &ContactSettings,
        max_bodies: u32,
    ) -> Result<Self> {
        let new = Self::new(fluid, raster, s, max_bodies)?;
        let gpu = fluid.gpu();
        let n = self.shares.len().min(new.shares.len());
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        let bytes = GpuArray::<WaterShare>::bytes_for(n);
        enc.copy_buffer_to_buffer(self.shares.raw(), 0, new.shares.raw(), 0, bytes);
        gpu.submit([enc.finish()]);
        Ok(new)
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

    /// Starts the water's shares of bodies `ids` over ([`WaterShare::FULL`], nothing owed)
    /// through `up`: ids handed to new bodies, whose old bodies' shares must not carry over.
    pub fn start_shares(&self, up: &mut impl Upload, ids: &[u32]) {
        for &id in ids.iter().filter(|&&id| (id as u64) < self.shares.len()) {
            self.shares.upload(up, id as u64, &[WaterShare::FULL]);
        }
    }

    /// Writes the water's shares of bodies 0..n now (tests and tools; the body update keeps
    /// them, [`WaterShare`]).
    pub fn upload_shares(&self, gpu: &Gpu, shares: &[WaterShare]) {
        self.shares.upload(&mut &*gpu, 0, shares);
    }

    /// Reads the water's shares back (blocking; tests and debugging).
    pub fn read_shares(&self, gpu: &Gpu) -> Result<Vec<WaterShare>> {
        self.shares.read(gpu, self.shares.len())
    }

    /// The impulse sums buffer ([`WORDS_PER_BODY`] u32 per body), for the read-back copy.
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
                self.capacity() * BODY_LANES,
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

/// Decodes the GPU impulse sums ([`WORDS_PER_BODY`] u32 per body: six 64-bit sums, the contact
/// and support counts, six more 64-bit sums from [`SUPPORT_SUMS`]) into (impulse, angular
/// impulse) per body, both sets of sums added (after a body update the support terms' sums are
/// empty, what the body received in the first set).
pub fn decode_impulses(words: &[u32]) -> Vec<[f64; 6]> {
    let sum = |w: &[u32], k: usize| {
        let v = ((w[2 * k + 1] as u64) << 32 | w[2 * k] as u64) as i64;
        v as f64 / FIXED_SCALE as f64
    };
    words
        .chunks_exact(WORDS_PER_BODY as usize)
        .map(|w| std::array::from_fn(|k| sum(w, k) + sum(&w[SUPPORT_SUMS as usize..], k)))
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
