//! `voltrack view` as a user runs it: the address on the first line, a
//! calibration saved through the page's endpoint and then tracked, and the
//! page itself driven in headless Chromium.

use std::io::Write as _;
use std::io::{BufRead as _, BufReader, Read as _, Write as _};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use voltrack::io::demo::DemoLimb;
use voltrack::io::{AnchorSpec, Calibration};

fn voltrack() -> Command {
    Command::new(env!("CARGO_BIN_EXE_voltrack"))
}

/// A running `voltrack view`, killed when dropped.
struct ViewProcess {
    child: Child,
    url: String,
}

impl ViewProcess {
    fn start(args: &[&str], calibration: &Path) -> Self {
        let mut child = voltrack()
            .arg("view")
            .args(args)
            .args(["--port", "0", "--no-open", "--calibration"])
            .arg(calibration)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut first = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut first)
            .unwrap();
        let url = first.trim().to_owned();
        assert!(
            url.starts_with("http://127.0.0.1:") && url.ends_with('/'),
            "first line: {first:?}"
        );
        Self { child, url }
    }

    fn port(&self) -> u16 {
        self.url
            .trim_end_matches('/')
            .rsplit(':')
            .next()
            .unwrap()
            .parse()
            .unwrap()
    }

    fn post(&self, path: &str, body: &str) -> (u16, String) {
        let mut stream = TcpStream::connect(("127.0.0.1", self.port())).unwrap();
        stream
            .set_read_timeout(Some(Duration::from_secs(60)))
            .unwrap();
        write!(
            stream,
            "POST {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
            body.len()
        )
        .unwrap();
        let mut answer = String::new();
        let _ = stream.read_to_string(&mut answer);
        let status = answer
            .split_whitespace()
            .nth(1)
            .and_then(|s| s.parse().ok())
            .unwrap_or(0);
        let body = answer.split("\r\n\r\n").nth(1).unwrap_or("").to_owned();
        (status, body)
    }
}

impl Drop for ViewProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn write_demo_sequence(dir: &Path, extra: &[&str]) {
    let out = voltrack()
        .args(["demo", "-q", "--write-sequence"])
        .arg(dir)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn track(sequence: &Path, calibration: &Path, out: &Path) -> String {
    let run = voltrack()
        .args(["track", "-q"])
        .arg(sequence)
        .arg("--calibration")
        .arg(calibration)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    std::fs::read_to_string(out.join("joints.csv")).unwrap()
}

#[test]
fn a_calibration_saved_through_the_viewer_is_tracked() {
    let work = tempfile::tempdir().unwrap();
    let sequence = work.path().join("take");
    write_demo_sequence(&sequence, &["--frames", "12", "--triangles", "1500"]);
    let saved = work.path().join("picked.ron");
    let viewer = ViewProcess::start(&[sequence.to_str().unwrap()], &saved);

    let (status, body) = viewer.post("/api/calibration", "(joints: [(name: \"elbow\")])");
    assert_eq!(status, 400, "{body}");
    assert!(body.contains("picked.ron"), "{body}");
    assert!(!saved.exists());

    let text = std::fs::read_to_string(sequence.join("calibration.ron")).unwrap();
    let (status, body) = viewer.post("/api/calibration", &text);
    assert_eq!(status, 200, "{body}");
    drop(viewer);
    let joints = track(&sequence, &saved, &work.path().join("out"));
    for joint in ["shoulder", "elbow", "wrist"] {
        assert_eq!(
            joints.lines().filter(|l| l.contains(joint)).count(),
            12,
            "{joint}"
        );
    }
}

fn skipped(reason: &str) {
    // Straight to the process's stderr: libtest hides a passing test's eprintln.
    let _ = writeln!(
        std::io::stderr(),
        "SKIPPED: the viewer's browser test: {reason}"
    );
}

/// The Python of the venv `.ci/run` makes (`target/browser-venv`), or `VOLTRACK_BROWSER_PYTHON`.
fn browser_python() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("VOLTRACK_BROWSER_PYTHON") {
        return Some(PathBuf::from(p));
    }
    let target = Path::new(env!("CARGO_BIN_EXE_voltrack"))
        .ancestors()
        .nth(2)?;
    Some(target.join("browser-venv/bin/python")).filter(|p| p.exists())
}

#[test]
fn the_page_renders_scrubs_picks_and_saves_in_chromium() {
    let chromium = Path::new("/usr/bin/chromium");
    if !chromium.exists() {
        return skipped("/usr/bin/chromium is not installed (apt-get install chromium)");
    }
    let Some(python) = browser_python() else {
        return skipped("no Python venv with Playwright at target/browser-venv (see .ci/run)");
    };
    let has_playwright = Command::new(&python)
        .args(["-c", "import playwright"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !has_playwright {
        return skipped(&format!("{} cannot import playwright", python.display()));
    }

    let work = tempfile::tempdir().unwrap();
    let saved = work.path().join("picked.ron");
    let viewer = ViewProcess::start(&["--demo"], &saved);
    // The demo's own calibration names vertices across the limb at each joint.
    let demo = DemoLimb::default();
    let reference = demo.calibration();
    let vertex = |spec: AnchorSpec| match spec {
        AnchorSpec::Vertex(i) => i,
        AnchorSpec::Point(..) => unreachable!("the demo calibrates on vertices"),
    };
    let pair = |name: &str| {
        let j = reference.joints.iter().find(|j| j.name == name).unwrap();
        [vertex(j.a), vertex(j.b)]
    };
    let targets = serde_json::json!({ "shoulder": pair("shoulder"), "elbow": pair("elbow") });
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/browser/view_demo.py");
    let run = Command::new(&python)
        .arg(&script)
        .arg(&viewer.url)
        .arg(targets.to_string())
        .arg(work.path())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let seen: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    assert_eq!(seen["errors"], serde_json::json!([]), "{seen}");

    // The mesh is drawn: the canvas is far from one flat colour.
    for shot in ["first", "scrubbed"] {
        let std = seen[shot]["std"].as_f64().unwrap();
        let covered = seen[shot]["offBackground"].as_f64().unwrap();
        assert!(std > 5.0 && covered > 0.02, "{shot}: {seen}");
    }
    assert!(
        seen["frame_text"]
            .as_str()
            .unwrap()
            .starts_with("frame 40 /"),
        "{seen}"
    );
    assert_ne!(seen["first"], seen["scrubbed"], "scrubbing changed nothing");

    // The clicked shoulder pair is the vertices clicked; "suggest" found an elbow pair around the elbow.
    let mesh = demo.frame(0);
    let position = |v: &serde_json::Value| mesh.positions[v["Vertex"].as_u64().unwrap() as usize];
    let shoulder = &seen["shoulder"];
    for (side, want) in ["a", "b"].into_iter().zip(pair("shoulder")) {
        let got = position(&shoulder[side]);
        let d = got.distance(mesh.positions[want as usize]);
        assert!(d < 0.01, "shoulder {side}: {d} m from the clicked vertex");
    }
    let elbow = &seen["elbow"];
    assert_eq!(elbow["parent"], "shoulder");
    let mid = (position(&elbow["a"]) + position(&elbow["b"])) * 0.5;
    let true_elbow = demo.joint_position("elbow", 0).unwrap();
    assert!(
        mid.distance(true_elbow) < 0.03,
        "suggested elbow midpoint {} m from the elbow",
        mid.distance(true_elbow)
    );

    // Saved, and `voltrack track` reads and tracks it.
    assert_eq!(seen["save"]["ok"], true, "{seen}");
    drop(viewer);
    let calibration = Calibration::load(&saved).unwrap();
    assert_eq!(calibration.joints.len(), 2);
    let sequence = work.path().join("demo");
    write_demo_sequence(&sequence, &[]);
    let joints = track(&sequence, &saved, &work.path().join("out"));
    assert_eq!(
        joints.lines().filter(|l| l.contains(",elbow,")).count(),
        demo.frames
    );
}

#[test]
fn a_missing_sequence_or_results_folder_is_named_and_fails() {
    let work = tempfile::tempdir().unwrap();
    let missing = work.path().join("no_such_take");
    let out = voltrack()
        .args(["view", "--no-open", "--port", "0"])
        .arg(&missing)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("no_such_take") && !stderr.contains("panicked"),
        "{stderr}"
    );
    assert!(
        out.stdout.is_empty(),
        "no address is printed for a viewer that does not start"
    );

    let out = voltrack()
        .args(["view", "--demo", "--no-open", "--port", "0", "--result"])
        .arg(work.path())
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("joints.csv") && stderr.contains("not found"),
        "{stderr}"
    );

    let out = voltrack().args(["view", "--no-open"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "neither a sequence nor --demo");
}
