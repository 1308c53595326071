//! Modules of the `octabake` binary only: they are not part of the `octasplat_bake`
//! library (which has no `anyhow` in its API), and reach `.osplat` files through
//! `octasplat_format` directly.

pub mod inspect;
pub mod pack;
