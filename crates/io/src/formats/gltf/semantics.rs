//! The shapes glTF 2.0 requires of the accessors the reader reads.
//!
//! The gltf crate's readers assume them (a `WEIGHTS_0` accessor declared
//! `SCALAR` makes its `VEC4` reader assert, an `I8` one reach
//! `unreachable!`), and it does not validate animation targets (an unknown
//! path or node index panics when read), so a file that breaks them must be
//! refused first, with the accessor or channel named.

use std::path::Path;

use gltf::Semantic;
use gltf::accessor::{DataType, Dimensions};
use gltf::animation::Property;
use gltf::json::validation::Checked;

use super::buffers::parse;
use crate::IoError;

/// What a use of an accessor allows.
struct Allowed {
    dimensions: &'static [Dimensions],
    types: &'static [DataType],
}

const FLOAT: &[DataType] = &[DataType::F32];
const VEC3: &[Dimensions] = &[Dimensions::Vec3];
const VEC4: &[Dimensions] = &[Dimensions::Vec4];
const SCALAR: &[Dimensions] = &[Dimensions::Scalar];

/// Every animated property may be stored normalized except translation and scale.
const NORMALIZED_OR_FLOAT: &[DataType] = &[
    DataType::F32,
    DataType::I8,
    DataType::U8,
    DataType::I16,
    DataType::U16,
];

fn check(
    accessor: &gltf::Accessor<'_>,
    allowed: &Allowed,
    what: &str,
    path: &Path,
) -> Result<(), IoError> {
    let (dimensions, data_type) = (accessor.dimensions(), accessor.data_type());
    if allowed.dimensions.contains(&dimensions) && allowed.types.contains(&data_type) {
        return Ok(());
    }
    Err(parse(
        path,
        format!(
            "accessor {} ({what}) is {dimensions:?} of {data_type:?}; glTF requires {:?} of {:?}",
            accessor.index(),
            allowed.dimensions,
            allowed.types
        ),
    ))
}

/// Parses glTF or GLB bytes and validates them as the gltf crate does, after
/// the one check its validation skips: a primitive's `POSITION` accessor
/// index is used unchecked there (an index past the accessors panicked).
pub(crate) fn open(bytes: &[u8], path: &Path) -> Result<gltf::Gltf, IoError> {
    use gltf::json::validation::Validate;
    let gltf =
        gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| parse(path, e.to_string()))?;
    let root = gltf.document.as_json();
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            for (semantic, index) in &primitive.attributes {
                if index.value() >= root.accessors.len() {
                    let semantic = match semantic {
                        Checked::Valid(s) => format!("{s:?}"),
                        Checked::Invalid => "(unknown)".to_owned(),
                    };
                    return Err(parse(
                        path,
                        format!(
                            "mesh {m} primitive {p}: attribute {semantic} names accessor {}, but the file has {}",
                            index.value(),
                            root.accessors.len()
                        ),
                    ));
                }
            }
        }
    }
    let mut errors = Vec::new();
    root.validate(root, gltf::json::Path::new, &mut |at, error| {
        errors.push(format!("{}: {error}", at()));
    });
    if let Some(first) = errors.first() {
        return Err(parse(
            path,
            format!("invalid glTF: {first} ({} problems in all)", errors.len()),
        ));
    }
    Ok(gltf)
}

/// Animation channel targets, which the gltf crate does not validate
/// (`Target::node` and `Target::property` unwrap): a node index in range and
/// a known property.
fn check_targets(document: &gltf::Document, path: &Path) -> Result<(), IoError> {
    let nodes = document.as_json().nodes.len();
    for (a, animation) in document.as_json().animations.iter().enumerate() {
        for (c, channel) in animation.channels.iter().enumerate() {
            let node = channel.target.node.value();
            if node >= nodes {
                return Err(parse(
                    path,
                    format!(
                        "animation {a} channel {c} targets node {node}, but the file has {nodes} nodes"
                    ),
                ));
            }
            if !matches!(channel.target.path, Checked::Valid(_)) {
                return Err(parse(
                    path,
                    format!(
                        "animation {a} channel {c} animates an unknown property (glTF knows translation, rotation, scale and weights)"
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Checks every accessor the reader reads against the use it is put to.
pub(crate) fn check_semantics(document: &gltf::Document, path: &Path) -> Result<(), IoError> {
    check_targets(document, path)?;
    for mesh in document.meshes() {
        for primitive in mesh.primitives() {
            let at = format!("mesh {} primitive {}", mesh.index(), primitive.index());
            for (semantic, accessor) in primitive.attributes() {
                let allowed = match semantic {
                    Semantic::Positions => Allowed {
                        dimensions: VEC3,
                        types: FLOAT,
                    },
                    Semantic::Joints(_) => Allowed {
                        dimensions: VEC4,
                        types: &[DataType::U8, DataType::U16],
                    },
                    Semantic::Weights(_) => Allowed {
                        dimensions: VEC4,
                        types: &[DataType::F32, DataType::U8, DataType::U16],
                    },
                    // Not read.
                    _ => continue,
                };
                check(&accessor, &allowed, &format!("{semantic:?} of {at}"), path)?;
            }
            if let Some(indices) = primitive.indices() {
                let allowed = Allowed {
                    dimensions: SCALAR,
                    types: &[DataType::U8, DataType::U16, DataType::U32],
                };
                check(&indices, &allowed, &format!("indices of {at}"), path)?;
            }
            for (k, target) in primitive.morph_targets().enumerate() {
                if let Some(positions) = target.positions() {
                    let allowed = Allowed {
                        dimensions: VEC3,
                        types: FLOAT,
                    };
                    check(
                        &positions,
                        &allowed,
                        &format!("morph target {k} positions of {at}"),
                        path,
                    )?;
                }
            }
        }
    }
    for skin in document.skins() {
        if let Some(matrices) = skin.inverse_bind_matrices() {
            let allowed = Allowed {
                dimensions: &[Dimensions::Mat4],
                types: FLOAT,
            };
            let what = format!("inverse bind matrices of skin {}", skin.index());
            check(&matrices, &allowed, &what, path)?;
        }
    }
    for animation in document.animations() {
        for channel in animation.channels() {
            let sampler = channel.sampler();
            let at = format!(
                "animation {} channel {}",
                animation.index(),
                channel.index()
            );
            let input = Allowed {
                dimensions: SCALAR,
                types: FLOAT,
            };
            check(&sampler.input(), &input, &format!("times of {at}"), path)?;
            let output = match channel.target().property() {
                Property::Translation | Property::Scale => Allowed {
                    dimensions: VEC3,
                    types: FLOAT,
                },
                Property::Rotation => Allowed {
                    dimensions: VEC4,
                    types: NORMALIZED_OR_FLOAT,
                },
                Property::MorphTargetWeights => Allowed {
                    dimensions: SCALAR,
                    types: NORMALIZED_OR_FLOAT,
                },
            };
            check(&sampler.output(), &output, &format!("values of {at}"), path)?;
        }
    }
    Ok(())
}
