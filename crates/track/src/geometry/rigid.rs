//! A rigid motion x ↦ R x + t.

use glam::{DQuat, DVec3, Quat, Vec3};

/// A rigid motion x ↦ `rotation` x + `translation`, in f64 so that chains of
/// fits do not lose precision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidMotion {
    /// The rotation (unit quaternion).
    pub rotation: DQuat,
    /// The translation, mesh units.
    pub translation: DVec3,
}

impl Default for RigidMotion {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl RigidMotion {
    /// No motion.
    pub const IDENTITY: Self = Self {
        rotation: DQuat::IDENTITY,
        translation: DVec3::ZERO,
    };

    /// The rotation `rotation` about the point `centre`, followed by `translation`.
    #[must_use]
    pub fn about(centre: DVec3, rotation: DQuat, translation: DVec3) -> Self {
        Self {
            rotation,
            translation: centre - rotation * centre + translation,
        }
    }

    /// Moves a point.
    #[must_use]
    pub fn apply(&self, p: Vec3) -> Vec3 {
        self.apply_f64(p.as_dvec3()).as_vec3()
    }

    /// Moves a point, in f64.
    #[must_use]
    pub fn apply_f64(&self, p: DVec3) -> DVec3 {
        self.rotation * p + self.translation
    }

    /// Turns a direction (no translation).
    #[must_use]
    pub fn rotate(&self, v: Vec3) -> Vec3 {
        (self.rotation * v.as_dvec3()).as_vec3()
    }

    /// `self` after `first`: x ↦ self(first(x)).
    #[must_use]
    pub fn after(&self, first: &RigidMotion) -> RigidMotion {
        RigidMotion {
            rotation: (self.rotation * first.rotation).normalize(),
            translation: self.rotation * first.translation + self.translation,
        }
    }

    /// The inverse motion.
    #[must_use]
    pub fn inverse(&self) -> RigidMotion {
        let rotation = self.rotation.inverse();
        RigidMotion {
            rotation,
            translation: -(rotation * self.translation),
        }
    }

    /// The rotation in f32.
    #[must_use]
    pub fn rotation_f32(&self) -> Quat {
        self.rotation.as_quat()
    }

    /// Rotation angle, radians.
    #[must_use]
    pub fn angle_rad(&self) -> f64 {
        let w = self.rotation.w.abs().min(1.0);
        2.0 * w.acos()
    }

    /// The motion `share` (0..1) of the way from `self` to `target`: the
    /// rotation slerped, `centre` moved along the straight line between
    /// where the two put it.
    #[must_use]
    pub fn towards(&self, target: &RigidMotion, share: f64, centre: DVec3) -> RigidMotion {
        let rotation = self.rotation.slerp(target.rotation, share).normalize();
        let to = self.apply_f64(centre).lerp(target.apply_f64(centre), share);
        RigidMotion {
            rotation,
            translation: to - rotation * centre,
        }
    }

    /// Whether every component is finite.
    #[must_use]
    pub fn is_finite(&self) -> bool {
        self.rotation.is_finite() && self.translation.is_finite()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn composition_and_inverse() {
        let a = RigidMotion::about(
            DVec3::new(1.0, 0.0, 0.0),
            DQuat::from_rotation_z(0.3),
            DVec3::new(0.0, 2.0, 0.0),
        );
        let b = RigidMotion {
            rotation: DQuat::from_rotation_x(-0.7),
            translation: DVec3::new(0.5, 0.0, 1.0),
        };
        let p = Vec3::new(0.2, -0.4, 0.9);
        assert!((b.after(&a).apply(p) - b.apply(a.apply(p))).length() < 1e-6);
        assert!((a.inverse().apply(a.apply(p)) - p).length() < 1e-6);
        // About its centre, the centre only translates.
        assert!((a.apply(Vec3::X) - Vec3::new(1.0, 2.0, 0.0)).length() < 1e-6);
    }

    #[test]
    fn part_of_the_way_to_a_motion() {
        let a = RigidMotion::about(
            DVec3::new(1.0, 0.0, 0.0),
            DQuat::from_rotation_z(0.3),
            DVec3::new(0.0, 2.0, 0.0),
        );
        let centre = DVec3::new(0.5, 0.5, 0.0);
        assert_eq!(
            RigidMotion::IDENTITY.towards(&a, 0.0, centre),
            RigidMotion::IDENTITY
        );
        let whole = RigidMotion::IDENTITY.towards(&a, 1.0, centre);
        let p = Vec3::new(0.2, -0.4, 0.9);
        assert!((whole.apply(p) - a.apply(p)).length() < 1e-6);
        let half = RigidMotion::IDENTITY.towards(&a, 0.5, centre);
        assert!((half.angle_rad() - 0.15).abs() < 1e-9);
        let expected = (centre + a.apply_f64(centre)) / 2.0;
        assert!((half.apply_f64(centre) - expected).length() < 1e-9);
    }
}
