//! Running generated WGSL on a real adapter through wgpu (Vulkan; lavapipe
//! where there is no GPU). Without an adapter a test prints that it is
//! skipped and passes, unless `CI=true`, where it fails.

use std::sync::OnceLock;

use wgpu::util::DeviceExt;
use wrinkle_compiler::back::wgsl::{self, Options, Target};
use wrinkle_compiler::ir::{Module, ParamValues};

pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
}

/// Points `XDG_RUNTIME_DIR` at a private temp dir (the Vulkan loader and
/// Mesa warn without one). Done once, before any adapter is created.
fn set_runtime_dir() {
    static DONE: OnceLock<()> = OnceLock::new();
    DONE.get_or_init(|| {
        if std::env::var_os("XDG_RUNTIME_DIR").is_some() {
            return;
        }
        let dir = std::env::temp_dir().join(format!("wrinkle-xdg-{}", std::process::id()));
        if std::fs::create_dir_all(&dir).is_ok() {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
            // SAFETY: set once, under a OnceLock, before wgpu reads the environment.
            unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
        }
    });
}

/// The adapter, or `None` after printing why the test is skipped (panics
/// instead under `CI=true`).
pub fn gpu(test: &str) -> Option<Gpu> {
    set_runtime_dir();
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: wgpu::Backends::VULKAN,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    });
    let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::HighPerformance,
        ..Default::default()
    }));
    let adapter = match adapter {
        Ok(adapter) => adapter,
        Err(error) => {
            let message = format!("{test}: no Vulkan adapter ({error})");
            if std::env::var("CI").as_deref() == Ok("true") {
                panic!("{message}, and CI=true requires one");
            }
            eprintln!("{message}: skipped");
            return None;
        }
    };
    let info = adapter.get_info();
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("wrinkle test"),
        required_limits: adapter.limits(),
        ..Default::default()
    }))
    .expect("request_device");
    eprintln!(
        "{test}: running on {} ({:?}, {})",
        info.name, info.device_type, info.driver_info
    );
    Some(Gpu {
        device,
        queue,
        info,
    })
}

/// One resource of a compute dispatch.
pub enum Resource<'a> {
    Uniform(&'a [u8]),
    /// Read-only storage input.
    Input(&'a [u8]),
    /// Read-write storage output of this many bytes, read back after the run.
    Output(u64),
}

impl Gpu {
    /// Compiles `wgsl`, binds `groups[g]` as `(binding, resource)` lists,
    /// dispatches `entry_point` over `workgroups` and returns every
    /// `Output`'s bytes, in order. Panics with naga's message on a shader
    /// or pipeline error.
    pub fn dispatch(
        &self,
        wgsl: &str,
        entry_point: &str,
        groups: &[Vec<(u32, Resource<'_>)>],
        workgroups: [u32; 3],
    ) -> Vec<Vec<u8>> {
        let device = &self.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("generated"),
            source: wgpu::ShaderSource::Wgsl(wgsl.into()),
        });
        let mut layouts = Vec::new();
        let mut bind_groups = Vec::new();
        let mut outputs = Vec::new();
        let mut buffers = Vec::new();
        for resources in groups {
            let entries: Vec<wgpu::BindGroupLayoutEntry> = resources
                .iter()
                .map(|(binding, resource)| wgpu::BindGroupLayoutEntry {
                    binding: *binding,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: match resource {
                            Resource::Uniform(_) => wgpu::BufferBindingType::Uniform,
                            Resource::Input(_) => {
                                wgpu::BufferBindingType::Storage { read_only: true }
                            }
                            Resource::Output(_) => {
                                wgpu::BufferBindingType::Storage { read_only: false }
                            }
                        },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                })
                .collect();
            let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: None,
                entries: &entries,
            });
            let mut group_buffers = Vec::new();
            for (binding, resource) in resources {
                let buffer = match resource {
                    Resource::Uniform(bytes) => {
                        device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                            label: None,
                            contents: bytes,
                            usage: wgpu::BufferUsages::UNIFORM,
                        })
                    }
                    Resource::Input(bytes) => {
                        device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                            label: None,
                            contents: bytes,
                            usage: wgpu::BufferUsages::STORAGE,
                        })
                    }
                    Resource::Output(size) => {
                        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
                            label: None,
                            size: *size,
                            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                            mapped_at_creation: false,
                        });
                        outputs.push((buffer.clone(), *size));
                        buffer
                    }
                };
                group_buffers.push((*binding, buffer));
            }
            let entries: Vec<wgpu::BindGroupEntry> = group_buffers
                .iter()
                .map(|(binding, buffer)| wgpu::BindGroupEntry {
                    binding: *binding,
                    resource: buffer.as_entire_binding(),
                })
                .collect();
            bind_groups.push(device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: None,
                layout: &layout,
                entries: &entries,
            }));
            buffers.push(group_buffers);
            layouts.push(layout);
        }
        let layout_refs: Vec<Option<&wgpu::BindGroupLayout>> = layouts.iter().map(Some).collect();
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: None,
            bind_group_layouts: &layout_refs,
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(entry_point),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some(entry_point),
            compilation_options: Default::default(),
            cache: None,
        });
        if let Some(error) = pollster::block_on(scope.pop()) {
            panic!("wgpu rejected the shader or pipeline: {error}\n{wgsl}");
        }

        let mut encoder = device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(&pipeline);
            for (index, group) in bind_groups.iter().enumerate() {
                pass.set_bind_group(index as u32, group, &[]);
            }
            pass.dispatch_workgroups(workgroups[0], workgroups[1], workgroups[2]);
        }
        let mut readbacks = Vec::new();
        for (buffer, size) in &outputs {
            let readback = device.create_buffer(&wgpu::BufferDescriptor {
                label: None,
                size: *size,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            encoder.copy_buffer_to_buffer(buffer, 0, &readback, 0, *size);
            readbacks.push(readback);
        }
        self.queue.submit([encoder.finish()]);
        let mut results = Vec::new();
        for readback in &readbacks {
            let slice = readback.slice(..);
            slice.map_async(wgpu::MapMode::Read, |result| result.expect("map_async"));
            device
                .poll(wgpu::PollType::wait_indefinitely())
                .expect("device poll");
            results.push(slice.get_mapped_range().expect("mapped range").to_vec());
            readback.unmap();
        }
        drop(buffers);
        results
    }
}

/// Whether a GPU value is within SPEC's tolerance of the reference:
/// 1e-5 relative or 1e-6 absolute, whichever is larger (NaN matches NaN,
/// infinities match exactly).
pub fn close(gpu: f32, reference: f32) -> bool {
    if reference.is_nan() || gpu.is_nan() {
        return reference.is_nan() && gpu.is_nan();
    }
    if reference.is_infinite() || gpu.is_infinite() {
        return reference == gpu;
    }
    (gpu - reference).abs() <= (1e-5 * reference.abs()).max(1e-6)
}

pub const PROBE_N: [f32; 3] = [0.1, 0.2, 1.0];
pub const PROBE_DPDU: [f32; 3] = [1.0, 0.0, 0.1];
pub const PROBE_DPDV: [f32; 3] = [0.0, 2.0, 0.3];
/// Values written per point by [`probe_shader`].
pub const PROBE_VALUES: usize = 10;

/// The generated module plus a compute entry point that evaluates every
/// export at each point of `probe_points` (group 1) into `probe_out`.
pub fn probe_shader(module: &Module, opts: &Options) -> String {
    let text = String::from_utf8(wgsl::write(module, Target::Wgsl, opts).unwrap()).unwrap();
    let p = &opts.prefix;
    let albedo = if module.albedo.is_some() {
        format!("{p}albedo(uv)")
    } else {
        "vec3(0.0)".into()
    };
    let v = |a: [f32; 3]| format!("vec3<f32>({:?}, {:?}, {:?})", a[0], a[1], a[2]);
    format!(
        "{text}
@group(1) @binding(0) var<storage, read> probe_points: array<vec2<f32>>;
@group(1) @binding(1) var<storage, read_write> probe_out: array<f32>;

@compute @workgroup_size(64)
fn probe(@builtin(global_invocation_id) id: vec3<u32>) {{
    let k = id.x;
    if k >= arrayLength(&probe_points) {{ return; }}
    let uv = probe_points[k];
    let g = {p}height_grad(uv);
    let a = {albedo};
    let n = {p}bump_normal({}, {}, {}, uv);
    let at = k * {PROBE_VALUES}u;
    probe_out[at] = {p}height(uv);
    probe_out[at + 1u] = g.x;
    probe_out[at + 2u] = g.y;
    probe_out[at + 3u] = g.z;
    probe_out[at + 4u] = a.x;
    probe_out[at + 5u] = a.y;
    probe_out[at + 6u] = a.z;
    probe_out[at + 7u] = n.x;
    probe_out[at + 8u] = n.y;
    probe_out[at + 9u] = n.z;
}}
",
        v(PROBE_N),
        v(PROBE_DPDU),
        v(PROBE_DPDV)
    )
}

pub fn floats(bytes: &[u8]) -> Vec<f32> {
    bytemuck::pod_collect_to_vec(bytes)
}

/// Runs [`probe_shader`] over `points`; `PROBE_VALUES` floats per point.
pub fn run_probe(
    gpu: &Gpu,
    module: &Module,
    opts: &Options,
    params: &ParamValues,
    points: &[[f32; 2]],
) -> Vec<[f32; PROBE_VALUES]> {
    let shader = probe_shader(module, opts);
    let params_bytes = wgsl::pack_params(&module.params, params).unwrap();
    let point_bytes: Vec<u8> = bytemuck::cast_slice(points).to_vec();
    let out_size = (points.len() * PROBE_VALUES * 4) as u64;
    let mut group0 = Vec::new();
    if !module.params.is_empty() {
        group0.push((opts.binding, Resource::Uniform(&params_bytes)));
    }
    let groups = vec![
        group0,
        vec![
            (0, Resource::Input(&point_bytes)),
            (1, Resource::Output(out_size)),
        ],
    ];
    let workgroups = (points.len() as u32).div_ceil(64);
    let out = gpu.dispatch(&shader, "probe", &groups, [workgroups, 1, 1]);
    floats(&out[0])
        .chunks_exact(PROBE_VALUES)
        .map(|c| c.try_into().unwrap())
        .collect()
}
