#version 450
// Gradient pass: central differences of the value texture, spacing-aware and
// one-sided at the borders, written with the value as RGBA16F (g, s).
// C.spacing is relative to the finest axis (gradient.rs: relative_spacing):
// g is per finest voxel, the same for a file in metres or micrometres.

layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;

layout(set = 0, binding = 0) uniform sampler3D u_value;
layout(set = 0, binding = 1, rgba16f) uniform writeonly image3D u_gradient;

layout(push_constant) uniform Push {
    ivec4 dims;
    vec4 spacing;
} C;

float value_at(ivec3 p) {
    return texelFetch(u_value, p, 0).r;
}

void main() {
    ivec3 p = ivec3(gl_GlobalInvocationID);
    if (any(greaterThanEqual(p, C.dims.xyz))) {
        return;
    }
    ivec3 last = C.dims.xyz - 1;
    ivec3 lo = max(p - 1, ivec3(0));
    ivec3 hi = min(p + 1, last);
    // Span of the difference per axis: 2 voxels inside, 1 at a border, 0 across a single voxel.
    vec3 span = vec3(hi - lo) * C.spacing.xyz;
    vec3 diff = vec3(value_at(ivec3(hi.x, p.y, p.z)) - value_at(ivec3(lo.x, p.y, p.z)),
                     value_at(ivec3(p.x, hi.y, p.z)) - value_at(ivec3(p.x, lo.y, p.z)),
                     value_at(ivec3(p.x, p.y, hi.z)) - value_at(ivec3(p.x, p.y, lo.z)));
    vec3 g = mix(vec3(0.0), diff / max(span, vec3(1e-30)), greaterThan(span, vec3(0.0)));
    imageStore(u_gradient, p, vec4(g, value_at(p)));
}
