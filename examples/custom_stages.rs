//! Plugging your own stages into a voltrack pipeline.
//!
//! The published method snaps each point to the closest surface point of its
//! constant-acceleration prediction. Here two stages are replaced:
//!
//! - Snap: the nearest *vertex* to the prediction (a brute-force scan);
//! - Project: a constant-velocity prediction, p(t+1) = c(t) + v(t).
//!
//! Both are plain bevy systems placed in their stage by the builder; the Load,
//! RebuildIndex, Centroid and Keyframe stages stay the defaults.
//!
//! ```text
//! cargo run --release --example custom_stages [OUT_DIR]
//! ```

use bevy_ecs::prelude::*;
use voltrack::io::demo::DemoLimb;
use voltrack::prelude::*;

/// The sequence the example tracks.
pub fn demo() -> DemoLimb {
    DemoLimb {
        frames: 30,
        triangles: 3_000,
        ..DemoLimb::default()
    }
}

fn nearest_vertex(mesh: &MeshFrame, query: glam::Vec3) -> (glam::Vec3, f32) {
    mesh.positions.iter().map(|&p| (p, p.distance(query))).fold(
        (query, f32::INFINITY),
        |best, c| if c.1 < best.1 { c } else { best },
    )
}

/// Snap stage: every point moves to the mesh vertex nearest to its prediction.
pub fn snap_to_nearest_vertex(
    clock: Res<SequenceClock>,
    meshes: Query<&MeshFrame, With<Mesh>>,
    mut pairs: Query<(&mut PointPair, &PairCalibration)>,
) -> Result {
    let mesh = meshes.single()?;
    let first = clock.frames_loaded == 1;
    for (mut pair, calibration) in &mut pairs {
        for side in PairSide::BOTH {
            let point = pair.get_mut(side);
            let query = if first {
                match calibration.frame0[side as usize] {
                    Anchor::Vertex(v) => *mesh
                        .positions
                        .get(v as usize)
                        .ok_or("calibration vertex out of range")?,
                    Anchor::Point(p) => p,
                }
            } else {
                point.projected
            };
            let (snapped, distance) = nearest_vertex(mesh, query);
            point.previous = if first { snapped } else { point.current };
            point.current = snapped;
            point.location = None;
            point.snap_distance = distance;
        }
    }
    Ok(())
}

/// Project stage: constant velocity, p(t+1) = c(t) + v(t).
pub fn project_constant_velocity(mut pairs: Query<&mut PointPair>) {
    for mut pair in &mut pairs {
        for side in PairSide::BOTH {
            let point = pair.get_mut(side);
            point.previous_velocity = point.velocity;
            point.velocity = point.current - point.previous;
            point.projected = point.current + point.velocity;
        }
    }
}

/// The demo tracked with the two custom stages.
pub fn custom_tracker(demo: &DemoLimb) -> Result<Tracker, PipelineError> {
    TrackerBuilder::new(demo.source(), demo.calibration())
        .with_snap(snap_to_nearest_vertex)
        .with_projection(project_constant_velocity)
        .build()
}

/// The demo tracked with the published method.
pub fn paper_tracker(demo: &DemoLimb) -> Result<Tracker, PipelineError> {
    TrackerBuilder::new(demo.source(), demo.calibration()).build()
}

#[allow(dead_code)]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let demo = demo();
    let paper = paper_tracker(&demo)?.run()?;
    let custom = custom_tracker(&demo)?.run()?;
    println!(
        "{:<10} {:>32} {:>32}",
        "joint", "paper, last frame", "custom, last frame"
    );
    for (p, c) in paper.joints.iter().zip(&custom.joints) {
        let (Some(a), Some(b)) = (p.keyframes.last(), c.keyframes.last()) else {
            continue;
        };
        println!(
            "{:<10} {:>32} {:>32}",
            p.name,
            format!("{:.4}", a.position),
            format!("{:.4}", b.position)
        );
    }
    if let Some(out) = std::env::args().nth(1) {
        let out = std::path::Path::new(&out);
        voltrack::export::write_all(&paper, &out.join("paper"))?;
        voltrack::export::write_all(&custom, &out.join("custom"))?;
        println!("wrote {}/paper and {}/custom", out.display(), out.display());
    }
    Ok(())
}
