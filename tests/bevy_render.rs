//! The plugin with bevy's renderer, headless: a block of water is drawn by the plugin's phase
//! item into an image that is read back, and water pixels appear where the water is (inside
//! the block's projected outline) and nowhere else (the clear colour outside it), without
//! MSAA into the image's format and with 4x MSAA into an HDR view (the water pipeline's
//! specialisations for sample count and view format).
#![cfg(feature = "bevy")]

use bevy::app::PluginsState;
use bevy::camera::RenderTarget;
use bevy::core_pipeline::tonemapping::Tonemapping;
use bevy::prelude::*;
use bevy::render::RenderPlugin;
use bevy::render::gpu_readback::{Readback, ReadbackComplete};
use bevy::render::render_resource::TextureFormat;
use bevy::render::settings::WgpuSettings;
use bevy::render::view::Msaa;
use bevy_rapier3d::prelude::{NoUserData, RapierPhysicsPlugin, TimestepMode};
use cascata::bevy::{CascataPlugin, WaterStats, WaterVolume, required_limits};
use cascata::{Domain, FluidParams};
use std::sync::{Arc, Mutex};

const W: u32 = 256;
const H: u32 = 192;

#[derive(Resource, Clone, Default)]
struct Pixels(Arc<Mutex<Vec<u8>>>);

#[test]
fn water_pixels_appear_where_the_water_is() {
    for (msaa, hdr) in [(Msaa::Off, false), (Msaa::Sample4, true)] {
        render_and_check(msaa, hdr);
    }
}

/// Draws the block with the camera's `msaa` (and an HDR view if `hdr`) and checks its pixels.
fn render_and_check(msaa: Msaa, hdr: bool) {
    let case = format!("{msaa:?}, hdr {hdr}");
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        // SAFETY: set before any thread of the app reads the environment.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", std::env::temp_dir()) };
    }
    let s = 0.02;
    let (cols, layers) = (16u32, 6u32);
    let fluid = FluidParams {
        domain: Domain::new(Vec3::ZERO, Vec3::new(0.32, 0.24, 0.32)),
        spacing: s,
        h: 2.0 * s,
        capacity: cols * cols * layers,
        ..Default::default()
    };
    let limits = required_limits(&fluid);
    let plugins = DefaultPlugins
        .set(WindowPlugin {
            primary_window: None,
            exit_condition: bevy::window::ExitCondition::DontExit,
            ..Default::default()
        })
        .set(RenderPlugin {
            render_creation: WgpuSettings {
                limits,
                ..Default::default()
            }
            .into(),
            synchronous_pipeline_compilation: true,
            ..Default::default()
        });
    // With the `window` feature bevy's defaults hold winit, whose event loop refuses a test
    // thread; this test renders headless, into an image.
    #[cfg(feature = "window")]
    let plugins = plugins.disable::<bevy::winit::WinitPlugin>();
    let mut app = App::new();
    app.add_plugins((
        plugins,
        RapierPhysicsPlugin::<NoUserData>::default(),
        CascataPlugin::default(),
    ))
    .insert_resource(TimestepMode::Fixed {
        dt: 1.0 / 60.0,
        substeps: 1,
    })
    .insert_resource(ClearColor(Color::BLACK));
    while app.plugins_state() == PluginsState::Adding {
        bevy::tasks::tick_global_task_pools_on_main_thread();
    }
    app.finish();
    app.cleanup();

    let image = {
        let mut images = app.world_mut().resource_mut::<Assets<Image>>();
        let mut im = Image::new_target_texture(W, H, TextureFormat::Rgba8UnormSrgb, None);
        im.texture_descriptor.usage |= bevy::render::render_resource::TextureUsages::COPY_SRC;
        images.add(im)
    };
    let eye = Vec3::new(0.16, 0.5, 0.75);
    let at = Vec3::new(0.16, 0.04, 0.16);
    let camera = Transform::from_translation(eye).looking_at(at, Vec3::Y);
    let world = app.world_mut();
    let mut cam = world.spawn((
        Camera3d::default(),
        RenderTarget::Image(image.clone().into()),
        Tonemapping::None,
        msaa,
        camera,
    ));
    if hdr {
        cam.insert(bevy::camera::Hdr);
    }
    world.spawn(WaterVolume {
        fluid,
        blocks: vec![(Vec3::ZERO, [cols, layers, cols])],
        ..Default::default()
    });
    let pixels = Pixels::default();
    let store = pixels.clone();
    world
        .spawn(Readback::texture(image))
        .observe(move |ev: On<ReadbackComplete>| {
            *store.0.lock().unwrap() = ev.data.clone();
        });

    let mut alive = 0;
    for _ in 0..12 {
        app.update();
        let mut q = app.world_mut().query::<&WaterStats>();
        alive = q.iter(app.world()).next().map_or(0, |s| s.0.alive);
    }
    assert_eq!(
        alive,
        cols * cols * layers,
        "{case}: the water was not created"
    );
    let data = pixels.0.lock().unwrap().clone();
    assert_eq!(
        data.len(),
        (W * H * 4) as usize,
        "{case}: no image read back"
    );

    // The block's outline on the image, with bevy's default perspective (fov pi/4, near 0.1,
    // infinite reverse-Z): the surface lies within h of the particles' block.
    let top = layers as f32 * s;
    let (lo, hi) = (Vec3::ZERO, Vec3::new(cols as f32 * s, top, cols as f32 * s));
    let clip = Mat4::perspective_infinite_reverse_rh(
        std::f32::consts::FRAC_PI_4,
        W as f32 / H as f32,
        0.1,
    ) * camera.to_matrix().inverse();
    let (mut min, mut max) = (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN));
    for i in 0..8 {
        let c = Vec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        );
        let p = clip * c.extend(1.0);
        let ndc = p.truncate() / p.w;
        let px = Vec2::new(
            (ndc.x + 1.0) * 0.5 * W as f32,
            (1.0 - ndc.y) * 0.5 * H as f32,
        );
        min = min.min(px);
        max = max.max(px);
    }
    assert!(
        min.x > 0.0 && min.y > 0.0 && max.x < W as f32 && max.y < H as f32,
        "the block must be inside the image: {min} .. {max}"
    );
    let size = max - min;
    // The middle of the outline is water; everything a tenth of the image away from it is not.
    let (core_lo, core_hi) = (min + 0.3 * size, max - 0.3 * size);
    let margin = Vec2::new(W as f32, H as f32) * 0.1;
    let (far_lo, far_hi) = (min - margin, max + margin);
    let (mut inside, mut inside_wet, mut outside, mut outside_wet) = (0, 0, 0, 0);
    for y in 0..H {
        for x in 0..W {
            let i = ((y * W + x) * 4) as usize;
            let (r, g, b) = (data[i], data[i + 1], data[i + 2]);
            let wet = b > 30 && b > r;
            let dry = r < 4 && g < 4 && b < 4;
            let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
            if p.cmpge(core_lo).all() && p.cmple(core_hi).all() {
                inside += 1;
                inside_wet += wet as u32;
            } else if !(p.cmpge(far_lo).all() && p.cmple(far_hi).all()) {
                outside += 1;
                outside_wet += !dry as u32;
            }
        }
    }
    eprintln!(
        "{case}: outline {min} .. {max}: {inside_wet} of {inside} pixels inside are water, {outside_wet} of {outside} outside are not clear"
    );
    assert!(inside > 100 && outside > 1000, "{case}: regions too small");
    assert!(
        inside_wet as f32 >= 0.95 * inside as f32,
        "{case}: only {inside_wet} of {inside} pixels in the water's outline are water"
    );
    assert!(
        outside_wet as f32 <= 0.01 * outside as f32,
        "{case}: {outside_wet} of {outside} pixels away from the water are not the clear colour"
    );
}
