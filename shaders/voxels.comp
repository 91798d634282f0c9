#version 450
// The value texels as 16-bit integers for exact integration
// (render/passes/voxels.rs): where every value is an integer and the
// volume's span is at most 65535, texel s = (v − lo) / span holds k = v − lo
// exactly as s·span rounded (s and the product each round by a relative
// 2⁻²⁴: |s·span − k| ≤ 2·65535·2⁻²⁴ ≈ 0.008 ≪ ½), stored as
// R16 words two a word, the lower first, x fastest. march.comp reads them
// through an R16_UINT texel buffer as k / span: the R32F texel bit for bit
// where the device divides correctly rounded (the host's f64 quotient
// rounded to f32 is the same: k / span has no run of 27 equal bits for
// span < 2¹⁶, so no double rounding), in half the bytes of a copy.

// One invocation per word whose first texel lies in row (y, z0 + g.z) of
// the texels, x-pair g.x of it: no division (an odd row length makes a
// row's last word end in the next row). A dispatch writes one slab of
// layers from z0 (voxels.rs: one storage binding addresses a bounded number
// of bytes), `words` bound from the slab's first word, which holds an even
// texel.
layout(local_size_x = 8, local_size_y = 8) in;

layout(set = 0, binding = 0) uniform sampler3D u_value;
layout(set = 0, binding = 1) writeonly buffer Words { uint words[]; };

layout(push_constant) uniform Push {
    ivec4 dims;  // xyz: voxels; w: the slab's first layer
    vec4 span;   // x: the volume's span (hi − lo)
} C;

uint integer_at(ivec3 v) {
    return uint(round(texelFetch(u_value, v, 0).r * C.span.x));
}

void main() {
    ivec3 g = ivec3(gl_GlobalInvocationID);
    ivec3 d = C.dims.xyz;
    int z = C.dims.w + g.z;
    if (any(greaterThanEqual(ivec3(g.xy, z), ivec3((d.x + 1) / 2, d.y, d.z)))) {
        return;
    }
    // Texel and word indices from the slab's first.
    uint first = uint(g.z * d.y + g.y) * uint(d.x); // the row's first texel
    uint w = (first + 1u) / 2u + uint(g.x);
    uint i = 2u * w;
    if (i >= first + uint(d.x)) {
        return;
    }
    int x = int(i - first);
    ivec3 next = x + 1 < d.x ? ivec3(x + 1, g.y, z) : (g.y + 1 < d.y ? ivec3(0, g.y + 1, z) : ivec3(0, 0, z + 1));
    uint high = next.z < d.z ? integer_at(next) : 0u;
    words[w] = integer_at(ivec3(x, g.y, z)) | (high << 16u);
}
