//! The fifteen entry points of Intel Open Image Denoise 2's C API that bounce calls, looked up
//! in the shared library at run time.
//!
//! Loading instead of linking keeps `cargo build` and the quick start free of a library that
//! Debian does not package: bounce needs it only when `--denoise` is given, and then says how
//! to install it if it is missing. The API is small and stable across 2.x (handles, images
//! described by format, size and strides, and a per-device error), so declaring it here costs
//! less than a binding crate that links at build time.

use std::ffi::{c_char, c_void, CStr, CString, OsString};
use std::path::PathBuf;

use libloading::Library;

/// `OIDNDeviceType`: let the library pick (a CUDA, HIP or SYCL GPU it has a module for, else
/// the CPU).
const DEVICE_TYPE_DEFAULT: i32 = 0;
/// `OIDNFormat`: three `f32` per pixel.
pub(super) const FORMAT_FLOAT3: i32 = 3;

/// The environment variable naming the library file, for an install outside the search path.
pub const LIBRARY_ENV: &str = "BOUNCE_OIDN_LIBRARY";

/// Where `scripts/install_oidn.sh` puts the library by default.
const INSTALL_DIR: &str = "/opt/oidn/lib";

#[cfg(target_os = "linux")]
const LIBRARY_NAME: &str = "libOpenImageDenoise.so.2";
#[cfg(target_os = "macos")]
const LIBRARY_NAME: &str = "libOpenImageDenoise.2.dylib";
#[cfg(target_os = "windows")]
const LIBRARY_NAME: &str = "OpenImageDenoise.dll";
#[cfg(not(any(target_os = "linux", target_os = "macos", target_os = "windows")))]
const LIBRARY_NAME: &str = "libOpenImageDenoise.so.2";

pub(super) type Handle = *mut c_void;

/// The library and the functions bounce takes from it. The functions stay valid while
/// `_library` is loaded, which is as long as this lives.
pub(super) struct Oidn {
    pub new_device: unsafe extern "C" fn(i32) -> Handle,
    pub commit_device: unsafe extern "C" fn(Handle),
    pub release_device: unsafe extern "C" fn(Handle),
    pub get_device_error: unsafe extern "C" fn(Handle, *mut *const c_char) -> i32,
    pub new_buffer: unsafe extern "C" fn(Handle, usize) -> Handle,
    pub write_buffer: unsafe extern "C" fn(Handle, usize, usize, *const c_void),
    pub read_buffer: unsafe extern "C" fn(Handle, usize, usize, *mut c_void),
    pub release_buffer: unsafe extern "C" fn(Handle),
    pub new_filter: unsafe extern "C" fn(Handle, *const c_char) -> Handle,
    #[allow(clippy::type_complexity)]
    pub set_filter_image:
        unsafe extern "C" fn(Handle, *const c_char, Handle, i32, usize, usize, usize, usize, usize),
    pub set_filter_bool: unsafe extern "C" fn(Handle, *const c_char, bool),
    pub set_filter_int: unsafe extern "C" fn(Handle, *const c_char, i32),
    pub commit_filter: unsafe extern "C" fn(Handle),
    pub execute_filter: unsafe extern "C" fn(Handle),
    pub release_filter: unsafe extern "C" fn(Handle),
    _library: Library,
}

/// The library files tried, in order: the one `BOUNCE_OIDN_LIBRARY` names (alone, when it is
/// set), else the platform's name through the dynamic loader's search path, then the
/// install script's directory.
pub fn candidates() -> Vec<OsString> {
    if let Some(path) = std::env::var_os(LIBRARY_ENV).filter(|p| !p.is_empty()) {
        return vec![path];
    }
    vec![
        LIBRARY_NAME.into(),
        PathBuf::from(INSTALL_DIR).join(LIBRARY_NAME).into(),
    ]
}

impl Oidn {
    /// Loads the first of [`candidates`] that loads and has every function; the error lists
    /// what was tried and why each failed.
    pub fn load() -> Result<Oidn, Vec<(OsString, String)>> {
        let mut failures = Vec::new();
        for candidate in candidates() {
            // SAFETY: loading runs the library's initialisers; Open Image Denoise's only set
            // up its own state.
            match unsafe { Library::new(&candidate) } {
                Ok(library) => match Oidn::from_library(library) {
                    Ok(oidn) => return Ok(oidn),
                    Err(e) => failures.push((candidate, e.to_string())),
                },
                Err(e) => failures.push((candidate, e.to_string())),
            }
        }
        Err(failures)
    }

    fn from_library(library: Library) -> Result<Oidn, libloading::Error> {
        /// Copies the function `name` out of the library, typed as the field it goes into.
        macro_rules! function {
            ($name:literal) => {
                // SAFETY: each field's type is the C declaration of the function named, from
                // OpenImageDenoise/oidn.h (2.x).
                *unsafe { library.get(concat!($name, "\0").as_bytes())? }
            };
        }
        Ok(Oidn {
            new_device: function!("oidnNewDevice"),
            commit_device: function!("oidnCommitDevice"),
            release_device: function!("oidnReleaseDevice"),
            get_device_error: function!("oidnGetDeviceError"),
            new_buffer: function!("oidnNewBuffer"),
            write_buffer: function!("oidnWriteBuffer"),
            read_buffer: function!("oidnReadBuffer"),
            release_buffer: function!("oidnReleaseBuffer"),
            new_filter: function!("oidnNewFilter"),
            set_filter_image: function!("oidnSetFilterImage"),
            set_filter_bool: function!("oidnSetFilterBool"),
            set_filter_int: function!("oidnSetFilterInt"),
            commit_filter: function!("oidnCommitFilter"),
            execute_filter: function!("oidnExecuteFilter"),
            release_filter: function!("oidnReleaseFilter"),
            _library: library,
        })
    }

    /// A new device of the default type, committed; the error is the library's message.
    pub fn device(&self) -> Result<Handle, String> {
        // SAFETY: plain calls on a handle the library just made.
        unsafe {
            let device = (self.new_device)(DEVICE_TYPE_DEFAULT);
            if device.is_null() {
                // Without a device, the error is the thread's (a null device asks for it).
                return Err(self
                    .error(std::ptr::null_mut())
                    .unwrap_or_else(|| "no device could be created".into()));
            }
            (self.commit_device)(device);
            match self.error(device) {
                None => Ok(device),
                Some(message) => {
                    (self.release_device)(device);
                    Err(message)
                }
            }
        }
    }

    /// The device's first error since the last call, if any (and clears it); for a null
    /// device, the calling thread's.
    pub fn error(&self, device: Handle) -> Option<String> {
        let mut message: *const c_char = std::ptr::null();
        // SAFETY: `device` is a live device, or null for the thread's error; the message,
        // when set, is a C string that stays valid until the next call, and is copied first.
        let code = unsafe { (self.get_device_error)(device, &mut message) };
        if code == 0 {
            return None;
        }
        let text = if message.is_null() {
            String::new()
        } else {
            unsafe { CStr::from_ptr(message) }
                .to_string_lossy()
                .into_owned()
        };
        Some(format!("{} (error {code})", text.trim_end()))
    }
}

/// A parameter or image name as the C API takes it.
pub(super) fn c_name(name: &str) -> CString {
    CString::new(name).expect("parameter names have no NUL")
}
