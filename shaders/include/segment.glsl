// Pre-integrated segments (composite.glsl, CLASSIFY_PREINT): the table's
// colour and opacity for one ray step along which the stored value runs
// from `front` to `back`, and the share of them weighted by the position
// s from front (0) to back (1), which lit marches light at the back end.

// The stored value two samples back, and whether it is one (not at the
// ray's first two samples).
float g_before = 0.0;
bool g_before_ok = false;

#include "optics.glsl"

// The segment's ends (front, back) shifted by the same amount so that its
// mean is the field's, not the chord's: the chord between samples δ apart
// lies above a field curving down by v''δ²/12 on average, which the second
// difference v[k−2] − 2v[k−1] + v[k] ≈ v''δ² estimates, so both ends move
// by minus a twelfth of it (nothing at the ray's first segment), at most a
// sixth of the three samples' range. Not clamped to that range: near an
// extremum the field's mean lies outside it (clamping lost to post on 14 of
// 80 rows of `benches/suite.py --classification`, worst 1.20×, against 3 and
// 1.10×). On a smooth field this is the dominant error of pre-integration:
// a 1D model of the march on a smooth ramp put it at 5× post's error, and
// 15× below post's once shifted (δ = ⅛).
vec2 shifted_ends(float front, float back) {
    float shift = g_before_ok ? (2.0 * front - g_before - back) / 12.0 : 0.0;
    return vec2(front, back) + shift;
}

// A piece of a step: the table entry c (a whole step) over a fraction f of
// it: opacity 1 − (1 − A)^f, exactly, and colour in proportion.
float piece_scale(vec4 c, float f) {
    float a = one_minus_exp(f * optical_depth(c.a));
    return c.a > 1e-6 ? a / c.a : f;
}

// The TF at the table's edges (u = 0, 1), premultiplied: set once per ray
// (table_edges), outside the sample loop.
vec4 g_edge_lo = vec4(0.0);
vec4 g_edge_hi = vec4(0.0);

void table_edges() {
    vec4 lo = texelFetch(u_tf, 0, 0);
    vec4 hi = texelFetch(u_tf, int(P.image.w) - 1, 0);
    g_edge_lo = vec4(lo.rgb * lo.a, lo.a);
    g_edge_hi = vec4(hi.rgb * hi.a, hi.a);
}

// The TF at a table edge (u = 0 or 1) over a fraction f of a step.
vec4 edge_piece(float u, float f) {
    vec4 whole = u < 0.5 ? g_edge_lo : g_edge_hi;
    return whole * piece_scale(whole, f);
}

// The 2D table's segment between table coordinates q (front, back), and in
// back_share its back-weighted part (from the table's second layer when
// `lit`, else from zeros). Where q leaves [0, 1]
// the step is split where the linear value crosses the table's edges: the
// parts outside take the TF's edge entry (a value below the window is not
// a step of values rising from the window's bottom), the part inside its
// table entry over that fraction of the step.
// u is q clamped to [0, 1].
vec4 table_segment(vec2 q, vec2 u, bool lit, out vec4 back_share) {
    vec2 uv = u * P.preint.x + P.preint.y;
    vec4 inside = textureLod(u_table, vec3(uv, 0.0), 0.0);
    vec4 inside_back = lit ? textureLod(u_table, vec3(uv, 1.0), 0.0) : vec4(0.0);
    float d = q.y - q.x;
    if (u == q || d == 0.0) {
        back_share = inside_back;
        return inside;
    }
    vec2 cross = (vec2(0.0, 1.0) - q.x) / d;
    float s0 = clamp(min(cross.x, cross.y), 0.0, 1.0);
    float s1 = clamp(max(cross.x, cross.y), 0.0, 1.0);
    vec4 first = edge_piece(u.x, s0);
    float scale = piece_scale(inside, s1 - s0);
    vec4 middle = inside * scale;
    vec4 last = edge_piece(u.y, 1.0 - s1);
    float t1 = 1.0 - first.a;
    float t2 = t1 * (1.0 - middle.a);
    back_share = 0.5 * s0 * first + t1 * (s0 * middle + (s1 - s0) * scale * inside_back)
               + t2 * 0.5 * (1.0 + s1) * last;
    return first + t1 * middle + t2 * last;
}

// The pre-integrated segment between stored values front and back (see
// the top of the file), and in back_share its back-weighted share when
// `lit` (else zeros). One whose values span less than half an entry of
// the table (PREINT_SIZE per axis) takes the 1D table (LUT_SIZE entries)
// at its middle value instead, blended into the 2D table between half an
// entry and one: the 2D table's bilinear entries would round off the TF's
// knots there, which a smooth ramp over a wide window notices at small
// steps (measured on the chest CT: a blend over [1, 2] entries instead cost
// the narrow peak 2× at δ = ⅛). The middle value's constant segment puts
// back_weight(τ) of itself at the back.
vec4 preint_segment(float front, float back, bool lit, out vec4 back_share) {
    vec2 q = vec2(front, back) * P.tf_map.x + P.tf_map.y;
    vec2 u = clamp(q, 0.0, 1.0);
    vec4 table_back;
    vec4 table = table_segment(q, u, lit, table_back);
    vec4 mid = tf_sample(0.5 * (front + back));
    float w = clamp(2.0 * abs(u.y - u.x) * P.preint.z - 1.0, 0.0, 1.0);
    vec4 constant = vec4(mid.rgb * mid.a, mid.a);
    back_share = lit ? table_back : vec4(0.0);
    if (lit && w < 1.0) {
        back_share = mix(back_weight(optical_depth(mid.a)) * constant, table_back, w);
    }
    return mix(constant, table, w);
}
