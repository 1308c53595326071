//! The intensity ramp stretches to the file's intensities, not to the u16 range.

use octasplat_format::{
    AlignedBytes, AttrType, AttributeDesc, SplatFile, SplatWriter, WriterOptions, attr,
};
use octasplat_player::lod::intensity_max;
use octasplat_testkit::sphere_splats;

fn file_with_intensities(values: impl Fn(usize) -> u16) -> Vec<u8> {
    let (_dir, path) = octasplat_testkit::temp_path("i.osplat");
    let splats = sphere_splats(500, glam::Vec3::ZERO, 1.0, 0.09);
    let options = WriterOptions {
        attributes: vec![AttributeDesc {
            name: attr::INTENSITY.into(),
            ty: AttrType::U16,
            count: 1,
        }],
        ..Default::default()
    };
    let mut w = SplatWriter::create(&path, options).unwrap();
    let stride = w.attribute_stride();
    let mut bytes = vec![0u8; stride * splats.len()];
    for (i, rec) in bytes.chunks_exact_mut(stride).enumerate() {
        rec[..2].copy_from_slice(&values(i).to_le_bytes());
    }
    w.add_node(0, 0.1, &splats, &bytes, &[]).unwrap();
    w.finish().unwrap();
    std::fs::read(&path).unwrap()
}

#[test]
fn ramp_top_is_the_99th_percentile_of_the_root() {
    // 0..=499 with one wild 65 535: the top is ~494, not 65 535.
    let b = file_with_intensities(|i| if i == 7 { 65535 } else { i as u16 });
    let a = AlignedBytes::from_slice(&b);
    let f = SplatFile::parse(a.bytes()).unwrap();
    let top = intensity_max(&f);
    assert!((480.0..=499.0).contains(&top), "{top}");
    // All zero: at least 1 (no division by zero).
    let b = file_with_intensities(|_| 0);
    let a = AlignedBytes::from_slice(&b);
    assert_eq!(intensity_max(&SplatFile::parse(a.bytes()).unwrap()), 1.0);
}
