//! Shaders: every WGSL file validates; the vertex inputs match the layouts;
//! the GPU normal decode equals the CPU's.

mod common;

use octasplat_format::{ChunkRecord, Vertex, decode_normal, encode_normal};
use octasplat_player::layout::*;
use std::collections::BTreeMap;
use std::mem::{offset_of, size_of};
use std::path::Path;

fn shader_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders")
}

fn validate(src: &str, name: &str) -> naga::Module {
    let module = naga::front::wgsl::parse_str(src)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(src)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(src)));
    module
}

#[test]
fn every_shader_parses_and_validates() {
    let mut found = 0;
    for entry in std::fs::read_dir(shader_dir()).expect("shaders/ exists") {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "wgsl") {
            let src = std::fs::read_to_string(&path).unwrap();
            validate(&src, &path.display().to_string());
            found += 1;
        }
    }
    assert!(found > 0, "no .wgsl file in {}", shader_dir().display());
}

#[test]
fn vertex_struct_size_equals_pipeline_stride() {
    assert_eq!(size_of::<Vertex>() as u64, VERTEX_LAYOUT.array_stride);
    assert_eq!(size_of::<Vertex>(), octasplat_format::VERTEX_BYTES);
    assert_eq!(size_of::<ChunkRecord>() as u64, CHUNK_LAYOUT.array_stride);
    // The chunk attributes read bounds_min at 0 and bounds_max at 16.
    assert_eq!(CHUNK_LAYOUT.attributes[0].offset, 0);
    assert_eq!(CHUNK_LAYOUT.attributes[1].offset, 16);
    assert_eq!(offset_of!(ChunkRecord, bounds_max), 16);
    assert_eq!(VERTEX_LAYOUT.attributes[1].offset, 8);
    assert_eq!(COLOR_LAYOUT.array_stride, 4);
    // Every attribute fits inside its stride.
    for l in [
        VERTEX_LAYOUT,
        CHUNK_LAYOUT,
        COLOR_LAYOUT,
        MESH_POSITION_LAYOUT,
        MESH_NORMAL_LAYOUT,
    ] {
        for a in l.attributes {
            assert!(a.offset + a.format.size() <= l.array_stride, "{a:?}");
        }
    }
}

/// (scalar kind, component count) a vertex format presents to the shader.
fn shader_view(f: wgpu::VertexFormat) -> (naga::ScalarKind, u32) {
    use naga::ScalarKind::*;
    use wgpu::VertexFormat as V;
    match f {
        V::Uint32x2 => (Uint, 2),
        V::Snorm16x2 => (Float, 2),
        V::Float32x3 => (Float, 3),
        V::Unorm8x4 => (Float, 4),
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
    assert_eq!(
        inputs(&module, "vs_splat"),
        layout_inputs(&[VERTEX_LAYOUT, CHUNK_LAYOUT])
    );
    assert_eq!(
        inputs(&module, "vs_splat_vcolor"),
        layout_inputs(&[VERTEX_LAYOUT, CHUNK_LAYOUT, COLOR_LAYOUT])
    );
    assert_eq!(
        inputs(&module, "vs_mesh"),
        layout_inputs(&[MESH_POSITION_LAYOUT, MESH_NORMAL_LAYOUT])
    );
}

#[test]
fn gpu_normal_decode_equals_cpu_decode() {
    let Some(h) = common::headless("gpu_normal_decode_equals_cpu_decode", 8, 8) else {
        return;
    };
    // Edge codes, every sign/extreme combination, encodings of many unit
    // vectors, and pseudo-random raw codes.
    let edges = [i16::MIN, -32767, -16384, -1, 0, 1, 16384, 32766, 32767];
    let mut codes: Vec<[i16; 2]> = edges
        .iter()
        .flat_map(|&a| edges.iter().map(move |&b| [a, b]))
        .collect();
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for _ in 0..20_000 {
        let r = next();
        codes.push([r as i16, (r >> 16) as i16]);
        let u = |x: u64| (x & 0xFFFF) as f32 / 32767.5 - 1.0;
        let n = [u(r >> 20), u(r >> 36), u(r >> 48)];
        codes.push(encode_normal(n));
    }
    let gpu = h.gpu();
    let packed: Vec<u32> = codes
        .iter()
        .map(|c| u32::from(c[0] as u16) | (u32::from(c[1] as u16) << 16))
        .collect();
    use wgpu::util::DeviceExt;
    let d = &gpu.device;
    let input = d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::cast_slice(&packed),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let out_size = (codes.len() * 16) as u64;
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
        source: wgpu::ShaderSource::Wgsl(octasplat_player::render::SHADER_SOURCE.into()),
    });
    let pipeline = d.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: None,
        layout: None,
        module: &module,
        entry_point: Some("cs_decode_normals"),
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
        ],
    });
    let mut enc = d.create_command_encoder(&Default::default());
    {
        let mut pass = enc.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bg, &[]);
        pass.dispatch_workgroups((codes.len() as u32).div_ceil(64), 1, 1);
    }
    enc.copy_buffer_to_buffer(&output, 0, &read, 0, out_size);
    gpu.queue.submit([enc.finish()]);
    read.slice(..)
        .map_async(wgpu::MapMode::Read, |r| r.unwrap());
    d.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    let data = read.slice(..).get_mapped_range().unwrap();
    let gpu_normals: &[[f32; 4]] = bytemuck::cast_slice(&data);
    let mut worst = 0f32;
    for (c, g) in codes.iter().zip(gpu_normals) {
        let cpu = decode_normal(*c);
        let err = (0..3).map(|k| (cpu[k] - g[k]).abs()).fold(0.0, f32::max);
        assert!(err < 1e-5, "code {c:?}: cpu {cpu:?} gpu {g:?}");
        worst = worst.max(err);
    }
    gpu.take_error().unwrap();
    println!(
        "{} codes, worst component difference {worst:e}",
        codes.len()
    );
}
