//! Capture-like remeshing: a signed distance field of the posed source on a
//! voxel grid, surface nets over it, and every new vertex moved onto the
//! source surface so it can be carried by the source's skinning.

use std::collections::HashMap;

use glam::{IVec3, Vec3};
use voltrack_core::SurfaceLocation;
use voltrack_spatial::SurfaceQuery;

use crate::SynthError;
use crate::index::BuildIndex;
use crate::pseudo_normals::PseudoNormals;

/// Smallest barycentric weight a new vertex gets on its source triangle, so
/// that no new vertex lands on a source vertex or edge.
const MIN_WEIGHT: f32 = 0.01;

/// A rebuilt surface and where each of its vertices sits on the source mesh.
#[derive(Debug, Clone)]
pub struct Remeshed {
    /// Vertex positions (on the source surface).
    pub positions: Vec<Vec3>,
    /// Triangles, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
    /// Each vertex's triangle and weights on the source mesh.
    pub locations: Vec<SurfaceLocation>,
    /// The voxel edge used, in mesh units.
    pub voxel: f32,
}

impl Remeshed {
    /// Reorders the vertices by `order` (new vertex `i` is old vertex `order[i]`).
    pub fn reorder(&mut self, order: &[u32]) {
        let mut new_index = vec![0u32; order.len()];
        for (new, &old) in order.iter().enumerate() {
            new_index[old as usize] = new as u32;
        }
        self.positions = order.iter().map(|&o| self.positions[o as usize]).collect();
        self.locations = order.iter().map(|&o| self.locations[o as usize]).collect();
        for t in &mut self.triangles {
            *t = t.map(|v| new_index[v as usize]);
        }
    }
}

/// A regular grid of points `origin + h·(i, j, k)`.
struct Grid {
    origin: Vec3,
    h: f32,
    n: IVec3,
}

impl Grid {
    fn index(&self, p: IVec3) -> usize {
        (p.x + self.n.x * (p.y + self.n.y * p.z)) as usize
    }
    fn point(&self, p: IVec3) -> Vec3 {
        self.origin + p.as_vec3() * self.h
    }
    fn coords(&self, index: usize) -> IVec3 {
        let i = index as i32;
        IVec3::new(
            i % self.n.x,
            (i / self.n.x) % self.n.y,
            i / (self.n.x * self.n.y),
        )
    }
}

/// Bytes used per grid point (a distance and a band mark).
const BYTES_PER_POINT: u64 = 5;

/// The grid for a surface with bounds `lo..hi` at voxel `h`, or the refusal.
fn plan_grid(lo: Vec3, hi: Vec3, h: f32, max_grid_bytes: u64) -> Result<Grid, SynthError> {
    let pad = 3.0 * h;
    let origin = lo - Vec3::splat(pad);
    let cells = ((hi - lo + Vec3::splat(2.0 * pad)) / h).ceil();
    let dims = [
        cells.x as f64 + 1.0,
        cells.y as f64 + 1.0,
        cells.z as f64 + 1.0,
    ];
    let points = dims[0] * dims[1] * dims[2];
    let estimate = points * BYTES_PER_POINT as f64;
    // Grid coordinates are i32, and point indices must fit them too.
    if !estimate.is_finite() || estimate > max_grid_bytes as f64 || points >= f64::from(i32::MAX) {
        return Err(SynthError::GridTooLarge {
            voxel_mm: f64::from(h) * 1000.0,
            nx: dims[0] as usize,
            ny: dims[1] as usize,
            nz: dims[2] as usize,
            estimate_mib: (estimate / (1024.0 * 1024.0)).ceil() as u64,
            limit_mib: max_grid_bytes / (1024 * 1024),
        });
    }
    Ok(Grid {
        origin,
        h,
        n: IVec3::new(dims[0] as i32, dims[1] as i32, dims[2] as i32),
    })
}

/// Rebuilds the surface of a mesh at voxel edge `voxel` (mesh units).
///
/// `normals` must be built on `welded` triangles (see [`weld`]), which are
/// `triangles` with coincident vertices merged.
///
/// The signed distance is computed only within 1.5 voxels of the surface (the
/// band where sign changes can occur): the closest point comes from `query`,
/// the sign from the angle-weighted pseudo-normal there. Points beyond the
/// band are outside if a flood fill from the grid's border reaches them, else
/// inside, so every cell sees a complete field and the result is closed. Surface nets puts one
/// vertex in each cell the surface crosses and one quad across each crossing
/// edge; each vertex is then moved to its closest source point.
pub fn remesh_at<Q: SurfaceQuery>(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    welded: &[[u32; 3]],
    query: &Q,
    normals: &PseudoNormals,
    voxel: f32,
    max_grid_bytes: u64,
) -> Result<Remeshed, SynthError> {
    if !(voxel.is_finite() && voxel > 0.0) {
        return Err(SynthError::Invalid(format!(
            "the voxel size must be positive, not {voxel}"
        )));
    }
    let (lo, hi) = positions
        .iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        });
    let grid = plan_grid(lo, hi, voxel, max_grid_bytes)?;
    let total = (grid.n.x as usize) * (grid.n.y as usize) * (grid.n.z as usize);
    let band = 1.5 * voxel;

    // Mark the band: grid points near each triangle's bounding box.
    let mut sdf = vec![f32::NAN; total];
    let mut marked = vec![false; total];
    let mut band_points = Vec::new();
    for tri in triangles {
        let c = tri.map(|i| positions[i as usize]);
        let tlo = c[0].min(c[1]).min(c[2]) - Vec3::splat(band);
        let thi = c[0].max(c[1]).max(c[2]) + Vec3::splat(band);
        let a = ((tlo - grid.origin) / voxel)
            .ceil()
            .as_ivec3()
            .max(IVec3::ZERO);
        let b = ((thi - grid.origin) / voxel)
            .floor()
            .as_ivec3()
            .min(grid.n - IVec3::ONE);
        for z in a.z..=b.z {
            for y in a.y..=b.y {
                for x in a.x..=b.x {
                    let i = grid.index(IVec3::new(x, y, z));
                    if !marked[i] {
                        marked[i] = true;
                        band_points.push(i);
                    }
                }
            }
        }
    }
    for &i in &band_points {
        let p = grid.point(grid.coords(i));
        if let Some(hit) = query.project_point_with_max_dist(p, band) {
            let n = normals.at(welded, hit.triangle, hit.barycentric);
            let sign = if (p - hit.point).dot(n) < 0.0 {
                -1.0
            } else {
                1.0
            };
            sdf[i] = sign * hit.distance;
        }
    }

    // Points beyond the band get a sign too, so every cell has a complete
    // field and the surface closes even where the band's signs are wrong
    // (open or self-intersecting sources): those reached from the grid's
    // border without crossing the band are outside, the rest inside.
    let far = 2.0 * voxel;
    let mut stack: Vec<usize> = Vec::new();
    for z in 0..grid.n.z {
        for y in 0..grid.n.y {
            for x in 0..grid.n.x {
                let p = IVec3::new(x, y, z);
                if (p.cmpeq(IVec3::ZERO) | p.cmpeq(grid.n - IVec3::ONE)).any() {
                    let i = grid.index(p);
                    if sdf[i].is_nan() {
                        sdf[i] = far;
                        stack.push(i);
                    }
                }
            }
        }
    }
    while let Some(i) = stack.pop() {
        let p = grid.coords(i);
        for e in [
            IVec3::X,
            IVec3::Y,
            IVec3::Z,
            IVec3::NEG_X,
            IVec3::NEG_Y,
            IVec3::NEG_Z,
        ] {
            let q = p + e;
            if q.min_element() < 0 || q.cmpge(grid.n).any() {
                continue;
            }
            let j = grid.index(q);
            if sdf[j].is_nan() {
                sdf[j] = far;
                stack.push(j);
            }
        }
    }
    for v in &mut sdf {
        if v.is_nan() {
            *v = -far;
        }
    }

    // Crossing edges and the cells around them. Every crossing has a band
    // point at one end or the other (two points beyond the band on either
    // side of the surface would be joined by the fill).
    let axes = [IVec3::X, IVec3::Y, IVec3::Z];
    let mut edges: Vec<(usize, usize)> = Vec::new();
    band_points.sort_unstable();
    for &i in &band_points {
        let p = grid.coords(i);
        for (axis, e) in axes.iter().enumerate() {
            if p[axis] + 1 < grid.n[axis] {
                edges.push((i, axis));
            }
            // The edge arriving here, unless its start is a band point (then it is listed there).
            let back = p - *e;
            if back[axis] >= 0 && !marked[grid.index(back)] {
                edges.push((grid.index(back), axis));
            }
        }
    }
    drop(marked);
    edges.sort_unstable();
    struct Crossing {
        point: usize,
        axis: usize,
        inside_first: bool,
    }
    let mut crossings = Vec::new();
    let mut cells: HashMap<usize, (Vec3, u32)> = HashMap::new();
    for (i, axis) in edges {
        let s0 = sdf[i];
        let p = grid.coords(i);
        let e = axes[axis];
        let q = p + e;
        let s1 = sdf[grid.index(q)];
        if (s0 < 0.0) == (s1 < 0.0) {
            continue;
        }
        let t = s0 / (s0 - s1);
        let x = grid.point(p) + e.as_vec3() * (voxel * t);
        let (b, c) = ((axis + 1) % 3, (axis + 2) % 3);
        let around = quad_cells(p, b, c);
        // Padding keeps the surface away from the border, but a stray
        // far-away triangle could still reach it: skip such edges.
        if around
            .iter()
            .any(|cell| cell.min_element() < 0 || (*cell + IVec3::ONE).cmpge(grid.n).any())
        {
            continue;
        }
        for cell in around {
            let entry = cells.entry(grid.index(cell)).or_insert((Vec3::ZERO, 0));
            entry.0 += x;
            entry.1 += 1;
        }
        crossings.push(Crossing {
            point: i,
            axis,
            inside_first: s0 < 0.0,
        });
    }

    let mut cell_ids: Vec<usize> = cells.keys().copied().collect();
    cell_ids.sort_unstable();
    let vertex_of: HashMap<usize, u32> = cell_ids
        .iter()
        .enumerate()
        .map(|(v, &c)| (c, v as u32))
        .collect();
    let out_positions: Vec<Vec3> = cell_ids
        .iter()
        .map(|c| {
            let (sum, n) = cells[c];
            sum / n as f32
        })
        .collect();
    let mut out_triangles = Vec::with_capacity(crossings.len() * 2);
    for c in &crossings {
        let p = grid.coords(c.point);
        let (b, cc) = ((c.axis + 1) % 3, (c.axis + 2) % 3);
        let mut quad = quad_cells(p, b, cc).map(|cell| vertex_of[&grid.index(cell)]);
        if !c.inside_first {
            quad.reverse();
        }
        let [v0, v1, v2, v3] = quad;
        let d02 = out_positions[v0 as usize].distance_squared(out_positions[v2 as usize]);
        let d13 = out_positions[v1 as usize].distance_squared(out_positions[v3 as usize]);
        if d02 <= d13 {
            out_triangles.push([v0, v1, v2]);
            out_triangles.push([v0, v2, v3]);
        } else {
            out_triangles.push([v0, v1, v3]);
            out_triangles.push([v1, v2, v3]);
        }
    }

    let (mut out_positions, out_triangles) = drop_small_pieces(out_positions, out_triangles);

    // Move every vertex onto the source surface, a little inside its triangle.
    let mut locations = Vec::with_capacity(out_positions.len());
    for v in &mut out_positions {
        let hit = query
            .project_point_with_max_dist(*v, 3.0 * voxel)
            .or_else(|| query.project_point(*v));
        let Some(hit) = hit else {
            return Err(SynthError::Invalid("the source surface is empty".into()));
        };
        let w = hit.barycentric.max(Vec3::splat(MIN_WEIGHT));
        let w = w / (w.x + w.y + w.z);
        let location = SurfaceLocation {
            triangle: hit.triangle,
            barycentric: w,
        };
        let [i, j, k] = triangles[hit.triangle as usize];
        *v =
            positions[i as usize] * w.x + positions[j as usize] * w.y + positions[k as usize] * w.z;
        locations.push(location);
    }
    Ok(Remeshed {
        positions: out_positions,
        triangles: out_triangles,
        locations,
        voxel,
    })
}

/// Pieces smaller than this fraction of the largest are dropped: they are
/// bubbles inside self-intersecting sources, not surface a capture would see.
const SMALL_PIECE: f64 = 0.01;

/// Removes connected pieces with fewer than [`SMALL_PIECE`] of the largest's
/// vertices, and renumbers the vertices that remain.
fn drop_small_pieces(positions: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut parent: Vec<u32> = (0..positions.len() as u32).collect();
    fn root(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            let up = parent[parent[x as usize] as usize];
            parent[x as usize] = up;
            x = up;
        }
        x
    }
    for t in &triangles {
        for k in 1..3 {
            let (a, b) = (root(&mut parent, t[0]), root(&mut parent, t[k]));
            if a != b {
                parent[a as usize] = b;
            }
        }
    }
    let mut size = vec![0usize; positions.len()];
    for v in 0..positions.len() as u32 {
        size[root(&mut parent, v) as usize] += 1;
    }
    let largest = size.iter().copied().max().unwrap_or(0);
    let keep_from = (largest as f64 * SMALL_PIECE).ceil() as usize;
    let mut new_index = vec![u32::MAX; positions.len()];
    let mut kept = Vec::with_capacity(positions.len());
    for v in 0..positions.len() {
        if size[root(&mut parent, v as u32) as usize] >= keep_from {
            new_index[v] = kept.len() as u32;
            kept.push(positions[v]);
        }
    }
    let triangles = triangles
        .into_iter()
        .filter(|t| new_index[t[0] as usize] != u32::MAX)
        .map(|t| t.map(|v| new_index[v as usize]))
        .collect();
    (kept, triangles)
}

/// The four cells (by min corner) around the grid edge from `p` along the
/// third axis, counter-clockwise seen from that axis's positive side.
fn quad_cells(p: IVec3, b: usize, c: usize) -> [IVec3; 4] {
    let mut eb = IVec3::ZERO;
    eb[b] = 1;
    let mut ec = IVec3::ZERO;
    ec[c] = 1;
    [p - eb - ec, p - ec, p, p - eb]
}

/// `triangles` with vertices at identical positions merged (to the first of
/// them). Files split vertices along texture seams; unmerged, a seam looks
/// like an open border and its pseudo-normals give wrong signs.
#[must_use]
pub fn weld(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<[u32; 3]> {
    let mut first: HashMap<[u32; 3], u32> = HashMap::with_capacity(positions.len());
    let canonical: Vec<u32> = positions
        .iter()
        .enumerate()
        .map(|(i, p)| {
            // +0.0 and -0.0 are the same place.
            let key = (*p + Vec3::ZERO).to_array().map(f32::to_bits);
            *first.entry(key).or_insert(i as u32)
        })
        .collect();
    triangles
        .iter()
        .map(|t| t.map(|v| canonical[v as usize]))
        .collect()
}

/// Total area of a mesh.
#[must_use]
pub fn surface_area(positions: &[Vec3], triangles: &[[u32; 3]]) -> f32 {
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            0.5 * (b - a).cross(c - a).length()
        })
        .sum()
}

/// Rebuilds the surface with about `triangle_target` triangles, searching the
/// voxel size from `start_voxel` (or an estimate from the surface area): the
/// count of surface nets grows as 1/h², so each try rescales h by
/// √(count/target), until within 3 % or after eight tries (the closest wins).
pub fn remesh_to_target<Q: BuildIndex>(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    triangle_target: usize,
    start_voxel: Option<f32>,
    max_grid_bytes: u64,
) -> Result<Remeshed, SynthError> {
    if triangle_target < 8 {
        return Err(SynthError::Invalid(format!(
            "the triangle target must be at least 8, not {triangle_target}"
        )));
    }
    let query = Q::build_index(positions, triangles).map_err(|source| SynthError::Spatial {
        what: "the posed source mesh".into(),
        source,
    })?;
    let welded = weld(positions, triangles);
    let normals = PseudoNormals::new(positions, &welded);
    // About 1.5 crossing edges per h² of surface, two triangles each.
    let area = surface_area(positions, triangles);
    let mut h = start_voxel.unwrap_or_else(|| (3.0 * area / triangle_target as f32).sqrt());
    let mut best: Option<Remeshed> = None;
    for _ in 0..8 {
        let mesh = remesh_at(
            positions,
            triangles,
            &welded,
            &query,
            &normals,
            h,
            max_grid_bytes,
        )?;
        let count = mesh.triangles.len();
        let error = |n: usize| (n as f64 - triangle_target as f64).abs() / triangle_target as f64;
        let done = error(count) <= 0.03;
        let ratio = (count.max(1) as f32 / triangle_target as f32)
            .sqrt()
            .clamp(0.5, 2.0);
        if best
            .as_ref()
            .is_none_or(|b| error(count) < error(b.triangles.len()))
        {
            best = Some(mesh);
        }
        if done {
            break;
        }
        h *= ratio;
    }
    best.ok_or_else(|| SynthError::Invalid("remeshing did not run".into()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_pieces_are_dropped_and_vertices_renumbered() {
        // A fan of 300 triangles around vertex 0, and one lone triangle.
        let mut positions = vec![Vec3::ZERO];
        let mut triangles = Vec::new();
        for k in 0..301 {
            let a = k as f32 * 0.01;
            positions.push(Vec3::new(a.cos(), a.sin(), 0.0));
            if k > 0 {
                triangles.push([0, k, k + 1]);
            }
        }
        let lone = positions.len() as u32;
        positions.extend([
            Vec3::splat(5.0),
            Vec3::new(6.0, 5.0, 5.0),
            Vec3::new(5.0, 6.0, 5.0),
        ]);
        triangles.insert(7, [lone, lone + 1, lone + 2]);
        let (p, t) = drop_small_pieces(positions.clone(), triangles);
        assert_eq!(p.len(), 302);
        assert_eq!(t.len(), 300);
        assert!(t.iter().flatten().all(|&v| (v as usize) < p.len()));
        assert_eq!(p[..302], positions[..302]);
    }
}
