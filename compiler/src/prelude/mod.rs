//! The standard prelude: noise and pattern functions written in `.bump`.
//!
//! These files are compiled with every program, so their derivatives come
//! from the same autodiff as user code. A user function with the same
//! signature shadows a prelude function everywhere, the prelude included.

/// `(file name, source)` of every prelude file, in a fixed order.
pub const FILES: &[(&str, &str)] = &[
    ("<prelude>/noise.bump", include_str!("noise.bump")),
    ("<prelude>/worley.bump", include_str!("worley.bump")),
    ("<prelude>/fractal.bump", include_str!("fractal.bump")),
    ("<prelude>/pattern.bump", include_str!("pattern.bump")),
];
