//! Wrinkle runtime.
