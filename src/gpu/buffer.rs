//! Typed storage buffers and blocking read-back.

use super::Gpu;
use crate::error::{CascataError, Result};
use bytemuck::Pod;
use std::marker::PhantomData;

/// Where buffer writes go: the queue now (`&Gpu`: [`Gpu::write_buffer`]), or a frame's
/// recorder, which writes them where the frame is submitted ([`super::Recorder::upload`]: on
/// the submit thread for a frame handed over, so the caller's thread pays a copy of the bytes,
/// not wgpu's staging of a write, about 15-20 us each on lavapipe's host).
pub trait Upload {
    /// Writes `data` into `buffer` at byte `offset`, before the next commands submitted.
    fn upload(&mut self, buffer: &wgpu::Buffer, offset: u64, data: &[u8]);
}

impl Upload for &Gpu {
    fn upload(&mut self, buffer: &wgpu::Buffer, offset: u64, data: &[u8]) {
        self.write_buffer(buffer, offset, data);
    }
}

/// A GPU buffer holding `len` elements of a `#[repr(C)]` [`Pod`] type.
#[derive(Debug)]
pub struct GpuArray<T: Pod> {
    /// The buffer (STORAGE | COPY_SRC | COPY_DST, plus any extra usage asked for).
    pub(crate) buffer: wgpu::Buffer,
    len: u64,
    _t: PhantomData<T>,
}

impl<T: Pod> GpuArray<T> {
    /// Allocates `len` elements (at least one, so bindings are never empty).
    pub fn new(gpu: &Gpu, label: &str, len: u64, extra: wgpu::BufferUsages) -> Self {
        let len = len.max(1);
        let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: Self::bytes_for(len),
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST
                | extra,
            mapped_at_creation: false,
        });
        Self {
            buffer,
            len,
            _t: PhantomData,
        }
    }

    /// Allocates and fills from `data`.
    pub fn from_slice(gpu: &Gpu, label: &str, data: &[T], extra: wgpu::BufferUsages) -> Self {
        let a = Self::new(gpu, label, data.len() as u64, extra);
        if !data.is_empty() {
            gpu.write_buffer(&a.buffer, 0, bytemuck::cast_slice(data));
        }
        a
    }

    /// Size in bytes of `len` elements, rounded up to 4.
    pub fn bytes_for(len: u64) -> u64 {
        (len * std::mem::size_of::<T>() as u64).div_ceil(4) * 4
    }

    /// The wgpu buffer.
    pub fn raw(&self) -> &wgpu::Buffer {
        &self.buffer
    }

    /// The whole buffer as a binding resource.
    pub fn binding(&self) -> wgpu::BindingResource<'_> {
        self.buffer.as_entire_binding()
    }

    /// Element count.
    pub fn len(&self) -> u64 {
        self.len
    }

    /// True when it holds no element (never: at least one is allocated).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Writes `data` starting at element `first` (queued; applied before the next submit).
    pub fn write(&self, gpu: &Gpu, first: u64, data: &[T]) {
        self.upload(&mut &*gpu, first, data);
    }

    /// Writes `data` starting at element `first` through `up`: the queue now (`&Gpu`), or
    /// with a frame ([`super::Recorder`]).
    pub fn upload(&self, up: &mut impl Upload, first: u64, data: &[T]) {
        if !data.is_empty() {
            let offset = first * std::mem::size_of::<T>() as u64;
            up.upload(&self.buffer, offset, bytemuck::cast_slice(data));
        }
    }

    /// Reads elements `[0, n)` back to the CPU, blocking until the GPU is done.
    pub fn read(&self, gpu: &Gpu, n: u64) -> Result<Vec<T>> {
        let n = n.min(self.len);
        if n == 0 {
            return Ok(Vec::new());
        }
        let bytes = read_buffer(gpu, &self.buffer, 0, n * std::mem::size_of::<T>() as u64)?;
        Ok(bytemuck::pod_collect_to_vec(&bytes))
    }
}

/// Copies `size` bytes at `offset` of `buffer` into a staging buffer and maps it (blocking;
/// for tests, tools and rare reads, never the per-frame path).
pub fn read_buffer(gpu: &Gpu, buffer: &wgpu::Buffer, offset: u64, size: u64) -> Result<Vec<u8>> {
    let padded = size.div_ceil(4) * 4;
    let staging = staging_buffer(gpu, "cascata readback", padded);
    let mut enc = gpu
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
    enc.copy_buffer_to_buffer(buffer, offset, &staging, 0, padded);
    map_blocking(gpu, &staging, enc, |bytes| bytes[..size as usize].to_vec())
}

fn staging_buffer(gpu: &Gpu, label: &str, size: u64) -> wgpu::Buffer {
    gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// Submits `enc` (which fills `staging`), waits for it, maps `staging` and hands its bytes
/// to `f`.
fn map_blocking<R>(
    gpu: &Gpu,
    staging: &wgpu::Buffer,
    enc: wgpu::CommandEncoder,
    f: impl FnOnce(&[u8]) -> R,
) -> Result<R> {
    let scope = gpu.scope();
    gpu.submit([enc.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    staging.slice(..).map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    gpu.wait()?;
    scope.finish("read back")?;
    // Another thread's poll may have taken this map's callback and not run it yet: poll and
    // wait for it a little (it always comes once the submission is done).
    let start = std::time::Instant::now();
    let message = loop {
        match rx.recv_timeout(std::time::Duration::from_millis(1)) {
            Ok(Ok(())) => break None,
            Ok(Err(e)) => break Some(e.to_string()),
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                break Some("map callback dropped".into());
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                if start.elapsed() > std::time::Duration::from_secs(30) {
                    break Some("map callback never ran".into());
                }
                gpu.poll()?;
            }
        }
    };
    if let Some(message) = message {
        return Err(CascataError::Gpu {
            context: "map read back",
            message,
        });
    }
    let out = f(&staging.slice(..).get_mapped_range());
    staging.unmap();
    Ok(out)
}

/// Blocking reads of a 2-D texture (tests, debugging, PNG output) through one staging buffer,
/// kept for the next read of the same size.
#[derive(Debug, Default)]
pub struct TextureReader {
    staging: std::sync::Mutex<Option<wgpu::Buffer>>,
}

impl TextureReader {
    /// Copies a `w` x `h` texture of `texel_bytes` per texel into a CPU vector of `T`.
    pub fn read<T: Pod>(
        &self,
        gpu: &Gpu,
        tex: &wgpu::Texture,
        w: u32,
        h: u32,
        texel_bytes: u32,
    ) -> Result<Vec<T>> {
        self.read_layer(gpu, tex, 0, w, h, texel_bytes)
    }

    /// As [`TextureReader::read`], array layer `layer` of a 2-D array texture.
    pub fn read_layer<T: Pod>(
        &self,
        gpu: &Gpu,
        tex: &wgpu::Texture,
        layer: u32,
        w: u32,
        h: u32,
        texel_bytes: u32,
    ) -> Result<Vec<T>> {
        let row = (w * texel_bytes).div_ceil(256) * 256;
        let size = row as u64 * h as u64;
        let mut cached = self.staging.lock().unwrap();
        if cached.as_ref().is_none_or(|b| b.size() != size) {
            *cached = Some(staging_buffer(gpu, "texture read back", size));
        }
        let buf = cached.as_ref().unwrap();
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: tex,
                mip_level: 0,
                origin: wgpu::Origin3d {
                    x: 0,
                    y: 0,
                    z: layer,
                },
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: buf,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: None,
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        map_blocking(gpu, buf, enc, |bytes| {
            let mut out = Vec::with_capacity((w * h) as usize);
            for y in 0..h as usize {
                let r = &bytes[y * row as usize..y * row as usize + (w * texel_bytes) as usize];
                out.extend(bytemuck::pod_collect_to_vec::<u8, T>(r));
            }
            out
        })
    }
}
