//! Where a file's index axes point in patient space, and the reordering that
//! makes every volume render the same way up: voxray keeps its grids in LPS
//! (x toward the patient's Left, y Posterior, z Superior — DICOM's and ITK's
//! frame), so one camera shows a NIfTI (RAS) and a DICOM series of the same
//! patient from the same side.

use crate::error::{Error, Result};

/// One index axis' direction: the world axis it follows and whether it runs backwards.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SignedAxis {
    pub axis: u8,
    pub negative: bool,
}

impl SignedAxis {
    /// Axes i, j, k along +x, +y, +z: a grid that needs no turning.
    pub const IDENTITY: [SignedAxis; 3] = [Self::plus(0), Self::plus(1), Self::plus(2)];

    const fn plus(axis: u8) -> SignedAxis {
        SignedAxis {
            axis,
            negative: false,
        }
    }
}

/// The file's index axes in LPS, snapped to the nearest world axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Orientation {
    pub axes: [SignedAxis; 3],
    /// Whether the file names an anatomical frame (else the letters are only x/y/z).
    pub anatomical: bool,
    /// The largest angle between an index axis and the world axis it was snapped to.
    pub tilt_degrees: f64,
}

impl Orientation {
    /// From unit-or-not direction vectors of the i, j, k axes, given in LPS.
    /// Fails when two axes snap to the same world axis (a grid near 45°).
    pub fn from_directions(directions: [[f64; 3]; 3]) -> Result<Orientation> {
        let mut axes = [SignedAxis {
            axis: 0,
            negative: false,
        }; 3];
        let mut tilt: f64 = 0.0;
        for (a, d) in directions.iter().enumerate() {
            let len = d.iter().map(|x| x * x).sum::<f64>().sqrt();
            if !(len.is_finite() && len > 0.0) {
                return Err(Error::InvalidVolume(format!(
                    "direction of axis {a} is {d:?}"
                )));
            }
            let w = (0..3)
                .max_by(|&p, &q| d[p].abs().total_cmp(&d[q].abs()))
                .unwrap_or(a);
            tilt = tilt.max((d[w].abs() / len).clamp(-1.0, 1.0).acos().to_degrees());
            axes[a] = SignedAxis {
                axis: w as u8,
                negative: d[w] < 0.0,
            };
        }
        let mut seen = [false; 3];
        for s in &axes {
            if std::mem::replace(&mut seen[s.axis as usize], true) {
                return Err(Error::InvalidVolume(format!(
                    "axis directions {directions:?} are too oblique to map onto the grid's axes"
                )));
            }
        }
        Ok(Orientation {
            axes,
            anatomical: true,
            tilt_degrees: tilt,
        })
    }

    /// Whether the grid already runs along +L, +P, +S.
    pub fn is_canonical(&self) -> bool {
        self.axes == SignedAxis::IDENTITY
    }

    /// Where each index axis points, as letters: "RAS" says i runs toward the
    /// patient's Right, j Anterior, k Superior (nibabel's axis codes);
    /// "-x+y+z" style without an anatomical frame.
    pub fn code(&self) -> String {
        const TOWARD: [[&str; 2]; 3] = [["L", "R"], ["P", "A"], ["S", "I"]];
        const PLAIN: [[&str; 2]; 3] = [["+x", "-x"], ["+y", "-y"], ["+z", "-z"]];
        let table = if self.anatomical { TOWARD } else { PLAIN };
        self.axes
            .iter()
            .map(|s| table[s.axis as usize][s.negative as usize])
            .collect()
    }
}

/// A grid's geometry: index-axis sizes, spacing, and where voxel 0 sits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    pub dims: [u32; 3],
    pub spacing: [f64; 3],
    pub origin: [f64; 3],
}

/// Reorders `data` (x fastest) so the grid runs along +x, +y, +z of the
/// frame `orientation` is given in; returns the new placement. The origin
/// moves to the new first voxel. A canonical grid is returned untouched.
pub(crate) fn reorient(
    data: Vec<f32>,
    placement: Placement,
    orientation: &Orientation,
) -> (Vec<f32>, Placement) {
    let placed = turned(placement, orientation);
    let out = turn(data, placement.dims, &orientation.axes, placed.dims);
    (out, placed)
}

/// `values` of a box of `n_f` voxels (x fastest) in the order of the box
/// of `n` voxels they fill once turned: axis a goes along `axes[a]`.
pub(crate) fn turn(
    values: Vec<f32>,
    n_f: [u32; 3],
    axes: &[SignedAxis; 3],
    n: [u32; 3],
) -> Vec<f32> {
    if *axes == SignedAxis::IDENTITY {
        return values;
    }
    let strides = [1, n[0] as isize, n[0] as isize * n[1] as isize];
    let mut step = [0isize; 3];
    let mut start = 0isize;
    for (a, s) in axes.iter().enumerate() {
        let stride = strides[s.axis as usize];
        step[a] = if s.negative { -stride } else { stride };
        if s.negative {
            start += (n_f[a] as isize - 1) * stride;
        }
    }
    let mut out = vec![0f32; values.len()];
    let mut input = values.iter();
    for k in 0..n_f[2] as isize {
        for j in 0..n_f[1] as isize {
            let row = start + k * step[2] + j * step[1];
            for i in 0..n_f[0] as isize {
                if let Some(&v) = input.next() {
                    out[(row + i * step[0]) as usize] = v;
                }
            }
        }
    }
    out
}

/// Where `placement` lies once its grid is turned by `orientation` (see
/// [`reorient`]): sides and spacings permuted, the origin moved to the new
/// first voxel.
pub(crate) fn turned(placement: Placement, orientation: &Orientation) -> Placement {
    if orientation.is_canonical() {
        return placement;
    }
    let mut turned = placement;
    for (a, s) in orientation.axes.iter().enumerate() {
        let w = s.axis as usize;
        turned.dims[w] = placement.dims[a];
        turned.spacing[w] = placement.spacing[a];
        if s.negative {
            // The new first voxel is this axis' last one.
            turned.origin[w] -= f64::from(placement.dims[a] - 1) * placement.spacing[a];
        }
    }
    turned
}

/// `data` (x fastest) on `placement`, turned by `orientation` (when there
/// is one) so the grid runs along +x, +y, +z of its frame: what every
/// reader and an array with directions end in.
pub(crate) fn place(
    data: Vec<f32>,
    placement: Placement,
    dtype: super::DType,
    orientation: Option<Orientation>,
) -> Result<super::Volume> {
    let voxels = super::voxel_count(placement.dims)?;
    if data.len() as u64 != voxels {
        return Err(Error::InvalidVolume(format!(
            "{} values for dims {:?} ({voxels} voxels)",
            data.len(),
            placement.dims
        )));
    }
    let (data, placed) = match &orientation {
        Some(o) => reorient(data, placement, o),
        None => (data, placement),
    };
    let mut volume = super::Volume::new(placed.dims, placed.spacing, dtype, data)?;
    volume.origin = placed.origin;
    volume.orientation = orientation;
    Ok(volume)
}

impl super::Volume {
    /// A volume built in memory (x fastest) whose index axes point along
    /// `directions` (rows: the i, j, k axes, in LPS) from `origin`, the first
    /// voxel's centre: turned to LPS as the readers turn a file's grid.
    pub fn oriented(
        data: Vec<f32>,
        placement: Placement,
        dtype: super::DType,
        directions: [[f64; 3]; 3],
    ) -> Result<super::Volume> {
        place(
            data,
            placement,
            dtype,
            Some(Orientation::from_directions(directions)?),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A zero (or non-finite) direction names its axis, before any snapping.
    #[test]
    fn a_zero_direction_is_refused_by_its_axis() {
        let err = Orientation::from_directions([[1.0, 0.0, 0.0], [0.0; 3], [0.0, 0.0, 1.0]])
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(
            err.contains("direction of axis 1 is [0.0, 0.0, 0.0]"),
            "{err}"
        );
    }

    /// i along +y, j along +x: input voxel (i, j) = i + 3j lands at
    /// x = j, y = i; a count short of the dims is refused, not indexed.
    #[test]
    fn oriented_permutes_and_checks_the_count() {
        use crate::volume::{DType, Volume};
        let data: Vec<f32> = (0..6).map(|v| v as f32).collect();
        let placement = Placement {
            dims: [3, 2, 1],
            spacing: [1.0, 2.0, 3.0],
            origin: [0.0; 3],
        };
        let turn = [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
        let v = Volume::oriented(data.clone(), placement, DType::F32, turn).unwrap();
        assert_eq!((v.dims, v.spacing), ([2, 3, 1], [2.0, 1.0, 3.0]));
        for i in 0..3 {
            for j in 0..2 {
                assert_eq!(v.at(j, i, 0), (i + 3 * j) as f32);
            }
        }
        let short = Volume::oriented(data[..5].to_vec(), placement, DType::F32, turn);
        assert!(matches!(short, Err(Error::InvalidVolume(_))));
    }

    #[test]
    fn codes_follow_the_axes() {
        let ras = Orientation::from_directions([[-1., 0., 0.], [0., -1., 0.], [0., 0., 1.]]);
        assert_eq!(ras.map(|o| o.code()).ok().as_deref(), Some("RAS"));
        let sagittal = Orientation::from_directions([[0., 1., 0.], [0., 0., -1.], [1., 0., 0.]]);
        assert_eq!(sagittal.map(|o| o.code()).ok().as_deref(), Some("PIL"));
    }

    /// Direction vectors need not be unit length (NRRD space directions
    /// carry the spacing): the tilt is an angle all the same.
    #[test]
    fn tilt_ignores_the_length_of_directions() {
        let t = 10f64.to_radians();
        let o = Orientation::from_directions([
            [5.0 * t.cos(), 5.0 * t.sin(), 0.],
            [0., 0.5, 0.],
            [0., 0., 3.0],
        ])
        .map(|o| o.tilt_degrees)
        .unwrap_or(f64::NAN);
        assert!((o - 10.0).abs() < 1e-9, "{o}");
    }

    /// A grid reversed along every axis (RAI read as LPS: −x, −y, −z) is not
    /// canonical, and turning it reverses the voxel order.
    #[test]
    fn an_all_reversed_grid_is_turned() {
        let o = Orientation::from_directions([[-1., 0., 0.], [0., -1., 0.], [0., 0., -1.]])
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(!o.is_canonical());
        let placement = Placement {
            dims: [2, 2, 2],
            spacing: [1.0; 3],
            origin: [0.0; 3],
        };
        let data: Vec<f32> = (0..8).map(|v| v as f32).collect();
        let (out, p) = reorient(data, placement, &o);
        assert_eq!(out, [7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0, 0.0]);
        assert_eq!(p.origin, [-1.0; 3]);
    }

    #[test]
    fn tilt_is_the_snapping_angle() {
        let t = 10f64.to_radians();
        let o = Orientation::from_directions([
            [t.cos(), t.sin(), 0.],
            [-t.sin(), t.cos(), 0.],
            [0., 0., 1.],
        ])
        .map(|o| o.tilt_degrees)
        .unwrap_or(f64::NAN);
        assert!((o - 10.0).abs() < 1e-9, "{o}");
        let diagonal = Orientation::from_directions([[1., 1., 0.], [1., 1., 0.], [0., 0., 1.]]);
        assert!(diagonal.is_err());
    }

    #[test]
    fn reorienting_moves_each_voxel_to_its_world_place() {
        // Axes: i → −y, j → +z, k → −x; dims (2, 3, 4).
        let o = Orientation::from_directions([[0., -1., 0.], [0., 0., 1.], [-1., 0., 0.]])
            .unwrap_or_else(|e| panic!("{e}"));
        let dims = [2u32, 3, 4];
        let data: Vec<f32> = (0..24).map(|v| v as f32).collect();
        let placement = Placement {
            dims,
            spacing: [1.0, 2.0, 3.0],
            origin: [10.0, 20.0, 30.0],
        };
        let (out, p) = reorient(data, placement, &o);
        assert_eq!(p.dims, [4, 2, 3]);
        assert_eq!(p.spacing, [3.0, 1.0, 2.0]);
        // Voxel (i,j,k) sits at origin + i·1·(−y) + j·2·(+z) + k·3·(−x).
        for k in 0..4 {
            for j in 0..3 {
                for i in 0..2 {
                    let world = [
                        10.0 - 3.0 * k as f64,
                        20.0 - i as f64,
                        30.0 + 2.0 * j as f64,
                    ];
                    let idx = [0, 1, 2].map(|w| ((world[w] - p.origin[w]) / p.spacing[w]) as usize);
                    let v = out[(idx[2] * 2 + idx[1]) * 4 + idx[0]];
                    assert_eq!(v, ((k * 3 + j) * 2 + i) as f32, "voxel {i},{j},{k}");
                }
            }
        }
    }
}
