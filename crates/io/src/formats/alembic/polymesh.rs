//! The PolyMesh (and SubD) schema: positions, face indices and face counts under `.geom`.

use glam::{DMat4, Vec3};

use super::archive::{AlembicArchive, Kind, Pod, Property, metadata_value};
use super::ogawa::Data;
use crate::IoError;

/// Schemas whose `.geom` holds `P`, `.faceIndices` and `.faceCounts`.
const MESH_SCHEMAS: [&str; 2] = ["AbcGeom_PolyMesh_v1", "AbcGeom_SubD_v1"];

/// A mesh object of an archive, as listed for choosing one.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AlembicMesh {
    /// Full object path, e.g. `/performer/bodyShape`.
    pub path: String,
    /// Number of samples (frames).
    pub sample_count: u64,
    /// Whether positions or connectivity change over the samples.
    pub animated: bool,
    /// Whether connectivity changes over the samples.
    pub changing_topology: bool,
}

/// Whether an object's metadata names a mesh schema.
pub(crate) fn is_mesh(metadata: &str) -> bool {
    metadata_value(metadata, "schema").is_some_and(|s| MESH_SCHEMAS.contains(&s))
}

/// The properties of one mesh object.
#[derive(Debug, Clone)]
pub(crate) struct PolyMesh {
    /// The object path.
    pub(crate) path: String,
    positions: Property,
    face_indices: Property,
    face_counts: Property,
    /// Number of samples: the largest count of the three properties.
    pub(crate) sample_count: u64,
    /// Time sampling of the positions.
    pub(crate) time_sampling: usize,
}

/// One sample's raw arrays, still in the file's bytes.
pub(crate) struct MeshSample<'a> {
    /// `f32 x 3` per vertex.
    pub(crate) positions: &'a [u8],
    /// `i32` per face corner.
    pub(crate) face_indices: Data<'a>,
    /// `i32` per face.
    pub(crate) face_counts: Data<'a>,
}

impl PolyMesh {
    /// Reads the schema of mesh object `object`.
    pub(crate) fn new(archive: &AlembicArchive, object: usize) -> Result<Self, IoError> {
        let obj = &archive.objects()[object];
        let path = obj.path.clone();
        let top = archive.compound(obj.properties, &path)?;
        let geom = top
            .iter()
            .find(|p| p.name == ".geom" && p.kind == Kind::Compound)
            .ok_or_else(|| archive.fail(&path, "the mesh has no .geom compound"))?;
        let geom_at = format!("{path} .geom");
        let props = archive.compound_of(geom, &geom_at)?;
        let find = |name: &str, pod: Pod, extent: usize| -> Result<Property, IoError> {
            let at = format!("{path} .geom/{name}");
            let p = props
                .iter()
                .find(|p| p.name == name)
                .ok_or_else(|| archive.fail(&geom_at, format!("the mesh has no {name}")))?;
            if p.kind != Kind::Array || p.pod != pod || p.extent != extent {
                return Err(archive.fail(
                    &at,
                    format!(
                        "expected an array of {pod:?} x {extent}, found a {:?} of {:?} x {}",
                        p.kind, p.pod, p.extent
                    ),
                ));
            }
            Ok(p.clone())
        };
        let positions = find("P", Pod::F32, 3)?;
        let face_indices = find(".faceIndices", Pod::I32, 1)?;
        let face_counts = find(".faceCounts", Pod::I32, 1)?;
        let sample_count = positions
            .num_samples
            .max(face_indices.num_samples)
            .max(face_counts.num_samples);
        Ok(Self {
            time_sampling: positions.time_sampling,
            path,
            positions,
            face_indices,
            face_counts,
            sample_count,
        })
    }

    /// Whether connectivity can change between samples.
    pub(crate) fn changing_topology(&self) -> bool {
        self.face_indices.stored_samples() > 1 || self.face_counts.stored_samples() > 1
    }

    /// Whether anything changes between samples.
    pub(crate) fn animated(&self) -> bool {
        self.changing_topology() || self.positions.stored_samples() > 1
    }

    /// The raw arrays of sample `i`. A property with fewer samples repeats its last.
    pub(crate) fn sample<'a>(
        &self,
        archive: &'a AlembicArchive,
        i: u64,
    ) -> Result<MeshSample<'a>, IoError> {
        let read = |p: &Property, elem: usize| -> Result<Data<'a>, IoError> {
            let at = format!("{} .geom/{}", self.path, p.name);
            if p.num_samples == 0 {
                return Err(archive.fail(&at, "the property has no samples"));
            }
            let d = archive.sample(p, i.min(p.num_samples - 1), &at)?;
            if d.bytes.len() % elem != 0 {
                return Err(archive.fail(
                    &at,
                    format!(
                        "sample {i} has {} bytes, not a whole number of {elem}-byte elements",
                        d.bytes.len()
                    ),
                ));
            }
            Ok(d)
        };
        Ok(MeshSample {
            positions: read(&self.positions, 12)?.bytes,
            face_indices: read(&self.face_indices, 4)?,
            face_counts: read(&self.face_counts, 4)?,
        })
    }
}

impl AlembicArchive {
    /// Every PolyMesh (or SubD) object of the archive, in hierarchy order.
    pub fn list_meshes(&self) -> Result<Vec<AlembicMesh>, IoError> {
        self.mesh_objects()
            .map(|i| {
                let m = PolyMesh::new(self, i)?;
                Ok(AlembicMesh {
                    path: m.path.clone(),
                    sample_count: m.sample_count,
                    animated: m.animated(),
                    changing_topology: m.changing_topology(),
                })
            })
            .collect()
    }

    /// Indices of the mesh objects.
    pub(crate) fn mesh_objects(&self) -> impl Iterator<Item = usize> + '_ {
        self.objects()
            .iter()
            .enumerate()
            .filter(|(_, o)| is_mesh(&o.metadata))
            .map(|(i, _)| i)
    }
}

/// Decodes `f32 x 3` positions, moved into world space by `world` when given.
pub(crate) fn decode_positions(bytes: &[u8], world: Option<&DMat4>, out: &mut Vec<Vec3>) {
    out.clear();
    // Whole 12-byte chunks only; a partial tail was rejected when the sample was read.
    let (chunks, _) = bytes.as_chunks::<12>();
    let f = |c: &[u8; 12], k: usize| f32::from_le_bytes([c[k], c[k + 1], c[k + 2], c[k + 3]]);
    let points = chunks.iter().map(|c| Vec3::new(f(c, 0), f(c, 4), f(c, 8)));
    match world {
        None => out.extend(points),
        Some(m) => out.extend(points.map(|p| m.transform_point3(p.as_dvec3()).as_vec3())),
    }
}

/// Fan-triangulates the faces, reversing Alembic's clockwise winding: face
/// `[f0, f1, .., fn]` gives triangles `(f0, f(k+1), fk)`. Faces of fewer than three
/// corners produce nothing.
pub(crate) fn triangulate(
    face_indices: &[u8],
    face_counts: &[u8],
    vertex_count: usize,
    out: &mut Vec<[u32; 3]>,
) -> Result<(), String> {
    out.clear();
    let (indices, _) = face_indices.as_chunks::<4>();
    let (counts, _) = face_counts.as_chunks::<4>();
    let index_count = indices.len();
    let mut corners = 0usize;
    let mut triangles = 0usize;
    for (face, &c) in counts.iter().enumerate() {
        let n = i32::from_le_bytes(c);
        let n = usize::try_from(n).map_err(|_| format!("face {face} has {n} corners"))?;
        corners = corners.saturating_add(n);
        triangles += n.saturating_sub(2);
        if corners > index_count {
            return Err(format!(
                "the face counts need more than the {index_count} face indices (at face {face})"
            ));
        }
    }
    if corners != index_count {
        return Err(format!(
            "the face counts add up to {corners} corners but there are {index_count} face indices"
        ));
    }
    // Negative indices become huge as u32, so one comparison checks both ends.
    let limit = u32::try_from(vertex_count).unwrap_or(u32::MAX);
    if let Some((k, &bad)) = indices
        .iter()
        .enumerate()
        .find(|&(_, &i)| u32::from_le_bytes(i) >= limit)
    {
        return Err(format!(
            "face index {k} is {} but the mesh has {vertex_count} vertices",
            i32::from_le_bytes(bad)
        ));
    }
    out.reserve(triangles);
    let mut rest = indices;
    for &c in counts {
        // Checked above: non-negative, and the running sum stays within the indices.
        let (face, tail) = rest.split_at(i32::from_le_bytes(c) as usize);
        rest = tail;
        if let [first, others @ ..] = face {
            let first = u32::from_le_bytes(*first);
            out.extend(
                others
                    .windows(2)
                    .map(|w| [first, u32::from_le_bytes(w[1]), u32::from_le_bytes(w[0])]),
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn le(v: &[i32]) -> Vec<u8> {
        v.iter().flat_map(|x| x.to_le_bytes()).collect()
    }

    #[test]
    fn fans_and_reverses_winding() {
        let mut out = Vec::new();
        triangulate(
            &le(&[0, 1, 2, 3, 4, 5, 6, 1, 0]),
            &le(&[4, 3, 2]),
            7,
            &mut out,
        )
        .unwrap();
        assert_eq!(out, [[0, 2, 1], [0, 3, 2], [4, 6, 5]]);
    }

    #[test]
    fn rejects_inconsistent_faces() {
        let mut out = Vec::new();
        assert!(triangulate(&le(&[0, 1, 2]), &le(&[4]), 3, &mut out).is_err());
        assert!(triangulate(&le(&[0, 1, 2, 0]), &le(&[3]), 3, &mut out).is_err());
        assert!(triangulate(&le(&[0, 1, 3]), &le(&[3]), 3, &mut out).is_err());
        assert!(triangulate(&le(&[0, -1, 2]), &le(&[3]), 3, &mut out).is_err());
        assert!(triangulate(&le(&[0, 1, 2]), &le(&[-3, 6]), 3, &mut out).is_err());
        assert!(triangulate(&le(&[0, 1, 2]), &le(&[i32::MAX, i32::MAX]), 3, &mut out).is_err());
    }
}
