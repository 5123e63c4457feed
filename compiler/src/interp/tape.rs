//! The interpreter's executable form: the statement tree flattened into a
//! tape of small instructions with jumps, and the machine that runs it.
//!
//! Walking `Stmt`/`Expr` directly touched ~80-byte nodes (spans, names,
//! `Vec`s) and a work stack per statement; real programs (thousands of
//! evaluations per point after inlining and loops) spent most of their time
//! there. The tape holds only what execution needs, with types resolved at
//! compile time, and literals and params are written into their slots once
//! at build time instead of per call. Both compiling and running are loops
//! over explicit positions, never recursion.

use crate::ir::{
    BinaryOp, Builtin, ExprKind, Function, Literal, MAX_LOOP_ITERATIONS, Stmt, Type, UnaryOp,
};

use super::slot::{self, Slot};

fn is_scalar(ty: Type) -> bool {
    matches!(ty, Type::Bool | Type::Int | Type::Float)
}

/// One instruction. Expression ids, local ids and jump targets are `u32`
/// indices; ids are bounds-checked when used, so a malformed tape faults
/// instead of panicking.
#[derive(Clone, Copy, Debug)]
enum Op {
    Arg(u32),
    Load(u32),
    Unary(UnaryOp, Type, u32),
    Binary(BinaryOp, Type, u32, u32),
    Select {
        cond: u32,
        accept: u32,
        reject: u32,
    },
    Splat(u32),
    Compose {
        count: u8,
        parts: [u32; 4],
    },
    Extract(u32, u8),
    Swizzle {
        source: u32,
        count: u8,
        lanes: [u8; 4],
    },
    Convert(Type, Type, u32),
    Builtin(Builtin, Type, [u32; 3]),
    /// `locals[local] = values[value]`.
    Store {
        local: u32,
        value: u32,
    },
    JumpIfFalse {
        cond: u32,
        target: u32,
    },
    Jump(u32),
    /// Starts loop `id`: `clamp(end - start, 0, 1024)` iterations; with none,
    /// jumps to `exit`, else stores `start` into `counter` and falls into the body.
    LoopInit {
        id: u32,
        counter: u32,
        start: u32,
        end: u32,
        exit: u32,
    },
    /// Ends an iteration of loop `id`: with another to go, stores the next
    /// counter value and jumps to `body`, else falls through.
    LoopNext {
        id: u32,
        counter: u32,
        body: u32,
    },
    /// An expression whose value was written at build time (literal, param).
    Nop,
    /// An `Eval` of an expression id out of range.
    Fault(Fault),
}

#[derive(Clone, Copy, Debug)]
struct Instr {
    op: Op,
    /// The expression written (for value-producing ops).
    dst: u32,
    /// Whether the value read or written is a scalar: scalars are read and
    /// written as lane 0 alone, so a 4-byte store is never followed by a
    /// 16-byte load (which defeats store forwarding).
    scalar: bool,
}

/// Malformed IR met while running (impossible after validation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Fault {
    Expr(u32),
    Local(u32),
    Arg(u32),
    /// Expression `%n` has operands of a shape it cannot take.
    Shape(u32),
}

/// A function compiled for the [`Machine`].
pub(crate) struct Program {
    instrs: Vec<Instr>,
    /// How many loops (each needs its own iteration state).
    loops: usize,
    /// Literal and param values, by expression, written into the machine's
    /// value slots once.
    constants: Vec<(u32, Slot)>,
}

/// Statement-tree positions still to compile.
enum Build<'f> {
    Stmts(&'f [Stmt]),
    /// After an `if`'s accept block: jump over the reject block (if any) and
    /// point the conditional branch at `branch` to what follows.
    Else {
        branch: usize,
        reject: &'f [Stmt],
    },
    /// Point the jump at `at` to the current end of the tape.
    PatchHere(usize),
    /// After a loop body: emit its `LoopNext` and point its `LoopInit` past it.
    EndLoop {
        init: usize,
        id: u32,
        counter: u32,
        body: u32,
    },
}

impl Program {
    /// Flattens `f`; `params` are the param values by index (checked by the
    /// caller to have the types the function reads them at).
    pub fn compile(f: &Function, params: &[Slot]) -> Program {
        let mut instrs: Vec<Instr> = Vec::new();
        let mut constants = Vec::new();
        let mut loops = 0u32;
        let mut work = vec![Build::Stmts(&f.body)];
        let here = |instrs: &Vec<Instr>| instrs.len() as u32;
        let control = |op| Instr {
            op,
            dst: 0,
            scalar: false,
        };
        let scalar_of = |id: u32| f.exprs.get(id as usize).is_some_and(|e| is_scalar(e.ty));
        while let Some(item) = work.pop() {
            match item {
                Build::Stmts(stmts) => {
                    let Some((stmt, rest)) = stmts.split_first() else {
                        continue;
                    };
                    work.push(Build::Stmts(rest));
                    match stmt {
                        Stmt::Eval(id) => {
                            let instr = match f.exprs.get(id.index()) {
                                Some(expr) => {
                                    let (op, constant) =
                                        lower_expr(id.0, &expr.kind, expr.ty, f, params);
                                    if let Some(c) = constant {
                                        constants.push((id.0, c));
                                    }
                                    Instr {
                                        op,
                                        dst: id.0,
                                        scalar: is_scalar(expr.ty),
                                    }
                                }
                                None => control(Op::Fault(Fault::Expr(id.0))),
                            };
                            if !matches!(instr.op, Op::Nop) {
                                instrs.push(instr);
                            }
                        }
                        Stmt::Store { local, value } => instrs.push(Instr {
                            op: Op::Store {
                                local: local.0,
                                value: value.0,
                            },
                            dst: 0,
                            scalar: scalar_of(value.0),
                        }),
                        Stmt::If {
                            cond,
                            accept,
                            reject,
                            ..
                        } => {
                            let branch = instrs.len();
                            instrs.push(control(Op::JumpIfFalse {
                                cond: cond.0,
                                target: 0,
                            }));
                            work.push(Build::Else { branch, reject });
                            work.push(Build::Stmts(accept));
                        }
                        Stmt::Loop {
                            counter,
                            start,
                            end,
                            body,
                            ..
                        } => {
                            let init = instrs.len();
                            let id = loops;
                            loops += 1;
                            instrs.push(control(Op::LoopInit {
                                id,
                                counter: counter.0,
                                start: start.0,
                                end: end.0,
                                exit: 0,
                            }));
                            work.push(Build::EndLoop {
                                init,
                                id,
                                counter: counter.0,
                                body: here(&instrs),
                            });
                            work.push(Build::Stmts(body));
                        }
                    }
                }
                Build::Else { branch, reject } => {
                    if reject.is_empty() {
                        let end = here(&instrs);
                        patch(&mut instrs, branch, end);
                    } else {
                        let jump = instrs.len();
                        instrs.push(control(Op::Jump(0)));
                        let reject_start = here(&instrs);
                        patch(&mut instrs, branch, reject_start);
                        work.push(Build::PatchHere(jump));
                        work.push(Build::Stmts(reject));
                    }
                }
                Build::PatchHere(at) => {
                    let end = here(&instrs);
                    patch(&mut instrs, at, end);
                }
                Build::EndLoop {
                    init,
                    id,
                    counter,
                    body,
                } => {
                    instrs.push(control(Op::LoopNext { id, counter, body }));
                    let end = here(&instrs);
                    patch(&mut instrs, init, end);
                }
            }
        }
        Program {
            instrs,
            loops: loops as usize,
            constants,
        }
    }

    pub fn loops(&self) -> usize {
        self.loops
    }

    /// Writes literal and param values into `values` (once per machine).
    pub fn write_constants(&self, values: &mut [Slot]) {
        for (id, v) in &self.constants {
            if let Some(slot) = values.get_mut(*id as usize) {
                *slot = *v;
            }
        }
    }
}

/// Sets the target of the jump (or loop exit) at `at`.
fn patch(instrs: &mut [Instr], at: usize, to: u32) {
    if let Some(instr) = instrs.get_mut(at) {
        match &mut instr.op {
            Op::JumpIfFalse { target, .. } | Op::Jump(target) => *target = to,
            Op::LoopInit { exit, .. } => *exit = to,
            _ => {}
        }
    }
}

/// The instruction for one expression, or `Nop` plus its build-time value.
fn lower_expr(
    id: u32,
    kind: &ExprKind,
    ty: Type,
    f: &Function,
    params: &[Slot],
) -> (Op, Option<Slot>) {
    let operand_ty = |e: crate::ir::ExprId| f.ty(e);
    let op = match kind {
        ExprKind::Literal(l) => {
            let v = match *l {
                Literal::Bool(b) => Slot::boolean(b),
                Literal::Int(i) => Slot::int(i),
                Literal::Float(x) => Slot::float(x),
            };
            return (Op::Nop, Some(v));
        }
        ExprKind::Param(n) => match params.get(*n as usize) {
            Some(v) => return (Op::Nop, Some(*v)),
            None => Op::Fault(Fault::Shape(id)),
        },
        ExprKind::Arg(n) => Op::Arg(*n),
        ExprKind::Load(local) => Op::Load(local.0),
        ExprKind::Unary(op, x) => Op::Unary(*op, operand_ty(*x), x.0),
        ExprKind::Binary(op, a, b) => Op::Binary(*op, operand_ty(*a), a.0, b.0),
        ExprKind::Select {
            cond,
            accept,
            reject,
        } => Op::Select {
            cond: cond.0,
            accept: accept.0,
            reject: reject.0,
        },
        ExprKind::Splat(x) => Op::Splat(x.0),
        ExprKind::Compose(parts) => {
            let mut ids = [0u32; 4];
            if parts.len() > ids.len() {
                return (Op::Fault(Fault::Shape(id)), None);
            }
            for (slot, part) in ids.iter_mut().zip(parts) {
                *slot = part.0;
            }
            Op::Compose {
                count: parts.len() as u8,
                parts: ids,
            }
        }
        ExprKind::Extract(v, lane) => Op::Extract(v.0, *lane),
        ExprKind::Swizzle(v, indices) => {
            let mut lanes = [0u8; 4];
            if indices.len() > lanes.len() {
                return (Op::Fault(Fault::Shape(id)), None);
            }
            for (slot, index) in lanes.iter_mut().zip(indices) {
                *slot = *index;
            }
            Op::Swizzle {
                source: v.0,
                count: indices.len() as u8,
                lanes,
            }
        }
        ExprKind::Convert(x) => Op::Convert(operand_ty(*x), ty, x.0),
        ExprKind::Builtin(b, operands) => {
            let (Some(first), true) = (operands.first(), operands.len() <= 3) else {
                return (Op::Fault(Fault::Shape(id)), None);
            };
            let mut ids = [first.0; 3];
            for (slot, operand) in ids.iter_mut().zip(operands) {
                *slot = operand.0;
            }
            Op::Builtin(*b, operand_ty(*first), ids)
        }
    };
    (op, None)
}

/// Mutable state for running a [`Program`], reused across calls.
pub(crate) struct Machine {
    pub values: Vec<Slot>,
    pub locals: Vec<Slot>,
    pub args: Vec<Slot>,
    /// `(next counter value, end)` of each loop.
    pub loops: Vec<(i64, i64)>,
    pub fault: Option<Fault>,
}

impl Machine {
    #[cold]
    fn record(&mut self, fault: Fault) {
        if self.fault.is_none() {
            self.fault = Some(fault);
        }
    }

    /// Expression `id`; a scalar is read as lane 0 alone.
    #[inline(always)]
    fn read(&mut self, id: u32, scalar: bool) -> Slot {
        match self.values.get(id as usize) {
            Some(v) if scalar => Slot([v.0[0], 0, 0, 0]),
            Some(v) => *v,
            None => {
                self.record(Fault::Expr(id));
                Slot::default()
            }
        }
    }

    #[inline(always)]
    fn write(&mut self, id: u32, scalar: bool, v: Slot) {
        match self.values.get_mut(id as usize) {
            Some(slot) if scalar => slot.0[0] = v.0[0],
            Some(slot) => *slot = v,
            None => self.record(Fault::Expr(id)),
        }
    }

    #[inline(always)]
    fn set_local(&mut self, local: u32, v: Slot) {
        match self.locals.get_mut(local as usize) {
            Some(slot) => *slot = v,
            None => self.record(Fault::Local(local)),
        }
    }

    /// Runs `program` to the end. Every loop is bounded, so this terminates.
    pub fn run(&mut self, program: &Program) {
        let mut pc = 0usize;
        while let Some(instr) = program.instrs.get(pc) {
            pc += 1;
            let scalar = instr.scalar;
            let value = match instr.op {
                Op::Arg(n) => match self.args.get(n as usize) {
                    Some(v) => *v,
                    None => {
                        self.record(Fault::Arg(n));
                        Slot::default()
                    }
                },
                Op::Load(local) => match self.locals.get(local as usize) {
                    Some(v) => *v,
                    None => {
                        self.record(Fault::Local(local));
                        Slot::default()
                    }
                },
                Op::Unary(op, ty, x) => slot::unary(op, ty, self.read(x, is_scalar(ty))),
                Op::Binary(op, ty, a, b) => {
                    let s = is_scalar(ty);
                    let (a, b) = (self.read(a, s), self.read(b, s));
                    slot::binary(op, ty, a, b)
                }
                Op::Select {
                    cond,
                    accept,
                    reject,
                } => {
                    let taken = if self.read(cond, true).as_bool() {
                        accept
                    } else {
                        reject
                    };
                    self.read(taken, scalar)
                }
                Op::Splat(x) => Slot([self.read(x, true).0[0]; 4]),
                Op::Compose { count, parts } => {
                    let mut lanes = [0u32; 4];
                    for (lane, part) in lanes.iter_mut().zip(parts).take(usize::from(count)) {
                        *lane = self.read(part, true).0[0];
                    }
                    Slot(lanes)
                }
                Op::Extract(v, lane) => match self.read(v, false).lane(lane) {
                    Some(x) => Slot([x, 0, 0, 0]),
                    None => {
                        self.record(Fault::Shape(instr.dst));
                        Slot::default()
                    }
                },
                Op::Swizzle {
                    source,
                    count,
                    lanes,
                } => {
                    let source = self.read(source, false);
                    let mut out = [0u32; 4];
                    for (o, lane) in out.iter_mut().zip(lanes).take(usize::from(count)) {
                        match source.lane(lane) {
                            Some(x) => *o = x,
                            None => self.record(Fault::Shape(instr.dst)),
                        }
                    }
                    Slot(out)
                }
                Op::Convert(from, to, x) => slot::convert(from, to, self.read(x, true)),
                Op::Builtin(b, ty, [x, y, z]) => {
                    let s = is_scalar(ty);
                    let (x, y, z) = (self.read(x, s), self.read(y, s), self.read(z, s));
                    slot::builtin(b, ty, x, y, z)
                }
                Op::Store { local, value } => {
                    let v = self.read(value, scalar);
                    self.set_local(local, v);
                    continue;
                }
                Op::JumpIfFalse { cond, target } => {
                    if !self.read(cond, true).as_bool() {
                        pc = target as usize;
                    }
                    continue;
                }
                Op::Jump(target) => {
                    pc = target as usize;
                    continue;
                }
                Op::LoopInit {
                    id,
                    counter,
                    start,
                    end,
                    exit,
                } => {
                    let first = i64::from(self.read(start, true).as_i32());
                    let last = i64::from(self.read(end, true).as_i32());
                    // The difference of two i32s cannot overflow i64.
                    let count = (last - first).clamp(0, MAX_LOOP_ITERATIONS);
                    if count == 0 {
                        pc = exit as usize;
                    } else {
                        match self.loops.get_mut(id as usize) {
                            Some(state) => *state = (first + 1, first + count),
                            None => {
                                self.record(Fault::Shape(id));
                                pc = exit as usize;
                                continue;
                            }
                        }
                        // `first` is an i32, so this never truncates.
                        self.set_local(counter, Slot::int(first as i32));
                    }
                    continue;
                }
                Op::LoopNext { id, counter, body } => {
                    if let Some(state) = self.loops.get_mut(id as usize) {
                        let (next, end) = *state;
                        if next < end {
                            *state = (next + 1, end);
                            // `next < end <= i32::MAX`, so this never truncates.
                            self.set_local(counter, Slot::int(next as i32));
                            pc = body as usize;
                        }
                    }
                    continue;
                }
                Op::Nop => continue,
                Op::Fault(fault) => {
                    self.record(fault);
                    continue;
                }
            };
            self.write(instr.dst, scalar, value);
        }
    }
}
