// octaplay's one shader module: the splat vertex stages (which decode the
// file's 56-byte v2 splat records), a plain triangle-mesh vertex stage and
// one shared fragment stage (headlight Blinn-Phong, two-sided, or a normal
// pass). Tests append `shaders/decode_test.wgsl`, a compute entry point over
// the decode functions below, to check the GPU decode against the CPU's
// `octasplat_format::SplatRecord::decode`.
//
// The splat path is WebGL2-compatible: the records arrive as a per-instance
// vertex buffer (no storage buffers), one instance per splat, and the shared
// 24-entry index buffer draws vertex ids 0..8 of each splat's octagon fan.
//
// The GPU contract: every module-scope `const` below has a Rust constant of
// the same name (the record's bit layout in `format/src/codec.rs`, colour and
// shading codes in `player/src/render.rs`, attribute bits in
// `player/src/layout.rs`), and the uniform structs and the instance struct
// mirror `player/src/render.rs` `Globals` / `NodeUniforms` and
// `player/src/layout.rs` `SPLAT_LAYOUT`. `player/tests/gpu_contract.rs`
// compares them all on the CPU (naga); a constant only the shader needs goes
// on that test's allow-list.

// Shading (`Globals.mode`, player/src/render.rs `Shading`).
const SHADING_LIT: u32 = 0u;
const SHADING_WORLD_NORMALS: u32 = 1u;
const SHADING_VIEW_NORMALS: u32 = 2u;
// Colour modes (`Globals.color_mode`, player/src/render.rs `ColorMode::code`).
const COLOR_MODE_RGB: u32 = 0u;
const COLOR_MODE_INTENSITY: u32 = 1u;
const COLOR_MODE_CLASSIFICATION: u32 = 2u;
const COLOR_MODE_ELEVATION: u32 = 3u;
const COLOR_MODE_NORMAL: u32 = 4u;
const COLOR_MODE_NONE: u32 = 5u;
// Bits of `Globals.attr_mask` (player/src/layout.rs): attributes in slot 1.
const ATTR_RGBA: u32 = 1u;
const ATTR_INTENSITY: u32 = 2u;
const ATTR_CLASSIFICATION: u32 = 4u;

struct Globals {
    view_proj: mat4x4<f32>,
    view: mat4x4<f32>,
    // xyz: the eye in the file's local frame.
    eye: vec4<f32>,
    // Linear RGB of the neutral material (files without colour, meshes).
    base_color: vec4<f32>,
    // SHADING_*: lit, world-space normals as RGB, view-space normals as RGB.
    mode: u32,
    // 1: draw every splat halved about its centre.
    half_splats: u32,
    // Colour, COLOR_MODE_*: rgb, intensity, classification, elevation,
    // normal, none (neutral material).
    color_mode: u32,
    // Attributes present in slot 1: ATTR_* bits.
    attr_mask: u32,
    // xyz: unit up axis of the elevation ramp.
    up: vec4<f32>,
    // x, y: elevation range along `up`; z: intensity scale (1 / 65535).
    ramp: vec4<f32>,
};

// Per-node uniforms (one 256-byte slot per node, bound with a dynamic offset):
// player/src/render.rs `NodeUniforms`.
struct Node {
    // xyz: minimum corner of the node's centre quantization box.
    quant_min: vec4<f32>,
    // xyz: maximum corner.
    quant_max: vec4<f32>,
};

@group(0) @binding(0) var<uniform> globals: Globals;
@group(1) @binding(0) var<uniform> node: Node;

// One 56-byte splat record (octasplat_format::SplatRecord), per instance, as
// 14 little-endian u32 words.
struct SplatRecord {
    @location(0) w0: vec4<u32>,
    @location(1) w1: vec4<u32>,
    @location(2) w2: vec4<u32>,
    @location(3) w3: vec2<u32>,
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

// ---- Record decode: exactly `SplatRecord::decode` (format/src/codec.rs), in f32.

// 32-bit words of one record (codec.rs RECORD_WORDS).
const RECORD_WORDS: u32 = 14u;
// First bit and width of each field (codec.rs BIT_*, *_BITS, FIELDS), and
// the divisors of the quantized fields (codec.rs *_MAX).
const BIT_POSITION = array<u32, 3>(0u, 21u, 42u);
const POSITION_BITS = array<u32, 3>(21u, 21u, 22u);
const POSITION_MAX = vec3<f32>(2097151.0, 2097151.0, 4194303.0);
const BIT_QUAT_IDX: u32 = 64u;
const QUAT_IDX_BITS: u32 = 2u;
const BIT_QUAT: u32 = 66u;
const QUAT_BITS: u32 = 16u;
const QUAT_MAX: f32 = 32767.0;
// 1/√2, a stored component at QUAT_MAX (codec.rs QUAT_SCALE).
const QUAT_SCALE: f32 = 0.7071067811865476;
const BIT_SCALE: u32 = 114u;
const SCALE_BITS: u32 = 12u;
const SCALE_SHIFT: u32 = 19u;
const BIT_OMEGA: u32 = 126u;
const OMEGA_BITS: u32 = 13u;
const OMEGA_MAX: f32 = 8191.0;
const BIT_LIFT_RANGE: u32 = 178u;
const LIFT_RANGE_BITS: u32 = 4u;
const BIT_LIFT: u32 = 182u;
const LIFT_BITS: u32 = 13u;
const LIFT_MAX: f32 = 4095.0;
const BIT_NORMAL: u32 = 286u;
const NORMAL_BITS: u32 = 9u;
const NORMAL_MAX: f32 = 255.0;
// Lift range per code, a multiple of the scale: 2 · 2^(−m/3) (codec.rs LIFT_RANGE).
const LIFT_RANGE = array<f32, 16>(
    2.0, 1.5874011, 1.259921, 1.0, 0.7937005, 0.6299605, 0.5, 0.39685026,
    0.31498026, 0.25, 0.19842513, 0.15749013, 0.125, 0.099212565, 0.07874506, 0.0625,
);
// tan 22.5° = √2 − 1, correctly rounded: one f32 ulp above codec.rs S
// (f32 √2 − 1), a difference gpu_contract.rs pins (changing either side
// changes rendered pixels or encoded bytes).
const S: f32 = 0.41421356237309515;

// `width` (1..=32) bits starting at bit `bit` of the 448-bit record; a field
// may straddle two words.
fn get_bits(w: ptr<function, array<u32, RECORD_WORDS>>, bit: u32, width: u32) -> u32 {
    let i = bit >> 5u;
    let s = bit & 31u;
    var v = (*w)[i] >> s;
    if (s != 0u && s + width > 32u) {
        v = v | ((*w)[i + 1u] << (32u - s));
    }
    if (width == 32u) {
        return v;
    }
    return v & ((1u << width) - 1u);
}

// A two's complement field, sign-extended.
fn get_signed(w: ptr<function, array<u32, RECORD_WORDS>>, bit: u32, width: u32) -> i32 {
    let v = get_bits(w, bit, width);
    return bitcast<i32>(v << (32u - width)) >> (32u - width);
}

// The splat's tangent frame [κ1, κ2, n] from its smallest-three quaternion.
fn decode_frame(w: ptr<function, array<u32, RECORD_WORDS>>) -> mat3x3<f32> {
    let idx = get_bits(w, BIT_QUAT_IDX, QUAT_IDX_BITS);
    let a = max(f32(get_signed(w, BIT_QUAT, QUAT_BITS)) / QUAT_MAX, -1.0) * QUAT_SCALE;
    let b = max(f32(get_signed(w, BIT_QUAT + QUAT_BITS, QUAT_BITS)) / QUAT_MAX, -1.0) * QUAT_SCALE;
    let c = max(f32(get_signed(w, BIT_QUAT + 2u * QUAT_BITS, QUAT_BITS)) / QUAT_MAX, -1.0) * QUAT_SCALE;
    let big = sqrt(max(1.0 - a * a - b * b - c * c, 0.0));
    var q: vec4<f32>;
    if (idx == 0u) {
        q = vec4<f32>(big, a, b, c);
    } else if (idx == 1u) {
        q = vec4<f32>(a, big, b, c);
    } else if (idx == 2u) {
        q = vec4<f32>(a, b, big, c);
    } else {
        q = vec4<f32>(a, b, c, big);
    }
    q = q / sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
    let x = q.x;
    let y = q.y;
    let z = q.z;
    let qw = q.w;
    return mat3x3<f32>(
        vec3<f32>(1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + qw * z), 2.0 * (x * z - qw * y)),
        vec3<f32>(2.0 * (x * y - qw * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z + qw * x)),
        vec3<f32>(2.0 * (x * z + qw * y), 2.0 * (y * z - qw * x), 1.0 - 2.0 * (x * x + y * y)),
    );
}

// Vertex normal j (0 = centre, 1..8 = ring), hemi-octahedral in the frame.
fn decode_normal(w: ptr<function, array<u32, RECORD_WORDS>>, frame: mat3x3<f32>, j: u32) -> vec3<f32> {
    let bit = BIT_NORMAL + 2u * NORMAL_BITS * j;
    let u = max(f32(get_signed(w, bit, NORMAL_BITS)) / NORMAL_MAX, -1.0);
    let v = max(f32(get_signed(w, bit + NORMAL_BITS, NORMAL_BITS)) / NORMAL_MAX, -1.0);
    let px = 0.5 * (u + v);
    let py = 0.5 * (u - v);
    let pz = 1.0 - abs(px) - abs(py);
    let l = sqrt(px * px + py * py + pz * pz);
    let local = vec3<f32>(px / l, py / l, pz / l);
    return frame[0] * local.x + frame[1] * local.y + frame[2] * local.z;
}

struct Decoded {
    position: vec3<f32>,
    normal: vec3<f32>,
    centre_normal: vec3<f32>,
};

// Vertex `vi` (0 = centre, 1..8 = ring, `ring(ω)` order) of the splat whose
// record is `w`, in a node with centre quantization box [qmin, qmax].
fn decode_vertex(w: ptr<function, array<u32, RECORD_WORDS>>, qmin: vec3<f32>, qmax: vec3<f32>, vi: u32) -> Decoded {
    let q = vec3<f32>(
        f32(get_bits(w, BIT_POSITION[0], POSITION_BITS[0])),
        f32(get_bits(w, BIT_POSITION[1], POSITION_BITS[1])),
        f32(get_bits(w, BIT_POSITION[2], POSITION_BITS[2])),
    );
    let centre = qmin + q * (qmax - qmin) / POSITION_MAX;
    let frame = decode_frame(w);
    var out: Decoded;
    out.centre_normal = decode_normal(w, frame, 0u);
    out.normal = decode_normal(w, frame, vi);
    out.position = centre;
    if (vi == 0u) {
        return out;
    }
    let scale = bitcast<f32>(get_bits(w, BIT_SCALE, SCALE_BITS) << SCALE_SHIFT);
    let w1 = f32(get_bits(w, BIT_OMEGA, OMEGA_BITS)) / OMEGA_MAX * scale;
    let w2 = f32(get_bits(w, BIT_OMEGA + OMEGA_BITS, OMEGA_BITS)) / OMEGA_MAX * scale;
    let w3 = f32(get_bits(w, BIT_OMEGA + 2u * OMEGA_BITS, OMEGA_BITS)) / OMEGA_MAX * scale;
    let w4 = f32(get_bits(w, BIT_OMEGA + 3u * OMEGA_BITS, OMEGA_BITS)) / OMEGA_MAX * scale;
    // ring(ω), codec.rs.
    var xy: vec2<f32>;
    switch (vi) {
        case 1u: { xy = vec2<f32>(w1, -S * w4); }
        case 2u: { xy = vec2<f32>(w1, S * w2); }
        case 3u: { xy = vec2<f32>(S * w1, w2); }
        case 4u: { xy = vec2<f32>(-S * w3, w2); }
        case 5u: { xy = vec2<f32>(-w3, S * w2); }
        case 6u: { xy = vec2<f32>(-w3, -S * w4); }
        case 7u: { xy = vec2<f32>(-S * w3, -w4); }
        default: { xy = vec2<f32>(S * w1, -w4); }
    }
    var ranges = LIFT_RANGE;
    let range = ranges[get_bits(w, BIT_LIFT_RANGE, LIFT_RANGE_BITS)] * scale;
    let lift = max(f32(get_signed(w, BIT_LIFT + LIFT_BITS * (vi - 1u), LIFT_BITS)) / LIFT_MAX, -1.0) * range;
    out.position = centre + xy.x * frame[0] + xy.y * frame[1] + lift * frame[2];
    return out;
}

fn record_words(r: SplatRecord) -> array<u32, RECORD_WORDS> {
    return array<u32, RECORD_WORDS>(
        r.w0.x, r.w0.y, r.w0.z, r.w0.w,
        r.w1.x, r.w1.y, r.w1.z, r.w1.w,
        r.w2.x, r.w2.y, r.w2.z, r.w2.w,
        r.w3.x, r.w3.y,
    );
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

// Viridis, a perceptual ramp (polynomial fit of matplotlib's table), sRGB
// in, linear out; t in 0..1.
fn viridis(t_in: f32) -> vec3<f32> {
    let t = clamp(t_in, 0.0, 1.0);
    let c0 = vec3<f32>(0.2777273272234177, 0.005407344544966578, 0.3340998053353061);
    let c1 = vec3<f32>(0.1050930431085774, 1.404613529898575, 1.384590162594685);
    let c2 = vec3<f32>(-0.3308618287255563, 0.214847559468213, 0.09509516302823659);
    let c3 = vec3<f32>(-4.634230498983486, -5.799100973351585, -19.33244095627987);
    let c4 = vec3<f32>(6.228269936347081, 14.17993336680509, 56.69055260068105);
    let c5 = vec3<f32>(4.776384997670288, -13.74514537774601, -65.35303263337234);
    let c6 = vec3<f32>(-5.435455855934631, 4.645852612178535, 26.3124352495832);
    let srgb = c0 + t * (c1 + t * (c2 + t * (c3 + t * (c4 + t * (c5 + t * c6)))));
    return srgb_to_linear(clamp(srgb, vec3<f32>(0.0), vec3<f32>(1.0)));
}

// ASPRS LAS 1.4 standard classes 0..18 (sRGB), the usual viewer palette;
// other classes: teal.
fn class_color(c: u32) -> vec3<f32> {
    var lut = array<vec3<f32>, 19>(
        vec3<f32>(0.75, 0.75, 0.75), // 0 created, never classified
        vec3<f32>(0.60, 0.60, 0.60), // 1 unclassified
        vec3<f32>(0.63, 0.42, 0.22), // 2 ground
        vec3<f32>(0.55, 0.85, 0.35), // 3 low vegetation
        vec3<f32>(0.20, 0.70, 0.20), // 4 medium vegetation
        vec3<f32>(0.05, 0.45, 0.10), // 5 high vegetation
        vec3<f32>(0.90, 0.30, 0.20), // 6 building
        vec3<f32>(1.00, 0.00, 1.00), // 7 low point (noise)
        vec3<f32>(1.00, 0.00, 0.00), // 8 reserved (model key point)
        vec3<f32>(0.15, 0.40, 0.95), // 9 water
        vec3<f32>(0.45, 0.30, 0.45), // 10 rail
        vec3<f32>(0.30, 0.30, 0.30), // 11 road surface
        vec3<f32>(1.00, 1.00, 0.00), // 12 reserved (overlap)
        vec3<f32>(0.95, 0.80, 0.40), // 13 wire guard (shield)
        vec3<f32>(1.00, 0.60, 0.00), // 14 wire conductor (phase)
        vec3<f32>(0.80, 0.60, 0.90), // 15 transmission tower
        vec3<f32>(0.95, 0.90, 0.60), // 16 wire-structure connector
        vec3<f32>(0.50, 0.35, 0.25), // 17 bridge deck
        vec3<f32>(0.85, 0.10, 0.55), // 18 high noise
    );
    if (c < 19u) {
        return srgb_to_linear(lut[c]);
    }
    return srgb_to_linear(vec3<f32>(0.30, 0.60, 0.60));
}

// The linear colour of a splat vertex at `pos` with `normal` for the
// current colour mode; `rgba` (linear), `intensity` and `class` are valid
// where `globals.attr_mask` says so.
fn splat_color(pos: vec3<f32>, normal: vec3<f32>, rgba: vec4<f32>, intensity: u32, classification: u32) -> vec4<f32> {
    let m = globals.color_mode;
    if (m == COLOR_MODE_RGB && (globals.attr_mask & ATTR_RGBA) != 0u) {
        return rgba;
    }
    if (m == COLOR_MODE_INTENSITY && (globals.attr_mask & ATTR_INTENSITY) != 0u) {
        return vec4<f32>(viridis(f32(intensity) * globals.ramp.z), 1.0);
    }
    if (m == COLOR_MODE_CLASSIFICATION && (globals.attr_mask & ATTR_CLASSIFICATION) != 0u) {
        return vec4<f32>(class_color(classification), 1.0);
    }
    if (m == COLOR_MODE_ELEVATION) {
        let e = dot(pos, globals.up.xyz);
        return vec4<f32>(viridis((e - globals.ramp.x) / (globals.ramp.y - globals.ramp.x)), 1.0);
    }
    if (m == COLOR_MODE_NORMAL) {
        return vec4<f32>(srgb_to_linear(normal * 0.5 + 0.5), 1.0);
    }
    // COLOR_MODE_NONE, or the mode's attribute is absent.
    return globals.base_color;
}

// `color` is linear RGBA; `intensity` and `class` as in `splat_color`.
fn splat_common(r: SplatRecord, vi: u32, color: vec4<f32>, intensity: u32, classification: u32) -> VertexOutput {
    var w = record_words(r);
    let d = decode_vertex(&w, node.quant_min.xyz, node.quant_max.xyz, vi);
    var out: VertexOutput;
    out.clip = globals.view_proj * vec4<f32>(d.position, 1.0);
    out.world_pos = d.position;
    out.normal = d.normal;
    out.centre_normal = d.centre_normal;
    out.centre_weight = select(0.0, 1.0, vi == 0u);
    out.color = splat_color(d.position, d.normal, color, intensity, classification);
    return out;
}

// Files without colour: the neutral material (or elevation, normal colour).
@vertex
fn vs_splat(r: SplatRecord, @builtin(vertex_index) vi: u32) -> VertexOutput {
    return splat_common(r, vi, globals.base_color, 0u, 0u);
}

// Files with any of `rgba8` (sRGB, straight alpha), `intensity`,
// `classification` (player/src/layout.rs AttrLayout): per instance.
@vertex
fn vs_splat_attrs(
    r: SplatRecord,
    @location(4) rgba: vec4<f32>,
    @location(5) intensity: u32,
    @location(6) classification: u32,
    @builtin(vertex_index) vi: u32,
) -> VertexOutput {
    return splat_common(r, vi, vec4<f32>(srgb_to_linear(rgba.rgb), rgba.a), intensity, classification);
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
    if (globals.mode == SHADING_WORLD_NORMALS) {
        return vec4<f32>(n * 0.5 + 0.5, 1.0);
    }
    if (globals.mode == SHADING_VIEW_NORMALS) {
        let nv = normalize((globals.view * vec4<f32>(n, 0.0)).xyz);
        return vec4<f32>(nv * 0.5 + 0.5, 1.0);
    }
    // SHADING_LIT, headlight Blinn-Phong: the light sits at the eye, so the half vector is v.
    let ndv = max(dot(n, v), 0.0);
    let diffuse = 0.15 + 0.85 * ndv;
    let specular = 0.25 * pow(ndv, 40.0);
    let lit = in.color.rgb * diffuse + vec3<f32>(specular);
    return vec4<f32>(linear_to_srgb(clamp(lit, vec3<f32>(0.0), vec3<f32>(1.0))), 1.0);
}
