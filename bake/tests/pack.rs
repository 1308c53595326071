//! `octabake pack` and `octabake bake --pack` (format/SPEC.md, *Packed nodes*): the
//! same tree with packed nodes, what `info`, `verify` and `export` make of it, and
//! a bad input that leaves nothing behind.

use octasplat_format::{AlignedBytes, SplatFile};
use octasplat_testkit::{assert_clean_failure, bake_args, octabake_ok, run_octabake};
use std::path::Path;

fn bunny() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/bunny.ply"))
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn pack_and_bake_pack_give_the_same_packed_nodes_that_info_verify_and_export_read() {
    let dir = tempfile::tempdir().unwrap();
    let (raw, packed, baked) = (
        dir.path().join("raw.osplat"),
        dir.path().join("packed.osplat"),
        dir.path().join("baked.osplat"),
    );
    octabake_ok(&bake_args(bunny(), &raw, &["--quiet"]));
    let line = octabake_ok(&["pack", s(&raw), "-o", s(&packed)]);
    assert!(line.contains("packed"), "{line}");
    octabake_ok(&bake_args(bunny(), &baked, &["--quiet", "--pack"]));
    let (r, p, b) = (
        AlignedBytes::read(&raw).unwrap(),
        AlignedBytes::read(&packed).unwrap(),
        AlignedBytes::read(&baked).unwrap(),
    );
    let (r, p, b) = (
        SplatFile::parse(r.bytes()).unwrap(),
        SplatFile::parse(p.bytes()).unwrap(),
        SplatFile::parse(b.bytes()).unwrap(),
    );
    assert_eq!(
        (r.version(), p.version(), b.version()),
        ((2, 0), (3, 0), (3, 0))
    );
    assert_eq!(p.node_count(), r.node_count());
    assert!(
        p.file_len() * 10 < r.file_len() * 7,
        "packed {} of raw {} bytes",
        p.file_len(),
        r.file_len()
    );
    // The same nodes, packed the same way; only the metadata says `"pack": true`.
    for i in 0..p.node_count() {
        assert!(p.is_packed(i), "node {i}");
        assert_eq!(p.node_block(i), b.node_block(i), "node {i}");
        assert_eq!(p.nodes()[i].splat_count, r.nodes()[i].splat_count);
    }
    assert!(b.metadata().contains(r#""pack":true"#) && !r.metadata().contains("pack"));
    // Packing a packed file changes no node.
    let again = dir.path().join("again.osplat");
    octabake_ok(&["pack", s(&packed), "-o", s(&again)]);
    assert_eq!(
        std::fs::read(&again).unwrap(),
        std::fs::read(&packed).unwrap()
    );
    // info names the encoding; verify passes; export writes every splat of level 0.
    let info = octabake_ok(&["info", s(&packed)]);
    assert!(
        info.contains("v3.0") && info.contains("encoding:        packed"),
        "{info}"
    );
    assert!(info.contains("bytes/splat stored ("), "{info}");
    octabake_ok(&["verify", s(&packed)]);
    let (pr, pp) = (dir.path().join("r.ply"), dir.path().join("p.ply"));
    octabake_ok(&["export", s(&raw), "--ply", s(&pr)]);
    octabake_ok(&["export", s(&packed), "--ply", s(&pp)]);
    let header = |p: &Path| {
        let b = std::fs::read(p).unwrap();
        let end = b.windows(10).position(|w| w == b"end_header").unwrap();
        String::from_utf8_lossy(&b[..end])
            .lines()
            .filter(|l| l.starts_with("element"))
            .map(String::from)
            .collect::<Vec<_>>()
    };
    assert_eq!(header(&pr), header(&pp));
}

#[test]
fn packing_a_damaged_file_fails_cleanly_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let raw = dir.path().join("raw.osplat");
    octabake_ok(&bake_args(bunny(), &raw, &["--quiet"]));
    let mut bytes = std::fs::read(&raw).unwrap();
    let n = bytes.len();
    bytes[n - 100] ^= 0x40; // inside the last node's block: its checksum fails
    std::fs::write(&raw, &bytes).unwrap();
    let out = dir.path().join("out.osplat");
    let r = run_octabake(&["pack", s(&raw), "-o", s(&out)]);
    let err = assert_clean_failure(&r, &raw);
    assert!(err.contains("checksum"), "{err}");
    assert!(!out.exists());
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
}
