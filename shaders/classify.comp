#version 450
// Pre-classification (opacity-weighted, Wittenbrink et al. 1998): every
// voxel through the baked TF table before any interpolation, stored as
// premultiplied (alpha * colour, alpha) in RGBA16F, so the march's
// trilinear filter interpolates classified colours instead of values.

layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;

layout(set = 0, binding = 0) uniform sampler3D u_value;
layout(set = 0, binding = 1) uniform sampler1D u_tf;
layout(set = 0, binding = 2, rgba16f) uniform writeonly image3D u_classified;

layout(push_constant) uniform Push {
    ivec4 dims;
    vec4 tf_map;  // table coordinate u = q * x + y of stored value q
    uint tf_size;
} C;

void main() {
    ivec3 p = ivec3(gl_GlobalInvocationID);
    if (any(greaterThanEqual(p, C.dims.xyz))) {
        return;
    }
    float q = texelFetch(u_value, p, 0).r;
    int last = int(C.tf_size) - 1;
    float x = clamp(q * C.tf_map.x + C.tf_map.y, 0.0, 1.0) * float(last);
    int i = min(int(x), last - 1);
    vec4 c = mix(texelFetch(u_tf, i, 0), texelFetch(u_tf, i + 1, 0), x - float(i));
    imageStore(u_classified, p, vec4(c.rgb * c.a, c.a));
}
