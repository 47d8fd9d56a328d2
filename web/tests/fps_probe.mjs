// What bounds the frame rate of the odestudy serve page in headless Chromium: the page next to
// baselines that do less, measured side by side (the configurations take turns, round after
// round, so that the machine's load falls on all alike), medians over the rounds.
//
//   node web/tests/fps_probe.mjs [--rounds R] [--seconds S] [--only A,B,...] [--cli PATH]
//                                [--json FILE] [--other-web DIR [--other-cli PATH] [--other-of NAME]]
//
// Each configuration gets a fresh headless /usr/bin/chromium with its flags and one page; after
// 2 s of warm-up, over S seconds (default 4) it measures
//   raf        requestAnimationFrame callbacks per second (the page's own counter)
//   drawn      frames the page drew per second: for the demo page, its count of animate() calls
//              that drew a new engine frame (window.__odestudy.shown); for the baselines, which
//              render in every callback, the same as raf
//   displayed  frames the compositor put on the screen per second (Chromium's trace event
//              Display::FrameDisplayed in the GPU process, counted between two trace markers)
//   gpu, renderer  CPU seconds per second of Chromium's GPU process (SwiftShader rasterizes
//              WebGL and the page there) and of the page's renderer process (its JavaScript)
//   chromium   CPU seconds per second of all of Chromium's processes (browser, network, GPU,
//              renderer): with the kernel's autogroup scheduling (Debian's default), nice
//              orders processes within their session only, so under load what Chromium and the
//              server started here get together is one session's share of the 2 cores
// and, for the sync configurations, how many frames SwiftShader renders per second when the page
// renders back to back without requestAnimationFrame (each frame finished by a 1-pixel
// readPixels): the rasterizer's own ceiling for that scene.
//
// The baseline pages (served by the route below at the server's origin, three.js from
// web/node_modules as the demo loads it): blank counts callbacks only; clear clears a WebGL
// canvas of the demo's view size (930 x 760 of the 1280 x 760 window) every frame; mesh adds a
// 32 x 32 grid (1922 triangles) with the demo's material and lights; cloth also moves its
// vertices every frame and recomputes the normals, as the demo does with each engine frame.
// The demo is the page itself with the server running the 32 x 32 cloth, symplectic Euler at
// 0.95 of its predicted limit, real time (the preset the fps check of run.mjs uses); its
// variants hide or remove the panel or its plots, or change what the server sends.
// --profile N prints the N busiest trace slices of each configuration (threads of the GPU
// process and the renderer by name).
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { servedUrl } from './served_url.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const web = path.resolve(here, '..');
const root = path.resolve(web, '..');
const argv = process.argv.slice(2);
const option = (name, fallback) => {
  const i = argv.indexOf(name);
  return i >= 0 && i + 1 < argv.length ? argv[i + 1] : fallback;
};
const cli = option('--cli', path.join(root, 'build/release/app/odestudy'));
const rounds = Number(option('--rounds', 3));
const seconds = Number(option('--seconds', 4));
const only = option('--only', null)?.split(',');
const jsonOut = option('--json', null);
// Another copy of the page (e.g. the last commit's, to compare a change side by side): served
// by a second server (--other-cli, by default the same program), measured as demo-other.
const otherWeb = option('--other-web', null);
// The configuration demo-other repeats (--other-of NAME, default demo): NAME-other.
const otherOf = option('--other-of', 'demo');
const otherCli = option('--other-cli', cli);
const { chromium } = await import('playwright-core');

// The flags of web/tests/run.mjs.
const BASE_FLAGS = ['--no-sandbox', '--enable-unsafe-swiftshader', '--use-angle=swiftshader',
  '--no-first-run', '--disable-background-networking', '--disable-component-update',
  '--disable-sync', '--disable-default-apps', '--metrics-recording-only'];
const DEMO_WINDOW = { width: 1280, height: 760 };
const DEMO_VIEW = { width: 930, height: 760 };

const configs = [
  { name: 'blank', page: 'blank' },
  { name: 'clear', page: 'clear' },
  { name: 'mesh', page: 'mesh' },
  { name: 'cloth', page: 'cloth' },
  { name: 'demo', page: 'demo' },
  // The demo with its side panel hidden (visibility: no paint, the same layout): what the
  // panel's text and plots cost.
  // The demo with the server taking one step a frame instead of real time: the server's
  // computing (about half a core in real time) no longer competes for the 2 cores.
  { name: 'demo-1step', page: 'demo', control: { realtime: false, substeps: 1 } },
  // The server sending 20 frames a second instead of 60: what receiving the stream costs.
  { name: 'demo-stream20', page: 'demo', control: { fps: 20 } },
  { name: 'demo-nopanel', page: 'demo',
    tweak: () => { document.getElementById('panel').style.visibility = 'hidden'; } },
  // The demo without its side panel (display: none; the view keeps its 930 px): the panel's
  // whole cost, layout, paint, raster and compositing.
  { name: 'demo-nopanel-none', page: 'demo',
    tweak: () => {
      document.getElementById('panel').style.display = 'none';
      Object.assign(document.getElementById('view').style, { flex: 'none', width: '930px' });
    } },
  // The demo with its two plot canvases out of the layout (display: none).
  { name: 'demo-noplots', page: 'demo',
    tweak: () => {
      for (const c of document.querySelectorAll('canvas.plot')) c.style.display = 'none';
    } },
  { name: 'mesh-basic', page: 'mesh', material: 'basic' },
  { name: 'mesh-normal', page: 'mesh', material: 'normal' },
  { name: 'mesh-dpr0.5', page: 'mesh', dpr: 0.5 },
  { name: 'mesh-linear', page: 'mesh', linear: true },
  { name: 'mesh-vertexlit', page: 'mesh', material: 'vertexlit' },
  { name: 'cloth-vertexlit', page: 'cloth', material: 'vertexlit' },
  { name: 'mesh-vertexlit-sync', page: 'mesh', material: 'vertexlit', sync: true },
  { name: 'clear-sync', page: 'clear', sync: true },
  { name: 'mesh-basic-sync', page: 'mesh', material: 'basic', sync: true },
  { name: 'mesh-normal-sync', page: 'mesh', material: 'normal', sync: true },
  { name: 'mesh-dpr0.5-sync', page: 'mesh', dpr: 0.5, sync: true },
  { name: 'mesh-linear-sync', page: 'mesh', linear: true, sync: true },
  { name: 'mesh-sync', page: 'mesh', sync: true },
  { name: 'clear-400x300', page: 'clear', window: { width: 400, height: 300 }, full: true },
  { name: 'clear-800x600', page: 'clear', window: { width: 800, height: 600 }, full: true },
  { name: 'clear-1280x720', page: 'clear', window: { width: 1280, height: 720 }, full: true },
  { name: 'clear-1280x720-aa', page: 'clear', window: { width: 1280, height: 720 }, full: true,
    antialias: true },
  { name: 'clear-aa', page: 'clear', antialias: true },
  { name: 'clear-disable-gpu-vsync', page: 'clear', flags: ['--disable-gpu-vsync'] },
  { name: 'clear-disable-frame-rate-limit', page: 'clear', flags: ['--disable-frame-rate-limit'] },
  { name: 'clear-both-unlimited', page: 'clear',
    flags: ['--disable-gpu-vsync', '--disable-frame-rate-limit'] },
  { name: 'blank-both-unlimited', page: 'blank',
    flags: ['--disable-gpu-vsync', '--disable-frame-rate-limit'] },
  { name: 'clear-use-gl-angle', page: 'clear', flags: ['--use-gl=angle'] },
  { name: 'clear-headless-old', page: 'clear', headlessOld: true },
  { name: 'demo-both-unlimited', page: 'demo',
    flags: ['--disable-gpu-vsync', '--disable-frame-rate-limit'] },
].filter((c) => !only || only.includes(c.name));

// ------------------------------------------------------------------------------------------
// The baseline pages.

function baselinePage({ page, antialias = false, full = false, sync = false, dpr = 1,
  material = 'lambert', linear = false }) {
  const size = full ? 'window.innerWidth, window.innerHeight'
    : `${DEMO_VIEW.width}, ${DEMO_VIEW.height}`;
  const importmap = `<script type="importmap">{"imports": {"three":
    "/node_modules/three/build/three.module.js"}}</script>`;
  if (page === 'blank') {
    return `<!doctype html><body><script>
      window.__probe = { raf: 0, drawn: 0, ready: true };
      function f() { ++window.__probe.raf; ++window.__probe.drawn; requestAnimationFrame(f); }
      requestAnimationFrame(f);</script></body>`;
  }
  return `<!doctype html><html><head>${importmap}<style>body{margin:0;background:#f3f4f6}
    canvas{display:block}</style></head><body><script type="module">
    import * as THREE from 'three';
    import { vertexLitMaterial } from '/vertex_lit.js';
    const renderer = new THREE.WebGLRenderer({ antialias: ${antialias} });
    renderer.setPixelRatio(${dpr});
    if (${linear}) renderer.outputColorSpace = THREE.LinearSRGBColorSpace;
    renderer.setSize(${size});
    document.body.appendChild(renderer.domElement);
    const scene = new THREE.Scene();
    scene.background = new THREE.Color(0x1d2027);
    const camera = new THREE.PerspectiveCamera(40, ${full ? 'window.innerWidth / window.innerHeight' : DEMO_VIEW.width / DEMO_VIEW.height}, 0.01, 100);
    camera.up.set(0, 0, 1);
    camera.position.set(1.2, -1.6, 0.2);
    camera.lookAt(0, 0, -0.4);
    scene.add(new THREE.HemisphereLight(0xffffff, 0x606870, 1.4));
    const headlight = new THREE.DirectionalLight(0xffffff, 2.2);
    headlight.position.set(0.3, 0.6, 0);
    camera.add(headlight);
    scene.add(camera);
    let geometry = null;
    if (${page !== 'clear'}) {
      // The demo's cloth: 32 x 32 particles, two triangles a cell, hanging in the x-z plane.
      const n = 32, positions = new Float32Array(3 * n * n), index = [];
      for (let i = 0; i < n; ++i) for (let j = 0; j < n; ++j) {
        positions.set([j / (n - 1) - 0.5, 0, -i / (n - 1)], 3 * (i * n + j));
        if (i + 1 < n && j + 1 < n) {
          const a = i * n + j;
          index.push(a, a + 1, a + n, a + 1, a + n + 1, a + n);
        }
      }
      geometry = new THREE.BufferGeometry();
      geometry.setAttribute('position',
        new THREE.BufferAttribute(positions, 3).setUsage(THREE.DynamicDrawUsage));
      geometry.setIndex(index);
      geometry.computeVertexNormals();
      const materials = {
        lambert: () => new THREE.MeshLambertMaterial({ color: 0xeadcb4, side: THREE.DoubleSide }),
        basic: () => new THREE.MeshBasicMaterial({ color: 0xeadcb4, side: THREE.DoubleSide }),
        normal: () => new THREE.MeshNormalMaterial({ side: THREE.DoubleSide }),
        vertexlit: () => vertexLitMaterial(0xeadcb4),
      };
      scene.add(new THREE.Mesh(geometry, materials['${material}']()));
    }
    const rest = geometry && geometry.getAttribute('position').array.slice();
    function move(t) {
      if (${page !== 'cloth'}) return;
      const p = geometry.getAttribute('position');
      for (let k = 0; k < p.count; ++k) {
        p.array[3 * k + 1] = 0.1 * Math.sin(6 * rest[3 * k] + 3 * rest[3 * k + 2] + t / 300);
      }
      p.needsUpdate = true;
      geometry.computeVertexNormals();
      geometry.computeBoundingSphere();
    }
    window.__probe = { raf: 0, drawn: 0, ready: true, sync: null };
    if (${sync}) {
      // Back to back, no requestAnimationFrame: each frame waits for SwiftShader (readPixels).
      const gl = renderer.getContext(), pixel = new Uint8Array(4);
      window.__probe.syncRun = (ms) => {
        const t0 = performance.now();
        let frames = 0;
        while (performance.now() - t0 < ms) {
          move(performance.now());
          renderer.render(scene, camera);
          gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, pixel);
          ++frames;
        }
        return frames / ((performance.now() - t0) / 1000);
      };
    } else {
      function animate(now) {
        requestAnimationFrame(animate);
        ++window.__probe.raf;
        move(now);
        renderer.render(scene, camera);
        ++window.__probe.drawn;
      }
      requestAnimationFrame(animate);
    }
    </script></body></html>`;
}

// ------------------------------------------------------------------------------------------
// The server and the measurement.

function startServer(dir, program = cli) {
  const child = spawn(program, ['serve', '--port', '0', '--web', dir, '--exit-with-parent'],
    { stdio: ['ignore', 'pipe', 'inherit'] });
  process.on('exit', () => child.kill('SIGKILL'));
  return servedUrl(child, (code) => `${program} serve exited with ${code}`)
    .then((url) => ({ child, url }));
}

// utime + stime of a process, in seconds (clock ticks of 1/100 s on Linux).
function cpuSeconds(pid) {
  try {
    const fields = fs.readFileSync(`/proc/${pid}/stat`, 'utf8').split(') ')[1].split(' ');
    return (Number(fields[11]) + Number(fields[12])) / 100;
  } catch {
    return NaN;
  }
}

// Chromium's GPU process and the page's renderer: the descendants of a process
// (renderers are children of its zygote) with --type=gpu-process and --type=renderer.
function chromiumProcesses(browserPid) {
  const parent = new Map();
  for (const pid of fs.readdirSync('/proc').filter((d) => /^\d+$/.test(d))) {
    try {
      parent.set(Number(pid),
        Number(fs.readFileSync(`/proc/${pid}/stat`, 'utf8').split(') ')[1].split(' ')[1]));
    } catch {
      // gone
    }
  }
  const descends = (pid) => {
    for (let p = pid; p > 1; p = parent.get(p) ?? 0) if (p === browserPid) return true;
    return false;
  };
  const found = { all: [] };
  for (const pid of parent.keys()) {
    if (pid === browserPid || !descends(pid)) continue;
    try {
      const cmd = fs.readFileSync(`/proc/${pid}/cmdline`, 'utf8');
      if (cmd.includes('chromium')) found.all.push(pid);
      if (cmd.includes('--type=gpu-process')) found.gpu = pid;
      if (cmd.includes('--type=renderer')) found.renderer = pid;
    } catch {
      // gone
    }
  }
  return found;
}

const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

async function measure(config, { url, child }) {
  const flags = [...BASE_FLAGS, ...(config.flags ?? [])];
  // headless 'old' is the separate chrome-headless-shell since Chromium 132; the main binary
  // given --headless=old says so and runs the new mode, which the measurement then shows.
  const browser = await chromium.launch({
    executablePath: '/usr/bin/chromium', headless: true,
    args: config.headlessOld ? [...flags, '--headless=old'] : flags,
  });
  try {
    const page = await browser.newPage({ viewport: config.window ?? DEMO_WINDOW });
    const errors = [];
    page.on('pageerror', (e) => errors.push(e.message));
    page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text().slice(0, 400)); });
    if (config.page === 'demo') {
      await page.goto(url);
      await page.waitForFunction(() => window.__odestudy?.frame?.cost?.steps > 0, null,
        { timeout: 60000 });
      await page.click('#presets button:nth-child(2)'); // symplectic Euler at 0.95 h_max
      await page.waitForFunction(() => window.__odestudy.frame.integrator === 'symplectic-euler' &&
        window.__odestudy.frame.realtime, null, { timeout: 60000 });
      if (config.control) {
        await page.evaluate((c) => fetch('/api/control', { method: 'POST',
          body: JSON.stringify({ session: window.__odestudy.session, ...c }) }), config.control);
      }
      if (config.tweak) await page.evaluate(config.tweak);
    } else {
      const probeUrl = `${url}probe/${config.name}.html`;
      await page.route(probeUrl, (route) => route.fulfill({
        contentType: 'text/html', body: baselinePage(config) }));
      await page.goto(probeUrl);
      await page.waitForFunction(() => window.__probe?.ready, null, { timeout: 60000 });
    }
    await sleep(2000);
    const counters = () => page.evaluate(() => (window.__odestudy
      ? { raf: window.__odestudy.animationFrames, drawn: window.__odestudy.shown,
        received: window.__odestudy.received, t: window.__odestudy.frame.t,
        fps: window.__odestudy.frame.fps, status: window.__odestudy.frame.status }
      : { raf: window.__probe.raf, drawn: window.__probe.drawn }));

    // One browser at a time: its processes are this process's descendants.
    const pids = chromiumProcesses(process.pid);
    const cpu = () => ({ gpu: cpuSeconds(pids.gpu), renderer: cpuSeconds(pids.renderer),
      server: cpuSeconds(child.pid),
      chromium: pids.all.reduce((sum, pid) => sum + cpuSeconds(pid), 0) });
    const cdp = await page.context().newCDPSession(page);
    const events = [];
    cdp.on('Tracing.dataCollected', (e) => events.push(...e.value));
    const complete = new Promise((resolve) => cdp.on('Tracing.tracingComplete', resolve));
    await cdp.send('Tracing.start', { transferMode: 'ReportEvents',
      traceConfig: { includedCategories: ['viz', 'disabled-by-default-devtools.timeline.frame',
        ...(option('--profile', null) ? ['gpu', 'cc', 'toplevel', 'skia', 'blink', 'v8',
          'devtools.timeline',
          'disabled-by-default-devtools.timeline', '__metadata'] : [])] } });
    await sleep(200);
    const a = { c: config.sync ? {} : await counters(), cpu: cpu() };
    const ta = performance.now();
    let syncRate = null;
    if (config.sync) {
      syncRate = await page.evaluate((ms) => window.__probe.syncRun(ms), seconds * 1000);
    } else {
      await sleep(seconds * 1000);
    }
    const b = { c: config.sync ? {} : await counters(), cpu: cpu() };
    const tb = performance.now();
    await cdp.send('Tracing.end');
    await complete;
    const dt = (tb - ta) / 1000;
    // Trace timestamps are microseconds on the browser's monotonic clock; take the events of
    // the middle of the window, between the first and the last counted display.
    const displayed = events.filter((e) => e.name === 'Display::FrameDisplayed').map((e) => e.ts)
      .sort((x, y) => x - y);
    if (option('--profile', null)) {
      const threads = {};
      for (const e of events) {
        if (e.name === 'thread_name') threads[`${e.pid}/${e.tid}`] = e.args.name;
      }
      const busy = {};
      for (const e of events) {
        if (e.ph !== 'X' || !e.dur) continue;
        const key = `${e.pid === pids.gpu ? 'gpu' : e.pid === pids.renderer ? 'renderer' : e.pid}` +
          `/${threads[`${e.pid}/${e.tid}`] ?? e.tid}: ${e.name}`;
        busy[key] = (busy[key] ?? 0) + e.dur / 1e6 / dt;
      }
      console.error(`${config.name}: seconds per second in trace slices (nested slices overlap)`);
      for (const [k, v] of Object.entries(busy).sort((x, y) => y[1] - x[1]).slice(0, Math.max(25, Number(option('--profile', 0))))) {
        console.error(`  ${v.toFixed(3)} ${k.slice(0, 140)}`);
      }
    }
    // Frames the page's compositor submitted (DrawFrame in the renderer).
    const submitted = events.filter((e) => e.name === 'DrawFrame' && e.pid === pids.renderer)
      .map((e) => e.ts).sort((x, y) => x - y);
    const rate = (ts) => (ts.length > 1 ? (ts.length - 1) / ((ts[ts.length - 1] - ts[0]) / 1e6) : 0);
    const result = {
      raf: config.sync ? null : (b.c.raf - a.c.raf) / dt,
      drawn: config.sync ? syncRate : (b.c.drawn - a.c.drawn) / dt,
      submitted: rate(submitted),
      displayed: rate(displayed),
      gpu: (b.cpu.gpu - a.cpu.gpu) / dt,
      renderer: (b.cpu.renderer - a.cpu.renderer) / dt,
      server: (b.cpu.server - a.cpu.server) / dt,
      chromium: (b.cpu.chromium - a.cpu.chromium) / dt,
    };
    if (config.page === 'demo') {
      // Engine frames the page received per second: it can draw at most min(raf, received).
      result.received = (b.c.received - a.c.received) / dt;
      // In real time the server's CPU follows the simulated time it keeps up with (a starved
      // server falls into slow motion and steps less): its CPU per simulated second compares.
      result.sim_per_second = (b.c.t - a.c.t) / dt;
      result.server_per_sim_second = result.server / result.sim_per_second;
      result.server_fps = b.c.fps;
      result.status = b.c.status;
    }
    if (errors.length) result.errors = errors;
    const shot = option('--screenshots', null);
    if (shot) {
      fs.mkdirSync(shot, { recursive: true });
      await page.screenshot({ path: path.join(shot, `${config.name}.png`) });
    }
    return result;
  } finally {
    await browser.close();
  }
}

const median = (v) => {
  const s = v.filter((x) => x !== null && Number.isFinite(x)).sort((x, y) => x - y);
  if (s.length === 0) return null;
  return s.length % 2 ? s[(s.length - 1) / 2] : (s[s.length / 2 - 1] + s[s.length / 2]) / 2;
};

const runs = Object.fromEntries(configs.map((c) => [c.name, []]));
const server = await startServer(web);
const other = otherWeb ? await startServer(otherWeb, otherCli) : null;
if (other) {
  const at = configs.findIndex((c) => c.name === otherOf);
  if (at < 0) throw new Error(`--other-of: '${otherOf}' is not among the configurations measured`);
  const name = `${otherOf}-other`;
  configs.splice(at + 1, 0, { ...configs[at], name, other: true });
  runs[name] = [];
}
const loads = [];
for (let r = 0; r < rounds; ++r) {
  for (const c of configs) {
    const m = await measure(c, c.other ? other : server);
    m.load = os.loadavg()[0];
    runs[c.name].push(m);
    console.error(`round ${r + 1} ${c.name}: ${JSON.stringify(m)}`);
  }
  loads.push(os.loadavg()[0]);
}
const f = (x, d = 1) => (x === null ? '-' : x.toFixed(d));
const table = ['| configuration | rAF/s | received/s | drawn/s | drawn/rAF | ' +
  'drawn/min(rAF, received) | submitted/s | ' +
  'displayed/s | GPU process CPU | renderer CPU | all Chromium CPU | server CPU | ' +
  'server CPU per simulated s |',
  '| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |'];
const summary = {};
for (const c of configs) {
  const m = (k) => median(runs[c.name].map((x) => x[k]));
  // The share of animation frames that drew a new engine frame, per round, then the median.
  const share = median(runs[c.name].map((x) => (x.raf ? x.drawn / x.raf : null)));
  // Of the frames the page could draw, min(rAF, received), those it drew (demo pages).
  const possible = median(runs[c.name].map((x) => (x.received
    ? x.drawn / Math.min(x.raf, x.received) : null)));
  summary[c.name] = { raf: m('raf'), received: m('received'), drawn: m('drawn'),
    drawn_per_raf: share, drawn_per_possible: possible, server_per_sim_second: m('server_per_sim_second'),
    submitted: m('submitted'),
    displayed: m('displayed'), gpu: m('gpu'), server: m('server'),
    renderer: m('renderer'), chromium: m('chromium'), runs: runs[c.name] };
  table.push(`| ${c.name} | ${f(m('raf'))} | ${f(m('received'))} | ${f(m('drawn'))} | ` +
    `${f(share, 2)} | ${f(possible, 2)} | ` +
    `${f(m('submitted'))} | ` +
    `${f(m('displayed'))} | ` +
    `${f(m('gpu'), 2)} | ${f(m('renderer'), 2)} | ${f(m('chromium'), 2)} | ` +
    `${f(m('server'), 2)} | ${f(m('server_per_sim_second'), 2)} |`);
}
console.log(table.join('\n'));
console.log(`medians over ${rounds} rounds of ${seconds} s; load average (1 min) after each ` +
  `round: ${loads.map((x) => x.toFixed(2)).join(', ')}; ${os.cpus().length} cores`);
if (jsonOut) fs.writeFileSync(jsonOut, JSON.stringify({ rounds, seconds, loads, summary }, null, 1));
server.child.kill('SIGTERM');
other?.child.kill('SIGTERM');
process.exit(0);
