// How evenly the frames of odestudy serve's event stream arrive, and what they cost the server,
// without a browser: a session of the 32 x 32 cloth, symplectic Euler in real time (or what
// --control adds), read by node over loopback for --seconds after 2 s of warm-up.
//
//   node web/tests/stream_timing.mjs [--cli PATH] [--seconds S] [--control JSON]
//
// Prints one JSON line: frames received per second, the gaps between arrivals (percentiles, how
// many under 2 ms, i.e. two frames at once, and how many over 33 ms, two frame intervals), the
// bytes per frame and the server's CPU seconds per second and per frame (/proc). Not a
// pass/fail check: a measurement, to compare two builds side by side (--cli).
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import http from 'node:http';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { servedUrl } from './served_url.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const web = path.resolve(here, '..');
const argv = process.argv.slice(2);
const option = (name, fallback) => {
  const i = argv.indexOf(name);
  return i >= 0 && i + 1 < argv.length ? argv[i + 1] : fallback;
};
const cli = option('--cli', path.join(web, '..', 'build/release/app/odestudy'));
const seconds = Number(option('--seconds', 5));
const extra = JSON.parse(option('--control', '{}'));
const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

const child = spawn(cli, ['serve', '--port', '0', '--web', web, '--exit-with-parent'],
  { stdio: ['ignore', 'pipe', 'ignore'] });
process.on('exit', () => child.kill('SIGKILL'));
const url = await servedUrl(child, (code) => `${cli} serve exited with ${code}`);
const post = async (p, body) =>
  (await fetch(new URL(p, url), { method: 'POST', body: JSON.stringify(body) })).json();
const { session } = await post('/api/session', {});

const arrivals = [];
let bytes = 0;
http.get(new URL(`/api/stream?session=${session}`, url), (res) => {
  let buffer = '';
  res.on('data', (d) => {
    bytes += d.length;
    buffer += d;
    for (let k = buffer.indexOf('\n\n'); k >= 0; k = buffer.indexOf('\n\n')) {
      if (buffer.startsWith('event: frame')) arrivals.push(performance.now());
      buffer = buffer.slice(k + 2);
    }
  });
});
await sleep(500);
await post('/api/control', { session, integrator: 'symplectic-euler', realtime: true, ...extra });
await sleep(2000);

// utime + stime in clock ticks of 1/100 s.
const cpu = () => {
  const f = fs.readFileSync(`/proc/${child.pid}/stat`, 'utf8').split(') ')[1].split(' ');
  return (Number(f[11]) + Number(f[12])) / 100;
};
const from = arrivals.length, bytes0 = bytes, cpu0 = cpu(), t0 = performance.now();
await sleep(seconds * 1000);
const cpu1 = cpu(), t1 = performance.now();
const times = arrivals.slice(Math.max(0, from - 1));
const frames = times.length - 1;
const gaps = times.slice(1).map((t, i) => t - times[i]).sort((a, b) => a - b);
const at = (q) => Number(gaps[Math.floor(q * (gaps.length - 1))].toFixed(1));
const span = (t1 - t0) / 1000;
console.log(JSON.stringify({
  frames_per_second: Number((frames / span).toFixed(1)),
  gap_ms: { p10: at(0.1), p50: at(0.5), p90: at(0.9), max: at(1) },
  gaps_under_2ms: gaps.filter((g) => g < 2).length,
  gaps_over_33ms: gaps.filter((g) => g > 33).length,
  bytes_per_frame: Math.round((bytes - bytes0) / frames),
  server_cpu_per_second: Number(((cpu1 - cpu0) / span).toFixed(3)),
  server_cpu_us_per_frame: Math.round(((cpu1 - cpu0) / frames) * 1e6),
}));
child.kill('SIGTERM');
process.exit(0);
