// The reducing ray functions (march.comp): MIP, MinIP and the mean.

// MIP's values, MinIP's negated: both then look for a maximum.
float raised(float v) {
    return MODE == MODE_MINIP ? -v : v;
}

// The most a sample in `brick` can raise to (its stored max; MinIP: −min).
float brick_bound(uint brick) {
    return MODE == MODE_MINIP ? -brick_range[brick].x : brick_range[brick].y;
}

// Whether a brick with bound b and first sample s comes after (cb, cs) in
// the order a skipping MIP takes bricks: by bound, highest first, then front
// to back.
bool after(float b, uint s, float cb, uint cs) {
    return b < cb || (b == cb && s > cs);
}

// Bricks a skipping MIP or MinIP ray keeps per pass: two vec4s of each.
const uint KEPT_BRICKS = 8u;

// The bricks a pass keeps, sorted by bound, highest first: `lo` holds the
// first four, `hi` the next.
struct Kept {
    vec4 bound_lo;
    vec4 bound_hi;
    uvec4 start_lo;
    uvec4 start_hi;
    uvec4 end_lo;
    uvec4 end_hi;
};

// Inserts brick (b, samples [s, e)) into `kept` by its bound (after those
// with an equal one), dropping the last: branch-free, no array (lavapipe
// turns a per-lane array index into a scatter).
void keep(inout Kept kept, float b, uint s, uint e) {
    bvec4 above_lo = greaterThan(vec4(b), kept.bound_lo);
    bvec4 above_hi = greaterThan(vec4(b), kept.bound_hi);
    bvec4 moved_lo = bvec4(false, above_lo.xyz);
    bvec4 moved_hi = bvec4(above_lo.w, above_hi.xyz);
    kept.bound_hi = mix(kept.bound_hi, mix(vec4(b), vec4(kept.bound_lo.w, kept.bound_hi.xyz), moved_hi), above_hi);
    kept.start_hi = mix(kept.start_hi, mix(uvec4(s), uvec4(kept.start_lo.w, kept.start_hi.xyz), moved_hi), above_hi);
    kept.end_hi = mix(kept.end_hi, mix(uvec4(e), uvec4(kept.end_lo.w, kept.end_hi.xyz), moved_hi), above_hi);
    kept.bound_lo = mix(kept.bound_lo, mix(vec4(b), vec4(0.0, kept.bound_lo.xyz), moved_lo), above_lo);
    kept.start_lo = mix(kept.start_lo, mix(uvec4(s), uvec4(0u, kept.start_lo.xyz), moved_lo), above_lo);
    kept.end_lo = mix(kept.end_lo, mix(uvec4(e), uvec4(0u, kept.end_lo.xyz), moved_lo), above_lo);
}

// Puts brick (b, samples [s, e)) in place i of `kept` (walk order).
void put(inout Kept kept, uint i, float b, uint s, uint e) {
    bvec4 lo = equal(uvec4(0u, 1u, 2u, 3u), uvec4(i));
    bvec4 hi = equal(uvec4(4u, 5u, 6u, 7u), uvec4(i));
    kept.bound_lo = mix(kept.bound_lo, vec4(b), lo);
    kept.bound_hi = mix(kept.bound_hi, vec4(b), hi);
    kept.start_lo = mix(kept.start_lo, uvec4(s), lo);
    kept.start_hi = mix(kept.start_hi, uvec4(s), hi);
    kept.end_lo = mix(kept.end_lo, uvec4(e), lo);
    kept.end_hi = mix(kept.end_hi, uvec4(e), hi);
}

// Passes that take bricks by bound; later ones take the rest in walk order.
const uint SORTED_PASSES = 2u;

// MIP or MinIP with SKIP, from the running value r. A pass walks the ray's
// bricks alone (no fetch but the brick map, so the 8 lanes walk in step)
// and keeps KEPT_BRICKS of those whose bound beats r, then takes their
// samples brick by brick. The first SORTED_PASSES keep the highest bounds
// (then front to back) after the last pass's last, and stop the ray when a
// brick's bound no longer beats r (none after it can). Then, so that noise
// (no sample reaching its brick's bound: every brick a candidate) costs at
// most one more walk, passes keep the remaining candidates in walk order,
// each resuming the walk where the last one filled up, and leave out those
// whose bound r has reached by then. The walk cuts [0, n) into the same
// spans every pass (MIP's brick distances are 0 or 1: one brick a step), so
// a span's start names its brick. Every sample left out is bounded by r:
// the result is the unskipped one.
float march_extremum(vec3 tc, vec3 dtc, float t0, float dt, uint n, float r, inout uint taken) {
    float cursor_bound = 3.0e38;
    uint cursor_start = 0u;
    uint resume = 0u;
    uint bricks = 0u;
    uint sampled = 0u;
    bool done = n == 0u;
    for (uint pass = 0u; !done; ++pass) {
        bool sorted = pass < SORTED_PASSES;
        Kept kept = Kept(vec4(-3.0e38), vec4(-3.0e38), uvec4(0u), uvec4(0u), uvec4(0u), uvec4(0u));
        uint count = 0u;
        uint walked = resume;
        while (walked < n) {
            uint distance;
            uint brick;
            uint e = brick_span(t0, dt, walked, n, r, distance, brick);
            float b = brick_bound(brick);
            if (distance == 0u && after(b, walked, cursor_bound, cursor_start)) {
                if (sorted) {
                    keep(kept, b, walked, e);
                } else if (count == KEPT_BRICKS) {
                    break; // the next pass resumes here
                } else {
                    put(kept, count, b, walked, e);
                }
                count += 1u;
            }
            bricks += pass == 0u ? 1u : 0u;
            walked = e;
        }
        uint listed = min(count, KEPT_BRICKS);
        if (sorted) {
            done = count <= KEPT_BRICKS;
            cursor_bound = kept.bound_hi.w;
            cursor_start = kept.start_hi.w;
        } else {
            done = walked >= n;
            resume = walked;
        }
        // One sample an iteration; the next brick when one ends.
        uint i = 0u;
        uint k = 0u;
        uint end = 0u;
        while (i < listed || k < end) {
            if (k >= end) {
                bool lo = i < 4u;
                uint j = i & 3u;
                float bound = lo ? kept.bound_lo[j] : kept.bound_hi[j];
                uint from = lo ? kept.start_lo[j] : kept.start_hi[j];
                uint to = lo ? kept.end_lo[j] : kept.end_hi[j];
                i += 1u;
                if (bound <= raised(r)) {
                    if (sorted) {
                        done = true;
                        break;
                    }
                    continue;
                }
                k = from;
                end = to;
                sampled += 1u;
            }
            float s = value_texture(tc + float(k) * dtc).r;
            r = MODE == MODE_MIP ? max(r, s) : min(r, s);
            taken += 1u;
            k += 1u;
        }
        // No candidate left can beat r.
        done = done || (sorted && cursor_bound <= raised(r));
    }
    g_bricks_skipped += bricks - sampled;
    return r;
}

// The sum of the samples with SKIP: the walk first, a batch of runs of
// useful bricks at a time (runs.glsl), then their samples; the bricks left
// out hold only stored zeros (the occupancy's rule for the mean). From the
// sum r so far.
float sum_of_runs(vec3 tc, vec3 dtc, float t0, float dt, uint n, float r, inout uint taken) {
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
        while (s < count) {
            r += value_texture(tc + float(k) * dtc).r;
            taken += 1u;
            k += 1u;
            if (k >= end) {
                next_run(runs, s, k, end);
            }
        }
    }
    return r;
}

// Max, min or sum of the samples, from the running value r. With SKIP,
// MIP and MinIP leave out bricks that cannot raise the running maximum
// (lower the minimum): march_extremum; the mean leaves out bricks holding
// only zeros: sum_of_runs.
float march_reduce(float t0, float dt, uint n, float r, out uint taken) {
    vec3 tc = g_origin_tc + (t0 + g_phase * dt) * g_dir_tc;
    vec3 dtc = dt * g_dir_tc;
    taken = 0u;
    if (SKIP) {
        return MODE == MODE_AVERAGE ? sum_of_runs(tc, dtc, t0, dt, n, r, taken)
                                    : march_extremum(tc, dtc, t0, dt, n, r, taken);
    }
    for (uint k = 0u; k < n; ++k) {
        float s = value_texture(tc + float(k) * dtc).r;
        if (MODE == MODE_MIP) {
            r = max(r, s);
        } else if (MODE == MODE_MINIP) {
            r = min(r, s);
        } else {
            r += s;
        }
        taken += 1u;
    }
    return r;
}
