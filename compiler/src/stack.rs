//! Threads with a stack sized for the deepest program the limits allow.
//!
//! The stages after inlining (the passes, the interpreter, both back ends,
//! naga's validator and writers) recurse over nested blocks and operands,
//! which [`MAX_INLINED_DEPTH`](crate::front::sema::lower::MAX_INLINED_DEPTH)
//! bounds at 1,024 levels. naga's text writers take the most, ~65 KiB a
//! nested block in a release build (measured: 250 MB of stack for 3,800
//! nested `if`s), more in a debug build: far more than the 2 MiB a spawned
//! thread gets by default, or than a caller's own stack. So the entry
//! points that run those stages run them on a thread of their own with
//! [`DEEP_STACK_BYTES`]. The memory is reserved, not committed: a shallow
//! program touches a few pages of it.

/// The stack of a thread that runs a deep stage: 1,024 levels at up to
/// 256 KiB each.
pub const DEEP_STACK_BYTES: usize = 256 << 20;

/// Runs `work` on a scoped thread with a [`DEEP_STACK_BYTES`] stack, or on
/// this thread when no thread can be spawned (a process at its thread
/// limit gets the old behaviour, not an error). A panic inside `work` is
/// resumed here, as if `work` had run on this thread.
pub fn on_deep_stack<R: Send>(work: impl FnOnce() -> R + Send) -> R {
    let mut work = Some(work);
    let spawned = std::thread::scope(|scope| {
        let work = &mut work;
        let thread = std::thread::Builder::new()
            .name("wrinkle-deep".into())
            .stack_size(DEEP_STACK_BYTES)
            .spawn_scoped(scope, move || work.take().map(|w| w()));
        thread.ok().map(|handle| handle.join())
    });
    match spawned {
        Some(Ok(Some(result))) => result,
        Some(Err(payload)) => std::panic::resume_unwind(payload),
        // Not spawned (or, impossibly, spawned without running): run here.
        Some(Ok(None)) | None => match work.take() {
            Some(w) => w(),
            None => unreachable_work(),
        },
    }
}

/// `work` ran on the thread but gave nothing back: impossible, since the
/// thread either returns its result or panics.
#[cold]
fn unreachable_work() -> ! {
    std::process::abort()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::panic)]
    use super::*;

    #[test]
    fn work_runs_once_and_its_result_comes_back() {
        let mut runs = 0;
        let value = on_deep_stack(|| {
            runs += 1;
            41 + 1
        });
        assert_eq!((value, runs), (42, 1));
    }

    #[test]
    fn deep_recursion_fits() {
        // ~1 KiB a frame, 100,000 frames: 100 MB, far past a default stack.
        fn down(n: u32) -> u32 {
            let pad = std::hint::black_box([n; 256]);
            if n == 0 {
                0
            } else {
                down(n - 1) + (pad[0] & 1)
            }
        }
        assert_eq!(on_deep_stack(|| down(100_000)), 50_000);
    }

    #[test]
    fn a_panic_inside_is_resumed_outside() {
        let caught = std::panic::catch_unwind(|| on_deep_stack(|| panic!("inside")));
        assert!(caught.is_err());
    }
}
