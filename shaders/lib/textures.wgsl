//! Texture sampling without descriptor indexing: every texel of every texture lives in up to
//! four storage buffers ("pages", each within the device's storage range), as RGBA8 words;
//! a per-texture header says where and how to sample. Filtering is nearest or bilinear (no
//! mip maps), wrapping REPEAT, MIRRORED_REPEAT or CLAMP_TO_EDGE (glTF 2.0 §5.26). The host
//! twin is src/scene/texture/sample.rs. Mirrored in src/gpu_types.rs.

// TextureRef.flags bits.
const TEXREF_TEXCOORD_1: u32 = 1u;
const TEXREF_SRGB: u32 = 2u;

// TextureHeader.flags: bits 0-1 page, 2-3 wrap S, 4-5 wrap T, bit 6 nearest filtering.
const WRAP_REPEAT: u32 = 0u;
const WRAP_MIRRORED_REPEAT: u32 = 1u;
const WRAP_CLAMP_TO_EDGE: u32 = 2u;
const TEXTURE_NEAREST: u32 = 64u;

// A material's use of a texture: uv' = (dot(transform_u, (uv, 1)), dot(transform_v, (uv, 1)))
// is the KHR_texture_transform of the UV set the flags name.
struct TextureRef {
    transform_u: vec3f,
    // Index into texture_headers.
    texture: u32,
    transform_v: vec3f,
    // TEXREF_* bits: UV set 1 instead of 0; decode sRGB colour to linear.
    flags: u32,
}

struct TextureHeader {
    width: u32,
    height: u32,
    // Index of texel (0, 0) in its page; rows follow from the top of the image.
    offset: u32,
    flags: u32,
}

@group(0) @binding(16) var<storage, read> texture_refs: array<TextureRef>;
@group(0) @binding(17) var<storage, read> texture_headers: array<TextureHeader>;
// Texel pages: r | g << 8 | b << 16 | a << 24 per word.
@group(0) @binding(18) var<storage, read> texels_0: array<u32>;
@group(0) @binding(19) var<storage, read> texels_1: array<u32>;
@group(0) @binding(20) var<storage, read> texels_2: array<u32>;
@group(0) @binding(21) var<storage, read> texels_3: array<u32>;

fn texel_word(page: u32, index: u32) -> u32 {
    switch page {
        case 1u: {
            return texels_1[index];
        }
        case 2u: {
            return texels_2[index];
        }
        case 3u: {
            return texels_3[index];
        }
        default: {
            return texels_0[index];
        }
    }
}

// The sRGB EOTF of IEC 61966-2-1:1999 §5.2.
fn srgb_to_linear(c: vec3f) -> vec3f {
    let low = c / 12.92;
    let high = pow((c + 0.055) / 1.055, vec3f(2.4));
    return select(high, low, c <= vec3f(0.04045));
}

// One texel at integral coordinates inside the image, decoded; alpha is always linear.
fn texel_at(header: TextureHeader, x: f32, y: f32, srgb: bool) -> vec4f {
    let index = header.offset + u32(y) * header.width + u32(x);
    let c = unpack4x8unorm(texel_word(header.flags & 3u, index));
    if srgb {
        return vec4f(srgb_to_linear(c.rgb), c.a);
    }
    return c;
}

// Wraps the integral texel coordinate i into [0, n).
fn wrap_texel(i: f32, n: f32, mode: u32) -> f32 {
    var r = i;
    if mode == WRAP_REPEAT {
        r = i - n * floor(i / n);
    } else if mode == WRAP_MIRRORED_REPEAT {
        let period = 2.0 * n;
        r = i - period * floor(i / period);
        r = select(r, period - 1.0 - r, r >= n);
    }
    // Rounding at huge coordinates must still land inside the image.
    return clamp(r, 0.0, n - 1.0);
}

// The texture `reference` names, filtered at the texture coordinates `uv` of the UV set the
// reference selects (before its transform).
fn texture_sample(reference: TextureRef, uv: vec2f) -> vec4f {
    let header = texture_headers[reference.texture];
    let h3 = vec3f(uv, 1.0);
    var st = vec2f(dot(reference.transform_u, h3), dot(reference.transform_v, h3));
    // NaN fails the comparison too: such UVs read near texel (0, 0) rather than fail.
    st = select(vec2f(0.0), st, abs(st) < vec2f(1.0e30));
    let size = vec2f(f32(header.width), f32(header.height));
    let wrap_s = (header.flags >> 2u) & 3u;
    let wrap_t = (header.flags >> 4u) & 3u;
    let srgb = (reference.flags & TEXREF_SRGB) != 0u;
    if (header.flags & TEXTURE_NEAREST) != 0u {
        let x = wrap_texel(floor(st.x * size.x), size.x, wrap_s);
        let y = wrap_texel(floor(st.y * size.y), size.y, wrap_t);
        return texel_at(header, x, y, srgb);
    }
    // Bilinear between the four texel centres around st (centres at half-integers).
    let f = st * size - vec2f(0.5);
    let f0 = floor(f);
    let t = f - f0;
    let x0 = wrap_texel(f0.x, size.x, wrap_s);
    let x1 = wrap_texel(f0.x + 1.0, size.x, wrap_s);
    let y0 = wrap_texel(f0.y, size.y, wrap_t);
    let y1 = wrap_texel(f0.y + 1.0, size.y, wrap_t);
    let a = texel_at(header, x0, y0, srgb);
    let b = texel_at(header, x1, y0, srgb);
    let c = texel_at(header, x0, y1, srgb);
    let d = texel_at(header, x1, y1, srgb);
    let top = a + (b - a) * t.x;
    let bottom = c + (d - c) * t.x;
    return top + (bottom - top) * t.y;
}
