// Test only, never part of a pipeline the player builds: appended to
// `shaders/render.wgsl` (whose `decode_vertex`, `Node` and `RECORD_WORDS` it
// uses, so the GPU decode tested is the production one) by
// `player/tests/shaders.rs`, which runs it on the CPU adapter and compares
// every decoded vertex with `octasplat_format::SplatRecord::decode`.
//
// Decode every vertex of the records in `test_records` (RECORD_WORDS words
// each, node box in `test_box`) exactly as the vertex stage does. Output per
// vertex: position (xyz), then normal (xyz), as two vec4s.

// Vertices per splat, the centre and the octagon ring (codec.rs VERTS_PER_SPLAT).
const VERTS_PER_SPLAT: u32 = 9u;
// Invocations per workgroup (player/tests/shaders.rs DECODE_WORKGROUP_SIZE).
const DECODE_WORKGROUP_SIZE: u32 = 64u;

@group(0) @binding(10) var<storage, read> test_records: array<u32>;
@group(0) @binding(11) var<storage, read_write> test_out: array<vec4<f32>>;
@group(0) @binding(12) var<uniform> test_box: Node;

@compute @workgroup_size(DECODE_WORKGROUP_SIZE)
fn cs_decode_splats(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    let n = arrayLength(&test_records) / RECORD_WORDS;
    if (i >= n * VERTS_PER_SPLAT) {
        return;
    }
    let s = i / VERTS_PER_SPLAT;
    var w: array<u32, RECORD_WORDS>;
    for (var k = 0u; k < RECORD_WORDS; k++) {
        w[k] = test_records[s * RECORD_WORDS + k];
    }
    let d = decode_vertex(&w, test_box.quant_min.xyz, test_box.quant_max.xyz, i % VERTS_PER_SPLAT);
    test_out[2u * i] = vec4<f32>(d.position, 0.0);
    test_out[2u * i + 1u] = vec4<f32>(d.normal, 0.0);
}
