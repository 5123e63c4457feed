//! Unit tests of analysis that need its internals: the work "did you mean"
//! searches do, and shadowing of prelude functions.

use super::typeck::MAX_SUGGESTION_SEARCHES;
use super::{Globals, ParsedFile, analyse_with};
use crate::diag::Diagnostic;
use crate::front::parser;
use crate::ir::Span;

/// Analyses `src` alone (no prelude): the diagnostics, the number of
/// suggestion searches and the candidate names they looked at.
fn analyse_counting(src: &str) -> (Vec<Diagnostic>, usize, u64) {
    let file = parser::parse(src, 0).unwrap();
    let files = [ParsedFile {
        file: &file,
        is_prelude: false,
    }];
    let mut globals = Globals::default();
    let diags = analyse_with(&files, Span::new(0, src.len()), &mut globals)
        .err()
        .unwrap_or_default();
    (
        diags,
        globals.suggestion_searches.get(),
        globals.suggestion_candidates.get(),
    )
}

fn height_with(body: &str) -> String {
    format!("fn height(u: float, v: float) -> float {{ {body} return 1.0; }}\n")
}

/// Programs of `n` unknown names (`missing`, long enough to get a search)
/// among about `n` names in scope, in each of the shapes that were
/// quadratic.
fn shapes(n: usize) -> Vec<(&'static str, String)> {
    let lets: String = (0..n).map(|i| format!("let a{i} = missing; ")).collect();
    let fns: String = (0..n)
        .map(|i| format!("fn f{i}(x: float) -> float {{ return x; }}\n"))
        .collect();
    let calls: String = (0..n)
        .map(|i| format!("{{ let t{i} = missing(u); }} "))
        .collect();
    let params: String = (0..n)
        .map(|i| format!("param p{i}: float = 1.0;\n"))
        .collect();
    let uses: String = (0..n).map(|i| format!("let t{i} = missing; ")).collect();
    let fn_params: Vec<String> = (0..n).map(|i| format!("p{i}: float")).collect();
    let mixed: String = (0..n)
        .map(|i| format!("let a{i} = u; x += missing; "))
        .collect();
    vec![
        ("lets", height_with(&lets)),
        ("functions", fns + &height_with(&calls)),
        ("params", params + &height_with(&uses)),
        (
            "function parameters",
            format!(
                "fn g({}) -> float {{ {uses} return 1.0; }}\n{}",
                fn_params.join(", "),
                height_with("")
            ),
        ),
        ("mixed", height_with(&format!("var x = 0.0; {mixed}"))),
    ]
}

#[test]
fn unknown_names_cost_linear_work_in_suggestions() {
    // Counted work, not time: doubling the program must at most about
    // double the candidates the searches look at. Searching for every
    // unknown name, as before, quadruples it (each of 2n searches scans
    // 2n names).
    let (small, large) = (1_000, 2_000);
    for ((shape, a), (_, b)) in shapes(small).into_iter().zip(shapes(large)) {
        let (diags_a, searches_a, work_a) = analyse_counting(&a);
        let (diags_b, searches_b, work_b) = analyse_counting(&b);
        assert!(diags_a.len() >= small && diags_b.len() >= large, "{shape}");
        assert!(
            searches_b <= MAX_SUGGESTION_SEARCHES,
            "{shape}: {searches_b}"
        );
        assert!(work_a > 0, "{shape}: no suggestion was searched for");
        assert!(
            work_b as f64 <= 2.5 * work_a as f64,
            "{shape}: {work_a} candidates for {small} unknown names, {work_b} for {large}"
        );
        // At most the budget's passes over everything in scope.
        let in_scope = (large + 100) as u64;
        assert!(
            work_b <= MAX_SUGGESTION_SEARCHES as u64 * in_scope,
            "{shape}: {work_b}"
        );
        let _ = searches_a;
    }
}

/// An edit distance costs the product of the two lengths, so a name past
/// `MAX_SUGGESTED_NAME_BYTES` gets no search at all: a 520,000-character
/// unknown name next to its 520,000-character neighbour hung `check`.
#[test]
fn a_very_long_unknown_name_is_not_searched_for() {
    let long = "a".repeat(20_000);
    let src =
        format!("fn height(u: float, v: float) -> float {{ let {long} = 1.0; return {long}x; }}");
    let (diags, _, work) = analyse_counting(&src);
    assert_eq!(diags.len(), 1);
    assert_eq!(work, 0, "a search ran over the long name");
    let short = height_with("let value = u; let w = valu;");
    let (_, _, work) = analyse_counting(&short);
    assert!(work > 0, "short names must still be searched for");
}

#[test]
fn the_first_unknown_names_of_a_report_keep_their_suggestions() {
    let n = 3 * MAX_SUGGESTION_SEARCHES;
    let lets: String = (0..n).map(|i| format!("let a{i} = valu; ")).collect();
    let src = height_with(&format!("let value = u; {lets}"));
    let (diags, searches, _) = analyse_counting(&src);
    assert_eq!(diags.len(), n);
    assert_eq!(searches, MAX_SUGGESTION_SEARCHES);
    let suggested = |d: &Diagnostic| d.help.iter().any(|h| h == "did you mean `value`?");
    // The rendered report shows the first `diag::MAX_RENDERED` errors:
    // every one of those still has its suggestion.
    assert!(diags.iter().take(crate::diag::MAX_RENDERED).all(suggested));
    assert_eq!(
        diags.iter().filter(|d| suggested(d)).count(),
        MAX_SUGGESTION_SEARCHES
    );
    // Past the budget too, a function's name used as a value still gets
    // its hint, which needs no search.
    let src = height_with(&format!("{lets} let x = floor;"));
    let (diags, _, _) = analyse_counting(&src);
    let last = diags.last().unwrap();
    assert!(
        last.help
            .iter()
            .any(|h| h.contains("`floor` is a function: call it")),
        "{last:?}"
    );
}

#[test]
fn scopes_resolve_and_unbind_names_in_order() {
    // Inner blocks shadow, leaving a block restores the outer binding, and
    // a duplicate is reported only within one block.
    let ok = height_with(
        "let x = 1.0; { let x = vec2(u); let y = x.x; } let z = x * 2.0; \
         { let x = 3; { let x = true; } let w = x + 1; }",
    );
    let (diags, _, _) = analyse_counting(&ok);
    assert!(diags.is_empty(), "{diags:?}");
    let dup = height_with("let x = 1.0; { let y = x; } let x = 2.0;");
    let (diags, _, _) = analyse_counting(&dup);
    assert_eq!(diags.len(), 1, "{diags:?}");
    assert!(diags[0].message.contains("already declared in this block"));
    let gone = height_with("{ let inner = 1.0; } let z = inner;");
    let (diags, _, _) = analyse_counting(&gone);
    assert_eq!(diags.len(), 1, "{diags:?}");
    assert!(diags[0].message.contains("cannot find `inner`"));
}

#[test]
fn shadowing_a_prelude_function_with_another_return_type_is_one_error_at_the_user_definition() {
    let user = "fn perlin(p: vec2) -> vec3 { return vec3(1.0); }\n";
    // Whether or not a prelude function that calls `perlin(vec2)` is used.
    for height in [
        "fn height(u: float, v: float) -> float { return perlin(vec2(u, v)).x; }",
        "fn height(u: float, v: float) -> float { return fbm(vec2(u, v), 3); }",
    ] {
        let src = format!("{user}{height}");
        let err = crate::compile(&src, "t.bump").err().unwrap();
        assert_eq!(err.diagnostics.len(), 1, "{}", err.render());
        let d = &err.diagnostics[0];
        assert_eq!(
            d.message,
            "`perlin(vec2) -> vec3` shadows the prelude's `perlin(vec2) -> float`, \
             which returns a different type"
        );
        let at = d.location(&err.sources).unwrap();
        // The primary label is the return type.
        assert_eq!((at.file.as_str(), at.line, at.column), ("t.bump", 1, 23));
        assert!(d.help.iter().any(|h| h.contains("return `float`")));
    }
}

#[test]
fn shadowing_a_prelude_function_with_its_return_type_or_a_new_signature_compiles() {
    // Same signature and return type: the prelude's `fbm` sums the user's.
    let same = "fn perlin(p: vec2) -> float { return p.x; }\n\
                fn height(u: float, v: float) -> float { return fbm(vec2(u, v), 2); }";
    let compiled = crate::compile(same, "t.bump").unwrap();
    let params = crate::ir::ParamValues::defaults(&compiled.module);
    let [f, _, _] = crate::eval_grad(&compiled.module, &params, 0.5, 0.25).unwrap();
    let prelude = crate::compile(
        "fn height(u: float, v: float) -> float { return fbm(vec2(u, v), 2); }",
        "p.bump",
    )
    .unwrap();
    let [g, _, _] = crate::eval_grad(&prelude.module, &params, 0.5, 0.25).unwrap();
    assert_ne!(f, g, "the user's perlin is not the one fbm sums");
    // Another parameter list is an overload, free to return anything.
    let overload = "fn perlin(p: vec4) -> vec3 { return p.xyz; }\n\
                    fn height(u: float, v: float) -> float { \
                    return perlin(vec4(u)).y + fbm(vec2(u, v), 2); }";
    assert!(crate::compile(overload, "t.bump").is_ok());
}
