#version 450
// Brick map: the min and max of every B³ brick of the value texture, each
// widened by a one-voxel apron so that any trilinear footprint of a point
// inside the brick lies within its range. One invocation per brick.

layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;

layout(set = 0, binding = 0) uniform sampler3D u_value;
layout(set = 0, binding = 1) writeonly buffer Ranges { vec2 brick_range[]; };

layout(push_constant) uniform Push {
    ivec4 dims;   // xyz: voxels; w: brick edge B
    ivec4 grid;   // xyz: bricks per axis
} C;

void main() {
    ivec3 b = ivec3(gl_GlobalInvocationID);
    if (any(greaterThanEqual(b, C.grid.xyz))) {
        return;
    }
    int edge = C.dims.w;
    ivec3 lo = max(b * edge - 1, ivec3(0));
    ivec3 hi = min((b + 1) * edge, C.dims.xyz - 1);
    float mn = 1e30;
    float mx = -1e30;
    for (int z = lo.z; z <= hi.z; ++z) {
        for (int y = lo.y; y <= hi.y; ++y) {
            for (int x = lo.x; x <= hi.x; ++x) {
                float s = texelFetch(u_value, ivec3(x, y, z), 0).r;
                mn = min(mn, s);
                mx = max(mx, s);
            }
        }
    }
    brick_range[(b.z * C.grid.y + b.y) * C.grid.x + b.x] = vec2(mn, mx);
}
