//! End-to-end tests of the `wrinkle` binary: output formats, exit codes,
//! standard input, and the param checks of `--param`.

#[path = "support/cli.rs"]
mod cli_support;

use cli_support::{stderr, stdout, wrinkle};

const PRODUCT: &str = "fn height(u: float, v: float) -> float { return u * v; }\n";

#[test]
fn eval_prints_shortest_round_trip_numbers() {
    let o = wrinkle(
        &[
            "eval",
            "-",
            "--at",
            "0.5,0.25",
            "--at",
            "-0.3,0.5",
            "--backend",
            "interp",
        ],
        Some(PRODUCT),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        stdout(&o),
        "0.5 0.25 0.125 0.25 0.5\n-0.3 0.5 -0.15 0.5 -0.3\n"
    );
}

#[test]
fn eval_json_uses_strings_for_non_finite_numbers() {
    let src = "fn height(u: float, v: float) -> float { return log(u) + 0.0 * v; }\n";
    let o = wrinkle(
        &["eval", "-", "--at", "0,1", "--at", "1,2", "--json"],
        Some(src),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines[0], r#"{"u":0,"v":1,"height":"-inf","du":0,"dv":0}"#);
    assert_eq!(lines[1], r#"{"u":1,"v":2,"height":0,"du":1,"dv":0}"#);
}

#[test]
fn eval_of_the_ripples_example_matches_f64() {
    let o = wrinkle(&["eval", "examples/ripples.bump", "--at", "0.3,0.7"], None);
    assert!(o.status.success(), "{}", stderr(&o));
    let nums: Vec<f64> = stdout(&o)
        .split_whitespace()
        .map(|x| x.parse().unwrap())
        .collect();
    // Computed in f64: F = 0.01 sin(40 d) exp(-3 d), d = |(u,v) - 0.5|.
    let expect = [
        0.3,
        0.7,
        -0.004065655097846668,
        -0.04649441051043576,
        0.04649441051477257,
    ];
    for (i, (g, e)) in nums.iter().zip(expect).enumerate() {
        // F to 1e-6 relative, derivatives to 1e-5 (SPEC asks ~1e-4).
        let tol = if i < 3 { 1e-6 } else { 1e-5 };
        assert!((g - e).abs() <= tol * e.abs(), "{g} vs {e}");
    }
}

/// `--param off=1` on a `vec2` splats, as `vec2(1.0)` would (documented in
/// docs/language.md): both components of the param become 1.
#[test]
fn one_number_splats_to_a_vector_param() {
    let src = "param off: vec3 = vec3(0.0);\nfn height(u: float, v: float) -> float { return off.x + 10.0 * off.y + 100.0 * off.z; }\n";
    let height = |param: &str| -> f32 {
        let o = wrinkle(
            &["eval", "-", "--at", "0.5,0.5", "--param", param],
            Some(src),
        );
        assert!(o.status.success(), "{param}: {}", stderr(&o));
        stdout(&o)
            .split_whitespace()
            .nth(2)
            .unwrap()
            .parse()
            .unwrap()
    };
    assert_eq!(height("off=2"), 222.0);
    assert_eq!(height("off=2,2,2"), 222.0);
    assert_eq!(height("off=1,2,3"), 321.0);
}

#[test]
fn params_are_checked_with_clear_messages() {
    let src = "param freq: float = 4.0 in 1.0..10.0;\nparam off: vec2 = vec2(0.0);\nparam n: int = 2 in 0..8;\nfn height(u: float, v: float) -> float { return sin(u * freq) + off.x * float(n); }\n";
    let ok = wrinkle(
        &[
            "eval", "-", "--at", "0.5,0.5", "--param", "freq=2", "--param", "off=1,2", "--param",
            "n=3",
        ],
        Some(src),
    );
    assert!(ok.status.success(), "{}", stderr(&ok));
    let f: f32 = stdout(&ok)
        .split_whitespace()
        .nth(2)
        .unwrap()
        .parse()
        .unwrap();
    assert!((f - (1.0f32.sin() + 3.0)).abs() < 1e-6);
    for (arg, needle) in [
        ("freq=20", "outside its range 1..10"),
        ("freq=nan", "not a finite number"),
        ("freq=inf", "not a finite number"),
        ("n=1.5", "is `int`"),
        ("off=1,2,3", "is `vec2`"),
        ("frq=2", "unknown param `frq`"),
        (
            "frq=2",
            "valid params: freq: float = 4 in 1..10, off: vec2 = 0,0, n: int = 2 in 0..8",
        ),
        ("freq", "expected NAME=VALUE"),
    ] {
        let o = wrinkle(&["eval", "-", "--at", "0.5,0.5", "--param", arg], Some(src));
        assert_eq!(o.status.code(), Some(1), "{arg}");
        assert!(stderr(&o).contains(needle), "{arg}: {}", stderr(&o));
    }
}

#[test]
fn check_reports_diagnostics_with_exit_status_one() {
    let o = wrinkle(
        &["check", "-"],
        Some("fn height(u: float, v: float) -> float {\n    return lenght(u);\n}\n"),
    );
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(
        err.contains("error: cannot find function `lenght`"),
        "{err}"
    );
    assert!(err.contains("--> <stdin>:2:12"), "{err}");
    assert!(err.contains("did you mean `length`?"), "{err}");
    let ok = wrinkle(&["check", "examples/ripples.bump"], None);
    assert!(ok.status.success(), "{}", stderr(&ok));
}

#[test]
fn check_json_emits_one_line_per_diagnostic() {
    let o = wrinkle(
        &["check", "-", "--format", "json"],
        Some("fn height(u: float, v: float) -> float {\n    return a + b;\n}\n"),
    );
    assert_eq!(o.status.code(), Some(1));
    let out = stdout(&o);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 2, "{out}");
    assert_eq!(
        lines[0],
        r#"{"file":"<stdin>","line":2,"column":12,"end_line":2,"end_column":13,"end":{"line":2,"column":13},"severity":"error","message":"cannot find `a` in this scope"}"#
    );
}

#[test]
fn check_json_lines_parse_and_locate_each_diagnostic() {
    let source = "param k: float = 1.0;\nfn height(u: float, v: float) -> float {\n    let s = \"x\";\n    return k * missing_name;\n}\n";
    let o = wrinkle(&["check", "-", "--format", "json"], Some(source));
    assert_eq!(o.status.code(), Some(1));
    // Human text goes nowhere in JSON mode: stdout is only JSON lines.
    let out = stdout(&o);
    assert!(!out.is_empty());
    for line in out.lines() {
        let d: serde_json::Value =
            serde_json::from_str(line).unwrap_or_else(|e| panic!("{e}: {line}"));
        assert_eq!(d["file"], "<stdin>", "{line}");
        assert_eq!(d["severity"], "error", "{line}");
        assert!(
            d["message"].as_str().is_some_and(|m| !m.is_empty()),
            "{line}"
        );
        let (l, c) = (d["line"].as_u64().unwrap(), d["column"].as_u64().unwrap());
        let (el, ec) = (
            d["end"]["line"].as_u64().unwrap(),
            d["end"]["column"].as_u64().unwrap(),
        );
        assert_eq!(
            (el, ec),
            (
                d["end_line"].as_u64().unwrap(),
                d["end_column"].as_u64().unwrap()
            )
        );
        assert!(l >= 1 && c >= 1 && (el, ec) >= (l, c), "{line}");
    }
    // The first error is the lexer's, at the `"` on line 3 (the language has no strings).
    let first: serde_json::Value = serde_json::from_str(out.lines().next().unwrap()).unwrap();
    assert_eq!(first["line"], 3, "{out}");
}

#[test]
fn check_emit_ir_prints_every_entry_point() {
    let o = wrinkle(&["check", "examples/ripples.bump", "--emit", "ir"], None);
    assert!(o.status.success());
    let ir = stdout(&o);
    for needle in [
        "param freq: float",
        "fn height(",
        "fn height_grad(",
        "fn albedo(",
        "sin ",
    ] {
        assert!(ir.contains(needle), "{needle} missing from:\n{ir}");
    }
}

#[test]
fn missing_files_and_bad_points_are_user_errors() {
    let o = wrinkle(&["check", "no/such/file.bump"], None);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("cannot read no/such/file.bump"));
    let o = wrinkle(&["eval", "-", "--at", "0.5"], Some(PRODUCT));
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("expected U,V"));
    // A finite coordinate past f32's range is refused; a spelled-out
    // infinity is a point like any other.
    let o = wrinkle(&["eval", "-", "--at", "1e40,0.5"], Some(PRODUCT));
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("beyond the f32 range"),
        "{}",
        stderr(&o)
    );
    let o = wrinkle(&["eval", "-", "--at", "0.5,-1e39"], Some(PRODUCT));
    assert_eq!(o.status.code(), Some(1));
    let o = wrinkle(
        &["eval", "-", "--at", "-inf,0.5", "--backend", "interp"],
        Some(PRODUCT),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stdout(&o), "-inf 0.5 -inf 0.5 -inf\n");
    // A malformed command line is an error like any other: status 1, not
    // clap's 2; asking for help is not an error.
    for args in [
        &["eval", "-"][..],
        &["eval", "-", "--at", "0.5,0.5", "--backend", "gpu"],
        &["frobnicate"],
        &[],
    ] {
        let o = wrinkle(args, Some(PRODUCT));
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("--help"), "{args:?}: {}", stderr(&o));
    }
    assert_eq!(wrinkle(&["--help"], None).status.code(), Some(0));
}

#[test]
fn compile_writes_validated_wgsl_and_binary_spirv_atomically() {
    let dir = std::env::temp_dir().join(format!("wrinkle-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let wgsl_path = dir.join("ripples.wgsl");
    let o = wrinkle(
        &[
            "compile",
            "examples/ripples.bump",
            "--target",
            "wgsl",
            "--prefix",
            "rip_",
            "--kernel",
            "bake",
            "-o",
            wgsl_path.to_str().unwrap(),
        ],
        None,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&wgsl_path).unwrap();
    for needle in [
        "fn rip_height(",
        "fn rip_height_grad(",
        "fn rip_bump_normal(",
        "fn rip_albedo(",
        "@compute",
        "@group(0) @binding(0)",
    ] {
        assert!(text.contains(needle), "{needle} missing");
    }
    let spv_path = dir.join("ripples.spv");
    let o = wrinkle(
        &[
            "compile",
            "examples/ripples.bump",
            "--target",
            "spv",
            "-o",
            spv_path.to_str().unwrap(),
        ],
        None,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let spv = std::fs::read(&spv_path).unwrap();
    assert_eq!(
        &spv[..4],
        &0x0723_0203u32.to_le_bytes(),
        "SPIR-V magic number"
    );
    // A failing compile leaves no output behind.
    let bad = dir.join("bad.wgsl");
    let o = wrinkle(
        &["compile", "-", "-o", bad.to_str().unwrap()],
        Some("fn height(u: float) -> float { return u; }"),
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(!bad.exists());
    let o = wrinkle(
        &[
            "compile",
            "examples/ripples.bump",
            "-o",
            "/no/such/dir/x.wgsl",
        ],
        None,
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("does not exist"), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}
