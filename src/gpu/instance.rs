//! The Vulkan loader, instance and validation layer: loading `libvulkan.so.1` at run time,
//! creating a headless instance, routing validation messages to the error path, and listing
//! the physical devices.

use std::ffi::{c_void, CStr};
use std::sync::{Arc, Mutex};

use ash::vk;

use super::memory::MemoryBudget;
use super::GpuError;

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// How `BOUNCE_VALIDATION` asked for the Khronos validation layer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Validation {
    Off,
    /// Core validation (`BOUNCE_VALIDATION=1`).
    On,
    /// Core plus synchronization validation (`BOUNCE_VALIDATION=sync`).
    Sync,
}

impl Validation {
    pub fn from_env() -> Validation {
        match std::env::var("BOUNCE_VALIDATION").as_deref() {
            Ok("sync") => Validation::Sync,
            Ok("") | Ok("0") | Err(_) => Validation::Off,
            Ok(_) => Validation::On,
        }
    }
}

/// Messages the validation layer reported; any one of them fails the current operation.
pub type MessageLog = Arc<Mutex<Vec<String>>>;

/// The loader, the instance and (when validating) the messenger, destroyed in order on drop.
pub struct Instance {
    pub entry: ash::Entry,
    pub raw: ash::Instance,
    pub debug_utils: Option<ash::ext::debug_utils::Instance>,
    messenger: vk::DebugUtilsMessengerEXT,
    /// Owned by the messenger callback through a raw pointer; freed after the messenger.
    log_ptr: *const Mutex<Vec<String>>,
    pub log: MessageLog,
}

// SAFETY: the raw log pointer is an `Arc` kept alive (and only read through `Mutex`) until drop.
unsafe impl Send for Instance {}
// SAFETY: as above; all other fields are Send + Sync handles.
unsafe impl Sync for Instance {}

/// What a physical device is, for listing and choosing.
#[derive(Clone, Debug)]
pub struct DeviceInfo {
    pub index: usize,
    pub name: String,
    pub kind: vk::PhysicalDeviceType,
    pub api_version: u32,
    pub driver: String,
    pub max_storage_buffer_range: u64,
    pub max_workgroup_count: [u32; 3],
    pub min_storage_buffer_offset_alignment: u64,
    pub max_push_constants_size: u32,
    /// Descriptor sets one pipeline may bind (at least 4 on every device).
    pub max_bound_descriptor_sets: u32,
    /// Height (and width) limit of a 2D image (at least 4096 on every device).
    pub max_image_dimension_2d: u32,
    /// Layers of a table's image array: the device's maxImageArrayLayers (at least 256), or
    /// fewer where its storage images of the table format allow fewer.
    pub max_table_layers: u32,
    /// Bytes of a table's image: maxResourceSize of its format (at least 2^31).
    pub max_table_bytes: u64,
    /// What a pipeline cache's data is only valid for (with the driver's own UUID).
    pub vendor_id: u32,
    pub device_id: u32,
    pub driver_version: u32,
    pub pipeline_cache_uuid: [u8; 16],
    /// What bounce may allocate on it (before any `BOUNCE_DEVICE_MEMORY_LIMIT` cap).
    pub memory: MemoryBudget,
}

impl DeviceInfo {
    pub fn kind_name(&self) -> &'static str {
        match self.kind {
            vk::PhysicalDeviceType::DISCRETE_GPU => "discrete GPU",
            vk::PhysicalDeviceType::INTEGRATED_GPU => "integrated GPU",
            vk::PhysicalDeviceType::VIRTUAL_GPU => "virtual GPU",
            vk::PhysicalDeviceType::CPU => "CPU",
            _ => "other",
        }
    }

    /// Lower is preferred: discrete, then integrated, virtual, CPU.
    pub fn preference(&self) -> u32 {
        match self.kind {
            vk::PhysicalDeviceType::DISCRETE_GPU => 0,
            vk::PhysicalDeviceType::INTEGRATED_GPU => 1,
            vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
            vk::PhysicalDeviceType::CPU => 3,
            _ => 4,
        }
    }

    /// The Mesa version (major, minor) of a Mesa driver, from its driver string
    /// ("Mesa 25.0.7-2~bpo12+1 (LLVM 15.0.6)").
    pub fn mesa_version(&self) -> Option<(u32, u32)> {
        let rest = &self.driver[self.driver.find("Mesa ")? + 5..];
        let mut parts = rest.split(|c: char| !c.is_ascii_digit());
        let major = parts.next()?.parse().ok()?;
        let minor = parts.next()?.parse().ok()?;
        Some((major, minor))
    }

    /// A one-line warning where the device is lavapipe from a Mesa older than 24, which runs
    /// bounce's kernel about 3x slower than later versions, with how to get a newer one.
    pub fn slow_driver_warning(&self) -> Option<String> {
        let (major, minor) = self.mesa_version()?;
        if !self.name.starts_with("llvmpipe") || major >= 24 {
            return None;
        }
        Some(format!(
            "lavapipe from Mesa {major}.{minor} renders about 3x slower than from Mesa 24 or \
             later; on Debian 12 install mesa-vulkan-drivers from bookworm-backports \
             (scripts/install_vulkan.sh does)"
        ))
    }

    pub fn describe(&self) -> String {
        format!(
            "{}: {} ({}, Vulkan {}.{}.{}, {})",
            self.index,
            self.name,
            self.kind_name(),
            vk::api_version_major(self.api_version),
            vk::api_version_minor(self.api_version),
            vk::api_version_patch(self.api_version),
            self.driver
        )
    }
}

unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: the layer passes valid callback data; `user` is the log pointer we registered,
    // alive until the messenger is destroyed.
    unsafe {
        if data.is_null() || user.is_null() {
            return vk::FALSE;
        }
        let message = if (*data).p_message.is_null() {
            "(no message)".to_string()
        } else {
            CStr::from_ptr((*data).p_message)
                .to_string_lossy()
                .into_owned()
        };
        let log = &*(user as *const Mutex<Vec<String>>);
        if let Ok(mut log) = log.lock() {
            log.push(format!("{severity:?}: {message}"));
        }
    }
    vk::FALSE
}

impl Instance {
    pub fn new(validation: Validation) -> Result<Instance, GpuError> {
        // SAFETY: loading the system Vulkan loader; it stays loaded as long as `entry` lives.
        let entry = unsafe { ash::Entry::load() }.map_err(|e| GpuError::NoLoader(e.to_string()))?;
        let want_validation = validation != Validation::Off;
        if want_validation {
            // SAFETY: plain query on a valid entry.
            let layers = unsafe { entry.enumerate_instance_layer_properties() }
                .map_err(|e| GpuError::vk("enumerating instance layers", e))?;
            let found = layers
                .iter()
                .any(|l| l.layer_name_as_c_str().is_ok_and(|n| n == VALIDATION_LAYER));
            if !found {
                return Err(GpuError::NoValidationLayer);
            }
        }
        let layer_names = if want_validation {
            vec![VALIDATION_LAYER.as_ptr()]
        } else {
            Vec::new()
        };
        // SAFETY: plain query on a valid entry.
        let extensions = unsafe { entry.enumerate_instance_extension_properties(None) }
            .map_err(|e| GpuError::vk("enumerating instance extensions", e))?;
        let has_debug_utils = extensions.iter().any(|e| {
            e.extension_name_as_c_str()
                .is_ok_and(|n| n == ash::ext::debug_utils::NAME)
        });
        let use_debug_utils = has_debug_utils && want_validation;
        let extension_names = if use_debug_utils {
            vec![ash::ext::debug_utils::NAME.as_ptr()]
        } else {
            Vec::new()
        };

        let log: MessageLog = Arc::new(Mutex::new(Vec::new()));
        let log_ptr = Arc::into_raw(log.clone());
        let mut messenger_info = vk::DebugUtilsMessengerCreateInfoEXT::default()
            .message_severity(
                vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                    | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
            )
            .message_type(
                vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                    | vk::DebugUtilsMessageTypeFlagsEXT::GENERAL,
            )
            .pfn_user_callback(Some(on_message))
            .user_data(log_ptr as *mut c_void);
        let sync_features = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
        let mut features =
            vk::ValidationFeaturesEXT::default().enabled_validation_features(&sync_features);

        let app = vk::ApplicationInfo::default()
            .application_name(c"bounce")
            .engine_name(c"bounce")
            .api_version(vk::API_VERSION_1_2);
        let mut info = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layer_names)
            .enabled_extension_names(&extension_names);
        if use_debug_utils {
            // Chained here, the messenger also reports on instance creation itself.
            info = info.push_next(&mut messenger_info);
        }
        if validation == Validation::Sync {
            info = info.push_next(&mut features);
        }
        // SAFETY: every pointer in `info` refers to locals that outlive the call.
        let raw = match unsafe { entry.create_instance(&info, None) } {
            Ok(raw) => raw,
            Err(e) => {
                // SAFETY: the pointer came from Arc::into_raw above and was not handed out.
                drop(unsafe { Arc::from_raw(log_ptr) });
                return Err(match e {
                    vk::Result::ERROR_INCOMPATIBLE_DRIVER => GpuError::NoDevice,
                    e => GpuError::vk("creating the Vulkan instance", e),
                });
            }
        };
        let mut instance = Instance {
            entry,
            raw,
            debug_utils: None,
            messenger: vk::DebugUtilsMessengerEXT::null(),
            log_ptr,
            log,
        };
        if use_debug_utils {
            let debug_utils = ash::ext::debug_utils::Instance::new(&instance.entry, &instance.raw);
            // SAFETY: the instance was created with VK_EXT_debug_utils enabled.
            instance.messenger =
                unsafe { debug_utils.create_debug_utils_messenger(&messenger_info, None) }
                    .map_err(|e| GpuError::vk("creating the validation messenger", e))?;
            instance.debug_utils = Some(debug_utils);
        }
        Ok(instance)
    }

    /// Every physical device, in the loader's order.
    pub fn devices(&self) -> Result<Vec<(vk::PhysicalDevice, DeviceInfo)>, GpuError> {
        // SAFETY: plain query on a valid instance.
        let physical = unsafe { self.raw.enumerate_physical_devices() }
            .map_err(|e| GpuError::vk("enumerating devices", e))?;
        let mut out = Vec::with_capacity(physical.len());
        for (index, pd) in physical.into_iter().enumerate() {
            let mut driver = vk::PhysicalDeviceDriverProperties::default();
            let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut driver);
            // SAFETY: valid physical device; the chained struct outlives the call.
            unsafe { self.raw.get_physical_device_properties2(pd, &mut props2) };
            let props = props2.properties;
            let name = props
                .device_name_as_c_str()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|_| "(unnamed)".into());
            let memory = self.memory_budget(pd);
            // SAFETY: plain query on a valid physical device.
            let table_format = unsafe {
                self.raw.get_physical_device_image_format_properties(
                    pd,
                    super::table::FORMAT,
                    vk::ImageType::TYPE_2D,
                    vk::ImageTiling::OPTIMAL,
                    super::table::USAGE,
                    vk::ImageCreateFlags::empty(),
                )
            }
            .unwrap_or_default();
            let driver_name = driver
                .driver_info_as_c_str()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            out.push((
                pd,
                DeviceInfo {
                    index,
                    name,
                    kind: props.device_type,
                    api_version: props.api_version,
                    driver: driver_name,
                    max_storage_buffer_range: u64::from(props.limits.max_storage_buffer_range),
                    max_workgroup_count: props.limits.max_compute_work_group_count,
                    min_storage_buffer_offset_alignment: props
                        .limits
                        .min_storage_buffer_offset_alignment,
                    max_push_constants_size: props.limits.max_push_constants_size,
                    max_bound_descriptor_sets: props.limits.max_bound_descriptor_sets,
                    max_image_dimension_2d: props.limits.max_image_dimension2_d,
                    max_table_layers: props
                        .limits
                        .max_image_array_layers
                        .min(table_format.max_array_layers),
                    max_table_bytes: table_format.max_resource_size,
                    vendor_id: props.vendor_id,
                    device_id: props.device_id,
                    driver_version: props.driver_version,
                    pipeline_cache_uuid: props.pipeline_cache_uuid,
                    memory,
                },
            ));
        }
        Ok(out)
    }

    /// The device's memory budget: the driver's own figures where it has
    /// `VK_EXT_memory_budget`, else the size of its largest device-local heap.
    fn memory_budget(&self, pd: vk::PhysicalDevice) -> MemoryBudget {
        // SAFETY: plain query on a valid physical device.
        let has_budget = unsafe { self.raw.enumerate_device_extension_properties(pd) }
            .unwrap_or_default()
            .iter()
            .any(|e| e.extension_name_as_c_str() == Ok(ash::ext::memory_budget::NAME));
        let mut budget = vk::PhysicalDeviceMemoryBudgetPropertiesEXT::default();
        let mut props2 = vk::PhysicalDeviceMemoryProperties2::default();
        if has_budget {
            props2 = props2.push_next(&mut budget);
        }
        // SAFETY: valid physical device; the chained struct (the device supports it) outlives
        // the call.
        unsafe {
            self.raw
                .get_physical_device_memory_properties2(pd, &mut props2)
        };
        let props = props2.memory_properties;
        let heaps = &props.memory_heaps[..props.memory_heap_count as usize];
        let budgets: Vec<(u64, u64)> = (0..heaps.len())
            .map(|i| (budget.heap_budget[i], budget.heap_usage[i]))
            .collect();
        MemoryBudget::from_heaps(heaps, has_budget.then_some(&budgets[..]))
    }

    /// Takes the validation messages reported so far; an error if there were any.
    pub fn check_validation(&self, during: &str) -> Result<(), GpuError> {
        let messages: Vec<String> = match self.log.lock() {
            Ok(mut log) => std::mem::take(&mut *log),
            Err(_) => Vec::new(),
        };
        if messages.is_empty() {
            Ok(())
        } else {
            Err(GpuError::Validation {
                during: during.to_string(),
                messages: messages.join("\n"),
            })
        }
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: the device (owned by a higher-level object) is already destroyed; the
        // messenger and instance were created here and are destroyed once.
        unsafe {
            if let Some(debug_utils) = &self.debug_utils {
                debug_utils.destroy_debug_utils_messenger(self.messenger, None);
            }
            self.raw.destroy_instance(None);
            drop(Arc::from_raw(self.log_ptr));
        }
    }
}

/// Position of the device bounce uses by default: the most capable kind (discrete,
/// integrated, virtual, CPU), first in order on ties.
pub fn preferred(devices: &[DeviceInfo]) -> Option<usize> {
    (0..devices.len()).min_by_key(|&i| (devices[i].preference(), i))
}

/// Picks a device: `selector` is an index or a case-insensitive name substring; without one
/// the most capable kind wins (discrete, integrated, virtual, CPU), first in order on ties.
pub fn choose<'a, T>(
    devices: &'a [(T, DeviceInfo)],
    selector: Option<&str>,
) -> Result<&'a (T, DeviceInfo), GpuError> {
    if devices.is_empty() {
        return Err(GpuError::NoDevice);
    }
    let list = || {
        devices
            .iter()
            .map(|(_, d)| d.describe())
            .collect::<Vec<_>>()
            .join("; ")
    };
    match selector {
        None => {
            let infos: Vec<DeviceInfo> = devices.iter().map(|(_, d)| d.clone()).collect();
            let index = preferred(&infos).unwrap_or(0);
            Ok(&devices[index])
        }
        Some(s) => {
            if let Ok(index) = s.trim().parse::<usize>() {
                return devices
                    .iter()
                    .find(|(_, d)| d.index == index)
                    .ok_or_else(|| GpuError::UnknownDevice(s.to_string(), list()));
            }
            let needle = s.to_lowercase();
            devices
                .iter()
                .find(|(_, d)| d.name.to_lowercase().contains(&needle))
                .ok_or_else(|| GpuError::UnknownDevice(s.to_string(), list()))
        }
    }
}

#[cfg(test)]
impl DeviceInfo {
    /// A CPU device of that name and driver string, with every limit and id zero.
    pub(crate) fn for_tests(name: &str, driver: &str) -> DeviceInfo {
        DeviceInfo {
            index: 0,
            name: name.into(),
            kind: vk::PhysicalDeviceType::CPU,
            api_version: 0,
            driver: driver.into(),
            max_storage_buffer_range: 0,
            max_workgroup_count: [0; 3],
            min_storage_buffer_offset_alignment: 0,
            max_push_constants_size: 0,
            max_bound_descriptor_sets: 4,
            max_image_dimension_2d: 4096,
            max_table_layers: 256,
            max_table_bytes: 1 << 31,
            vendor_id: 0,
            device_id: 0,
            driver_version: 0,
            pipeline_cache_uuid: [0; 16],
            memory: MemoryBudget {
                bytes: 0,
                source: String::new(),
            },
        }
    }
}

#[cfg(test)]
mod driver_version_tests {
    use super::*;

    fn device(name: &str, driver: &str) -> DeviceInfo {
        DeviceInfo::for_tests(name, driver)
    }

    #[test]
    fn lavapipe_older_than_mesa_24_is_warned_about() {
        let old = device(
            "llvmpipe (LLVM 15.0.6, 256 bits)",
            "Mesa 22.3.6 (LLVM 15.0.6)",
        );
        assert_eq!(old.mesa_version(), Some((22, 3)));
        let warning = old.slow_driver_warning().expect("a warning");
        assert!(warning.contains("22.3") && warning.contains("bookworm-backports"));
        let new = device(
            "llvmpipe (LLVM 15.0.6, 256 bits)",
            "Mesa 25.0.7-2~bpo12+1 (LLVM 15.0.6)",
        );
        assert_eq!(new.mesa_version(), Some((25, 0)));
        assert_eq!(new.slow_driver_warning(), None);
        // Only lavapipe: another Mesa driver of that age is not slow for this reason.
        assert_eq!(
            device("AMD RADV", "Mesa 22.3.6").slow_driver_warning(),
            None
        );
        assert_eq!(device("NVIDIA H100", "575.57.08").mesa_version(), None);
    }
}
