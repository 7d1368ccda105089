//! From the materials' references to glTF textures to `Scene::textures` and `Scene::images`:
//! only what some material uses is decoded, each image once however many textures share it.

use std::collections::HashMap;
use std::path::Path;

use gltf::json;
use gltf::json::validation::Checked;

use super::decode::{decode, DecodeError};
use super::ktx2;
use super::{Filter, MipMaps, Sampler, Texture, TextureImage, Wrap};
use crate::scene::budget::HostBudget;
use crate::scene::error::label;
use crate::scene::error::SceneError;
use crate::scene::Material;

/// Texture extensions whose images bounce cannot decode (a texture using one needs a
/// PNG, JPEG, WebP or KTX2 `source` as fallback).
const IMAGE_EXTENSIONS: &[&str] = &["MSFT_texture_dds"];

/// The extension naming a WebP image in place of the texture's `source`.
const WEBP_EXTENSION: &str = "EXT_texture_webp";

/// Extensions naming an image in place of the texture's `source` (which, when present, is a
/// fallback for viewers without them), in the order bounce prefers them where a texture has
/// several: WebP before KTX2, whose ETC1S mode loses more of the image.
const SOURCE_EXTENSIONS: &[&str] = &[WEBP_EXTENSION, ktx2::EXTENSION];

/// The image a texture shows and what stands in for it.
struct TextureSource {
    /// The extension's image where the texture has one, else its own (`None`: neither).
    image: Option<usize>,
    /// With an extension's image, the texture's own, shown where that one cannot be used.
    fallback: Option<usize>,
    /// The extension `image` comes from.
    extension: Option<&'static str>,
}

fn texture_source(texture: &json::Texture) -> Result<TextureSource, String> {
    let own = texture.source.value();
    let own = (own != u32::MAX as usize).then_some(own);
    let others = texture.extensions.as_ref().map(|e| &e.others);
    let chosen = SOURCE_EXTENSIONS
        .iter()
        .find_map(|&name| Some((name, others?.get(name)?)));
    let Some((extension, object)) = chosen else {
        return Ok(TextureSource {
            image: own,
            fallback: None,
            extension: None,
        });
    };
    match object.get("source").and_then(json::Value::as_u64) {
        Some(source) => Ok(TextureSource {
            image: Some(source as usize),
            fallback: own,
            extension: Some(extension),
        }),
        None => Err(format!("{extension} has no image index as its source")),
    }
}

struct Resolver<'a> {
    file: &'a Path,
    root: &'a json::Root,
    buffers: &'a [Result<Vec<u8>, String>],
    budget: &'a HostBudget,
    warnings: &'a mut Vec<String>,
    /// glTF texture index to `textures` index (`None`: unusable, references dropped).
    texture_map: HashMap<usize, Option<u32>>,
    image_map: HashMap<usize, Option<u32>>,
    textures: Vec<Texture>,
    images: Vec<TextureImage>,
}

/// Replaces the glTF texture indices in `materials` by indices into the returned textures,
/// decoding their images. A texture bounce cannot use (no PNG, JPEG, WebP or KTX2 image) is dropped from
/// every reference with a warning; image data that is corrupt or missing is an error.
pub(crate) fn resolve_all(
    file: &Path,
    root: &json::Root,
    buffers: &[Result<Vec<u8>, String>],
    budget: &HostBudget,
    materials: &mut [Material],
    warnings: &mut Vec<String>,
) -> Result<(Vec<Texture>, Vec<TextureImage>), SceneError> {
    let mut resolver = Resolver {
        file,
        root,
        buffers,
        budget,
        warnings,
        texture_map: HashMap::new(),
        image_map: HashMap::new(),
        textures: Vec::new(),
        images: Vec::new(),
    };
    for material in materials.iter_mut() {
        for reference in material.textures.iter_mut() {
            let Some(r) = reference else { continue };
            match resolver.texture(r.texture as usize)? {
                Some(index) => r.texture = index,
                None => *reference = None,
            }
        }
    }
    Ok((resolver.textures, resolver.images))
}

fn wrap(mode: &Checked<json::texture::WrappingMode>) -> Wrap {
    use json::texture::WrappingMode as W;
    match mode {
        Checked::Valid(W::ClampToEdge) => Wrap::ClampToEdge,
        Checked::Valid(W::MirroredRepeat) => Wrap::MirroredRepeat,
        // Schema validation has refused invalid values before this runs.
        Checked::Valid(W::Repeat) | Checked::Invalid => Wrap::Repeat,
    }
}

/// The GL min filter as filtering within a level and between levels; without one, trilinear.
fn min_filter(filter: &Option<Checked<json::texture::MinFilter>>) -> (Filter, MipMaps) {
    use json::texture::MinFilter as M;
    match filter {
        Some(Checked::Valid(M::Nearest)) => (Filter::Nearest, MipMaps::None),
        Some(Checked::Valid(M::Linear)) => (Filter::Linear, MipMaps::None),
        Some(Checked::Valid(M::NearestMipmapNearest)) => (Filter::Nearest, MipMaps::Nearest),
        Some(Checked::Valid(M::LinearMipmapNearest)) => (Filter::Linear, MipMaps::Nearest),
        Some(Checked::Valid(M::NearestMipmapLinear)) => (Filter::Nearest, MipMaps::Linear),
        // Schema validation has refused invalid values before this runs.
        Some(Checked::Valid(M::LinearMipmapLinear) | Checked::Invalid) | None => {
            (Filter::Linear, MipMaps::Linear)
        }
    }
}

impl Resolver<'_> {
    fn texture(&mut self, index: usize) -> Result<Option<u32>, SceneError> {
        if let Some(known) = self.texture_map.get(&index) {
            return Ok(*known);
        }
        let resolved = self.resolve_texture(index)?;
        self.texture_map.insert(index, resolved);
        Ok(resolved)
    }

    fn resolve_texture(&mut self, index: usize) -> Result<Option<u32>, SceneError> {
        let root = self.root;
        let Some(texture) = root.textures.get(index) else {
            return Err(self.error(format!("texture {index}"), "does not exist".into()));
        };
        let name = label("texture", index, texture.name.as_deref());
        let TextureSource {
            image: source,
            fallback,
            extension: source_extension,
        } = texture_source(texture).map_err(|cause| self.error(name.clone(), cause))?;
        let Some(source) = source else {
            let extension = texture
                .extensions
                .as_ref()
                .and_then(|e| {
                    e.others
                        .keys()
                        .find(|k| IMAGE_EXTENSIONS.contains(&k.as_str()))
                })
                .map_or(String::new(), |k| format!(" (its image comes from {k})"));
            self.warnings.push(format!(
                "{name} has no PNG, JPEG, WebP or KTX2 source{extension}; materials use their factors instead"
            ));
            return Ok(None);
        };
        let sampler = match texture.sampler {
            None => Sampler::default(),
            Some(s) => {
                let Some(sampler) = root.samplers.get(s.value()) else {
                    return Err(self.error(name, format!("sampler {} does not exist", s.value())));
                };
                let nearest = matches!(
                    sampler.mag_filter,
                    Some(Checked::Valid(json::texture::MagFilter::Nearest))
                );
                let (min_filter, mip_maps) = min_filter(&sampler.min_filter);
                Sampler {
                    wrap_s: wrap(&sampler.wrap_s),
                    wrap_t: wrap(&sampler.wrap_t),
                    filter: if nearest {
                        Filter::Nearest
                    } else {
                        Filter::Linear
                    },
                    min_filter,
                    mip_maps,
                }
            }
        };
        let image = match (self.image(source, &name), fallback) {
            // An extension's image that cannot be used: the fallback the file offers, said once
            // with the cause (an unsupported format has had its own warning already).
            (result @ (Err(_) | Ok(None)), Some(fallback)) => {
                let extension = source_extension.unwrap_or("extension");
                let cause = match result {
                    Err(SceneError::Object { object, cause, .. }) => {
                        format!(" ({object}: {cause})")
                    }
                    _ => String::new(),
                };
                self.warnings.push(format!(
                    "{name}: its {extension} image {source} could not be used{cause}; showing its \
                     fallback image {fallback}"
                ));
                self.image(fallback, &name)?
            }
            (result, _) => result?,
        };
        let Some(image) = image else {
            return Ok(None);
        };
        self.textures.push(Texture {
            name,
            image,
            sampler,
        });
        Ok(Some(self.textures.len() as u32 - 1))
    }

    fn image(&mut self, index: usize, texture: &str) -> Result<Option<u32>, SceneError> {
        if let Some(known) = self.image_map.get(&index) {
            return Ok(*known);
        }
        let name = label(
            "image",
            index,
            self.root.images.get(index).and_then(|i| i.name.as_deref()),
        );
        let base = self.file.parent().unwrap_or(Path::new(""));
        let resolved = match decode(
            base,
            self.root,
            self.buffers,
            index,
            name.clone(),
            self.budget,
        ) {
            Ok(image) => {
                self.images.push(image);
                Some(self.images.len() as u32 - 1)
            }
            Err(DecodeError::Unsupported(why)) => {
                self.warnings.push(format!(
                    "{name} (used by {texture}) {why}; materials use their factors instead"
                ));
                None
            }
            Err(DecodeError::Invalid(cause)) => return Err(self.error(name, cause)),
        };
        self.image_map.insert(index, resolved);
        Ok(resolved)
    }

    fn error(&self, object: String, cause: String) -> SceneError {
        SceneError::Object {
            file: self.file.to_path_buf(),
            object,
            cause,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use json::texture::MinFilter as M;

    #[test]
    fn min_filters_name_the_filter_within_and_between_levels() {
        let f = |m: Option<M>| min_filter(&m.map(Checked::Valid));
        assert_eq!(f(None), (Filter::Linear, MipMaps::Linear));
        assert_eq!(f(Some(M::Nearest)), (Filter::Nearest, MipMaps::None));
        assert_eq!(f(Some(M::Linear)), (Filter::Linear, MipMaps::None));
        assert_eq!(
            f(Some(M::NearestMipmapNearest)),
            (Filter::Nearest, MipMaps::Nearest)
        );
        assert_eq!(
            f(Some(M::LinearMipmapNearest)),
            (Filter::Linear, MipMaps::Nearest)
        );
        assert_eq!(
            f(Some(M::NearestMipmapLinear)),
            (Filter::Nearest, MipMaps::Linear)
        );
        assert_eq!(
            f(Some(M::LinearMipmapLinear)),
            (Filter::Linear, MipMaps::Linear)
        );
    }
}
