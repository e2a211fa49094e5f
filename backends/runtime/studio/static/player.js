// Playback of a compiled trajectory on the performance clock: play/pause, scrub, loop,
// speed. ``sample(t)`` interpolates the trajectory's samples linearly (they are at its rate).
export class Player {
  constructor() {
    this.traj = null; this.t = 0; this.playing = false; this.loop = true; this.speed = 1; this.offset = 0;
    this.listeners = [];
  }
  load(traj, { offset = 0, autoplay = true } = {}) {
    this.traj = traj; this.offset = offset; this.t = 0;
    this.duration = (traj.times.length ? traj.times[traj.times.length - 1] : 0) + offset;
    this.playing = autoplay;
  }
  sample(t) {
    const tr = this.traj;
    if (!tr || !tr.times.length) return [];
    const T = tr.times, tt = Math.min(Math.max(t - this.offset, T[0]), T[T.length - 1]);
    let lo = 0, hi = T.length - 1;
    while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (T[mid] <= tt) lo = mid; else hi = mid; }
    const a = tr.positions[lo], b = tr.positions[hi];
    const s = hi > lo ? (tt - T[lo]) / (T[hi] - T[lo]) : 0;
    return a.map((x, i) => x + (b[i] - x) * s);
  }
  tick(dt) {
    if (!this.traj) return;
    if (this.playing) {
      this.t += dt * this.speed;
      if (this.t > this.duration) {
        if (this.loop) { this.t = 0; if (this.audio) { this.audio.started = false; this.audio.el.pause(); } this.listeners.forEach((f) => f('loop')); } else { this.t = this.duration; this.playing = false; }
      }
    }
  }
  seek(t) {
    this.t = Math.min(Math.max(t, 0), this.duration || 0);
    if (this.audio) { this.audio.started = false; this.audio.el.pause(); }
  }
}
