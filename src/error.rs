//! The library's error type: every failure a user, a file or a driver can cause.
#![forbid(unsafe_code)]

use std::path::PathBuf;

use ash::vk;

pub type Result<T, E = Error> = std::result::Result<T, E>;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("cannot load the Vulkan loader ({0}); install libvulkan1 and a driver (mesa-vulkan-drivers gives lavapipe), or run `make setup`")]
    Loader(String),
    #[error("Vulkan {call} failed: {result}")]
    Vulkan {
        call: &'static str,
        result: vk::Result,
    },
    #[error("no Vulkan device with a compute queue was found")]
    NoDevice,
    #[error("no Vulkan device matches '{0}' (see `voxray devices`)")]
    DeviceNotFound(String),
    #[error("the validation layer VK_LAYER_KHRONOS_validation is not installed (apt-get install vulkan-validationlayers)")]
    ValidationUnavailable,
    #[error("validation reported {count} message(s); first: {first}")]
    Validation { count: usize, first: String },
    #[error("{what} exceeds the device limit: {detail}")]
    DeviceLimit { what: String, detail: String },
    #[error("the device supports none of the texel formats voxray needs ({0})")]
    Unsupported(String),
    #[error("{}: {message}", path.display())]
    Volume { path: PathBuf, message: String },
    #[error("invalid volume: {0}")]
    InvalidVolume(String),
    #[error("transfer function: {0}")]
    TransferFunction(String),
    #[error("{}: {message}", path.display())]
    Output { path: PathBuf, message: String },
    #[error("invalid scene: {0}")]
    Scene(String),
    /// A broken invariant of voxray itself, not of the input: a bug to report.
    #[error("internal error (please report): {0}")]
    Internal(String),
}

impl Error {
    pub(crate) fn vk(call: &'static str) -> impl FnOnce(vk::Result) -> Error {
        move |result| Error::Vulkan { call, result }
    }

    pub(crate) fn volume(path: impl Into<PathBuf>, message: impl Into<String>) -> Error {
        Error::Volume {
            path: path.into(),
            message: message.into(),
        }
    }
}
