//! What the writers need beyond the trajectories: units, up axis, skeleton.

use glam::Vec3;

/// Length unit of TRC and C3D coordinates. Trajectories are taken to be in metres
/// (the meshes' units).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LengthUnit {
    /// Millimetres, as biomechanics labs use (the default).
    #[default]
    Millimetre,
    /// Metres.
    Metre,
}

impl LengthUnit {
    /// Factor from metres to this unit.
    #[must_use]
    pub fn per_metre(self) -> f32 {
        match self {
            Self::Millimetre => 1000.0,
            Self::Metre => 1.0,
        }
    }

    /// The unit's symbol as TRC and C3D write it.
    #[must_use]
    pub fn symbol(self) -> &'static str {
        match self {
            Self::Millimetre => "mm",
            Self::Metre => "m",
        }
    }
}

/// The vertical axis of TRC, C3D and BVH output. The meshes are Y-up (OBJ and glTF
/// convention); glTF and Alembic output stay Y-up, as their formats define.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum UpAxis {
    /// Y up (OpenSim's and BVH's convention; the default).
    #[default]
    Y,
    /// Z up (most C3D labs): a +90° turn about X, (x, y, z) → (x, −z, y).
    Z,
}

impl UpAxis {
    /// A Y-up point in this convention.
    #[must_use]
    pub fn from_y_up(self, p: Vec3) -> Vec3 {
        match self {
            Self::Y => p,
            Self::Z => Vec3::new(p.x, -p.z, p.y),
        }
    }
}

/// The calibration's bones: each joint's parent among the trajectories' joints.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Skeleton {
    /// Parent index of each joint (same order as [`crate::Trajectories::joints`]).
    pub parents: Vec<Option<usize>>,
}

impl Skeleton {
    /// A skeleton from parent indices (e.g. `Calibration::parent_indices`).
    #[must_use]
    pub fn new(parents: Vec<Option<usize>>) -> Self {
        Self { parents }
    }

    /// The parent of joint `j`.
    #[must_use]
    pub fn parent(&self, j: usize) -> Option<usize> {
        self.parents.get(j).copied().flatten()
    }

    /// The first joint (in calibration order) whose parent is `j`.
    #[must_use]
    pub fn first_child(&self, j: usize) -> Option<usize> {
        self.parents.iter().position(|&p| p == Some(j))
    }

    /// Every child of `j`, in calibration order.
    pub fn children(&self, j: usize) -> impl Iterator<Item = usize> + '_ {
        self.parents
            .iter()
            .enumerate()
            .filter(move |(_, p)| **p == Some(j))
            .map(|(i, _)| i)
    }

    /// Number of joints between `j` and its chain's root (0 for a root).
    #[must_use]
    pub fn depth(&self, j: usize) -> usize {
        let mut depth = 0;
        let mut at = j;
        while let Some(p) = self.parent(at) {
            depth += 1;
            at = p;
            if depth > self.parents.len() {
                break; // a cycle; the calibration parser refuses them
            }
        }
        depth
    }
}

/// Options shared by every writer.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ExportOptions {
    /// Unit of TRC and C3D coordinates.
    pub units: LengthUnit,
    /// Vertical axis of TRC, C3D and BVH.
    pub up: UpAxis,
    /// Bones, for BVH (required there) and the joint angles.
    pub skeleton: Skeleton,
}
