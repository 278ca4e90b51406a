//! What one of the heightmap's layer passes costs for its attachments alone: render passes
//! that clear and store their attachments and draw nothing, by resolution and attachment set
//! (the heightmap's own: Rgba32Float surface + R32Uint owner + Depth32Float, each a layer of a
//! 2-D array like `heightmap::raster`'s; and narrower sets beside it). 64 passes per submission,
//! waited for; reports wall us per pass and ns per texel. Where the heightmap's passes cost
//! more than these, the cost is in what they draw; where these cost as much, in the
//! attachments.
//!
//! `cargo bench --bench layers -- [resolution ...]` (default 256 512 1024 2048; 256 on a CPU
//! adapter).

mod common;

use std::time::Instant;

const PASSES: u32 = 64;

/// An attachment set: its name, colour formats, whether it has a depth attachment.
struct Set {
    name: &'static str,
    colours: &'static [wgpu::TextureFormat],
    depth: bool,
}

const SETS: &[Set] = &[
    Set {
        name: "rgba32f + r32u + depth (the heightmap's)",
        colours: &[
            wgpu::TextureFormat::Rgba32Float,
            wgpu::TextureFormat::R32Uint,
        ],
        depth: true,
    },
    Set {
        name: "rgba32f",
        colours: &[wgpu::TextureFormat::Rgba32Float],
        depth: false,
    },
    Set {
        name: "r32f + r32u + depth",
        colours: &[wgpu::TextureFormat::R32Float, wgpu::TextureFormat::R32Uint],
        depth: true,
    },
    Set {
        name: "rgba16f + r32u + depth",
        colours: &[
            wgpu::TextureFormat::Rgba16Float,
            wgpu::TextureFormat::R32Uint,
        ],
        depth: true,
    },
    Set {
        name: "depth only",
        colours: &[],
        depth: true,
    },
];

fn texture(
    d: &wgpu::Device,
    format: wgpu::TextureFormat,
    res: u32,
    layers: u32,
) -> (wgpu::Texture, wgpu::TextureView) {
    let t = d.create_texture(&wgpu::TextureDescriptor {
        label: Some("layers bench"),
        size: wgpu::Extent3d {
            width: res,
            height: res,
            depth_or_array_layers: layers,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        view_formats: &[],
    });
    let v = t.create_view(&wgpu::TextureViewDescriptor {
        dimension: Some(wgpu::TextureViewDimension::D2),
        base_array_layer: layers - 1,
        array_layer_count: Some(1),
        ..Default::default()
    });
    (t, v)
}

/// Wall us per pass of `PASSES` clear-and-store passes of `set` at `res`^2.
fn measure(gpu: &cascata::Gpu, set: &Set, res: u32) -> cascata::Result<f64> {
    let d = &gpu.device;
    let colours: Vec<_> = set.colours.iter().map(|&f| texture(d, f, res, 4)).collect();
    let depth = set
        .depth
        .then(|| texture(d, wgpu::TextureFormat::Depth32Float, res, 1));
    let record = |n: u32| {
        let mut enc = d.create_command_encoder(&Default::default());
        for _ in 0..n {
            let attachments: Vec<_> = colours
                .iter()
                .map(|(_, v)| {
                    Some(wgpu::RenderPassColorAttachment {
                        view: v,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color {
                                r: 0.0,
                                g: 0.0,
                                b: 0.0,
                                a: -1.0e9,
                            }),
                            store: wgpu::StoreOp::Store,
                        },
                    })
                })
                .collect();
            let _pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("layers bench"),
                color_attachments: &attachments,
                depth_stencil_attachment: depth.as_ref().map(|(_, v)| {
                    wgpu::RenderPassDepthStencilAttachment {
                        view: v,
                        depth_ops: Some(wgpu::Operations {
                            load: wgpu::LoadOp::Clear(1.0),
                            store: wgpu::StoreOp::Discard,
                        }),
                        stencil_ops: None,
                    }
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
        }
        enc.finish()
    };
    // Warm-up (first use initialises the textures), then the timed submission.
    gpu.submit([record(4)]);
    gpu.wait()?;
    let cmd = record(PASSES);
    let t = Instant::now();
    gpu.submit([cmd]);
    gpu.wait()?;
    Ok(t.elapsed().as_secs_f64() * 1e6 / PASSES as f64)
}

fn main() -> cascata::Result<()> {
    let (gpu, cpu) = common::device();
    let sizes = common::sizes(cpu, &[256], &[256, 512, 1024, 2048]);
    println!("| attachments | resolution | us per pass | ns per texel |");
    println!("|---|---:|---:|---:|");
    for set in SETS {
        for &res in &sizes {
            let us = measure(&gpu, set, res)?;
            let texels = (res as f64) * (res as f64);
            println!(
                "| {} | {res}^2 | {us:.1} | {:.3} |",
                set.name,
                us * 1e3 / texels
            );
        }
    }
    Ok(())
}
