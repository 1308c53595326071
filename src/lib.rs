//! The `octasplat` root package: the main job (`src/main.rs`: bake the
//! embedded bunny and show it) and, as a library, the [`quality`] harness
//! that measures curved octagons against flat splats and a reference mesh
//! (`QUALITY.md`, `cargo run --release --bin quality`, `tests/quality.rs`).

pub mod quality;
