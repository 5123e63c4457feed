//! [`FunctionTranslator`]: one IR function → one Cranelift kernel.
//!
//! Layout of the generated function:
//! ```text
//! entry:      load output pointers and the params used, splat them
//! preheader:  (constant splats are inserted here) brif n > 0, body(0), exit
//! body(i):    load u[i..i+4], v[i..i+4]; the IR body; store results;
//!             brif i + 4 < n, body(i + 4), exit
//! exit:       return
//! ```
//!
//! Control flow is lowered SIMD-style. A *mask* (an `i32x4`, or `None` for
//! "all four lanes") says which lanes are live; stores to locals under a
//! mask become `bitselect(mask, new, old)`. An `if` whose condition is
//! uniform (see [`super::uniform`]) is an ordinary branch; otherwise both
//! arms run under `mask & cond` / `mask & !cond`, each skipped when its mask
//! has no lane set (`vany_true`), which is what makes the front end's
//! `if !done { … }` guards for early returns cheap. A loop with per-lane
//! bounds runs the largest live trip count with a per-iteration lane mask.

use cranelift_codegen::ir::condcodes::{FloatCC, IntCC};
use cranelift_codegen::ir::{InstBuilder, MemFlagsData, Value, types};
use cranelift_codegen::isa::TargetFrontendConfig;
use cranelift_frontend::{FunctionBuilder, Variable};

use super::emit::{Emit, F32X4, I32X4};
use super::outline::{MathHelper, MathHelpers, OutlinedMath};
use super::range::Ranges;
use super::uniform::Uniformity;
use super::{ClifError, Features, math};
use crate::ir::{
    self, BinaryOp, Builtin, ExprId, ExprKind, Literal, LocalId, MAX_LOOP_ITERATIONS, Stmt, Type,
    UnaryOp,
};
use crate::numeric;
use foldhash::{HashMap, HashMapExt, HashSet, HashSetExt};

/// The SIMD components of one language value (1 to 4 vectors).
type Comps = Vec<Value>;

/// Lowers one [`ir::Function`] with a Cranelift [`FunctionBuilder`].
pub struct FunctionTranslator<'a, 'f> {
    e: Emit<'a>,
    function: &'f ir::Function,
    params: &'f [ir::Param],
    uniform: Uniformity,
    /// The value of each expression once its `Eval` has been translated.
    values: Vec<Option<Comps>>,
    /// One Cranelift variable per component of each local.
    locals: Vec<Vec<Variable>>,
    /// Splatted param components, loaded once before the point loop.
    param_values: Vec<Option<Comps>>,
    /// This iteration's `u` and `v`.
    args: Vec<Value>,
    /// Value numbering: results of already-lowered pure expressions by
    /// structure, one scope per enclosing block (an arm's results do not
    /// dominate code after the arm, so its scope is dropped on exit).
    cse: Vec<HashMap<CseKey, Comps>>,
    /// Operands of both a `sin` and a `cos`: lowered once as a pair.
    sin_cos_args: HashSet<ExprId>,
    /// Value ranges, for the range checks they make unnecessary.
    ranges: Ranges,
    /// The locals each loop owns (see [`loop_private_locals`]), by the
    /// address of the loop statement.
    private_locals: HashMap<usize, Vec<LocalId>>,
}

/// The address of a statement: a key for it while the function is borrowed.
fn stmt_key(stmt: &Stmt) -> usize {
    std::ptr::from_ref(stmt) as usize
}

/// For each `for` loop, the locals referenced only inside it (its counter,
/// `var`s declared in its body, the locals of calls inlined there) and in
/// no loop nested deeper that holds all their references.
///
/// The translator defines them afresh (as zero) just before their loop.
/// Cranelift's SSA construction otherwise looks a local up from its use back
/// to its last definition, the zero given to every local at the top of the
/// point loop, and puts a block parameter on the header of every loop in
/// between: N loops in a row, each with its own counter, made N² parameters
/// (20,000 loops asked for 26 GB). Lowered IR writes a local before reading
/// it each time its scope is entered, so the fresh zero is never read.
fn loop_private_locals(function: &ir::Function) -> HashMap<usize, Vec<LocalId>> {
    /// Narrows the loop path owning `local` to the part it shares with `path`.
    fn reference(owners: &mut [Option<Vec<usize>>], local: LocalId, path: &[usize]) {
        if let Some(owner) = owners.get_mut(local.index()) {
            *owner = Some(match owner.take() {
                None => path.to_vec(),
                Some(old) => old
                    .iter()
                    .zip(path)
                    .take_while(|(a, b)| a == b)
                    .map(|(a, _)| *a)
                    .collect(),
            });
        }
    }
    /// The innermost loop path holding every reference of each local.
    fn walk(
        function: &ir::Function,
        block: &[Stmt],
        path: &mut Vec<usize>,
        owners: &mut [Option<Vec<usize>>],
    ) {
        for stmt in block {
            match stmt {
                Stmt::Eval(id) => {
                    if let Some(ExprKind::Load(local)) = function.expr(*id).map(|e| &e.kind) {
                        reference(owners, *local, path);
                    }
                }
                Stmt::Store { local, .. } => reference(owners, *local, path),
                Stmt::If { accept, reject, .. } => {
                    walk(function, accept, path, owners);
                    walk(function, reject, path, owners);
                }
                Stmt::Loop { counter, body, .. } => {
                    path.push(stmt_key(stmt));
                    reference(owners, *counter, path);
                    walk(function, body, path, owners);
                    path.pop();
                }
            }
        }
    }
    let mut owners = vec![None; function.locals.len()];
    walk(function, &function.body, &mut Vec::new(), &mut owners);
    let mut private: HashMap<usize, Vec<LocalId>> = HashMap::new();
    for (index, owner) in owners.iter().enumerate() {
        if let (Some(&innermost), Ok(index)) = (
            owner.as_ref().and_then(|path| path.last()),
            u32::try_from(index),
        ) {
            private.entry(innermost).or_default().push(LocalId(index));
        }
    }
    private
}

/// What makes two expressions compute the same thing: the operation, its
/// immediates, the operand IR types and SSA values, and the result type.
#[derive(Clone, PartialEq, Eq, Hash)]
struct CseKey {
    tag: u8,
    imms: Vec<u32>,
    operand_types: Vec<Type>,
    operands: Vec<Value>,
    ty: Type,
}

fn err<T>(message: impl Into<String>) -> Result<T, ClifError> {
    Err(ClifError::new(message))
}

/// An error for a state this back end itself should never reach (valid or
/// not, no input IR leads here), so the message asks for a bug report.
fn internal<T>(what: &str) -> Result<T, ClifError> {
    err(format!(
        "internal error in the Cranelift back end: {what} (please report this bug)"
    ))
}

/// The SIMD vector type holding one component of `ty`.
fn lane_type(ty: Type) -> types::Type {
    if ty.is_floatlike() { F32X4 } else { I32X4 }
}

impl<'a, 'f> FunctionTranslator<'a, 'f> {
    pub fn new(
        builder: FunctionBuilder<'a>,
        function: &'f ir::Function,
        params: &'f [ir::Param],
        features: Features,
    ) -> Result<Self, ClifError> {
        let mut e = Emit::new(builder, features);
        let locals = function
            .locals
            .iter()
            .map(|local| {
                (0..local.ty.width())
                    .map(|_| e.b.declare_var(lane_type(local.ty)))
                    .collect()
            })
            .collect();
        Ok(FunctionTranslator {
            e,
            function,
            params,
            uniform: Uniformity::analyze(function),
            values: vec![None; function.exprs.len()],
            locals,
            param_values: vec![None; params.len()],
            args: Vec::new(),
            cse: vec![HashMap::new()],
            sin_cos_args: sin_cos_args(function),
            ranges: Ranges::analyze(function),
            private_locals: loop_private_locals(function),
        })
    }

    /// Lets the kernel call `helpers` once it has spent `inline_budget`
    /// instructions on inline transcendentals (see `outline.rs`).
    pub fn outline_math(&mut self, helpers: MathHelpers, inline_budget: usize) {
        self.e.outlined = Some(OutlinedMath::new(helpers, inline_budget));
    }

    /// Emits the whole kernel and finalizes the builder. Returns the math
    /// helpers it calls (none unless [`Self::outline_math`] was called).
    pub fn translate(
        mut self,
        frontend: TargetFrontendConfig,
    ) -> Result<Vec<MathHelper>, ClifError> {
        let function = self.function;
        let width = function.ret_ty.width();
        let entry = self.e.b.create_block();
        self.e.b.append_block_params_for_function_params(entry);
        self.e.b.switch_to_block(entry);
        self.e.b.seal_block(entry);
        let block_params = self.e.b.block_params(entry).to_vec();
        let [n, u_ptr, v_ptr, params_ptr, out_ptr] = block_params[..] else {
            return err("kernel signature must have five parameters");
        };

        let flags = MemFlagsData::trusted().with_readonly();
        let mut outs = Vec::with_capacity(width);
        for c in 0..width {
            let ptr = self
                .e
                .b
                .ins()
                .load(types::I64, flags, out_ptr, (8 * c) as i32);
            outs.push(ptr);
        }
        self.load_params(params_ptr)?;

        // The point loop is rotated like the IR's loops (see translate_loop).
        let preheader = self.e.b.create_block();
        let body = self.e.b.create_block();
        let exit = self.e.b.create_block();
        self.e.b.ins().jump(preheader, &[]);
        self.e.b.switch_to_block(preheader);
        self.e.b.seal_block(preheader);
        let zero = self.e.b.ins().iconst(types::I64, 0);
        let any = self.e.b.ins().icmp(IntCC::SignedGreaterThan, n, zero);
        let anchor = self.e.b.ins().brif(any, body, &[zero.into()], exit, &[]);
        self.e.set_const_anchor(anchor, n);

        self.e.b.append_block_param(body, types::I64);
        self.e.b.switch_to_block(body);
        let Some(&i) = self.e.b.block_params(body).first() else {
            return internal("the point-loop body block has no index parameter");
        };
        // Locals start at zero in every iteration, so no value flows around
        // the point loop.
        for index in 0..function.locals.len() {
            self.define_zero(index);
        }
        let offset = self.e.b.ins().ishl_imm_u(i, 2);
        let data = MemFlagsData::new().with_notrap();
        let u_addr = self.e.b.ins().iadd(u_ptr, offset);
        let v_addr = self.e.b.ins().iadd(v_ptr, offset);
        let u = self.e.b.ins().load(F32X4, data, u_addr, 0);
        let v = self.e.b.ins().load(F32X4, data, v_addr, 0);
        self.args = vec![u, v];

        self.translate_block(&function.body, None)?;

        let result = self.value(function.result)?;
        if result.len() != width {
            return err(format!(
                "result has {} components, {} expected",
                result.len(),
                width
            ));
        }
        for (out, value) in outs.iter().zip(result) {
            if self.e.ty(value) != F32X4 {
                return err("entry points must return float values");
            }
            let addr = self.e.b.ins().iadd(*out, offset);
            self.e.b.ins().store(data, value, addr, 0);
        }
        let next = self.e.b.ins().iadd_imm_u(i, 4);
        let more = self.e.b.ins().icmp(IntCC::SignedLessThan, next, n);
        self.e.b.ins().brif(more, body, &[next.into()], exit, &[]);
        self.e.b.seal_block(body);

        self.e.b.switch_to_block(exit);
        self.e.b.seal_block(exit);
        self.e.b.ins().return_(&[]);
        let used = self
            .e
            .outlined
            .as_ref()
            .map_or_else(Vec::new, |outlined| outlined.used().to_vec());
        self.e.b.finalize(frontend);
        Ok(used)
    }

    /// Loads and splats every param the function reads.
    fn load_params(&mut self, params_ptr: Value) -> Result<(), ClifError> {
        let offsets = ir::param_word_offsets(self.params);
        let mut used = vec![false; self.params.len()];
        for expr in &self.function.exprs {
            if let ExprKind::Param(p) = expr.kind {
                match used.get_mut(p as usize) {
                    Some(slot) => *slot = true,
                    None => return err(format!("param {p} does not exist")),
                }
            }
        }
        let flags = MemFlagsData::trusted().with_readonly();
        for (index, param) in self.params.iter().enumerate() {
            if !used.get(index).copied().unwrap_or(false) {
                continue;
            }
            let base = offsets.get(index).copied().unwrap_or(0);
            let mut comps = Vec::with_capacity(param.ty.width());
            for c in 0..param.ty.width() {
                let at = (4 * (base + c)) as i32;
                let value = match param.ty {
                    Type::Bool => {
                        let word = self.e.b.ins().load(types::I32, flags, params_ptr, at);
                        let zero = self.e.b.ins().iconst(types::I32, 0);
                        // Scalar icmp yields 0/1; negate it into a lane mask.
                        let set = self.e.b.ins().icmp(IntCC::NotEqual, word, zero);
                        let wide = self.e.b.ins().uextend(types::I32, set);
                        let mask = self.e.b.ins().ineg(wide);
                        self.e.b.ins().splat(I32X4, mask)
                    }
                    Type::Int => {
                        let word = self.e.b.ins().load(types::I32, flags, params_ptr, at);
                        self.e.b.ins().splat(I32X4, word)
                    }
                    _ => {
                        let word = self.e.b.ins().load(types::F32, flags, params_ptr, at);
                        self.e.b.ins().splat(F32X4, word)
                    }
                };
                comps.push(value);
            }
            match self.param_values.get_mut(index) {
                Some(slot) => *slot = Some(comps),
                None => return internal("param values shorter than the param list"),
            }
        }
        Ok(())
    }

    fn value(&self, id: ExprId) -> Result<Comps, ClifError> {
        match self.values.get(id.index()) {
            Some(Some(v)) => Ok(v.clone()),
            Some(None) => err(format!("expression {} used before its Eval", id.0)),
            None => err(format!("expression {} does not exist", id.0)),
        }
    }

    /// The single component of a scalar operand.
    fn scalar(&self, id: ExprId) -> Result<Value, ClifError> {
        let v = self.value(id)?;
        match v[..] {
            [x] => Ok(x),
            _ => err(format!("expression {} is not a scalar", id.0)),
        }
    }

    fn local_vars(&self, local: LocalId) -> Result<Vec<Variable>, ClifError> {
        match self.locals.get(local.index()) {
            Some(vars) => Ok(vars.clone()),
            None => err(format!("local {} does not exist", local.0)),
        }
    }

    fn translate_block(&mut self, block: &[Stmt], mask: Option<Value>) -> Result<(), ClifError> {
        for stmt in block {
            match stmt {
                Stmt::Eval(id) => {
                    let value = self.translate_expr(*id)?;
                    if let Some(slot) = self.values.get_mut(id.index()) {
                        *slot = Some(value);
                    }
                }
                Stmt::Store { local, value } => {
                    let value = self.value(*value)?;
                    self.store(*local, &value, mask)?;
                }
                Stmt::If {
                    cond,
                    accept,
                    reject,
                    ..
                } => self.translate_if(*cond, accept, reject, mask)?,
                Stmt::Loop {
                    counter,
                    start,
                    end,
                    body,
                    ..
                } => {
                    self.define_private_locals(stmt_key(stmt));
                    self.translate_loop(*counter, *start, *end, body, mask)?;
                }
            }
        }
        Ok(())
    }

    /// Defines the locals the loop at `key` owns as zero here, before it
    /// (see [`loop_private_locals`]).
    fn define_private_locals(&mut self, key: usize) {
        let Some(private) = self.private_locals.get(&key) else {
            return;
        };
        for local in private.clone() {
            self.define_zero(local.index());
        }
    }

    /// Defines every component of local `index` as zero at this point.
    fn define_zero(&mut self, index: usize) {
        let (Some(info), Some(vars)) = (
            self.function.locals.get(index),
            self.locals.get(index).cloned(),
        ) else {
            return;
        };
        let zero = if info.ty.is_floatlike() {
            self.e.f(0.0)
        } else {
            self.e.i(0)
        };
        for var in vars {
            self.e.b.def_var(var, zero);
        }
    }

    /// `translate_block` in a fresh value-numbering scope.
    fn scoped_block(&mut self, block: &[Stmt], mask: Option<Value>) -> Result<(), ClifError> {
        self.cse.push(HashMap::new());
        let result = self.translate_block(block, mask);
        self.cse.pop();
        result
    }

    /// The value-numbering key of a pure expression that emits instructions
    /// (None for leaves, loads and pure reshuffles of components).
    fn cse_key(&self, kind: &ExprKind, ty: Type) -> Option<CseKey> {
        let (tag, imms, operands): (u8, Vec<u32>, Vec<ExprId>) = match kind {
            ExprKind::Unary(op, a) => (1, vec![*op as u32], vec![*a]),
            ExprKind::Binary(op, a, b) => (2, vec![*op as u32], vec![*a, *b]),
            ExprKind::Select {
                cond,
                accept,
                reject,
            } => (3, vec![], vec![*cond, *accept, *reject]),
            ExprKind::Convert(a) => (4, vec![], vec![*a]),
            ExprKind::Builtin(b, args) => (5, vec![*b as u32], args.clone()),
            _ => return None,
        };
        let mut values = Vec::new();
        let mut operand_types = Vec::with_capacity(operands.len());
        for id in operands {
            operand_types.push(self.function.ty(id));
            values.extend(self.values.get(id.index())?.as_ref()?.iter().copied());
        }
        Some(CseKey {
            tag,
            imms,
            operand_types,
            operands: values,
            ty,
        })
    }

    fn store(
        &mut self,
        local: LocalId,
        value: &[Value],
        mask: Option<Value>,
    ) -> Result<(), ClifError> {
        let vars = self.local_vars(local)?;
        if vars.len() != value.len() {
            return err(format!("store to local {} has the wrong width", local.0));
        }
        for (var, new) in vars.into_iter().zip(value) {
            let stored = match mask {
                Some(m) => {
                    let old = self.e.b.use_var(var);
                    self.e.sel(m, *new, old)
                }
                None => *new,
            };
            self.e.b.def_var(var, stored);
        }
        Ok(())
    }

    fn translate_if(
        &mut self,
        cond: ExprId,
        accept: &[Stmt],
        reject: &[Stmt],
        mask: Option<Value>,
    ) -> Result<(), ClifError> {
        let c = self.scalar(cond)?;
        if self.uniform.is_uniform(cond) {
            // Every lane agrees: branch on lane 0 and keep the current mask.
            let lane = self.e.b.ins().extractlane(c, 0);
            let then_block = self.e.b.create_block();
            let else_block = self.e.b.create_block();
            let merge = self.e.b.create_block();
            self.e.b.ins().brif(lane, then_block, &[], else_block, &[]);
            self.e.b.seal_block(then_block);
            self.e.b.seal_block(else_block);
            self.e.b.switch_to_block(then_block);
            self.scoped_block(accept, mask)?;
            self.e.b.ins().jump(merge, &[]);
            self.e.b.switch_to_block(else_block);
            self.scoped_block(reject, mask)?;
            self.e.b.ins().jump(merge, &[]);
            self.e.b.seal_block(merge);
            self.e.b.switch_to_block(merge);
            return Ok(());
        }
        let (then_mask, else_mask) = match mask {
            None => (c, self.e.not(c)),
            Some(m) => (self.e.and(m, c), self.e.and_not(m, c)),
        };
        self.masked_arm(accept, then_mask)?;
        self.masked_arm(reject, else_mask)
    }

    /// Runs `block` under `arm_mask`, skipping it when no lane is set.
    fn masked_arm(&mut self, block: &[Stmt], arm_mask: Value) -> Result<(), ClifError> {
        if block.is_empty() {
            return Ok(());
        }
        let arm = self.e.b.create_block();
        let after = self.e.b.create_block();
        let any = self.e.b.ins().vany_true(arm_mask);
        self.e.b.ins().brif(any, arm, &[], after, &[]);
        self.e.b.seal_block(arm);
        self.e.b.switch_to_block(arm);
        self.scoped_block(block, Some(arm_mask))?;
        self.e.b.ins().jump(after, &[]);
        self.e.b.seal_block(after);
        self.e.b.switch_to_block(after);
        Ok(())
    }

    fn translate_loop(
        &mut self,
        counter: LocalId,
        start: ExprId,
        end: ExprId,
        body: &[Stmt],
        mask: Option<Value>,
    ) -> Result<(), ClifError> {
        let s = self.scalar(start)?;
        let e = self.scalar(end)?;
        let cap = MAX_LOOP_ITERATIONS as i32;
        let uniform = self.uniform.is_uniform(start) && self.uniform.is_uniform(end);
        // Trip count clamp(end - start, 0, 1024) without overflow: when
        // end > start the wrapped difference is exact as an unsigned number.
        let (trip_scalar, trip_lanes) = if uniform {
            let s0 = self.e.b.ins().extractlane(s, 0);
            let e0 = self.e.b.ins().extractlane(e, 0);
            let gt = self.e.b.ins().icmp(IntCC::SignedGreaterThan, e0, s0);
            let diff = self.e.b.ins().isub(e0, s0);
            let cap_s = self.e.scalar_i32(cap);
            let clamped = self.e.b.ins().umin(diff, cap_s);
            let zero = self.e.scalar_i32(0);
            (self.e.b.ins().select(gt, clamped, zero), None)
        } else {
            let gt = self.e.icmp(IntCC::SignedGreaterThan, e, s);
            let diff = self.e.b.ins().isub(e, s);
            let cap_v = self.e.i(cap);
            let clamped = self.e.b.ins().umin(diff, cap_v);
            let mut trip = self.e.and(gt, clamped);
            if let Some(m) = mask {
                trip = self.e.and(trip, m);
            }
            let mut most = self.e.b.ins().extractlane(trip, 0);
            for lane in 1..4u8 {
                let t = self.e.b.ins().extractlane(trip, lane);
                most = self.e.b.ins().umax(most, t);
            }
            (most, Some(trip))
        };

        // A rotated loop (test at the bottom, guarded on entry): with the
        // test in the header Cranelift's egraph fails to hoist loop-invariant
        // values out of the body (it re-places pure values at their uses), so
        // work done once before the loop would be repeated every iteration.
        let header = self.e.b.create_block();
        let exit = self.e.b.create_block();
        self.e.b.append_block_param(header, types::I32);
        let zero = self.e.scalar_i32(0);
        let any = self
            .e
            .b
            .ins()
            .icmp(IntCC::SignedGreaterThan, trip_scalar, zero);
        self.e.b.ins().brif(any, header, &[zero.into()], exit, &[]);
        self.e.b.switch_to_block(header);
        let Some(&k) = self.e.b.block_params(header).first() else {
            return internal("the loop header block has no counter parameter");
        };
        let k_lanes = self.e.b.ins().splat(I32X4, k);
        let body_mask = match trip_lanes {
            Some(trip) => Some(self.e.icmp(IntCC::SignedLessThan, k_lanes, trip)),
            None => mask,
        };
        let count = self.e.b.ins().iadd(s, k_lanes);
        self.store(counter, &[count], body_mask)?;
        self.scoped_block(body, body_mask)?;
        let one = self.e.scalar_i32(1);
        let next = self.e.b.ins().iadd(k, one);
        let more = self
            .e
            .b
            .ins()
            .icmp(IntCC::SignedLessThan, next, trip_scalar);
        self.e.b.ins().brif(more, header, &[next.into()], exit, &[]);
        self.e.b.seal_block(header);
        self.e.b.seal_block(exit);
        self.e.b.switch_to_block(exit);
        Ok(())
    }

    /// Lowers the expression `id` (its operands are already translated).
    pub fn translate_expr(&mut self, id: ExprId) -> Result<Comps, ClifError> {
        let Some(expr) = self.function.expr(id) else {
            return err(format!("expression {} does not exist", id.0));
        };
        let ty = expr.ty;
        let key = self.cse_key(&expr.kind, ty);
        if let Some(key) = &key
            && let Some(found) = self.cse.iter().rev().find_map(|scope| scope.get(key))
        {
            return Ok(found.clone());
        }
        if let ExprKind::Builtin(b @ (Builtin::Sin | Builtin::Cos), args) = &expr.kind
            && let [arg] = args.as_slice()
            && self.sin_cos_args.contains(arg)
        {
            return self.sin_cos(*b, *arg, ty);
        }
        let comps = match &expr.kind {
            ExprKind::Literal(lit) => vec![match *lit {
                Literal::Bool(b) => self.e.i(if b { -1 } else { 0 }),
                Literal::Int(i) => self.e.i(i),
                Literal::Float(x) => self.e.f(x),
            }],
            ExprKind::Arg(index) => match self.args.get(*index as usize) {
                Some(v) => vec![*v],
                None => return err(format!("argument {index} does not exist")),
            },
            ExprKind::Param(index) => match self.param_values.get(*index as usize) {
                Some(Some(v)) => v.clone(),
                _ => return err(format!("param {index} was not loaded")),
            },
            ExprKind::Load(local) => {
                let vars = self.local_vars(*local)?;
                vars.into_iter().map(|v| self.e.b.use_var(v)).collect()
            }
            ExprKind::Unary(op, a) => {
                let a_ty = self.function.ty(*a);
                let a = self.value(*a)?;
                match (op, a_ty) {
                    (UnaryOp::Neg, Type::Int) => {
                        a.iter().map(|&x| self.e.b.ins().ineg(x)).collect()
                    }
                    (UnaryOp::Neg, t) if t.is_floatlike() => {
                        a.iter().map(|&x| self.e.fneg(x)).collect()
                    }
                    (UnaryOp::Not, Type::Bool) => a.iter().map(|&x| self.e.not(x)).collect(),
                    _ => return err(format!("unary {op:?} on {a_ty}")),
                }
            }
            ExprKind::Binary(op, a, b) => self.binary(*op, *a, *b)?,
            ExprKind::Select {
                cond,
                accept,
                reject,
            } => {
                let c = self.scalar(*cond)?;
                let a = self.value(*accept)?;
                let b = self.value(*reject)?;
                if a.len() != b.len() {
                    return err("select arms differ in width");
                }
                a.iter()
                    .zip(&b)
                    .map(|(&x, &y)| self.e.sel(c, x, y))
                    .collect()
            }
            ExprKind::Splat(a) => {
                let x = self.scalar(*a)?;
                vec![x; ty.width()]
            }
            ExprKind::Compose(items) => {
                let mut out = Vec::with_capacity(ty.width());
                for item in items {
                    out.extend(self.value(*item)?);
                }
                out
            }
            ExprKind::Extract(a, index) => {
                let v = self.value(*a)?;
                match v.get(usize::from(*index)) {
                    Some(x) => vec![*x],
                    None => return err(format!("component {index} out of range")),
                }
            }
            ExprKind::Swizzle(a, indices) => {
                let v = self.value(*a)?;
                let mut out = Vec::with_capacity(indices.len());
                for index in indices {
                    match v.get(usize::from(*index)) {
                        Some(x) => out.push(*x),
                        None => return err(format!("swizzle component {index} out of range")),
                    }
                }
                out
            }
            ExprKind::Convert(a) => {
                let from = self.function.ty(*a);
                let x = self.scalar(*a)?;
                vec![self.convert(x, from, ty)?]
            }
            ExprKind::Builtin(builtin, args) => self.builtin(*builtin, args, ty)?,
        };
        if comps.len() != ty.width() {
            return err(format!(
                "expression {} has {} components but type {ty}",
                id.0,
                comps.len()
            ));
        }
        let want = lane_type(ty);
        if comps.iter().any(|&c| self.e.ty(c) != want) {
            return err(format!("expression {} does not have type {ty}", id.0));
        }
        if let (Some(key), Some(scope)) = (key, self.cse.last_mut()) {
            scope.insert(key, comps.clone());
        }
        Ok(comps)
    }

    /// `sin` or `cos` (`which`) of `arg` through the shared kernel; the other
    /// one is recorded for value numbering, so the matching `cos` or `sin`
    /// in the same scope costs nothing.
    fn sin_cos(&mut self, which: Builtin, arg: ExprId, ty: Type) -> Result<Comps, ClifError> {
        let (sines, cosines) = self.sin_and_cos(arg, ty)?;
        Ok(if which == Builtin::Sin {
            sines
        } else {
            cosines
        })
    }

    /// `(sin arg, cos arg)`: from the value numbering when both are there,
    /// else from one shared kernel per component, then recorded.
    fn sin_and_cos(&mut self, arg: ExprId, ty: Type) -> Result<(Comps, Comps), ClifError> {
        let keys = [Builtin::Sin, Builtin::Cos]
            .map(|f| self.cse_key(&ExprKind::Builtin(f, vec![arg]), ty));
        let known = |key: &Option<CseKey>| {
            let key = key.as_ref()?;
            self.cse
                .iter()
                .rev()
                .find_map(|scope| scope.get(key))
                .cloned()
        };
        if let (Some(sines), Some(cosines)) = (known(&keys[0]), known(&keys[1])) {
            return Ok((sines, cosines));
        }
        let x = self.value(arg)?;
        let bounded = self.trig_in_fast_range(arg);
        let (mut sines, mut cosines) = (Vec::with_capacity(x.len()), Vec::with_capacity(x.len()));
        for &c in &x {
            let (s, co) = self.e.sin_cos_pair(c, bounded);
            sines.push(s);
            cosines.push(co);
        }
        for (key, comps) in keys.into_iter().zip([&sines, &cosines]) {
            if let Some(key) = key
                && let Some(scope) = self.cse.last_mut()
            {
                scope.insert(key, comps.clone());
            }
        }
        Ok((sines, cosines))
    }

    /// Whether `arg` provably stays within the fast trigonometric
    /// reduction's range (with a factor 2 to spare).
    fn trig_in_fast_range(&self, arg: ExprId) -> bool {
        self.ranges
            .of(arg)
            .is_some_and(|r| r.magnitude() <= f64::from(math::TRIG_FAST_LIMIT) / 2.0)
    }

    fn convert(&mut self, x: Value, from: Type, to: Type) -> Result<Value, ClifError> {
        Ok(match (from, to) {
            _ if from == to => x,
            (Type::Int, Type::Float) => self.e.b.ins().fcvt_from_sint(F32X4, x),
            (Type::Float, Type::Int) => self.e.b.ins().fcvt_to_sint_sat(I32X4, x),
            (Type::Bool, Type::Int) => {
                let one = self.e.i(1);
                self.e.and(x, one)
            }
            (Type::Bool, Type::Float) => {
                let one = self.e.i(1.0f32.to_bits() as i32);
                let bits = self.e.and(x, one);
                self.e.as_f(bits)
            }
            _ => return err(format!("conversion from {from} to {to}")),
        })
    }

    fn binary(&mut self, op: BinaryOp, a: ExprId, b: ExprId) -> Result<Comps, ClifError> {
        let ty = self.function.ty(a);
        let x = self.value(a)?;
        let y = self.value(b)?;
        if x.len() != y.len() {
            return err(format!("binary {op:?} operands differ in width"));
        }
        let mut out = Vec::with_capacity(x.len());
        for (&x, &y) in x.iter().zip(&y) {
            out.push(self.binary_lanes(op, ty, x, y)?);
        }
        Ok(out)
    }

    fn binary_lanes(
        &mut self,
        op: BinaryOp,
        ty: Type,
        x: Value,
        y: Value,
    ) -> Result<Value, ClifError> {
        use BinaryOp as B;
        let e = &mut self.e;
        Ok(match ty {
            t if t.is_floatlike() => match op {
                B::Add => e.add(x, y),
                B::Sub => e.sub(x, y),
                B::Mul => e.mul(x, y),
                B::Div => e.div(x, y),
                B::Mod => {
                    // x - y*floor(x/y), unfused, exactly as numeric::float_mod.
                    let q = e.div(x, y);
                    let f = e.b.ins().floor(q);
                    let p = e.mul(y, f);
                    e.sub(x, p)
                }
                B::Eq => e.fcmp(FloatCC::Equal, x, y),
                B::Ne => e.fcmp(FloatCC::NotEqual, x, y),
                B::Lt => e.fcmp(FloatCC::LessThan, x, y),
                B::Le => e.fcmp(FloatCC::LessThanOrEqual, x, y),
                B::Gt => e.fcmp(FloatCC::GreaterThan, x, y),
                B::Ge => e.fcmp(FloatCC::GreaterThanOrEqual, x, y),
                B::And | B::Or => return err(format!("{op:?} on {ty}")),
            },
            Type::Int => match op {
                B::Add => e.b.ins().iadd(x, y),
                B::Sub => e.b.ins().isub(x, y),
                B::Mul => e.b.ins().imul(x, y),
                B::Div => self.int_div_mod(x, y, true),
                B::Mod => self.int_div_mod(x, y, false),
                B::Eq => e.icmp(IntCC::Equal, x, y),
                B::Ne => e.icmp(IntCC::NotEqual, x, y),
                B::Lt => e.icmp(IntCC::SignedLessThan, x, y),
                B::Le => e.icmp(IntCC::SignedLessThanOrEqual, x, y),
                B::Gt => e.icmp(IntCC::SignedGreaterThan, x, y),
                B::Ge => e.icmp(IntCC::SignedGreaterThanOrEqual, x, y),
                B::And | B::Or => return err(format!("{op:?} on int")),
            },
            Type::Bool => match op {
                B::Eq => e.icmp(IntCC::Equal, x, y),
                B::Ne => e.icmp(IntCC::NotEqual, x, y),
                B::And => e.and(x, y),
                B::Or => e.or(x, y),
                _ => return err(format!("{op:?} on bool")),
            },
            _ => return err(format!("{op:?} on {ty}")),
        })
    }

    /// Floored int `/` or `%` (numeric::int_div / int_mod), per lane: there
    /// is no vector division, and `sdiv` traps, so the divisor is made safe
    /// (0 and -1 become 1) and those cases are patched afterwards.
    fn int_div_mod(&mut self, a: Value, b: Value, want_div: bool) -> Value {
        let mut out = self.e.i(0);
        for lane in 0..4u8 {
            let ai = self.e.b.ins().extractlane(a, lane);
            let bi = self.e.b.ins().extractlane(b, lane);
            let zero = self.e.scalar_i32(0);
            let one = self.e.scalar_i32(1);
            let minus_one = self.e.scalar_i32(-1);
            let b_zero = self.e.b.ins().icmp(IntCC::Equal, bi, zero);
            let b_minus_one = self.e.b.ins().icmp(IntCC::Equal, bi, minus_one);
            let special = self.e.b.ins().bor(b_zero, b_minus_one);
            let safe = self.e.b.ins().select(special, one, bi);
            let q = self.e.b.ins().sdiv(ai, safe);
            let r = self.e.b.ins().srem(ai, safe);
            // Truncated → floored: step when inexact and the signs differ.
            let r_nonzero = self.e.b.ins().icmp(IntCC::NotEqual, r, zero);
            let sign_mix = self.e.b.ins().bxor(r, safe);
            let signs_differ = self.e.b.ins().icmp(IntCC::SignedLessThan, sign_mix, zero);
            let adjust = self.e.b.ins().band(r_nonzero, signs_differ);
            let value = if want_div {
                let q1 = self.e.b.ins().isub(q, one);
                let qf = self.e.b.ins().select(adjust, q1, q);
                let neg = self.e.b.ins().ineg(ai); // a / -1 wraps
                let v = self.e.b.ins().select(b_minus_one, neg, qf);
                self.e.b.ins().select(b_zero, zero, v)
            } else {
                let r1 = self.e.b.ins().iadd(r, safe);
                let rf = self.e.b.ins().select(adjust, r1, r);
                self.e.b.ins().select(special, zero, rf)
            };
            out = self.e.b.ins().insertlane(out, value, lane);
        }
        out
    }

    fn builtin(&mut self, builtin: Builtin, args: &[ExprId], ty: Type) -> Result<Comps, ClifError> {
        use Builtin as F;
        if args.len() != builtin.arity() {
            return err(format!(
                "{} takes {} operands, got {}",
                builtin.name(),
                builtin.arity(),
                args.len()
            ));
        }
        let arg_ty = args.first().map_or(ty, |a| self.function.ty(*a));
        let mut ops = Vec::with_capacity(args.len());
        for a in args {
            ops.push(self.value(*a)?);
        }
        let width = ops.first().map_or(0, Vec::len);
        if ops.iter().any(|o| o.len() != width) {
            return err(format!("{} operands differ in width", builtin.name()));
        }
        let is_int = arg_ty == Type::Int;
        // The arity check above makes this succeed for every index a
        // builtin below reads.
        let operand = |k: usize| {
            ops.get(k).ok_or_else(|| {
                ClifError::new(format!(
                    "internal error in the Cranelift back end: {} has no operand {k} \
                     (please report this bug)",
                    builtin.name()
                ))
            })
        };
        // Componentwise application of a lane function over all operands.
        // A lane holds up to three operands; slots past the builtin's arity
        // repeat operand 0 and are never read (the arity check above).
        let map = |t: &mut Self, f: &dyn Fn(&mut Emit<'a>, &[Value; 3]) -> Value| -> Comps {
            (0..width)
                .filter_map(|c| {
                    let at = |k: usize| ops.get(k).and_then(|o| o.get(c)).copied();
                    let x = at(0)?;
                    Some([x, at(1).unwrap_or(x), at(2).unwrap_or(x)])
                })
                .map(|lane| f(&mut t.e, &lane))
                .collect()
        };
        let out = match builtin {
            F::Abs if is_int => map(self, &|e, x| e.b.ins().iabs(x[0])),
            F::Abs => map(self, &|e, x| e.fabs(x[0])),
            F::Sign if is_int => map(self, &|e, x| {
                let zero = e.i(0);
                let pos = e.icmp(IntCC::SignedGreaterThan, x[0], zero);
                let neg = e.icmp(IntCC::SignedLessThan, x[0], zero);
                // Masks are -1: neg - pos is -1, 0 or 1.
                e.b.ins().isub(neg, pos)
            }),
            F::Sign => map(self, &|e, x| float_sign(e, x[0])),
            F::Floor => map(self, &|e, x| e.b.ins().floor(x[0])),
            F::Ceil => map(self, &|e, x| e.b.ins().ceil(x[0])),
            F::Trunc => map(self, &|e, x| e.b.ins().trunc(x[0])),
            F::Round => map(self, &|e, x| {
                let t = e.b.ins().trunc(x[0]);
                let d = e.sub(x[0], t);
                let d = e.fabs(d);
                let half_up = e.fcmp_k(FloatCC::GreaterThanOrEqual, d, 0.5);
                let one = e.f(1.0);
                let s = e.sign_of(x[0]);
                let step = e.or(one, s);
                let away = e.add(t, step);
                e.sel(half_up, away, t)
            }),
            F::Fract => map(self, &|e, x| {
                let f = e.b.ins().floor(x[0]);
                e.sub(x[0], f)
            }),
            F::Min if is_int => map(self, &|e, x| int_min(e, x[0], x[1])),
            F::Max if is_int => map(self, &|e, x| int_max(e, x[0], x[1])),
            F::Clamp if is_int => map(self, &|e, x| {
                let m = int_max(e, x[0], x[1]);
                int_min(e, m, x[2])
            }),
            F::Min => map(self, &|e, x| e.fmin(x[0], x[1])),
            F::Max => map(self, &|e, x| e.fmax(x[0], x[1])),
            F::Clamp => map(self, &|e, x| {
                let m = e.fmax(x[0], x[1]);
                e.fmin(m, x[2])
            }),
            F::Saturate => map(self, &|e, x| saturate(e, x[0])),
            F::Mix => map(self, &|e, x| {
                let d = e.sub(x[1], x[0]);
                let p = e.mul(d, x[2]);
                e.add(x[0], p)
            }),
            F::Step => map(self, &|e, x| {
                let ge = e.fcmp(FloatCC::GreaterThanOrEqual, x[1], x[0]);
                let one = e.f(1.0);
                let ge = e.as_f(ge);
                e.and(ge, one)
            }),
            F::Smoothstep => map(self, &|e, x| {
                let num = e.sub(x[2], x[0]);
                let den = e.sub(x[1], x[0]);
                let t = e.div(num, den);
                let t = saturate(e, t);
                let tt = e.mul(t, t);
                let two_t = e.mul_k(t, 2.0);
                let three = e.f(3.0);
                let w = e.sub(three, two_t);
                e.mul(tt, w)
            }),
            // Unfused, like the interpreter: with cancellation a fused
            // result can differ by far more than the tolerance.
            F::Fma => map(self, &|e, x| {
                let p = e.mul(x[0], x[1]);
                e.add(p, x[2])
            }),
            F::Sqrt => map(self, &|e, x| e.b.ins().sqrt(x[0])),
            F::InverseSqrt => map(self, &|e, x| {
                let s = e.b.ins().sqrt(x[0]);
                let one = e.f(1.0);
                e.div(one, s)
            }),
            F::Sin => {
                let bounded = args.first().is_some_and(|a| self.trig_in_fast_range(*a));
                map(self, &|e, x| e.sin(x[0], bounded))
            }
            F::Cos => {
                let bounded = args.first().is_some_and(|a| self.trig_in_fast_range(*a));
                map(self, &|e, x| e.cos(x[0], bounded))
            }
            // One kernel whatever the flavour (tan's is the precise one in
            // both: near its poles it magnifies any error of cos, and it is
            // rare in shaders; the fast sin / cos was 1.9 ulp off, and a
            // differential run found `-65536 % tan(…)` amplifying less than
            // that to 0.008).
            F::Tan
            | F::Asin
            | F::Acos
            | F::Atan
            | F::Atan2
            | F::Exp
            | F::Exp2
            | F::Log
            | F::Log2
            | F::Pow
            | F::Sinh
            | F::Cosh
            | F::Tanh => {
                let Some(helper) = MathHelper::of_builtin(builtin) else {
                    return err(format!("{} has no math kernel", builtin.name()));
                };
                map(self, &|e, x| e.math1(helper, x[0], x[1]))
            }
            F::Radians => map(self, &|e, x| e.mul_k(x[0], RADIANS_PER_DEGREE)),
            F::Degrees => map(self, &|e, x| e.mul_k(x[0], DEGREES_PER_RADIAN)),
            F::Dot => vec![dot(&mut self.e, operand(0)?, operand(1)?)],
            F::Length => vec![length(&mut self.e, operand(0)?)],
            F::Distance => {
                let d: Comps = operand(0)?
                    .iter()
                    .zip(operand(1)?)
                    .map(|(&a, &b)| self.e.sub(a, b))
                    .collect();
                vec![length(&mut self.e, &d)]
            }
            F::Normalize => {
                let v = operand(0)?;
                if let [x] = v[..] {
                    vec![float_sign(&mut self.e, x)]
                } else {
                    let e = &mut self.e;
                    let d = dot(e, v, v);
                    let len = e.b.ins().sqrt(d);
                    let pos = e.fcmp_k(FloatCC::GreaterThan, len, 0.0);
                    let zero = e.f(0.0);
                    v.iter()
                        .map(|&c| {
                            let q = e.div(c, len);
                            e.sel(pos, q, zero)
                        })
                        .collect()
                }
            }
            F::Cross => {
                let (&[a0, a1, a2], &[b0, b1, b2]) =
                    (operand(0)?.as_slice(), operand(1)?.as_slice())
                else {
                    return err("cross takes vec3 operands");
                };
                let e = &mut self.e;
                let mut term = |a_i: Value, b_j: Value, a_j: Value, b_i: Value| {
                    let p = e.mul(a_i, b_j);
                    let q = e.mul(a_j, b_i);
                    e.sub(p, q)
                };
                vec![
                    term(a1, b2, a2, b1),
                    term(a2, b0, a0, b2),
                    term(a0, b1, a1, b0),
                ]
            }
            F::Hash => self.hash(operand(0)?, 1),
            F::Hash2 => self.hash(operand(0)?, 2),
            F::Hash3 => self.hash(operand(0)?, 3),
        };
        Ok(out)
    }

    /// The lattice hash of `floor(p)`, bit-identical to [`numeric::hash_point`]:
    /// the axis products and their sum are built once and shared by the
    /// channels (and, through value numbering, by the corners of a noise).
    fn hash(&mut self, p: &[Value], channels: usize) -> Comps {
        let e = &mut self.e;
        let mut linear: Option<Value> = None;
        for (&x, &axis) in p.iter().zip(&numeric::HASH_AXES) {
            let f = e.b.ins().floor(x);
            let k = lattice_coord(e, f);
            let multiplier = e.u(axis);
            let term = e.b.ins().imul(k, multiplier);
            linear = Some(match linear {
                None => term,
                Some(sum) => e.b.ins().iadd(sum, term),
            });
        }
        (0..channels)
            .map(|channel| {
                let seed = e.u(numeric::hash_seed(p.len(), channel));
                let state = match linear {
                    Some(sum) => e.b.ins().iadd(sum, seed),
                    None => seed,
                };
                let h = hash_permute(e, state);
                let top = e.ushr(h, 8);
                let f = e.b.ins().fcvt_from_sint(F32X4, top);
                e.mul_k(f, 1.0 / 16_777_216.0)
            })
            .collect()
    }
}

/// `radians(x) = x * (π/180 rounded once to f32)`.
const RADIANS_PER_DEGREE: f32 = (std::f64::consts::PI / 180.0) as f32;
/// `degrees(x) = x * (180/π rounded once to f32)`.
const DEGREES_PER_RADIAN: f32 = (180.0 / std::f64::consts::PI) as f32;

/// [`numeric::lattice_coord`] of floored lanes: `cvttps2dq` on x86, which
/// yields −2³¹ for NaN and out-of-range lanes by itself; elsewhere the
/// saturating conversion with those lanes replaced.
fn lattice_coord(e: &mut Emit<'_>, f: Value) -> Value {
    if e.features.x86_truncate {
        return e.b.ins().x86_cvtt2dq(I32X4, f);
    }
    let k = e.b.ins().fcvt_to_sint_sat(I32X4, f);
    let above_low = e.fcmp_k(FloatCC::GreaterThanOrEqual, f, -numeric::TWO_POW_31);
    let below_high = e.fcmp_k(FloatCC::LessThan, f, numeric::TWO_POW_31);
    let in_range = e.b.ins().band(above_low, below_high);
    let outside = e.u(0x8000_0000);
    e.sel(in_range, k, outside)
}

/// [`numeric::hash_permute`] on `i32x4` lanes.
fn hash_permute(e: &mut Emit<'_>, s: Value) -> Value {
    let t = e.ushr(s, 16);
    let w = e.b.ins().bxor(s, t);
    let m1 = e.u(0x7feb_352d);
    let w = e.b.ins().imul(w, m1);
    let t = e.ushr(w, 15);
    let w = e.b.ins().bxor(w, t);
    let m2 = e.u(0x846c_a68b);
    let w = e.b.ins().imul(w, m2);
    let t = e.ushr(w, 16);
    e.b.ins().bxor(w, t)
}

/// `sign(x)`: 1, -1, or 0 for zero and NaN.
fn float_sign(e: &mut Emit<'_>, x: Value) -> Value {
    let pos = e.fcmp_k(FloatCC::GreaterThan, x, 0.0);
    let neg = e.fcmp_k(FloatCC::LessThan, x, 0.0);
    let one = e.f(1.0);
    let minus_one = e.f(-1.0);
    let pos = e.as_f(pos);
    let neg = e.as_f(neg);
    let p = e.and(pos, one);
    let n = e.and(neg, minus_one);
    e.or(p, n)
}

fn saturate(e: &mut Emit<'_>, x: Value) -> Value {
    let zero = e.f(0.0);
    let one = e.f(1.0);
    let m = e.fmax(x, zero);
    e.fmin(m, one)
}

fn int_min(e: &mut Emit<'_>, a: Value, b: Value) -> Value {
    let lt = e.icmp(IntCC::SignedLessThan, b, a);
    e.sel(lt, b, a)
}

fn int_max(e: &mut Emit<'_>, a: Value, b: Value) -> Value {
    let gt = e.icmp(IntCC::SignedGreaterThan, b, a);
    e.sel(gt, b, a)
}

/// `((a0*b0 + a1*b1) + a2*b2) + a3*b3`, unfused.
fn dot(e: &mut Emit<'_>, a: &[Value], b: &[Value]) -> Value {
    let mut acc = None;
    for (&x, &y) in a.iter().zip(b) {
        let p = e.mul(x, y);
        acc = Some(match acc {
            None => p,
            Some(s) => e.add(s, p),
        });
    }
    acc.unwrap_or_else(|| e.f(0.0))
}

/// `sqrt(dot(v, v))`, or `abs(x)` for a float.
fn length(e: &mut Emit<'_>, v: &[Value]) -> Value {
    if let [x] = v[..] {
        return e.fabs(x);
    }
    let d = dot(e, v, v);
    e.b.ins().sqrt(d)
}

/// Operands that some `sin` and some `cos` of `function` share (`tan` has
/// its own kernel).
fn sin_cos_args(function: &ir::Function) -> HashSet<ExprId> {
    let mut sines = HashSet::new();
    let mut cosines = HashSet::new();
    for expr in &function.exprs {
        if let ExprKind::Builtin(b, args) = &expr.kind
            && let [arg] = args.as_slice()
        {
            match b {
                Builtin::Sin => {
                    sines.insert(*arg);
                }
                Builtin::Cos => {
                    cosines.insert(*arg);
                }
                _ => {}
            }
        }
    }
    sines.intersection(&cosines).copied().collect()
}
