//! Robustness: random and mutated byte strings never panic the reader, and
//! every single corrupted byte of a valid file is caught by parse or verify.

use common::{Rng, fix_header_checksum, section, tree_bytes};
use octasplat_format::{AlignedBytes, SplatFile};
use octasplat_testkit as common;

/// Recompute every section checksum and the header checksum (as if a writer
/// had produced the edited bytes), where the section table still makes sense.
fn reseal(b: &mut [u8]) {
    if b.len() < 128 {
        return;
    }
    let count = u32::from_le_bytes(b[20..24].try_into().unwrap()) as usize;
    if count > 16 || b.len() < 128 + 32 * count {
        return;
    }
    for i in 0..count {
        let e = 128 + 32 * i;
        let kind = u32::from_le_bytes(b[e..e + 4].try_into().unwrap());
        let off = u64::from_le_bytes(b[e + 8..e + 16].try_into().unwrap()) as usize;
        let len = u64::from_le_bytes(b[e + 16..e + 24].try_into().unwrap()) as usize;
        if kind != 2 && off.checked_add(len).is_some_and(|end| end <= b.len()) {
            let sum = xxhash_rust::xxh3::xxh3_64(&b[off..off + len]);
            b[e + 24..e + 32].copy_from_slice(&sum.to_le_bytes());
        }
    }
    fix_header_checksum(b);
}

/// Parse (and, if that succeeds, verify and read everything through the
/// accessors). Returns whether parse and verify both succeeded.
fn exercise(bytes: &[u8]) -> bool {
    let a = AlignedBytes::from_slice(bytes);
    let Ok(f) = SplatFile::parse(a.bytes()) else {
        return false;
    };
    let verified = f.verify().is_ok();
    let mut sink = 0u64;
    for i in 0..f.node_count() {
        sink += f.node_attribute_bytes(i).len() as u64;
        for s in f.node_splats(i) {
            assert!(s.vertices().iter().flatten().all(|x| x.is_finite()) || !verified);
            assert!(s.normals.iter().flatten().all(|x| x.is_finite()));
            sink += 1;
        }
        for a in f.attributes() {
            sink += f.splat_attribute(i, 0, a).unwrap().len() as u64;
        }
    }
    sink += f.metadata().len() as u64 + f.level_cut(0).len() as u64 + f.levels().len() as u64;
    std::hint::black_box(sink);
    verified
}

fn valid_files() -> Vec<Vec<u8>> {
    let files = vec![
        tree_bytes(30, 6, true, 1),
        tree_bytes(9, 4, false, 2),
        tree_bytes(3, 3, true, 3),
    ];
    for f in &files {
        assert!(exercise(f), "the base files are valid");
    }
    files
}

#[test]
fn every_single_byte_corruption_is_caught() {
    let mut cases = 0;
    for base in valid_files() {
        for at in 0..base.len() {
            for x in [0x01u8, 0x80, 0xFF] {
                let mut m = base.clone();
                m[at] ^= x;
                assert!(
                    !exercise(&m),
                    "corrupting byte {at} (xor {x:#x}) of a {}-byte file went unnoticed",
                    base.len()
                );
                cases += 1;
            }
        }
    }
    assert!(cases > 10_000, "{cases}");
}

#[test]
fn random_and_mutated_inputs_never_panic() {
    let bases = valid_files();
    let mut rng = Rng(0xF022);
    let (mut ok, mut total) = (0u64, 0u64);
    const N: u64 = 120_000;
    for iter in 0..N {
        let base = &bases[(iter % 3) as usize];
        let mut m = base.clone();
        match rng.below(8) {
            // Bit flips.
            0 => {
                for _ in 0..=rng.below(8) {
                    let at = rng.below(m.len() as u64) as usize;
                    m[at] ^= 1 << rng.below(8);
                }
            }
            // Byte sets to interesting values.
            1 => {
                for _ in 0..=rng.below(4) {
                    let at = rng.below(m.len() as u64) as usize;
                    m[at] =
                        [0x00, 0xFF, 0x7F, 0x80, 0x01, rng.next_u64() as u8][rng.below(6) as usize];
                }
            }
            // Truncations.
            2 => m.truncate(rng.below(m.len() as u64) as usize),
            // Random bytes (some starting with the magic).
            3 => {
                let n = rng.below(600) as usize;
                m = (0..n).map(|_| rng.next_u64() as u8).collect();
                if rng.below(2) == 0 && m.len() >= 8 {
                    m[..8].copy_from_slice(&base[..8]);
                }
            }
            // Insert or delete a run of bytes.
            4 => {
                let at = rng.below(m.len() as u64) as usize;
                let n = 1 + rng.below(70) as usize;
                if rng.below(2) == 0 {
                    m.splice(at..at, std::iter::repeat_n(rng.next_u64() as u8, n));
                } else {
                    m.drain(at..(at + n).min(m.len()));
                }
            }
            // Structural edits behind valid checksums: a header/table/node-table
            // field overwritten with a random or boundary value, then resealed,
            // so the checks behind the checksums are exercised too.
            _ => {
                let table = section(&m, 1).map_or(128, |t| t.0);
                let region = [0usize, table, table][rng.below(3) as usize];
                let span = 400.min(m.len() - region) as u64;
                let at = (region + rng.below(span) as usize) & !3;
                let v: u64 = [
                    0,
                    1,
                    u64::MAX,
                    rng.next_u64(),
                    rng.below(5000),
                    64 * rng.below(50),
                ][rng.below(6) as usize];
                let w = if rng.below(2) == 0 { 4 } else { 8 };
                let end = (at + w).min(m.len());
                let bytes = v.to_le_bytes();
                m[at..end].copy_from_slice(&bytes[..end - at]);
                reseal(&mut m);
            }
        }
        total += 1;
        if exercise(&m) {
            ok += 1;
        }
    }
    eprintln!("{total} mutated inputs, {ok} accepted");
    assert_eq!(total, N);
    // Mutations that leave the bytes unchanged, or only touch what a reseal
    // legitimately recomputes, are accepted; almost everything else is not.
    assert!(ok < total / 10, "{ok} of {total} accepted");
}
