//! The wgpu resources of the 3D view and the egui paint callback that uses them.
//!
//! Owns [`GpuScene`] (pipelines, one vertex buffer per point chunk, the line buffer, the camera
//! uniform, the offscreen colour + depth target) and [`SceneCallback`]. `prepare` uploads only
//! what changed (the new tail of each chunk, the lines when their version changed, the camera
//! when it moved) and draws into the offscreen target; `paint` blits the target into egui's
//! pass (which has no depth buffer and one sample: the egui defaults the app keeps).

use std::sync::{Arc, RwLock};

use eframe::egui_wgpu::{self, wgpu};

use super::{CHUNK_POINTS, GpuPoint, LineVertex, OrbitCamera, PointChunks, UploadCounter};

const OFFSCREEN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
const POINT_BYTES: u64 = std::mem::size_of::<GpuPoint>() as u64;
const LINE_BYTES: u64 = std::mem::size_of::<LineVertex>() as u64;

/// What one frame of the 3D view draws.
#[derive(Clone)]
pub struct SceneFrame {
    pub camera: OrbitCamera,
    /// The view's size in physical pixels.
    pub size_px: [u32; 2],
    pub point_size_px: f32,
    pub color_mode: ColorMode,
    /// The value at the low and high end of the colour map (metres or intensity).
    pub color_range: [f32; 2],
    /// For [`ColorMode::Object`]: the objects whose points take their colour (at most
    /// [`MAX_OBJECTS`]; points in none of them are grey).
    pub objects: Vec<ObjectBox>,
    /// Background, linear RGBA 0..1.
    pub clear_color: [f32; 4],
    pub points: Arc<RwLock<PointChunks>>,
    /// Draw only the first this many points (a recording's map at the timeline's cursor: the
    /// map only grows, so the map at any time is a prefix); None: all.
    pub visible_points: Option<usize>,
    pub lines: Arc<Vec<LineVertex>>,
    /// Changes whenever `lines` does: the lines are uploaded again only then.
    pub lines_version: u64,
}

/// How map points are coloured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColorMode {
    /// Turbo by height (z).
    Height,
    /// Turbo by intensity.
    Intensity,
    /// The colour of the object box a point lies in; grey, shaded by height, elsewhere.
    Object,
}

/// Most objects [`ColorMode::Object`] tells apart (the uniform's fixed array).
pub const MAX_OBJECTS: usize = 64;

/// An upright box on the map: an oriented footprint from `bottom_m` to `top_m` (world z), and
/// the linear RGB its points take.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectBox {
    pub center_m: [f32; 2],
    pub yaw_rad: f32,
    pub half_extent_m: [f32; 2],
    pub bottom_m: f32,
    pub top_m: f32,
    pub rgb: [f32; 3],
}

/// Everything the shaders read of one frame: the camera, the colour settings and the object
/// boxes (two vec4 each: centre, cos and sin of the yaw; half extents, bottom, top; then one
/// colour each).
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct CameraUniform {
    clip_from_world: [[f32; 4]; 4],
    params: [f32; 4],
    viewport: [f32; 4],
    objects: [[f32; 4]; 2 * MAX_OBJECTS],
    object_colors: [[f32; 4]; MAX_OBJECTS],
}

struct GpuChunk {
    buffer: wgpu::Buffer,
    uploaded: u32,
}

struct Target {
    size_px: [u32; 2],
    color_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    blit_bind_group: wgpu::BindGroup,
}

/// The GPU side of the 3D view; lives in egui_wgpu's callback resources.
pub struct GpuScene {
    point_pipeline: wgpu::RenderPipeline,
    line_pipeline: wgpu::RenderPipeline,
    blit_pipeline: wgpu::RenderPipeline,
    blit_layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    camera_buffer: wgpu::Buffer,
    camera_bind_group: wgpu::BindGroup,
    last_camera: Option<CameraUniform>,
    chunks: Vec<GpuChunk>,
    generation: u64,
    line_buffer: Option<wgpu::Buffer>,
    line_capacity: u64,
    line_count: u32,
    lines_version: Option<u64>,
    target: Option<Target>,
    counter: Arc<UploadCounter>,
}

impl GpuScene {
    /// Pipelines for a pass of `target_format` (egui's), counting uploads in `counter`.
    pub fn new(
        device: &wgpu::Device,
        target_format: wgpu::TextureFormat,
        counter: Arc<UploadCounter>,
    ) -> Self {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("sitescan scene"),
            source: wgpu::ShaderSource::Wgsl(include_str!("scene.wgsl").into()),
        });
        let camera_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sitescan camera"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let camera_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sitescan camera"),
            size: std::mem::size_of::<CameraUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let camera_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sitescan camera"),
            layout: &camera_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: camera_buffer.as_entire_binding(),
            }],
        });
        let scene_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("sitescan scene"),
            bind_group_layouts: &[Some(&camera_layout)],
            immediate_size: 0,
        });
        let depth = Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: wgpu::StencilState::default(),
            bias: wgpu::DepthBiasState::default(),
        });
        let color_target = [Some(wgpu::ColorTargetState {
            format: OFFSCREEN_FORMAT,
            blend: None,
            write_mask: wgpu::ColorWrites::ALL,
        })];
        let point_attributes = wgpu::vertex_attr_array![0 => Float32x4];
        let point_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("sitescan points"),
            layout: Some(&scene_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_point"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: POINT_BYTES,
                    step_mode: wgpu::VertexStepMode::Instance,
                    attributes: &point_attributes,
                })],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: depth.clone(),
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_color"),
                compilation_options: Default::default(),
                targets: &color_target,
            }),
            multiview_mask: None,
            cache: None,
        });
        let line_attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x4];
        let line_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("sitescan lines"),
            layout: Some(&scene_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_line"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: LINE_BYTES,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &line_attributes,
                })],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::LineList,
                ..Default::default()
            },
            // Lines are drawn over the points they run through (depth tested, a small bias).
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(false),
                depth_compare: Some(wgpu::CompareFunction::LessEqual),
                stencil: wgpu::StencilState::default(),
                bias: wgpu::DepthBiasState::default(),
            }),
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_color"),
                compilation_options: Default::default(),
                targets: &color_target,
            }),
            multiview_mask: None,
            cache: None,
        });
        let blit_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sitescan blit"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let blit_pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("sitescan blit"),
            bind_group_layouts: &[Some(&blit_layout)],
            immediate_size: 0,
        });
        let blit_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("sitescan blit"),
            layout: Some(&blit_pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_blit"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_blit"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: target_format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("sitescan blit"),
            mag_filter: wgpu::FilterMode::Nearest,
            min_filter: wgpu::FilterMode::Nearest,
            ..Default::default()
        });
        Self {
            point_pipeline,
            line_pipeline,
            blit_pipeline,
            blit_layout,
            sampler,
            camera_buffer,
            camera_bind_group,
            last_camera: None,
            chunks: Vec::new(),
            generation: 0,
            line_buffer: None,
            line_capacity: 0,
            line_count: 0,
            lines_version: None,
            target: None,
            counter,
        }
    }

    /// Installs a scene into an egui_wgpu render state (once, at start-up).
    pub fn install(render_state: &egui_wgpu::RenderState, counter: Arc<UploadCounter>) {
        let scene = GpuScene::new(&render_state.device, render_state.target_format, counter);
        render_state
            .renderer
            .write()
            .callback_resources
            .insert(scene);
    }

    /// Points on the GPU.
    pub fn points_uploaded(&self) -> usize {
        self.chunks.iter().map(|c| c.uploaded as usize).sum()
    }

    /// Uploads the points the GPU does not hold yet: per chunk, its new tail.
    fn sync_points(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, store: &PointChunks) {
        if store.generation() != self.generation {
            self.chunks.clear();
            self.generation = store.generation();
        }
        for (i, points) in store.chunks().iter().enumerate() {
            if i == self.chunks.len() {
                self.chunks.push(GpuChunk {
                    buffer: device.create_buffer(&wgpu::BufferDescriptor {
                        label: Some("sitescan map chunk"),
                        size: CHUNK_POINTS as u64 * POINT_BYTES,
                        usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                        mapped_at_creation: false,
                    }),
                    uploaded: 0,
                });
            }
            let gpu = &mut self.chunks[i];
            let have = gpu.uploaded as usize;
            if points.len() > have {
                let bytes: &[u8] = bytemuck::cast_slice(&points[have..]);
                queue.write_buffer(&gpu.buffer, have as u64 * POINT_BYTES, bytes);
                self.counter.add_points(bytes.len() as u64);
                gpu.uploaded = points.len() as u32;
            }
        }
    }

    fn sync_lines(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, frame: &SceneFrame) {
        if self.lines_version == Some(frame.lines_version) {
            return;
        }
        self.lines_version = Some(frame.lines_version);
        self.line_count = frame.lines.len() as u32;
        if frame.lines.is_empty() {
            return;
        }
        let bytes: &[u8] = bytemuck::cast_slice(frame.lines.as_slice());
        if self.line_buffer.is_none() || (bytes.len() as u64) > self.line_capacity {
            let capacity = (bytes.len() as u64).next_power_of_two().max(4096);
            self.line_buffer = Some(device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("sitescan lines"),
                size: capacity,
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
            self.line_capacity = capacity;
        }
        if let Some(buffer) = &self.line_buffer {
            queue.write_buffer(buffer, 0, bytes);
            self.counter.add_lines(bytes.len() as u64);
        }
    }

    fn sync_camera(&mut self, queue: &wgpu::Queue, frame: &SceneFrame) {
        let [w, h] = frame.size_px;
        let m = frame.camera.clip_from_world(w as f32 / h.max(1) as f32);
        let mut clip_from_world = [[0.0; 4]; 4];
        for (c, column) in clip_from_world.iter_mut().enumerate() {
            for (r, v) in column.iter_mut().enumerate() {
                *v = m[(r, c)];
            }
        }
        let mut objects = [[0.0; 4]; 2 * MAX_OBJECTS];
        let mut object_colors = [[0.0; 4]; MAX_OBJECTS];
        let shown = frame.objects.len().min(MAX_OBJECTS);
        for (k, o) in frame.objects.iter().take(MAX_OBJECTS).enumerate() {
            let (sin, cos) = o.yaw_rad.sin_cos();
            objects[2 * k] = [o.center_m[0], o.center_m[1], cos, sin];
            objects[2 * k + 1] = [o.half_extent_m[0], o.half_extent_m[1], o.bottom_m, o.top_m];
            object_colors[k] = [o.rgb[0], o.rgb[1], o.rgb[2], 1.0];
        }
        let mode = match frame.color_mode {
            ColorMode::Height => 0.0,
            ColorMode::Intensity => 1.0,
            ColorMode::Object => 2.0,
        };
        let uniform = CameraUniform {
            clip_from_world,
            params: [
                frame.point_size_px,
                mode,
                frame.color_range[0],
                frame.color_range[1],
            ],
            viewport: [w as f32, h as f32, shown as f32, 0.0],
            objects,
            object_colors,
        };
        if self.last_camera != Some(uniform) {
            queue.write_buffer(&self.camera_buffer, 0, bytemuck::bytes_of(&uniform));
            self.counter
                .add_uniforms(std::mem::size_of::<CameraUniform>() as u64);
            self.last_camera = Some(uniform);
        }
    }

    fn ensure_target(&mut self, device: &wgpu::Device, size_px: [u32; 2]) {
        if self.target.as_ref().is_some_and(|t| t.size_px == size_px) {
            return;
        }
        let extent = wgpu::Extent3d {
            width: size_px[0],
            height: size_px[1],
            depth_or_array_layers: 1,
        };
        let texture = |label, format, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: extent,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let color = texture(
            "sitescan 3D colour",
            OFFSCREEN_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let depth = texture(
            "sitescan 3D depth",
            DEPTH_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let color_view = color.create_view(&wgpu::TextureViewDescriptor::default());
        let depth_view = depth.create_view(&wgpu::TextureViewDescriptor::default());
        let blit_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sitescan blit"),
            layout: &self.blit_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&color_view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&self.sampler),
                },
            ],
        });
        self.target = Some(Target {
            size_px,
            color_view,
            depth_view,
            blit_bind_group,
        });
    }

    fn draw(&self, encoder: &mut wgpu::CommandEncoder, frame: &SceneFrame) {
        let Some(target) = &self.target else {
            return;
        };
        let [r, g, b, a] = frame.clear_color.map(f64::from);
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("sitescan 3D"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &target.color_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &target.depth_view,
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
        pass.set_bind_group(0, &self.camera_bind_group, &[]);
        pass.set_pipeline(&self.point_pipeline);
        let mut left = frame.visible_points.unwrap_or(usize::MAX);
        for chunk in self.chunks.iter().filter(|c| c.uploaded > 0) {
            let n = (chunk.uploaded as usize).min(left);
            if n == 0 {
                break;
            }
            left -= n;
            pass.set_vertex_buffer(0, chunk.buffer.slice(..));
            pass.draw(0..6, 0..n as u32);
        }
        if let (Some(buffer), true) = (&self.line_buffer, self.line_count > 0) {
            pass.set_pipeline(&self.line_pipeline);
            pass.set_vertex_buffer(0, buffer.slice(..));
            pass.draw(0..self.line_count, 0..1);
        }
    }
}

/// The paint callback of one frame of the 3D view.
pub struct SceneCallback(pub SceneFrame);

impl egui_wgpu::CallbackTrait for SceneCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen_descriptor: &egui_wgpu::ScreenDescriptor,
        egui_encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let frame = &self.0;
        let Some(scene) = resources.get_mut::<GpuScene>() else {
            return Vec::new();
        };
        if frame.size_px[0] == 0 || frame.size_px[1] == 0 {
            return Vec::new();
        }
        let started = std::time::Instant::now();
        if let Ok(store) = frame.points.read() {
            scene.sync_points(device, queue, &store);
        }
        scene.sync_lines(device, queue, frame);
        scene.sync_camera(queue, frame);
        scene.ensure_target(device, frame.size_px);
        scene.draw(egui_encoder, frame);
        scene
            .counter
            .add_prepare(started.elapsed().as_nanos() as u64);
        Vec::new()
    }

    fn paint(
        &self,
        _info: eframe::egui::PaintCallbackInfo,
        render_pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        let Some(scene) = resources.get::<GpuScene>() else {
            return;
        };
        let Some(target) = &scene.target else {
            return;
        };
        render_pass.set_pipeline(&scene.blit_pipeline);
        render_pass.set_bind_group(0, &target.blit_bind_group, &[]);
        render_pass.draw(0..3, 0..1);
    }
}
