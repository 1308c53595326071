//! The octasplat workspace's shared test infrastructure (unpublished; wgpu's own
//! `tests/` crate is the model): one home for what the integration tests, the
//! benches and the crates' unit tests use, so that each helper is written once.
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`rng`] | the one seeded generator (SplitMix64) |
//! | [`synth`] | analytic surfaces (sphere, torus, plane) sampled with known normals |
//! | [`geom`] | small vector maths, nearest-point queries, rotations, lattices |
//! | [`inputs`] | writers for every input format the baker reads; point sets for them |
//! | [`io`] | reader checks: hostile bytes to a file, errors naming it, truncations |
//! | [`format`] | random curved octagons, small hierarchies, section-table edits |
//! | [`player`] | analytic sphere splat files and the GPU-test switch |
//! | [`image`] | reference-image comparison, PSNR, hole fractions |
//! | [`cli`] | running `octabake` / `octaplay` and asserting a clean failure |
//! | [`e2e`] | the bake → verify → export → read-back step of the root tests |
//! | [`wgsl`] | WGSL parsed and validated with naga (no GPU) |
//! | [`paths`] | the shared scans, the player's reference images, temporary paths |
//!
//! Everything is also re-exported at the crate root (`use octasplat_testkit::*`).
//! Helpers panic with a message on failure: they are for tests only.

pub mod cli;
pub mod e2e;
pub mod format;
pub mod geom;
pub mod image;
pub mod inputs;
pub mod io;
pub mod paths;
pub mod player;
pub mod rng;
pub mod synth;
pub mod wgsl;

pub use cli::*;
pub use e2e::*;
pub use format::*;
pub use geom::*;
pub use image::*;
pub use inputs::*;
pub use io::*;
pub use paths::*;
pub use player::*;
pub use rng::*;
pub use wgsl::*;
