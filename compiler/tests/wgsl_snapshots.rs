//! insta snapshots of the generated WGSL for a few representative programs,
//! so any change to the output (naming, layout, helpers, semantics) is a
//! visible, reviewed diff: `examples/ripples.bump` as `wrinkle compile`
//! writes it, the same with `--prefix` and a non-default group/binding,
//! `tests/shaders/ok/params.bump` (params of every type: the uniform's
//! vec3 alignment and padding), `tests/shaders/ok/nonfinite.bump` (NaN and
//! infinities made at run time) and a small program with the bake kernel.
//! Every snapshot is also re-parsed and validated by naga.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

use wrinkle_compiler::back::wgsl::{self, Options, Target};

/// The WGSL for the program at `path` (relative to the workspace root).
fn wgsl_of(path: &str, opts: Options) -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let source =
        std::fs::read_to_string(root.join(path)).unwrap_or_else(|e| panic!("reading {path}: {e}"));
    let compiled = wrinkle_compiler::compile(&source, path)
        .unwrap_or_else(|e| panic!("{path} does not compile:\n{}", e.render()));
    let opts = Options {
        source_name: path.to_string(),
        ..opts
    };
    let text = wgsl::write_wgsl(&compiled.module, &opts).unwrap_or_else(|e| panic!("{path}: {e}"));
    let reparsed = naga::front::wgsl::parse_str(&text)
        .unwrap_or_else(|e| panic!("{path}: re-parse: {}", e.emit_to_string(&text)));
    wgsl::validate(&reparsed).unwrap_or_else(|e| panic!("{path}: re-validate: {e}"));
    assert_eq!(
        text.as_bytes(),
        wgsl::write(&compiled.module, Target::Wgsl, &opts).unwrap(),
        "write_wgsl and write(Target::Wgsl) agree"
    );
    text
}

#[test]
fn ripples() {
    insta::assert_snapshot!(wgsl_of("examples/ripples.bump", Options::default()));
}

#[test]
fn ripples_with_prefix_group_and_binding() {
    let text = wgsl_of(
        "examples/ripples.bump",
        Options {
            prefix: "ripples_".into(),
            group: 1,
            binding: 2,
            ..Options::default()
        },
    );
    assert!(text.contains("fn ripples_height_grad("));
    assert!(text.contains("@group(1) @binding(2)"));
    insta::assert_snapshot!(text);
}

#[test]
fn params_of_every_type() {
    let text = wgsl_of("tests/shaders/ok/params.bump", Options::default());
    // WGSL uniform layout: the vec3 at a 16-byte boundary, the vec4 after it.
    assert!(text.contains("struct Params"));
    insta::assert_snapshot!(text);
}

#[test]
fn nonfinite_constants_at_run_time() {
    let text = wgsl_of("tests/shaders/ok/nonfinite.bump", Options::default());
    assert!(text.contains("bitcast<f32>"));
    insta::assert_snapshot!(text);
}

#[test]
fn bake_kernel() {
    let text = wgsl_of(
        "compiler/tests/programs/bake_dome.bump",
        Options {
            bake_kernel: true,
            ..Options::default()
        },
    );
    assert!(text.contains("@compute @workgroup_size(8, 8, 1)"));
    insta::assert_snapshot!(text);
}
