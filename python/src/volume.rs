//! `voxray.Volume`: a scalar grid from a file, a phantom or a numpy array.

use std::sync::Arc;

use numpy::ndarray::{ArrayViewD, Axis};
use numpy::{Element, PyArray3, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use voxray::volume::{DType, Phantom, Placement};

use crate::errors::{from_voxray, to_py};
use crate::options::Tokens;

/// A scalar volume on a regular grid, x fastest, in LPS when its file (or
/// `affine`/`directions`) gives a frame: what a `Renderer` uploads.
#[pyclass(module = "voxray", frozen)]
pub struct Volume {
    pub inner: Arc<voxray::volume::Volume>,
    /// The phantom it is, whose own TF the defaults pick.
    pub phantom: Option<Phantom>,
}

/// `n` numbers from anything numpy reads as them.
fn floats<const N: usize>(value: &Bound<'_, PyAny>, what: &str) -> PyResult<[f64; N]> {
    let np = value.py().import("numpy")?;
    let flat = np
        .call_method1("asarray", (value, "float64"))?
        .call_method0("ravel")?
        .call_method0("tolist")?;
    let v: Vec<f64> = flat.extract()?;
    v.try_into().map_err(|v: Vec<f64>| {
        PyValueError::new_err(format!("{what} needs {N} numbers, not {}", v.len()))
    })
}

/// An element type voxray reads from an array.
trait Voxel: Element + Copy + Into<f64> {
    /// Whether a finite value may lie past f32's range.
    const IS_F64: bool = false;
}

impl Voxel for u8 {}
impl Voxel for i8 {}
impl Voxel for u16 {}
impl Voxel for i16 {}
impl Voxel for u32 {}
impl Voxel for i32 {}
impl Voxel for f32 {}
impl Voxel for f64 {
    const IS_F64: bool = true;
}

/// The voxels of a 3D array, x fastest: `axes` "zyx" reads `array[z, y, x]`,
/// "xyz" reads `array[x, y, z]`; returns the grid's dims (x, y, z).
fn voxels<T: Voxel>(view: ArrayViewD<'_, T>, axes: &str) -> PyResult<([u32; 3], Vec<f32>)> {
    if view.ndim() != 3 {
        return Err(PyValueError::new_err(format!(
            "a volume is a 3D array, not {}D",
            view.ndim()
        )));
    }
    let view = match axes {
        "zyx" => view,
        "xyz" => view.reversed_axes(),
        _ => return Err(PyValueError::new_err("axes must be 'zyx' or 'xyz'")),
    };
    let side = |a: usize| {
        u32::try_from(view.len_of(Axis(2 - a)))
            .map_err(|_| PyValueError::new_err("a side of over 2^32 voxels"))
    };
    let dims = [side(0)?, side(1)?, side(2)?];
    // A finite value past f32 (only a float64 can hold one) would be held
    // as ±Inf: refused as the readers refuse it.
    let past_f32 = |v: &T| {
        let v: f64 = (*v).into();
        v.is_finite() && (v as f32).is_infinite()
    };
    let overflow = match T::IS_F64 {
        true => view.iter().find(|v| past_f32(v)),
        false => None,
    };
    if let Some(&v) = overflow {
        return Err(PyValueError::new_err(format!(
            "a voxel is {:e}, beyond the 32-bit float range voxray holds values in",
            v.into()
        )));
    }
    let data = match view.as_slice() {
        Some(contiguous) => contiguous.iter().map(|&v| v.into() as f32).collect(),
        None => view.iter().map(|&v| v.into() as f32).collect(),
    };
    Ok((dims, data))
}

/// The voxels of `array` for each dtype voxray reads, and that dtype.
fn any_voxels(array: &Bound<'_, PyAny>, axes: &str) -> PyResult<(DType, [u32; 3], Vec<f32>)> {
    macro_rules! try_dtype {
        ($($t:ty => $d:expr),*) => {
            $(if let Ok(a) = array.cast::<PyArrayDyn<$t>>() {
                let (dims, data) = voxels(a.readonly().as_array(), axes)?;
                return Ok(($d, dims, data));
            })*
        };
    }
    try_dtype!(u8 => DType::U8, i8 => DType::I8, u16 => DType::U16, i16 => DType::I16,
        u32 => DType::U32, i32 => DType::I32, f32 => DType::F32, f64 => DType::F64);
    let dtype = array
        .cast::<numpy::PyUntypedArray>()
        .map(|a| a.dtype().to_string())
        .unwrap_or_else(|_| "not an array".into());
    Err(PyTypeError::new_err(format!(
        "voxray reads uint8, int8, uint16, int16, uint32, int32, float32 and float64 arrays, not {dtype} (cast it: array.astype(numpy.float32))"
    )))
}

/// An affine's spacing, LPS directions and LPS origin (nibabel: RAS, the
/// columns the i, j, k axes' steps).
fn from_affine(a: [f64; 16]) -> ([f64; 3], [[f64; 3]; 3], [f64; 3]) {
    let column = |j: usize| [a[j], a[4 + j], a[8 + j]];
    let lps = |v: [f64; 3]| [-v[0], -v[1], v[2]];
    let spacing = [0, 1, 2].map(|j| column(j).iter().map(|x| x * x).sum::<f64>().sqrt());
    let directions = [0, 1, 2].map(|j| lps(column(j)));
    (spacing, directions, lps(column(3)))
}

impl Volume {
    pub fn of(volume: voxray::volume::Volume, phantom: Option<Phantom>) -> Volume {
        Volume {
            inner: Arc::new(volume),
            phantom,
        }
    }
}

#[pymethods]
impl Volume {
    #[new]
    #[pyo3(signature = (array, spacing=None, origin=None, directions=None, affine=None, axes="zyx"))]
    fn new(
        array: &Bound<'_, PyAny>,
        spacing: Option<&Bound<'_, PyAny>>,
        origin: Option<&Bound<'_, PyAny>>,
        directions: Option<&Bound<'_, PyAny>>,
        affine: Option<&Bound<'_, PyAny>>,
        axes: &str,
    ) -> PyResult<Volume> {
        let np = array.py().import("numpy")?;
        let mut array = np.call_method1("asarray", (array,))?;
        // Another byte order (a big-endian file's array) to the machine's.
        let dtype = array.getattr("dtype")?;
        if !dtype.getattr("isnative")?.extract::<bool>()? {
            let native = dtype.call_method1("newbyteorder", ("=",))?;
            array = array.call_method1("astype", (native,))?;
        }
        let (dtype, dims, data) = any_voxels(&array, axes)?;
        let given =
            |v: Option<&Bound<'_, PyAny>>, what| v.map(|v| floats::<3>(v, what)).transpose();
        let mut placement = (
            given(spacing, "spacing")?.unwrap_or([1.0; 3]),
            None,
            given(origin, "origin")?.unwrap_or([0.0; 3]),
        );
        if let Some(d) = directions {
            let d = floats::<9>(d, "directions")?;
            placement.1 = Some([[d[0], d[1], d[2]], [d[3], d[4], d[5]], [d[6], d[7], d[8]]]);
        }
        if let Some(a) = affine {
            if spacing.is_some() || directions.is_some() || origin.is_some() {
                return Err(PyValueError::new_err(
                    "an affine gives spacing, directions and origin: give it alone",
                ));
            }
            let (s, d, o) = from_affine(floats::<16>(a, "affine (4x4)")?);
            placement = (s, Some(d), o);
        }
        let (spacing, directions, origin) = placement;
        let volume = match directions {
            Some(d) => {
                let placement = Placement {
                    dims,
                    spacing,
                    origin,
                };
                voxray::volume::Volume::oriented(data, placement, dtype, d)
            }
            None => voxray::volume::Volume::new(dims, spacing, dtype, data).map(|mut v| {
                v.origin = origin;
                v
            }),
        }
        .map_err(from_voxray)?;
        Ok(Volume::of(volume, None))
    }

    /// Voxels along x, y, z.
    #[getter]
    fn dims(&self) -> (u32, u32, u32) {
        let [x, y, z] = self.inner.dims;
        (x, y, z)
    }

    #[getter]
    fn spacing(&self) -> (f64, f64, f64) {
        let [x, y, z] = self.inner.spacing;
        (x, y, z)
    }

    /// The first voxel's centre in the file's (LPS) frame.
    #[getter]
    fn origin(&self) -> (f64, f64, f64) {
        let [x, y, z] = self.inner.origin;
        (x, y, z)
    }

    /// The element type the voxels came as (they are held as float32).
    #[getter]
    fn dtype(&self) -> &'static str {
        self.inner.dtype.name()
    }

    /// How the source's index axes lay before they were turned to LPS (e.g.
    /// "RAS" for a NIfTI): the grid itself (`to_numpy`) is LPS already.
    #[getter]
    fn orientation(&self) -> Option<String> {
        self.inner.orientation.map(|o| o.code())
    }

    /// Smallest and largest value.
    #[getter]
    fn value_range(&self) -> (f64, f64) {
        self.inner.value_range()
    }

    /// What the reader assumed or skipped, one line each.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings.clone()
    }

    /// The voxels as a float32 array `[z, y, x]`, as rendered (in LPS).
    fn to_numpy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let [x, y, z] = self.inner.dims.map(|d| d as usize);
        numpy::PyArray1::from_slice(py, &self.inner.data).reshape([z, y, x])
    }

    fn __repr__(&self) -> String {
        let v = &self.inner;
        format!(
            "voxray.Volume(dims={:?}, spacing={:?}, dtype={})",
            v.dims,
            v.spacing,
            v.dtype.name()
        )
    }
}

/// Reads a volume file with the command line's read options as keywords
/// (`dims`, `dtype`, `spacing`, `header_bytes`, `big_endian`, `components`,
/// `component`, `nan`, `series`, `confine_data`, `downsample`).
#[pyfunction]
#[pyo3(signature = (path, **options))]
pub fn load(
    py: Python<'_>,
    path: &Bound<'_, PyAny>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<Volume> {
    let os = py.import("os")?;
    let path: String = os.call_method1("fspath", (path,))?.extract()?;
    if let Err(e) = std::fs::metadata(&path) {
        let message = format!("{path}: {}", voxray::output::io_message(&e));
        return Err(std::io::Error::new(e.kind(), message).into());
    }
    let tokens = Tokens::of(options, true)?;
    // After `--`: a path that starts with `-` is not an option.
    let line: Vec<String> = tokens.read.into_iter().chain(["--".into(), path]).collect();
    let volume = py.detach(|| {
        let (args, _) = voxray::cli::host::parse_scene(&line)?;
        voxray::cli::host::load(&args)
    });
    Ok(Volume::of(volume.map_err(|e| to_py(&e))?, None))
}

/// A built-in phantom (`"head"`, `"blob"`, …) of `size`³ voxels (default:
/// the phantom's own).
#[pyfunction]
#[pyo3(signature = (name="head", size=None))]
pub fn phantom(py: Python<'_>, name: &str, size: Option<u32>) -> PyResult<Volume> {
    let phantom = Phantom::parse(name).ok_or_else(|| {
        let names: Vec<&str> = Phantom::ALL.iter().map(|p| p.name()).collect();
        PyValueError::new_err(format!("no phantom '{name}': {}", names.join(", ")))
    })?;
    let n = size.unwrap_or(phantom.default_size());
    let volume = py.detach(|| phantom.generate(n)).map_err(from_voxray)?;
    Ok(Volume::of(volume, Some(phantom)))
}
