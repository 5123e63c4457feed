//! Running generated WGSL on a real adapter through the shared compute host
//! (`wrinkle-gpu`: Vulkan, lavapipe where there is no GPU). Without an
//! adapter a test prints that it is skipped and passes, unless `CI=true`,
//! where it fails.

use std::sync::OnceLock;

use wrinkle_compiler::back::wgsl::{self, Options, Target};
use wrinkle_compiler::ir::{Module, ParamValues};
pub use wrinkle_gpu::{Bound, Gpu, Resource};

/// Points `XDG_RUNTIME_DIR` at a private temp dir (the Vulkan loader and
/// Mesa warn without one). Done once, before any adapter is created.
fn set_runtime_dir() {
    static DONE: OnceLock<()> = OnceLock::new();
    DONE.get_or_init(|| {
        if let Some(dir) = wrinkle_gpu::private_runtime_dir() {
            // SAFETY: set once, under a OnceLock, before wgpu reads the environment.
            unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
        }
    });
}

/// The adapter, or `None` after printing why the test is skipped (panics
/// instead under `CI=true`, or when the adapter fails otherwise).
pub fn gpu(test: &str) -> Option<Gpu> {
    set_runtime_dir();
    wrinkle_gpu::open_for_test(test).unwrap_or_else(|e| panic!("{test}: {e}"))
}

/// Runs `entry_point` of `wgsl` with `resources` over `workgroups` and
/// returns every `Output`'s bytes; panics with wgpu's message and the
/// shader on any error.
pub fn dispatch(
    gpu: &Gpu,
    wgsl: &str,
    entry_point: &str,
    resources: &[Bound<'_>],
    workgroups: [u32; 3],
) -> Vec<Vec<u8>> {
    gpu.run(wgsl, &[entry_point], resources, workgroups)
        .unwrap_or_else(|e| panic!("{e}\n{wgsl}"))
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
    let mut resources = vec![
        Bound::new(1, 0, Resource::Input(&point_bytes)),
        Bound::new(1, 1, Resource::Output(out_size)),
    ];
    if !module.params.is_empty() {
        resources.push(Bound::new(
            opts.group,
            opts.binding,
            Resource::Uniform(&params_bytes),
        ));
    }
    let workgroups = (points.len() as u32).div_ceil(64);
    let out = dispatch(gpu, &shader, "probe", &resources, [workgroups, 1, 1]);
    floats(&out[0])
        .chunks_exact(PROBE_VALUES)
        .map(|c| c.try_into().unwrap())
        .collect()
}
