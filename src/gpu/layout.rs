//! Typed bind-group layouts. Each owner of GPU data (a solver pass, the fluid's shared view,
//! the heightmap, the coupling's bodies, the surface) declares its group once, from the Rust
//! types its bindings hold: storage and uniform bindings carry `min_binding_size` from that
//! type, so wgpu rejects a buffer too small for the WGSL struct it is bound as.

use super::Gpu;
use bytemuck::Pod;
use std::num::NonZeroU64;

/// One binding of a group, in binding order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    /// `var<uniform>` of a struct of this many bytes.
    Uniform(u64),
    /// `var<storage, read>`: a struct, or the element of a runtime-sized array, of this many
    /// bytes.
    Read(u64),
    /// `var<storage, read_write>`, sized as [`Slot::Read`].
    ReadWrite(u64),
    /// `texture_2d<f32>` (unfilterable, read with `textureLoad`).
    FloatTexture,
    /// `texture_2d<u32>`.
    UintTexture,
    /// `texture_2d_array<f32>` (unfilterable).
    FloatTextureArray,
    /// `texture_2d_array<u32>`.
    UintTextureArray,
    /// `texture_storage_2d<format, write>`.
    WriteTexture(wgpu::TextureFormat),
}

impl Slot {
    /// A uniform holding one `T`.
    pub fn uniform<T: Pod>() -> Self {
        Self::Uniform(std::mem::size_of::<T>() as u64)
    }
    /// Read-only storage of `T` (or of an array of `T`).
    pub fn read<T: Pod>() -> Self {
        Self::Read(std::mem::size_of::<T>() as u64)
    }
    /// Read-write storage of `T` (or of an array of `T`).
    pub fn read_write<T: Pod>() -> Self {
        Self::ReadWrite(std::mem::size_of::<T>() as u64)
    }

    /// True for storage buffers (they count against `max_storage_buffers_per_shader_stage`).
    pub fn is_storage(&self) -> bool {
        matches!(self, Self::Read(_) | Self::ReadWrite(_))
    }

    fn entry(&self, binding: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
        let buffer = |ty, size: u64| wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: NonZeroU64::new(size),
        };
        let texture = |sample_type, view_dimension| wgpu::BindingType::Texture {
            sample_type,
            view_dimension,
            multisampled: false,
        };
        let (d2, array) = (
            wgpu::TextureViewDimension::D2,
            wgpu::TextureViewDimension::D2Array,
        );
        let float = wgpu::TextureSampleType::Float { filterable: false };
        let ty = match *self {
            Self::Uniform(s) => buffer(wgpu::BufferBindingType::Uniform, s),
            Self::Read(s) => buffer(wgpu::BufferBindingType::Storage { read_only: true }, s),
            Self::ReadWrite(s) => buffer(wgpu::BufferBindingType::Storage { read_only: false }, s),
            Self::FloatTexture => texture(float, d2),
            Self::UintTexture => texture(wgpu::TextureSampleType::Uint, d2),
            Self::FloatTextureArray => texture(float, array),
            Self::UintTextureArray => texture(wgpu::TextureSampleType::Uint, array),
            Self::WriteTexture(format) => wgpu::BindingType::StorageTexture {
                access: wgpu::StorageTextureAccess::WriteOnly,
                format,
                view_dimension: d2,
            },
        };
        wgpu::BindGroupLayoutEntry {
            binding,
            visibility,
            ty,
            count: None,
        }
    }
}

/// A bind-group layout with its slots (bindings 0..n in order).
#[derive(Debug)]
pub struct GroupLayout {
    layout: wgpu::BindGroupLayout,
    slots: Vec<Slot>,
    label: &'static str,
}

impl GroupLayout {
    /// Declares the group, for compute passes.
    pub fn new(gpu: &Gpu, label: &'static str, slots: &[Slot]) -> Self {
        Self::for_stages(gpu, label, slots, wgpu::ShaderStages::COMPUTE)
    }

    /// Declares the group, visible to the shader stages `visibility` (a render pipeline's).
    pub fn for_stages(
        gpu: &Gpu,
        label: &'static str,
        slots: &[Slot],
        visibility: wgpu::ShaderStages,
    ) -> Self {
        let entries: Vec<_> = (0u32..)
            .zip(slots)
            .map(|(i, s)| s.entry(i, visibility))
            .collect();
        let layout = gpu
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(label),
                entries: &entries,
            });
        Self {
            layout,
            slots: slots.to_vec(),
            label,
        }
    }

    /// The wgpu layout.
    pub fn raw(&self) -> &wgpu::BindGroupLayout {
        &self.layout
    }

    /// The slots.
    pub fn slots(&self) -> &[Slot] {
        &self.slots
    }

    /// Storage buffers in the group.
    pub fn storage_buffers(&self) -> u32 {
        self.slots.iter().filter(|s| s.is_storage()).count() as u32
    }

    /// A bind group over `resources`, one per slot in order.
    pub fn bind(&self, gpu: &Gpu, resources: Vec<wgpu::BindingResource<'_>>) -> wgpu::BindGroup {
        assert_eq!(
            resources.len(),
            self.slots.len(),
            "bind group {}: one resource per slot",
            self.label
        );
        let entries: Vec<_> = (0u32..)
            .zip(resources)
            .map(|(binding, resource)| wgpu::BindGroupEntry { binding, resource })
            .collect();
        gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(self.label),
            layout: &self.layout,
            entries: &entries,
        })
    }

    /// A bind group over whole buffers, one per slot in order.
    pub fn bind_buffers(&self, gpu: &Gpu, buffers: &[&wgpu::Buffer]) -> wgpu::BindGroup {
        self.bind(gpu, buffers.iter().map(|b| b.as_entire_binding()).collect())
    }
}
