//! Joint centres beyond the pair midpoint: the frame-0 offset carried in the
//! segment frame (the anchored method's Centroid stage) and functional
//! centres fitted over a whole take (SCoRE).

mod functional;
mod offset;

pub use functional::{FunctionalCentre, MIN_CONDITION, functional_centre};
pub use offset::{JointReference, OffsetCentroidPlugin, offset_centroid};
