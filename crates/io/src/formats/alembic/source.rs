//! [`AlembicSource`]: one mesh of an archive as a [`FrameSource`], decoded frame by frame.

use std::path::{Path, PathBuf};

use voltrack_core::{MeshFrame, TopologyKey};

use super::archive::AlembicArchive;
use super::polymesh::{PolyMesh, decode_positions, triangulate};
use super::xform::XformChain;
use crate::{FrameSource, IoError, validate_frame};

/// The connectivity of the previous frame, to reuse when the next shares it.
struct Topology {
    /// Data-block offsets of `.faceIndices` and `.faceCounts`: the archive stores
    /// identical samples once, so equal offsets mean identical connectivity.
    blocks: (Option<u64>, Option<u64>),
    vertex_count: usize,
    key: TopologyKey,
    triangles: Vec<[u32; 3]>,
}

/// A PolyMesh of an Alembic (Ogawa) archive, read as a sequence of frames.
///
/// Vertices come out in world space (parent Xforms applied at each sample's time),
/// triangles counter-clockwise. Frame `i` is sample `i` of the mesh, at the time the
/// archive's time sampling gives it (seconds, on the archive's clock).
pub struct AlembicSource {
    archive: AlembicArchive,
    mesh: PolyMesh,
    chain: XformChain,
    origin: String,
    next: u64,
    /// Set after a structural error: later samples would fail the same way.
    fused: bool,
    topology: Option<Topology>,
}

impl AlembicSource {
    /// Opens `path` and picks the mesh at object path `object`, or by default the only
    /// animated PolyMesh (else the only PolyMesh).
    pub fn open(path: &Path, object: Option<&str>) -> Result<Self, IoError> {
        Self::from_archive(AlembicArchive::open(path)?, object)
    }

    /// Like [`open`](Self::open) on an archive held in memory; `name` stands for the
    /// file in messages.
    pub fn from_bytes(
        bytes: Vec<u8>,
        name: impl Into<PathBuf>,
        object: Option<&str>,
    ) -> Result<Self, IoError> {
        Self::from_archive(AlembicArchive::from_bytes(bytes, name)?, object)
    }

    /// Picks a mesh of an opened archive, as [`open`](Self::open) does.
    pub fn from_archive(archive: AlembicArchive, object: Option<&str>) -> Result<Self, IoError> {
        let index = choose_mesh(&archive, object)?;
        let mesh = PolyMesh::new(&archive, index)?;
        let chain = XformChain::new(&archive, index)?;
        let origin = format!("{}:{}", archive.path().display(), mesh.path);
        Ok(Self {
            archive,
            mesh,
            chain,
            origin,
            next: 0,
            fused: false,
            topology: None,
        })
    }

    /// Full path of the mesh being read.
    pub fn mesh_path(&self) -> &str {
        &self.mesh.path
    }

    /// The archive.
    pub fn archive(&self) -> &AlembicArchive {
        &self.archive
    }

    /// Number of frames (samples of the mesh).
    pub fn frame_count(&self) -> u64 {
        self.mesh.sample_count
    }

    /// Decodes frame `index`.
    pub fn read_frame(&mut self, index: u64) -> Result<MeshFrame, IoError> {
        let frame_index = usize::try_from(index).unwrap_or(usize::MAX);
        let archive = &self.archive;
        let time_s = archive
            .time_sampling(self.mesh.time_sampling)
            .sample_time_s(index)
            .ok_or_else(|| {
                archive.fail(
                    &format!("{} .geom/P", self.mesh.path),
                    format!("its acyclic time sampling has no time for sample {index}"),
                )
            })?;
        let sample = self.mesh.sample(archive, index)?;
        let world = if self.chain.is_empty() {
            None
        } else {
            Some(self.chain.world(archive, time_s)?)
        };
        let mut positions = Vec::new();
        decode_positions(sample.positions, world.as_ref(), &mut positions);

        let blocks = (sample.face_indices.pos, sample.face_counts.pos);
        let same = self.topology.as_ref().is_some_and(|t| {
            t.vertex_count == positions.len()
                && (t.blocks == blocks
                    // A writer that does not share blocks: compare the bytes themselves.
                    || self.previous_bytes_equal(t, &sample))
        });
        let reused = match &mut self.topology {
            Some(t) if same => {
                t.blocks = blocks;
                true
            }
            _ => false,
        };
        if !reused {
            let mut triangles = Vec::new();
            triangulate(
                sample.face_indices.bytes,
                sample.face_counts.bytes,
                positions.len(),
                &mut triangles,
            )
            .map_err(|message| IoError::InvalidFrame {
                frame: frame_index,
                origin: self.origin.clone(),
                message,
            })?;
            let key = self
                .topology
                .as_ref()
                .map_or(TopologyKey(0), |t| TopologyKey(t.key.0 + 1));
            self.topology = Some(Topology {
                blocks,
                vertex_count: positions.len(),
                key,
                triangles,
            });
        }
        let (triangles, topology) = self
            .topology
            .as_ref()
            .map(|t| (t.triangles.clone(), t.key))
            .unwrap_or_default();
        let frame = MeshFrame {
            positions,
            triangles,
            topology,
            frame_index,
            time_s,
            origin: self.origin.clone(),
        };
        validate_frame(&frame)?;
        Ok(frame)
    }

    fn previous_bytes_equal(&self, t: &Topology, sample: &super::polymesh::MeshSample<'_>) -> bool {
        let data = |pos: Option<u64>| self.archive.block_payload(pos);
        data(t.blocks.0) == Some(sample.face_indices.bytes)
            && data(t.blocks.1) == Some(sample.face_counts.bytes)
    }
}

impl FrameSource for AlembicSource {
    fn next_frame(&mut self) -> Option<Result<MeshFrame, IoError>> {
        if self.fused || self.next >= self.mesh.sample_count {
            return None;
        }
        let index = self.next;
        self.next += 1;
        let result = self.read_frame(index);
        if matches!(result, Err(IoError::Alembic { .. })) {
            self.fused = true;
        }
        Some(result)
    }

    fn frame_count_hint(&self) -> Option<usize> {
        usize::try_from(self.mesh.sample_count).ok()
    }

    fn describe(&self) -> String {
        format!(
            "Alembic mesh {} in {} ({} samples)",
            self.mesh.path,
            self.archive.path().display(),
            self.mesh.sample_count
        )
    }
}

/// Resolves the mesh to read: by path, or the only animated mesh, or the only mesh.
fn choose_mesh(archive: &AlembicArchive, object: Option<&str>) -> Result<usize, IoError> {
    let meshes: Vec<usize> = archive.mesh_objects().collect();
    let paths = |list: &[usize]| {
        list.iter()
            .map(|&i| archive.objects()[i].path.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    if let Some(wanted) = object {
        let found = archive.objects().iter().position(|o| o.path == wanted);
        return match found {
            Some(i) if meshes.contains(&i) => Ok(i),
            Some(_) => Err(archive.fail(
                wanted,
                format!("the object is not a PolyMesh; meshes: {}", paths(&meshes)),
            )),
            None => Err(archive.fail(
                wanted,
                format!("no such object; meshes: {}", paths(&meshes)),
            )),
        };
    }
    match meshes.as_slice() {
        [] => return Err(archive.fail("archive", "the archive has no PolyMesh")),
        [only] => return Ok(*only),
        _ => {}
    }
    let mut animated = Vec::new();
    for &i in &meshes {
        if PolyMesh::new(archive, i)?.animated() {
            animated.push(i);
        }
    }
    let choose = |reason: String, list: &[usize]| IoError::ChooseObject {
        path: archive.path().to_owned(),
        reason,
        candidates: list
            .iter()
            .map(|&i| archive.objects()[i].path.clone())
            .collect(),
    };
    match animated.as_slice() {
        [only] => Ok(*only),
        [] => Err(choose(
            format!("{} PolyMeshes and none animated", meshes.len()),
            &meshes,
        )),
        _ => Err(choose(
            format!("{} animated PolyMeshes", animated.len()),
            &animated,
        )),
    }
}
