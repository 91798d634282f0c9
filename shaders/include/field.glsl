// The ray's view of the value field (march.comp): texture coordinates
// along the ray, values at t, and central-difference gradients.

// Texture coordinate of the ray at parameter t: origin_tc + t * dir_tc.
vec3 g_origin_tc;
vec3 g_dir_tc;

float value_at(float t) {
    return value_texture(g_origin_tc + t * g_dir_tc).r;
}

// Central differences one voxel either side of texture coordinate tc (six
// taps), per finest voxel as the gradient pass stores them: the iso normal,
// once per ray, needs no texture.
vec3 gradient_at(vec3 tc) {
    vec3 texel = 1.0 / (P.box.xyz * P.voxel.xyz); // one voxel in texture coordinates
    
    vec3 g;
    for (int a = 0; a < 3; ++a) {
        vec3 step = vec3(0.0);
        step[a] = texel[a];
        g[a] = (value_texture(tc + step).r - value_texture(tc - step).r)
                          * (0.5 * P.voxel[a] * P.voxel.w);
    }
    return g;
}
