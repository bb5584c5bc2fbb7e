//! The HTTP server: a fixed table of routes, nothing mapped to the file system.
//!
//! | route | answer |
//! |---|---|
//! | `GET /` | the page (`index.html`); `/app.js`, `/three/*.js` its scripts |
//! | `GET /api/info` | JSON: frame count, description, what else is loaded |
//! | `GET /api/frame/N` | frame N as the binary payload of [`crate::payload`] |
//! | `GET /api/result`, `GET /api/truth` | JSON: the [`Tracks`] of joints and points |
//! | `GET /api/calibration` | JSON: the `--calibration` file's path and content |
//! | `POST /api/calibration` | RON body: checked with [`Calibration::parse`], then written atomically to the `--calibration` file |
//! | `POST /api/suggest` | JSON [`SuggestRequest`]: a pair by the chord method |
//!
//! Any other path, `..` included, is 404: there is no route that reads a
//! file named by the request. A handler that fails answers with its message;
//! one that panics answers 500; neither stops the server.

use std::io::Read as _;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use serde_json::json;
use tiny_http::{Header, Method, Response, Server};
use voltrack_io::Calibration;

use crate::frames::FrameStore;
use crate::payload::encode_frame;
use crate::suggest::{SuggestRequest, suggest_pair};
use crate::tracks::read_tracks;
use crate::{ViewError, ViewerConfig};

/// Largest request body read (a calibration file is a few kilobytes).
const MAX_BODY_BYTES: u64 = 1 << 20;
/// Requests handled at once: one can decode a frame while another is answered.
const WORKERS: usize = 2;

const INDEX_HTML: &str = include_str!("../assets/index.html");
const APP_JS: &str = include_str!("../assets/app.js");
const THREE_MODULE_JS: &str = include_str!("../assets/three/three.module.js");
const THREE_CORE_JS: &str = include_str!("../assets/three/three.core.js");
const ORBIT_CONTROLS_JS: &str = include_str!("../assets/three/OrbitControls.js");

/// An answer, before it goes on the wire.
#[derive(Debug, Clone, PartialEq)]
pub struct Reply {
    /// HTTP status.
    pub status: u16,
    /// `Content-Type`.
    pub content_type: &'static str,
    /// The body.
    pub body: Vec<u8>,
}

impl Reply {
    fn new(status: u16, content_type: &'static str, body: impl Into<Vec<u8>>) -> Self {
        Self {
            status,
            content_type,
            body: body.into(),
        }
    }

    fn json(status: u16, value: &serde_json::Value) -> Self {
        Self::new(status, "application/json", value.to_string())
    }

    fn error(status: u16, message: impl std::fmt::Display) -> Self {
        Self::json(status, &json!({ "error": message.to_string() }))
    }

    fn not_found() -> Self {
        Self::error(404, "not found")
    }
}

/// Joints and points of one folder, as served.
#[derive(Debug, Clone)]
struct TrackSet {
    json: Vec<u8>,
}

impl TrackSet {
    fn load(joints: &Path, points: &Path) -> Result<Self, ViewError> {
        let joints = read_tracks(joints, false)?;
        let points = if points.exists() {
            Some(read_tracks(points, true)?)
        } else {
            None
        };
        let value = json!({ "joints": joints, "points": points });
        Ok(Self {
            json: value.to_string().into_bytes(),
        })
    }
}

/// `name` inside `dir`, refused if it resolves (through symlinks) outside it.
fn file_inside(dir: &Path, name: &str) -> Result<PathBuf, ViewError> {
    let refuse = |message: String| ViewError::Tracks {
        path: dir.join(name),
        message,
    };
    let root = dir
        .canonicalize()
        .map_err(|e| refuse(format!("cannot open the folder: {e}")))?;
    let path = dir.join(name);
    if !path.exists() {
        return Ok(path);
    }
    let resolved = path
        .canonicalize()
        .map_err(|e| refuse(format!("cannot open: {e}")))?;
    if !resolved.starts_with(&root) || !resolved.is_file() {
        return Err(refuse(format!(
            "resolves to {}, which is not a file inside {}",
            resolved.display(),
            root.display()
        )));
    }
    Ok(resolved)
}

/// Everything the routes answer from.
#[derive(Debug)]
pub struct ViewerState {
    frames: Mutex<FrameStore>,
    frame_count: usize,
    description: String,
    frame1_shares_topology: bool,
    result: Option<TrackSet>,
    truth: Option<TrackSet>,
    calibration: Option<PathBuf>,
}

impl ViewerState {
    /// Opens the sequence and reads the result and truth folders named in `config`.
    pub fn new(config: ViewerConfig) -> Result<Self, ViewError> {
        let mut frames = config.frames;
        let result = match &config.result {
            Some(dir) => {
                let joints = file_inside(dir, "joints.csv")?;
                if !joints.exists() {
                    return Err(ViewError::Tracks {
                        path: joints,
                        message:
                            "not found: --result names the folder `voltrack track --out` wrote"
                                .into(),
                    });
                }
                Some(TrackSet::load(&joints, &file_inside(dir, "points.csv")?)?)
            }
            None => None,
        };
        let truth = match &config.truth {
            Some(dir) => {
                let joints = file_inside(dir, "truth/joints.csv")?;
                if !joints.exists() {
                    return Err(ViewError::Tracks {
                        path: joints,
                        message: "not found: --truth names a folder `voltrack synth` wrote".into(),
                    });
                }
                Some(TrackSet::load(
                    &joints,
                    &file_inside(dir, "truth/points.csv")?,
                )?)
            }
            None => None,
        };
        Ok(Self {
            frame_count: frames.frame_count(),
            description: frames.describe().to_owned(),
            frame1_shares_topology: frames.frame1_shares_topology()?,
            frames: Mutex::new(frames),
            result,
            truth,
            calibration: config.calibration,
        })
    }

    /// Answers one request; never panics.
    pub fn respond(&self, method: &str, url: &str, body: &[u8]) -> Reply {
        match catch_unwind(AssertUnwindSafe(|| self.route(method, url, body))) {
            Ok(reply) => reply,
            Err(_) => Reply::error(500, "internal error while answering the request"),
        }
    }

    fn route(&self, method: &str, url: &str, body: &[u8]) -> Reply {
        let path = url.split(['?', '#']).next().unwrap_or("");
        match (method, path) {
            ("GET", "/" | "/index.html") => Reply::new(200, "text/html; charset=utf-8", INDEX_HTML),
            ("GET", "/app.js") => Reply::new(200, "text/javascript", APP_JS),
            ("GET", "/three/three.module.js") => {
                Reply::new(200, "text/javascript", THREE_MODULE_JS)
            }
            ("GET", "/three/three.core.js") => Reply::new(200, "text/javascript", THREE_CORE_JS),
            ("GET", "/three/OrbitControls.js") => {
                Reply::new(200, "text/javascript", ORBIT_CONTROLS_JS)
            }
            ("GET", "/api/info") => self.info(),
            ("GET", "/api/result") => self.tracks(self.result.as_ref(), "--result"),
            ("GET", "/api/truth") => self.tracks(self.truth.as_ref(), "--truth"),
            ("GET", "/api/calibration") => self.calibration(),
            ("POST", "/api/calibration") => self.save_calibration(body),
            ("POST", "/api/suggest") => self.suggest(body),
            ("GET", _) if path.starts_with("/api/frame/") => {
                let digits = &path["/api/frame/".len()..];
                match digits.parse::<usize>() {
                    Ok(index) if digits.bytes().all(|b| b.is_ascii_digit()) => self.frame(index),
                    _ => Reply::not_found(),
                }
            }
            _ => Reply::not_found(),
        }
    }

    fn info(&self) -> Reply {
        Reply::json(
            200,
            &json!({
                "frame_count": self.frame_count,
                "description": self.description,
                "frame1_shares_topology": self.frame1_shares_topology,
                "has_result": self.result.is_some(),
                "has_truth": self.truth.is_some(),
                "calibration": self.calibration.as_ref().map(|p| p.display().to_string()),
            }),
        )
    }

    fn lock_frames(&self) -> std::sync::MutexGuard<'_, FrameStore> {
        // A panic while decoding leaves the store usable: its cache holds only whole frames.
        self.frames
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    fn frame(&self, index: usize) -> Reply {
        let frame = self.lock_frames().frame(index);
        match frame {
            Ok(frame) => Reply::new(200, "application/octet-stream", encode_frame(&frame)),
            Err(e @ ViewError::NoSuchFrame { .. }) => Reply::error(404, e),
            Err(e) => Reply::error(500, e),
        }
    }

    fn tracks(&self, set: Option<&TrackSet>, option: &str) -> Reply {
        match set {
            Some(set) => Reply::new(200, "application/json", set.json.clone()),
            None => Reply::error(404, format!("no {option} folder was given")),
        }
    }

    fn calibration(&self) -> Reply {
        let Some(path) = &self.calibration else {
            return Reply::json(
                200,
                &json!({ "path": null, "calibration": null, "error": null }),
            );
        };
        let (calibration, error) = if path.exists() {
            match Calibration::load(path) {
                Ok(c) => (Some(c), None),
                Err(e) => (None, Some(e.to_string())),
            }
        } else {
            (None, None)
        };
        Reply::json(
            200,
            &json!({ "path": path.display().to_string(), "calibration": calibration, "error": error }),
        )
    }

    fn save_calibration(&self, body: &[u8]) -> Reply {
        let Some(path) = &self.calibration else {
            return Reply::error(403, "start the viewer with --calibration FILE to save");
        };
        let Ok(text) = std::str::from_utf8(body) else {
            return Reply::error(400, "the calibration is not UTF-8 text");
        };
        let calibration = match Calibration::parse(text, path) {
            Ok(c) => c,
            Err(e) => return Reply::error(400, e),
        };
        match calibration.save(path) {
            Ok(()) => Reply::json(
                200,
                &json!({ "saved": path.display().to_string(), "joints": calibration.joints.len() }),
            ),
            Err(e) => Reply::error(500, e),
        }
    }

    fn suggest(&self, body: &[u8]) -> Reply {
        let request: SuggestRequest = match serde_json::from_slice(body) {
            Ok(r) => r,
            Err(e) => return Reply::error(400, format!("bad suggest request: {e}")),
        };
        if request.frame > 1 {
            return Reply::error(400, "pairs are picked on frame 0 or 1");
        }
        let frame = self.lock_frames().frame(request.frame);
        let frame = match frame {
            Ok(f) => f,
            Err(e) => return Reply::error(500, e),
        };
        match suggest_pair(&frame, &request) {
            Ok(s) => Reply::json(200, &json!(s)),
            Err(e) => Reply::error(422, e),
        }
    }
}

/// A listening viewer.
pub struct Viewer {
    state: Arc<ViewerState>,
    server: Arc<Server>,
    port: u16,
    stopping: Arc<AtomicBool>,
}

impl std::fmt::Debug for Viewer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Viewer")
            .field("port", &self.port)
            .finish_non_exhaustive()
    }
}

/// Stops a [`Viewer`] serving on another thread.
#[derive(Clone)]
pub struct StopHandle {
    server: Arc<Server>,
    stopping: Arc<AtomicBool>,
}

impl std::fmt::Debug for StopHandle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StopHandle").finish_non_exhaustive()
    }
}

impl StopHandle {
    /// Makes [`Viewer::serve`] return once the requests in hand are answered.
    pub fn stop(&self) {
        self.stopping.store(true, Ordering::SeqCst);
        for _ in 0..WORKERS {
            self.server.unblock();
        }
    }
}

impl Viewer {
    /// Loads what `config` names and listens on 127.0.0.1:`port` (0: any free port).
    pub fn bind(config: ViewerConfig, port: u16) -> Result<Self, ViewError> {
        let state = Arc::new(ViewerState::new(config)?);
        let address = format!("127.0.0.1:{port}");
        let server = Server::http(&address).map_err(|e| ViewError::Bind {
            address: address.clone(),
            message: e.to_string(),
        })?;
        let port = server.server_addr().to_ip().map_or(port, |a| a.port());
        Ok(Self {
            state,
            server: Arc::new(server),
            port,
            stopping: Arc::new(AtomicBool::new(false)),
        })
    }

    /// The page's address, `http://127.0.0.1:PORT/`.
    #[must_use]
    pub fn url(&self) -> String {
        format!("http://127.0.0.1:{}/", self.port)
    }

    /// The port listened on.
    #[must_use]
    pub fn port(&self) -> u16 {
        self.port
    }

    /// A handle that stops [`serve`](Self::serve) from another thread.
    #[must_use]
    pub fn stop_handle(&self) -> StopHandle {
        StopHandle {
            server: self.server.clone(),
            stopping: self.stopping.clone(),
        }
    }

    /// Answers requests until stopped (or forever).
    pub fn serve(&self) {
        std::thread::scope(|scope| {
            for _ in 0..WORKERS {
                scope.spawn(|| {
                    while !self.stopping.load(Ordering::SeqCst) {
                        match self.server.recv() {
                            Ok(request) => handle(&self.state, request),
                            Err(e) => {
                                tracing::warn!("viewer: cannot accept a request: {e}");
                                break;
                            }
                        }
                    }
                });
            }
        });
    }
}

fn handle(state: &ViewerState, mut request: tiny_http::Request) {
    let method = match request.method() {
        Method::Get => "GET",
        Method::Post => "POST",
        _ => "OTHER",
    };
    let url = request.url().to_owned();
    let mut body = Vec::new();
    let read = request
        .as_reader()
        .take(MAX_BODY_BYTES + 1)
        .read_to_end(&mut body);
    let reply = if read.is_err() {
        Reply::error(400, "the request body could not be read")
    } else if body.len() as u64 > MAX_BODY_BYTES {
        Reply::error(
            413,
            format!("the request body is over {MAX_BODY_BYTES} bytes"),
        )
    } else {
        state.respond(method, &url, &body)
    };
    tracing::debug!("{method} {url} -> {}", reply.status);
    let content_type = Header::from_bytes("Content-Type", reply.content_type)
        .expect("content types are plain ASCII");
    // The page and frames change when files do: never cache.
    let no_store = Header::from_bytes("Cache-Control", "no-store").expect("plain ASCII");
    let response = Response::from_data(reply.body)
        .with_status_code(reply.status)
        .with_header(content_type)
        .with_header(no_store);
    if let Err(e) = request.respond(response) {
        tracing::debug!("viewer: the client left before the answer to {url}: {e}");
    }
}
