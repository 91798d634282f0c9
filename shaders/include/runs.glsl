// A batch of a ray's runs of useful bricks, as sample ranges [start, end),
// held in vec4 registers: lavapipe turns a per-lane array index into a
// scatter, so the marchers keep no array. Component i of the pair (lo: 0–3,
// hi: 4–7) is run i.

const uint MAX_RUNS = 8u;

struct Runs {
    uvec4 start_lo;
    uvec4 start_hi;
    uvec4 end_lo;
    uvec4 end_hi;
};

const Runs NO_RUNS = Runs(uvec4(0u), uvec4(0u), uvec4(0u), uvec4(0u));

uint run_start(Runs r, uint i) {
    return i < 4u ? r.start_lo[i & 3u] : r.start_hi[i & 3u];
}

uint run_end(Runs r, uint i) {
    return i < 4u ? r.end_lo[i & 3u] : r.end_hi[i & 3u];
}

// Sets run i's end (and, with `both`, its start): branch-free selects.
void set_run(inout Runs r, uint i, bool both, uint start, uint end) {
    bvec4 lo = equal(uvec4(0u, 1u, 2u, 3u), uvec4(i));
    bvec4 hi = equal(uvec4(4u, 5u, 6u, 7u), uvec4(i));
    r.end_lo = mix(r.end_lo, uvec4(end), lo);
    r.end_hi = mix(r.end_hi, uvec4(end), hi);
    if (both) {
        r.start_lo = mix(r.start_lo, uvec4(start), lo);
        r.start_hi = mix(r.start_hi, uvec4(start), hi);
    }
}
