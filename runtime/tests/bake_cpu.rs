//! CPU (JIT) bakes of analytic shaders against closed-form normals, every
//! pixel within one step; flat maps; the DirectX green flip; pixel centres
//! and the +v-up orientation; albedo; params; band edge cases; size limits.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod bake_support;

use bake_support::{assert_normals_within_one, bake, closed_form_normal, module};
use wrinkle_compiler::ir::{ConstValue, ParamValues};
use wrinkle_runtime::jit::JitShader;
use wrinkle_runtime::render::bake::{
    BakeError, BakeOptions, Convention, MAX_PIXELS, MAX_SIDE, bake_cpu, check_size, encode_normal,
    pixel_u, pixel_v,
};

const TWO_PI: f64 = std::f64::consts::TAU;

fn opts(width: u32, height: u32) -> BakeOptions {
    BakeOptions::new(width, height)
}

#[test]
fn bilinear_bakes_to_its_closed_form() {
    let maps = bake(
        "fn height(u: float, v: float) -> float { return 0.1 * u * v; }",
        &opts(61, 47),
    );
    let exact = assert_normals_within_one(&maps, |u, v| {
        closed_form_normal(0.1 * v, 0.1 * u, 1.0, Convention::OpenGl)
    });
    assert!(exact * 100 >= maps.normals.len() * 98, "{exact} exact");
    // The heights are F itself.
    for j in 0..47 {
        for i in 0..61 {
            let want = 0.1 * pixel_u(i, 61) * pixel_v(j, 47);
            let got = maps.heights[(j * 61 + i) as usize];
            assert!(
                (got - want).abs() <= 1e-7,
                "height ({i}, {j}): {got} vs {want}"
            );
        }
    }
}

#[test]
fn sine_bakes_to_its_closed_form() {
    let maps = bake(
        "fn height(u: float, v: float) -> float { return 0.05 * sin(6.2831853 * u); }",
        &opts(128, 9),
    );
    let exact = assert_normals_within_one(&maps, |u, _| {
        let f_u = 0.05 * TWO_PI * (TWO_PI * u).cos();
        closed_form_normal(f_u, 0.0, 1.0, Convention::OpenGl)
    });
    assert!(exact * 100 >= maps.normals.len() * 98, "{exact} exact");
    // The slope reaches the red channel in both directions.
    assert!(maps.normals.iter().any(|n| n[0] < 100));
    assert!(maps.normals.iter().any(|n| n[0] > 156));
}

#[test]
fn paraboloid_with_a_scale_bakes_to_its_closed_form() {
    let source = "fn height(u: float, v: float) -> float {
        let d = vec2(u, v) - 0.5;
        return 0.3 * dot(d, d);
    }";
    for (scale, convention) in [(2.5f32, Convention::OpenGl), (0.2, Convention::DirectX)] {
        let maps = bake(
            source,
            &BakeOptions {
                scale,
                convention,
                ..opts(50, 70)
            },
        );
        let exact = assert_normals_within_one(&maps, |u, v| {
            closed_form_normal(
                0.6 * (u - 0.5),
                0.6 * (v - 0.5),
                f64::from(scale),
                convention,
            )
        });
        assert!(exact * 100 >= maps.normals.len() * 98, "{exact} exact");
    }
}

#[test]
fn flat_shaders_bake_to_the_flat_normal_everywhere() {
    for source in [
        "fn height(u: float, v: float) -> float { return 0.0; }",
        "fn height(u: float, v: float) -> float { return 0.25; }",
    ] {
        for convention in [Convention::OpenGl, Convention::DirectX] {
            let maps = bake(
                source,
                &BakeOptions {
                    convention,
                    ..opts(33, 17)
                },
            );
            assert!(
                maps.normals.iter().all(|&n| n == [128, 128, 255]),
                "{source} ({convention:?})"
            );
        }
    }
    assert_eq!(
        encode_normal(0.0, 0.0, 1.0, Convention::OpenGl),
        [128, 128, 255]
    );
    assert_eq!(
        encode_normal(f32::NAN, 0.0, 1.0, Convention::OpenGl),
        [128, 128, 255]
    );
    assert_eq!(
        encode_normal(f32::INFINITY, 0.0, 1.0, Convention::DirectX),
        [128, 128, 255]
    );
}

#[test]
fn directx_flips_exactly_the_green_channel() {
    let source = "fn height(u: float, v: float) -> float {
        return 0.05 * sin(6.2831853 * u) * cos(9.0 * v) + 0.02 * v;
    }";
    let gl = bake(source, &opts(97, 89));
    let dx = bake(
        source,
        &BakeOptions {
            convention: Convention::DirectX,
            ..opts(97, 89)
        },
    );
    let mut mirrored = 0;
    for (a, b) in gl.normals.iter().zip(&dx.normals) {
        assert_eq!((a[0], a[2]), (b[0], b[2]), "red and blue are untouched");
        // 255 - g, except where n.y is zero: 127.5 rounds up to 128 both ways.
        let relation = a[1] + b[1] == 255 || (a[1] == 128 && b[1] == 128);
        assert!(relation, "OpenGL green {} vs DirectX green {}", a[1], b[1]);
        mirrored += usize::from(a[1] + b[1] == 255);
    }
    assert!(mirrored * 10 >= gl.normals.len() * 9, "{mirrored} mirrored");
    assert!(gl.normals.iter().any(|n| n[1] < 100) && gl.normals.iter().any(|n| n[1] > 156));
    // The relation in the encoder itself, across the whole range of F_v.
    for k in -2000..=2000 {
        let f_v = k as f32 * 1e-3;
        let a = encode_normal(0.3, f_v, 1.0, Convention::OpenGl);
        let b = encode_normal(0.3, f_v, 1.0, Convention::DirectX);
        assert_eq!((a[0], a[2]), (b[0], b[2]));
        if k == 0 {
            assert_eq!((a[1], b[1]), (128, 128));
        } else {
            assert_eq!(u16::from(a[1]) + u16::from(b[1]), 255, "F_v = {f_v}");
        }
    }
}

#[test]
fn pixel_centres_and_v_points_up_the_image() {
    let (w, h) = (4u32, 4u32);
    let maps = bake(
        "fn height(u: float, v: float) -> float { return 0.01 * v; }",
        &opts(w, h),
    );
    for j in 0..h {
        for i in 0..w {
            let want = 0.01 * (1.0 - (j as f32 + 0.5) / h as f32);
            let got = maps.heights[(j * w + i) as usize];
            assert!((got - want).abs() < 1e-8, "({i}, {j}): {got} vs {want}");
        }
    }
    // Top row largest: v = 0.875, 0.625, 0.375, 0.125 down the image.
    assert!((maps.heights[0] - 0.00875).abs() < 1e-8);
    assert!((maps.heights[12] - 0.00125).abs() < 1e-8);
    // The surface rises up the image, so the normal leans down it: OpenGL
    // green below the middle, the same in every pixel.
    let expected = closed_form_normal(0.0, 0.01, 1.0, Convention::OpenGl);
    assert_eq!(expected, [128, 126, 255]);
    assert!(maps.normals.iter().all(|&n| n == expected));
    // u runs along the row at the pixel centres.
    let along_u = bake(
        "fn height(u: float, v: float) -> float { return u; }",
        &opts(w, 2),
    );
    assert_eq!(&along_u.heights[..4], &[0.125, 0.375, 0.625, 0.875]);
    assert_eq!(&along_u.heights[4..], &[0.125, 0.375, 0.625, 0.875]);
    assert_eq!(pixel_u(0, 4), 0.125);
    assert_eq!(pixel_v(0, 4), 0.875);
    assert_eq!(pixel_v(3, 4), 0.125);
}

#[test]
fn asymmetric_shader_orients_both_axes() {
    // F rises to the right and up: red below 128 (leans left), green below
    // 128 in OpenGL (leans down), above 128 in DirectX.
    let source = "fn height(u: float, v: float) -> float { return 0.2 * u * u + 0.1 * v; }";
    let gl = bake(source, &opts(16, 16));
    let dx = bake(
        source,
        &BakeOptions {
            convention: Convention::DirectX,
            ..opts(16, 16)
        },
    );
    assert!(gl.normals.iter().all(|n| n[0] < 128 && n[1] < 128));
    assert!(dx.normals.iter().all(|n| n[0] < 128 && n[1] > 128));
    // Red falls along each row as the slope 0.4 u grows.
    for row in gl.normals.chunks(16) {
        assert!(row.windows(2).all(|p| p[1][0] <= p[0][0]));
        assert!(row[15][0] < row[0][0]);
    }
}

#[test]
fn albedo_bakes_the_shader_values_without_a_curve() {
    let source = "fn height(u: float, v: float) -> float { return 0.0; }
        fn albedo(u: float, v: float) -> vec3 { return vec3(u, v * 2.0 - 0.5, 0.5); }";
    let maps = bake(
        source,
        &BakeOptions {
            albedo: true,
            ..opts(40, 30)
        },
    );
    let albedo = maps.albedo.as_ref().expect("albedo baked");
    for j in 0..30 {
        for i in 0..40 {
            let u = f64::from(pixel_u(i, 40));
            let v = f64::from(pixel_v(j, 30));
            let want = [u, v * 2.0 - 0.5, 0.5].map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8);
            let got = albedo[(j * 40 + i) as usize];
            for c in 0..3 {
                assert!(
                    got[c].abs_diff(want[c]) <= 1,
                    "({i}, {j}): {got:?} vs {want:?}"
                );
            }
        }
    }
    // 0.5 is 127.5 levels: half away from zero gives 128; clamping gives 0 and 255.
    assert!(albedo.iter().all(|p| p[2] == 128));
    assert!(albedo.iter().any(|p| p[1] == 0) && albedo.iter().any(|p| p[1] == 255));
    // Without the flag no albedo is baked.
    assert!(bake(source, &opts(4, 4)).albedo.is_none());
}

#[test]
fn albedo_of_a_shader_without_one_is_an_error() {
    let m = module("fn height(u: float, v: float) -> float { return u; }");
    let shader = JitShader::compile(&m).unwrap();
    let err = bake_cpu(
        &shader,
        &ParamValues::defaults(&m),
        &BakeOptions {
            albedo: true,
            ..opts(4, 4)
        },
    )
    .unwrap_err();
    assert!(matches!(err, BakeError::MissingAlbedo), "{err}");
}

#[test]
fn params_reach_the_bake_and_wrong_params_are_refused() {
    let m = module(
        "param amp: float = 0.0;
         fn height(u: float, v: float) -> float { return amp * u; }",
    );
    let shader = JitShader::compile(&m).unwrap();
    let flat = bake_cpu(&shader, &ParamValues::defaults(&m), &opts(8, 8)).unwrap();
    assert!(flat.normals.iter().all(|&n| n == [128, 128, 255]));
    let tilted = ParamValues {
        values: vec![ConstValue::Float(vec![0.5])],
    };
    let maps = bake_cpu(&shader, &tilted, &opts(8, 8)).unwrap();
    let want = closed_form_normal(0.5, 0.0, 1.0, Convention::OpenGl);
    assert!(
        maps.normals.iter().all(|&n| n == want),
        "{:?}",
        maps.normals[0]
    );
    let wrong = ParamValues { values: vec![] };
    assert!(matches!(
        bake_cpu(&shader, &wrong, &opts(8, 8)),
        Err(BakeError::Jit(_))
    ));
}

#[test]
fn odd_shapes_cover_every_pixel() {
    // One pixel, one column (many rows per band), rows wider than a band,
    // and a band count that does not divide the height.
    let source = "fn height(u: float, v: float) -> float { return u + 10.0 * v; }";
    for (w, h) in [(1, 1), (1, 5000), (5000, 3), (4097, 2), (3, 1367)] {
        let maps = bake(source, &opts(w, h));
        assert_eq!(maps.heights.len(), (w * h) as usize);
        for (k, &got) in maps.heights.iter().enumerate() {
            let (i, j) = (k as u32 % w, k as u32 / w);
            let want = pixel_u(i, w) + 10.0 * pixel_v(j, h);
            assert!(
                (got - want).abs() <= 1e-5,
                "{w}×{h} pixel ({i}, {j}): {got} vs {want}"
            );
        }
        let want = closed_form_normal(1.0, 10.0, 1.0, Convention::OpenGl);
        assert!(maps.normals.iter().all(|&n| n == want));
    }
}

#[test]
fn absurd_sizes_and_scales_are_refused_before_allocating() {
    assert!(check_size(1, 1).is_ok());
    assert!(check_size(MAX_SIDE, MAX_SIDE).is_ok());
    for (w, h) in [(0, 10), (10, 0), (MAX_SIDE + 1, 1), (1, u32::MAX)] {
        assert!(
            matches!(check_size(w, h), Err(BakeError::Size(_))),
            "{w}×{h}"
        );
    }
    assert_eq!(u64::from(MAX_SIDE) * u64::from(MAX_SIDE), MAX_PIXELS);
    let m = module("fn height(u: float, v: float) -> float { return u; }");
    let shader = JitShader::compile(&m).unwrap();
    let params = ParamValues::defaults(&m);
    for scale in [0.0, -1.0, f32::NAN, f32::INFINITY] {
        let err = bake_cpu(
            &shader,
            &params,
            &BakeOptions {
                scale,
                ..opts(2, 2)
            },
        )
        .unwrap_err();
        assert!(matches!(err, BakeError::Options(_)), "scale {scale}: {err}");
    }
    // Refused without trying to allocate 16385 × 16385 × 16 bytes.
    let err = bake_cpu(&shader, &params, &opts(MAX_SIDE + 1, MAX_SIDE + 1)).unwrap_err();
    assert!(err.to_string().contains("16384"), "{err}");
}

#[test]
fn progress_counts_every_row_once() {
    use std::sync::atomic::{AtomicU32, Ordering};
    let m = module("fn height(u: float, v: float) -> float { return u * v; }");
    let shader = JitShader::compile(&m).unwrap();
    let rows = AtomicU32::new(0);
    wrinkle_runtime::render::bake::bake_cpu_with_progress(
        &shader,
        &ParamValues::defaults(&m),
        &opts(300, 211),
        &|n| {
            rows.fetch_add(n, Ordering::Relaxed);
        },
    )
    .unwrap();
    assert_eq!(rows.load(Ordering::Relaxed), 211);
}
