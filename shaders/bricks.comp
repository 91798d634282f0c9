#version 450
// Brick map: the min and max of the voxels each brick's samples can
// interpolate. Bricks sit on the grid of voxel centres (render/passes/bricks/):
// brick b covers voxels b·E … (b + 1)·E per axis. One invocation per brick
// of C.first … C.last; a piece of a bricked volume (render::bricked) holds
// voxel v of the whole at texel v − C.origin.

layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;

layout(set = 0, binding = 0) uniform sampler3D u_value;
layout(set = 0, binding = 1) writeonly buffer Ranges { vec2 brick_range[]; };

layout(push_constant) uniform Push {
    ivec4 dims;   // xyz: voxels
    ivec4 edges;  // xyz: brick edge per axis, in voxels
    ivec4 grid;   // xyz: bricks per axis
    ivec4 first;  // xyz: the first brick this dispatch covers
    ivec4 last;   // xyz: one past its last
    ivec4 origin; // xyz: the voxel at texel 0
} C;

void main() {
    ivec3 b = C.first.xyz + ivec3(gl_GlobalInvocationID);
    if (any(greaterThanEqual(b, C.last.xyz))) {
        return;
    }
    ivec3 lo = b * C.edges.xyz;
    ivec3 hi = min((b + 1) * C.edges.xyz, C.dims.xyz - 1);
    float mn = 1e30;
    float mx = -1e30;
    for (int z = lo.z; z <= hi.z; ++z) {
        for (int y = lo.y; y <= hi.y; ++y) {
            for (int x = lo.x; x <= hi.x; ++x) {
                float s = texelFetch(u_value, ivec3(x, y, z) - C.origin.xyz, 0).r;
                mn = min(mn, s);
                mx = max(mx, s);
            }
        }
    }
    brick_range[(b.z * C.grid.y + b.y) * C.grid.x + b.x] = vec2(mn, mx);
}
