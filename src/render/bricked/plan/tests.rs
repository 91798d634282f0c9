use super::*;

/// Every brick is owned by one piece; every piece's textures fit; a
/// split side is a power of two and holds its bricks' voxels and apron.
#[test]
fn pieces_tile_the_bricks_and_fit() {
    for (whole, edges, budget) in [
        ([100, 80, 60], [8, 8, 8], 100_000u64),
        ([256, 256, 54], [8, 8, 1], 1 << 20),
        ([33, 7, 129], [4, 4, 4], 20_000),
    ] {
        let grid = crate::render::bricks::brick_grid(whole, edges);
        let apron = 3;
        let fit = Fit {
            texel_bytes: 4,
            bytes: budget,
            side: 64,
        };
        let pieces = pieces(whole, (edges, grid), apron, fit).unwrap();
        assert!(pieces.len() > 1, "{whole:?}");
        let mut owners = vec![0; grid.iter().product::<u32>() as usize];
        for p in &pieces {
            assert!(p.voxels() * 4 <= budget, "{p:?}");
            assert!(p.texels.iter().all(|&t| t <= 64), "{p:?}");
            for a in 0..3 {
                if p.spans(a) {
                    assert_eq!((p.origin[a], p.bricks[a]), (0, [0, grid[a]]));
                    continue;
                }
                assert!(p.texels[a].is_power_of_two(), "{p:?}");
                let [lo, hi] = p.bricks[a];
                let first = (lo * edges[a]).saturating_sub(apron);
                let last = (hi * edges[a] + apron).min(whole[a] - 1);
                assert!(
                    p.origin[a] <= first && last < p.origin[a] + p.texels[a],
                    "{p:?}"
                );
            }
            for z in p.bricks[2][0]..p.bricks[2][1] {
                for y in p.bricks[1][0]..p.bricks[1][1] {
                    for x in p.bricks[0][0]..p.bricks[0][1] {
                        owners[((z * grid[1] + y) * grid[0] + x) as usize] += 1;
                    }
                }
            }
        }
        assert!(owners.iter().all(|&o| o == 1), "{whole:?}");
    }
}

#[test]
fn a_volume_that_fits_is_one_piece_and_one_that_cannot_is_refused() {
    let grid = [4, 4, 4];
    let fit = |bytes| Fit {
        texel_bytes: 4,
        bytes,
        side: 4096,
    };
    let one = pieces([32; 3], ([8; 3], grid), 3, fit(1 << 20)).unwrap();
    assert_eq!(one.len(), 1);
    assert_eq!((one[0].texels, one[0].origin), ([32; 3], [0; 3]));
    // A side over the device's is split however much memory there is.
    let long = pieces(
        [40, 8, 8],
        ([8; 3], [5, 1, 1]),
        3,
        Fit {
            side: 32,
            ..fit(1 << 20)
        },
    );
    assert_eq!(long.unwrap().len(), 2);
    // A piece of one 8-voxel brick and a 3-voxel apron needs 16³ texels.
    assert!(pieces([32; 3], ([8; 3], grid), 3, fit(16 * 16 * 16 * 4 - 1)).is_err());
    assert_eq!(prev_power_of_two(129), 128);
    assert_eq!(prev_power_of_two(128), 64);
}

/// Along rays from eyes inside and outside a 3 × 3 × 3 grid of pieces,
/// perspective and orthographic, every ray meets the pieces in the
/// order `front_to_back` gives.
#[test]
fn every_ray_meets_the_pieces_in_order() {
    let grid = [3u32; 3];
    let fit = Fit {
        texel_bytes: 1,
        bytes: 32 * 32 * 32,
        side: 4096,
    };
    // Sides of 32 own (32 − 2·5 − 1) / 4 = 5 bricks: pieces meet at
    // voxel coordinates 5·4 + ½ and 10·4 + ½.
    let pieces = pieces([48; 3], ([4; 3], [12; 3]), 5, fit).unwrap();
    assert_eq!(pieces.len(), 27);
    let bounds = [0, 1, 2].map(|_| vec![20.5, 40.5]);
    let slab = |x: f64| bounds[0].iter().filter(|&&b| b <= x).count() as u32;
    let mut state = 12345u64;
    let mut random = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for case in 0..200 {
        let eye = DVec3::new(random(), random(), random()) * 90.0 - 21.0;
        let dir = DVec3::new(random(), random(), random()) - 0.5;
        let perspective = case % 2 == 0;
        let frame = RayFrame {
            eye,
            origin_dx: if perspective { DVec3::ZERO } else { DVec3::X },
            origin_dy: DVec3::ZERO,
            dir,
            dir_dx: if perspective { DVec3::Y } else { DVec3::ZERO },
            dir_dy: DVec3::ZERO,
            focus: eye + dir,
        };
        let order = front_to_back(&pieces, &frame, bounds.clone());
        let rank = |i: [u32; 3]| {
            let at = ((i[2] * grid[1] + i[1]) * grid[0] + i[0]) as usize;
            order.iter().position(|&o| o == at).unwrap()
        };
        // Rays of this frame: from the eye (perspective) or beside it.
        for ray in 0..8 {
            let offset = (ray as f64 - 3.5) * 0.2;
            let (origin, d) = if perspective {
                (eye, (dir + offset * DVec3::Y).normalize())
            } else {
                (eye + offset * 7.0 * DVec3::X, dir.normalize())
            };
            let mut last = None;
            for k in 0..20000 {
                let p = origin + (k as f64 * 0.01) * d;
                if p.min_element() < 0.0 || p.max_element() >= 48.0 {
                    continue;
                }
                let r = rank([slab(p.x), slab(p.y), slab(p.z)]);
                assert!(
                    last.is_none_or(|l| l <= r),
                    "case {case}: piece ranks {last:?} then {r}"
                );
                last = Some(r);
            }
        }
    }
}

/// An orthographic view down +z, 10 world units across: a box over
/// x ∈ [0, 5] is the image's right half (ndc x 0…1, pixels 49.5…99.5 of
/// 100) with a pixel or two to spare; a perspective eye inside the box
/// sees it everywhere.
#[test]
fn a_box_meets_the_pixels_it_projects_to() {
    let ortho = RayFrame {
        eye: DVec3::new(0.0, 0.0, -10.0),
        origin_dx: DVec3::new(5.0, 0.0, 0.0),
        origin_dy: DVec3::new(0.0, 5.0, 0.0),
        dir: DVec3::Z,
        dir_dx: DVec3::ZERO,
        dir_dy: DVec3::ZERO,
        focus: DVec3::ZERO,
    };
    let right = [DVec3::new(0.0, -5.0, 0.0), DVec3::new(5.0, 5.0, 1.0)];
    assert_eq!(pixels_meeting(&ortho, right, (100, 80)), [48, 0, 52, 80]);
    let top = [DVec3::new(-5.0, 2.5, 0.0), DVec3::new(5.0, 5.0, 1.0)];
    // y ∈ [2.5, 5]: ndc y 0.5…1, rows −0.5…19.5 of 80.
    assert_eq!(pixels_meeting(&ortho, top, (100, 80)), [0, 0, 100, 22]);
    let inside = RayFrame {
        origin_dx: DVec3::ZERO,
        origin_dy: DVec3::ZERO,
        dir_dx: DVec3::X * 0.3,
        dir_dy: DVec3::Y * 0.3,
        eye: DVec3::new(1.0, 0.0, 0.5),
        ..ortho
    };
    assert_eq!(pixels_meeting(&inside, right, (100, 80)), [0, 0, 100, 80]);
}
