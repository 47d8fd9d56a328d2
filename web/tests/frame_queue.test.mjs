// The page's frame queue (web/frame_queue.js), without a browser: node web/tests/frame_queue.test.mjs
// Exit code 0 passed, 1 failed.
import assert from 'node:assert/strict';
import { FrameQueue } from '../frame_queue.js';

const checks = [];
const check = (name, f) => checks.push([name, f]);

// A deterministic generator (xorshift32), so that a failure repeats.
function random(seed) {
  let x = seed >>> 0 || 1;
  return () => {
    x ^= x << 13; x >>>= 0;
    x ^= x >>> 17;
    x ^= x << 5; x >>>= 0;
    return x / 2 ** 32;
  };
}

check('even arrivals, one per animation frame: every frame is drawn, in order, with no lag', () => {
  const q = new FrameQueue();
  const drawn = [];
  for (let seq = 1; seq <= 600; ++seq) {
    q.push({ seq });
    drawn.push(q.take().seq);
  }
  assert.deepEqual(drawn, Array.from({ length: 600 }, (_, i) => i + 1));
  assert.equal(q.maxLag, 0);
  assert.equal(q.dropped, 0);
});

check('arrivals in pairs every other animation frame: every frame is drawn, one per animation ' +
  'frame, lag at most 1', () => {
  const q = new FrameQueue();
  const drawn = [];
  let seq = 0;
  for (let k = 0; k < 600; ++k) {
    if (k % 2 === 0) { q.push({ seq: ++seq }); q.push({ seq: ++seq }); }
    const f = q.take();
    assert.ok(f !== null, `animation frame ${k} drew nothing`);
    drawn.push(f.seq);
  }
  assert.deepEqual(drawn, Array.from({ length: 600 }, (_, i) => i + 1));
  assert.equal(q.maxLag, 1);
  assert.equal(q.dropped, 0);
});

check('random bursts: the frame drawn is never more than capacity - 1 received frames behind ' +
  'the newest, never older than one drawn before, and every frame is drawn or counted dropped', () => {
  for (const capacity of [1, 2, 3, 5]) {
    for (let seed = 1; seed <= 20; ++seed) {
      const next = random(seed * 7919 + capacity);
      const q = new FrameQueue({ capacity });
      let newest = 0, last = 0, drawnCount = 0;
      for (let k = 0; k < 2000; ++k) {
        const burst = Math.floor(next() * next() * 6); // mostly 0-2, up to 5 at once
        for (let i = 0; i < burst; ++i) q.push({ seq: ++newest });
        const f = q.take();
        if (f === null) continue;
        drawnCount += 1;
        assert.ok(f.seq > last, `seq ${f.seq} drawn after ${last}`);
        assert.ok(newest - f.seq <= capacity - 1,
          `capacity ${capacity}: seq ${f.seq} drawn with ${newest} received`);
        last = f.seq;
      }
      assert.ok(q.maxLag <= capacity - 1);
      assert.equal(drawnCount + q.dropped + q.length, newest);
    }
  }
});

check('a standing backlog (a burst, then arrivals as fast as draws) is trimmed one frame per ' +
  'trimAfter animation frames until the queue empties', () => {
  const q = new FrameQueue({ capacity: 3, trimAfter: 30 });
  let seq = 0;
  q.push({ seq: ++seq }); q.push({ seq: ++seq }); q.push({ seq: ++seq });
  const lags = [];
  for (let k = 0; k < 120; ++k) {
    q.push({ seq: ++seq });
    const f = q.take();
    lags.push(seq - f.seq);
  }
  // The burst leaves a lag of 2 (capacity 3: the push drops the oldest, then one is drawn).
  assert.equal(lags[0], 2);
  assert.equal(lags[28], 2);
  assert.equal(lags[30], 1); // trimmed at the 30th animation frame
  assert.equal(lags[60], 0);
  assert.equal(lags[119], 0);
  assert.equal(q.dropped, 3); // one beyond capacity, two trimmed
});

check('arrivals faster than the view: the newest state is never more than capacity - 1 behind ' +
  'and the excess is dropped', () => {
  const q = new FrameQueue({ capacity: 3 });
  let seq = 0, drawnCount = 0;
  for (let k = 0; k < 500; ++k) { // 60 arrivals for every 50 animation frames
    q.push({ seq: ++seq });
    if (k % 5 === 4) q.push({ seq: ++seq });
    const f = q.take();
    drawnCount += 1;
    assert.ok(seq - f.seq <= 2);
  }
  assert.equal(drawnCount, 500);
  assert.equal(q.dropped + q.length, seq - 500);
});

check('clear drops the queued frames (a new scene) and counts them', () => {
  const q = new FrameQueue();
  q.push({ seq: 1 }); q.push({ seq: 2 });
  q.clear();
  assert.equal(q.take(), null);
  assert.equal(q.dropped, 2);
  q.push({ seq: 3 });
  assert.equal(q.take().seq, 3);
});

let failed = 0;
for (const [name, f] of checks) {
  try {
    f();
    console.log(`ok   ${name}`);
  } catch (e) {
    failed += 1;
    console.log(`FAIL ${name}\n     ${e.message}`);
  }
}
console.log(failed ? `${failed} of ${checks.length} failed` : `all ${checks.length} passed`);
process.exit(failed ? 1 : 0);
