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

// When a run ends: the next one (s + 1) to sample, its first sample k and
// its end; past the last run, any (its loop stops on s).
void next_run(Runs runs, inout uint s, out uint k, out uint end) {
    s += 1u;
    uint next = min(s, MAX_RUNS - 1u);
    k = run_start(runs, next);
    end = run_end(runs, next);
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

// Walks from sample `walked` (advancing it) gathering up to MAX_RUNS runs of
// useful bricks (the scene's static map): the walk alone, no fetch but the
// brick map, so the 8 lanes walk in step. Returns how many; `tail` becomes
// the last one's end. A run that finds no room is left for the next batch.
// (Iso and distance keep their interleaved walk: a surface is usually hit
// in the first run, and a run through a body under a skin isovalue spans
// it all: walking it first cost 1.5x.)
uint gather_runs(float t0, float dt, uint n, inout uint walked, out Runs runs, out uint tail) {
    runs = NO_RUNS;
    tail = n;
    uint count = 0u;
    while (walked < n) {
        uint distance;
        uint brick;
        uint e = brick_span(t0, dt, walked, n, 0.0, distance, brick);
        if (distance != 0u) {
            g_bricks_skipped += 1u;
        } else if (count > 0u && tail == walked) {
            set_run(runs, count - 1u, false, 0u, e); // continues the last run
            tail = e;
        } else if (count < MAX_RUNS) {
            set_run(runs, count, true, walked, e);
            count += 1u;
            tail = e;
        } else {
            break; // out of room: this run opens the next batch
        }
        walked = e;
    }
    return count;
}
