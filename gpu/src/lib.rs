//! A small wgpu compute host: opening an adapter (a GPU, or Mesa's lavapipe
//! on the CPU, both through Vulkan), binding uniform and storage buffers in
//! bind groups, dispatching one or more entry points of a WGSL module and
//! reading the output buffers back.
//!
//! `wrinkle bake --gpu` runs the bake kernel through it, and the tests run
//! generated WGSL on a real adapter through it, so there is one host to
//! trust. Every wgpu failure becomes a [`GpuError`] with wgpu's message:
//! validation errors are caught with error scopes and an uncaptured-error
//! handler, so nothing here panics on a bad shader or an over-large buffer.

use std::fmt;
use std::sync::{Arc, Mutex, mpsc};

use wgpu::util::DeviceExt;

/// Everything that can go wrong on the GPU path.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum GpuError {
    /// No adapter: no GPU and no software Vulkan driver (lavapipe).
    NoAdapter(String),
    /// The adapter refused to open a device.
    Device(String),
    /// The work does not fit the adapter's limits.
    Limits(String),
    /// The shader or pipeline was rejected.
    Shader(String),
    /// Running or reading back failed.
    Run(String),
}

impl fmt::Display for GpuError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GpuError::NoAdapter(m) => write!(
                f,
                "no GPU adapter found ({m}); install a Vulkan driver (for example Mesa's \
                 lavapipe, package mesa-vulkan-drivers) or bake without --gpu"
            ),
            GpuError::Device(m) => write!(f, "the GPU adapter refused a device: {m}"),
            GpuError::Limits(m) => write!(f, "too large for this GPU adapter: {m}"),
            GpuError::Shader(m) => write!(f, "the GPU rejected the kernel: {m}"),
            GpuError::Run(m) => write!(f, "the GPU run failed: {m}"),
        }
    }
}

impl std::error::Error for GpuError {}

/// An opened adapter and device.
pub struct Gpu {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    /// Errors no scope caught (wgpu's default handler would panic on them).
    uncaptured: Arc<Mutex<Vec<String>>>,
}

impl fmt::Debug for Gpu {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Gpu")
            .field("adapter", &self.info.name)
            .finish_non_exhaustive()
    }
}

/// One buffer of a dispatch.
#[derive(Clone, Copy, Debug)]
pub enum Resource<'a> {
    /// A uniform buffer with these bytes.
    Uniform(&'a [u8]),
    /// A read-only storage buffer with these bytes.
    Input(&'a [u8]),
    /// A read-write storage buffer of this many bytes, read back afterwards.
    Output(u64),
}

/// A [`Resource`] at `@group(group) @binding(binding)`.
#[derive(Clone, Copy, Debug)]
pub struct Bound<'a> {
    pub group: u32,
    pub binding: u32,
    pub resource: Resource<'a>,
}

impl<'a> Bound<'a> {
    pub fn new(group: u32, binding: u32, resource: Resource<'a>) -> Self {
        Bound {
            group,
            binding,
            resource,
        }
    }
}

/// A private directory (mode 0700) for `XDG_RUNTIME_DIR`, which the Vulkan
/// loader and Mesa warn about when it is unset; `None` when it is set
/// already or the directory cannot be made. Setting the variable is left to
/// the caller: it must happen before any thread reads the environment.
pub fn private_runtime_dir() -> Option<std::path::PathBuf> {
    use std::os::unix::fs::PermissionsExt;
    if std::env::var_os("XDG_RUNTIME_DIR").is_some() {
        return None;
    }
    let dir = std::env::temp_dir().join(format!("wrinkle-xdg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).ok()?;
    std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700)).ok()?;
    Some(dir)
}

/// Opens an adapter for a test, or says why the test is skipped: `Ok(None)`
/// when there is no adapter (after printing that the test is skipped),
/// except under `CI=true`, where a missing adapter is an error, as is any
/// other failure.
pub fn open_for_test(test: &str) -> Result<Option<Gpu>, GpuError> {
    match Gpu::open() {
        Ok(gpu) => {
            eprintln!("{test}: running on {}", gpu.description());
            Ok(Some(gpu))
        }
        Err(GpuError::NoAdapter(why)) if std::env::var("CI").as_deref() != Ok("true") => {
            eprintln!("{test}: {}: skipped", GpuError::NoAdapter(why));
            Ok(None)
        }
        Err(e) => Err(e),
    }
}

impl Gpu {
    /// Opens the highest-performance Vulkan adapter (a GPU before lavapipe)
    /// with every limit it offers.
    pub fn open() -> Result<Gpu, GpuError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends: wgpu::Backends::VULKAN,
            ..wgpu::InstanceDescriptor::new_without_display_handle()
        });
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            ..Default::default()
        }))
        .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
        let info = adapter.get_info();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("wrinkle"),
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device(e.to_string()))?;
        let uncaptured = Arc::new(Mutex::new(Vec::new()));
        let sink = Arc::clone(&uncaptured);
        device.on_uncaptured_error(Arc::new(move |error: wgpu::Error| {
            if let Ok(mut errors) = sink.lock() {
                errors.push(error.to_string());
            }
        }));
        Ok(Gpu {
            device,
            queue,
            info,
            uncaptured,
        })
    }

    /// The adapter's name, device type and driver, for messages.
    pub fn description(&self) -> String {
        let driver = if self.info.driver_info.is_empty() {
            String::new()
        } else {
            format!(", {}", self.info.driver_info)
        };
        format!("{} ({:?}{driver})", self.info.name, self.info.device_type)
    }

    /// Whether the adapter is a software rasterizer (lavapipe).
    pub fn is_software(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }

    /// The largest storage buffer one binding may hold, in bytes.
    pub fn max_storage_bytes(&self) -> u64 {
        let limits = self.device.limits();
        limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size)
    }

    fn take_uncaptured(&self) -> Option<String> {
        let mut errors = self.uncaptured.lock().ok()?;
        if errors.is_empty() {
            None
        } else {
            Some(errors.drain(..).collect::<Vec<_>>().join("; "))
        }
    }

    /// Compiles `wgsl`, binds `resources` (every entry point sees all of
    /// them; groups with none get an empty layout), dispatches each of
    /// `entry_points` over `workgroups` in one submission and returns the
    /// bytes of every [`Resource::Output`], in the order given.
    pub fn run(
        &self,
        wgsl: &str,
        entry_points: &[&str],
        resources: &[Bound<'_>],
        workgroups: [u32; 3],
    ) -> Result<Vec<Vec<u8>>, GpuError> {
        let device = &self.device;
        let limits = device.limits();
        if let Some(&too_many) = workgroups
            .iter()
            .find(|&&n| n > limits.max_compute_workgroups_per_dimension)
        {
            return Err(GpuError::Limits(format!(
                "{too_many} workgroups in one dimension, the adapter allows {}",
                limits.max_compute_workgroups_per_dimension
            )));
        }
        let max_storage = self.max_storage_bytes();
        for bound in resources {
            let size = match bound.resource {
                Resource::Output(size) => size,
                Resource::Input(bytes) => bytes.len() as u64,
                Resource::Uniform(_) => 0,
            };
            if size > max_storage {
                return Err(GpuError::Limits(format!(
                    "binding {} of group {} needs a {size}-byte storage buffer, the adapter \
                     allows {max_storage}",
                    bound.binding, bound.group
                )));
            }
        }
        let groups = resources
            .iter()
            .map(|b| b.group.saturating_add(1))
            .max()
            .unwrap_or(0);
        if groups > limits.max_bind_groups {
            return Err(GpuError::Limits(format!(
                "{groups} bind groups, the adapter allows {}",
                limits.max_bind_groups
            )));
        }
        let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let memory = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let prepared = self.prepare(wgsl, entry_points, groups, resources, workgroups);
        let out_of_memory = pollster::block_on(memory.pop());
        let invalid = pollster::block_on(validation.pop());
        if let Some(error) = out_of_memory {
            return Err(GpuError::Limits(error.to_string()));
        }
        if let Some(error) = invalid {
            return Err(GpuError::Shader(error.to_string()));
        }
        if let Some(error) = self.take_uncaptured() {
            return Err(GpuError::Shader(error));
        }
        let readbacks = prepared?;
        self.read_back(&readbacks)
    }

    /// Builds the buffers, pipelines and commands and submits them;
    /// returns the readback buffers with their sizes.
    fn prepare(
        &self,
        wgsl: &str,
        entry_points: &[&str],
        groups: u32,
        resources: &[Bound<'_>],
        workgroups: [u32; 3],
    ) -> Result<Vec<(wgpu::Buffer, u64)>, GpuError> {
        let device = &self.device;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("wrinkle"),
            source: wgpu::ShaderSource::Wgsl(wgsl.into()),
        });
        let mut outputs = Vec::new();
        let buffers: Vec<wgpu::Buffer> = resources
            .iter()
            .map(|bound| match bound.resource {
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
                        size,
                        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                        mapped_at_creation: false,
                    });
                    outputs.push((buffer.clone(), size));
                    buffer
                }
            })
            .collect();
        let mut layouts = Vec::new();
        let mut bind_groups = Vec::new();
        for group in 0..groups {
            let members: Vec<(&Bound<'_>, &wgpu::Buffer)> = resources
                .iter()
                .zip(&buffers)
                .filter(|(bound, _)| bound.group == group)
                .collect();
            let layout_entries: Vec<wgpu::BindGroupLayoutEntry> = members
                .iter()
                .map(|(bound, _)| wgpu::BindGroupLayoutEntry {
                    binding: bound.binding,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: match bound.resource {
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
                entries: &layout_entries,
            });
            let entries: Vec<wgpu::BindGroupEntry> = members
                .iter()
                .map(|(bound, buffer)| wgpu::BindGroupEntry {
                    binding: bound.binding,
                    resource: buffer.as_entire_binding(),
                })
                .collect();
            bind_groups.push(device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: None,
                layout: &layout,
                entries: &entries,
            }));
            layouts.push(layout);
        }
        let layout_refs: Vec<Option<&wgpu::BindGroupLayout>> = layouts.iter().map(Some).collect();
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: None,
            bind_group_layouts: &layout_refs,
            immediate_size: 0,
        });
        let pipelines: Vec<wgpu::ComputePipeline> = entry_points
            .iter()
            .map(|entry| {
                device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(entry),
                    layout: Some(&pipeline_layout),
                    module: &module,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    cache: None,
                })
            })
            .collect();
        let mut encoder = device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            for pipeline in &pipelines {
                pass.set_pipeline(pipeline);
                for (index, group) in bind_groups.iter().enumerate() {
                    pass.set_bind_group(index as u32, group, &[]);
                }
                pass.dispatch_workgroups(workgroups[0], workgroups[1], workgroups[2]);
            }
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
            readbacks.push((readback, *size));
        }
        self.queue.submit([encoder.finish()]);
        Ok(readbacks)
    }

    fn read_back(&self, readbacks: &[(wgpu::Buffer, u64)]) -> Result<Vec<Vec<u8>>, GpuError> {
        let mut results = Vec::with_capacity(readbacks.len());
        for (readback, _) in readbacks {
            let slice = readback.slice(..);
            let (sender, receiver) = mpsc::channel();
            slice.map_async(wgpu::MapMode::Read, move |result| {
                let _ = sender.send(result);
            });
            self.device
                .poll(wgpu::PollType::wait_indefinitely())
                .map_err(|e| GpuError::Run(e.to_string()))?;
            match receiver.recv() {
                Ok(Ok(())) => {}
                Ok(Err(e)) => return Err(GpuError::Run(e.to_string())),
                Err(_) => return Err(GpuError::Run("the buffer was never mapped".into())),
            }
            let bytes = slice
                .get_mapped_range()
                .map_err(|e| GpuError::Run(e.to_string()))?
                .to_vec();
            readback.unmap();
            results.push(bytes);
        }
        if let Some(error) = self.take_uncaptured() {
            return Err(GpuError::Run(error));
        }
        Ok(results)
    }
}
