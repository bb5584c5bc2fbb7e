//! The Xform schema: stacks of transform ops, and the chain of parents above a mesh.
//!
//! Alembic (Imath) multiplies row vectors, `p' = p * M`; glam multiplies column vectors,
//! so every matrix here is the transpose of Alembic's and products run the other way.

use glam::{DMat4, DVec3};

use super::archive::{AlembicArchive, Kind, Pod, Property, metadata_value};
use crate::IoError;

/// One Xform object's properties.
#[derive(Debug, Clone)]
struct Xform {
    path: String,
    ops: Option<Property>,
    vals: Option<Property>,
    inherits: Option<Property>,
    sample_count: u64,
    time_sampling: usize,
}

impl Xform {
    /// Reads the `.xform` compound of object `object`, or `None` if it is not an Xform.
    fn new(archive: &AlembicArchive, object: usize) -> Result<Option<Self>, IoError> {
        let obj = &archive.objects()[object];
        let is_xform = metadata_value(&obj.metadata, "schema")
            .is_some_and(|s| s.starts_with("AbcGeom_Xform_v"));
        if !is_xform {
            return Ok(None);
        }
        let path = obj.path.clone();
        let top = archive.compound(obj.properties, &path)?;
        let Some(xform) = top.iter().find(|p| p.name == ".xform") else {
            return Err(archive.fail(&path, "the Xform has no .xform compound"));
        };
        let props = archive.compound_of(xform, &format!("{path} .xform"))?;
        let get = |name: &str| props.iter().find(|p| p.name == name).cloned();
        let (ops, vals, inherits) = (get(".ops"), get(".vals"), get(".inherits"));
        let at = |name: &str| format!("{path} .xform/{name}");
        if let Some(p) = &ops
            && (p.kind != Kind::Scalar || p.pod != Pod::U8)
        {
            return Err(archive.fail(&at(".ops"), "expected a scalar of u8 op codes"));
        }
        if let Some(p) = &vals
            && (p.kind == Kind::Compound || p.pod != Pod::F64)
        {
            return Err(archive.fail(&at(".vals"), "expected f64 channel values"));
        }
        if let Some(p) = &inherits
            && (p.kind != Kind::Scalar || p.pod != Pod::Bool || p.extent != 1)
        {
            return Err(archive.fail(&at(".inherits"), "expected a scalar bool"));
        }
        // `.ops` always uses the identity sampling; the schema's own is that of `.vals`.
        let timed = vals.as_ref().or(inherits.as_ref());
        Ok(Some(Self {
            sample_count: timed.map_or(1, |p| p.num_samples),
            time_sampling: timed.map_or(0, |p| p.time_sampling),
            path,
            ops,
            vals,
            inherits,
        }))
    }

    /// The local matrix nearest `time_s`, and whether it applies on top of its parent's.
    fn local(&self, archive: &AlembicArchive, time_s: f64) -> Result<(DMat4, bool), IoError> {
        let i = archive
            .time_sampling(self.time_sampling)
            .near_index(time_s, self.sample_count);
        let at = |name: &str| format!("{} .xform/{name}", self.path);
        let read = |p: &Property| {
            // A property with fewer samples holds its last value.
            let i = i.min(p.num_samples.saturating_sub(1));
            archive.sample(p, i, &at(&p.name))
        };
        let inherits = match &self.inherits {
            Some(p) if p.num_samples > 0 => read(p)?.bytes.first().is_none_or(|&b| b != 0),
            _ => true,
        };
        let ops: &[u8] = match &self.ops {
            Some(p) if p.num_samples > 0 => read(p)?.bytes,
            _ => &[],
        };
        let vals: Vec<f64> = match &self.vals {
            Some(p) if p.num_samples > 0 => {
                let bytes = read(p)?.bytes;
                if bytes.len() % 8 != 0 {
                    return Err(archive.fail(&at(".vals"), "the values are not whole f64s"));
                }
                bytes
                    .chunks_exact(8)
                    .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
                    .collect()
            }
            _ => return Ok((DMat4::IDENTITY, inherits)),
        };
        let matrix = compose(ops, &vals).map_err(|m| archive.fail(&at(".ops"), m))?;
        Ok((matrix, inherits))
    }
}

/// Builds the local matrix of an op stack from its channel values.
fn compose(ops: &[u8], vals: &[f64]) -> Result<DMat4, String> {
    let mut m = DMat4::IDENTITY;
    let mut rest = vals;
    for (k, &op) in ops.iter().enumerate() {
        let channels = match op >> 4 {
            0 | 1 => 3,
            2 => 4,
            3 => 16,
            4..=6 => 1,
            t => return Err(format!("op {k} has unknown type {t}")),
        };
        if rest.len() < channels {
            return Err(format!(
                "the ops need more than the {} channel values stored",
                vals.len()
            ));
        }
        let (v, tail) = rest.split_at(channels);
        rest = tail;
        let op_matrix = match op >> 4 {
            0 => DMat4::from_scale(DVec3::new(v[0], v[1], v[2])),
            1 => DMat4::from_translation(DVec3::new(v[0], v[1], v[2])),
            2 => {
                let axis = DVec3::new(v[0], v[1], v[2]);
                if axis.length_squared() == 0.0 {
                    DMat4::IDENTITY
                } else {
                    DMat4::from_axis_angle(axis.normalize(), v[3].to_radians())
                }
            }
            // Row-major with translation in 12..14: read column-major, that is the transpose.
            3 => DMat4::from_cols_slice(v),
            4 => DMat4::from_rotation_x(v[0].to_radians()),
            5 => DMat4::from_rotation_y(v[0].to_radians()),
            _ => DMat4::from_rotation_z(v[0].to_radians()),
        };
        // Alembic: M = op * M (row vectors), so the last op touches the point first.
        m *= op_matrix;
    }
    if !rest.is_empty() {
        return Err(format!(
            "{} channel values are stored but the ops use {}",
            vals.len(),
            vals.len() - rest.len()
        ));
    }
    Ok(m)
}

/// The Xforms above a mesh, nearest first, up to the first that does not inherit.
#[derive(Debug, Clone, Default)]
pub(crate) struct XformChain {
    links: Vec<Xform>,
}

impl XformChain {
    /// Collects the Xform ancestors of `object`.
    pub(crate) fn new(archive: &AlembicArchive, object: usize) -> Result<Self, IoError> {
        let mut links = Vec::new();
        let objects = archive.objects();
        // Parents precede children in the object list, so this climb ends.
        let mut parent = objects[object].parent;
        while let Some(p) = parent {
            if let Some(x) = Xform::new(archive, p)? {
                links.push(x);
            }
            parent = objects[p].parent.filter(|&q| q < p);
        }
        Ok(Self { links })
    }

    /// Whether there is no Xform at all above the mesh.
    pub(crate) fn is_empty(&self) -> bool {
        self.links.is_empty()
    }

    /// The object-to-world matrix at `time_s`.
    pub(crate) fn world(&self, archive: &AlembicArchive, time_s: f64) -> Result<DMat4, IoError> {
        let mut m = DMat4::IDENTITY;
        for link in &self.links {
            let (local, inherits) = link.local(archive, time_s)?;
            m = local * m;
            if !inherits {
                break;
            }
        }
        Ok(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn last_op_applies_first() {
        // translate (1,0,0) then scale 2: p' = T * S * p.
        let m = compose(&[0x10, 0x00], &[1.0, 0.0, 0.0, 2.0, 2.0, 2.0]).unwrap();
        let p = m.transform_point3(DVec3::new(1.0, 1.0, 1.0));
        assert!((p - DVec3::new(3.0, 2.0, 2.0)).length() < 1e-12);
        // rotateY 90 degrees takes +X to -Z.
        let m = compose(&[0x50], &[90.0]).unwrap();
        let p = m.transform_point3(DVec3::X);
        assert!((p - DVec3::new(0.0, 0.0, -1.0)).length() < 1e-12);
    }

    #[test]
    fn matrix_op_is_row_major() {
        let mut v = [0.0; 16];
        for i in 0..4 {
            v[i * 5] = 1.0;
        }
        v[12] = 4.0;
        let m = compose(&[0x30], &v).unwrap();
        assert!((m.transform_point3(DVec3::ZERO) - DVec3::new(4.0, 0.0, 0.0)).length() < 1e-12);
    }

    #[test]
    fn channel_count_must_match() {
        assert!(compose(&[0x10], &[1.0]).is_err());
        assert!(compose(&[0x10], &[1.0; 4]).is_err());
        assert!(compose(&[0xF0], &[1.0; 3]).is_err());
    }
}
