//! The wgpu renderer of a [`FrameScene`]: the same code draws the app's viewport (through an
//! egui paint callback), egui_kittest frames and the CLI's offscreen PNGs.
//!
//! It renders into textures it owns — multisampled colour and depth, resolved into an
//! `Rgba8Unorm` texture whose bytes are the sRGB image — because egui's own render pass has
//! no depth buffer. The app then copies that texture into egui's pass with a [`Blitter`];
//! the headless renderer reads it back.
//!
//! Passes per frame: a depth-only shadow map of the shadow casters (directional light,
//! orthographic, fitted to the casters' bounding sphere); then the main pass: opaque lit
//! triangles, grid lines, x-ray triangles (faint where hidden, full where visible) and x-ray
//! lines.

pub mod blit;

pub use blit::Blitter;

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3};

use crate::extract::{FrameScene, LineVertex, MeshVertex};
use stage::camera::OrbitCamera;

/// Format of the resolved colour texture (sRGB-encoded bytes, no hardware conversion).
pub const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// Format of the depth buffer and the shadow map.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Side of the square shadow map (texels).
pub const SHADOW_MAP_SIZE: u32 = 1024;

/// The largest multisample count (4 or 1) that the adapter supports for the colour and depth
/// formats.
pub fn supported_sample_count(adapter: &wgpu::Adapter) -> u32 {
    let ok = |f: wgpu::TextureFormat| {
        adapter
            .get_texture_format_features(f)
            .flags
            .sample_count_supported(4)
    };
    if ok(COLOR_FORMAT) && ok(DEPTH_FORMAT) {
        4
    } else {
        1
    }
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct Globals {
    view_proj: [[f32; 4]; 4],
    light_view_proj: [[f32; 4]; 4],
    camera_pos: [f32; 4],
    light_dir: [f32; 4],
    sky: [f32; 4],
    ground: [f32; 4],
    shadow: [f32; 4],
}

/// A GPU buffer that grows (never shrinks) to fit what is written into it.
struct GrowBuffer {
    buffer: wgpu::Buffer,
    capacity: u64,
    usage: wgpu::BufferUsages,
    label: &'static str,
}

impl GrowBuffer {
    fn new(device: &wgpu::Device, label: &'static str, usage: wgpu::BufferUsages) -> Self {
        let capacity = 4096;
        GrowBuffer {
            buffer: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: capacity,
                usage: usage | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            capacity,
            usage,
            label,
        }
    }

    fn write(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, bytes: &[u8]) {
        let needed = (bytes.len() as u64).next_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT);
        if needed > self.capacity {
            self.capacity = needed.next_power_of_two();
            self.buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size: self.capacity,
                usage: self.usage | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
        }
        if bytes.is_empty() {
            return;
        }
        if (bytes.len() as u64).is_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT) {
            queue.write_buffer(&self.buffer, 0, bytes);
        } else {
            let mut padded = bytes.to_vec();
            padded.resize(needed as usize, 0);
            queue.write_buffer(&self.buffer, 0, &padded);
        }
    }
}

/// The offscreen textures of one viewport size.
struct Target {
    size: [u32; 2],
    msaa_color: Option<wgpu::TextureView>,
    depth: wgpu::TextureView,
    resolve: wgpu::Texture,
    resolve_view: wgpu::TextureView,
}

/// Pipelines, buffers and offscreen targets; see the module docs.
pub struct SceneRenderer {
    sample_count: u32,
    globals: wgpu::Buffer,
    main_bind_group: wgpu::BindGroup,
    shadow_bind_group: wgpu::BindGroup,
    shadow_view: wgpu::TextureView,
    mesh_pipeline: wgpu::RenderPipeline,
    shadow_pipeline: wgpu::RenderPipeline,
    line_pipeline: wgpu::RenderPipeline,
    xray_hidden_pipeline: wgpu::RenderPipeline,
    xray_pipeline: wgpu::RenderPipeline,
    xray_line_pipeline: wgpu::RenderPipeline,
    opaque_vertices: GrowBuffer,
    opaque_indices: GrowBuffer,
    xray_vertices: GrowBuffer,
    xray_indices: GrowBuffer,
    lines: GrowBuffer,
    xray_lines: GrowBuffer,
    target: Option<Target>,
    generation: u64,
}

const MESH_ATTRIBUTES: [wgpu::VertexAttribute; 3] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Unorm8x4];
const LINE_ATTRIBUTES: [wgpu::VertexAttribute; 2] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Unorm8x4];

fn mesh_layout() -> wgpu::VertexBufferLayout<'static> {
    wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<MeshVertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &MESH_ATTRIBUTES,
    }
}

fn line_layout() -> wgpu::VertexBufferLayout<'static> {
    wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<LineVertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &LINE_ATTRIBUTES,
    }
}

/// A WGSL module of `body` with the shared colour functions (`color.wgsl`) prepended.
pub(crate) fn shader_module(device: &wgpu::Device, label: &str, body: &str) -> wgpu::ShaderModule {
    let source = format!("{}\n{body}", include_str!("color.wgsl"));
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    })
}

/// Linear value of an sRGB byte.
fn srgb_to_linear(c: u8) -> f32 {
    let x = c as f32 / 255.0;
    if x <= 0.04045 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

impl SceneRenderer {
    /// Creates the pipelines; `sample_count` is 1 or 4 (see [`supported_sample_count`]).
    pub fn new(device: &wgpu::Device, sample_count: u32) -> Self {
        let sample_count = if sample_count >= 4 { 4 } else { 1 };
        let module = shader_module(device, "mannequin scene shader", include_str!("scene.wgsl"));
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("mannequin globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let uniform_entry = wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let main_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("mannequin main bind group layout"),
            entries: &[
                uniform_entry,
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
                    count: None,
                },
            ],
        });
        let shadow_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("mannequin shadow bind group layout"),
            entries: &[uniform_entry],
        });
        let shadow_texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("mannequin shadow map"),
            size: wgpu::Extent3d {
                width: SHADOW_MAP_SIZE,
                height: SHADOW_MAP_SIZE,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let shadow_view = shadow_texture.create_view(&wgpu::TextureViewDescriptor::default());
        let shadow_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("mannequin shadow sampler"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            compare: Some(wgpu::CompareFunction::LessEqual),
            ..Default::default()
        });
        let main_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("mannequin main bind group"),
            layout: &main_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: globals.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&shadow_view),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::Sampler(&shadow_sampler),
                },
            ],
        });
        let shadow_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("mannequin shadow bind group"),
            layout: &shadow_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: globals.as_entire_binding(),
            }],
        });
        let main_pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("mannequin main pipeline layout"),
            bind_group_layouts: &[Some(&main_layout)],
            immediate_size: 0,
        });
        let shadow_pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("mannequin shadow pipeline layout"),
            bind_group_layouts: &[Some(&shadow_layout)],
            immediate_size: 0,
        });

        let multisample = wgpu::MultisampleState {
            count: sample_count,
            mask: !0,
            alpha_to_coverage_enabled: false,
        };
        let depth = |write: bool, compare: wgpu::CompareFunction| wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(write),
            depth_compare: Some(compare),
            stencil: wgpu::StencilState::default(),
            bias: wgpu::DepthBiasState::default(),
        };
        let color_target = |blend: Option<wgpu::BlendState>| {
            [Some(wgpu::ColorTargetState {
                format: COLOR_FORMAT,
                blend,
                write_mask: wgpu::ColorWrites::ALL,
            })]
        };
        let opaque_targets = color_target(None);
        let blend_targets = color_target(Some(wgpu::BlendState::ALPHA_BLENDING));
        let triangles = wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::TriangleList,
            cull_mode: Some(wgpu::Face::Back),
            ..Default::default()
        };
        let lines = wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::LineList,
            ..Default::default()
        };
        let mesh_buffers = [Some(mesh_layout())];
        let line_buffers = [Some(line_layout())];
        let pipeline = |label: &str,
                        vs: &str,
                        fs: &str,
                        buffers: &[Option<wgpu::VertexBufferLayout<'_>>],
                        primitive: wgpu::PrimitiveState,
                        depth_state: wgpu::DepthStencilState,
                        targets: &[Option<wgpu::ColorTargetState>]| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&main_pl),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers,
                },
                primitive,
                depth_stencil: Some(depth_state),
                multisample,
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets,
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        use wgpu::CompareFunction as C;
        let mesh_pipeline = pipeline(
            "mannequin mesh",
            "vs_mesh",
            "fs_mesh",
            &mesh_buffers,
            triangles,
            depth(true, C::Less),
            &opaque_targets,
        );
        let line_pipeline = pipeline(
            "mannequin lines",
            "vs_line",
            "fs_line",
            &line_buffers,
            lines,
            depth(false, C::LessEqual),
            &blend_targets,
        );
        let xray_hidden_pipeline = pipeline(
            "mannequin x-ray hidden",
            "vs_mesh",
            "fs_xray_hidden",
            &mesh_buffers,
            triangles,
            depth(false, C::Greater),
            &blend_targets,
        );
        let xray_pipeline = pipeline(
            "mannequin x-ray",
            "vs_mesh",
            "fs_xray",
            &mesh_buffers,
            triangles,
            depth(false, C::LessEqual),
            &blend_targets,
        );
        let xray_line_pipeline = pipeline(
            "mannequin x-ray lines",
            "vs_line",
            "fs_line",
            &line_buffers,
            lines,
            depth(false, C::Always),
            &blend_targets,
        );
        let shadow_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("mannequin shadow"),
            layout: Some(&shadow_pl),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_shadow"),
                compilation_options: Default::default(),
                buffers: &mesh_buffers,
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                bias: wgpu::DepthBiasState {
                    constant: 2,
                    slope_scale: 2.0,
                    clamp: 0.0,
                },
                ..depth(true, C::LessEqual)
            }),
            multisample: wgpu::MultisampleState::default(),
            fragment: None,
            multiview_mask: None,
            cache: None,
        });
        let vb = wgpu::BufferUsages::VERTEX;
        let ib = wgpu::BufferUsages::INDEX;
        SceneRenderer {
            sample_count,
            globals,
            main_bind_group,
            shadow_bind_group,
            shadow_view,
            mesh_pipeline,
            shadow_pipeline,
            line_pipeline,
            xray_hidden_pipeline,
            xray_pipeline,
            xray_line_pipeline,
            opaque_vertices: GrowBuffer::new(device, "mannequin opaque vertices", vb),
            opaque_indices: GrowBuffer::new(device, "mannequin opaque indices", ib),
            xray_vertices: GrowBuffer::new(device, "mannequin x-ray vertices", vb),
            xray_indices: GrowBuffer::new(device, "mannequin x-ray indices", ib),
            lines: GrowBuffer::new(device, "mannequin lines", vb),
            xray_lines: GrowBuffer::new(device, "mannequin x-ray lines", vb),
            target: None,
            generation: 0,
        }
    }

    /// Multisample count of the main pass.
    pub fn sample_count(&self) -> u32 {
        self.sample_count
    }

    /// Bumped whenever the resolved colour texture is recreated (so users of
    /// [`SceneRenderer::color_view`] know to rebind it).
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// The resolved colour texture of the last frame, if one was rendered.
    pub fn color_texture(&self) -> Option<&wgpu::Texture> {
        self.target.as_ref().map(|t| &t.resolve)
    }

    /// A view of the resolved colour texture of the last frame.
    pub fn color_view(&self) -> Option<&wgpu::TextureView> {
        self.target.as_ref().map(|t| &t.resolve_view)
    }

    fn ensure_target(&mut self, device: &wgpu::Device, size: [u32; 2]) {
        if self.target.as_ref().is_some_and(|t| t.size == size) {
            return;
        }
        let extent = wgpu::Extent3d {
            width: size[0],
            height: size[1],
            depth_or_array_layers: 1,
        };
        let texture = |label: &str, format, samples, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: extent,
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let attach = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let resolve = texture(
            "mannequin colour",
            COLOR_FORMAT,
            1,
            attach | wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_SRC,
        );
        let msaa_color = (self.sample_count > 1).then(|| {
            texture(
                "mannequin colour (multisampled)",
                COLOR_FORMAT,
                self.sample_count,
                attach,
            )
            .create_view(&wgpu::TextureViewDescriptor::default())
        });
        let depth = texture("mannequin depth", DEPTH_FORMAT, self.sample_count, attach)
            .create_view(&wgpu::TextureViewDescriptor::default());
        let resolve_view = resolve.create_view(&wgpu::TextureViewDescriptor::default());
        self.target = Some(Target {
            size,
            msaa_color,
            depth,
            resolve,
            resolve_view,
        });
        self.generation += 1;
    }

    /// Records the frame's passes into `encoder`, drawing `scene` seen by `camera` into the
    /// renderer's own `size` (pixels; each side clamped to 1..=the device's texture limit)
    /// colour texture.
    pub fn render(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        scene: &FrameScene,
        camera: &OrbitCamera,
        size: [u32; 2],
    ) {
        // Within the device's texture limit (a huge window is drawn scaled, not refused).
        let max = device.limits().max_texture_dimension_2d.max(1);
        let size = [size[0].clamp(1, max), size[1].clamp(1, max)];
        self.ensure_target(device, size);
        let aspect = size[0] as f32 / size[1] as f32;

        // Light: orthographic, fitted to the casters' bounding sphere.
        let (center, radius) = scene.caster_bounds;
        let radius = radius.max(0.1);
        let l = scene.light.direction_to_light.normalize_or(Vec3::Z);
        let up = if l.cross(Vec3::Z).length_squared() < 1e-6 {
            Vec3::X
        } else {
            Vec3::Z
        };
        let light_view =
            glam::camera::rh::view::look_at_mat4(center + l * (2.0 * radius), center, up);
        let light_proj = glam::camera::rh::proj::directx::orthographic(
            -radius,
            radius,
            -radius,
            radius,
            0.01,
            4.0 * radius,
        );
        let light_view_proj: Mat4 = light_proj * light_view;
        let lin = |c: [u8; 4]| {
            [
                srgb_to_linear(c[0]),
                srgb_to_linear(c[1]),
                srgb_to_linear(c[2]),
                1.0,
            ]
        };
        let globals = Globals {
            view_proj: camera.view_projection(aspect).to_cols_array_2d(),
            light_view_proj: light_view_proj.to_cols_array_2d(),
            camera_pos: camera.eye().extend(1.0).to_array(),
            light_dir: l
                .extend(if scene.light.shadows { 1.0 } else { 0.0 })
                .to_array(),
            sky: {
                let s = lin([150, 162, 186, 255]);
                [s[0] * 0.55, s[1] * 0.55, s[2] * 0.55, 1.0]
            },
            ground: {
                let g = lin([120, 110, 100, 255]);
                [g[0] * 0.35, g[1] * 0.35, g[2] * 0.35, 1.0]
            },
            shadow: [1.0 / SHADOW_MAP_SIZE as f32, 0.0015, 0.01, 0.0],
        };
        queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
        self.opaque_vertices
            .write(device, queue, bytemuck::cast_slice(&scene.opaque.vertices));
        self.opaque_indices
            .write(device, queue, bytemuck::cast_slice(&scene.opaque.indices));
        self.xray_vertices
            .write(device, queue, bytemuck::cast_slice(&scene.xray.vertices));
        self.xray_indices
            .write(device, queue, bytemuck::cast_slice(&scene.xray.indices));
        self.lines
            .write(device, queue, bytemuck::cast_slice(&scene.lines));
        self.xray_lines
            .write(device, queue, bytemuck::cast_slice(&scene.xray_lines));

        let casters = scene
            .shadow_caster_indices
            .min(scene.opaque.indices.len() as u32);
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("mannequin shadow pass"),
                color_attachments: &[],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.shadow_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            if scene.light.shadows && casters > 0 {
                pass.set_pipeline(&self.shadow_pipeline);
                pass.set_bind_group(0, &self.shadow_bind_group, &[]);
                pass.set_vertex_buffer(0, self.opaque_vertices.buffer.slice(..));
                pass.set_index_buffer(
                    self.opaque_indices.buffer.slice(..),
                    wgpu::IndexFormat::Uint32,
                );
                pass.draw_indexed(0..casters, 0, 0..1);
            }
        }

        let Some(target) = self.target.as_ref() else {
            return;
        };
        let bg = scene.background;
        let clear = wgpu::Color {
            r: bg[0] as f64 / 255.0,
            g: bg[1] as f64 / 255.0,
            b: bg[2] as f64 / 255.0,
            a: 1.0,
        };
        let (view, resolve_target) = match &target.msaa_color {
            Some(msaa) => (msaa, Some(&target.resolve_view)),
            None => (&target.resolve_view, None),
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("mannequin main pass"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(clear),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &target.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &self.main_bind_group, &[]);
        if !scene.opaque.indices.is_empty() {
            pass.set_pipeline(&self.mesh_pipeline);
            pass.set_vertex_buffer(0, self.opaque_vertices.buffer.slice(..));
            pass.set_index_buffer(
                self.opaque_indices.buffer.slice(..),
                wgpu::IndexFormat::Uint32,
            );
            pass.draw_indexed(0..scene.opaque.indices.len() as u32, 0, 0..1);
        }
        if !scene.lines.is_empty() {
            pass.set_pipeline(&self.line_pipeline);
            pass.set_vertex_buffer(0, self.lines.buffer.slice(..));
            pass.draw(0..scene.lines.len() as u32, 0..1);
        }
        if !scene.xray.indices.is_empty() {
            pass.set_vertex_buffer(0, self.xray_vertices.buffer.slice(..));
            pass.set_index_buffer(
                self.xray_indices.buffer.slice(..),
                wgpu::IndexFormat::Uint32,
            );
            let n = scene.xray.indices.len() as u32;
            pass.set_pipeline(&self.xray_hidden_pipeline);
            pass.draw_indexed(0..n, 0, 0..1);
            pass.set_pipeline(&self.xray_pipeline);
            pass.draw_indexed(0..n, 0, 0..1);
        }
        if !scene.xray_lines.is_empty() {
            pass.set_pipeline(&self.xray_line_pipeline);
            pass.set_vertex_buffer(0, self.xray_lines.buffer.slice(..));
            pass.draw(0..scene.xray_lines.len() as u32, 0..1);
        }
    }
}
