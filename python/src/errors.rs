//! voxray's errors as Python exceptions, with the command line's one-line
//! message: `OSError` (and its subclasses) for a file the system refused,
//! `ValueError` for what a file, an array or an option says, `RuntimeError`
//! for the device.

use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::PyErr;
use voxray::Error;

/// The exception for `e`: the first voxray or I/O error in its chain picks
/// the class; the message is the whole chain in one line.
pub fn to_py(e: &anyhow::Error) -> PyErr {
    let message = format!("{e:#}");
    for cause in e.chain() {
        if let Some(io) = cause.downcast_ref::<std::io::Error>() {
            return PyErr::from(std::io::Error::new(io.kind(), message));
        }
        if let Some(error) = cause.downcast_ref::<Error>() {
            return match error {
                // A file that is not there (a detached data file, a slice).
                Error::Volume { path, .. } if std::fs::symlink_metadata(path).is_err() => {
                    PyErr::from(std::io::Error::new(std::io::ErrorKind::NotFound, message))
                }
                Error::Volume { .. }
                | Error::InvalidVolume(_)
                | Error::TransferFunction(_)
                | Error::Scene(_) => PyValueError::new_err(message),
                Error::Output { .. } => PyOSError::new_err(message),
                Error::Loader(_)
                | Error::Vulkan { .. }
                | Error::NoDevice
                | Error::DeviceNotFound(_)
                | Error::ValidationUnavailable
                | Error::Validation { .. }
                | Error::DeviceLimit { .. }
                | Error::Unsupported(_)
                | Error::Internal(_) => PyRuntimeError::new_err(message),
            };
        }
    }
    // The command line's own checks (an option out of range, a bad value).
    PyValueError::new_err(message)
}

/// `to_py` of a library error.
pub fn from_voxray(e: Error) -> PyErr {
    to_py(&e.into())
}
