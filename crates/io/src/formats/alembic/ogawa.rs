//! The Ogawa container: a DAG of groups (child references) and data blocks (byte strings).
//!
//! Everything read here is bounds-checked against the file length; errors are plain
//! messages that the archive layer prefixes with the object or property being read.

use std::fs::File;
use std::ops::Deref;

/// Bytes of the header: magic, frozen flag, version, root offset.
const HEADER_LEN: u64 = 16;
/// Bit 63 of a child reference marks a data block.
const DATA_BIT: u64 = 1 << 63;

/// The archive's bytes: a read-only map of the file, or a buffer given by the caller.
pub(crate) enum Bytes {
    /// A memory-mapped file; pages are read only when a sample touches them.
    Mapped(memmap2::Mmap),
    /// Bytes held in memory (in-memory archives, fuzzing).
    Owned(Vec<u8>),
}

impl Bytes {
    /// Maps `file` read-only.
    pub(crate) fn map(file: &File) -> std::io::Result<Self> {
        // SAFETY: the map is read-only and private to this process. Another process
        // truncating or rewriting the file while it is mapped is outside the reader's
        // control (as with any mmap-based reader); every read is bounds-checked against
        // the length seen at mapping time.
        #[allow(unsafe_code)]
        let map = unsafe { memmap2::Mmap::map(file)? };
        Ok(Self::Mapped(map))
    }
}

impl Deref for Bytes {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match self {
            Self::Mapped(m) => m,
            Self::Owned(v) => v,
        }
    }
}

/// A child reference of a group.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Node {
    /// A group with no children (stored as reference 0).
    EmptyGroup,
    /// A group record at this offset.
    Group(u64),
    /// A data block of size 0 (stored as the bare high bit).
    EmptyData,
    /// A data record at this offset.
    Data(u64),
}

impl Node {
    fn from_raw(raw: u64) -> Self {
        match raw {
            0 => Self::EmptyGroup,
            DATA_BIT => Self::EmptyData,
            r if r & DATA_BIT != 0 => Self::Data(r & !DATA_BIT),
            r => Self::Group(r),
        }
    }

    /// Whether the node is a group (empty or not).
    pub(crate) fn is_group(self) -> bool {
        matches!(self, Self::EmptyGroup | Self::Group(_))
    }
}

/// A group record: where its child references start and how many there are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Group {
    /// Offset of the record (0 for the empty group).
    pub(crate) pos: u64,
    /// Number of children.
    pub(crate) len: u64,
}

/// A data block's payload and its identity.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Data<'a> {
    /// Offset of the record, `None` for empty data. Identical samples share a block,
    /// so equal offsets mean equal contents.
    pub(crate) pos: Option<u64>,
    /// The payload.
    pub(crate) bytes: &'a [u8],
}

/// An Ogawa file, checked at the header.
pub(crate) struct Container {
    bytes: Bytes,
    root: u64,
    frozen: bool,
}

/// Reads a little-endian u64 at `pos`.
pub(crate) fn u64_at(bytes: &[u8], pos: u64) -> Result<u64, String> {
    let start = usize::try_from(pos).map_err(|_| format!("offset {pos} is beyond the file"))?;
    let chunk = start
        .checked_add(8)
        .and_then(|end| bytes.get(start..end))
        .ok_or_else(|| {
            format!(
                "8 bytes at offset {pos} run past the end of the file ({} bytes)",
                bytes.len()
            )
        })?;
    let mut word = [0u8; 8];
    word.copy_from_slice(chunk);
    Ok(u64::from_le_bytes(word))
}

impl Container {
    /// Checks the header of `bytes`. HDF5 archives are recognised by the caller.
    pub(crate) fn new(bytes: Bytes) -> Result<Self, String> {
        let len = bytes.len() as u64;
        if len < HEADER_LEN {
            return Err(format!(
                "the file has {len} bytes, fewer than the 16-byte Ogawa header"
            ));
        }
        if &bytes[0..5] != b"Ogawa" {
            return Err("not an Ogawa archive (the file does not start with \"Ogawa\")".into());
        }
        let frozen = bytes[5] == 0xFF;
        let version = u16::from_be_bytes([bytes[6], bytes[7]]);
        if version != 1 {
            return Err(format!(
                "Ogawa format version {version} is not supported (only 1)"
            ));
        }
        let root = u64_at(&bytes, 8)?;
        Ok(Self {
            bytes,
            root,
            frozen,
        })
    }

    /// Whether the writer closed the file cleanly.
    pub(crate) fn frozen(&self) -> bool {
        self.frozen
    }

    /// Length of the file in bytes.
    pub(crate) fn len(&self) -> u64 {
        self.bytes.len() as u64
    }

    /// The root group.
    pub(crate) fn root(&self) -> Result<Group, String> {
        if self.root == 0 {
            return Err("the root group offset is 0 (the file was never finished)".into());
        }
        self.group(Node::Group(self.root))
    }

    /// Reads a group record.
    pub(crate) fn group(&self, node: Node) -> Result<Group, String> {
        let pos = match node {
            Node::EmptyGroup => return Ok(Group { pos: 0, len: 0 }),
            Node::Group(pos) => pos,
            Node::Data(_) | Node::EmptyData => return Err("expected a group, found data".into()),
        };
        self.check_offset(pos)?;
        let len = u64_at(&self.bytes, pos)?;
        // The child list must fit in the file after the count.
        let room = (self.len() - pos - 8) / 8;
        if len == 0 || len > room {
            return Err(format!(
                "the group at offset {pos} claims {len} children, but only {room} fit in the file"
            ));
        }
        Ok(Group { pos, len })
    }

    /// Child `i` of `group`.
    pub(crate) fn child(&self, group: Group, i: u64) -> Result<Node, String> {
        if i >= group.len {
            return Err(format!(
                "child {i} was asked of a group with {} children",
                group.len
            ));
        }
        // In range: `group()` checked that all children fit in the file.
        let raw = u64_at(&self.bytes, group.pos + 8 + 8 * i)?;
        let node = Node::from_raw(raw);
        if let Node::Group(p) | Node::Data(p) = node {
            if p == group.pos {
                return Err(format!("the group at offset {p} contains itself"));
            }
            self.check_offset(p)?;
        }
        Ok(node)
    }

    /// Reads a data record.
    pub(crate) fn data(&self, node: Node) -> Result<Data<'_>, String> {
        let pos = match node {
            Node::EmptyData => {
                return Ok(Data {
                    pos: None,
                    bytes: &[],
                });
            }
            Node::Data(pos) => pos,
            Node::Group(_) | Node::EmptyGroup => return Err("expected data, found a group".into()),
        };
        self.check_offset(pos)?;
        let size = u64_at(&self.bytes, pos)?;
        let avail = self.len() - pos - 8;
        if size > avail {
            return Err(format!(
                "the data block at offset {pos} claims {size} bytes, but only {avail} remain in the file"
            ));
        }
        // Both ends fit in the file, whose length fits in usize.
        let start = (pos + 8) as usize;
        let bytes = &self.bytes[start..start + size as usize];
        Ok(Data {
            pos: Some(pos),
            bytes,
        })
    }

    /// A record must lie after the header with room for its 8-byte count.
    fn check_offset(&self, pos: u64) -> Result<(), String> {
        if pos < HEADER_LEN || pos.checked_add(8).is_none_or(|end| end > self.len()) {
            return Err(format!(
                "offset {pos} is outside the file ({} bytes)",
                self.len()
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(body: &[u8], root: u64) -> Vec<u8> {
        let mut v = b"Ogawa\xff\x00\x01".to_vec();
        v.extend_from_slice(&root.to_le_bytes());
        v.extend_from_slice(body);
        v
    }

    #[test]
    fn reads_groups_and_data_with_bounds() {
        // data at 16: 3 bytes; group at 27: 2 children (the data, empty group).
        let mut body = 3u64.to_le_bytes().to_vec();
        body.extend_from_slice(b"abc");
        body.extend_from_slice(&2u64.to_le_bytes());
        body.extend_from_slice(&(16 | DATA_BIT).to_le_bytes());
        body.extend_from_slice(&0u64.to_le_bytes());
        let c = Container::new(Bytes::Owned(file(&body, 27))).unwrap();
        let root = c.root().unwrap();
        assert_eq!(root.len, 2);
        let d = c.data(c.child(root, 0).unwrap()).unwrap();
        assert_eq!(d.bytes, b"abc");
        assert_eq!(d.pos, Some(16));
        assert_eq!(c.child(root, 1).unwrap(), Node::EmptyGroup);
        assert!(c.child(root, 2).is_err());
    }

    #[test]
    fn rejects_oversized_counts_and_self_reference() {
        let mut body = u64::MAX.to_le_bytes().to_vec();
        body.extend_from_slice(&1u64.to_le_bytes());
        let c = Container::new(Bytes::Owned(file(&body, 16))).unwrap();
        assert!(c.root().unwrap_err().contains("claims"));
        assert!(c.data(Node::Data(16)).unwrap_err().contains("claims"));
        let mut body = 1u64.to_le_bytes().to_vec();
        body.extend_from_slice(&16u64.to_le_bytes());
        let c = Container::new(Bytes::Owned(file(&body, 16))).unwrap();
        let root = c.root().unwrap();
        assert!(c.child(root, 0).unwrap_err().contains("itself"));
    }

    #[test]
    fn rejects_bad_headers() {
        assert!(Container::new(Bytes::Owned(b"Ogawa".to_vec())).is_err());
        let mut v = file(&[], 0);
        v[7] = 2;
        assert!(Container::new(Bytes::Owned(v)).is_err());
        let c = Container::new(Bytes::Owned(file(&[], 0))).unwrap();
        assert!(c.root().is_err());
    }
}
