//! Denoising with Intel Open Image Denoise 2: its `RT` filter on the HDR beauty, guided by
//! the albedo and normal AOVs, which are denoised first (prefiltered) as OIDN recommends for
//! auxiliary images that carry noise of their own (depth of field, glossy first hits).
//!
//! The library is loaded at run time ([`oidn`]), so bounce builds and runs without it. The
//! inputs are made safe for it: a non-finite beauty value becomes 0 (one NaN would spread
//! through the network's receptive field), the albedo is clamped to [0, 1] as the filter
//! expects, and HDR values are left as they are. The result is outside bounce's bit-exact
//! guarantee: OIDN's CPU and GPU devices, and its versions, give slightly different images.

mod oidn;

use std::ffi::OsString;
use std::sync::Mutex;

use crate::output::{Image, Layer};
pub use oidn::LIBRARY_ENV;
use oidn::{c_name, Handle, Oidn, FORMAT_FLOAT3};

/// The EXR layer the denoised beauty is written to, beside the raw one.
pub const DENOISED_LAYER: &str = "denoised";

/// Why denoising could not run.
#[derive(Debug, thiserror::Error)]
pub enum DenoiseError {
    #[error(
        "Intel Open Image Denoise 2 was not found ({}); install it with \
         `sh scripts/install_oidn.sh`, or set {LIBRARY_ENV} to its library file",
        describe_failures(.tried)
    )]
    NotFound { tried: Vec<(OsString, String)> },
    #[error("Open Image Denoise: {during}: {message}")]
    Failed {
        during: &'static str,
        message: String,
    },
    #[error("cannot denoise: the film has no {0} channels")]
    MissingChannels(&'static str),
}

fn describe_failures(tried: &[(OsString, String)]) -> String {
    tried
        .iter()
        .map(|(name, why)| {
            let name = name.to_string_lossy();
            // The loader's message usually starts with the file it could not open.
            if why.starts_with(name.as_ref()) {
                why.clone()
            } else {
                format!("{name}: {why}")
            }
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// Which of OIDN's networks filters: larger ones are slower and sharper. On 2 CPU cores a
/// 1280×720 image takes about 14.5 s at `high` (three filters: the albedo, the normals, the
/// beauty), 6.3 s at `balanced` and 5.1 s at `fast`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DenoiseQuality {
    /// For final frames.
    #[default]
    High,
    Balanced,
    /// For previews (needs Open Image Denoise 2.3 or later; the install script's is 2.5.1).
    Fast,
}

impl DenoiseQuality {
    /// `OIDNQuality`.
    fn oidn_value(self) -> i32 {
        match self {
            DenoiseQuality::High => 6,
            DenoiseQuality::Balanced => 5,
            DenoiseQuality::Fast => 4,
        }
    }
}

impl std::str::FromStr for DenoiseQuality {
    type Err = String;
    fn from_str(s: &str) -> Result<DenoiseQuality, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "high" => Ok(DenoiseQuality::High),
            "balanced" => Ok(DenoiseQuality::Balanced),
            "fast" => Ok(DenoiseQuality::Fast),
            other => Err(format!(
                "unknown denoising quality {other:?}; the qualities are high, balanced, fast"
            )),
        }
    }
}

impl std::fmt::Display for DenoiseQuality {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            DenoiseQuality::High => "high",
            DenoiseQuality::Balanced => "balanced",
            DenoiseQuality::Fast => "fast",
        })
    }
}

/// A loaded library with a committed device, ready to filter images.
pub struct Denoiser {
    oidn: Oidn,
    device: Handle,
    quality: DenoiseQuality,
    /// Filters on one device run one at a time.
    lock: Mutex<()>,
}

// SAFETY: Open Image Denoise's API is thread-safe; calls on one device are serialised by the
// library, and here also by `lock`.
unsafe impl Send for Denoiser {}
unsafe impl Sync for Denoiser {}

impl Drop for Denoiser {
    fn drop(&mut self) {
        // SAFETY: the device is live and nothing else holds it.
        unsafe { (self.oidn.release_device)(self.device) };
    }
}

/// The images of one denoising, each `width * height` pixels in row order.
pub struct DenoiseInput<'a> {
    pub width: u32,
    pub height: u32,
    /// Linear HDR radiance.
    pub beauty: &'a [[f32; 3]],
    /// Base colour at the first hit.
    pub albedo: Option<&'a [[f32; 3]]>,
    /// First-hit shading normal (any space, need not be unit length); only with `albedo`.
    pub normal: Option<&'a [[f32; 3]]>,
}

/// A beauty pixel as the filter may take it: finite and not negative.
pub fn beauty_value(v: f32) -> f32 {
    if v.is_finite() {
        v.max(0.0)
    } else {
        0.0
    }
}

/// An albedo pixel as the filter may take it: in [0, 1].
pub fn albedo_value(v: f32) -> f32 {
    if v.is_finite() {
        v.clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// A normal component as the filter may take it: finite, in [-1, 1].
pub fn normal_value(v: f32) -> f32 {
    if v.is_finite() {
        v.clamp(-1.0, 1.0)
    } else {
        0.0
    }
}

fn sanitised(pixels: &[[f32; 3]], f: fn(f32) -> f32) -> Vec<[f32; 3]> {
    pixels.iter().map(|p| p.map(f)).collect()
}

/// An Open Image Denoise object released when dropped.
struct Owned<'a> {
    handle: Handle,
    release: unsafe extern "C" fn(Handle),
    _oidn: &'a Oidn,
}

impl Drop for Owned<'_> {
    fn drop(&mut self) {
        // SAFETY: the handle is live and owned here alone.
        unsafe { (self.release)(self.handle) };
    }
}

impl Denoiser {
    /// Loads the library (see [`oidn::candidates`]) and creates its default device, to
    /// filter at `quality`.
    pub fn load(quality: DenoiseQuality) -> Result<Denoiser, DenoiseError> {
        let oidn = Oidn::load().map_err(|tried| DenoiseError::NotFound { tried })?;
        let device = oidn.device().map_err(|message| DenoiseError::Failed {
            during: "creating the device",
            message,
        })?;
        Ok(Denoiser {
            oidn,
            device,
            quality,
            lock: Mutex::new(()),
        })
    }

    fn check(&self, during: &'static str) -> Result<(), DenoiseError> {
        match self.oidn.error(self.device) {
            None => Ok(()),
            Some(message) => Err(DenoiseError::Failed { during, message }),
        }
    }

    /// A buffer of `pixels` RGB f32 triples, uninitialised.
    fn allocate(&self, pixels: usize) -> Result<Owned<'_>, DenoiseError> {
        // SAFETY: a plain call on the live device.
        let handle = unsafe { (self.oidn.new_buffer)(self.device, pixels * 12) };
        self.check("allocating an image buffer")?;
        Ok(Owned {
            handle,
            release: self.oidn.release_buffer,
            _oidn: &self.oidn,
        })
    }

    /// A buffer holding `pixels`.
    fn buffer(&self, pixels: &[[f32; 3]]) -> Result<Owned<'_>, DenoiseError> {
        let owned = self.allocate(pixels.len())?;
        let bytes = std::mem::size_of_val(pixels);
        // SAFETY: the buffer has `bytes` bytes, written from a slice of exactly that size.
        unsafe { (self.oidn.write_buffer)(owned.handle, 0, bytes, pixels.as_ptr().cast()) };
        self.check("writing an image buffer")?;
        Ok(owned)
    }

    /// Runs one `RT` filter over `images` (name, buffer), writing to `output`.
    fn filter(
        &self,
        (width, height): (u32, u32),
        images: &[(&str, &Owned<'_>)],
        output: &Owned<'_>,
        flags: &[(&str, bool)],
        during: &'static str,
    ) -> Result<(), DenoiseError> {
        let (w, h) = (width as usize, height as usize);
        // SAFETY: calls on live handles; every image is a buffer of w * h * 12 bytes.
        unsafe {
            let handle = (self.oidn.new_filter)(self.device, c_name("RT").as_ptr());
            self.check(during)?;
            let filter = Owned {
                handle,
                release: self.oidn.release_filter,
                _oidn: &self.oidn,
            };
            let outputs = [("output", output)];
            for (name, buffer) in images.iter().chain(&outputs) {
                (self.oidn.set_filter_image)(
                    filter.handle,
                    c_name(name).as_ptr(),
                    buffer.handle,
                    FORMAT_FLOAT3,
                    w,
                    h,
                    0,
                    0,
                    0,
                );
            }
            for (name, value) in flags {
                (self.oidn.set_filter_bool)(filter.handle, c_name(name).as_ptr(), *value);
            }
            (self.oidn.set_filter_int)(
                filter.handle,
                c_name("quality").as_ptr(),
                self.quality.oidn_value(),
            );
            (self.oidn.commit_filter)(filter.handle);
            self.check(during)?;
            (self.oidn.execute_filter)(filter.handle);
            self.check(during)
        }
    }

    /// The denoised beauty of `input`. The auxiliary images are prefiltered in place first,
    /// and the beauty filter is then told they are clean.
    pub fn denoise(&self, input: &DenoiseInput) -> Result<Vec<[f32; 3]>, DenoiseError> {
        let pixels = input.width as usize * input.height as usize;
        assert_eq!(input.beauty.len(), pixels, "beauty size");
        let size = (input.width, input.height);
        let _serial = self.lock.lock().unwrap_or_else(|e| e.into_inner());

        let color = self.buffer(&sanitised(input.beauty, beauty_value))?;
        let albedo = match input.albedo {
            Some(a) => Some(self.buffer(&sanitised(a, albedo_value))?),
            None => None,
        };
        // The filter takes a normal only beside an albedo.
        let normal = match (input.normal, &albedo) {
            (Some(n), Some(_)) => Some(self.buffer(&sanitised(n, normal_value))?),
            _ => None,
        };
        if let Some(albedo) = &albedo {
            self.filter(
                size,
                &[("albedo", albedo)],
                albedo,
                &[],
                "prefiltering the albedo",
            )?;
        }
        if let Some(normal) = &normal {
            self.filter(
                size,
                &[("normal", normal)],
                normal,
                &[],
                "prefiltering the normals",
            )?;
        }
        let mut images = vec![("color", &color)];
        images.extend(albedo.as_ref().map(|a| ("albedo", a)));
        images.extend(normal.as_ref().map(|n| ("normal", n)));
        let output = self.allocate(pixels)?;
        let clean_aux = albedo.is_some();
        self.filter(
            size,
            &images,
            &output,
            &[("hdr", true), ("cleanAux", clean_aux)],
            "denoising the image",
        )?;
        let mut result = vec![[0.0f32; 3]; pixels];
        // SAFETY: the output buffer holds exactly `pixels` RGB f32 triples.
        unsafe {
            (self.oidn.read_buffer)(
                output.handle,
                0,
                std::mem::size_of_val(result.as_slice()),
                result.as_mut_ptr().cast(),
            )
        };
        self.check("reading the denoised image")?;
        Ok(result)
    }

    /// The [`DENOISED_LAYER`] (R, G, B) for a film's `layers` as bounce names them: the
    /// beauty from the main layer, guided by the `albedo` and `normal` layers where present.
    pub fn denoised_layer(
        &self,
        width: u32,
        height: u32,
        layers: &[Layer],
    ) -> Result<Layer, DenoiseError> {
        let rgb = |layer: &str, names: [&str; 3]| -> Option<Vec<[f32; 3]>> {
            let layer = layers.iter().find(|l| l.name == layer)?;
            let [a, b, c] = names.map(|n| layer.channel(n));
            let (a, b, c) = (a?, b?, c?);
            Some((0..a.len()).map(|i| [a[i], b[i], c[i]]).collect())
        };
        let beauty = rgb("", ["R", "G", "B"]).ok_or(DenoiseError::MissingChannels("R, G, B"))?;
        let albedo = rgb("albedo", ["R", "G", "B"]);
        let normal = rgb("normal", ["X", "Y", "Z"]);
        let denoised = self.denoise(&DenoiseInput {
            width,
            height,
            beauty: &beauty,
            albedo: albedo.as_deref(),
            normal: normal.as_deref(),
        })?;
        Ok(Layer {
            name: DENOISED_LAYER.into(),
            channels: ["R", "G", "B"]
                .iter()
                .enumerate()
                .map(|(c, name)| (name.to_string(), denoised.iter().map(|p| p[c]).collect()))
                .collect(),
        })
    }
}

/// The image of a [`DENOISED_LAYER`] (alpha 1), as the PNG shows it.
pub fn layer_image(width: u32, height: u32, layer: &Layer) -> Image {
    let channel = |name| layer.channel(name).unwrap_or(&[]);
    let (r, g, b) = (channel("R"), channel("G"), channel("B"));
    Image {
        width,
        height,
        pixels: (0..r.len().min(g.len()).min(b.len()))
            .map(|i| [r[i], g[i], b[i], 1.0])
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inputs_are_made_finite_and_the_albedo_clamped_but_hdr_is_kept() {
        assert_eq!(beauty_value(f32::NAN), 0.0);
        assert_eq!(beauty_value(f32::INFINITY), 0.0);
        assert_eq!(beauty_value(-2.0), 0.0);
        assert_eq!(beauty_value(1234.5), 1234.5);
        assert_eq!(albedo_value(1.7), 1.0);
        assert_eq!(albedo_value(-0.1), 0.0);
        assert_eq!(albedo_value(f32::NAN), 0.0);
        assert_eq!(albedo_value(0.25), 0.25);
        assert_eq!(normal_value(f32::NEG_INFINITY), 0.0);
        assert_eq!(normal_value(-0.5), -0.5);
    }

    #[test]
    fn a_missing_library_names_what_was_tried_and_how_to_install_it() {
        let message = DenoiseError::NotFound {
            tried: vec![(
                "/nowhere/libOpenImageDenoise.so.2".into(),
                "no such file".into(),
            )],
        }
        .to_string();
        for part in [
            "/nowhere/libOpenImageDenoise.so.2: no such file",
            "scripts/install_oidn.sh",
            LIBRARY_ENV,
        ] {
            assert!(message.contains(part), "{message}");
        }
    }

    #[test]
    fn qualities_are_named_as_on_the_command_line_and_map_to_oidn() {
        for q in [
            DenoiseQuality::High,
            DenoiseQuality::Balanced,
            DenoiseQuality::Fast,
        ] {
            assert_eq!(q.to_string().parse::<DenoiseQuality>(), Ok(q));
        }
        assert_eq!(DenoiseQuality::default(), DenoiseQuality::High);
        // OIDN_QUALITY_HIGH, _BALANCED, _FAST.
        assert_eq!(DenoiseQuality::High.oidn_value(), 6);
        assert_eq!(DenoiseQuality::Balanced.oidn_value(), 5);
        assert_eq!(DenoiseQuality::Fast.oidn_value(), 4);
        assert!("best"
            .parse::<DenoiseQuality>()
            .unwrap_err()
            .contains("high, balanced, fast"));
    }

    #[test]
    fn the_denoised_layer_reads_back_as_an_image() {
        let layer = Layer {
            name: DENOISED_LAYER.into(),
            channels: vec![
                ("R".into(), vec![1.0, 2.0]),
                ("G".into(), vec![3.0, 4.0]),
                ("B".into(), vec![5.0, 6.0]),
            ],
        };
        let image = layer_image(2, 1, &layer);
        assert_eq!(
            image.pixels,
            vec![[1.0, 3.0, 5.0, 1.0], [2.0, 4.0, 6.0, 1.0]]
        );
    }
}
