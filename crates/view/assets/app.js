// voltrack view: playback of a mesh sequence, its tracking result and truth,
// and calibration pairs picked by clicking. Talks to the server's /api routes.
import * as THREE from 'three';
import { OrbitControls } from '/three/OrbitControls.js';

const $ = (id) => document.getElementById(id);
const getJson = async (url) => {
  const r = await fetch(url);
  if (!r.ok) throw new Error((await r.json()).error || r.statusText);
  return r.json();
};

// ---- scene ----
const host = $('view');
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
host.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x2b2f38);
const camera = new THREE.PerspectiveCamera(40, 1, 0.01, 100);
const controls = new OrbitControls(camera, renderer.domElement);
scene.add(new THREE.HemisphereLight(0xffffff, 0x445066, 2.2));
const sun = new THREE.DirectionalLight(0xffffff, 1.6);
scene.add(sun);
const meshMaterial = new THREE.MeshStandardMaterial({
  color: 0xc9b8a6, roughness: 0.85, transparent: true, opacity: 0.55, side: THREE.DoubleSide,
  depthWrite: false, polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1,
});
const mesh = new THREE.Mesh(new THREE.BufferGeometry(), meshMaterial);
mesh.renderOrder = 1; // drawn after the markers inside it, so they show through
scene.add(mesh);
const overlay = new THREE.Group(); // result, truth and bones of the shown frame
const picks = new THREE.Group(); // calibration markers
scene.add(overlay, picks);
let markerRadius = 0.01;

function resize() {
  const w = host.clientWidth, h = host.clientHeight;
  renderer.setSize(w, h);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
}
window.addEventListener('resize', resize);

// ---- frames: fetched as binary (see the server's payload docs), a few kept ----
const frameCache = new Map(); // index -> Promise of {index, time, positions, triangles}
const KEEP_FRAMES = 6;
function decodeFrame(buf) {
  const view = new DataView(buf);
  const n = view.getUint32(16, true), m = view.getUint32(20, true);
  return {
    index: view.getUint32(4, true), time: view.getFloat64(8, true),
    positions: new Float32Array(buf, 32, 3 * n), triangles: new Uint32Array(buf, 32 + 12 * n, 3 * m),
  };
}
function loadFrame(i) {
  if (!frameCache.has(i)) {
    const promise = fetch(`/api/frame/${i}`).then(async (r) => {
      if (!r.ok) throw new Error((await r.json()).error);
      return decodeFrame(await r.arrayBuffer());
    });
    // A failed frame is asked for again next time rather than remembered.
    promise.catch(() => { if (frameCache.get(i) === promise) frameCache.delete(i); });
    frameCache.set(i, promise);
    while (frameCache.size > KEEP_FRAMES) frameCache.delete(frameCache.keys().next().value);
  }
  return frameCache.get(i);
}

// ---- state ----
const state = {
  info: null, frame: 0, shown: null, playing: false, fps: 30,
  result: null, truth: null, cal: { joints: [], frame1: [] },
  selected: null, mode: null, frame0: null, frame1: null,
};
window.voltrack = state; // for tests and the curious

// Tracks by joint name: {joint: {centre, a, b}} with xyz arrays.
function indexTracks(data) {
  const out = new Map();
  const add = (t) => {
    if (!out.has(t.joint)) out.set(t.joint, {});
    out.get(t.joint)[t.point || 'centre'] = t;
  };
  data.joints.tracks.forEach(add);
  if (data.points) data.points.tracks.forEach(add);
  return out;
}
const at = (track, f) => {
  if (!track) return null;
  const x = track.xyz[3 * f], y = track.xyz[3 * f + 1], z = track.xyz[3 * f + 2];
  return x == null || y == null || z == null ? null : new THREE.Vector3(x, y, z);
};
// Confidence 0..1 from the file, or else from the snap distance (1 cm and more: 0).
function confidence(track, f) {
  if (track.confidence && track.confidence[f] != null) return track.confidence[f];
  if (track.snap_distance && track.snap_distance[f] != null) return Math.max(0, 1 - track.snap_distance[f] / 0.01);
  return null;
}
const confidenceColour = (c) => (c == null ? new THREE.Color(0xffffff) : new THREE.Color().setHSL(c / 3, 0.9, 0.55));

// ---- drawing ----
const sphere = new THREE.SphereGeometry(1, 14, 10);
function dot(p, colour, scale = 1) {
  const s = new THREE.Mesh(sphere, new THREE.MeshBasicMaterial({ color: colour }));
  s.position.copy(p);
  s.scale.setScalar(markerRadius * scale);
  return s;
}
function line(points, colour, opacity = 1) {
  const g = new THREE.BufferGeometry().setFromPoints(points);
  return new THREE.Line(g, new THREE.LineBasicMaterial({ color: colour, transparent: opacity < 1, opacity }));
}
function clearGroup(g) {
  for (const c of [...g.children]) {
    g.remove(c);
    if (c.geometry !== sphere) c.geometry.dispose();
    c.material.dispose();
  }
}
function parentOf(name) {
  const j = state.cal.joints.find((j) => j.name === name);
  return j ? j.parent : null;
}

function drawOverlay() {
  clearGroup(overlay);
  const f = state.frame;
  const trail = Math.max(0, Number($('trail').value) || 0);
  if (state.result && $('showresult').checked) {
    for (const [name, t] of state.result) {
      const c = at(t.centre, f);
      if (!c) continue;
      const conf = t.centre ? confidence(t.centre, f) : null;
      overlay.add(dot(c, conf == null ? 0xffd54f : confidenceColour(conf), 1.2));
      for (const side of ['a', 'b']) {
        const p = at(t[side], f);
        if (p) overlay.add(dot(p, confidenceColour(confidence(t[side], f)), 0.7));
      }
      const parent = parentOf(name);
      const pc = parent && state.result.has(parent) ? at(state.result.get(parent).centre, f) : null;
      if (pc) overlay.add(line([pc, c], 0xffd54f));
      if (trail > 0) {
        const pts = [];
        for (let k = Math.max(0, f - trail); k <= f; k++) { const q = at(t.centre, k); if (q) pts.push(q); }
        if (pts.length > 1) overlay.add(line(pts, 0xffab40, 0.6));
      }
    }
  }
  if (state.truth && $('showtruth').checked) {
    for (const [name, t] of state.truth) {
      if (state.result && !state.result.has(name)) continue;
      const c = at(t.centre, f);
      if (c) overlay.add(dot(c, 0x40c4ff, 1.0));
      const parent = parentOf(name);
      const pc = parent && state.truth.has(parent) ? at(state.truth.get(parent).centre, f) : null;
      if (c && pc) overlay.add(line([pc, c], 0x40c4ff, 0.8));
    }
  }
  drawPicks();
}

function showFrame(fr) {
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.BufferAttribute(fr.positions, 3));
  g.setIndex(new THREE.BufferAttribute(fr.triangles, 1));
  g.computeVertexNormals();
  g.computeBoundingBox();
  g.computeBoundingSphere();
  const old = mesh.geometry;
  mesh.geometry = g;
  old.dispose();
  if ($('follow').checked) {
    const centre = g.boundingBox.getCenter(new THREE.Vector3());
    const delta = centre.clone().sub(controls.target);
    controls.target.add(delta);
    camera.position.add(delta);
  }
  state.shown = fr.index;
  $('frameinfo').textContent = `frame ${fr.index} / ${state.info.frame_count - 1} · ${fr.time.toFixed(3)} s`;
  $('frame').value = fr.index;
  drawOverlay();
  drawErrors();
}

// One frame is loaded at a time: while the slider races ahead, the load under
// way goes on to whichever frame is wanted when it ends, instead of queueing
// every frame passed over.
let loading = false;
async function setFrame(i) {
  state.frame = Math.max(0, Math.min(state.info.frame_count - 1, i | 0));
  if (loading) return null;
  loading = true;
  let want = state.frame;
  try {
    for (;;) {
      const fr = await loadFrame(want);
      if (state.frame === want) { showFrame(fr); return fr; }
      want = state.frame;
    }
  } catch (e) {
    setPlaying(false);
    state.shown = want; // so playback is not stuck waiting for it
    $('frameinfo').textContent = `frame ${want}: ${e.message}`;
    return null;
  } finally {
    loading = false;
  }
}
state.setFrame = setFrame;

function frameCamera(fr) {
  const box = new THREE.Box3().setFromBufferAttribute(new THREE.BufferAttribute(fr.positions, 3));
  const size = box.getSize(new THREE.Vector3()).length();
  const centre = box.getCenter(new THREE.Vector3());
  markerRadius = size * 0.008;
  controls.target.copy(centre);
  camera.position.copy(centre).add(new THREE.Vector3(0.35, 0.25, 1).normalize().multiplyScalar(size * 1.5));
  camera.near = size / 1000;
  camera.far = size * 20;
  camera.updateProjectionMatrix();
  sun.position.copy(centre).add(new THREE.Vector3(1, 2, 1.5).multiplyScalar(size));
}

// ---- playback ----
let lastTick = null, clock = 0;
function tick(now) {
  requestAnimationFrame(tick);
  if (state.playing && lastTick != null) {
    clock += ((now - lastTick) / 1000) * Number($('speed').value) * state.fps;
    // Advance only once the shown frame caught up, so slow decodes slow playback instead of skipping.
    if (clock >= 1 && state.shown === state.frame) {
      const steps = Math.floor(clock);
      clock -= steps;
      const next = (state.frame + steps) % state.info.frame_count;
      setFrame(next);
      for (let k = 1; k <= 2; k++) loadFrame((next + k) % state.info.frame_count); // read ahead
    }
  }
  lastTick = now;
  controls.update();
  renderer.render(scene, camera);
}
function setPlaying(on) {
  state.playing = on;
  $('play').textContent = on ? '❚❚ pause' : '▶ play';
}
$('play').onclick = () => setPlaying(!state.playing);
$('frame').oninput = (e) => { setPlaying(false); setFrame(Number(e.target.value)); };
for (const id of ['trail', 'showresult', 'showtruth']) $(id).onchange = drawOverlay;
$('wire').onchange = (e) => { meshMaterial.wireframe = e.target.checked; };
window.addEventListener('keydown', (e) => {
  if (e.target.tagName === 'INPUT' && e.target.type !== 'range') return;
  if (e.key === ' ') { e.preventDefault(); setPlaying(!state.playing); }
  if (e.key === 'ArrowRight') setFrame(state.frame + 1);
  if (e.key === 'ArrowLeft') setFrame(state.frame - 1);
});

// ---- flagged frames on the slider, error plot ----
function drawFlags() {
  const c = $('flags'), g = c.getContext('2d');
  c.width = c.clientWidth; c.height = 6;
  g.clearRect(0, 0, c.width, c.height);
  if (!state.result) return;
  g.fillStyle = '#ff5252';
  const n = Math.max(1, state.info.frame_count - 1);
  for (const t of state.result.values()) {
    for (const tr of [t.centre, t.a, t.b]) {
      for (const f of tr ? tr.flagged : []) g.fillRect((f / n) * (c.width - 2), 0, 2, 6);
    }
  }
}
const palette = ['#ffd54f', '#4fc3f7', '#aed581', '#f06292', '#ba68c8', '#ff8a65', '#4db6ac', '#e0e0e0'];
let errorSeries = null; // [{name, mm: [...]}]
function computeErrors() {
  if (!state.result || !state.truth) return;
  errorSeries = [];
  for (const [name, t] of state.result) {
    const truth = state.truth.get(name);
    if (!truth || !t.centre || !truth.centre) continue;
    const mm = [];
    for (let f = 0; f < state.info.frame_count; f++) {
      const a = at(t.centre, f), b = at(truth.centre, f);
      mm.push(a && b ? a.distanceTo(b) * 1000 : null);
    }
    errorSeries.push({ name, mm });
  }
  if (!errorSeries.length) return;
  $('errors').hidden = false;
  $('legend').innerHTML = errorSeries
    .map((s, k) => `<span><i class="swatch" style="background:${palette[k % palette.length]}"></i>${s.name}</span>`)
    .join('');
}
function drawErrors() {
  if (!errorSeries || !errorSeries.length) return;
  const c = $('errplot'), g = c.getContext('2d');
  c.width = c.clientWidth; c.height = c.clientHeight;
  const max = Math.max(1, ...errorSeries.flatMap((s) => s.mm.filter((v) => v != null)));
  const n = Math.max(1, state.info.frame_count - 1);
  const x = (f) => 4 + (f / n) * (c.width - 8), y = (v) => c.height - 4 - (v / max) * (c.height - 18);
  g.clearRect(0, 0, c.width, c.height);
  g.fillStyle = '#889'; g.font = '11px system-ui';
  g.fillText(`${max.toFixed(0)} mm`, 6, 11);
  errorSeries.forEach((s, k) => {
    g.strokeStyle = palette[k % palette.length]; g.lineWidth = 1.2; g.beginPath();
    let pen = false;
    s.mm.forEach((v, f) => {
      if (v == null) { pen = false; return; }
      if (pen) g.lineTo(x(f), y(v)); else g.moveTo(x(f), y(v));
      pen = true;
    });
    g.stroke();
  });
  g.strokeStyle = '#fff'; g.beginPath(); g.moveTo(x(state.frame), 0); g.lineTo(x(state.frame), c.height); g.stroke();
}
$('errplot').onclick = (e) => {
  const c = e.target;
  setPlaying(false);
  setFrame(Math.round(((e.offsetX - 4) / (c.clientWidth - 8)) * (state.info.frame_count - 1)));
};

// ---- calibration ----
const HINTS = {
  none: 'drag: orbit · right-drag: pan · wheel: zoom',
  pickA: 'click point a on the mesh (the nearest vertex is used) · drag to turn the view',
  pickB: 'click point b, across the limb from a · drag to turn the view',
  suggest: 'click the limb at the joint: the pair across it is suggested',
};
const SIDES = ['left', 'right'];
const CHAIN = [['shoulder', 'elbow', 'wrist'], ['hip', 'knee', 'ankle']];
const PRESETS = SIDES.flatMap((s) => CHAIN.flat().map((j) => `${s}_${j}`));
// The parent a joint list implies: left_elbow -> left_shoulder, left_knee -> left_hip, ...
function impliedParent(name) {
  for (const chain of CHAIN) {
    for (let k = 1; k < chain.length; k++) {
      if (name.endsWith(chain[k])) {
        const parent = name.slice(0, name.length - chain[k].length) + chain[k - 1];
        if (state.cal.joints.some((j) => j.name === parent)) return parent;
      }
    }
  }
  return null;
}
$('preset').innerHTML = PRESETS.map((p) => `<option>${p}</option>`).join('');

function entry(name, frame = Number($('pickframe').value)) {
  if (frame === 0) return state.cal.joints.find((j) => j.name === name);
  let e = state.cal.frame1.find((j) => j.name === name);
  if (!e) { e = { name, a: null, b: null }; state.cal.frame1.push(e); }
  return e;
}
function anchorPosition(anchor, fr) {
  if (!anchor) return null;
  if ('Vertex' in anchor) {
    const i = anchor.Vertex;
    if (!fr || 3 * i + 2 >= fr.positions.length) return null;
    return new THREE.Vector3(fr.positions[3 * i], fr.positions[3 * i + 1], fr.positions[3 * i + 2]);
  }
  return new THREE.Vector3(...anchor.Point);
}
const anchorText = (a) => (!a ? '—' : 'Vertex' in a ? `v${a.Vertex}` : `(${a.Point.map((c) => c.toFixed(3)).join(', ')})`);
function midpoint(j, fr) {
  const a = anchorPosition(j.a, fr), b = anchorPosition(j.b, fr);
  return a && b ? a.add(b).multiplyScalar(0.5) : null;
}

function renderJoints() {
  const ul = $('joints');
  ul.innerHTML = '';
  for (const j of state.cal.joints) {
    const li = document.createElement('li');
    li.className = j.name === state.selected ? 'selected' : '';
    li.dataset.joint = j.name;
    const others = state.cal.joints.filter((o) => o.name !== j.name).map((o) => o.name);
    const f1 = state.cal.frame1.find((e) => e.name === j.name && (e.a || e.b));
    li.innerHTML = `<span class="name">${j.name}<br><span class="muted">a ${anchorText(j.a)} · b ${anchorText(j.b)}${f1 ? ` · frame 1: ${anchorText(f1.a)} ${anchorText(f1.b)}` : ''}</span></span>`;
    const parent = document.createElement('select');
    parent.title = 'parent joint';
    parent.innerHTML = ['<option value="">no parent</option>', ...others.map((o) => `<option>${o}</option>`)].join('');
    parent.value = j.parent || '';
    parent.onclick = (e) => e.stopPropagation();
    parent.onchange = () => { j.parent = parent.value || null; drawOverlay(); };
    const del = document.createElement('button');
    del.textContent = '✕';
    del.title = 'remove';
    del.onclick = (e) => {
      e.stopPropagation();
      state.cal.joints = state.cal.joints.filter((o) => o !== j);
      state.cal.frame1 = state.cal.frame1.filter((o) => o.name !== j.name);
      for (const o of state.cal.joints) if (o.parent === j.name) o.parent = null;
      if (state.selected === j.name) state.selected = null;
      renderJoints();
    };
    li.append(parent, del);
    li.onclick = () => { state.selected = j.name; renderJoints(); };
    ul.appendChild(li);
  }
  const can = state.selected != null;
  for (const id of ['pickA', 'pickB', 'suggest']) {
    $(id).disabled = !can;
    $(id).classList.toggle('active', state.mode === id);
  }
  $('hint').textContent = HINTS[state.mode] || HINTS.none;
  drawPicks();
}

function addJoint(name) {
  name = name.trim();
  if (!name) return;
  if (!state.cal.joints.some((j) => j.name === name)) {
    state.cal.joints.push({ name, a: null, b: null, parent: null });
    // The new joint fills in its own parent and any child already listed.
    for (const j of state.cal.joints) if (!j.parent) j.parent = impliedParent(j.name);
  }
  state.selected = name;
  renderJoints();
}
$('add').onclick = () => { addJoint($('typed').value || $('preset').value); $('typed').value = ''; };

function drawPicks() {
  clearGroup(picks);
  const pf = Number($('pickframe').value);
  if (state.frame !== pf) return;
  const fr = pf === 0 ? state.frame0 : state.frame1;
  const list = pf === 0 ? state.cal.joints : state.cal.frame1;
  for (const j of list) {
    const sel = j.name === state.selected;
    const a = anchorPosition(j.a, fr), b = anchorPosition(j.b, fr);
    // The selected joint's pair stands out; the others stay small and dim.
    if (a) picks.add(dot(a, sel ? 0xff5722 : 0xa1887f, sel ? 1.5 : 0.6));
    if (b) picks.add(dot(b, sel ? 0x00e5ff : 0x80a0a8, sel ? 1.5 : 0.6));
    if (a && b) {
      picks.add(line([a, b], sel ? 0xffffff : 0x8a8f99));
      picks.add(dot(a.clone().add(b).multiplyScalar(0.5), 0xffffff, sel ? 1.1 : 0.5));
    }
  }
  const j = state.selected && entry(state.selected, pf);
  $('picked').textContent = j ? `${j.name}: a ${anchorText(j.a)}, b ${anchorText(j.b)}` : '';
}

async function enterMode(mode) {
  state.mode = state.mode === mode ? null : mode;
  if (state.mode) {
    setPlaying(false);
    await setFrame(Number($('pickframe').value));
  }
  renderJoints();
}
for (const id of ['pickA', 'pickB', 'suggest']) $(id).onclick = () => enterMode(id);
$('pickframe').onchange = () => { if (state.mode) setFrame(Number($('pickframe').value)); drawPicks(); };

// A click (not a drag) on the mesh picks; the nearest corner of the hit triangle is the vertex.
const raycaster = new THREE.Raycaster();
let downAt = null;
renderer.domElement.addEventListener('pointerdown', (e) => { downAt = [e.clientX, e.clientY]; });
renderer.domElement.addEventListener('pointerup', (e) => {
  if (!downAt || Math.hypot(e.clientX - downAt[0], e.clientY - downAt[1]) > 4) return;
  if (state.mode && state.selected) pickAt(e.clientX, e.clientY);
});
async function pickAt(clientX, clientY) {
  const r = renderer.domElement.getBoundingClientRect();
  const ndc = new THREE.Vector2(((clientX - r.left) / r.width) * 2 - 1, -((clientY - r.top) / r.height) * 2 + 1);
  raycaster.setFromCamera(ndc, camera);
  const pf = Number($('pickframe').value);
  if (state.shown !== pf) return null; // picks are on the pick frame's mesh only
  const hit = raycaster.intersectObject(mesh)[0];
  if (!hit) return null;
  const j = entry(state.selected, pf);
  if (state.mode === 'suggest') return suggest(j, hit, pf);
  const fr = pf === 0 ? state.frame0 : state.frame1;
  const corners = [hit.face.a, hit.face.b, hit.face.c];
  const nearest = corners.reduce((best, v) =>
    (anchorPosition({ Vertex: v }, fr).distanceTo(hit.point) < anchorPosition({ Vertex: best }, fr).distanceTo(hit.point) ? v : best));
  j[state.mode === 'pickA' ? 'a' : 'b'] = { Vertex: nearest };
  // a, then b, then done.
  state.mode = state.mode === 'pickA' ? 'pickB' : null;
  renderJoints();
  return nearest;
}
state.pickAt = pickAt;
// Where vertex `v` of frame `pf` (0 or 1) is on the screen, in client pixels.
state.screenOf = (v, pf = 0) => {
  const p = anchorPosition({ Vertex: v }, pf === 0 ? state.frame0 : state.frame1);
  camera.updateMatrixWorld();
  p.project(camera);
  const r = renderer.domElement.getBoundingClientRect();
  return [r.left + ((p.x + 1) / 2) * r.width, r.top + ((1 - p.y) / 2) * r.height];
};

async function suggest(j, hit, pf) {
  // The parent's (or a child's) midpoint gives the bone, when it is picked.
  const fr = pf === 0 ? state.frame0 : state.frame1;
  const list = pf === 0 ? state.cal.joints : state.cal.frame1;
  const self = state.cal.joints.find((o) => o.name === j.name);
  const neighbours = state.cal.joints.filter((o) => o.name === self.parent || o.parent === self.name);
  const neighbour = neighbours.map((o) => midpoint(list.find((e) => e.name === o.name) || {}, fr)).find((p) => p);
  const body = { frame: pf, point: hit.point.toArray(), direction: raycaster.ray.direction.toArray() };
  if (neighbour) body.neighbour = neighbour.toArray();
  const r = await fetch('/api/suggest', { method: 'POST', body: JSON.stringify(body) });
  const answer = await r.json();
  if (!r.ok) return message(answer.error, false);
  j.a = { Vertex: answer.a };
  j.b = { Vertex: answer.b };
  state.mode = null;
  message(`suggested v${answer.a} and v${answer.b} for ${j.name}`, true);
  renderJoints();
  return answer;
}

function message(text, ok) {
  $('calmsg').textContent = text;
  $('calmsg').className = `msg ${ok ? 'ok' : 'error'}`;
}

// The calibration file's text, in the format `voltrack track` reads.
function ron(anchor) {
  if (!anchor) return 'None';
  return 'Vertex' in anchor ? `Vertex(${anchor.Vertex})` : `Point(${anchor.Point.join(', ')})`;
}
function calibrationText() {
  const entryText = (j, full) => {
    let s = `        (name: ${JSON.stringify(j.name)}, a: ${ron(j.a)}, b: ${ron(j.b)}`;
    if (full && j.parent) s += `, parent: Some(${JSON.stringify(j.parent)})`;
    if (full && j.centre) s += `, centre: Some((${j.centre.join(', ')}))`;
    return `${s}),\n`;
  };
  const frame1 = state.cal.frame1.filter((e) => e.a || e.b);
  let text = `(\n    joints: [\n${state.cal.joints.map((j) => entryText(j, true)).join('')}    ],\n`;
  if (frame1.length) text += `    frame1: [\n${frame1.map((j) => entryText(j, false)).join('')}    ],\n`;
  return `${text})\n`;
}
state.calibrationText = calibrationText;
$('save').onclick = async () => {
  const r = await fetch('/api/calibration', { method: 'POST', body: calibrationText() });
  const answer = await r.json();
  if (r.ok) message(`saved ${answer.joints} joints to ${answer.saved}`, true);
  else message(answer.error, false);
  state.lastSave = { ok: r.ok, ...answer };
};

// ---- start ----
async function start() {
  state.info = await getJson('/api/info');
  $('desc').textContent = state.info.description;
  $('frame').max = state.info.frame_count - 1;
  if (state.info.frame1_shares_topology) {
    $('pickframe').querySelector('option[value="1"]').disabled = true;
  }
  const calibration = await getJson('/api/calibration');
  if (calibration.path) {
    $('calpath').textContent = calibration.calibration
      ? `editing ${calibration.path}` : `new file: ${calibration.path}`;
  } else {
    $('calpath').textContent = 'start with --calibration FILE to save pairs';
    $('save').disabled = true;
  }
  if (calibration.error) message(`the existing file is not valid:\n${calibration.error}`, false);
  if (calibration.calibration) {
    state.cal = { joints: calibration.calibration.joints, frame1: calibration.calibration.frame1 || [] };
    for (const j of state.cal.joints) j.parent = j.parent || null;
  }
  if (state.info.has_result) state.result = indexTracks(await getJson('/api/result'));
  if (state.info.has_truth) state.truth = indexTracks(await getJson('/api/truth'));
  $('showresult').parentElement.hidden = !state.result;
  $('showtruth').parentElement.hidden = !state.truth;
  const parts = [];
  if (state.result) parts.push('result: joints (large) and points coloured by confidence, green high to red low; bones yellow; flagged frames red under the slider');
  if (state.truth) parts.push('truth: blue');
  $('colours').textContent = parts.join('; ');
  state.frame0 = await loadFrame(0);
  if (state.info.frame_count > 1) {
    state.frame1 = await loadFrame(1);
    if (state.frame1.time > state.frame0.time) state.fps = 1 / (state.frame1.time - state.frame0.time);
  }
  resize();
  frameCamera(state.frame0);
  computeErrors();
  drawFlags();
  renderJoints();
  await setFrame(0);
  requestAnimationFrame(tick);
  state.ready = true;
}
start().catch((e) => { $('desc').textContent = `error: ${e.message}`; state.error = e.message; });
