//! The Vulkan context a renderer runs on.

use std::sync::Arc;

use crate::error::{Error, Result};
use crate::vk::{list_devices, Device, DeviceInfo, Instance, Limits, MessageLog};

/// An instance and the chosen device, plus the validation log when enabled.
pub struct Gpu {
    pub(crate) device: Arc<Device>,
    log: MessageLog,
}

impl Gpu {
    /// Opens the best device (or the one `selector` names), with validation if asked.
    pub fn new(validate: bool, selector: Option<&str>) -> Result<Gpu> {
        let instance = Arc::new(Instance::new(validate)?);
        let log = instance.message_log();
        let device = Device::new(instance, selector)?;
        Ok(Gpu { device, log })
    }

    /// Every device the loader offers.
    pub fn devices() -> Result<Vec<DeviceInfo>> {
        let instance = Instance::new(false)?;
        list_devices(&instance)
    }

    /// The limits voxray checks itself (lavapipe does not enforce them).
    pub fn limits(&self) -> Limits {
        self.device.limits
    }

    pub fn info(&self) -> &DeviceInfo {
        &self.device.info
    }

    /// The validation log; it outlives the device, so a clone taken before
    /// dropping the `Gpu` also sees teardown reports.
    pub fn message_log(&self) -> MessageLog {
        MessageLog::clone(&self.log)
    }

    /// Fails when validation reported anything.
    pub fn check_validation(log: &MessageLog) -> Result<()> {
        let messages = log.lock().map(|m| m.clone()).unwrap_or_default();
        match messages.first() {
            None => Ok(()),
            Some(first) => Err(Error::Validation {
                count: messages.len(),
                first: first.clone(),
            }),
        }
    }
}
