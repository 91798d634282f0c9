//! `voxray._voxray`: the Python package's native core. A [`Volume`] is built
//! from a file or a numpy array; a [`Renderer`] uploads it once and renders
//! frames as `(H, W, 4)` float32 arrays. Keywords are the command line's
//! options (`step=0.5` is `--step 0.5`), parsed and resolved by
//! `voxray::cli` so that both mean the same; errors carry its one-line
//! messages.

mod errors;
mod options;
mod renderer;
mod volume;

use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The preset names `tf=` takes, with where each one's numbers come from.
#[pyfunction]
fn presets() -> Vec<(String, String)> {
    voxray::render::transfer::preset_names()
}

/// The Vulkan devices, as `voxray devices` lists them: one dict each.
#[pyfunction]
fn devices(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    let found = py
        .detach(voxray::render::Gpu::devices)
        .map_err(|e| errors::to_py(&e.into()))?;
    found
        .into_iter()
        .map(|d| {
            let entry = PyDict::new(py);
            entry.set_item("index", d.index)?;
            entry.set_item("name", d.name)?;
            entry.set_item("kind", d.kind)?;
            entry.set_item("api_version", d.api_version)?;
            entry.set_item("max_image_dimension_3d", d.max_image_dimension_3d)?;
            entry.set_item("device_local_heap_bytes", d.device_local_heap_bytes)?;
            Ok(entry)
        })
        .collect()
}

#[pymodule]
fn _voxray(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<volume::Volume>()?;
    m.add_class::<renderer::Renderer>()?;
    m.add_function(wrap_pyfunction!(volume::load, m)?)?;
    m.add_function(wrap_pyfunction!(volume::phantom, m)?)?;
    m.add_function(wrap_pyfunction!(presets, m)?)?;
    m.add_function(wrap_pyfunction!(devices, m)?)?;
    Ok(())
}
