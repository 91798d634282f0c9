// The reducing ray functions (march.comp): MIP, MinIP and the mean.

// Max, min or mean of the samples; the table maps the result once. With
// SKIP, MIP jumps bricks whose max cannot raise the running maximum (MinIP:
// lower the minimum) and the mean jumps bricks holding only zeros.
vec4 march_reduce(vec3 origin, vec3 dir, float t0, float dt, uint n, out uint taken) {
    vec3 tc = g_origin_tc + (t0 + g_phase * dt) * g_dir_tc;
    vec3 dtc = dt * g_dir_tc;
    float r = MODE == MODE_MIP ? -1.0 : (MODE == MODE_MINIP ? 2.0 : 0.0);
    taken = 0u;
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
