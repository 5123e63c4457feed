//! Tests of forward-mode differentiation.
