//! How far each empty brick lies from the nearest useful one, so the march
//! can jump a whole cube of empty bricks in one step instead of walking them
//! one at a time.

/// The largest distance stored: further bricks report this many, which is
/// safe (a smaller empty cube is still empty) and bounds the transform's cost.
pub const MAX_DISTANCE: u32 = 16;

/// The Chebyshev (L∞) distance, in bricks, from every brick to the nearest
/// brick with `useful` set, capped at [`MAX_DISTANCE`]: 0 for useful bricks
/// and, for an empty one at distance d, every brick within d − 1 of it along
/// all three axes is empty too. Bricks outside the grid count as empty (no
/// sample lies there). Separable: min over j of max(|i − j|, g(j)) along x,
/// then y, then z, each pass looking at most `MAX_DISTANCE` bricks either way
/// (0.2 s for 128³ bricks on this 2-core machine, the case of a 512³ volume
/// with `--brick 4`; once per transfer function, window or mode).
pub fn empty_distance(useful: &[bool], grid: [u32; 3]) -> Vec<u32> {
    let [nx, ny, nz] = grid.map(|g| g as usize);
    assert_eq!(useful.len(), nx * ny * nz, "one flag per brick");
    let mut d: Vec<u32> = useful
        .iter()
        .map(|&u| if u { 0 } else { MAX_DISTANCE })
        .collect();
    let reach = MAX_DISTANCE as usize;
    let mut line = Vec::new();
    for (stride, len) in [(1, nx), (nx, ny), (nx * ny, nz)] {
        for start in 0..d.len() {
            // `start` is the first brick of a line along this axis.
            if (start / stride) % len != 0 {
                continue;
            }
            line.clear();
            line.extend((0..len).map(|i| d[start + i * stride]));
            for i in 0..len {
                // Outward from i: a brick r away offers at least r, so the
                // scan stops once r reaches the best found.
                let mut best = line[i];
                let mut r = 1;
                while r < best as usize && r <= reach {
                    for j in [i.checked_sub(r), Some(i + r).filter(|&j| j < len)]
                        .into_iter()
                        .flatten()
                    {
                        best = best.min(line[j].max(r as u32));
                    }
                    r += 1;
                }
                d[start + i * stride] = best;
            }
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The transform against the definition, brute force, on a sparse grid
    /// with useful bricks near corners, edges and the middle.
    #[test]
    fn matches_brute_force_chebyshev_distance() {
        let grid = [23u32, 9, 60];
        let [nx, ny, nz] = grid.map(|g| g as usize);
        let at = |i: usize| [i % nx, (i / nx) % ny, i / (nx * ny)];
        let useful: Vec<bool> = (0..nx * ny * nz)
            .map(|i| {
                let [x, y, z] = at(i);
                (x, y, z) == (0, 0, 0) || (x, y, z) == (12, 4, 30) || (x == 22 && z == 5)
            })
            .collect();
        let d = empty_distance(&useful, grid);
        for (i, &di) in d.iter().enumerate() {
            let p = at(i);
            let truth = (0..useful.len())
                .filter(|&j| useful[j])
                .map(|j| {
                    let q = at(j);
                    (0..3).map(|a| p[a].abs_diff(q[a])).max().unwrap_or(0) as u32
                })
                .min()
                .unwrap_or(u32::MAX);
            assert_eq!(di, truth.min(MAX_DISTANCE), "brick {p:?}");
        }
        assert!(d.contains(&MAX_DISTANCE), "the cap is reached somewhere");
    }

    #[test]
    fn an_empty_grid_is_all_cap_and_a_full_one_all_zero() {
        assert!(empty_distance(&[false; 60], [3, 4, 5])
            .iter()
            .all(|&d| d == MAX_DISTANCE));
        assert!(empty_distance(&[true; 60], [5, 4, 3])
            .iter()
            .all(|&d| d == 0));
    }
}
