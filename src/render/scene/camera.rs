//! Cameras: an orbit around the volume's centre, or an axis view that frames
//! one face of the box. Both reduce to a `RayFrame` with square pixels in
//! world units: what does not fill the image's shape is letterboxed.

use glam::DVec3;

named_enum! {
    /// Which face an axis view looks at: `Z` sits on the +z side looking
    /// down −z. The anatomical names read the grid as LPS (+x left, +y
    /// posterior, +z superior: what the readers turn files with a patient
    /// frame to); axial, coronal and sagittal are the radiological displays.
    pub enum ViewAxis {
        X = 0 => "x" | "+x": "from +x, looking down -x (up +z)",
        NegX = 1 => "-x": "from -x, looking down +x (up +z)",
        Y = 2 => "y" | "+y": "from +y, looking down -y (up +z)",
        NegY = 3 => "-y": "from -y, looking down +y (up +z)",
        Z = 4 => "z" | "+z": "from +z, looking down -z (up +y)",
        NegZ = 5 => "-z": "from -z, looking down +z (up +y)",
        Anterior = 6 => "anterior" | "coronal": "facing the patient: left on image right, superior up (coronal)",
        Posterior = 7 => "posterior": "from behind: right on image right, superior up",
        Left = 8 => "left" | "sagittal": "from the patient's left: anterior on image left, superior up (sagittal)",
        Right = 9 => "right": "from the patient's right: anterior on image right, superior up",
        Superior = 10 => "superior": "from above: right on image right, anterior up",
        Inferior = 11 => "inferior" | "axial": "from the feet: left on image right, anterior up (axial)",
    }
}

impl ViewAxis {
    /// (forward, image up). Image right is forward × up.
    fn basis(self) -> (DVec3, DVec3) {
        match self {
            ViewAxis::X | ViewAxis::Left => (DVec3::NEG_X, DVec3::Z),
            ViewAxis::NegX | ViewAxis::Right => (DVec3::X, DVec3::Z),
            ViewAxis::Y | ViewAxis::Posterior => (DVec3::NEG_Y, DVec3::Z),
            ViewAxis::NegY | ViewAxis::Anterior => (DVec3::Y, DVec3::Z),
            ViewAxis::Z => (DVec3::NEG_Z, DVec3::Y),
            ViewAxis::NegZ => (DVec3::Z, DVec3::Y),
            ViewAxis::Superior => (DVec3::NEG_Z, DVec3::NEG_Y),
            ViewAxis::Inferior => (DVec3::Z, DVec3::NEG_Y),
        }
    }

    /// The face's (width, height) in world units for a box of `extent`.
    pub fn face(self, extent: [f64; 3]) -> (f64, f64) {
        let (forward, up) = self.basis();
        let size = DVec3::from_array(extent);
        let across = |d: DVec3| (d.abs() * size).element_sum();
        (across(forward.cross(up)), across(up))
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Degrees about +z; 0 looks along +y (at a patient's face in LPS data).
    pub azimuth: f64,
    /// Degrees above the xy plane.
    pub elevation: f64,
    /// > 1 moves closer (perspective) or narrows the view (orthographic, axis views).
    pub zoom: f64,
    /// Field of view of the perspective camera across the image's narrower
    /// dimension, degrees.
    pub fov: f64,
    pub orthographic: bool,
    /// An axis view replaces the orbit: orthographic, framing the box face.
    pub view: Option<ViewAxis>,
    /// The world box to frame, `[lo, hi]` (the visible content: see
    /// [`crate::render::scene::fit`]); None frames the whole volume.
    pub target: Option<[[f64; 3]; 2]>,
    /// VTK-style explicit placement, replacing the orbit: the eye (world
    /// units of the box `[0, extent]`) looking at `focal` (default: the
    /// framed box's centre) with `up` (default +z) as the vertical.
    pub position: Option<[f64; 3]>,
    pub focal: Option<[f64; 3]>,
    pub up: Option<[f64; 3]>,
    /// Degrees the camera turns about its view direction (the image turns
    /// the other way): positive rolls image up toward image left.
    pub roll: f64,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            azimuth: 30.0,
            elevation: 20.0,
            zoom: 1.0,
            fov: 30.0,
            orthographic: false,
            view: None,
            target: None,
            position: None,
            focal: None,
            up: None,
            roll: 0.0,
        }
    }
}

/// Rays in world space: pixel centre at normalised coordinates (x, y) ∈ [−1, 1]²
/// (y up) starts at `eye + x·origin_dx + y·origin_dy` and heads along
/// `normalize(dir + x·dir_dx + y·dir_dy)`. Perspective has zero origin terms,
/// orthographic zero direction terms: one formula, no branch in the shader.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayFrame {
    pub eye: DVec3,
    pub origin_dx: DVec3,
    pub origin_dy: DVec3,
    pub dir: DVec3,
    pub dir_dx: DVec3,
    pub dir_dy: DVec3,
    /// The point looked at: the framed centre, or the focal point.
    pub focus: DVec3,
}

impl RayFrame {
    /// The ray through pixel (px, py) of a width × height image, row 0 at the top.
    pub fn ray(&self, px: u32, py: u32, width: u32, height: u32) -> (DVec3, DVec3) {
        let x = 2.0 * (px as f64 + 0.5) / width as f64 - 1.0;
        let y = 1.0 - 2.0 * (py as f64 + 0.5) / height as f64;
        let origin = self.eye + x * self.origin_dx + y * self.origin_dy;
        let dir = (self.dir + x * self.dir_dx + y * self.dir_dy).normalize();
        (origin, dir)
    }

    /// Whether rays start at the eye (perspective), not across the image plane.
    pub fn is_perspective(&self) -> bool {
        self.origin_dx == DVec3::ZERO && self.origin_dy == DVec3::ZERO
    }

    /// The direction the camera looks (for the headlight).
    pub fn forward(&self) -> DVec3 {
        self.dir.normalize()
    }
}

impl Camera {
    /// The rays for a box `[0, extent]` seen in a `width` × `height` image.
    /// Pixels are square in world units: an axis view fits the face, an
    /// orbit the bounding sphere, in whichever image dimension is tighter.
    pub fn frame(&self, extent: [f64; 3], width: u32, height: u32) -> RayFrame {
        let [lo, hi] = self
            .target
            .map_or([DVec3::ZERO, DVec3::from_array(extent)], |t| {
                t.map(DVec3::from_array)
            });
        let size = hi - lo;
        let centre = (lo + hi) / 2.0;
        let radius = size.length() / 2.0;
        // Orthographic eyes stand outside the whole volume, whatever is
        // framed: no point of it is a diagonal from a centre inside it. A
        // margin in proportion, not in world units: an eye a unit away from
        // a box of micrometres puts its rays' f32 origins far from their
        // samples (tests/units.rs).
        let outside = 1.1 * DVec3::from_array(extent).length();
        let (w, h) = (width.max(1) as f64, height.max(1) as f64);
        let zoom = self.zoom.max(1e-6);
        // Half the image's (width, height) for a world size that must fit
        // (fit_w × fit_h): one pixel edge is the larger of the two ratios.
        let half = |fit_w: f64, fit_h: f64| {
            let pixel = (fit_w / w).max(fit_h / h) / zoom;
            (pixel * w / 2.0, pixel * h / 2.0)
        };
        if let Some(axis) = self.view {
            let (forward, up) = axis.basis();
            let (right, up) = self.rolled(forward.cross(up), up);
            let (face_w, face_h) = axis.face(size.to_array());
            let (half_w, half_h) = half(face_w, face_h);
            return RayFrame {
                eye: centre - forward * outside,
                origin_dx: right * half_w,
                origin_dy: up * half_h,
                dir: forward,
                dir_dx: DVec3::ZERO,
                dir_dy: DVec3::ZERO,
                focus: centre,
            };
        }
        let focal = self.focal.map_or(centre, DVec3::from_array);
        let forward = match self.position {
            Some(p) => (focal - DVec3::from_array(p)).normalize_or(DVec3::Y),
            None => {
                let (az, el) = (self.azimuth.to_radians(), self.elevation.to_radians());
                -DVec3::new(az.sin() * el.cos(), -az.cos() * el.cos(), el.sin())
            }
        };
        // Looking along the vertical, +y (else +z) stands in for it.
        let vertical = self
            .up
            .map_or(DVec3::Z, DVec3::from_array)
            .normalize_or(DVec3::Z);
        let up_hint = [vertical, DVec3::Y, DVec3::Z]
            .into_iter()
            .find(|v| forward.cross(*v).length() >= 1e-6)
            .unwrap_or(DVec3::X);
        let right = forward.cross(up_hint).normalize();
        let (right, up) = self.rolled(right, right.cross(forward));
        let placed = self.position.map(DVec3::from_array);
        if self.orthographic {
            let (half_w, half_h) = half(2.0 * radius, 2.0 * radius);
            RayFrame {
                eye: placed.unwrap_or(focal - forward * outside),
                origin_dx: right * half_w,
                origin_dy: up * half_h,
                dir: forward,
                dir_dx: DVec3::ZERO,
                dir_dy: DVec3::ZERO,
                focus: focal,
            }
        } else {
            // The sphere's silhouette fills the fov across the narrower side.
            let half_angle = (self.fov.clamp(1.0, 170.0) / 2.0).to_radians();
            let distance = radius / half_angle.sin() / zoom;
            // A placed eye stays put: zoom narrows its field of view instead.
            let t = half_angle.tan() / w.min(h) / if placed.is_some() { zoom } else { 1.0 };
            RayFrame {
                eye: placed.unwrap_or(focal - forward * distance),
                origin_dx: DVec3::ZERO,
                origin_dy: DVec3::ZERO,
                dir: forward,
                dir_dx: right * t * w,
                dir_dy: up * t * h,
                focus: focal,
            }
        }
    }
}

impl Camera {
    /// (right, up) turned by `roll` degrees about the view direction.
    fn rolled(&self, right: DVec3, up: DVec3) -> (DVec3, DVec3) {
        let (s, c) = self.roll.to_radians().sin_cos();
        (right * c + up * s, up * c - right * s)
    }
}

/// Entry and exit of a ray with the box `[0, size]`, clipped to t ≥ 0 (a
/// camera inside the box starts at its eye). Zero direction components are
/// nudged to ±1e-30 so axis-parallel rays give finite slabs, never NaN.
pub fn clip_to_box(origin: DVec3, dir: DVec3, size: DVec3) -> Option<(f64, f64)> {
    clip_to_region(origin, dir, DVec3::ZERO, size)
}

/// Entry and exit of a ray with the box `[lo, hi]`, as [`clip_to_box`].
pub fn clip_to_region(origin: DVec3, dir: DVec3, lo: DVec3, hi: DVec3) -> Option<(f64, f64)> {
    let safe = |d: f64| if d == 0.0 { 1e-30 } else { d };
    let inv = DVec3::new(1.0 / safe(dir.x), 1.0 / safe(dir.y), 1.0 / safe(dir.z));
    let t0 = (lo - origin) * inv;
    let t1 = (hi - origin) * inv;
    let near = t0.min(t1).max_element().max(0.0);
    let far = t0.max(t1).min_element();
    (far > near).then_some((near, far))
}

/// Samples at t_k = entry + (k + phase)·step strictly inside [entry, exit].
pub fn sample_count(length: f64, step: f64, phase: f64) -> u32 {
    (length / step - phase).ceil().max(0.0) as u32
}

fn pcg_hash(v: u32) -> u32 {
    let state = v.wrapping_mul(747796405).wrapping_add(2891336453);
    let word = ((state >> ((state >> 28) + 4)) ^ state).wrapping_mul(277803737);
    (word >> 22) ^ word
}

/// The sample phase of pixel (px, py) under `--jitter seed`, in [0, 1): the
/// same bits as march.comp's `jitter_phase`.
pub fn jitter_phase(px: u32, py: u32, seed: u32) -> f64 {
    let h = pcg_hash(px.wrapping_add(pcg_hash(py.wrapping_add(pcg_hash(seed)))));
    ((h >> 8) as f32 / 16777216.0) as f64
}
