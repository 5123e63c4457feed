//! Lowering tests: hand-built IR must produce Cranelift IR that passes the verifier.
