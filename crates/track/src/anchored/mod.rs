//! The anchored Snap stage: points ride the surface within a topology
//! segment and are carried across each rebuild by local registration.
//!
//! - Within a segment (same connectivity) a point keeps its triangle and
//!   barycentric weights and moves with the surface exactly: no prediction,
//!   no snap, no slide.
//! - On a new mesh, [`transfer_point`] takes the old patch around the point
//!   (about 10 cm on an adult), moves it forward with its own recent
//!   per-vertex motion, registers it onto the new mesh (point-to-plane ICP
//!   gated by distance and normal, damped towards the prediction), carries
//!   the point through, snaps it with its normal and re-anchors it. It
//!   starts from where the point's anchoring put it, carried by its
//!   neighbourhood ([`origin`]), so that one frame's vertex jitter under the
//!   anchor is not carried on to every later rebuild.
//! - [`transfer_with_references`] then registers the patch the point had on
//!   a reference frame ([`PatchReference`]) and takes it when it fits as
//!   well, so a still or rigid part's error does not add up rebuild after
//!   rebuild: first its latest reference, then, when that no longer fits, its
//!   origin (the patch of the first mesh it was carried from, kept for the
//!   whole take); when neither fits, the last mesh's patch becomes the
//!   latest reference ([`PatchReferences`]).
//! - Rebuilt every frame, a point has no per-vertex history: its prediction
//!   is its last transfer's motion as far as the fits saw it
//!   ([`Transferred::velocity`]), and in a run of such meshes each
//!   registration's correction is taken less a deadband ([`deadband`]), so
//!   that the fits' small errors do not add up on a still part.
//! - Each pair is held to its shape ([`hold`]): a point whose pair's width
//!   jumps, and which strains the skeleton and jolts more than its partner,
//!   rode off with another body part; it is put back beside its partner
//!   and flagged.
//! - A point whose anchor triangle tears (stretches by more than the
//!   sequence's own edge jitter allows, [`tear`]) is carried afresh.
//! - Every carried point gets a confidence from its snap distance,
//!   registration residual, inlier share and normal agreement, which the
//!   tracker weighs it by; and, apart from it, a drift confidence from how
//!   far it may have drifted where its registrations were blind
//!   ([`UnseenDrift`]), which is reported and flags but weighs nothing.

mod confidence;
mod history;
pub mod hold;
mod icp;
pub mod origin;
mod snap;
mod surface;
pub mod tear;
mod transfer;
mod unseen;

pub use confidence::{ConfidenceScale, drift_confidence, falloff, transfer_confidence};
pub use history::{
    HISTORY_FRAMES, MeshHistory, PrepareAdjacency, PreparedAdjacency, VertexAdjacency,
};
pub use hold::{PairShape, lost_side, skeleton_strain, worth_holding};
pub use icp::{IcpFit, IcpSettings, IcpTarget, fit_patch};
pub(crate) use icp::{add_outer, plane_row};
pub use origin::AnchorOrigin;
pub(crate) use snap::in_rebuilt_run;
pub(crate) use snap::triangle_edges;
pub use snap::{AnchorState, AnchoredSnapPlugin, BodySize, anchored_snap};
pub use surface::{NormalSnap, Surface, face_normal};
pub use tear::EdgeJitter;
pub use transfer::{
    OldSegment, PatchReference, PatchReferences, TransferSettings, Transferred,
    VELOCITY_BLIND_FLOOR, carry_with, deadband, transfer_point, transfer_with_references,
};
pub use unseen::UnseenDrift;
