//! The TextMate grammar `editors/textmate/bump.tmLanguage.json` against the
//! real lexer: a small TextMate-style tokenizer applies the grammar's
//! regexes (kept in the subset Oniguruma and Rust's `regex` share) to every
//! example and test shader, and each lexer token must get the scope its kind
//! calls for, every non-whitespace character some scope, and every comment
//! (what the lexer skips) a comment scope.

use std::path::{Path, PathBuf};

use regex::Regex;
use serde_json::Value;
use wrinkle_compiler::front::lexer::{Tok, tokenize};

const GRAMMAR: &str = include_str!("../editors/textmate/bump.tmLanguage.json");

/// One grammar rule, after `include`s are flattened in order.
enum Rule {
    Match {
        regex: Regex,
        name: Option<String>,
        captures: Vec<(usize, String)>,
    },
    Block {
        begin: Regex,
        end: Regex,
        name: String,
    },
}

fn captures_of(rule: &Value) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    if let Some(map) = rule["captures"].as_object() {
        for (group, scope) in map {
            let group: usize = group.parse().expect("capture groups are numbers");
            let name = scope["name"].as_str().expect("a capture has a name");
            out.push((group, name.to_string()));
        }
    }
    out.sort();
    out
}

fn regex(text: &str) -> Regex {
    Regex::new(text).unwrap_or_else(|e| panic!("the grammar regex {text:?} is not portable: {e}"))
}

fn flatten(patterns: &Value, repository: &Value, out: &mut Vec<Rule>) {
    for rule in patterns.as_array().expect("patterns is an array") {
        if let Some(include) = rule["include"].as_str() {
            let key = include
                .strip_prefix('#')
                .expect("only #repository includes");
            let entry = &repository[key];
            assert!(
                !entry.is_null(),
                "include {include} has no repository entry"
            );
            flatten(&entry["patterns"], repository, out);
        } else if let Some(text) = rule["match"].as_str() {
            out.push(Rule::Match {
                regex: regex(text),
                name: rule["name"].as_str().map(str::to_string),
                captures: captures_of(rule),
            });
        } else {
            let begin = rule["begin"].as_str().expect("a rule has match or begin");
            let end = rule["end"].as_str().expect("a begin rule has an end");
            out.push(Rule::Block {
                begin: regex(begin),
                end: regex(end),
                name: rule["name"]
                    .as_str()
                    .expect("a block rule has a name")
                    .to_string(),
            });
        }
    }
}

fn grammar() -> (Value, Vec<Rule>) {
    let json: Value = serde_json::from_str(GRAMMAR).expect("the grammar is JSON");
    assert_eq!(json["scopeName"], "source.bump");
    let mut rules = Vec::new();
    flatten(&json["patterns"], &json["repository"], &mut rules);
    (json, rules)
}

/// The scope of every byte of `text` (`None`: no rule covered it), found as
/// a TextMate engine does: line by line, at each position the rule whose
/// match starts first wins, ties going to the earlier rule.
fn scopes(rules: &[Rule], text: &str) -> Vec<Option<String>> {
    let mut out = vec![None; text.len()];
    let mut in_block: Option<usize> = None;
    let mut line_start = 0;
    for raw_line in text.split('\n') {
        let line = raw_line.strip_suffix('\r').unwrap_or(raw_line);
        let mut at = 0;
        let mut mark = |from: usize, to: usize, scope: &str| {
            for slot in &mut out[line_start + from..line_start + to] {
                *slot = Some(scope.to_string());
            }
        };
        while at < line.len() {
            if let Some(index) = in_block {
                let Rule::Block { end, name, .. } = &rules[index] else {
                    unreachable!()
                };
                match end.find_at(line, at) {
                    Some(m) => {
                        mark(at, m.end(), name);
                        at = m.end();
                        in_block = None;
                    }
                    None => {
                        mark(at, line.len(), name);
                        at = line.len();
                    }
                }
                continue;
            }
            // The earliest match; the first rule among equals.
            let mut best: Option<(usize, usize, usize)> = None; // (start, end, rule)
            for (index, rule) in rules.iter().enumerate() {
                let found = match rule {
                    Rule::Match { regex, .. } => regex.find_at(line, at),
                    Rule::Block { begin, .. } => begin.find_at(line, at),
                };
                if let Some(m) = found {
                    assert!(m.end() > m.start(), "an empty match in {line:?}");
                    if best.is_none_or(|(start, _, _)| m.start() < start) {
                        best = Some((m.start(), m.end(), index));
                    }
                }
            }
            let Some((start, end, index)) = best else {
                break;
            };
            match &rules[index] {
                Rule::Match {
                    regex,
                    name,
                    captures,
                } => {
                    if let Some(name) = name {
                        mark(start, end, name);
                    }
                    let groups = regex.captures_at(line, at).expect("it matched");
                    for (group, scope) in captures {
                        if let Some(g) = groups.get(*group) {
                            mark(g.start(), g.end(), scope);
                        }
                    }
                    at = end;
                }
                Rule::Block { name, .. } => {
                    mark(start, end, name);
                    at = end;
                    in_block = Some(index);
                }
            }
        }
        line_start += raw_line.len() + 1;
    }
    out
}

fn shader_files() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for dir in ["examples", "tests/shaders/ok"] {
        for entry in std::fs::read_dir(root.join(dir)).expect("the folder exists") {
            let path = entry.expect("a directory entry").path();
            if path.extension().is_some_and(|e| e == "bump") {
                files.push(path);
            }
        }
    }
    files.sort();
    assert!(files.len() >= 20, "too few shaders found: {files:?}");
    files
}

/// The prelude's public functions (a leading `_` marks private helpers).
fn prelude_functions() -> Vec<String> {
    let fn_name = Regex::new(r"(?m)^fn ([A-Za-z][A-Za-z0-9_]*)").expect("a valid regex");
    let mut names: Vec<String> = wrinkle_compiler::prelude::FILES
        .iter()
        .flat_map(|(_, text)| fn_name.captures_iter(text).map(|c| c[1].to_string()))
        .collect();
    names.sort();
    names.dedup();
    names
}

/// Builtin and prelude function names, from the compiler itself.
struct KnownNames {
    builtins: Vec<&'static str>,
    prelude: Vec<String>,
}

const TYPES: [&str; 6] = ["float", "int", "bool", "vec2", "vec3", "vec4"];

/// The scope a lexer token must get, from its kind and neighbours.
fn expected_scope(
    names: &KnownNames,
    previous: Option<&Tok>,
    token: &Tok,
    next: Option<&Tok>,
) -> Option<&'static str> {
    Some(match token {
        Tok::Fn => "storage.type.function.bump",
        Tok::Param => "storage.modifier.param.bump",
        Tok::Const => "storage.modifier.const.bump",
        Tok::Let | Tok::Var => "storage.type.variable.bump",
        Tok::Return | Tok::If | Tok::Else | Tok::For | Tok::In => "keyword.control.bump",
        Tok::True | Tok::False => "constant.language.boolean.bump",
        Tok::Int(_) => "constant.numeric.integer.bump",
        Tok::Float(_) | Tok::TrailingDotFloat(_) => "constant.numeric.float.bump",
        Tok::DotDot => "keyword.operator.range.bump",
        Tok::Arrow => "keyword.operator.arrow.bump",
        Tok::Semi => "punctuation.terminator.statement.bump",
        Tok::Comma => "punctuation.separator.comma.bump",
        Tok::Ident(name) => match previous {
            Some(Tok::Fn) => "entity.name.function.bump",
            Some(Tok::Param) => "variable.other.constant.param.bump",
            Some(Tok::Const) => "variable.other.constant.bump",
            Some(Tok::Let | Tok::Var) => "variable.other.declaration.bump",
            Some(Tok::Dot) => "variable.other.member.bump",
            _ if TYPES.contains(name) => "storage.type.primitive.bump",
            _ if names.builtins.contains(name) => "support.function.builtin.bump",
            _ if names.prelude.iter().any(|p| p == name) => "support.function.prelude.bump",
            _ if next == Some(&Tok::LParen) => "entity.name.function.call.bump",
            _ => "variable.other.bump",
        },
        _ => return None,
    })
}

#[test]
fn every_shader_is_highlighted_consistently_with_the_lexer() {
    let (_, rules) = grammar();
    let names = KnownNames {
        builtins: wrinkle_compiler::front::sema::builtins::builtin_names().collect(),
        prelude: prelude_functions(),
    };
    let mut checked_tokens = 0;
    let mut comment_bytes = 0;
    for path in shader_files() {
        let file = path.display();
        let text = std::fs::read_to_string(&path).expect("the shader is UTF-8");
        let scoped = scopes(&rules, &text);
        let tokens = tokenize(&text).unwrap_or_else(|e| panic!("{file}: lexer error {e:?}"));
        let mut in_token = vec![false; text.len()];
        for (k, (start, token, end)) in tokens.iter().enumerate() {
            let here = || {
                let line = text[..*start].matches('\n').count() + 1;
                format!("{file}:{line}: `{}`", &text[*start..*end])
            };
            in_token[*start..*end].iter_mut().for_each(|b| *b = true);
            let scope = scoped[*start].as_deref();
            // One grammar scope per lexer token: no rule splits a token.
            for s in &scoped[*start..*end] {
                assert_eq!(s.as_deref(), scope, "{} is split between scopes", here());
            }
            let previous = k.checked_sub(1).map(|p| &tokens[p].1);
            let next = tokens.get(k + 1).map(|n| &n.1);
            match expected_scope(&names, previous, token, next) {
                Some(expected) => assert_eq!(scope, Some(expected), "{}", here()),
                None => assert!(
                    scope.is_some_and(
                        |s| s.starts_with("keyword.operator.") || s.starts_with("punctuation.")
                    ),
                    "{}: operator or punctuation expected, got {scope:?}",
                    here()
                ),
            }
            checked_tokens += 1;
        }
        // What the lexer skips is whitespace (a byte-order mark too) or
        // comment, and the grammar agrees.
        for (at, c) in text.char_indices() {
            let scope = scoped[at].as_deref();
            let is_comment = scope.is_some_and(|s| s.starts_with("comment."));
            let line = text[..at].matches('\n').count() + 1;
            if in_token[at] {
                assert!(!is_comment, "{file}:{line}: code scoped as a comment");
            } else if !c.is_whitespace() && c != '\u{feff}' {
                assert!(
                    is_comment,
                    "{file}:{line}: {c:?} outside any token is {scope:?}"
                );
                comment_bytes += 1;
            }
        }
    }
    assert!(
        checked_tokens > 5000,
        "only {checked_tokens} tokens checked"
    );
    assert!(
        comment_bytes > 1000,
        "only {comment_bytes} comment bytes checked"
    );
}

#[test]
fn comments_swallow_the_rest_of_their_line() {
    let (_, rules) = grammar();
    let text = "let a = 1.0; // fn if 0..8 sin(x) /* not a block\nlet b = /* x\n y */ 2e-3;\n";
    let scoped = scopes(&rules, text);
    let line_comment = text.find("//").unwrap();
    let line_end = text.find('\n').unwrap();
    for s in &scoped[line_comment..line_end] {
        assert_eq!(s.as_deref(), Some("comment.line.double-slash.bump"));
    }
    let block = text.find("/* x").unwrap();
    let block_end = text.find("*/").unwrap() + 2;
    for (at, s) in scoped.iter().enumerate().take(block_end).skip(block) {
        if text.as_bytes()[at] != b'\n' {
            assert_eq!(s.as_deref(), Some("comment.block.bump"), "byte {at}");
        }
    }
    let number = text.find("2e-3").unwrap();
    assert_eq!(
        scoped[number].as_deref(),
        Some("constant.numeric.float.bump")
    );
    assert_eq!(
        scoped[number + 3].as_deref(),
        Some("constant.numeric.float.bump")
    );
}

#[test]
fn numbers_ranges_and_swizzles_get_their_scopes() {
    let (_, rules) = grammar();
    let text = "for i in 0..8 { p.xy = 1. + .5 * 1.0e3 + 12 + x.rgb; } 2.5..4.0";
    let scoped = scopes(&rules, text);
    let scope_of = |needle: &str, nth: usize| {
        let at = text.match_indices(needle).nth(nth).unwrap().0;
        scoped[at].clone().unwrap_or_default()
    };
    assert_eq!(scope_of("0", 0), "constant.numeric.integer.bump");
    assert_eq!(scope_of("..", 0), "keyword.operator.range.bump");
    assert_eq!(scope_of("8", 0), "constant.numeric.integer.bump");
    assert_eq!(scope_of("1.", 0), "constant.numeric.float.bump");
    assert_eq!(scope_of(".5", 0), "constant.numeric.float.bump");
    assert_eq!(scope_of("1.0e3", 0), "constant.numeric.float.bump");
    assert_eq!(scope_of("12", 0), "constant.numeric.integer.bump");
    assert_eq!(scope_of("xy", 0), "variable.other.member.bump");
    assert_eq!(scope_of("rgb", 0), "variable.other.member.bump");
    assert_eq!(scope_of("2.5", 0), "constant.numeric.float.bump");
    assert_eq!(scope_of("..", 1), "keyword.operator.range.bump");
    assert_eq!(scope_of("4.0", 0), "constant.numeric.float.bump");
}

#[test]
fn the_grammar_names_every_builtin_and_prelude_function() {
    let (json, _) = grammar();
    let patterns = json["repository"]["functions"]["patterns"]
        .as_array()
        .unwrap();
    let listed = |scope: &str| -> Vec<String> {
        let rule = patterns.iter().find(|p| p["name"] == scope).unwrap();
        let text = rule["match"].as_str().unwrap();
        let inner = text
            .strip_prefix(r"\b(?:")
            .and_then(|t| t.strip_suffix(r")\b"))
            .unwrap();
        let mut names: Vec<String> = inner.split('|').map(str::to_string).collect();
        names.sort();
        names
    };
    let mut builtins: Vec<String> = wrinkle_compiler::front::sema::builtins::builtin_names()
        .filter(|n| !TYPES.contains(n))
        .map(str::to_string)
        .collect();
    builtins.sort();
    assert_eq!(listed("support.function.builtin.bump"), builtins);
    assert_eq!(
        listed("support.function.prelude.bump"),
        prelude_functions(),
        "update editors/textmate/bump.tmLanguage.json for the prelude"
    );
}

#[test]
fn the_vscode_package_points_at_the_grammar() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("editors/textmate");
    let read = |name: &str| -> Value {
        serde_json::from_str(&std::fs::read_to_string(root.join(name)).unwrap()).unwrap()
    };
    let package = read("package.json");
    let grammar = &package["contributes"]["grammars"][0];
    assert_eq!(grammar["scopeName"], "source.bump");
    assert!(root.join(grammar["path"].as_str().unwrap()).exists());
    let language = &package["contributes"]["languages"][0];
    assert_eq!(language["extensions"][0], ".bump");
    let config = read(language["configuration"].as_str().unwrap());
    assert_eq!(config["comments"]["lineComment"], "//");
}
