//! Data-driven corpus: every `tests/shaders/ok/**/*.bump` must compile, and
//! its inline expectations must hold in the reference interpreter.
//!
//! # Expectation format (one per line, anywhere in the file)
//!
//! ```text
//! // eval: U, V => F, F_u, F_v
//! // eval[NAME=VALUE, NAME=VALUE]: U, V => F, F_u, F_v
//! // eval[off=0.5,0.25; freq=10]: U, V => F, F_u, F_v      (`;` when a value has commas)
//! // eval: U, V => F, F_u, F_v // kink                      (no finite-difference check)
//! // tolerance: 1e-5          F tolerance for the eval lines below it (default 1e-6)
//! // known-bug: WHAT          the next eval line is a known compiler bug: counted skip
//! ```
//!
//! `VALUE` is what the CLI's `--param NAME=VALUE` takes (vectors `x,y,z`).
//! A bracket item without `=` continues the previous item's vector value.
//! Each expected number is a decimal, `nan`, `inf` or `-inf`. The expected
//! numbers come from `tests/tools/expect.py`, an f64 Python mirror of every
//! program: they do not come from Wrinkle.
//!
//! # Checks per eval line
//! - `height_grad` (F, F_u, F_v) matches: F within the tolerance relative or
//!   absolute, F_u and F_v within 1e-4 relative or 1e-5 absolute; `nan` must
//!   be NaN, infinities must match exactly.
//! - `height` alone gives the same F as `height_grad` (within 1e-6).
//! - Unless the line says `// kink`: the F_u, F_v of `height_grad` agree with
//!   central differences of `height` in f32 (h = 1e-3 and 2e-3, Richardson
//!   extrapolated; 2e-2 relative), which cross-checks autodiff against the
//!   interpreter itself (either the extrapolation or the plain h-step
//!   difference must agree, so a jump between h and 2h away is tolerated).
//!
//! Every mismatch of every file is collected, printed (file:line, expected,
//! got), and only then does the test fail.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use wrinkle_compiler::interp::{self, Value};
use wrinkle_compiler::ir::{Module, ParamValues};

/// F tolerance (relative or absolute) unless a `// tolerance:` line says otherwise.
const DEFAULT_VALUE_TOLERANCE: f64 = 1e-6;
const DERIVATIVE_RELATIVE: f64 = 1e-4;
const DERIVATIVE_ABSOLUTE: f64 = 1e-5;
/// `height` vs the F of `height_grad`.
const HEIGHT_AGREEMENT: f64 = 1e-6;
/// The finite-difference cross-check: step and relative tolerance.
const FD_STEP: f32 = 1e-3;
const FD_RELATIVE: f64 = 2e-2;

/// One parsed `// eval` line.
#[derive(Debug, Clone, PartialEq)]
struct EvalLine {
    line: usize,
    params: Vec<String>,
    u: f32,
    v: f32,
    expected: [f64; 3],
    kink: bool,
    known_bug: Option<String>,
    value_tolerance: f64,
}

/// Parses an expected number: a decimal, `nan`, `inf` or `-inf`.
fn parse_number(text: &str) -> Result<f64, String> {
    match text.trim() {
        "nan" | "NaN" => Ok(f64::NAN),
        "inf" | "+inf" => Ok(f64::INFINITY),
        "-inf" => Ok(f64::NEG_INFINITY),
        t => t
            .parse::<f64>()
            .map_err(|_| format!("`{t}` is not a number")),
    }
}

/// Splits the bracket of `// eval[...]` into `NAME=VALUE` assignments.
fn parse_params(text: &str) -> Result<Vec<String>, String> {
    let mut out: Vec<String> = Vec::new();
    for group in text.split(';') {
        for piece in group.split(',') {
            let piece = piece.trim();
            if piece.is_empty() {
                continue;
            }
            if piece.contains('=') {
                out.push(piece.to_string());
            } else if let Some(last) = out.last_mut() {
                // `off=0.5,0.25`: a vector value's later components.
                last.push(',');
                last.push_str(piece);
            } else {
                return Err(format!("`{piece}` is not NAME=VALUE"));
            }
        }
    }
    Ok(out)
}

/// What one `// eval` line says, before file context is attached.
struct ParsedEval {
    params: Vec<String>,
    u: f32,
    v: f32,
    expected: [f64; 3],
    kink: bool,
}

/// Parses the text after `// eval` (`[...]: U, V => F, F_u, F_v [// kink]`).
fn parse_eval(rest: &str) -> Result<ParsedEval, String> {
    let (params, rest) = if let Some(inner) = rest.strip_prefix('[') {
        let close = inner.find(']').ok_or("missing `]`")?;
        (parse_params(&inner[..close])?, &inner[close + 1..])
    } else {
        (Vec::new(), rest)
    };
    let rest = rest
        .trim_start()
        .strip_prefix(':')
        .ok_or("expected `:` after `// eval`")?;
    let (body, comment) = match rest.find("//") {
        Some(at) => (&rest[..at], &rest[at + 2..]),
        None => (rest, ""),
    };
    let kink = comment.split_whitespace().any(|w| w == "kink");
    let (point, values) = body.split_once("=>").ok_or("expected `=>`")?;
    let point: Vec<&str> = point.split(',').collect();
    let [u, v] = point.as_slice() else {
        return Err("expected `U, V` before `=>`".to_string());
    };
    let u: f32 = u
        .trim()
        .parse()
        .map_err(|_| format!("bad U `{}`", u.trim()))?;
    let v: f32 = v
        .trim()
        .parse()
        .map_err(|_| format!("bad V `{}`", v.trim()))?;
    let values: Vec<&str> = values.split(',').collect();
    let [f, fu, fv] = values.as_slice() else {
        return Err("expected `F, F_u, F_v` after `=>`".to_string());
    };
    Ok(ParsedEval {
        params,
        u,
        v,
        expected: [parse_number(f)?, parse_number(fu)?, parse_number(fv)?],
        kink,
    })
}

/// All expectations of one file; a malformed expectation line is an error.
fn parse_expectations(source: &str) -> Result<Vec<EvalLine>, Vec<String>> {
    let mut lines = Vec::new();
    let mut errors = Vec::new();
    let mut tolerance = DEFAULT_VALUE_TOLERANCE;
    let mut pending_bug: Option<String> = None;
    for (index, raw) in source.lines().enumerate() {
        let line = index + 1;
        let text = raw.trim_start();
        if let Some(rest) = text.strip_prefix("// tolerance:") {
            match parse_number(rest) {
                Ok(t) if t > 0.0 => tolerance = t,
                _ => errors.push(format!("line {line}: bad tolerance `{}`", rest.trim())),
            }
        } else if let Some(rest) = text.strip_prefix("// known-bug:") {
            pending_bug = Some(rest.trim().to_string());
        } else if let Some(rest) = text.strip_prefix("// eval") {
            match parse_eval(rest) {
                Ok(ParsedEval {
                    params,
                    u,
                    v,
                    expected,
                    kink,
                }) => lines.push(EvalLine {
                    line,
                    params,
                    u,
                    v,
                    expected,
                    kink,
                    known_bug: pending_bug.take(),
                    value_tolerance: tolerance,
                }),
                Err(e) => errors.push(format!("line {line}: malformed eval line: {e}")),
            }
        }
    }
    if pending_bug.is_some() {
        errors.push("a `// known-bug:` line is not followed by an eval line".to_string());
    }
    if errors.is_empty() {
        Ok(lines)
    } else {
        Err(errors)
    }
}

/// `got` matches `expected` within `relative` or `absolute`; NaN matches NaN
/// and infinities must be equal.
fn close(expected: f64, got: f64, relative: f64, absolute: f64) -> bool {
    if expected.is_nan() || got.is_nan() {
        return expected.is_nan() && got.is_nan();
    }
    if expected.is_infinite() || got.is_infinite() {
        return expected == got;
    }
    let diff = (expected - got).abs();
    diff <= absolute || diff <= relative * expected.abs()
}

fn eval_height(module: &Module, params: &ParamValues, u: f32, v: f32) -> Result<f32, String> {
    let out = interp::eval(&module.height, params, &[Value::Float(u), Value::Float(v)])
        .map_err(|e| e.to_string())?;
    out.as_float()
        .ok_or_else(|| format!("height returned {out:?}"))
}

/// What one file contributed.
#[derive(Default)]
struct FileReport {
    eval_lines: usize,
    failures: Vec<String>,
    known_bugs: Vec<String>,
    /// Known-bug lines that pass now (the marker should go).
    fixed: Vec<String>,
}

/// Checks one eval line; returns the problems found (empty when it passes).
fn check_line(module: &Module, line: &EvalLine, loc: &str) -> Vec<String> {
    let mut problems = Vec::new();
    let mut params = ParamValues::defaults(module);
    for assignment in &line.params {
        if let Err(e) = wrinkle_compiler::params::apply_assignment(module, &mut params, assignment)
        {
            problems.push(format!("{loc}: param `{assignment}`: {e}"));
            return problems;
        }
    }
    let (u, v) = (line.u, line.v);
    let got = match wrinkle_compiler::eval_grad(module, &params, u, v) {
        Ok(g) => g.map(f64::from),
        Err(e) => {
            problems.push(format!("{loc}: height_grad failed: {e}"));
            return problems;
        }
    };
    let names = ["F", "F_u", "F_v"];
    for (k, name) in names.iter().enumerate() {
        let (rel, abs) = if k == 0 {
            (line.value_tolerance, line.value_tolerance)
        } else {
            (DERIVATIVE_RELATIVE, DERIVATIVE_ABSOLUTE)
        };
        if !close(line.expected[k], got[k], rel, abs) {
            problems.push(format!(
                "{loc}: at ({u}, {v}) {name}: expected {}, got {} (all expected {:?}, got {:?})",
                line.expected[k], got[k], line.expected, got
            ));
        }
    }
    match eval_height(module, &params, u, v) {
        Ok(h) => {
            if !close(got[0], f64::from(h), HEIGHT_AGREEMENT, HEIGHT_AGREEMENT) {
                problems.push(format!(
                    "{loc}: at ({u}, {v}) `height` gives {h} but `height_grad` gives F = {}",
                    got[0]
                ));
            }
        }
        Err(e) => problems.push(format!("{loc}: height failed: {e}")),
    }
    if !line.kink && got.iter().all(|x| x.is_finite()) {
        problems.extend(finite_difference_check(module, &params, u, v, got, loc));
    }
    problems
}

/// F_u, F_v of autodiff vs central differences of `height` in f32: steps h
/// and 2h combined by Richardson extrapolation, which cancels the h² error
/// term (high-frequency noise would otherwise need a much smaller step).
fn finite_difference_check(
    module: &Module,
    params: &ParamValues,
    u: f32,
    v: f32,
    got: [f64; 3],
    loc: &str,
) -> Vec<String> {
    let mut problems = Vec::new();
    let gradient_scale = got[1].abs().max(got[2].abs());
    for (along_u, ad, name) in [(true, got[1], "F_u"), (false, got[2], "F_v")] {
        let at = if along_u { u } else { v };
        let height_at = |x: f32| {
            let (pu, pv) = if along_u { (x, v) } else { (u, x) };
            eval_height(module, params, pu, pv).map(f64::from)
        };
        let central = |step: f32| -> Result<f64, String> {
            let (plus, minus) = (at + step, at - step);
            Ok((height_at(plus)? - height_at(minus)?) / (f64::from(plus) - f64::from(minus)))
        };
        let (d1, d2) = match (central(FD_STEP), central(2.0 * FD_STEP)) {
            (Ok(d1), Ok(d2)) => (d1, d2),
            (Err(e), _) | (_, Err(e)) => {
                problems.push(format!("{loc}: height failed near ({u}, {v}): {e}"));
                continue;
            }
        };
        let richardson = (4.0 * d1 - d2) / 3.0;
        // f32 rounding of F is amplified by 1/(2h); allow for it absolutely.
        let noise = 1e-3 * got[0].abs().max(1.0);
        let agrees = |fd: f64| {
            let tol = FD_RELATIVE * ad.abs().max(fd.abs()).max(0.1 * gradient_scale) + noise;
            fd.is_finite() && (ad - fd).abs() <= tol
        };
        // The plain step-h difference also counts: a jump between h and 2h
        // spoils only the extrapolation.
        if !agrees(richardson) && !agrees(d1) {
            problems.push(format!(
                "{loc}: at ({u}, {v}) autodiff {name} = {ad} but central differences of height give \
                 {d1} (h = {FD_STEP}) and {richardson} (Richardson with 2h) \
                 (mark the line `// kink` if the point is not smooth)"
            ));
        }
    }
    problems
}

fn check_file(path: &Path, root: &Path) -> FileReport {
    let mut report = FileReport::default();
    let name = path
        .strip_prefix(root)
        .unwrap_or(path)
        .display()
        .to_string();
    let source = match std::fs::read_to_string(path) {
        Ok(s) => s,
        Err(e) => {
            report.failures.push(format!("{name}: cannot read: {e}"));
            return report;
        }
    };
    let lines = match parse_expectations(&source) {
        Ok(l) => l,
        Err(errors) => {
            report
                .failures
                .extend(errors.into_iter().map(|e| format!("{name}: {e}")));
            return report;
        }
    };
    report.eval_lines = lines.len();
    if lines.is_empty() {
        report.failures.push(format!("{name}: no `// eval:` line"));
    }
    let compiled = match wrinkle_compiler::compile(&source, &name) {
        Ok(c) => c,
        Err(e) => {
            let rendered = e.render();
            let message = format!("{name}: does not compile:\n{rendered}");
            if lines.iter().any(|l| l.known_bug.is_some()) {
                report.known_bugs.push(message);
            } else {
                report.failures.push(message);
            }
            return report;
        }
    };
    for line in &lines {
        let loc = format!("{name}:{}", line.line);
        let problems = check_line(&compiled.module, line, &loc);
        match (&line.known_bug, problems.is_empty()) {
            (None, true) => {}
            (None, false) => report.failures.extend(problems),
            (Some(bug), false) => report.known_bugs.push(format!(
                "{loc}: known bug: {bug}\n    {}",
                problems.join("\n    ")
            )),
            (Some(bug), true) => report
                .fixed
                .push(format!("{loc}: passes now, remove `// known-bug: {bug}`")),
        }
    }
    report
}

fn collect_bump_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            collect_bump_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "bump") {
            out.push(p);
        }
    }
}

#[test]
fn corpus_expectations_hold() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = root.join("tests/shaders/ok");
    let mut files = Vec::new();
    collect_bump_files(&dir, &mut files);
    assert!(!files.is_empty(), "no .bump files under {}", dir.display());
    let mut failures = Vec::new();
    let mut known = Vec::new();
    let mut fixed = Vec::new();
    let mut total_lines = 0;
    for path in &files {
        let r = check_file(path, root);
        total_lines += r.eval_lines;
        failures.extend(r.failures);
        known.extend(r.known_bugs);
        fixed.extend(r.fixed);
    }
    let mut summary = String::new();
    for k in &known {
        writeln!(summary, "SKIP (known bug) {k}").unwrap();
    }
    for f in &fixed {
        writeln!(summary, "NOTE {f}").unwrap();
    }
    writeln!(
        summary,
        "corpus: {} files, {total_lines} eval lines, {} failures, {} known-bug skips, {} known bugs fixed",
        files.len(),
        failures.len(),
        known.len(),
        fixed.len()
    )
    .unwrap();
    eprintln!("{summary}");
    if !failures.is_empty() {
        panic!(
            "{} corpus mismatches:\n{}\n{summary}",
            failures.len(),
            failures.join("\n")
        );
    }
}

#[test]
fn expectation_lines_parse() {
    let src = "// eval: 0.5, -0.25 => 1, nan, -inf\n\
               // tolerance: 1e-5\n\
               // known-bug: something\n\
               // eval[off=0.5,0.25; freq=10]: 1, 2 => 3, 4, 5 // kink\n\
               // eval[freq=10, off=0.5,0.25]: 1, 2 => 3, 4, 5\n";
    let lines = parse_expectations(src).unwrap();
    assert_eq!(lines.len(), 3);
    assert_eq!((lines[0].u, lines[0].v), (0.5, -0.25));
    assert!(lines[0].expected[1].is_nan() && lines[0].expected[2] == f64::NEG_INFINITY);
    assert!(!lines[0].kink && lines[0].known_bug.is_none());
    assert_eq!(lines[0].value_tolerance, DEFAULT_VALUE_TOLERANCE);
    assert_eq!(
        lines[1].params,
        vec!["off=0.5,0.25".to_string(), "freq=10".to_string()]
    );
    assert!(lines[1].kink);
    assert_eq!(lines[1].known_bug.as_deref(), Some("something"));
    assert_eq!(lines[1].value_tolerance, 1e-5);
    assert_eq!(
        lines[2].params,
        vec!["freq=10".to_string(), "off=0.5,0.25".to_string()]
    );
    assert!(lines[2].known_bug.is_none());
    assert!(parse_expectations("// eval: 1, 2 => 3, 4\n").is_err());
    assert!(parse_expectations("// eval 1, 2 => 3, 4, 5\n").is_err());
    assert!(parse_expectations("// known-bug: dangling\n").is_err());
}

#[test]
fn tolerance_rules() {
    assert!(close(1.0, 1.0 + 5e-7, 1e-6, 1e-6));
    assert!(!close(1000.0, 1000.01, 1e-6, 1e-6));
    assert!(close(f64::NAN, f64::NAN, 1e-6, 1e-6));
    assert!(!close(f64::NAN, 0.0, 1e-6, 1e-6));
    assert!(!close(0.0, f64::NAN, 1e-6, 1e-6));
    assert!(close(f64::INFINITY, f64::INFINITY, 1e-6, 1e-6));
    assert!(!close(f64::INFINITY, f64::MAX, 1e-6, 1e-6));
}
