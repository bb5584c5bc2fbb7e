//! What the anchored tracker remembers of the current topology segment: the
//! last frames' vertex positions (to predict the surface across a rebuild)
//! and the connectivity (to gather a geodesic patch around a point).

use std::any::Any;
use std::collections::VecDeque;

use bevy_ecs::prelude::*;
use glam::Vec3;
use voltrack_core::{ForFrame, FramePrep, MeshFrame, TopologyKey};

/// Frames of one topology kept for prediction and denoising.
pub const HISTORY_FRAMES: usize = 4;

/// The recent frames of the current topology, newest first.
#[derive(Resource, Debug, Default, Clone)]
pub struct MeshHistory {
    topology: Option<TopologyKey>,
    triangles: Vec<[u32; 3]>,
    frames: VecDeque<Vec<Vec3>>,
    adjacency: Option<VertexAdjacency>,
}

impl MeshHistory {
    /// The topology the history belongs to.
    #[must_use]
    pub fn topology(&self) -> Option<TopologyKey> {
        self.topology
    }

    /// Triangles of that topology.
    #[must_use]
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Vertex positions of the kept frames, newest first.
    #[must_use]
    pub fn frames(&self) -> &VecDeque<Vec<Vec3>> {
        &self.frames
    }

    /// Records `mesh` as the newest frame, forgetting older topologies.
    pub fn push(&mut self, mesh: &MeshFrame) {
        self.push_prepared(mesh, None);
    }

    /// [`push`](Self::push), with `mesh`'s adjacency when it was built ahead
    /// ([`PrepareAdjacency`]); used only if `mesh` starts a new topology.
    pub fn push_prepared(&mut self, mesh: &MeshFrame, adjacency: Option<VertexAdjacency>) {
        if self.topology != Some(mesh.topology) || self.triangles.len() != mesh.triangles.len() {
            self.topology = Some(mesh.topology);
            self.triangles.clone_from(&mesh.triangles);
            self.adjacency = adjacency.filter(|a| a.vertex_count() == mesh.positions.len());
            // Reuse the buffers: a rebuild every frame must not reallocate 4 frames.
            while self.frames.len() > 1 {
                self.frames.pop_back();
            }
            let mut buffer = self.frames.pop_back().unwrap_or_default();
            buffer.clone_from(&mesh.positions);
            self.frames.push_front(buffer);
            return;
        }
        let mut buffer = if self.frames.len() >= HISTORY_FRAMES {
            self.frames.pop_back().unwrap_or_default()
        } else {
            Vec::new()
        };
        buffer.clone_from(&mesh.positions);
        self.frames.push_front(buffer);
    }

    /// The vertex adjacency, if [`adjacency`](Self::adjacency) built it for this topology.
    #[must_use]
    pub fn built_adjacency(&self) -> Option<&VertexAdjacency> {
        self.adjacency.as_ref()
    }

    /// The vertex adjacency of the topology, built on first use.
    pub fn adjacency(&mut self) -> &VertexAdjacency {
        let vertices = self.frames.front().map_or(0, Vec::len);
        let triangles = &self.triangles;
        self.adjacency
            .get_or_insert_with(|| VertexAdjacency::new(vertices, triangles))
    }
}

/// A topology's [`VertexAdjacency`], built where its first frame was decoded.
pub type PreparedAdjacency = ForFrame<VertexAdjacency>;

/// The anchored snap's [`FramePrep`]: the adjacency of each new topology,
/// which the next rebuild's transfers gather their patches over.
#[derive(Debug, Default)]
pub struct PrepareAdjacency {
    last: Option<TopologyKey>,
}

impl FramePrep for PrepareAdjacency {
    fn prepare(&mut self, frame: &MeshFrame) -> Option<Box<dyn Any + Send + Sync>> {
        if self.last == Some(frame.topology) {
            return None;
        }
        self.last = Some(frame.topology);
        let adjacency = VertexAdjacency::new(frame.positions.len(), &frame.triangles);
        Some(Box::new(PreparedAdjacency::new(frame, adjacency)))
    }
}

/// Vertex-to-vertex adjacency in compressed rows.
#[derive(Debug, Clone, Default)]
pub struct VertexAdjacency {
    offsets: Vec<u32>,
    neighbours: Vec<u32>,
}

impl VertexAdjacency {
    /// Adjacency of `vertices` vertices joined by `triangles` (indices must be in range).
    #[must_use]
    pub fn new(vertices: usize, triangles: &[[u32; 3]]) -> Self {
        let mut counts = vec![0u32; vertices + 1];
        for tri in triangles {
            for &v in tri {
                if let Some(c) = counts.get_mut(v as usize) {
                    *c += 2;
                }
            }
        }
        let mut offsets = Vec::with_capacity(vertices + 1);
        let mut sum = 0u32;
        for c in &counts[..vertices] {
            offsets.push(sum);
            sum += c;
        }
        offsets.push(sum);
        let mut fill = offsets.clone();
        let mut neighbours = vec![0u32; sum as usize];
        for tri in triangles {
            for k in 0..3 {
                let v = tri[k] as usize;
                if v >= vertices {
                    continue;
                }
                for other in [tri[(k + 1) % 3], tri[(k + 2) % 3]] {
                    neighbours[fill[v] as usize] = other;
                    fill[v] += 1;
                }
            }
        }
        Self {
            offsets,
            neighbours,
        }
    }

    /// Number of vertices it was built for.
    #[must_use]
    pub fn vertex_count(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// The neighbours of `v` (with repeats: each shared triangle lists them).
    #[must_use]
    pub fn neighbours(&self, v: u32) -> &[u32] {
        let v = v as usize;
        match (self.offsets.get(v), self.offsets.get(v + 1)) {
            (Some(&a), Some(&b)) => &self.neighbours[a as usize..b as usize],
            _ => &[],
        }
    }

    /// Vertices reachable from `seeds` over edges without leaving the ball of
    /// `radius` around `centre` (a geodesic patch: the other arm, though
    /// near, is not reached). At most `limit` vertices, nearest rings first.
    #[must_use]
    pub fn patch(
        &self,
        positions: &[Vec3],
        seeds: &[u32],
        centre: Vec3,
        radius: f32,
        limit: usize,
    ) -> Vec<u32> {
        let r2 = radius * radius;
        // One bit a vertex: the set is probed a dozen times per patch vertex,
        // and a bitset of the whole mesh is a few kB, cheaper than hashing.
        let mut seen = vec![0u64; positions.len().div_ceil(64)];
        let mut insert = |v: u32| {
            let (word, bit) = (v as usize / 64, 1u64 << (v % 64));
            let fresh = seen[word] & bit == 0;
            seen[word] |= bit;
            fresh
        };
        // The walk visits vertices in order: the output is the queue itself.
        let mut out = Vec::new();
        for &s in seeds {
            if (s as usize) < positions.len() && insert(s) {
                out.push(s);
            }
        }
        let mut next = 0;
        while next < out.len() && next < limit {
            let v = out[next];
            next += 1;
            if next >= limit {
                break;
            }
            for &n in self.neighbours(v) {
                if let Some(p) = positions.get(n as usize)
                    && p.distance_squared(centre) <= r2
                    && insert(n)
                {
                    out.push(n);
                }
            }
        }
        out.truncate(next);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patch_stays_on_the_connected_surface() {
        // Two separate triangles side by side, 1 unit apart.
        let positions = vec![
            Vec3::ZERO,
            Vec3::X * 0.1,
            Vec3::Y * 0.1,
            Vec3::new(0.0, 0.0, 0.05),
            Vec3::new(0.1, 0.0, 0.05),
            Vec3::new(0.0, 0.1, 0.05),
        ];
        let triangles = [[0, 1, 2], [3, 4, 5]];
        let adjacency = VertexAdjacency::new(6, &triangles);
        let mut patch = adjacency.patch(&positions, &[0], Vec3::ZERO, 1.0, 100);
        patch.sort_unstable();
        assert_eq!(patch, vec![0, 1, 2]);
        // The radius cuts the walk.
        assert_eq!(
            adjacency.patch(&positions, &[0], Vec3::ZERO, 0.05, 100),
            vec![0]
        );
    }

    #[test]
    fn an_adjacency_prepared_for_the_frame_is_kept_and_any_other_is_not() {
        let mut frame = MeshFrame {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            topology: TopologyKey(1),
            ..MeshFrame::default()
        };
        let mut prep = PrepareAdjacency::default();
        let prepared = |prep: &mut PrepareAdjacency, frame: &MeshFrame| {
            prep.prepare(frame)
                .map(|b| b.downcast::<PreparedAdjacency>().unwrap())
        };
        let first = prepared(&mut prep, &frame).unwrap();
        assert!(prepared(&mut prep, &frame).is_none(), "one per topology");
        let mut history = MeshHistory::default();
        history.push_prepared(&frame, first.for_frame(&frame));
        let kept = history.built_adjacency().expect("taken from the prep");
        assert_eq!(kept.neighbours(3), &[0, 2]);
        // Built for another frame, or for another vertex count: not used.
        frame.frame_index = 1;
        frame.topology = TopologyKey(2);
        let stale = prepared(&mut prep, &frame).unwrap();
        frame.frame_index = 2;
        assert!(stale.for_frame(&frame).is_none());
        frame.topology = TopologyKey(3);
        history.push_prepared(&frame, Some(VertexAdjacency::new(9, &frame.triangles)));
        assert!(history.built_adjacency().is_none());
    }

    #[test]
    fn history_keeps_the_newest_frames_of_one_topology() {
        let mut history = MeshHistory::default();
        let mut frame = MeshFrame {
            positions: vec![Vec3::ZERO; 3],
            triangles: vec![[0, 1, 2]],
            ..MeshFrame::default()
        };
        for i in 0..6 {
            frame.positions[0] = Vec3::X * i as f32;
            history.push(&frame);
        }
        assert_eq!(history.frames().len(), HISTORY_FRAMES);
        assert_eq!(history.frames()[0][0], Vec3::X * 5.0);
        frame.topology = TopologyKey(9);
        history.push(&frame);
        assert_eq!(history.frames().len(), 1);
        assert_eq!(history.topology(), Some(TopologyKey(9)));
    }
}
