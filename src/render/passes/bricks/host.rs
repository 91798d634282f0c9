//! The brick map made by the host, where the device is this CPU: the same
//! min and max `bricks.comp` takes, over the same R32F texels, read from the
//! value texture's own (linear, mapped) memory. On lavapipe a shader's
//! texel fetch runs at ≈ 0.1 G texels/s and the pass reads each voxel
//! (1 + 1/E)³ times (the 256³ blobs: 150–360 ms); the host reads them once.

use crate::vk::{Format, Image};

/// The bricks holding voxel `v` along an axis of brick edge `e` and `grid`
/// bricks: brick b holds voxels b·e … (b + 1)·e, so a voxel on a brick
/// boundary belongs to the brick before it too.
fn bricks_of(v: u32, e: u32, grid: u32) -> std::ops::Range<u32> {
    let last = (v / e).min(grid - 1);
    let first = if v.is_multiple_of(e) && v >= e {
        v / e - 1
    } else {
        last
    };
    first..last + 1
}

/// Per brick along a row of `texels`, [min, max] of texels bx·e …
/// (bx + 1)·e (the last cut at the row's end). Compares, not `f32::min`:
/// texels are never NaN, and the NaN rule keeps `min` from vectorising.
fn segment_ranges(texels: &[f32], e: usize, out: &mut [[f32; 2]]) {
    for (bx, r) in out.iter_mut().enumerate() {
        let hi = ((bx + 1) * e).min(texels.len() - 1);
        let segment = &texels[bx * e..=hi];
        *r = segment.iter().fold([segment[0]; 2], |[lo, hi], &v| {
            [if v < lo { v } else { lo }, if v > hi { v } else { hi }]
        });
    }
}

/// Per brick (x fastest), [min, max] of the texels of `value` it covers,
/// or None where the host cannot read them (not mapped, not R32F).
pub(super) fn ranges(value: &Image, edges: [u32; 3], grid: [u32; 3]) -> Option<Vec<[f32; 2]>> {
    if value.desc.format != Format::R32_SFLOAT {
        return None;
    }
    let [nx, ny, _] = value.desc.extent;
    let [gx, gy, gz] = grid.map(|g| g as usize);
    let mut out = vec![[f32::MAX, -f32::MAX]; gx * gy * gz];
    let mut row_ranges = vec![[0.0f32; 2]; gx];
    let mut copy = vec![0.0f32; nx as usize];
    let read = value.read_rows(|row, bytes| {
        let texels = match bytemuck::try_cast_slice::<u8, f32>(bytes) {
            Ok(t) if cfg!(target_endian = "little") => t,
            _ => {
                for (t, b) in copy.iter_mut().zip(bytes.chunks_exact(4)) {
                    *t = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
                }
                &copy
            }
        };
        segment_ranges(texels, edges[0] as usize, &mut row_ranges);
        let (y, z) = (row as u32 % ny, row as u32 / ny);
        for bz in bricks_of(z, edges[2], grid[2]) {
            for by in bricks_of(y, edges[1], grid[1]) {
                let at = (bz as usize * gy + by as usize) * gx;
                for (o, r) in out[at..at + gx].iter_mut().zip(&row_ranges) {
                    *o = [o[0].min(r[0]), o[1].max(r[1])];
                }
            }
        }
    });
    read.then_some(out)
}

#[cfg(test)]
mod tests {
    use super::bricks_of;
    use crate::render::passes::upload::ValueTexture;
    use crate::render::texels::{Normalization, TexelFormat};
    use crate::vk::{Buffer, BufferUsageFlags, ComputePipeline, Sampler};
    use crate::volume::{DType, Volume};

    /// On this CPU's device (lavapipe) the host's map is `bricks.comp`'s
    /// bit for bit: odd sides, edges of 1 to 5 and uneven per axis (last
    /// bricks cut short, voxels on boundaries shared), values from a
    /// xorshift.
    #[test]
    fn the_hosts_map_is_the_shaders() {
        let Ok(gpu) = crate::render::Gpu::new(false, None) else {
            eprintln!("skipping: no Vulkan device");
            return;
        };
        let device = &gpu.device;
        let dims = [23u32, 17, 11];
        let mut x = 0x2545_f491_u32;
        let data = (0..dims.iter().product::<u32>())
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 17;
                x ^= x << 5;
                (x >> 8) as f32 / 65536.0 - 100.0
            })
            .collect();
        let v = Volume::new(dims, [1.0; 3], DType::F32, data).unwrap();
        let value =
            ValueTexture::upload(device, &v, Some(TexelFormat::R32F), Normalization::of(&v))
                .unwrap();
        let sampler = Sampler::new(device, true).unwrap();
        let pipeline = ComputePipeline::new(device, &()).unwrap();
        let mut tried = 0;
        for edges in [[1, 1, 1], [4, 4, 4], [5, 3, 2], [2, 5, 4], [23, 17, 11]] {
            let grid = super::super::brick_grid(dims, edges);
            let count: u64 = grid.iter().map(|&g| u64::from(g)).product();
            let Some(host) = super::ranges(&value.image, edges, grid) else {
                // Only a CPU's device maps its value texture for the host.
                assert!(!device.is_cpu(), "a CPU device's texture unread");
                eprintln!("skipping: the value texture is not host-readable here");
                return;
            };
            let ranges =
                Buffer::host(device, count * 8, BufferUsageFlags::STORAGE_BUFFER, "t").unwrap();
            let pass = super::super::Pass {
                dims,
                edges,
                grid,
                first: [0; 3],
                last: grid,
                origin: [0; 3],
            };
            pass.run(device, &pipeline, (&value.image, &sampler), &ranges)
                .unwrap();
            let shader: Vec<[f32; 2]> = bytemuck::pod_collect_to_vec(ranges.read());
            let bits = |r: &[[f32; 2]]| r.iter().map(|p| p.map(f32::to_bits)).collect::<Vec<_>>();
            assert_eq!(bits(&host), bits(&shader), "edges {edges:?}");
            tried += 1;
        }
        assert_eq!(tried, 5);
    }

    /// Voxel v lies in every brick b with b·e ≤ v ≤ (b + 1)·e, clipped to the grid.
    #[test]
    fn a_voxel_on_a_boundary_is_in_both_bricks() {
        for e in 1..6u32 {
            for n in 1..30u32 {
                let grid = super::super::brick_grid([n, 1, 1], [e, 1, 1])[0];
                for v in 0..n {
                    let want: Vec<u32> = (0..grid)
                        .filter(|&b| b * e <= v && v <= (b + 1) * e)
                        .collect();
                    let got: Vec<u32> = bricks_of(v, e, grid).collect();
                    assert_eq!(got, want, "voxel {v}, edge {e}, {n} voxels");
                }
            }
        }
    }
}
