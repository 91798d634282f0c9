#version 450
#extension GL_GOOGLE_include_directive : require
// Gradient pass: central differences of the value texture, spacing-aware and
// one-sided at the borders, written with the value as RGBA16F (g, s), over a
// list of GRADIENT_BLOCK³ blocks of voxels (those the scene's useful bricks
// touch: passes/gradient/blocks.rs). C.spacing is relative to the finest axis
// (passes/gradient: relative_spacing): g is per finest voxel, the same for a
// file in metres or micrometres.
// variant gradient_f32: GRADIENT_F32
#include "shared.glsl"

// One workgroup a block: the local size is GRADIENT_BLOCK³ (passes/gradient asserts it).
layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;

// Whether the dispatch covers a list of blocks (else all of them, as a grid).
layout(constant_id = 0) const bool LISTED = true;

layout(set = 0, binding = 0) uniform sampler3D u_value;
// RGBA16F by default; the variant (build.rs) stores RGBA32F, the exact
// gradient `voxray sweep --sources` measures the default's rounding against.
#ifdef GRADIENT_F32
layout(set = 0, binding = 1, rgba32f) uniform writeonly image3D u_gradient;
#else
layout(set = 0, binding = 1, rgba16f) uniform writeonly image3D u_gradient;
#endif
// Each block's first voxel (xyz); the dispatch covers blocks C.first.x … .
layout(set = 0, binding = 2) readonly buffer Blocks { uvec4 blocks[]; };

layout(push_constant) uniform Push {
    ivec4 dims;
    vec4 spacing;
    uvec4 first;
} C;

float value_at(ivec3 p) {
    return texelFetch(u_value, p, 0).r;
}

void main() {
    // One workgroup per block (GRADIENT_BLOCK = the local size): the
    // block's origin is uniform over the workgroup. Every block: the grid.
    ivec3 p = ivec3(gl_GlobalInvocationID);
    if (LISTED) {
        p = ivec3(blocks[C.first.x + gl_WorkGroupID.z].xyz + gl_LocalInvocationID);
    }
    if (any(greaterThanEqual(p, imageSize(u_gradient)))) {
        return;
    }
    // A texel past the data (a bricked volume's piece, padded to a power of
    // two: render::bricked) repeats the last one, as the sampler's clamp would.
    ivec3 texel = p;
    p = min(p, C.dims.xyz - 1);
    ivec3 last = C.dims.xyz - 1;
    ivec3 lo = max(p - 1, ivec3(0));
    ivec3 hi = min(p + 1, last);
    // Span of the difference per axis: 2 voxels inside, 1 at a border, 0 across a single voxel.
    vec3 span = vec3(hi - lo) * C.spacing.xyz;
    vec3 diff = vec3(value_at(ivec3(hi.x, p.y, p.z)) - value_at(ivec3(lo.x, p.y, p.z)),
                     value_at(ivec3(p.x, hi.y, p.z)) - value_at(ivec3(p.x, lo.y, p.z)),
                     value_at(ivec3(p.x, p.y, hi.z)) - value_at(ivec3(p.x, p.y, lo.z)));
    vec3 g = mix(vec3(0.0), diff / max(span, vec3(1e-30)), greaterThan(span, vec3(0.0)));
    imageStore(u_gradient, texel, vec4(g, value_at(p)));
}
