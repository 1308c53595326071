//! Issue 25: 100 000 single-byte mutants of a larger file (20 000 splats with
//! attributes, 100 nodes over several levels), each at a random place, through what
//! every consumer calls: `parse`, `verify_sections` (metadata and tables, which `info`
//! prints), `check_node` (what `info` and the players run on each node) and
//! `verify_node` (what `verify` and `export` run). No call panics, and every mutant is
//! refused: by `parse` or `verify_sections` when the byte lies in the header or a
//! table, by both `check_node` and `verify_node` when it lies in a node's block. Only
//! the node whose block holds the byte can change, so only it is checked per mutant.
//!
//! `OCTASPLAT_RANDOM_PLACES=N` sets the number of mutants.

use common::{Rng, tree_bytes};
use octasplat_format::{AlignedBytes, SplatFile};
use octasplat_testkit as common;

#[test]
fn a_hundred_thousand_random_places_are_each_refused() {
    let bytes = tree_bytes(20_000, 200, true, 25);
    let a = AlignedBytes::from_slice(&bytes);
    let f = SplatFile::parse(a.bytes()).unwrap();
    f.verify().unwrap();
    assert!(f.node_count() >= 100, "{} nodes", f.node_count());
    // Which node's block holds each byte.
    let blocks: Vec<(usize, usize)> = (0..f.node_count())
        .map(|i| {
            let b = f.node_block(i);
            let at = b.as_ptr() as usize - a.bytes().as_ptr() as usize;
            (at, at + b.len())
        })
        .collect();
    let node_of = |at: usize| blocks.iter().position(|&(s, e)| at >= s && at < e);
    let cases: u64 = std::env::var("OCTASPLAT_RANDOM_PLACES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100_000);
    let mut rng = Rng(2025);
    let mut m = AlignedBytes::from_slice(&bytes);
    let (mut by_parse, mut by_sections, mut by_node) = (0u64, 0u64, 0u64);
    for _ in 0..cases {
        let at = rng.below(bytes.len() as u64) as usize;
        let xor = (rng.below(255) + 1) as u8;
        m.bytes_mut()[at] ^= xor;
        let what = format!("byte {at} ^ {xor:#04x}");
        match SplatFile::parse(m.bytes()) {
            Err(_) => by_parse += 1,
            Ok(g) => {
                if g.verify_sections().is_err() {
                    by_sections += 1;
                } else {
                    let i = node_of(at).unwrap_or_else(|| {
                        panic!("{what}: outside every node, yet parse and the sections pass")
                    });
                    assert!(
                        g.check_node(i).is_err(),
                        "{what}: check_node passed node {i}"
                    );
                    assert!(
                        g.verify_node(i).is_err(),
                        "{what}: verify_node passed node {i}"
                    );
                    by_node += 1;
                }
            }
        }
        m.bytes_mut()[at] ^= xor;
    }
    println!(
        "{cases} mutants of a {}-byte file: {by_parse} refused by parse, {by_sections} by the \
         section checksums, {by_node} by the node checks",
        bytes.len()
    );
    assert_eq!(by_parse + by_sections + by_node, cases);
}
