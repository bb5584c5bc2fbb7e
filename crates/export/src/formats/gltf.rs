//! Binary glTF 2.0 (`.glb`): a node per marker, animated by translation.
//!
//! Every marker of the [marker table](crate::markers) (each joint centre, then
//! its `_a` and `_b` points) is a node under one `voltrack` node, with a
//! linear translation animation sampled at the tracked frame times; a joint
//! whose keyframes carry a segment rotation
//! ([`voltrack_core::JointKeyframe::rotation`]) also gets a rotation channel.
//! glTF is Y-up and in metres, as the trajectories are, so
//! [`ExportOptions::units`] and [`ExportOptions::up`] do not apply. The JSON
//! is built with serde_json and wrapped in the GLB container here.

use serde_json::json;

use crate::formats::TrajectoryWriter;
use crate::markers::MarkerTable;
use crate::{ExportOptions, Trajectories};

/// Writes `.glb`.
#[derive(Debug, Clone, Copy, Default)]
pub struct GlbWriter;

impl TrajectoryWriter for GlbWriter {
    fn name(&self) -> &'static str {
        "glb"
    }

    fn extension(&self) -> &'static str {
        "glb"
    }

    fn encode(&self, run: &Trajectories, _options: &ExportOptions) -> Result<Vec<u8>, String> {
        glb_bytes(run)
    }
}

const FLOAT: u32 = 5126;

/// The GLB bytes of `run`.
pub fn glb_bytes(run: &Trajectories) -> Result<Vec<u8>, String> {
    let table = MarkerTable::new(run);
    let n = table.frame_count();
    if n == 0 {
        return Err("no frames to write".into());
    }
    let times: Vec<f32> = table.times_s.iter().map(|&t| t as f32).collect();
    if times.windows(2).any(|w| w[1] <= w[0]) || times[0] < 0.0 {
        return Err("frame times must increase from 0 or later".into());
    }
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut push_view = |bin: &mut Vec<u8>, data: &[f32]| -> usize {
        let offset = bin.len();
        bin.extend(data.iter().flat_map(|v| v.to_le_bytes()));
        views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": data.len() * 4}));
        views.len() - 1
    };
    let time_view = push_view(&mut bin, &times);
    accessors.push(json!({
        "bufferView": time_view, "componentType": FLOAT, "count": n, "type": "SCALAR",
        "min": [times[0]], "max": [times[n - 1]],
    }));
    let mut nodes = vec![
        json!({"name": "voltrack", "children": (1..=table.markers.len()).collect::<Vec<_>>()}),
    ];
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    let rotations: std::collections::HashMap<&str, Vec<[f32; 4]>> = run
        .joints
        .iter()
        .filter(|j| j.keyframes.len() >= n && j.keyframes[..n].iter().all(|k| k.rotation.is_some()))
        .map(|j| {
            let q = j.keyframes[..n]
                .iter()
                .map(|k| k.rotation.unwrap_or_default().normalize().to_array())
                .collect();
            (j.name.as_str(), q)
        })
        .collect();
    for (m, marker) in table.markers.iter().enumerate() {
        let node = m + 1;
        let flat: Vec<f32> = marker.positions.iter().flat_map(|p| p.to_array()).collect();
        let view = push_view(&mut bin, &flat);
        accessors
            .push(json!({"bufferView": view, "componentType": FLOAT, "count": n, "type": "VEC3"}));
        samplers
            .push(json!({"input": 0, "output": accessors.len() - 1, "interpolation": "LINEAR"}));
        channels.push(
            json!({"sampler": samplers.len() - 1, "target": {"node": node, "path": "translation"}}),
        );
        let mut value = json!({"name": marker.name, "translation": marker.positions[0].to_array()});
        if let Some(q) = rotations.get(marker.name.as_str()) {
            let flat: Vec<f32> = q.iter().flatten().copied().collect();
            let view = push_view(&mut bin, &flat);
            accessors.push(
                json!({"bufferView": view, "componentType": FLOAT, "count": n, "type": "VEC4"}),
            );
            samplers.push(
                json!({"input": 0, "output": accessors.len() - 1, "interpolation": "LINEAR"}),
            );
            channels.push(json!({"sampler": samplers.len() - 1, "target": {"node": node, "path": "rotation"}}));
            value["rotation"] = json!(q[0]);
        }
        nodes.push(value);
    }
    let document = json!({
        "asset": {"version": "2.0", "generator": concat!("voltrack ", env!("CARGO_PKG_VERSION"))},
        "scene": 0,
        "scenes": [{"name": "trajectories", "nodes": [0]}],
        "nodes": nodes,
        "animations": [{"name": "tracked", "samplers": samplers, "channels": channels}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}],
    });
    let json = serde_json::to_vec(&document).map_err(|e| e.to_string())?;
    Ok(glb_container(json, bin))
}

/// The GLB container: 12-byte header, a JSON chunk (space-padded), a BIN chunk (zero-padded).
#[must_use]
pub fn glb_container(mut json: Vec<u8>, mut bin: Vec<u8>) -> Vec<u8> {
    json.resize(json.len().div_ceil(4) * 4, b' ');
    bin.resize(bin.len().div_ceil(4) * 4, 0);
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}
