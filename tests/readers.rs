//! Every export format read back by the independent tool that users load it
//! into: OpenSim (TRC), ezc3d and py-c3d (C3D), Blender (BVH), the Khronos
//! glTF validator (GLB) and the official Alembic library (ABC).
//!
//! The readers live in `target/readers/` (`tests/readers/install.sh`, run by
//! `.ci/run`); a test whose reader is missing prints `SKIPPED: ...` and returns.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use glam::{Quat, Vec3};
use serde_json::{Value, json};
use voltrack::core::{JointKeyframe, PairKeyframe};
use voltrack::export::formats::TrajectoryWriter;
use voltrack::export::formats::{alembic, bvh, c3d, gltf, trc};
use voltrack::export::markers::MarkerTable;
use voltrack::export::{
    ExportOptions, JointTrajectory, LengthUnit, PostProcess, Skeleton, Trajectories, UpAxis,
};

const FRAMES: usize = 24;
const FPS: f64 = 30.0;

/// Two arms with rigid bones swinging about moving shoulders; each joint with a
/// pair across it; the right elbow flagged on frames 6-8 and then gap-filled.
fn run() -> (Trajectories, Skeleton) {
    let names = [
        "right_shoulder",
        "right_elbow",
        "right_wrist",
        "left_shoulder",
        "left_elbow",
    ];
    let parents = vec![None, Some(0), Some(1), None, Some(3)];
    let mut positions = vec![Vec::new(); names.len()];
    for i in 0..FRAMES {
        let t = i as f32 / FPS as f32;
        let right = Vec3::new(-0.2 + 0.01 * (3.0 * t).sin(), 1.4, 0.3 * t);
        let left = right + Vec3::new(0.4, 0.01 * t, 0.0);
        let upper = Quat::from_rotation_z(0.4 + 0.8 * t) * Quat::from_rotation_x(0.3 * t);
        let fore = upper * Quat::from_rotation_x(0.2 + 1.5 * t);
        let elbow = right + upper * Vec3::new(0.0, -0.3, 0.0);
        let wrist = elbow + fore * Vec3::new(0.0, -0.25, 0.0);
        let left_elbow = left + Quat::from_rotation_z(-0.3 - t) * Vec3::new(0.0, -0.3, 0.0);
        for (j, p) in [right, elbow, wrist, left, left_elbow]
            .into_iter()
            .enumerate()
        {
            positions[j].push(p);
        }
    }
    let joints = names
        .iter()
        .enumerate()
        .map(|(j, name)| {
            let keyframes: Vec<JointKeyframe> = (0..FRAMES)
                .map(|i| JointKeyframe {
                    frame: i,
                    time_s: i as f64 / FPS,
                    position: positions[j][i],
                    confidence: 0.9 - 0.01 * j as f32,
                    flagged: j == 1 && (6..9).contains(&i),
                    rotation: None,
                })
                .collect();
            let pair = keyframes
                .iter()
                .map(|k| PairKeyframe {
                    frame: k.frame,
                    time_s: k.time_s,
                    positions: [
                        k.position + Vec3::new(0.04, 0.0, 0.01),
                        k.position - Vec3::new(0.04, 0.0, 0.01),
                    ],
                    snap_distances: [0.0; 2],
                    confidences: [k.confidence; 2],
                    flagged: [k.flagged; 2],
                })
                .collect();
            JointTrajectory {
                name: (*name).to_owned(),
                keyframes,
                pairs: vec![pair],
                ..JointTrajectory::default()
            }
        })
        .collect();
    let mut run = Trajectories { joints };
    let filled = PostProcess {
        cutoff_hz: None,
        fill_gaps: true,
    }
    .apply(&mut run)
    .unwrap();
    assert_eq!(filled, 3);
    (run, Skeleton::new(parents))
}

/// The folder of the installed readers.
fn readers_dir() -> PathBuf {
    std::env::var_os("VOLTRACK_READERS")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("target/readers"))
}

fn scripts_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/readers")
}

/// The venv's Python if it can import `module`, else a reason to skip.
fn python_with(venv: &str, module: &str) -> Result<PathBuf, String> {
    let python = readers_dir().join(venv).join("bin/python");
    if !python.exists() {
        return Err(format!(
            "{} is missing (run tests/readers/install.sh)",
            python.display()
        ));
    }
    let ok = Command::new(&python)
        .args(["-c", &format!("import {module}")])
        .output()
        .map_err(|e| e.to_string())?;
    if !ok.status.success() {
        return Err(format!(
            "Python module `{module}` is not installed in {}",
            python.display()
        ));
    }
    Ok(python)
}

/// Writes `format` and the expectation, runs `script`; panics with its output on a mismatch.
fn check(
    python: &Path,
    script: &str,
    writer: &dyn TrajectoryWriter,
    options: &ExportOptions,
    expected: Value,
) {
    let (run, _) = run();
    let dir = tempfile::tempdir().unwrap();
    let file = dir
        .path()
        .join(format!("trajectories.{}", writer.extension()));
    writer.write(&run, options, &file).unwrap();
    let expectation = dir.path().join("expected.json");
    std::fs::write(&expectation, serde_json::to_vec(&expected).unwrap()).unwrap();
    let out = Command::new(python)
        .arg(scripts_dir().join(script))
        .arg(&file)
        .arg(&expectation)
        .current_dir(scripts_dir())
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{script} failed:\n{text}");
    eprintln!(
        "{}",
        text.lines()
            .filter(|l| l.contains("match"))
            .collect::<Vec<_>>()
            .join("\n")
    );
}

/// Markers of the table in `options`' units and axes, with C3D's residuals.
fn expectation(options: &ExportOptions, scale: f32, joints_only: bool) -> Value {
    let (run, _) = run();
    let table = MarkerTable::new(&run);
    let names: Vec<&str> = run.joints.iter().map(|j| j.name.as_str()).collect();
    let mut order = Vec::new();
    let mut markers = serde_json::Map::new();
    let mut residuals = serde_json::Map::new();
    for m in table
        .markers
        .iter()
        .filter(|m| !joints_only || names.contains(&m.name.as_str()))
    {
        let p: Vec<[f32; 3]> = m
            .positions
            .iter()
            .map(|&p| (options.up.from_y_up(p) * scale).to_array())
            .collect();
        order.push(m.name.clone());
        markers.insert(m.name.clone(), json!(p));
        let r: Vec<f64> = (0..table.frame_count())
            .map(|i| {
                if m.is_valid(i) {
                    f64::from(((1.0 - m.confidences[i]) * 100.0).round()) * 0.01
                } else {
                    -1.0
                }
            })
            .collect();
        residuals.insert(m.name.clone(), json!(r));
    }
    json!({
        "frames": table.frame_count(),
        "times": table.times_s,
        "rate_hz": table.rate_hz(),
        "units": options.units.symbol(),
        "names": order,
        "markers": markers,
        "residuals": residuals,
        "tolerance": 1e-3 * scale.max(1.0),
    })
}

macro_rules! skip_unless {
    ($found:expr) => {
        match $found {
            Ok(v) => v,
            Err(reason) => {
                // Straight to the process's stderr: libtest hides a passing test's eprintln.
                let _ = writeln!(std::io::stderr(), "SKIPPED: {reason}");
                return;
            }
        }
    };
}

#[test]
fn opensim_reads_the_trc_markers() {
    let python = skip_unless!(python_with("venv", "opensim"));
    for (units, up) in [
        (LengthUnit::Millimetre, UpAxis::Y),
        (LengthUnit::Metre, UpAxis::Z),
    ] {
        let options = ExportOptions {
            units,
            up,
            ..ExportOptions::default()
        };
        let expected = expectation(&options, units.per_metre(), false);
        check(&python, "check_trc.py", &trc::TrcWriter, &options, expected);
    }
}

#[test]
fn ezc3d_and_py_c3d_read_the_c3d_points_and_residuals() {
    let python = skip_unless!(python_with("venv", "ezc3d, c3d"));
    for (units, up) in [
        (LengthUnit::Millimetre, UpAxis::Z),
        (LengthUnit::Metre, UpAxis::Y),
    ] {
        let options = ExportOptions {
            units,
            up,
            ..ExportOptions::default()
        };
        let expected = expectation(&options, units.per_metre(), false);
        check(&python, "check_c3d.py", &c3d::C3dWriter, &options, expected);
    }
}

#[test]
fn the_alembic_library_reads_the_locators() {
    let python = skip_unless!(python_with("venv", "alembic3d"));
    let options = ExportOptions::default();
    let expected = expectation(
        &ExportOptions {
            up: UpAxis::Y,
            ..options.clone()
        },
        1.0,
        false,
    );
    check(
        &python,
        "check_abc.py",
        &alembic::AlembicWriter,
        &options,
        expected,
    );
}

#[test]
fn blender_imports_the_bvh_with_bone_heads_on_the_joints() {
    let python = skip_unless!(python_with("venv-blender", "bpy"));
    let (_, skeleton) = run();
    let options = ExportOptions {
        skeleton,
        ..ExportOptions::default()
    };
    let mut expected = expectation(&options, 1.0, true);
    // Frame-0 bone lengths are the tracked ones on every frame here (rigid arms).
    expected["tolerance"] = json!(1e-4);
    check(&python, "check_bvh.py", &bvh::BvhWriter, &options, expected);
}

#[test]
fn the_khronos_validator_finds_no_error_in_the_glb() {
    let modules = readers_dir().join("node_modules");
    if !modules.join("gltf-validator").exists() {
        let _ = writeln!(
            std::io::stderr(),
            "SKIPPED: {} is missing (run tests/readers/install.sh)",
            modules.join("gltf-validator").display()
        );
        return;
    }
    let (mut run, _) = run();
    // A rotation channel too, as a tracker with segment frames gives.
    for (i, k) in run.joints[1].keyframes.iter_mut().enumerate() {
        k.rotation = Some(Quat::from_rotation_y(0.05 * i as f32));
    }
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("trajectories.glb");
    gltf::GlbWriter
        .write(&run, &ExportOptions::default(), &file)
        .unwrap();
    let out = Command::new("node")
        .arg(scripts_dir().join("check_gltf.mjs"))
        .arg(&modules)
        .arg(&file)
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "glTF validator:\n{text}");
    eprintln!("{text}");
}
