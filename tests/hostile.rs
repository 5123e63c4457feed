//! Hostile inputs (issue 7), each refused with a clear message or handled,
//! never a crash or a hang: every SPEC §8 limit at and beyond its edge, bad
//! `--param` values, unwritable outputs, and awkward encodings (non-UTF-8,
//! BOM, CRLF, tabs, empty and comment-only files) through the compiler API
//! and the `wrinkle` binary. `tests/diagnostics.rs` and `tests/cli.rs` hold
//! the first cases of several of these; this file covers the rest.
//!
//! Columns in diagnostics count characters, a tab being one column (as
//! rustc does; documented in docs/language.md): an editor showing tabs as 4
//! columns still agrees on the character offset.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::time::{Duration, Instant};

#[path = "support/cli.rs"]
mod cli_support;

use cli_support::{stderr, wrinkle_bytes as wrinkle};

/// Compiles `source`, expecting a refusal whose rendering contains `needle`,
/// within `limit` (a hostile input must be refused fast, not explored).
fn refused(source: &str, needle: &str, limit: Duration) -> String {
    let started = Instant::now();
    let err = wrinkle_compiler::compile(source, "hostile.bump")
        .err()
        .unwrap_or_else(|| panic!("expected `{needle}`, but it compiled"));
    let elapsed = started.elapsed();
    let text = err.render();
    assert!(text.contains(needle), "expected `{needle}` in:\n{text}");
    assert!(text.contains("--> hostile.bump:"), "no location:\n{text}");
    assert!(elapsed < limit, "took {elapsed:?} to refuse");
    text
}

const FIVE_SECONDS: Duration = Duration::from_secs(5);

fn height_returning(expr: &str) -> String {
    format!("fn height(u: float, v: float) -> float {{ return {expr}; }}\n")
}

#[test]
fn source_size_limit_is_exactly_one_mebibyte() {
    let body = height_returning("u");
    let pad = |total: usize| format!("{body}//{}", "x".repeat(total - body.len() - 2));
    let at_limit = pad(wrinkle_compiler::MAX_SOURCE_BYTES);
    assert_eq!(at_limit.len(), 1 << 20);
    assert!(wrinkle_compiler::compile(&at_limit, "at.bump").is_ok());
    let over = pad(wrinkle_compiler::MAX_SOURCE_BYTES + 1);
    let text = refused(&over, "source file too large", FIVE_SECONDS);
    assert!(
        text.contains("1048577 bytes (the limit is 1 MiB)"),
        "{text}"
    );
}

#[test]
fn every_kind_of_nesting_counts_towards_the_depth_limit() {
    let n = 300;
    let parens = height_returning(&format!("{}u{}", "(".repeat(n), ")".repeat(n)));
    let blocks = format!(
        "fn height(u: float, v: float) -> float {{ {} return u; {} }}\n",
        "{ ".repeat(n),
        "} ".repeat(n)
    );
    let ifs = format!(
        "fn height(u: float, v: float) -> float {{ var x = u; {} x = v; {} return x; }}\n",
        "if u > 0.5 { ".repeat(n),
        "} ".repeat(n)
    );
    let calls = height_returning(&format!("{}u{}", "abs(".repeat(n), ")".repeat(n)));
    let args = height_returning(&format!("{}u{}", "min(v, ".repeat(n), ")".repeat(n)));
    let ternaries = height_returning(&format!("{}u", "u > 0.5 ? v : ".repeat(n)));
    let loops = format!(
        "fn height(u: float, v: float) -> float {{ var x = u; {} x += v; {} return x; }}\n",
        "for i in 0..1 { ".repeat(n),
        "} ".repeat(n)
    );
    // A swizzle chain is as deep as it is long (once a stack overflow at
    // 20,000 links); 100,000 links are refused like the rest.
    let swizzles = height_returning(&format!("vec2(u, v){}.x", ".yx".repeat(100_000)));
    for (what, source) in [
        ("parentheses", parens),
        ("blocks", blocks),
        ("ifs", ifs),
        ("calls", calls),
        ("call arguments", args),
        ("ternaries", ternaries),
        ("loops", loops),
        ("swizzles", swizzles),
    ] {
        let text = refused(&source, "nesting too deep", FIVE_SECONDS);
        assert!(text.contains("more than 256 levels"), "{what}: {text}");
    }
    // Well inside the limit the same shapes compile.
    let shallow = height_returning(&format!("{}u{}", "abs(".repeat(100), ")".repeat(100)));
    assert!(wrinkle_compiler::compile(&shallow, "ok.bump").is_ok());
    let swizzled = height_returning(&format!("vec2(u, v){}.x", ".yx".repeat(100)));
    assert!(wrinkle_compiler::compile(&swizzled, "ok.bump").is_ok());
}

#[test]
fn an_inlining_bomb_is_refused_without_expanding_it() {
    // Thirty functions each calling the next twice: 2^30 calls if expanded.
    let mut source = String::from("fn f30(x: float) -> float { return sin(x); }\n");
    for k in (0..30).rev() {
        source.push_str(&format!(
            "fn f{k}(x: float) -> float {{ return f{}(x) + f{}(x * 0.5); }}\n",
            k + 1,
            k + 1
        ));
    }
    source.push_str(&height_returning("f0(u)"));
    let text = refused(&source, "program too large", FIVE_SECONDS);
    assert!(text.contains("more than 1000000 operations"), "{text}");
}

/// `n` functions, each nesting its call of the next inside `depth` `if`s
/// (under the parser's 256 per function), so the nesting adds up across the
/// calls once they are inlined.
fn nested_chain(n: usize, depth: usize) -> String {
    let mut source = String::new();
    for k in 0..n {
        source.push_str(&format!(
            "fn f{k}(x: float) -> float {{ {} return f{}(x) + 1.0; {} return 0.0; }}\n",
            "if x < 1000.0 { ".repeat(depth),
            k + 1,
            "} ".repeat(depth)
        ));
    }
    source.push_str(&format!("fn f{n}(x: float) -> float {{ return x; }}\n"));
    source + &height_returning("f0(u)")
}

/// Every stage recurses over the nesting of the inlined program; the
/// deepest program under the limit must go through all of them, in the
/// debug build too, and anything deeper is refused, never a stack overflow
/// (a chain of 5,000 calls, 30 × 127 nested `if`s, and 5,000 early returns
/// all aborted the process before the limit).
#[test]
fn nesting_across_calls_is_limited_and_the_deepest_program_runs_everywhere() {
    let depth = 120;
    let deepest = (1..20)
        .take_while(|&n| wrinkle_compiler::compile(&nested_chain(n, depth), "d.bump").is_ok())
        .last()
        .unwrap();
    assert!(deepest >= 7, "only {deepest} × {depth} nested ifs compile");
    let text = refused(
        &nested_chain(deepest + 1, depth),
        "nesting too deep",
        FIVE_SECONDS,
    );
    assert!(
        text.contains("more than 1024 levels after inlining `height`"),
        "{text}"
    );
    assert!(text.contains("inlining chain: height → f0 → f1"), "{text}");

    let chain: String = (0..5000)
        .map(|k| {
            format!(
                "fn f{k}(x: float) -> float {{ return f{}(x) + 1.0; }}\n",
                k + 1
            )
        })
        .chain(["fn f5000(x: float) -> float { return x; }\n".into()])
        .collect::<String>()
        + &height_returning("f0(u)");
    refused(&chain, "nesting too deep", FIVE_SECONDS);
    let early_returns: String = (0..5000)
        .map(|k| format!("if u > {k}.5 {{ return {k}.0; }} "))
        .collect();
    let early_returns =
        format!("fn height(u: float, v: float) -> float {{ {early_returns} return -1.0; }}\n");
    refused(&early_returns, "nesting too deep", FIVE_SECONDS);
    // 130 early returns nest the statements after each inside its guard:
    // past WGSL's 127 blocks, a clear error rather than WGSL that naga's
    // and browsers' parsers refuse; the CPU back ends take it.
    let returns: String = (0..130)
        .map(|k| format!("if u < {k}.5 {{ return {k}.0 * v; }} "))
        .collect();
    let returns = format!("fn height(u: float, v: float) -> float {{ {returns} return -1.0; }}\n");
    let compiled = wrinkle_compiler::compile(&returns, "returns.bump").unwrap();
    let err = wrinkle_compiler::back::wgsl::write_wgsl(
        &compiled.module,
        &wrinkle_compiler::back::wgsl::Options::default(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("past the 127"), "{err}");
    let o = wrinkle(&["eval", "-", "--at", "2.7,0.5"], Some(returns.as_bytes()));
    assert_eq!(String::from_utf8_lossy(&o.stdout), "2.7 0.5 1.5 0 3\n");

    // The deepest accepted program, through every command (the debug
    // binary: the stages' frames are largest there).
    let dir = std::env::temp_dir().join(format!("wrinkle-deep-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("deep.bump");
    std::fs::write(&file, nested_chain(deepest, depth)).unwrap();
    let file = file.to_str().unwrap();
    let out = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let expected = format!("0.5 0.5 {} 1 0\n", deepest as f32 + 0.5);
    for backend in ["jit", "interp"] {
        let o = wrinkle(
            &["eval", file, "--at", "0.5,0.5", "--backend", backend],
            None,
        );
        assert!(o.status.success(), "eval {backend}: {}", stderr(&o));
        assert_eq!(
            String::from_utf8_lossy(&o.stdout),
            expected,
            "eval {backend}"
        );
    }
    for target in ["glsl", "hlsl", "msl", "spv"] {
        let path = out(&format!("deep.{target}"));
        let o = wrinkle(&["compile", file, "--target", target, "-o", &path], None);
        assert!(o.status.success(), "compile {target}: {}", stderr(&o));
    }
    // WGSL itself allows 127 nested blocks: a clear error, and no file.
    let path = out("deep.wgsl");
    let o = wrinkle(&["compile", file, "--target", "wgsl", "-o", &path], None);
    assert_eq!(o.status.code(), Some(1), "compile wgsl: {}", stderr(&o));
    assert!(stderr(&o).contains("past the 127"), "{}", stderr(&o));
    assert!(!std::path::Path::new(&path).exists());
    let o = wrinkle(
        &["bake", file, "--size", "4", "--normal-map", &out("n.png")],
        None,
    );
    assert!(o.status.success(), "bake: {}", stderr(&o));
    let o = wrinkle(
        &["preview", file, "--size", "8x8", "-o", &out("p.png")],
        None,
    );
    assert!(o.status.success(), "preview: {}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn nested_loops_whose_product_explodes_are_refused() {
    // Constant bounds: 1024^3 iterations.
    let constant = "fn height(u: float, v: float) -> float {\n    var s = 0.0;\n    for i in 0..1024 {\n        for j in 0..1024 {\n            for k in 0..1024 { s += u; }\n        }\n    }\n    return s;\n}\n";
    refused(constant, "too expensive", FIVE_SECONDS);
    // Runtime bounds count as 1024 each (SPEC §8).
    let runtime = "fn height(u: float, v: float) -> float {\n    var s = 0.0;\n    let n = int(u * 10.0);\n    for i in 0..n {\n        for j in 0..n {\n            for k in 0..n { s += v; }\n        }\n    }\n    return s;\n}\n";
    let text = refused(runtime, "too expensive", FIVE_SECONDS);
    assert!(text.contains("the limit is 1e8"), "{text}");
    // Loops in a function called from a loop multiply too.
    let through_calls = "fn inner(x: float) -> float {\n    var s = 0.0;\n    for i in 0..1024 { for j in 0..1024 { s += x; } }\n    return s;\n}\nfn height(u: float, v: float) -> float {\n    var s = 0.0;\n    for k in 0..200 { s += inner(u); }\n    return s;\n}\n";
    refused(through_calls, "too expensive", FIVE_SECONDS);
    // Two nested runtime loops of cheap work stay under the limit.
    let fine = "fn height(u: float, v: float) -> float {\n    var s = 0.0;\n    let n = int(u * 10.0);\n    for i in 0..n { for j in 0..n { s += v; } }\n    return s;\n}\n";
    assert!(wrinkle_compiler::compile(fine, "fine.bump").is_ok());
}

#[test]
fn long_flat_chains_of_every_operator_do_not_overflow_the_stack() {
    let terms = 50_000;
    for (op, expected_ok) in [(" * ", true), (" - ", true), (" / ", true)] {
        let source = height_returning(&format!("u{}", format!("{op}u").repeat(terms - 1)));
        let started = Instant::now();
        let result = wrinkle_compiler::compile(&source, "flat.bump");
        assert_eq!(result.is_ok(), expected_ok, "`{op}` chain");
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "`{op}` chain is slow"
        );
    }
    // 50,000 comparisons joined by `&&` in a condition.
    let condition = format!("u < 1.0{}", " && u < 1.0".repeat(terms - 1));
    let source = height_returning(&format!("({condition}) ? u : v"));
    let compiled =
        wrinkle_compiler::compile(&source, "and.bump").expect("a flat && chain compiles");
    let params = wrinkle_compiler::ir::ParamValues::defaults(&compiled.module);
    let [f, ..] = wrinkle_compiler::eval_grad(&compiled.module, &params, 0.5, 0.25).unwrap();
    assert_eq!(f, 0.5);
    // An `else if` ladder nests one level per `if`: refused, not a crash.
    let ladder = format!(
        "fn height(u: float, v: float) -> float {{ var x = 0.0; if u < 0.0 {{ x = 1.0; }}{} return x; }}\n",
        " else if u < 1.0 { x = 2.0; }".repeat(10_000)
    );
    refused(&ladder, "nesting too deep", FIVE_SECONDS);
}

#[test]
fn bad_param_values_are_refused_naming_the_param() {
    let src = b"param freq: float = 4.0 in 1.0..10.0;\nparam off: vec2 = vec2(0.0);\nparam n: int = 2 in 0..8;\nfn height(u: float, v: float) -> float { return sin(u * freq) + off.x * float(n); }\n";
    for (arg, needles) in [
        ("freq=-inf", &["freq", "not a finite number"][..]),
        ("freq=NaN", &["freq", "not a finite number"]),
        ("freq=1e40", &["freq", "not a finite number"]),
        ("freq=0.5", &["freq", "outside its range 1..10"]),
        ("freq=10.5", &["freq", "outside its range 1..10"]),
        ("off=1,nan", &["off", "not a finite number"]),
        ("off=inf,0", &["off", "not a finite number"]),
        ("n=9", &["`n`", "outside its range 0..8"]),
        ("n=-1", &["`n`", "outside its range 0..8"]),
        ("n=3000000000", &["`n`"]),
        ("n=nan", &["`n`", "is `int`"]),
        ("freq=", &["freq"]),
    ] {
        let o = wrinkle(&["eval", "-", "--at", "0.5,0.5", "--param", arg], Some(src));
        assert_eq!(o.status.code(), Some(1), "{arg}: {}", stderr(&o));
        for needle in needles {
            assert!(
                stderr(&o).contains(needle),
                "{arg}: `{needle}` missing from {}",
                stderr(&o)
            );
        }
        assert!(!stderr(&o).contains("panicked"), "{arg}: {}", stderr(&o));
    }
    // The edges of the range are inclusive.
    for arg in ["freq=1", "freq=10", "n=0", "n=8"] {
        let o = wrinkle(&["eval", "-", "--at", "0.5,0.5", "--param", arg], Some(src));
        assert!(o.status.success(), "{arg}: {}", stderr(&o));
    }
}

#[test]
fn unwritable_or_missing_output_folders_fail_cleanly() {
    let dir = std::env::temp_dir().join(format!("wrinkle-hostile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("a-file");
    std::fs::write(&file, "not a folder").unwrap();
    let under_file = file.join("out.wgsl");
    let missing = dir.join("missing").join("out.wgsl");
    let cases: Vec<(String, &str)> = vec![
        (missing.display().to_string(), "does not exist"),
        (under_file.display().to_string(), "is not a folder"),
        (dir.display().to_string(), "is a folder"),
        // Even root cannot create files in sysfs.
        ("/sys/out.wgsl".into(), "cannot write /sys/out.wgsl"),
    ];
    for (target, needle) in cases {
        let o = wrinkle(&["compile", "examples/ripples.bump", "-o", &target], None);
        assert_eq!(o.status.code(), Some(1), "{target}");
        assert!(stderr(&o).contains(needle), "{target}: {}", stderr(&o));
        assert!(
            stderr(&o).starts_with("error: cannot write"),
            "{target}: {}",
            stderr(&o)
        );
    }
    // Nothing was left behind: no temp files beside the outputs.
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 1, "{left:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn awkward_encodings_through_the_command_line() {
    // Non-UTF-8: refused with the byte offset, located.
    let o = wrinkle(
        &["check", "-"],
        Some(b"fn height(u: float, v: float) -> float {\n    return u; \xc3\x28\n}\n"),
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("not valid UTF-8"), "{}", stderr(&o));
    assert!(stderr(&o).contains("<stdin>:2:15"), "{}", stderr(&o));
    // A BOM and CRLF line endings: accepted, and positions ignore both.
    let o = wrinkle(
        &["check", "-"],
        Some(b"\xef\xbb\xbffn height(u: float, v: float) -> float {\r\n  return u;\r\n}\r\n"),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let o = wrinkle(&["check", "-"], Some(b"\xef\xbb\xbf// bom\r\nfn height(u: float, v: float) -> float {\r\n  return nope;\r\n}\r\n"));
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("<stdin>:3:10"), "{}", stderr(&o));
    // A lone CR is no line break of its own, but not an error either.
    let o = wrinkle(
        &["eval", "-", "--at", "0.5,0.25"],
        Some(b"fn height(u: float, v: float) -> float {\r  return u * v;\r}\r"),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // Tabs count one column each.
    let o = wrinkle(
        &["check", "-"],
        Some(b"fn height(u: float, v: float) -> float {\n\treturn\tu +\twat;\n}\n"),
    );
    assert!(stderr(&o).contains("<stdin>:2:13"), "{}", stderr(&o));
    // Empty, whitespace-only and comment-only files: no `height`, at 1:1.
    for source in [
        &b""[..],
        b"\n\n",
        b"// nothing\n/* here\n either */\n",
        b"\xef\xbb\xbf",
    ] {
        let o = wrinkle(&["check", "-"], Some(source));
        assert_eq!(o.status.code(), Some(1));
        assert!(
            stderr(&o).contains("no `height` function"),
            "{}",
            stderr(&o)
        );
        assert!(stderr(&o).contains("<stdin>:1:1"), "{}", stderr(&o));
    }
    // An unterminated comment at the very end is located, not a crash.
    let o = wrinkle(
        &["check", "-"],
        Some(b"fn height(u: float, v: float) -> float { return u; }\n/*"),
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("<stdin>:2:1"), "{}", stderr(&o));
}

#[test]
fn thousands_of_errors_on_one_line_render_a_bounded_report() {
    // Each rendered diagnostic repeats its source line: 4,000 errors on one
    // 48 KB line once printed 770 MB. At most 100 are rendered, and none
    // once the report has reached 1 MiB (a 1 MiB line with 200 errors
    // printed 105 MB within the 100).
    let source = format!(
        "fn height(u: float, v: float) -> float {{ {}return u; }}\n",
        "let s = u * 2.0; ".repeat(4000)
    );
    let started = Instant::now();
    let Err(err) = wrinkle_compiler::compile(&source, "many.bump") else {
        panic!("duplicate names are errors");
    };
    let text = err.render();
    assert!(started.elapsed() < FIVE_SECONDS, "{:?}", started.elapsed());
    let shown = text.matches("--> many.bump:").count();
    assert!(
        (1..wrinkle_compiler::diag::MAX_RENDERED).contains(&shown),
        "{shown}"
    );
    let one = 2 * source.len() + 1000;
    assert!(
        text.len() <= wrinkle_compiler::diag::MAX_RENDERED_BYTES + one,
        "{} bytes",
        text.len()
    );
    let count = format!(
        "{} more diagnostics not shown (only the first {shown} are)",
        err.diagnostics.len() - shown
    );
    assert!(
        text.contains(&count),
        "no `{count}` in {}",
        &text[text.len().saturating_sub(300)..]
    );
    // A report of short lines still shows the first 100.
    let short = format!(
        "fn height(u: float, v: float) -> float {{\n{}return u; }}\n",
        "let s = u * 2.0;\n".repeat(400)
    );
    let text = wrinkle_compiler::compile(&short, "many.bump")
        .err()
        .unwrap()
        .render();
    assert_eq!(
        text.matches("--> many.bump:").count(),
        wrinkle_compiler::diag::MAX_RENDERED
    );
    assert!(text.contains("299 more diagnostics not shown (only the first 100 are)"));
}

/// Runs `wrinkle args…` with `feed` writing its standard input until the
/// pipe closes, and gives up on it after `limit`.
#[cfg(unix)]
fn run_with_endless_input(args: &[&str], limit: Duration) -> std::process::Output {
    use std::io::{Read, Write};
    use std::process::{Command, Stdio};
    let mut child = Command::new(env!("CARGO_BIN_EXE_wrinkle"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut input = child.stdin.take().unwrap();
    let feeder = std::thread::spawn(move || {
        let line = b"y\n".repeat(4096);
        // Ends when the binary exits and the pipe breaks.
        while input.write_all(&line).is_ok() {}
    });
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if started.elapsed() > limit {
            let _ = child.kill();
            panic!("`wrinkle {}` still reading after {limit:?}", args.join(" "));
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = Vec::new();
    child.stderr.take().unwrap().read_to_end(&mut err).unwrap();
    feeder.join().unwrap();
    std::process::Output {
        status,
        stdout: Vec::new(),
        stderr: err,
    }
}

/// A source that never ends (`yes | wrinkle check -`, a device such as
/// `/dev/zero`) is refused after a bounded read (4 MiB), where it used to
/// be read into memory until the process was killed.
#[cfg(unix)]
#[test]
fn an_endless_source_is_refused_after_a_bounded_read() {
    let piped = run_with_endless_input(&["check", "-"], Duration::from_secs(20));
    let device = run_with_endless_input(&["check", "/dev/zero"], Duration::from_secs(20));
    for (what, o) in [("stdin", piped), ("/dev/zero", device)] {
        assert_eq!(o.status.code(), Some(1), "{what}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("source file too large"),
            "{what}: {}",
            stderr(&o)
        );
    }
}

/// A file refused unread for its size (over 4 MiB) gets the same located
/// diagnostic as one the compiler refuses (SPEC §8: every error names the
/// file, line and column), in text and in JSON; it used to be a bare line.
#[test]
fn a_file_too_large_to_read_gets_a_located_diagnostic() {
    let dir = std::env::temp_dir().join(format!("wrinkle-huge-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("huge.bump");
    std::fs::write(&file, vec![b' '; 5 << 20]).unwrap();
    let path = file.to_str().unwrap();
    let text = wrinkle(&["check", path], None);
    assert_eq!(text.status.code(), Some(1));
    let rendered = stderr(&text);
    assert!(
        rendered.contains("source file too large: 5242880 bytes"),
        "{rendered}"
    );
    assert!(rendered.contains(&format!("--> {path}:1:1")), "{rendered}");
    let json = wrinkle(&["check", path, "--format", "json"], None);
    assert_eq!(json.status.code(), Some(1));
    let line = String::from_utf8_lossy(&json.stdout);
    assert!(line.contains("\"line\":1,\"column\":1"), "{line}");
    assert!(line.contains("source file too large"), "{line}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Output that cannot be written (a full device, a closed pipe) is an
/// error with exit status 1, never a panic (101): standard output for
/// `check --emit ir`, `check --format json` and `eval`, standard error for
/// the diagnostics themselves.
#[cfg(unix)]
#[test]
fn unwritable_standard_streams_exit_1_without_a_panic() {
    use std::process::{Command, Stdio};
    let full = || Stdio::from(std::fs::File::create("/dev/full").unwrap());
    let bad = "tests/shaders/err/misspelled_builtin.bump";
    assert!(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(bad)
            .exists()
    );
    let cases: [(&[&str], bool); 5] = [
        (&["check", "examples/rock.bump", "--emit", "ir"], true),
        (&["check", bad, "--format", "json"], true),
        (&["eval", "examples/rock.bump", "--at", "0.5,0.5"], true),
        (&["check", bad], false),
        (&["compile", bad], false),
    ];
    for (args, to_stdout) in cases {
        let mut command = Command::new(env!("CARGO_BIN_EXE_wrinkle"));
        command.args(args).current_dir(env!("CARGO_MANIFEST_DIR"));
        let o = if to_stdout {
            command.stdout(full()).stderr(Stdio::piped()).output()
        } else {
            command.stdout(Stdio::null()).stderr(full()).output()
        }
        .unwrap();
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"), "{args:?}: {}", stderr(&o));
    }
}
