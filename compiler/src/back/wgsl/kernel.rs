//! The functions the back end adds around the lowered entry points:
//! the hash permutation, Blinn's `bump_normal`, and the `bake` compute kernel.

use naga::{
    AddressSpace, ArraySize, Binding, BuiltIn, EntryPoint, Expression, FunctionArgument,
    GlobalVariable, Handle, ResourceBinding, ScalarKind, ShaderStage, Span, Statement,
    StorageAccess, StructMember, Type, TypeInner,
};

use super::WgslError;
use super::builder::{FnBuilder, Types};

fn argument(name: &str, ty: Handle<Type>) -> FunctionArgument {
    FunctionArgument {
        name: Some(name.into()),
        ty,
        binding: None,
    }
}

/// `fn hash_permute(state: u32) -> u32`: `crate::numeric::hash_permute` in
/// u32 ops, which wrap in every target like Rust's `wrapping_*`.
pub(super) fn hash_permute(types: &Types, name: String) -> Result<naga::Function, WgslError> {
    use naga::BinaryOperator as Bo;
    let mut b = FnBuilder::new(
        types,
        name,
        vec![argument("state", types.u32)],
        Some(types.u32),
    );
    let s = b.append(Expression::FunctionArgument(0));
    let shift_16 = b.u32(16);
    let shift_15 = b.u32(15);
    let s_shifted = b.binary(Bo::ShiftRight, s, shift_16);
    let s_mixed = b.binary(Bo::ExclusiveOr, s, s_shifted);
    let first = b.u32(0x7feb_352d);
    let w = b.mul(s_mixed, first);
    b.name(w, "w");
    let w_shifted = b.binary(Bo::ShiftRight, w, shift_15);
    let w_mixed = b.binary(Bo::ExclusiveOr, w, w_shifted);
    let second = b.u32(0x846c_a68b);
    let w2 = b.mul(w_mixed, second);
    b.name(w2, "w2");
    let w2_shifted = b.binary(Bo::ShiftRight, w2, shift_16);
    let result = b.binary(Bo::ExclusiveOr, w2, w2_shifted);
    b.statement(Statement::Return {
        value: Some(result),
    });
    b.finish()
}

/// `fn bump_normal(n, dpdu, dpdv: vec3<f32>, uv: vec2<f32>) -> vec3<f32>`,
/// Blinn's perturbed normal:
/// `N = normalize(n) * length(cross(dpdu, dpdv))`,
/// `N' = N - F_v * cross(nn, dpdu) + F_u * cross(nn, dpdv)`, `normalize(N')`.
pub(super) fn bump_normal(
    types: &Types,
    name: String,
    height_grad: Handle<naga::Function>,
) -> Result<naga::Function, WgslError> {
    let arguments = vec![
        argument("n", types.vec3),
        argument("dpdu", types.vec3),
        argument("dpdv", types.vec3),
        argument("uv", types.vec2),
    ];
    let mut b = FnBuilder::new(types, name, arguments, Some(types.vec3));
    let n = b.append(Expression::FunctionArgument(0));
    let dpdu = b.append(Expression::FunctionArgument(1));
    let dpdv = b.append(Expression::FunctionArgument(2));
    let uv = b.append(Expression::FunctionArgument(3));
    let grad = b
        .call(height_grad, vec![uv], true)
        .ok_or_else(|| WgslError::Internal {
            message: "height_grad call without a result".into(),
        })?;
    let f_u = b.index(grad, 1);
    b.name(f_u, "f_u");
    let f_v = b.index(grad, 2);
    b.name(f_v, "f_v");
    let unit_n = b.normalize(n, 3);
    b.name(unit_n, "nn");
    let tangent_cross = b.cross(dpdu, dpdv)?;
    let area = b.length(tangent_cross, 3);
    let areas = b.splat(area, 3);
    let surface_normal = b.mul(unit_n, areas);
    let across_u = b.cross(unit_n, dpdu)?;
    let across_v = b.cross(unit_n, dpdv)?;
    let f_vs = b.splat(f_v, 3);
    let f_us = b.splat(f_u, 3);
    let v_term = b.mul(f_vs, across_u);
    let u_term = b.mul(f_us, across_v);
    let partial = b.sub(surface_normal, v_term);
    let perturbed = b.add(partial, u_term);
    b.name(perturbed, "perturbed");
    let result = b.normalize(perturbed, 3);
    b.statement(Statement::Return {
        value: Some(result),
    });
    b.finish()
}

/// Where the bake kernel's resources live (all in the params' group).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BakeBindings {
    pub group: u32,
    /// `var<uniform> bake_config: BakeConfig` (16 bytes:
    /// `width: u32, height: u32, scale: f32, convention: u32`).
    pub config: u32,
    /// `var<storage, read_write> bake_heights: array<f32>`, `W*H` entries.
    pub heights: u32,
    /// `var<storage, read_write> bake_normals: array<u32>`, `W*H` RGBA8
    /// pixels (red in the low byte, so the bytes read R, G, B, A).
    pub normals: u32,
}

/// The bytes of the bake kernel's config uniform:
/// `width: u32, height: u32, scale: f32, convention: u32` (0 OpenGL, 1 DirectX).
pub fn bake_config_bytes(width: u32, height: u32, scale: f32, directx: bool) -> [u8; 16] {
    let mut bytes = [0u8; 16];
    let words = [width, height, scale.to_bits(), u32::from(directx)];
    for (chunk, word) in bytes.chunks_exact_mut(4).zip(words) {
        chunk.copy_from_slice(&word.to_le_bytes());
    }
    bytes
}

/// The bake kernel's workgroup size; dispatch `ceil(W/8) x ceil(H/8) x 1`.
pub const BAKE_WORKGROUP_SIZE: [u32; 3] = [8, 8, 1];

/// The bake kernel's names, prefixed.
pub(super) struct BakeNames {
    pub entry_point: String,
    pub config_type: String,
    pub config: String,
    pub heights: String,
    pub normals: String,
}

/// Adds the `bake` compute entry point: pixel (i, j) of a W×H grid samples
/// `u = (i + 0.5) / W`, `v = ((H - j) - 0.5) / H` (= `1 - (j + 0.5) / H`,
/// rounded once) and writes `F` to
/// `heights[j*W + i]` and the tangent-space normal
/// `normalize(-F_u, -F_v, S)` (green flipped when `convention != 0`,
/// DirectX), encoded `round(clamp(0.5*n + 0.5, 0, 1) * 255)`, to
/// `normals[j*W + i]`.
pub(super) fn add_bake_kernel(
    module: &mut naga::Module,
    types: &Types,
    names: BakeNames,
    bindings: BakeBindings,
    height_grad: Handle<naga::Function>,
) -> Result<(), WgslError> {
    let member = |name: &str, ty, offset| StructMember {
        name: Some(name.into()),
        ty,
        binding: None,
        offset,
    };
    let config_type = module.types.insert(
        Type {
            name: Some(names.config_type),
            inner: TypeInner::Struct {
                members: vec![
                    member("width", types.u32, 0),
                    member("height", types.u32, 4),
                    member("scale", types.f32, 8),
                    member("convention", types.u32, 12),
                ],
                span: 16,
            },
        },
        Span::UNDEFINED,
    );
    let float_array = module.types.insert(
        Type {
            name: None,
            inner: TypeInner::Array {
                base: types.f32,
                size: ArraySize::Dynamic,
                stride: 4,
            },
        },
        Span::UNDEFINED,
    );
    let uint_array = module.types.insert(
        Type {
            name: None,
            inner: TypeInner::Array {
                base: types.u32,
                size: ArraySize::Dynamic,
                stride: 4,
            },
        },
        Span::UNDEFINED,
    );
    let mut global = |name: String, space, binding, ty| {
        module.global_variables.append(
            GlobalVariable {
                name: Some(name),
                space,
                binding: Some(ResourceBinding {
                    group: bindings.group,
                    binding,
                }),
                ty,
                init: None,
                memory_decorations: naga::MemoryDecorations::empty(),
            },
            Span::UNDEFINED,
        )
    };
    let writable = AddressSpace::Storage {
        access: StorageAccess::LOAD | StorageAccess::STORE,
    };
    let config = global(
        names.config,
        AddressSpace::Uniform,
        bindings.config,
        config_type,
    );
    let heights = global(names.heights, writable, bindings.heights, float_array);
    let normals = global(names.normals, writable, bindings.normals, uint_array);

    let arguments = vec![FunctionArgument {
        name: Some("id".into()),
        ty: types.uvec3,
        binding: Some(Binding::BuiltIn(BuiltIn::GlobalInvocationId)),
    }];
    let mut b = FnBuilder::new(types, names.entry_point.clone(), arguments, None);
    let id = b.append(Expression::FunctionArgument(0));
    let config = b.append(Expression::GlobalVariable(config));
    let heights = b.append(Expression::GlobalVariable(heights));
    let normals = b.append(Expression::GlobalVariable(normals));
    let field = |b: &mut FnBuilder, index, name: &str| {
        let pointer = b.index(config, index);
        let value = b.load(pointer);
        b.name(value, name);
        value
    };
    let width = field(&mut b, 0, "width");
    let height = field(&mut b, 1, "height");
    let scale = field(&mut b, 2, "scale");
    let convention = field(&mut b, 3, "convention");
    let i = b.index(id, 0);
    let j = b.index(id, 1);
    let beyond_width = b.ge(i, width);
    let beyond_height = b.ge(j, height);
    let outside = b.or(beyond_width, beyond_height, 1);
    b.begin_block();
    b.statement(Statement::Return { value: None });
    let exit = b.end_block()?;
    b.statement(Statement::If {
        condition: outside,
        accept: exit,
        reject: naga::Block::new(),
    });

    let row_start = b.mul(j, width);
    let pixel = b.add(row_start, i);
    b.name(pixel, "pixel");
    let half = b.f32(0.5);
    let i_float = b.convert(i, ScalarKind::Float);
    let i_centre = b.add(i_float, half);
    let width_float = b.convert(width, ScalarKind::Float);
    let u = b.div(i_centre, width_float);
    // v = ((H - j) - 0.5) / H: one correctly rounded division, as on the
    // CPU (`1 - (j + 0.5)/H` rounds twice).
    let rows_below = b.binary(naga::BinaryOperator::Subtract, height, j);
    let rows_float = b.convert(rows_below, ScalarKind::Float);
    let v_centre = b.sub(rows_float, half);
    let height_float = b.convert(height, ScalarKind::Float);
    let v = b.div(v_centre, height_float);
    let uv = b.compose(types.vec2, vec![u, v]);
    b.name(uv, "uv");
    let grad = b
        .call(height_grad, vec![uv], true)
        .ok_or_else(|| WgslError::Internal {
            message: "height_grad call without a result".into(),
        })?;

    let f = b.index(grad, 0);
    let height_slot = b.append(Expression::Access {
        base: heights,
        index: pixel,
    });
    b.store(height_slot, f);

    let f_u = b.index(grad, 1);
    let f_v = b.index(grad, 2);
    // As the CPU encoder does in f64: a non-finite gradient bakes flat
    // (tested on the bits, since WGSL may assume floats are finite), and
    // the vector is divided by its largest component before normalizing,
    // so gradients past 1e19 (whose squares overflow f32) or tiny ones
    // with a tiny scale keep their direction.
    let u_non_finite = b.is_non_finite(f_u, 1);
    let v_non_finite = b.is_non_finite(f_v, 1);
    let nonfinite = b.or(u_non_finite, v_non_finite, 1);
    let abs_u = b.math1(naga::MathFunction::Abs, f_u);
    let abs_v = b.math1(naga::MathFunction::Abs, f_v);
    // The language's max (compare and select), not WGSL's: the module calls
    // none of the builtins whose NaN rules differ from the language's.
    let largest_uv = b.max(abs_u, abs_v);
    let largest = b.max(largest_uv, scale);
    let minus_f_u = b.neg(f_u);
    let minus_f_v = b.neg(f_v);
    let raw_normal = b.compose(types.vec3, vec![minus_f_u, minus_f_v, scale]);
    let largest_3 = b.splat(largest, 3);
    let balanced = b.div(raw_normal, largest_3);
    let unit_normal = b.normalize(balanced, 3);
    let zero_f = b.f32(0.0);
    let one_f = b.f32(1.0);
    let flat = b.compose(types.vec3, vec![zero_f, zero_f, one_f]);
    let normal = b.select(nonfinite, flat, unit_normal);
    b.name(normal, "normal");
    let normal_x = b.index(normal, 0);
    let normal_y = b.index(normal, 1);
    let normal_z = b.index(normal, 2);
    let flipped_y = b.neg(normal_y);
    let zero_u = b.u32(0);
    let directx = b.ne(convention, zero_u);
    let green = b.select(directx, flipped_y, normal_y);
    let oriented = b.compose(types.vec3, vec![normal_x, green, normal_z]);
    let halves = b.f32s(0.5, 3);
    let scaled = b.mul(oriented, halves);
    let encoded = b.add(scaled, halves);
    let unit = b.saturate(encoded, 3);
    let full_scale = b.f32s(255.0, 3);
    let levels = b.mul(unit, full_scale);
    let rounded = b.round_half_away(levels, 3);
    let channels = b.convert(rounded, ScalarKind::Uint);
    let red = b.index(channels, 0);
    let green = b.index(channels, 1);
    let blue = b.index(channels, 2);
    let shift_8 = b.u32(8);
    let shift_16 = b.u32(16);
    let opaque = b.u32(0xff00_0000);
    let green_shifted = b.binary(naga::BinaryOperator::ShiftLeft, green, shift_8);
    let blue_shifted = b.binary(naga::BinaryOperator::ShiftLeft, blue, shift_16);
    let red_green = b.bit_or(red, green_shifted);
    let rgb = b.bit_or(red_green, blue_shifted);
    let rgba = b.bit_or(rgb, opaque);
    let normal_slot = b.append(Expression::Access {
        base: normals,
        index: pixel,
    });
    b.store(normal_slot, rgba);
    b.statement(Statement::Return { value: None });
    let function = b.finish()?;

    module.entry_points.push(EntryPoint {
        name: names.entry_point,
        stage: ShaderStage::Compute,
        early_depth_test: None,
        workgroup_size: BAKE_WORKGROUP_SIZE,
        workgroup_size_overrides: None,
        function,
        mesh_info: None,
        task_payload: None,
        incoming_ray_payload: None,
    });
    Ok(())
}
