// Ray set-up shared by the marchers: camera rays and box clipping.

// The ray through the centre of pixel `px` (row 0 at the top).
void camera_ray(uvec2 px, out vec3 origin, out vec3 dir) {
    vec2 ndc = vec2(2.0 * (float(px.x) + 0.5) / float(P.image.x) - 1.0,
                    1.0 - 2.0 * (float(px.y) + 0.5) / float(P.image.y));
    origin = P.eye.xyz + ndc.x * P.origin_dx.xyz + ndc.y * P.origin_dy.xyz;
    dir = normalize(P.dir.xyz + ndc.x * P.dir_dx.xyz + ndc.y * P.dir_dy.xyz);
}

// Slab test against the box [lo, hi]; t clipped to >= 0. Zero direction
// components become 1e-30 so axis-parallel rays get finite slabs, never NaN.
vec2 clip_to_region(vec3 origin, vec3 dir, vec3 lo_corner, vec3 hi_corner) {
    vec3 safe_dir = mix(dir, vec3(1e-30), equal(dir, vec3(0.0)));
    vec3 inv = 1.0 / safe_dir;
    vec3 t0 = (lo_corner - origin) * inv;
    vec3 t1 = (hi_corner - origin) * inv;
    vec3 lo = min(t0, t1);
    vec3 hi = max(t0, t1);
    float near = max(max(max(lo.x, lo.y), lo.z), 0.0);
    float far = min(min(hi.x, hi.y), hi.z);
    return vec2(near, far);
}



// What a ray sees: the cropped region (--crop; else the box) and, with a
// slab (--slab), the part between its two planes (MarchParams::span).
vec2 ray_span(vec3 origin, vec3 dir) {
    vec2 span = clip_to_region(origin, dir, P.crop_lo.xyz, P.crop_hi.xyz);
    if (SLAB) {
        float d = dot(dir, P.slab.xyz);
        float s = dot(origin - P.slab_centre.xyz, P.slab.xyz);
        float a = (-P.slab.w - s) / d;
        float b = (P.slab.w - s) / d;
        span = vec2(max(span.x, min(a, b)), min(span.y, max(a, b)));
    }
    return span;
}

// Samples at t_k = near + (k + phase) * step that lie inside (near, far).
uint sample_count(vec2 span, float step, float phase) {
    float length = span.y - span.x;
    return length > 0.0 ? uint(max(ceil(length / step - phase), 0.0)) : 0u;
}

// A per-pixel phase in [0, 1) from a hash of (pixel, seed): PCG (O'Neill),
// render::camera::jitter_phase on the host gives the same bits.
uint pcg_hash(uint v) {
    uint state = v * 747796405u + 2891336453u;
    uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

float jitter_phase(uvec2 px, uint seed) {
    return float(pcg_hash(px.x + pcg_hash(px.y + pcg_hash(seed))) >> 8u) / 16777216.0;
}
