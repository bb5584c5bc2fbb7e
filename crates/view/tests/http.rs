//! The viewer over real HTTP: routes, frame payloads, refusals, saving.

use std::io::{Read as _, Write as _};
use std::net::TcpStream;
use std::path::Path;
use std::time::Duration;

use glam::Vec3;
use voltrack_io::demo::DemoLimb;
use voltrack_io::{Calibration, FrameSource, ObjSequence, OpenOptions, write_obj};
use voltrack_view::payload::decode_frame;
use voltrack_view::{FrameStore, StopHandle, Viewer, ViewerConfig};

/// A served viewer, stopped when dropped.
struct Served {
    port: u16,
    stop: StopHandle,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Served {
    fn start(config: ViewerConfig) -> Self {
        let viewer = Viewer::bind(config, 0).unwrap();
        assert_eq!(viewer.url(), format!("http://127.0.0.1:{}/", viewer.port()));
        let port = viewer.port();
        let stop = viewer.stop_handle();
        let thread = std::thread::spawn(move || viewer.serve());
        Self {
            port,
            stop,
            thread: Some(thread),
        }
    }

    /// Sends raw bytes, returns the status and body.
    fn raw(&self, bytes: &[u8]) -> (u16, Vec<u8>) {
        let mut stream = TcpStream::connect(("127.0.0.1", self.port)).unwrap();
        stream
            .set_read_timeout(Some(Duration::from_secs(60)))
            .unwrap();
        stream.write_all(bytes).unwrap();
        let mut answer = Vec::new();
        let _ = stream.read_to_end(&mut answer);
        let split = answer
            .windows(4)
            .position(|w| w == b"\r\n\r\n")
            .unwrap_or(answer.len());
        let head = String::from_utf8_lossy(&answer[..split]);
        let status = head
            .split_whitespace()
            .nth(1)
            .and_then(|s| s.parse().ok())
            .unwrap_or(0);
        (status, answer.get(split + 4..).unwrap_or_default().to_vec())
    }

    fn request(&self, method: &str, path: &str, body: &[u8]) -> (u16, Vec<u8>) {
        let mut bytes = format!(
            "{method} {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
            body.len()
        )
        .into_bytes();
        bytes.extend_from_slice(body);
        self.raw(&bytes)
    }

    fn get(&self, path: &str) -> (u16, Vec<u8>) {
        self.request("GET", path, &[])
    }

    fn json(&self, method: &str, path: &str, body: &[u8]) -> (u16, serde_json::Value) {
        let (status, body) = self.request(method, path, body);
        (status, serde_json::from_slice(&body).unwrap())
    }
}

impl Drop for Served {
    fn drop(&mut self) {
        self.stop.stop();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn small_demo() -> DemoLimb {
    DemoLimb {
        frames: 12,
        triangles: 1_500,
        ..DemoLimb::default()
    }
}

/// An OBJ sequence of a few frames, two topologies.
fn obj_sequence(dir: &Path) {
    let demo = small_demo();
    for i in 0..demo.frames {
        let f = demo.frame(i);
        write_obj(
            &dir.join(format!("frame_{i:03}.obj")),
            &f.positions,
            &f.triangles,
        )
        .unwrap();
    }
}

#[test]
fn the_page_and_its_scripts_are_served() {
    let served = Served::start(ViewerConfig::new(FrameStore::demo(small_demo()).unwrap()));
    let (status, page) = served.get("/");
    assert_eq!(status, 200);
    let page = String::from_utf8(page).unwrap();
    assert!(page.contains("/app.js") && page.contains("/three/three.module.js"));
    for script in [
        "/app.js",
        "/three/three.module.js",
        "/three/three.core.js",
        "/three/OrbitControls.js",
    ] {
        let (status, body) = served.get(script);
        assert_eq!(status, 200, "{script}");
        assert!(body.len() > 1000, "{script}");
    }
    let (status, info) = served.json("GET", "/api/info", &[]);
    assert_eq!(status, 200);
    assert_eq!(info["frame_count"], 12);
    assert_eq!(info["has_result"], false);
    assert_eq!(info["frame1_shares_topology"], true);
    drop(served);

    // Rebuilt on every frame: frame 1 has its own topology, so `frame1` entries apply.
    let rebuilt = DemoLimb {
        remesh_every: 1,
        ..small_demo()
    };
    let served = Served::start(ViewerConfig::new(FrameStore::demo(rebuilt).unwrap()));
    let (_, info) = served.json("GET", "/api/info", &[]);
    assert_eq!(info["frame1_shares_topology"], false);
}

#[test]
fn frame_payloads_are_the_sources_own_frames() {
    let dir = tempfile::tempdir().unwrap();
    obj_sequence(dir.path());
    let options = OpenOptions::new(30.0);
    let served = Served::start(ViewerConfig::new(
        FrameStore::open(dir.path(), &options).unwrap(),
    ));
    let mut source = ObjSequence::open(dir.path(), 30.0).unwrap();
    let expected: Vec<_> = std::iter::from_fn(|| source.next_frame())
        .map(Result::unwrap)
        .collect();
    // Out of order, as a user scrubs: forward, back, repeated.
    for index in [5, 0, 11, 3, 5, 1] {
        let (status, body) = served.get(&format!("/api/frame/{index}"));
        assert_eq!(status, 200);
        let frame = decode_frame(&body).unwrap();
        let want = &expected[index];
        assert_eq!(frame.frame_index as usize, index);
        assert_eq!(frame.time_s, want.time_s);
        let positions: Vec<[f32; 3]> = want.positions.iter().map(|p| p.to_array()).collect();
        assert_eq!(frame.positions, positions, "frame {index}");
        assert_eq!(frame.triangles, want.triangles, "frame {index}");
    }
    let (status, body) = served.json("GET", "/api/frame/12", &[]);
    assert_eq!(status, 404);
    assert!(body["error"].as_str().unwrap().contains("has 12 frames"));
}

#[test]
fn demo_frames_match_the_demo_source_and_the_cache_stays_small() {
    let demo = small_demo();
    let mut store = FrameStore::demo(demo).unwrap().with_cache_frames(3);
    let mut source = demo.source();
    for index in 0..demo.frames {
        let want = source.next_frame().unwrap().unwrap();
        let got = store.frame(index).unwrap();
        assert_eq!(got.positions, want.positions);
        assert_eq!(got.triangles, want.triangles);
        assert!(store.cached_frames() <= 3);
    }
    // Back to the start after the cache forgot it: decoded again, the same.
    assert_eq!(store.frame(0).unwrap().positions, demo.frame(0).positions);
}

#[test]
fn other_paths_are_refused_and_bad_requests_do_not_stop_the_server() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("secret.txt"), "secret").unwrap();
    let served = Served::start(ViewerConfig::new(FrameStore::demo(small_demo()).unwrap()));
    for path in [
        "/../../../../etc/passwd",
        "/%2e%2e/%2e%2e/etc/passwd",
        "/etc/passwd",
        "//etc/passwd",
        &format!("/{}", dir.path().join("secret.txt").display()),
        "/api/frame/../../secret.txt",
        "/api/frame/1/../../../etc/passwd",
        "/api/frame/-1",
        "/api/frame/+1",
        "/three/../Cargo.toml",
        "/app.js/..",
        "/assets/app.js",
    ] {
        let (status, body) = served.get(path);
        assert_eq!(status, 404, "{path}");
        assert!(!String::from_utf8_lossy(&body).contains("secret"), "{path}");
    }
    // Garbage, a huge body, bad JSON, an unknown method: answered or dropped, never fatal.
    let _ = served.raw(b"\x00\x01garbage\r\n\r\n");
    let _ = served.raw(b"GET\r\n\r\n");
    let (status, _) = served.request("POST", "/api/calibration", &vec![b'x'; 2 << 20]);
    assert!(status == 413 || status == 403, "{status}");
    let (status, body) = served.json("POST", "/api/suggest", b"{not json");
    assert_eq!(status, 400);
    assert!(
        body["error"]
            .as_str()
            .unwrap()
            .contains("bad suggest request")
    );
    let (status, _) = served.request("DELETE", "/api/calibration", &[]);
    assert_eq!(status, 404);
    let (status, _) = served.get("/api/info");
    assert_eq!(status, 200);
}

#[test]
fn calibrations_are_checked_by_the_parser_and_saved_atomically() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("take.ron");
    let demo = small_demo();
    let served = Served::start(ViewerConfig {
        calibration: Some(path.clone()),
        ..ViewerConfig::new(FrameStore::demo(demo).unwrap())
    });
    let (status, body) = served.json("GET", "/api/calibration", &[]);
    assert_eq!(status, 200);
    assert_eq!(body["calibration"], serde_json::Value::Null);

    // The parser's own message comes back, and nothing is written.
    for (text, message) in [
        ("(joints: [])", "`joints` is empty"),
        (
            "(joints: [(name: \"elbow\", a: Vertex(1), b: Vertex(2), parnet: Some(\"x\"))])",
            "parnet",
        ),
        ("not ron at all", "line 1"),
        (
            "(joints: [(name: \"elbow\", a: Vertex(1), b: Vertex(2), parent: Some(\"hip\"))])",
            "names parent `hip`, which is not in `joints`",
        ),
    ] {
        let (status, body) = served.json("POST", "/api/calibration", text.as_bytes());
        assert_eq!(status, 400, "{text}");
        let error = body["error"].as_str().unwrap();
        assert!(error.contains(message), "{text}: {error}");
        assert!(error.contains("take.ron"), "{error}");
        assert!(!path.exists());
    }
    let (status, _) = served.request("POST", "/api/calibration", &[0xff, 0xfe]);
    assert_eq!(status, 400);

    let calibration = demo.calibration();
    let (status, body) = served.json(
        "POST",
        "/api/calibration",
        calibration.to_ron_string().as_bytes(),
    );
    assert_eq!(status, 200, "{body}");
    assert_eq!(body["joints"], 3);
    assert_eq!(Calibration::load(&path).unwrap(), calibration);
    // No temporary file left beside it.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    // Loaded back for editing.
    let (_, body) = served.json("GET", "/api/calibration", &[]);
    assert_eq!(body["calibration"]["joints"][1]["name"], "elbow");
    assert_eq!(body["calibration"]["joints"][1]["parent"], "shoulder");
}

#[test]
fn without_a_calibration_file_nothing_can_be_saved() {
    let served = Served::start(ViewerConfig::new(FrameStore::demo(small_demo()).unwrap()));
    let text = small_demo().calibration().to_ron_string();
    let (status, body) = served.json("POST", "/api/calibration", text.as_bytes());
    assert_eq!(status, 403);
    assert!(body["error"].as_str().unwrap().contains("--calibration"));
}

#[test]
fn results_and_truth_are_served_and_symlinks_out_refused() {
    let dir = tempfile::tempdir().unwrap();
    let result = dir.path().join("result");
    let truth = dir.path().join("take");
    std::fs::create_dir_all(truth.join("truth")).unwrap();
    std::fs::create_dir_all(&result).unwrap();
    std::fs::write(
        result.join("joints.csv"),
        "frame,time,joint,x,y,z,confidence,flag\n0,0,elbow,0.3,1.4,0,0.9,false\n1,0.033,elbow,0.31,1.4,0,0.1,true\n",
    )
    .unwrap();
    std::fs::write(
        result.join("points.csv"),
        "frame,time,joint,point,x,y,z,snap_distance\n0,0,elbow,a,0.3,1.45,0,0\n0,0,elbow,b,0.3,1.35,0,0\n",
    )
    .unwrap();
    std::fs::write(
        truth.join("truth/joints.csv"),
        "frame,time,joint,x,y,z\n0,0,elbow,0.3,1.4,0.01\n",
    )
    .unwrap();
    let served = Served::start(ViewerConfig {
        result: Some(result.clone()),
        truth: Some(truth.clone()),
        ..ViewerConfig::new(FrameStore::demo(small_demo()).unwrap())
    });
    let (status, body) = served.json("GET", "/api/result", &[]);
    assert_eq!(status, 200);
    let joint = &body["joints"]["tracks"][0];
    assert_eq!(joint["joint"], "elbow");
    assert_eq!(joint["flagged"], serde_json::json!([1]));
    assert_eq!(body["points"]["tracks"][1]["point"], "b");
    let (status, body) = served.json("GET", "/api/truth", &[]);
    assert_eq!(status, 200);
    assert_eq!(body["points"], serde_json::Value::Null);
    let close = (body["joints"]["tracks"][0]["xyz"][2].as_f64().unwrap() - 0.01).abs();
    assert!(close < 1e-6);
    drop(served);

    // A results file that is a symlink to outside its folder is not read.
    #[cfg(unix)]
    {
        std::fs::remove_file(result.join("points.csv")).unwrap();
        std::os::unix::fs::symlink(truth.join("truth/joints.csv"), result.join("points.csv"))
            .unwrap();
        let e = ViewerConfig {
            result: Some(result),
            ..ViewerConfig::new(FrameStore::demo(small_demo()).unwrap())
        };
        let e = voltrack_view::ViewerState::new(e).unwrap_err().to_string();
        assert!(e.contains("not a file inside"), "{e}");
    }
    // A missing result folder is named.
    let e = voltrack_view::ViewerState::new(ViewerConfig {
        result: Some(dir.path().join("nowhere")),
        ..ViewerConfig::new(FrameStore::demo(small_demo()).unwrap())
    })
    .unwrap_err()
    .to_string();
    assert!(e.contains("nowhere"), "{e}");
}

#[test]
fn suggest_answers_a_pair_across_the_limb() {
    let demo = small_demo();
    let served = Served::start(ViewerConfig::new(FrameStore::demo(demo).unwrap()));
    let elbow = demo.joint_position("elbow", 0).unwrap();
    let mesh = demo.frame(0);
    // The vertex nearest the viewer above the elbow, as a click would find it.
    let eye = elbow + Vec3::Z;
    let clicked = mesh
        .positions
        .iter()
        .min_by(|a, b| a.distance(eye).total_cmp(&b.distance(eye)))
        .unwrap();
    let request = serde_json::json!({
        "frame": 0, "point": clicked.to_array(), "direction": (elbow - eye).normalize().to_array(),
    });
    let (status, body) = served.json("POST", "/api/suggest", request.to_string().as_bytes());
    assert_eq!(status, 200, "{body}");
    let vertex = |k: &str| mesh.positions[body[k].as_u64().unwrap() as usize];
    let mid = (vertex("a") + vertex("b")) * 0.5;
    assert!(mid.distance(elbow) < 0.03, "{}", mid.distance(elbow));
    let (status, _) = served.json(
        "POST",
        "/api/suggest",
        serde_json::json!({"frame": 5, "point": [0, 0, 0], "direction": [0, 0, 1]})
            .to_string()
            .as_bytes(),
    );
    assert_eq!(status, 400);
}

/// Frames by index from `input` equal the frames `open_sequence` reads in order.
fn assert_random_access_matches(input: &Path, options: &OpenOptions, order: &[usize]) {
    let mut source = voltrack_io::open_sequence(input, options).unwrap();
    let expected: Vec<_> = std::iter::from_fn(|| source.next_frame())
        .map(Result::unwrap)
        .collect();
    let mut store = FrameStore::open(input, options)
        .unwrap()
        .with_cache_frames(2);
    assert_eq!(store.frame_count(), expected.len());
    for &index in order {
        let got = store.frame(index).unwrap();
        let want = &expected[index];
        assert_eq!(
            got.positions,
            want.positions,
            "{} frame {index}",
            input.display()
        );
        assert_eq!(
            got.triangles,
            want.triangles,
            "{} frame {index}",
            input.display()
        );
        assert_eq!(got.time_s, want.time_s);
    }
}

#[test]
fn alembic_and_gltf_frames_by_index_match_their_sources() {
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("../io/tests/fixtures");
    let abc = fixtures.join("alembic/changing_topology.abc");
    assert_random_access_matches(&abc, &OpenOptions::new(30.0), &[2, 0, 1, 2]);
    // glTF is read forward: going back reopens it.
    let gltf = OpenOptions {
        frames: Some(5),
        ..OpenOptions::new(30.0)
    };
    assert_random_access_matches(
        &fixtures.join("gltf/CesiumMan.glb"),
        &gltf,
        &[3, 4, 0, 2, 2],
    );
}
