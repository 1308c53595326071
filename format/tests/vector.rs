//! The SPEC.md test vector: `tests/data/vector.osplat`, a tiny committed file,
//! with its expected decoded values in `tests/data/vector.json`.
//!
//! A reader written from SPEC.md alone should decode the file to exactly these
//! values. The writer must still produce the committed bytes from the inputs
//! below. To regenerate both files after a deliberate format change, run
//! with `OCTASPLAT_REGEN_VECTOR=1`.

use octasplat_format::{
    AlignedBytes, AttrType, Splat, SplatFile, SplatWriter, UpAxis, WriterOptions, attr,
};
use serde_json::{Value, json};
use std::path::PathBuf;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// A curved octagon with a hand-picked frame: the +z plane rotated by `turn` about z,
/// tilted by `tilt` about x.
fn splat(centre: [f32; 3], turn: f32, tilt: f32, w: [f32; 4], bend: f32) -> Splat {
    let (ct, st) = (turn.cos(), turn.sin());
    let (cx, sx) = (tilt.cos(), tilt.sin());
    let rot = |v: [f32; 3]| {
        let a = [ct * v[0] - st * v[1], st * v[0] + ct * v[1], v[2]];
        [a[0], cx * a[1] - sx * a[2], sx * a[1] + cx * a[2]]
    };
    let frame = [
        rot([1.0, 0.0, 0.0]),
        rot([0.0, 1.0, 0.0]),
        rot([0.0, 0.0, 1.0]),
    ];
    let ring = octasplat_format::ring(w);
    let mut lift = [0f32; 8];
    let mut normals = [frame[2]; 9];
    for (i, p) in ring.iter().enumerate() {
        // z = bend (x² + y²): a paraboloid cap.
        lift[i] = bend * (p[0] * p[0] + p[1] * p[1]);
        let g = [-2.0 * bend * p[0], -2.0 * bend * p[1], 1.0];
        let l = (g[0] * g[0] + g[1] * g[1] + 1.0).sqrt();
        let local = [g[0] / l, g[1] / l, g[2] / l];
        normals[i + 1] = [0, 1, 2]
            .map(|a| local[0] * frame[0][a] + local[1] * frame[1][a] + local[2] * frame[2][a]);
    }
    Splat {
        centre,
        frame,
        omega: w,
        lift,
        normals,
    }
}

fn write(path: &std::path::Path) {
    let options = WriterOptions {
        origin: [1000.0, 2000.0, 3000.5],
        up_axis: UpAxis::PosZ,
        attributes: vec![
            octasplat_testkit::attr_desc(attr::RGBA8, AttrType::U8, 4),
            octasplat_testkit::attr_desc(attr::INTENSITY, AttrType::U16, 1),
        ],
        metadata: r#"{"tool":"octasplat test vector"}"#.into(),
    };
    let mut w = SplatWriter::create(path, options).unwrap();
    let a = splat([0.0, 0.0, 0.0], 0.0, 0.0, [0.1, 0.1, 0.1, 0.1], 0.0);
    let b = splat([0.25, 0.0, 0.0], 0.5, 0.25, [0.1, 0.12, 0.08, 0.1], 1.0);
    let c = splat([0.0, 0.3, 0.1], 2.0, -0.5, [0.05, 0.1, 0.15, 0.2], -2.0);
    let d = splat([0.3, 0.3, 0.2], -1.0, 1.2, [0.1, 0.1, 0.1, 0.1], 0.5);
    // Each splat's attribute record: its colour and intensity.
    let attrs = |records: &[([u8; 3], u16)]| -> Vec<u8> {
        let record = |&(rgb, int): &([u8; 3], u16)| {
            let i = u16::to_le_bytes(int);
            [rgb[0], rgb[1], rgb[2], 255, i[0], i[1], 0, 0]
        };
        records.iter().flat_map(record).collect()
    };
    // The two leaves: level 0, geometric error 0.1, no children.
    let mut leaf = |splats: &[Splat], attributes: Vec<u8>| {
        w.add_node(0, 0.1, splats, &attributes, &[]).unwrap()
    };
    let leaf0 = leaf(&[a, b], attrs(&[([255, 0, 0], 100), ([0, 255, 0], 200)]));
    let leaf1 = leaf(&[c, d], attrs(&[([0, 0, 255], 300), ([9, 99, 199], 65535)]));
    let mut coarse = a;
    coarse.omega = [0.3; 4];
    coarse.centre = [0.15, 0.15, 0.1];
    w.add_node(
        1,
        0.3,
        &[coarse],
        &attrs(&[([128, 128, 128], 150)]),
        &[leaf0, leaf1],
    )
    .unwrap();
    w.finish().unwrap();
}

fn decode(bytes: &[u8]) -> Value {
    let aligned = AlignedBytes::from_slice(bytes);
    let f = SplatFile::parse(aligned.bytes()).unwrap();
    f.verify().unwrap();
    let nodes: Vec<Value> = (0..f.node_count())
        .map(|i| {
            let n = f.nodes()[i];
            let splats: Vec<Value> = f
                .node_splats(i)
                .enumerate()
                .map(|(j, s)| {
                    json!({
                        "vertices": s.vertices().to_vec(),
                        "normals": s.normals.to_vec(),
                        "rgba8": f.splat_attribute(i, j, f.attribute("rgba8").unwrap()).unwrap(),
                        "intensity": u16::from_le_bytes(
                            f.splat_attribute(i, j, f.attribute("intensity").unwrap()).unwrap()
                                .try_into()
                                .unwrap()
                        ),
                    })
                })
                .collect();
            json!({
                "level": n.level,
                "geometric_error": n.geometric_error,
                "bounds_min": n.bounds_min,
                "bounds_max": n.bounds_max,
                "quant_min": n.quant_min,
                "quant_max": n.quant_max,
                "children": [n.first_child, n.child_count],
                "first_splat": n.first_splat,
                "data_offset": n.data_offset,
                "splats": splats,
            })
        })
        .collect();
    json!({
        "file_length": f.file_len(),
        "origin": f.origin(),
        "up_axis": f.up_axis().name(),
        "bounds": [f.bounds().0, f.bounds().1],
        "attribute_stride": f.attribute_stride(),
        "metadata": f.metadata(),
        "nodes": nodes,
    })
}

/// Equal JSON, numbers compared as f32 (the values are f32; JSON text round-trips them
/// only to f32 precision through serde_json's parser).
fn same(a: &Value, b: &Value, at: &str) {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!(
                x as f32 == y as f32 && (x - y).abs() <= 1e-9 * x.abs().max(1.0),
                "{at}: {x} != {y}"
            );
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{at}");
            for (i, (p, q)) in x.iter().zip(y).enumerate() {
                same(p, q, &format!("{at}[{i}]"));
            }
        }
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(
                x.keys().collect::<Vec<_>>(),
                y.keys().collect::<Vec<_>>(),
                "{at}"
            );
            for (k, v) in x {
                same(v, &y[k], &format!("{at}.{k}"));
            }
        }
        _ => assert_eq!(a, b, "{at}"),
    }
}

#[test]
fn test_vector_decodes_to_its_expected_values() {
    let (_dir, fresh) = octasplat_testkit::temp_path("vector.osplat");
    write(&fresh);
    let fresh = std::fs::read(&fresh).unwrap();
    if std::env::var_os("OCTASPLAT_REGEN_VECTOR").is_some() {
        std::fs::write(data("vector.osplat"), &fresh).unwrap();
        let text = serde_json::to_string_pretty(&decode(&fresh)).unwrap();
        std::fs::write(data("vector.json"), text + "\n").unwrap();
    }
    let committed = std::fs::read(data("vector.osplat")).expect("tests/data/vector.osplat");
    assert_eq!(
        committed, fresh,
        "the writer no longer produces the committed test vector"
    );
    let expected: Value =
        serde_json::from_str(&std::fs::read_to_string(data("vector.json")).unwrap()).unwrap();
    same(&decode(&committed), &expected, "$");
    assert!(
        committed.len() < 4096,
        "a tiny file: {} bytes",
        committed.len()
    );
}

/// The packed test vector: one node of 64 splats (seeded random curved octagons,
/// colour and intensity), packed (SPEC.md, *Packed nodes*).
fn write_packed(path: &std::path::Path) {
    let options = WriterOptions {
        origin: [1000.0, 2000.0, 3000.5],
        up_axis: UpAxis::PosZ,
        attributes: vec![
            octasplat_testkit::attr_desc(attr::RGBA8, AttrType::U8, 4),
            octasplat_testkit::attr_desc(attr::INTENSITY, AttrType::U16, 1),
        ],
        metadata: r#"{"tool":"octasplat packed test vector"}"#.into(),
    };
    let splats = octasplat_testkit::random_splats(24, 64, 0.5, 0.02);
    let attrs: Vec<u8> = (0..64u16)
        .flat_map(|j| {
            let i = (1000 + 7 * j).to_le_bytes();
            [j as u8 * 4, 255 - j as u8, 128, 255, i[0], i[1], 0, 0]
        })
        .collect();
    let mut w = SplatWriter::create(path, options).unwrap();
    let raw = octasplat_format::encode_node(&splats, &attrs).unwrap();
    let packed = octasplat_format::pack_encoded(raw, 0.05);
    assert!(packed.is_packed(), "the vector's node packs");
    w.add_encoded(0, 0.05, packed, &[]).unwrap();
    w.finish().unwrap();
}

/// The packed vector decoded: its records as words (what every decoder must
/// produce, exactly), with the structure as in [`decode`].
fn decode_packed_vector(bytes: &[u8]) -> Value {
    let aligned = AlignedBytes::from_slice(bytes);
    let f = SplatFile::parse(aligned.bytes()).unwrap();
    f.verify().unwrap();
    let nodes: Vec<Value> = (0..f.node_count())
        .map(|i| {
            let n = f.nodes()[i];
            let d = f.node_decoded(i).unwrap();
            json!({
                "packed": f.is_packed(i),
                "stored_bytes": f.node_block(i).len(),
                "bounds_min": n.bounds_min,
                "bounds_max": n.bounds_max,
                "quant_min": n.quant_min,
                "quant_max": n.quant_max,
                "records": d.records.iter().map(|r| r.words.to_vec()).collect::<Vec<_>>(),
                "attributes": d.attributes.to_vec(),
            })
        })
        .collect();
    json!({
        "version": [f.version().0, f.version().1],
        "file_length": f.file_len(),
        "nodes": nodes,
    })
}

#[test]
fn packed_test_vector_is_reproduced_and_decodes_to_its_records() {
    let (_dir, fresh) = octasplat_testkit::temp_path("vector-packed.osplat");
    write_packed(&fresh);
    let fresh = std::fs::read(&fresh).unwrap();
    if std::env::var_os("OCTASPLAT_REGEN_VECTOR").is_some() {
        std::fs::write(data("vector-packed.osplat"), &fresh).unwrap();
        let text = serde_json::to_string(&decode_packed_vector(&fresh)).unwrap();
        std::fs::write(data("vector-packed.json"), text + "\n").unwrap();
    }
    let committed =
        std::fs::read(data("vector-packed.osplat")).expect("tests/data/vector-packed.osplat");
    assert_eq!(
        committed, fresh,
        "the encoder no longer produces the committed packed test vector"
    );
    let expected: Value =
        serde_json::from_str(&std::fs::read_to_string(data("vector-packed.json")).unwrap())
            .unwrap();
    let got = decode_packed_vector(&committed);
    assert_eq!(got["version"], json!([3, 0]));
    assert_eq!(got["nodes"][0]["packed"], json!(true));
    // Records and attributes are integers: exactly equal.
    assert_eq!(got, expected);
    assert!(
        committed.len() < 4096,
        "a tiny file: {} bytes",
        committed.len()
    );
}
