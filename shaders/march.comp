#version 450
#extension GL_GOOGLE_include_directive : require
// The ray marcher: one invocation per pixel, in 8x8 tiles. The ray function
// and its options are specialization constants, so each pipeline holds only
// its own loop (lavapipe runs untaken branches under a lane mask). The ray
// function families live in include/: composite.glsl, reduce.glsl (MIP,
// MinIP, mean), surface.glsl (distance, iso); cells.glsl integrates the
// non-composite ones exactly instead (EXACT). build.rs reflects the local
// size, the bindings, the Params block and these constants into
// render::passes::shaders::march; the ids come from shared.glsl.
//
// Each family is also compiled on its own (build.rs variants), holding
// only its loop: a driver then reads a fraction of the module when it
// builds a pipeline (lavapipe, a DRR over voxel boxes: 22 ms against 147
// for the whole module). render::passes::march picks the family from the
// specialisation; the whole module serves as the interface.
// variant march_composite: MARCH_COMPOSITE
// variant march_reduce: MARCH_REDUCE
// variant march_surface: MARCH_SURFACE
// variant march_exact: MARCH_EXACT
#ifndef MARCH_COMPOSITE
#ifndef MARCH_REDUCE
#ifndef MARCH_SURFACE
#ifndef MARCH_EXACT
#define MARCH_COMPOSITE
#define MARCH_REDUCE
#define MARCH_SURFACE
#define MARCH_EXACT
#endif
#endif
#endif
#endif
// The sampled families share the lattice of samples.
#ifdef MARCH_COMPOSITE
#define MARCH_SAMPLED
#endif
#ifdef MARCH_REDUCE
#ifndef MARCH_SAMPLED
#define MARCH_SAMPLED
#endif
#endif
#ifdef MARCH_SURFACE
#ifndef MARCH_SAMPLED
#define MARCH_SAMPLED
#endif
#endif

layout(local_size_x = 8, local_size_y = 8) in;

#include "shared.glsl"

layout(constant_id = 0) const uint MODE = 0u;  // MODE_*
layout(constant_id = 1) const bool SHADING = false;
layout(constant_id = 2) const bool SKIP = false;
layout(constant_id = 3) const bool OVER = false;
layout(constant_id = 4) const bool GRADIENT_OPACITY = false;
layout(constant_id = 5) const uint CLASSIFY = 0u;  // CLASSIFY_*
layout(constant_id = 6) const uint SHADOWS = 0u;   // SHADOWS_*
// Composite gradients by central differences at each sample, not the texture.
layout(constant_id = 7) const bool GRADIENTS_ON_THE_FLY = false;
// Whether composite samples need the gradient: Scene::needs_gradients.
layout(constant_id = 8) const bool NEEDS_GRADIENT = false;
// Exact integration over trilinear cells, no samples (cells.glsl): not composite.
layout(constant_id = 9) const bool EXACT = false;
// EXACT: where corners come from (TEXELS_*): the value texture, or `u_voxels`.
layout(constant_id = 10) const uint VOXEL_BUFFER = TEXELS_TEXTURE;
// EXACT over the nearest-neighbour field (--integration voxels): each voxel
// a box of constant value, one load per box crossed (Siddon's DRR).
layout(constant_id = 11) const bool VOXELS = false;
// One brick of a volume rendered in pieces (render::bricked): the textures
// hold the piece and its apron, rays march the whole volume's lattice over
// the brick map's bricks this piece owns (its occupancy), and each pixel's
// state so far arrives in and leaves by u_carry.
layout(constant_id = 12) const bool BRICKED = false;
// Per-scene options as constants, not Params flags: lavapipe inlines the
// uniforms an `if` tests alone and then recompiles the shader at every
// dispatch whose Params differ (a new camera: ≈ 0.1 s on the chest CT's
// DRR), so no condition may read Params alone. SLAB: --slab (ray.glsl);
// JITTER: jittered sample phases; PLANES: samples on planes (--sampling);
// REFINE: bisection steps of a surface hit (surface.glsl).
layout(constant_id = 13) const bool SLAB = false;
layout(constant_id = 14) const bool JITTER = false;
layout(constant_id = 15) const bool PLANES = false;
layout(constant_id = 16) const uint REFINE = 0u;

layout(set = 0, binding = 0) uniform sampler3D u_value;
// RGBA16F (gradient, value) when the scene needs normals; otherwise the value
// texture again, which no specialised loop reads.
layout(set = 0, binding = 1) uniform sampler3D u_gradient;
layout(set = 0, binding = 2) uniform sampler1D u_tf;
layout(set = 0, binding = 3, rgba32f) uniform writeonly image2D u_out;
// Per image row, ROW_COUNTERS counters: samples taken, bricks visited, bricks skipped.
layout(set = 0, binding = 4) buffer Counters { uint row_counters[]; };
// Brick map (stored-value min, max per brick) and this scene's occupancy:
// per brick, its L∞ distance in bricks to the nearest useful one (0: useful).
layout(set = 0, binding = 6) readonly buffer Ranges { vec2 brick_range[]; };
layout(set = 0, binding = 7) readonly buffer Occupancy { uint brick_empty_distance[]; };
// PRE: the premultiplied RGBA16F volume; else the value texture, never read.
layout(set = 0, binding = 8) uniform sampler3D u_classified;
// SHADOWS_VOLUME: the light's transmittance per voxel (R32F); else the value texture, never read.
layout(set = 0, binding = 9) uniform sampler3D u_shadow;
// The value texels as integers, x fastest (render::passes::voxels), when
// VOXEL_BUFFER is not TEXELS_TEXTURE; else a one-texel stand-in, never read.
layout(set = 0, binding = 10) uniform usamplerBuffer u_voxels;
// PREINT: the segment table, size x size in two layers (each segment, its
// back-weighted share); TF2D: the 2D TF table, columns x rows, one layer;
// else a 1 x 1 stand-in, never read.
layout(set = 0, binding = 11) uniform sampler2DArray u_table;
// BRICKED: each pixel's state after the pieces before this one, zeros
// before any (composite: the colour so far; MIP, MinIP, mean: the running
// max, min or sum, 1, and the ray's sample count; distance, iso: the pixel,
// alpha 1 once hit);
// else u_out again, never read.
layout(set = 0, binding = 12, rgba32f) uniform image2D u_carry;

#include "params.glsl"

// Texture coordinate p of the whole volume in this piece's textures. Per
// split axis: the voxel coordinate the sampler forms (p times the whole
// volume's voxels, `precise`: no fused multiply-add), less the piece's first
// texel, over its power-of-two size, so that the sampler forms again exactly
// that coordinate less an integer and filters the same texels with the same
// weights; the axes a piece spans whole pass through.
vec3 in_piece(vec3 p) {
    if (!BRICKED) {
        return p;
    }
    precise vec3 voxel = p * P.piece_scale.xyz;
    precise vec3 local = (voxel - P.piece_offset.xyz) * P.piece_inverse.xyz;
    return mix(p, local, notEqual(P.piece_inverse.xyz, vec3(0.0)));
}

vec4 value_texture(vec3 p) {
    return textureLod(u_value, in_piece(p), 0.0);
}

vec4 gradient_texture(vec3 p) {
    return textureLod(u_gradient, in_piece(p), 0.0);
}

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
    if (MODE == MODE_MIP) {
        return brick_range[brick].y > r ? 0u : 1u;
    } else if (MODE == MODE_MINIP) {
        return brick_range[brick].x < r ? 0u : 1u;
    }
    // (A piece's occupancy flags the whole volume's useful bricks: bricks.glsl.)
    return BRICKED ? brick_empty_distance[brick] & (OCCUPANCY_USEFUL - 1u) : brick_empty_distance[brick];
}

#include "bricks.glsl"
#include "runs.glsl"
#include "field.glsl"
#include "composite.glsl"
#include "reduce.glsl"
#include "surface.glsl"

// The pixel of a first hit at t (distance or iso) of a ray entering at `entry`.
vec4 surface_pixel(float t, float entry, vec3 dir) {
    if (MODE == MODE_DISTANCE) {
        return vec4(tf_exact(t - entry).rgb, 1.0);
    }
    vec3 rgb = tf_exact(P.surface.x).rgb;
    if (SHADING) {
        rgb = shade(rgb, gradient_at(g_origin_tc + t * g_dir_tc), -dir);
    }
    return vec4(rgb, 1.0);
}

#include "cells.glsl"

// Adds this ray's samples (cells when EXACT) and brick steps to its row's counters.
void count(uint y, uint taken) {
    uint row = ROW_COUNTERS * y;
    atomicAdd(row_counters[row + COUNTER_SAMPLES], taken);
    if (SKIP) {
        atomicAdd(row_counters[row + COUNTER_BRICKS_VISITED], g_bricks_visited);
        atomicAdd(row_counters[row + COUNTER_BRICKS_SKIPPED], g_bricks_skipped);
    }
}

void main() {
    uvec2 px = gl_GlobalInvocationID.xy + (BRICKED ? P.piece_pixels.xy : uvec2(0u));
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
    vec2 span = ray_span(origin, dir);
#ifdef MARCH_EXACT
    if (EXACT) {
        uint cells;
        imageStore(u_out, ivec2(px), march_cells(dir, span, cells));
        count(px.y, cells);
        return;
    }
#endif
#ifdef MARCH_SAMPLED
    if (SKIP || BRICKED) {
        brick_walk_begin(origin, dir);
    }
    float dt = P.box.w;
    if (JITTER) {
        g_phase = jitter_phase(px, P.jitter.x);
    }
    // The lattice t_k = start + (k + phase)·dt: from the entry, or on the
    // sampling planes (view or object slices), which a ray at angle θ to
    // their normal crosses every h/|cos θ|. Once per ray: no fetch, no mask cost.
    float start = span.x;
    uint n = sample_count(span, dt, g_phase);
    if (PLANES) {
        float c = dot(dir, P.slice_axis.xyz);
        float h = P.slice_anchor.w;
        dt = h / max(abs(c), 1e-6);
        float q_entry = dot(origin + span.x * dir - P.slice_anchor.xyz, P.slice_axis.xyz);
        float s = q_entry / h - 0.5;
        float k0 = c > 0.0 ? ceil(s) : floor(s);
        start = span.x + ((k0 + 0.5) * h - q_entry) / (abs(c) < 1e-6 ? 1.0 : c) - 0.5 * dt;
        n = abs(c) < 1e-6 ? 0u : sample_count(vec2(start, span.y), dt, 0.5);
    }

    // BRICKED: the pixel's state after the pieces before this one.
    bool carry = BRICKED && P.piece_offset.w != 0.0;
    vec4 carried = carry ? imageLoad(u_carry, ivec2(px)) : vec4(0.0);
    vec4 result = vec4(0.0);
    vec4 state = carried;
    uint taken = 0u;
    // A span shorter than its first sample's offset has no sample: blank,
    // whatever the classification (pre-integration's end pieces included).
    // One family runs (MODE is a specialisation constant).
    if (n > 0u) {
#ifdef MARCH_COMPOSITE
        if (MODE == MODE_COMPOSITE) {
            result = march_composite(origin, dir, span, start, dt, n, carried, taken);
            state = result;
        }
#endif
#ifdef MARCH_REDUCE
        if (MODE == MODE_MIP || MODE == MODE_MINIP || MODE == MODE_AVERAGE) {
            float r = MODE == MODE_MIP ? -1.0 : (MODE == MODE_MINIP ? 2.0 : 0.0);
            // (The carry is cleared to zeros: y = 1 marks a running value.)
            r = march_reduce(start, dt, n, carry && carried.y != 0.0 ? carried.x : r, taken);
            // The table maps the result once: the mean's sum over every sample.
            result = vec4(tf_exact(MODE == MODE_AVERAGE ? r / float(n) : r).rgb, 1.0);
            state = vec4(r, 1.0, float(n), 0.0);
        }
#endif
#ifdef MARCH_SURFACE
        if (MODE == MODE_DISTANCE || MODE == MODE_ISO) {
            if (!BRICKED || carried.a == 0.0) {
                float t = first_hit(origin, dir, start, dt, n, P.surface.x, taken);
                if (t >= 0.0) {
                    result = surface_pixel(t, span.x, dir);
                }
                state = result;
            } else {
                // (A piece before this one holds the hit: it stays.)
                result = carried;
            }
        }
#endif
    }
    // BRICKED: ranks meet by their states (bricked::sort_last).
    imageStore(u_out, ivec2(px), BRICKED && P.piece_lo.w != 0u ? state : result);
    if (BRICKED) {
        imageStore(u_carry, ivec2(px), state);
    }
    count(px.y, taken);
#endif
}
