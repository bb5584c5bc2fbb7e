#![doc = include_str!("../README.md")]

mod brute_force;
mod bvh;
mod error;
mod exact;
mod plugin;
mod query;
mod ray;
mod triangle;
mod validate;

pub use brute_force::BruteForceIndex;
pub use bvh::{BvhPreset, TriangleBvh};
pub use error::SpatialError;
pub use plugin::{
    BvhIndexPlugin, ClosestPointSnapPlugin, IndexRecycler, IndexRefit, IndexState, PrepareIndex,
    PreparedIndex, SnapError, Snapped, SurfaceIndex, rebuild_or_refit_index, resolve_anchor,
    snap_to_closest_point,
};
pub use query::{SurfaceHit, SurfaceQuery};
pub use ray::{RayHit, intersect_ray_triangle};
pub use triangle::{TrianglePoint, closest_point_on_triangle};
