//! What to render: the ray function and its parameters, the camera, the
//! transfer functions (1D, 2D, presets, imports).

pub mod camera;
pub mod fit;
mod options;
pub mod presets;
pub mod tf2d;
pub mod transfer;
pub(crate) mod transfer_import;

pub use options::{Classification, Compositing, Gradients, Integration, Mode, Sampling, Shadows};

use crate::error::{Error, Result};
use transfer::TransferFunction;

/// Blinn–Phong coefficients and the light: a headlight along the view
/// direction, or a directional light.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lighting {
    pub ambient: f32,
    pub diffuse: f32,
    pub specular: f32,
    pub shininess: f32,
    /// World direction toward the light; `None` is the headlight.
    pub toward_light: Option<[f64; 3]>,
}

impl Default for Lighting {
    fn default() -> Self {
        Lighting {
            ambient: 0.15,
            diffuse: 0.7,
            specular: 0.25,
            shininess: 24.0,
            toward_light: None,
        }
    }
}

/// Entries of the tables a scene bakes: the 1D TF's, and per axis the
/// pre-integrated segment table's (composite with `preint`). More entries
/// follow a TF's knots more closely; `voxray sweep --sources` measures what
/// the defaults cost against tables four times as fine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TableSizes {
    pub tf: u32,
    pub preint: u32,
}

impl TableSizes {
    pub const DEFAULT: TableSizes = TableSizes {
        tf: transfer::LUT_SIZE as u32,
        preint: crate::render::passes::classify::PREINT_SIZE,
    };
    /// The most entries each may have (the device's image limits may allow fewer).
    pub const MAX: TableSizes = TableSizes {
        tf: 65536,
        preint: 4096,
    };
}

impl Default for TableSizes {
    fn default() -> Self {
        TableSizes::DEFAULT
    }
}

/// Composite's default early-exit opacity. Chosen from the sweep's error
/// sources (`voxray sweep --sources`): at 0.99 termination cost 2·10⁻³ RMSE on
/// the head and the chest CT, as much as δ = ½'s step error there; at 0.999
/// it is 1.5–1.8·10⁻⁴, a tenth of the step error, for 15% more time.
pub const DEFAULT_EARLY_EXIT: f64 = 0.999;

#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub mode: Mode,
    /// Data units for composite/mip/minip/average/iso; world distance for `distance`.
    pub tf: TransferFunction,
    /// Ray step in units of the smallest voxel spacing.
    pub step: f64,
    /// σ for distance and iso, in data units.
    pub iso: f64,
    /// Gradient-normal Blinn–Phong shading (composite and iso).
    pub shading: bool,
    pub lighting: Lighting,
    /// Composite stops once accumulated opacity reaches this; ≥ 1 never stops.
    pub early_exit: f64,
    /// Empty-space skipping over a brick map; never moves a sample.
    pub skip: bool,
    /// The bricks of the skipping map (default: 8 along the finest axis, near cubic in world units).
    pub brick: crate::render::passes::bricks::Brick,
    /// Per-pixel sample phase from a hash of this seed (None: phase ½).
    pub jitter: Option<u32>,
    pub compositing: Compositing,
    /// Gradient-magnitude opacity (VTK's gradient opacity), composite only:
    /// opacity × a ramp from 0 at LO to 1 at HI of |∇v| (data units per world unit).
    pub gradient_opacity: Option<[f64; 2]>,
    /// Composite only: classify after interpolation, before it, or per segment.
    pub classification: Classification,
    pub sampling: Sampling,
    pub shadows: Shadows,
    pub gradients: Gradients,
    /// Composite: classify by (value, |∇v|) with this 2D TF instead of `tf`.
    pub tf2d: Option<std::sync::Arc<tf2d::TransferFunction2D>>,
    /// Bisection steps refining iso/distance hits; None: enough for 1e-4 voxel.
    pub refine: Option<u32>,
    /// Rays see only this world box `[lo, hi]` (VTK's cropping); None: the volume's.
    pub crop: Option<[[f64; 3]; 2]>,
    /// MIP, MinIP, average: only a slab this thick (world units) across the
    /// view direction, centred on the point looked at.
    pub slab: Option<f64>,
    /// MIP, MinIP, average, distance, iso: sampled every δ, or exact per cell.
    pub integration: Integration,
    /// Entries of the baked TF and pre-integration tables.
    pub tables: TableSizes,
}

impl Scene {
    /// `mode` through `tf` with the defaults `voxray render` uses: δ = ½
    /// voxel, shading, headlight, early exit at [`DEFAULT_EARLY_EXIT`], skipping on bricks of 8.
    pub fn new(mode: Mode, tf: TransferFunction) -> Scene {
        Scene {
            mode,
            tf,
            step: 0.5,
            iso: 0.0,
            shading: true,
            lighting: Lighting::default(),
            early_exit: DEFAULT_EARLY_EXIT,
            skip: true,
            brick: crate::render::passes::bricks::Brick::Cubic(8),
            jitter: None,
            compositing: Compositing::Under,
            gradient_opacity: None,
            classification: Classification::Post,
            sampling: Sampling::Ray,
            shadows: Shadows::Off,
            gradients: Gradients::Texture,
            tf2d: None,
            refine: None,
            crop: None,
            slab: None,
            integration: Integration::Sampled,
            tables: TableSizes::DEFAULT,
        }
    }

    /// Whether the march walks the brick map: back-to-front compositing
    /// cannot (it has no running opacity to stop at, and walks backwards).
    pub fn skips(&self) -> bool {
        self.skip && !(self.mode == Mode::Composite && self.compositing == Compositing::Over)
    }

    /// The opacity at which a composite ray stops: the early exit, or
    /// never (2) at 1 and for back-to-front "over", which has no running opacity.
    pub fn stop_opacity(&self) -> f64 {
        if self.early_exit >= 1.0 || self.compositing == Compositing::Over {
            2.0
        } else {
            self.early_exit
        }
    }

    /// Whether samples are lit (Blinn–Phong): shading on, composite or iso.
    pub fn shaded(&self) -> bool {
        self.shading && matches!(self.mode, Mode::Composite | Mode::Iso)
    }

    /// Whether the scene needs the precomputed gradient texture: composite
    /// that is shaded or modulated by gradient magnitude, at every sample. Iso needs one normal per ray and
    /// takes it from six extra taps at the hit instead (no texture, no pass).
    pub fn needs_gradients(&self) -> bool {
        Scene::samples_gradients(
            self.mode,
            self.shading,
            self.gradient_opacity.is_some(),
            self.tf2d.is_some(),
        )
    }

    /// The rule of [`Scene::needs_gradients`], for callers with no scene
    /// yet (the size check made before a volume is read).
    pub fn samples_gradients(
        mode: Mode,
        shading: bool,
        gradient_opacity: bool,
        tf2d: bool,
    ) -> bool {
        mode == Mode::Composite && (shading || gradient_opacity || tf2d)
    }

    /// Whether the gradient texture (and its pass) is needed: gradients at
    /// samples, from the texture rather than on the fly.
    pub fn needs_gradient_texture(&self) -> bool {
        self.needs_gradients() && self.gradients != Gradients::OnTheFly
    }

    /// Checks the parameters a user can get wrong.
    pub fn validate(&self) -> Result<()> {
        if let Some([lo, hi]) = self.crop {
            if (0..3).any(|a| !(lo[a].is_finite() && hi[a].is_finite() && lo[a] < hi[a])) {
                return Err(Error::Scene(format!(
                    "crop {lo:?} to {hi:?}: each axis needs LO < HI, finite"
                )));
            }
        }
        if self.crop.is_some() && self.shadows == Shadows::Volume {
            return Err(Error::Scene(
                "--shadows volume does not crop yet (cropped material would still cast shadows); use --shadows ray".into(),
            ));
        }
        if let Some(slab) = self.slab {
            if !(slab.is_finite() && slab > 0.0) {
                return Err(Error::Scene(format!("slab {slab}: must be positive")));
            }
            if !matches!(self.mode, Mode::Mip | Mode::Minip | Mode::Average) {
                return Err(Error::Scene(format!(
                    "a slab is for mip, minip and average, not {}",
                    self.mode.name()
                )));
            }
        }
        if !(self.step.is_finite() && (1e-3..=64.0).contains(&self.step)) {
            return Err(Error::Scene(format!(
                "step {} voxels: must be in [0.001, 64]",
                self.step
            )));
        }
        if !self.iso.is_finite() {
            return Err(Error::Scene("iso value must be finite".into()));
        }
        if !(self.early_exit.is_finite() && self.early_exit > 0.0 && self.early_exit <= 1.0) {
            return Err(Error::Scene(format!(
                "early-exit opacity {}: must be in (0, 1] (1 never stops)",
                self.early_exit
            )));
        }
        if !self.brick.is_valid() {
            return Err(Error::Scene(format!(
                "brick {:?}: must be 4, 8 or 16 voxels along the finest axis, or edges of 1 to {}",
                self.brick,
                crate::render::passes::bricks::MAX_BRICK_EDGE
            )));
        }
        let l = self.lighting;
        if !(l.shininess > 0.0 && l.shininess.is_finite()) {
            return Err(Error::Scene("shininess must be positive".into()));
        }
        if [l.ambient, l.diffuse, l.specular]
            .iter()
            .any(|k| !(k.is_finite() && *k >= 0.0))
        {
            return Err(Error::Scene(
                "ambient, diffuse and specular must be ≥ 0".into(),
            ));
        }
        if self.classification != Classification::Post && self.mode != Mode::Composite {
            return Err(Error::Scene(format!(
                "--classification {} applies to composite only",
                self.classification.name()
            )));
        }
        if let Some(t) = &self.tf2d {
            if self.mode != Mode::Composite || self.classification != Classification::Post {
                return Err(Error::Scene(
                    "--tf2d applies to composite with post-classification".into(),
                ));
            }
            t.validate()?;
        }
        if self.shadows != Shadows::Off && self.mode != Mode::Composite {
            return Err(Error::Scene(format!(
                "--shadows {} applies to composite only",
                self.shadows.name()
            )));
        }
        if self.jitter.is_some() && self.sampling != Sampling::Ray {
            return Err(Error::Scene(format!(
                "--jitter moves samples along rays; it does not apply to --sampling {}",
                self.sampling.name()
            )));
        }
        if self.integration.closed_form() {
            self.validate_exact()?;
        }
        if self.refine.is_some_and(|n| n > 64) {
            return Err(Error::Scene(
                "--refine takes at most 64 bisection steps".into(),
            ));
        }
        if let Some([lo, hi]) = self.gradient_opacity {
            if !(lo.is_finite() && hi.is_finite() && hi > lo && lo >= 0.0) {
                return Err(Error::Scene(
                    "--gradient-opacity LO,HI needs 0 ≤ LO < HI".into(),
                ));
            }
        }
        let (t, max) = (self.tables, TableSizes::MAX);
        for (flag, n, most) in [("tf", t.tf, max.tf), ("preint", t.preint, max.preint)] {
            if !(2..=most).contains(&n) {
                return Err(Error::Scene(format!(
                    "--{flag}-entries {n}: must be in [2, {most}]"
                )));
            }
        }
        if let Some(d) = l.toward_light {
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            if !(len.is_finite() && len > 0.0) {
                return Err(Error::Scene("--light-dir must be a non-zero vector".into()));
            }
        }
        self.tf.validate()
    }

    /// Exact integration has no samples: nothing that places, classifies or
    /// composites samples applies.
    fn validate_exact(&self) -> Result<()> {
        let refuse = |what: &str| {
            Err(Error::Scene(format!(
                "--integration {} {what}; it has no samples to place",
                self.integration.name()
            )))
        };
        if self.mode == Mode::Composite {
            return refuse("is for mip, minip, average, distance and iso, not composite");
        }
        if self.jitter.is_some() {
            return refuse("takes no --jitter");
        }
        if self.sampling != Sampling::Ray {
            return refuse("takes no --sampling");
        }
        if self.refine.is_some() {
            return refuse("finds hits in closed form: it takes no --refine");
        }
        Ok(())
    }

    /// Bisection steps for iso/distance hits: `refine`, or by default enough
    /// to shrink the bracket (one step, δ voxels) below 1e-4 voxel.
    pub fn refine_iterations(&self) -> u32 {
        self.refine
            .unwrap_or_else(|| (self.step / 1e-4).log2().ceil().max(0.0) as u32)
    }
}
