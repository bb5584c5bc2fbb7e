//! A glTF character: its node hierarchy, meshes, skins and animations, posed at any time.

use std::path::{Path, PathBuf};

use glam::{Mat4, Quat, Vec3};
use gltf::mesh::Mode;

use super::animation::{Channel, Clip, Curve, Interpolation, Property};
use super::buffers::{Buffers, parse};
use crate::IoError;

/// Largest vertex or key count read from one accessor, so a corrupt count
/// cannot make us allocate without bound.
const MAX_ELEMENTS: usize = 50_000_000;

/// A node's rest transform and place in the hierarchy.
#[derive(Debug, Clone)]
struct Node {
    name: String,
    translation: Vec3,
    rotation: Quat,
    scale: Vec3,
    parent: Option<usize>,
    /// Default morph-target weights of the node's mesh.
    weights: Vec<f32>,
}

/// The joints of one skin, by node, and their inverse bind matrices.
#[derive(Debug, Clone)]
struct PartSkin {
    joints: Vec<usize>,
    inverse_bind: Vec<Mat4>,
}

/// Per vertex: four indices into a skin's joints and their normalised weights.
type Influence = ([u16; 4], [f32; 4]);

/// One triangle primitive of a mesh node.
#[derive(Debug, Clone)]
struct Part {
    node: usize,
    skin: Option<PartSkin>,
    positions: Vec<Vec3>,
    /// Per vertex: four indices into `skin.joints` and their normalised weights.
    influences: Vec<Influence>,
    /// Position displacements of each morph target.
    morph_targets: Vec<Vec<Vec3>>,
}

/// The world transform of every node, and the morph weights, at one time.
#[derive(Debug, Clone)]
pub struct Pose {
    /// Clip time the pose was evaluated at, seconds.
    pub clip_time_s: f32,
    world: Vec<Mat4>,
    weights: Vec<Vec<f32>>,
}

impl Pose {
    /// World transform of node `node` (file index).
    #[must_use]
    pub fn node_world(&self, node: usize) -> Option<Mat4> {
        self.world.get(node).copied()
    }
}

/// A glTF 2.0 character: every triangle mesh of its scene merged into one
/// surface, posed by its first animation (or another one chosen with
/// [`Character::select_clip`]) and skinned with linear blend skinning.
#[derive(Debug, Clone)]
pub struct Character {
    path: PathBuf,
    nodes: Vec<Node>,
    /// Node indices, parents before children.
    order: Vec<usize>,
    parts: Vec<Part>,
    triangles: Vec<[u32; 3]>,
    vertex_count: usize,
    /// Nodes that are a joint of some skin, in first-skin order.
    skin_joints: Vec<usize>,
    clips: Vec<Clip>,
    clip: Option<usize>,
}

impl Character {
    /// Reads a `.glb` or `.gltf` file (external buffers are read beside it).
    pub fn load(path: &Path) -> Result<Self, IoError> {
        let bytes = std::fs::read(path).map_err(|source| IoError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::from_slice(&bytes, path)
    }

    /// Parses glTF or GLB bytes; `path` names the file in errors and locates external buffers.
    pub fn from_slice(bytes: &[u8], path: &Path) -> Result<Self, IoError> {
        let mut gltf = super::semantics::open(bytes, path)?;
        let buffers = Buffers::load(&mut gltf, path)?;
        build(&gltf.document, &buffers, path)
    }

    /// The file this character came from.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Number of vertices of the merged surface.
    #[must_use]
    pub fn vertex_count(&self) -> usize {
        self.vertex_count
    }

    /// Triangles of the merged surface (they never change).
    #[must_use]
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Whether some mesh is skinned.
    #[must_use]
    pub fn has_skin(&self) -> bool {
        !self.skin_joints.is_empty()
    }

    /// The selected animation, if the file has one.
    #[must_use]
    pub fn clip(&self) -> Option<&Clip> {
        self.clip.and_then(|c| self.clips.get(c))
    }

    /// Names of the file's animations.
    #[must_use]
    pub fn clip_names(&self) -> Vec<&str> {
        self.clips.iter().map(|c| c.name.as_str()).collect()
    }

    /// Selects the animation called `name`.
    pub fn select_clip(&mut self, name: &str) -> Result<(), IoError> {
        let index = self
            .clips
            .iter()
            .position(|c| c.name == name)
            .ok_or_else(|| IoError::Unsupported {
                path: self.path.clone(),
                message: format!(
                    "no animation is called `{name}`; the file has: {}",
                    self.clip_names().join(", ")
                ),
            })?;
        self.clip = Some(index);
        Ok(())
    }

    /// Fails, naming what is missing, unless the file has a skinned mesh.
    pub fn require_skin(&self) -> Result<(), IoError> {
        if self.has_skin() {
            Ok(())
        } else {
            Err(IoError::Unsupported {
                path: self.path.clone(),
                message:
                    "the file has no skin (no mesh node with `skin`), so it has no joints to pose"
                        .into(),
            })
        }
    }

    /// Fails, naming what is missing, unless the file has an animation.
    pub fn require_animation(&self) -> Result<(), IoError> {
        if self.clip().is_some() {
            Ok(())
        } else {
            Err(IoError::Unsupported {
                path: self.path.clone(),
                message: "the file has no animation; give an explicit frame count to repeat its static mesh".into(),
            })
        }
    }

    /// Names of the skin joints (node names; unnamed nodes are called `node <i>`).
    #[must_use]
    pub fn joint_names(&self) -> Vec<&str> {
        self.skin_joints
            .iter()
            .map(|&n| self.nodes[n].name.as_str())
            .collect()
    }

    /// For each skin joint, the index (into [`Character::joint_names`]) of its
    /// nearest ancestor that is also a skin joint.
    #[must_use]
    pub fn joint_parents(&self) -> Vec<Option<usize>> {
        self.skin_joints
            .iter()
            .map(|&n| {
                let mut up = self.nodes[n].parent;
                // The hierarchy is acyclic (checked at load), so this ends.
                while let Some(p) = up {
                    if let Some(j) = self.skin_joints.iter().position(|&s| s == p) {
                        return Some(j);
                    }
                    up = self.nodes[p].parent;
                }
                None
            })
            .collect()
    }

    /// The pose at sequence time `time_s`, the clip looping (see [`Clip::looped_time`]).
    /// Without an animation every time gives the rest pose.
    #[must_use]
    pub fn pose_at(&self, time_s: f64) -> Pose {
        let clip_time = self.clip().map_or(0.0, |c| c.looped_time(time_s));
        self.pose_at_clip_time(clip_time)
    }

    /// The pose at clip time `clip_time_s` (no looping; before the first key
    /// and after the last the curves hold their end values).
    #[must_use]
    pub fn pose_at_clip_time(&self, clip_time_s: f32) -> Pose {
        let mut local: Vec<(Vec3, Quat, Vec3)> = self
            .nodes
            .iter()
            .map(|n| (n.translation, n.rotation, n.scale))
            .collect();
        let mut weights: Vec<Vec<f32>> = self.nodes.iter().map(|n| n.weights.clone()).collect();
        if let Some(clip) = self.clip() {
            for channel in &clip.channels {
                let (Some(l), Some(w)) =
                    (local.get_mut(channel.node), weights.get_mut(channel.node))
                else {
                    continue;
                };
                match channel.property {
                    Property::Translation => l.0 = channel.curve.sample_vec3(clip_time_s),
                    Property::Rotation => l.1 = channel.curve.sample_quat(clip_time_s),
                    Property::Scale => l.2 = channel.curve.sample_vec3(clip_time_s),
                    Property::Weights => {
                        w.resize(channel.curve.width, 0.0);
                        channel.curve.sample_into(clip_time_s, w);
                    }
                }
            }
        }
        let mut world = vec![Mat4::IDENTITY; self.nodes.len()];
        for &n in &self.order {
            let (t, r, s) = local[n];
            let m = Mat4::from_scale_rotation_translation(s, r, t);
            world[n] = match self.nodes[n].parent {
                Some(p) => world[p] * m,
                None => m,
            };
        }
        Pose {
            clip_time_s,
            world,
            weights,
        }
    }

    /// Turns skin joint `joint` (an index into [`Character::joint_names`])
    /// and every node below it by `rotation`, given in world axes, about the
    /// joint's world position, as if the animation had rotated that joint a
    /// little more: the joint positions and the skinned surface follow.
    pub fn rotate_joint_subtree(&self, pose: &mut Pose, joint: usize, rotation: Quat) {
        let Some(&node) = self.skin_joints.get(joint) else {
            return;
        };
        let pivot = pose.world[node].w_axis.truncate();
        let turn = Mat4::from_translation(pivot)
            * Mat4::from_quat(rotation)
            * Mat4::from_translation(-pivot);
        let mut moved = vec![false; self.nodes.len()];
        // Parents come before children in `order`, so a node's flag follows its parent's.
        for &n in &self.order {
            moved[n] = n == node || self.nodes[n].parent.is_some_and(|p| moved[p]);
            if moved[n] {
                pose.world[n] = turn * pose.world[n];
            }
        }
    }

    /// World position of every skin joint (the origin of its node), in
    /// [`Character::joint_names`] order.
    #[must_use]
    pub fn joint_positions(&self, pose: &Pose) -> Vec<Vec3> {
        self.skin_joints
            .iter()
            .map(|&n| pose.world[n].w_axis.truncate())
            .collect()
    }

    /// World transform of every skin joint's node, in [`Character::joint_names`]
    /// order: the segment that starts at a joint (towards its children) moves
    /// with it, so `world(t) · world(0)⁻¹` is that segment's motion.
    #[must_use]
    pub fn joint_transforms(&self, pose: &Pose) -> Vec<Mat4> {
        self.skin_joints.iter().map(|&n| pose.world[n]).collect()
    }

    /// The posed surface: morph targets blended, then skinned vertices as
    /// `Σ wᵢ · jointWorldᵢ · inverseBindᵢ · p` (the mesh node's own transform
    /// ignored, as glTF requires), unskinned meshes moved by their node.
    pub fn posed_positions(&self, pose: &Pose, out: &mut Vec<Vec3>) {
        out.clear();
        out.reserve(self.vertex_count);
        let mut joint_matrices = Vec::new();
        for part in &self.parts {
            let morph = &pose.weights[part.node];
            let base = |i: usize| -> Vec3 {
                let mut p = part.positions[i];
                for (target, &w) in part.morph_targets.iter().zip(morph) {
                    if w != 0.0 {
                        p += target[i] * w;
                    }
                }
                p
            };
            match &part.skin {
                Some(skin) => {
                    joint_matrices.clear();
                    joint_matrices.extend(
                        skin.joints
                            .iter()
                            .zip(&skin.inverse_bind)
                            .map(|(&j, ib)| pose.world[j] * *ib),
                    );
                    for (i, (joints, weights)) in part.influences.iter().enumerate() {
                        let p = base(i);
                        let mut q = Vec3::ZERO;
                        for (&j, &w) in joints.iter().zip(weights) {
                            if w != 0.0 {
                                q += joint_matrices[usize::from(j)].transform_point3(p) * w;
                            }
                        }
                        out.push(q);
                    }
                }
                None => {
                    let m = pose.world[part.node];
                    out.extend((0..part.positions.len()).map(|i| m.transform_point3(base(i))));
                }
            }
        }
    }
}

fn node_name(node: &gltf::Node<'_>) -> String {
    node.name()
        .map_or_else(|| format!("node {}", node.index()), str::to_owned)
}

fn build(document: &gltf::Document, buffers: &Buffers, path: &Path) -> Result<Character, IoError> {
    let get = |b: gltf::Buffer<'_>| buffers.get(b);
    let mut nodes: Vec<Node> = document
        .nodes()
        .map(|n| {
            let (translation, rotation, scale) = n.transform().decomposed();
            Node {
                name: node_name(&n),
                translation: Vec3::from(translation),
                rotation: Quat::from_array(rotation).normalize(),
                scale: Vec3::from(scale),
                parent: None,
                weights: n
                    .weights()
                    .or_else(|| n.mesh().and_then(|m| m.weights()))
                    .map(<[f32]>::to_vec)
                    .unwrap_or_default(),
            }
        })
        .collect();
    for node in document.nodes() {
        for child in node.children() {
            let c = child.index();
            if nodes[c].parent.is_some() {
                return Err(parse(path, format!("node {c} has more than one parent")));
            }
            nodes[c].parent = Some(node.index());
        }
    }
    // Parents before children; a node left out sits on a cycle.
    let mut order: Vec<usize> = (0..nodes.len())
        .filter(|&n| nodes[n].parent.is_none())
        .collect();
    let mut next = 0;
    while next < order.len() {
        let n = order[next];
        next += 1;
        if let Some(node) = document.nodes().nth(n) {
            order.extend(node.children().map(|c| c.index()));
        }
    }
    if order.len() != nodes.len() {
        return Err(parse(path, "the node hierarchy has a cycle".into()));
    }

    // Mesh nodes of the scene (all nodes when there is no scene).
    let scene_nodes: Vec<usize> = match document
        .default_scene()
        .or_else(|| document.scenes().next())
    {
        Some(scene) => {
            let mut list: Vec<usize> = scene.nodes().map(|n| n.index()).collect();
            let mut i = 0;
            while i < list.len() {
                if let Some(node) = document.nodes().nth(list[i]) {
                    list.extend(node.children().map(|c| c.index()));
                }
                i += 1;
            }
            list
        }
        None => order.clone(),
    };

    let mut parts = Vec::new();
    let mut triangles = Vec::new();
    let mut vertex_count = 0usize;
    let mut skin_joints: Vec<usize> = Vec::new();
    for &n in &scene_nodes {
        let Some(node) = document.nodes().nth(n) else {
            continue;
        };
        let Some(mesh) = node.mesh() else { continue };
        let skin = match node.skin() {
            Some(skin) => {
                let joints: Vec<usize> = skin.joints().map(|j| j.index()).collect();
                let mut inverse_bind: Vec<Mat4> =
                    match skin.reader(get).read_inverse_bind_matrices() {
                        Some(iter) => iter.map(|m| Mat4::from_cols_array_2d(&m)).collect(),
                        None => vec![Mat4::IDENTITY; joints.len()],
                    };
                if inverse_bind.len() < joints.len() {
                    return Err(parse(
                        path,
                        format!(
                            "skin {} has {} joints but {} inverse bind matrices",
                            skin.index(),
                            joints.len(),
                            inverse_bind.len()
                        ),
                    ));
                }
                inverse_bind.truncate(joints.len());
                for &j in &joints {
                    if !skin_joints.contains(&j) {
                        skin_joints.push(j);
                    }
                }
                Some(PartSkin {
                    joints,
                    inverse_bind,
                })
            }
            None => None,
        };
        for primitive in mesh.primitives() {
            let what = format!(
                "mesh `{}` primitive {}",
                mesh.name().unwrap_or("unnamed"),
                primitive.index()
            );
            let reader = primitive.reader(get);
            let positions: Vec<Vec3> = reader
                .read_positions()
                .ok_or_else(|| parse(path, format!("{what} has no POSITION")))?
                .map(Vec3::from)
                .collect();
            let n_vertices = positions.len();
            if n_vertices > MAX_ELEMENTS || vertex_count + n_vertices > u32::MAX as usize {
                return Err(parse(
                    path,
                    format!("{what} has too many vertices ({n_vertices})"),
                ));
            }
            let indices: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..n_vertices as u32).collect(),
            };
            if let Some(bad) = indices.iter().find(|&&i| i as usize >= n_vertices) {
                return Err(parse(
                    path,
                    format!("{what}: index {bad} is beyond its {n_vertices} vertices"),
                ));
            }
            let local: Vec<[u32; 3]> = match primitive.mode() {
                Mode::Triangles => indices
                    .chunks_exact(3)
                    .map(|c| [c[0], c[1], c[2]])
                    .collect(),
                Mode::TriangleStrip => (2..indices.len())
                    .map(|k| {
                        if k % 2 == 0 {
                            [indices[k - 2], indices[k - 1], indices[k]]
                        } else {
                            [indices[k - 1], indices[k - 2], indices[k]]
                        }
                    })
                    .collect(),
                Mode::TriangleFan => (2..indices.len())
                    .map(|k| [indices[0], indices[k - 1], indices[k]])
                    .collect(),
                mode => {
                    tracing::debug!(
                        "{}: skipping {what}: {mode:?} is not a surface",
                        path.display()
                    );
                    continue;
                }
            };
            let influences = match &skin {
                Some(skin) => read_influences(&reader, n_vertices, skin.joints.len(), &what, path)?,
                None => Vec::new(),
            };
            let mut morph_targets = Vec::new();
            for (k, (target, _, _)) in reader.read_morph_targets().enumerate() {
                let d: Vec<Vec3> = match target {
                    Some(t) => t.map(Vec3::from).collect(),
                    None => vec![Vec3::ZERO; n_vertices],
                };
                if d.len() != n_vertices {
                    return Err(parse(
                        path,
                        format!(
                            "{what}: morph target {k} has {} positions, not {n_vertices}",
                            d.len()
                        ),
                    ));
                }
                morph_targets.push(d);
            }
            let offset = vertex_count as u32;
            triangles.extend(local.iter().map(|t| t.map(|i| i + offset)));
            vertex_count += n_vertices;
            parts.push(Part {
                node: n,
                skin: skin.clone(),
                positions,
                influences,
                morph_targets,
            });
        }
    }
    if triangles.is_empty() {
        return Err(parse(path, "the scene has no triangle mesh".into()));
    }

    let mut clips = Vec::new();
    for animation in document.animations() {
        let mut channels = Vec::new();
        for channel in animation.channels() {
            let target = channel.target();
            let node = target.node().index();
            let what = format!(
                "animation {} channel {}",
                animation.index(),
                channel.index()
            );
            let reader = channel.reader(get);
            let times_s: Vec<f32> = reader
                .read_inputs()
                .ok_or_else(|| parse(path, format!("{what} has no key times")))?
                .collect();
            if times_s.len() > MAX_ELEMENTS {
                return Err(parse(path, format!("{what} has too many keys")));
            }
            use gltf::animation::util::ReadOutputs;
            let (property, width, values): (Property, usize, Vec<f32>) = match reader.read_outputs()
            {
                Some(ReadOutputs::Translations(v)) => {
                    (Property::Translation, 3, v.flatten().collect())
                }
                Some(ReadOutputs::Rotations(v)) => {
                    (Property::Rotation, 4, v.into_f32().flatten().collect())
                }
                Some(ReadOutputs::Scales(v)) => (Property::Scale, 3, v.flatten().collect()),
                Some(ReadOutputs::MorphTargetWeights(v)) => {
                    let values: Vec<f32> = v.into_f32().collect();
                    let interpolation = Interpolation::from(channel.sampler().interpolation());
                    let per_key = if interpolation == Interpolation::CubicSpline {
                        3
                    } else {
                        1
                    };
                    let keys = times_s.len() * per_key;
                    let width = values.len().checked_div(keys).unwrap_or(0);
                    (Property::Weights, width, values)
                }
                None => return Err(parse(path, format!("{what} has no values"))),
            };
            let curve = Curve {
                times_s,
                values,
                width,
                interpolation: channel.sampler().interpolation().into(),
                rotation: property == Property::Rotation,
            };
            curve
                .check()
                .map_err(|m| parse(path, format!("{what}: {m}")))?;
            channels.push(Channel {
                node,
                property,
                curve,
            });
        }
        let start_s = channels
            .iter()
            .map(|c| c.curve.times_s[0])
            .fold(f32::INFINITY, f32::min);
        let end_s = channels
            .iter()
            .filter_map(|c| c.curve.times_s.last().copied())
            .fold(f32::NEG_INFINITY, f32::max);
        if channels.is_empty() {
            continue;
        }
        clips.push(Clip {
            name: animation
                .name()
                .map_or_else(|| format!("animation {}", animation.index()), str::to_owned),
            channels,
            start_s,
            end_s,
        });
    }
    // Rest-pose nodes could be given only as matrices; make sure they are usable.
    for node in &mut nodes {
        if !(node.translation.is_finite() && node.rotation.is_finite() && node.scale.is_finite()) {
            return Err(parse(
                path,
                format!("node `{}` has a non-finite transform", node.name),
            ));
        }
    }
    let clip = if clips.is_empty() { None } else { Some(0) };
    Ok(Character {
        path: path.to_owned(),
        nodes,
        order,
        parts,
        triangles,
        vertex_count,
        skin_joints,
        clips,
        clip,
    })
}

fn read_influences<'a, 's, F>(
    reader: &gltf::mesh::Reader<'a, 's, F>,
    n_vertices: usize,
    n_joints: usize,
    what: &str,
    path: &Path,
) -> Result<Vec<Influence>, IoError>
where
    F: Clone + Fn(gltf::Buffer<'a>) -> Option<&'s [u8]>,
{
    let joints: Vec<[u16; 4]> = reader
        .read_joints(0)
        .ok_or_else(|| parse(path, format!("{what} is skinned but has no JOINTS_0")))?
        .into_u16()
        .collect();
    let weights: Vec<[f32; 4]> = reader
        .read_weights(0)
        .ok_or_else(|| parse(path, format!("{what} is skinned but has no WEIGHTS_0")))?
        .into_f32()
        .collect();
    if joints.len() != n_vertices || weights.len() != n_vertices {
        return Err(parse(
            path,
            format!(
                "{what} has {n_vertices} vertices but {} JOINTS_0 and {} WEIGHTS_0 entries",
                joints.len(),
                weights.len()
            ),
        ));
    }
    joints
        .into_iter()
        .zip(weights)
        .enumerate()
        .map(|(v, (j, w))| {
            let mut w = w.map(|x| if x.is_finite() && x > 0.0 { x } else { 0.0 });
            for (&ji, wi) in j.iter().zip(&mut w) {
                if *wi != 0.0 && usize::from(ji) >= n_joints {
                    return Err(parse(
                        path,
                        format!("{what}: vertex {v} names joint {ji} but the skin has {n_joints}"),
                    ));
                }
            }
            let sum: f32 = w.iter().sum();
            if sum <= 0.0 {
                return Err(parse(
                    path,
                    format!("{what}: vertex {v} has no positive skin weight"),
                ));
            }
            Ok((j, w.map(|x| x / sum)))
        })
        .collect()
}
