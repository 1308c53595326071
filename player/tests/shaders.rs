//! Shaders: every WGSL file validates; the vertex inputs match the layouts;
//! the GPU record decode (the production decode functions, run by the
//! test-only `shaders/decode_test.wgsl`) equals the CPU's `SplatRecord::decode`.
//! Constants and uniform layouts: `gpu_contract.rs`.

use octasplat_testkit as common;

use octasplat_format::{RECORD_BYTES, RECORD_WORDS, SplatRecord};
use octasplat_player::layout::*;
use std::collections::BTreeMap;
use std::mem::size_of;
use std::path::Path;

fn shader_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders")
}

/// The test-only compute entry point `cs_decode_splats`, appended to the
/// production module (whose decode functions it calls).
const DECODE_TEST_SOURCE: &str = include_str!("../../shaders/decode_test.wgsl");

/// The production module followed by `decode_test.wgsl`.
fn decode_test_module_source() -> String {
    format!(
        "{}\n{DECODE_TEST_SOURCE}",
        octasplat_player::render::SHADER_SOURCE
    )
}

fn validate(src: &str, name: &str) -> naga::Module {
    octasplat_testkit::validate_wgsl(src, name)
}

#[test]
fn every_shader_parses_and_validates() {
    let mut found = 0;
    for entry in std::fs::read_dir(shader_dir()).expect("shaders/ exists") {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "wgsl") {
            let mut src = std::fs::read_to_string(&path).unwrap();
            // `*_test.wgsl` files are test-only additions to render.wgsl.
            if path.to_string_lossy().ends_with("_test.wgsl") {
                src = format!("{}\n{src}", octasplat_player::render::SHADER_SOURCE);
            }
            validate(&src, &path.display().to_string());
            found += 1;
        }
    }
    assert!(found > 0, "no .wgsl file in {}", shader_dir().display());
}

#[test]
fn splat_record_layout_covers_the_record_exactly() {
    assert_eq!(size_of::<SplatRecord>(), RECORD_BYTES);
    assert_eq!(RECORD_BYTES, 56);
    assert_eq!(SPLAT_LAYOUT.array_stride, RECORD_BYTES as u64);
    assert_eq!(SPLAT_LAYOUT.step_mode, wgpu::VertexStepMode::Instance);
    // Four attributes, in order, tiling the 56 bytes without gap or overlap.
    let a = SPLAT_LAYOUT.attributes;
    assert_eq!(a.len(), 4);
    let mut end = 0;
    for (k, attr) in a.iter().enumerate() {
        assert_eq!(attr.shader_location, k as u32);
        assert_eq!(attr.offset, end, "{attr:?}");
        end += attr.format.size();
    }
    assert_eq!(end, RECORD_BYTES as u64);
    assert_eq!(
        a.iter().map(|x| x.format).collect::<Vec<_>>(),
        [
            wgpu::VertexFormat::Uint32x4,
            wgpu::VertexFormat::Uint32x4,
            wgpu::VertexFormat::Uint32x4,
            wgpu::VertexFormat::Uint32x2,
        ]
    );
    // The attribute layout reads each attribute at its offset inside its stride.
    let c = AttrLayout {
        stride: 8,
        rgba: 4,
        intensity: 0,
        classification: 2,
        mask: 7,
    };
    assert!(c.is_direct());
    assert!(!AttrLayout { rgba: 1, ..c }.is_direct());
    let attrs = c.attributes();
    let l = c.buffer_layout(&attrs);
    assert_eq!((l.array_stride, l.attributes[0].offset), (8, 4));
    assert_eq!(l.step_mode, wgpu::VertexStepMode::Instance);
    assert_eq!(l.attributes[0].shader_location, LOC_COLOR);
    // Every attribute fits inside its stride.
    for l in [SPLAT_LAYOUT, l, MESH_POSITION_LAYOUT, MESH_NORMAL_LAYOUT] {
        for a in l.attributes {
            assert!(a.offset + a.format.size() <= l.array_stride, "{a:?}");
        }
    }
    // WebGL2 budget: at most 16 vertex attributes in the splat path.
    // (records + colour) ≤ 16 vertex attributes.
    assert!(SPLAT_LAYOUT.attributes.len() < 16);
}

/// (scalar kind, component count) a vertex format presents to the shader.
fn shader_view(f: wgpu::VertexFormat) -> (naga::ScalarKind, u32) {
    use naga::ScalarKind::*;
    use wgpu::VertexFormat as V;
    match f {
        V::Uint32x2 => (Uint, 2),
        V::Uint32x4 => (Uint, 4),
        V::Float32x3 => (Float, 3),
        V::Unorm8x4 => (Float, 4),
        V::Uint16 | V::Uint8 => (Uint, 1),
        other => panic!("add {other:?} to the test"),
    }
}

fn type_view(module: &naga::Module, ty: naga::Handle<naga::Type>) -> (naga::ScalarKind, u32) {
    match module.types[ty].inner {
        naga::TypeInner::Scalar(s) => (s.kind, 1),
        naga::TypeInner::Vector { size, scalar } => (scalar.kind, size as u32),
        ref other => panic!("unexpected input type {other:?}"),
    }
}

/// Locations and their shader types consumed by a vertex entry point.
fn inputs(module: &naga::Module, entry: &str) -> BTreeMap<u32, (naga::ScalarKind, u32)> {
    let ep = module
        .entry_points
        .iter()
        .find(|e| e.name == entry)
        .unwrap_or_else(|| panic!("no entry point {entry}"));
    let mut out = BTreeMap::new();
    let mut add = |binding: &Option<naga::Binding>, ty| {
        if let Some(naga::Binding::Location { location, .. }) = binding {
            out.insert(*location, type_view(module, ty));
        }
    };
    for arg in &ep.function.arguments {
        match &module.types[arg.ty].inner {
            naga::TypeInner::Struct { members, .. } => {
                for m in members {
                    add(&m.binding, m.ty);
                }
            }
            _ => add(&arg.binding, arg.ty),
        }
    }
    out
}

fn layout_inputs(
    layouts: &[wgpu::VertexBufferLayout<'_>],
) -> BTreeMap<u32, (naga::ScalarKind, u32)> {
    layouts
        .iter()
        .flat_map(|l| l.attributes.iter())
        .map(|a| (a.shader_location, shader_view(a.format)))
        .collect()
}

#[test]
fn wgsl_vertex_inputs_match_the_rust_layouts() {
    let module = validate(octasplat_player::render::SHADER_SOURCE, "render.wgsl");
    assert_eq!(inputs(&module, "vs_splat"), layout_inputs(&[SPLAT_LAYOUT]));
    assert!(
        !module
            .entry_points
            .iter()
            .any(|e| e.name == "vs_splat_color"),
        "one vertex entry point per attribute path: vs_splat_attrs"
    );
    for a in [
        octasplat_player::layout::AttrLayout::REPACKED,
        octasplat_player::layout::AttrLayout {
            stride: 12,
            rgba: 4,
            intensity: 2,
            classification: 9,
            mask: 7,
        },
    ] {
        let attrs = a.attributes();
        assert_eq!(
            inputs(&module, "vs_splat_attrs"),
            layout_inputs(&[SPLAT_LAYOUT, a.buffer_layout(&attrs)])
        );
    }
    // No storage buffers in the render path: every global is a uniform.
    for g in module.global_variables.iter() {
        let space = g.1.space;
        assert!(
            matches!(space, naga::AddressSpace::Uniform),
            "{:?} is {space:?}",
            g.1.name
        );
    }
    assert_eq!(
        inputs(&module, "vs_mesh"),
        layout_inputs(&[MESH_POSITION_LAYOUT, MESH_NORMAL_LAYOUT])
    );
}

/// Records to decode: encodings of sphere splats (many frames, lifts and
/// normals), extreme and random-but-valid splats, in one node box.
fn test_records() -> (Vec<SplatRecord>, [f32; 3], [f32; 3]) {
    let centre = glam::Vec3::new(0.5, -0.25, 2.0);
    let mut splats = octasplat_testkit::sphere_splats(2000, centre, 1.0, 0.07);
    splats.extend(octasplat_testkit::sphere_splats(300, centre, 1.0, 0.5));
    // Flat, anisotropic, tiny and large ones.
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    for k in 0..500 {
        let mut s = splats[k];
        s.omega = [
            next() * 0.2,
            next() * 0.05,
            next() * 0.3 + 1e-3,
            next() * 0.01,
        ];
        let m = s.omega.iter().fold(0f32, |a, &b| a.max(b));
        s.lift = [0, 1, 2, 3, 4, 5, 6, 7].map(|_| (next() * 2.0 - 1.0) * m * 0.5);
        splats.push(s);
    }
    let mut qmin = [f32::INFINITY; 3];
    let mut qmax = [f32::NEG_INFINITY; 3];
    for s in &splats {
        for a in 0..3 {
            qmin[a] = qmin[a].min(s.centre[a]);
            qmax[a] = qmax[a].max(s.centre[a]);
        }
    }
    let records = splats
        .iter()
        .map(|s| SplatRecord::encode(s, qmin, qmax))
        .collect();
    (records, qmin, qmax)
}

#[test]
fn gpu_record_decode_equals_cpu_decode() {
    let Some(h) = common::headless("gpu_record_decode_equals_cpu_decode", 8, 8) else {
        return;
    };
    let (records, qmin, qmax) = test_records();
    let source = decode_test_module_source();
    // The dispatch size comes from the shader's own `@workgroup_size`.
    let workgroup = validate(&source, "render.wgsl + decode_test.wgsl")
        .entry_points
        .iter()
        .find(|e| e.name == "cs_decode_splats")
        .expect("decode_test.wgsl defines cs_decode_splats")
        .workgroup_size;
    assert_eq!(workgroup[1..], [1, 1]);
    let gpu = h.gpu();
    use wgpu::util::DeviceExt;
    let d = &gpu.device;
    let input = d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::cast_slice(&records),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let node = octasplat_player::render::NodeUniforms {
        quant_min: [qmin[0], qmin[1], qmin[2], 0.0],
        quant_max: [qmax[0], qmax[1], qmax[2], 0.0],
    };
    let node_buf = d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::bytes_of(&node),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let verts = records.len() * 9;
    let out_size = (verts * 32) as u64;
    let output = d.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: out_size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let read = d.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: out_size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let module = d.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: None,
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let pipeline = d.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: None,
        layout: None,
        module: &module,
        entry_point: Some("cs_decode_splats"),
        compilation_options: Default::default(),
        cache: None,
    });
    let bg = d.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 10,
                resource: input.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 11,
                resource: output.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 12,
                resource: node_buf.as_entire_binding(),
            },
        ],
    });
    let mut enc = d.create_command_encoder(&Default::default());
    {
        let mut pass = enc.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bg, &[]);
        pass.dispatch_workgroups((verts as u32).div_ceil(workgroup[0]), 1, 1);
    }
    enc.copy_buffer_to_buffer(&output, 0, &read, 0, out_size);
    gpu.queue.submit([enc.finish()]);
    read.slice(..)
        .map_async(wgpu::MapMode::Read, |r| r.unwrap());
    d.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    let data = read.slice(..).get_mapped_range().unwrap();
    let out: &[[f32; 4]] = bytemuck::cast_slice(&data);
    let (mut worst_p, mut worst_n) = (0f32, 0f32);
    for (s, r) in records.iter().enumerate() {
        let cpu = r.decode(qmin, qmax);
        let pos = cpu.vertices();
        // The CPU's vertices are f64-exact; the shader's f32 sum may differ
        // by a few ulps of the coordinates (|p| ≤ 3.5 here: ulp ≈ 2.4e-7).
        for k in 0..9 {
            let g = out[2 * (9 * s + k)];
            let n = out[2 * (9 * s + k) + 1];
            let ep = (0..3).map(|a| (pos[k][a] - g[a]).abs()).fold(0.0, f32::max);
            let en = (0..3)
                .map(|a| (cpu.normals[k][a] - n[a]).abs())
                .fold(0.0, f32::max);
            assert!(
                ep < 2e-6,
                "splat {s} vertex {k}: cpu {:?} gpu {g:?}",
                pos[k]
            );
            assert!(
                en < 1e-5,
                "splat {s} normal {k}: cpu {:?} gpu {n:?}",
                cpu.normals[k]
            );
            worst_p = worst_p.max(ep);
            worst_n = worst_n.max(en);
        }
    }
    assert_eq!(RECORD_WORDS, 14);
    gpu.take_error().unwrap();
    println!(
        "{} records, worst position difference {worst_p:e}, worst normal difference {worst_n:e}",
        records.len()
    );
}
