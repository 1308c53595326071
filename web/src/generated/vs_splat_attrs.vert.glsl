#version 300 es

precision highp float;
precision highp int;

struct Globals {
    mat4x4 view_proj;
    mat4x4 view;
    vec4 eye;
    vec4 base_color;
    uint mode;
    uint half_splats;
    uint color_mode;
    uint attr_mask;
    vec4 up;
    vec4 ramp;
};
struct Node {
    vec4 quant_min;
    vec4 quant_max;
};
struct SplatRecord {
    uvec4 w0_;
    uvec4 w1_;
    uvec4 w2_;
    uvec2 w3_;
};
struct VertexOutput {
    vec4 clip;
    vec3 world_pos;
    vec3 normal;
    vec3 centre_normal;
    float centre_weight;
    vec4 color;
};
struct Decoded {
    vec3 position;
    vec3 normal;
    vec3 centre_normal;
};
const uint SHADING_LIT = 0u;
const uint SHADING_WORLD_NORMALS = 1u;
const uint SHADING_VIEW_NORMALS = 2u;
const uint COLOR_MODE_RGB = 0u;
const uint COLOR_MODE_INTENSITY = 1u;
const uint COLOR_MODE_CLASSIFICATION = 2u;
const uint COLOR_MODE_ELEVATION = 3u;
const uint COLOR_MODE_NORMAL = 4u;
const uint COLOR_MODE_NONE = 5u;
const uint ATTR_RGBA = 1u;
const uint ATTR_INTENSITY = 2u;
const uint ATTR_CLASSIFICATION = 4u;
const uint RECORD_WORDS = 14u;
const uint BIT_POSITION[3] = uint[3](0u, 21u, 42u);
const uint POSITION_BITS[3] = uint[3](21u, 21u, 22u);
const vec3 POSITION_MAX = vec3(2097151.0, 2097151.0, 4194303.0);
const uint BIT_QUAT_IDX = 64u;
const uint QUAT_IDX_BITS = 2u;
const uint BIT_QUAT = 66u;
const uint QUAT_BITS = 16u;
const float QUAT_MAX = 32767.0;
const float QUAT_SCALE = 0.70710677;
const uint BIT_SCALE = 114u;
const uint SCALE_BITS = 12u;
const uint SCALE_SHIFT = 19u;
const uint BIT_OMEGA = 126u;
const uint OMEGA_BITS = 13u;
const float OMEGA_MAX = 8191.0;
const uint BIT_LIFT_RANGE = 178u;
const uint LIFT_RANGE_BITS = 4u;
const uint BIT_LIFT = 182u;
const uint LIFT_BITS = 13u;
const float LIFT_MAX = 4095.0;
const uint BIT_NORMAL = 286u;
const uint NORMAL_BITS = 9u;
const float NORMAL_MAX = 255.0;
const float LIFT_RANGE[16] = float[16](2.0, 1.5874012, 1.259921, 1.0, 0.7937005, 0.6299605, 0.5, 0.39685026, 0.31498027, 0.25, 0.19842513, 0.15749013, 0.125, 0.099212565, 0.07874506, 0.0625);
const float S = 0.41421357;

layout(std140) uniform Globals_block_0Vertex { Globals _group_0_binding_0_vs; };

layout(std140) uniform Node_block_1Vertex { Node _group_1_binding_0_vs; };

layout(location = 0) in uvec4 _p2vs_location0;
layout(location = 1) in uvec4 _p2vs_location1;
layout(location = 2) in uvec4 _p2vs_location2;
layout(location = 3) in uvec2 _p2vs_location3;
layout(location = 4) in vec4 _p2vs_location4;
layout(location = 5) in uint _p2vs_location5;
layout(location = 6) in uint _p2vs_location6;
smooth out vec3 _vs2fs_location0;
smooth out vec3 _vs2fs_location1;
flat out vec3 _vs2fs_location2;
smooth out float _vs2fs_location3;
smooth out vec4 _vs2fs_location4;

uint get_bits(inout uint w[14], uint bit, uint width) {
    uint v = 0u;
    bool local = false;
    uint i = (bit >> 5u);
    uint s = (bit & 31u);
    uint _e8 = w[i];
    v = (_e8 >> s);
    if ((s != 0u)) {
        local = ((s + width) > 32u);
    } else {
        local = false;
    }
    bool _e19 = local;
    if (_e19) {
        uint _e20 = v;
        uint _e24 = w[(i + 1u)];
        v = (_e20 | (_e24 << (32u - s)));
    }
    if ((width == 32u)) {
        uint _e31 = v;
        return _e31;
    }
    uint _e32 = v;
    return (_e32 & ((1u << width) - 1u));
}

int get_signed(inout uint w_1[14], uint bit_1, uint width_1) {
    uint _e3 = get_bits(w_1, bit_1, width_1);
    return (int((_e3 << (32u - width_1))) >> (32u - width_1));
}

mat3x3 decode_frame(inout uint w_2[14]) {
    vec4 q = vec4(0.0);
    uint _e3 = get_bits(w_2, BIT_QUAT_IDX, QUAT_IDX_BITS);
    int _e6 = get_signed(w_2, BIT_QUAT, QUAT_BITS);
    float a = (max((float(_e6) / QUAT_MAX), -1.0) * QUAT_SCALE);
    int _e16 = get_signed(w_2, 82u, QUAT_BITS);
    float b = (max((float(_e16) / QUAT_MAX), -1.0) * QUAT_SCALE);
    int _e26 = get_signed(w_2, 98u, QUAT_BITS);
    float c_3 = (max((float(_e26) / QUAT_MAX), -1.0) * QUAT_SCALE);
    float big = sqrt(max((((1.0 - (a * a)) - (b * b)) - (c_3 * c_3)), 0.0));
    if ((_e3 == 0u)) {
        q = vec4(big, a, b, c_3);
    } else {
        if ((_e3 == 1u)) {
            q = vec4(a, big, b, c_3);
        } else {
            if ((_e3 == 2u)) {
                q = vec4(a, b, big, c_3);
            } else {
                q = vec4(a, b, c_3, big);
            }
        }
    }
    vec4 _e55 = q;
    float _e57 = q.x;
    float _e59 = q.x;
    float _e62 = q.y;
    float _e64 = q.y;
    float _e68 = q.z;
    float _e70 = q.z;
    float _e74 = q.w;
    float _e76 = q.w;
    q = (_e55 / vec4(sqrt(((((_e57 * _e59) + (_e62 * _e64)) + (_e68 * _e70)) + (_e74 * _e76)))));
    float x = q.x;
    float y = q.y;
    float z = q.z;
    float qw = q.w;
    return mat3x3(vec3((1.0 - (2.0 * ((y * y) + (z * z)))), (2.0 * ((x * y) + (qw * z))), (2.0 * ((x * z) - (qw * y)))), vec3((2.0 * ((x * y) - (qw * z))), (1.0 - (2.0 * ((x * x) + (z * z)))), (2.0 * ((y * z) + (qw * x)))), vec3((2.0 * ((x * z) + (qw * y))), (2.0 * ((y * z) - (qw * x))), (1.0 - (2.0 * ((x * x) + (y * y))))));
}

vec3 decode_normal(inout uint w_3[14], mat3x3 frame, uint j) {
    uint bit_2 = (BIT_NORMAL + (18u * j));
    int _e8 = get_signed(w_3, bit_2, NORMAL_BITS);
    float u = max((float(_e8) / NORMAL_MAX), -1.0);
    int _e17 = get_signed(w_3, (bit_2 + NORMAL_BITS), NORMAL_BITS);
    float v_1 = max((float(_e17) / NORMAL_MAX), -1.0);
    float px = (0.5 * (u + v_1));
    float py = (0.5 * (u - v_1));
    float pz = ((1.0 - abs(px)) - abs(py));
    float l = sqrt((((px * px) + (py * py)) + (pz * pz)));
    vec3 local_4 = vec3((px / l), (py / l), (pz / l));
    return (((frame[0] * local_4.x) + (frame[1] * local_4.y)) + (frame[2] * local_4.z));
}

Decoded decode_vertex(inout uint w_4[14], vec3 qmin, vec3 qmax, uint vi_2) {
    Decoded out_1 = Decoded(vec3(0.0), vec3(0.0), vec3(0.0));
    vec2 xy = vec2(0.0);
    float ranges[16] = LIFT_RANGE;
    uint _e6 = get_bits(w_4, 0u, 21u);
    uint _e10 = get_bits(w_4, 21u, 21u);
    uint _e14 = get_bits(w_4, 42u, 22u);
    vec3 q_1 = vec3(float(_e6), float(_e10), float(_e14));
    vec3 centre = (qmin + ((q_1 * (qmax - qmin)) / POSITION_MAX));
    mat3x3 _e22 = decode_frame(w_4);
    vec3 _e26 = decode_normal(w_4, _e22, 0u);
    out_1.centre_normal = _e26;
    vec3 _e28 = decode_normal(w_4, _e22, vi_2);
    out_1.normal = _e28;
    out_1.position = centre;
    if ((vi_2 == 0u)) {
        Decoded _e32 = out_1;
        return _e32;
    }
    uint _e35 = get_bits(w_4, BIT_SCALE, SCALE_BITS);
    float scale = uintBitsToFloat((_e35 << SCALE_SHIFT));
    uint _e41 = get_bits(w_4, BIT_OMEGA, OMEGA_BITS);
    float w1_ = ((float(_e41) / OMEGA_MAX) * scale);
    uint _e48 = get_bits(w_4, 139u, OMEGA_BITS);
    float w2_ = ((float(_e48) / OMEGA_MAX) * scale);
    uint _e55 = get_bits(w_4, 152u, OMEGA_BITS);
    float w3_ = ((float(_e55) / OMEGA_MAX) * scale);
    uint _e62 = get_bits(w_4, 165u, OMEGA_BITS);
    float w4_ = ((float(_e62) / OMEGA_MAX) * scale);
    switch(vi_2) {
        case 1u: {
            xy = vec2(w1_, (-0.41421357 * w4_));
            break;
        }
        case 2u: {
            xy = vec2(w1_, (S * w2_));
            break;
        }
        case 3u: {
            xy = vec2((S * w1_), w2_);
            break;
        }
        case 4u: {
            xy = vec2((-0.41421357 * w3_), w2_);
            break;
        }
        case 5u: {
            xy = vec2(-(w3_), (S * w2_));
            break;
        }
        case 6u: {
            xy = vec2(-(w3_), (-0.41421357 * w4_));
            break;
        }
        case 7u: {
            xy = vec2((-0.41421357 * w3_), -(w4_));
            break;
        }
        default: {
            xy = vec2((S * w1_), -(w4_));
            break;
        }
    }
    uint _e100 = get_bits(w_4, BIT_LIFT_RANGE, LIFT_RANGE_BITS);
    float _e102 = ranges[_e100];
    float range = (_e102 * scale);
    int _e111 = get_signed(w_4, (BIT_LIFT + (LIFT_BITS * (vi_2 - 1u))), LIFT_BITS);
    float lift = (max((float(_e111) / LIFT_MAX), -1.0) * range);
    float _e120 = xy.x;
    float _e125 = xy.y;
    out_1.position = (((centre + (_e120 * _e22[0])) + (_e125 * _e22[1])) + (lift * _e22[2]));
    Decoded _e132 = out_1;
    return _e132;
}

uint[14] record_words(SplatRecord r_2) {
    return uint[14](r_2.w0_.x, r_2.w0_.y, r_2.w0_.z, r_2.w0_.w, r_2.w1_.x, r_2.w1_.y, r_2.w1_.z, r_2.w1_.w, r_2.w2_.x, r_2.w2_.y, r_2.w2_.z, r_2.w2_.w, r_2.w3_.x, r_2.w3_.y);
}

vec3 srgb_to_linear(vec3 c) {
    vec3 lo = (c / vec3(12.92));
    vec3 hi = pow(((c + vec3(0.055)) / vec3(1.055)), vec3(2.4));
    return mix(hi, lo, lessThanEqual(c, vec3(0.04045)));
}

vec3 linear_to_srgb(vec3 c_1) {
    vec3 lo_1 = (c_1 * 12.92);
    vec3 hi_1 = ((1.055 * pow(c_1, vec3(0.41666666))) - vec3(0.055));
    return mix(hi_1, lo_1, lessThanEqual(c_1, vec3(0.0031308)));
}

vec3 viridis(float t_in) {
    float t = clamp(t_in, 0.0, 1.0);
    vec3 c0_ = vec3(0.27772734, 0.0054073445, 0.3340998);
    vec3 c1_ = vec3(0.10509304, 1.4046135, 1.3845901);
    vec3 c2_ = vec3(-0.33086184, 0.21484756, 0.095095165);
    vec3 c3_ = vec3(-4.6342306, -5.799101, -19.332441);
    vec3 c4_ = vec3(6.22827, 14.179934, 56.69055);
    vec3 c5_ = vec3(4.776385, -13.745146, -65.353035);
    vec3 c6_ = vec3(-5.435456, 4.6458526, 26.312435);
    vec3 srgb = (c0_ + (t * (c1_ + (t * (c2_ + (t * (c3_ + (t * (c4_ + (t * (c5_ + (t * c6_))))))))))));
    vec3 _e49 = srgb_to_linear(clamp(srgb, vec3(0.0), vec3(1.0)));
    return _e49;
}

vec3 class_color(uint c_2) {
    vec3 lut[19] = vec3[19](vec3(0.75, 0.75, 0.75), vec3(0.6, 0.6, 0.6), vec3(0.63, 0.42, 0.22), vec3(0.55, 0.85, 0.35), vec3(0.2, 0.7, 0.2), vec3(0.05, 0.45, 0.1), vec3(0.9, 0.3, 0.2), vec3(1.0, 0.0, 1.0), vec3(1.0, 0.0, 0.0), vec3(0.15, 0.4, 0.95), vec3(0.45, 0.3, 0.45), vec3(0.3, 0.3, 0.3), vec3(1.0, 1.0, 0.0), vec3(0.95, 0.8, 0.4), vec3(1.0, 0.6, 0.0), vec3(0.8, 0.6, 0.9), vec3(0.95, 0.9, 0.6), vec3(0.5, 0.35, 0.25), vec3(0.85, 0.1, 0.55));
    if ((c_2 < 19u)) {
        vec3 _e82 = lut[c_2];
        vec3 _e83 = srgb_to_linear(_e82);
        return _e83;
    }
    vec3 _e88 = srgb_to_linear(vec3(0.3, 0.6, 0.6));
    return _e88;
}

vec4 splat_color(vec3 pos, vec3 normal, vec4 rgba_1, uint intensity_1, uint classification_1) {
    bool local_1 = false;
    bool local_2 = false;
    bool local_3 = false;
    uint m = _group_0_binding_0_vs.color_mode;
    if ((m == COLOR_MODE_RGB)) {
        uint _e14 = _group_0_binding_0_vs.attr_mask;
        local_1 = ((_e14 & ATTR_RGBA) != 0u);
    } else {
        local_1 = false;
    }
    bool _e20 = local_1;
    if (_e20) {
        return rgba_1;
    }
    if ((m == COLOR_MODE_INTENSITY)) {
        uint _e27 = _group_0_binding_0_vs.attr_mask;
        local_2 = ((_e27 & ATTR_INTENSITY) != 0u);
    } else {
        local_2 = false;
    }
    bool _e33 = local_2;
    if (_e33) {
        float _e38 = _group_0_binding_0_vs.ramp.z;
        vec3 _e40 = viridis((float(intensity_1) * _e38));
        return vec4(_e40, 1.0);
    }
    if ((m == COLOR_MODE_CLASSIFICATION)) {
        uint _e49 = _group_0_binding_0_vs.attr_mask;
        local_3 = ((_e49 & ATTR_CLASSIFICATION) != 0u);
    } else {
        local_3 = false;
    }
    bool _e55 = local_3;
    if (_e55) {
        vec3 _e56 = class_color(classification_1);
        return vec4(_e56, 1.0);
    }
    if ((m == COLOR_MODE_ELEVATION)) {
        vec4 _e63 = _group_0_binding_0_vs.up;
        float e = dot(pos, _e63.xyz);
        float _e69 = _group_0_binding_0_vs.ramp.x;
        float _e74 = _group_0_binding_0_vs.ramp.y;
        float _e78 = _group_0_binding_0_vs.ramp.x;
        vec3 _e81 = viridis(((e - _e69) / (_e74 - _e78)));
        return vec4(_e81, 1.0);
    }
    if ((m == COLOR_MODE_NORMAL)) {
        vec3 _e91 = srgb_to_linear(((normal * 0.5) + vec3(0.5)));
        return vec4(_e91, 1.0);
    }
    vec4 _e96 = _group_0_binding_0_vs.base_color;
    return _e96;
}

VertexOutput splat_common(SplatRecord r_3, uint vi_3, vec4 color, uint intensity_2, uint classification_2) {
    uint w_5[14] = uint[14](0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u);
    VertexOutput out_2 = VertexOutput(vec4(0.0), vec3(0.0), vec3(0.0), vec3(0.0), 0.0, vec4(0.0));
    uint _e5[14] = record_words(r_3);
    w_5 = _e5;
    vec4 _e9 = _group_1_binding_0_vs.quant_min;
    vec4 _e13 = _group_1_binding_0_vs.quant_max;
    Decoded _e15 = decode_vertex(w_5, _e9.xyz, _e13.xyz, vi_3);
    mat4x4 _e20 = _group_0_binding_0_vs.view_proj;
    out_2.clip = (_e20 * vec4(_e15.position, 1.0));
    out_2.world_pos = _e15.position;
    out_2.normal = _e15.normal;
    out_2.centre_normal = _e15.centre_normal;
    out_2.centre_weight = ((vi_3 == 0u) ? 1.0 : 0.0);
    vec4 _e40 = splat_color(_e15.position, _e15.normal, color, intensity_2, classification_2);
    out_2.color = _e40;
    VertexOutput _e41 = out_2;
    return _e41;
}

void main() {
    SplatRecord r_1 = SplatRecord(_p2vs_location0, _p2vs_location1, _p2vs_location2, _p2vs_location3);
    vec4 rgba = _p2vs_location4;
    uint intensity = _p2vs_location5;
    uint classification = _p2vs_location6;
    uint vi_1 = uint(gl_VertexID);
    vec3 _e6 = srgb_to_linear(rgba.xyz);
    VertexOutput _e9 = splat_common(r_1, vi_1, vec4(_e6, rgba.w), intensity, classification);
    gl_Position = _e9.clip;
    _vs2fs_location0 = _e9.world_pos;
    _vs2fs_location1 = _e9.normal;
    _vs2fs_location2 = _e9.centre_normal;
    _vs2fs_location3 = _e9.centre_weight;
    _vs2fs_location4 = _e9.color;
    return;
}

