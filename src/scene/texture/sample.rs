//! The host twin of `texture_sample` in shaders/lib/textures.wgsl, in the same f32 arithmetic:
//! wrap modes, nearest and bilinear filtering, sRGB decoding per texel before filtering.

use glam::Vec4;

use super::{srgb_to_linear_table, Filter, Sampler, TextureImage, Wrap};

/// Wraps the integral texel coordinate `i` into [0, n) (glTF 2.0 §5.26: the GL wrap modes).
fn wrap(i: f32, n: f32, mode: Wrap) -> f32 {
    let r = match mode {
        Wrap::ClampToEdge => i,
        Wrap::Repeat => i - n * (i / n).floor(),
        Wrap::MirroredRepeat => {
            let period = 2.0 * n;
            let r = i - period * (i / period).floor();
            if r >= n {
                period - 1.0 - r
            } else {
                r
            }
        }
    };
    // Rounding at huge coordinates must still land inside the image.
    r.clamp(0.0, n - 1.0)
}

fn texel(image: &TextureImage, x: f32, y: f32, srgb: bool) -> Vec4 {
    let index = y as usize * image.width as usize + x as usize;
    let [r, g, b, a] = image.texels.get(index).copied().unwrap_or(0).to_le_bytes();
    let decode = |c: u8| {
        if srgb {
            srgb_to_linear_table()[usize::from(c)]
        } else {
            f32::from(c) / 255.0
        }
    };
    // Alpha is linear even in sRGB images.
    Vec4::new(decode(r), decode(g), decode(b), f32::from(a) / 255.0)
}

/// The filtered RGBA of `image` at `uv` (already transformed), linear when `srgb` decodes.
/// Non-finite or huge UVs read texel (0, 0)'s neighbourhood rather than fail.
pub fn sample(image: &TextureImage, sampler: &Sampler, uv: [f32; 2], srgb: bool) -> Vec4 {
    let sane = |c: f32| if c.abs() < 1.0e30 { c } else { 0.0 };
    let (u, v) = (sane(uv[0]), sane(uv[1]));
    let (w, h) = (image.width as f32, image.height as f32);
    match sampler.filter {
        Filter::Nearest => {
            let x = wrap((u * w).floor(), w, sampler.wrap_s);
            let y = wrap((v * h).floor(), h, sampler.wrap_t);
            texel(image, x, y, srgb)
        }
        Filter::Linear => {
            // Texel centres sit at half-integers.
            let fx = u * w - 0.5;
            let fy = v * h - 0.5;
            let (x0, y0) = (fx.floor(), fy.floor());
            let (tx, ty) = (fx - x0, fy - y0);
            let xs = [
                wrap(x0, w, sampler.wrap_s),
                wrap(x0 + 1.0, w, sampler.wrap_s),
            ];
            let ys = [
                wrap(y0, h, sampler.wrap_t),
                wrap(y0 + 1.0, h, sampler.wrap_t),
            ];
            let top = texel(image, xs[0], ys[0], srgb).lerp(texel(image, xs[1], ys[0], srgb), tx);
            let bottom =
                texel(image, xs[0], ys[1], srgb).lerp(texel(image, xs[1], ys[1], srgb), tx);
            top.lerp(bottom, ty)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 2x2 image: red, green / blue, white, fully opaque.
    fn image() -> TextureImage {
        TextureImage {
            name: "test".into(),
            width: 2,
            height: 2,
            texels: vec![0xff00_00ff, 0xff00_ff00, 0xffff_0000, 0xffff_ffff],
        }
    }

    fn nearest(wrap: Wrap) -> Sampler {
        Sampler {
            wrap_s: wrap,
            wrap_t: wrap,
            filter: Filter::Nearest,
            ..Sampler::default()
        }
    }

    #[test]
    fn wrap_modes_follow_the_gl_definitions() {
        // Texel columns for x = -3..=4 in a 2-wide image.
        let xs: Vec<f32> = (-3..=4).map(|i| i as f32).collect();
        let of = |mode| -> Vec<f32> { xs.iter().map(|&x| wrap(x, 2.0, mode)).collect() };
        assert_eq!(of(Wrap::Repeat), [1., 0., 1., 0., 1., 0., 1., 0.]);
        assert_eq!(of(Wrap::ClampToEdge), [0., 0., 0., 0., 1., 1., 1., 1.]);
        // Mirrored (GL 4.6 table 8.20, (n - 1) - mirror((i mod 2n) - n)): the image, then
        // its mirror image, edge texels repeated at each reflection: ... 1 1 0 | 0 1 | 1 0 ...
        assert_eq!(of(Wrap::MirroredRepeat), [1., 1., 0., 0., 1., 1., 0., 0.]);
    }

    #[test]
    fn nearest_and_bilinear_values() {
        let img = image();
        let red = Vec4::new(1.0, 0.0, 0.0, 1.0);
        assert_eq!(
            sample(&img, &nearest(Wrap::Repeat), [0.25, 0.25], false),
            red
        );
        assert_eq!(
            sample(&img, &nearest(Wrap::Repeat), [1.25, -0.75], false),
            red
        );
        // The centre of the image averages all four texels.
        let linear = Sampler {
            filter: Filter::Linear,
            ..nearest(Wrap::ClampToEdge)
        };
        let centre = sample(&img, &linear, [0.5, 0.5], false);
        assert!((centre - Vec4::new(0.5, 0.5, 0.5, 1.0)).abs().max_element() < 1e-6);
        // At a texel centre bilinear filtering returns the texel.
        assert_eq!(
            sample(&img, &linear, [0.75, 0.25], false),
            Vec4::new(0.0, 1.0, 0.0, 1.0)
        );
        // Clamped at the edge: only the edge texels contribute.
        assert_eq!(sample(&img, &linear, [0.0, 0.25], false), red);
        // Non-finite UVs do not fail.
        assert!(sample(&img, &linear, [f32::NAN, f32::INFINITY], true).is_finite());
    }
}
