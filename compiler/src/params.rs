//! Setting params from text (`--param NAME=VALUE`), with checks and messages.

use crate::ir::{ConstValue, Module, Param, ParamValues, Type};
use std::fmt;

/// Why a `NAME=VALUE` assignment was refused; `Display` is the message.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamError {
    Syntax(String),
    Unknown {
        name: String,
        valid: String,
    },
    BadValue {
        name: String,
        ty: Type,
        value: String,
    },
    NotFinite {
        name: String,
        value: String,
    },
    OutOfRange {
        name: String,
        value: String,
        lo: f64,
        hi: f64,
    },
    /// The values were made for a shader with a different number of params.
    ForeignValues {
        params: usize,
        values: usize,
    },
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamError::Syntax(s) => write!(f, "`--param {s}`: expected NAME=VALUE"),
            ParamError::Unknown { name, valid } => {
                write!(f, "unknown param `{name}`; {valid}")
            }
            ParamError::BadValue { name, ty, value } => {
                let form = match ty {
                    Type::Int => "an integer such as 3".to_string(),
                    Type::Float => "a number such as 0.5".to_string(),
                    t => format!(
                        "{} comma-separated numbers such as {}",
                        t.width(),
                        vec!["0.5"; t.width()].join(",")
                    ),
                };
                write!(f, "param `{name}` is `{ty}`: `{value}` is not {form}")
            }
            ParamError::NotFinite { name, value } => {
                write!(f, "param `{name}`: `{value}` is not a finite number")
            }
            ParamError::OutOfRange {
                name,
                value,
                lo,
                hi,
            } => {
                write!(
                    f,
                    "param `{name}`: {value} is outside its range {}..{}",
                    format_bound(*lo),
                    format_bound(*hi)
                )
            }
            ParamError::ForeignValues { params, values } => write!(
                f,
                "{values} param value(s) for a shader with {params} param(s): \
                 start from this shader's defaults"
            ),
        }
    }
}

impl std::error::Error for ParamError {}

/// A range bound as the source wrote it: bounds are f32 (or i32) values
/// held in an f64, so `0.1` is shown as `0.1`, not `0.10000000149011612`.
pub fn format_bound(x: f64) -> String {
    if x.fract() == 0.0 && x.abs() < 9.0e15 {
        format!("{}", x as i64)
    } else {
        format!("{}", x as f32)
    }
}

/// "valid params: freq: float = 40 in 1..200, amp: float = 0.01".
pub fn describe_params(params: &[Param]) -> String {
    if params.is_empty() {
        return "this shader has no params".to_string();
    }
    let list: Vec<String> = params
        .iter()
        .map(|p| {
            let default = match &p.default {
                ConstValue::Bool(b) => b.to_string(),
                ConstValue::Int(i) => i.to_string(),
                ConstValue::Float(c) => c
                    .iter()
                    .map(|x| x.to_string())
                    .collect::<Vec<_>>()
                    .join(","),
            };
            match p.range {
                Some((lo, hi)) => format!(
                    "{}: {} = {default} in {}..{}",
                    p.name,
                    p.ty,
                    format_bound(lo),
                    format_bound(hi)
                ),
                None => format!("{}: {} = {default}", p.name, p.ty),
            }
        })
        .collect();
    format!("valid params: {}", list.join(", "))
}

/// Parses `text` as a value of param `p`, checking finiteness and range.
pub fn parse_value(p: &Param, text: &str) -> Result<ConstValue, ParamError> {
    let bad = || ParamError::BadValue {
        name: p.name.clone(),
        ty: p.ty,
        value: text.to_string(),
    };
    let check_range = |x: f64| -> Result<(), ParamError> {
        match p.range {
            Some((lo, hi)) if !(lo..=hi).contains(&x) => Err(ParamError::OutOfRange {
                name: p.name.clone(),
                value: text.to_string(),
                lo,
                hi,
            }),
            _ => Ok(()),
        }
    };
    match p.ty {
        Type::Int => {
            let v: i32 = text.trim().parse().map_err(|_| bad())?;
            check_range(f64::from(v))?;
            Ok(ConstValue::Int(v))
        }
        Type::Bool => match text.trim() {
            "true" => Ok(ConstValue::Bool(true)),
            "false" => Ok(ConstValue::Bool(false)),
            _ => Err(bad()),
        },
        ty => {
            let parts: Vec<&str> = text.split(',').map(str::trim).collect();
            let mut comps = Vec::with_capacity(ty.width());
            for part in &parts {
                let x: f32 = part.parse().map_err(|_| bad())?;
                if !x.is_finite() {
                    return Err(ParamError::NotFinite {
                        name: p.name.clone(),
                        value: text.to_string(),
                    });
                }
                comps.push(x);
            }
            // One number for a vector param splats it.
            if comps.len() == 1 && ty.width() > 1 {
                comps = vec![comps.first().copied().unwrap_or(0.0); ty.width()];
            }
            if comps.len() != ty.width() {
                return Err(bad());
            }
            for &x in &comps {
                check_range(f64::from(x))?;
            }
            Ok(ConstValue::Float(comps))
        }
    }
}

/// Applies `NAME=VALUE` to `values` (starting from the module's defaults).
pub fn apply_assignment(
    module: &Module,
    values: &mut ParamValues,
    assignment: &str,
) -> Result<(), ParamError> {
    let Some((name, value)) = assignment.split_once('=') else {
        return Err(ParamError::Syntax(assignment.to_string()));
    };
    let name = name.trim();
    let Some(index) = module.params.iter().position(|p| p.name == name) else {
        return Err(ParamError::Unknown {
            name: name.to_string(),
            valid: describe_params(&module.params),
        });
    };
    let Some(p) = module.params.get(index) else {
        return Err(ParamError::Syntax(assignment.to_string()));
    };
    let v = parse_value(p, value)?;
    if let Some(slot) = values.values.get_mut(index) {
        *slot = v;
    }
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn range_bounds_are_shown_as_written() {
        assert_eq!(format_bound(f64::from(0.1f32)), "0.1");
        assert_eq!(format_bound(f64::from(0.7f32)), "0.7");
        assert_eq!(format_bound(200.0), "200");
        assert_eq!(format_bound(-2147483648.0), "-2147483648");
        assert_eq!(format_bound(f64::from(1e20f32)), "100000000000000000000");
        let compiled = crate::compile(
            "param amp: float = 0.3 in 0.1..0.7;\n\
             fn height(u: float, v: float) -> float { return amp * u; }",
            "p.bump",
        )
        .unwrap();
        let mut values = ParamValues::defaults(&compiled.module);
        let err = apply_assignment(&compiled.module, &mut values, "amp=0.8").unwrap_err();
        assert_eq!(
            err.to_string(),
            "param `amp`: 0.8 is outside its range 0.1..0.7"
        );
        assert!(describe_params(&compiled.module.params).contains("amp: float = 0.3 in 0.1..0.7"));
    }
}
