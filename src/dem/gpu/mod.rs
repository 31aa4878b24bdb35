//! GPU backend (wgpu compute shaders in `shaders/`), implementing the model contract of
//! [`crate::dem`] in f32. Every kernel has a CPU twin in `twin.rs` with the same name and
//! binding order, and a parity test.
