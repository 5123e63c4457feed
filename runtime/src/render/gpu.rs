//! Running WGSL compute kernels through wgpu: opening an adapter (a GPU, or
//! Mesa's lavapipe on the CPU, both through Vulkan), binding uniform and
//! storage buffers in one bind group, dispatching one or more entry points
//! of a module and reading the output buffers back.
//!
//! Every wgpu failure becomes a [`GpuError`] with wgpu's message: validation
//! errors are caught with error scopes and an uncaptured-error handler, so
//! nothing here panics on a bad shader or an over-large buffer.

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

/// One buffer of a dispatch, at a binding of the group given to [`Gpu::run`].
#[derive(Clone, Copy, Debug)]
pub enum Resource<'a> {
    /// A uniform buffer with these bytes.
    Uniform(&'a [u8]),
    /// A read-write storage buffer of this many bytes, read back afterwards.
    Output(u64),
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
            label: Some("wrinkle bake"),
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

    /// Compiles `wgsl`, binds `resources` in `group` (every entry point sees
    /// all of them), dispatches each of `entry_points` over `workgroups` in
    /// one submission and returns the bytes of every [`Resource::Output`],
    /// in order.
    pub fn run(
        &self,
        wgsl: &str,
        entry_points: &[&str],
        group: u32,
        resources: &[(u32, Resource<'_>)],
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
        if let Some((binding, size)) = resources.iter().find_map(|(binding, r)| match r {
            Resource::Output(size) if *size > self.max_storage_bytes() => Some((binding, size)),
            _ => None,
        }) {
            return Err(GpuError::Limits(format!(
                "binding {binding} needs a {size}-byte storage buffer, the adapter allows {}",
                self.max_storage_bytes()
            )));
        }
        let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let memory = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let prepared = self.prepare(wgsl, entry_points, group, resources, workgroups);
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
        group: u32,
        resources: &[(u32, Resource<'_>)],
        workgroups: [u32; 3],
    ) -> Result<Vec<(wgpu::Buffer, u64)>, GpuError> {
        let device = &self.device;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("wrinkle bake"),
            source: wgpu::ShaderSource::Wgsl(wgsl.into()),
        });
        let layout_entries: Vec<wgpu::BindGroupLayoutEntry> = resources
            .iter()
            .map(|(binding, resource)| wgpu::BindGroupLayoutEntry {
                binding: *binding,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: match resource {
                        Resource::Uniform(_) => wgpu::BufferBindingType::Uniform,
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
        let bind_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: None,
            entries: &layout_entries,
        });
        let mut buffers = Vec::new();
        let mut outputs = Vec::new();
        for (binding, resource) in resources {
            let buffer = match resource {
                Resource::Uniform(bytes) => {
                    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: None,
                        contents: bytes,
                        usage: wgpu::BufferUsages::UNIFORM,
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
            buffers.push((*binding, buffer));
        }
        let bind_entries: Vec<wgpu::BindGroupEntry> = buffers
            .iter()
            .map(|(binding, buffer)| wgpu::BindGroupEntry {
                binding: *binding,
                resource: buffer.as_entire_binding(),
            })
            .collect();
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &bind_layout,
            entries: &bind_entries,
        });
        // Groups below `group` are empty layouts, so the kernel's group number
        // is honoured.
        let empty = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: None,
            entries: &[],
        });
        let empty_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &empty,
            entries: &[],
        });
        let layouts: Vec<Option<&wgpu::BindGroupLayout>> = (0..=group)
            .map(|g| Some(if g == group { &bind_layout } else { &empty }))
            .collect();
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: None,
            bind_group_layouts: &layouts,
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
                for g in 0..group {
                    pass.set_bind_group(g, &empty_group, &[]);
                }
                pass.set_bind_group(group, &bind_group, &[]);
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
