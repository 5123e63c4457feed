//! The byte layout of the `Params` uniform struct, after WGSL's uniform
//! layout rules (f32/i32: size 4 align 4; vec2: 8/8; vec3: 12/16; vec4: 16/16;
//! struct size rounded up to the largest member alignment), and packing
//! param values into it for hosts.

use super::WgslError;
use crate::ir::{ConstValue, Param, ParamValues, Type};

/// Where each param lives in the uniform buffer.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParamsLayout {
    /// Byte offset of each param, in declaration order.
    pub offsets: Vec<u32>,
    /// Struct size in bytes: the uniform buffer's minimum binding size.
    pub size: u32,
    /// Struct alignment in bytes.
    pub align: u32,
}

/// WGSL size and alignment of a param's type in the uniform address space.
/// Bools are not host-shareable: they are stored as a `u32` 0/1.
pub(super) fn size_align(ty: Type) -> (u32, u32) {
    match ty {
        Type::Bool | Type::Int | Type::Float => (4, 4),
        Type::Vec2 => (8, 8),
        Type::Vec3 => (12, 16),
        Type::Vec4 => (16, 16),
    }
}

fn round_up(value: u32, align: u32) -> u32 {
    value.div_ceil(align) * align
}

/// The layout of the `Params` struct for `params` (empty: size 0).
pub fn params_layout(params: &[Param]) -> ParamsLayout {
    let mut offsets = Vec::with_capacity(params.len());
    let mut end = 0u32;
    let mut align = 4u32;
    for param in params {
        let (size, member_align) = size_align(param.ty);
        let offset = round_up(end, member_align);
        offsets.push(offset);
        end = offset + size;
        align = align.max(member_align);
    }
    let size = if params.is_empty() {
        0
    } else {
        round_up(end, align)
    };
    ParamsLayout {
        offsets,
        size,
        align,
    }
}

/// Packs param values into the bytes of the `Params` uniform (little
/// endian, padding zeroed). Each value must have its param's type.
pub fn pack_params(params: &[Param], values: &ParamValues) -> Result<Vec<u8>, WgslError> {
    if params.len() != values.values.len() {
        return Err(WgslError::InvalidOption {
            message: format!(
                "{} param value(s) for {} param(s)",
                values.values.len(),
                params.len()
            ),
        });
    }
    let layout = params_layout(params);
    let mut bytes = vec![0u8; layout.size as usize];
    for ((param, value), &offset) in params.iter().zip(&values.values).zip(&layout.offsets) {
        if value.ty() != param.ty {
            return Err(WgslError::InvalidOption {
                message: format!(
                    "param `{}` is a {}, not a {}",
                    param.name,
                    param.ty,
                    value.ty()
                ),
            });
        }
        let words: Vec<u32> = match value {
            ConstValue::Bool(b) => vec![u32::from(*b)],
            ConstValue::Int(i) => vec![*i as u32],
            ConstValue::Float(components) => components.iter().map(|x| x.to_bits()).collect(),
        };
        for (k, word) in words.iter().enumerate() {
            let at = offset as usize + 4 * k;
            if let Some(slot) = bytes.get_mut(at..at + 4) {
                slot.copy_from_slice(&word.to_le_bytes());
            }
        }
    }
    Ok(bytes)
}
