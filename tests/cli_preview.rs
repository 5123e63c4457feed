//! End-to-end tests of `wrinkle preview`: PNG on standard output, atomic
//! file output, refused sizes, param, mesh and tessellation checks,
//! displacement and OBJ meshes end to end.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

#[path = "support/cli.rs"]
mod cli_support;

use cli_support::{stderr, wrinkle};

const RIPPLE: &str = "param freq: float = 30.0 in 1.0..100.0;
fn height(u: float, v: float) -> float { return 0.01 * sin(u * freq); }\n";

const PNG_MAGIC: &[u8] = b"\x89PNG\r\n\x1a\n";

/// Width and height from a PNG's IHDR.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    (w, h)
}

#[test]
fn preview_writes_a_png_to_standard_output() {
    let o = wrinkle(
        &[
            "preview", "-", "-o", "-", "--size", "40x24", "--spp", "1", "--quiet",
        ],
        Some(RIPPLE),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(o.stdout.starts_with(PNG_MAGIC));
    assert_eq!(png_size(&o.stdout), (40, 24));
}

#[test]
fn compare_is_three_panels_wide() {
    let o = wrinkle(
        &[
            "preview",
            "-",
            "-o",
            "-",
            "--size",
            "30",
            "--spp",
            "1",
            "--compare",
            "--shape",
            "plane",
        ],
        Some(RIPPLE),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(png_size(&o.stdout), (90, 30));
}

#[test]
fn preview_writes_files_atomically_beside_the_target() {
    let dir = std::env::temp_dir().join(format!("wrinkle-cli-preview-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("ripple.png");
    let out_s = out.to_str().unwrap();
    for shape in ["sphere", "plane", "cylinder", "torus"] {
        for mode in ["bump", "flat", "normals", "height"] {
            let o = wrinkle(
                &[
                    "preview", "-", "-o", out_s, "--size", "24", "--spp", "2", "--shape", shape,
                    "--mode", mode,
                ],
                Some(RIPPLE),
            );
            assert!(o.status.success(), "{shape} {mode}: {}", stderr(&o));
            let bytes = std::fs::read(&out).unwrap();
            assert!(bytes.starts_with(PNG_MAGIC));
        }
    }
    // Only the image is left: no temporary files.
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["ripple.png"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn absurd_sizes_are_refused_before_any_work() {
    for size in ["20000x10", "16384x16385", "0x5", "16384x16384x"] {
        let o = wrinkle(&["preview", "-", "-o", "-", "--size", size], Some(RIPPLE));
        assert_eq!(o.status.code(), Some(1), "{size}");
        assert!(
            stderr(&o).contains("--size") || stderr(&o).contains("image size"),
            "{size}: {}",
            stderr(&o)
        );
        assert!(o.stdout.is_empty());
    }
    let o = wrinkle(
        &[
            "preview",
            "-",
            "-o",
            "-",
            "--size",
            "16384x16384",
            "--compare",
        ],
        Some(RIPPLE),
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("too large"), "{}", stderr(&o));
}

#[test]
fn bad_params_meshes_and_tessellations_are_clear_errors() {
    let o = wrinkle(
        &["preview", "-", "-o", "-", "--param", "freq=500"],
        Some(RIPPLE),
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("freq"), "{}", stderr(&o));
    let o = wrinkle(&["preview", "-", "--size", "8"], Some(RIPPLE));
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("-o"), "{}", stderr(&o));
    let o = wrinkle(
        &["preview", "-", "-o", "-", "--mesh", "no/such/mesh.obj"],
        Some(RIPPLE),
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("no/such/mesh.obj"), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
    let o = wrinkle(
        &[
            "preview",
            "-",
            "-o",
            "-",
            "--mesh",
            "runtime/tests/assets/no_uvs.obj",
        ],
        Some(RIPPLE),
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("texture coordinates"), "{}", stderr(&o));
    for tess in ["1", "5000"] {
        let o = wrinkle(
            &[
                "preview", "-", "-o", "-", "--mode", "displace", "--tess", tess,
            ],
            Some(RIPPLE),
        );
        assert_eq!(o.status.code(), Some(1), "--tess {tess}");
        assert!(stderr(&o).contains("--tess"), "{}", stderr(&o));
    }
}

#[test]
fn displacement_and_meshes_render() {
    for args in [
        &["--mode", "displace"][..],
        &["--mode", "displace", "--tess", "64", "--shape", "torus"][..],
        &["--mesh", "runtime/tests/assets/cube.obj"][..],
        &[
            "--mesh",
            "runtime/tests/assets/cube.obj",
            "--mode",
            "displace",
        ][..],
    ] {
        let mut all = vec![
            "preview", "-", "-o", "-", "--size", "48x32", "--spp", "4", "--quiet",
        ];
        all.extend_from_slice(args);
        let o = wrinkle(&all, Some(RIPPLE));
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        assert!(o.stdout.starts_with(PNG_MAGIC), "{args:?}");
        assert_eq!(png_size(&o.stdout), (48, 32), "{args:?}");
    }
}

#[test]
fn diagnostics_fail_the_preview() {
    let o = wrinkle(
        &["preview", "-", "-o", "-"],
        Some("fn height(u: float, v: float) -> float { return u +; }\n"),
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("<stdin>"), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
}

/// No command replaces the shader it reads: a preview of a source named
/// `*.png` (whose default output is itself), or `-o`, a bake map or another
/// path to the same file naming the source, is refused, and the source is
/// left as it was (`compile -o` and the bake maps used to overwrite it).
#[test]
fn no_command_overwrites_its_own_source() {
    let dir = std::env::temp_dir().join(format!("wrinkle-cli-self-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    let source = dir.join("ripple.png");
    std::fs::write(&source, RIPPLE).unwrap();
    let path = source.to_str().unwrap();
    let roundabout = dir.join("sub/../ripple.png");
    let roundabout = roundabout.to_str().unwrap();
    for args in [
        vec!["preview", path, "--size", "16"],
        vec!["preview", path, "-o", path, "--size", "16"],
        vec!["compile", path, "-o", path],
        vec!["compile", path, "--target", "spv", "-o", roundabout],
        vec!["bake", path, "--normal-map", path, "--size", "4"],
        vec!["bake", path, "--height-map", roundabout, "--size", "4"],
        vec!["bake", path, "--albedo-map", path, "--size", "4"],
    ] {
        let o = wrinkle(&args, None);
        assert_eq!(o.status.code(), Some(1), "{args:?}");
        assert!(
            stderr(&o).contains("is the source file itself"),
            "{}",
            stderr(&o)
        );
        assert_eq!(std::fs::read_to_string(&source).unwrap(), RIPPLE);
    }
}
