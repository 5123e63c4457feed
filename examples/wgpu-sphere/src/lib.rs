//! A bump-mapped sphere rendered headless with wgpu, from WGSL that
//! `wrinkle-build` generates at build time (see `build.rs`).
//!
//! The generated module (`ripples::RIPPLES_WGSL`) exports `bump_normal`,
//! `albedo` and the `Params` uniform at `@group(0) @binding(0)`; this crate
//! appends an ordinary vertex + fragment shader that calls them, draws a UV
//! sphere into an offscreen texture and reads it back as an image. The
//! uniform buffer holds the typed [`RipplesParams`] struct as is.
//!
//! [`Look::MatchPreview`] draws instead the picture `wrinkle preview`
//! renders of the same shader (perspective camera, studio lights, sky
//! reflections; see [`matching`]); the crate's tests compare the two.

use wgpu::util::DeviceExt;

pub mod matching;

pub mod ripples {
    //! `shaders/ripples.bump`, compiled by wrinkle-build.
    include!(concat!(env!("OUT_DIR"), "/ripples_params.rs"));
}

pub use ripples::RipplesParams;

/// The pipeline's own stages, appended to the generated module.
pub const SPHERE_WGSL: &str = r#"
struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) dpdu: vec3<f32>,
    @location(3) dpdv: vec3<f32>,
    @location(4) uv: vec2<f32>,
}

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) dpdu: vec3<f32>,
    @location(2) dpdv: vec3<f32>,
    @location(3) uv: vec2<f32>,
}

@vertex
fn vs_main(vertex: VertexIn) -> VertexOut {
    var out: VertexOut;
    // Orthographic view down -z: x right, y up, nearer points (larger z)
    // get smaller depth.
    out.clip = vec4(vertex.position.xy * 0.9, 0.5 - 0.45 * vertex.position.z, 1.0);
    out.normal = vertex.normal;
    out.dpdu = vertex.dpdu;
    out.dpdv = vertex.dpdv;
    out.uv = vertex.uv;
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let n = bump_normal(in.normal, in.dpdu, in.dpdv, in.uv);
    let diffuse = max(dot(n, LIGHT_DIRECTION), 0.0);
    return vec4(albedo(in.uv) * (AMBIENT + (1.0 - AMBIENT) * diffuse), 1.0);
}

const AMBIENT: f32 = 0.15;
const LIGHT_DIRECTION: vec3<f32> = vec3(-0.4, 0.5, 0.8) / 1.0246951;
"#;

/// Ambient term and unit light direction of [`SPHERE_WGSL`], for checks.
pub const AMBIENT: f32 = 0.15;
pub const LIGHT_DIRECTION: [f32; 3] = [-0.4 / 1.024_695_1, 0.5 / 1.024_695_1, 0.8 / 1.024_695_1];
/// The clear colour, as 8-bit RGBA.
pub const BACKGROUND: [u8; 4] = [5, 5, 8, 255];

/// One vertex of the UV sphere: position (= normal on the unit sphere),
/// the surface derivatives Blinn's formula needs, and the uv coordinates.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub dpdu: [f32; 3],
    pub dpdv: [f32; 3],
    pub uv: [f32; 2],
}

/// A unit UV sphere: `u` runs around (the seam at the back, `u = 0.5`
/// facing the camera at +z), `v` from the south pole (0) to the north (1),
/// so that `dpdu × dpdv` points outwards. Triangle list indices.
pub fn sphere_mesh(slices: u32, stacks: u32) -> (Vec<Vertex>, Vec<u32>) {
    use std::f32::consts::PI;
    let mut vertices = Vec::new();
    for j in 0..=stacks {
        let v = j as f32 / stacks as f32;
        let theta = PI * (1.0 - v);
        for i in 0..=slices {
            let u = i as f32 / slices as f32;
            let phi = 1.5 * PI - 2.0 * PI * u;
            let (st, ct) = theta.sin_cos();
            let (sp, cp) = phi.sin_cos();
            let position = [st * cp, ct, st * sp];
            vertices.push(Vertex {
                position,
                normal: position,
                // d/du = dphi/du · dP/dphi, d/dv = dtheta/dv · dP/dtheta.
                dpdu: [2.0 * PI * st * sp, 0.0, -2.0 * PI * st * cp],
                dpdv: [-PI * ct * cp, PI * st, -PI * ct * sp],
                uv: [u, v],
            });
        }
    }
    let row = slices + 1;
    let mut indices = Vec::new();
    for j in 0..stacks {
        for i in 0..slices {
            let a = j * row + i;
            let b = a + row;
            indices.extend([a, a + 1, b, a + 1, b + 1, b]);
        }
    }
    (vertices, indices)
}

/// Why nothing was rendered.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RenderError {
    /// No Vulkan adapter (install Mesa's lavapipe for a CPU one).
    NoAdapter(String),
    /// The adapter refused a device.
    Device(String),
    /// wgpu rejected the shader or the pipeline.
    Validation(String),
    /// Reading the image back failed.
    Readback(String),
}

impl std::fmt::Display for RenderError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RenderError::NoAdapter(m) => write!(f, "no Vulkan adapter: {m}"),
            RenderError::Device(m) => write!(f, "no device: {m}"),
            RenderError::Validation(m) => write!(f, "wgpu validation: {m}"),
            RenderError::Readback(m) => write!(f, "reading the image back: {m}"),
        }
    }
}

impl std::error::Error for RenderError {}

/// Which picture [`render_look`] draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Look {
    /// The plain demo: orthographic, one Lambert light, interpolated
    /// attributes of the UV sphere mesh.
    Demo,
    /// The picture of `wrinkle preview` with [`matching::PREVIEW_ARGS`]
    /// (see [`matching`]).
    MatchPreview,
}

/// A private runtime directory for Mesa's Vulkan loader, which warns
/// without one: when `XDG_RUNTIME_DIR` is unset, creates a 0700 directory
/// under the temp dir and returns it, for the caller to set (setting the
/// environment is only sound while no other thread reads it).
pub fn private_runtime_dir() -> Option<std::path::PathBuf> {
    use std::os::unix::fs::PermissionsExt;
    if std::env::var_os("XDG_RUNTIME_DIR").is_some() {
        return None;
    }
    let dir = std::env::temp_dir().join(format!("wgpu-sphere-xdg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).ok()?;
    let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
    Some(dir)
}

/// Renders the sphere with `params` into a `size`×`size` image ([`Look::Demo`]).
pub fn render(params: &RipplesParams, size: u32) -> Result<image::RgbaImage, RenderError> {
    render_look(params, size, Look::Demo)
}

/// Renders the sphere with `params` into a `size`×`size` image in `look`.
pub fn render_look(
    params: &RipplesParams,
    size: u32,
    look: Look,
) -> Result<image::RgbaImage, RenderError> {
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: wgpu::Backends::VULKAN,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    });
    let adapter = pollster::block_on(instance.request_adapter(&Default::default()))
        .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
    let (device, queue) =
        pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor::default()))
            .map_err(|e| RenderError::Device(e.to_string()))?;

    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let source = format!(
        "{}\n{SPHERE_WGSL}\n{}",
        ripples::RIPPLES_WGSL,
        matching::MATCH_WGSL
    );
    let (vertex_entry, fragment_entry) = match look {
        Look::Demo => ("vs_main", "fs_main"),
        Look::MatchPreview => ("vs_match", "fs_match"),
    };
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("sphere"),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let colour_format = wgpu::TextureFormat::Rgba8Unorm;
    let depth_format = wgpu::TextureFormat::Depth32Float;
    let attributes = wgpu::vertex_attr_array![
        0 => Float32x3, 1 => Float32x3, 2 => Float32x3, 3 => Float32x3, 4 => Float32x2
    ];
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("sphere"),
        layout: None,
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some(vertex_entry),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<Vertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &attributes,
            })],
        },
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some(fragment_entry),
            compilation_options: Default::default(),
            targets: &[Some(colour_format.into())],
        }),
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: Some(wgpu::DepthStencilState {
            format: depth_format,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        multiview_mask: None,
        cache: None,
    });
    let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("ripples params"),
        contents: bytemuck::bytes_of(params),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("ripples params"),
        layout: &pipeline.get_bind_group_layout(RipplesParams::GROUP),
        entries: &[wgpu::BindGroupEntry {
            binding: RipplesParams::BINDING,
            resource: uniform.as_entire_binding(),
        }],
    });
    let scene_bind_group = (look == Look::MatchPreview).then(|| {
        let scene = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("scene"),
            contents: bytemuck::bytes_of(&matching::scene(size, size)),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("scene"),
            layout: &pipeline.get_bind_group_layout(matching::SCENE_GROUP),
            entries: &[wgpu::BindGroupEntry {
                binding: matching::SCENE_BINDING,
                resource: scene.as_entire_binding(),
            }],
        })
    });
    if let Some(error) = pollster::block_on(scope.pop()) {
        return Err(RenderError::Validation(error.to_string()));
    }

    let (vertices, indices) = sphere_mesh(128, 64);
    let vertex_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("sphere vertices"),
        contents: bytemuck::cast_slice(&vertices),
        usage: wgpu::BufferUsages::VERTEX,
    });
    let index_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("sphere indices"),
        contents: bytemuck::cast_slice(&indices),
        usage: wgpu::BufferUsages::INDEX,
    });
    let extent = wgpu::Extent3d {
        width: size,
        height: size,
        depth_or_array_layers: 1,
    };
    let texture = |format, usage| {
        device.create_texture(&wgpu::TextureDescriptor {
            label: None,
            size: extent,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
        })
    };
    let colour = texture(
        colour_format,
        wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
    );
    let depth = texture(depth_format, wgpu::TextureUsages::RENDER_ATTACHMENT);
    let colour_view = colour.create_view(&Default::default());
    let depth_view = depth.create_view(&Default::default());
    // Rows of a texture copy are padded to 256 bytes.
    let row_bytes = 4 * size;
    let padded_row =
        row_bytes.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let readback = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: u64::from(padded_row) * u64::from(size),
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });

    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let [r, g, b, _] = BACKGROUND.map(|c| f64::from(c) / 255.0);
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("sphere"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &colour_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a: 1.0 }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &depth_view,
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
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(RipplesParams::GROUP, &bind_group, &[]);
        if let Some(scene) = &scene_bind_group {
            pass.set_bind_group(matching::SCENE_GROUP, scene, &[]);
        }
        pass.set_vertex_buffer(0, vertex_buffer.slice(..));
        pass.set_index_buffer(index_buffer.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..indices.len() as u32, 0, 0..1);
    }
    encoder.copy_texture_to_buffer(
        colour.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &readback,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded_row),
                rows_per_image: None,
            },
        },
        extent,
    );
    queue.submit([encoder.finish()]);
    let slice = readback.slice(..);
    let (sender, receiver) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |result| {
        let _ = sender.send(result);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| RenderError::Readback(e.to_string()))?;
    receiver
        .recv()
        .map_err(|e| RenderError::Readback(e.to_string()))?
        .map_err(|e| RenderError::Readback(e.to_string()))?;
    let mapped = slice
        .get_mapped_range()
        .map_err(|e| RenderError::Readback(e.to_string()))?;
    let mut pixels = Vec::with_capacity((row_bytes * size) as usize);
    for row in mapped.chunks(padded_row as usize).take(size as usize) {
        pixels.extend_from_slice(&row[..row_bytes as usize]);
    }
    drop(mapped);
    readback.unmap();
    image::RgbaImage::from_raw(size, size, pixels)
        .ok_or_else(|| RenderError::Readback("the pixel buffer has the wrong size".into()))
}
