//! The exported functions' argument names, restored in the written WGSL.
//!
//! naga's namer makes every identifier unique across the whole module, so
//! the second exported function's `uv` argument comes out as `uv_1`, the
//! third's as `uv_2`. SPEC §9 spells the signatures with `uv` (and
//! `n, dpdu, dpdv`), and a reader of the module expects them: an argument is
//! local to its function, so each exported function may use the plain name
//! again. This pass renames, inside one exported function's text only, an
//! argument written `NAME_k` back to `NAME` — but only when `NAME` is not
//! already an identifier in that function (then nothing would be shadowed or
//! captured: naga's `NAME_k` names are unique in the module, and a plain
//! `NAME` absent from the function cannot be referred to by it).

/// One exported function: its written name and the canonical names of its
/// arguments, in order.
pub struct Export<'a> {
    pub name: &'a str,
    pub arguments: &'a [&'a str],
}

/// `text` with the arguments of each of `exports` renamed to their
/// canonical names where that is safe; functions not found are left alone.
pub fn canonical_argument_names(text: &str, exports: &[Export<'_>]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for export in exports {
        let header = format!("fn {}(", export.name);
        let Some(start) = lines.iter().position(|l| l.starts_with(&header)) else {
            continue;
        };
        // naga closes a function with a `}` alone at column 0.
        let Some(end) = lines
            .iter()
            .skip(start)
            .position(|l| l == "}")
            .map(|k| start + k)
        else {
            continue;
        };
        let Some(body) = lines.get(start..=end) else {
            continue;
        };
        let Some(written) = body.first().and_then(|l| argument_names(l, &header)) else {
            continue;
        };
        if written.len() != export.arguments.len() {
            continue;
        }
        let used: Vec<&str> = body.iter().flat_map(|l| identifiers(l)).collect();
        let renames: Vec<(String, &str)> = written
            .into_iter()
            .zip(export.arguments.iter().copied())
            .filter(|(w, c)| w != c && !used.contains(c))
            .collect();
        if renames.is_empty() {
            continue;
        }
        for line in lines.iter_mut().skip(start).take(end + 1 - start) {
            *line = rename_identifiers(line, &renames);
        }
    }
    let mut out = lines.join("\n");
    if text.ends_with('\n') {
        out.push('\n');
    }
    out
}

/// The argument names of a signature line `fn NAME(a: T, b: U) -> R {`.
fn argument_names(line: &str, header: &str) -> Option<Vec<String>> {
    let inside = line.get(header.len()..)?;
    let list = inside.get(..inside.find(')')?)?;
    if list.trim().is_empty() {
        return Some(Vec::new());
    }
    list.split(", ")
        .map(|arg| arg.split(':').next().map(|n| n.trim().to_string()))
        .collect()
}

fn is_start(c: char) -> bool {
    c.is_ascii_alphabetic() || c == '_'
}

fn is_continue(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// The tokens of one line of WGSL that are words: `(start, end, is an
/// identifier)`. Numbers such as `1e-3f` or `0x1fu` are words that are not
/// identifiers, so their letters are never renamed.
fn words(line: &str) -> Vec<(usize, usize, bool)> {
    let mut out = Vec::new();
    let mut chars = line.char_indices().peekable();
    while let Some((i, c)) = chars.next() {
        if is_start(c) || c.is_ascii_digit() {
            let mut end = i + c.len_utf8();
            while let Some(&(j, d)) = chars.peek() {
                if !is_continue(d) {
                    break;
                }
                end = j + d.len_utf8();
                chars.next();
            }
            out.push((i, end, is_start(c)));
        }
    }
    out
}

/// The identifiers of one line.
fn identifiers(line: &str) -> Vec<&str> {
    words(line)
        .into_iter()
        .filter(|&(_, _, ident)| ident)
        .filter_map(|(start, end, _)| line.get(start..end))
        .collect()
}

/// `line` with every whole identifier equal to a `from` replaced by its `to`.
fn rename_identifiers(line: &str, renames: &[(String, &str)]) -> String {
    let mut out = String::with_capacity(line.len());
    let mut copied = 0;
    for (start, end, ident) in words(line) {
        let Some(token) = line.get(start..end) else {
            continue;
        };
        if let Some((_, to)) = renames.iter().find(|(from, _)| ident && from == token) {
            out.push_str(line.get(copied..start).unwrap_or_default());
            out.push_str(to);
            copied = end;
        }
    }
    out.push_str(line.get(copied..).unwrap_or_default());
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "fn height(uv: vec2<f32>) -> f32 {\n    return uv.x;\n}\n\n\
        fn height_grad(uv_1: vec2<f32>) -> vec3<f32> {\n    let a = uv_1.x * 1e-3f;\n    \
        let uv_10 = uv_1;\n    return vec3(a, uv_10.y, 0f);\n}\n";

    #[test]
    fn restores_a_suffixed_argument_inside_its_function_only() {
        let out = canonical_argument_names(
            TEXT,
            &[
                Export {
                    name: "height",
                    arguments: &["uv"],
                },
                Export {
                    name: "height_grad",
                    arguments: &["uv"],
                },
            ],
        );
        assert!(out.contains("fn height_grad(uv: vec2<f32>) -> vec3<f32> {"));
        assert!(out.contains("let a = uv.x * 1e-3f;"));
        // A different identifier that merely starts the same is untouched.
        assert!(out.contains("let uv_10 = uv;"));
        assert!(out.contains("fn height(uv: vec2<f32>) -> f32 {\n    return uv.x;"));
    }

    #[test]
    fn leaves_an_argument_whose_plain_name_is_taken_in_the_function() {
        let text = "fn f(uv_1: vec2<f32>) -> f32 {\n    return uv(uv_1);\n}\n";
        let out = canonical_argument_names(
            text,
            &[Export {
                name: "f",
                arguments: &["uv"],
            }],
        );
        assert_eq!(out, text);
    }
}
