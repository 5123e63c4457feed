//! Driver for `tests/shaders/err/*.bump`: each must fail to compile; its first
//! line `// expect: TEXT` names a message some diagnostic must contain, and
//! the rendered diagnostics are snapshot-tested with insta.

use std::path::Path;

fn err_files() -> Vec<std::path::PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/shaders/err");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("tests/shaders/err exists")
        .map(|e| e.expect("readable entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "bump"))
        .collect();
    files.sort();
    files
}

#[test]
fn every_error_program_fails_with_its_expected_diagnostic() {
    let files = err_files();
    assert!(
        files.len() >= 40,
        "the error corpus shrank: {}",
        files.len()
    );
    let mut failures = Vec::new();
    for path in files {
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        let bytes = std::fs::read(&path).unwrap();
        let text = String::from_utf8_lossy(&bytes);
        let expect = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("// expect: "))
            .unwrap_or_else(|| panic!("{name}: first line must be `// expect: ...`"))
            .trim()
            .to_string();
        let file_name = format!("{name}.bump");
        let started = std::time::Instant::now();
        let result = wrinkle_compiler::compile_bytes(&bytes, &file_name);
        let elapsed = started.elapsed();
        let err = match result {
            Ok(_) => {
                failures.push(format!("{name}: compiled, but must fail with `{expect}`"));
                continue;
            }
            Err(e) => e,
        };
        let rendered = err.render();
        if !rendered.contains(&expect) {
            failures.push(format!("{name}: expected `{expect}` in:\n{rendered}"));
        }
        // Every diagnostic names the file, line and column.
        if !rendered.contains(&format!("--> {file_name}:")) {
            failures.push(format!(
                "{name}: no `--> {file_name}:line:col` in:\n{rendered}"
            ));
        }
        if elapsed.as_secs_f64() > 5.0 {
            failures.push(format!("{name}: took {elapsed:?}"));
        }
        insta::assert_snapshot!(name, rendered);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

#[test]
fn tabs_do_not_shift_columns() {
    let src = "fn height(u: float, v: float) -> float {\n\t\treturn u + wat;\n}\n";
    let err = wrinkle_compiler::compile(src, "t.bump").unwrap_err();
    // `wat` is the 12th character of line 2 (each tab counts as one column).
    assert!(err.render().contains("--> t.bump:2:14"), "{}", err.render());
}

#[test]
fn crlf_and_bom_keep_positions() {
    let src = "\u{feff}fn height(u: float, v: float) -> float {\r\n    return nope;\r\n}\r\n";
    let err = wrinkle_compiler::compile(src, "c.bump").unwrap_err();
    assert!(err.render().contains("--> c.bump:2:12"), "{}", err.render());
    let ok = "\u{feff}fn height(u: float, v: float) -> float {\r\n    return u;\r\n}\r\n";
    assert!(wrinkle_compiler::compile(ok, "ok.bump").is_ok());
}

#[test]
fn hostile_sources_are_refused_cleanly() {
    let deep = format!(
        "fn height(u: float, v: float) -> float {{ return {}u{}; }}",
        "(".repeat(10_000),
        ")".repeat(10_000)
    );
    let err = wrinkle_compiler::compile(&deep, "deep.bump").unwrap_err();
    assert!(err.render().contains("nesting too deep"));

    let unary = format!(
        "fn height(u: float, v: float) -> float {{ return {}u; }}",
        "-".repeat(100_000)
    );
    let err = wrinkle_compiler::compile(&unary, "unary.bump").unwrap_err();
    assert!(err.render().contains("nesting too deep"));

    let ternary = format!(
        "fn height(u: float, v: float) -> float {{ return {}0.0; }}",
        "u > 0.5 ? 1.0 : ".repeat(50_000)
    );
    let err = wrinkle_compiler::compile(&ternary, "ternary.bump").unwrap_err();
    assert!(err.render().contains("nesting too deep"));

    let big = format!(
        "// {}\nfn height(u: float, v: float) -> float {{ return u; }}",
        "x".repeat(2 << 20)
    );
    let err = wrinkle_compiler::compile(&big, "big.bump").unwrap_err();
    assert!(err.render().contains("too large"), "{}", err.render());

    let err = wrinkle_compiler::compile_bytes(
        b"fn height(u: float, v: float) -> float { return u; } // \xff\xfe",
        "bad.bump",
    )
    .unwrap_err();
    assert!(err.render().contains("not valid UTF-8"), "{}", err.render());
    assert!(err.render().contains("--> bad.bump:1:"), "{}", err.render());

    for empty in ["", "// only a comment\n/* and another */\n", "   \n\t\n"] {
        let err = wrinkle_compiler::compile(empty, "empty.bump").unwrap_err();
        assert!(
            err.render().contains("no `height` function"),
            "{}",
            err.render()
        );
    }
}

#[test]
fn long_flat_expressions_compile_without_overflowing_the_stack() {
    // 50,000 terms: handled (operator chains are flat in the tree).
    let sum = format!(
        "fn height(u: float, v: float) -> float {{ return u{}; }}",
        " + u".repeat(49_999)
    );
    let compiled = wrinkle_compiler::compile(&sum, "sum.bump").expect("a flat sum compiles");
    let params = wrinkle_compiler::ir::ParamValues::defaults(&compiled.module);
    let [f, du, dv] = wrinkle_compiler::eval_grad(&compiled.module, &params, 0.5, 0.25).unwrap();
    assert_eq!((f, du, dv), (25_000.0, 50_000.0, 0.0));
}

#[test]
fn random_bytes_never_panic() {
    // A cheap smoke fuzz: mutations of a valid program must give Ok or diagnostics.
    let base = include_str!("../examples/ripples.bump").as_bytes().to_vec();
    let mut state = 0x2545_f491_u32;
    for _ in 0..300 {
        let mut bytes = base.clone();
        for _ in 0..4 {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            let at = (state as usize) % bytes.len();
            bytes[at] = b"(){};,.+-*/%<>=!?: aZ9\n"[(state >> 8) as usize % 23];
        }
        if let Err(e) = wrinkle_compiler::compile_bytes(&bytes, "fuzz.bump") {
            assert!(!e.diagnostics.is_empty());
            let _ = e.render();
        }
    }
}
