//! Keyframe curves of a glTF animation and their interpolation (glTF 2.0 §3.11).

use glam::{Quat, Vec3};

/// How values between keyframes are found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interpolation {
    /// The value of the last key at or before the time.
    Step,
    /// Linear between keys; spherical-linear for rotations.
    Linear,
    /// Cubic Hermite spline with an in- and out-tangent stored beside each key.
    CubicSpline,
}

impl From<gltf::animation::Interpolation> for Interpolation {
    fn from(i: gltf::animation::Interpolation) -> Self {
        match i {
            gltf::animation::Interpolation::Step => Self::Step,
            gltf::animation::Interpolation::Linear => Self::Linear,
            gltf::animation::Interpolation::CubicSpline => Self::CubicSpline,
        }
    }
}

/// Which property of a node a curve drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Property {
    /// Translation (3 values a key).
    Translation,
    /// Rotation quaternion `x, y, z, w` (4 values a key).
    Rotation,
    /// Scale (3 values a key).
    Scale,
    /// Morph-target weights (one value per target a key).
    Weights,
}

/// One animated property: key times and values.
///
/// `values` holds `width` numbers per key, or, for [`Interpolation::CubicSpline`],
/// `3 * width` per key in the order in-tangent, value, out-tangent.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// Key times in seconds, strictly increasing.
    pub times_s: Vec<f32>,
    /// Key values, see the type's documentation.
    pub values: Vec<f32>,
    /// Numbers per value (3, 4, or the morph-target count).
    pub width: usize,
    /// How values between keys are found.
    pub interpolation: Interpolation,
    /// Whether the values are quaternions (normalised, slerped).
    pub rotation: bool,
}

impl Curve {
    /// Checks that the times increase and the values match them in number.
    pub fn check(&self) -> Result<(), String> {
        if self.times_s.is_empty() {
            return Err("the curve has no keys".into());
        }
        if self.width == 0 {
            return Err("the curve's values have no components".into());
        }
        if let Some(w) = self
            .times_s
            .windows(2)
            .find(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
        {
            return Err(format!(
                "key times must increase, but {} is followed by {}",
                w[0], w[1]
            ));
        }
        if self
            .times_s
            .iter()
            .chain(&self.values)
            .any(|v| !v.is_finite())
        {
            return Err("the curve has a non-finite time or value".into());
        }
        let per_key = match self.interpolation {
            Interpolation::CubicSpline => 3 * self.width,
            _ => self.width,
        };
        if self.values.len() != per_key * self.times_s.len() {
            return Err(format!(
                "{} keys need {} values, the curve has {}",
                self.times_s.len(),
                per_key * self.times_s.len(),
                self.values.len()
            ));
        }
        Ok(())
    }

    /// The curve's value at `time_s`, written to `out` (`width` numbers).
    /// Before the first key it holds the first value, after the last the last.
    ///
    /// The curve must have passed [`Curve::check`].
    pub fn sample_into(&self, time_s: f32, out: &mut [f32]) {
        let w = self.width;
        let n = self.times_s.len();
        let value = |k: usize| -> &[f32] {
            match self.interpolation {
                Interpolation::CubicSpline => &self.values[(3 * k + 1) * w..(3 * k + 2) * w],
                _ => &self.values[k * w..(k + 1) * w],
            }
        };
        // Index of the last key at or before the time.
        let k = self.times_s.partition_point(|&t| t <= time_s);
        if k == 0 {
            out.copy_from_slice(value(0));
        } else if k == n {
            out.copy_from_slice(value(n - 1));
        } else {
            let k = k - 1;
            let (t0, t1) = (self.times_s[k], self.times_s[k + 1]);
            let dt = t1 - t0;
            let s = (time_s - t0) / dt;
            match self.interpolation {
                Interpolation::Step => out.copy_from_slice(value(k)),
                Interpolation::Linear if self.rotation => {
                    let q0 = quat(value(k));
                    let q1 = quat(value(k + 1));
                    out.copy_from_slice(&q0.slerp(q1, s).to_array());
                }
                Interpolation::Linear => {
                    for ((o, a), b) in out.iter_mut().zip(value(k)).zip(value(k + 1)) {
                        *o = a + (b - a) * s;
                    }
                }
                Interpolation::CubicSpline => {
                    let out_tangent = &self.values[(3 * k + 2) * w..(3 * k + 3) * w];
                    let in_tangent = &self.values[(3 * (k + 1)) * w..(3 * (k + 1) + 1) * w];
                    let (s2, s3) = (s * s, s * s * s);
                    let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
                    let h10 = s3 - 2.0 * s2 + s;
                    let h01 = -2.0 * s3 + 3.0 * s2;
                    let h11 = s3 - s2;
                    for (i, o) in out.iter_mut().enumerate() {
                        *o = h00 * value(k)[i]
                            + h10 * dt * out_tangent[i]
                            + h01 * value(k + 1)[i]
                            + h11 * dt * in_tangent[i];
                    }
                }
            }
        }
        if self.rotation {
            let q = quat(out).normalize();
            out.copy_from_slice(&q.to_array());
        }
    }

    /// The value as a vector (for 3-wide curves).
    #[must_use]
    pub fn sample_vec3(&self, time_s: f32) -> Vec3 {
        let mut v = [0.0; 3];
        if self.width == 3 {
            self.sample_into(time_s, &mut v);
        }
        Vec3::from(v)
    }

    /// The value as a unit quaternion (for rotation curves).
    #[must_use]
    pub fn sample_quat(&self, time_s: f32) -> Quat {
        let mut v = [0.0, 0.0, 0.0, 1.0];
        if self.width == 4 {
            self.sample_into(time_s, &mut v);
        }
        quat(&v)
    }
}

fn quat(v: &[f32]) -> Quat {
    Quat::from_xyzw(v[0], v[1], v[2], v[3])
}

/// A curve bound to a node's property.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    /// Index of the node in the file.
    pub node: usize,
    /// Which property.
    pub property: Property,
    /// The keys.
    pub curve: Curve,
}

/// One animation of the file: its channels and time span.
#[derive(Debug, Clone, PartialEq)]
pub struct Clip {
    /// The animation's name, or `animation <i>`.
    pub name: String,
    /// The channels.
    pub channels: Vec<Channel>,
    /// Earliest key time, seconds.
    pub start_s: f32,
    /// Latest key time, seconds.
    pub end_s: f32,
}

impl Clip {
    /// Length of one loop, seconds.
    #[must_use]
    pub fn duration_s(&self) -> f32 {
        self.end_s - self.start_s
    }

    /// The clip time shown at sequence time `time_s` when the clip loops:
    /// the clip runs from its first key to its last, then starts again.
    #[must_use]
    pub fn looped_time(&self, time_s: f64) -> f32 {
        let duration = f64::from(self.duration_s());
        if duration <= 0.0 {
            return self.start_s;
        }
        (f64::from(self.start_s) + time_s.rem_euclid(duration)) as f32
    }

    /// The clip time shown at sequence time `time_s` when the clip plays
    /// forward, then backward, then forward again: continuous for a clip
    /// whose last pose is not its first (looping would make it jump).
    #[must_use]
    pub fn ping_pong_time(&self, time_s: f64) -> f32 {
        let duration = f64::from(self.duration_s());
        if duration <= 0.0 {
            return self.start_s;
        }
        let u = time_s.rem_euclid(2.0 * duration);
        let u = if u <= duration { u } else { 2.0 * duration - u };
        (f64::from(self.start_s) + u) as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(
        times: &[f32],
        values: &[f32],
        width: usize,
        i: Interpolation,
        rotation: bool,
    ) -> Curve {
        let c = Curve {
            times_s: times.to_vec(),
            values: values.to_vec(),
            width,
            interpolation: i,
            rotation,
        };
        c.check().unwrap();
        c
    }

    #[test]
    fn step_holds_the_previous_key() {
        let c = curve(
            &[0.0, 1.0, 2.0],
            &[0., 0., 0., 1., 2., 3., 5., 5., 5.],
            3,
            Interpolation::Step,
            false,
        );
        assert_eq!(c.sample_vec3(0.99), Vec3::ZERO);
        assert_eq!(c.sample_vec3(1.0), Vec3::new(1., 2., 3.));
        assert_eq!(c.sample_vec3(1.7), Vec3::new(1., 2., 3.));
        assert_eq!(c.sample_vec3(9.0), Vec3::splat(5.));
        assert_eq!(c.sample_vec3(-1.0), Vec3::ZERO);
    }

    #[test]
    fn linear_interpolates_and_clamps() {
        let c = curve(
            &[1.0, 3.0],
            &[0., 0., 0., 2., 4., 6.],
            3,
            Interpolation::Linear,
            false,
        );
        assert_eq!(c.sample_vec3(2.0), Vec3::new(1., 2., 3.));
        assert_eq!(c.sample_vec3(0.0), Vec3::ZERO);
        assert_eq!(c.sample_vec3(3.5), Vec3::new(2., 4., 6.));
    }

    #[test]
    fn linear_rotation_is_slerp() {
        let q1 = Quat::from_rotation_z(std::f32::consts::FRAC_PI_2);
        let mut v = vec![0., 0., 0., 1.];
        v.extend_from_slice(&q1.to_array());
        let c = curve(&[0.0, 1.0], &v, 4, Interpolation::Linear, true);
        let q = c.sample_quat(0.5);
        let expected = Quat::from_rotation_z(std::f32::consts::FRAC_PI_4);
        assert!(q.angle_between(expected) < 1e-5, "{q:?}");
        // Component-wise lerp would give a shorter, renormalised quaternion at
        // another angle only off the midpoint; check a quarter too.
        let q = c.sample_quat(0.25);
        let expected = Quat::from_rotation_z(std::f32::consts::FRAC_PI_8);
        assert!(q.angle_between(expected) < 1e-5, "{q:?}");
    }

    #[test]
    fn cubic_spline_hits_keys_and_follows_hermite() {
        // One component; keys (t=0, v=0, out-tangent 1) and (t=2, v=4, in-tangent 0).
        // Values per key: in-tangent, value, out-tangent.
        let c = curve(
            &[0.0, 2.0],
            &[9.0, 0.0, 1.0, 0.0, 4.0, 9.0],
            1,
            Interpolation::CubicSpline,
            false,
        );
        let mut out = [0.0];
        c.sample_into(0.0, &mut out);
        assert_eq!(out[0], 0.0);
        c.sample_into(2.0, &mut out);
        assert_eq!(out[0], 4.0);
        // s = 0.5, dt = 2: h00 = .5, h10 = .125, h01 = .5, h11 = -.125.
        // 0.5*0 + 0.125*2*1 + 0.5*4 + (-0.125)*2*0 = 2.25
        c.sample_into(1.0, &mut out);
        assert!((out[0] - 2.25).abs() < 1e-6, "{}", out[0]);
    }

    #[test]
    fn check_rejects_bad_curves() {
        let mut c = curve(&[0.0, 1.0], &[0., 1.], 1, Interpolation::Linear, false);
        c.times_s = vec![1.0, 1.0];
        assert!(c.check().unwrap_err().contains("increase"));
        c.times_s = vec![0.0, 1.0];
        c.values.pop();
        assert!(c.check().unwrap_err().contains("need 2 values"));
    }

    #[test]
    fn ping_pong_turns_back_at_the_ends() {
        let clip = Clip {
            name: String::new(),
            channels: Vec::new(),
            start_s: 0.5,
            end_s: 1.5,
        };
        assert!((clip.ping_pong_time(0.25) - 0.75).abs() < 1e-6);
        assert!((clip.ping_pong_time(1.25) - 1.25).abs() < 1e-6);
        assert!((clip.ping_pong_time(2.25) - 0.75).abs() < 1e-6);
    }

    #[test]
    fn looping_wraps_into_the_key_span() {
        let clip = Clip {
            name: "c".into(),
            channels: vec![],
            start_s: 0.5,
            end_s: 2.5,
        };
        assert!((clip.looped_time(0.0) - 0.5).abs() < 1e-6);
        assert!((clip.looped_time(2.5) - 1.0).abs() < 1e-6);
        assert!((clip.looped_time(1.0) - 1.5).abs() < 1e-6);
    }
}
