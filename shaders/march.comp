#version 450
#extension GL_GOOGLE_include_directive : require
// The ray marcher: one invocation per pixel, tiles of LOCAL_X x LOCAL_Y.
// The ray function and shading are specialization constants, so each
// pipeline holds only its own loop (lavapipe runs untaken branches masked).

layout(local_size_x_id = 0, local_size_y_id = 1) in;
layout(constant_id = 2) const int MODE = 0;
layout(constant_id = 3) const bool SHADING = false;
layout(constant_id = 4) const bool SKIP = false;
layout(constant_id = 5) const bool OVER = false;
layout(constant_id = 6) const bool GRADIENT_OPACITY = false;
layout(constant_id = 7) const int CLASSIFY = 0;
layout(constant_id = 8) const int SHADOWS = 0;
// Composite gradients by central differences at each sample, not the texture.
layout(constant_id = 9) const bool GRADIENTS_ON_THE_FLY = false;

const int COMPOSITE = 0;
const int MIP = 1;
const int MINIP = 2;
const int AVERAGE = 3;
const int DISTANCE = 4;
const int ISO = 5;

const int SHADOWS_RAY = 1;    // a secondary march toward the light per sample
const int SHADOWS_VOLUME = 2; // the light's transmittance, precomputed (binding 9)

const int POST = 0;   // classify interpolated values
const int PRE = 1;    // interpolate classified voxels (binding 8)
const int PREINT = 2; // pre-integrated segments (binding 8)
const int TF2D = 3;   // a 2D TF over (value, |grad v|) (binding 8)

// Whether composite samples need the gradient (Scene::needs_gradients).
const bool NEEDS_GRADIENT = SHADING || GRADIENT_OPACITY || CLASSIFY == TF2D;

layout(set = 0, binding = 0) uniform sampler3D u_value;
// RGBA16F (gradient, value) when the scene needs normals; otherwise the value
// texture again, which no specialised loop reads.
layout(set = 0, binding = 1) uniform sampler3D u_gradient;
layout(set = 0, binding = 2) uniform sampler1D u_tf;
layout(set = 0, binding = 3, rgba32f) uniform writeonly image2D u_out;
// Per image row: samples taken, bricks visited, bricks skipped.
layout(set = 0, binding = 4) buffer Counters { uint row_counters[]; };
// Brick map (stored-value min, max per brick) and this scene's occupancy:
// per brick, its L∞ distance in bricks to the nearest useful one (0: useful).
layout(set = 0, binding = 6) readonly buffer Ranges { vec2 brick_range[]; };
layout(set = 0, binding = 7) readonly buffer Occupancy { uint brick_empty_distance[]; };
// PRE: the premultiplied RGBA16F volume; PREINT: the segment table as a
// size x size x 1 volume; TF2D: the 2D TF table, columns x rows x 1; POST:
// the value texture again, never read.
layout(set = 0, binding = 8) uniform sampler3D u_classified;
// SHADOWS_VOLUME: the light's transmittance per voxel (R32F); else the value texture, never read.
layout(set = 0, binding = 9) uniform sampler3D u_shadow;

#include "params.glsl"

// Where samples sit in each step: t_k = t0 + (k + phase)·dt; ½ unless jittered.
float g_phase = 0.5;
#include "ray.glsl"
#include "shade.glsl"
#include "tf.glsl"

// 0 when a brick can change the ray's result, else how far (in bricks,
// L∞) it lies from the nearest one that can: the scene's static map, except
// for MIP (useful when the brick's max exceeds the running max r) and MinIP
// (min below it), whose emptiness changes along the ray: 0 or 1.
uint brick_distance(uint brick, float r) {
    if (MODE == MIP) {
        return brick_range[brick].y > r ? 0u : 1u;
    } else if (MODE == MINIP) {
        return brick_range[brick].x < r ? 0u : 1u;
    }
    return brick_empty_distance[brick];
}

#include "bricks.glsl"

// Runs of useful bricks composite remembers per ray (more merge into the last).
const uint MAX_SPANS = 16u;

// Texture coordinate of the ray at parameter t: origin_tc + t * dir_tc.
vec3 g_origin_tc;
vec3 g_dir_tc;

float value_at(float t) {
    return textureLod(u_value, g_origin_tc + t * g_dir_tc, 0.0).r;
}

// Central differences one voxel either side of texture coordinate tc, in
// world units (six taps): the iso normal, once per ray, needs no texture.
vec3 gradient_at(vec3 tc) {
    vec3 texel = 1.0 / (P.box.xyz * P.voxel.xyz); // one voxel in texture coordinates
    vec3 g;
    for (int a = 0; a < 3; ++a) {
        vec3 step = vec3(0.0);
        step[a] = texel[a];
        g[a] = (textureLod(u_value, tc + step, 0.0).r - textureLod(u_value, tc - step, 0.0).r)
             * (0.5 * P.voxel[a]);
    }
    return g;
}

// The stored value and, when the scene needs it, the gradient at p: one
// RGBA16F fetch with normals or gradient opacity, else one R32F fetch.
vec4 gradient_value(vec3 p) {
    if (NEEDS_GRADIENT && GRADIENTS_ON_THE_FLY) {
        return vec4(gradient_at(p), textureLod(u_value, p, 0.0).r);
    } else if (NEEDS_GRADIENT) {
        return textureLod(u_gradient, p, 0.0);
    }
    return vec4(0.0, 0.0, 0.0, textureLod(u_value, p, 0.0).r);
}

// The pre-integrated segment between stored values front and back.
vec4 preint_segment(float front, float back) {
    vec2 u = clamp(vec2(front, back) * P.tf_map.x + P.tf_map.y, 0.0, 1.0);
    return textureLod(u_classified, vec3(u * P.preint.x + P.preint.y, 0.5), 0.0);
}

// The light's transmittance from texture coordinate p: a march toward the
// light from one step past p to the box, with the same table and step.
float shadow_ray(vec3 p) {
    vec3 x = p * P.box.xyz;
    float dt = P.box.w;
    float exit = clip_to_box(x, P.light.xyz, P.box.xyz).y;
    uint n = uint(max(ceil(exit / dt) - 1.0, 0.0));
    vec3 step_tc = dt * P.light.xyz / P.box.xyz;
    float t = 1.0;
    for (uint k = 1u; k <= n; ++k) {
        t *= 1.0 - tf_sample(textureLod(u_value, p + float(k) * step_tc, 0.0).r).a;
        if (t < 1e-3) {
            break;
        }
    }
    return t;
}

// How much of the light reaches texture coordinate p.
float visibility(vec3 p) {
    if (SHADOWS == SHADOWS_VOLUME) {
        return textureLod(u_shadow, p, 0.0).r;
    } else if (SHADOWS == SHADOWS_RAY) {
        return shadow_ray(p);
    }
    return 1.0;
}

// Gradient opacity, lighting and shadows on a straight (not premultiplied)
// colour c at texture coordinate p with gradient g; returns it premultiplied.
// Shadows dim what the light adds (diffuse, specular) or, unshaded,
// everything but the ambient share.
vec4 light_straight(vec4 c, vec3 g, vec3 to_eye, vec3 p) {
    if (GRADIENT_OPACITY) {
        c.a *= clamp(length(g) * P.gradient_opacity.x + P.gradient_opacity.y, 0.0, 1.0);
    }
    float vis = SHADOWS != 0 ? visibility(p) : 1.0;
    if (SHADING) {
        c.rgb = shade_lit(c.rgb, g, to_eye, vis);
    } else if (SHADOWS != 0) {
        c.rgb *= P.material.x + (1.0 - P.material.x) * vis;
    }
    return vec4(c.rgb * c.a, c.a);
}

// The same for a colour that arrives premultiplied (pre-classified voxels,
// pre-integrated segments).
vec4 light(vec4 c, vec3 g, vec3 to_eye, vec3 p) {
    if (!SHADING && !GRADIENT_OPACITY && SHADOWS == 0) {
        return c;
    }
    return light_straight(vec4(c.rgb / max(c.a, 1e-12), c.a), g, to_eye, p);
}

// One composite sample at texture coordinate p, premultiplied: the TF
// colour and step-corrected opacity (classified here, or before
// interpolation for PRE), times the gradient-opacity ramp, lit if shading.
// PREINT takes the segment from the previous stored value `front` instead.
vec4 classify(vec3 p, vec3 to_eye, inout float front) {
    vec4 gv = gradient_value(p);
    if (CLASSIFY == PREINT) {
        vec4 c = preint_segment(front, gv.a);
        front = gv.a;
        return light(c, gv.rgb, to_eye, p);
    } else if (CLASSIFY == PRE) {
        return light(textureLod(u_classified, p, 0.0), gv.rgb, to_eye, p);
    } else if (CLASSIFY == TF2D) {
        float u = clamp(gv.a * P.tf_map.x + P.tf_map.y, 0.0, 1.0);
        float rows = P.tf2d.w;
        float g = clamp(length(gv.rgb) * P.tf2d.z, 0.0, 1.0) * (rows - 1.0) / rows + 0.5 / rows;
        vec4 c = textureLod(u_classified, vec3(u * P.tf2d.x + P.tf2d.y, g, 0.5), 0.0);
        return light_straight(c, gv.rgb, to_eye, p);
    }
    return light_straight(tf_sample(gv.a), gv.rgb, to_eye, p);
}

// Front-to-back emission-absorption with the "under" operator. The table
// holds opacity already corrected for the step, so no pow per sample.
// With SKIP only the runs of useful bricks are sampled (see below).
// PREINT composites the segments between consecutive samples: the first
// sample of the ray, and the first after a jump, only start a segment (the
// one they end lies in a brick whose neighbourhood the TF leaves empty).
vec4 march_composite(vec3 origin, vec3 dir, float t0, float dt, uint n, out uint taken) {
    vec4 acc = vec4(0.0);
    float stop = P.surface.y;
    vec3 tc = g_origin_tc + (t0 + g_phase * dt) * g_dir_tc;
    vec3 dtc = dt * g_dir_tc;
    vec3 to_eye = -dir;
    taken = 0u;
    if (OVER) {
        // Back to front with the "over" operator: no early termination, no skipping.
        if (CLASSIFY == PREINT) {
            // Segments (k − 1, k), lit with the gradient at their back end as below.
            vec4 back = gradient_value(tc + float(n - 1u) * dtc);
            for (uint k = n - 1u; k > 0u; --k) {
                vec4 front = gradient_value(tc + float(k - 1u) * dtc);
                vec4 c = light(preint_segment(front.a, back.a), back.rgb, to_eye, tc + float(k) * dtc);
                acc = c + (1.0 - c.a) * acc;
                back = front;
            }
        } else {
            for (uint j = n; j > 0u; --j) {
                float unused = 0.0;
                vec4 c = classify(tc + float(j - 1u) * dtc, to_eye, unused);
                acc = c + (1.0 - c.a) * acc;
            }
        }
        taken = n;
        return acc;
    }
    float front = 0.0;
    bool fresh = true;
    if (SKIP) {
        // Two phases. First the brick walk alone (no fetch but the brick
        // flags) gathers the runs of useful bricks as sample ranges; then a
        // sample loop with no walk code in it runs through those ranges.
        // Interleaving the two made every lane pay the walk, under the lane
        // mask, whenever any of its 8 neighbours crossed a brick.
        uint span_start[MAX_SPANS];
        uint span_end[MAX_SPANS];
        uint spans = 0u;
        for (uint k = 0u; k < n;) {
            uint distance;
            uint e = brick_span(t0, dt, k, n, 0.0, distance);
            if (distance != 0u) {
                g_bricks_skipped += 1u;
            } else if (spans > 0u && span_end[spans - 1u] == k) {
                span_end[spans - 1u] = e; // continues the last run
            } else if (spans < MAX_SPANS) {
                span_start[spans] = k;
                span_end[spans] = e;
                spans += 1u;
            } else {
                // Out of room: the last run extends over the gap. Samples in
                // empty bricks are transparent, so the image is unchanged.
                span_end[MAX_SPANS - 1u] = e;
            }
            k = e;
        }
        uint s = 0u;
        uint k = spans > 0u ? span_start[0] : n;
        uint end = spans > 0u ? span_end[0] : n;
        while (s < spans) {
            vec4 c = classify(tc + float(k) * dtc, to_eye, front);
            c = CLASSIFY == PREINT && fresh ? vec4(0.0) : c;
            fresh = false;
            acc += (1.0 - acc.a) * c;
            taken += 1u;
            k += 1u;
            if (acc.a >= stop) {
                break;
            }
            if (k >= end) {
                s += 1u;
                uint next = min(s, MAX_SPANS - 1u);
                fresh = span_start[next] != k;
                k = span_start[next];
                end = span_end[next];
            }
        }
        return acc;
    }
    for (uint k = 0u; k < n; ++k) {
        vec4 c = classify(tc + float(k) * dtc, to_eye, front);
        c = CLASSIFY == PREINT && fresh ? vec4(0.0) : c;
        fresh = false;
        acc += (1.0 - acc.a) * c;
        taken += 1u;
        if (acc.a >= stop) {
            break;
        }
    }
    return acc;
}

// Max, min or mean of the samples; the table maps the result once. With
// SKIP, MIP jumps bricks whose max cannot raise the running maximum (MinIP:
// lower the minimum) and the mean jumps bricks holding only zeros.
vec4 march_reduce(vec3 origin, vec3 dir, float t0, float dt, uint n, out uint taken) {
    vec3 tc = g_origin_tc + (t0 + g_phase * dt) * g_dir_tc;
    vec3 dtc = dt * g_dir_tc;
    float r = MODE == MIP ? -1.0 : (MODE == MINIP ? 2.0 : 0.0);
    taken = 0u;
    uint k = 0u;
    uint end = SKIP ? 0u : n;
    while (k < n) {
        if (SKIP && k >= end) {
            k = next_useful_span(t0, dt, k, n, r, end);
        }
        if (k < n) {
            float s = textureLod(u_value, tc + float(k) * dtc, 0.0).r;
            if (MODE == MIP) {
                r = max(r, s);
            } else if (MODE == MINIP) {
                r = min(r, s);
            } else {
                r += s;
            }
            taken += 1u;
            k += 1u;
        }
    }
    if (MODE == AVERAGE) {
        r /= float(n);
    }
    return vec4(tf_exact(r).rgb, 1.0);
}

// The first t where s >= sigma, refined by bisection inside the bracketing
// step; -1 when the ray never reaches sigma. The loop only finds the step:
// lavapipe runs an if-body's fetches under a mask even when no lane takes it,
// so the bisection stays outside the loop.
float first_hit(vec3 origin, vec3 dir, float t0, float dt, uint n, float sigma, out uint taken) {
    uint k = 0u;
    uint end = SKIP ? 0u : n;
    bool found = false;
    taken = 0u;
    while (k < n) {
        if (SKIP && k >= end) {
            k = next_useful_span(t0, dt, k, n, 0.0, end);
        }
        if (k < n) {
            taken += 1u;
            if (value_at(t0 + (float(k) + g_phase) * dt) >= sigma) {
                found = true;
                break;
            }
            k += 1u;
        }
    }
    if (!found) {
        return -1.0;
    }
    float lo = k == 0u ? t0 : t0 + (float(k) - 1.0 + g_phase) * dt;
    float hi = t0 + (float(k) + g_phase) * dt;
    if (value_at(lo) >= sigma) {
        return lo; // already inside at the entry point
    }
    for (uint i = 0u; i < P.image.z; ++i) {
        float mid = 0.5 * (lo + hi);
        bool inside = value_at(mid) >= sigma;
        lo = inside ? lo : mid;
        hi = inside ? mid : hi;
    }
    return 0.5 * (lo + hi);
}

void main() {
    uvec2 px = gl_GlobalInvocationID.xy;
    if (px.x >= P.image.x || px.y >= P.image.y) {
        return;
    }
    vec3 origin;
    vec3 dir;
    camera_ray(px, origin, dir);
    if (SHADING) {
        g_halfway = normalize(P.light.xyz - dir);
    }
    vec3 inv_box = 1.0 / P.box.xyz;
    g_origin_tc = origin * inv_box;
    g_dir_tc = dir * inv_box;
    vec2 span = clip_to_box(origin, dir, P.box.xyz);
    if (SKIP) {
        brick_walk_begin(origin, dir);
    }
    float dt = P.box.w;
    if (P.jitter.y != 0u) {
        g_phase = jitter_phase(px, P.jitter.x);
    }
    // The lattice t_k = start + (k + phase)·dt: from the entry, or on the
    // sampling planes (view or object slices), which a ray at angle θ to
    // their normal crosses every h/|cos θ|. Once per ray: no fetch, no mask cost.
    float start = span.x;
    uint n = sample_count(span, dt, g_phase);
    if (P.slice_axis.w != 0.0) {
        float c = dot(dir, P.slice_axis.xyz);
        float h = P.slice_anchor.w;
        dt = h / max(abs(c), 1e-6);
        float q_entry = dot(origin + span.x * dir - P.slice_anchor.xyz, P.slice_axis.xyz);
        float s = q_entry / h - 0.5;
        float k0 = c > 0.0 ? ceil(s) : floor(s);
        start = span.x + ((k0 + 0.5) * h - q_entry) / (abs(c) < 1e-6 ? 1.0 : c) - 0.5 * dt;
        n = abs(c) < 1e-6 ? 0u : sample_count(vec2(start, span.y), dt, 0.5);
    }

    vec4 result = vec4(0.0);
    uint taken = 0u;
    if (n > 0u) {
        if (MODE == COMPOSITE) {
            result = march_composite(origin, dir, start, dt, n, taken);
        } else if (MODE == MIP || MODE == MINIP || MODE == AVERAGE) {
            result = march_reduce(origin, dir, start, dt, n, taken);
        } else {
            float t = first_hit(origin, dir, start, dt, n, P.surface.x, taken);
            if (t >= 0.0) {
                if (MODE == DISTANCE) {
                    result = vec4(tf_exact(t - span.x).rgb, 1.0);
                } else {
                    vec3 rgb = tf_exact(P.surface.x).rgb;
                    if (SHADING) {
                        rgb = shade(rgb, gradient_at(g_origin_tc + t * g_dir_tc), -dir);
                    }
                    result = vec4(rgb, 1.0);
                }
            }
        }
    }
    imageStore(u_out, ivec2(px), result);
    atomicAdd(row_counters[3u * px.y], taken);
    if (SKIP) {
        atomicAdd(row_counters[3u * px.y + 1u], g_bricks_visited);
        atomicAdd(row_counters[3u * px.y + 2u], g_bricks_skipped);
    }
}
