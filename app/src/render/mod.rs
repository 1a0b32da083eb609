//! The wgpu renderer: shaded primitives (bones as capsules with joint spheres, NAO in its
//! procedural look or its official meshes), a ground grid, soft lighting, 4x MSAA (one sample
//! and coarser meshes at preview quality), and several viewports side by side sharing one frame.
//! The same renderer draws offscreen to an image (PNG, golden tests) and into the studio.

pub mod frames;
pub mod media;
pub mod mesh;
pub mod nao_look;
pub mod scene;
pub mod video;

use std::sync::mpsc;

use bytemuck::{Pod, Zeroable};
use glam::{Mat3, Mat4, Vec3};
use wgpu::util::DeviceExt;

/// Errors of the renderer.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No GPU or software adapter.
    #[error(
        "no graphics adapter: install Mesa's Vulkan driver (Debian: mesa-vulkan-drivers libvulkan1) or set WGPU_BACKEND=gl ({0})"
    )]
    NoAdapter(String),
    /// The device could not be created.
    #[error("cannot open the graphics device: {0}")]
    Device(String),
    /// Reading the rendered image back failed.
    #[error("cannot read the rendered image back: {0}")]
    Readback(String),
    /// An instance names a custom mesh the renderer does not hold.
    #[error(
        "an instance draws custom mesh {0}, but the renderer holds {1}: give the renderer the look with Renderer::set_nao_look first"
    )]
    MissingMesh(u16, usize),
    /// A size of zero or beyond the device's limits.
    #[error("image size {0}x{1} is not supported (1 to {2} pixels a side)")]
    Size(u32, u32, u32),
}

/// Which unit mesh an instance uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum MeshKind {
    /// Unit sphere.
    Sphere,
    /// Unit cylinder along Y.
    Cylinder,
    /// Unit cube.
    Cube,
    /// A mesh of the look given with [`Renderer::set_nao_look`] (its index there).
    Custom(u16),
}

/// One drawn primitive: a mesh, its model transform and colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Instance {
    /// The mesh.
    pub mesh: MeshKind,
    /// `world_from_mesh`.
    pub model: Mat4,
    /// Linear RGB colour and alpha.
    pub color: [f32; 4],
}

/// An orbit camera around a target point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitCamera {
    /// The point looked at.
    pub target: Vec3,
    /// Distance from the target.
    pub distance: f32,
    /// Rotation about the vertical axis, radians (0 looks from +Z).
    pub yaw: f32,
    /// Elevation, radians.
    pub pitch: f32,
    /// Vertical field of view, radians.
    pub fov_y: f32,
}

impl OrbitCamera {
    /// A camera framing a box from the front, slightly from above and to the side.
    pub fn framing(min: Vec3, max: Vec3) -> OrbitCamera {
        let center = (min + max) * 0.5;
        let radius = ((max - min).length() * 0.5).max(1e-3);
        let fov_y = 35f32.to_radians();
        OrbitCamera {
            target: center,
            distance: radius / (fov_y * 0.5).tan() * 1.05,
            yaw: 0.35,
            pitch: 0.18,
            fov_y,
        }
    }

    /// The eye position.
    pub fn eye(&self) -> Vec3 {
        let dir = Vec3::new(
            self.pitch.cos() * self.yaw.sin(),
            self.pitch.sin(),
            self.pitch.cos() * self.yaw.cos(),
        );
        self.target + dir * self.distance
    }

    /// Projection times view for an aspect ratio. In portrait viewports the field of view
    /// applies horizontally, so a framed box stays in view whatever the aspect.
    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        let aspect = aspect.max(1e-3);
        let fov_y = if aspect < 1.0 {
            2.0 * ((self.fov_y * 0.5).tan() / aspect).atan()
        } else {
            self.fov_y
        };
        let view = glam::camera::rh::view::look_at_mat4(self.eye(), self.target, Vec3::Y);
        let near = (self.distance * 0.01).max(1e-4);
        // WebGPU clip space: depth 0..1, Y up.
        let proj =
            glam::camera::rh::proj::directx::perspective(fov_y, aspect, near, self.distance * 20.0);
        proj * view
    }

    /// Orbits by a mouse drag (radians).
    pub fn orbit(&mut self, dyaw: f32, dpitch: f32) {
        self.yaw += dyaw;
        self.pitch = (self.pitch + dpitch).clamp(-1.4, 1.4);
    }

    /// Zooms by a factor (below 1 moves closer).
    pub fn zoom(&mut self, factor: f32) {
        self.distance = (self.distance * factor).max(1e-3);
    }

    /// Pans the target in the view plane, by fractions of the distance.
    pub fn pan(&mut self, dx: f32, dy: f32) {
        let forward = (self.target - self.eye()).normalize_or_zero();
        let right = forward.cross(Vec3::Y).normalize_or_zero();
        let up = right.cross(forward);
        self.target += (right * dx + up * dy) * self.distance;
    }
}

/// One viewport of a frame: a rectangle of the image (fractions 0..1), a camera, the ground
/// and what is drawn in it.
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    /// Left, top, width, height as fractions of the image.
    pub rect: [f32; 4],
    /// The camera.
    pub camera: OrbitCamera,
    /// Ground height, grid cell size and half extent (world units), and grid centre (x, z).
    pub ground: Ground,
    /// The primitives.
    pub instances: Vec<Instance>,
}

/// The ground grid of a view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ground {
    /// Height of the floor.
    pub height: f32,
    /// Size of one grid cell.
    pub cell: f32,
    /// Half the side of the drawn floor.
    pub extent: f32,
    /// Centre of the floor (x, z).
    pub center: [f32; 2],
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct CameraUniform {
    view_proj: [[f32; 4]; 4],
    eye: [f32; 4],
    light: [f32; 4],
    ground: [f32; 4],
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct InstanceRaw {
    model: [[f32; 4]; 4],
    normal: [[f32; 3]; 3],
    color: [f32; 4],
}

const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Uniform buffer slots are 256 bytes apart (the common minimum offset alignment).
const UNIFORM_STRIDE: u64 = 256;
const MAX_VIEWS: usize = 8;

struct GpuMesh {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    count: u32,
}

/// Render targets of one size, kept between frames.
struct Targets {
    size: (u32, u32),
    msaa: wgpu::TextureView,
    depth: wgpu::TextureView,
    resolve: wgpu::Texture,
    resolve_view: wgpu::TextureView,
    readback: wgpu::Buffer,
    padded_row: u32,
}

/// The renderer: a device, the pipelines and the unit meshes.
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    adapter_info: wgpu::AdapterInfo,
    shaded: wgpu::RenderPipeline,
    grid: wgpu::RenderPipeline,
    /// What the pipelines are built from, kept to rebuild them at another quality.
    layout: wgpu::PipelineLayout,
    shader: wgpu::ShaderModule,
    quality: Quality,
    camera_buffer: wgpu::Buffer,
    camera_group: wgpu::BindGroup,
    meshes: [GpuMesh; 3],
    /// How NAO is drawn, and its meshes in GPU buffers (drawn as `MeshKind::Custom`).
    look: nao_look::NaoLook,
    custom: Vec<GpuMesh>,
    targets: Option<Targets>,
}

/// The scene shader source, from `shaders/`.
pub const SCENE_SHADER: &str = include_str!("../../../shaders/scene.wgsl");

/// A view's instances in the frame's instance buffer: a range per mesh.
type MeshRanges = Vec<(MeshKind, std::ops::Range<u32>)>;

/// Every view's instances as GPU rows, grouped by mesh within each view, with the range of
/// each view's meshes.
fn instances_by_mesh(views: &[View]) -> (Vec<InstanceRaw>, Vec<MeshRanges>) {
    let mut raw = Vec::new();
    let mut ranges = Vec::new();
    for view in views {
        let mut sorted: Vec<&Instance> = view.instances.iter().collect();
        sorted.sort_by_key(|i| i.mesh);
        let mut per_mesh: MeshRanges = Vec::new();
        for inst in sorted {
            let at = raw.len() as u32;
            match per_mesh.last_mut() {
                Some((kind, range)) if *kind == inst.mesh => range.end = at + 1,
                _ => per_mesh.push((inst.mesh, at..at + 1)),
            }
            let normal = Mat3::from_mat4(inst.model).inverse().transpose();
            raw.push(InstanceRaw {
                model: inst.model.to_cols_array_2d(),
                normal: normal.to_cols_array_2d(),
                color: inst.color,
            });
        }
        ranges.push(per_mesh);
    }
    (raw, ranges)
}

/// The cameras' uniform buffer (one slot per view, read at a dynamic offset), its layout
/// and its bind group.
fn camera_bindings(
    device: &wgpu::Device,
) -> (wgpu::BindGroupLayout, wgpu::Buffer, wgpu::BindGroup) {
    let camera_layout =
        device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("camera"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: true,
                    min_binding_size: wgpu::BufferSize::new(
                        std::mem::size_of::<CameraUniform>() as u64
                    ),
                },
                count: None,
            }],
        });
    let camera_buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("cameras"),
        size: UNIFORM_STRIDE * MAX_VIEWS as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let camera_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("cameras"),
        layout: &camera_layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: &camera_buffer,
                offset: 0,
                size: wgpu::BufferSize::new(std::mem::size_of::<CameraUniform>() as u64),
            }),
        }],
    });
    (camera_layout, camera_buffer, camera_group)
}

/// The two pipelines: shaded instanced meshes (back faces culled) and the ground grid (a
/// full-screen pass with no vertex buffers).
fn scene_pipelines(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    shader: &wgpu::ShaderModule,
    samples: u32,
) -> (wgpu::RenderPipeline, wgpu::RenderPipeline) {
    let vertex_attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
    let instance_attributes = wgpu::vertex_attr_array![
        2 => Float32x4, 3 => Float32x4, 4 => Float32x4, 5 => Float32x4,
        6 => Float32x3, 7 => Float32x3, 8 => Float32x3, 9 => Float32x4
    ];
    let buffers = [
        Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<mesh::Vertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &vertex_attributes,
        }),
        Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<InstanceRaw>() as u64,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &instance_attributes,
        }),
    ];
    let stage = PipelineStage {
        device,
        layout,
        shader,
        samples,
    };
    let shaded = stage.pipeline(
        "shaded",
        "vs_main",
        "fs_main",
        &buffers,
        Some(wgpu::Face::Back),
    );
    let grid = stage.pipeline("grid", "vs_grid", "fs_grid", &[], None);
    (shaded, grid)
}

/// What every scene pipeline shares: the device, the layout and the shader module.
struct PipelineStage<'a> {
    device: &'a wgpu::Device,
    layout: &'a wgpu::PipelineLayout,
    shader: &'a wgpu::ShaderModule,
    samples: u32,
}

impl PipelineStage<'_> {
    /// A pipeline of the scene shader's `vs` and `fs` entry points: depth-tested and written,
    /// multisampled, into the colour format, without blending.
    fn pipeline(
        &self,
        label: &str,
        vs: &str,
        fs: &str,
        buffers: &[Option<wgpu::VertexBufferLayout>],
        cull: Option<wgpu::Face>,
    ) -> wgpu::RenderPipeline {
        self.device
            .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(self.layout),
                vertex: wgpu::VertexState {
                    module: self.shader,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers,
                },
                primitive: wgpu::PrimitiveState {
                    cull_mode: cull,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::Less),
                    stencil: wgpu::StencilState::default(),
                    bias: wgpu::DepthBiasState::default(),
                }),
                multisample: wgpu::MultisampleState {
                    count: self.samples,
                    ..Default::default()
                },
                fragment: Some(wgpu::FragmentState {
                    module: self.shader,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: COLOR_FORMAT,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
    }
}

/// The unit sphere, cylinder and cube, uploaded (in `MeshKind` order), finely tessellated
/// for pictures and the studio, coarsely for previews.
fn unit_meshes(device: &wgpu::Device, quality: Quality) -> [GpuMesh; 3] {
    let (slices, stacks) = match quality {
        Quality::Full => (20, 12),
        Quality::Preview => (12, 8),
    };
    [
        upload(device, &mesh::sphere(slices, stacks)),
        upload(device, &mesh::cylinder(slices)),
        upload(device, &mesh::cube()),
    ]
}

/// How finely the renderer draws: pictures, goldens and the studio at full quality (4x MSAA,
/// finely tessellated meshes); the preview video at preview quality (one sample per pixel,
/// coarser meshes), which on a CPU rasteriser draws a frame in about half the time, at a size
/// where the encoder smooths the edges anyway.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quality {
    /// 4x MSAA, spheres of 20 x 12 facets.
    Full,
    /// One sample per pixel, spheres of 12 x 8 facets.
    Preview,
}

impl Quality {
    fn samples(self) -> u32 {
        match self {
            Quality::Full => 4,
            Quality::Preview => 1,
        }
    }
}

/// One mesh in GPU buffers.
fn upload(device: &wgpu::Device, m: &mesh::MeshData) -> GpuMesh {
    GpuMesh {
        vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("mesh vertices"),
            contents: bytemuck::cast_slice(&m.vertices),
            usage: wgpu::BufferUsages::VERTEX,
        }),
        indices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("mesh indices"),
            contents: bytemuck::cast_slice(&m.indices),
            usage: wgpu::BufferUsages::INDEX,
        }),
        count: m.indices.len() as u32,
    }
}

impl Renderer {
    /// Opens a headless device: the first adapter wgpu finds (set `WGPU_BACKEND` to choose),
    /// falling back to a software adapter.
    pub fn new() -> Result<Renderer, RenderError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle().with_env());
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            apply_limit_buckets: false,
        }))
        .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("rgvlmd"),
            required_features: wgpu::Features::empty(),
            required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| RenderError::Device(e.to_string()))?;
        Ok(Renderer::with_device(device, queue, adapter.get_info()))
    }

    /// Builds the renderer on an existing device (the studio's).
    pub fn with_device(
        device: wgpu::Device,
        queue: wgpu::Queue,
        adapter_info: wgpu::AdapterInfo,
    ) -> Renderer {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("scene.wgsl"),
            source: wgpu::ShaderSource::Wgsl(SCENE_SHADER.into()),
        });
        let (camera_layout, camera_buffer, camera_group) = camera_bindings(&device);
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("scene"),
            bind_group_layouts: &[Some(&camera_layout)],
            immediate_size: 0,
        });
        let quality = Quality::Full;
        let (shaded, grid) = scene_pipelines(&device, &layout, &shader, quality.samples());
        let meshes = unit_meshes(&device, quality);
        Renderer {
            device,
            queue,
            adapter_info,
            shaded,
            grid,
            layout,
            shader,
            quality,
            camera_buffer,
            camera_group,
            meshes,
            look: nao_look::NaoLook::Procedural,
            custom: Vec::new(),
            targets: None,
        }
    }

    /// The adapter in use (name, backend, driver).
    pub fn adapter(&self) -> String {
        let i = &self.adapter_info;
        format!("{} ({:?}, {})", i.name, i.backend, i.driver)
    }

    fn ensure_targets(&mut self, width: u32, height: u32) -> Result<(), RenderError> {
        let max = self.device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(RenderError::Size(width, height, max));
        }
        if self
            .targets
            .as_ref()
            .is_some_and(|t| t.size == (width, height))
        {
            return Ok(());
        }
        let size = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let texture = |label: &str, format, samples, usage| {
            self.device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size,
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let msaa = texture(
            "msaa",
            COLOR_FORMAT,
            self.quality.samples(),
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let depth = texture(
            "depth",
            DEPTH_FORMAT,
            self.quality.samples(),
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let resolve = texture(
            "frame",
            COLOR_FORMAT,
            1,
            wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let padded_row = (width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: padded_row as u64 * height as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        self.targets = Some(Targets {
            size: (width, height),
            msaa: msaa.create_view(&Default::default()),
            depth: depth.create_view(&Default::default()),
            resolve_view: resolve.create_view(&Default::default()),
            resolve,
            readback,
            padded_row,
        });
        Ok(())
    }

    /// How finely it draws (full unless set).
    pub fn quality(&self) -> Quality {
        self.quality
    }

    /// Draws at `quality` from now on (the preview video draws at preview quality).
    pub fn set_quality(&mut self, quality: Quality) {
        if quality != self.quality {
            (self.shaded, self.grid) =
                scene_pipelines(&self.device, &self.layout, &self.shader, quality.samples());
            self.meshes = unit_meshes(&self.device, quality);
            self.quality = quality;
            self.targets = None;
        }
    }

    /// Draws NAO in `look` from now on: its meshes go to the GPU (replacing any held before),
    /// so that the `MeshKind::Custom` instances of scenes built with [`Renderer::nao_look`]
    /// can be drawn.
    pub fn set_nao_look(&mut self, look: nao_look::NaoLook) {
        self.custom = look
            .meshes()
            .iter()
            .map(|m| upload(&self.device, m))
            .collect();
        self.look = look;
    }

    /// The look scenes drawn by this renderer should give NAO (procedural unless set).
    pub fn nao_look(&self) -> nao_look::NaoLook {
        self.look.clone()
    }

    /// Draws the views into the offscreen frame of the given size (kept on the GPU).
    pub fn draw(&mut self, views: &[View], width: u32, height: u32) -> Result<(), RenderError> {
        self.ensure_targets(width, height)?;
        let views = &views[..views.len().min(MAX_VIEWS)];
        for inst in views.iter().flat_map(|v| &v.instances) {
            if let MeshKind::Custom(k) = inst.mesh
                && k as usize >= self.custom.len()
            {
                return Err(RenderError::MissingMesh(k, self.custom.len()));
            }
        }
        self.write_cameras(views, width, height);
        // One instance buffer per frame, instances grouped by mesh.
        let (raw, ranges) = instances_by_mesh(views);
        let instance_buffer = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("instances"),
                contents: if raw.is_empty() {
                    &[0u8; 16]
                } else {
                    bytemuck::cast_slice(&raw)
                },
                usage: wgpu::BufferUsages::VERTEX,
            });
        let targets = self
            .targets
            .as_ref()
            .ok_or_else(|| RenderError::Readback("no targets".into()))?;
        // Multisampled frames resolve into the frame texture; single-sampled ones draw into it.
        let multisampled = self.quality.samples() > 1;
        let mut encoder = self.device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("scene"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: if multisampled {
                        &targets.msaa
                    } else {
                        &targets.resolve_view
                    },
                    depth_slice: None,
                    resolve_target: multisampled.then_some(&targets.resolve_view),
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: 0.86,
                            g: 0.87,
                            b: 0.9,
                            a: 1.0,
                        }),
                        store: if multisampled {
                            wgpu::StoreOp::Discard
                        } else {
                            wgpu::StoreOp::Store
                        },
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &targets.depth,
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
            self.draw_views(&mut pass, views, &ranges, &instance_buffer, (width, height));
        }
        self.queue.submit([encoder.finish()]);
        Ok(())
    }

    /// Writes each view's camera, light and ground into its uniform slot.
    fn write_cameras(&self, views: &[View], width: u32, height: u32) {
        for (k, view) in views.iter().enumerate() {
            let aspect = (view.rect[2] * width as f32) / (view.rect[3] * height as f32).max(1.0);
            let light = Vec3::new(0.45, 0.85, 0.55).normalize();
            let g = view.ground;
            let uniform = CameraUniform {
                view_proj: view.camera.view_proj(aspect).to_cols_array_2d(),
                eye: view.camera.eye().extend(1.0).to_array(),
                light: [light.x, light.y, light.z, g.cell],
                ground: [g.extent, g.height, g.center[0], g.center[1]],
            };
            self.queue.write_buffer(
                &self.camera_buffer,
                k as u64 * UNIFORM_STRIDE,
                bytemuck::bytes_of(&uniform),
            );
        }
    }

    /// Records each view in its viewport: the grid, then its instances mesh by mesh.
    fn draw_views(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        views: &[View],
        ranges: &[MeshRanges],
        instance_buffer: &wgpu::Buffer,
        (width, height): (u32, u32),
    ) {
        for (k, view) in views.iter().enumerate() {
            let [x, y, w, h] = view.rect;
            let (fw, fh) = (width as f32, height as f32);
            let vx = (x * fw).floor();
            let vy = (y * fh).floor();
            let vw = ((x + w) * fw).floor() - vx;
            let vh = ((y + h) * fh).floor() - vy;
            if vw < 1.0 || vh < 1.0 {
                continue;
            }
            pass.set_viewport(vx, vy, vw, vh, 0.0, 1.0);
            pass.set_scissor_rect(vx as u32, vy as u32, vw as u32, vh as u32);
            pass.set_bind_group(0, &self.camera_group, &[(k as u64 * UNIFORM_STRIDE) as u32]);
            pass.set_pipeline(&self.grid);
            pass.draw(0..6, 0..1);
            pass.set_pipeline(&self.shaded);
            pass.set_vertex_buffer(1, instance_buffer.slice(..));
            for (kind, range) in &ranges[k] {
                if range.is_empty() {
                    continue;
                }
                let mesh = match kind {
                    MeshKind::Sphere => &self.meshes[0],
                    MeshKind::Cylinder => &self.meshes[1],
                    MeshKind::Cube => &self.meshes[2],
                    MeshKind::Custom(k) => &self.custom[*k as usize],
                };
                pass.set_vertex_buffer(0, mesh.vertices.slice(..));
                pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..mesh.count, 0, range.clone());
            }
        }
    }

    /// The offscreen frame's texture (for the studio to show).
    pub fn frame_texture(&self) -> Option<&wgpu::Texture> {
        self.targets.as_ref().map(|t| &t.resolve)
    }

    /// The device and queue.
    pub fn device(&self) -> (&wgpu::Device, &wgpu::Queue) {
        (&self.device, &self.queue)
    }

    /// Draws the views and reads the frame back as an RGBA image.
    pub fn render(
        &mut self,
        views: &[View],
        width: u32,
        height: u32,
    ) -> Result<image::RgbaImage, RenderError> {
        self.draw(views, width, height)?;
        let targets = self
            .targets
            .as_ref()
            .ok_or_else(|| RenderError::Readback("no targets".into()))?;
        let mut encoder = self.device.create_command_encoder(&Default::default());
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &targets.resolve,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &targets.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(targets.padded_row),
                    rows_per_image: Some(height),
                },
            },
            wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
        );
        self.queue.submit([encoder.finish()]);
        let slice = targets.readback.slice(..);
        let (tx, rx) = mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        rx.recv()
            .map_err(|e| RenderError::Readback(e.to_string()))?
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        let mut pixels = Vec::with_capacity((width * height * 4) as usize);
        {
            let data = slice
                .get_mapped_range()
                .map_err(|e| RenderError::Readback(e.to_string()))?;
            for row in data
                .chunks(targets.padded_row as usize)
                .take(height as usize)
            {
                pixels.extend_from_slice(&row[..(width * 4) as usize]);
            }
        }
        targets.readback.unmap();
        image::RgbaImage::from_raw(width, height, pixels)
            .ok_or_else(|| RenderError::Readback("short image".into()))
    }

    /// Blocks until the GPU has finished all submitted work.
    pub fn wait_idle(&self) {
        let _ = self.device.poll(wgpu::PollType::wait_indefinitely());
    }
}
