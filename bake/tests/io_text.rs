//! XYZ / PTS / TXT / CSV reader: separators, comments, count lines, headers,
//! the colour-column rule, invalid points and malformed lines.

use octasplat_testkit as io_common;

use io_common::{
    assert_positions, point_sphere as sphere, quiet, read_err, truncations_never_panic, write,
};
use octasplat_bake::io;

fn read(path: &std::path::Path) -> io::PointCloud {
    io::read(path, None, &quiet()).unwrap()
}

#[test]
fn plain_xyz_whitespace_and_extra_columns() {
    let dir = tempfile::tempdir().unwrap();
    let (pts, _) = sphere(1000, 11);
    let mut s = String::new();
    for (i, p) in pts.iter().enumerate() {
        // Tabs and spaces mixed; a 4th column (intensity) and a 5th ignored.
        s += &format!("{}\t{}  {} {} 0.5\n", p[0], p[1], p[2], i);
    }
    let c = read(&write(dir.path(), "a.xyz", s.as_bytes()));
    assert_positions(&c.positions, &pts, 0.0);
    assert!(c.colors.is_none(), "5 columns never carry colour");
}

#[test]
fn comma_separated_with_header_and_rgb() {
    let dir = tempfile::tempdir().unwrap();
    let (pts, cols) = sphere(500, 12);
    let mut s = String::from("x,y,z,red,green,blue\n");
    for (p, c) in pts.iter().zip(&cols) {
        s += &format!("{},{},{},{},{},{}\r\n", p[0], p[1], p[2], c[0], c[1], c[2]);
    }
    let c = read(&write(dir.path(), "a.csv", s.as_bytes()));
    assert_positions(&c.positions, &pts, 0.0);
    assert_eq!(c.colors.unwrap(), cols);
}

#[test]
fn pts_count_lines_intensity_and_rgb() {
    let dir = tempfile::tempdir().unwrap();
    let (pts, cols) = sphere(300, 13);
    // Two scans, each with its own count line: `x y z intensity r g b`.
    let mut s = String::from("150\n");
    for (i, (p, c)) in pts.iter().zip(&cols).enumerate() {
        if i == 150 {
            s += "150\n";
        }
        s += &format!(
            "{} {} {} {} {} {} {}\n",
            p[0],
            p[1],
            p[2],
            -2000 + i as i64,
            c[0],
            c[1],
            c[2]
        );
    }
    let c = read(&write(dir.path(), "a.pts", s.as_bytes()));
    assert_positions(&c.positions, &pts, 0.0);
    assert_eq!(c.colors.unwrap(), cols);
}

#[test]
fn six_float_columns_are_normals_not_colour() {
    let dir = tempfile::tempdir().unwrap();
    let (pts, _) = sphere(200, 14);
    let mut s = String::new();
    for p in &pts {
        // Normals; the first lines happen to look like integers 0..255.
        s += &format!("{} {} {} 0 0 1\n", p[0], p[1], p[2]);
    }
    s += "1 2 3 0.577 0.577 0.577\n";
    let c = read(&write(dir.path(), "n.txt", s.as_bytes()));
    assert_eq!(c.positions.len(), 201);
    assert!(
        c.colors.is_none(),
        "a non-integer in the colour columns disables colour"
    );
    // `x y z r g b nx ny nz` (9 columns): colour in columns 4-6.
    let mut s = String::new();
    for p in &pts {
        s += &format!("{} {} {} 10 20 30 0.1 0.2 0.97\n", p[0], p[1], p[2]);
    }
    let c = read(&write(dir.path(), "n9.txt", s.as_bytes()));
    assert!(c.colors.unwrap().iter().all(|&c| c == [10, 20, 30, 255]));
    // A value above 255 in the colour columns: not colour.
    let s = "1 2 3 10 20 300\n4 5 6 1 2 3\n";
    assert!(
        read(&write(dir.path(), "o.txt", s.as_bytes()))
            .colors
            .is_none()
    );
}

#[test]
fn comments_blank_lines_and_invalid_points() {
    let dir = tempfile::tempdir().unwrap();
    let s =
        "# exported by test\n\n1 2 3 # trailing comment\n   \nnan 0 0\n4 5 6\n0 inf 0\n  7,8,9\n";
    let c = read(&write(dir.path(), "c.xyz", s.as_bytes()));
    assert_eq!(
        c.positions,
        vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]]
    );
    assert_eq!(c.skipped_invalid, 2);
}

#[test]
fn large_file_in_many_blocks_keeps_order() {
    let dir = tempfile::tempdir().unwrap();
    let (pts, cols) = sphere(400_000, 15);
    let mut s = String::with_capacity(pts.len() * 40);
    for (p, c) in pts.iter().zip(&cols) {
        s += &format!("{} {} {} {} {} {}\n", p[0], p[1], p[2], c[0], c[1], c[2]);
    }
    assert!(s.len() > 10 << 20, "test must span several parse blocks");
    let c = read(&write(dir.path(), "big.xyz", s.as_bytes()));
    assert_positions(&c.positions, &pts, 0.0);
    assert_eq!(c.colors.unwrap(), cols);
}

#[test]
fn malformed_lines_name_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let msg = read_err(&write(dir.path(), "m.xyz", b"1 2 3\n4 5 6\n7 eight 9\n"));
    assert!(
        msg.contains("line 3") && msg.contains("column 2") && msg.contains("eight"),
        "{msg}"
    );
    let msg = read_err(&write(dir.path(), "m.xyz", b"1 2 3\n\n# c\n4 5\n"));
    assert!(
        msg.contains("line 4") && msg.contains("at least 3 columns"),
        "{msg}"
    );
    let msg = read_err(&write(dir.path(), "m.xyz", b"x y z\nfoo bar baz\n"));
    assert!(msg.contains("line 2"), "{msg}");
    let msg = read_err(&write(
        dir.path(),
        "bin.xyz",
        &[0x12, 0x00, 0x34, 0x56, b'\n'],
    ));
    assert!(msg.contains("binary data"), "{msg}");
}

#[test]
fn truncations_never_panic_text() {
    let dir = tempfile::tempdir().unwrap();
    let s = "12\n1 2 3 4 10 20 30\n4 5 6 4 40 50 60\n7 8 9 4 70 80 90\n";
    truncations_never_panic(dir.path(), "t.pts", s.as_bytes(), 1, 0);
}

#[test]
fn utf8_byte_order_mark_does_not_hide_the_first_point() {
    let dir = tempfile::tempdir().unwrap();
    let c = read(&write(dir.path(), "bom.csv", b"\xEF\xBB\xBF1,2,3\n4,5,6\n"));
    assert_eq!(c.positions, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
}
