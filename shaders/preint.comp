#version 450
// Pre-integration (Engel, Kraus, Ertl 2001): for each pair of front and back
// table coordinates (u_f, u_b), the premultiplied colour and opacity of one
// ray step along which the value runs linearly from u_f to u_b. The baked
// table already holds one step's opacity, so the segment is integrated as m
// sub-steps, each with its extinction divided by m (m follows how many table
// entries the segment crosses). Written as two size x size layers of a 2D
// array, which the march filters bilinearly (four taps; a 3D texture's
// trilinear filter took eight): layer 0 the
// segment's colour and opacity, layer 1 their share weighted by the position
// s in [0, 1] from front to back, so a lit march can interpolate lighting
// along the segment: lit = (total - back) lit at the front + back lit at the
// back (Lum, Wilson, Ma 2004).

#extension GL_GOOGLE_include_directive : require

layout(local_size_x = 8, local_size_y = 8) in;

layout(set = 0, binding = 0) uniform sampler1D u_tf;
layout(set = 0, binding = 1, rgba32f) uniform writeonly image2DArray u_preint;

layout(push_constant) uniform Push {
    uint size;       // table entries per axis
    uint tf_size;    // entries of the baked TF table
    uint max_steps;  // sub-steps for a segment crossing the whole table
} C;

#include "optics.glsl"

vec4 tf_at(float u) {
    int last = int(C.tf_size) - 1;
    float x = clamp(u, 0.0, 1.0) * float(last);
    int i = min(int(x), last - 1);
    return mix(texelFetch(u_tf, i, 0), texelFetch(u_tf, i + 1, 0), x - float(i));
}

void main() {
    uvec2 id = gl_GlobalInvocationID.xy;
    if (id.x >= C.size || id.y >= C.size) {
        return;
    }
    float u_front = float(id.x) / float(C.size - 1u);
    float u_back = float(id.y) / float(C.size - 1u);
    float crossed = abs(u_back - u_front) * float(C.tf_size - 1u);
    uint m = clamp(uint(ceil(crossed)) + 1u, 1u, C.max_steps);
    float transmit = 1.0;
    vec4 total = vec4(0.0);
    vec4 back = vec4(0.0);
    for (uint i = 0u; i < m; ++i) {
        vec4 c = tf_at(mix(u_front, u_back, (float(i) + 0.5) / float(m)));
        float tau = optical_depth(c.a) / float(m);
        float a = one_minus_exp(tau);
        vec4 piece = transmit * a * vec4(c.rgb, 1.0);
        total += piece;
        // The sub-step emits toward its front as it absorbs (back_weight).
        back += (float(i) + back_weight(tau)) / float(m) * piece;
        transmit *= 1.0 - a;
    }
    imageStore(u_preint, ivec3(id, 0), total);
    imageStore(u_preint, ivec3(id, 1), back);
}
