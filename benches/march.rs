//! Criterion benchmarks of the march pass: ray function × step on the
//! built-in head (small sizes, so `cargo bench` stays in minutes).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use voxray::render::{Camera, Gpu, Mode, Renderer, Scene, TransferFunction};
use voxray::volume::Phantom;

fn march(c: &mut Criterion) {
    let gpu = match Gpu::new(false, None) {
        Ok(g) => g,
        Err(e) => {
            eprintln!("skipping benchmarks: {e}");
            return;
        }
    };
    let volume = match Phantom::Head.generate(128) {
        Ok(v) => v,
        Err(e) => {
            eprintln!("skipping benchmarks: {e}");
            return;
        }
    };
    let Ok(mut renderer) = Renderer::new(&gpu, &volume, None) else {
        eprintln!("skipping benchmarks: upload failed");
        return;
    };
    let range = volume.value_range();
    let camera = Camera {
        zoom: 1.5,
        ..Camera::default()
    };
    let mut group = c.benchmark_group("march_256x256");
    group.sample_size(10);
    for mode in [Mode::Mip, Mode::Composite, Mode::Iso] {
        for step in [0.25, 0.5, 1.0, 2.0] {
            let tf = match mode {
                Mode::Composite => TransferFunction::preset("head", range),
                Mode::Iso => TransferFunction::preset("white", range),
                _ => TransferFunction::preset("gray", range),
            };
            let Some(tf) = tf else { continue };
            let scene = Scene {
                step,
                iso: 500.0,
                shading: mode != Mode::Mip,
                ..Scene::new(mode, tf)
            };
            group.bench_with_input(BenchmarkId::new(mode.name(), step), &scene, |b, scene| {
                b.iter(|| {
                    renderer
                        .render(scene, &camera, 256, 256)
                        .map(|(f, _)| f.width)
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, march);
criterion_main!(benches);
