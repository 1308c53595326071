//! `open_file`'s errors (the tools' messages) and `decode_world` / `attribute_column`
//! (the Python bindings' `read`) against the per-splat accessors.

use common::*;
use octasplat_format::{
    FileError, SplatFile, VERTS_PER_SPLAT, WorldColumns, error_chain, open_file,
};
use octasplat_testkit as common;

#[test]
fn decode_world_is_origin_plus_the_decoded_splat_and_columns_are_the_attributes() {
    let (_dir, path) = temp_path("w.osplat");
    let origin = [1000.0, -2000.0, 5.0];
    let splats = random_splats(7, 300, 1.0, 0.02);
    write_tree(&path, &splats, 64, true, origin);
    let f = open_file(&path).unwrap();
    let file = f.file();
    assert!(file.node_count() > 4);
    for i in 0..file.node_count() {
        let n = f.node_splats(i);
        let mut c = vec![[0f64; 3]; n];
        let mut nn = vec![[0f32; 3]; n];
        let mut v = vec![[[0f64; 3]; VERTS_PER_SPLAT]; n];
        let mut vn = vec![[[0f32; 3]; VERTS_PER_SPLAT]; n];
        file.decode_world(
            i,
            WorldColumns {
                centers: &mut c,
                normals: &mut nn,
                vertices: Some(&mut v),
                vertex_normals: Some(&mut vn),
            },
        )
        .unwrap();
        // Without vertices (the centre and normal alone): the same values.
        let mut c2 = vec![[0f64; 3]; n];
        let mut n2 = vec![[0f32; 3]; n];
        file.decode_world(
            i,
            WorldColumns {
                centers: &mut c2,
                normals: &mut n2,
                vertices: None,
                vertex_normals: None,
            },
        )
        .unwrap();
        assert_eq!(c2, c);
        assert_eq!(n2, nn);
        for (j, s) in file.node_splats(i).enumerate() {
            for a in 0..3 {
                assert_eq!(c[j][a], origin[a] + f64::from(s.centre[a]));
                assert_eq!(v[j][4][a], origin[a] + f64::from(s.vertices()[4][a]));
            }
            assert_eq!(nn[j], s.normals[0]);
            assert_eq!(vn[j], s.normals);
            // Far from the origin, in world coordinates: not the local frame.
            assert!((c[j][0] - 1000.0).abs() < 2.0 && (c[j][1] + 2000.0).abs() < 2.0);
        }
        for a in file.attributes() {
            let mut col = vec![0u8; a.size() * n];
            file.attribute_column(i, a, &mut col).unwrap();
            for j in 0..n {
                assert_eq!(
                    &col[j * a.size()..(j + 1) * a.size()],
                    file.splat_attribute(i, j, a).unwrap()
                );
            }
        }
    }
}

#[test]
fn a_damaged_node_is_refused_before_anything_is_decoded() {
    let (_dir, path) = temp_path("d.osplat");
    write_tree(
        &path,
        &random_splats(3, 200, 1.0, 0.02),
        64,
        false,
        [0.0; 3],
    );
    let mut b = std::fs::read(&path).unwrap();
    let (start, _) = {
        let a = octasplat_format::AlignedBytes::from_slice(&b);
        let f = SplatFile::parse(a.bytes()).unwrap();
        let r = f.node_block_range(1);
        (r.start, r.end)
    };
    b[start + 3] ^= 0x40;
    std::fs::write(&path, &b).unwrap();
    let f = open_file(&path).unwrap();
    let file = f.file();
    let n = f.node_splats(1);
    let mut c = vec![[7f64; 3]; n];
    let mut nn = vec![[7f32; 3]; n];
    let e = file
        .decode_world(
            1,
            WorldColumns {
                centers: &mut c,
                normals: &mut nn,
                vertices: None,
                vertex_normals: None,
            },
        )
        .unwrap_err();
    assert!(c.iter().all(|p| *p == [7.0; 3]), "nothing decoded");
    let msg = error_chain(&FileError::node(&path, &file, 1, e));
    let n1 = file.nodes()[1];
    let want = format!(
        "{}: corrupted: node 1 (level {}, splats {}..{})\n  caused by: node 1",
        path.display(),
        n1.level,
        n1.first_splat,
        n1.first_splat + u64::from(n1.splat_count)
    );
    assert!(msg.starts_with(&want), "{msg}");
    assert!(msg.contains("checksum"), "{msg}");
}

#[test]
fn open_file_names_the_file_and_what_is_wrong() {
    let (dir, path) = temp_path("x.osplat");
    let missing = error_chain(&open_file(&path).unwrap_err());
    assert!(
        missing.starts_with(&format!("opening {}\n  caused by: ", path.display())),
        "{missing}"
    );
    std::fs::write(&path, b"not a splat file at all, not at all").unwrap();
    let bad = error_chain(&open_file(&path).unwrap_err());
    assert!(
        bad.starts_with(&format!(
            "{}: not a valid .osplat file\n  caused by: not an .osplat file: magic",
            path.display()
        )),
        "{bad}"
    );
    let d = error_chain(&open_file(dir.path()).unwrap_err());
    assert!(d.contains("a directory"), "{d}");
}
