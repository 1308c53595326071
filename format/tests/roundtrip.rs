//! Writer → reader round trips, determinism, writer input validation.

mod common;
use common::{Rng, angle_deg, colors_for, random_splat, write_random};
use octasplat_format::mmap::MappedFile;
use octasplat_format::{
    AlignedBytes, ColorMode, FormatError, SPLAT_BYTES, Splat, SplatFile, SplatWriter, WriterOptions,
};
use proptest::prelude::*;

fn diag(b: ([f32; 3], [f32; 3])) -> f64 {
    (0..3)
        .map(|a| (f64::from(b.1[a]) - f64::from(b.0[a])).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Check every splat of `file` against what was pushed; returns (max position
/// error / model diagonal, max normal error in degrees).
fn compare(file: &SplatFile, splats: &[Splat], colors: &[Vec<[u8; 4]>]) -> (f64, f64) {
    assert_eq!(file.splat_count(), splats.len() as u64);
    // Model bounds = bounds over all 9 vertices of every splat.
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for s in splats {
        for p in s.positions {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
    }
    if !splats.is_empty() {
        assert_eq!(file.bounds(), (lo, hi));
    }
    let d = diag((lo, hi)).max(f64::MIN_POSITIVE);
    let (mut pos_err, mut nrm_err) = (0.0f64, 0.0f64);
    for (i, (s, c)) in splats.iter().zip(colors).enumerate() {
        let got = file.splat(i as u64);
        for v in 0..9 {
            let e = (0..3)
                .map(|a| (f64::from(got.positions[v][a]) - f64::from(s.positions[v][a])).powi(2))
                .sum::<f64>()
                .sqrt();
            pos_err = pos_err.max(e / d);
            nrm_err = nrm_err.max(angle_deg(got.normals[v], s.normals[v].map(f64::from)));
        }
        match file.color_mode() {
            ColorMode::None => assert_eq!(got.colors, None),
            ColorMode::PerSplat => assert_eq!(got.colors, Some([c[0]; 9])),
            ColorMode::PerVertex => assert_eq!(got.colors.unwrap().to_vec(), *c),
        }
    }
    // Chunk structure: contiguous, bounds contain and are attained by their vertices.
    let mut next = 0;
    for (i, c) in file.chunks().iter().enumerate() {
        assert_eq!(c.first_splat, next);
        assert!(c.splat_count >= 1 && c.splat_count <= file.max_chunk_splats());
        next += u64::from(c.splat_count);
        let mut clo = [f32::INFINITY; 3];
        let mut chi = [f32::NEG_INFINITY; 3];
        for s in &splats[c.first_splat as usize..next as usize] {
            for p in s.positions {
                for a in 0..3 {
                    clo[a] = clo[a].min(p[a]);
                    chi[a] = chi[a].max(p[a]);
                }
            }
        }
        assert_eq!((c.bounds_min, c.bounds_max), (clo, chi), "chunk {i} bounds");
        assert_eq!(
            file.chunk_vertex_bytes(i).len(),
            c.splat_count as usize * SPLAT_BYTES
        );
        assert_eq!(file.chunk_vertices(i).len(), c.splat_count as usize * 9);
    }
    assert_eq!(next, file.splat_count());
    (pos_err, nrm_err)
}

fn mode_strategy() -> impl Strategy<Value = ColorMode> {
    prop_oneof![
        Just(ColorMode::None),
        Just(ColorMode::PerSplat),
        Just(ColorMode::PerVertex)
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn round_trip(
        seed in any::<u64>(),
        n in 0usize..600,
        chunk_size in 1u32..200,
        mode in mode_strategy(),
        half in prop_oneof![Just(1e-3f64), Just(1.0), Just(500.0)],
        radius_frac in 1e-4f64..0.2,
        origin in prop::array::uniform3(-1e7f64..1e7),
    ) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("rt.osplat");
        let mut rng = Rng(seed);
        let options = WriterOptions { chunk_size, origin, color_mode: mode };
        let mut w = SplatWriter::create(&path, options).unwrap();
        let mut splats = Vec::new();
        let mut colors = Vec::new();
        for _ in 0..n {
            let s = random_splat(&mut rng, half, half * radius_frac);
            let c = colors_for(&mut rng, mode);
            w.push(&s, &c).unwrap();
            splats.push(s);
            colors.push(c);
        }
        let meta = format!(r#"{{"seed":{seed},"n":{n}}}"#);
        let summary = w.finish(&meta).unwrap();
        prop_assert_eq!(summary.splat_count, n as u64);
        prop_assert_eq!(summary.chunk_count, (n as u64).div_ceil(u64::from(chunk_size)));
        let map = MappedFile::open(&path).unwrap();
        prop_assert_eq!(summary.file_bytes, map.bytes().len() as u64);
        let file = SplatFile::parse(map.bytes()).unwrap();
        file.verify().unwrap();
        prop_assert_eq!(file.version(), (1, 0));
        prop_assert_eq!(file.metadata(), meta.as_str());
        prop_assert_eq!(file.origin(), origin);
        prop_assert_eq!(file.color_mode(), mode);
        prop_assert_eq!(file.chunk_count() as u64, summary.chunk_count);
        let (pos, nrm) = compare(&file, &splats, &colors);
        prop_assert!(pos <= 1e-5, "position error {} of the diagonal", pos);
        prop_assert!(nrm <= 0.5, "normal error {}°", nrm);
    }
}

#[test]
fn position_error_far_below_bound_on_large_chunks() {
    // One chunk spanning the whole model: the worst case for quantization.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("big-chunk.osplat");
    let options = WriterOptions {
        chunk_size: 100_000,
        ..Default::default()
    };
    let (splats, colors) = write_random(&path, 3, 20_000, options, "{}");
    let bytes = AlignedBytes::read(&path).unwrap();
    let file = SplatFile::parse(bytes.bytes()).unwrap();
    assert_eq!(file.chunk_count(), 1);
    let (pos, nrm) = compare(&file, &splats, &colors);
    eprintln!("single chunk: position error {pos:.3e} of the diagonal, normal {nrm:.5}°");
    // 21 bits over the model extent: half a step is 2.4e-7 of an axis extent.
    assert!(pos <= 1e-5);
    assert!(pos <= 5e-7, "{pos}");
    assert!(nrm <= 0.5);
}

#[test]
fn identical_input_gives_identical_bytes() {
    let dir = tempfile::tempdir().unwrap();
    for mode in [ColorMode::None, ColorMode::PerSplat, ColorMode::PerVertex] {
        let a = dir.path().join("a.osplat");
        let b = dir.path().join("b.osplat");
        let options = WriterOptions {
            chunk_size: 37,
            origin: [1.0, 2.0, 3.0],
            color_mode: mode,
        };
        write_random(&a, 11, 500, options.clone(), r#"{"x":1}"#);
        write_random(&b, 11, 500, options.clone(), r#"{"x":1}"#);
        let (ba, bb) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
        assert_eq!(ba, bb, "{mode:?}");
        // And a different input does change them.
        write_random(&b, 12, 500, options, r#"{"x":1}"#);
        assert_ne!(ba, std::fs::read(&b).unwrap());
    }
}

#[test]
fn empty_file_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("empty.osplat");
    let w = SplatWriter::create(&path, WriterOptions::default()).unwrap();
    let s = w.finish("{}").unwrap();
    assert_eq!((s.splat_count, s.chunk_count), (0, 0));
    let bytes = AlignedBytes::read(&path).unwrap();
    let f = SplatFile::parse(bytes.bytes()).unwrap();
    f.verify().unwrap();
    assert_eq!(f.splat_count(), 0);
    assert_eq!(f.chunk_count(), 0);
    assert_eq!(f.bounds(), ([0.0; 3], [0.0; 3]));
}

#[test]
fn bad_splats_are_rejected_and_never_written() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.osplat");
    let mut rng = Rng(5);
    let options = WriterOptions {
        chunk_size: 4,
        color_mode: ColorMode::PerSplat,
        ..Default::default()
    };
    let mut w = SplatWriter::create(&path, options).unwrap();
    let good = random_splat(&mut rng, 1.0, 0.01);
    w.push(&good, &[[1, 2, 3, 4]]).unwrap();
    for (v, value) in [(0, f32::NAN), (3, f32::INFINITY), (8, f32::NEG_INFINITY)] {
        let mut s = good;
        s.positions[v][1] = value;
        match w.push(&s, &[[0; 4]]) {
            Err(FormatError::NonFinite {
                splat: 1,
                vertex,
                what: "position",
                ..
            }) => {
                assert_eq!(vertex, v)
            }
            other => panic!("{other:?}"),
        }
        let mut s = good;
        s.normals[v][2] = value;
        assert!(matches!(
            w.push(&s, &[[0; 4]]),
            Err(FormatError::NonFinite { what: "normal", .. })
        ));
    }
    let mut s = good;
    s.normals[4] = [0.0; 3];
    assert!(matches!(
        w.push(&s, &[[0; 4]]),
        Err(FormatError::ZeroNormal { vertex: 4, .. })
    ));
    assert!(matches!(
        w.push(&good, &[]),
        Err(FormatError::ColorCount {
            expected: 1,
            got: 0,
            ..
        })
    ));
    // Extent overflowing f32.
    let mut far = good;
    far.positions[0] = [3e38, 0.0, 0.0];
    let mut w2far = far;
    w2far.positions[1] = [-3e38, 0.0, 0.0];
    assert!(matches!(
        w.push(&w2far, &[[0; 4]]),
        Err(FormatError::BoundsOverflow { .. })
    ));
    // Metadata must be a JSON object.
    w.push(&good, &[[5, 6, 7, 8]]).unwrap();
    assert_eq!(w.splat_count(), 2);
    let err = SplatWriter::create(
        &path,
        WriterOptions {
            chunk_size: 0,
            ..Default::default()
        },
    );
    assert!(matches!(err, Err(FormatError::InvalidOptions { .. })));
    let err = SplatWriter::create(
        &path,
        WriterOptions {
            origin: [f64::NAN, 0.0, 0.0],
            ..Default::default()
        },
    );
    assert!(matches!(err, Err(FormatError::InvalidOptions { .. })));
    assert!(!path.exists());
    // The rejected splats left no trace: only the two good ones are in the file.
    let s = w.finish(r#"{"ok":true}"#).unwrap();
    assert_eq!(s.splat_count, 2);
    let bytes = AlignedBytes::read(&path).unwrap();
    let f = SplatFile::parse(bytes.bytes()).unwrap();
    f.verify().unwrap();
    assert_eq!(f.splat(1).colors, Some([[5, 6, 7, 8]; 9]));
}

#[test]
fn invalid_metadata_is_rejected_without_output() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.osplat");
    for bad in ["", "[1,2]", "{", "\"text\""] {
        let w = SplatWriter::create(&path, WriterOptions::default()).unwrap();
        assert!(
            matches!(w.finish(bad), Err(FormatError::InvalidMetadata { .. })),
            "{bad:?}"
        );
        assert!(!path.exists());
    }
    // Nothing left behind in the directory either.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn dropped_writer_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dropped.osplat");
    std::fs::write(&path, b"previous contents").unwrap();
    {
        let mut rng = Rng(1);
        let options = WriterOptions {
            chunk_size: 2,
            color_mode: ColorMode::PerVertex,
            ..Default::default()
        };
        let mut w = SplatWriter::create(&path, options).unwrap();
        for _ in 0..10 {
            w.push(&random_splat(&mut rng, 1.0, 0.1), &[[9; 4]; 9])
                .unwrap();
        }
        // Dropped here, as if the bake were interrupted.
    }
    // The previous file is untouched and no temporary file remains.
    assert_eq!(std::fs::read(&path).unwrap(), b"previous contents");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn writer_errors_name_the_path() {
    let err = SplatWriter::create(
        std::path::Path::new("/nonexistent-dir/x.osplat"),
        WriterOptions::default(),
    )
    .err()
    .unwrap();
    assert!(
        err.to_string().contains("/nonexistent-dir/x.osplat"),
        "{err}"
    );
}

#[test]
fn accessors_agree_with_the_raw_layout() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("acc.osplat");
    let options = WriterOptions {
        chunk_size: 10,
        color_mode: ColorMode::PerSplat,
        ..Default::default()
    };
    write_random(&path, 9, 35, options, "{}");
    let map = MappedFile::open(&path).unwrap();
    let f = SplatFile::parse(map.bytes()).unwrap();
    assert_eq!(f.chunk_count(), 4);
    assert_eq!(f.chunk_table_bytes().len(), 4 * 64);
    assert_eq!(
        bytemuck::cast_slice::<_, u8>(f.chunks()),
        f.chunk_table_bytes()
    );
    for (i, c) in f.chunks().iter().enumerate() {
        let off = c.vertex_offset as usize;
        assert_eq!(
            &map.bytes()[off..off + c.splat_count as usize * SPLAT_BYTES],
            f.chunk_vertex_bytes(i)
        );
        assert_eq!(f.chunk_colors(i).unwrap().len(), c.splat_count as usize);
        assert_eq!(f.chunk_of_splat(c.first_splat), Some(i));
    }
    assert_eq!(f.chunk_of_splat(35), None);
    assert_eq!(f.chunks()[3].splat_count, 5);
}
