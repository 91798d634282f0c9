// Voxel boxes (cells.glsl with VOXELS; --integration voxels): each voxel
// a box of constant value, the ray's boxes walked in order and each value
// taken once, weighted by the length inside it.
//
// VOXELS walks boxes by their faces ahead (whole numbers in v, per axis)
// and their texel index, both stepped where the walk crosses: no index or
// clamp rebuilt per box. Outside the volume a box reads the edge voxel, as
// a clamped fetch would: an axis whose walk leaves the volume (or starts
// outside it) stops stepping, its face ahead set to ±BOX_FROZEN, and the
// span goes on in the edge boxes (a grazing ray's f32 span may end past
// the f32 walk's exit).
const float BOX_FROZEN = 1e30;
vec3 g_box_face;
vec3 g_box_end;     // the volume's face ahead per axis: N toward +, 0 toward −
vec3 g_box_frozen;  // ±BOX_FROZEN per axis: a frozen axis's face ahead
uint g_box;
vec3 g_box_step;    // ±1 per axis
ivec3 g_box_stride; // ±1, ±X, ±XY texels per axis

// VOXELS: the walk's per-ray constants (cell_walk_begin).
void box_walk_begin() {
    g_box_step = sign(g_face - 0.5);
    g_box_end = g_face * vec3(g_dims);
    g_box_frozen = g_box_step * BOX_FROZEN;
    g_box_stride = ivec3(g_box_step) * ivec3(1, g_dims.x, g_dims.x * g_dims.y);
}

// VOXELS: the walk at s (cell_walk_at found g_cell there): the box clamped
// into the volume, its faces ahead (an axis already past its last face
// frozen) and its texel index.
void box_walk_at(float s) {
    g_cell = clamp(g_cell, ivec3(0), g_dims - 1);
    vec3 face = vec3(g_cell) + g_face;
    bvec3 behind = lessThanEqual((face - g_v_entry) * g_inv_dv, vec3(s));
    bvec3 left = bvec3(uvec3(behind) & uvec3(equal(face, g_box_end)));
    g_box_face = mix(face, g_box_frozen, left);
    uvec3 u = uvec3(g_cell);
    g_box = (u.z * uint(g_dims.y) + u.y) * uint(g_dims.x) + u.x;
}

// VOXELS: the value of box b (`next_box`: its cell, then its texel index,
// which never leaves the volume).
float box_value(ivec4 b) {
    if (VOXEL_BUFFER == TEXELS_TEXTURE) {
        return texelFetch(u_value, b.xyz, 0).r;
    }
    return stored_value(texelFetch(u_voxels, b.w).r);
}

// VOXELS: the length of the walk's box up to `len`, whose walk then steps
// into the next box (past `len`: lengths 0).
float box_step(inout float s, float len) {
    vec3 exits = (g_box_face - g_v_entry) * g_inv_dv;
    float s_exit = min(min(min(exits.x, exits.y), exits.z), len);
    float box_len = max(s_exit - s, 0.0);
    bvec3 crossed = lessThanEqual(exits, vec3(s_exit));
    bvec3 leaves = equal(g_box_face, g_box_end);
    bvec3 moves = bvec3(uvec3(crossed) & ~uvec3(leaves));
    vec3 ahead = mix(g_box_face + g_box_step, g_box_frozen, leaves);
    g_box_face = mix(g_box_face, ahead, crossed);
    ivec3 moved = mix(ivec3(0), g_box_stride, moves);
    g_box += uint(moved.x + moved.y + moved.z);
    if (VOXEL_BUFFER == TEXELS_TEXTURE || SKIP) {
        g_cell += mix(ivec3(0), ivec3(g_box_step), moves);
    }
    s = s_exit;
    return box_len;
}

// VOXELS: the walk's box (returned: its cell where the texture is read,
// and its texel index), where the ray enters it and how long it stays; the
// walk moves on to the next box.
ivec4 next_box(inout float s, float len, out float start, out float box_len) {
    ivec4 box = ivec4(g_cell, int(g_box));
    start = s;
    box_len = box_step(s, len);
    return box;
}

// VOXELS: the ray's voxel boxes from its entry over a span of `len`, each
// weighted by the length inside it (a box only touched, length 0, holds no
// part of the ray): ∫, max or min (average, MIP, MinIP: the result), or
// the entry s of the first box reaching σ (distance, iso: `hit_s`, else −1).
// Four boxes a batch: their indices and lengths first, then the four loads
// together (lavapipe, the chest CT's DRR: as fast as a box a step without
// skipping, 160 → 100–118 ms with it, the brick lookup paid once a batch).
// With SKIP, a batch may jump from its first box only: never skipping a
// box is always exact.
float walk_voxels(float len, out uint taken, out float hit_s) {
    bool surface = MODE == MODE_DISTANCE || MODE == MODE_ISO;
    float r = MODE == MODE_MIP ? -1.0 : (MODE == MODE_MINIP ? 2.0 : 0.0);
    float s = 0.0;
    taken = 0u;
    hit_s = -1.0;
    uvec3 grid = P.grid.xyz;
    uint steps = uint(g_dims.x + g_dims.y + g_dims.z) + 4u
               + (SKIP ? 8u * (grid.x + grid.y + grid.z + 3u) : 0u);
    for (uint i = 0u; i < steps && s < len; i += 4u) {
        if (SKIP) {
            float next = skip_cells(s, surface ? 0.0 : r);
            if (next != s) {
                s = next;
                continue;
            }
        }
        vec4 start;
        vec4 l;
        ivec4 b0 = next_box(s, len, start.x, l.x);
        ivec4 b1 = next_box(s, len, start.y, l.y);
        ivec4 b2 = next_box(s, len, start.z, l.z);
        ivec4 b3 = next_box(s, len, start.w, l.w);
        vec4 v = vec4(box_value(b0), box_value(b1), box_value(b2), box_value(b3));
        bvec4 crossed = greaterThan(l, vec4(0.0));
        vec4 counted = vec4(crossed);
        if (MODE == MODE_AVERAGE) {
            // In box order, one at a time: a batch's grouping would depend on
            // where skipping made it start, and zeros would not add exactly.
            r = (((r + v.x * l.x) + v.y * l.y) + v.z * l.z) + v.w * l.w;
        } else if (MODE == MODE_MIP) {
            r = max(r, max4(mix(vec4(-1.0), v, crossed)));
        } else if (MODE == MODE_MINIP) {
            r = min(r, min4(mix(vec4(2.0), v, crossed)));
        } else {
            bvec4 hit = bvec4(uvec4(crossed) & uvec4(greaterThanEqual(v, vec4(P.surface.x))));
            if (any(hit)) {
                float j = hit.x ? 0.0 : (hit.y ? 1.0 : (hit.z ? 2.0 : 3.0));
                hit_s = hit.x ? start.x : (hit.y ? start.y : (hit.z ? start.z : start.w));
                // Boxes j + 1 … 3 were walked past the hit, not used.
                taken += uint(dot(counted, step(vec4(0.0, 1.0, 2.0, 3.0), vec4(j))));
                break;
            }
        }
        taken += uint(dot(counted, vec4(1.0)));
    }
    return MODE == MODE_AVERAGE ? r / len : r;
}
