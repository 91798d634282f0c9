//! Numbers the shaders and the host must agree on, defined once.
//!
//! `build.rs` includes this file too and serves every constant to the
//! shaders as `#include "shared.glsl"` (`const uint NAME = V;`), so GLSL
//! and Rust read the same definition; the Rust enums take their
//! discriminants from here ([`Mode`](crate::render::Mode) and friends).

/// Defines each `NAME = VALUE;` as a `u32` and lists them all in [`GLSL`].
macro_rules! shared {
    ($( $(#[$doc:meta])* $name:ident = $value:expr; )*) => {
        $( $(#[$doc])* pub const $name: u32 = $value; )*
        /// Every constant by name, for the shaders' generated include.
        pub const GLSL: &[(&str, u32)] = &[$( (stringify!($name), $name) ),*];
    };
}

shared! {
    /// march.comp's ray function (`MODE`): emission–absorption.
    MODE_COMPOSITE = 0;
    /// Maximum intensity projection.
    MODE_MIP = 1;
    /// Minimum intensity projection.
    MODE_MINIP = 2;
    /// Mean of the samples.
    MODE_AVERAGE = 3;
    /// Distance to the first s ≥ σ.
    MODE_DISTANCE = 4;
    /// First hit of s ≥ σ, shaded.
    MODE_ISO = 5;

    /// march.comp's `CLASSIFY`: the TF applied to interpolated values.
    CLASSIFY_POST = 0;
    /// Interpolated pre-classified voxels (binding `classified`).
    CLASSIFY_PRE = 1;
    /// Pre-integrated segments (binding `classified`).
    CLASSIFY_PREINT = 2;
    /// A 2D TF over (value, |∇v|) (binding `classified`).
    CLASSIFY_TF2D = 3;

    /// march.comp's `SHADOWS`: none.
    SHADOWS_OFF = 0;
    /// A secondary march toward the light per sample.
    SHADOWS_RAY = 1;
    /// The light's transmittance, precomputed (binding `shadow`).
    SHADOWS_VOLUME = 2;

    /// march.comp's `VOXEL_BUFFER`: exact integration reads the value texture.
    TEXELS_TEXTURE = 0;
    /// It reads the R32F texels' bits (`u_voxels` as R32_UINT).
    TEXELS_BITS = 1;
    /// It reads integers k (`u_voxels` as R16_UINT) and divides them by
    /// `texel_buffer.x`: R16 texels (k / 65535), or a volume's integer values
    /// k = v − lo (k / span, the R32F texel bit for bit).
    TEXELS_INTEGERS = 2;

    /// Voxels per side of the blocks gradient.comp fills (a list of them
    /// per dispatch: only those the scene's useful bricks touch).
    GRADIENT_BLOCK = 4;

    /// A volume rendered in pieces (render::bricked): the occupancy bit of a
    /// brick the scene finds useful, whichever piece owns it (composite, the
    /// one mode that reads it, knows the whole volume's ranges); the
    /// distance in the bits below counts the piece's own useful bricks alone.
    OCCUPANCY_USEFUL = 0x8000_0000;

    /// Counters march.comp adds up per image row, in this order.
    ROW_COUNTERS = 3;
    /// Row counter: samples taken.
    COUNTER_SAMPLES = 0;
    /// Row counter: steps of the brick walk.
    COUNTER_BRICKS_VISITED = 1;
    /// Row counter: walk steps that jumped empty bricks.
    COUNTER_BRICKS_SKIPPED = 2;
}
