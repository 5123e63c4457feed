//! Uniformity analysis: which values are the same in every SIMD lane.
//!
//! A value is *uniform* when it depends only on literals and params, so all
//! four lanes of a kernel iteration agree on it. Branches and loop bounds
//! that are uniform compile to ordinary control flow; the rest are
//! predicated. A local is uniform only if every store to it writes a uniform
//! value under uniform control flow (a store in a divergent `if` arm makes
//! lanes disagree). Loads make this a fixed point: locals start uniform and
//! are demoted until nothing changes (each pass demotes at least one local,
//! so it terminates).

use crate::ir::{ExprId, ExprKind, Function, Stmt};

/// Per-expression uniformity (indexed by [`ExprId::index`]).
pub(super) struct Uniformity {
    exprs: Vec<bool>,
}

impl Uniformity {
    pub(super) fn analyze(function: &Function) -> Self {
        let mut analysis = Analysis {
            function,
            exprs: vec![false; function.exprs.len()],
            locals: vec![true; function.locals.len()],
            changed: false,
        };
        loop {
            analysis.changed = false;
            analysis.block(&function.body, false);
            if !analysis.changed {
                break;
            }
        }
        Uniformity {
            exprs: analysis.exprs,
        }
    }

    pub(super) fn is_uniform(&self, id: ExprId) -> bool {
        self.exprs.get(id.index()).copied().unwrap_or(false)
    }
}

struct Analysis<'f> {
    function: &'f Function,
    exprs: Vec<bool>,
    locals: Vec<bool>,
    changed: bool,
}

impl Analysis<'_> {
    fn expr(&self, id: ExprId) -> bool {
        self.exprs.get(id.index()).copied().unwrap_or(false)
    }

    fn demote(&mut self, local: usize) {
        if let Some(slot) = self.locals.get_mut(local)
            && *slot
        {
            *slot = false;
            self.changed = true;
        }
    }

    fn block(&mut self, block: &[Stmt], divergent: bool) {
        for stmt in block {
            match stmt {
                Stmt::Eval(id) => {
                    let uniform = self.function.expr(*id).is_some_and(|e| match &e.kind {
                        ExprKind::Literal(_) | ExprKind::Param(_) => true,
                        ExprKind::Arg(_) => false,
                        ExprKind::Load(l) => self.locals.get(l.index()).copied().unwrap_or(false),
                        ExprKind::Unary(_, a)
                        | ExprKind::Splat(a)
                        | ExprKind::Extract(a, _)
                        | ExprKind::Swizzle(a, _)
                        | ExprKind::Convert(a) => self.expr(*a),
                        ExprKind::Binary(_, a, b) => self.expr(*a) && self.expr(*b),
                        ExprKind::Select {
                            cond,
                            accept,
                            reject,
                        } => self.expr(*cond) && self.expr(*accept) && self.expr(*reject),
                        ExprKind::Compose(items) | ExprKind::Builtin(_, items) => {
                            items.iter().all(|a| self.expr(*a))
                        }
                    });
                    if let Some(slot) = self.exprs.get_mut(id.index()) {
                        *slot = uniform;
                    }
                }
                Stmt::Store { local, value } => {
                    if divergent || !self.expr(*value) {
                        self.demote(local.index());
                    }
                }
                Stmt::If {
                    cond,
                    accept,
                    reject,
                    ..
                } => {
                    let inner = divergent || !self.expr(*cond);
                    self.block(accept, inner);
                    self.block(reject, inner);
                }
                Stmt::Loop {
                    counter,
                    start,
                    end,
                    body,
                    ..
                } => {
                    let inner = divergent || !self.expr(*start) || !self.expr(*end);
                    if inner {
                        self.demote(counter.index());
                    }
                    self.block(body, inner);
                }
            }
        }
    }
}
