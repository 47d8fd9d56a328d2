// Browser tests of the odestudy serve page. Each check starts its own `odestudy serve --port 0`
// and its own headless Chromium (Debian's /usr/bin/chromium, driven by playwright-core from
// web/package-lock.json, with a fresh profile), and ends both however it ends: passed, failed,
// thrown, interrupted or out of time.
//
//   node web/tests/run.mjs CHECK [--cli PATH] [--out DIR] [--screenshot FILE] [--seconds S]
//
// Checks (ctest runs each as Browser.CHECK, label browser):
//   loads       the page loads with no console error, frames arrive, the status is the engine's
//   gravity     the cloth moves under gravity after Reset (its mean height falls)
//   diverges    explicit Euler at twice its predicted limit shows "diverged" within a second
//   implicit    implicit Euler with CG at that step stays ok while time advances
//   drag        a particle pulled with the mouse follows the pointer's target
//   screenshot  the view is not blank (its pixels differ from the background); saves the page
//   bad-value   an out-of-range value shows the server's message, the command line's own, and
//               the session goes on
//   queue       the frame queue (web/frame_queue.js) in the running page: the frame shown is
//               never more than the queue's capacity received frames behind the newest, the
//               frames shown never go back, the panel's words are those of a frame shown; prints
//               frames shown and animation frames per second
// and, not a pass/fail check:
//   fps         measures the frames the page shows per second (cloth n = 32, symplectic Euler,
//               real time) over --seconds (default 10) and prints them as JSON
//
// Exit code 0 passed, 1 failed, 77 skipped (web/node_modules absent: run `npm ci` in web/).
import { spawn, spawnSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { servedUrl } from './served_url.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const web = path.resolve(here, '..');
const root = path.resolve(web, '..');

const argv = process.argv.slice(2);
const check = argv[0];
const option = (name, fallback) => {
  const i = argv.indexOf(name);
  return i >= 0 && i + 1 < argv.length ? argv[i + 1] : fallback;
};
const cli = option('--cli', path.join(root, 'build/release/app/odestudy'));
const outDir = option('--out', path.join(os.tmpdir(), 'odestudy-browser'));
const chromiumPath = option('--chromium', '/usr/bin/chromium');

const SKIP = 77;
for (const needed of ['node_modules/playwright-core', 'node_modules/three/build/three.module.js']) {
  if (!fs.existsSync(path.join(web, needed))) {
    console.log(`SKIPPED browser test ${check}: ${path.join(web, needed)} is absent; ` +
      `run \`npm ci\` in ${web} (scripts/setup-deps.sh does)`);
    process.exit(SKIP);
  }
}
const { chromium } = await import('playwright-core');

// ------------------------------------------------------------------------------------------
// Everything started here is ended on every way out.

const cleanups = [];
function cleanUp() {
  for (const f of cleanups.splice(0).reverse()) {
    try {
      f();
    } catch {
      // already gone
    }
  }
}
process.on('exit', cleanUp);
for (const signal of ['SIGINT', 'SIGTERM', 'SIGHUP']) {
  process.on(signal, () => {
    console.error(`FAIL ${check}: interrupted by ${signal}`);
    cleanUp();
    process.exit(1);
  });
}
const fail = (error) => {
  console.error(`FAIL ${check}: ${error?.stack ?? error}`);
  cleanUp();
  process.exit(1);
};
process.on('uncaughtException', fail);
process.on('unhandledRejection', fail);
// Well inside ctest's timeout, so that the cleanup here runs rather than ctest's kill.
const LIMIT_SECONDS = check === 'fps' ? 90 + Number(option('--seconds', 10)) : 240;
const watchdog = setTimeout(() => fail(`no result within ${LIMIT_SECONDS} s`), LIMIT_SECONDS * 1000);

// ------------------------------------------------------------------------------------------
// The server and the browser.

async function startServer() {
  // --exit-with-parent: should this process die without its cleanup (SIGKILL), the server
  // still stops.
  const child = spawn(cli, ['serve', '--port', '0', '--web', web, '--exit-with-parent'],
    { stdio: ['ignore', 'pipe', 'pipe'] });
  cleanups.push(() => child.kill('SIGKILL'));
  let stderr = '';
  child.stderr.on('data', (d) => { stderr += d; });
  const url = await servedUrl(child,
    (code) => `${cli} serve exited with code ${code} before printing its URL: ${stderr.trim()}`);
  return { child, url, stderr: () => stderr };
}

// SIGTERM: the server frees its sessions and exits with 0.
async function stopServer(server) {
  const exited = new Promise((resolve) => server.child.on('exit', (code) => resolve(code)));
  server.child.kill('SIGTERM');
  const code = await Promise.race([exited, sleep(10000).then(() => 'still running')]);
  if (code !== 0) throw new Error(`odestudy serve after SIGTERM: ${code}`);
}

async function startBrowser() {
  const browser = await chromium.launch({
    executablePath: chromiumPath,
    headless: true,
    // As root Chromium needs --no-sandbox; WebGL runs on SwiftShader through ANGLE (no GPU
    // here: --enable-unsafe-swiftshader allows that fallback, --disable-gpu is not needed);
    // the rest keeps Chromium off the network, which this machine does not have.
    args: ['--no-sandbox', '--enable-unsafe-swiftshader', '--use-angle=swiftshader',
      '--no-first-run', '--disable-background-networking', '--disable-component-update',
      '--disable-sync', '--disable-default-apps', '--metrics-recording-only'],
  });
  cleanups.push(() => browser.process()?.kill('SIGKILL'));
  return browser;
}

const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

function expect(condition, message) {
  if (!condition) throw new Error(message);
}

// ------------------------------------------------------------------------------------------
// The page.

async function openPage(browser, url) {
  const page = await browser.newPage({ viewport: { width: 1280, height: 760 } });
  const problems = [];
  page.on('console', (m) => {
    if (m.type() !== 'error') return;
    // Chromium logs every HTTP error response; the bad-value check sends a refused control on
    // purpose.
    const refused = check === 'bad-value' && m.location().url.endsWith('/api/control') &&
      m.text().includes('status of 400');
    if (!refused) problems.push(`console error: ${m.text()} (${m.location().url})`);
  });
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  page.on('requestfailed', (r) => {
    // The event stream is cut when the page goes; anything else failing is a fault.
    if (!r.url().includes('/api/stream')) problems.push(`request failed: ${r.url()}`);
  });
  await page.goto(url);
  await page.waitForFunction(() => window.__odestudy?.frame?.cost?.steps > 0, null,
    { timeout: 30000 });
  return { page, problems };
}

// The latest frame without its positions, and the page's counters.
const frame = (page) => page.evaluate(() => {
  const { positions, ...rest } = window.__odestudy.frame;
  return { ...rest, received: window.__odestudy.received, shown: window.__odestudy.shown };
});
const scene = (page) => page.evaluate(() => window.__odestudy.scene);
const statusText = (page) => page.locator('#status').textContent();

// The mean height of the last received frame's positions, with that frame's time.
const frameHeight = (page) => page.evaluate(() => {
  const f = window.__odestudy.frame;
  const bytes = Uint8Array.from(atob(f.positions), (c) => c.charCodeAt(0));
  const x = new Float32Array(bytes.buffer);
  let z = 0;
  for (let i = 2; i < x.length; i += 3) z += x[i];
  return { t: f.t, z: z / (x.length / 3) };
});

async function nextSceneAfter(page, action) {
  const before = (await scene(page)).scene;
  await action();
  await page.waitForFunction((s) => window.__odestudy.scene.scene > s, before, { timeout: 30000 });
  return scene(page);
}

async function pressReset(page) {
  const before = await frame(page);
  await page.click('#reset');
  // Time starts again from 0.
  await page.waitForFunction(([seq, t]) => {
    const f = window.__odestudy.frame;
    return f.seq > seq && (f.t < t || f.t === 0) && f.status === 'ok';
  }, [before.seq, before.t], { timeout: 30000 });
}

async function setH(page, h) {
  await page.fill('#h-text', String(h));
  await page.press('#h-text', 'Enter');
}

// Through the panel: Pause, the integrator, h from the scene's predicted limits, Reset. Returns
// the scene of that setup, paused at t = 0.
async function prepareRun(page, integrator, step) {
  await page.click('#pause');
  await page.waitForFunction(() => window.__odestudy.frame.paused, null, { timeout: 30000 });
  const sc = await nextSceneAfter(page, () => page.selectOption('#integrator', integrator));
  const h = Number(step(sc.limits).toPrecision(3));
  await nextSceneAfter(page, () => setH(page, h));
  await pressReset(page);
  return scene(page);
}

// The command line's one-line message for the same bad value.
function cliMessage(args) {
  const r = spawnSync(cli, args, { encoding: 'utf8' });
  expect(r.status === 2, `${cli} ${args.join(' ')}: exit ${r.status}, not 2`);
  return r.stderr.trim().replace(/^odestudy: error: /, '');
}

// ------------------------------------------------------------------------------------------
// The checks.

const checks = {
  async loads({ page, problems }) {
    const f = await frame(page);
    expect(f.status === 'ok', `status ${f.status}`);
    const status = await statusText(page);
    expect(/^running at t = /.test(status), `status line: ${status}`);
    const sc = await scene(page);
    expect(sc.problem === 'cloth' && sc.geometry.particles === 1024, 'the default 32 x 32 cloth');
    const hmax = await page.locator('#hmax').textContent();
    expect(hmax.includes('predicted h_max'), `h_max line: ${hmax}`);
    // The problem list comes from the server.
    const listed = await page.$$eval('#problem option', (o) => o.map((x) => x.value));
    expect(listed.includes('cloth') && listed.includes('damped-spring'), `problems: ${listed}`);
    await sleep(1000);
    expect(problems.length === 0, problems.join('\n'));
    return `status "${status}"`;
  },

  async gravity({ page }) {
    // Paused at rest, then Run. Heights come from the received frames themselves, each with
    // its own simulated time: the server runs in real time when it keeps up, so a wall-clock
    // interval may span the first fall and the swing back up; 0.25 s of simulated time from
    // rest does not.
    await page.click('#pause');
    await page.waitForFunction(() => window.__odestudy.frame.paused, null, { timeout: 30000 });
    await pressReset(page);
    const a = await frameHeight(page);
    expect(a.t === 0, `paused after Reset at t = ${a.t}`);
    await page.click('#pause');
    const f0 = await frame(page);
    await page.waitForFunction(() => window.__odestudy.frame.t >= 0.25, null, { timeout: 30000 });
    const b = await frameHeight(page);
    // Pinned at two corners, the cloth falls: in 0.25 s a free particle drops
    // g t^2 / 2 = 0.31 m, and the springs near the pins hold back only part of the cloth.
    expect(b.z < a.z - 0.05, `mean height from ${a.z} at t = ${a.t} to ${b.z} at t = ${b.t}`);
    await sleep(1500);
    const f1 = await frame(page);
    expect(f1.received - f0.received >= 20, `${f1.received - f0.received} frames in 1.5 s`);
    expect(f1.t > f0.t, `t from ${f0.t} to ${f1.t}`);
    return `mean height ${a.z.toFixed(3)} -> ${b.z.toFixed(3)} m over t ${a.t.toFixed(3)} -> ` +
      `${b.t.toFixed(3)} s, ${f1.received - f0.received} frames in 1.5 s`;
  },

  async diverges({ page }) {
    // Paused: explicit Euler, h twice its predicted limit, from rest; then Run.
    const sc = await prepareRun(page, 'explicit-euler', (l) => 2 * l['explicit-euler'].h_max);
    await page.click('#pause');
    await page.waitForFunction(() => document.getElementById('status').textContent
      .startsWith('diverged'), null, { timeout: 30000 });
    // On the page's own clock: from sending Run to showing the diverged frame.
    const latency = await page.evaluate(() =>
      window.__odestudy.stoppedAt - window.__odestudy.controlSentAt);
    const status = await statusText(page);
    expect(latency <= 1000, `diverged shown ${latency.toFixed(0)} ms after Run`);
    expect(status.includes('above the limit'), status);
    await sleep(1000);
    expect((await statusText(page)).startsWith('diverged'), 'it stays diverged');
    return `h = ${sc.dt}: shown ${latency.toFixed(0)} ms after Run: "${status}"`;
  },

  async implicit({ page }) {
    // The same step with implicit Euler and CG.
    const sc = await prepareRun(page, 'implicit-euler-cg', (l) => 2 * l['explicit-euler'].h_max);
    await page.click('#pause');
    await page.waitForFunction(() => !window.__odestudy.frame.paused, null, { timeout: 30000 });
    const f0 = await frame(page);
    await sleep(2000);
    const f1 = await frame(page);
    expect(f1.status === 'ok' && f1.h === sc.dt, `${f1.status} at h = ${f1.h}: ${f1.message}`);
    expect(f1.t > f0.t, `t from ${f0.t} to ${f1.t}`);
    // The linear solves are counted: CG iterations, or the direct solver's factorizations (the
    // methods' default solver is CHOLMOD, with CG where asked for).
    const solves = f1.cost.cg_per_step + f1.cost.factorizations_per_step;
    expect(solves > 0, `linear solves counted: ${JSON.stringify(f1.cost)}`);
    return `h = ${sc.dt}: ok from t = ${f0.t.toFixed(4)} to ${f1.t.toFixed(4)} s, ` +
      `${f1.cost.cg_per_step.toFixed(1)} CG iterations and ` +
      `${f1.cost.factorizations_per_step.toFixed(2)} factorizations a step`;
  },

  async drag({ page }) {
    // Paused, a free particle in the middle of the bottom edge stays under the pointer while it
    // is picked; Space runs the simulation again with the particle held.
    await page.click('#pause');
    await page.waitForFunction(() => window.__odestudy.frame.paused, null, { timeout: 10000 });
    // From the initial rest state, whatever the cloth did before: the particle picked and the
    // place the target goes to are then the same on every run.
    await pressReset(page);
    // The view shows the reset state (it is drawn at the next animation frame, which on a
    // loaded machine may come late): the particle is then where the page picks it.
    const reset = (await frame(page)).seq;
    await page.waitForFunction((seq) => window.__odestudy.drawnSeq >= seq, reset,
      { timeout: 30000 });
    const p = 16;
    const at = await page.evaluate((q) => window.__odestudy.particleScreen(q), p);
    const pickable = await page.evaluate(([x, y]) => window.__odestudy.pickAt(x, y),
      [at.x, at.y]);
    expect(pickable !== null, `nothing to pick at (${at.x}, ${at.y}), particle ${p}'s place`);
    await page.mouse.move(at.x, at.y);
    await page.mouse.down();
    try {
      await page.waitForFunction(() => window.__odestudy.frame.drag !== null, null,
        { timeout: 30000 });
    } catch (e) {
      const now = await page.evaluate(([q, x, y]) => ({
        at: window.__odestudy.particleScreen(q), pick: window.__odestudy.pickAt(x, y),
        frame: { seq: window.__odestudy.frame.seq, status: window.__odestudy.frame.status,
          paused: window.__odestudy.frame.paused, drag: window.__odestudy.frame.drag },
      }), [p, at.x, at.y]);
      throw new Error(`no drag 30 s after a press at (${at.x}, ${at.y}) on particle ` +
        `${pickable}: ${JSON.stringify(now)}`);
    }
    const picked = (await frame(page)).drag.particle;
    const before = (await page.evaluate(() => window.__odestudy.positions()))
      .slice(3 * picked, 3 * picked + 3);
    // Space on the page (not on a focused button, which Space would click) runs it again.
    await page.evaluate(() => document.activeElement?.blur());
    await page.keyboard.press('Space');
    // Up the screen, towards the pinned edge: the cloth folds rather than stretches.
    for (let k = 1; k <= 10; ++k) {
      await page.mouse.move(at.x + 4 * k, at.y - 15 * k);
      await sleep(30);
    }
    // One simulated second after the server has taken the last move (on a loaded machine the
    // moves reach it late: wait until the target has stayed put for 0.5 s of wall time).
    let target = JSON.stringify((await frame(page)).drag?.target);
    for (let k = 0; k < 60; ++k) {
      await sleep(500);
      const now = JSON.stringify((await frame(page)).drag?.target);
      if (now === target) break;
      target = now;
    }
    // The particle follows: within five simulated seconds of the last move it comes within a
    // quarter of the distance the target travelled (how soon depends on how the cloth swings,
    // and that on how the moves arrived: spread over 0.3 s, or all at once on a loaded machine).
    const moved = (await frame(page)).t;
    const dist = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
    let held, travel, off, after;
    const deadline = Date.now() + 60000;
    for (;;) {
      held = await frame(page);
      expect(!held.paused && held.drag?.particle === picked,
        `running with the particle held: ${JSON.stringify(held.drag)}`);
      const now = (await page.evaluate(() => window.__odestudy.positions()))
        .slice(3 * picked, 3 * picked + 3);
      travel = dist(before, held.drag.target);
      off = dist(now, held.drag.target);
      after = held.t - moved;
      // The pointer took the target far from the particle.
      expect(travel > 0.15, `the target is ${travel} m from where the particle was`);
      if (off < 0.25 * travel) break;
      expect(after < 5.0, `${off} m from the target ${after.toFixed(2)} simulated s after the ` +
        `last move, ${travel} m away at the start`);
      expect(Date.now() < deadline, `simulated time stalled at ${held.t} s`);
      await sleep(100);
    }
    await page.mouse.up();
    await page.waitForFunction(() => window.__odestudy.frame.drag === null, null, { timeout: 5000 });
    return `particle ${picked} followed the target ${travel.toFixed(3)} m away to within ` +
      `${off.toFixed(3)} m in ${after.toFixed(2)} simulated s`;
  },

  async screenshot({ page }) {
    // The cloth as it swings through the bottom of its first swing: from rest, paused, Step
    // with 2700 substeps of h = 1.5e-4 takes it to t = 0.405 s whatever the machine's speed.
    await page.click('#pause');
    await page.waitForFunction(() => window.__odestudy.frame.paused, null, { timeout: 30000 });
    await pressReset(page);
    await page.fill('#substeps', '2700');
    await page.press('#substeps', 'Enter');
    await page.click('#step');
    await page.waitForFunction(() => window.__odestudy.frame.step === 2700, null,
      { timeout: 60000 });
    await page.evaluate(() => { document.getElementById('panel').scrollTop = 0; });
    await sleep(500);
    fs.mkdirSync(outDir, { recursive: true });
    const file = option('--screenshot', path.join(outDir, 'serve.png'));
    await page.screenshot({ path: file });
    const box = await page.locator('#view').boundingBox();
    const view = await page.screenshot({ clip: box });
    // The view's pixels against its background colour #1d2027.
    const differing = await page.evaluate(async (b64) => {
      const img = new Image();
      img.src = `data:image/png;base64,${b64}`;
      await img.decode();
      const c = document.createElement('canvas');
      c.width = img.width;
      c.height = img.height;
      const ctx = c.getContext('2d');
      ctx.drawImage(img, 0, 0);
      const d = ctx.getImageData(0, 0, c.width, c.height).data;
      let n = 0;
      for (let i = 0; i < d.length; i += 4) {
        if (Math.abs(d[i] - 0x1d) + Math.abs(d[i + 1] - 0x20) + Math.abs(d[i + 2] - 0x27) > 24) n += 1;
      }
      return n / (d.length / 4);
    }, view.toString('base64'));
    expect(differing > 0.03, `only ${(100 * differing).toFixed(2)} % of the view is drawn`);
    return `${(100 * differing).toFixed(1)} % of the view differs from the background; saved ${file}`;
  },

  async 'bad-value'({ page }) {
    const expected = cliMessage(['run', '--problem', 'cloth', '--integrator', 'symplectic-euler',
      '--dt', '1e-4', '--set', 'kd=-1']);
    await page.fill('#quick-kd-text', '-1');
    await page.press('#quick-kd-text', 'Enter');
    await page.waitForFunction(() => !document.getElementById('error').hidden, null,
      { timeout: 10000 });
    const shown = await page.locator('#error').textContent();
    expect(shown === expected, `shown "${shown}", the command line says "${expected}"`);
    const f0 = await frame(page);
    await sleep(1000);
    const f1 = await frame(page);
    expect(f1.status === 'ok' && f1.t > f0.t && f1.received > f0.received,
      `the session goes on: ${f0.t} -> ${f1.t}, ${f1.status}`);
    return `shown: "${shown}"`;
  },

  async queue({ page }) {
    await page.click('#presets button:nth-child(2)'); // symplectic Euler just below its limit
    await page.waitForFunction(() => window.__odestudy.frame.integrator === 'symplectic-euler' &&
      window.__odestudy.frame.realtime && window.__odestudy.frame.cost.steps > 0, null,
    { timeout: 30000 });
    // Watched from the page's own animation frames (after the page's: registered later), over
    // 5 s: every frame shown, the newest received, the panel's frame and its words.
    const seen = await page.evaluate(() => new Promise((resolve) => {
      const o = window.__odestudy;
      const out = { shown: [], worstLag: 0, texts: [], animationFrames: 0, start: o.shown,
        received: o.received };
      const t0 = performance.now();
      function watch(now) {
        out.animationFrames += 1;
        const f = o.frame;
        if (out.shown.length === 0 || out.shown[out.shown.length - 1].seq !== f.seq) {
          out.shown.push({ seq: f.seq, step: f.step });
        }
        out.worstLag = Math.max(out.worstLag, o.received - f.arrival);
        const tf = o.textFrame;
        out.texts.push({ seq: tf.seq, step: tf.step, words: document.getElementById('r-t').textContent });
        if (now - t0 < 5000) {
          requestAnimationFrame(watch);
        } else {
          Object.assign(out, { seconds: (now - t0) / 1000, shownCount: o.shown - out.start,
            receivedCount: o.received - out.received, capacity: o.queueCapacity,
            maxLag: o.maxLag, dropped: o.dropped });
          resolve(out);
        }
      }
      requestAnimationFrame(watch);
    }));
    expect(seen.shown.length > 10, `only ${seen.shown.length} frames shown in 5 s`);
    // The bound is the queue's at the moment it draws (maxLag, counted by the page when it
    // takes the frame to draw). The watcher's own reading, received - arrival (worstLag), is
    // not a bound: when the page's animation-frame callback runs after the watcher's in a frame
    // (their order follows when each re-registered), a burst that came since the last draw is
    // counted against the frame drawn before it (a loaded machine gave 6 once).
    expect(seen.maxLag <= seen.capacity - 1, `drawn ${seen.maxLag} frames behind the newest ` +
      `(watcher's reading ${seen.worstLag}); the queue's capacity is ${seen.capacity}`);
    for (let i = 1; i < seen.shown.length; ++i) {
      expect(seen.shown[i].seq > seen.shown[i - 1].seq,
        `frame ${seen.shown[i].seq} shown after frame ${seen.shown[i - 1].seq}`);
    }
    const shownSeqs = new Set(seen.shown.map((x) => x.seq));
    for (const t of seen.texts) {
      expect(t.words.endsWith(`step ${t.step}`), `the panel says "${t.words}" for step ${t.step}`);
    }
    const textSeqs = [...new Set(seen.texts.map((t) => t.seq))].slice(1); // the first predates
    for (const s of textSeqs) expect(shownSeqs.has(s), `the panel's words are of frame ${s}, never shown`);
    const rate = (n) => (n / seen.seconds).toFixed(1);
    return `${rate(seen.shownCount)} frames shown, ${rate(seen.animationFrames)} animation frames ` +
      `and ${rate(seen.receivedCount)} received per second; ${seen.dropped} dropped in all, ` +
      `at most ${seen.worstLag} received frames behind (capacity ${seen.capacity})`;
  },

  async fps({ page }) {
    await page.click('#presets button:nth-child(2)'); // symplectic Euler just below its limit
    await sleep(3000);
    const seconds = Number(option('--seconds', 10));
    const samples = [];
    for (let s = 0; s < seconds; ++s) {
      await sleep(1000);
      samples.push(await page.evaluate(() => ({
        shown: window.__odestudy.shownPerSecond,
        animation: window.__odestudy.animationFramesPerSecond,
        server: window.__odestudy.frame.fps,
        wall: window.__odestudy.frame.wall_per_sim_second,
        compute: window.__odestudy.frame.compute_per_sim_second,
        steps: window.__odestudy.frame.cost.steps,
        h: window.__odestudy.frame.h,
      })));
    }
    const median = (key) => {
      const v = samples.map((x) => x[key]).sort((a, b) => a - b);
      return v[Math.floor(v.length / 2)];
    };
    const result = {
      shown_per_second: median('shown'), animation_frames_per_second: median('animation'),
      server_frames_per_second: median('server'), wall_per_sim_second: median('wall'),
      compute_per_sim_second: median('compute'), steps_per_frame: median('steps'),
      h: samples[0].h, load_average: os.loadavg(), samples,
    };
    console.log(JSON.stringify(result));
    return `median over ${seconds} s: ${result.shown_per_second} frames shown per second`;
  },
};

// ------------------------------------------------------------------------------------------

async function main() {
  expect(check in checks, `unknown check '${check}'; accepted: ${Object.keys(checks).join(', ')}`);
  const started = Date.now();
  const phase = (name) => console.log(`  ${name} after ${((Date.now() - started) / 1000).toFixed(1)} s`);
  const server = await startServer();
  phase('server');
  const browser = await startBrowser();
  phase('browser');
  const { page, problems } = await openPage(browser, server.url);
  phase('page');
  const what = await checks[check]({ page, problems });
  phase('check');
  expect(problems.length === 0, problems.join('\n'));
  await browser.close();
  await stopServer(server);
  cleanUp();
  clearTimeout(watchdog);
  console.log(`PASS ${check} (${((Date.now() - started) / 1000).toFixed(1)} s): ${what}`);
}

main().catch(fail);
