//! Topology keys for formats that do not store connectivity identity.

use voltrack_core::TopologyKey;

/// Assigns [`TopologyKey`]s by comparing each frame's connectivity with the
/// previous frame's, exactly (no hashing, so no collisions).
#[derive(Debug, Default)]
pub struct TopologyTracker {
    previous: Option<(usize, Vec<[u32; 3]>)>,
    key: u64,
}

impl TopologyTracker {
    /// The key of a frame with `vertex_count` vertices and these triangles.
    pub fn key_for(&mut self, vertex_count: usize, triangles: &[[u32; 3]]) -> TopologyKey {
        match &mut self.previous {
            Some((n, tris)) if *n == vertex_count && tris.as_slice() == triangles => {}
            Some((n, tris)) => {
                self.key += 1;
                *n = vertex_count;
                tris.clear();
                tris.extend_from_slice(triangles);
            }
            None => self.previous = Some((vertex_count, triangles.to_vec())),
        }
        TopologyKey(self.key)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_changes_only_with_connectivity() {
        let mut t = TopologyTracker::default();
        let a = [[0, 1, 2]];
        let b = [[0, 2, 1]];
        let k0 = t.key_for(3, &a);
        assert_eq!(t.key_for(3, &a), k0);
        let k1 = t.key_for(3, &b);
        assert_ne!(k1, k0);
        let k2 = t.key_for(4, &b);
        assert_ne!(k2, k1);
        assert_eq!(t.key_for(4, &b), k2);
        // Returning to an earlier connectivity is still a change for the index.
        assert_ne!(t.key_for(3, &a), k2);
    }
}
