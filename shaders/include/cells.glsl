// Exact integration (march.comp with EXACT; --integration exact): no
// samples. The ray crosses the trilinear cells of the value texture in
// order (a 3D DDA) and each ray function is evaluated in closed form on each
// cell's segment, where the field along the ray is a cubic in t.
//
// Voxel coordinates v = tc·N − ½ put voxel centres on integers: cell c spans
// [c, c + 1] per axis and reads voxels c and c + 1, clamped to the edge as
// the sampler clamps (the half-voxel border is constant across). Bricks sit
// on the same planes: brick b holds cells b·E … (b + 1)·E − 1, whose corners
// are the voxels its min/max covers, so skipping a brick skips whole cells.
// Corner values come from the texel buffer (or the texture) and are mixed
// in f32 here: exact on hardware whose trilinear filter has 8-bit weights too.

ivec3 g_dims;       // voxels per axis
vec3 g_v_entry;     // v at the span's entry (s = 0)
vec3 g_dv;          // dv/ds: the ray direction in voxels per world unit
vec3 g_inv_dv;      // 1 / g_dv, |dv| < 1e-30 nudged to ±1e-30
vec3 g_face;        // 1 where the ray moves toward +axis, else 0
ivec3 g_cell;       // the cell the walk is in
ivec3 g_brick = ivec3(-1); // the brick last looked up (SKIP)

// A texel buffer's texel as the stored value: R32F bits, or
// (TEXELS_INTEGERS) k / d as the host rounds texels (its f64 quotient to
// f32) where the device divides correctly rounded, as lavapipe does (for
// d ≤ 65535 the f64 quotient never rounds to an f32 tie:
// tests/texel_buffer.rs tries every pair). Vulkan allows a division 2.5
// ulp off; such a GPU reads the words within that of the texels. (A
// multiply by 1/d and a Markstein step would be exact only with a fused
// fma, which Vulkan does not promise and lavapipe does not give.)
float stored_value(uint k) {
    return VOXEL_BUFFER == TEXELS_BITS ? uintBitsToFloat(k) : float(k) / P.texel_buffer.x;
}

float voxel(ivec3 c) {
    ivec3 v = clamp(c, ivec3(0), g_dims - 1);
    if (VOXEL_BUFFER == TEXELS_TEXTURE) {
        return texelFetch(u_value, v, 0).r;
    }
    uvec3 u = uvec3(v);
    return stored_value(texelFetch(u_voxels, int((u.z * uint(g_dims.y) + u.y) * uint(g_dims.x) + u.x)).r);
}

// s of the first cell face ahead of the walk, per axis.
vec3 cell_exits() {
    return (vec3(g_cell) + g_face - g_v_entry) * g_inv_dv;
}

// The voxel-box walk's own state (boxes.glsl, included below).
void box_walk_begin();
void box_walk_at(float s);

void cell_walk_at(float s) {
    g_cell = ivec3(floor(g_v_entry + s * g_dv));
    if (VOXELS) {
        box_walk_at(s);
    }
}

void cell_walk_begin(vec3 dir, float entry) {
    g_dims = textureSize(u_value, 0);
    // VOXELS walks the voxels' boxes: v + ½ puts box i on [i, i + 1].
    g_v_entry = (g_origin_tc + entry * g_dir_tc) * vec3(g_dims) - (VOXELS ? 0.0 : 0.5);
    g_dv = dir * P.voxel.xyz;
    // Too small to invert in f32 (zero, or denormal: 1/dv = ∞, and 0·∞ a
    // NaN exit): ±1e-30, keeping the sign.
    vec3 tiny = mix(vec3(1e-30), vec3(-1e-30), lessThan(g_dv, vec3(0.0)));
    vec3 safe = mix(g_dv, tiny, lessThan(abs(g_dv), vec3(1e-30)));
    g_inv_dv = 1.0 / safe;
    g_face = step(0.0, safe);
    if (VOXELS) {
        box_walk_begin();
    }
    cell_walk_at(0.0);
}

// The walk cell's corner values: g_lo on its low-z face (index x + 2y),
// g_hi on its high-z face.
vec4 g_lo;
vec4 g_hi;

void fetch_corners() {
    ivec3 c = g_cell;
    g_lo = vec4(voxel(c), voxel(c + ivec3(1, 0, 0)), voxel(c + ivec3(0, 1, 0)), voxel(c + ivec3(1, 1, 0)));
    g_hi = vec4(voxel(c + ivec3(0, 0, 1)), voxel(c + ivec3(1, 0, 1)), voxel(c + ivec3(0, 1, 1)),
                voxel(c + ivec3(1, 1, 1)));
}

// With SKIP (the walk may jump): steps every axis whose face lies at s_exit;
// the next cell fetches all its corners.
void cell_step_all(vec3 exits, float s_exit) {
    g_cell += ivec3(lessThanEqual(exits, vec3(s_exit))) * ivec3(sign(g_face - 0.5));
}

// Without SKIP: steps across the nearest face only (a corner crossing
// becomes cells of zero length) and keeps the four corners on the face
// crossed; the four on the face ahead are fetched. Branch-free: which face
// is a select, so lavapipe's lanes never run a fetch they do not use.
void cell_step_reusing(vec3 exits) {
    int a = exits.x <= exits.y && exits.x <= exits.z ? 0 : (exits.y <= exits.z ? 1 : 2);
    ivec3 e = ivec3(equal(ivec3(a), ivec3(0, 1, 2)));
    float ahead = g_face[a]; // the corner bit along a of the face ahead
    g_cell += ahead > 0.5 ? e : -e;
    // The other two axes b < c; g holds the face ahead at bits (b, c) = i + 2j.
    ivec3 eb = a == 0 ? ivec3(0, 1, 0) : ivec3(1, 0, 0);
    ivec3 ec = a == 2 ? ivec3(0, 1, 0) : ivec3(0, 0, 1);
    ivec3 base = g_cell + int(ahead) * e;
    vec4 g = vec4(voxel(base), voxel(base + eb), voxel(base + ec), voxel(base + eb + ec));
    // Carried over: corner k of the new cell is corner k xor (bit a) of the old.
    vec4 lo = a == 0 ? g_lo.yxwz : (a == 1 ? g_lo.zwxy : g_hi);
    vec4 hi = a == 0 ? g_hi.yxwz : (a == 1 ? g_hi.zwxy : g_lo);
    vec4 new_lo = a == 0 ? g.xxyy : (a == 1 ? g.xyxy : g);
    vec4 new_hi = a == 0 ? g.zzww : (a == 1 ? g.zwzw : g);
    bvec4 on_lo = a == 0 ? equal(vec4(0.0, 1.0, 0.0, 1.0), vec4(ahead))
                : (a == 1 ? equal(vec4(0.0, 0.0, 1.0, 1.0), vec4(ahead)) : bvec4(ahead < 0.5));
    bvec4 on_hi = a == 2 ? bvec4(ahead > 0.5) : on_lo;
    g_lo = mix(lo, new_lo, on_lo);
    g_hi = mix(hi, new_hi, on_hi);
}

// Linear p(s) = p.x + p.y·s, quadratic q(s) = q.x + q.y·s + q.z·s², cubic
// f(s) = k.x + k.y·s + k.z·s² + k.w·s³. lerp_*(p, q, w, d): p + (q − p)·(w + d·s).
vec2 lerp_const(float p, float q, float w, float d) {
    return vec2(p + (q - p) * w, (q - p) * d);
}

vec3 lerp_linear(vec2 p, vec2 q, float w, float d) {
    vec2 e = q - p;
    return vec3(p.x + e.x * w, p.y + e.y * w + e.x * d, e.y * d);
}

vec4 lerp_quadratic(vec3 p, vec3 q, float w, float d) {
    vec3 e = q - p;
    return vec4(p.x + e.x * w, p.y + e.y * w + e.x * d, p.z + e.z * w + e.y * d, e.z * d);
}

// The trilinear field of the walk's cell along the ray from local position
// w (v − cell), as a cubic in s: x edges, then y faces, then z.
vec4 cell_cubic(vec3 w) {
    float dx = g_dv.x;
    vec2 e00 = lerp_const(g_lo.x, g_lo.y, w.x, dx);
    vec2 e10 = lerp_const(g_lo.z, g_lo.w, w.x, dx);
    vec2 e01 = lerp_const(g_hi.x, g_hi.y, w.x, dx);
    vec2 e11 = lerp_const(g_hi.z, g_hi.w, w.x, dx);
    vec3 f0 = lerp_linear(e00, e10, w.y, g_dv.y);
    vec3 f1 = lerp_linear(e01, e11, w.y, g_dv.y);
    return lerp_quadratic(f0, f1, w.z, g_dv.z);
}

float cubic_at(vec4 k, float s) {
    return ((k.w * s + k.z) * s + k.y) * s + k.x;
}

// ∫₀ᴸ f(s) ds.
float cubic_integral(vec4 k, float len) {
    return len * (k.x + len * (k.y / 2.0 + len * (k.z / 3.0 + len * k.w / 4.0)));
}

// The roots of f' = 3k.w·s² + 2k.z·s + k.y clamped to [0, L] and sorted;
// an end point where there is none. Branch-free (no fetches either way).
vec2 critical_points(vec4 k, float len) {
    float a = 3.0 * k.w;
    float b = 2.0 * k.z;
    float disc = b * b - 4.0 * a * k.y;
    float root = sqrt(max(disc, 0.0));
    float q = -0.5 * (b + (b >= 0.0 ? root : -root));
    float r1 = a != 0.0 ? q / a : 0.0;
    float r2 = q != 0.0 ? k.y / q : 0.0;
    vec2 r = disc >= 0.0 ? clamp(vec2(r1, r2), 0.0, len) : vec2(0.0);
    return vec2(min(r.x, r.y), max(r.x, r.y));
}

// f where its max and min on [0, L] can lie: the ends and the critical points.
vec4 cubic_candidates(vec4 k, float len) {
    vec2 r = critical_points(k, len);
    return vec4(k.x, cubic_at(k, len), cubic_at(k, r.x), cubic_at(k, r.y));
}

float max4(vec4 f) {
    return max(max(f.x, f.y), max(f.z, f.w));
}

float min4(vec4 f) {
    return min(min(f.x, f.y), min(f.z, f.w));
}

// The first s in [0, L] with f(s) ≥ σ, given that one exists: the first
// monotone piece between critical points that reaches σ, then bisection on
// the cubic to f32 resolution (no fetch: once per ray).
float cubic_first_root(vec4 k, float len, float sigma) {
    if (k.x >= sigma) {
        return 0.0;
    }
    vec2 r = critical_points(k, len);
    vec2 piece = cubic_at(k, r.x) >= sigma ? vec2(0.0, r.x)
               : (cubic_at(k, r.y) >= sigma ? r : vec2(r.y, len));
    for (int i = 0; i < 32; ++i) {
        float mid = 0.5 * (piece.x + piece.y);
        piece = cubic_at(k, mid) >= sigma ? vec2(piece.x, mid) : vec2(mid, piece.y);
    }
    return piece.y;
}

// With SKIP: whether the walk's cell lies in a brick that cannot change the
// result given the running value r; if so the walk jumps past the cube of
// empty bricks around it and the new s is returned, else `s` itself.
float skip_cells(float s, float r) {
    vec3 edge = P.brick_edge.xyz;
    ivec3 grid = ivec3(P.grid.xyz);
    ivec3 b = clamp(ivec3(floor(vec3(g_cell) / edge)), ivec3(0), grid - 1);
    if (b == g_brick) {
        return s;
    }
    g_brick = b;
    g_bricks_visited += 1u;
    uint distance = brick_distance(uint((b.z * grid.y + b.y) * grid.x + b.x), r);
    if (distance == 0u) {
        return s;
    }
    g_bricks_skipped += 1u;
    float radius = float(distance - 1u);
    vec3 cube_exit = (vec3(b) + g_face * (2.0 * radius + 1.0) - radius) * edge;
    vec3 s_planes = (cube_exit - g_v_entry) * g_inv_dv;
    float next = max(min(min(s_planes.x, s_planes.y), s_planes.z), s);
    cell_walk_at(next);
    return next;
}

// One cell's segment of length L folded into the running value r: ∫ (average),
// max (MIP), min (MinIP); for distance and iso, whether it reaches σ.
bool reduce_cell(vec4 k, float len, inout float r) {
    if (MODE == MODE_AVERAGE) {
        r += cubic_integral(k, len);
    } else if (MODE == MODE_MIP) {
        r = max(r, max4(cubic_candidates(k, len)));
    } else if (MODE == MODE_MINIP) {
        r = min(r, min4(cubic_candidates(k, len)));
    } else {
        return max4(cubic_candidates(k, len)) >= P.surface.x;
    }
    return false;
}

#include "boxes.glsl"

// The ray's cells from its entry over a span of `len`, reduced by the mode:
// max, min or ∫ (MIP, MinIP, average: r), or the first cell reaching σ
// (distance, iso: `hit` its cubic and [s, L]). `taken` counts cells. With
// SKIP a cell's corners are fetched whole (the walk may have jumped: a
// refill under an if would cost lavapipe its fetches on every step anyway);
// without, four per step, the face ahead (measured on the 256² head MIP:
// a loop per brick refilling after jumps took 140 ms against this one's 116).
float walk_cells(float len, out uint taken, out vec4 hit_cubic, out vec2 hit_span) {
    bool surface = MODE == MODE_DISTANCE || MODE == MODE_ISO;
    float r = MODE == MODE_MIP ? -1.0 : (MODE == MODE_MINIP ? 2.0 : 0.0);
    float s = 0.0;
    taken = 0u;
    hit_span = vec2(-1.0);
    hit_cubic = vec4(0.0);
    // Each step leaves a cell, each jump at least a brick (and may land on a
    // zero-length cell of the brick it left): a ray crosses at most the sum
    // of the dims (+3 border cells) and of the bricks per axis (+3). The cap
    // only guards against NaN rays.
    uvec3 grid = P.grid.xyz;
    uint steps = uint(g_dims.x + g_dims.y + g_dims.z) + 4u
               + (SKIP ? 2u * (grid.x + grid.y + grid.z + 3u) : 0u);
    if (!SKIP) {
        fetch_corners();
    }
    for (uint i = 0u; i < steps && s < len; ++i) {
        if (SKIP) {
            float next = skip_cells(s, surface ? 0.0 : r);
            if (next != s) {
                s = next;
                continue;
            }
        }
        if (SKIP) {
            fetch_corners();
        }
        vec3 exits = cell_exits();
        float s_exit = min(min(min(exits.x, exits.y), exits.z), len);
        float cell_len = max(s_exit - s, 0.0);
        vec4 k = cell_cubic(g_v_entry + s * g_dv - vec3(g_cell));
        taken += 1u;
        if (reduce_cell(k, cell_len, r)) {
            hit_cubic = k;
            hit_span = vec2(s, cell_len);
            break;
        }
        if (SKIP) {
            cell_step_all(exits, s_exit);
        } else {
            cell_step_reusing(exits);
        }
        s = s_exit;
    }
    return MODE == MODE_AVERAGE ? r / len : r;
}

// The pixel of an exactly integrated ray over `span`.
vec4 march_cells(vec3 dir, vec2 span, out uint taken) {
    float len = span.y - span.x;
    if (!(len > 0.0)) {
        taken = 0u;
        return vec4(0.0);
    }
    cell_walk_begin(dir, span.x);
    vec4 k = vec4(0.0);
    vec2 hit;
    float r;
    if (VOXELS) {
        r = walk_voxels(len, taken, hit.x);
    } else {
        r = walk_cells(len, taken, k, hit);
    }
    if (MODE != MODE_DISTANCE && MODE != MODE_ISO) {
        return vec4(tf_exact(r).rgb, 1.0);
    }
    if (hit.x < 0.0) {
        return vec4(0.0);
    }
    float t = span.x + hit.x + (VOXELS ? 0.0 : cubic_first_root(k, hit.y, P.surface.x));
    return surface_pixel(t, span.x, dir);
}
