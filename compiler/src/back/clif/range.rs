//! Value ranges of float scalars, so the lowering can drop range checks that
//! can never fire.
//!
//! The fast `sin`/`cos` reduction branches to an exact f64 reduction when a
//! lane exceeds |x| = 131072. Most trigonometry in shaders has an argument
//! that is bounded by construction: a noise gradient's angle is
//! `6.2831855 * hash(cell)`, in [0, 2π]. For those the f64 reduction is
//! dead code, yet it costs compile time (~40 instructions per call) and a
//! test per call. This forward interval analysis finds them.
//!
//! An [`Interval`] bounds every value an expression can take *except NaN*:
//! the kernels that use a bound pass NaN lanes through on either path, so a
//! bound never has to account for one. Bounds are computed in f64 and
//! widened outward after every operation by far more than f32 rounding can
//! move a result; an infinite bound means "unbounded" and is not recorded.
//! Locals (loop-carried or reassigned), arguments and params are unbounded:
//! the analysis never reasons about control flow.

use crate::ir::{BinaryOp, Builtin, ExprId, ExprKind, Function, Literal, Stmt, Type, UnaryOp};

/// Closed bounds on the non-NaN values of a float scalar.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Interval {
    pub lo: f64,
    pub hi: f64,
}

impl Interval {
    const UNIT: Interval = Interval { lo: 0.0, hi: 1.0 };
    const SIGNED_UNIT: Interval = Interval { lo: -1.0, hi: 1.0 };

    /// `[lo, hi]` widened outward, or `None` when a bound is not finite.
    fn new(lo: f64, hi: f64) -> Option<Interval> {
        // Relative 2^-20 is 8 f32 ulps per operation: f32 rounding of the
        // real operation never leaves the widened box.
        let slack = |x: f64| x.abs() * (1.0 / 1_048_576.0) + 1e-30;
        let (lo, hi) = (lo - slack(lo), hi + slack(hi));
        (lo.is_finite() && hi.is_finite() && lo <= hi).then_some(Interval { lo, hi })
    }

    fn point(x: f64) -> Option<Interval> {
        x.is_finite().then_some(Interval { lo: x, hi: x })
    }

    /// The largest magnitude a value can have.
    pub fn magnitude(self) -> f64 {
        self.lo.abs().max(self.hi.abs())
    }

    fn hull(self, other: Interval) -> Interval {
        Interval {
            lo: self.lo.min(other.lo),
            hi: self.hi.max(other.hi),
        }
    }

    fn neg(self) -> Option<Interval> {
        Interval::new(-self.hi, -self.lo)
    }

    fn add(self, other: Interval) -> Option<Interval> {
        Interval::new(self.lo + other.lo, self.hi + other.hi)
    }

    fn sub(self, other: Interval) -> Option<Interval> {
        Interval::new(self.lo - other.hi, self.hi - other.lo)
    }

    fn mul(self, other: Interval) -> Option<Interval> {
        let corners = [
            self.lo * other.lo,
            self.lo * other.hi,
            self.hi * other.lo,
            self.hi * other.hi,
        ];
        let lo = corners.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = corners.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Interval::new(lo, hi)
    }

    fn div(self, other: Interval) -> Option<Interval> {
        if other.lo <= 0.0 && other.hi >= 0.0 {
            return None;
        }
        self.mul(Interval::new(1.0 / other.hi, 1.0 / other.lo)?)
    }

    /// A monotone non-decreasing function applied to both ends.
    fn map(self, f: impl Fn(f64) -> f64) -> Option<Interval> {
        Interval::new(f(self.lo), f(self.hi))
    }
}

/// Bounds of every float scalar expression of `function` that has them.
pub(super) struct Ranges {
    exprs: Vec<Option<Interval>>,
}

impl Ranges {
    pub(super) fn analyze(function: &Function) -> Ranges {
        let mut ranges = Ranges {
            exprs: vec![None; function.exprs.len()],
        };
        ranges.block(function, &function.body);
        ranges
    }

    /// Bounds on `id`'s non-NaN values, when known.
    pub(super) fn of(&self, id: ExprId) -> Option<Interval> {
        self.exprs.get(id.index()).copied().flatten()
    }

    /// Statements in evaluation order, so operands are known before users.
    fn block(&mut self, function: &Function, block: &[Stmt]) {
        for stmt in block {
            match stmt {
                Stmt::Eval(id) => {
                    let range = self.expr(function, *id);
                    if let Some(slot) = self.exprs.get_mut(id.index()) {
                        *slot = range;
                    }
                }
                Stmt::If { accept, reject, .. } => {
                    self.block(function, accept);
                    self.block(function, reject);
                }
                Stmt::Loop { body, .. } => self.block(function, body),
                Stmt::Store { .. } => {}
            }
        }
    }

    fn expr(&self, function: &Function, id: ExprId) -> Option<Interval> {
        let expr = function.expr(id)?;
        if expr.ty != Type::Float {
            return None;
        }
        let of = |a: &ExprId| self.of(*a);
        match &expr.kind {
            ExprKind::Literal(Literal::Float(x)) => Interval::point(f64::from(*x)),
            ExprKind::Unary(UnaryOp::Neg, a) => of(a)?.neg(),
            ExprKind::Binary(op, a, b) => {
                let (a, b) = (of(a)?, of(b)?);
                match op {
                    BinaryOp::Add => a.add(b),
                    BinaryOp::Sub => a.sub(b),
                    BinaryOp::Mul => a.mul(b),
                    BinaryOp::Div => a.div(b),
                    _ => None,
                }
            }
            ExprKind::Select { accept, reject, .. } => Some(of(accept)?.hull(of(reject)?)),
            ExprKind::Extract(v, k) => match &function.expr(*v)?.kind {
                ExprKind::Compose(parts) => of(parts.get(usize::from(*k))?),
                ExprKind::Splat(x) => of(x),
                _ => None,
            },
            ExprKind::Builtin(builtin, args) => self.builtin(function, *builtin, args),
            _ => None,
        }
    }

    fn builtin(&self, function: &Function, builtin: Builtin, args: &[ExprId]) -> Option<Interval> {
        use Builtin as F;
        let arg = |k: usize| args.get(k).and_then(|a| self.of(*a));
        match builtin {
            // Results in a fixed range whatever the operands.
            F::Fract | F::Hash | F::Saturate | F::Step | F::Smoothstep => Some(Interval::UNIT),
            F::Sin | F::Cos | F::Tanh | F::Sign => Some(Interval::SIGNED_UNIT),
            F::Abs => {
                let x = arg(0)?;
                let lo = if x.lo <= 0.0 && x.hi >= 0.0 {
                    0.0
                } else {
                    x.lo.abs().min(x.hi.abs())
                };
                Interval::new(lo, x.magnitude())
            }
            F::Floor => arg(0)?.map(f64::floor),
            F::Ceil => arg(0)?.map(f64::ceil),
            F::Round | F::Trunc => {
                let x = arg(0)?;
                Interval::new(x.lo.floor(), x.hi.ceil())
            }
            // With a NaN operand min and max may return the other one, so
            // only the hull of both is sure.
            F::Min | F::Max => Some(arg(0)?.hull(arg(1)?)),
            // clamp(x, lo, hi) is x, lo, hi or NaN; x is out of the running
            // only when lo and hi cannot be NaN, i.e. are literals.
            F::Clamp => {
                let is_literal = |k: usize| {
                    args.get(k)
                        .and_then(|a| function.expr(*a))
                        .is_some_and(|e| matches!(e.kind, ExprKind::Literal(Literal::Float(_))))
                };
                (is_literal(1) && is_literal(2)).then_some(arg(1)?.hull(arg(2)?))
            }
            // a + (b - a)·t, whatever form the back end computes.
            F::Mix => {
                let (a, b, t) = (arg(0)?, arg(1)?, arg(2)?);
                a.add(b.sub(a)?.mul(t)?)
            }
            F::Fma => arg(0)?.mul(arg(1)?)?.add(arg(2)?),
            F::Sqrt => arg(0)?.map(|x| x.max(0.0).sqrt()),
            F::Exp => arg(0)?.map(f64::exp),
            F::Exp2 => arg(0)?.map(f64::exp2),
            F::Radians => arg(0)?.mul(Interval::point(std::f64::consts::PI / 180.0)?),
            F::Degrees => arg(0)?.mul(Interval::point(180.0 / std::f64::consts::PI)?),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

    use super::*;
    use crate::ir::build::FnBuilder;

    #[test]
    fn a_noise_gradient_angle_is_bounded() {
        // a = 6.2831855 * fract(hash(u) * 4096), as the 3D gradient builds it.
        let mut b = FnBuilder::entry("height", Type::Float);
        let u = b.u();
        let h = b.call(Builtin::Hash, &[u]);
        let k = b.float(4096.0);
        let scaled = b.mul(h, k);
        let f = b.call(Builtin::Fract, &[scaled]);
        let tau = b.float(6.2831855);
        let angle = b.mul(tau, f);
        let s = b.call(Builtin::Sin, &[angle]);
        let function = b.finish(s);
        let ranges = Ranges::analyze(&function);
        let a = ranges.of(angle).unwrap();
        assert!(a.lo <= 0.0 && a.lo > -1e-3, "{a:?}");
        assert!(a.hi >= 6.2831855 && a.hi < 6.284, "{a:?}");
        assert_eq!(ranges.of(scaled).map(|r| r.hi < 4097.0), Some(true));
        assert_eq!(ranges.of(s), Some(Interval::SIGNED_UNIT));
    }

    #[test]
    fn arguments_locals_and_divisions_by_ranges_holding_zero_are_unbounded() {
        let mut b = FnBuilder::entry("height", Type::Float);
        let u = b.u();
        let local = b.local("x", Type::Float);
        b.store(local, u);
        let x = b.load(local);
        let one = b.float(1.0);
        let c = b.call(Builtin::Cos, &[u]);
        let ratio = b.div(one, c);
        let sum = b.add(x, one);
        let function = b.finish(sum);
        let ranges = Ranges::analyze(&function);
        for id in [u, x, ratio, sum] {
            assert_eq!(ranges.of(id), None, "{id:?}");
        }
        assert_eq!(ranges.of(one).map(|r| r.magnitude()), Some(1.0));
    }

    #[test]
    fn every_bound_holds_at_random_points() {
        // mix, clamp, abs, floor, sqrt and select over bounded operands:
        // evaluate with the interpreter and check each value is inside.
        use crate::interp::{Interpreter, Value};
        use crate::ir::ParamValues;
        let mut b = FnBuilder::entry("height", Type::Float);
        let u = b.u();
        let v = b.v();
        let su = b.call(Builtin::Sin, &[u]);
        let cv = b.call(Builtin::Cos, &[v]);
        let three = b.float(3.0);
        let t = b.call(Builtin::Fract, &[v]);
        let m = b.call(Builtin::Mix, &[su, three, t]);
        let lo = b.float(-0.25);
        let hi = b.float(2.5);
        let c = b.call(Builtin::Clamp, &[m, lo, hi]);
        let a = b.call(Builtin::Abs, &[cv]);
        let fl = b.call(Builtin::Floor, &[m]);
        let sq = b.call(Builtin::Sqrt, &[a]);
        let gt = b.binary(BinaryOp::Gt, u, v);
        let sel = b.select(gt, c, fl);
        let p = b.mul(sel, sq);
        let d = b.sub(p, su);
        let q = b.div(d, three);
        let function = b.finish(q);
        let ranges = Ranges::analyze(&function);
        let checked = [su, cv, t, m, c, a, fl, sq, sel, p, d, q];
        for id in checked {
            assert!(ranges.of(id).is_some(), "{id:?} should be bounded");
        }
        let params = ParamValues { values: Vec::new() };
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..2000 {
            let mut next = || {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 40) as f32 / (1u64 << 24) as f32 * 2000.0 - 1000.0
            };
            let (pu, pv) = (next(), next());
            for id in checked {
                let mut probe = function.clone();
                probe.result = id;
                let mut interp = Interpreter::new(&probe, &params).unwrap();
                let got = match interp.eval(&[Value::Float(pu), Value::Float(pv)]).unwrap() {
                    Value::Float(x) => f64::from(x),
                    other => panic!("{other:?}"),
                };
                let r = ranges.of(id).unwrap();
                assert!(
                    got.is_nan() || (r.lo <= got && got <= r.hi),
                    "{id:?} = {got} at ({pu}, {pv}) outside {r:?}"
                );
            }
        }
    }
}
