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

// MIP or MinIP with SKIP, from the running value r. A pass walks the ray's
// bricks alone (no fetch but the brick map, so the 8 lanes walk in step)
// and keeps the KEPT_BRICKS whose bound beats r, by bound (then front to
// back), among those after the last pass's last; then takes their samples,
// brick by brick, until a brick's bound no longer beats r (then none after
// it can: done) or all are taken (the next pass starts after the last).
// Every sample left out is bounded by r, so the result is the unskipped one.
float march_extremum(vec3 tc, vec3 dtc, float t0, float dt, uint n, float r, inout uint taken) {
    float cursor_bound = 3.0e38;
    uint cursor_start = 0u;
    bool done = n == 0u;
    while (!done) {
        Kept kept = Kept(vec4(-3.0e38), vec4(-3.0e38), uvec4(0u), uvec4(0u), uvec4(0u), uvec4(0u));
        uint count = 0u;
        for (uint walked = 0u; walked < n;) {
            uint distance;
            uint brick;
            uint e = brick_span(t0, dt, walked, n, r, distance, brick);
            float b = brick_bound(brick);
            if (distance == 0u && after(b, walked, cursor_bound, cursor_start)) {
                keep(kept, b, walked, e);
                count += 1u;
            } else if (distance != 0u) {
                g_bricks_skipped += 1u;
            }
            walked = e;
        }
        uint listed = min(count, KEPT_BRICKS);
        done = count <= KEPT_BRICKS;
        cursor_bound = kept.bound_hi.w;
        cursor_start = kept.start_hi.w;
        // One sample an iteration; the next brick when one ends.
        uint i = 0u;
        uint k = 0u;
        uint end = 0u;
        while (i < listed || k < end) {
            if (k >= end) {
                bool lo = i < 4u;
                uint j = i & 3u;
                if ((lo ? kept.bound_lo[j] : kept.bound_hi[j]) <= raised(r)) {
                    done = true;
                    break;
                }
                k = lo ? kept.start_lo[j] : kept.start_hi[j];
                end = lo ? kept.end_lo[j] : kept.end_hi[j];
                i += 1u;
            }
            float s = textureLod(u_value, tc + float(k) * dtc, 0.0).r;
            r = MODE == MODE_MIP ? max(r, s) : min(r, s);
            taken += 1u;
            k += 1u;
        }
    }
    return r;
}

// Max, min or mean of the samples; the table maps the result once. With
// SKIP, MIP and MinIP leave out bricks that cannot raise the running
// maximum (lower the minimum): march_extremum; the mean jumps bricks
// holding only zeros.
vec4 march_reduce(vec3 origin, vec3 dir, float t0, float dt, uint n, out uint taken) {
    vec3 tc = g_origin_tc + (t0 + g_phase * dt) * g_dir_tc;
    vec3 dtc = dt * g_dir_tc;
    float r = MODE == MODE_MIP ? -1.0 : (MODE == MODE_MINIP ? 2.0 : 0.0);
    taken = 0u;
    if (SKIP && MODE != MODE_AVERAGE) {
        r = march_extremum(tc, dtc, t0, dt, n, r, taken);
        return vec4(tf_exact(r).rgb, 1.0);
    }
    uint k = 0u;
    uint end = SKIP ? 0u : n;
    while (k < n) {
        if (SKIP && k >= end) {
            k = next_useful_span(t0, dt, k, n, r, end);
        }
        if (k < n) {
            float s = textureLod(u_value, tc + float(k) * dtc, 0.0).r;
            if (MODE == MODE_MIP) {
                r = max(r, s);
            } else if (MODE == MODE_MINIP) {
                r = min(r, s);
            } else {
                r += s;
            }
            taken += 1u;
            k += 1u;
        }
    }
    if (MODE == MODE_AVERAGE) {
        r /= float(n);
    }
    return vec4(tf_exact(r).rgb, 1.0);
}
