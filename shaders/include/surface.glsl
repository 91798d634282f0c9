// The first-hit ray functions (march.comp): distance and iso.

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
    for (uint i = 0u; i < REFINE; ++i) {
        float mid = 0.5 * (lo + hi);
        bool inside = value_at(mid) >= sigma;
        lo = inside ? lo : mid;
        hi = inside ? mid : hi;
    }
    return 0.5 * (lo + hi);
}
