//! A triangle BVH (obvhs `Bvh2`) with an exact closest-point query, refit and ray casts.
//!
//! obvhs builds and refits the tree and casts rays; the closest-point walk is
//! ours: a branch-and-bound depth-first walk over the node array, nearer child
//! first, which beat a best-first priority queue by 1.5–2× on capture meshes.

use std::fmt;

use glam::{DVec3, Vec3, Vec3A};
use obvhs::BvhBuildParams;
use obvhs::aabb::Aabb;
use obvhs::bvh2::leaf_collapser::collapse;
use obvhs::bvh2::node::Bvh2Node;
use obvhs::bvh2::reinsertion::ReinsertionOptimizer;
use obvhs::bvh2::{Bvh2, DEFAULT_MAX_STACK_DEPTH};
use obvhs::ploc::PlocBuilder;

use crate::exact::closest_point_f64;
use crate::ray::{intersect_a, ray_is_valid};
use crate::triangle::closest_point_within;
use crate::validate::{validate_mesh, validate_positions};
use crate::{RayHit, SpatialError, SurfaceHit, SurfaceQuery};

/// How much effort the BVH build spends on tree quality.
///
/// Only obvhs presets without spatial splits are offered: splits put a triangle
/// in several leaves whose boxes need not contain it, which breaks refit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum BvhPreset {
    /// One triangle per leaf, no reinsertion: cheapest build, slowest queries.
    FastestBuild,
    /// Up to 8 triangles per leaf, a little reinsertion: the best query speed per build time.
    #[default]
    VeryFastBuild,
    /// Wider PLOC search than `VeryFastBuild`; similar query speed, slower build.
    FastBuild,
    /// obvhs's medium preset: more reinsertion, slower build.
    MediumBuild,
}

impl BvhPreset {
    /// Every preset, cheapest build first.
    pub const ALL: [BvhPreset; 4] = [
        BvhPreset::FastestBuild,
        BvhPreset::VeryFastBuild,
        BvhPreset::FastBuild,
        BvhPreset::MediumBuild,
    ];

    /// A short lowercase name (`fastest`, `very_fast`, `fast`, `medium`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            BvhPreset::FastestBuild => "fastest",
            BvhPreset::VeryFastBuild => "very_fast",
            BvhPreset::FastBuild => "fast",
            BvhPreset::MediumBuild => "medium",
        }
    }

    fn params(self) -> BvhBuildParams {
        match self {
            BvhPreset::FastestBuild => BvhBuildParams::fastest_build(),
            BvhPreset::VeryFastBuild => BvhBuildParams::very_fast_build(),
            BvhPreset::FastBuild => BvhBuildParams::fast_build(),
            BvhPreset::MediumBuild => BvhBuildParams::medium_build(),
        }
    }
}

/// Capacity of the closest-point walk's on-stack node stack; deeper trees
/// (which PLOC does not produce on real meshes) fall back to a heap stack.
const INLINE_STACK: usize = 64;

/// Bounding volume hierarchy over a triangle mesh.
///
/// Build once per topology ([`TriangleBvh::build`], [`TriangleBvh::rebuild`]),
/// [`TriangleBvh::refit`] when only the vertices move, and query through
/// [`SurfaceQuery`] or [`TriangleBvh::cast_ray`]. Queries do not allocate.
pub struct TriangleBvh {
    bvh: Bvh2,
    preset: BvhPreset,
    vertex_count: usize,
    /// Vertex indices per BVH slot (the order of `bvh.primitive_indices`), so a
    /// leaf's triangles are contiguous.
    slot_triangles: Vec<[u32; 3]>,
    /// Corner positions per BVH slot, the data the query reads.
    slot_corners: Vec<[Vec3A; 3]>,
    /// Edges from the root to the deepest leaf.
    depth: usize,
    // Build scratch, kept so a rebuild reuses its allocations.
    boxes: Vec<Aabb>,
    spare_nodes: Vec<Bvh2Node>,
    order_stack: Vec<(u32, u32)>,
    ploc: PlocBuilder,
    reinsertion: ReinsertionOptimizer,
}

impl TriangleBvh {
    /// Builds the BVH of a mesh with the default preset ([`BvhPreset::VeryFastBuild`]).
    ///
    /// # Errors
    /// [`SpatialError`] if a triangle refers to a missing vertex or a position is not finite.
    pub fn build(positions: &[Vec3], triangles: &[[u32; 3]]) -> Result<Self, SpatialError> {
        Self::build_with_preset(positions, triangles, BvhPreset::default())
    }

    /// Builds the BVH of a mesh with the given preset.
    ///
    /// # Errors
    /// As [`TriangleBvh::build`].
    pub fn build_with_preset(
        positions: &[Vec3],
        triangles: &[[u32; 3]],
        preset: BvhPreset,
    ) -> Result<Self, SpatialError> {
        let mut bvh = Self::empty(preset);
        bvh.rebuild(positions, triangles)?;
        Ok(bvh)
    }

    /// An index over no triangles; every query returns `None`.
    #[must_use]
    pub fn empty(preset: BvhPreset) -> Self {
        Self {
            bvh: Bvh2::default(),
            preset,
            vertex_count: 0,
            slot_triangles: Vec::new(),
            slot_corners: Vec::new(),
            depth: 0,
            boxes: Vec::new(),
            spare_nodes: Vec::new(),
            order_stack: Vec::new(),
            ploc: PlocBuilder::new(),
            reinsertion: ReinsertionOptimizer::default(),
        }
    }

    /// Rebuilds over a new mesh (a new topology), reusing this index's allocations.
    ///
    /// # Errors
    /// As [`TriangleBvh::build`]; on error the index is left as it was.
    pub fn rebuild(
        &mut self,
        positions: &[Vec3],
        triangles: &[[u32; 3]],
    ) -> Result<(), SpatialError> {
        validate_mesh(positions, triangles)?;
        self.vertex_count = positions.len();
        self.depth = 0;
        self.slot_triangles.clear();
        self.slot_corners.clear();
        if triangles.is_empty() {
            self.bvh.nodes.clear();
            self.bvh.primitive_indices.clear();
            self.bvh.parents.clear();
            self.bvh.primitives_to_nodes.clear();
            return Ok(());
        }

        self.boxes.clear();
        self.boxes.extend(triangles.iter().map(|&tri| {
            let [a, b, c] = gather(positions, tri);
            Aabb::new(a.min(b).min(c), a.max(b).max(c))
        }));
        let mut indices = std::mem::take(&mut self.bvh.primitive_indices);
        indices.clear();
        // Fits: validate_mesh checked the count against u32.
        indices.extend(0..triangles.len() as u32);

        // The steps of obvhs's `build_bvh2`, minus its debug-build validation
        // and with our builder and optimizer so their buffers are reused.
        let params = self.preset.params();
        self.ploc.build_with_bvh(
            &mut self.bvh,
            params.ploc_search_distance,
            &self.boxes,
            indices,
            params.sort_precision,
            params.search_depth_threshold,
        );
        self.reinsertion
            .run(&mut self.bvh, params.reinsertion_batch_ratio, None);
        collapse(
            &mut self.bvh,
            params.max_prims_per_leaf.clamp(1, 255),
            params.collapse_traversal_cost,
        );
        self.reinsertion.run(
            &mut self.bvh,
            params.reinsertion_batch_ratio
                * params.post_collapse_reinsertion_batch_ratio_multiplier,
            None,
        );
        self.depth = self.reorder_depth_first();
        // obvhs sizes the stacks of its own traversals from this, and its
        // on-stack ones silently drop entries when overflowed.
        self.bvh.max_depth = DEFAULT_MAX_STACK_DEPTH.max(self.depth + 1);

        self.slot_triangles.extend(
            self.bvh
                .primitive_indices
                .iter()
                .map(|&t| triangles[t as usize]),
        );
        self.slot_corners.extend(
            self.slot_triangles
                .iter()
                .map(|&tri| gather(positions, tri)),
        );
        Ok(())
    }

    /// Moves the vertices of the indexed mesh (same triangles, same vertex
    /// count) and refits every box bottom-up. The tree shape is kept, so query
    /// speed degrades only under large non-rigid motion; rebuild then.
    ///
    /// # Errors
    /// [`SpatialError::VertexCountMismatch`] if `positions` is not as long as the
    /// indexed mesh's, [`SpatialError::NonFiniteVertex`] for a bad position; on
    /// error the index is left as it was.
    pub fn refit(&mut self, positions: &[Vec3]) -> Result<(), SpatialError> {
        if positions.len() != self.vertex_count {
            return Err(SpatialError::VertexCountMismatch {
                expected: self.vertex_count,
                actual: positions.len(),
            });
        }
        validate_positions(positions)?;
        if self.bvh.nodes.is_empty() {
            return Ok(());
        }
        // Children sit after their parents, so a reverse sweep sees every child
        // before its parent. A leaf's box is the union over all its triangles.
        let nodes = &mut self.bvh.nodes;
        for node_id in (0..nodes.len()).rev() {
            let node = nodes[node_id];
            let aabb = if node.is_leaf() {
                let slots =
                    node.first_index as usize..(node.first_index + node.prim_count) as usize;
                let mut aabb = Aabb::empty();
                for (corners, &tri) in self.slot_corners[slots.clone()]
                    .iter_mut()
                    .zip(&self.slot_triangles[slots])
                {
                    *corners = gather(positions, tri);
                    let [a, b, c] = *corners;
                    aabb.min = aabb.min.min(a.min(b).min(c));
                    aabb.max = aabb.max.max(a.max(b).max(c));
                }
                aabb
            } else {
                let first = node.first_index as usize;
                nodes[first].aabb().union(nodes[first + 1].aabb())
            };
            nodes[node_id].set_aabb(aabb);
        }
        Ok(())
    }

    /// Number of triangles indexed.
    #[must_use]
    pub fn triangle_count(&self) -> usize {
        self.slot_triangles.len()
    }

    /// Number of vertices of the indexed mesh (what [`TriangleBvh::refit`] expects).
    #[must_use]
    pub fn vertex_count(&self) -> usize {
        self.vertex_count
    }

    /// Number of BVH nodes (0 for an empty mesh).
    #[must_use]
    pub fn node_count(&self) -> usize {
        self.bvh.nodes.len()
    }

    /// Edges from the root to the deepest leaf.
    #[must_use]
    pub fn depth(&self) -> usize {
        self.depth
    }

    /// The build preset.
    #[must_use]
    pub fn preset(&self) -> BvhPreset {
        self.preset
    }

    /// Bounding box of the mesh as `(min, max)`, or `None` if it is empty.
    #[must_use]
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        self.bvh
            .nodes
            .first()
            .map(|root| (root.aabb().min.into(), root.aabb().max.into()))
    }

    /// The nearest intersection of `origin + direction * t`, `0 <= t <= max_t`,
    /// with the surface (either face), or `None`. `t` is in units of
    /// `direction`'s length; a zero or non-finite direction hits nothing.
    ///
    /// Möller–Trumbore per triangle, so a ray through an edge or a vertex may
    /// slip between the two triangles sharing it (not watertight).
    #[must_use]
    pub fn cast_ray(&self, origin: Vec3, direction: Vec3, max_t: f32) -> Option<RayHit> {
        if self.bvh.nodes.is_empty() || !ray_is_valid(origin, direction, max_t) {
            return None;
        }
        let ray = SlabRay::new(origin.into(), direction.into());
        if self.depth <= INLINE_STACK {
            let mut stack = InlineStack {
                items: [(0.0, 0); INLINE_STACK],
                len: 0,
            };
            self.nearest_ray_hit(&mut stack, &ray, max_t)
        } else {
            self.nearest_ray_hit(&mut Vec::with_capacity(self.depth), &ray, max_t)
        }
    }

    /// Front-to-back walk for the nearest ray hit. Ours rather than obvhs's
    /// `ray_traverse`: its box test uses a finite stand-in for 1/0, so a ray
    /// with a zero direction component that runs in the plane of a box face
    /// (an axis-aligned ray through a vertex) misses that box.
    #[inline(always)]
    fn nearest_ray_hit<S: NodeStack>(
        &self,
        stack: &mut S,
        ray: &SlabRay,
        max_t: f32,
    ) -> Option<RayHit> {
        let nodes = &self.bvh.nodes;
        let root = nodes.first()?;
        let mut best_t = max_t;
        let mut best: Option<(Vec3A, usize)> = None;

        let mut node = root;
        let mut node_t = ray.entry(root.aabb());
        loop {
            if node_t <= best_t {
                if node.is_leaf() {
                    let first = node.first_index as usize;
                    let slots = first..first + node.prim_count as usize;
                    for (offset, &[a, b, c]) in self.slot_corners[slots].iter().enumerate() {
                        if let Some((t, w)) =
                            intersect_a(ray.origin, ray.direction, best_t, a, b, c)
                            && (t < best_t || best.is_none())
                        {
                            best_t = t;
                            best = Some((w, first + offset));
                        }
                    }
                } else {
                    let first = node.first_index as usize;
                    let (mut near_id, mut far_id) = (first, first + 1);
                    let mut near_t = ray.entry(nodes[near_id].aabb());
                    let mut far_t = ray.entry(nodes[far_id].aabb());
                    if far_t < near_t {
                        std::mem::swap(&mut near_id, &mut far_id);
                        std::mem::swap(&mut near_t, &mut far_t);
                    }
                    if far_t <= best_t {
                        stack.push((far_t, far_id as u32));
                    }
                    if near_t <= best_t {
                        node = &nodes[near_id];
                        node_t = near_t;
                        continue;
                    }
                }
            }
            match stack.pop() {
                Some((t, id)) => {
                    node = &nodes[id as usize];
                    node_t = t;
                }
                None => break,
            }
        }

        best.map(|(w, slot)| {
            let [a, b, c] = self.slot_corners[slot];
            RayHit {
                point: (a * w.x + b * w.y + c * w.z).into(),
                triangle: self.bvh.primitive_indices[slot],
                barycentric: w.into(),
                t: best_t,
            }
        })
    }

    /// Lays the nodes out in depth-first order and returns the tree depth.
    ///
    /// Parents then precede children, so refit is one reverse sweep, and a
    /// depth-first walk reads the array roughly front to back. obvhs's
    /// `reorder_in_stack_traversal_order` does the same but allocates fresh
    /// arrays each time; this swaps between two kept ones.
    fn reorder_depth_first(&mut self) -> usize {
        let old = &self.bvh.nodes;
        let new = &mut self.spare_nodes;
        let stack = &mut self.order_stack;
        new.clear();
        stack.clear();
        let Some(&root) = old.first() else {
            return 0;
        };
        new.push(root);
        let mut deepest = 0;
        if !root.is_leaf() {
            stack.push((0, 0));
        }
        // Each entry is an inner node already copied to `new` (its
        // first_index still pointing into `old`) and its depth.
        while let Some((parent, depth)) = stack.pop() {
            let old_first = new[parent as usize].first_index as usize;
            // Node counts fit u32: obvhs indexes nodes with u32.
            let new_first = new.len() as u32;
            new[parent as usize].first_index = new_first;
            new.push(old[old_first]);
            new.push(old[old_first + 1]);
            deepest = deepest.max(depth + 1);
            for child in [new_first + 1, new_first] {
                if !new[child as usize].is_leaf() {
                    stack.push((child, depth + 1));
                }
            }
        }
        std::mem::swap(&mut self.bvh.nodes, &mut self.spare_nodes);
        // Node ids changed: obvhs's optional caches are stale.
        self.bvh.parents.clear();
        self.bvh.primitives_to_nodes.clear();
        self.bvh.children_are_ordered_after_parents = true;
        deepest as usize
    }

    /// The closest-point walk. `stack` must hold `self.depth` entries.
    #[inline(always)]
    fn closest<S: NodeStack>(&self, stack: &mut S, p: Vec3A, max_dist: f32) -> Option<SurfaceHit> {
        let nodes = &self.bvh.nodes;
        let root = nodes.first()?;
        let pd = DVec3::from(Vec3::from(p));
        let exact = |slot: usize| {
            let [a, b, c] = self.slot_corners[slot].map(|v| DVec3::from(Vec3::from(v)));
            let (q, w) = closest_point_f64(pd, a, b, c);
            (pd.distance_squared(q), q, w)
        };
        let mut best_d2 = max_dist * max_dist;
        let mut best: Option<usize> = None;
        // f64 distance of `best`, computed only when a near tie needs it.
        let mut best_exact: Option<f64> = None;
        // An f32 closest point is off by a few ulps of the coordinates, which
        // is large next to a small distance: triangles and nodes within that
        // slack of the best stay in play, and near ties are settled in f64.
        let extent = root
            .aabb()
            .max
            .abs()
            .max(root.aabb().min.abs())
            .max_element();
        let slack = TIE_ULPS * f32::EPSILON * (p.abs().max_element() + extent);
        let widen = |d2: f32| {
            let d = d2.sqrt() + slack;
            d * d
        };
        let narrow = |d2: f32| {
            let d = (d2.sqrt() - slack).max(0.0);
            d * d
        };
        let mut reach_d2 = widen(best_d2);

        let mut node = root;
        let mut node_d2 = box_distance_squared(root.aabb(), p);
        loop {
            if node_d2 <= reach_d2 {
                if node.is_leaf() {
                    let first = node.first_index as usize;
                    let slots = first..first + node.prim_count as usize;
                    for (offset, &[a, b, c]) in self.slot_corners[slots].iter().enumerate() {
                        // The triangle's box bounds its distance from below and
                        // costs a fraction of the exact test; most fail it. (A
                        // lone triangle's box is the leaf's, already passed.)
                        if node.prim_count > 1 {
                            let lo = a.min(b).min(c);
                            let hi = a.max(b).max(c);
                            let gap = (lo - p).max(p - hi).max(Vec3A::ZERO);
                            if gap.length_squared() > reach_d2 {
                                continue;
                            }
                        }
                        // Then its plane, which rejects about half of the rest.
                        let Some((q, _)) = closest_point_within(p, a, b, c, reach_d2) else {
                            continue;
                        };
                        let d2 = p.distance_squared(q);
                        let slot = first + offset;
                        let take = match best {
                            // `<=` before the first hit: a surface at exactly
                            // max_dist is found.
                            None => d2 <= best_d2,
                            Some(_) if d2 < narrow(best_d2) => {
                                best_exact = None;
                                true
                            }
                            Some(current) if d2 <= reach_d2 => {
                                let incumbent = *best_exact.get_or_insert_with(|| exact(current).0);
                                let challenger = exact(slot).0;
                                let wins = challenger < incumbent;
                                if wins {
                                    best_exact = Some(challenger);
                                }
                                wins
                            }
                            Some(_) => false,
                        };
                        if take {
                            best = Some(slot);
                            best_d2 = d2;
                            reach_d2 = widen(best_d2);
                        }
                    }
                } else {
                    let first = node.first_index as usize;
                    let (mut near_id, mut far_id) = (first, first + 1);
                    let mut near_d2 = box_distance_squared(nodes[near_id].aabb(), p);
                    let mut far_d2 = box_distance_squared(nodes[far_id].aabb(), p);
                    if far_d2 < near_d2 {
                        std::mem::swap(&mut near_id, &mut far_id);
                        std::mem::swap(&mut near_d2, &mut far_d2);
                    }
                    if far_d2 <= reach_d2 {
                        // Node ids fit u32: obvhs stores them as u32.
                        stack.push((far_d2, far_id as u32));
                    }
                    if near_d2 <= reach_d2 {
                        node = &nodes[near_id];
                        node_d2 = near_d2;
                        continue;
                    }
                }
            }
            match stack.pop() {
                Some((d2, id)) => {
                    node = &nodes[id as usize];
                    node_d2 = d2;
                }
                None => break,
            }
        }

        // The winner is recomputed in f64 (see `exact.rs`).
        best.map(|slot| {
            let (d2, q, w) = exact(slot);
            SurfaceHit {
                point: q.as_vec3(),
                triangle: self.bvh.primitive_indices[slot],
                barycentric: w.as_vec3(),
                distance: d2.sqrt() as f32,
            }
        })
    }
}

/// Distances within this many f32 ulps of the coordinates' magnitude count as
/// tied in the f32 walk and are compared in f64.
const TIE_ULPS: f32 = 16.0;

impl SurfaceQuery for TriangleBvh {
    fn project_point_with_max_dist(&self, point: Vec3, max_dist: f32) -> Option<SurfaceHit> {
        if !point.is_finite() || max_dist.is_nan() || max_dist < 0.0 {
            return None;
        }
        let p = Vec3A::from(point);
        if self.depth <= INLINE_STACK {
            let mut stack = InlineStack {
                items: [(0.0, 0); INLINE_STACK],
                len: 0,
            };
            self.closest(&mut stack, p, max_dist)
        } else {
            self.closest(&mut Vec::with_capacity(self.depth), p, max_dist)
        }
    }
}

impl Clone for TriangleBvh {
    fn clone(&self) -> Self {
        Self {
            bvh: self.bvh.clone(),
            preset: self.preset,
            vertex_count: self.vertex_count,
            slot_triangles: self.slot_triangles.clone(),
            slot_corners: self.slot_corners.clone(),
            depth: self.depth,
            boxes: Vec::new(),
            spare_nodes: Vec::new(),
            order_stack: Vec::new(),
            ploc: PlocBuilder::new(),
            reinsertion: ReinsertionOptimizer::default(),
        }
    }
}

impl fmt::Debug for TriangleBvh {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("TriangleBvh")
            .field("preset", &self.preset)
            .field("triangles", &self.triangle_count())
            .field("vertices", &self.vertex_count)
            .field("nodes", &self.node_count())
            .field("depth", &self.depth)
            .finish_non_exhaustive()
    }
}

impl Default for TriangleBvh {
    fn default() -> Self {
        Self::empty(BvhPreset::default())
    }
}

/// Corner positions of a triangle whose indices were checked against `positions`.
#[inline]
fn gather(positions: &[Vec3], tri: [u32; 3]) -> [Vec3A; 3] {
    tri.map(|v| Vec3A::from(positions[v as usize]))
}

/// A ray prepared for slab tests against boxes.
struct SlabRay {
    origin: Vec3A,
    direction: Vec3A,
    /// 1 / direction on the axes where that is finite, 1 elsewhere.
    inv_direction: Vec3A,
    /// Axes along which the ray does not move (1/d would overflow).
    flat: glam::BVec3A,
}

impl SlabRay {
    fn new(origin: Vec3A, direction: Vec3A) -> Self {
        // Below this, 1/d overflows f32 and 0 * inf would give NaN.
        let flat = direction.abs().cmplt(Vec3A::splat(1e-30));
        let inv_direction = Vec3A::select(flat, Vec3A::ONE, direction.recip());
        Self {
            origin,
            direction,
            inv_direction,
            flat,
        }
    }

    /// Smallest `t >= 0` at which the ray is inside the closed box, or infinity.
    #[inline(always)]
    fn entry(&self, aabb: &Aabb) -> f32 {
        // On a flat axis the ray is inside the slab for all t, or never.
        let outside = (self.origin.cmplt(aabb.min) | self.origin.cmpgt(aabb.max)) & self.flat;
        if outside.any() {
            return f32::INFINITY;
        }
        let t1 = (aabb.min - self.origin) * self.inv_direction;
        let t2 = (aabb.max - self.origin) * self.inv_direction;
        let near = Vec3A::select(self.flat, Vec3A::NEG_INFINITY, t1.min(t2));
        let far = Vec3A::select(self.flat, Vec3A::INFINITY, t1.max(t2));
        let t_near = near.max_element().max(0.0);
        let t_far = far.min_element();
        if t_far >= t_near {
            t_near
        } else {
            f32::INFINITY
        }
    }
}

/// Squared distance from `p` to the box (zero inside).
#[inline(always)]
fn box_distance_squared(aabb: &Aabb, p: Vec3A) -> f32 {
    let d = (aabb.min - p).max(p - aabb.max).max(Vec3A::ZERO);
    d.length_squared()
}

/// The walk's stack of (lower bound², node index).
trait NodeStack {
    fn push(&mut self, item: (f32, u32));
    fn pop(&mut self) -> Option<(f32, u32)>;
}

struct InlineStack {
    items: [(f32, u32); INLINE_STACK],
    len: usize,
}

impl NodeStack for InlineStack {
    #[inline(always)]
    fn push(&mut self, item: (f32, u32)) {
        // Cannot overflow: the walk holds at most one entry per tree level
        // and this stack is used only when depth <= INLINE_STACK.
        self.items[self.len] = item;
        self.len += 1;
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<(f32, u32)> {
        self.len = self.len.checked_sub(1)?;
        Some(self.items[self.len])
    }
}

impl NodeStack for Vec<(f32, u32)> {
    #[inline(always)]
    fn push(&mut self, item: (f32, u32)) {
        Vec::push(self, item);
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<(f32, u32)> {
        Vec::pop(self)
    }
}
