//! The environment map as the kernels sample it: a piecewise-constant distribution over the
//! texel cells of shaders/lib/environment.wgsl (a marginal CDF over rows and a conditional
//! CDF per row). Each cell's weight is the exact average of the bilinearly filtered
//! luminance over the cell times sin(theta) at its centre, so the distribution follows
//! radiance per solid angle and is positive wherever the filtered map is.

use crate::scene::EnvironmentMap;

/// The map and its sampling tables, as the kernels read them.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvironmentArrays {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<[f32; 4]>,
    /// Marginal CDF over rows (height + 1 entries), then each row's conditional CDF over
    /// columns (width + 1 entries each).
    pub cdf: Vec<f32>,
    /// The integral of the filtered luminance over the sphere (for the light's power).
    pub luminance_integral: f64,
}

/// Weights of the texel centres at -1, 0, +1 in the average of a tent (bilinear)
/// interpolant over one cell: the integral of the hat functions over [-1/2, 1/2].
const CELL_AVERAGE: [f64; 3] = [1.0 / 8.0, 6.0 / 8.0, 1.0 / 8.0];

/// A CDF of `weights` (n + 1 entries from 0 to exactly 1); uniform when they sum to zero.
fn cdf_of(weights: &[f64]) -> (Vec<f32>, f64) {
    let total: f64 = weights.iter().sum();
    let n = weights.len();
    let mut out = Vec::with_capacity(n + 1);
    let mut running = 0.0;
    out.push(0.0);
    for (i, w) in weights.iter().enumerate() {
        running += w;
        let value = if total > 0.0 {
            running / total
        } else {
            (i + 1) as f64 / n as f64
        };
        out.push(value as f32);
    }
    out[n] = 1.0;
    (out, total)
}

impl EnvironmentArrays {
    pub fn new(map: &EnvironmentMap) -> EnvironmentArrays {
        let (w, h) = (map.width as usize, map.height as usize);
        let luminance: Vec<f64> = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| map.luminance(x as u32, y as u32))
            .collect();
        // The average of the bilinear interpolant over each cell; columns wrap, rows clamp.
        let at = |x: isize, y: isize| {
            let xw = x.rem_euclid(w as isize) as usize;
            let yc = y.clamp(0, h as isize - 1) as usize;
            luminance[xw + yc * w]
        };
        let mut rows = Vec::with_capacity(h);
        let mut conditional = Vec::with_capacity(h * (w + 1));
        for y in 0..h {
            let sin_theta = (std::f64::consts::PI * (y as f64 + 0.5) / h as f64).sin();
            let weights: Vec<f64> = (0..w)
                .map(|x| {
                    let mut average = 0.0;
                    for (dy, ky) in CELL_AVERAGE.iter().enumerate() {
                        for (dx, kx) in CELL_AVERAGE.iter().enumerate() {
                            average += ky
                                * kx
                                * at(x as isize + dx as isize - 1, y as isize + dy as isize - 1);
                        }
                    }
                    average * sin_theta
                })
                .collect();
            let (cdf, total) = cdf_of(&weights);
            conditional.extend(cdf);
            rows.push(total);
        }
        let (mut cdf, total) = cdf_of(&rows);
        cdf.extend(conditional);
        // Each cell spans (2 pi / w) (pi / h) sin(theta) steradians.
        let cell = 2.0 * std::f64::consts::PI * std::f64::consts::PI / (w * h) as f64;
        EnvironmentArrays {
            width: map.width,
            height: map.height,
            texels: map.texels.clone(),
            cdf,
            luminance_integral: total * cell,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(width: u32, height: u32, f: impl Fn(u32, u32) -> f32) -> EnvironmentMap {
        EnvironmentMap::gray(width, height, f)
    }

    #[test]
    fn a_uniform_map_integrates_to_four_pi_times_its_radiance() {
        let arrays = EnvironmentArrays::new(&map(64, 32, |_, _| 2.0));
        // The midpoint rule in theta is exact to O(1/h^2) for sin.
        let expected = 4.0 * std::f64::consts::PI * 2.0;
        assert!((arrays.luminance_integral - expected).abs() < 1e-3 * expected);
        assert_eq!(arrays.cdf.len(), 33 + 32 * 65);
        assert_eq!(arrays.cdf[0], 0.0);
        assert_eq!(arrays.cdf[32], 1.0);
    }

    #[test]
    fn every_cell_next_to_a_lit_texel_can_be_sampled() {
        // One lit texel: the bilinear map is positive over its 3x3 cells, and only there.
        let m = map(16, 8, |x, y| if (x, y) == (0, 3) { 5.0 } else { 0.0 });
        let a = EnvironmentArrays::new(&m);
        let probability = |x: usize, y: usize| {
            let row = f64::from(a.cdf[y + 1] - a.cdf[y]);
            let base = 9 + y * 17;
            row * f64::from(a.cdf[base + x + 1] - a.cdf[base + x])
        };
        for y in 0..8 {
            for x in 0..16 {
                let near = (2..=4).contains(&y) && [15, 0, 1].contains(&x);
                assert_eq!(probability(x, y) > 0.0, near, "cell ({x}, {y})");
            }
        }
        let total: f64 = (0..8)
            .flat_map(|y| (0..16).map(move |x| (x, y)))
            .map(|(x, y)| probability(x, y))
            .sum();
        assert!((total - 1.0).abs() < 1e-6);
    }

    #[test]
    fn a_black_map_has_uniform_tables_and_no_power() {
        let a = EnvironmentArrays::new(&map(4, 2, |_, _| 0.0));
        assert_eq!(a.luminance_integral, 0.0);
        assert_eq!(&a.cdf[..3], &[0.0, 0.5, 1.0]);
    }
}
