//! What a render needs of a volume wherever its voxels are: the grid, the
//! value range, whole z-layers in turn and any box of voxels ([`Voxels`]),
//! of a volume in memory ([`Volume`]) or of one left in its file and read a
//! box at a time ([`Stored`]). [`Source`] is either, as a reader opens it.

use std::ops::Range;
use std::path::PathBuf;

use super::share::Share;
use super::stored::Stored;
use super::{DType, Volume};
use crate::error::Result;

/// A volume as a render sees it: its grid and values, read by box or by layer.
pub trait Voxels {
    /// Voxels along x, y, z (LPS, as every reader turns its grid).
    fn dims(&self) -> [u32; 3];
    fn spacing(&self) -> [f64; 3];
    /// The file's element type.
    fn dtype(&self) -> DType;
    /// Smallest and largest value.
    fn value_range(&self) -> (f64, f64);
    /// The value a phantom's surface sits at, when it has one.
    fn natural_iso(&self) -> Option<f64>;
    /// The voxels of the box of `size` whose first voxel is `origin` (which
    /// lies inside the volume), x fastest; an index past a far face reads
    /// that face's last voxel (the sampler's clamp).
    fn read_box(&self, origin: [u32; 3], size: [u32; 3]) -> Result<Vec<f32>>;
    /// Calls `each(z, values)` on runs of whole z-layers (x fastest) from
    /// the first of `z` up: every voxel of those layers once, in order.
    fn layers_in(&self, z: Range<u32>, each: &mut dyn FnMut(u32, &[f32])) -> Result<()>;

    /// [`Voxels::layers_in`] every layer.
    fn layers(&self, each: &mut dyn FnMut(u32, &[f32])) -> Result<()> {
        self.layers_in(0..self.dims()[2], each)
    }

    /// [`Voxels::layers_in`] this process' part of the layers (`share`).
    fn shared_layers(&self, share: &dyn Share, each: &mut dyn FnMut(u32, &[f32])) -> Result<()> {
        let part = share.part(u64::from(self.dims()[2]));
        self.layers_in(part.start as u32..part.end as u32, each)
    }

    /// The box the volume fills in world space: `[0, dims · spacing]`.
    fn extent(&self) -> [f64; 3] {
        let (dims, spacing) = (self.dims(), self.spacing());
        [0, 1, 2].map(|a| f64::from(dims[a]) * spacing[a])
    }

    fn voxels(&self) -> u64 {
        self.dims().iter().map(|&d| u64::from(d)).product()
    }
}

impl Voxels for Volume {
    fn dims(&self) -> [u32; 3] {
        self.dims
    }

    fn spacing(&self) -> [f64; 3] {
        self.spacing
    }

    fn dtype(&self) -> DType {
        self.dtype
    }

    fn value_range(&self) -> (f64, f64) {
        Volume::value_range(self)
    }

    fn natural_iso(&self) -> Option<f64> {
        self.natural_iso
    }

    fn read_box(&self, origin: [u32; 3], size: [u32; 3]) -> Result<Vec<f32>> {
        check_box(self.dims, origin, size)?;
        Ok(gather(&self.data, self.dims, origin, size))
    }

    fn layers_in(&self, z: Range<u32>, each: &mut dyn FnMut(u32, &[f32])) -> Result<()> {
        let layer = self.dims[0] as usize * self.dims[1] as usize;
        let end = z.end.min(self.dims[2]);
        let (a, b) = (z.start as usize * layer, end as usize * layer);
        if b > a {
            each(z.start, &self.data[a..b]);
        }
        Ok(())
    }
}

/// Refuses a box [`Voxels::read_box`] cannot read: empty, or starting
/// outside the volume.
pub(crate) fn check_box(dims: [u32; 3], origin: [u32; 3], size: [u32; 3]) -> Result<()> {
    if (0..3).any(|w| origin[w] >= dims[w] || size[w] == 0) {
        return Err(crate::error::Error::Internal(format!(
            "a box of {size:?} at {origin:?} outside the volume's {dims:?}"
        )));
    }
    Ok(())
}

/// The box of `size` from `origin` of `data` (a grid of `dims`, x
/// fastest), each index clamped to the grid's last voxel.
pub(crate) fn gather(data: &[f32], dims: [u32; 3], origin: [u32; 3], size: [u32; 3]) -> Vec<f32> {
    let [sx, sy, sz] = size.map(|s| s as usize);
    let at = |a: usize, i: usize| (origin[a] as usize + i).min(dims[a] as usize - 1);
    let (wx, wy) = (dims[0] as usize, dims[1] as usize);
    let mut out = Vec::with_capacity(sx * sy * sz);
    for z in 0..sz {
        for y in 0..sy {
            let row = (at(2, z) * wy + at(1, y)) * wx;
            out.extend((0..sx).map(|x| data[row + at(0, x)]));
        }
    }
    out
}

impl Voxels for Source {
    fn dims(&self) -> [u32; 3] {
        self.as_voxels().dims()
    }

    fn spacing(&self) -> [f64; 3] {
        self.as_voxels().spacing()
    }

    fn dtype(&self) -> DType {
        self.as_voxels().dtype()
    }

    fn value_range(&self) -> (f64, f64) {
        self.as_voxels().value_range()
    }

    fn natural_iso(&self) -> Option<f64> {
        self.as_voxels().natural_iso()
    }

    fn read_box(&self, origin: [u32; 3], size: [u32; 3]) -> Result<Vec<f32>> {
        self.as_voxels().read_box(origin, size)
    }

    fn layers_in(&self, z: Range<u32>, each: &mut dyn FnMut(u32, &[f32])) -> Result<()> {
        self.as_voxels().layers_in(z, each)
    }
}

/// A volume as a reader opens it: in memory, or left in its file.
#[derive(Debug)]
pub enum Source {
    Memory(Volume),
    /// An uncompressed scalar raw, NRRD or NIfTI file, read by box.
    Disk(Stored),
}

impl Source {
    /// The volume itself (the in-memory one), or None when it is on disk.
    pub fn in_memory(&self) -> Option<&Volume> {
        match self {
            Source::Memory(v) => Some(v),
            Source::Disk(_) => None,
        }
    }

    pub fn as_voxels(&self) -> &dyn Voxels {
        match self {
            Source::Memory(v) => v,
            Source::Disk(s) => s,
        }
    }

    /// Every file read (header, data file, sidecar, slices).
    pub fn files(&self) -> &[PathBuf] {
        match self {
            Source::Memory(v) => &v.files,
            Source::Disk(s) => &s.files,
        }
    }

    /// What the reader assumed or skipped, one line each.
    pub fn warnings(&self) -> &[String] {
        match self {
            Source::Memory(v) => &v.warnings,
            Source::Disk(s) => &s.warnings,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{Source, Voxels};
    use crate::volume::{DType, Volume};

    /// A 4 × 3 × 2 ramp (voxel i holds i).
    fn ramp() -> Volume {
        let data = (0..24).map(|i| i as f32).collect();
        Volume::new([4, 3, 2], [1.0; 3], DType::F32, data).unwrap()
    }

    /// 4 · 3 · 2 = 24 voxels, counted by the volume and by the trait.
    #[test]
    fn a_volume_counts_its_voxels() {
        let v = ramp();
        assert_eq!((Volume::voxels(&v), Voxels::voxels(&v)), (24, 24));
    }

    /// Layers 1 on (of a range past the last) are one run: voxels 12..24,
    /// from the volume and from the source holding it.
    #[test]
    fn a_volume_in_memory_hands_out_whole_layers() {
        let expected = vec![(1, (12..24).map(|i| i as f32).collect::<Vec<f32>>())];
        let source = Source::Memory(ramp());
        for voxels in [&ramp() as &dyn Voxels, &source] {
            let mut got = Vec::new();
            voxels
                .layers_in(1..5, &mut |z, values| got.push((z, values.to_vec())))
                .unwrap();
            assert_eq!(got, expected);
        }
    }

    /// The iso a phantom's surface sits at reaches a render through the
    /// trait (the default `--iso`); a volume read from a file has none.
    #[test]
    fn the_natural_iso_passes_through() {
        let mut v = ramp();
        assert_eq!(Source::Memory(v.clone()).natural_iso(), None);
        v.natural_iso = Some(0.25);
        assert_eq!(Source::Memory(v).natural_iso(), Some(0.25));
    }
}
