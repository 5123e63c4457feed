//! Textual form of the IR (`wrinkle check --emit ir`).
