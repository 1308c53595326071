// octaplay's one shader module: splat and mesh vertex stages, one shared
// fragment stage (headlight Blinn-Phong, two-sided, or a normal pass), and a
// compute entry point that tests run to check the normal decode against the
// CPU's `octasplat_format::decode_normal`.
//
// The vertex inputs below mirror `player/src/layout.rs` (wgpu vertex buffer
// layouts) and `octasplat_format::Vertex` / `ChunkRecord` (the bytes on disk):
// change all three together.

struct Globals {
    view_proj: mat4x4<f32>,
    view: mat4x4<f32>,
    // xyz: the eye in the file's local frame.
    eye: vec4<f32>,
    // Linear RGB of the neutral material (files without colour, meshes).
    base_color: vec4<f32>,
    // 0: lit, 1: world-space normals as RGB, 2: view-space normals as RGB.
    mode: u32,
    // 1: draw every splat halved about its centre.
    half_splats: u32,
    // 0: none, 1: per splat (storage buffer), 2: per vertex (vertex buffer).
    color_mode: u32,
    _pad: u32,
};

@group(0) @binding(0) var<uniform> globals: Globals;
// Per-splat RGBA8 colours of the current buffer segment, indexed by
// vertex_index / 9 (vertex_index counts from the segment's first vertex).
@group(0) @binding(1) var<storage, read> splat_colors: array<u32>;

// One vertex record (12 bytes): octasplat_format::Vertex.
struct SplatVertex {
    // 21/21/22-bit quantized x/y/z within the chunk's bounds.
    @location(0) pos: vec2<u32>,
    // Octahedron-encoded normal, snorm16 x 2 (already converted to [-1, 1]).
    @location(1) oct: vec2<f32>,
};

// One chunk record (64-byte stride, per instance): octasplat_format::ChunkRecord.
struct ChunkInstance {
    @location(2) bounds_min: vec3<f32>,
    @location(3) bounds_max: vec3<f32>,
};

struct VertexOutput {
    @builtin(position) clip: vec4<f32>,
    @location(0) world_pos: vec3<f32>,
    @location(1) normal: vec3<f32>,
    // The provoking (first) vertex of every splat triangle is the centre, so
    // this is the centre's normal across the whole triangle.
    @location(2) @interpolate(flat) centre_normal: vec3<f32>,
    // 1 at the splat centre, 0 on the octagon ring (barycentric weight of the centre).
    @location(3) centre_weight: f32,
    @location(4) color: vec4<f32>,
};

// Octahedral decode, exactly octasplat_format::decode_normal (format/SPEC.md);
// `e` is the snorm16 pair already converted as max(c / 32767, -1).
fn decode_oct(e: vec2<f32>) -> vec3<f32> {
    var n = vec3<f32>(e.x, e.y, 1.0 - abs(e.x) - abs(e.y));
    let t = max(-n.z, 0.0);
    n.x += select(t, -t, n.x >= 0.0);
    n.y += select(t, -t, n.y >= 0.0);
    return normalize(n);
}

fn dequantize(q: vec2<u32>, bmin: vec3<f32>, bmax: vec3<f32>) -> vec3<f32> {
    let qx = q.x & 0x1FFFFFu;
    let qy = (q.x >> 21u) | ((q.y & 0x3FFu) << 11u);
    let qz = q.y >> 10u;
    let steps = vec3<f32>(2097151.0, 2097151.0, 4194303.0);
    return bmin + vec3<f32>(f32(qx), f32(qy), f32(qz)) * (bmax - bmin) / steps;
}

fn srgb_to_linear(c: vec3<f32>) -> vec3<f32> {
    let lo = c / 12.92;
    let hi = pow((c + 0.055) / 1.055, vec3<f32>(2.4));
    return select(hi, lo, c <= vec3<f32>(0.04045));
}

fn linear_to_srgb(c: vec3<f32>) -> vec3<f32> {
    let lo = c * 12.92;
    let hi = 1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(hi, lo, c <= vec3<f32>(0.0031308));
}

// `color` is linear RGBA.
fn splat_common(v: SplatVertex, inst: ChunkInstance, vi: u32, color: vec4<f32>) -> VertexOutput {
    let p = dequantize(v.pos, inst.bounds_min, inst.bounds_max);
    let n = decode_oct(v.oct);
    var out: VertexOutput;
    out.clip = globals.view_proj * vec4<f32>(p, 1.0);
    out.world_pos = p;
    out.normal = n;
    out.centre_normal = n;
    out.centre_weight = select(0.0, 1.0, vi % 9u == 0u);
    out.color = color;
    return out;
}

@vertex
fn vs_splat(v: SplatVertex, inst: ChunkInstance, @builtin(vertex_index) vi: u32) -> VertexOutput {
    var color = globals.base_color;
    if (globals.color_mode == 1u) {
        let rgba = unpack4x8unorm(splat_colors[vi / 9u]);
        color = vec4<f32>(srgb_to_linear(rgba.rgb), rgba.a);
    }
    return splat_common(v, inst, vi, color);
}

@vertex
fn vs_splat_vcolor(
    v: SplatVertex,
    inst: ChunkInstance,
    @location(4) rgba: vec4<f32>,
    @builtin(vertex_index) vi: u32,
) -> VertexOutput {
    return splat_common(v, inst, vi, vec4<f32>(srgb_to_linear(rgba.rgb), rgba.a));
}

@vertex
fn vs_mesh(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>) -> VertexOutput {
    var out: VertexOutput;
    out.clip = globals.view_proj * vec4<f32>(p, 1.0);
    out.world_pos = p;
    out.normal = n;
    out.centre_normal = n;
    out.centre_weight = 1.0;
    out.color = globals.base_color;
    return out;
}

// The one fragment stage of splats and meshes.
@fragment
fn fs_main(in: VertexOutput) -> @location(0) vec4<f32> {
    var n_raw = in.normal;
    if (globals.half_splats != 0u) {
        // The splat halved about its centre c is the part of each fan triangle
        // where the centre's barycentric weight is at least 1/2; there the
        // halved splat's interpolated normal is 2 * N(x) - n_c.
        if (in.centre_weight < 0.5) {
            discard;
        }
        n_raw = 2.0 * in.normal - in.centre_normal;
    }
    var n = normalize(n_raw);
    let v = normalize(globals.eye.xyz - in.world_pos);
    // Two-sided: a normal facing away from the eye is flipped.
    if (dot(n, v) < 0.0) {
        n = -n;
    }
    if (globals.mode == 1u) {
        return vec4<f32>(n * 0.5 + 0.5, 1.0);
    }
    if (globals.mode == 2u) {
        let nv = normalize((globals.view * vec4<f32>(n, 0.0)).xyz);
        return vec4<f32>(nv * 0.5 + 0.5, 1.0);
    }
    // Headlight Blinn-Phong: the light sits at the eye, so the half vector is v.
    let ndv = max(dot(n, v), 0.0);
    let diffuse = 0.15 + 0.85 * ndv;
    let specular = 0.25 * pow(ndv, 40.0);
    let lit = in.color.rgb * diffuse + vec3<f32>(specular);
    return vec4<f32>(linear_to_srgb(clamp(lit, vec3<f32>(0.0), vec3<f32>(1.0))), 1.0);
}

// Test entry point: decode packed snorm16x2 normals exactly as the vertex
// fetch (Snorm16x2) and decode_oct do.
@group(0) @binding(10) var<storage, read> test_oct_in: array<u32>;
@group(0) @binding(11) var<storage, read_write> test_oct_out: array<vec4<f32>>;

@compute @workgroup_size(64)
fn cs_decode_normals(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= arrayLength(&test_oct_in)) {
        return;
    }
    test_oct_out[i] = vec4<f32>(decode_oct(unpack2x16snorm(test_oct_in[i])), 0.0);
}
