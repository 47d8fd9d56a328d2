// The frames between the event stream and the view: a jitter buffer.
//
// The engine sends a frame every 1/60 s, but they reach the page unevenly: two in one task,
// then none for 30 ms (the server's thread, the loopback and the page's busy main thread each
// delay some). The view draws at most one frame per animation frame, so drawing only the
// newest arrival of each animation frame showed about 35 of the engine's 60 frames a second,
// in jerks. The queue keeps the arrivals and every animation frame draws the oldest of them.
//
// Bounds: the queue holds at most `capacity` frames (the oldest are dropped beyond it), so the
// frame drawn is at most capacity - 1 received frames behind the newest (33 ms at 60 frames a
// second for the default 3). A queue that has not emptied over `trimAfter` animation frames
// holds a standing backlog (a burst that was never drawn away because frames arrive as fast as
// they are drawn): one frame is dropped then, so that the lag shrinks back.
export class FrameQueue {
  constructor({ capacity = 3, trimAfter = 30 } = {}) {
    this.capacity = capacity;
    this.trimAfter = trimAfter;
    this.frames = [];
    this.dropped = 0; // frames never drawn (beyond capacity, trimmed or cleared)
    this.lowest = Infinity; // the smallest length left after a take() since the last trim check
    this.takes = 0;
    this.maxLag = 0; // the most received frames newer than a frame drawn
  }

  push(frame) {
    this.frames.push(frame);
    while (this.frames.length > this.capacity) {
      this.frames.shift();
      this.dropped += 1;
    }
  }

  // The frame to draw in this animation frame, or null when none has arrived since the last.
  take() {
    if (this.frames.length === 0) {
      this.lowest = 0;
      this.check();
      return null;
    }
    const frame = this.frames.shift();
    this.maxLag = Math.max(this.maxLag, this.frames.length);
    this.lowest = Math.min(this.lowest, this.frames.length);
    this.check();
    return frame;
  }

  check() {
    this.takes += 1;
    if (this.takes < this.trimAfter) return;
    if (this.lowest > 0 && this.frames.length > 0) {
      this.frames.shift();
      this.dropped += 1;
    }
    this.takes = 0;
    this.lowest = Infinity;
  }

  // Drops every queued frame (a new scene: the old scene's frames are not drawn).
  clear() {
    this.dropped += this.frames.length;
    this.frames.length = 0;
  }

  get length() { return this.frames.length; }
}
