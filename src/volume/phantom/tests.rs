use super::*;

/// Each phantom's help names its default size (`--phantom-size`'s
/// default): the head 256³, Marschner–Lobb 41³, the others 64³.
#[test]
fn help_names_the_default_size() {
    use clap::ValueEnum;
    for p in Phantom::ALL {
        let value = p.to_possible_value().unwrap();
        let help = value.get_help().unwrap().to_string();
        let size = format!("{}³", p.default_size());
        assert!(help.ends_with(&size), "{}: {help} ≠ {size}", p.name());
    }
    assert_eq!(Phantom::Head.default_size(), 256);
}

#[test]
fn erfc_matches_its_table() {
    // Abramowitz & Stegun table 7.1: erf(0.5), erf(1), erf(2).
    let table = [
        (0.0, 0.0),
        (0.5, 0.520_499_878),
        (1.0, 0.842_700_793),
        (2.0, 0.995_322_265),
    ];
    for (x, erf) in table {
        assert!((1.0 - erfc(x) - erf).abs() < 2e-7, "erfc({x})");
        assert!((erfc(-x) - (1.0 + erf)).abs() < 2e-7, "erfc(-{x})");
    }
}

/// Marschner–Lobb's voxel centres lie on the lattice −1, −0.95, …, 1
/// (41 points: voxel i at i/20 − 1), and the blob is a Gaussian of
/// σ = n/6 about the centre: 1 there, e^(−½) one σ out, e^(−2) two;
/// the sphere is the signed distance to radius 3n/8 (9 at n = 24),
/// the slab 1 on x ∈ [n/4, 3n/4) and 0 elsewhere.
#[test]
fn phantoms_match_their_closed_forms() {
    let v = Phantom::MarschnerLobb.generate(41).unwrap();
    let lattice = |i: usize| i as f64 / 20.0 - 1.0;
    for (i, j, k) in [(0, 0, 0), (20, 20, 20), (40, 13, 7), (5, 33, 40)] {
        let want = marschner_lobb([lattice(i), lattice(j), lattice(k)]);
        assert!(
            (v.at(i, j, k) as f64 - want).abs() < 1e-6,
            "({i}, {j}, {k})"
        );
    }
    let blob = |p: [f64; 3]| Phantom::Blob.value(24, p);
    for (d, want) in [(0.0, 1.0), (4.0, (-0.5f64).exp()), (8.0, (-2.0f64).exp())] {
        let got = blob([12.0 + d, 12.0, 12.0]);
        assert!((got - want).abs() < 1e-12, "{d} from the centre: {got}");
    }
    let sphere = |d: f64| Phantom::Sphere.value(24, [12.0, 12.0 - d, 12.0]);
    for (d, want) in [(0.0, 9.0), (9.0, 0.0), (12.0, -3.0)] {
        assert!(
            (sphere(d) - want).abs() < 1e-12,
            "sphere at {d}: {}",
            sphere(d)
        );
    }
    let slab = |x: f64| Phantom::Slab.value(24, [x, 3.0, 20.0]);
    let inside = [5.99, 6.0, 17.99, 18.0].map(slab);
    assert_eq!(inside, [0.0, 1.0, 1.0, 0.0]);
}

/// Marschner–Lobb by hand: at the origin r = 0, ρ(0) = cos(12π) = 1, so
/// (1 − 0 + ¼·2)/(2·1.25) = 0.6; at (1, 0, 1) r = 1, cos(π/2) = 0, ρ = 1
/// and sin(π/2) = 1: (1 − 1 + ½)/2.5 = 0.2.
#[test]
fn marschner_lobb_at_known_points() {
    assert!((marschner_lobb([0.0, 0.0, 0.0]) - 0.6).abs() < 1e-12);
    assert!((marschner_lobb([1.0, 0.0, 1.0]) - 0.2).abs() < 1e-12);
    // At r = (2/π)·acos(1/24), cos(πr/2) = 1/24, so ρ_r = cos(2π·6/24)
    // = 0 and ρ = (1 − sin 0 + α) / (2(1 + α)) = ½ at z = 0.
    let r = 2.0 * (1.0f64 / 24.0).acos() / PI;
    let (x, y) = (r * 0.6, r * 0.8);
    assert!((marschner_lobb([x, y, 0.0]) - 0.5).abs() < 1e-12);
}

/// On an axis of an unturned ellipsoid the signed distance to its
/// surface is exact (a − |z|): from 5σ inside it is whole, from 5σ
/// outside nothing, without the erfc approximation's 10⁻⁷.
#[test]
fn coverage_is_exact_beyond_five_sigma() {
    let ball = e([0.0; 3], [0.5; 3], 0.0, 1.0);
    let sigma = 0.01;
    let at = |z: f64| ball.coverage((0.0, 1.0), [0.0, 0.0, z], sigma);
    assert_eq!(at(0.5 - 6.0 * sigma), 1.0);
    assert_eq!(at(0.5 + 6.0 * sigma), 0.0);
    let half = at(0.5);
    assert!((half - 0.5).abs() < 2e-7, "{half}");
}

/// Where the table puts the brain and the central lesion, from its
/// numbers: the brain (centre y = −0.0184, semi-axis 0.874) ends at
/// y = 0.8556, so (0, 0.88, 0), 2σ past it and 3.4σ inside the skull
/// (0.92), is bone (1000 HU less the brain's blurred 2%); its mirror,
/// inside the brain, is not. The lesion at (0, −0.606, 0) (+60 HU,
/// semi-axes 0.023, 2σ) lies below the centre, not above.
#[test]
fn the_heads_edges_are_blurred_by_sigma() {
    // One σ outside the scalp (semi-axes 0.72, 0.95, 0.84) along each
    // axis: air −1000 plus the scalp's 920 HU times Φ(−1) = 0.158655;
    // the skull, 0.03 further in (2.6σ more), adds < 0.2 HU, and the
    // first-order distance errs by σ/a ≤ 1.6%: 5 HU.
    let sigma = head_sigma(256);
    for (axis, a) in [0.72, 0.95, 0.84].into_iter().enumerate() {
        let mut q = [0.0; 3];
        q[axis] = a + sigma;
        let hu = Phantom::Head.value(256, q.map(|x| (x + 1.0) / 2.0 * 256.0));
        let want = -1000.0 + 920.0 * 0.158_655;
        assert!(
            (hu - want).abs() < 5.0,
            "axis {axis}: {hu} HU, {want} wanted"
        );
    }
}

#[test]
fn the_head_table_places_brain_and_lesions() {
    let at = |q: [f64; 3]| Phantom::Head.value(256, q.map(|x| (x + 1.0) / 2.0 * 256.0));
    let bone = at([0.0, 0.88, 0.0]);
    assert!(bone > 950.0, "{bone} HU");
    assert!(at([0.0, -0.88, 0.0]) < 500.0);
    let lesion = at([0.0, -0.606, 0.0]) - at([0.0, 0.606, 0.0]);
    assert!(lesion > 40.0, "{lesion} HU");
    // The ventricles sit either side, each brain 30 − 25 = 5 HU at its
    // centre (their semi-axes, ≥ 0.11, span over 9σ of the blur).
    for x in [-0.22, 0.22] {
        let ventricle = at([x, 0.0, 0.0]);
        assert!((ventricle - 5.0).abs() < 0.5, "x {x}: {ventricle} HU");
    }
}

/// Every voxel of a 32³ head is the field at its centre (the
/// rasteriser's bounding boxes clip nothing the field holds), and the
/// three small Shepp–Logan ellipsoids (+60 HU) sit at y = −0.605, below
/// the centre: 60 HU above their mirror image at y = +0.605.
#[test]
fn the_head_is_its_field_everywhere() {
    let n = 32;
    let v = Phantom::Head.generate(n).unwrap();
    let n = n as usize;
    for (i, &got) in v.data.iter().enumerate() {
        let c = [i % n, (i / n) % n, i / (n * n)].map(|x| x as f64 + 0.5);
        let want = Phantom::Head.value(n as u32, c);
        assert!(
            (f64::from(got) - want).abs() < 1e-2,
            "voxel {i}: {got} vs {want}"
        );
    }
    let at = |q: [f64; 3]| Phantom::Head.value(256, q.map(|x| (x + 1.0) / 2.0 * 256.0));
    let above = at([-0.08, -0.605, 0.0]) - at([-0.08, 0.605, 0.0]);
    assert!(above > 40.0, "{above} HU");
}

/// The voxels are the field at their centres, and trilinear
/// interpolation between them errs by at most 30 HU along a line
/// through the scalp and skull: h²·max|f''|/8 with f'' of the two outer
/// edges together, (920 + 1080 HU)·0.242/σ², is 27 HU at σ = 1.5 voxels
/// (measured: 24.8); at σ = 1 voxel it would be 60.
#[test]
fn the_heads_voxels_sample_a_band_limited_field() {
    let n = 256;
    let v = Phantom::Head.generate(n).unwrap();
    let field = |p: [f64; 3]| Phantom::Head.value(n, p);
    let centre = |i: usize| i as f64 + 0.5;
    for (i, j, k) in [
        (128, 128, 128),
        (20, 128, 128),
        (128, 10, 100),
        (60, 200, 30),
    ] {
        let want = field([centre(i), centre(j), centre(k)]);
        assert!(
            (v.at(i, j, k) as f64 - want).abs() < 1e-2,
            "voxel ({i}, {j}, {k})"
        );
    }
    let trilinear = |p: [f64; 3]| {
        let b = p.map(|x| x - 0.5);
        let i0 = b.map(|x| x.floor() as usize);
        let f = b.map(f64::fract);
        (0..8)
            .map(|c| {
                let o = [c & 1, (c >> 1) & 1, (c >> 2) & 1];
                let w: f64 = (0..3)
                    .map(|a| if o[a] == 1 { f[a] } else { 1.0 - f[a] })
                    .product();
                w * v.at(i0[0] + o[0], i0[1] + o[1], i0[2] + o[2]) as f64
            })
            .sum::<f64>()
    };
    // Along +x off the lattice's planes, out through the shells (x ≈ 216–222).
    let worst = (0..4000)
        .map(|s| [200.0 + 40.0 * s as f64 / 4000.0, 128.3, 127.6])
        .map(|p| (trilinear(p) - field(p)).abs())
        .fold(0.0, f64::max);
    assert!((1.0..=30.0).contains(&worst), "trilinear error {worst} HU");
}
