//! Bytes per splat per field of a packed file, and the native decode speed:
//! `cargo run --release -p octasplat-format --example pack_fields -- FILE.osplat`
//! (a file written by `octabake pack`). Each field group's lanes are coded on
//! their own with the packed codec (meshopt, the other lanes zero), so the
//! figures add up to about the geometry stream.

use octasplat_format::packed::{Lanes, PACKED_HEADER_BYTES, packed_shifts};
use octasplat_format::{AlignedBytes, SplatFile};
use std::time::Instant;

/// Copies one field group from the first lanes into the second.
type Take = fn(&Lanes, &mut Lanes);

fn main() {
    let path = std::env::args()
        .nth(1)
        .expect("usage: pack_fields FILE.osplat");
    let bytes = AlignedBytes::read(std::path::Path::new(&path)).expect("read");
    let f = SplatFile::parse(bytes.bytes()).expect("parse");
    let stride = f.attribute_stride();
    let groups: [(&str, Take); 8] = [
        ("centre", |s, d| d.centre = s.centre),
        ("quaternion", |s, d| {
            d.quat = s.quat;
            d.quat_index = s.quat_index
        }),
        ("scale", |s, d| d.scale = s.scale),
        ("omega", |s, d| d.omega = s.omega),
        ("lift range", |s, d| d.lift_range = s.lift_range),
        ("lifts", |s, d| d.lift = s.lift),
        ("normal 0", |s, d| {
            d.normal[..2].copy_from_slice(&s.normal[..2])
        }),
        ("ring normals", |s, d| {
            d.normal[2..].copy_from_slice(&s.normal[2..])
        }),
    ];
    let mut sizes = [0usize; 8];
    let (mut geometry, mut attrs, mut splats, mut headers) = (0usize, 0usize, 0usize, 0usize);
    let mut level3 = 0usize;
    let mut shifts_seen = std::collections::BTreeMap::new();
    for i in 0..f.node_count() {
        if !f.is_packed(i) {
            continue;
        }
        let block = f.node_block(i);
        let n = f.nodes()[i].splat_count as usize;
        splats += n;
        *shifts_seen
            .entry(format!("{:?}", packed_shifts(block, n, stride).unwrap()))
            .or_insert(0) += 1;
        let count = 1 + stride / 4;
        let len = |k: usize| {
            let o = PACKED_HEADER_BYTES + 4 * k;
            u32::from_le_bytes(block[o..o + 4].try_into().unwrap()) as usize
        };
        let head = PACKED_HEADER_BYTES + 4 * count;
        headers += head;
        geometry += len(0);
        attrs += (1..count).map(len).sum::<usize>();
        let lanes: Vec<Lanes> =
            meshopt::decode_vertex_buffer(&block[head..head + len(0)], n).unwrap();
        level3 += meshopt::encode_vertex_buffer_level(&lanes, 3, Some(1))
            .unwrap()
            .len();
        for (g, (_, take)) in groups.iter().enumerate() {
            let only: Vec<Lanes> = lanes
                .iter()
                .map(|l| {
                    let mut d = Lanes::default();
                    take(l, &mut d);
                    d
                })
                .collect();
            sizes[g] += meshopt::encode_vertex_buffer_level(&only, 2, Some(1))
                .unwrap()
                .len();
        }
    }
    let per = |b: usize| b as f64 / splats.max(1) as f64;
    println!("{path}: {splats} packed splats");
    for (g, (name, _)) in groups.iter().enumerate() {
        println!("  {name:<14} {:6.2} B/splat", per(sizes[g]));
    }
    println!("  geometry stream {:6.2} B/splat", per(geometry));
    println!(
        "  attributes      {:6.2} B/splat ({} bytes raw)",
        per(attrs),
        stride
    );
    println!("  geometry at meshopt level 3 {:6.2} B/splat", per(level3));
    println!("  block headers   {:6.2} B/splat", per(headers));
    println!(
        "  file            {:6.2} B/splat",
        f.file_len() as f64 / f.splat_count() as f64
    );
    println!("  shifts (centre x y z, quat, omega, lift, normal): {shifts_seen:?}");
    // The entropy decoder alone (meshopt, the geometry streams), one core.
    let t = Instant::now();
    let mut out = 0usize;
    for _ in 0..5 {
        for i in (0..f.node_count()).filter(|&i| f.is_packed(i)) {
            let block = f.node_block(i);
            let n = f.nodes()[i].splat_count as usize;
            let o = PACKED_HEADER_BYTES;
            let g = u32::from_le_bytes(block[o..o + 4].try_into().unwrap()) as usize;
            let head = PACKED_HEADER_BYTES + 4 * (1 + stride / 4);
            let lanes: Vec<Lanes> =
                meshopt::decode_vertex_buffer(&block[head..head + g], n).unwrap();
            out += lanes.len() * 56;
        }
    }
    println!(
        "  meshopt geometry decode alone: {:.0} MB/s of 56-byte records",
        out as f64 / t.elapsed().as_secs_f64() / 1e6
    );
    // Native decode speed of the whole file, one core.
    let t = Instant::now();
    let mut out = 0usize;
    let reps = 5;
    for _ in 0..reps {
        for i in 0..f.node_count() {
            out += f.node_decoded(i).unwrap().records.len() * 56;
        }
    }
    let secs = t.elapsed().as_secs_f64();
    println!(
        "  decode: {:.0} MB/s of 56-byte records (one core, {reps} passes)",
        out as f64 / secs / 1e6
    );
}
