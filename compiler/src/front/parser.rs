//! Parsing: lexing, the lalrpop parser, and the depth accounting of SPEC §8.
//!
//! The [`Builder`] is the parser's state. Its actions compute each node's
//! nesting depth from its children as it is reduced; a node past the limit is
//! replaced by an `Error` leaf at once, so the tree never gets deeper than the
//! limit and no later recursive walk (nor `Drop`) can overflow the stack.

use super::ast::*;
use super::grammar;
use super::lexer::{self, Tok};
use crate::diag::Diagnostic;
use crate::ir::{Span, Type};
use lalrpop_util::ParseError;

/// The deepest nesting SPEC §8 allows.
pub const MAX_NESTING: u32 = 256;

pub struct Builder {
    /// Added to every byte offset (a prelude file's base in the span space).
    base: u32,
    pub errors: Vec<Diagnostic>,
    depth_reported: bool,
}

impl Builder {
    pub fn span(&self, l: usize, r: usize) -> Span {
        Span {
            start: self.base + l as u32,
            end: self.base + r as u32,
        }
    }

    /// Checks a new node's depth, replacing it by `Error` past the limit.
    fn limit(&mut self, expr: Expr) -> Expr {
        if expr.depth <= MAX_NESTING {
            return expr;
        }
        if !self.depth_reported {
            self.depth_reported = true;
            self.errors.push(
                Diagnostic::error(
                    format!("nesting too deep: more than {MAX_NESTING} levels"),
                    // Point at where the excess nesting starts, not the whole subtree.
                    Span {
                        start: expr.span.start,
                        end: expr.span.start + 1,
                    },
                    "this is nested too deeply",
                )
                .with_help("split the expression into `let` bindings or helper functions")
                .with_note("parentheses, blocks, call arguments, `if`, `?:`, unary operators and swizzles each add a level"),
            );
        }
        Expr {
            kind: ExprKind::Error,
            span: expr.span,
            depth: 0,
        }
    }

    pub fn leaf(&mut self, kind: ExprKind, l: usize, r: usize) -> Expr {
        Expr {
            kind,
            span: self.span(l, r),
            depth: 0,
        }
    }

    pub fn paren(&mut self, e: Expr, l: usize, r: usize) -> Expr {
        let depth = e.depth + 1;
        let span = self.span(l, r);
        self.limit(Expr { span, depth, ..e })
    }

    pub fn unary(&mut self, op: UnOp, e: Expr, l: usize, r: usize) -> Expr {
        let depth = e.depth + 1;
        let span = self.span(l, r);
        self.limit(Expr {
            kind: ExprKind::Unary(op, Box::new(e)),
            span,
            depth,
        })
    }

    pub fn chain(&mut self, first: Expr, rest: Vec<(usize, BinOp, usize, Expr)>) -> Expr {
        if rest.is_empty() {
            return first;
        }
        let mut depth = first.depth;
        let mut span = first.span;
        let mut items = Vec::with_capacity(rest.len());
        for (l, op, r, e) in rest {
            depth = depth.max(e.depth);
            span = span.to(e.span);
            items.push((op, self.span(l, r), e));
        }
        Expr {
            kind: ExprKind::Chain(Box::new(first), items),
            span,
            depth,
        }
    }

    pub fn ternary(&mut self, c: Expr, a: Expr, e: Expr, l: usize, r: usize) -> Expr {
        let depth = c.depth.max(a.depth).max(e.depth) + 1;
        let span = self.span(l, r);
        self.limit(Expr {
            kind: ExprKind::Ternary(Box::new(c), Box::new(a), Box::new(e)),
            span,
            depth,
        })
    }

    pub fn call(&mut self, callee: Ident, args: Vec<Expr>, l: usize, r: usize) -> Expr {
        let depth = args.iter().map(|a| a.depth).max().unwrap_or(0) + 1;
        let span = self.span(l, r);
        self.limit(Expr {
            kind: ExprKind::Call(callee, args),
            span,
            depth,
        })
    }

    /// A swizzle adds a level too (beyond SPEC §8's list): a chain
    /// `v.yx.yx.yx…` is a tree as deep as it is long, and the type checker
    /// walks it recursively.
    pub fn swizzle(&mut self, base: Expr, field: Ident, l: usize, r: usize) -> Expr {
        let depth = base.depth + 1;
        let span = self.span(l, r);
        self.limit(Expr {
            kind: ExprKind::Swizzle(Box::new(base), field),
            span,
            depth,
        })
    }

    pub fn type_name(&mut self, id: Ident) -> TypeName {
        let ty = match id.name.as_str() {
            "float" => Type::Float,
            "int" => Type::Int,
            "bool" => Type::Bool,
            "vec2" => Type::Vec2,
            "vec3" => Type::Vec3,
            "vec4" => Type::Vec4,
            other => {
                let mut d =
                    Diagnostic::error(format!("unknown type `{other}`"), id.span, "not a type")
                        .with_note("the types are float, int, bool, vec2, vec3 and vec4");
                if let Some(s) =
                    crate::diag::suggest(other, ["float", "int", "bool", "vec2", "vec3", "vec4"])
                {
                    d = d.with_help(format!("did you mean `{s}`?"));
                }
                self.errors.push(d);
                Type::Float
            }
        };
        TypeName { ty, span: id.span }
    }

    fn stmt_depth(s: &Stmt) -> u32 {
        match s {
            Stmt::Let { value, .. } | Stmt::Assign { value, .. } | Stmt::Return { value, .. } => {
                value.depth
            }
            Stmt::If(i) => i.depth(),
            Stmt::For {
                start, end, body, ..
            } => start.depth.max(end.depth).max(body.depth),
            Stmt::Block(b) => b.depth,
        }
    }

    pub fn block(&mut self, stmts: Vec<Stmt>, l: usize, r: usize) -> Block {
        let depth = stmts.iter().map(Self::stmt_depth).max().unwrap_or(0) + 1;
        let span = self.span(l, r);
        if depth > MAX_NESTING {
            // Reuse the expression check for the report, then drop the body.
            let _ = self.limit(Expr {
                kind: ExprKind::Error,
                span,
                depth,
            });
            return Block {
                stmts: Vec::new(),
                span,
                depth: 0,
            };
        }
        Block { stmts, span, depth }
    }

    pub fn if_stmt(
        &mut self,
        cond: Expr,
        then: Block,
        otherwise: Option<Else>,
        l: usize,
        r: usize,
    ) -> IfStmt {
        let span = self.span(l, r);
        let stmt = IfStmt {
            cond,
            then,
            otherwise,
            span,
        };
        if stmt.depth() > MAX_NESTING {
            let _ = self.limit(Expr {
                kind: ExprKind::Error,
                span,
                depth: stmt.depth(),
            });
            let cond = Expr {
                kind: ExprKind::Error,
                span,
                depth: 0,
            };
            return IfStmt {
                cond,
                then: Block {
                    stmts: Vec::new(),
                    span,
                    depth: 0,
                },
                otherwise: None,
                span,
            };
        }
        stmt
    }

    pub fn for_stmt(
        &mut self,
        var: Ident,
        start: Expr,
        end: Expr,
        body: Block,
        l: usize,
        r: usize,
    ) -> Stmt {
        Stmt::For {
            var,
            start,
            end,
            body,
            span: self.span(l, r),
        }
    }
}

impl IfStmt {
    /// An `if` adds a level over its condition and arms.
    pub fn depth(&self) -> u32 {
        let arms = match &self.otherwise {
            None => 0,
            Some(Else::Block(b)) => b.depth,
            Some(Else::If(i)) => i.depth(),
        };
        self.cond.depth.max(self.then.depth).max(arms) + 1
    }
}

/// Parses one file whose spans start at `base`. Returns the tree when there
/// were no syntax errors.
pub fn parse(source: &str, base: u32) -> Result<File, Vec<Diagnostic>> {
    let mut builder = Builder {
        base,
        errors: Vec::new(),
        depth_reported: false,
    };
    let tokens = match lexer::tokenize(source) {
        Ok(t) => t,
        Err(e) => {
            let span = builder.span(e.start, e.end);
            let d = if e.unterminated_comment {
                Diagnostic::error(
                    "unterminated block comment",
                    span,
                    "this `/*` is never closed",
                )
                .with_help("close it with `*/` (block comments do not nest)")
            } else {
                let text = source.get(e.start..e.end).unwrap_or("?");
                Diagnostic::error(
                    format!("unexpected character `{}`", text.escape_debug()),
                    span,
                    "not part of the language",
                )
            };
            return Err(vec![d]);
        }
    };
    let eof = source.len();
    let ends: Vec<(usize, usize)> = tokens.iter().map(|(l, _, r)| (*l, *r)).collect();
    let result = grammar::FileParser::new().parse(&mut builder, tokens);
    match result {
        Ok(file) if builder.errors.is_empty() => Ok(file),
        Ok(_) => Err(builder.errors),
        Err(err) => {
            let mut errors = builder.errors;
            errors.push(syntax_error(err, eof, &ends, source, &builder_span(base)));
            Err(errors)
        }
    }
}

fn builder_span(base: u32) -> impl Fn(usize, usize) -> Span {
    move |l, r| Span {
        start: base + l as u32,
        end: base + r as u32,
    }
}

fn describe_expected(expected: &[String]) -> String {
    let names: Vec<String> = expected
        .iter()
        .map(|e| {
            let e = e.trim_matches('"');
            match e {
                "identifier" | "int literal" | "float literal" => e.to_string(),
                other => format!("`{other}`"),
            }
        })
        .collect();
    match names.as_slice() {
        [] => "nothing more".to_string(),
        [one] => one.clone(),
        [init @ .., last] if names.len() <= 8 => format!("{} or {}", init.join(", "), last),
        _ => format!("one of {}", names.join(", ")),
    }
}

fn syntax_error(
    err: ParseError<usize, Tok<'_>, ()>,
    eof: usize,
    tokens: &[(usize, usize)],
    source: &str,
    span: &dyn Fn(usize, usize) -> Span,
) -> Diagnostic {
    match err {
        ParseError::UnrecognizedToken {
            token: (l, tok, r),
            expected,
        } => {
            // A `;` missing at the end of a line: point after the previous token.
            let prev_end = tokens.iter().rev().find(|(_, e)| *e <= l).map(|(_, e)| *e);
            if expected.iter().any(|e| e == "\";\"")
                && let Some(p) = prev_end
                && source.get(p..l).is_some_and(|gap| gap.contains('\n'))
            {
                return Diagnostic::error(
                    format!("expected `;`, found `{tok}`"),
                    span(p, p),
                    "add `;` here",
                )
                .with_secondary(span(l, r), "unexpected token");
            }
            let mut d = Diagnostic::error(
                format!("expected {}, found `{tok}`", describe_expected(&expected)),
                span(l, r),
                "unexpected here",
            );
            if expected.iter().any(|e| e == "\";\"") {
                d = d.with_help("a statement or item may be missing its `;`");
            }
            d
        }
        ParseError::UnrecognizedEof { location, expected } => Diagnostic::error(
            format!(
                "unexpected end of file; expected {}",
                describe_expected(&expected)
            ),
            span(location.min(eof), eof),
            "the file ends here",
        ),
        ParseError::InvalidToken { location } => {
            Diagnostic::error("invalid token", span(location, location + 1), "here")
        }
        ParseError::ExtraToken { token: (l, tok, r) } => Diagnostic::error(
            format!("unexpected `{tok}`"),
            span(l, r),
            "not expected here",
        ),
        ParseError::User { .. } => Diagnostic::error("syntax error", span(0, 0), "here"),
    }
}
