//! Offscreen rendering with no window and no surface: the app's renderer drawing into a
//! texture that is read back (lavapipe, Mesa's software Vulkan, in tests and CI).

use std::collections::BTreeMap;

use image::RgbaImage;

use crate::error::ViewerError;
use crate::extract::{FrameScene, Highlight, extract};
use crate::render::{COLOR_FORMAT, SceneRenderer, supported_sample_count};
use stage::camera::OrbitCamera;
use stage::scene::Scene;
use stage::session::{Session, SolveSummary};

/// Largest image side the headless renderer accepts (pixels).
pub const MAX_IMAGE_SIDE: u32 = 8192;

/// A wgpu device without a surface and the scene renderer on it.
pub struct HeadlessRenderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    adapter_info: wgpu::AdapterInfo,
    renderer: SceneRenderer,
}

impl HeadlessRenderer {
    /// Finds an adapter (any backend wgpu enables from the environment: Vulkan, lavapipe
    /// included, then GL) and creates a device.
    ///
    /// Errors: [`ViewerError::NoAdapter`] when there is none, [`ViewerError::Gpu`] when the
    /// device cannot be created.
    pub fn new() -> Result<Self, ViewerError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle().with_env());
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            apply_limit_buckets: false,
        }))
        .map_err(|e| ViewerError::NoAdapter(e.to_string()))?;
        let adapter_info = adapter.get_info();
        let limits = wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits());
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("mannequin headless device"),
            required_features: wgpu::Features::empty(),
            required_limits: limits,
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| ViewerError::Gpu(format!("cannot create a device: {e}")))?;
        let renderer = SceneRenderer::new(&device, supported_sample_count(&adapter));
        Ok(HeadlessRenderer {
            device,
            queue,
            adapter_info,
            renderer,
        })
    }

    /// The adapter in use.
    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.adapter_info
    }

    /// The adapter in one line, e.g. `llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan, Cpu)`.
    pub fn adapter_description(&self) -> String {
        describe_adapter(&self.adapter_info)
    }

    /// Multisample count in use.
    pub fn sample_count(&self) -> u32 {
        self.renderer.sample_count()
    }

    /// Renders a frame scene and reads it back as an sRGB RGBA image.
    ///
    /// Errors: a side of 0 or over [`MAX_IMAGE_SIDE`] (or the device's texture limit), or a
    /// GPU failure.
    pub fn render(
        &mut self,
        scene: &FrameScene,
        camera: &OrbitCamera,
        width: u32,
        height: u32,
    ) -> Result<RgbaImage, ViewerError> {
        check_size(width, height)?;
        let device_max = self.device.limits().max_texture_dimension_2d;
        if width > device_max || height > device_max {
            return Err(ViewerError::ImageSize {
                width,
                height,
                max: device_max.min(MAX_IMAGE_SIDE),
            });
        }
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("mannequin headless frame"),
            });
        self.renderer.render(
            &self.device,
            &self.queue,
            &mut encoder,
            scene,
            camera,
            [width, height],
        );
        let texture = self
            .renderer
            .color_texture()
            .ok_or_else(|| ViewerError::Gpu("no colour texture after rendering".into()))?;
        let bytes_per_pixel = COLOR_FORMAT
            .block_copy_size(None)
            .ok_or_else(|| ViewerError::Gpu("colour format has no block size".into()))?;
        let unpadded = width * bytes_per_pixel;
        let padded = unpadded.next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("mannequin readback"),
            size: padded as u64 * height as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded),
                    rows_per_image: Some(height),
                },
            },
            wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
        );
        self.queue.submit(Some(encoder.finish()));
        let slice = buffer.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| ViewerError::Gpu(format!("waiting for the frame: {e}")))?;
        rx.recv()
            .map_err(|e| ViewerError::Gpu(format!("readback lost: {e}")))?
            .map_err(|e| ViewerError::Gpu(format!("cannot map the readback buffer: {e}")))?;
        let mut pixels = Vec::with_capacity((unpadded * height) as usize);
        {
            let view = slice
                .get_mapped_range()
                .map_err(|e| ViewerError::Gpu(format!("cannot read the readback buffer: {e}")))?;
            for row in view.chunks_exact(padded as usize) {
                pixels.extend_from_slice(&row[..unpadded as usize]);
            }
        }
        buffer.unmap();
        RgbaImage::from_raw(width, height, pixels)
            .ok_or_else(|| ViewerError::Image("readback has the wrong size".into()))
    }

    /// Renders a scene file's world: extraction with the scene's display options, the
    /// scene's camera or one that frames the avatar.
    pub fn render_scene(
        &mut self,
        scene: &Scene,
        width: u32,
        height: u32,
    ) -> Result<RgbaImage, ViewerError> {
        self.render_scene_posed(scene, width, height, false)
            .map(|(img, _)| img)
    }

    /// Renders `scene` with its posture solved first when `solve` is set (the cold solve
    /// every face shares, [`Session::solve_cold`]); returns the image and the solve's
    /// summary, if a solve ran.
    pub fn render_scene_posed(
        &mut self,
        scene: &Scene,
        width: u32,
        height: u32,
        solve: bool,
    ) -> Result<(RgbaImage, Option<SolveSummary>), ViewerError> {
        let mut session = Session::from_scene(scene)?;
        let summary = if solve {
            Some(session.solve_cold()?.summary)
        } else {
            None
        };
        let image = self.render_session(&session, scene, width, height)?;
        Ok((image, summary))
    }

    /// Renders a session with `scene`'s display options and camera (or one framing the
    /// avatar).
    pub fn render_session(
        &mut self,
        session: &Session,
        scene: &Scene,
        width: u32,
        height: u32,
    ) -> Result<RgbaImage, ViewerError> {
        check_size(width, height)?;
        let frame = extract(session, &scene.display, Highlight::default());
        let camera = scene_camera(scene, session, width as f32 / height as f32);
        self.render(&frame, &camera, width, height)
    }
}

/// The camera a scene asks for, or the default view direction framing the avatar.
pub fn scene_camera(scene: &Scene, world: &Session, aspect: f32) -> OrbitCamera {
    match scene.camera {
        Some(c) => c,
        None => default_camera(world, aspect),
    }
}

/// The default view direction (front right, slightly from above) framing the avatar.
pub fn default_camera(world: &Session, aspect: f32) -> OrbitCamera {
    let mut c = OrbitCamera::default();
    let (center, radius) = world.avatar_bounds();
    c.frame(center, radius, aspect);
    c
}

fn check_size(width: u32, height: u32) -> Result<(), ViewerError> {
    if width == 0 || height == 0 || width > MAX_IMAGE_SIDE || height > MAX_IMAGE_SIDE {
        return Err(ViewerError::ImageSize {
            width,
            height,
            max: MAX_IMAGE_SIDE,
        });
    }
    Ok(())
}

/// An adapter in one line: name, driver, backend and device type.
pub fn describe_adapter(info: &wgpu::AdapterInfo) -> String {
    let driver = if info.driver_info.is_empty() {
        String::new()
    } else {
        format!(" ({})", info.driver_info)
    };
    format!(
        "{}{} ({:?}, {:?})",
        info.name, driver, info.backend, info.device_type
    )
}

/// Encodes an image as PNG bytes.
pub fn encode_png(image: &RgbaImage) -> Result<Vec<u8>, ViewerError> {
    let mut bytes = Vec::new();
    image
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .map_err(|e| ViewerError::Image(e.to_string()))?;
    Ok(bytes)
}

/// A rendered PNG, the adapter that drew it and the posture it shows.
#[derive(Debug, Clone)]
pub struct RenderedPng {
    /// PNG file bytes.
    pub png: Vec<u8>,
    /// [`describe_adapter`] of the adapter used.
    pub adapter: String,
    /// The posture solve before rendering, if one ran.
    pub solve: Option<SolveSummary>,
    /// The posture drawn, by DOF name (rad; m for the root's translations).
    pub posture: BTreeMap<String, f64>,
    /// Its static torques, by DOF name (N m; N for the root's translations), the body
    /// standing on its pinned feet.
    pub static_torques: BTreeMap<String, f64>,
}

/// Renders a scene offscreen to PNG bytes (what `mannequin render` does).
pub fn render_scene_png(
    scene: &Scene,
    width: u32,
    height: u32,
) -> Result<RenderedPng, ViewerError> {
    render_scene_png_posed(scene, width, height, false)
}

/// [`render_scene_png`] with the posture solved first when `solve` is set (see
/// [`HeadlessRenderer::render_scene_posed`]); the PNG carries the solve's summary.
pub fn render_scene_png_posed(
    scene: &Scene,
    width: u32,
    height: u32,
    solve: bool,
) -> Result<RenderedPng, ViewerError> {
    render_scene_png_with(scene, None, width, height, solve)
}

/// Renders a scene offscreen with an OBJ human mesh as the avatar (what
/// `mannequin render SCENE --avatar FILE.obj` does), its posture solved first when `solve` is
/// set (as [`render_scene_png_posed`]).
pub fn render_scene_png_with_avatar(
    scene: &Scene,
    avatar: &std::path::Path,
    width: u32,
    height: u32,
    solve: bool,
) -> Result<RenderedPng, ViewerError> {
    render_scene_png_with(scene, Some(avatar), width, height, solve)
}

fn render_scene_png_with(
    scene: &Scene,
    avatar: Option<&std::path::Path>,
    width: u32,
    height: u32,
    solve: bool,
) -> Result<RenderedPng, ViewerError> {
    check_size(width, height)?;
    scene.validate()?;
    let mut session = Session::from_scene(scene)?;
    if let Some(a) = avatar {
        let human = stage::obj_avatar::load_obj_human(a)?;
        session.set_obj_avatar(&human)?;
    }
    let solve = if solve {
        Some(session.solve_cold()?.summary)
    } else {
        None
    };
    let mut r = HeadlessRenderer::new()?;
    let image = r.render_session(&session, scene, width, height)?;
    let by_name = |v: &[f64]| {
        session
            .model
            .dof_names
            .iter()
            .cloned()
            .zip(v.iter().copied())
            .collect()
    };
    Ok(RenderedPng {
        png: encode_png(&image)?,
        adapter: r.adapter_description(),
        solve,
        posture: by_name(&session.q),
        static_torques: by_name(&session.analyses.torques),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn image_sizes_are_checked_before_any_gpu_work() {
        let s = Scene::default_scene();
        assert!(matches!(
            render_scene_png(&s, 0, 10),
            Err(ViewerError::ImageSize { .. })
        ));
        assert!(matches!(
            render_scene_png(&s, 10, MAX_IMAGE_SIDE + 1),
            Err(ViewerError::ImageSize { .. })
        ));
    }

    #[test]
    fn png_encoding_round_trips() {
        let img = RgbaImage::from_pixel(3, 2, image::Rgba([1, 2, 3, 255]));
        let png = encode_png(&img).unwrap();
        let back = image::load_from_memory(&png).unwrap().to_rgba8();
        assert_eq!(back, img);
    }
}
