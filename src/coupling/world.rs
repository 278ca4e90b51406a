//! The frame API for raw-rapier users: one call per frame uploads body poses and velocities,
//! rasterizes the heightmap, steps the fluid (contact search in every substep) and applies the
//! water's impulses to the bodies.

use super::contact::{BodyGpu, ContactPass, ContactSettings, decode_impulses};
use super::heightmap::{BodyTable, HeightmapRaster, HeightmapSpec, Visible, visible_colliders};
use crate::error::Result;
use crate::fluid::{GpuFluid, SubstepHook};
use crate::gpu::Gpu;
use crate::params::FluidParams;
use glam::Vec3;
use rapier3d::prelude::{
    ColliderSet, IntegrationParameters, InteractionGroups, RigidBodyHandle, RigidBodySet,
};
use std::sync::Arc;
use std::sync::atomic::{AtomicU8, Ordering};

/// How the impulse sums come back from the GPU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Readback {
    /// Through a ring of staging buffers, applied at the next call, one frame later (and the
    /// body moved by what it missed in that frame). If the GPU has not finished the previous
    /// frame by then, the call waits for it: with more latency the water keeps stopping a body
    /// that rapier has not slowed yet, and a falling box is thrown back out. A game that is
    /// not GPU-bound never waits.
    Async,
    /// Waits at the end of every step and applies them at once (tests).
    Sync,
}

/// Coupling settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CouplingParams {
    /// Heightmap texels along x and z.
    pub resolution: [u32; 2],
    /// The water sees a collider when `collider.collision_groups().test(groups)`.
    pub groups: InteractionGroups,
    /// Contact search and response.
    pub contact: ContactSettings,
    /// Bodies the GPU buffers hold at first (they grow).
    pub max_bodies: u32,
    /// Impulse read-back mode.
    pub readback: Readback,
}

impl Default for CouplingParams {
    fn default() -> Self {
        Self {
            resolution: [512, 512],
            groups: InteractionGroups::all(),
            contact: ContactSettings::default(),
            max_bodies: 1024,
            readback: Readback::Async,
        }
    }
}

struct Slot {
    buffer: wgpu::Buffer,
    status: Arc<AtomicU8>,
    handles: Vec<RigidBodyHandle>,
    /// The frame whose sums it holds.
    frame: u64,
}

/// SPH water coupled to a rapier world.
pub struct WaterWorld {
    /// The water.
    pub fluid: GpuFluid,
    raster: HeightmapRaster,
    contact: Arc<ContactPass>,
    table: BodyTable,
    params: CouplingParams,
    slots: Vec<Slot>,
    applied: u64,
    /// Frames stepped so far.
    frame: u64,
}

const FREE: u8 = 0;
const PENDING: u8 = 1;
const READY: u8 = 2;

impl WaterWorld {
    /// Creates the water (over `fluid.domain`, which the heightmap covers) and the coupling.
    pub fn new(gpu: &Gpu, fluid: FluidParams, params: CouplingParams) -> Result<Self> {
        params.contact.validate()?;
        let mut f = GpuFluid::new(gpu, fluid)?;
        let raster = HeightmapRaster::new(
            gpu,
            HeightmapSpec {
                domain: fluid.domain,
                resolution: params.resolution,
                y_margin: 10.0 + fluid.domain.extent().y,
            },
        )?;
        let contact = Arc::new(ContactPass::new(
            &f,
            &raster,
            &params.contact,
            params.max_bodies,
        )?);
        f.set_hook(Some(contact.clone() as Arc<dyn SubstepHook>));
        Ok(Self {
            fluid: f,
            raster,
            contact,
            table: BodyTable::default(),
            params,
            slots: Vec::new(),
            applied: 0,
            frame: 0,
        })
    }

    /// The heightmap rasterizer (layers for debugging and tests).
    pub fn heightmap(&self) -> &HeightmapRaster {
        &self.raster
    }

    /// The contact pass (its body buffer and particle radius, for tests and debugging).
    pub fn contact(&self) -> &ContactPass {
        &self.contact
    }

    /// Impulse batches applied to bodies so far.
    pub fn applied_batches(&self) -> u64 {
        self.applied
    }

    /// One frame, in one GPU submission: applies impulses that came back, uploads the bodies,
    /// rasterizes the colliders, steps the water by `ip.dt` (adaptive substeps) and starts
    /// reading back this frame's impulses. Call it before or after `PhysicsPipeline::step`,
    /// once per frame.
    pub fn step(
        &mut self,
        bodies: &mut RigidBodySet,
        colliders: &ColliderSet,
        ip: &IntegrationParameters,
    ) -> Result<()> {
        if self
            .slots
            .iter()
            .any(|s| s.status.load(Ordering::Acquire) == PENDING)
        {
            // The previous frame's impulses must be in before its successor sees the bodies.
            self.fluid.gpu().wait()?;
        }
        self.apply_ready(bodies, ip.dt)?;
        let visible = self.upload_bodies(bodies, colliders)?;
        let slot = self.free_slot();
        let (raster, contact) = (&mut self.raster, &self.contact);
        let target = slot.map(|i| &self.slots[i].buffer);
        self.fluid.step_with(
            ip.dt,
            &mut |enc| raster.encode(enc, colliders, &visible),
            &mut |enc| {
                if let Some(t) = target {
                    enc.copy_buffer_to_buffer(&contact.accum.buffer, 0, t, 0, t.size());
                    enc.clear_buffer(&contact.accum.buffer, 0, None);
                    enc.clear_buffer(&contact.seen.buffer, 0, None);
                }
            },
        )?;
        if let Some(i) = slot {
            self.map_slot(i);
        }
        if self.params.readback == Readback::Sync {
            self.fluid.gpu().wait()?;
            self.apply_ready(bodies, ip.dt)?;
        }
        self.frame += 1;
        Ok(())
    }

    /// Uploads the bodies and draws the heightmap in a submission of its own (the first part
    /// of [`WaterWorld::step`], public for benchmarks and tools).
    pub fn rasterize(&mut self, bodies: &RigidBodySet, colliders: &ColliderSet) -> Result<()> {
        let visible = self.upload_bodies(bodies, colliders)?;
        let gpu = self.fluid.gpu().clone();
        let scope = gpu.scope();
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        self.raster.encode(&mut enc, colliders, &visible);
        gpu.queue.submit([enc.finish()]);
        scope.finish("heightmap")
    }

    /// Writes the velocities, centres of mass, inverse masses and inertias (world frame) of the
    /// bodies the water sees, growing the buffers first if needed; returns the colliders to
    /// draw.
    fn upload_bodies(
        &mut self,
        bodies: &RigidBodySet,
        colliders: &ColliderSet,
    ) -> Result<Vec<Visible>> {
        let gpu = self.fluid.gpu().clone();
        let visible = visible_colliders(bodies, colliders, self.params.groups, &mut self.table);
        if self.table.handles.len() as u32 > self.contact.max_bodies()
            && self
                .slots
                .iter()
                .all(|s| s.status.load(Ordering::Acquire) == FREE)
        {
            self.grow()?;
        }
        let n = (self.table.handles.len() as u32).min(self.contact.max_bodies());
        let gravity = self.fluid.params().gravity;
        let data: Vec<BodyGpu> = self.table.handles[..n as usize]
            .iter()
            .map(|&h| match bodies.get(h) {
                Some(rb) if !rb.is_fixed() => {
                    let mp = rb.mass_properties();
                    let (im, ii) = if rb.is_dynamic() {
                        (mp.effective_inv_mass, mp.effective_world_inv_inertia)
                    } else {
                        (Vec3::ZERO, Default::default())
                    };
                    BodyGpu {
                        linvel: rb.linvel().extend(0.0).into(),
                        angvel: rb.angvel().extend(0.0).into(),
                        com: rb.center_of_mass().extend(0.0).into(),
                        inv_mass: im.extend(0.0).into(),
                        inv_inertia_a: [ii.m11, ii.m12, ii.m13, ii.m22],
                        inv_inertia_b: [ii.m23, ii.m33, 0.0, 0.0],
                        gravity: if rb.is_dynamic() {
                            (gravity * rb.gravity_scale()).extend(0.0).into()
                        } else {
                            [0.0; 4]
                        },
                        offset: [0.0; 4],
                    }
                }
                Some(rb) => BodyGpu {
                    com: rb.center_of_mass().extend(0.0).into(),
                    ..Default::default()
                },
                None => BodyGpu::default(),
            })
            .collect();
        self.contact.bodies.write(&gpu, 0, &data);
        // Colliders of bodies past the buffers' capacity wait for the next growth.
        let visible: Vec<_> = visible.into_iter().filter(|v| v.owner <= n).collect();
        self.contact.set_ground(visible.iter().any(|v| !v.moving));
        Ok(visible)
    }

    fn grow(&mut self) -> Result<()> {
        let want = (self.table.handles.len() as u32).next_power_of_two();
        log::info!("cascata: coupling grows to {want} bodies");
        let s = self.params.contact;
        self.contact = Arc::new(ContactPass::new(&self.fluid, &self.raster, &s, want)?);
        self.fluid
            .set_hook(Some(self.contact.clone() as Arc<dyn SubstepHook>));
        self.slots.clear();
        Ok(())
    }

    /// A free staging buffer for this frame's impulse sums (made on first use, at most three);
    /// `None` when all are in flight: the sums then stay on the GPU and keep accumulating
    /// (carried over, never dropped).
    fn free_slot(&mut self) -> Option<usize> {
        if let Some(i) = self
            .slots
            .iter()
            .position(|s| s.status.load(Ordering::Acquire) == FREE)
        {
            return Some(i);
        }
        if self.slots.len() >= 3 {
            return None;
        }
        let gpu = self.fluid.gpu();
        self.slots.push(Slot {
            buffer: gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("impulse read back"),
                size: self.contact.accum.len() * 4,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            status: Arc::new(AtomicU8::new(FREE)),
            handles: Vec::new(),
            frame: 0,
        });
        Some(self.slots.len() - 1)
    }

    /// Starts mapping slot `i` after the frame's submission copied the sums into it.
    fn map_slot(&mut self, i: usize) {
        let slot = &mut self.slots[i];
        slot.handles.clone_from(&self.table.handles);
        slot.frame = self.frame;
        slot.status.store(PENDING, Ordering::Release);
        let st = slot.status.clone();
        slot.buffer
            .slice(..)
            .map_async(wgpu::MapMode::Read, move |r| {
                st.store(if r.is_ok() { READY } else { FREE }, Ordering::Release);
            });
    }

    /// Applies every batch that finished mapping, with `apply_impulse` and
    /// `apply_torque_impulse` (waking the bodies). A batch that comes back after rapier already
    /// stepped without it (`missed` steps of `dt`, one in `Readback::Async`) also moves the
    /// body by what it would have done in those steps, x += missed dt J / m and a rotation by
    /// missed dt I^-1 T about the centre of mass, so the late impulse does not let a body
    /// overrun the water (a box slamming into the water would otherwise sink a frame's travel
    /// too deep and be thrown out).
    fn apply_ready(&mut self, bodies: &mut RigidBodySet, dt: f32) -> Result<()> {
        self.fluid.gpu().poll()?;
        for s in &mut self.slots {
            if s.status.load(Ordering::Acquire) != READY {
                continue;
            }
            let late = self.frame.saturating_sub(s.frame) as f32 * dt;
            let words: Vec<u32> =
                bytemuck::pod_collect_to_vec(&s.buffer.slice(..).get_mapped_range()[..]);
            s.buffer.unmap();
            s.status.store(FREE, Ordering::Release);
            for (id, imp) in decode_impulses(&words).into_iter().enumerate() {
                let Some(&h) = s.handles.get(id) else { break };
                if imp.iter().all(|&x| x == 0.0) {
                    continue;
                }
                log::debug!("cascata: impulse on {h:?}: {imp:?}");
                if let Some(rb) = bodies.get_mut(h)
                    && rb.is_dynamic()
                {
                    let j = Vec3::new(imp[0] as f32, imp[1] as f32, imp[2] as f32);
                    let t = Vec3::new(imp[3] as f32, imp[4] as f32, imp[5] as f32);
                    rb.apply_impulse(j, true);
                    rb.apply_torque_impulse(t, true);
                    if late > 0.0 {
                        catch_up(rb, j, t, late);
                    }
                }
            }
            self.applied += 1;
        }
        Ok(())
    }
}

/// Moves `rb` by what impulse `j` and angular impulse `t` would have done over `time` seconds:
/// x += time J / m, and a rotation by time I^-1 T about the centre of mass.
fn catch_up(rb: &mut rapier3d::prelude::RigidBody, j: Vec3, t: Vec3, time: f32) {
    let mp = rb.mass_properties();
    let ii = mp.effective_world_inv_inertia;
    let dw = Vec3::new(
        ii.m11 * t.x + ii.m12 * t.y + ii.m13 * t.z,
        ii.m12 * t.x + ii.m22 * t.y + ii.m23 * t.z,
        ii.m13 * t.x + ii.m23 * t.y + ii.m33 * t.z,
    );
    let dv = j * mp.effective_inv_mass;
    let turn = glam::Quat::from_scaled_axis(dw * time);
    let com = rb.center_of_mass();
    let x = com + turn * (rb.translation() - com) + dv * time;
    let rot = (turn * rb.rotation()).normalize();
    rb.set_translation(x, true);
    rb.set_rotation(rot, true);
}
