//! The Vulkan loader, instance and (optionally) the validation messenger.

use std::ffi::{c_void, CStr};
use std::sync::{Arc, Mutex};

use ash::{ext::debug_utils, vk};

use crate::error::{Error, Result};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// Messages the validation layer reported, shared with its callback. A clone
/// outlives the instance, so teardown reports (leaks) are seen too.
pub type MessageLog = Arc<Mutex<Vec<String>>>;

struct Messenger {
    loader: debug_utils::Instance,
    handle: vk::DebugUtilsMessengerEXT,
    // Boxed so the callback's user-data pointer stays valid while the messenger lives.
    log: Box<MessageLog>,
}

pub struct Instance {
    pub(crate) entry: ash::Entry,
    pub(crate) raw: ash::Instance,
    messenger: Option<Messenger>,
}

unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: the layer passes valid callback data; `user` is the boxed log owned by the messenger.
    let (text, log) = unsafe {
        let text = data
            .as_ref()
            .and_then(|d| d.message_as_c_str())
            .map(|m| m.to_string_lossy().into_owned())
            .unwrap_or_default();
        (text, &*(user as *const MessageLog))
    };
    let level = if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
        "error"
    } else {
        "warning"
    };
    if let Ok(mut log) = log.lock() {
        log.push(format!("validation {level}: {text}"));
    }
    vk::FALSE
}

impl Instance {
    /// Loads the Vulkan loader and creates a headless instance (no surface extensions).
    pub fn new(validate: bool) -> Result<Self> {
        // SAFETY: loading the system loader library; failure is reported, not unwound.
        let entry = unsafe { ash::Entry::load() }.map_err(|e| Error::Loader(e.to_string()))?;
        // SAFETY: plain enumeration calls on a loaded entry.
        let layers = unsafe { entry.enumerate_instance_layer_properties() }
            .map_err(Error::vk("vkEnumerateInstanceLayerProperties"))?;
        let has_validation = layers
            .iter()
            .any(|l| l.layer_name_as_c_str().is_ok_and(|n| n == VALIDATION_LAYER));
        if validate && !has_validation {
            return Err(Error::ValidationUnavailable);
        }

        let app = vk::ApplicationInfo::default()
            .application_name(c"voxray")
            .engine_name(c"voxray")
            .api_version(vk::API_VERSION_1_1);
        let layer_names = [VALIDATION_LAYER.as_ptr()];
        let extension_names = [debug_utils::NAME.as_ptr()];
        let mut info = vk::InstanceCreateInfo::default().application_info(&app);
        if validate {
            info = info
                .enabled_layer_names(&layer_names)
                .enabled_extension_names(&extension_names);
        }
        // SAFETY: `info` and everything it points to outlive the call.
        let raw =
            unsafe { entry.create_instance(&info, None) }.map_err(Error::vk("vkCreateInstance"))?;

        let mut instance = Instance {
            entry,
            raw,
            messenger: None,
        };
        if validate {
            instance.messenger = Some(instance.create_messenger()?);
        }
        Ok(instance)
    }

    fn create_messenger(&self) -> Result<Messenger> {
        let loader = debug_utils::Instance::new(&self.entry, &self.raw);
        let log: Box<MessageLog> = Box::default();
        let info = vk::DebugUtilsMessengerCreateInfoEXT::default()
            .message_severity(
                vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                    | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
            )
            .message_type(
                vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                    | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                    | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
            )
            .pfn_user_callback(Some(on_message))
            .user_data(&*log as *const MessageLog as *mut c_void);
        // SAFETY: the boxed log lives in the returned Messenger, which is destroyed before the instance.
        let handle = unsafe { loader.create_debug_utils_messenger(&info, None) }
            .map_err(Error::vk("vkCreateDebugUtilsMessengerEXT"))?;
        Ok(Messenger {
            loader,
            handle,
            log,
        })
    }

    /// Whether a validation messenger is attached.
    pub fn validating(&self) -> bool {
        self.messenger.is_some()
    }

    /// The log validation messages go to (empty and never written without validation).
    pub fn message_log(&self) -> MessageLog {
        self.messenger
            .as_ref()
            .map(|m| MessageLog::clone(&m.log))
            .unwrap_or_default()
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: every child object (device, messenger) is destroyed before the instance.
        unsafe {
            if let Some(m) = self.messenger.take() {
                m.loader.destroy_debug_utils_messenger(m.handle, None);
            }
            self.raw.destroy_instance(None);
        }
    }
}
