//! Volumetric shadows: a sphere over a slab casts the shadow geometry
//! predicts, by shadow rays and by the shadow volume; the two agree on a
//! translucent phantom; no shadow texture exists unless asked for.

mod common;

use voxray::render::{Camera, Frame, Lighting, Mode, Renderer, Scene, Shadows, TransferFunction};
use voxray::volume::{DType, Phantom, Volume};

/// 64×64×32: a slab z ∈ [2, 6) under a sphere of radius 6 at (40, 32, 22),
/// its value a clamped distance (½ at r = R exactly after interpolation).
fn sphere_over_slab() -> Volume {
    let (nx, ny, nz) = (64u32, 64u32, 32u32);
    let mut data = Vec::new();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let p = [i, j, k].map(|v| v as f64 + 0.5);
                let r =
                    ((p[0] - 40.0).powi(2) + (p[1] - 32.0).powi(2) + (p[2] - 22.0).powi(2)).sqrt();
                let sphere = (6.0 - r + 0.5).clamp(0.0, 1.0);
                let slab = if (2.0..6.0).contains(&p[2]) { 1.0 } else { 0.0 };
                data.push(f64::max(sphere, slab) as f32);
            }
        }
    }
    Volume::new([nx, ny, nz], [1.0; 3], DType::F32, data).unwrap()
}

fn scene(shadows: Shadows) -> Scene {
    let tf = TransferFunction::from_json(
        r#"{"points": [{"value": 0, "rgba": [1,1,1,0]}, {"value": 0.4, "rgba": [1,1,1,0]}, {"value": 0.6, "rgba": [1,1,1,0.5]}, {"value": 1, "rgba": [1,1,1,0.5]}]}"#,
    )
    .unwrap();
    Scene {
        shadows,
        shading: false,
        step: 0.25,
        lighting: Lighting {
            toward_light: Some([1.0, 0.0, 1.0]),
            ..Lighting::default()
        },
        ..Scene::new(Mode::Composite, tf)
    }
}

/// Pixels darker than halfway between lit slab and deep shadow along a
/// line of world positions.
fn shadowed(frame: &Frame, positions: impl Iterator<Item = (f64, f64)>) -> usize {
    let brightness = |x: f64, y: f64| {
        let (px, py) = (x.floor() as u32, (64.0 - y).floor() as u32);
        frame.pixel(px, py)[0] as f64
    };
    let lit = brightness(5.5, 10.5);
    let deep = brightness(24.5, 32.5);
    assert!(lit > deep + 0.3, "lit {lit} vs shadow {deep}");
    let half = 0.5 * (lit + deep);
    positions.filter(|&(x, y)| brightness(x, y) < half).count()
}

/// Light toward (1, 0, 1)/√2: the shadow on the slab's top (z = 6) is the
/// sphere's oblique projection, an ellipse centred at x = 40 − 16 = 24,
/// x ∈ 24 ± 6√2 (16.97 wide), y ∈ 32 ± 6 (12 wide). Seen from +z.
#[test]
fn sphere_casts_the_shadow_geometry_predicts() {
    let (gpu, log) = common::gpu();
    let volume = sphere_over_slab();
    let mut renderer = Renderer::new(&gpu, &volume, None).unwrap();
    let camera = common::view_z();
    for shadows in [Shadows::Ray, Shadows::Volume] {
        let (frame, _) = renderer.render(&scene(shadows), &camera, 64, 64).unwrap();
        // Along y = 32.5 left of the sphere, and along x = 24.5.
        let across = shadowed(&frame, (0..33).map(|x| (x as f64 + 0.5, 32.5)));
        let along = shadowed(&frame, (0..64).map(|y| (24.5, y as f64 + 0.5)));
        let width = 2.0 * 6.0 * 2f64.sqrt();
        eprintln!("{shadows:?}: shadow {across} × {along} px, geometry {width:.2} × 12");
        assert!(
            (across as f64 - width).abs() <= 1.0,
            "{shadows:?}: shadow {across} px across, geometry {width:.2}"
        );
        assert!(
            (along as f64 - 12.0).abs() <= 1.0,
            "{shadows:?}: shadow {along} px along y, geometry 12"
        );
    }
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
}

/// The volume (transmittance at voxel centres, interpolated) against the
/// rays (exact along each ray) on the head's translucent skin and bone,
/// shaded: they differ where the volume's resolution shows, within bounds.
#[test]
fn shadow_volume_agrees_with_shadow_rays() {
    let (gpu, log) = common::gpu();
    let head = Phantom::Head.generate(64).unwrap();
    let tf = TransferFunction::preset("head", head.value_range()).unwrap();
    let mut renderer = Renderer::new(&gpu, &head, None).unwrap();
    let camera = Camera {
        azimuth: 30.0,
        elevation: 20.0,
        zoom: 1.4,
        ..Camera::default()
    };
    let lit = |shadows| Scene {
        shadows,
        lighting: Lighting {
            toward_light: Some([0.6, -0.8, 0.5]),
            ..Lighting::default()
        },
        ..Scene::new(Mode::Composite, tf.clone())
    };
    let (rays, _) = renderer
        .render(&lit(Shadows::Ray), &camera, 64, 64)
        .unwrap();
    let (volume, stats) = renderer
        .render(&lit(Shadows::Volume), &camera, 64, 64)
        .unwrap();
    let (off, off_stats) = renderer
        .render(&lit(Shadows::Off), &camera, 64, 64)
        .unwrap();
    let error = |a: &Frame, b: &Frame| voxray::render::metrics::ImageError::between(a, b).unwrap();
    let agree = error(&volume, &rays);
    let shadowing = error(&off, &rays);
    eprintln!(
        "shadow volume vs rays: RMSE {:.4}, max {:.3}; shadows off vs rays: RMSE {:.4}",
        agree.rmse, agree.max_abs, shadowing.rmse
    );
    assert!(agree.rmse < 0.02, "volume vs rays RMSE {}", agree.rmse);
    assert!(
        agree.rmse * 3.0 < shadowing.rmse,
        "the shadows matter more than the method"
    );
    assert_eq!(
        stats.memory.shadow_volume,
        64 * 64 * 64 * 4,
        "R32F, 4 bytes per voxel"
    );
    assert_eq!(
        off_stats.memory.shadow_volume, 0,
        "no shadow texture without shadows"
    );
    drop(renderer);
    drop(gpu);
    common::assert_clean(&log);
}
