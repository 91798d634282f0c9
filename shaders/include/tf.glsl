// Transfer-function lookups in the baked table (binding 2).

// Per sample: one filtered fetch; tf_map.zw fold in the half-texel offsets.
vec4 tf_sample(float q) {
    return textureLod(u_tf, q * P.tf_map.z + P.tf_map.w, 0.0);
}

// Once per ray: two texel fetches mixed in full float precision, so a linear
// ramp reproduces its value exactly whatever the hardware's filter precision.
vec4 tf_exact(float q) {
    int last = int(P.image.w) - 1;
    float x = clamp(q * P.tf_map.x + P.tf_map.y, 0.0, 1.0) * float(last);
    int i = min(int(x), last - 1);
    return mix(texelFetch(u_tf, i, 0), texelFetch(u_tf, i + 1, 0), x - float(i));
}
