//! Semantic analysis: from parsed files to a checked program and the IR.
//!
//! Order of work: collect items (user file and prelude), fold consts in
//! dependency order, check params, build the overload table (a user function
//! shadows a prelude function of the same signature everywhere), check every
//! body, refuse recursion naming the cycle, then lower the entry points by
//! inlining and enforce the size and cost limits of SPEC §8.

pub mod builtins;
pub mod lower;
pub mod tast;
pub mod typeck;

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::indexing_slicing)]
mod tests;

use crate::diag::Diagnostic;
use crate::front::ast::{self, ExprKind, Item};
use crate::ir::{self, ConstValue, Span, Type};
use crate::{interp, params};
use std::cell::Cell;
use std::collections::{HashMap, HashSet};
use tast::{FnId, TFn, VarKind};
use typeck::{Checker, Context};

/// The most operations one evaluation may be estimated to take (SPEC §8).
pub const MAX_OPS_PER_EVAL: f64 = 1e8;

/// A function's signature in the overload table.
#[derive(Clone, Debug)]
pub struct FnDef {
    pub name: String,
    pub params: Vec<Type>,
    pub ret: Type,
    pub span: Span,
    pub from_prelude: bool,
}

#[derive(Clone, Debug)]
pub enum ConstEntry {
    Value(ConstValue),
    /// Its definition had an error (already reported).
    Failed,
}

/// What names resolve to outside function bodies.
#[derive(Default)]
pub struct Globals {
    pub fns: Vec<FnDef>,
    pub fns_by_name: HashMap<String, Vec<FnId>>,
    pub consts: HashMap<String, ConstEntry>,
    pub params: Vec<ir::Param>,
    /// Name → index in `params`.
    pub param_index: HashMap<String, usize>,
    /// Every declared param name, known before the params themselves are checked.
    pub param_names: HashSet<String>,
    /// "Did you mean" searches made so far in this compilation
    /// (bounded by [`typeck::MAX_SUGGESTION_SEARCHES`]).
    pub suggestion_searches: Cell<usize>,
    /// Candidate names those searches looked at: the work they did.
    pub suggestion_candidates: Cell<u64>,
}

/// The checked program: the overload table and every function's typed body.
pub struct Program {
    pub fns: Vec<FnDef>,
    pub bodies: Vec<Option<TFn>>,
}

/// One parsed file of the compilation.
pub struct ParsedFile<'a> {
    pub file: &'a ast::File,
    pub is_prelude: bool,
}

/// The result of analysis: the IR module's parts before autodiff.
pub struct Analysed {
    pub params: Vec<ir::Param>,
    pub height: ir::Function,
    pub albedo: Option<ir::Function>,
}

fn type_list(types: &[Type]) -> String {
    types
        .iter()
        .map(|t| t.name())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Names of consts an expression mentions (for the dependency order).
fn mentioned_names(e: &ast::Expr, out: &mut Vec<String>) {
    match &e.kind {
        ExprKind::Name(id) => out.push(id.name.clone()),
        ExprKind::Unary(_, a) => mentioned_names(a, out),
        ExprKind::Chain(first, rest) => {
            mentioned_names(first, out);
            for (_, _, r) in rest {
                mentioned_names(r, out);
            }
        }
        ExprKind::Ternary(a, b, c) => {
            mentioned_names(a, out);
            mentioned_names(b, out);
            mentioned_names(c, out);
        }
        ExprKind::Call(_, args) => args.iter().for_each(|a| mentioned_names(a, out)),
        ExprKind::Swizzle(a, _) => mentioned_names(a, out),
        _ => {}
    }
}

/// Evaluates a checked constant expression with the reference interpreter,
/// so folding has exactly the run-time semantics.
fn evaluate_constant(
    program: &Program,
    value: &tast::TExpr,
) -> Result<ConstValue, Box<Diagnostic>> {
    let lowerer = lower::Lowerer::new(program, "const", Vec::new(), value.ty, value.span);
    let f = lowerer.lower_entry(None, Some(value))?;
    let params = ir::ParamValues { values: Vec::new() };
    match interp::eval(&f, &params, &[]) {
        Ok(v) => Ok(v.to_const()),
        Err(e) => Err(Box::new(
            Diagnostic::error(
                format!("internal error while folding a constant: {e}"),
                value.span,
                "here",
            )
            .with_note("this is a bug in Wrinkle; please report it"),
        )),
    }
}

struct ConstItem<'a> {
    decl: &'a ast::ConstDecl,
    is_prelude: bool,
}

/// Folds every const in dependency order (no recursion over the chain, so a
/// long chain of consts cannot overflow the stack).
fn fold_consts(files: &[ParsedFile<'_>], globals: &mut Globals, diags: &mut Vec<Diagnostic>) {
    let empty = Program {
        fns: Vec::new(),
        bodies: Vec::new(),
    };
    let mut items: Vec<ConstItem<'_>> = Vec::new();
    let mut index: HashMap<String, usize> = HashMap::new();
    // User consts shadow prelude consts of the same name: take them first.
    for pass_prelude in [false, true] {
        for pf in files.iter().filter(|f| f.is_prelude == pass_prelude) {
            for item in &pf.file.items {
                if let Item::Const(c) = item {
                    if let Some(&prev) = index.get(&c.name.name) {
                        let prev_item = items.get(prev);
                        if prev_item.is_some_and(|p| p.is_prelude == pf.is_prelude) {
                            let prev_span = prev_item.map_or(c.name.span, |p| p.decl.name.span);
                            diags.push(
                                Diagnostic::error(
                                    format!("const `{}` is defined twice", c.name.name),
                                    c.name.span,
                                    "defined again here",
                                )
                                .with_secondary(prev_span, "first defined here"),
                            );
                        }
                        continue;
                    }
                    index.insert(c.name.name.clone(), items.len());
                    items.push(ConstItem {
                        decl: c,
                        is_prelude: pf.is_prelude,
                    });
                }
            }
        }
    }
    // Kahn's algorithm over "mentions" edges between consts.
    let deps: Vec<Vec<usize>> = items
        .iter()
        .map(|it| {
            let mut names = Vec::new();
            mentioned_names(&it.decl.value, &mut names);
            let mut d: Vec<usize> = names.iter().filter_map(|n| index.get(n).copied()).collect();
            d.sort_unstable();
            d.dedup();
            d
        })
        .collect();
    let mut remaining: Vec<usize> = deps.iter().map(Vec::len).collect();
    let mut users: Vec<Vec<usize>> = vec![Vec::new(); items.len()];
    for (i, d) in deps.iter().enumerate() {
        for &j in d {
            if let Some(u) = users.get_mut(j) {
                u.push(i);
            }
        }
    }
    let mut ready: Vec<usize> = (0..items.len())
        .filter(|&i| remaining.get(i) == Some(&0))
        .collect();
    let mut done = vec![false; items.len()];
    while let Some(i) = ready.pop() {
        let Some(item) = items.get(i) else { continue };
        if let Some(d) = done.get_mut(i) {
            *d = true;
        }
        let mut checker = Checker::new(globals, item.decl.ty.ty, Context::Constant);
        let c = checker.expr(&item.decl.value);
        let value = checker.expect(
            c,
            item.decl.ty.ty,
            &format!("const `{}`", item.decl.name.name),
        );
        let failed = !checker.diags.is_empty() || value.is_error();
        diags.append(&mut checker.diags);
        let entry = if failed {
            ConstEntry::Failed
        } else {
            match evaluate_constant(&empty, &value) {
                Ok(v) => ConstEntry::Value(v),
                Err(d) => {
                    diags.push(*d);
                    ConstEntry::Failed
                }
            }
        };
        globals.consts.insert(item.decl.name.name.clone(), entry);
        for &u in users.get(i).map(Vec::as_slice).unwrap_or(&[]) {
            if let Some(r) = remaining.get_mut(u) {
                *r = r.saturating_sub(1);
                if *r == 0 {
                    ready.push(u);
                }
            }
        }
    }
    for (i, item) in items.iter().enumerate() {
        if !done.get(i).copied().unwrap_or(true) {
            diags.push(
                Diagnostic::error(
                    format!("const `{}` depends on itself", item.decl.name.name),
                    item.decl.name.span,
                    "part of a cycle of consts",
                )
                .with_help("a const may use only consts defined without reference back to it"),
            );
            globals
                .consts
                .insert(item.decl.name.name.clone(), ConstEntry::Failed);
        }
    }
}

fn const_scalar(v: &ConstValue) -> Option<f64> {
    match v {
        ConstValue::Int(i) => Some(f64::from(*i)),
        ConstValue::Float(c) if c.len() == 1 => c.first().map(|x| f64::from(*x)),
        _ => None,
    }
}

fn check_params(files: &[ParsedFile<'_>], globals: &mut Globals, diags: &mut Vec<Diagnostic>) {
    let empty = Program {
        fns: Vec::new(),
        bodies: Vec::new(),
    };
    let mut params: Vec<ir::Param> = Vec::new();
    let mut index: HashMap<String, usize> = HashMap::new();
    for pf in files {
        for item in &pf.file.items {
            let Item::Param(p) = item else { continue };
            if pf.is_prelude {
                diags.push(Diagnostic::error(
                    "the prelude cannot declare params",
                    p.span,
                    "here",
                ));
                continue;
            }
            if let Some(prev) = index.get(&p.name.name).and_then(|&i| params.get(i)) {
                diags.push(
                    Diagnostic::error(
                        format!("param `{}` is declared twice", p.name.name),
                        p.name.span,
                        "declared again here",
                    )
                    .with_secondary(prev.span, "first declared here"),
                );
                continue;
            }
            if globals.consts.contains_key(&p.name.name) {
                diags.push(Diagnostic::error(
                    format!("`{}` is both a param and a const", p.name.name),
                    p.name.span,
                    "rename one of them",
                ));
            }
            let ty = p.ty.ty;
            if ty == Type::Bool {
                diags.push(
                    Diagnostic::error("params cannot be `bool`", p.ty.span, "not a param type")
                        .with_help("use an int param (0 or 1) instead")
                        .with_note("param types are float, int, vec2, vec3 and vec4"),
                );
                continue;
            }
            let eval = |e: &ast::Expr,
                        want: Type,
                        what: &str,
                        diags: &mut Vec<Diagnostic>|
             -> Option<ConstValue> {
                let mut checker = Checker::new(globals, want, Context::Constant);
                let c = checker.expr(e);
                let value = checker.expect(c, want, what);
                let failed = !checker.diags.is_empty() || value.is_error();
                diags.append(&mut checker.diags);
                if failed {
                    return None;
                }
                match evaluate_constant(&empty, &value) {
                    Ok(v) => Some(v),
                    Err(d) => {
                        diags.push(*d);
                        None
                    }
                }
            };
            let Some(default) = eval(
                &p.default,
                ty,
                &format!("the default of `{}`", p.name.name),
                diags,
            ) else {
                continue;
            };
            let scalar = if ty == Type::Int {
                Type::Int
            } else {
                Type::Float
            };
            let mut range = None;
            if let Some((lo, hi)) = &p.range {
                let lo_v = eval(lo, scalar, "a range bound", diags).and_then(|v| const_scalar(&v));
                let hi_v = eval(hi, scalar, "a range bound", diags).and_then(|v| const_scalar(&v));
                let (Some(l), Some(h)) = (lo_v, hi_v) else {
                    continue;
                };
                // NaN would pass every comparison below (and let any value
                // through the CLI's check); an infinite bound is no bound.
                if let Some((bound, span)) = [(l, lo.span), (h, hi.span)]
                    .into_iter()
                    .find(|(b, _)| !b.is_finite())
                {
                    diags.push(Diagnostic::error(
                        format!(
                            "the range of param `{}` has a bound that is not a finite number ({})",
                            p.name.name,
                            params::format_bound(bound)
                        ),
                        span,
                        "not finite",
                    ));
                    continue;
                }
                if l > h {
                    diags.push(Diagnostic::error(
                        format!(
                            "empty range {}..{} for param `{}`",
                            params::format_bound(l),
                            params::format_bound(h),
                            p.name.name
                        ),
                        lo.span.to(hi.span),
                        "the low bound is above the high bound",
                    ));
                    continue;
                }
                let comps: Vec<f64> = match &default {
                    ConstValue::Int(i) => vec![f64::from(*i)],
                    ConstValue::Float(c) => c.iter().map(|x| f64::from(*x)).collect(),
                    ConstValue::Bool(_) => Vec::new(),
                };
                if comps.iter().any(|x| !(l..=h).contains(x)) {
                    diags.push(
                        Diagnostic::error(
                            format!(
                                "the default of `{}` is outside its range {}..{}",
                                p.name.name,
                                params::format_bound(l),
                                params::format_bound(h)
                            ),
                            p.default.span,
                            "not in the range",
                        )
                        .with_secondary(lo.span.to(hi.span), "the range (inclusive)"),
                    );
                    continue;
                }
                range = Some((l, h));
            }
            index.insert(p.name.name.clone(), params.len());
            params.push(ir::Param {
                name: p.name.name.clone(),
                ty,
                default,
                range,
                span: p.span,
            });
        }
    }
    globals.params = params;
    globals.param_index = index;
}

/// The functions of the program, `decls[id]` declaring `globals.fns[id]`.
struct Collected<'a> {
    decls: Vec<&'a ast::FnDecl>,
    /// A user function shadows a prelude one with another return type
    /// (reported): prelude bodies calling it may then fail to check, with
    /// errors in code the user never wrote.
    shadow_conflict: bool,
}

fn collect_fns<'a>(
    files: &'a [ParsedFile<'a>],
    globals: &mut Globals,
    diags: &mut Vec<Diagnostic>,
) -> Collected<'a> {
    let mut decls: Vec<&ast::FnDecl> = Vec::new();
    let mut shadow_conflict = false;
    // User functions first, so a prelude function of the same signature is shadowed.
    for pass_prelude in [false, true] {
        for pf in files.iter().filter(|f| f.is_prelude == pass_prelude) {
            for item in &pf.file.items {
                let Item::Fn(f) = item else { continue };
                let params: Vec<Type> = f.params.iter().map(|(_, t)| t.ty).collect();
                let existing = globals
                    .fns_by_name
                    .get(&f.name.name)
                    .and_then(|ids| {
                        ids.iter()
                            .find(|&&id| globals.fns.get(id).is_some_and(|d| d.params == params))
                    })
                    .copied();
                if let Some(prev) = existing {
                    let prev_def = globals.fns.get(prev);
                    if prev_def.is_some_and(|d| d.from_prelude == pf.is_prelude) {
                        diags.push(
                            Diagnostic::error(
                                format!(
                                    "function `{}({})` is defined twice",
                                    f.name.name,
                                    type_list(&params)
                                ),
                                f.name.span,
                                "defined again here",
                            )
                            .with_secondary(
                                prev_def.map_or(f.span, |d| d.span),
                                "first defined here",
                            )
                            .with_help("overloads must differ in their parameter types"),
                        );
                    } else if let (Some(user), true) = (decls.get(prev), pf.is_prelude)
                        && user.ret.ty != f.ret.ty
                    {
                        // The user's function replaces this one inside the
                        // prelude too, where its callers expect this return
                        // type: report it here, at the user's definition,
                        // whether or not any of those callers is used.
                        shadow_conflict = true;
                        diags.push(shadow_return_mismatch(user, f, &params));
                    }
                    continue;
                }
                let id = globals.fns.len();
                globals.fns.push(FnDef {
                    name: f.name.name.clone(),
                    params,
                    ret: f.ret.ty,
                    span: f.name.span,
                    from_prelude: pf.is_prelude,
                });
                globals
                    .fns_by_name
                    .entry(f.name.name.clone())
                    .or_default()
                    .push(id);
                decls.push(f);
            }
        }
    }
    Collected {
        decls,
        shadow_conflict,
    }
}

/// A user function `user` with the signature of the prelude's `prelude` but
/// another return type (docs/language.md §4: it would replace the prelude's
/// everywhere, the prelude's own callers included).
fn shadow_return_mismatch(
    user: &ast::FnDecl,
    prelude: &ast::FnDecl,
    params: &[Type],
) -> Diagnostic {
    let name = &user.name.name;
    let sig = format!("{name}({})", type_list(params));
    let (mine, theirs) = (user.ret.ty, prelude.ret.ty);
    Diagnostic::error(
        format!(
            "`{sig} -> {mine}` shadows the prelude's `{sig} -> {theirs}`, which returns a different type"
        ),
        user.ret.span,
        format!("the prelude's `{sig}` returns `{theirs}`"),
    )
    .with_secondary(user.name.span, "same name and parameter types as a prelude function")
    .with_note(format!(
        "a function with a prelude function's name and parameter types replaces it \
         everywhere, inside the prelude too, where calls to it expect a `{theirs}`"
    ))
    .with_help(format!(
        "rename it to add a new function, or make it return `{theirs}`"
    ))
}

fn check_body(
    globals: &Globals,
    decl: &ast::FnDecl,
    diags: &mut Vec<Diagnostic>,
) -> (Option<TFn>, Vec<(FnId, Span)>) {
    let mut checker = Checker::new(globals, decl.ret.ty, Context::Function);
    let mut params = Vec::new();
    for (name, ty) in &decl.params {
        params.push(checker.declare(name, ty.ty, VarKind::FnParam));
    }
    let body = checker.block(&decl.body);
    if !typeck::definitely_returns(&body) {
        let end = Span {
            start: decl.body.span.end.saturating_sub(1),
            end: decl.body.span.end,
        };
        checker.diags.push(
            Diagnostic::error(
                format!(
                    "`{}` may reach its end without returning a `{}`",
                    decl.name.name, decl.ret.ty
                ),
                end,
                "control can reach here",
            )
            .with_secondary(decl.name.span, "in this function")
            .with_help(
                "end every path with `return ...;` (a `for` loop never counts as returning)",
            ),
        );
    }
    let ok = checker.diags.is_empty();
    let calls = std::mem::take(&mut checker.calls);
    diags.append(&mut checker.diags);
    let tfn = ok.then_some(TFn {
        vars: checker.vars,
        params,
        body,
        ret: decl.ret.ty,
    });
    (tfn, calls)
}

/// Finds call cycles with an iterative depth-first search; reports each once.
fn check_recursion(
    globals: &Globals,
    calls: &[Vec<(FnId, Span)>],
    diags: &mut Vec<Diagnostic>,
) -> bool {
    let n = calls.len();
    // 0 = unvisited, 1 = on the stack, 2 = finished.
    let mut state = vec![0u8; n];
    let mut found = false;
    for root in 0..n {
        if state.get(root) != Some(&0) {
            continue;
        }
        let mut stack: Vec<(FnId, usize)> = vec![(root, 0)];
        if let Some(s) = state.get_mut(root) {
            *s = 1;
        }
        while let Some(&mut (node, ref mut next)) = stack.last_mut() {
            let edge = calls.get(node).and_then(|c| c.get(*next)).copied();
            *next += 1;
            match edge {
                None => {
                    if let Some(s) = state.get_mut(node) {
                        *s = 2;
                    }
                    stack.pop();
                }
                Some((callee, span)) => match state.get(callee) {
                    Some(0) => {
                        if let Some(s) = state.get_mut(callee) {
                            *s = 1;
                        }
                        stack.push((callee, 0));
                    }
                    Some(1) => {
                        found = true;
                        let start = stack.iter().position(|(f, _)| *f == callee).unwrap_or(0);
                        // An overloaded name is shown with its parameter
                        // types, so `f(float) → f(vec2) → f(float)` is
                        // not the puzzle `f → f → f`.
                        let label = |id: FnId| {
                            globals.fns.get(id).map(|d| {
                                let overloaded = globals
                                    .fns_by_name
                                    .get(&d.name)
                                    .is_some_and(|v| v.len() > 1);
                                if overloaded {
                                    format!("{}({})", d.name, type_list(&d.params))
                                } else {
                                    d.name.clone()
                                }
                            })
                        };
                        let mut names: Vec<String> = stack
                            .get(start..)
                            .unwrap_or(&[])
                            .iter()
                            .filter_map(|(f, _)| label(*f))
                            .collect();
                        names.push(label(callee).unwrap_or_default());
                        let msg = if names.len() == 2 {
                            format!(
                                "function `{}` calls itself",
                                names.first().cloned().unwrap_or_default()
                            )
                        } else {
                            format!(
                                "recursive functions: {}",
                                names
                                    .iter()
                                    .map(|n| format!("`{n}`"))
                                    .collect::<Vec<_>>()
                                    .join(" → ")
                            )
                        };
                        diags.push(
                            Diagnostic::error(msg, span, "this call closes the cycle")
                                .with_note(format!("cycle: {}", names.join(" → ")))
                                .with_help(
                                    "recursion is not allowed; rewrite it with a `for` loop",
                                ),
                        );
                    }
                    _ => {}
                },
            }
        }
    }
    found
}

/// Analyses the parsed files and lowers the entry points.
pub fn analyse(files: &[ParsedFile<'_>], user_span: Span) -> Result<Analysed, Vec<Diagnostic>> {
    analyse_with(files, user_span, &mut Globals::default())
}

/// [`analyse`] into `globals`, which start empty (tests read the work
/// counters left in them).
fn analyse_with(
    files: &[ParsedFile<'_>],
    user_span: Span,
    globals: &mut Globals,
) -> Result<Analysed, Vec<Diagnostic>> {
    let mut diags = Vec::new();
    let Collected {
        decls,
        shadow_conflict,
    } = collect_fns(files, globals, &mut diags);
    globals.param_names = files
        .iter()
        .filter(|f| !f.is_prelude)
        .flat_map(|f| f.file.items.iter())
        .filter_map(|i| match i {
            Item::Param(p) => Some(p.name.name.clone()),
            _ => None,
        })
        .collect();
    fold_consts(files, globals, &mut diags);
    check_params(files, globals, &mut diags);
    let mut bodies = Vec::with_capacity(decls.len());
    let mut calls = Vec::with_capacity(decls.len());
    for (id, decl) in decls.iter().enumerate() {
        let from_prelude = globals.fns.get(id).is_some_and(|d| d.from_prelude);
        // The conflict is reported at the user's definition; the errors it
        // causes in prelude bodies would only point at hidden code.
        let sink = if shadow_conflict && from_prelude {
            &mut Vec::new()
        } else {
            &mut diags
        };
        let (body, c) = check_body(globals, decl, sink);
        bodies.push(body);
        calls.push(c);
    }
    check_recursion(globals, &calls, &mut diags);

    let entry = |name: &str, ret: Type| -> Result<Option<FnId>, Diagnostic> {
        let ids = globals.fns_by_name.get(name).cloned().unwrap_or_default();
        let user: Vec<FnId> = ids
            .into_iter()
            .filter(|&id| globals.fns.get(id).is_some_and(|d| !d.from_prelude))
            .collect();
        let exact = user.iter().copied().find(|&id| {
            globals
                .fns
                .get(id)
                .is_some_and(|d| d.params == [Type::Float, Type::Float])
        });
        match (exact, user.first()) {
            (Some(id), _) => {
                let def = globals.fns.get(id);
                if def.is_some_and(|d| d.ret != ret) {
                    let d = def.map_or(user_span, |d| d.span);
                    return Err(Diagnostic::error(
                        format!("`{name}` must return `{ret}`"),
                        d,
                        format!("declare it as `fn {name}(u: float, v: float) -> {ret}`"),
                    ));
                }
                Ok(Some(id))
            }
            (None, Some(&other)) => {
                let span = globals.fns.get(other).map_or(user_span, |d| d.span);
                Err(Diagnostic::error(
                    format!("the entry point `{name}` must take `(u: float, v: float)`"),
                    span,
                    "wrong parameters",
                )
                .with_help(format!(
                    "declare it as `fn {name}(u: float, v: float) -> {ret}`"
                )))
            }
            (None, None) => Ok(None),
        }
    };
    let height = match entry("height", Type::Float) {
        Ok(Some(id)) => Some(id),
        Ok(None) => {
            diags.push(
                Diagnostic::error(
                    "no `height` function",
                    Span { start: 0, end: 0 },
                    "the file must define the height field",
                )
                .with_help("add `fn height(u: float, v: float) -> float { ... }`"),
            );
            None
        }
        Err(d) => {
            diags.push(d);
            None
        }
    };
    let albedo = match entry("albedo", Type::Vec3) {
        Ok(id) => id,
        Err(d) => {
            diags.push(d);
            None
        }
    };
    if !diags.is_empty() {
        return Err(diags);
    }
    let Some(height) = height else {
        return Err(diags);
    };
    let program = Program {
        fns: globals.fns.clone(),
        bodies,
    };
    let args = vec![
        ("u".to_string(), Type::Float),
        ("v".to_string(), Type::Float),
    ];
    let lower_one = |id: FnId, name: &str, ret: Type| -> Result<ir::Function, Vec<Diagnostic>> {
        let span = program.fns.get(id).map_or(user_span, |d| d.span);
        let lowerer = lower::Lowerer::new(&program, name, args.clone(), ret, span);
        let f = lowerer.lower_entry(Some(id), None).map_err(|d| vec![*d])?;
        let (cost, worst) = lower::estimate_cost(&f);
        if cost > MAX_OPS_PER_EVAL {
            let span = worst.unwrap_or(span);
            return Err(vec![
                Diagnostic::error(
                    format!("`{name}` is too expensive: about {cost:.2e} operations per evaluation (the limit is 1e8)"),
                    span,
                    "this loop nest does most of the work",
                )
                .with_note("a loop whose bounds are not literals counts as 1024 iterations; nested loops multiply")
                .with_help("reduce the loop bounds or the nesting"),
            ]);
        }
        Ok(f)
    };
    let height_fn = lower_one(height, "height", Type::Float)?;
    let albedo_fn = match albedo {
        Some(id) => Some(lower_one(id, "albedo", Type::Vec3)?),
        None => None,
    };
    Ok(Analysed {
        params: std::mem::take(&mut globals.params),
        height: height_fn,
        albedo: albedo_fn,
    })
}
