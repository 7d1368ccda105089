//! glTF animations evaluated at one time (glTF 2.0 §3.11 and its Appendix C): the node
//! translations, rotations, scales and morph weights that one animation sets at time `t`,
//! which the loader applies before it places meshes (so the BVH is built over the pose).
//!
//! Interpolation follows the specification: STEP holds a key's value, LINEAR interpolates
//! linearly (rotations by spherical linear interpolation along the shorter arc), CUBICSPLINE
//! is the cubic Hermite spline through the keys with the stored in- and out-tangents scaled
//! by the key interval (rotations renormalised). Before the first key and after the last the
//! end values hold.

use std::collections::HashMap;

use glam::{Quat, Vec3};
use gltf::json;
use gltf::json::animation::{Interpolation, Property};
use gltf::json::validation::Checked;

use super::accessor::{AccessorReader, Role};

/// One animation of the file, for `bounce info`.
#[derive(Clone, Debug, PartialEq)]
pub struct AnimationSummary {
    pub name: String,
    /// The time of its last key, in seconds (its first is at 0 or later).
    pub end: f32,
}

/// Which animation is posed, and when.
#[derive(Clone, Debug, PartialEq)]
pub struct AnimationChoice {
    /// By name or index; `None` picks the first.
    pub animation: Option<String>,
    /// Seconds on the animation's timeline.
    pub time: f32,
}

/// What an animation sets at one time, per node index; nodes it does not target keep
/// their own TRS and weights.
#[derive(Clone, Debug, Default)]
pub(crate) struct Pose {
    pub translation: HashMap<usize, Vec3>,
    pub rotation: HashMap<usize, Quat>,
    pub scale: HashMap<usize, Vec3>,
    pub weights: HashMap<usize, Vec<f32>>,
}

impl Pose {
    /// Whether the pose sets any of node `index`'s translation, rotation or scale.
    pub fn moves(&self, index: usize) -> bool {
        self.translation.contains_key(&index)
            || self.rotation.contains_key(&index)
            || self.scale.contains_key(&index)
    }
}

/// The animation's display name: its own, else "animation N".
fn display_name(index: usize, animation: &json::Animation) -> String {
    animation
        .name
        .clone()
        .unwrap_or_else(|| format!("animation {index}"))
}

/// The animations of `root`, each with the time of its last key (read from the input
/// accessors' declared `max`, which glTF requires; 0 where it is absent).
pub(crate) fn summaries(root: &json::Root) -> Vec<AnimationSummary> {
    root.animations
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let end = a
                .samplers
                .iter()
                .filter_map(|s| root.accessors.get(s.input.value()))
                .filter_map(|acc| acc.max.as_ref()?.as_array()?.first()?.as_f64())
                .fold(0.0f64, f64::max) as f32;
            AnimationSummary {
                name: display_name(i, a),
                end,
            }
        })
        .collect()
}

/// The index of the animation `choice` names (a name, else an index), or an error listing them.
pub(crate) fn find(animations: &[AnimationSummary], choice: Option<&str>) -> Result<usize, String> {
    let names: Vec<String> = animations.iter().map(|s| s.name.clone()).collect();
    if names.is_empty() {
        return Err("the file has no animations to pose".into());
    }
    let Some(choice) = choice else {
        return Ok(0);
    };
    super::named_or_numbered(&names, choice).ok_or_else(|| {
        let listed: Vec<String> = names
            .iter()
            .enumerate()
            .map(|(i, n)| format!("{i} {n:?}"))
            .collect();
        format!("has no animation {choice:?}; it has: {}", listed.join(", "))
    })
}

/// The pose animation `index` of `root` sets at `time` seconds. Errors name the channel.
pub(crate) fn evaluate(
    root: &json::Root,
    reader: &AccessorReader<'_>,
    index: usize,
    time: f32,
) -> Result<Pose, String> {
    let animation = root
        .animations
        .get(index)
        .ok_or_else(|| format!("animation {index} does not exist"))?;
    if !time.is_finite() {
        return Err(format!("cannot be posed at t = {time}"));
    }
    let mut pose = Pose::default();
    for (c, channel) in animation.channels.iter().enumerate() {
        let object = format!("channel {c}");
        let fail = |cause: String| format!("{object}: {cause}");
        let sampler = animation
            .samplers
            .get(channel.sampler.value())
            .ok_or_else(|| {
                fail(format!(
                    "sampler {} does not exist",
                    channel.sampler.value()
                ))
            })?;
        let node = channel.target.node.value();
        let Some(target) = root.nodes.get(node) else {
            return Err(fail(format!("targets node {node}, which does not exist")));
        };
        let Checked::Valid(path) = &channel.target.path else {
            return Err(fail("has an invalid target path".into()));
        };
        let Checked::Valid(mode) = sampler.interpolation else {
            return Err(fail("has an invalid interpolation".into()));
        };
        let times = reader
            .scalars(sampler.input.value(), Role::AnimationInput)
            .map_err(|e| fail(e.to_string()))?;
        check_times(&times).map_err(fail)?;
        let output = sampler.output.value();
        let (role, width) = match path {
            Property::Translation | Property::Scale => (Role::AnimationVec3, 3),
            Property::Rotation => (Role::AnimationRotation, 4),
            Property::MorphTargetWeights => (Role::AnimationWeights, target_count(root, target)),
        };
        if width == 0 {
            return Err(fail(format!(
                "animates the morph weights of node {node}, whose mesh has no morph targets"
            )));
        }
        let values = read_flat(reader, output, role, width).map_err(fail)?;
        let keys_per_time = if mode == Interpolation::CubicSpline {
            3
        } else {
            1
        };
        let expected = times.len() * keys_per_time * width;
        if values.len() != expected {
            return Err(fail(format!(
                "output accessor {output} has {} values; {} keys of {width} {} need {expected}",
                values.len(),
                times.len(),
                if keys_per_time == 3 {
                    "(with in- and out-tangents)"
                } else {
                    "components"
                }
            )));
        }
        let track = Track {
            times: &times,
            values: &values,
            width,
            mode,
        };
        match path {
            Property::Translation => {
                pose.translation.insert(node, vec3(&track.at(time, false)));
            }
            Property::Scale => {
                pose.scale.insert(node, vec3(&track.at(time, false)));
            }
            Property::Rotation => {
                let q = quat(&track.at(time, true));
                if !(q.is_finite() && q.length() > 0.0) {
                    return Err(fail(format!("gives the rotation {q} at t = {time}")));
                }
                pose.rotation.insert(node, q.normalize());
            }
            Property::MorphTargetWeights => {
                pose.weights.insert(node, track.at(time, false));
            }
        }
    }
    Ok(pose)
}

/// The number of morph targets of `node`'s mesh (every primitive has as many).
fn target_count(root: &json::Root, node: &json::Node) -> usize {
    node.mesh
        .and_then(|m| root.meshes.get(m.value()))
        .and_then(|m| m.primitives.first())
        .and_then(|p| p.targets.as_ref())
        .map_or(0, Vec::len)
}

/// glTF 2.0 §3.11: key times are finite and strictly increasing.
fn check_times(times: &[f32]) -> Result<(), String> {
    if let Some(i) = times.iter().position(|t| !t.is_finite()) {
        return Err(format!("key time {i} is not finite"));
    }
    if let Some(i) = times.windows(2).position(|w| w[1] <= w[0]) {
        return Err(format!(
            "key times are not strictly increasing at key {} ({} then {})",
            i + 1,
            times[i],
            times[i + 1]
        ));
    }
    Ok(())
}

/// The output accessor's values, flattened, `width` per key.
fn read_flat(
    reader: &AccessorReader<'_>,
    output: usize,
    role: Role,
    width: usize,
) -> Result<Vec<f32>, String> {
    let values: Vec<f32> = match role {
        Role::AnimationVec3 => reader
            .vec3(output, role)
            .map(|v| v.iter().flat_map(|x| x.to_array()).collect()),
        Role::AnimationRotation => reader
            .vec4(output, role)
            .map(|v| v.iter().flat_map(|x| x.to_array()).collect()),
        _ => reader.scalars(output, role),
    }
    .map_err(|e| e.to_string())?;
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(format!(
            "output accessor {output} value {} is not finite",
            i / width
        ));
    }
    Ok(values)
}

fn vec3(v: &[f32]) -> Vec3 {
    match *v {
        [x, y, z, ..] => Vec3::new(x, y, z),
        _ => Vec3::ZERO,
    }
}

fn quat(v: &[f32]) -> Quat {
    match *v {
        [x, y, z, w, ..] => Quat::from_xyzw(x, y, z, w),
        _ => Quat::IDENTITY,
    }
}

/// One sampler's keys: `times` strictly increasing, `values` `width` floats per key (three
/// such groups per key for CUBICSPLINE: in-tangent, value, out-tangent).
struct Track<'a> {
    times: &'a [f32],
    values: &'a [f32],
    width: usize,
    mode: Interpolation,
}

impl Track<'_> {
    /// Group `g` of the flattened values.
    fn group(&self, g: usize) -> &[f32] {
        &self.values[g * self.width..(g + 1) * self.width]
    }

    /// The value of key `k` (the middle group of a cubic key).
    fn value(&self, k: usize) -> &[f32] {
        match self.mode {
            Interpolation::CubicSpline => self.group(3 * k + 1),
            _ => self.group(k),
        }
    }

    /// The track at time `t`; `rotation` interpolates unit quaternions.
    fn at(&self, t: f32, rotation: bool) -> Vec<f32> {
        let last = self.times.len() - 1;
        // Before the first key and after the last, the end values hold.
        if t <= self.times[0] || last == 0 {
            return self.value(0).to_vec();
        }
        if t >= self.times[last] {
            return self.value(last).to_vec();
        }
        // The interval [t_k, t_k+1) holding t.
        let k = self.times.partition_point(|&key| key <= t) - 1;
        let (t0, t1) = (self.times[k], self.times[k + 1]);
        let dt = t1 - t0;
        let s = (t - t0) / dt;
        match self.mode {
            Interpolation::Step => self.value(k).to_vec(),
            Interpolation::Linear if rotation => {
                // Keys decoded from normalised integers are only nearly unit; slerp wants unit.
                let (a, b) = (
                    quat(self.value(k)).normalize(),
                    quat(self.value(k + 1)).normalize(),
                );
                a.slerp(b, s).to_array().to_vec()
            }
            Interpolation::Linear => self
                .value(k)
                .iter()
                .zip(self.value(k + 1))
                .map(|(a, b)| a + (b - a) * s)
                .collect(),
            Interpolation::CubicSpline => {
                let (s2, s3) = (s * s, s * s * s);
                let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
                let h10 = dt * (s3 - 2.0 * s2 + s);
                let h01 = -2.0 * s3 + 3.0 * s2;
                let h11 = dt * (s3 - s2);
                let v0 = self.group(3 * k + 1);
                let out0 = self.group(3 * k + 2);
                let v1 = self.group(3 * (k + 1) + 1);
                let in1 = self.group(3 * (k + 1));
                let mut out: Vec<f32> = (0..self.width)
                    .map(|i| h00 * v0[i] + h10 * out0[i] + h01 * v1[i] + h11 * in1[i])
                    .collect();
                if rotation {
                    let q = quat(&out).normalize();
                    out = q.to_array().to_vec();
                }
                out
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track<'a>(
        times: &'a [f32],
        values: &'a [f32],
        width: usize,
        mode: Interpolation,
    ) -> Track<'a> {
        Track {
            times,
            values,
            width,
            mode,
        }
    }

    #[test]
    fn step_and_linear_follow_the_keys_and_clamp_outside_them() {
        let times = [1.0, 2.0, 4.0];
        let values = [0.0, 10.0, 30.0];
        let step = track(&times, &values, 1, Interpolation::Step);
        let linear = track(&times, &values, 1, Interpolation::Linear);
        assert_eq!(step.at(1.5, false), [0.0]);
        assert_eq!(step.at(2.0, false), [10.0]);
        assert_eq!(step.at(3.9, false), [10.0]);
        assert_eq!(linear.at(1.5, false), [5.0]);
        assert_eq!(linear.at(3.0, false), [20.0]);
        for t in [-1.0, 0.0, 1.0] {
            assert_eq!(linear.at(t, false), [0.0]);
        }
        for t in [4.0, 100.0] {
            assert_eq!(linear.at(t, false), [30.0]);
        }
    }

    #[test]
    fn linear_rotations_are_slerped_along_the_shorter_arc() {
        let times = [0.0, 1.0];
        let a = Quat::IDENTITY;
        // 90 degrees about z, stored with the opposite sign (the same rotation).
        let b = -Quat::from_rotation_z(std::f32::consts::FRAC_PI_2);
        let values: Vec<f32> = a.to_array().into_iter().chain(b.to_array()).collect();
        let rotation = track(&times, &values, 4, Interpolation::Linear);
        let half = quat(&rotation.at(0.5, true));
        let expected = Quat::from_rotation_z(std::f32::consts::FRAC_PI_4);
        assert!(
            half.dot(expected).abs() > 1.0 - 1e-6,
            "{half} vs {expected}"
        );
        // Constant angular speed: a third of the way is 30 degrees.
        let third = quat(&rotation.at(1.0 / 3.0, true));
        let angle = 2.0 * third.w.abs().acos();
        assert!((angle - std::f32::consts::PI / 6.0).abs() < 1e-5, "{angle}");
    }

    #[test]
    fn cubic_splines_match_the_hermite_closed_form() {
        // Keys (t, v, in, out): (0, 1, _, 2) and (2, 5, -1, _). With dt = 2 and s = t / 2,
        // p(s) = h00 * 1 + h10 * 2 * 2 + h01 * 5 + h11 * 2 * -1.
        let times = [0.0, 2.0];
        let values = [9.0, 1.0, 2.0, -1.0, 5.0, 9.0];
        let cubic = track(&times, &values, 1, Interpolation::CubicSpline);
        for t in [0.25f32, 0.5, 1.0, 1.5, 1.9] {
            let s = t / 2.0;
            let h00 = 2.0 * s.powi(3) - 3.0 * s * s + 1.0;
            let h10 = s.powi(3) - 2.0 * s * s + s;
            let h01 = -2.0 * s.powi(3) + 3.0 * s * s;
            let h11 = s.powi(3) - s * s;
            let expected = h00 + h10 * 4.0 + h01 * 5.0 - h11 * 2.0;
            let got = cubic.at(t, false)[0];
            assert!(
                (got - expected).abs() < 1e-5,
                "t = {t}: {got} vs {expected}"
            );
        }
        // At and beyond the keys: the values, never the tangents.
        assert_eq!(cubic.at(0.0, false), [1.0]);
        assert_eq!(cubic.at(2.0, false), [5.0]);
        assert_eq!(cubic.at(3.0, false), [5.0]);
    }

    #[test]
    fn key_times_must_increase() {
        assert!(check_times(&[0.0, 1.0, 2.0]).is_ok());
        assert!(check_times(&[0.0, 1.0, 1.0]).unwrap_err().contains("key 2"));
        assert!(check_times(&[0.0, f32::NAN]).is_err());
    }
}
