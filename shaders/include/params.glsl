// Per-frame parameters of march.comp (std140). build.rs reflects this block
// into render::passes::shaders::march::Params; MarchParams::to_gpu fills it.
layout(std140, set = 0, binding = 5) uniform Params {
    vec4 eye;        // xyz: ray origin at the image centre
    vec4 origin_dx;  // xyz: origin offset per unit of normalised x (orthographic)
    vec4 origin_dy;
    vec4 dir;        // xyz: direction at the image centre (not normalised)
    vec4 dir_dx;     // xyz: direction change per unit of normalised x (perspective)
    vec4 dir_dy;
    vec4 box;        // xyz: box size in world units; w: world step
    vec4 light;      // xyz: unit vector toward the light
    vec4 material;   // ambient, diffuse, specular, shininess
    vec4 tf_map;     // exact table coordinate u = q*x + y; sampler coordinate = q*z + w
    vec4 surface;    // x: iso value (normalised); y: early-exit opacity
    uvec4 image;     // width, height, (unused: march.comp's REFINE), table size
    vec4 voxel;      // xyz: voxels per world unit (1/spacing); w: the finest spacing (gradient unit)
    uvec4 grid;      // xyz: bricks per axis
    vec4 brick_edge; // xyz: brick edge per axis, in voxels
    uvec4 jitter;    // x: seed (march.comp's JITTER says whether phases are jittered)
    vec4 gradient_opacity; // factor = clamp(|grad s| * x + y, 0, 1)
    vec4 preint;     // pre-integrated table coordinate = u * x + y (texel centres); z: entries − 1
    vec4 slice_axis;   // xyz: unit normal of the sampling planes (PLANES: whether rays sample on them)
    vec4 slice_anchor; // xyz: a point of plane index -1/2; w: plane spacing (world)
    vec4 tf2d;         // x, y: value-axis texel map; z: gradient axis per |grad s|; w: rows
    vec4 crop_lo;      // xyz: low corner of the region rays see (world; the box unless --crop)
    vec4 crop_hi;      // xyz: its high corner
    vec4 slab;         // xyz: unit normal of a slab (the view direction); w: half thickness (SLAB: whether there is one)
    vec4 slab_centre;  // xyz: the slab's middle (the point the camera looks at)
    // BRICKED (march.comp's in_piece), per axis: the whole volume's voxels,
    // the piece's first texel (w: 1 when u_carry holds the pieces before
    // this one), 1 / its texels where the axis is split (else 0).
    vec4 piece_scale;
    vec4 piece_offset;
    vec4 piece_inverse;
    uvec4 piece_lo;    // xyz: the piece's first brick-map brick; w: 1 when u_out takes the state
    uvec4 piece_hi;    // xyz: one past its last
    uvec4 piece_pixels; // xy: the first pixel of the piece's dispatch (the rays that can meet it)
    vec4 texel_buffer; // x: TEXELS_INTEGERS: what u_voxels' integers are divided by (render::passes::voxels)
} P;
