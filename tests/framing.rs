//! Camera geometry against independent oracles: hand-derived rays for known
//! pixels (not the renderer's own frame), and images of a box of known
//! extent whose lit rectangle must have the world's aspect to one pixel.

mod common;

use glam::DVec3;
use voxray::render::{Camera, Mode, Scene, TexelFormat, TransferFunction, ViewAxis};
use voxray::volume::{DType, Volume};

fn close(a: DVec3, b: DVec3, what: &str) {
    assert!((a - b).length() < 1e-12, "{what}: {a} vs {b}");
}

/// Z view of a 4 × 2 × 1 box in 8 × 8 pixels: the face is 4 wide, so a
/// pixel is 0.5 and the image spans y ∈ [−1, 3]; pixel (0, 0)'s centre is
/// (0.25, 2.75), row 2 is the first inside the box (y = 1.75).
#[test]
fn an_axis_view_letterboxes_with_square_pixels() {
    let camera = Camera {
        view: Some(ViewAxis::Z),
        ..Camera::default()
    };
    let frame = camera.frame([4.0, 2.0, 1.0], 8, 8);
    let (o, d) = frame.ray(0, 0, 8, 8);
    close(
        DVec3::new(o.x, o.y, 0.0),
        DVec3::new(0.25, 2.75, 0.0),
        "pixel 0,0",
    );
    close(d, DVec3::NEG_Z, "direction");
    let (o, _) = frame.ray(7, 2, 8, 8);
    close(
        DVec3::new(o.x, o.y, 0.0),
        DVec3::new(3.75, 1.75, 0.0),
        "pixel 7,2",
    );
    // Zoom 2 halves the pixel: pixel (0, 0) moves to (1.125, 1.875).
    let zoomed = Camera {
        zoom: 2.0,
        ..camera
    }
    .frame([4.0, 2.0, 1.0], 8, 8);
    let (o, _) = zoomed.ray(0, 0, 8, 8);
    close(
        DVec3::new(o.x, o.y, 0.0),
        DVec3::new(1.125, 1.875, 0.0),
        "zoomed 0,0",
    );
}

/// Orthographic orbit at azimuth 0, elevation 0 (looking along +y, right
/// +x, up +z) of a 2³ box: radius √3 fits the narrower side; zoom 2 halves
/// it. In 10 × 10 pixel (0, 0) sits 0.9 of the half-size left of and above
/// the centre: (1 − 0.9·√3/2, ·, 1 + 0.9·√3/2).
#[test]
fn an_orthographic_orbit_fits_the_sphere() {
    let camera = Camera {
        azimuth: 0.0,
        elevation: 0.0,
        zoom: 2.0,
        orthographic: true,
        ..Camera::default()
    };
    let half = 3f64.sqrt() / 2.0;
    let (o, d) = camera.frame([2.0; 3], 10, 10).ray(0, 0, 10, 10);
    close(d, DVec3::Y, "direction");
    close(
        DVec3::new(o.x, 0.0, o.z),
        DVec3::new(1.0 - 0.9 * half, 0.0, 1.0 + 0.9 * half),
        "square",
    );
    // 20 × 10: the height is narrower, so the half-height stays √3/2 and
    // pixel (0, 0) is 0.95 of the half-width (twice the half-height) left.
    let (o, _) = camera.frame([2.0; 3], 20, 10).ray(0, 0, 20, 10);
    close(
        DVec3::new(o.x, 0.0, o.z),
        DVec3::new(1.0 - 0.95 * 2.0 * half, 0.0, 1.0 + 0.9 * half),
        "landscape",
    );
    // 10 × 20 (portrait): now the width is narrower and keeps √3/2.
    let (o, _) = camera.frame([2.0; 3], 10, 20).ray(0, 0, 10, 20);
    close(
        DVec3::new(o.x, 0.0, o.z),
        DVec3::new(1.0 - 0.9 * half, 0.0, 1.0 + 0.95 * 2.0 * half),
        "portrait",
    );
}

/// Perspective, fov 90 across the narrower side, looking along +y at a 2³
/// box: the eye is √3/sin 45° = √6 from the centre. In a 2 × 1 image the
/// right pixel's centre is half-way to the right edge, where tan = 2 (the
/// fov spans the height): its ray is 45° right, (1, 1, 0)/√2. In 1 × 2 the
/// upper pixel's ray is 45° up.
#[test]
fn a_perspective_fov_spans_the_narrower_side() {
    let camera = Camera {
        azimuth: 0.0,
        elevation: 0.0,
        fov: 90.0,
        ..Camera::default()
    };
    let frame = camera.frame([2.0; 3], 2, 1);
    close(frame.eye, DVec3::new(1.0, 1.0 - 6f64.sqrt(), 1.0), "eye");
    let (_, d) = frame.ray(1, 0, 2, 1);
    close(
        d,
        DVec3::new(1.0, 1.0, 0.0).normalize(),
        "landscape right pixel",
    );
    let (_, d) = camera.frame([2.0; 3], 1, 2).ray(0, 0, 1, 2);
    close(
        d,
        DVec3::new(0.0, 1.0, 1.0).normalize(),
        "portrait upper pixel",
    );
}

/// The anatomical names, in LPS: a coronal (anterior) view puts the
/// patient's left (+x) on the image right and superior up; an axial view
/// (from the feet) left on the right and anterior (−y) up; sagittal (from
/// the left) anterior on the image left.
#[test]
fn anatomical_views_follow_the_radiological_conventions() {
    let extent = [2.0; 3];
    let right_and_up = |view: ViewAxis| {
        let f = Camera {
            view: Some(view),
            ..Camera::default()
        }
        .frame(extent, 2, 2);
        (f.origin_dx.normalize(), f.origin_dy.normalize(), f.dir)
    };
    let cases = [
        (ViewAxis::Anterior, DVec3::X, DVec3::Z, DVec3::Y),
        (ViewAxis::Posterior, DVec3::NEG_X, DVec3::Z, DVec3::NEG_Y),
        (ViewAxis::Left, DVec3::Y, DVec3::Z, DVec3::NEG_X),
        (ViewAxis::Right, DVec3::NEG_Y, DVec3::Z, DVec3::X),
        (ViewAxis::Superior, DVec3::NEG_X, DVec3::NEG_Y, DVec3::NEG_Z),
        (ViewAxis::Inferior, DVec3::X, DVec3::NEG_Y, DVec3::Z),
    ];
    for (view, right, up, forward) in cases {
        let (r, u, f) = right_and_up(view);
        close(r, right, &format!("{view:?} right"));
        close(u, up, &format!("{view:?} up"));
        close(f, forward, &format!("{view:?} forward"));
    }
    for (alias, view) in [
        ("axial", ViewAxis::Inferior),
        ("coronal", ViewAxis::Anterior),
        ("sagittal", ViewAxis::Left),
    ] {
        assert_eq!(ViewAxis::parse(alias), Some(view));
    }
}

/// The lit rectangle (alpha > 0.5) of a frame: (width, height) in pixels.
fn lit_box(frame: &voxray::render::Frame) -> (u32, u32) {
    let (mut x0, mut x1, mut y0, mut y1) = (u32::MAX, 0, u32::MAX, 0);
    for y in 0..frame.height {
        for x in 0..frame.width {
            if frame.pixel(x, y)[3] > 0.5 {
                (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
            }
        }
    }
    assert!(x1 >= x0, "nothing lit");
    (x1 - x0 + 1, y1 - y0 + 1)
}

/// A solid box 40 × 30 × 20 mm (anisotropic voxels) seen along each axis
/// in a square image: the lit rectangle has the face's aspect to one
/// pixel, and fills the image along the face's longer side. A portrait
/// perspective image keeps the whole box (no lit pixel on the left or
/// right edge).
#[test]
fn images_have_the_world_aspect() {
    let (gpu, log) = common::gpu();
    let dims = [40, 20, 10];
    let volume = Volume {
        spacing: [1.0, 1.5, 2.0],
        ..Volume::new(dims, [1.0; 3], DType::F32, vec![1.0; 8000]).unwrap()
    };
    let tf = TransferFunction::preset("gray", (0.0, 1.0)).unwrap();
    let scene = Scene::new(Mode::Mip, tf);
    let extent = volume.extent();
    for view in [ViewAxis::X, ViewAxis::Y, ViewAxis::Z] {
        let camera = Camera {
            view: Some(view),
            ..Camera::default()
        };
        let frame = common::render(&gpu, &volume, TexelFormat::R32F, &scene, &camera, (90, 90));
        let (fw, fh) = view.face(extent);
        let (w, h) = lit_box(&frame);
        let pixel = fw.max(fh) / 90.0;
        assert!(
            (w as f64 - fw / pixel).abs() <= 1.0,
            "{view:?}: {w} px wide for {fw} mm"
        );
        assert!(
            (h as f64 - fh / pixel).abs() <= 1.0,
            "{view:?}: {h} px high for {fh} mm"
        );
    }
    let portrait = common::render(
        &gpu,
        &volume,
        TexelFormat::R32F,
        &scene,
        &Camera::default(),
        (40, 80),
    );
    for y in 0..80 {
        assert!(
            portrait.pixel(0, y)[3] == 0.0 && portrait.pixel(39, y)[3] == 0.0,
            "row {y} touches the edge"
        );
    }
    drop(gpu);
    common::assert_clean(&log);
}

/// `--fit content` (the CLI's default): a 4³ block in a corner of a 32³
/// volume is framed, not the box: its image is centred (lit centroid
/// within a pixel of the middle) and larger than with the whole box framed.
#[test]
fn the_content_is_framed() {
    let (gpu, log) = common::gpu();
    let mut data = vec![0f32; 32 * 32 * 32];
    for k in 2..6 {
        for j in 2..6 {
            for i in 2..6 {
                data[(k * 32 + j) * 32 + i] = 1.0;
            }
        }
    }
    let volume = Volume::new([32; 3], [1.0; 3], DType::F32, data).unwrap();
    let scene = Scene::new(Mode::Mip, TransferFunction::gray(0.5, 1.0));
    let target =
        voxray::render::scene::fit::content_box(&volume, &scene, &voxray::volume::Alone).unwrap();
    assert_eq!(target, Some([[1.0; 3], [7.0; 3]]));
    let image = |target| {
        let camera = Camera {
            target,
            ..Camera::default()
        };
        let frame = common::render(&gpu, &volume, TexelFormat::R32F, &scene, &camera, (64, 64));
        let lit: Vec<(f64, f64)> = (0..64u32)
            .flat_map(|y| (0..64u32).map(move |x| (x, y)))
            .filter(|&(x, y)| frame.pixel(x, y)[0] > 0.5)
            .map(|(x, y)| (x as f64 + 0.5, y as f64 + 0.5))
            .collect();
        let n = lit.len() as f64;
        let centroid = lit
            .iter()
            .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
        (lit.len(), centroid)
    };
    let (boxed, _) = image(None);
    let (fitted, (cx, cy)) = image(target);
    assert!(
        fitted > 4 * boxed,
        "{fitted} lit pixels fitted, {boxed} in the box"
    );
    assert!(
        (cx - 32.0).abs() < 1.0 && (cy - 32.0).abs() < 1.0,
        "centroid {cx}, {cy}"
    );
    drop(gpu);
    common::assert_clean(&log);
}

/// VTK-style placement: an eye at (1, −5, 1) looking at (1, 1, 1) through
/// fov 90 across the narrower side sees, in a 2 × 1 image, its right pixel
/// 45° right (as the orbit test derives), and with --zoom 2 atan(½) right
/// from the same eye; `--up 0,1,0` looking along +z
/// makes image right −x; roll 90 turns image right to up and up to −right.
#[test]
fn placed_cameras_and_roll() {
    let placed = Camera {
        position: Some([1.0, -5.0, 1.0]),
        focal: Some([1.0; 3]),
        fov: 90.0,
        ..Camera::default()
    };
    let frame = placed.frame([2.0; 3], 2, 1);
    close(frame.eye, DVec3::new(1.0, -5.0, 1.0), "eye");
    close(
        frame.ray(1, 0, 2, 1).1,
        DVec3::new(1.0, 1.0, 0.0).normalize(),
        "right pixel",
    );
    // A placed eye stays put under --zoom 2, which halves tan of the field
    // of view: the right pixel's ndc ½ now points atan(½) right, (½, 1, 0).
    let zoomed = Camera {
        zoom: 2.0,
        ..placed
    }
    .frame([2.0; 3], 2, 1);
    close(zoomed.eye, DVec3::new(1.0, -5.0, 1.0), "zoomed eye");
    close(
        zoomed.ray(1, 0, 2, 1).1,
        DVec3::new(0.5, 1.0, 0.0).normalize(),
        "zoomed right pixel",
    );
    let below = Camera {
        position: Some([1.0, 1.0, -5.0]),
        up: Some([0.0, 1.0, 0.0]),
        orthographic: true,
        ..Camera::default()
    }
    .frame([2.0; 3], 4, 4);
    close(below.dir, DVec3::Z, "forward");
    close(below.origin_dx.normalize(), DVec3::NEG_X, "right");
    close(below.origin_dy.normalize(), DVec3::Y, "up");
    let rolled = Camera {
        azimuth: 0.0,
        elevation: 0.0,
        orthographic: true,
        roll: 90.0,
        ..Camera::default()
    }
    .frame([2.0; 3], 4, 4);
    close(rolled.origin_dx.normalize(), DVec3::Z, "rolled right");
    close(rolled.origin_dy.normalize(), DVec3::NEG_X, "rolled up");
    // An --up along the view, which is +y itself: a finite frame (+z stands in).
    let along = Camera {
        azimuth: 0.0,
        elevation: 0.0,
        up: Some([0.0, 1.0, 0.0]),
        ..Camera::default()
    }
    .frame([2.0; 3], 4, 4);
    assert!(
        along.dir_dx.is_finite() && along.dir_dy.is_finite(),
        "{along:?}"
    );
    close(along.dir_dy.normalize(), DVec3::Z, "stand-in up");
}

/// A framed box (a content box, a crop) frames as the same box at the
/// origin, moved by its corner: every ray direction and pixel step equal,
/// every origin shifted by the corner. (A size taken as `hi + lo` instead of
/// `hi − lo` would agree only for a box at the origin.)
#[test]
fn a_target_frames_like_the_same_box_moved() {
    let lo = DVec3::new(3.0, -2.0, 5.0);
    let size = DVec3::new(10.0, 6.0, 4.0);
    let extent = [40.0; 3];
    let cameras = [
        Camera::default(),
        Camera {
            orthographic: true,
            azimuth: 50.0,
            ..Camera::default()
        },
        Camera {
            view: Some(ViewAxis::Y),
            ..Camera::default()
        },
    ];
    for camera in cameras {
        let at = |corner: DVec3| {
            let target = Some([corner.to_array(), (corner + size).to_array()]);
            Camera { target, ..camera }.frame(extent, 64, 48)
        };
        let (moved, home) = (at(lo), at(DVec3::ZERO));
        for (px, py) in [(0, 0), (63, 0), (20, 30), (63, 47)] {
            let (o, d) = moved.ray(px, py, 64, 48);
            let (o0, d0) = home.ray(px, py, 64, 48);
            close(d, d0, &format!("{camera:?} direction at {px},{py}"));
            close(o, o0 + lo, &format!("{camera:?} origin at {px},{py}"));
        }
        close(moved.focus, home.focus + lo, "focus");
    }
}

/// A ray that only touches the box along an edge (entry = exit) has no
/// span: from (−1, 0, ½) along (1, 1, 0) it meets [0, 1]³ at the single
/// point (0, 1, ½) at t = 1. One entering it has one, even at a face.
#[test]
fn a_ray_touching_an_edge_has_no_span() {
    use voxray::render::camera::clip_to_region;
    let (lo, hi) = (DVec3::ZERO, DVec3::ONE);
    let touching = clip_to_region(
        DVec3::new(-1.0, 0.0, 0.5),
        DVec3::new(1.0, 1.0, 0.0),
        lo,
        hi,
    );
    assert_eq!(touching, None);
    let through = clip_to_region(DVec3::new(-1.0, 0.25, 0.5), DVec3::X, lo, hi);
    assert_eq!(through, Some((1.0, 2.0)));
}
