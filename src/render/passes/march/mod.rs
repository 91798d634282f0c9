//! The march pass (`march.comp`): its per-frame parameters (f64, shared with
//! the CPU reference, and as the shader's generated `Params` block), its
//! specialisation, its targets (targets.rs) and its pipelines and dispatch
//! (pass.rs).

use glam::DVec3;

mod pass;
mod targets;

pub use pass::{Inputs, MarchPass};
pub use targets::Targets;

use super::shaders::march;
use super::shared;
use crate::render::camera::RayFrame;
use crate::render::scene::{Compositing, Gradients, Integration, Mode, Sampling, Scene};
use crate::render::texels::Normalization;

/// The specialisation constants of `scene`'s pipeline (also its cache key);
/// `texels`: where exact integration reads texels (`TEXELS_*`: the texture,
/// or the texel buffer of render::passes::voxels); `bricked`: whether the
/// textures hold a piece of the volume (render::bricked).
pub fn specialization(scene: &Scene, texels: u32, bricked: bool) -> march::Spec {
    let exact = scene.integration.closed_form();
    march::Spec {
        mode: scene.mode.shader_id(),
        shading: scene.shaded().into(),
        skip: scene.skips().into(),
        over: (scene.compositing == Compositing::Over).into(),
        gradient_opacity: (scene.mode == Mode::Composite && scene.gradient_opacity.is_some())
            .into(),
        classify: scene.classification.shader_id(scene.tf2d.is_some()),
        shadows: scene.shadows as u32,
        gradients_on_the_fly: (scene.gradients == Gradients::OnTheFly).into(),
        needs_gradient: scene.needs_gradients().into(),
        exact: exact.into(),
        voxel_buffer: if exact {
            texels
        } else {
            shared::TEXELS_TEXTURE
        },
        voxels: (scene.integration == Integration::Voxels).into(),
        bricked: bricked.into(),
        slab: scene.slab.is_some().into(),
        jitter: scene.jitter.is_some().into(),
        planes: (scene.sampling != Sampling::Ray).into(),
        // Surface modes alone read it: others share one pipeline whatever the step.
        refine: match scene.mode {
            Mode::Distance | Mode::Iso if !exact => scene.refine_iterations(),
            _ => 0,
        },
    }
}

/// The affine maps from the shader's quantity q to table coordinates:
/// (exact u = q·x + y, sampler u = q·z + w). q is the normalised value, or
/// the world distance in `distance` mode.
pub fn tf_map(scene: &Scene, norm: &Normalization) -> [f64; 4] {
    let (d0, d1) = scene
        .tf2d
        .as_ref()
        .map_or_else(|| scene.tf.domain(), |t| t.value_range);
    let width = d1 - d0;
    let (x, y) = if scene.mode == Mode::Distance {
        (1.0 / width, -d0 / width)
    } else {
        (norm.span() / width, (norm.lo - d0) / width)
    };
    let n = f64::from(scene.tables.tf);
    let scale = (n - 1.0) / n;
    [x, y, x * scale, y * scale + 0.5 / n]
}

/// Where a ray's samples lie: t_k = start + (k + phase)·dt for k < n, given
/// its span [entry, exit]. Along the ray from the entry, or on planes
/// (`slices`): the ray then steps h/|cos θ| and starts at the first plane
/// inside. The lattice march.comp's `main` computes, in f64 (the tests hold
/// the GPU to the CPU reference built on it).
pub fn sample_lattice(
    p: &MarchParams,
    origin: DVec3,
    dir: DVec3,
    (entry, exit): (f64, f64),
    phase: f64,
) -> (f64, f64, f64, u32) {
    let Some((axis, anchor, h)) = p.slices else {
        let n = crate::render::camera::sample_count(exit - entry, p.world_step, phase);
        return (entry, p.world_step, phase, n);
    };
    let c = dir.dot(axis);
    if c.abs() < 1e-6 {
        return (entry, p.world_step, 0.5, 0); // parallel to the planes: no sample
    }
    let dt = h / c.abs();
    let q_entry = (origin + entry * dir - anchor).dot(axis);
    let s = q_entry / h - 0.5;
    let k0 = if c > 0.0 { s.ceil() } else { s.floor() };
    let first = entry + ((k0 + 0.5) * h - q_entry) / c;
    let start = first - 0.5 * dt;
    (
        start,
        dt,
        0.5,
        crate::render::camera::sample_count(exit - start, dt, 0.5),
    )
}

/// A frame's march parameters, in f64 for the CPU reference: what the
/// shader's `Params` block holds, plus what `specialization` turns into
/// constants instead (whether a slab, jitter or planes apply; the bisection
/// steps), which `to_gpu` leaves out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarchParams {
    pub frame: RayFrame,
    pub extent: DVec3,
    pub world_step: f64,
    pub light: DVec3,
    pub material: [f64; 4],
    pub tf_map: [f64; 4],
    /// σ normalised, early-exit opacity (≥ 1 never stops: 2 is sent).
    pub surface: [f64; 2],
    pub width: u32,
    pub height: u32,
    pub refine_iterations: u32,
    /// Voxels per world unit along each axis.
    pub to_voxel: [f64; 3],
    /// World units per gradient unit (the finest spacing).
    pub gradient_unit: f64,
    /// Brick edges in voxels per axis.
    pub brick: [u32; 3],
    /// Bricks per axis.
    pub grid: [u32; 3],
    pub jitter: Option<u32>,
    /// The gradient-opacity ramp on |∇s| of stored (normalised) values: x, y.
    pub gradient_opacity: [f64; 2],
    /// The 2D TF's table map: value-axis texel scale and offset, gradient
    /// axis per |∇s| (stored units per world), rows.
    pub tf2d: [f64; 4],
    /// Sampling planes (unit normal, a point of plane −½, spacing), or None
    /// for samples every step along each ray.
    pub slices: Option<(DVec3, DVec3, f64)>,
    /// The region rays see: the crop box within the volume's.
    pub region: [DVec3; 2],
    /// A slab across the view: (unit normal, centre, half thickness).
    pub slab: Option<(DVec3, DVec3, f64)>,
    pub tables: crate::render::scene::TableSizes,
    /// The piece of a volume rendered in pieces that the textures hold, as
    /// this frame marches it.
    pub piece: Option<crate::render::bricked::PiecePass>,
}

impl MarchParams {
    pub fn new(
        scene: &Scene,
        frame: RayFrame,
        (dims, spacing): ([u32; 3], [f64; 3]),
        norm: &Normalization,
        size: (u32, u32),
    ) -> MarchParams {
        let l = scene.lighting;
        let extent = [0, 1, 2].map(|a| dims[a] as f64 * spacing[a]);
        // The finest spacing: the unit of the ray step and of stored gradients.
        let unit = super::gradient::gradient_unit(spacing);
        let brick = scene.brick.edges(spacing);
        MarchParams {
            frame,
            extent: DVec3::from_array(extent),
            world_step: scene.step * unit,
            light: l
                .toward_light
                .map_or(-frame.forward(), |d| DVec3::from_array(d).normalize()),
            material: [l.ambient, l.diffuse, l.specular, l.shininess].map(|v| v as f64),
            tf_map: tf_map(scene, norm),
            surface: [norm.to_unit(scene.iso), scene.stop_opacity()],
            width: size.0,
            height: size.1,
            refine_iterations: scene.refine_iterations(),
            to_voxel: spacing.map(|s| 1.0 / s),
            gradient_unit: unit,
            brick,
            grid: crate::render::bricks::brick_grid(dims, brick),
            jitter: scene.jitter,
            // |∇v| = |g|·span/unit for a stored gradient g (per finest voxel,
            // `unit` world units): the ramp is |g|·span/(unit·(HI−LO)) − LO/(HI−LO).
            gradient_opacity: scene.gradient_opacity.map_or([0.0, 1.0], |[lo, hi]| {
                [norm.span() / (unit * (hi - lo)), -lo / (hi - lo)]
            }),
            tf2d: scene.tf2d.as_ref().map_or([1.0, 0.0, 0.0, 1.0], |t| {
                let c = t.columns as f64;
                [
                    (c - 1.0) / c,
                    0.5 / c,
                    norm.span() / (unit * t.gradient_max),
                    t.rows as f64,
                ]
            }),
            region: scene
                .crop
                .map_or([DVec3::ZERO, DVec3::from_array(extent)], |[lo, hi]| {
                    let e = DVec3::from_array(extent);
                    [
                        DVec3::from_array(lo).clamp(DVec3::ZERO, e),
                        DVec3::from_array(hi).clamp(DVec3::ZERO, e),
                    ]
                }),
            slab: scene.slab.map(|w| (frame.forward(), frame.focus, w / 2.0)),
            tables: scene.tables,
            piece: None,
            slices: match scene.sampling {
                Sampling::Ray => None,
                Sampling::ViewSlices => Some((frame.forward(), frame.eye, scene.step * unit)),
                Sampling::ObjectSlices => {
                    let f = frame.forward().abs();
                    let axis = if f.x >= f.y && f.x >= f.z {
                        DVec3::X
                    } else if f.y >= f.z {
                        DVec3::Y
                    } else {
                        DVec3::Z
                    };
                    Some((axis, DVec3::ZERO, scene.step * unit))
                }
            },
        }
    }

    /// The part of a ray that samples: inside the region and the slab, t ≥ 0
    /// (ray.glsl's `ray_span`).
    pub fn span(&self, origin: DVec3, dir: DVec3) -> Option<(f64, f64)> {
        let [lo, hi] = self.region;
        let (mut near, mut far) = crate::render::camera::clip_to_region(origin, dir, lo, hi)?;
        if let Some((normal, centre, half)) = self.slab {
            let (d, s) = (dir.dot(normal), (origin - centre).dot(normal));
            let (a, b) = ((-half - s) / d, (half - s) / d);
            (near, far) = (near.max(a.min(b)), far.min(a.max(b)));
        }
        (far > near).then_some((near, far))
    }

    /// The shader's `Params` block (shaders/include/params.glsl), in f32.
    pub fn to_gpu(&self) -> march::Params {
        let f = &self.frame;
        let v4 = |v: DVec3, w: f64| super::vec4(v.to_array(), w);
        let f4 = |v: [f64; 4]| v.map(|x| x as f32);
        let n = f64::from(self.tables.preint);
        let (axis, anchor, h) = self.slices.unwrap_or((DVec3::Z, DVec3::ZERO, 1.0));
        let (piece, carried) = (
            self.piece.map(|q| q.piece),
            self.piece.is_some_and(|q| q.carried),
        );
        march::Params {
            eye: v4(f.eye, 0.0),
            origin_dx: v4(f.origin_dx, 0.0),
            origin_dy: v4(f.origin_dy, 0.0),
            dir: v4(f.dir, 0.0),
            dir_dx: v4(f.dir_dx, 0.0),
            dir_dy: v4(f.dir_dy, 0.0),
            r#box: v4(self.extent, self.world_step),
            light: v4(self.light, 0.0),
            material: f4(self.material),
            tf_map: f4(self.tf_map),
            surface: f4([self.surface[0], self.surface[1], 0.0, 0.0]),
            image: [self.width, self.height, 0, self.tables.tf],
            voxel: super::vec4(self.to_voxel, self.gradient_unit),
            grid: [self.grid[0], self.grid[1], self.grid[2], 0],
            brick_edge: super::vec4(self.brick.map(f64::from), 0.0),
            jitter: [self.jitter.unwrap_or(0), 0, 0, 0],
            gradient_opacity: f4([self.gradient_opacity[0], self.gradient_opacity[1], 0.0, 0.0]),
            preint: f4([(n - 1.0) / n, 0.5 / n, n - 1.0, 0.0]),
            slice_axis: v4(axis, 0.0),
            slice_anchor: v4(anchor, h),
            tf2d: f4(self.tf2d),
            crop_lo: v4(self.region[0], 0.0),
            crop_hi: v4(self.region[1], 0.0),
            slab: v4(
                self.slab.map_or(DVec3::Z, |s| s.0),
                self.slab.map_or(0.0, |s| s.2),
            ),
            slab_centre: v4(self.slab.map_or(DVec3::ZERO, |s| s.1), 0.0),
            piece_scale: piece.map_or([0.0; 4], |p| super::vec4(p.whole.map(f64::from), 0.0)),
            piece_offset: piece.map_or([0.0; 4], |p| {
                super::vec4(p.origin.map(f64::from), f64::from(u8::from(carried)))
            }),
            piece_inverse: piece.map_or([0.0; 4], |p| {
                let inverse = |a: usize| {
                    if p.spans(a) {
                        0.0
                    } else {
                        1.0 / f64::from(p.texels[a])
                    }
                };
                super::vec4([0, 1, 2].map(inverse), 0.0)
            }),
            piece_lo: piece.map_or([0; 4], |p| {
                let states = self.piece.is_some_and(|q| q.states);
                [
                    p.bricks[0][0],
                    p.bricks[1][0],
                    p.bricks[2][0],
                    states.into(),
                ]
            }),
            piece_hi: piece.map_or([0; 4], |p| {
                [p.bricks[0][1], p.bricks[1][1], p.bricks[2][1], 0]
            }),
            piece_pixels: self.piece.map_or([0; 4], |q| q.pixels),
            // The renderer's voxel buffer sets its own (Renderer::prepare).
            texel_buffer: [1.0, 0.0, 0.0, 0.0],
        }
    }
}
