// Blinn-Phong with a gradient normal, two-sided. A zero gradient (flat
// region) faces the viewer: ambient + diffuse, never a NaN.
// `vis` scales what the light adds (shadows): 1 fully lit.

// The Blinn-Phong half vector of this ray, normalize(to_light + to_eye): the
// eye direction is the ray's own, so it is set once per ray, not per sample.
vec3 g_halfway = vec3(0.0, 0.0, 1.0);

vec3 shade_lit(vec3 color, vec3 gradient, vec3 to_eye, float vis) {
    float len = length(gradient);
    vec3 n = len > 1e-12 ? -gradient / len : to_eye;
    n = dot(n, to_eye) < 0.0 ? -n : n;
    vec3 to_light = P.light.xyz;
    float diffuse = max(dot(n, to_light), 0.0);
    float specular = pow(max(dot(n, g_halfway), 0.0), P.material.w);
    return color * (P.material.x + vis * P.material.y * diffuse) + vis * P.material.z * specular;
}

vec3 shade(vec3 color, vec3 gradient, vec3 to_eye) {
    return shade_lit(color, gradient, to_eye, 1.0);
}
