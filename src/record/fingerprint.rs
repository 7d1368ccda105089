//! The scene fingerprint: a hash of the scene data the kernels read, written into every
//! output and checkpoint, so that `resume` and `merge` refuse parts of a different scene
//! even when its file name is the same.

use crate::film::checkpoint::fingerprint_bytes;
use crate::lower::SceneArrays;

/// The fingerprint of `arrays`, as 16 hex digits.
pub fn scene_fingerprint(arrays: &SceneArrays) -> String {
    let a = arrays;
    let mut parts = vec![
        fingerprint_bytes(bytemuck::cast_slice(&a.verts)),
        fingerprint_bytes(bytemuck::cast_slice(&a.shading)),
        fingerprint_bytes(bytemuck::cast_slice(&a.materials)),
        a.environment.as_ref().map_or(0, |(_, env)| {
            fingerprint_bytes(bytemuck::cast_slice(&env.texels))
                ^ (u64::from(env.width) << 32 | u64::from(env.height))
        }),
    ];
    // Textures and vertex attributes count only where a scene has them, so the fingerprint
    // of a scene without them is what it always was.
    // Both UV sets as one run of bytes, as they were stored before they were split.
    let texcoords = [a.texcoords.as_slice(), a.texcoords_1.as_slice()].concat();
    let optional: [&[u8]; 4] = [
        bytemuck::cast_slice(&a.texture_refs),
        bytemuck::cast_slice(&texcoords),
        bytemuck::cast_slice(&a.colors),
        bytemuck::cast_slice(&a.tangents),
    ];
    parts.extend(
        optional
            .iter()
            .filter(|bytes| !bytes.is_empty())
            .map(|bytes| fingerprint_bytes(bytes)),
    );
    for t in &a.textures {
        let sampler = (t.sampler.wrap_s as u64) << 4
            | (t.sampler.wrap_t as u64) << 2
            | t.sampler.filter as u64;
        parts.push(u64::from(t.image) << 8 | sampler);
    }
    for image in &a.images {
        parts.push(u64::from(image.width) << 32 | u64::from(image.height));
        parts.push(fingerprint_bytes(bytemuck::cast_slice(&image.texels)));
    }
    let bytes: Vec<u8> = parts.iter().flat_map(|p| p.to_le_bytes()).collect();
    format!("{:016x}", fingerprint_bytes(&bytes))
}
