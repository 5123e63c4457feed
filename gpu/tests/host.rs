//! The compute host on a real adapter (lavapipe in CI): bind groups with
//! gaps, inputs and outputs in order, and typed errors instead of panics
//! for a bad shader and for work over the adapter's limits. Without an
//! adapter each test prints that it is skipped, unless `CI=true`.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use wrinkle_gpu::{Bound, Gpu, GpuError, Resource, open_for_test};

fn gpu(test: &str) -> Option<Gpu> {
    open_for_test(test).unwrap_or_else(|e| panic!("{test}: {e}"))
}

fn words(bytes: &[u8]) -> Vec<u32> {
    bytes
        .chunks_exact(4)
        .map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]))
        .collect()
}

/// Group 0 is left empty on purpose: the host must bind an empty layout
/// there for the kernel's group 2 to line up.
const SCALE: &str = "
@group(1) @binding(3) var<uniform> factor: vec4<u32>;
@group(2) @binding(0) var<storage, read> input: array<u32>;
@group(2) @binding(1) var<storage, read_write> scaled: array<u32>;
@group(2) @binding(2) var<storage, read_write> shifted: array<u32>;

@compute @workgroup_size(8)
fn scale(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x < arrayLength(&input) {
        scaled[id.x] = input[id.x] * factor.x;
    }
}

@compute @workgroup_size(8)
fn shift(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x < arrayLength(&input) {
        shifted[id.x] = input[id.x] + factor.y;
    }
}
";

#[test]
fn groups_inputs_and_outputs_line_up() {
    let Some(gpu) = gpu("groups_inputs_and_outputs_line_up") else {
        return;
    };
    let input: Vec<u32> = (0..20).collect();
    let input_bytes: Vec<u8> = input.iter().flat_map(|w| w.to_le_bytes()).collect();
    let factor: Vec<u8> = [3u32, 100, 0, 0]
        .iter()
        .flat_map(|w| w.to_le_bytes())
        .collect();
    let bytes = (input.len() * 4) as u64;
    // Listed out of group order: outputs come back in the order given.
    let resources = [
        Bound::new(2, 2, Resource::Output(bytes)),
        Bound::new(2, 0, Resource::Input(&input_bytes)),
        Bound::new(1, 3, Resource::Uniform(&factor)),
        Bound::new(2, 1, Resource::Output(bytes)),
    ];
    let out = gpu
        .run(SCALE, &["scale", "shift"], &resources, [3, 1, 1])
        .unwrap();
    assert_eq!(out.len(), 2);
    assert_eq!(
        words(&out[0]),
        input.iter().map(|x| x + 100).collect::<Vec<_>>()
    );
    assert_eq!(
        words(&out[1]),
        input.iter().map(|x| x * 3).collect::<Vec<_>>()
    );
}

#[test]
fn a_bad_shader_is_an_error_not_a_panic() {
    let Some(gpu) = gpu("a_bad_shader_is_an_error_not_a_panic") else {
        return;
    };
    let resources = [Bound::new(0, 0, Resource::Output(16))];
    let error = gpu
        .run(
            "@compute @workgroup_size(1) fn k() { let x: u32 = 1.5; }",
            &["k"],
            &resources,
            [1, 1, 1],
        )
        .unwrap_err();
    assert!(matches!(error, GpuError::Shader(_)), "{error:?}");
    // A missing entry point too.
    let error = gpu
        .run(SCALE, &["no_such_entry"], &[], [1, 1, 1])
        .unwrap_err();
    assert!(matches!(error, GpuError::Shader(_)), "{error:?}");
    // The device is still usable afterwards.
    let input = 7u32.to_le_bytes();
    let factor: Vec<u8> = [2u32, 1, 0, 0]
        .iter()
        .flat_map(|w| w.to_le_bytes())
        .collect();
    let resources = [
        Bound::new(1, 3, Resource::Uniform(&factor)),
        Bound::new(2, 0, Resource::Input(&input)),
        Bound::new(2, 1, Resource::Output(4)),
        Bound::new(2, 2, Resource::Output(4)),
    ];
    let out = gpu.run(SCALE, &["scale"], &resources, [1, 1, 1]).unwrap();
    assert_eq!(words(&out[0]), [14]);
}

#[test]
fn work_over_the_limits_is_refused_up_front() {
    let Some(gpu) = gpu("work_over_the_limits_is_refused_up_front") else {
        return;
    };
    let error = gpu
        .run(SCALE, &["scale"], &[], [u32::MAX, 1, 1])
        .unwrap_err();
    assert!(matches!(error, GpuError::Limits(_)), "{error:?}");
    let too_big = gpu.max_storage_bytes() + 4;
    let error = gpu
        .run(
            SCALE,
            &["scale"],
            &[Bound::new(2, 1, Resource::Output(too_big))],
            [1, 1, 1],
        )
        .unwrap_err();
    assert!(matches!(error, GpuError::Limits(_)), "{error:?}");
    assert!(
        error.to_string().contains("binding 1 of group 2"),
        "{error}"
    );
}
