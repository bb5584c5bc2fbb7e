//! The binary frame payload the page reads.
//!
//! Little endian throughout, 32-byte header, then the arrays, so the page can
//! view them in place as `Float32Array` and `Uint32Array`:
//!
//! | bytes | content |
//! |---|---|
//! | 0..4 | magic `VTF1` |
//! | 4..8 | frame index, u32 |
//! | 8..16 | time in seconds, f64 |
//! | 16..20 | vertex count *n*, u32 |
//! | 20..24 | triangle count *m*, u32 |
//! | 24..32 | reserved, zero |
//! | 32.. | positions, 3·*n* f32 (x, y, z per vertex) |
//! | then | triangles, 3·*m* u32 (vertex indices) |

use voltrack_core::MeshFrame;

/// The payload's first four bytes.
pub const MAGIC: &[u8; 4] = b"VTF1";
/// Bytes before the positions.
pub const HEADER_BYTES: usize = 32;

/// Encodes `frame` as described in the module docs.
#[must_use]
pub fn encode_frame(frame: &MeshFrame) -> Vec<u8> {
    let n = frame.positions.len();
    let m = frame.triangles.len();
    let mut out = Vec::with_capacity(HEADER_BYTES + 12 * (n + m));
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&(frame.frame_index as u32).to_le_bytes());
    out.extend_from_slice(&frame.time_s.to_le_bytes());
    out.extend_from_slice(&(n as u32).to_le_bytes());
    out.extend_from_slice(&(m as u32).to_le_bytes());
    out.extend_from_slice(&[0; 8]);
    for p in &frame.positions {
        for c in p.to_array() {
            out.extend_from_slice(&c.to_le_bytes());
        }
    }
    for t in &frame.triangles {
        for i in t {
            out.extend_from_slice(&i.to_le_bytes());
        }
    }
    out
}

/// A decoded payload: what the page sees.
#[derive(Debug, Clone, PartialEq)]
pub struct DecodedFrame {
    /// Frame index.
    pub frame_index: u32,
    /// Time, seconds.
    pub time_s: f64,
    /// Vertex positions.
    pub positions: Vec<[f32; 3]>,
    /// Triangles.
    pub triangles: Vec<[u32; 3]>,
}

/// Decodes a payload (for tests and tools); `None` if it is malformed.
#[must_use]
pub fn decode_frame(bytes: &[u8]) -> Option<DecodedFrame> {
    let word = |at: usize| -> Option<[u8; 4]> { bytes.get(at..at + 4)?.try_into().ok() };
    if bytes.get(..4)? != MAGIC {
        return None;
    }
    let frame_index = u32::from_le_bytes(word(4)?);
    let time_s = f64::from_le_bytes(bytes.get(8..16)?.try_into().ok()?);
    let n = u32::from_le_bytes(word(16)?) as usize;
    let m = u32::from_le_bytes(word(20)?) as usize;
    if bytes.len() != HEADER_BYTES + 12 * (n + m) {
        return None;
    }
    let triple =
        |at: usize| -> Option<[[u8; 4]; 3]> { Some([word(at)?, word(at + 4)?, word(at + 8)?]) };
    let positions = (0..n)
        .map(|i| triple(HEADER_BYTES + 12 * i).map(|w| w.map(f32::from_le_bytes)))
        .collect::<Option<_>>()?;
    let start = HEADER_BYTES + 12 * n;
    let triangles = (0..m)
        .map(|i| triple(start + 12 * i).map(|w| w.map(u32::from_le_bytes)))
        .collect::<Option<_>>()?;
    Some(DecodedFrame {
        frame_index,
        time_s,
        positions,
        triangles,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn payload_round_trips_and_rejects_truncation() {
        let frame = MeshFrame {
            positions: vec![Vec3::new(1.5, -2.0, 0.25), Vec3::X, Vec3::Y],
            triangles: vec![[0, 1, 2]],
            topology: voltrack_core::TopologyKey(0),
            frame_index: 7,
            time_s: 0.25,
            origin: String::new(),
        };
        let bytes = encode_frame(&frame);
        assert_eq!(bytes.len(), HEADER_BYTES + 12 * 4);
        let decoded = decode_frame(&bytes).unwrap();
        assert_eq!(decoded.frame_index, 7);
        assert_eq!(decoded.time_s, 0.25);
        assert_eq!(decoded.positions[0], [1.5, -2.0, 0.25]);
        assert_eq!(decoded.triangles, [[0, 1, 2]]);
        assert_eq!(decode_frame(&bytes[..bytes.len() - 1]), None);
    }
}
