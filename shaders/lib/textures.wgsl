//! Texture sampling without descriptor indexing: every texel of every texture lives in up to
//! four storage buffers ("pages", each within the device's storage range), as RGBA8 words;
//! a per-texture header says where and how to sample. Each image may carry a mip chain (box
//! filtered at load, src/lower/textures/mip_chain.rs), its levels stored one after another in
//! the image's page. The level is chosen from the ray's footprint (ray cones, Akenine-Möller
//! et al. 2019, "Texture Level of Detail Strategies for Real-Time Ray Tracing", eq. 34):
//! lambda = log2(footprint width in texels), picking between the two nearest levels at random
//! (stochastic trilinear filtering, whose mean is the trilinear blend) or the nearest one for
//! the *_MIPMAP_NEAREST filters. Within a level filtering is nearest or bilinear, wrapping
//! REPEAT, MIRRORED_REPEAT or CLAMP_TO_EDGE (glTF 2.0 §5.26). The host twin of level-0
//! sampling is src/scene/texture/sample.rs. Mirrored in src/gpu_types.rs.

// TextureRef.flags bits.
const TEXREF_TEXCOORD_1: u32 = 1u;
const TEXREF_SRGB: u32 = 2u;

// TextureHeader.flags: bits 0-1 page, 2-3 wrap S, 4-5 wrap T, bit 6 nearest magnification,
// bit 7 nearest minification, bit 8 the nearest mip level instead of a random one of the two
// nearest, bits 9-13 the last mip level (0: the image has no mip chain, or its sampler asks
// for none).
const WRAP_REPEAT: u32 = 0u;
const WRAP_MIRRORED_REPEAT: u32 = 1u;
const WRAP_CLAMP_TO_EDGE: u32 = 2u;
const TEXTURE_NEAREST: u32 = 64u;
const TEXTURE_MIN_NEAREST: u32 = 128u;
const TEXTURE_MIP_NEAREST: u32 = 256u;
const TEXTURE_LEVELS_SHIFT: u32 = 9u;
const TEXTURE_LEVELS_MASK: u32 = 31u;

// A texture footprint no ray has: every texture reads its base level.
const NO_FOOTPRINT: f32 = -1.0e30;

// Where and how a texture is read for one sample: a ray's footprint in the UV set's units
// (log2 of its width), and a uniform number in [0, 1) for choosing between two mip levels.
struct TextureFootprint {
    log2_width: f32,
    xi: f32,
}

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
    // Index of texel (0, 0) of the base level in its page; rows follow from the top of the
    // image, then the next level's texels.
    offset: u32,
    flags: u32,
}

// One mip level of a texture: its size and where its texel (0, 0) is.
struct TextureLevel {
    page: u32,
    offset: u32,
    width: u32,
    height: u32,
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

// One texel at integral coordinates inside the level, decoded; alpha is always linear.
fn texel_at(level: TextureLevel, x: f32, y: f32, srgb: bool) -> vec4f {
    let index = level.offset + u32(y) * level.width + u32(x);
    let c = unpack4x8unorm(texel_word(level.page, index));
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

// The mip level (0 = the base image) that a footprint of 2^lambda texels of the base level
// reads: the nearest, or one of the two around lambda with the probability that makes the
// mean the trilinear blend. Magnified (lambda <= 0) and chain-less textures read level 0.
fn mip_level(header: TextureHeader, lambda: f32, xi: f32) -> u32 {
    let last = (header.flags >> TEXTURE_LEVELS_SHIFT) & TEXTURE_LEVELS_MASK;
    let rounding = select(xi, 0.5, (header.flags & TEXTURE_MIP_NEAREST) != 0u);
    let pick = floor(lambda + rounding);
    // NaN (a degenerate triangle) fails the comparison and reads level 0 too.
    return select(0u, u32(min(pick, f32(last))), pick > 0.0);
}

// Level `level` of the texture: levels are stored from the base one down, each half the one
// before (rounded up), as src/lower/textures/mip_chain.rs builds them.
fn texture_level(header: TextureHeader, level: u32) -> TextureLevel {
    var l = TextureLevel(header.flags & 3u, header.offset, header.width, header.height);
    for (var i = 0u; i < level; i++) {
        l.offset += l.width * l.height;
        l.width = (l.width + 1u) / 2u;
        l.height = (l.height + 1u) / 2u;
    }
    return l;
}

// The texture `reference` names, filtered at the texture coordinates `uv` of the UV set the
// reference selects (before its transform), for a ray of footprint `footprint` in that set.
fn texture_sample(reference: TextureRef, uv: vec2f, footprint: TextureFootprint) -> vec4f {
    let header = texture_headers[reference.texture];
    let h3 = vec3f(uv, 1.0);
    var st = vec2f(dot(reference.transform_u, h3), dot(reference.transform_v, h3));
    // NaN fails the comparison too: such UVs read near texel (0, 0) rather than fail.
    st = select(vec2f(0.0), st, abs(st) < vec2f(1.0e30));
    let wrap_s = (header.flags >> 2u) & 3u;
    let wrap_t = (header.flags >> 4u) & 3u;
    let srgb = (reference.flags & TEXREF_SRGB) != 0u;
    // The footprint in base-level texels: the UV footprint scaled by the texture transform
    // (its area scale is the determinant) and by the image's size (the geometric mean of its
    // sides, as for a square footprint).
    let det = abs(reference.transform_u.x * reference.transform_v.y
        - reference.transform_u.y * reference.transform_v.x);
    let lambda = footprint.log2_width
        + 0.5 * log2(f32(header.width) * f32(header.height) * det);
    let level = texture_level(header, mip_level(header, lambda, footprint.xi));
    let size = vec2f(f32(level.width), f32(level.height));
    let nearest_bit = select(TEXTURE_NEAREST, TEXTURE_MIN_NEAREST, lambda > 0.0);
    if (header.flags & nearest_bit) != 0u {
        let x = wrap_texel(floor(st.x * size.x), size.x, wrap_s);
        let y = wrap_texel(floor(st.y * size.y), size.y, wrap_t);
        return texel_at(level, x, y, srgb);
    }
    // Bilinear between the four texel centres around st (centres at half-integers).
    let f = st * size - vec2f(0.5);
    let f0 = floor(f);
    let t = f - f0;
    let x0 = wrap_texel(f0.x, size.x, wrap_s);
    let x1 = wrap_texel(f0.x + 1.0, size.x, wrap_s);
    let y0 = wrap_texel(f0.y, size.y, wrap_t);
    let y1 = wrap_texel(f0.y + 1.0, size.y, wrap_t);
    let a = texel_at(level, x0, y0, srgb);
    let b = texel_at(level, x1, y0, srgb);
    let c = texel_at(level, x0, y1, srgb);
    let d = texel_at(level, x1, y1, srgb);
    let top = a + (b - a) * t.x;
    let bottom = c + (d - c) * t.x;
    return top + (bottom - top) * t.y;
}
