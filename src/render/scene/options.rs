//! The enumerated choices of a scene. The ids the shaders test come from
//! `passes::shared`, so Rust and GLSL read one definition.

use crate::render::passes::shared;

named_enum! {
    /// The ray function that reduces the samples along each ray.
    pub enum Mode {
        /// Emission–absorption, front to back.
        Composite = shared::MODE_COMPOSITE => "composite": "emission-absorption compositing through the TF",
        /// Maximum intensity projection.
        Mip = shared::MODE_MIP => "mip": "maximum intensity projection",
        /// Minimum intensity projection.
        Minip = shared::MODE_MINIP => "minip": "minimum intensity projection",
        /// Mean of the samples (X-ray / DRR look).
        Average = shared::MODE_AVERAGE => "average": "mean of the samples (X-ray, DRR)",
        /// Distance from the ray's entry to the first s ≥ σ.
        Distance = shared::MODE_DISTANCE => "distance": "distance from the entry to the first value ≥ --iso",
        /// First hit of s ≥ σ, shaded.
        Iso = shared::MODE_ISO => "iso": "first-hit isosurface at --iso, shaded",
    }
}

impl Mode {
    /// The specialization constant selecting the ray function in march.comp.
    pub fn shader_id(self) -> u32 {
        self as u32
    }

    /// Whether the mode looks for the first s ≥ σ.
    pub fn finds_surface(self) -> bool {
        matches!(self, Mode::Distance | Mode::Iso)
    }
}

named_enum! {
    /// The compositing order of `composite`.
    #[derive(Default)]
    pub enum Compositing {
        /// Front to back ("under"), with early ray termination and skipping.
        #[default]
        Under = 0 => "under": "front to back, with early termination and skipping",
        /// Back to front ("over"): every sample, no early termination, no skipping.
        Over = 1 => "over": "back to front: every sample, no early termination",
    }
}

named_enum! {
    /// Where composite applies the transfer function.
    #[derive(Default)]
    pub enum Classification {
        /// Interpolate values, then classify each sample (the default).
        #[default]
        Post = shared::CLASSIFY_POST => "post": "classify interpolated values",
        /// Classify voxels, then interpolate premultiplied colours (Wittenbrink
        /// et al.): cheaper TFs can blur or lose thin opaque features.
        Pre = shared::CLASSIFY_PRE => "pre": "classify voxels, interpolate colours (RGBA16F volume)",
        /// Pre-integrated segments between consecutive samples (Engel et al.):
        /// a narrow TF peak between two samples is not missed.
        Preint = shared::CLASSIFY_PREINT => "preint": "pre-integrated segments between samples (a 2D table, --preint-entries per axis)",
    }
}

impl Classification {
    /// march.comp's CLASSIFY for this method, or the 2D TF's when one is used.
    pub fn shader_id(self, tf2d: bool) -> u32 {
        if tf2d {
            shared::CLASSIFY_TF2D
        } else {
            self as u32
        }
    }
}

named_enum! {
    /// Where composite's gradients come from.
    #[derive(Default)]
    pub enum Gradients {
        /// The precomputed RGBA16F (gradient, value) texture: one fetch per
        /// sample, 8 bytes per voxel and a pass over the volume (the default).
        #[default]
        Texture = 0 => "texture": "precomputed RGBA16F texture (8 bytes/voxel, one pass)",
        /// Central differences at each sample: six more value fetches, no
        /// memory, no pass (the seed's trade-off).
        OnTheFly = 1 => "on-the-fly": "central differences per sample (6 more fetches, no memory)",
        /// The same texture in RGBA32F: exact values and gradients at twice
        /// the memory (what `voxray sweep --sources` measures RGBA16F against).
        TextureF32 = 2 => "texture-f32": "precomputed RGBA32F texture (16 bytes/voxel, one pass)",
    }
}

impl Gradients {
    /// The same source without rounding: RGBA32F for the RGBA16F texture.
    pub fn exact(self) -> Gradients {
        match self {
            Gradients::Texture => Gradients::TextureF32,
            other => other,
        }
    }
}

named_enum! {
    /// Volumetric shadows from the light (composite).
    #[derive(Default)]
    pub enum Shadows {
        #[default]
        Off = shared::SHADOWS_OFF => "off": "no shadows",
        /// A secondary march toward the light from every sample (the reference; slow).
        Ray = shared::SHADOWS_RAY => "ray": "a march toward the light per sample (slow)",
        /// A precomputed transmittance volume, sampled trilinearly.
        Volume = shared::SHADOWS_VOLUME => "volume": "a precomputed transmittance volume (4 bytes/voxel)",
    }
}

named_enum! {
    /// Where the samples along a ray lie.
    #[derive(Default)]
    pub enum Sampling {
        /// Every δ along each ray from its entry into the box (the default).
        #[default]
        Ray = 0 => "ray": "every step along each ray from its entry",
        /// On planes perpendicular to the view direction, δ apart: what
        /// view-aligned slice-based (3D-texture) rendering samples.
        ViewSlices = 1 => "view-slices": "on planes facing the viewer (3D-texture slicing)",
        /// On the volume's axis planes across the axis closest to the view
        /// direction, δ apart: axis-aligned 2D-texture slicing. A ray at angle θ
        /// to that axis steps δ/cos θ while opacity stays corrected for δ.
        ObjectSlices = 2 => "object-slices": "on the volume's axis planes (2D-texture slicing)",
    }
}

named_enum! {
    /// How MIP, MinIP, average, distance and iso integrate along a ray.
    #[derive(Default)]
    pub enum Integration {
        /// Samples every δ along the ray (the default; composite's only way).
        #[default]
        Sampled = 0 => "sampled": "samples every --step along the ray",
        /// Cell by cell in closed form: the trilinear field along a ray is a
        /// cubic inside each cell, so the mean, max, min and first hit are
        /// exact to float rounding, whatever the step (march.comp's EXACT).
        Exact = 1 => "exact": "closed form per trilinear cell: no step, exact to float rounding",
        /// Closed form over the nearest-neighbour field: each voxel a box of
        /// constant value, weighted by the length the ray spends in it
        /// (Siddon's DRR, plastimatch's `-i exact`). One load per voxel crossed.
        Voxels = 2 => "voxels": "closed form over voxel boxes (nearest neighbour, Siddon): one load a voxel",
    }
}

impl Integration {
    /// Whether rays are integrated in closed form (no samples, no step).
    pub fn closed_form(self) -> bool {
        self != Integration::Sampled
    }
}
