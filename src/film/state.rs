//! The accumulation state on the host: per-pixel sums of radiance, sample counts, second
//! moments and AOVs, as read back from the device (for snapshots, checkpoints and the final
//! image), and the noise estimate and adaptive-sampling mask computed from them.

use crate::output::{Image, Layer};

/// Added to the squared mean in relative errors, so black pixels do not dominate. The same
/// epsilon as the relative MSE that pbrt and Mitsuba report.
pub const REL_EPSILON: f64 = 1e-2;

/// Side of the square tiles adaptive sampling retires together.
pub const TILE: usize = 8;

/// Samples a tile takes before adaptive sampling may retire it.
pub const MIN_ADAPTIVE_SPP: u32 = 64;

/// Per-pixel sums of the first-hit AOVs.
#[derive(Clone, Debug, PartialEq)]
pub struct AovSums {
    /// rgb: albedo sum; a: depth sum.
    pub albedo_depth: Vec<[f32; 4]>,
    /// xyz: shading normal sum.
    pub normal: Vec<[f32; 4]>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct FilmState {
    pub width: u32,
    pub height: u32,
    /// Sample passes done: every active pixel has samples [start, start + samples_done).
    pub samples_done: u32,
    /// rgb: sum of radiance; a: number of samples.
    pub film: Vec<[f32; 4]>,
    /// rgb: sum of squared radiance.
    pub moments: Vec<[f32; 4]>,
    /// With AOVs: their per-pixel sums.
    pub aovs: Option<AovSums>,
    /// With adaptive sampling: 1 where a pixel still takes samples.
    pub active: Option<Vec<u32>>,
}

impl FilmState {
    pub fn new(width: u32, height: u32, aovs: bool, adaptive: bool) -> FilmState {
        let n = width as usize * height as usize;
        FilmState {
            width,
            height,
            samples_done: 0,
            film: vec![[0.0; 4]; n],
            moments: vec![[0.0; 4]; n],
            aovs: aovs.then(|| AovSums {
                albedo_depth: vec![[0.0; 4]; n],
                normal: vec![[0.0; 4]; n],
            }),
            active: adaptive.then(|| vec![1; n]),
        }
    }

    /// The average radiance per pixel (alpha 1).
    pub fn image(&self) -> Image {
        Image {
            width: self.width,
            height: self.height,
            pixels: self
                .film
                .iter()
                .map(|p| {
                    let n = p[3].max(1.0);
                    [p[0] / n, p[1] / n, p[2] / n, 1.0]
                })
                .collect(),
        }
    }

    /// The squared relative standard error of pixel `i`'s mean, averaged over rgb:
    /// Var(mean) / (mean^2 + eps), from the sample variance of its samples.
    fn pixel_rel_variance(&self, i: usize) -> Option<f64> {
        let [s0, s1, s2, n] = self.film[i];
        let n = f64::from(n);
        if n < 2.0 {
            return None;
        }
        let q = self.moments[i];
        let mut sum = 0.0;
        for (s, q) in [s0, s1, s2].iter().zip(q) {
            let (s, q) = (f64::from(*s), f64::from(q));
            let mean = s / n;
            let sample_variance = ((q - s * mean) / (n - 1.0)).max(0.0);
            sum += sample_variance / n / (mean * mean + REL_EPSILON);
        }
        Some(sum / 3.0)
    }

    /// The estimated relative RMS error of the image: sqrt of the mean over pixels and
    /// channels of Var(mean) / (mean^2 + 0.01). The relative MSE of the image against the
    /// converged one is expected to be this squared. `None` before two samples.
    pub fn noise(&self) -> Option<f64> {
        let mut sum = 0.0;
        for i in 0..self.film.len() {
            sum += self.pixel_rel_variance(i)?;
        }
        Some((sum / self.film.len().max(1) as f64).sqrt())
    }

    /// Retires the 8x8 tiles whose relative error (over the tile's pixels) is below
    /// `target`, once they have `MIN_ADAPTIVE_SPP` samples; returns how many pixels remain.
    /// A single pixel's variance estimate is too unreliable to stop on: a pixel whose rare
    /// bright paths have not shown up yet looks converged. Pooling a tile's pixels (as in
    /// Dammertz et al. 2010, "A Hierarchical Automatic Stopping Condition for Monte Carlo
    /// Global Illumination") keeps that bias small.
    pub fn update_active(&mut self, target: f64) -> usize {
        let (w, h) = (self.width as usize, self.height as usize);
        let mut retire = Vec::new();
        for ty in (0..h).step_by(TILE) {
            for tx in (0..w).step_by(TILE) {
                let pixels: Vec<usize> = (ty..(ty + TILE).min(h))
                    .flat_map(|y| (tx..(tx + TILE).min(w)).map(move |x| y * w + x))
                    .collect();
                let converged = pixels
                    .iter()
                    .all(|&i| self.film[i][3] >= MIN_ADAPTIVE_SPP as f32)
                    && pixels
                        .iter()
                        .map(|&i| self.pixel_rel_variance(i))
                        .sum::<Option<f64>>()
                        .is_some_and(|v| (v / pixels.len() as f64).sqrt() < target);
                if converged {
                    retire.extend(pixels);
                }
            }
        }
        let Some(active) = &mut self.active else {
            return self.film.len();
        };
        for i in retire {
            active[i] = 0;
        }
        active.iter().filter(|a| **a != 0).count()
    }

    /// EXR layers: the main RGBA, the requested AOVs, and per-pixel sample counts when
    /// adaptive sampling made them differ.
    pub fn layers(&self, aovs: &[Aov]) -> Vec<Layer> {
        let image = self.image();
        let channel =
            |f: &dyn Fn(usize) -> f32| -> Vec<f32> { (0..self.film.len()).map(f).collect() };
        let mut layers = vec![Layer {
            name: String::new(),
            channels: ["R", "G", "B", "A"]
                .iter()
                .enumerate()
                .map(|(c, name)| (name.to_string(), channel(&|i| image.pixels[i][c])))
                .collect(),
        }];
        if let Some(AovSums {
            albedo_depth,
            normal,
        }) = &self.aovs
        {
            let avg = |v: f32, i: usize| v / self.film[i][3].max(1.0);
            for aov in aovs {
                let (name, names, source, range): (
                    &str,
                    &[&str],
                    &Vec<[f32; 4]>,
                    std::ops::Range<usize>,
                ) = match aov {
                    Aov::Albedo => ("albedo", &["R", "G", "B"], albedo_depth, 0..3),
                    Aov::Normal => ("normal", &["X", "Y", "Z"], normal, 0..3),
                    Aov::Depth => ("depth", &["Z"], albedo_depth, 3..4),
                };
                layers.push(Layer {
                    name: name.into(),
                    channels: names
                        .iter()
                        .zip(range)
                        .map(|(n, c)| (n.to_string(), channel(&|i| avg(source[i][c], i))))
                        .collect(),
                });
            }
        }
        if self.active.is_some() {
            layers.push(Layer {
                name: "samples".into(),
                channels: vec![("Y".into(), channel(&|i| self.film[i][3]))],
            });
        }
        layers
    }
}

/// An arbitrary output variable: a first-hit property averaged over the pixel's samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Aov {
    /// Base colour of the first surface hit (0 where the camera ray escapes).
    Albedo,
    /// World-space shading normal at the first hit, turned toward the camera (0 on escape).
    Normal,
    /// Distance from the camera to the first hit along the ray (0 on escape).
    Depth,
}

impl std::str::FromStr for Aov {
    type Err = String;
    fn from_str(s: &str) -> Result<Aov, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "albedo" => Ok(Aov::Albedo),
            "normal" => Ok(Aov::Normal),
            "depth" => Ok(Aov::Depth),
            other => Err(format!(
                "unknown AOV {other:?}; the AOVs are albedo, normal, depth"
            )),
        }
    }
}

impl std::fmt::Display for Aov {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Aov::Albedo => "albedo",
            Aov::Normal => "normal",
            Aov::Depth => "depth",
        })
    }
}

/// Sample counts (from the range start) at which the noise is estimated and the adaptive
/// mask updated: 16, then about 25% more each time. They depend only on the count, so a
/// resumed or differently batched render makes the same decisions at the same points.
pub fn next_milestone(done: u32) -> u32 {
    let mut m: u32 = 16;
    while m <= done {
        m = m.saturating_add((m / 4).max(1));
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn milestones_grow_by_a_quarter() {
        assert_eq!(next_milestone(0), 16);
        assert_eq!(next_milestone(15), 16);
        assert_eq!(next_milestone(16), 20);
        assert_eq!(next_milestone(20), 25);
        assert_eq!(next_milestone(1000), 1035);
    }

    #[test]
    fn noise_of_constant_samples_is_zero_and_of_spread_samples_matches_the_formula() {
        let mut state = FilmState::new(1, 1, false, false);
        state.film[0] = [4.0, 4.0, 4.0, 4.0];
        state.moments[0] = [4.0, 4.0, 4.0, 0.0];
        assert_eq!(state.noise(), Some(0.0));
        // Samples 0 and 2: mean 1, sample variance 2, Var(mean) = 1; relative: 1 / (1 + 0.01).
        state.film[0] = [2.0, 2.0, 2.0, 2.0];
        state.moments[0] = [4.0, 4.0, 4.0, 0.0];
        let expect = (1.0f64 / 1.01).sqrt();
        assert!((state.noise().unwrap() - expect).abs() < 1e-12);
    }

    #[test]
    fn converged_tiles_are_retired() {
        // Two 8x8 tiles side by side: the left constant, the right noisy (samples 0 and 2).
        let mut state = FilmState::new(16, 8, false, true);
        let n = MIN_ADAPTIVE_SPP as f32;
        for y in 0..8 {
            for x in 0..16 {
                let i = y * 16 + x;
                state.film[i] = [n, n, n, n];
                state.moments[i] = if x < 8 {
                    [n, n, n, 0.0]
                } else {
                    [2.0 * n, 2.0 * n, 2.0 * n, 0.0]
                };
            }
        }
        assert_eq!(state.update_active(0.05), 64);
        let active = state.active.as_ref().unwrap();
        assert!(active[..8].iter().all(|a| *a == 0) && active[8..16].iter().all(|a| *a == 1));
        // Too few samples: nothing retires.
        let mut young = FilmState::new(8, 8, false, true);
        young
            .film
            .iter_mut()
            .for_each(|p| *p = [4.0, 4.0, 4.0, 4.0]);
        young
            .moments
            .iter_mut()
            .for_each(|p| *p = [4.0, 4.0, 4.0, 0.0]);
        assert_eq!(young.update_active(0.05), 64);
    }
}
