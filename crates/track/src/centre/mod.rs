//! Joint centres beyond the pair midpoint.

mod offset;

pub use offset::{JointReference, OffsetCentroidPlugin, offset_centroid};
