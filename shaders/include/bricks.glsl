// Empty-space skipping: a 3D-DDA over bricks that never moves a sample. The
// samples t_k of the global lattice that fall in the brick holding sample k
// are [k, end); a marcher takes them all or jumps to `end`. Bricks sit on the
// grid of voxel centres: brick b spans voxel coordinates [b·E + ½, (b+1)·E + ½).

// Bricks visited and skipped by this ray (for --stats and bench).
uint g_bricks_visited = 0u;
uint g_bricks_skipped = 0u;

// The ray in voxel units, set once per ray by brick_walk_begin.
vec3 g_o_vox;       // origin
vec3 g_d_vox;       // direction per unit t
vec3 g_inv_d_vox;   // 1 / direction (zeros nudged to 1e-30)
vec3 g_exit_side;   // 1 where the ray moves toward +axis, else 0

void brick_walk_begin(vec3 origin, vec3 dir) {
    g_o_vox = origin * P.voxel.xyz;
    g_d_vox = dir * P.voxel.xyz;
    vec3 safe = mix(g_d_vox, vec3(1e-30), equal(g_d_vox, vec3(0.0)));
    g_inv_d_vox = 1.0 / safe;
    g_exit_side = step(0.0, safe);
}

// One step of the walk from sample k: `distance` is the brick's (the
// marcher's brick_distance, given its running value r; 0 when it can change
// the result) and the return value the first sample past the bricks it
// vouches for: the brick itself when useful, else the whole cube of bricks
// within distance − 1 of it, all empty (`brick`: the brick's index).
// Branch-free: a cube of radius 0 is the brick.
// The brick holding sample k (per axis: bricks on the grid of voxel centres).
ivec3 brick_of(float t0, float dt, uint k) {
    vec3 p = g_o_vox + (t0 + (float(k) + g_phase) * dt) * g_d_vox;
    return clamp(ivec3(floor((p - 0.5) / P.brick_edge.xyz)), ivec3(0), ivec3(P.grid.xyz) - 1);
}

uint brick_index(ivec3 b) {
    ivec3 grid = ivec3(P.grid.xyz);
    return uint((b.z * grid.y + b.y) * grid.x + b.x);
}

uint brick_span(float t0, float dt, uint k, uint n, float r, out uint distance, out uint brick) {
    vec3 edge = P.brick_edge.xyz;
    ivec3 b = brick_of(t0, dt, k);
    brick = brick_index(b);
    distance = brick_distance(brick, r);
    float radius = float(max(distance, 1u) - 1u);
    vec3 cube_exit = vec3(b) + g_exit_side * (2.0 * radius + 1.0) - radius;
    vec3 t_planes = (cube_exit * edge + 0.5 - g_o_vox) * g_inv_d_vox;
    float t_exit = min(min(t_planes.x, t_planes.y), t_planes.z);
    uint end = uint(clamp(ceil((t_exit - t0) / dt - g_phase), 0.0, float(n)));
    g_bricks_visited += 1u;
    return clamp(end, k + 1u, n);
}

// From sample k, skips every brick that cannot change the result, given the
// marcher's running value r, and returns the first sample of the next useful
// span (or n); `end` becomes that span's end.
uint next_useful_span(float t0, float dt, uint k, uint n, float r, out uint end) {
    end = k;
    while (k < n) {
        uint distance;
        uint brick;
        end = brick_span(t0, dt, k, n, r, distance, brick);
        if (distance == 0u) {
            break;
        }
        g_bricks_skipped += 1u;
        k = end;
    }
    return k;
}

// BRICKED: whether this piece owns sample k's brick.
bool piece_owns(float t0, float dt, uint k) {
    uvec3 b = uvec3(brick_of(t0, dt, k));
    return all(greaterThanEqual(b, P.piece_lo.xyz)) && all(lessThan(b, P.piece_hi.xyz));
}

// BRICKED: whether the whole volume's walk takes sample k (its brick is
// useful to the scene, whichever piece owns it).
bool whole_takes(float t0, float dt, uint k) {
    return (brick_empty_distance[brick_index(brick_of(t0, dt, k))] & OCCUPANCY_USEFUL) != 0u;
}
