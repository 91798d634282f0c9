#version 450
// Shadow volume: the light's transmittance at every voxel centre, for a
// directional light, swept slice by slice away from the light along its
// dominant axis (one dispatch per slice). A voxel's transmittance is that of
// the point one slice toward the light (bilinear in the previous slice),
// times the opacity of the segment between them, classified at its midpoint
// with the baked TF table and corrected from the render step to the
// segment's length. The slice nearest the light sees the light unoccluded.

layout(local_size_x = 8, local_size_y = 8) in;

layout(set = 0, binding = 0) uniform sampler3D u_value;
layout(set = 0, binding = 1) uniform sampler1D u_tf;
layout(set = 0, binding = 2, r32f) uniform image3D u_shadow;

layout(push_constant) uniform Push {
    ivec4 dims;      // xyz: voxels; w: the slice this dispatch writes
    ivec4 axes;      // x: sweep axis a; y, z: the in-plane axes; w: step along a (+1 or -1)
    vec4 toward;     // xyz: unit vector toward the light, in voxel units; w: segment exponent
    vec4 tf_map;     // xy: table coordinate u = q * x + y; z: table size
} C;

float transmittance_at(vec3 v) {
    // Bilinear in the previous slice (integer index along a), 1 outside.
    int a = C.axes.x, b = C.axes.y, c = C.axes.z;
    int slice = C.dims.w - C.axes.w;
    vec2 p = vec2(v[b], v[c]) - 0.5;
    ivec2 i0 = ivec2(floor(p));
    vec2 f = p - vec2(i0);
    float sum = 0.0;
    for (int dy = 0; dy < 2; ++dy) {
        for (int dx = 0; dx < 2; ++dx) {
            ivec2 q = i0 + ivec2(dx, dy);
            float t = 1.0;
            if (q.x >= 0 && q.y >= 0 && q.x < C.dims[b] && q.y < C.dims[c]) {
                ivec3 at;
                at[a] = slice;
                at[b] = q.x;
                at[c] = q.y;
                t = imageLoad(u_shadow, at).r;
            }
            sum += t * (dx == 1 ? f.x : 1.0 - f.x) * (dy == 1 ? f.y : 1.0 - f.y);
        }
    }
    return sum;
}

void main() {
    int a = C.axes.x, b = C.axes.y, c = C.axes.z;
    ivec2 id = ivec2(gl_GlobalInvocationID.xy);
    if (id.x >= C.dims[b] || id.y >= C.dims[c]) {
        return;
    }
    ivec3 voxel;
    voxel[a] = C.dims.w;
    voxel[b] = id.x;
    voxel[c] = id.y;
    int first = C.axes.w > 0 ? 0 : C.dims[a] - 1;
    float t = 1.0;
    if (C.dims.w != first) {
        vec3 centre = vec3(voxel) + 0.5;
        // One slice toward the light: the step along a is 1 voxel.
        vec3 back = centre + C.toward.xyz / abs(C.toward[a]);
        vec3 mid = 0.5 * (centre + back);
        float q = textureLod(u_value, mid / vec3(C.dims.xyz), 0.0).r;
        int last = int(C.tf_map.z) - 1;
        float x = clamp(q * C.tf_map.x + C.tf_map.y, 0.0, 1.0) * float(last);
        int i = min(int(x), last - 1);
        float alpha = mix(texelFetch(u_tf, i, 0).a, texelFetch(u_tf, i + 1, 0).a, x - float(i));
        // The table holds one render step's opacity; the segment is C.toward.w steps long.
        t = transmittance_at(back) * pow(max(1.0 - alpha, 0.0), C.toward.w);
    }
    imageStore(u_shadow, voxel, vec4(t));
}
