// Emission-absorption compositing (march.comp, MODE_COMPOSITE): classification
// (post, pre, pre-integrated, 2D TF), gradient opacity, lighting, shadows,
// and the front-to-back and back-to-front loops.

// The stored value and, when the scene needs it, the gradient at p: one
// RGBA16F fetch with normals or gradient opacity, else one R32F fetch.
vec4 gradient_value(vec3 p) {
    if (NEEDS_GRADIENT && GRADIENTS_ON_THE_FLY) {
        return vec4(gradient_at(p), value_texture(p).r);
    } else if (NEEDS_GRADIENT) {
        return gradient_texture(p);
    }
    return vec4(0.0, 0.0, 0.0, value_texture(p).r);
}

#include "segment.glsl"

// The light's transmittance from texture coordinate p: a march toward the
// light from one step past p to the box, with the same table and step.
float shadow_ray(vec3 p) {
    vec3 x = p * P.box.xyz;
    float dt = P.box.w;
        float exit = clip_to_region(x, P.light.xyz, P.crop_lo.xyz, P.crop_hi.xyz).y;
    uint n = uint(max(ceil(exit / dt) - 1.0, 0.0));
    vec3 step_tc = dt * P.light.xyz / P.box.xyz;
    float t = 1.0;
    for (uint k = 1u; k <= n; ++k) {
        t *= 1.0 - tf_sample(value_texture(p + float(k) * step_tc).r).a;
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
// colour c with gradient g, where the light's visibility is vis; returns it
// premultiplied. Shadows dim what the light adds (diffuse, specular) or,
// unshaded, everything but the ambient share.
vec4 lit_straight(vec4 c, vec3 g, vec3 to_eye, float vis) {
    if (GRADIENT_OPACITY) {
        c.a *= clamp(length(g) * P.gradient_opacity.x + P.gradient_opacity.y, 0.0, 1.0);
    }
    if (SHADING) {
        c.rgb = shade_lit(c.rgb, g, to_eye, vis);
    } else if (SHADOWS != SHADOWS_OFF) {
        c.rgb *= P.material.x + (1.0 - P.material.x) * vis;
    }
    return vec4(c.rgb * c.a, c.a);
}

// The same for a colour that arrives premultiplied.
vec4 lit_premultiplied(vec4 c, vec3 g, vec3 to_eye, float vis) {
    return lit_straight(vec4(c.rgb / max(c.a, 1e-12), c.a), g, to_eye, vis);
}

// lit_straight at texture coordinate p, whose visibility it looks up.
vec4 light_straight(vec4 c, vec3 g, vec3 to_eye, vec3 p) {
    return lit_straight(c, g, to_eye, SHADOWS != SHADOWS_OFF ? visibility(p) : 1.0);
}

// The same for a colour that arrives premultiplied (pre-classified voxels,
// pre-integrated segments).
vec4 light(vec4 c, vec3 g, vec3 to_eye, vec3 p) {
    if (!SHADING && !GRADIENT_OPACITY && SHADOWS == SHADOWS_OFF) {
        return c;
    }
    return lit_premultiplied(c, g, to_eye, SHADOWS != SHADOWS_OFF ? visibility(p) : 1.0);
}

// A pre-integrated segment c lit with lighting interpolated along it: the
// share `back_share` of it with the back end's gradient, the rest with the
// front's (what lighting does to each is linear in the premultiplied
// colour, so the shares light apart and add).
vec4 light_segment(vec4 c, vec4 back_share, vec3 g_front, vec3 g_back, vec3 to_eye, vec3 p) {
    if (!SHADING && !GRADIENT_OPACITY) {
        return light(c, g_back, to_eye, p);
    }
    float vis = SHADOWS != SHADOWS_OFF ? visibility(p) : 1.0;
    vec4 front_share = max(c - back_share, 0.0);
    return lit_premultiplied(front_share, g_front, to_eye, vis) + lit_premultiplied(back_share, g_back, to_eye, vis);
}

// PREINT: the step from sample `front` to `back` (gradient, value), its
// ends shifted for the field's curvature (g_before: the sample before
// front), lit at p with lighting interpolated between its ends.
vec4 preint_step(vec4 front, vec4 back, vec3 to_eye, vec3 p) {
    vec2 ends = shifted_ends(front.a, back.a);
    vec4 back_share;
    vec4 c = preint_segment(ends.x, ends.y, SHADING || GRADIENT_OPACITY, back_share);
    return light_segment(c, back_share, front.rgb, back.rgb, to_eye, p);
}

// One composite sample at texture coordinate p, premultiplied: the TF
// colour and step-corrected opacity (classified here, or before
// interpolation for PRE), times the gradient-opacity ramp, lit if shading.
// PREINT takes the segment from the previous sample `front` (gradient,
// value) instead, its ends shifted for the field's curvature, lit with
// lighting interpolated between its ends (light_segment).
vec4 classify(vec3 p, vec3 to_eye, inout vec4 front) {
    vec4 gv = gradient_value(p);
    if (CLASSIFY == CLASSIFY_PREINT) {
        vec4 c = preint_step(front, gv, to_eye, p);
        g_before = front.a;
        front = gv;
        return c;
    } else if (CLASSIFY == CLASSIFY_PRE) {
        return light(textureLod(u_classified, in_piece(p), 0.0), gv.rgb, to_eye, p);
    } else if (CLASSIFY == CLASSIFY_TF2D) {
        float u = clamp(gv.a * P.tf_map.x + P.tf_map.y, 0.0, 1.0);
        float rows = P.tf2d.w;
        float g = clamp(length(gv.rgb) * P.tf2d.z, 0.0, 1.0) * (rows - 1.0) / rows + 0.5 / rows;
        vec4 c = textureLod(u_table, vec3(u * P.tf2d.x + P.tf2d.y, g, 0.0), 0.0);
        return light_straight(c, gv.rgb, to_eye, p);
    }
    return light_straight(tf_sample(gv.a), gv.rgb, to_eye, p);
}

// PREINT: the piece of a ray between its entry (or exit) and the nearest
// sample, a fraction f of a step, from stored value `front` to `back`: the
// table's segment with its extinction scaled by f (opacity 1 − (1 − A)^f,
// colour in proportion), lit at p with gradient g. Without these two
// pieces a ray that enters or leaves the box inside material (a CT cut by
// its last slices) would lose a step's opacity that post-classification keeps.
vec4 partial_segment(float front, float back, float f, vec3 g, vec3 to_eye, vec3 p) {
    vec4 unused;
    vec4 c = preint_segment(front, back, false, unused);
    return light(c * piece_scale(c, f), g, to_eye, p);
}

// PREINT: the pieces before the first sample and after the last, on the
// ray's span [entry, exit]; where they lie in empty bricks their values
// make no opacity. Once per ray: four fetches, outside the sample loop.
void partial_segments(vec2 span, float t0, float dt, uint n, vec3 to_eye, out vec4 first, out vec4 last) {
    vec3 tc_first = g_origin_tc + (t0 + g_phase * dt) * g_dir_tc;
    vec3 tc_last = g_origin_tc + (t0 + (float(n) - 1.0 + g_phase) * dt) * g_dir_tc;
    vec3 tc_exit = g_origin_tc + span.y * g_dir_tc;
    // Values from the value texture: the gradient texture holds nothing
    // outside the useful bricks' blocks (passes/gradient), where these may lie.
    float entry = value_at(span.x);
    vec4 at_first = vec4(gradient_value(tc_first).rgb, value_texture(tc_first).r);
    vec4 at_exit = vec4(gradient_value(tc_exit).rgb, value_texture(tc_exit).r);
    float before = clamp((t0 + g_phase * dt - span.x) / dt, 0.0, 1.0);
    float after = clamp((span.y - (t0 + (float(n) - 1.0 + g_phase) * dt)) / dt, 0.0, 1.0);
    first = partial_segment(entry, at_first.a, before, at_first.rgb, to_eye, tc_first);
    last = partial_segment(value_texture(tc_last).r, at_exit.a, after, at_exit.rgb, to_eye, tc_exit);
}

// BRICKED, PREINT: a run that goes on from another piece's (the whole
// volume's walk took sample k − 1 there) takes up the state the segment
// from k − 1 needs as that walk left it: the sample k − 1 as `front`, and
// the one before it as classify kept it (from the gradient texture when the
// walk took it, else the value texture: the start of a run).
void resume_segment(vec3 tc, vec3 dtc, uint k, float t0, float dt, inout vec4 front) {
    front = gradient_value(tc + float(k - 1u) * dtc);
    g_before_ok = k > 1u;
    if (k > 1u) {
        vec3 p = tc + float(k - 2u) * dtc;
        g_before = whole_takes(t0, dt, k - 2u) ? gradient_value(p).a : value_texture(p).r;
    }
}

// BRICKED, OVER: march_composite's back-to-front loops over the samples
// this piece owns, from the colour `carried` of the pieces behind it (the
// pieces go back to front). A segment (k − 1, k) goes with sample k; the
// end pieces with the pieces of the last and first samples. Each sample's
// state is fetched afresh, not rolled along: the same texels, so the same values.
vec4 march_over_piece(float t0, float dt, uint n, vec3 to_eye, vec4 first_piece, vec4 last_piece, vec4 carried, out uint taken) {
    vec3 tc = g_origin_tc + (t0 + g_phase * dt) * g_dir_tc;
    vec3 dtc = dt * g_dir_tc;
    vec4 acc = carried;
    taken = 0u;
    if (CLASSIFY == CLASSIFY_PREINT) {
        if (piece_owns(t0, dt, n - 1u)) {
            acc = last_piece;
        }
        for (uint k = n - 1u; k > 0u; --k) {
            if (!piece_owns(t0, dt, k)) {
                continue;
            }
            vec4 back = gradient_value(tc + float(k) * dtc);
            vec4 front = gradient_value(tc + float(k - 1u) * dtc);
            g_before_ok = k > 1u;
            g_before = k > 1u ? gradient_value(tc + float(k - 2u) * dtc).a : front.a;
            vec4 c = preint_step(front, back, to_eye, tc + float(k) * dtc);
            acc = c + (1.0 - c.a) * acc;
            taken += 1u;
        }
        if (piece_owns(t0, dt, 0u)) {
            acc = first_piece + (1.0 - first_piece.a) * acc;
            taken += 1u;
        }
        return acc;
    }
    for (uint j = n; j > 0u; --j) {
        if (piece_owns(t0, dt, j - 1u)) {
            vec4 unused = vec4(0.0);
            vec4 c = classify(tc + float(j - 1u) * dtc, to_eye, unused);
            acc = c + (1.0 - c.a) * acc;
            taken += 1u;
        }
    }
    return acc;
}

// Front-to-back emission-absorption with the "under" operator. The table
// holds opacity already corrected for the step, so no pow per sample.
// With SKIP only the runs of useful bricks are sampled (see below).
// PREINT composites the segments between consecutive samples and the two
// partial ones at the ends: the first sample of the ray only starts a
// segment, as does the first after a jump (the one it would end lies in a
// brick whose neighbourhood the TF leaves empty). BRICKED: from the colour
// `carried` of the pieces in front (front to back only; no end pieces).
vec4 march_composite(vec3 origin, vec3 dir, vec2 span, float t0, float dt, uint n, vec4 carried, out uint taken) {
    vec4 acc = vec4(0.0);
    float stop = P.surface.y;
    vec3 tc = g_origin_tc + (t0 + g_phase * dt) * g_dir_tc;
    vec3 dtc = dt * g_dir_tc;
    vec3 to_eye = -dir;
    taken = 0u;
    vec4 first_piece = vec4(0.0);
    vec4 last_piece = vec4(0.0);
    if (CLASSIFY == CLASSIFY_PREINT) {
        table_edges();
        partial_segments(span, t0, dt, n, to_eye, first_piece, last_piece);
    }
    if (OVER && BRICKED) {
        return march_over_piece(t0, dt, n, to_eye, first_piece, last_piece, carried, taken);
    }
    if (OVER) {
        // Back to front with the "over" operator: no early termination, no skipping.
        if (CLASSIFY == CLASSIFY_PREINT) {
            // Segments (k − 1, k), shifted and lit as below; the shift's
            // second difference takes the sample before the segment.
            acc = last_piece;
            vec4 back = gradient_value(tc + float(n - 1u) * dtc);
            vec4 front = n > 1u ? gradient_value(tc + float(n - 2u) * dtc) : back;
            for (uint k = n - 1u; k > 0u; --k) {
                vec4 before = k > 1u ? gradient_value(tc + float(k - 2u) * dtc) : front;
                g_before_ok = k > 1u;
                g_before = before.a;
                vec4 c = preint_step(front, back, to_eye, tc + float(k) * dtc);
                acc = c + (1.0 - c.a) * acc;
                back = front;
                front = before;
            }
            acc = first_piece + (1.0 - first_piece.a) * acc;
        } else {
            for (uint j = n; j > 0u; --j) {
                vec4 unused = vec4(0.0);
                vec4 c = classify(tc + float(j - 1u) * dtc, to_eye, unused);
                acc = c + (1.0 - c.a) * acc;
            }
        }
        taken = n;
        return acc;
    }
    vec4 front = vec4(0.0);
    bool fresh = true;
    acc = first_piece;
    if (BRICKED) {
        // The piece of the first sample adds the piece before it.
        bool first = CLASSIFY == CLASSIFY_PREINT && piece_owns(t0, dt, 0u);
        acc = first ? first_piece : carried;
        if (acc.a >= stop) {
            return acc; // the ray stopped in a piece in front
        }
    }
    if (SKIP) {
        // Two phases. First the brick walk alone (no fetch but the brick
        // flags) gathers the runs of useful bricks as sample ranges; then a
        // sample loop with no walk code in it runs through those ranges.
        // Interleaving the two made every lane pay the walk, under the lane
        // mask, whenever any of its 8 neighbours crossed a brick. A ray with
        // more runs than MAX_RUNS takes them in batches: samples are only
        // ever taken inside useful bricks (the gradient texture holds
        // nothing else: passes/gradient).
        // The end of the last batch's last run (n: none yet).
        uint last_end = n;
        for (uint walked = 0u; walked < n;) {
            Runs runs;
            uint tail;
            uint count = gather_runs(t0, dt, n, walked, runs, tail);
            if (count == 0u) {
                break;
            }
            uint s = 0u;
            uint k = runs.start_lo.x;
            uint end = runs.end_lo.x;
            // Pre-integration starts afresh unless this run continues the last.
            fresh = k != last_end;
            while (s < count) {
                if (CLASSIFY == CLASSIFY_PREINT && fresh && k > 0u) {
                    if (BRICKED && whole_takes(t0, dt, k - 1u)) {
                        // The run goes on from another piece's.
                        resume_segment(tc, dtc, k, t0, dt, front);
                        fresh = false;
                    } else {
                        // The sample before a run, for the next segment's
                        // curvature shift (as if nothing were skipped).
                        front.a = value_texture(tc + float(k - 1u) * dtc).r;
                    }
                }
                vec4 c = classify(tc + float(k) * dtc, to_eye, front);
                c = CLASSIFY == CLASSIFY_PREINT && fresh ? vec4(0.0) : c;
                g_before_ok = k > 0u;
                fresh = false;
                acc += (1.0 - acc.a) * c;
                taken += 1u;
                k += 1u;
                if (acc.a >= stop) {
                    return acc;
                }
                if (k >= end) {
                    uint ended = k;
                    next_run(runs, s, k, end);
                    fresh = k != ended;
                }
            }
            last_end = tail;
        }
        if (BRICKED && CLASSIFY == CLASSIFY_PREINT && !piece_owns(t0, dt, n - 1u)) {
            return acc; // the piece of the last sample adds the piece after it
        }
        return acc + (1.0 - acc.a) * last_piece;
    }
    for (uint k = 0u; k < n; ++k) {
        vec4 c = classify(tc + float(k) * dtc, to_eye, front);
        c = CLASSIFY == CLASSIFY_PREINT && fresh ? vec4(0.0) : c;
        g_before_ok = k > 0u;
        fresh = false;
        acc += (1.0 - acc.a) * c;
        taken += 1u;
        if (acc.a >= stop) {
            return acc;
        }
    }
    return acc + (1.0 - acc.a) * last_piece;
}
