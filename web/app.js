// The page of odestudy serve: one session on the server (its own problem, integrator and
// thread), its scenes and frames over Server-Sent Events, the controls as JSON requests.
// Everything numerical (status, energy, h_max, cost) is the engine's own; the page only draws
// and words it. The drawing knows nothing of cloth: particles, a triangle list, springs, pins
// and an obstacle, as the server describes them (app/serve/scene.hpp).
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { vertexLitMaterial } from './vertex_lit.js';
import { FrameQueue } from './frame_queue.js';

const $ = (id) => document.getElementById(id);

// ------------------------------------------------------------------------------------------
// Words and numbers.

const METHOD_NAMES = {
  'explicit-euler': 'explicit Euler',
  'symplectic-euler': 'symplectic Euler',
  'implicit-euler': 'implicit Euler',
  'implicit-euler-cg': 'implicit Euler with CG',
  'implicit-midpoint': 'implicit midpoint',
  'baraff-witkin': 'Baraff-Witkin',
  'velocity-verlet': 'velocity Verlet',
  'verlet': 'Verlet',
  'verlet-constrained': 'Verlet with constraints',
  'rk4': 'RK4',
  'midpoint': 'the midpoint rule',
  'heun': "Heun's method",
};
const methodName = (name) => METHOD_NAMES[name] ?? name;

// A number as a person writes it: 1.9e-4, 0.0148, 3550.
function num(x, digits = 2) {
  if (x === null || x === undefined || !Number.isFinite(x)) return '–';
  if (x === 0) return '0';
  const e = Math.floor(Math.log10(Math.abs(x)));
  if (e < -3 || e > 5) {
    let m = (x / 10 ** e).toFixed(digits - 1);
    if (m.includes('.')) m = m.replace(/0+$/, '').replace(/\.$/, '');
    return `${m}e${e}`;
  }
  return String(Number(x.toPrecision(digits)));
}

// ------------------------------------------------------------------------------------------
// State.

const state = {
  session: null,
  problems: [],
  integrators: [],
  scene: null,
  frame: null, // the frame the view shows (the panel's words are this frame's)
  newest: null, // the newest frame received
  queue: new FrameQueue(), // frames received, not drawn yet (web/frame_queue.js)
  drawnSeq: -1, // the seq of the frame drawn last
  received: 0,
  shown: 0,
  animationFrames: 0,
  shownTimes: [],
  rafTimes: [],
  sceneWaiters: [],
  panelAt: -Infinity, // performance.now() of the last update of the panel's words and plots
  textFrame: null, // the frame whose words the panel shows
  shownStatus: null,
  energy: [],
  cg: [],
  plotted: 0, // plot samples recorded; the plots are redrawn when it changes
  plottedShown: -1,
  energyScale: null,
  errors: [],
};

// ------------------------------------------------------------------------------------------
// The server.

async function request(method, path, body) {
  const init = { method, headers: {} };
  if (body !== undefined) {
    init.body = JSON.stringify(body);
    init.headers['Content-Type'] = 'application/json';
  }
  const res = await fetch(path, init);
  let json = null;
  try {
    json = await res.json();
  } catch {
    json = { error: `${method} ${path}: HTTP ${res.status} without a JSON body` };
  }
  return { ok: res.ok, status: res.status, json };
}

function showError(message) {
  const box = $('error');
  box.textContent = message;
  box.hidden = false;
}

function clearError() {
  $('error').hidden = true;
  $('error').textContent = '';
}

// Sends a control; the server's one-line message appears when it refuses it.
async function control(c) {
  if (!state.session) return false;
  state.controlSentAt = performance.now();
  const r = await request('POST', '/api/control', { session: state.session, ...c });
  if (r.ok) {
    clearError();
  } else {
    showError(r.json.error);
  }
  return r.ok;
}

function nextScene() {
  return new Promise((resolve) => state.sceneWaiters.push(resolve));
}

// ------------------------------------------------------------------------------------------
// three.js: the view.

const view = $('view');
const renderer = new THREE.WebGLRenderer({ antialias: false });
renderer.setPixelRatio(window.devicePixelRatio);
view.appendChild(renderer.domElement);

const scene3 = new THREE.Scene();
scene3.background = new THREE.Color(0x1d2027);
const camera = new THREE.PerspectiveCamera(40, 1, 0.01, 100);
camera.up.set(0, 0, 1); // gravity points along -z
scene3.add(new THREE.HemisphereLight(0xffffff, 0x606870, 1.4));
// A light from over the viewer's shoulder: the side of the cloth one looks at is lit.
const headlight = new THREE.DirectionalLight(0xffffff, 2.2);
headlight.position.set(0.3, 0.6, 0);
camera.add(headlight);
scene3.add(camera);

const world = new THREE.Group();
scene3.add(world);
let drawn = null; // what the current scene draws
let viewChanged = true; // draw at the next animation frame

// The drag listener comes before OrbitControls' own, so that a press on a particle can turn
// the controls off before they see it.
renderer.domElement.addEventListener('pointerdown', onPointerDown);
const orbit = new OrbitControls(camera, renderer.domElement);
orbit.enableDamping = false;

function resize() {
  const w = view.clientWidth, h = view.clientHeight;
  renderer.setSize(w, h);
  camera.aspect = w / Math.max(1, h);
  camera.updateProjectionMatrix();
}
window.addEventListener('resize', resize);
resize();

function disposeDrawn() {
  if (!drawn) return;
  world.clear();
  for (const o of drawn.disposables) o.dispose();
  drawn = null;
}

function buildDrawing(g) {
  disposeDrawn();
  const n = g.particles;
  const positions = new Float32Array(3 * n);
  const attribute = new THREE.BufferAttribute(positions, 3).setUsage(THREE.DynamicDrawUsage);
  const disposables = [];
  const keep = (o) => (disposables.push(o), o);

  const surface = keep(new THREE.BufferGeometry());
  surface.setAttribute('position', attribute);
  let mesh = null;
  if (g.triangles.length > 0) {
    surface.setIndex(g.triangles);
    // Lambert's diffuse light per vertex: on software WebGL the per-fragment shading of the
    // surface was the largest cost of a frame (web/vertex_lit.js).
    const material = keep(vertexLitMaterial(0xeadcb4));
    mesh = new THREE.Mesh(surface, material);
    world.add(mesh);
  }
  const points = new THREE.Points(surface,
    keep(new THREE.PointsMaterial({ color: 0x9ec5ff, size: 4, sizeAttenuation: false })));
  world.add(points);

  const springGeometry = keep(new THREE.BufferGeometry());
  springGeometry.setAttribute('position', attribute);
  springGeometry.setIndex(g.springs);
  const springs = new THREE.LineSegments(springGeometry,
    keep(new THREE.LineBasicMaterial({ color: 0x6f8fbf, transparent: true, opacity: 0.55 })));
  world.add(springs);

  const pinGeometry = keep(new THREE.SphereGeometry(1, 16, 12));
  const pins = new THREE.InstancedMesh(pinGeometry,
    keep(new THREE.MeshStandardMaterial({ color: 0xd03a2f })), Math.max(1, g.pinned.length));
  pins.count = g.pinned.length;
  world.add(pins);

  const obstacleMaterial = keep(new THREE.MeshStandardMaterial({
    color: 0x7d8a99, roughness: 0.6, transparent: true, opacity: 0.85,
  }));
  const o = g.obstacle;
  if (o.shape === 'sphere') {
    const s = new THREE.Mesh(keep(new THREE.SphereGeometry(o.radius, 48, 24)), obstacleMaterial);
    s.position.fromArray(o.center);
    world.add(s);
  } else if (o.shape === 'plane') {
    const p = new THREE.Mesh(keep(new THREE.PlaneGeometry(6, 6)), obstacleMaterial);
    const normal = new THREE.Vector3().fromArray(o.normal);
    p.quaternion.setFromUnitVectors(new THREE.Vector3(0, 0, 1), normal);
    p.position.copy(normal.multiplyScalar(o.offset));
    world.add(p);
  }

  const dragLine = new THREE.Line(keep(new THREE.BufferGeometry()),
    keep(new THREE.LineBasicMaterial({ color: 0xffd54a })));
  dragLine.geometry.setAttribute('position',
    new THREE.BufferAttribute(new Float32Array(6), 3).setUsage(THREE.DynamicDrawUsage));
  dragLine.visible = false;
  world.add(dragLine);

  drawn = {
    n, positions, attribute, surface, mesh, points, springs, pins, dragLine, disposables,
    pinned: new Set(g.pinned), pinList: g.pinned, framed: false, size: 1, exploded: false,
    lastPositions: null, lastDrag: null,
  };
  applyDisplay();
}

function applyDisplay() {
  if (!drawn) return;
  const hasMesh = drawn.mesh !== null && !drawn.exploded;
  if (drawn.mesh) drawn.mesh.visible = hasMesh && $('show-mesh').checked;
  drawn.springs.visible = !drawn.exploded && ($('show-springs').checked || (!hasMesh && drawn.n < 64));
  drawn.points.visible = $('show-points').checked || !hasMesh;
  viewChanged = true;
}
for (const id of ['show-mesh', 'show-springs', 'show-points'])
  $(id).addEventListener('change', applyDisplay);

// base64 (RFC 4648, with padding) straight into the bytes of a Float32Array, four characters
// to three bytes: no string or array per frame (atob and a copy were two 12 KB allocations a
// frame for the 32 x 32 cloth). The server writes little-endian float32 (app/serve/session.cpp),
// as every platform a browser runs on stores them.
const BASE64_DIGITS = 'ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/';
const BASE64_VALUE = new Uint8Array(128);
for (let i = 0; i < 64; ++i) BASE64_VALUE[BASE64_DIGITS.charCodeAt(i)] = i;
function decodePositions(base64, into) {
  const bytes = new Uint8Array(into.buffer, into.byteOffset, into.byteLength);
  let end = base64.length;
  while (end > 0 && base64.charCodeAt(end - 1) === 61) --end; // '=' padding
  const size = Math.floor((end * 3) / 4);
  if (size !== bytes.length) {
    throw new Error(`a frame of ${size} bytes of positions for ${bytes.length} expected`);
  }
  let o = 0, i = 0;
  for (; i + 4 <= end; i += 4) {
    const v = (BASE64_VALUE[base64.charCodeAt(i)] << 18) |
      (BASE64_VALUE[base64.charCodeAt(i + 1)] << 12) |
      (BASE64_VALUE[base64.charCodeAt(i + 2)] << 6) | BASE64_VALUE[base64.charCodeAt(i + 3)];
    bytes[o++] = v >> 16;
    bytes[o++] = (v >> 8) & 255;
    bytes[o++] = v & 255;
  }
  if (i < end) { // 2 or 3 characters left: 1 or 2 bytes
    let v = 0;
    for (let k = 0; k < 4; ++k) {
      v = (v << 6) | (i + k < end ? BASE64_VALUE[base64.charCodeAt(i + k)] : 0);
    }
    bytes[o++] = v >> 16;
    if (o < size) bytes[o++] = (v >> 8) & 255;
  }
}

// Frames the camera, once per scene, on the particles' bounding box extended downwards by its
// size: under gravity (-z) what starts there hangs or falls below it.
function frameView() {
  const box = new THREE.Box3().setFromBufferAttribute(drawn.attribute);
  const size = Math.max(box.getSize(new THREE.Vector3()).length(), 1e-3);
  box.min.z -= 0.9 * size;
  const sphere = box.getBoundingSphere(new THREE.Sphere());
  const distance = sphere.radius / Math.sin(THREE.MathUtils.degToRad(camera.fov / 2));
  drawn.size = size;
  // A floor grid under it all, for depth.
  const grid = new THREE.GridHelper(4 * size, 20, 0x3a404c, 0x2c313a);
  grid.rotation.x = Math.PI / 2;
  grid.position.set(sphere.center.x, sphere.center.y, box.min.z);
  world.add(grid);
  drawn.disposables.push(grid.geometry, grid.material);
  camera.position.copy(sphere.center)
    .add(new THREE.Vector3(1.0, -1.25, 0.4).normalize().multiplyScalar(distance));
  camera.near = distance / 100;
  camera.far = distance * 100;
  camera.updateProjectionMatrix();
  orbit.target.copy(sphere.center);
  orbit.update();
  drawn.framed = true;
}

const pinMatrix = new THREE.Matrix4();
// Returns false when the frame brings nothing new to draw (a paused or stopped session's
// frames repeat the last positions).
function drawFrame(f) {
  if (f.positions === drawn.lastPositions && f.drag === null && drawn.lastDrag === null) {
    return false;
  }
  drawn.lastPositions = f.positions;
  drawn.lastDrag = f.drag;
  decodePositions(f.positions, drawn.positions);
  drawn.attribute.needsUpdate = true;
  drawn.surface.computeBoundingSphere();
  if (!drawn.framed) frameView();
  // An exploded state (a run about to diverge) is drawn as points: its triangles would span
  // the view many times over, which software rendering takes seconds to fill.
  drawn.exploded = drawn.surface.boundingSphere.radius > 50 * drawn.size;
  applyDisplay();
  if (drawn.mesh && !drawn.exploded) drawn.surface.computeVertexNormals();
  const r = drawn.size * 0.012;
  drawn.pinList.forEach((p, k) => {
    pinMatrix.makeScale(r, r, r).setPosition(
      drawn.positions[3 * p], drawn.positions[3 * p + 1], drawn.positions[3 * p + 2]);
    drawn.pins.setMatrixAt(k, pinMatrix);
  });
  drawn.pins.instanceMatrix.needsUpdate = true;
  const line = drawn.dragLine;
  if (f.drag) {
    const a = line.geometry.getAttribute('position');
    const p = f.drag.particle;
    a.array.set([drawn.positions[3 * p], drawn.positions[3 * p + 1], drawn.positions[3 * p + 2],
      ...f.drag.target]);
    a.needsUpdate = true;
    line.visible = true;
  } else {
    line.visible = false;
  }
  return true;
}

// Draws when there is something new: a frame, a turned view, a new size (a paused or diverged
// session costs nothing to show).
orbit.addEventListener('change', () => { viewChanged = true; });
window.addEventListener('resize', () => { viewChanged = true; });

// The one animation loop: the view at the next queued engine frame (one per animation frame,
// web/frame_queue.js), the panel's words and plots, those of the frame drawn, at most 10 times
// a second (a reader sees no more; each change of text or plot is style, layout, paint and
// raster of the panel, work that on software rendering shares the CPU with drawing the view)
// and at once when the status changes.
function animate(now) {
  requestAnimationFrame(animate);
  state.animationFrames += 1;
  state.rafTimes.push(now);
  const next = drawn ? state.queue.take() : null;
  if (next) {
    if (next.status !== 'ok' && state.frame?.status === 'ok') state.stoppedAt = now;
    state.frame = next;
    state.drawnSeq = next.seq;
    if (drawFrame(next)) {
      state.shown += 1;
      state.shownTimes.push(now);
      viewChanged = true;
    }
  }
  const f = state.frame;
  if (f && (f.status !== state.shownStatus || now - state.panelAt >= 100)) {
    state.panelAt = now;
    if (f !== state.textFrame) showText(f);
    if (state.plotted !== state.plottedShown) drawPlots();
  }
  while (state.shownTimes.length && now - state.shownTimes[0] > 1000) state.shownTimes.shift();
  while (state.rafTimes.length && now - state.rafTimes[0] > 1000) state.rafTimes.shift();
  if (viewChanged) renderer.render(scene3, camera);
  viewChanged = false;
}

// ------------------------------------------------------------------------------------------
// Dragging a particle: a press near a free particle holds it at the point under the mouse on
// the plane through it facing the camera; the server adds the spring (app/serve/drag.hpp).

const drag = { particle: null, plane: new THREE.Plane(), sending: false, pending: null };

// The particle's position on the page, in CSS pixels (also used by the browser tests).
function particleScreen(p) {
  const rect = renderer.domElement.getBoundingClientRect();
  const v = new THREE.Vector3(
    drawn.positions[3 * p], drawn.positions[3 * p + 1], drawn.positions[3 * p + 2]).project(camera);
  return { x: rect.left + (v.x + 1) / 2 * rect.width, y: rect.top + (1 - v.y) / 2 * rect.height };
}

// Of the free particles within 12 pixels of the pointer, the one nearest the camera.
function pick(event) {
  if (!drawn) return null;
  const rect = renderer.domElement.getBoundingClientRect();
  const v = new THREE.Vector3();
  let best = null, bestDepth = Infinity;
  for (let p = 0; p < drawn.n; ++p) {
    if (drawn.pinned.has(p)) continue;
    v.set(drawn.positions[3 * p], drawn.positions[3 * p + 1], drawn.positions[3 * p + 2])
      .project(camera);
    const x = rect.left + (v.x + 1) / 2 * rect.width, y = rect.top + (1 - v.y) / 2 * rect.height;
    if (Math.hypot(x - event.clientX, y - event.clientY) < 12 && v.z < bestDepth) {
      best = p;
      bestDepth = v.z;
    }
  }
  return best;
}

function pointerRay(event) {
  const rect = renderer.domElement.getBoundingClientRect();
  const ndc = new THREE.Vector2(
    ((event.clientX - rect.left) / rect.width) * 2 - 1,
    -((event.clientY - rect.top) / rect.height) * 2 + 1);
  const ray = new THREE.Raycaster();
  ray.setFromCamera(ndc, camera);
  return ray.ray;
}

// One drag request in flight at a time; the newest target waits for it.
async function sendDrag(target) {
  drag.pending = target;
  if (drag.sending) return;
  drag.sending = true;
  while (drag.pending !== undefined) {
    const t = drag.pending;
    drag.pending = undefined;
    await control({ drag: t === null ? null : { particle: drag.particle, target: t } });
  }
  drag.sending = false;
}

function onPointerDown(event) {
  if (event.button !== 0 || !state.frame || state.frame.status !== 'ok') return;
  const p = pick(event);
  if (p === null) return;
  orbit.enabled = false;
  drag.particle = p;
  const x = new THREE.Vector3(
    drawn.positions[3 * p], drawn.positions[3 * p + 1], drawn.positions[3 * p + 2]);
  drag.plane.setFromNormalAndCoplanarPoint(camera.getWorldDirection(new THREE.Vector3()), x);
  renderer.domElement.setPointerCapture(event.pointerId);
  sendDrag(x.toArray());
  event.preventDefault();
}

renderer.domElement.addEventListener('pointermove', (event) => {
  if (drag.particle === null) return;
  const hit = pointerRay(event).intersectPlane(drag.plane, new THREE.Vector3());
  if (hit) sendDrag(hit.toArray());
});

function endDrag() {
  if (drag.particle === null) return;
  sendDrag(null);
  drag.particle = null;
  orbit.enabled = true;
}
renderer.domElement.addEventListener('pointerup', endDrag);
renderer.domElement.addEventListener('pointercancel', endDrag);

// ------------------------------------------------------------------------------------------
// The panel.

const H_MIN = -6, H_MAX = -1; // log10 range of the h slider

// Parameters with a slider of their own, where a problem has them (log scale: [lo, hi]).
const QUICK = [
  { name: 'n', kind: 'int', lo: 2, hi: 64 },
  { name: 'ks_structural', kind: 'log', lo: 1e1, hi: 1e6, label: 'stiffness' },
  { name: 'kd', kind: 'log', lo: 1e-3, hi: 1e2, label: 'damping' },
];

function parameterInput(name, value, accepted, onChange) {
  const label = document.createElement('label');
  label.title = `accepted: ${accepted ?? ''}`;
  label.append(document.createTextNode(name));
  let input;
  const choices = /^one of (.*)$/.exec(accepted ?? '');
  if (typeof value === 'boolean') {
    input = document.createElement('input');
    input.type = 'checkbox';
    input.checked = value;
    input.addEventListener('change', () => onChange(input.checked));
  } else if (choices) {
    input = document.createElement('select');
    for (const c of choices[1].split(', ')) input.add(new Option(c, c));
    input.value = value;
    input.addEventListener('change', () => onChange(input.value));
  } else {
    input = document.createElement('input');
    input.type = 'text';
    input.value = String(value);
    input.addEventListener('change', () => onChange(input.value));
  }
  input.dataset.name = name;
  label.append(input);
  return label;
}

function fillParameters(sc) {
  const entry = state.problems.find((p) => p.name === sc.problem);
  const params = $('params');
  params.replaceChildren();
  for (const [name, value] of Object.entries(sc.set)) {
    params.append(parameterInput(name, value, entry?.accepted?.[name],
      (v) => control({ set: { [name]: v } })));
  }
  const quick = $('quick-params');
  quick.replaceChildren();
  for (const q of QUICK) {
    if (!(q.name in sc.set)) continue;
    const row = document.createElement('div');
    row.className = 'quick';
    const name = document.createElement('span');
    name.className = 'name';
    name.textContent = q.label ?? q.name;
    const slider = document.createElement('input');
    slider.type = 'range';
    slider.id = `quick-${q.name}`;
    const text = document.createElement('input');
    text.className = 'num';
    text.id = `quick-${q.name}-text`;
    text.value = String(sc.set[q.name]);
    if (q.kind === 'log') {
      slider.min = Math.log10(q.lo);
      slider.max = Math.log10(q.hi);
      slider.step = 0.01;
      slider.value = Math.log10(Math.max(q.lo, sc.set[q.name]));
    } else {
      slider.min = q.lo;
      slider.max = q.hi;
      slider.step = 1;
      slider.value = sc.set[q.name];
    }
    const fromSlider = () => (q.kind === 'log' ? num(10 ** Number(slider.value), 3) : slider.value);
    slider.addEventListener('input', () => { text.value = fromSlider(); });
    slider.addEventListener('change', () => control({ set: { [q.name]: fromSlider() } }));
    text.addEventListener('change', () => control({ set: { [q.name]: text.value } }));
    row.append(name, slider, text);
    quick.append(row);
  }
}

function fillOptions(sc) {
  const options = $('options');
  options.replaceChildren();
  for (const [name, value] of Object.entries(sc.opt)) {
    options.append(parameterInput(name, value, undefined, (v) => control({ opt: { [name]: v } })));
  }
  if (options.children.length === 0) options.textContent = 'none';
}

function setH(h) {
  $('h').value = Math.log10(h);
  $('h-text').value = num(h, 3);
}

function placeHmax(sc) {
  const mark = $('hmax-mark');
  const text = $('hmax');
  if (sc.h_max) {
    const x = (Math.log10(sc.h_max) - H_MIN) / (H_MAX - H_MIN);
    mark.style.left = `calc(${(100 * Math.min(Math.max(x, 0), 1)).toFixed(2)}% - 1px)`;
    mark.style.display = 'block';
    text.textContent = `predicted h_max = ${num(sc.h_max, 3)} for ${methodName(sc.integrator)} ` +
      `(${sc.h_max_basis})`;
  } else {
    mark.style.display = 'none';
    text.textContent = sc.h_max_unconditional
      ? `${methodName(sc.integrator)}: no step limit (${sc.h_max_basis})`
      : `no predicted h_max: ${sc.h_max_basis}`;
  }
}

function onScene(sc) {
  const sameGeometry = state.scene && drawn && state.scene.problem === sc.problem &&
    drawn.n === sc.geometry.particles &&
    JSON.stringify(state.scene.geometry) === JSON.stringify(sc.geometry);
  state.scene = sc;
  if (!sameGeometry) buildDrawing(sc.geometry);
  $('problem').value = sc.problem;
  $('integrator').value = sc.integrator;
  fillParameters(sc);
  fillOptions(sc);
  setH(sc.dt);
  placeHmax(sc);
  clearPlots();
  state.queue.clear(); // the old scene's frames
  for (const resolve of state.sceneWaiters.splice(0)) resolve(sc);
}

// The status line in words, from the frame and the scene's predicted limits.
function statusWords(f, sc) {
  const limitOf = (method) => sc.limits?.[method] ?? {};
  const against = (h, method) => {
    const l = limitOf(method);
    if (l.h_max) {
      return `h = ${num(h, 3)} is ${h > l.h_max ? 'above' : 'below'} the limit ${num(l.h_max)} ` +
        `for ${methodName(method)}`;
    }
    if (l.unconditional) return `h = ${num(h)}; ${methodName(method)} has no step limit here`;
    return `h = ${num(h)}; no predicted limit for ${methodName(method)}`;
  };
  if (f.status === 'diverged' && f.diverged_at) {
    const l = limitOf(f.stopped.integrator);
    // Below the predicted limit: the prediction is the fastest mode's alone (scene.hpp).
    const why = l.h_max && f.stopped.h <= l.h_max
      ? `; the limit is predicted from the fastest mode alone, and other modes went unstable`
      : '';
    return `diverged at step ${f.diverged_at.step}, t = ${num(f.diverged_at.t, 3)}: ` +
      `${against(f.stopped.h, f.stopped.integrator)}${why} (Reset to start again)`;
  }
  if (f.status !== 'ok') return `${f.status}: ${f.message} (Reset to start again)`;
  const what = f.paused ? 'paused' : 'running';
  return `${what} at t = ${num(f.t, 3)} s (step ${f.step}): ${against(f.h, f.integrator)}`;
}

function onFrame(f) {
  const sc = state.scene;
  if (!sc || f.scene !== sc.scene) return;
  state.received += 1;
  f.arrival = state.received; // its place in the order of arrival (for the browser tests)
  state.newest = f;
  state.queue.push(f);
  recordPlots(f);
}

// Writes to the page only what changed (setting textContent replaces the text node and
// invalidates layout and paint even when the text is the same; reading it forces nothing).
function put(id, property, value) {
  const element = $(id);
  if (element[property] !== value) element[property] = value;
}

function showText(f) {
  state.textFrame = f;
  state.shownStatus = f.status;
  const sc = state.scene;
  put('status', 'textContent', statusWords(f, sc));
  put('status', 'className', `status ${f.status}`);
  put('engine-message', 'textContent', f.message ?? '');
  put('pause', 'textContent', f.paused ? 'Run' : 'Pause');
  put('realtime', 'checked', f.realtime);
  // Not while a person types a number in.
  if (document.activeElement !== $('substeps')) put('substeps', 'value', String(f.substeps));
  put('r-t', 'textContent', `${num(f.t, 4)} s, step ${f.step}`);
  put('r-energy', 'textContent', f.energy === null ? 'n/a'
    : `${num(f.energy, 4)} J (at the start ${num(f.energy0, 4)} J)`);
  const c = f.cost;
  if (c.steps > 0) {
    put('r-cost', 'textContent', `${num(c.rhs_per_step, 3)} force evaluations, ` +
      `${num(c.cg_per_step, 3)} CG iterations, ` +
      (c.factorizations_per_step > 0 ? `${num(c.factorizations_per_step, 3)} factorizations, ` : '') +
      `${num(c.seconds_per_step * 1e6, 3)} µs ` +
      `(${c.steps} steps a frame)`);
  }
  put('r-wall', 'textContent', f.wall_per_sim_second === null ? '–'
    : `${num(f.wall_per_sim_second, 3)} s (compute ${num(f.compute_per_sim_second, 2)} s)`);
  put('r-fps', 'textContent', `server ${num(f.fps, 3)}, shown ${state.shownTimes.length}`);
}

function clearPlots() {
  state.energy = [];
  state.cg = [];
  state.energyScale = null;
  state.plotted += 1;
}

function recordPlots(f) {
  const c = f.cost;
  // Time went back (Reset): the plots start again.
  const last = state.energy[state.energy.length - 1];
  if (last && f.t < last[0]) clearPlots();
  if (c.steps > 0 && f.energy !== null) {
    state.plotted += 1;
    state.energy.push([f.t, f.energy]);
    state.cg.push([f.t, c.cg_per_step]);
    if (state.energy.length > 600) state.energy.shift();
    if (state.cg.length > 600) state.cg.shift();
  }
}

// ------------------------------------------------------------------------------------------
// Plots: energy (log |E| once it has grown a hundredfold past its first half second) and CG
// iterations per step.

// willReadFrequently: a canvas in memory, drawn by the page's own process. Without it Chromium
// draws 2D canvases through the GPU process, and on software WebGL each redraw then waits for
// that process (GPU backpressure, RasterImplementation::Finish in a trace), which is busy
// rendering and compositing the view.
const contexts = new Map();
function context2d(canvas) {
  if (!contexts.has(canvas)) {
    contexts.set(canvas, canvas.getContext('2d', { willReadFrequently: true }));
  }
  return contexts.get(canvas);
}

function plot(canvas, series, { log = false, color = '#2f5fb3' } = {}) {
  const ctx = context2d(canvas);
  const w = canvas.width, h = canvas.height;
  ctx.clearRect(0, 0, w, h);
  if (series.length < 2) return null;
  const ys = series.map(([, y]) => (log ? Math.log10(Math.max(Math.abs(y), 1e-300)) : y));
  const x0 = series[0][0], x1 = series[series.length - 1][0];
  let lo = Math.min(...ys), hi = Math.max(...ys);
  if (hi - lo < 1e-12 * Math.max(1, Math.abs(hi))) { lo -= 1; hi += 1; }
  ctx.strokeStyle = color;
  ctx.lineWidth = 1.5;
  ctx.beginPath();
  series.forEach(([x], i) => {
    const px = ((x - x0) / Math.max(x1 - x0, 1e-300)) * (w - 4) + 2;
    const py = h - 3 - ((ys[i] - lo) / (hi - lo)) * (h - 6);
    if (i === 0) ctx.moveTo(px, py); else ctx.lineTo(px, py);
  });
  ctx.stroke();
  ctx.fillStyle = '#5b636e';
  ctx.font = '10px system-ui';
  const label = (v) => (log ? `1e${v.toFixed(1)}` : num(v, 3));
  ctx.fillText(label(hi), 3, 10);
  ctx.fillText(label(lo), 3, h - 4);
  return { lo, hi };
}

function drawPlots() {
  state.plottedShown = state.plotted;
  const e = state.energy;
  if (e.length > 0 && state.energyScale === null && e[e.length - 1][0] - e[0][0] >= 0.5) {
    state.energyScale = Math.max(...e.map(([, y]) => Math.abs(y)), 1e-12);
  }
  const grown = state.energyScale !== null &&
    Math.max(...e.map(([, y]) => Math.abs(y))) > 100 * state.energyScale;
  plot($('energy-plot'), e, { log: grown, color: grown ? '#b3261e' : '#2f5fb3' });
  put('energy-scale', 'textContent', grown ? '(log |E|: it has grown)' : '(J, linear)');
  plot($('cg-plot'), state.cg, { color: '#1b7f3b' });
}

// ------------------------------------------------------------------------------------------
// Presets: the report's teaching runs on the 32 x 32 cloth, each step from the scene's
// predicted limits.

const PRESETS = [
  { label: "Explicit Euler at the notes' step (h = 1e-3 s)", integrator: 'explicit-euler',
    dt: () => 1e-3 },
  { label: 'Symplectic Euler just below its limit (0.95 h_max)', integrator: 'symplectic-euler',
    dt: (l) => 0.95 * l['symplectic-euler'].h_max },
  { label: 'Symplectic Euler just above its limit (1.05 h_max)', integrator: 'symplectic-euler',
    dt: (l) => 1.05 * l['symplectic-euler'].h_max },
  { label: 'Implicit Euler with CG at 10× the limit (see the damping)',
    integrator: 'implicit-euler-cg', dt: (l) => 10 * l['symplectic-euler'].h_max },
];

async function applyPreset(p) {
  const arrived = nextScene();
  if (!(await control({ problem: 'cloth', set: { n: 32 }, reset: true, paused: false }))) return;
  const sc = await arrived;
  await control({ integrator: p.integrator, dt: Number(p.dt(sc.limits).toPrecision(3)),
    reset: true, realtime: true });
}

// ------------------------------------------------------------------------------------------
// Wiring.

function wire() {
  $('problem').addEventListener('change', () => control({ problem: $('problem').value }));
  $('integrator').addEventListener('change',
    () => control({ integrator: $('integrator').value }));
  $('h').addEventListener('input', () => { $('h-text').value = num(10 ** Number($('h').value), 3); });
  $('h').addEventListener('change', () => control({ dt: $('h-text').value }));
  $('h-text').addEventListener('change', () => control({ dt: $('h-text').value }));
  $('realtime').addEventListener('change', () => control({ realtime: $('realtime').checked }));
  $('substeps').addEventListener('change', () => control({ substeps: $('substeps').value }));
  const togglePause = () => control({ paused: !(state.newest?.paused) });
  $('pause').addEventListener('click', togglePause);
  // Space pauses and runs (also while a particle is held).
  window.addEventListener('keydown', (event) => {
    if (event.code !== 'Space' || event.target.closest?.('input, select, button')) return;
    event.preventDefault();
    togglePause();
  });
  $('step').addEventListener('click', () => control({ step: $('substeps').value }));
  $('reset').addEventListener('click', () => control({ reset: true }));
  const presets = $('presets');
  for (const p of PRESETS) {
    const b = document.createElement('button');
    b.textContent = p.label;
    b.addEventListener('click', () => applyPreset(p));
    presets.append(b);
  }
}

async function start() {
  wire();
  requestAnimationFrame(animate);
  const [problems, integrators] = await Promise.all([
    request('GET', '/api/problems'), request('GET', '/api/integrators')]);
  state.problems = problems.json;
  state.integrators = integrators.json;
  for (const p of state.problems) {
    if (p.kind === 'mechanical') $('problem').add(new Option(p.name, p.name));
  }
  for (const m of state.integrators) $('integrator').add(new Option(m.name, m.name));

  const r = await request('POST', '/api/session', {});
  if (!r.ok) {
    $('status').textContent = r.json.error;
    $('status').className = 'status failed';
    return;
  }
  state.session = r.json.session;
  const events = new EventSource(`/api/stream?session=${encodeURIComponent(state.session)}`);
  events.addEventListener('scene', (e) => onScene(JSON.parse(e.data)));
  events.addEventListener('frame', (e) => onFrame(JSON.parse(e.data)));
  events.addEventListener('error', () => {
    // The session ends with its stream: no reconnecting to a freed session.
    events.close();
    $('status').textContent = 'the server closed this session (stopped?); reload the page';
    $('status').className = 'status failed';
  });
  window.addEventListener('pagehide', () => {
    navigator.sendBeacon('/api/close', JSON.stringify({ session: state.session }));
  });
}

// For the browser tests (web/tests/run.mjs) and the curious: read-only views of the state.
window.__odestudy = {
  get session() { return state.session; },
  get scene() { return state.scene; },
  // The frame the view shows, and the newest received (the shown one is at most
  // queueCapacity - 1 received frames older).
  get frame() { return state.frame; },
  get newest() { return state.newest; },
  // The frame whose words the panel shows (one drawn; the panel changes at most 10 times a
  // second).
  get textFrame() { return state.textFrame; },
  get queueCapacity() { return state.queue.capacity; },
  // The most received frames newer than a frame when it was drawn, and the frames never drawn.
  get maxLag() { return state.queue.maxLag; },
  get dropped() { return state.queue.dropped; },
  get received() { return state.received; },
  get shown() { return state.shown; },
  // requestAnimationFrame callbacks since the page loaded (shown counts those that drew a new
  // engine frame).
  get animationFrames() { return state.animationFrames; },
  // The seq of the frame the view shows.
  get drawnSeq() { return state.drawnSeq; },
  get shownPerSecond() { return state.shownTimes.length; },
  get animationFramesPerSecond() { return state.rafTimes.length; },
  // performance.now() of the last control sent, and of the first frame of a stopped run.
  get controlSentAt() { return state.controlSentAt; },
  get stoppedAt() { return state.stoppedAt; },
  positions: () => (drawn ? Array.from(drawn.positions) : []),
  particleScreen,
  // The particle a press at (x, y) would pick, or null.
  pickAt: (x, y) => pick({ clientX: x, clientY: y }),
};

start();
