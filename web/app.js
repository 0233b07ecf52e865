// The meshmorph editor: two views to pair features on, a third to preview the morph. Talks to the
// JSON API of `meshmorph serve` (docs/editor.md). The page's state is in `state` (also
// window.meshmorph, which the browser test reads).
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';

const $ = (id) => document.getElementById(id);

const state = {
  server: null,                       // last GET /api/state
  features: { points: [], lines: [] },
  pending: { source: null, target: null },        // point mode: the half of a pair picked so far
  pendingLine: { source: [], target: [], done: { source: false, target: false } },
  redraw: null,                       // move mode, a line selected: { index, side, path } drawn again
  selected: null,                     // { kind: 'points'|'lines', index }
  paint: new Map(),                   // source file vertex id -> weight in (0, 1]
  job: null,
  result: null,                       // { job, kind: 'morph'|'map', current, report }
  base: null,                         // GET /api/result/base of the result
  pins: [],                           // [{ base_vertex, face, bary }] as on the server
  morph: { loaded: false, time: 0, influences: [] },
  errors: [],
};
window.meshmorph = state;
window.meshmorphViews = () => views;  // for the console
// Where a 3D point of a view is on the page (client pixels): for the browser test and the console.
state.toScreen = (view, x, y, z) => {
  const v = views[view], r = v.canvas.getBoundingClientRect();
  const p = new THREE.Vector3(x, y, z).project(v.camera);
  return { x: r.left + (p.x * 0.5 + 0.5) * r.width, y: r.top + (-p.y * 0.5 + 0.5) * r.height, visible: p.z < 1 };
};

// ---- API ------------------------------------------------------------------------------------------

async function api(method, path, body, raw = false) {
  const init = { method, headers: {} };
  if (body !== undefined) {
    if (body instanceof Blob || body instanceof ArrayBuffer) init.body = body;
    else { init.body = JSON.stringify(body); init.headers['Content-Type'] = 'application/json'; }
  } else if (method !== 'GET') init.body = '';
  const r = await fetch(path, init);
  if (!r.ok) {
    let msg = `${method} ${path}: ${r.status}`;
    try { msg = (await r.json()).error || msg; } catch (e) { /* not JSON */ }
    throw new Error(msg);
  }
  return raw ? r.arrayBuffer() : r.json();
}

function say(text, error = false) {
  const m = $('message');
  m.textContent = text;
  m.classList.toggle('error', error);
  if (error) state.errors.push(text);
}

// ---- views --------------------------------------------------------------------------------------

class View {
  constructor(id) {
    this.id = id;
    this.section = $(`view-${id}`);
    this.canvas = this.section.querySelector('canvas');
    this.labels = this.section.querySelector('.labels');
    this.renderer = new THREE.WebGLRenderer({ canvas: this.canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x111318);
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.001, 1000);
    this.camera.position.set(0, 0, 3);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x445566, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(1, 2, 3);
    this.camera.add(sun);
    this.scene.add(this.camera);
    this.controls = new OrbitControls(this.camera, this.canvas);
    this.controls.enableDamping = false;
    this.mesh = null;
    this.overlay = new THREE.Group();   // features
    this.base = new THREE.Group();      // base domain drawings
    this.scene.add(this.overlay, this.base);
    this.center = new THREE.Vector3();
    this.diag = 1;
    this.labelItems = [];
    new ResizeObserver(() => this.resize()).observe(this.canvas.parentElement);
    this.resize();
  }

  resize() {
    const box = this.canvas.parentElement;
    const w = Math.max(1, box.clientWidth), h = Math.max(1, box.clientHeight);
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
  }

  frame(object, box = new THREE.Box3().setFromObject(object)) {
    box.getCenter(this.center);
    this.diag = box.getSize(new THREE.Vector3()).length() || 1;
    this.controls.target.copy(this.center);
    this.camera.near = this.diag / 1000;
    this.camera.far = this.diag * 100;
    // Far enough that the bounding sphere fits both the vertical and the horizontal field of view.
    const v = THREE.MathUtils.degToRad(this.camera.fov), h = 2 * Math.atan(Math.tan(v / 2) * this.camera.aspect);
    const distance = (0.5 * this.diag) / Math.sin(Math.min(v, h) / 2);
    this.camera.position.copy(this.center).add(new THREE.Vector3(0, 0, 1.02 * distance));
    this.camera.updateProjectionMatrix();
    this.controls.update();
  }

  setMesh(mesh, box) {
    if (this.mesh) {
      this.scene.remove(this.mesh);
      this.mesh.traverse((o) => { if (o.geometry) o.geometry.dispose(); });
    }
    this.mesh = mesh;
    this.scene.add(mesh);
    this.frame(mesh, box);
  }

  // The vertex nearest to where a click hit the mesh (in the geometry's order), or null.
  pick(event) {
    if (!this.mesh) return null;
    const r = this.canvas.getBoundingClientRect();
    const ndc = new THREE.Vector2(((event.clientX - r.left) / r.width) * 2 - 1, -((event.clientY - r.top) / r.height) * 2 + 1);
    const ray = new THREE.Raycaster();
    ray.setFromCamera(ndc, this.camera);
    const hit = ray.intersectObject(this.mesh, false)[0];
    if (!hit || !hit.face) return null;
    const pos = this.mesh.geometry.attributes.position;
    let best = null, bestD = Infinity;
    for (const v of [hit.face.a, hit.face.b, hit.face.c]) {
      const d = new THREE.Vector3().fromBufferAttribute(pos, v).applyMatrix4(this.mesh.matrixWorld).distanceTo(hit.point);
      if (d < bestD) { bestD = d; best = v; }
    }
    return { vertex: best, point: hit.point, raw: hit };
  }

  drawLabels() {
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    for (const { el, position } of this.labelItems) {
      const p = position.clone().project(this.camera);
      const visible = p.z < 1 && Math.abs(p.x) <= 1 && Math.abs(p.y) <= 1;
      el.style.display = visible ? '' : 'none';
      el.style.left = `${(p.x * 0.5 + 0.5) * w}px`;
      el.style.top = `${(-p.y * 0.5 + 0.5) * h}px`;
    }
  }

  render() {
    this.renderer.render(this.scene, this.camera);
    this.drawLabels();
  }
}

const views = { source: new View('source'), target: new View('target'), morph: new View('morph') };
const sides = ['source', 'target'];
const geometry = { source: null, target: null };  // { positions, faces, fileIds, index: Map(fileId -> vertex) }

// Linked cameras: the same view direction and relative distance, each around its own mesh.
let syncing = false;
for (const a of Object.keys(views)) {
  views[a].controls.addEventListener('change', () => {
    if (syncing || !$('link-cameras').checked) return;
    syncing = true;
    const va = views[a];
    const offset = va.camera.position.clone().sub(va.controls.target).divideScalar(va.diag);
    for (const b of Object.keys(views)) {
      if (b === a) continue;
      const vb = views[b];
      vb.camera.position.copy(vb.controls.target).add(offset.clone().multiplyScalar(vb.diag));
      vb.camera.up.copy(va.camera.up);
      vb.controls.update();
    }
    syncing = false;
  });
}

function animate() {
  requestAnimationFrame(animate);
  if (player.playing) player.step();
  for (const v of Object.values(views)) v.render();
}

// ---- meshes -------------------------------------------------------------------------------------

async function loadGeometry(side) {
  const buf = await api('GET', `/api/mesh/${side}/geometry`, undefined, true);
  const dv = new DataView(buf);
  const magic = String.fromCharCode(...new Uint8Array(buf, 0, 4));
  if (magic !== 'MMG1') throw new Error(`${side}: unexpected geometry format`);
  const nv = dv.getUint32(4, true), nf = dv.getUint32(8, true);
  const positions = new Float32Array(buf, 12, 3 * nv);
  const faces = new Uint32Array(buf, 12 + 12 * nv, 3 * nf);
  const fileIds = new Uint32Array(buf, 12 + 12 * nv + 12 * nf, nv);
  const index = new Map();
  fileIds.forEach((id, v) => index.set(id, v));
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.BufferAttribute(positions, 3));
  g.setIndex(new THREE.BufferAttribute(faces, 1));
  g.computeVertexNormals();
  const colors = new Float32Array(3 * nv).fill(0.75);
  g.setAttribute('color', new THREE.BufferAttribute(colors, 3));
  const mesh = new THREE.Mesh(g, new THREE.MeshStandardMaterial({ vertexColors: true, roughness: 0.7, metalness: 0.0, flatShading: false, side: THREE.DoubleSide }));
  geometry[side] = { positions, faces, fileIds, index, nv };
  views[side].setMesh(mesh);
  if (side === 'source') paintColors();
}

function describe(side) {
  const s = state.server && state.server[side];
  if (!s) return 'not loaded';
  const d = s.diagnosis;
  const genus = d.genus === null || d.genus === undefined ? '?' : d.genus;
  const plural = (n, word) => `${n} ${word}${n === 1 ? '' : 's'}`;
  const shape = [d.manifold ? 'manifold' : 'not manifold', d.orientable ? 'orientable' : 'not orientable'];
  if (d.faces_reoriented) shape.push(`${plural(d.faces_reoriented, 'face')} reoriented`);
  return `${s.name}: ${s.vertices} vertices, ${s.faces} faces, ${plural(d.components, 'component')}, genus ${genus}, ` +
    `${plural(d.boundary_loops, 'boundary loop')}, ${shape.join(', ')}`;
}

function showServerState() {
  const s = state.server;
  const m = $('morphable');
  m.textContent = s.morphable.ok ? 'morphable' : s.morphable.reason;
  m.className = 'badge ' + (s.morphable.ok ? 'ok' : (s.source && s.target ? 'bad' : ''));
  for (const side of sides) $(`info-${side}`).textContent = s[side] ? s[side].name : '';
  $('diagnosis').textContent = sides.map((side) => {
    const x = s[side];
    const warn = x && x.warnings.length ? '\n  ' + x.warnings.join('\n  ') : '';
    return `${side}: ${describe(side)}${warn}`;
  }).join('\n');
  $('compute').disabled = !s.morphable.ok || (state.job && state.job.state === 'running');
}

// A features file may leave out "points" or "lines".
function normalized(f) { return { ...f, points: f.points || [], lines: f.lines || [] }; }

async function refresh() {
  state.server = await api('GET', '/api/state');
  state.features = normalized(state.server.features);
  state.pins = state.server.pins;
  showServerState();
  for (const side of sides) {
    if (state.server[side] && (!geometry[side] || geometry[side].name !== state.server[side].name + state.server[side].faces)) {
      await loadGeometry(side);
      geometry[side].name = state.server[side].name + state.server[side].faces;
    }
  }
  drawFeatures();
  if (state.server.result && (!state.result || state.result.job !== state.server.result.job)) await showResult(state.server.result);
}

async function upload(side, file) {
  say(`uploading ${file.name}…`);
  const r = await api('PUT', `/api/mesh/${side}?name=${encodeURIComponent(file.name)}`, file);
  geometry[side] = null;
  await refresh();
  say(`loaded ${file.name}` + (r.features_cleared ? ' (the features no longer fitted and were cleared)' : ''));
}

// ---- features -----------------------------------------------------------------------------------

function vertexPosition(side, fileId) {
  const g = geometry[side];
  if (!g || !g.index.has(fileId)) return null;
  const v = g.index.get(fileId);
  return new THREE.Vector3(g.positions[3 * v], g.positions[3 * v + 1], g.positions[3 * v + 2]);
}

function marker(view, position, color, scale) {
  const m = new THREE.Mesh(new THREE.SphereGeometry(view.diag * scale, 12, 8), new THREE.MeshBasicMaterial({ color, depthTest: true }));
  m.position.copy(position);
  view.overlay.add(m);
}

function label(view, position, text, cls) {
  const el = document.createElement('span');
  el.textContent = text;
  el.className = cls;
  view.labels.appendChild(el);
  view.labelItems.push({ el, position });
}

function polyline(view, points, color) {
  const g = new THREE.BufferGeometry().setFromPoints(points);
  const l = new THREE.Line(g, new THREE.LineBasicMaterial({ color, depthTest: false }));
  l.renderOrder = 2;
  view.overlay.add(l);
}

function featureName(kind, i) {
  const f = state.features[kind][i];
  return f.name || `${kind === 'points' ? 'point' : 'line'} ${i + 1}`;
}

function drawFeatures() {
  for (const side of sides) {
    const view = views[side];
    view.overlay.clear();
    view.labels.replaceChildren();
    view.labelItems = [];
    if (!geometry[side]) continue;
    state.features.points.forEach((p, i) => {
      const pos = vertexPosition(side, p[side]);
      if (!pos) return;
      const sel = state.selected && state.selected.kind === 'points' && state.selected.index === i;
      marker(view, pos, sel ? 0xffffff : 0xff3030, 0.008);
      label(view, pos, featureName('points', i), 'point' + (sel ? ' selected' : ''));
    });
    state.features.lines.forEach((l, i) => {
      const pts = l[side].map((id) => vertexPosition(side, id)).filter((p) => p);
      const sel = state.selected && state.selected.kind === 'lines' && state.selected.index === i;
      polyline(view, pts, sel ? 0xffffff : 0xffd000);
      if (pts.length) {
        marker(view, pts[0], 0xffd000, 0.006);
        marker(view, pts[pts.length - 1], 0xffd000, 0.006);
        label(view, pts[Math.floor(pts.length / 2)], featureName('lines', i), 'line' + (sel ? ' selected' : ''));
      }
    });
    const pend = state.pending[side];
    if (pend !== null) marker(view, vertexPosition(side, pend), 0xffa000, 0.01);
    const pl = state.redraw && state.redraw.side === side ? state.redraw.path : state.pendingLine[side];
    if (pl.length) {
      const pts = pl.map((id) => vertexPosition(side, id));
      polyline(view, pts, 0xffa000);
      marker(view, pts[0], 0xffa000, 0.007);
    }
  }
  drawFeatureList();
  const p = state.pending, pl = state.pendingLine;
  $('pending').textContent =
    p.source !== null ? `point: source ${p.source} picked; click its partner on the target` :
    p.target !== null ? `point: target ${p.target} picked; click its partner on the source` :
    pl.source.length || pl.target.length ? `line: source ${pl.source.length} vertices${pl.done.source ? ' (done)' : ''}, target ${pl.target.length}${pl.done.target ? ' (done)' : ''}` : '';
  $('finish-line').disabled = !(mode() === 'line' && (pl.source.length >= 2 && !pl.done.source || pl.target.length >= 2 && !pl.done.target) ||
    mode() === 'move' && state.redraw && state.redraw.path.length >= 2);
}

function drawFeatureList() {
  const ol = $('feature-list');
  ol.replaceChildren();
  for (const kind of ['points', 'lines']) {
    state.features[kind].forEach((f, i) => {
      const li = document.createElement('li');
      if (state.selected && state.selected.kind === kind && state.selected.index === i) li.className = 'selected';
      const tag = document.createElement('span');
      tag.className = `kind-${kind === 'points' ? 'point' : 'line'}`;
      tag.textContent = kind === 'points' ? '● ' : '━ ';
      const name = document.createElement('input');
      name.value = f.name || '';
      name.placeholder = featureName(kind, i);
      name.addEventListener('focus', () => { state.selected = { kind, index: i }; drawFeatures(); name.focus(); });
      name.addEventListener('change', () => { f.name = name.value; saveFeatures(); });
      const ids = document.createElement('small');
      ids.textContent = kind === 'points' ? ` ${f.source}↔${f.target} ` : ` ${f.source.length}↔${f.target.length} vertices `;
      const del = document.createElement('button');
      del.textContent = '✕';
      del.title = 'delete';
      del.addEventListener('click', () => { state.features[kind].splice(i, 1); state.selected = null; saveFeatures(); });
      li.append(tag, name, ids, del);
      ol.appendChild(li);
    });
  }
}

// PUT the features; on a refusal the server's copy is reloaded (nothing half-applied).
async function saveFeatures() {
  try {
    const r = await api('PUT', '/api/features', state.features);
    state.features = normalized(r.features);
    state.pins = (await api('GET', '/api/pins')).pins;  // a new base domain clears the pins (an added point keeps them)
    say(`${state.features.points.length} feature points, ${state.features.lines.length} feature lines`);
  } catch (e) {
    say(e.message, true);
    state.features = normalized((await api('GET', '/api/features')).features);
  }
  drawFeatures();
}

function mode() { return document.querySelector('input[name=mode]:checked').value; }

async function onPick(side, hit) {
  const id = geometry[side].fileIds[hit.vertex];
  const m = mode();
  if (m === 'point') {
    state.pending[side] = id;
    if (state.pending.source !== null && state.pending.target !== null) {
      state.features.points.push({ name: `point ${state.features.points.length + 1}`, source: state.pending.source, target: state.pending.target });
      state.pending = { source: null, target: null };
      await saveFeatures();
    } else drawFeatures();
  } else if (m === 'line') {
    const pl = state.pendingLine;
    if (pl.done[side]) { say(`the ${side} side of this line is finished; draw the other side`); return; }
    const path = pl[side];
    if (!path.length) path.push(id);
    else if (path[path.length - 1] !== id) {
      try {
        const r = await api('POST', '/api/path', { side, from: path[path.length - 1], to: id });
        path.push(...r.path.slice(1));
      } catch (e) { say(e.message, true); }
    }
    drawFeatures();
  } else if (m === 'move') {
    if (!state.selected) { say('select a feature in the list first'); return; }
    if (state.selected.kind === 'points') {
      state.features.points[state.selected.index][side] = id;
      await saveFeatures();
      return;
    }
    // A line: its side is drawn again by clicks (the path follows mesh edges); Finish replaces it.
    const r = state.redraw && state.redraw.index === state.selected.index && state.redraw.side === side ? state.redraw : (state.redraw = { index: state.selected.index, side, path: [] });
    if (!r.path.length) r.path.push(id);
    else if (r.path[r.path.length - 1] !== id) {
      try {
        const q = await api('POST', '/api/path', { side, from: r.path[r.path.length - 1], to: id });
        r.path.push(...q.path.slice(1));
      } catch (e) { say(e.message, true); }
    }
    say(`redrawing the ${side} side of ${state.features.lines[r.index].name || featureName('lines', r.index)}: ${r.path.length} vertices; Finish replaces it`);
    drawFeatures();
  }
}

async function finishLineSide() {
  const r = state.redraw;
  if (mode() === 'move' && r) {
    state.redraw = null;
    if (r.path.length < 2) { say('a line needs two vertices or more'); return; }
    state.features.lines[r.index][r.side] = r.path;
    await saveFeatures();
    return;
  }
  const pl = state.pendingLine;
  for (const side of sides) if (pl[side].length >= 2 && !pl.done[side]) { pl.done[side] = true; break; }
  if (pl.done.source && pl.done.target) {
    state.features.lines.push({ name: `line ${state.features.lines.length + 1}`, source: pl.source, target: pl.target });
    state.pendingLine = { source: [], target: [], done: { source: false, target: false } };
    await saveFeatures();
  } else drawFeatures();
}

// ---- paint (spatial control) --------------------------------------------------------------------

function paintColors() {
  const g = geometry.source;
  if (!g || !views.source.mesh) return;
  const c = views.source.mesh.geometry.attributes.color;
  for (let v = 0; v < g.nv; ++v) {
    const w = state.paint.get(g.fileIds[v]) || 0;
    c.setXYZ(v, 0.75 + 0.25 * w, 0.75 - 0.45 * w, 0.75 - 0.55 * w);
  }
  c.needsUpdate = true;
}

function paintAt(point) {
  const g = geometry.source;
  const r = Number($('brush').value) * views.source.diag;
  const p = new THREE.Vector3();
  for (let v = 0; v < g.nv; ++v) {
    p.set(g.positions[3 * v], g.positions[3 * v + 1], g.positions[3 * v + 2]);
    const d = p.distanceTo(point);
    if (d >= r) continue;
    const x = d / r, w = 1 - x * x * (3 - 2 * x);  // smooth falloff: a soft transition band
    const id = g.fileIds[v];
    state.paint.set(id, Math.max(state.paint.get(id) || 0, w));
  }
  paintColors();
}

// ---- pins (coarse user control of M0) ------------------------------------------------------------

// The base vertex whose image on the target is nearest the pointer on screen (within 12 px), or null.
function nearestImage(event) {
  const b = state.base;
  if (!b) return null;
  const view = views.target, r = view.canvas.getBoundingClientRect();
  const fixed = new Set(state.features.points.map((p) => p.source));
  let best = null, bestD = 12;
  const p = new THREE.Vector3();
  for (let i = 0; i < b.target_images.length / 3; ++i) {
    if (fixed.has(b.source_base.vertex_ids[i])) continue;
    p.set(b.target_images[3 * i], b.target_images[3 * i + 1], b.target_images[3 * i + 2]).project(view.camera);
    const d = Math.hypot((p.x * 0.5 + 0.5) * r.width - (event.clientX - r.left), (-p.y * 0.5 + 0.5) * r.height - (event.clientY - r.top));
    if (d < bestD && p.z < 1) { bestD = d; best = i; }
  }
  return best;
}

// The target surface point (face, barycentric) under the pointer.
function surfacePoint(hit) {
  const g = geometry.target, f = hit.faceIndex;
  const corner = (k) => { const v = g.faces[3 * f + k]; return new THREE.Vector3(g.positions[3 * v], g.positions[3 * v + 1], g.positions[3 * v + 2]); };
  const w = new THREE.Triangle(corner(0), corner(1), corner(2)).getBarycoord(hit.point, new THREE.Vector3());
  const bary = [Math.max(0, w.x), Math.max(0, w.y), Math.max(0, w.z)];
  const sum = bary[0] + bary[1] + bary[2];
  return { face: f, bary: bary.map((x) => x / sum) };
}

async function setPins(pins) {
  try {
    state.pins = (await api('PUT', '/api/pins', { pins })).pins;
  } catch (e) { say(e.message, true); return; }
  $('clear-pins').disabled = !state.pins.length;
  await startJob({ kind: 'map' });
}

async function ensureMap() {
  const r = await api('GET', '/api/job');
  if (r.result && r.result.current) return true;
  say('computing the map (base domains) first…');
  await startJob({ kind: 'map' });
  return false;
}

{
  const view = views.target;
  let dragging = null, ghost = null;
  view.canvas.addEventListener('pointerdown', (e) => {
    if (mode() !== 'pin' || e.button !== 0) return;
    const b = nearestImage(e);
    if (b === null) return;
    dragging = b;
    view.controls.enabled = false;
    ghost = new THREE.Mesh(new THREE.SphereGeometry(view.diag * 0.01, 12, 8), new THREE.MeshBasicMaterial({ color: 0xffa000, depthTest: false }));
    ghost.renderOrder = 4;
    ghost.position.set(...state.base.target_images.slice(3 * b, 3 * b + 3));
    view.overlay.add(ghost);
  });
  view.canvas.addEventListener('pointermove', (e) => {
    if (dragging === null) return;
    const hit = view.pick(e);
    if (hit) ghost.position.copy(hit.point);
  });
  view.canvas.addEventListener('pointerup', async (e) => {
    if (dragging === null) return;
    const b = dragging;
    dragging = null;
    view.controls.enabled = true;
    view.overlay.remove(ghost);
    const hit = view.pick(e);
    if (!hit) return;
    const sp = surfacePoint(hit.raw);
    const pins = state.pins.filter((p) => p.base_vertex !== b);
    pins.push({ base_vertex: b, face: sp.face, bary: sp.bary });
    await setPins(pins);
  });
}

// ---- interaction --------------------------------------------------------------------------------

for (const side of sides) {
  const view = views[side];
  let down = null, painting = false;
  view.canvas.addEventListener('pointerdown', (e) => {
    down = { x: e.clientX, y: e.clientY };
    if (side === 'source' && mode() === 'paint' && e.button === 0) {
      const hit = view.pick(e);
      if (hit) { painting = true; paintAt(hit.point); }
    }
  });
  view.canvas.addEventListener('pointermove', (e) => {
    if (!painting) return;
    const hit = view.pick(e);
    if (hit) paintAt(hit.point);
  });
  view.canvas.addEventListener('pointerup', (e) => {
    const wasPainting = painting;
    painting = false;
    if (!down || wasPainting) return;
    const moved = Math.hypot(e.clientX - down.x, e.clientY - down.y);
    down = null;
    if (moved > 4 || mode() === 'view' || mode() === 'paint') return;  // a drag orbits
    const hit = view.pick(e);
    if (hit) onPick(side, hit).catch((err) => say(err.message, true));
  });
}

document.querySelectorAll('input[name=mode]').forEach((r) => r.addEventListener('change', async () => {
  views.source.controls.enabled = mode() !== 'paint';
  if (mode() === 'pin' && (await ensureMap())) {
    $('show-base').checked = true;
    $('paths-on-base').checked = false;  // pins are dropped on the target mesh: show it
    await showBase();
  }
  state.pending = { source: null, target: null };
  drawFeatures();
}));

for (const side of sides) {
  $(`upload-${side}`).addEventListener('change', (e) => {
    const f = e.target.files[0];
    if (f) upload(side, f).catch((err) => say(err.message, true));
    e.target.value = '';
  });
}
$('finish-line').addEventListener('click', () => finishLineSide());
$('load-features').addEventListener('change', async (e) => {
  const f = e.target.files[0];
  e.target.value = '';
  if (!f) return;
  try {
    const json = JSON.parse(await f.text());
    // Points, lines and the file's pins (the server applies them; dragged pins are cleared).
    state.features = normalized(json);
    await saveFeatures();
  } catch (err) { say(`${f.name}: ${err.message}`, true); }
});
// The features file: points, lines and pins. A dragged pin is written as the file's pins are: the
// source vertex its base vertex is, and the pinned target point's position.
function featuresFile() {
  const out = { ...state.features, pins: [...(state.features.pins || [])] };
  const g = geometry.target, ids = state.base ? state.base.source_base.vertex_ids : null;
  for (const p of state.pins) {
    if (!g || !ids) break;
    const xyz = [0, 0, 0];  // (from the page's float mesh: a dragged point, to 1e-7 of the size)
    for (let k = 0; k < 3; ++k) {
      const v = g.faces[3 * p.face + k];
      for (let c = 0; c < 3; ++c) xyz[c] += p.bary[k] * g.positions[3 * v + c];
    }
    out.pins.push({ name: `dragged ${p.base_vertex}`, source: ids[p.base_vertex], target_xyz: xyz });
  }
  if (!out.pins.length) delete out.pins;
  return out;
}
window.meshmorph.featuresFile = featuresFile;

$('save-features').addEventListener('click', () => {
  const blob = new Blob([JSON.stringify(featuresFile(), null, 2) + '\n'], { type: 'application/json' });
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = 'features.json';
  a.click();
  URL.revokeObjectURL(a.href);
});
// The server joins the feature points by lines (a path through them all, on both sides).
$('join-points').addEventListener('click', async () => {
  try {
    const r = await api('POST', '/api/features/join');
    state.features = normalized(r.features);
    state.pins = (await api('GET', '/api/pins')).pins;
    say(`${state.features.points.length} feature points joined by ${state.features.lines.length} feature lines`);
  } catch (e) {
    say(e.message, true);
  }
  drawFeatures();
});
$('clear-paint').addEventListener('click', () => { state.paint.clear(); paintColors(); });
$('clear-pins').addEventListener('click', () => setPins([]));
window.addEventListener('keydown', (e) => {
  if (e.key === 'Enter' && (mode() === 'line' || mode() === 'move')) finishLineSide();
  if (e.key === 'Escape') {
    state.pending = { source: null, target: null };
    state.pendingLine = { source: [], target: [], done: { source: false, target: false } };
    state.redraw = null;
    drawFeatures();
  }
});

// ---- compute and preview ------------------------------------------------------------------------

async function compute() { await startJob({ kind: 'morph' }); }

async function startJob(extra) {
  const body = { schedule: $('schedule').value, ...extra };
  if (state.paint.size) {
    const vertices = [], weights = [];
    for (const [id, w] of state.paint) { vertices.push(id); weights.push(Math.min(1, w)); }
    body.spatial = { vertices, weights, lead: Number($('lead').value) };
  }
  try {
    state.job = (await api('POST', '/api/morph', body)).job;
  } catch (e) { say(e.message, true); return; }
  $('compute').disabled = true;
  $('cancel').disabled = false;
  say(body.kind === 'map' ? 'computing the map…' : 'computing the morph…');
  poll(25);
}

// The job's state, again after `delay` ms while it runs (doubling up to 200 ms: a re-solve after a
// pin takes well under 100 ms and shows at once).
async function poll(delay = 200) {
  let r;
  try { r = await api('GET', '/api/job'); } catch (e) { say(e.message, true); setTimeout(poll, 1000); return; }
  // A finished job that made the base domain anew renumbered the pins (the server keeps them):
  // fetched before the new result's base vertices are drawn.
  if (r.job.state !== 'running' && r.result && (!state.result || state.result.job !== r.result.job)) {
    try { state.pins = (await api('GET', '/api/pins')).pins; } catch (e) { say(e.message, true); }
  }
  state.job = r.job;
  $('progress').value = r.job.fraction;
  $('stage').textContent = r.job.state === 'running' ? `${r.job.stage} (${r.job.seconds.toFixed(1)} s)` : r.job.state;
  if (r.job.state === 'running') { setTimeout(() => poll(Math.min(200, 2 * delay)), delay); return; }
  $('cancel').disabled = true;
  $('compute').disabled = !(state.server && state.server.morphable.ok);
  if (r.job.state === 'done') say(`${r.result && r.result.kind === 'map' ? 'map' : 'morph'} computed in ${r.job.seconds.toFixed(2)} s`);
  else if (r.job.state === 'cancelled') say('cancelled');
  else say(r.job.error, true);
  if (r.result && (!state.result || state.result.job !== r.result.job)) await showResult(r.result);
}

const player = {
  mixer: null, action: null, clip: null, playing: false, last: 0,
  set(t) {
    if (!this.action) return;
    this.action.time = t * this.clip.duration;
    this.mixer.update(0);
    state.morph.time = t;
    state.morph.influences = Array.from(morphMesh().morphTargetInfluences);
    $('time').value = t;
    $('time-label').textContent = `t = ${t.toFixed(2)}`;
  },
  play() {
    this.playing = true;
    this.last = performance.now();
    if (state.morph.time >= 1) this.set(0);
    $('play').textContent = 'Pause';
  },
  pause() { this.playing = false; $('play').textContent = 'Play'; },
  step() {
    const now = performance.now();
    const t = Math.min(1, state.morph.time + (now - this.last) / 1000 / this.clip.duration);
    this.last = now;
    this.set(t);
    if (t >= 1) this.pause();
  },
};

function morphMesh() {
  let found = null;
  views.morph.mesh.traverse((o) => { if (!found && o.isMesh && o.morphTargetInfluences) found = o; });
  return found;
}

async function showResult(result) {
  state.result = result;
  if (result.kind === 'map') {
    const c = $('certificate');
    c.textContent = `map computed (${result.report.pins} pins); Compute for the morph`;
    c.className = '';
    for (const id of ['dl-glb', 'dl-ply', 'dl-frames', 'dl-report']) $(id).classList.add('disabled');
    $('show-base').checked = true;
    await showBase();
    return;
  }
  state.morph.loaded = false;
  const cert = result.report.certificate;
  const c = $('certificate');
  c.textContent = cert.holds ? `certificate holds · ${result.report.metamesh.faces} faces` : `certificate fails: ${cert.failures[0] || ''}`;
  c.className = cert.holds ? 'ok' : 'bad';
  const buf = await api('GET', result.glb, undefined, true);
  const gltf = await new GLTFLoader().parseAsync(buf, '');
  const root = gltf.scene;
  // The box of every frame: the start and each morph target (three's own box of a morphed geometry
  // adds the delta box to the base box, which is far too large).
  let mesh = null;
  root.traverse((o) => { if (!mesh && o.isMesh && o.morphTargetInfluences) mesh = o; });
  const box = new THREE.Box3(), p = new THREE.Vector3(), d = new THREE.Vector3();
  const pos = mesh.geometry.attributes.position;
  for (let i = 0; i < pos.count; ++i) box.expandByPoint(p.fromBufferAttribute(pos, i));
  for (const delta of mesh.geometry.morphAttributes.position || [])
    for (let i = 0; i < pos.count; ++i) box.expandByPoint(p.fromBufferAttribute(pos, i).add(d.fromBufferAttribute(delta, i)));
  views.morph.setMesh(root, box);
  mesh.material.side = THREE.DoubleSide;
  mesh.material.wireframe = $('wireframe').checked;
  player.mixer = new THREE.AnimationMixer(root);
  player.clip = gltf.animations[0];
  player.action = player.mixer.clipAction(player.clip);
  player.action.setLoop(THREE.LoopOnce, 1);
  player.action.clampWhenFinished = true;
  player.action.play();
  player.set(0);
  state.morph.loaded = true;
  state.morph.job = result.job;  // the job whose .glb is shown
  for (const id of ['play', 'time']) $(id).disabled = false;
  const links = { 'dl-glb': result.glb, 'dl-ply': result.metamesh, 'dl-frames': '/api/result/frames.tar?n=30', 'dl-report': '/api/result/report.json' };
  for (const [id, href] of Object.entries(links)) { $(id).href = href; $(id).classList.remove('disabled'); }
  if ($('show-base').checked) await showBase();
}

// The edges of a base domain (flat triangles on its base vertices) as line segments.
function baseEdges(base, color) {
  const p = base.positions, f = base.faces, seg = [];
  for (let i = 0; i < f.length; i += 3)
    for (let k = 0; k < 3; ++k) {
      const a = f[i + k], c = f[i + (k + 1) % 3];
      if (a < c) seg.push(p[3 * a], p[3 * a + 1], p[3 * a + 2], p[3 * c], p[3 * c + 1], p[3 * c + 2]);
    }
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(seg, 3));
  return new THREE.LineSegments(g, new THREE.LineBasicMaterial({ color }));
}

async function showBase() {
  for (const side of sides) views[side].base.clear();
  if (views.target.mesh) views.target.mesh.visible = true;
  if (!$('show-base').checked || !state.result) return;
  const b = await api('GET', '/api/result/base');
  state.base = b;
  // Source: the coarsest level (base domain triangles on the base vertices) and its vertices.
  const sp = b.source_base.positions, sf = b.source_base.faces;
  views.source.base.add(baseEdges(b.source_base, 0x40c0ff));
  // The target's own coarsest level (MAPS on the target alone), in green.
  if (b.target_base) views.target.base.add(baseEdges(b.target_base, 0x50e070));
  // Target: the source base edges as traced on the target, or drawn on the target's own base
  // domain (the paper's Fig. 9, right); red around the regions where the map folds.
  const onBase = $('paths-on-base').checked && b.target_paths_on_base;
  if (views.target.mesh) views.target.mesh.visible = !onBase;  // (the flat base domain in its place)
  const folded = new Set(b.flipped_paths || []);
  (onBase ? b.target_paths_on_base : b.target_paths).forEach((path, e) => {
    const lg = new THREE.BufferGeometry();
    lg.setAttribute('position', new THREE.Float32BufferAttribute(path, 3));
    views.target.base.add(new THREE.Line(lg, new THREE.LineBasicMaterial({ color: folded.has(e) ? 0xff3030 : 0x40c0ff })));
  });
  if (onBase) {  // the flat base triangles themselves, to draw on
    const tg = new THREE.BufferGeometry();
    tg.setAttribute('position', new THREE.Float32BufferAttribute(b.target_base.positions, 3));
    tg.setIndex(b.target_base.faces);
    const flat = new THREE.Mesh(tg, new THREE.MeshBasicMaterial({ color: 0xd8f0d8, side: THREE.DoubleSide, polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1 }));
    views.target.base.add(flat);
  }
  if (b.flipped_triangles && b.flipped_triangles.length) {
    const fg = new THREE.BufferGeometry();
    fg.setAttribute('position', new THREE.Float32BufferAttribute(b.flipped_triangles, 3));
    const red = new THREE.Mesh(fg, new THREE.MeshBasicMaterial({ color: 0xff2020, side: THREE.DoubleSide, depthTest: false }));
    red.renderOrder = 2;
    views.target.base.add(red);
  }
  // M0 of every base vertex: a dot on the target (orange: pinned; red: a feature, not draggable).
  const fixed = new Set(state.features.points.map((p) => p.source));
  const pinned = new Set(state.pins.map((p) => p.base_vertex));
  const colors = [];
  b.source_base.vertex_ids.forEach((id, i) => {
    const c = fixed.has(id) ? [1, 0.2, 0.2] : pinned.has(i) ? [1, 0.6, 0] : [0.3, 0.85, 1];
    colors.push(...c);
  });
  const dg = new THREE.BufferGeometry();
  dg.setAttribute('position', new THREE.Float32BufferAttribute(onBase ? b.target_images_on_base : b.target_images, 3));
  dg.setAttribute('color', new THREE.Float32BufferAttribute(colors, 3));
  const dots = new THREE.Points(dg, new THREE.PointsMaterial({ size: 7, sizeAttenuation: false, vertexColors: true, depthTest: false }));
  dots.renderOrder = 3;
  views.target.base.add(dots);
  const tb = b.target_base ? `; the target's own: ${b.target_base.positions.length / 3} vertices` : '';
  say(`base domain: ${sp.length / 3} vertices, ${sf.length / 3} faces; ${b.target_paths.length} base edges traced on the target; ${b.flipped} flipped${tb}`);
}

$('compute').addEventListener('click', () => compute());
$('cancel').addEventListener('click', () => api('POST', '/api/job/cancel').catch((e) => say(e.message, true)));
$('time').addEventListener('input', (e) => { player.pause(); player.set(Number(e.target.value)); });
$('play').addEventListener('click', () => (player.playing ? player.pause() : player.play()));
$('wireframe').addEventListener('change', (e) => { if (state.morph.loaded) morphMesh().material.wireframe = e.target.checked; });
// For tests and the console: what the views show.
state.inspect = {
  camera: (side) => views[side].camera.position.toArray(),
  wireframe: () => Boolean(state.morph.loaded && morphMesh().material.wireframe),
};
$('show-base').addEventListener('change', () => showBase().catch((e) => say(e.message, true)));
$('paths-on-base').addEventListener('change', () => {
  if (!$('show-base').checked) $('show-base').checked = true;
  showBase().catch((e) => say(e.message, true));
});

// ---- start --------------------------------------------------------------------------------------

animate();
refresh().then(() => {
  state.ready = true;
  if (state.server.job.state === 'running') poll();
  say(state.server.source && state.server.target ? 'pick feature pairs (mode: point), then Compute' : 'load a source and a target mesh');
}).catch((e) => say(e.message, true));
