//! Joint centres beyond the pair midpoint: the frame-0 offset carried in the
//! segment frame (the anchored method's Centroid stage, with the points'
//! jump confidence measured against the centres it finds) and functional
//! centres fitted over a whole take (SCoRE).

mod functional;
mod jumps;
mod offset;

pub use functional::{FunctionalCentre, MIN_CONDITION, functional_centre};
pub use jumps::{JUMP_TOLERANCE, JumpState, jump_confidence};
pub use offset::{
    JointReference, OffsetCentroidPlugin, POSE_DEPARTURE_TOLERANCE, offset_centroid, pose_lost,
};
