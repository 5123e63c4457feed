//! The WGSL back end's module structure: validation by naga, every target
//! writes, WGSL and SPIR-V round trips, exported names, bindings and the
//! params layout, and typed errors instead of panics.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod wgsl_support;

use wgsl_support::{FnBuilder, check_all_targets, param};
use wrinkle_compiler::back::wgsl::{self, Options, Target, WgslError};
use wrinkle_compiler::ir::{BinaryOp, Builtin, ConstValue, ExprId, ExprKind, Module, Param, Type};

/// Operand types each builtin accepts (first operand; the rest match,
/// except hashes, which take float points only).
fn operand_types(builtin: Builtin) -> Vec<Type> {
    use Builtin as B;
    let floats = vec![Type::Float, Type::Vec2, Type::Vec3, Type::Vec4];
    match builtin {
        B::Abs | B::Sign | B::Min | B::Max | B::Clamp => {
            let mut types = floats;
            types.push(Type::Int);
            types
        }
        B::Cross => vec![Type::Vec3],
        B::Hash | B::Hash2 | B::Hash3 => vec![Type::Float, Type::Vec2, Type::Vec3],
        _ => floats,
    }
}

/// A value of type `ty` that depends on u and v.
fn operand(b: &mut FnBuilder, ty: Type, salt: f32) -> ExprId {
    let u = b.u();
    let v = b.v();
    let s = b.float(salt);
    let us = b.mul(u, s);
    let x = b.add(us, v);
    match ty {
        Type::Float => x,
        Type::Int => {
            let scale = b.float(100.0);
            let scaled = b.mul(x, scale);
            b.convert(scaled, Type::Int)
        }
        Type::Bool => {
            let half = b.float(0.5);
            b.binary(BinaryOp::Lt, x, half)
        }
        _ => {
            let components: Vec<ExprId> = (0..ty.width())
                .map(|k| {
                    let offset = b.float(k as f32 * 0.25 - 0.3);
                    b.add(x, offset)
                })
                .collect();
            b.compose(&components)
        }
    }
}

/// Reduces any value to a float so it feeds the result.
fn to_float(b: &mut FnBuilder, e: ExprId) -> ExprId {
    match b.ty(e) {
        Type::Float => e,
        Type::Int | Type::Bool => b.convert(e, Type::Float),
        _ => b.extract(e, 0),
    }
}

/// Every builtin at every operand type, integer and float arithmetic,
/// conversions, selects, swizzles, an `if`, nested loops and every param type.
fn everything_module() -> Module {
    let params = vec![
        param("scale", ConstValue::Float(vec![2.0])),
        param("offset", ConstValue::Float(vec![0.5, 0.25, 0.125])),
        param("count", ConstValue::Int(3)),
        param("tint", ConstValue::Float(vec![1.0, 0.5, 0.25, 1.0])),
        param("shift", ConstValue::Float(vec![0.1, 0.2])),
    ];
    let mut b = FnBuilder::entry("height", Type::Float).with_params(&params);
    let acc = b.local("acc", Type::Float);
    let zero = b.float(0.0);
    b.store(acc, zero);
    let mut salt = 0.5;
    for &builtin in Builtin::ALL {
        for ty in operand_types(builtin) {
            salt += 0.37;
            let args: Vec<ExprId> = (0..builtin.arity())
                .map(|k| operand(&mut b, ty, salt + k as f32))
                .collect();
            let value = b.call(builtin, &args);
            let value = to_float(&mut b, value);
            let current = b.load(acc);
            let sum = b.add(current, value);
            b.store(acc, sum);
        }
    }
    for op in [
        BinaryOp::Div,
        BinaryOp::Mod,
        BinaryOp::Add,
        BinaryOp::Sub,
        BinaryOp::Mul,
    ] {
        for ty in [Type::Int, Type::Float, Type::Vec3] {
            let x = operand(&mut b, ty, 1.5);
            let y = operand(&mut b, ty, -2.5);
            let r = b.binary(op, x, y);
            let r = to_float(&mut b, r);
            let current = b.load(acc);
            let sum = b.add(current, r);
            b.store(acc, sum);
        }
    }
    // Params of every type, a swizzle, a select, boolean logic.
    let scale = b.declared_param(0);
    let offset = b.declared_param(1);
    let count = b.declared_param(2);
    let tint = b.declared_param(3);
    let shift = b.declared_param(4);
    let yx = b.swizzle(offset, &[1, 0]);
    let moved = b.add(yx, shift);
    let mx = b.extract(moved, 0);
    let tw = b.extract(tint, 3);
    let u = b.u();
    let lt = b.binary(BinaryOp::Lt, u, mx);
    let not = b.not(lt);
    let both = b.binary(BinaryOp::And, lt, not);
    let either = b.binary(BinaryOp::Or, lt, both);
    let chosen = b.select(either, scale, tw);
    let current = b.load(acc);
    let sum = b.add(current, chosen);
    b.store(acc, sum);
    // if / else and nested loops with a param bound and negative ranges.
    b.if_else(
        lt,
        |b| {
            let one = b.float(1.0);
            let current = b.load(acc);
            let sum = b.add(current, one);
            b.store(acc, sum);
        },
        |b| {
            let two = b.float(2.0);
            let current = b.load(acc);
            let product = b.mul(current, two);
            b.store(acc, product);
        },
    );
    let start = b.int(-2);
    b.for_range("i", start, count, |b, i| {
        let i_value = b.load(i);
        let start = b.int(i32::MIN);
        let end = b.int(i32::MAX);
        b.for_range("j", start, end, |b, j| {
            let j_value = b.load(j);
            let prod = b.mul(i_value, j_value);
            let as_float = b.convert(prod, Type::Float);
            let tiny = b.float(1e-9);
            let scaled = b.mul(as_float, tiny);
            let current = b.load(acc);
            let sum = b.add(current, scaled);
            b.store(acc, sum);
        });
    });
    let result = b.load(acc);
    let height = b.finish(result);

    let mut g = FnBuilder::entry("height_grad", Type::Vec3).with_params(&params);
    let u = g.u();
    let v = g.v();
    let s = g.declared_param(0);
    let f = g.mul(u, s);
    let grad = g.compose(&[f, s, v]);
    let height_grad = g.finish(grad);

    let mut a = FnBuilder::entry("albedo", Type::Vec3).with_params(&params);
    let t = a.declared_param(3);
    let rgb = a.swizzle(t, &[0, 1, 2]);
    let albedo = a.finish(rgb);

    Module {
        params,
        height,
        height_grad,
        albedo: Some(albedo),
    }
}

/// `F = u * v` without params or albedo.
fn minimal_module() -> Module {
    let mut b = FnBuilder::entry("height", Type::Float);
    let u = b.u();
    let v = b.v();
    let f = b.mul(u, v);
    let height = b.finish(f);
    let mut g = FnBuilder::entry("height_grad", Type::Vec3);
    let u = g.u();
    let v = g.v();
    let f = g.mul(u, v);
    let grad = g.compose(&[f, v, u]);
    let height_grad = g.finish(grad);
    Module {
        params: Vec::new(),
        height,
        height_grad,
        albedo: None,
    }
}

/// Whether `text` calls the WGSL builtin `name`.
fn calls(text: &str, name: &str) -> bool {
    text.match_indices(&format!("{name}(")).any(|(at, _)| {
        !text[..at]
            .chars()
            .next_back()
            .is_some_and(|c| c.is_ascii_alphanumeric() || c == '_')
    })
}

#[test]
fn every_builtin_validates_and_round_trips_on_every_target() {
    let module = everything_module();
    for bake_kernel in [false, true] {
        let opts = Options {
            bake_kernel,
            source_name: "everything.bump".into(),
            ..Options::default()
        };
        let text = check_all_targets(&module, &opts);
        assert!(text.contains("fn height(uv: vec2<f32>) -> f32"), "{text}");
        assert!(text.contains("fn height_grad(uv"), "{text}");
        assert!(
            text.contains("fn bump_normal(n: vec3<f32>, dpdu: vec3<f32>, dpdv: vec3<f32>, uv"),
            "{text}"
        );
        assert!(text.contains("fn albedo(uv"), "{text}");
        assert!(
            text.contains("@group(0) @binding(0) \nvar<uniform> params: Params;"),
            "{text}"
        );
        assert!(text.contains("from everything.bump"), "{text}");
        assert_eq!(
            text.contains("@compute @workgroup_size(8, 8, 1) \nfn bake("),
            bake_kernel,
            "{text}"
        );
        // The language's semantics, not WGSL's builtins.
        for forbidden in [
            "round",
            "inverseSqrt",
            "min",
            "max",
            "clamp",
            "sign",
            "fract",
            "smoothstep",
            "saturate",
            "sin",
            "cos",
            "tan",
            "asin",
            "acos",
            "atan",
            "atan2",
        ] {
            assert!(
                !calls(&text, forbidden),
                "WGSL calls `{forbidden}`:\n{text}"
            );
        }
    }
}

#[test]
fn minimal_module_has_no_params_and_no_albedo() {
    let module = minimal_module();
    let text = check_all_targets(&module, &Options::default());
    assert!(!text.contains("Params"), "{text}");
    assert!(!text.contains("var<uniform>"), "{text}");
    assert!(!text.contains("fn albedo"), "{text}");
    assert!(text.contains("// No params."), "{text}");
    let naga_module = wgsl::to_naga(&module, &Options::default()).unwrap();
    assert_eq!(naga_module.global_variables.len(), 0);
    assert!(naga_module.entry_points.is_empty());
}

#[test]
fn prefix_and_bindings_apply_everywhere() {
    let module = everything_module();
    let opts = Options {
        prefix: "rock_".into(),
        group: 2,
        binding: 5,
        bake_kernel: true,
        source_name: "rock.bump".into(),
    };
    let text = check_all_targets(&module, &opts);
    for name in [
        "fn rock_height(",
        "fn rock_height_grad(",
        "fn rock_bump_normal(",
        "fn rock_albedo(",
        "fn rock_bake(",
        "struct rock_Params",
        "var<uniform> rock_params: rock_Params",
        "@group(2) @binding(5)",
        "@group(2) @binding(6) \nvar<uniform> rock_bake_config: rock_BakeConfig",
        "@group(2) @binding(7) \nvar<storage, read_write> rock_bake_heights: array<f32>",
        "@group(2) @binding(8) \nvar<storage, read_write> rock_bake_normals: array<u32>",
    ] {
        assert!(text.contains(name), "missing `{name}`:\n{text}");
    }
    let bindings = wgsl::bake_bindings(&opts).unwrap();
    assert_eq!(
        (
            bindings.group,
            bindings.config,
            bindings.heights,
            bindings.normals
        ),
        (2, 6, 7, 8)
    );
}

/// `module`'s WGSL and the members and size of its `Params` struct as naga
/// parses the text back.
fn wgsl_params_struct(module: &Module) -> (String, Vec<naga::StructMember>, u32) {
    let text =
        String::from_utf8(wgsl::write(module, Target::Wgsl, &Options::default()).unwrap()).unwrap();
    let reparsed = naga::front::wgsl::parse_str(&text).unwrap();
    let (_, ty) = reparsed
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some("Params"))
        .expect("Params struct");
    let naga::TypeInner::Struct { members, span } = &ty.inner else {
        panic!("Params is no struct");
    };
    (text, members.clone(), *span)
}

#[test]
fn params_layout_matches_naga_wgsl_layout() {
    let params: Vec<Param> = vec![
        param("a", ConstValue::Float(vec![1.0])),
        param("b", ConstValue::Float(vec![1.0, 2.0, 3.0])),
        param("c", ConstValue::Float(vec![1.0])),
        param("d", ConstValue::Float(vec![1.0, 2.0])),
        param("e", ConstValue::Int(7)),
        param("f", ConstValue::Float(vec![1.0, 2.0, 3.0, 4.0])),
        param("g", ConstValue::Float(vec![1.0, 2.0])),
    ];
    let layout = wgsl::params_layout(&params);
    assert_eq!(layout.offsets, vec![0, 16, 28, 32, 40, 48, 64]);
    assert_eq!(layout.size, 80);

    let mut module = minimal_module();
    module.params = params.clone();
    let (text, members, span) = wgsl_params_struct(&module);
    let offsets: Vec<u32> = members.iter().map(|m| m.offset).collect();
    assert_eq!(offsets, layout.offsets, "{text}");
    assert_eq!(span, layout.size);

    let mut values = wrinkle_compiler::ir::ParamValues::defaults(&module);
    values.values[4] = ConstValue::Int(-2);
    let bytes = wgsl::pack_params(&params, &values).unwrap();
    assert_eq!(bytes.len(), 80);
    assert_eq!(&bytes[16..20], &1.0f32.to_le_bytes());
    assert_eq!(&bytes[24..28], &3.0f32.to_le_bytes());
    assert_eq!(&bytes[40..44], &(-2i32).to_le_bytes());
    assert_eq!(&bytes[76..80], &[0; 4], "padding is zero");
    values.values[0] = ConstValue::Int(1);
    assert!(matches!(
        wgsl::pack_params(&params, &values),
        Err(WgslError::InvalidOption { .. })
    ));
}

/// naga's namer renames some struct members (`loop` → `loop_`, `__x` →
/// `_x`, which then pushes the param `_x` to `_x_1`); the header names the
/// WGSL field of each param, checked here against the struct naga parses
/// back, member by member at the header's byte offsets.
#[test]
fn the_header_names_each_params_wgsl_field() {
    let names = ["__x", "_x", "loop", "f32", "params", "x_1", "x", "amp"];
    let mut module = minimal_module();
    module.params = names
        .iter()
        .map(|name| param(name, ConstValue::Float(vec![1.0])))
        .collect();
    let (text, members, _) = wgsl_params_struct(&module);
    let mut renamed = 0;
    for name in names {
        let line = text
            .lines()
            .find(|l| l.starts_with(&format!("//   {name}: float at byte ")))
            .unwrap_or_else(|| panic!("no header line for {name}:\n{text}"));
        let offset: u32 = line["//   ".len() + name.len() + ": float at byte ".len()..]
            .split(|c: char| !c.is_ascii_digit())
            .next()
            .unwrap()
            .parse()
            .unwrap();
        let field = match line.split_once("(WGSL field `") {
            Some((_, rest)) => {
                renamed += 1;
                rest.split('`').next().unwrap().to_string()
            }
            None => name.to_string(),
        };
        let member = members.iter().find(|m| m.offset == offset).unwrap();
        assert_eq!(
            member.name.as_deref(),
            Some(field.as_str()),
            "{name}:\n{text}"
        );
    }
    assert!(
        renamed >= 4,
        "naga renamed fewer fields than expected:\n{text}"
    );
    // Other targets name their own fields; the header claims nothing there.
    let glsl = String::from_utf8(wgsl::write(&module, Target::Glsl, &Options::default()).unwrap())
        .unwrap();
    assert!(!glsl.contains("WGSL field"), "{glsl}");
}

/// WGSL allows 127 nested blocks in a function; a program nesting deeper
/// (legal in the language, whose limit is 256, and for the CPU back ends)
/// is an error naming the limit, not a module naga's own parser refuses.
#[test]
fn nesting_past_wgsl_limit_is_an_error_not_an_unparsable_module() {
    // Two functions of `half` nested `if`s each, one inlined into the other.
    let source = |half: usize| {
        let (open, close) = ("if u < 1000.0 { ".repeat(half), "} ".repeat(half));
        format!(
            "fn g(u: float) -> float {{ var y = 0.0; {open} y = u; {close} return y; }}\n\
             fn height(u: float, v: float) -> float {{ var x = 0.0; {open} x = g(u); {close} return x; }}"
        )
    };
    let shallow = wrinkle_compiler::compile(&source(50), "ok.bump").unwrap();
    let text = wgsl::write_wgsl(&shallow.module, &Options::default()).unwrap();
    naga::front::wgsl::parse_str(&text).unwrap();
    let deep = wrinkle_compiler::compile(&source(70), "deep.bump").unwrap();
    let err = wgsl::write(&deep.module, Target::Wgsl, &Options::default()).unwrap_err();
    assert!(matches!(err, WgslError::Unsupported { .. }), "{err}");
    assert!(err.to_string().contains("past the 127"), "{err}");
}

#[test]
fn locals_cannot_take_exported_names() {
    let mut module = minimal_module();
    let mut b = FnBuilder::entry("height", Type::Float);
    let mut last = b.float(0.0);
    for name in ["height_grad", "bump_normal__", "params", "height", "Params"] {
        let local = b.local(name, Type::Float);
        let u = b.u();
        b.store(local, u);
        let value = b.load(local);
        last = b.add(last, value);
    }
    let named = b.named(last, "height_grad");
    module.height = b.finish(named);
    module.params = vec![param("k", ConstValue::Float(vec![1.0]))];
    let text = check_all_targets(&module, &Options::default());
    for exported in [
        "fn height(uv",
        "fn height_grad(uv",
        "fn bump_normal(n",
        "var<uniform> params: Params",
    ] {
        assert!(text.contains(exported), "missing `{exported}`:\n{text}");
    }
}

#[test]
fn names_of_let_bindings_reach_the_wgsl() {
    let mut module = minimal_module();
    let mut b = FnBuilder::entry("height", Type::Float);
    let u = b.u();
    let v = b.v();
    let ripple = b.mul(u, v);
    let ripple = b.named(ripple, "ripple");
    let sin = b.call(Builtin::Sin, &[ripple]);
    let result = b.add(sin, ripple);
    module.height = b.finish(result);
    let text = check_all_targets(&module, &Options::default());
    assert!(text.contains("let ripple = "), "{text}");
}

#[test]
fn bad_options_are_errors() {
    let module = minimal_module();
    for prefix in ["9lives", "a-b", "x__y", "é"] {
        let opts = Options {
            prefix: prefix.into(),
            ..Options::default()
        };
        assert!(
            matches!(
                wgsl::to_naga(&module, &opts),
                Err(WgslError::InvalidOption { .. })
            ),
            "prefix {prefix:?}"
        );
    }
    let opts = Options {
        binding: u32::MAX - 1,
        bake_kernel: true,
        ..Options::default()
    };
    assert!(matches!(
        wgsl::to_naga(&module, &opts),
        Err(WgslError::InvalidOption { .. })
    ));
    // GLSL and SPIR-V always carry the kernel, so they need the bindings too.
    let opts = Options {
        binding: u32::MAX,
        ..Options::default()
    };
    assert!(wgsl::write(&module, Target::Wgsl, &opts).is_ok());
    assert!(wgsl::write(&module, Target::Spv, &opts).is_err());
}

#[test]
fn malformed_ir_is_an_error_not_a_panic() {
    let good = minimal_module();

    // An operand used before its Eval.
    let mut module = good.clone();
    module.height.body.reverse();
    assert!(matches!(
        wgsl::to_naga(&module, &Options::default()),
        Err(WgslError::MalformedIr { .. })
    ));

    // A dangling expression id.
    let mut module = good.clone();
    module.height.result = ExprId(999);
    assert!(wgsl::to_naga(&module, &Options::default()).is_err());

    // Wrong entry point types.
    let mut module = good.clone();
    module.height_grad.ret_ty = Type::Float;
    assert!(wgsl::to_naga(&module, &Options::default()).is_err());
    let mut module = good.clone();
    module.height.args.pop();
    assert!(matches!(
        wgsl::to_naga(&module, &Options::default()),
        Err(WgslError::Unsupported { .. })
    ));

    // Ill-typed IR gets past lowering but not naga's validator.
    let mut module = good.clone();
    let u = module.height.exprs[0].clone();
    module.height.exprs.push(u);
    let bad = ExprId(module.height.exprs.len() as u32);
    module.height.exprs.push(wrinkle_compiler::ir::Expr {
        kind: ExprKind::Binary(BinaryOp::Add, ExprId(0), ExprId(bad.0 + 1)),
        ty: Type::Float,
        span: Default::default(),
        name: None,
    });
    module.height.exprs.push(wrinkle_compiler::ir::Expr {
        kind: ExprKind::Literal(wrinkle_compiler::ir::Literal::Int(1)),
        ty: Type::Int,
        span: Default::default(),
        name: None,
    });
    module
        .height
        .body
        .push(wrinkle_compiler::ir::Stmt::Eval(ExprId(bad.0 + 1)));
    module
        .height
        .body
        .push(wrinkle_compiler::ir::Stmt::Eval(bad));
    module.height.result = bad;
    let error = wgsl::write(&module, Target::Wgsl, &Options::default()).unwrap_err();
    assert!(matches!(error, WgslError::Validation { .. }), "{error}");

    // Evaluating an expression twice.
    let mut module = good;
    let first = module.height.body[0].clone();
    module.height.body.push(first);
    assert!(matches!(
        wgsl::to_naga(&module, &Options::default()),
        Err(WgslError::MalformedIr { .. })
    ));
}

#[test]
fn targets_have_names() {
    for target in Target::ALL {
        assert_eq!(Target::from_name(target.name()), Some(target));
    }
    assert_eq!(Target::from_name("dxil"), None);
}

/// SPEC §8: a 50,000-term flat expression must not overflow the stack, in
/// the lowering or in any of naga's writers (which recurse into operands
/// used once). The test thread's small stack makes an overflow show.
#[test]
fn long_flat_expressions_do_not_overflow_the_stack() {
    let mut module = minimal_module();
    let mut b = FnBuilder::entry("height", Type::Float);
    let u = b.u();
    let mut sum = b.v();
    for k in 0..50_000 {
        let term = if k % 2 == 0 {
            u
        } else {
            b.float(k as f32 * 1e-6)
        };
        sum = b.add(sum, term);
    }
    module.height = b.finish(sum);
    let text = check_all_targets(&module, &Options::default());
    assert!(text.contains("let chain"), "deep chains are broken up");
}

/// Builtins whose WGSL lowering combines two constant operands on their own
/// (`mix` and `smoothstep`: `y - x`; `fma`: `x * y`) must not leave a
/// constant subexpression that overflows to infinity: WGSL would reject it.
#[test]
fn constant_operand_pairs_that_overflow_are_computed_at_run_time() {
    let source = "fn height(u: float, v: float) -> float {
        return smoothstep(-3.0e38, 3.0e38, u) + mix(-3.0e38, 3.0e38, v)
            + fma(1.0e30, 1.0e30, u) + mix(vec2(1.0, -3.0e38), vec2(2.0, 3.0e38), u).x
            // smoothstep's `x - e0` with a varying e1 (found by an audit).
            + smoothstep(-1.0e38, u, 3.0e38) + smoothstep(3.0e38, v, -3.0e38);
    }";
    let module = wrinkle_compiler::compile(source, "overflow.bump")
        .unwrap_or_else(|e| panic!("{}", e.render()))
        .module;
    let text = check_all_targets(&module, &Options::default());
    assert!(text.contains("opaque"), "{text}");
}
