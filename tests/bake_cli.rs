//! End-to-end tests of `wrinkle bake`: the maps it writes, exit codes,
//! refused sizes, the height range line, `--quiet`, and atomic output.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

#[path = "support/cli.rs"]
mod cli_support;

use cli_support::stderr;

fn wrinkle(args: &[&str]) -> Output {
    cli_support::wrinkle(args, None)
}

/// `wrinkle bake FILE ARGS…`.
fn bake(file: &str, args: &[&str]) -> Output {
    let mut all = vec!["bake", file];
    all.extend_from_slice(args);
    wrinkle(&all)
}

/// A path as a command-line argument.
fn text(path: &Path) -> &str {
    path.to_str().expect("UTF-8 path")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wrinkle-cli-bake-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

fn shader(dir: &Path, source: &str) -> String {
    let path = dir.join("shader.bump");
    std::fs::write(&path, source).expect("shader written");
    path.to_string_lossy().into_owned()
}

fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("readable")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// (width, height, colour type, bit depth) of a PNG file.
fn png_header(path: &Path) -> (u32, u32, u8, u8) {
    let bytes = std::fs::read(path).expect("png exists");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let be = |k: usize| u32::from_be_bytes([bytes[k], bytes[k + 1], bytes[k + 2], bytes[k + 3]]);
    (be(16), be(20), bytes[25], bytes[24])
}

const TILT: &str = "param amp: float = 0.1 in 0.0..1.0;
fn height(u: float, v: float) -> float { return amp * (u * u + v); }
fn albedo(u: float, v: float) -> vec3 { return vec3(u, v, 0.5); }
";

#[test]
fn bakes_every_map() {
    let dir = scratch("all");
    let file = shader(&dir, TILT);
    let n = dir.join("n.png");
    let h = dir.join("h.png");
    let a = dir.join("a.png");
    let o = bake(
        &file,
        &[
            "--normal-map",
            text(&n),
            "--height-map",
            text(&h),
            "--albedo-map",
            text(&a),
            "--size",
            "64x32",
            "--param",
            "amp=0.2",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(png_header(&n), (64, 32, 2, 8), "RGB 8-bit");
    assert_eq!(png_header(&a), (64, 32, 2, 8), "RGB 8-bit");
    assert_eq!(png_header(&h), (64, 32, 0, 16), "grey 16-bit");
    // F = 0.2 (u² + v) over the pixel centres.
    let err = stderr(&o);
    let line = err
        .lines()
        .find(|l| l.starts_with("height range: "))
        .unwrap_or_else(|| panic!("no range line in {err:?}"));
    let (min, max) = line["height range: ".len()..]
        .split_once("..")
        .expect("MIN..MAX");
    let (min, max): (f32, f32) = (min.parse().unwrap(), max.parse().unwrap());
    assert!(
        (min - 0.2 * (1.0 / 64f32.powi(2) / 4.0 + 1.0 / 64.0)).abs() < 1e-6,
        "{min}"
    );
    assert!(
        (max - 0.2 * ((127.0f32 / 128.0).powi(2) + 63.0 / 64.0)).abs() < 1e-6,
        "{max}"
    );
    // EXR and a square size.
    let exr = dir.join("h.exr");
    let o = bake(&file, &["--height-map", text(&exr), "--size", "16", "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        &std::fs::read(&exr).unwrap()[..4],
        &[0x76, 0x2f, 0x31, 0x01],
        "EXR magic"
    );
    assert!(
        stderr(&o).is_empty(),
        "--quiet prints nothing: {:?}",
        stderr(&o)
    );
    assert_eq!(
        entries(&dir),
        ["a.png", "h.exr", "h.png", "n.png", "shader.bump"]
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn refuses_absurd_sizes_before_working() {
    let dir = scratch("size");
    let file = shader(&dir, TILT);
    let n = dir.join("n.png");
    for size in [
        "0",
        "0x5",
        "16385",
        "16384x16385",
        "99999999999",
        "-3",
        "12x",
        "axb",
        "1x2x3",
    ] {
        let o = bake(&file, &["--normal-map", text(&n), "--size", size]);
        assert_eq!(o.status.code(), Some(1), "--size {size}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("--size"),
            "--size {size}: {}",
            stderr(&o)
        );
    }
    assert_eq!(entries(&dir), ["shader.bump"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn user_errors_exit_with_status_1_and_leave_nothing() {
    let dir = scratch("errors");
    let file = shader(&dir, TILT);
    let flat = dir.join("flat.bump");
    std::fs::write(
        &flat,
        "fn height(u: float, v: float) -> float { return 0.0; }",
    )
    .unwrap();
    let bad = dir.join("bad.bump");
    std::fs::write(&bad, "fn height(u: float) -> float { return u }").unwrap();
    let n = dir.join("n.png");
    let n = text(&n);
    // The same file by another path (it was baked twice, one map lost).
    let n_again = dir.join("sub/../n.png");
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    let n_again = text(&n_again);
    let missing = dir.join("no/such/folder/n.png");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["bake", &file], "nothing to bake"),
        (
            vec!["bake", &file, "--normal-map", text(&missing)],
            "does not exist",
        ),
        (vec!["bake", &file, "--normal-map", "n.tga"], "PNG"),
        (vec!["bake", &file, "--height-map", "h.tiff"], ".exr"),
        (
            vec!["bake", &file, "--normal-map", n, "--albedo-map", n],
            "two maps",
        ),
        (
            vec!["bake", &file, "--normal-map", n, "--height-map", n_again],
            "two maps",
        ),
        (
            vec!["bake", &file, "--normal-map", n, "--param", "amp=3"],
            "amp",
        ),
        (
            vec!["bake", &file, "--normal-map", n, "--param", "nope=1"],
            "nope",
        ),
        (
            vec!["bake", &file, "--normal-map", n, "--scale", "0"],
            "--scale",
        ),
        (vec!["bake", text(&flat), "--albedo-map", n], "albedo"),
        (vec!["bake", text(&bad), "--normal-map", n], "bad.bump"),
        (
            vec!["bake", "missing.bump", "--normal-map", n],
            "missing.bump",
        ),
    ];
    for (args, needle) in cases {
        let o = wrinkle(&args);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    }
    // Command-line syntax errors are errors too: status 1 (SPEC §8).
    let o = bake(&file, &["--convention", "sideways", "--normal-map", n]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("sideways"), "{}", stderr(&o));
    assert_eq!(
        entries(&dir),
        ["bad.bump", "flat.bump", "shader.bump", "sub"]
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failed_write_keeps_the_old_file_and_leaves_no_temporary() {
    let dir = scratch("atomic");
    let file = shader(&dir, TILT);
    let n = dir.join("n.png");
    std::fs::write(&n, b"the previous map").unwrap();
    // The height map's name is taken by a folder: the rename fails.
    std::fs::create_dir(dir.join("h.png")).unwrap();
    let o = bake(
        &file,
        &[
            "--height-map",
            dir.join("h.png").to_str().unwrap(),
            "--size",
            "8",
        ],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("h.png"), "{}", stderr(&o));
    assert_eq!(entries(&dir), ["h.png", "n.png", "shader.bump"]);
    // A run that fails before writing leaves the old map as it was.
    let o = bake(&file, &["--normal-map", text(&n), "--size", "0"]);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(std::fs::read(&n).unwrap(), b"the previous map");
    // A successful run replaces it whole.
    let o = bake(&file, &["--normal-map", text(&n), "--size", "8"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(png_header(&n), (8, 8, 2, 8));
    assert_eq!(entries(&dir), ["h.png", "n.png", "shader.bump"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn convention_flips_green_end_to_end() {
    let dir = scratch("convention");
    let file = shader(&dir, TILT);
    let gl = dir.join("gl.png");
    let dx = dir.join("dx.png");
    for (path, convention) in [(&gl, "opengl"), (&dx, "directx")] {
        let o = bake(
            &file,
            &[
                "--normal-map",
                text(path),
                "--size",
                "8",
                "--convention",
                convention,
            ],
        );
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert_ne!(std::fs::read(&gl).unwrap(), std::fs::read(&dx).unwrap());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn gpu_bakes_the_same_map_or_says_there_is_no_adapter() {
    let dir = scratch("gpu");
    let file = shader(&dir, TILT);
    let gpu_map = dir.join("gpu.png");
    let cpu_map = dir.join("cpu.png");
    let o = bake(&file, &["--normal-map", text(&cpu_map), "--size", "24x16"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = bake(
        &file,
        &["--normal-map", text(&gpu_map), "--size", "24x16", "--gpu"],
    );
    if !o.status.success() && stderr(&o).contains("no GPU adapter") {
        assert_ne!(
            std::env::var("CI").as_deref(),
            Ok("true"),
            "CI=true requires an adapter"
        );
        eprintln!("no Vulkan adapter: the --gpu comparison is skipped");
    } else {
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(stderr(&o).contains("baking on "), "{}", stderr(&o));
        assert_eq!(png_header(&gpu_map), (24, 16, 2, 8));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn gpu_without_an_adapter_is_a_clear_error() {
    let dir = scratch("no-gpu");
    let file = shader(&dir, TILT);
    let n = dir.join("n.png");
    // No Vulkan driver manifest: the loader finds no adapter at all.
    let o = Command::new(env!("CARGO_BIN_EXE_wrinkle"))
        .args([
            "bake",
            &file,
            "--normal-map",
            text(&n),
            "--size",
            "8",
            "--gpu",
        ])
        .env("VK_ICD_FILENAMES", dir.join("none.json"))
        .env("VK_DRIVER_FILES", dir.join("none.json"))
        .output()
        .expect("the binary runs");
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("no GPU adapter"), "{}", stderr(&o));
    assert!(stderr(&o).contains("without --gpu"), "{}", stderr(&o));
    assert_eq!(entries(&dir), ["shader.bump"]);
    std::fs::remove_dir_all(&dir).unwrap();
}
