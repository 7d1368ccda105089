//! Textures: glTF textures (an image and a sampler) resolved from the materials that use them,
//! their PNG, JPEG, WebP and KTX2 images decoded to RGBA8, and a CPU twin of the kernel's sampling
//! (shaders/lib/textures.wgsl) for light power estimates and tests.

mod decode;
mod ktx2;
mod resolve;
mod sample;
mod srgb;

pub(crate) use resolve::resolve_all;
pub use sample::sample;
pub use srgb::{srgb_to_linear, srgb_to_linear_table};

/// glTF 2.0 §5.26 sampler wrap modes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Wrap {
    #[default]
    Repeat,
    MirroredRepeat,
    ClampToEdge,
}

/// Filtering within one level of a texture.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Filter {
    #[default]
    Linear,
    Nearest,
}

/// How mip levels are chosen for a minified texture (the second half of a GL min filter).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MipMaps {
    /// Between the two nearest levels (`*_MIPMAP_LINEAR`, and bounce's choice where the file
    /// names no min filter).
    #[default]
    Linear,
    /// The nearest level (`*_MIPMAP_NEAREST`).
    Nearest,
    /// The base level only (`NEAREST` or `LINEAR`: the author asked for no mip maps).
    None,
}

/// How a texture is sampled (glTF defaults: REPEAT both ways, linear filtering; without a
/// min filter, trilinear).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Sampler {
    pub wrap_s: Wrap,
    pub wrap_t: Wrap,
    /// Magnification filter.
    pub filter: Filter,
    /// Minification filter within a level.
    pub min_filter: Filter,
    pub mip_maps: MipMaps,
}

/// A texture a material uses: an image of `Scene::images` and how to sample it.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// "texture N" or its name, for messages.
    pub name: String,
    pub image: u32,
    pub sampler: Sampler,
}

/// A decoded image: RGBA8 texels, rows from the top (glTF UV (0, 0) is the top-left corner).
#[derive(Clone, Debug, PartialEq)]
pub struct TextureImage {
    /// "image N" or its name, for messages.
    pub name: String,
    pub width: u32,
    pub height: u32,
    /// `width * height` texels, row-major; each is r | g << 8 | b << 16 | a << 24 (sRGB or
    /// linear as each reference decides).
    pub texels: Vec<u32>,
}

impl TextureImage {
    /// The texel bytes the device stores.
    pub fn byte_size(&self) -> u64 {
        self.texels.len() as u64 * 4
    }
}

/// A texel's four channels as bytes.
pub fn channels(texel: u32) -> [u8; 4] {
    texel.to_le_bytes()
}
