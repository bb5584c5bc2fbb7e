//! Messages written by one stage and read by later ones.

use bevy_ecs::prelude::*;

use crate::mesh::TopologyKey;

/// Written by Load when a frame's connectivity differs from the previous
/// frame's (and on the first frame). Read by the index and by trackers that
/// must carry points across a new mesh.
#[derive(Message, Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopologyChanged {
    /// The mesh entity.
    pub mesh: Entity,
    /// The frame whose topology is new.
    pub frame: usize,
    /// The new topology.
    pub topology: TopologyKey,
}
