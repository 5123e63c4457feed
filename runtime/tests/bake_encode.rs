//! The map encoders: 8-bit RGB PNG, the 16-bit height PNG spanning
//! 0..65535 with its range recorded, the float EXR round trip, and atomic
//! output (no truncated file, no temporary left behind, a clear error for a
//! missing folder).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod bake_support;
mod files_support;

use std::io::Cursor;

use bake_support::bake;
use files_support::entries;
use wrinkle_runtime::render::bake::{
    BakeError, BakeOptions, encode_unit, height_level, write_albedo_png, write_atomically,
    write_height_exr, write_height_png16, write_rgb_png,
};

struct Decoded {
    info_depth: png::BitDepth,
    color: png::ColorType,
    width: u32,
    height: u32,
    bytes: Vec<u8>,
    texts: Vec<(String, String)>,
    srgb: bool,
}

fn decode_png(data: &[u8]) -> Decoded {
    let mut decoder = png::Decoder::new(Cursor::new(data));
    decoder.set_transformations(png::Transformations::IDENTITY);
    let mut reader = decoder.read_info().unwrap();
    let mut bytes = vec![0; reader.output_buffer_size().unwrap()];
    let frame = reader.next_frame(&mut bytes).unwrap();
    bytes.truncate(frame.buffer_size());
    let info = reader.info();
    Decoded {
        info_depth: info.bit_depth,
        color: info.color_type,
        width: info.width,
        height: info.height,
        bytes,
        texts: info
            .uncompressed_latin1_text
            .iter()
            .map(|t| (t.keyword.clone(), t.text.clone()))
            .collect(),
        srgb: info.srgb.is_some(),
    }
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    files_support::temp_dir("bake", name)
}

#[test]
fn rgb_png_round_trips() {
    let (w, h) = (37u32, 11u32);
    let pixels: Vec<[u8; 3]> = (0..w * h)
        .map(|k| [(k % 256) as u8, (k * 7 % 256) as u8, (255 - k % 256) as u8])
        .collect();
    let mut out = Vec::new();
    write_rgb_png(&mut out, w, h, &pixels).unwrap();
    let d = decode_png(&out);
    assert_eq!((d.width, d.height), (w, h));
    assert_eq!(
        (d.color, d.info_depth),
        (png::ColorType::Rgb, png::BitDepth::Eight)
    );
    assert_eq!(d.bytes, pixels.as_flattened());
    assert!(!d.srgb, "a normal map is data, not colour");
    // The albedo map is the same bytes, marked sRGB.
    let mut albedo = Vec::new();
    write_albedo_png(&mut albedo, w, h, &pixels).unwrap();
    let a = decode_png(&albedo);
    assert!(a.srgb, "albedo carries an sRGB chunk");
    assert_eq!(a.bytes, pixels.as_flattened());
    // A length that does not fit the size is refused.
    assert!(matches!(
        write_rgb_png(&mut Vec::new(), w, h + 1, &pixels),
        Err(BakeError::Encode(_))
    ));
}

#[test]
fn height_png_is_16_bit_and_spans_the_full_range() {
    let maps = bake(
        "fn height(u: float, v: float) -> float { return 0.05 * sin(6.2831853 * u) + 0.01 * v; }",
        &BakeOptions::new(64, 48),
    );
    let mut out = Vec::new();
    let (min, max) = write_height_png16(&mut out, 64, 48, &maps.heights)
        .unwrap()
        .expect("a finite range");
    assert!(min < -0.04 && max > 0.05, "{min}..{max}");
    let d = decode_png(&out);
    assert_eq!(
        (d.color, d.info_depth),
        (png::ColorType::Grayscale, png::BitDepth::Sixteen)
    );
    let levels: Vec<u16> = d
        .bytes
        .chunks_exact(2)
        .map(|b| u16::from_be_bytes([b[0], b[1]]))
        .collect();
    assert_eq!(levels.len(), 64 * 48);
    assert_eq!(levels.iter().min(), Some(&0));
    assert_eq!(levels.iter().max(), Some(&65535));
    // Each level is the normalised height, and the order is kept.
    for (&level, &h) in levels.iter().zip(&maps.heights) {
        let t = (f64::from(h) - f64::from(min)) / (f64::from(max) - f64::from(min));
        assert!((f64::from(level) - t * 65535.0).abs() <= 0.5 + 1e-9);
    }
    let comment = d
        .texts
        .iter()
        .find(|(k, _)| k == "Comment")
        .expect("range chunk");
    assert_eq!(comment.1, format!("height range: {min}..{max}"));
}

#[test]
fn height_levels_handle_flat_and_non_finite_fields() {
    assert_eq!(height_level(1.0, 1.0, 1.0), 0);
    assert_eq!(height_level(f32::NAN, 0.0, 1.0), 0);
    assert_eq!(height_level(f32::INFINITY, 0.0, 1.0), 65535);
    assert_eq!(height_level(f32::NEG_INFINITY, 0.0, 1.0), 0);
    assert_eq!(height_level(0.5, 0.0, 1.0), 32768);
    let mut out = Vec::new();
    assert_eq!(
        write_height_png16(&mut out, 2, 2, &[0.3; 4]).unwrap(),
        Some((0.3, 0.3))
    );
    let d = decode_png(&out);
    assert!(d.bytes.iter().all(|&b| b == 0));
    let mut out = Vec::new();
    assert_eq!(
        write_height_png16(&mut out, 2, 1, &[f32::NAN; 2]).unwrap(),
        None
    );
}

#[test]
fn exr_round_trips_the_raw_heights() {
    use exr::prelude::*;
    let maps = bake(
        "fn height(u: float, v: float) -> float { return 0.1 * u * v - 0.02 + 1e-7 * u; }",
        &BakeOptions::new(45, 23),
    );
    let mut out = Cursor::new(Vec::new());
    write_height_exr(&mut out, 45, 23, &maps.heights).unwrap();
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_buffered(Cursor::new(out.into_inner()))
        .unwrap();
    assert_eq!(image.layer_data.len(), 1);
    let layer = &image.layer_data[0];
    assert_eq!((layer.size.0, layer.size.1), (45, 23));
    assert_eq!(layer.channel_data.list.len(), 1);
    let channel = &layer.channel_data.list[0];
    assert_eq!(channel.name, Text::from("Y"));
    let FlatSamples::F32(samples) = &channel.sample_data else {
        panic!("the channel is not f32");
    };
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(samples), bits(&maps.heights), "bit-exact round trip");
}

#[test]
fn atomic_writes_leave_no_truncated_file() {
    let dir = temp_dir("atomic");
    let target = dir.join("map.png");
    write_atomically(&target, |out| write_rgb_png(out, 1, 1, &[[1, 2, 3]])).unwrap();
    let first = std::fs::read(&target).unwrap();
    assert_eq!(decode_png(&first).bytes, vec![1, 2, 3]);
    // A writer that fails half-way leaves the old file and no temporary.
    let err = write_atomically(&target, |out| {
        use std::io::Write;
        out.write_all(b"\x89PNG half a file").unwrap();
        Err(BakeError::Encode("disk full, say".into()))
    })
    .unwrap_err();
    assert!(matches!(err, BakeError::Encode(_)));
    assert_eq!(std::fs::read(&target).unwrap(), first);
    assert_eq!(entries(&dir), vec!["map.png".to_string()]);
    // Renaming onto a folder fails after the encoder succeeded: still clean.
    std::fs::create_dir(dir.join("taken.png")).unwrap();
    let err = write_atomically(&dir.join("taken.png"), |out| {
        write_rgb_png(out, 1, 1, &[[0, 0, 0]])
    })
    .unwrap_err();
    assert!(matches!(err, BakeError::Io { .. }), "{err}");
    assert_eq!(
        entries(&dir),
        vec!["map.png".to_string(), "taken.png".to_string()]
    );
    // A missing folder is named.
    let err = write_atomically(&dir.join("nowhere/map.png"), |_| Ok(())).unwrap_err();
    assert!(err.to_string().contains("does not exist"), "{err}");
    assert!(err.to_string().contains("nowhere"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `encode_unit` rounds by hand; it must be `round(clamp(c, 0, 1)·255)`,
/// half away from zero, for every level's neighbourhood and its exact
/// halves (127.5/255 is the flat map's 128), with NaN as 0.
#[test]
fn unit_encoding_rounds_half_away_from_zero() {
    let reference = |c: f64| (c.clamp(0.0, 1.0) * 255.0).round() as u8;
    for level in 0..=510u32 {
        let half = f64::from(level) / 510.0;
        for c in [half, half.next_up(), half.next_down()] {
            assert_eq!(encode_unit(c), reference(c), "{c}");
        }
        let single = f64::from(f32::from_bits((half as f32).to_bits() + 1));
        assert_eq!(encode_unit(single), reference(single), "{single}");
    }
    assert_eq!(encode_unit(127.5 / 255.0), 128);
    assert_eq!(encode_unit(f64::NAN), 0);
    assert_eq!(encode_unit(-3.0), 0);
    assert_eq!(encode_unit(7.0), 255);
    let mut x = 0.123_456_789f64;
    for _ in 0..100_000 {
        x = (x * 3.7 + 0.31).fract();
        assert_eq!(encode_unit(x), reference(x), "{x}");
    }
}
