//! What both test files of the example need: a runtime dir for Mesa's
//! Vulkan loader, and the rule for skipping when there is no adapter.

use wgpu_sphere::{RenderError, private_runtime_dir};

pub fn set_runtime_dir() {
    if let Some(dir) = private_runtime_dir() {
        // SAFETY: every test sets the same value before wgpu starts
        // threads that read it.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
    }
}

/// Reports `test` as skipped for want of an adapter; fails instead under
/// `CI=true` or for any other error.
pub fn skip(test: &str, error: &RenderError) {
    let message = format!("{test}: {error}");
    assert!(
        std::env::var("CI").as_deref() != Ok("true") && matches!(error, RenderError::NoAdapter(_)),
        "{message}"
    );
    eprintln!("{message}: skipped");
}
