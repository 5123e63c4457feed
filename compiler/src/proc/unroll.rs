//! Full unrolling of short constant-trip loops, for the native back end.
//!
//! The cell searches of the cellular noises (`for y in -1..2 { for x in
//! -1..2 { … } }`) run a small body a fixed number of times. Copied out,
//! each copy sees its counter as a literal (`float(x)` folds to a constant),
//! the loop-carried locals become straight-line SSA values in Cranelift, and
//! its value numbering shares the hash work that neighbouring cells have in
//! common (a 3×3 search converts and multiplies 3 columns and 3 rows, not 9
//! of each). Measured on the 2D worley benchmark, with the hash of that
//! time: 13.2 → 25.8 M evals/s.
//!
//! A copy performs exactly the operations of the iteration it replaces, in
//! the same order, so the results are bit-identical to the loop's. A loop
//! is unrolled when
//! - its bounds are integer literals and its unrolled size fits
//!   [`UnrollLimits`];
//! - its body reads the counter and never assigns it: the counter is what
//!   folds. Octave loops (`for k in 0..6` in fbm) leave it unused, and
//!   unrolled they ran no faster (fbm 9.26 M/s either way) while the
//!   kernel compiled 2.6× slower;
//! - no loop is left in its body once the inner loops are done: nine copies
//!   of a runtime-bound loop (the scratch layers of `scratched_metal`) ran
//!   4% faster and compiled 2.4× slower.
//!
//! Inner loops are considered first, so a nest unrolls from the inside out
//! while it fits.
//!
//! The WGSL back end does not use this: GPU compilers unroll on their own,
//! and the generated module stays readable.

use crate::ir::{
    Block, Expr, ExprId, ExprKind, Function, Literal, LocalId, MAX_LOOP_ITERATIONS, Span, Stmt,
    Type,
};
use crate::proc::opt::{compact, op_count_in, stored_locals};
use crate::proc::try_map_operands;

/// How much unrolling is allowed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UnrollLimits {
    /// The most iterations a loop may have to be unrolled.
    pub max_trips: usize,
    /// The most operations (as [`crate::proc::op_count`] counts them) an
    /// unrolled loop may have: trips × the operations of its body.
    pub max_ops: usize,
    /// The most operations unrolling may add to one function in all, so a
    /// program of many small loops cannot multiply its own size.
    pub max_growth: usize,
}

impl UnrollLimits {
    /// What the native back end uses. The 3×3×3 cell search of 3D worley
    /// (27 copies of about 16 operations) fits whole; with its tangents
    /// (`height_grad`) only its inner 3×3 slice does, which measured faster
    /// than unrolling all 27 cells (6.8 against 6.1 M evals/s, 2.5 with no
    /// unrolling) and compiles in 6 ms instead of 10.
    /// The growth bound is far above what the examples use (rock's albedo
    /// grows by about 500 operations).
    pub const NATIVE: UnrollLimits = UnrollLimits {
        max_trips: 32,
        max_ops: 640,
        max_growth: 16_384,
    };
}

/// `f` with every loop within `limits` unrolled, or `None` when no loop
/// qualifies. The result follows the IR's rules but is not re-optimised:
/// run [`crate::proc::optimize`] on it to fold the counters.
pub fn unroll_loops(f: &Function, limits: UnrollLimits) -> Option<Function> {
    let mut out = f.clone();
    let body = std::mem::take(&mut out.body);
    let mut unroller = Unroller {
        exprs: &mut out.exprs,
        limits,
        unrolled: 0,
        growth_left: limits.max_growth,
    };
    out.body = unroller.block(body);
    if unroller.unrolled == 0 {
        return None;
    }
    // The loops' own bodies are no longer evaluated anywhere: renumber what
    // is, in evaluation order, so the result satisfies the IR's rules.
    compact(&mut out).ok()?;
    Some(out)
}

struct Unroller<'a> {
    exprs: &'a mut Vec<Expr>,
    limits: UnrollLimits,
    /// Loops unrolled so far.
    unrolled: usize,
    /// Operations unrolling may still add (see [`UnrollLimits::max_growth`]).
    growth_left: usize,
}

impl Unroller<'_> {
    fn block(&mut self, stmts: Block) -> Block {
        let mut out = Block::with_capacity(stmts.len());
        for stmt in stmts {
            match stmt {
                Stmt::If {
                    cond,
                    accept,
                    reject,
                    span,
                } => out.push(Stmt::If {
                    cond,
                    accept: self.block(accept),
                    reject: self.block(reject),
                    span,
                }),
                Stmt::Loop {
                    counter,
                    start,
                    end,
                    body,
                    span,
                } => {
                    let body = self.block(body);
                    match self.trips(start, end, &body, counter) {
                        Some(values) => {
                            self.unrolled += 1;
                            for value in values {
                                self.copy_iteration(counter, value, span, &body, &mut out);
                            }
                        }
                        None => out.push(Stmt::Loop {
                            counter,
                            start,
                            end,
                            body,
                            span,
                        }),
                    }
                }
                other => out.push(other),
            }
        }
        out
    }

    /// The counter's values, one per iteration, when the loop may be
    /// unrolled; its growth is then taken from the budget (the caller
    /// always unrolls such a loop).
    fn trips(
        &mut self,
        start: ExprId,
        end: ExprId,
        body: &Block,
        counter: LocalId,
    ) -> Option<std::ops::Range<i32>> {
        let int = |id: ExprId| match self.exprs.get(id.index()).map(|e| &e.kind) {
            Some(ExprKind::Literal(Literal::Int(n))) => Some(i64::from(*n)),
            _ => None,
        };
        let first = int(start)?;
        let trips = (int(end)? - first).clamp(0, MAX_LOOP_ITERATIONS);
        let ops = op_count_in(body, self.exprs);
        let trips_usize = usize::try_from(trips).ok()?;
        let growth = trips_usize.saturating_sub(1).saturating_mul(ops);
        let fits = trips_usize <= self.limits.max_trips
            && trips_usize.saturating_mul(ops) <= self.limits.max_ops
            && growth <= self.growth_left;
        let first = i32::try_from(first).ok()?;
        let last = i32::try_from(i64::from(first) + trips).ok()?;
        let worth = reads(body, counter, self.exprs) && !has_loop(body);
        if !(fits && worth && !stores_to(body, counter)) {
            return None;
        }
        self.growth_left -= growth;
        Some(first..last)
    }

    /// Appends one iteration: the counter's store, then a copy of `body`
    /// in which every expression is new and every load of the counter is
    /// the iteration's literal.
    fn copy_iteration(
        &mut self,
        counter: LocalId,
        value: i32,
        span: Span,
        body: &Block,
        out: &mut Block,
    ) {
        let literal = self.push(Expr {
            kind: ExprKind::Literal(Literal::Int(value)),
            ty: Type::Int,
            span,
            name: None,
        });
        out.push(Stmt::Eval(literal));
        out.push(Stmt::Store {
            local: counter,
            value: literal,
        });
        let mut map = vec![None; self.exprs.len()];
        self.copy_block(body, counter, literal, &mut map, out);
    }

    fn copy_block(
        &mut self,
        body: &Block,
        counter: LocalId,
        literal: ExprId,
        map: &mut Vec<Option<ExprId>>,
        out: &mut Block,
    ) {
        let remap = |map: &Vec<Option<ExprId>>, id: ExprId| -> ExprId {
            map.get(id.index()).copied().flatten().unwrap_or(id)
        };
        for stmt in body {
            match stmt {
                Stmt::Eval(id) => {
                    let Some(expr) = self.exprs.get(id.index()) else {
                        continue;
                    };
                    if expr.kind == ExprKind::Load(counter) {
                        set(map, *id, literal);
                        continue;
                    }
                    let kind = match try_map_operands::<()>(&expr.kind, |a| Ok(remap(map, a))) {
                        Ok(kind) => kind,
                        Err(()) => continue,
                    };
                    let copy = Expr {
                        kind,
                        ..expr.clone()
                    };
                    let new = self.push(copy);
                    set(map, *id, new);
                    out.push(Stmt::Eval(new));
                }
                Stmt::Store { local, value } => out.push(Stmt::Store {
                    local: *local,
                    value: remap(map, *value),
                }),
                Stmt::If {
                    cond,
                    accept,
                    reject,
                    span,
                } => {
                    let mut accept_out = Block::new();
                    self.copy_block(accept, counter, literal, map, &mut accept_out);
                    let mut reject_out = Block::new();
                    self.copy_block(reject, counter, literal, map, &mut reject_out);
                    out.push(Stmt::If {
                        cond: remap(map, *cond),
                        accept: accept_out,
                        reject: reject_out,
                        span: *span,
                    });
                }
                Stmt::Loop {
                    counter: inner,
                    start,
                    end,
                    body,
                    span,
                } => {
                    let mut body_out = Block::new();
                    self.copy_block(body, counter, literal, map, &mut body_out);
                    out.push(Stmt::Loop {
                        counter: *inner,
                        start: remap(map, *start),
                        end: remap(map, *end),
                        body: body_out,
                        span: *span,
                    });
                }
            }
        }
    }

    fn push(&mut self, expr: Expr) -> ExprId {
        let id = ExprId(u32::try_from(self.exprs.len()).unwrap_or(u32::MAX));
        self.exprs.push(expr);
        id
    }
}

fn set(map: &mut Vec<Option<ExprId>>, id: ExprId, to: ExprId) {
    if map.len() <= id.index() {
        map.resize(id.index() + 1, None);
    }
    if let Some(slot) = map.get_mut(id.index()) {
        *slot = Some(to);
    }
}

/// Whether some statement of `block`, at any depth, satisfies `test`.
fn any_stmt(block: &Block, test: &impl Fn(&Stmt) -> bool) -> bool {
    block.iter().any(|s| {
        test(s)
            || match s {
                Stmt::Eval(_) | Stmt::Store { .. } => false,
                Stmt::If { accept, reject, .. } => any_stmt(accept, test) || any_stmt(reject, test),
                Stmt::Loop { body, .. } => any_stmt(body, test),
            }
    })
}

/// Whether `block` (at any depth) assigns `local`.
fn stores_to(block: &Block, local: LocalId) -> bool {
    let mut stored = Vec::new();
    stored_locals(block, &mut stored);
    stored.contains(&local)
}

/// Whether `block` (at any depth) reads `local`.
fn reads(block: &Block, local: LocalId, exprs: &[Expr]) -> bool {
    let is_load = |id: &ExprId| {
        exprs
            .get(id.index())
            .is_some_and(|e| e.kind == ExprKind::Load(local))
    };
    any_stmt(block, &|s| matches!(s, Stmt::Eval(id) if is_load(id)))
}

/// Whether `block` (at any depth) still contains a loop.
fn has_loop(block: &Block) -> bool {
    any_stmt(block, &|s| matches!(s, Stmt::Loop { .. }))
}

#[cfg(test)]
mod tests;
