//! The only `unsafe` code of the JIT: turning finalized machine code into a
//! callable function pointer, calling it, and freeing the code.
//!
//! Everything the generated code relies on is checked here, right before the
//! call, so no caller can break the kernel's contract from safe code.

use std::fmt;
use std::sync::Mutex;

use cranelift_jit::JITModule;
use cranelift_module::FuncId;

/// The kernel ABI (see `wrinkle_compiler::back::clif`).
type KernelFn = unsafe extern "C" fn(
    n: i64,
    u: *const f32,
    v: *const f32,
    params: *const u32,
    out: *const *mut f32,
);

/// One compiled entry point and the shape of data it touches.
struct Kernel {
    function: KernelFn,
    /// Number of output arrays it writes.
    outputs: usize,
    /// Bytes of stack its frame takes (spill slots and saved registers).
    frame_bytes: usize,
}

/// Kernels whose frame is at most this are called on the caller's thread.
/// Threads get 2 MiB of stack by default (rayon's workers too) and the
/// caller has used some; the examples' frames are a few KiB, but a very
/// long program spills tens of thousands of vectors (a 5,000-term sum took
/// over 2 MiB and crashed the renderer's workers, a 20,000-term one over
/// 8 MiB, the main thread's).
pub(crate) const IN_PLACE_FRAME_BYTES: usize = 256 * 1024;

/// Stack beyond the frame given to a kernel's own thread.
const STACK_MARGIN_BYTES: usize = 1024 * 1024;

/// A violated kernel precondition (a bug in the safe wrapper, reported
/// instead of undefined behaviour).
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct CallError(pub(crate) String);

impl fmt::Display for CallError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// Finalized JIT code and its entry points; the code lives exactly as long
/// as this value.
pub(crate) struct NativeCode {
    /// Only touched again by `Drop`; the mutex makes the owner `Sync`
    /// without claiming anything about `JITModule`'s interior.
    module: Mutex<Option<JITModule>>,
    kernels: Vec<Kernel>,
    /// Words of the parameter block every kernel may read.
    param_words: usize,
}

impl NativeCode {
    /// Takes ownership of `module`, whose functions `entries` (id, output
    /// count, frame bytes) must be defined with the kernel signature and
    /// already finalized (`finalize_definitions`).
    pub(crate) fn new(
        module: JITModule,
        entries: &[(FuncId, usize, usize)],
        param_words: usize,
    ) -> Self {
        let kernels = entries
            .iter()
            .map(|&(id, outputs, frame_bytes)| {
                let ptr = module.get_finalized_function(id);
                // SAFETY: `ptr` is the entry of a finalized function compiled
                // from `kernel_signature` (five pointer-sized integer params,
                // no results, the host's C calling convention), which is
                // exactly `KernelFn`'s ABI. The code stays mapped until
                // `module` is freed in `Drop`, and `NativeCode` owns both.
                let function = unsafe { std::mem::transmute::<*const u8, KernelFn>(ptr) };
                Kernel {
                    function,
                    outputs,
                    frame_bytes,
                }
            })
            .collect();
        NativeCode {
            module: Mutex::new(Some(module)),
            kernels,
            param_words,
        }
    }

    /// Stack bytes of kernel `index`'s frame.
    pub(crate) fn frame_bytes(&self, index: usize) -> Option<usize> {
        self.kernels.get(index).map(|k| k.frame_bytes)
    }

    /// Runs kernel `index` on the first `n` points (`n` a multiple of 4);
    /// on a thread of its own when its frame is over
    /// [`IN_PLACE_FRAME_BYTES`].
    pub(crate) fn call(
        &self,
        index: usize,
        n: usize,
        u: &[f32],
        v: &[f32],
        params: &[u32],
        outs: &mut [&mut [f32]],
    ) -> Result<(), CallError> {
        let kernel = self
            .kernels
            .get(index)
            .ok_or_else(|| CallError(format!("no kernel {index}")))?;
        if !n.is_multiple_of(4) {
            return Err(CallError(format!("{n} points is not a multiple of 4")));
        }
        if u.len() < n || v.len() < n {
            return Err(CallError(format!("inputs shorter than {n} points")));
        }
        if params.len() < self.param_words {
            return Err(CallError(format!(
                "{} param words, {} needed",
                params.len(),
                self.param_words
            )));
        }
        if outs.len() != kernel.outputs {
            return Err(CallError(format!(
                "{} output arrays, {} needed",
                outs.len(),
                kernel.outputs
            )));
        }
        if outs.iter().any(|o| o.len() < n) {
            return Err(CallError(format!("an output is shorter than {n} points")));
        }
        let n_i64 = i64::try_from(n).map_err(|_| CallError(format!("{n} points is too many")))?;
        if n == 0 {
            return Ok(());
        }
        if kernel.frame_bytes > IN_PLACE_FRAME_BYTES {
            // A frame this large could overrun the caller's stack: run the
            // kernel on a thread whose stack holds it.
            let stack = kernel.frame_bytes.saturating_add(STACK_MARGIN_BYTES);
            return std::thread::scope(|scope| {
                let worker = std::thread::Builder::new()
                    .name("wrinkle-kernel".into())
                    .stack_size(stack)
                    // SAFETY: checked above; `self` owns the code for the
                    // whole scope, and this thread's stack holds the frame.
                    .spawn_scoped(scope, || unsafe { run(kernel, n_i64, u, v, params, outs) })
                    .map_err(|e| {
                        CallError(format!(
                            "cannot start a thread with the {stack}-byte stack this kernel needs: {e}"
                        ))
                    })?;
                worker
                    .join()
                    .map_err(|_| CallError("the kernel's thread panicked".into()))
            });
        }
        // SAFETY: checked above; `self` owns the code, and the frame is
        // small enough for any thread the caller runs on.
        unsafe { run(kernel, n_i64, u, v, params, outs) };
        Ok(())
    }
}

/// Calls `kernel` on `n` points.
///
/// # Safety
/// Every precondition [`NativeCode::call`] checks must hold (lengths, `n` a
/// multiple of 4, output count), the code of `kernel` must still be mapped,
/// and this thread's stack must have room for the kernel's frame.
unsafe fn run(
    kernel: &Kernel,
    n: i64,
    u: &[f32],
    v: &[f32],
    params: &[u32],
    outs: &mut [&mut [f32]],
) {
    let out_ptrs: Vec<*mut f32> = outs.iter_mut().map(|o| o.as_mut_ptr()).collect();
    // SAFETY: the kernel reads `u[..n]`, `v[..n]` and `params[..param_words]`
    // and writes `outs[c][..n]` for each of its `outputs` arrays, 16 bytes at
    // a time with unaligned accesses, and nothing else; the caller checked
    // every length and that `n` is a multiple of 4. The output slices are
    // `&mut`, so they alias neither each other nor the inputs. Kernels have
    // no side effects beyond those writes and always return (loops are
    // bounded). The code is mapped and the stack holds the frame, as the
    // caller promises.
    unsafe {
        (kernel.function)(
            n,
            u.as_ptr(),
            v.as_ptr(),
            params.as_ptr(),
            out_ptrs.as_ptr(),
        );
    }
}

impl Drop for NativeCode {
    fn drop(&mut self) {
        let slot = match self.module.get_mut() {
            Ok(slot) => slot,
            Err(poisoned) => poisoned.into_inner(),
        };
        if let Some(module) = slot.take() {
            // SAFETY: the function pointers in `self.kernels` are the only
            // references into this code, they are dropped with `self`, and
            // `&mut self` guarantees no call is running.
            unsafe { module.free_memory() };
        }
    }
}
