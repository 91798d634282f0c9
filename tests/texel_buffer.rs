//! Exact integration's texel buffer (`render::passes::voxels`): a volume of
//! integer values within a span of 65535 is held as R16 words k = v − lo
//! and read as k / span, which is the R32F texel bit for bit; any other
//! volume is read from a copy of the R32F texels.

mod common;

use voxray::render::{Camera, Integration, Mode, Renderer, Scene, TexelFormat, TransferFunction};
use voxray::volume::{DType, Volume};

/// CT-like integers in [−1024, 3071] from a xorshift on a 13×9×7 grid: an
/// odd row (a word straddles two rows) and an odd count (the last word half
/// empty); the lowest and highest values pinned so the span is 4095.
fn integers() -> Volume {
    let dims = [13u32, 9, 7];
    let mut x = 0x9e37_79b9_u32;
    let mut data: Vec<f32> = (0..dims.iter().product::<u32>())
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            (x % 4096) as f32 - 1024.0
        })
        .collect();
    data[0] = -1024.0;
    data[1] = 3071.0;
    Volume::new(dims, [1.0, 0.8, 1.3], DType::I16, data).unwrap()
}

/// The same volume at half the values: no longer integers, normalised to
/// the same texels ((v/2 − lo/2) / (span/2) is k / span exactly in f64).
fn halved(v: &Volume) -> Volume {
    let data = v.data.iter().map(|x| x * 0.5).collect();
    Volume::new(v.dims, v.spacing, DType::F32, data).unwrap()
}

fn scene(mode: Mode, integration: Integration, scale: f64, skip: bool) -> Scene {
    let tf = match mode {
        Mode::Distance => TransferFunction::gray(0.0, 20.0),
        _ => TransferFunction::gray(-1024.0 * scale, 3071.0 * scale),
    };
    Scene {
        integration,
        skip,
        iso: 1000.0 * scale,
        ..common::scene(mode, tf, 0.5, 1000.0 * scale, false)
    }
}

/// Every mode, over cells and over boxes, skipping or not (20 images): the integers'
/// image is the halved volume's bit for bit, from half the bytes (13·9·7 =
/// 819 texels, padded to 820: 1640 bytes of words against 3280 of R32F).
#[test]
fn integer_words_read_as_the_r32f_texels() {
    let (gpu, log) = common::gpu();
    let (ints, halves) = (integers(), halved(&integers()));
    let camera = Camera {
        azimuth: 33.0,
        elevation: 21.0,
        zoom: 1.1,
        ..Camera::default()
    };
    let mut by_words = Renderer::new(&gpu, &ints, Some(TexelFormat::R32F)).unwrap();
    let mut by_bits = Renderer::new(&gpu, &halves, Some(TexelFormat::R32F)).unwrap();
    let modes = [
        Mode::Mip,
        Mode::Minip,
        Mode::Average,
        Mode::Distance,
        Mode::Iso,
    ];
    let mut lit = 0;
    for integration in [Integration::Exact, Integration::Voxels] {
        for mode in modes {
            for skip in [false, true] {
                let words = scene(mode, integration, 1.0, skip);
                let bits = scene(mode, integration, 0.5, skip);
                let (a, sa) = by_words.render(&words, &camera, 24, 20).unwrap();
                let (b, sb) = by_bits.render(&bits, &camera, 24, 20).unwrap();
                assert_eq!(sa.memory.voxel_buffer, 1640, "{mode:?}: words");
                assert_eq!(sb.memory.voxel_buffer, 3280, "{mode:?}: R32F bits");
                let tag = format!("{integration:?} {mode:?} skip={skip}");
                let differs = a.pixels.iter().zip(&b.pixels).position(|(p, q)| p != q);
                assert_eq!(differs, None, "{tag}: a pixel the words read otherwise");
                lit += a.pixels.iter().filter(|p| p[0] > 0.05).count();
            }
        }
    }
    // A third of the 20 images' 480 pixels show the volume at least.
    assert!(lit > 20 * 480 / 3, "only {lit} pixels lit");
    drop((by_words, by_bits));
    drop(gpu);
    common::assert_clean(&log);
}

/// The mean over voxel boxes of `volume` held as `format`, at `size`, its
/// grey ramp over the values times `scale`, and the bytes of the texel
/// buffer it read.
fn mean_over_boxes(
    gpu: &voxray::render::Gpu,
    volume: &Volume,
    format: TexelFormat,
    (size, scale): ((u32, u32), f64),
) -> (voxray::render::Frame, u64) {
    let mut renderer = Renderer::new(gpu, volume, Some(format)).unwrap();
    let scene = scene(Mode::Average, Integration::Voxels, scale, false);
    let (frame, stats) = renderer
        .render(&scene, &Camera::default(), size.0, size.1)
        .unwrap();
    (frame, stats.memory.voxel_buffer)
}

/// An R16 texture's texels are copied as they are (2 bytes each, padded to
/// whole words), not rewritten as words of the values.
#[test]
fn an_r16_texture_is_copied_as_it_is() {
    let (gpu, log) = common::gpu();
    let (frame, bytes) = mean_over_boxes(&gpu, &integers(), TexelFormat::R16, ((16, 12), 1.0));
    assert_eq!(bytes, 1640);
    assert!(frame.pixels.iter().any(|p| p[0] > 0.05), "nothing shows");
    drop(gpu);
    common::assert_clean(&log);
}

/// Words past one storage binding (lavapipe: 128 MiB, 2²⁶ R16 texels) are
/// written a slab of layers a dispatch, each bound from its own offset:
/// 415×415×391 integers (67.3 M texels, 134.7 MB of words) in slabs of
/// 384 layers (a run of 8 or more keeps an odd layer's slabs on even
/// texels and aligned offsets) and one of 7, with words across rows and
/// layers and a last half-empty word, read as R16 words (2 bytes a texel,
/// padded to a word). Their DRR is the one the same volume halved gives
/// from a copy of its R32F texels (the same texels), bit for bit: binding
/// every slab at offset 0 fails it.
#[test]
fn words_past_one_storage_binding_go_in_slabs() {
    let dims = [415u32, 415, 391];
    let value = |i: u32| ((i.wrapping_mul(2_654_435_761) >> 20) % 4096) as f32 - 1024.0;
    let data: Vec<f32> = (0..dims.iter().product::<u32>()).map(value).collect();
    let halved = data.iter().map(|v| v / 2.0).collect();
    let v = Volume::new(dims, [1.0; 3], DType::I16, data).unwrap();
    let (gpu, log) = common::gpu();
    let texels = dims.iter().map(|&d| u64::from(d)).product::<u64>();
    if 2 * texels <= gpu.limits().max_storage_buffer_range {
        eprintln!(
            "skipping: this device binds {} bytes of words at once",
            2 * texels
        );
        return;
    }
    let (words, bytes) = mean_over_boxes(&gpu, &v, TexelFormat::R32F, ((12, 10), 1.0));
    assert_eq!(bytes, 2 * texels.next_multiple_of(2));
    drop(v);
    let h = Volume::new(dims, [1.0; 3], DType::F32, halved).unwrap();
    let (copied, bytes) = mean_over_boxes(&gpu, &h, TexelFormat::R32F, ((12, 10), 0.5));
    assert_eq!(bytes, 4 * texels.next_multiple_of(2));
    let bits = |f: &[[f32; 4]]| f.iter().map(|p| p.map(f32::to_bits)).collect::<Vec<_>>();
    assert_eq!(bits(&words.pixels), bits(&copied.pixels));
    assert!(words.pixels.iter().any(|p| p[0] > 0.05), "nothing shows");
    drop(gpu);
    common::assert_clean(&log);
}

/// The words' claim on the host: for every span d ≤ 65535 and every k ≤ d,
/// the f32 quotient k / d (what a correctly rounding device divides) is the
/// host's texel, the f64 quotient rounded to f32, bit for bit (2.1 G pairs,
/// ~3 s): the f64 quotient never lands on an f32 tie. A multiply by the
/// rounded reciprocal instead misses a fifth of them or more.
#[test]
fn the_words_quotient_is_the_hosts_for_every_span() {
    let (mut by_reciprocal, mut pairs) = (0u64, 0u64);
    for d in 1u32..=65535 {
        let (df, y) = (d as f32, (1.0 / f64::from(d)) as f32);
        for k in 0..=d {
            let host = (f64::from(k) / f64::from(d)) as f32;
            let quotient = k as f32 / df;
            assert_eq!(quotient.to_bits(), host.to_bits(), "k {k}, span {d}");
            by_reciprocal += u64::from((k as f32 * y).to_bits() != host.to_bits());
            pairs += 1;
        }
    }
    assert!(
        by_reciprocal * 20 > pairs,
        "k·(1/d) missed only {by_reciprocal} of {pairs}"
    );
}
