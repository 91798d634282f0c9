//! Wood-grain rings in the default images, measured. Sampling a thin TF
//! band at a fixed step in phase across neighbouring rays leaves an error
//! that repeats as concentric rings over a surface. Their energy: the RMS,
//! over the object's interior pixels, of the luminance error against a
//! converged reference (δ = 1/16, no early termination) after removing its
//! smooth part (a Gaussian of σ = 4 px): what is left varies over a few
//! pixels, which is what rings (and noise) do. The bound is one level of
//! an 8-bit display (1/255); the old default of the built-in head (post at
//! δ ½) measured 2.0e-2 and showed rings at a glance.

mod common;

use std::path::Path;

/// One level of an 8-bit display.
const ONE_LEVEL: f64 = 1.0 / 255.0;

/// Rec. 709 luminance of a linear RGBA EXR over black (as the PNG is).
fn luminance(path: &Path) -> (Vec<f64>, usize) {
    let image = image::open(path).expect("an EXR").to_rgba32f();
    let w = image.width() as usize;
    let l = image
        .pixels()
        .map(|p| 0.2126 * p.0[0] as f64 + 0.7152 * p.0[1] as f64 + 0.0722 * p.0[2] as f64)
        .collect();
    (l, w)
}

/// A separable Gaussian blur of σ px, edges clamped.
fn blur(x: &[f64], w: usize, sigma: f64) -> Vec<f64> {
    let r = (3.0 * sigma).ceil() as isize;
    let k: Vec<f64> = (-r..=r)
        .map(|i| (-0.5 * (i as f64 / sigma).powi(2)).exp())
        .collect();
    let sum: f64 = k.iter().sum();
    let h = x.len() / w;
    let pass = |src: &[f64], along_x: bool| -> Vec<f64> {
        let mut out = vec![0.0; src.len()];
        for y in 0..h {
            for xx in 0..w {
                let mut acc = 0.0;
                for (j, kj) in k.iter().enumerate() {
                    let o = j as isize - r;
                    let (sx, sy) = if along_x {
                        ((xx as isize + o).clamp(0, w as isize - 1) as usize, y)
                    } else {
                        (xx, (y as isize + o).clamp(0, h as isize - 1) as usize)
                    };
                    acc += kj * src[sy * w + sx];
                }
                out[y * w + xx] = acc / sum;
            }
        }
        out
    };
    pass(&pass(x, true), false)
}

/// The ring energy of `image` against `reference` (module doc): pixels
/// where the reference is lit (> 0.02) and 4 px inside its silhouette.
fn ring_energy(image: &Path, reference: &Path) -> f64 {
    let ((a, w), (b, _)) = (luminance(image), luminance(reference));
    let e: Vec<f64> = a.iter().zip(&b).map(|(a, b)| a - b).collect();
    let smooth = blur(&e, w, 4.0);
    let h = b.len() / w;
    let inside = |x: usize, y: usize| {
        (y.saturating_sub(4)..(y + 5).min(h))
            .all(|yy| (x.saturating_sub(4)..(x + 5).min(w)).all(|xx| b[yy * w + xx] > 0.02))
    };
    let (mut sum, mut n) = (0.0, 0usize);
    for y in 0..h {
        for x in 0..w {
            if inside(x, y) {
                sum += (e[y * w + x] - smooth[y * w + x]).powi(2);
                n += 1;
            }
        }
    }
    assert!(n > 1000, "{}: only {n} interior pixels", image.display());
    (sum / n as f64).sqrt()
}

/// `args` rendered to an EXR in the scratch folder as `name`.
fn render(name: &str, args: &[&str]) -> std::path::PathBuf {
    let out = common::scratch_in("rings", name);
    let mut all = vec!["render", "-q", "-o", out.to_str().unwrap()];
    all.extend_from_slice(args);
    let run = common::voxray(&all);
    assert!(
        run.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    out
}

/// The converged reference of `args`.
fn reference(name: &str, args: &[&str]) -> std::path::PathBuf {
    let mut fine = args.to_vec();
    fine.extend([
        "--classification",
        "post",
        "--step",
        "0.0625",
        "--early-exit",
        "1",
    ]);
    render(name, &fine)
}

#[test]
fn the_first_image_has_no_rings() {
    // `make run`: the built-in head at 512², zoomed 1.5.
    let scene = ["--zoom", "1.5"];
    let fine = reference("head_fine.exr", &scene);
    let default = ring_energy(&render("head.exr", &scene), &fine);
    let mut post = scene.to_vec();
    post.extend(["--classification", "post"]);
    let old = ring_energy(&render("head_post.exr", &post), &fine);
    post.extend(["--step", "0.25"]);
    let quarter = ring_energy(&render("head_post_quarter.exr", &post), &fine);
    eprintln!("ring energy: default {default:.2e}, post at δ ½ {old:.2e}, at δ ¼ {quarter:.2e}");
    // The measure sees the rings post-classification leaves here, at half
    // the default step too...
    assert!(old > 3.0 * ONE_LEVEL, "post at δ ½: {old:.2e}");
    assert!(quarter > ONE_LEVEL, "post at δ ¼: {quarter:.2e}");
    // ... and the default leaves none, with room (on any device).
    assert!(default <= ONE_LEVEL, "the default: {default:.2e}");
    assert!(
        default <= 0.5 * old,
        "the default {default:.2e} against post {old:.2e}"
    );
}

#[test]
fn the_gallery_composites_have_no_rings() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if !data.is_dir() {
        eprintln!("skipping: {} is absent", data.display());
        return;
    }
    let ct = data.join("ct_lung1_pyradiomics/lung1_image.nrrd");
    let mr = data.join("mri_mni152_2009a/mni_icbm152_t1_tal_nlin_sym_09a_converted.nii.gz");
    // The README gallery's commands (docs/ct_bone.png, docs/mr_brain.png).
    let (ct, mr) = (ct.to_str().unwrap(), mr.to_str().unwrap());
    let scenes: [(&str, Vec<&str>); 2] = [
        (
            "ct",
            vec![
                ct,
                "--tf",
                "ct-bone",
                "--size",
                "320x320",
                "--azimuth",
                "0",
                "--elevation",
                "10",
                "--zoom",
                "1.3",
            ],
        ),
        (
            "mr",
            vec![
                mr,
                "--tf",
                "mr-default",
                "--size",
                "320x320",
                "--zoom",
                "1.4",
                "--azimuth",
                "20",
                "--elevation",
                "15",
            ],
        ),
    ];
    for (name, args) in &scenes {
        let fine = reference(&format!("{name}_fine.exr"), args);
        let energy = ring_energy(&render(&format!("{name}.exr"), args), &fine);
        eprintln!("{name}: ring energy {energy:.2e}");
        assert!(energy <= ONE_LEVEL, "{name}: {energy:.2e}");
    }
}
