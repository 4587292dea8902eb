//! Headless wgpu rendering of the world's visual geometry into RGB and metric depth.
//!
//! All cameras render into one atlas (camera k at x offset k * width) in a single pass, and
//! two copies bring colour and depth back: the depth test's own buffer where the adapter can
//! copy it ([`DepthReadback`]). Geometry is uploaded once per scene; each frame
//! writes only the model matrices and camera matrices. Every vertex carries the index of its
//! part (one link visual, object part or fixture), whose pose and colour the shader looks up,
//! so a camera draws up to 128 parts in one or two draw calls (outward-wound, two-sided): on a
//! software rasteriser each draw call has a fixed cost. Several worlds can share one
//! frame ([`Renderer::render_worlds`]): their cameras take consecutive atlas slots, so the
//! fixed cost of a submission and a readback is paid once for all of them (on lavapipe that
//! cost is small against the drawing: results/speed_render).

mod mesh;

use mesh::outward_wound;
pub use mesh::{tessellate, Vertex, SURFACE_TOLERANCE};

use crate::camera::{CameraSpec, Intrinsics};
use crate::geometry::Geometry;
use crate::math::{DMat3, DPose3};
use crate::world::World;
use std::fmt;
use std::time::{Duration, Instant};
use wgpu::util::DeviceExt;

#[derive(Debug, Clone, PartialEq)]
pub struct RenderError(pub String);

impl fmt::Display for RenderError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "renderer: {}", self.0)
    }
}

impl std::error::Error for RenderError {}

/// One camera's images and calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraImage {
    pub name: String,
    pub width: u32,
    pub height: u32,
    /// Row-major RGB8.
    pub rgb: Vec<u8>,
    /// Row-major depth along the optical axis (m); `far` where nothing was hit.
    pub depth: Vec<f32>,
    pub intrinsics: Intrinsics,
    /// Camera-to-world pose (OpenCV axes: x right, y down, z forward).
    pub pose: DPose3,
    pub near: f64,
    pub far: f64,
}

/// Where the host's time went in the last frame, by the host's clock.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FrameStages {
    /// Poses and camera matrices written, the pass encoded and submitted.
    pub submit: Duration,
    /// Waiting for the adapter: drawing and the copies into the readback buffer (on a
    /// software adapter this is the CPU's rasterisation).
    pub wait: Duration,
    /// The mapped readback turned into RGB8 and metric depth images.
    pub convert: Duration,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Source {
    Link(usize),
    Object(usize),
    Static(usize),
}

/// How a frame's depth comes back to the host.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DepthReadback {
    /// The depth test's buffer is copied back and its window depth turned into metric depth
    /// on the host: the fragment shader writes one target. On a software adapter a second
    /// target is a second store per fragment and a second tile buffer to clear and write out.
    DepthBuffer,
    /// The fragment shader writes metric depth into a second, R32Uint target, which is copied
    /// back: for adapters that cannot copy a depth texture to a buffer (wgpu's GL backend).
    ValueTarget,
}

/// One piece of geometry with its own pose and colour.
struct Part {
    source: Source,
    local: DPose3,
    color: [f32; 4],
}

/// Up to [`PARTS_PER_BATCH`] consecutive parts, drawn with one bind of the model array: the
/// index ranges of those wound outward (culled) and of those drawn two-sided.
struct Batch {
    culled: std::ops::Range<u32>,
    two_sided: std::ops::Range<u32>,
}

struct GpuScene {
    key: (u64, usize),
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    parts: Vec<Part>,
    batches: Vec<Batch>,
    models: wgpu::Buffer,
    model_group: wgpu::BindGroup,
}

/// What the vertex buffer holds: a tessellated vertex and its part's index within its batch.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
struct GpuVertex {
    position: [f32; 3],
    normal: [f32; 3],
    part: u32,
}

pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    /// Back faces culled: for geometry wound outward, half the triangles a software rasteriser
    /// would otherwise fill and then hide.
    culled: wgpu::RenderPipeline,
    two_sided: wgpu::RenderPipeline,
    model_layout: wgpu::BindGroupLayout,
    cameras: Vec<(wgpu::Buffer, wgpu::BindGroup)>,
    width: u32,
    height: u32,
    slots: u32,
    color: wgpu::Texture,
    /// The R32Uint target of [`DepthReadback::ValueTarget`]; `None` with the depth buffer's.
    depth_value: Option<wgpu::Texture>,
    depth_test: wgpu::Texture,
    readback: wgpu::Buffer,
    row_bytes: u32,
    /// The geometry of the worlds the last frame drew, uploaded once per world.
    scenes: Vec<GpuScene>,
    stages: FrameStages,
}

const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_VALUE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;
const DEPTH_TEST_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
const CAMERA_UNIFORM_BYTES: u64 = 64 + 16 + 16;
const MODEL_UNIFORM_BYTES: u64 = 64 + 16;
/// Parts whose poses one bind of the model array holds (the shader's array length): 128 of
/// 80 bytes fill 10 KiB, within the 16 KiB every adapter binds, and a multiple of the 256-byte
/// offset alignment.
const PARTS_PER_BATCH: usize = 128;
const MODEL_BATCH_BYTES: u64 = PARTS_PER_BATCH as u64 * MODEL_UNIFORM_BYTES;
const BACKGROUND: wgpu::Color = wgpu::Color { r: 0.0, g: 0.0, b: 0.0, a: 1.0 };

/// What identifies a world's uploaded geometry: the world, and its count of objects and
/// fixtures (a task's reset adds them to the same world).
fn scene_key(world: &World) -> (u64, usize) {
    (world.id(), world.objects.len() + world.statics().len())
}

fn align(v: u64, a: u64) -> u64 {
    v.div_ceil(a) * a
}

/// Tells glibc's allocator to keep freed memory instead of handing it back to the kernel at
/// once. A software adapter (lavapipe) allocates and frees its per-frame binning and vertex
/// memory on its own threads; with glibc's defaults (trim above 128 KiB) each frame's free
/// gave the pages back (`madvise`, about once a frame) and the next frame faulted them in
/// again, zeroed: about a quarter of a four-view frame's time. Both thresholds are process-wide, so
/// they are set together: fixing the trim threshold also freezes glibc's adaptive mmap
/// threshold, which would otherwise send every allocation over 128 KiB (tensors, point
/// clouds) to fresh mmapped pages.
fn keep_freed_heap_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets allocator parameters; it is thread-safe and the values are in
    // the ranges glibc documents (the mmap threshold's maximum on 64-bit is 32 MiB).
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 64 << 20);
    }
}

/// A triangle list as its distinct vertices and three indices per triangle: a vertex shared by
/// several triangles (same position and normal, as on a smooth surface) is transformed once.
fn shared_vertices(triangles: &[Vertex]) -> (Vec<Vertex>, Vec<u32>) {
    let mut seen = std::collections::HashMap::new();
    let mut unique = Vec::new();
    let index = triangles
        .iter()
        .map(|v| {
            // Adding 0.0 turns -0.0 into 0.0, which compare equal but differ in their bits.
            let key: [u32; 6] = bytemuck::cast([v.position.map(|x| x + 0.0), v.normal.map(|x| x + 0.0)]);
            *seen.entry(key).or_insert_with(|| {
                unique.push(*v);
                unique.len() as u32 - 1
            })
        })
        .collect();
    (unique, index)
}

/// The adapter a renderer takes: a GPU when there is one, else a software adapter, on the
/// backends `WGPU_BACKEND` allows (all of them when it is unset).
fn request_adapter() -> Result<wgpu::Adapter, RenderError> {
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::HighPerformance,
        force_fallback_adapter: false,
        compatible_surface: None,
        apply_limit_buckets: false,
    }))
    .map_err(|e| {
        RenderError(format!(
            "no graphics adapter ({e}). Without a GPU, install Mesa's software Vulkan driver: \
             `apt-get install mesa-vulkan-drivers libvulkan1` (or set WGPU_BACKEND=gl with libegl1 libgl1-mesa-dri)"
        ))
    })
}

/// An adapter's name, backend and kind, e.g. "llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan, Cpu)".
fn describe(info: &wgpu::AdapterInfo) -> String {
    format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type)
}

/// The adapter's name as [`Renderer::adapter_name`] gives it, when a renderer would now draw
/// through wgpu's GL backend although `WGPU_BACKEND` chose no backends: what happens on a
/// machine without a Vulkan driver (Mesa's lavapipe not installed), and on one whose GPU has a
/// GL driver but no Vulkan one (wgpu ranks that above lavapipe). Its images differ from
/// lavapipe's in their pixels. `None` on Vulkan (or another native backend), whenever
/// `WGPU_BACKEND` is set, and when there is no adapter at all (the renderer's own error says
/// so). Costs one adapter enumeration (tens of milliseconds on Mesa).
pub fn unrequested_gl_adapter() -> Option<String> {
    if std::env::var_os("WGPU_BACKEND").is_some() {
        return None;
    }
    let info = request_adapter().ok()?.get_info();
    (info.backend == wgpu::Backend::Gl).then(|| describe(&info))
}

/// What to tell a user whose images [`unrequested_gl_adapter`] found drawn through GL, for
/// `adapter`: why it matters and the two ways out. One text for `kt` and the Python package.
pub fn unrequested_gl_warning(adapter: &str) -> String {
    format!(
        "drawing through {adapter}: wgpu chose its GL backend, whose images differ from Vulkan's \
         (lavapipe's) in their pixels. Without a Vulkan driver, install Mesa's (./setup.sh, or \
         `apt-get install mesa-vulkan-drivers libvulkan1`); set WGPU_BACKEND=vulkan to insist on \
         Vulkan, or WGPU_BACKEND=gl to choose GL and silence this."
    )
}

impl Renderer {
    /// A renderer for up to `slots` cameras of `width` x `height`. Uses a GPU when there is
    /// one, else a software adapter (Mesa's lavapipe or llvmpipe). Depth comes back through
    /// the depth buffer where the adapter can copy it, else through a second target.
    pub fn new(width: u32, height: u32, slots: u32) -> Result<Self, RenderError> {
        Self::with_depth_readback(width, height, slots, None)
    }

    /// [`Renderer::new`] with the depth readback chosen (`None`: the adapter's best). An adapter
    /// that cannot copy its depth buffer refuses [`DepthReadback::DepthBuffer`].
    pub fn with_depth_readback(
        width: u32,
        height: u32,
        slots: u32,
        readback: Option<DepthReadback>,
    ) -> Result<Self, RenderError> {
        if width == 0 || height == 0 || slots == 0 {
            return Err(RenderError(format!("invalid image size {width}x{height} for {slots} cameras")));
        }
        let adapter = request_adapter()?;
        let info = adapter.get_info();
        let copies_depth =
            adapter.get_downlevel_capabilities().flags.contains(wgpu::DownlevelFlags::DEPTH_TEXTURE_AND_BUFFER_COPIES);
        let depth_readback = match readback {
            Some(DepthReadback::DepthBuffer) if !copies_depth => {
                return Err(RenderError(format!(
                    "the adapter \"{}\" ({:?}) cannot copy its depth buffer back; use DepthReadback::ValueTarget",
                    info.name, info.backend
                )))
            }
            Some(r) => r,
            None if copies_depth => DepthReadback::DepthBuffer,
            None => DepthReadback::ValueTarget,
        };
        if info.device_type == wgpu::DeviceType::Cpu {
            keep_freed_heap_memory();
        }
        let limits = adapter.limits();
        let max = limits.max_texture_dimension_2d as u64;
        if width as u64 * slots as u64 > max || height as u64 > max {
            return Err(RenderError(format!(
                "{slots} cameras of {width}x{height} exceed the adapter's {} pixel texture limit",
                limits.max_texture_dimension_2d
            )));
        }
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("kt renderer"),
            required_features: wgpu::Features::empty(),
            required_limits: wgpu::Limits::downlevel_defaults().using_resolution(limits.clone()),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| RenderError(format!("cannot open the adapter \"{}\": {e}", info.name)))?;
        debug_assert_eq!(MODEL_BATCH_BYTES % device.limits().min_uniform_buffer_offset_alignment as u64, 0);

        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("kt shader"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
        });
        let uniform_entry = |dynamic: bool, size: u64| wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: dynamic,
                min_binding_size: wgpu::BufferSize::new(size),
            },
            count: None,
        };
        let camera_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("camera"),
            entries: &[uniform_entry(false, CAMERA_UNIFORM_BYTES)],
        });
        let model_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("model"),
            entries: &[uniform_entry(true, MODEL_BATCH_BYTES)],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("kt layout"),
            bind_group_layouts: &[Some(&camera_layout), Some(&model_layout)],
            immediate_size: 0,
        });
        let vertex_layout = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<GpuVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Uint32],
        };
        let colour_target: Option<wgpu::ColorTargetState> = Some(COLOR_FORMAT.into());
        let with_value_target = [colour_target.clone(), Some(DEPTH_VALUE_FORMAT.into())];
        let (fragment_entry, fragment_targets) = match depth_readback {
            DepthReadback::DepthBuffer => ("fs_colour", std::slice::from_ref(&colour_target)),
            DepthReadback::ValueTarget => ("fs_colour_and_depth", &with_value_target[..]),
        };
        let pipeline = |cull_mode| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("kt pipeline"),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[Some(vertex_layout.clone())],
                },
                // Counter-clockwise in clip space (y up) is a face seen from outside: the
                // projection below maps OpenCV's y-down camera frame to it.
                primitive: wgpu::PrimitiveState { cull_mode, front_face: wgpu::FrontFace::Ccw, ..Default::default() },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_TEST_FORMAT,
                    depth_write_enabled: Some(true),
                    // Reversed depth (near 1, far 0, below): nearer is greater.
                    depth_compare: Some(wgpu::CompareFunction::Greater),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some(fragment_entry),
                    compilation_options: Default::default(),
                    targets: fragment_targets,
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let (culled, two_sided) = (pipeline(Some(wgpu::Face::Back)), pipeline(None));
        let cameras = (0..slots)
            .map(|_| {
                let buf = device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("camera uniform"),
                    size: CAMERA_UNIFORM_BYTES,
                    usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("camera"),
                    layout: &camera_layout,
                    entries: &[wgpu::BindGroupEntry { binding: 0, resource: buf.as_entire_binding() }],
                });
                (buf, group)
            })
            .collect();
        let size = wgpu::Extent3d { width: width * slots, height, depth_or_array_layers: 1 };
        let target = |format, usage, label| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let out_usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
        let color = target(COLOR_FORMAT, out_usage, "colour");
        let (depth_value, depth_test) = match depth_readback {
            DepthReadback::DepthBuffer => (None, target(DEPTH_TEST_FORMAT, out_usage, "depth test")),
            DepthReadback::ValueTarget => (
                Some(target(DEPTH_VALUE_FORMAT, out_usage, "depth value")),
                target(DEPTH_TEST_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT, "depth test"),
            ),
        };
        let row_bytes = align(width as u64 * slots as u64 * 4, wgpu::COPY_BYTES_PER_ROW_ALIGNMENT as u64) as u32;
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: 2 * row_bytes as u64 * height as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(Self {
            device,
            queue,
            info,
            culled,
            two_sided,
            model_layout,
            cameras,
            width,
            height,
            slots,
            color,
            depth_value,
            depth_test,
            readback,
            row_bytes,
            scenes: Vec::new(),
            stages: FrameStages::default(),
        })
    }

    /// The image size (width, height) each camera renders at.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// The adapter in use, e.g. "llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan, Cpu)".
    pub fn adapter_name(&self) -> String {
        describe(&self.info)
    }

    /// How depth comes back: through the depth buffer or a second target.
    pub fn depth_readback(&self) -> DepthReadback {
        if self.depth_value.is_some() {
            DepthReadback::ValueTarget
        } else {
            DepthReadback::DepthBuffer
        }
    }

    pub fn is_software(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }

    /// How long the last frame's stages took.
    pub fn last_frame_stages(&self) -> FrameStages {
        self.stages
    }

    /// Which uploaded scene each world draws with: those of the last frame are reused and the
    /// others uploaded; a scene no world of this frame uses is dropped.
    fn prepare_scenes(&mut self, worlds: &[&World]) -> Vec<usize> {
        let mut previous = std::mem::take(&mut self.scenes);
        let mut kept: Vec<GpuScene> = Vec::new();
        let mut index = Vec::with_capacity(worlds.len());
        for world in worlds {
            let key = scene_key(world);
            let i = match kept.iter().position(|s| s.key == key) {
                Some(i) => i,
                None => {
                    let scene = match previous.iter().position(|s| s.key == key) {
                        Some(j) => previous.swap_remove(j),
                        None => self.upload_scene(world),
                    };
                    kept.push(scene);
                    kept.len() - 1
                }
            };
            index.push(i);
        }
        self.scenes = kept;
        index
    }

    /// Uploads the world's geometry: its parts' vertices and indices, and the array of their
    /// poses and colours that each frame rewrites.
    fn upload_scene(&self, world: &World) -> GpuScene {
        let key = scene_key(world);
        let mut parts = Vec::new();
        // Per part: its distinct vertices, its triangles' indices into them, whether culled.
        let mut meshes: Vec<(Vec<Vertex>, Vec<u32>, bool)> = Vec::new();
        let mut add = |source: Source, geometry: &Geometry, local: DPose3, color: [f32; 4]| {
            let (unique, index) = shared_vertices(&tessellate(geometry));
            meshes.push((unique, index, outward_wound(geometry)));
            parts.push(Part { source, local, color });
        };
        for (i, s) in world.statics().iter().enumerate() {
            add(Source::Static(i), &s.geometry, s.pose, s.rgba);
        }
        for (l, link) in world.robot.model.links.iter().enumerate() {
            for vis in &link.visuals {
                add(Source::Link(l), &vis.geometry, vis.origin, vis.rgba);
            }
        }
        for (o, obj) in world.objects.iter().enumerate() {
            for (g, local) in &obj.parts {
                add(Source::Object(o), g, *local, obj.rgba);
            }
        }
        let mut vertices: Vec<GpuVertex> = Vec::new();
        let mut indices: Vec<u32> = Vec::new();
        let mut batches = Vec::new();
        for batch in meshes.chunks(PARTS_PER_BATCH) {
            let start = indices.len() as u32;
            let mut split = start;
            // The outward-wound parts first, then the two-sided ones: one range each.
            for culled in [true, false] {
                for (k, (unique, index, _)) in batch.iter().enumerate().filter(|(_, m)| m.2 == culled) {
                    let base = vertices.len() as u32;
                    vertices.extend(unique.iter().map(|v| GpuVertex {
                        position: v.position,
                        normal: v.normal,
                        part: k as u32,
                    }));
                    indices.extend(index.iter().map(|i| base + i));
                }
                if culled {
                    split = indices.len() as u32;
                }
            }
            batches.push(Batch { culled: start..split, two_sided: split..indices.len() as u32 });
        }
        // wgpu refuses empty buffers: an empty world still gets one (unused) vertex and index.
        if vertices.is_empty() {
            vertices.push(bytemuck::Zeroable::zeroed());
            indices.push(0);
        }
        let vertex_buffer = self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("vertices"),
            contents: bytemuck::cast_slice(&vertices),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let index_buffer = self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("indices"),
            contents: bytemuck::cast_slice(&indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        let models = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("models"),
            size: MODEL_BATCH_BYTES * batches.len().max(1) as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let model_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("model"),
            layout: &self.model_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &models,
                    offset: 0,
                    size: wgpu::BufferSize::new(MODEL_BATCH_BYTES),
                }),
            }],
        });
        GpuScene { key, vertices: vertex_buffer, indices: index_buffer, parts, batches, models, model_group }
    }

    /// Renders every camera of `cameras` (at most `slots`, each of the renderer's size).
    pub fn render(&mut self, world: &World, cameras: &[CameraSpec]) -> Result<Vec<CameraImage>, RenderError> {
        let mut images = self.render_worlds(&[(world, cameras)])?;
        Ok(images.pop().unwrap_or_default())
    }

    /// Renders several worlds in one frame: world i's cameras, in order, take the atlas slots
    /// after world i-1's, so all of them (at most `slots` together) are drawn in one pass and
    /// read back in one copy. The images of each world, in the order given, are those
    /// [`Renderer::render`] would give it alone. A world may appear more than once.
    pub fn render_worlds(&mut self, frames: &[(&World, &[CameraSpec])]) -> Result<Vec<Vec<CameraImage>>, RenderError> {
        let total: usize = frames.iter().map(|(_, c)| c.len()).sum();
        if total > self.slots as usize {
            return Err(RenderError(format!("{total} cameras but the renderer has {} slots", self.slots)));
        }
        if let Some(c) =
            frames.iter().flat_map(|(_, c)| c.iter()).find(|c| c.width != self.width || c.height != self.height)
        {
            return Err(RenderError(format!(
                "camera \"{}\" is {}x{} but the renderer draws {}x{}",
                c.name, c.width, c.height, self.width, self.height
            )));
        }
        if total == 0 {
            return Ok(frames.iter().map(|_| Vec::new()).collect());
        }
        let started = Instant::now();
        let worlds: Vec<&World> = frames.iter().map(|(w, _)| *w).collect();
        let scene_of = self.prepare_scenes(&worlds);

        // Per frame: only poses change. A scene drawn by several worlds of this frame would
        // need one model array per world: such worlds are the same world, with the same poses.
        let mut written = vec![false; self.scenes.len()];
        for (w, world) in worlds.iter().enumerate() {
            let s = scene_of[w];
            if std::mem::replace(&mut written[s], true) {
                continue;
            }
            let scene = &self.scenes[s];
            let links = world.link_poses();
            // Part i's pose and colour at byte i * 80: batch b's array starts at b * 10 KiB.
            let mut model_bytes = vec![0u8; MODEL_BATCH_BYTES as usize * scene.batches.len().max(1)];
            for (i, d) in scene.parts.iter().enumerate() {
                let body = match d.source {
                    Source::Link(l) => links[l],
                    Source::Object(o) => world.object_pose(o),
                    Source::Static(_) => DPose3::IDENTITY,
                };
                let m = (body * d.local).to_mat4().as_mat4();
                let off = i * MODEL_UNIFORM_BYTES as usize;
                model_bytes[off..off + 64].copy_from_slice(bytemuck::cast_slice(&m.to_cols_array()));
                model_bytes[off + 64..off + 80].copy_from_slice(bytemuck::cast_slice(&d.color));
            }
            self.queue.write_buffer(&scene.models, 0, &model_bytes);
        }

        // Camera j of world w at slot first[w] + j.
        let mut poses = Vec::with_capacity(total);
        for (k, (cam, world)) in frames.iter().flat_map(|(w, c)| c.iter().map(move |c| (c, *w))).enumerate() {
            let pose = cam.pose(world);
            poses.push(pose);
            let view = pose.inverse().to_mat4();
            let k_ = cam.intrinsics();
            let (w, h, n, f) = (cam.width as f64, cam.height as f64, cam.near, cam.far);
            // OpenCV camera frame to wgpu clip space (NDC y up), with reversed depth: window
            // depth n (f - z) / (z (f - n)), 1 at the near plane and 0 at the far one. Floats
            // are densest near 0, which spreads their precision over distance about evenly.
            // With the usual f (z - n) / (z (f - n)), 3.5 % of a front view's pixels about 2 m
            // away came back more than 0.1 mm from the camera-frame depth, and drawing a camera
            // in another atlas slot moved some pixels' depth by more than 0.1 mm.
            let proj = glamx::DMat4::from_cols_array_2d(&[
                [2.0 * k_.fx / w, 0.0, 0.0, 0.0],
                [0.0, -2.0 * k_.fy / h, 0.0, 0.0],
                [2.0 * k_.cx / w - 1.0, 1.0 - 2.0 * k_.cy / h, -n / (f - n), 1.0],
                [0.0, 0.0, f * n / (f - n), 0.0],
            ]);
            let light = (DMat3::from_quat(pose.rotation) * glamx::DVec3::new(0.3, 0.5, 1.0)).normalize();
            let mut bytes = Vec::with_capacity(CAMERA_UNIFORM_BYTES as usize);
            bytes.extend_from_slice(bytemuck::cast_slice(&(proj * view).as_mat4().to_cols_array()));
            bytes.extend_from_slice(bytemuck::cast_slice(&[light.x as f32, light.y as f32, light.z as f32, 0.0]));
            bytes.extend_from_slice(bytemuck::cast_slice(&[n as f32, f as f32, 0.0, 0.0]));
            self.queue.write_buffer(&self.cameras[k].0, 0, &bytes);
        }

        let color_view = self.color.create_view(&Default::default());
        let depth_value_view = self.depth_value.as_ref().map(|t| t.create_view(&Default::default()));
        let depth_test_view = self.depth_test.create_view(&Default::default());
        let mut encoder = self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame") });
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("cameras"),
                color_attachments: &[
                    Some(wgpu::RenderPassColorAttachment {
                        view: &color_view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations { load: wgpu::LoadOp::Clear(BACKGROUND), store: wgpu::StoreOp::Store },
                    }),
                    depth_value_view.as_ref().map(|view| wgpu::RenderPassColorAttachment {
                        view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                            store: wgpu::StoreOp::Store,
                        },
                    }),
                ][..if depth_value_view.is_some() { 2 } else { 1 }],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth_test_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(0.0),
                        store: if depth_value_view.is_some() { wgpu::StoreOp::Discard } else { wgpu::StoreOp::Store },
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            let mut k = 0u32;
            for (w, (_, cameras)) in frames.iter().enumerate() {
                let scene = &self.scenes[scene_of[w]];
                pass.set_vertex_buffer(0, scene.vertices.slice(..));
                pass.set_index_buffer(scene.indices.slice(..), wgpu::IndexFormat::Uint32);
                for _ in cameras.iter() {
                    let x = (k * self.width) as f32;
                    pass.set_viewport(x, 0.0, self.width as f32, self.height as f32, 0.0, 1.0);
                    pass.set_scissor_rect(k * self.width, 0, self.width, self.height);
                    pass.set_bind_group(0, &self.cameras[k as usize].1, &[]);
                    for (b, batch) in scene.batches.iter().enumerate() {
                        pass.set_bind_group(1, &scene.model_group, &[(b as u64 * MODEL_BATCH_BYTES) as u32]);
                        for (pipeline, range) in [(&self.culled, &batch.culled), (&self.two_sided, &batch.two_sided)] {
                            if !range.is_empty() {
                                pass.set_pipeline(pipeline);
                                pass.draw_indexed(range.clone(), 0, 0..1);
                            }
                        }
                    }
                    k += 1;
                }
            }
        }
        // Only the slots drawn are copied back, except from a depth buffer: wgpu copies a depth
        // texture only whole.
        let drawn = wgpu::Extent3d { width: self.width * total as u32, height: self.height, depth_or_array_layers: 1 };
        let whole = wgpu::Extent3d { width: self.width * self.slots, ..drawn };
        let depth_source = match &self.depth_value {
            Some(value) => (value.as_image_copy(), drawn),
            None => (
                wgpu::TexelCopyTextureInfo {
                    aspect: wgpu::TextureAspect::DepthOnly,
                    ..self.depth_test.as_image_copy()
                },
                whole,
            ),
        };
        for (i, (source, extent)) in [(self.color.as_image_copy(), drawn), depth_source].into_iter().enumerate() {
            encoder.copy_texture_to_buffer(
                source,
                wgpu::TexelCopyBufferInfo {
                    buffer: &self.readback,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: i as u64 * self.row_bytes as u64 * self.height as u64,
                        bytes_per_row: Some(self.row_bytes),
                        rows_per_image: Some(self.height),
                    },
                },
                extent,
            );
        }
        self.queue.submit([encoder.finish()]);
        let submitted = Instant::now();
        let (tx, rx) = std::sync::mpsc::channel();
        self.readback.map_async(wgpu::MapMode::Read, .., move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError(format!("waiting for the GPU: {e}")))?;
        rx.recv()
            .map_err(|e| RenderError(format!("readback: {e}")))?
            .map_err(|e| RenderError(format!("readback: {e}")))?;
        let mapped = Instant::now();
        let images = {
            let data = self.readback.get_mapped_range(..).map_err(|e| RenderError(format!("readback: {e}")))?;
            let plane = self.row_bytes as usize * self.height as usize;
            let value_target = self.depth_value.is_some();
            let mut slot = 0usize;
            let mut images = Vec::with_capacity(frames.len());
            for (_, cameras) in frames {
                let mut views = Vec::with_capacity(cameras.len());
                for cam in cameras.iter() {
                    let k = slot;
                    slot += 1;
                    let n = cam.pixels();
                    let mut rgb = Vec::with_capacity(n * 3);
                    let mut depth = Vec::with_capacity(n);
                    let far = cam.far as f32;
                    // The depth buffer holds window depth d = n (f - z) / (z (f - n)) (the
                    // projection above), so z = f n / (n + d (f - n)); 0 is the cleared value.
                    let (n_, f_) = (cam.near as f32, cam.far as f32);
                    let metric = |d: f32| if d <= 0.0 { far } else { f_ * n_ / (n_ + d * (f_ - n_)) };
                    for v in 0..self.height as usize {
                        let row = v * self.row_bytes as usize + k * self.width as usize * 4;
                        let span = row..row + self.width as usize * 4;
                        for px in data[span.clone()].chunks_exact(4) {
                            rgb.extend_from_slice(&px[..3]);
                        }
                        // 0 is the cleared value: nothing was drawn there. Every row and
                        // camera starts at a multiple of 4 bytes, so they read as u32 in place.
                        let bits: &[u32] = bytemuck::cast_slice(&data[plane + span.start..plane + span.end]);
                        if value_target {
                            depth.extend(bits.iter().map(|&b| if b == 0 { far } else { f32::from_bits(b) }));
                        } else {
                            depth.extend(bits.iter().map(|&b| metric(f32::from_bits(b))));
                        }
                    }
                    views.push(CameraImage {
                        name: cam.name.clone(),
                        width: cam.width,
                        height: cam.height,
                        rgb,
                        depth,
                        intrinsics: cam.intrinsics(),
                        pose: poses[k],
                        near: cam.near,
                        far: cam.far,
                    });
                }
                images.push(views);
            }
            images
        };
        self.readback.unmap();
        let done = Instant::now();
        self.stages = FrameStages { submit: submitted - started, wait: mapped - submitted, convert: done - mapped };
        Ok(images)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::DVec3;

    #[test]
    fn shared_vertices_rebuild_the_same_triangles_with_fewer_vertices_where_smooth() {
        for (g, shares) in [
            (Geometry::Sphere { radius: 0.05 }, true),
            (Geometry::Capsule { radius: 0.05, half_length: 0.1 }, true),
            // Flat faces: a corner has one normal per face, so nothing is shared between faces.
            (Geometry::Box { half_extents: DVec3::new(0.1, 0.2, 0.3) }, false),
        ] {
            let triangles = tessellate(&g);
            let (unique, index) = shared_vertices(&triangles);
            let rebuilt: Vec<Vertex> = index.iter().map(|&i| unique[i as usize]).collect();
            assert_eq!(rebuilt, triangles, "{g:?}");
            if shares {
                assert!(unique.len() * 4 < triangles.len(), "{g:?}: {} of {}", unique.len(), triangles.len());
            } else {
                assert_eq!(unique.len(), 24, "a box: 4 corners per face");
            }
        }
        assert_eq!(shared_vertices(&[]), (vec![], vec![]));
    }
}
