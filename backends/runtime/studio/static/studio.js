// laban studio: write a gesture, see its staff, watch the robot perform it.
import { api, ApiError } from './api.js';
import { Editor, item } from './editor.js';
import { Player } from './player.js';
import { RobotView } from './robot3d.js';

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
const DRAFT = 'laban-studio:draft:';

const state = {
  robot: params.get('robot') || 'pepper', doc: null, traj: null, staff: null, keymap: [],
  lintMs: null, buildMs: null, compileMs: null, compiles: 0, lastLintAt: 0, fps: 0, frames: 0, firstFrameAt: 0, compiledAt: 0,
};
const status = (msg, bad = false) => { $('status').textContent = msg; $('status').className = bad ? 'bad' : ''; };

// -- documents: workspace files, library gestures, scratch; drafts survive a reload ---------------
function draftKey(doc) { return DRAFT + doc.id; }
function keepDraft() {
  if (!state.doc) return;
  const text = editor.text;
  if (text === state.doc.base) localStorage.removeItem(draftKey(state.doc));
  else localStorage.setItem(draftKey(state.doc), JSON.stringify({ text, base: state.doc.base, at: Date.now() }));
  $('save').disabled = !(state.doc.kind === 'file' && text !== state.doc.base);
}
async function open(doc, text) {
  state.doc = { ...doc, base: text };
  const saved = JSON.parse(localStorage.getItem(draftKey(state.doc)) || 'null');
  editor.text = saved && saved.text !== text ? saved.text : text;
  $('notice').textContent = saved && saved.text !== text ? `restored unsaved changes to ${doc.label}` : '';
  keepDraft();
  changed();
}
async function openId(id) {
  if (id.startsWith('file:')) {
    const path = id.slice(5);
    const f = await api.readFile(path);
    await open({ id, kind: 'file', path, label: path }, f.text);
  } else if (id.startsWith('library:')) {
    const name = id.slice(8);
    const g = await api.gestureSource(name);
    await open({ id, kind: 'library', label: `${g.file} (library, read-only: Save is for workspace files)` }, g.source);
  } else {
    await open({ id: 'scratch', kind: 'scratch', label: 'scratch' }, localStorage.getItem(DRAFT + 'scratch:base') || '');
  }
  const sel = $('file-select');
  if ([...sel.options].some((o) => o.value === id)) sel.value = id;
}

// -- live analysis: lint, compile and staff as you type -------------------------------------------
// The three requests go out together (the service runs them concurrently); the trajectory is
// applied as soon as the compile and the lint are back (no lint error: a compile of a text with
// errors is not shown), the staff whenever it arrives. Each kind has at most one request in
// flight: a keystroke meanwhile queues only the latest text (a fast typist never piles up compiles).
// No debounce beyond the next task (it folds the edits of one event: a paste, Format): keys come
// 100-200 ms apart, and the one-in-flight rule already drops the texts nobody waits for.
const DEBOUNCE_MS = 0;
let editTimer = null;
function changed() {
  keepDraft();
  clearTimeout(editTimer);
  editTimer = setTimeout(analyse, DEBOUNCE_MS);
}
/** ``fn(text)`` with at most one call in flight; calls meanwhile keep only the latest text. */
let inFlight = 0;  // analysis requests the service is working on
function latestOnly(fn) {
  let busy = false, next = null;
  const run = async (text) => {
    if (busy) { next = text; return; }
    busy = true;
    inFlight++;
    try { await fn(text); } finally {
      busy = false;
      inFlight--;
      if (next !== null) { const t = next; next = null; run(t); }
    }
  };
  return run;
}
let lintSeq = 0, lintFor = null, compiled = null;
function analyse() {
  const text = editor.text;
  lintNow(text);
  compileNow(text);
  staffNow(text);
}
const lintNow = latestOnly(async (text) => {
  const seq = ++lintSeq, t0 = performance.now();
  try {
    const r = await api.lint(text, state.doc?.path || 'studio.lab');
    if (text !== editor.text) return;
    editor.show(r.diagnostics);
    state.lintMs = performance.now() - t0;
    state.lastLintAt = performance.now();
    document.body.dataset.lint = String(seq);
    lintFor = { text, errors: r.diagnostics.filter((d) => d.severity === 'error').length };
    if (lintFor.errors) status(`${lintFor.errors} error(s)`, true);
    applyCompiled();
  } catch (e) { status(`lint: ${e.message}`, true); }
});
const compileNow = latestOnly(async (text) => {
  const t0 = performance.now(), robot = state.robot;
  try {
    const r = await api.compile({ score_lab: text, robot });
    // a score that does not build is an answer, not a refusal: {built: false, error: {..., diagnostics}}
    compiled = r.built === false ? { text, robot, notBuilt: r.error, t0 } : { text, robot, traj: r, t0 };
  } catch (e) {
    compiled = { text, robot, error: e, t0 };
  }
  compiled.ms = performance.now() - t0;  // the round trip (the service's time and the transfer)
  applyCompiled();
});
const staffNow = latestOnly(async (text) => {
  try {
    const staff = await api.staff(text);
    if (text !== editor.text || staff.built === false) return;  // not built: the lint says what is wrong
    showStaff(staff);
    if (state.traj && state.trajText === text) { keymapOf(state.traj); colourFidelity(state.traj.fidelity?.per_symbol); }
  } catch (e) { /* the lint says what is wrong with the text */ }
});
/** The compile of the current text, once the lint of that same text says it has no error. */
function applyCompiled() {
  const c = compiled, text = editor.text;
  if (!c || c.text !== text || c.robot !== state.robot || !lintFor || lintFor.text !== text || c.applied) return;
  c.applied = true;
  if (lintFor.errors) return;  // the lint's diagnostics are on screen; the compile would only repeat them
  if (c.notBuilt) {
    const e = c.notBuilt;
    showCompileDiagnostics(e.diagnostics?.length ? e.diagnostics : [{ code: e.code, severity: 'error', message: e.message }]);
    status(`compile: ${e.message}`, true);
    return;
  }
  if (c.error) {
    const e = c.error, diags = e instanceof ApiError ? (e.body?.error?.diagnostics || []) : [];
    showCompileDiagnostics(diags.length ? diags : [{ code: e.body?.error?.code || 'ERR', severity: 'error', message: e.message }]);
    status(`compile: ${e.message}`, true);
    return;
  }
  const traj = c.traj;
  state.trajText = text;
  if (state.performance && state.performance.text === text) attachPerformance(state.performance);
  else { player.audio = null; showTrajectory(traj); }
  state.buildMs = performance.now() - c.t0;
  state.compileMs = c.ms;
  state.compiles += 1;
  state.compiledAt = performance.now();
  document.body.dataset.compiles = String(state.compiles);
  status(`${traj.gesture} on ${traj.robot}: ${traj.duration.toFixed(2)} s, ${traj.joints.length} joints`);
}
function build() { compileNow(editor.text); }  // the same text for another robot

// -- staff ----------------------------------------------------------------------------------
function showStaff(staff) {
  state.staff = staff;
  $('staff').innerHTML = staff.svg;
  const svg = $('staff').querySelector('svg');
  const ns = 'http://www.w3.org/2000/svg';
  const cursor = document.createElementNS(ns, 'line');
  cursor.id = 'cursor';
  cursor.setAttribute('x1', '0'); cursor.setAttribute('x2', svg.getAttribute('width'));
  cursor.setAttribute('stroke', '#e74c3c'); cursor.setAttribute('stroke-width', '1.5');
  svg.appendChild(cursor);
  svg.querySelectorAll('g.symbol').forEach((g) => g.addEventListener('click', () => editor.select(+g.dataset.line, +g.dataset.col)));
}
function colourFidelity(perSymbol) {
  const svg = $('staff').querySelector('svg');
  if (!svg) return;
  for (const e of perSymbol || []) {
    const g = svg.querySelector(`g.symbol[data-line="${e.line}"][data-col="${e.col}"][data-column="${e.column}"]`);
    if (!g) continue;
    const err = e.error_deg, floor = e.floor_deg ?? 0;
    const colour = e.status === 'ok' ? (err == null || err <= floor + 5 ? '#27ae60' : err <= 20 ? '#e67e22' : '#c0392b')
      : e.status === 'unreachable' || e.status === 'dropped' ? '#c0392b' : '#7f8c8d';
    g.dataset.status = e.status;
    g.querySelectorAll('polygon, rect, path').forEach((p) => { p.setAttribute('stroke', colour); p.setAttribute('stroke-width', '2.2'); });
    g.setAttribute('title', `${e.column} ${e.status}${err != null ? `, ${err.toFixed(1)} deg off` : ''}`);
  }
}
function cursorAt(t) {
  const svg = $('staff').querySelector('svg'), st = state.staff;
  if (!svg || !st) return;
  const ts = scoreTime(t);
  const y = st.y0 - ts * st.px_per_s;
  const c = svg.getElementById('cursor');
  if (c) { c.setAttribute('y1', y); c.setAttribute('y2', y); }
}
// The trajectory's clock -> the score's clock, through the key frames (the compiler may slow moves).
function scoreTime(t) {
  const m = state.keymap;
  if (!m.length) return t;
  if (t <= m[0][0]) return m[0][1];
  for (let i = 1; i < m.length; i++) {
    if (t <= m[i][0]) { const [a, sa] = m[i - 1], [b, sb] = m[i]; return sa + (sb - sa) * (b > a ? (t - a) / (b - a) : 0); }
  }
  return m[m.length - 1][1];
}

// -- trajectory, diagnostics, playback -----------------------------------------------------------
function keymapOf(traj) {
  const ends = new Map((state.staff?.symbols || []).map((s) => [`${s.line}:${s.col}`, s.end]));
  state.keymap = [[0, 0]];
  for (const k of traj.keyframes || []) {
    const e = (k.symbols || []).map((s) => ends.get(`${s.line}:${s.col}`)).filter((x) => x != null);
    if (e.length) state.keymap.push([k.time, Math.max(...e)]);
  }
  state.keymap.sort((a, b) => a[0] - b[0]);
}
function showTrajectory(traj, { offset = 0 } = {}) {
  state.traj = traj;
  player.load(traj, { offset });
  state.drawnTraj = null;  // the loop notes when the first frame posed from it is drawn
  keymapOf(traj);
  showCompileDiagnostics(traj.diagnostics || []);
  colourFidelity(traj.fidelity?.per_symbol);
}
function showCompileDiagnostics(diags) {
  $('compile-count').textContent = diags.length ? `(${diags.length})` : '';
  $('compile-list').replaceChildren(...diags.map((d) => item(d, () => {
    editor.select(d.line, d.col);
    const g = $('staff').querySelector(`g.symbol[data-line="${d.line}"]`);
    if (g) { g.classList.add('flash'); setTimeout(() => g.classList.remove('flash'), 800); }
  })));
}

// -- the sentence box -------------------------------------------------------------------------
// The engine picks the gesture; with speech, the service also aligns it to espeak-ng's word
// times (the stroke on the trigger word) and the page plays the audio on the same clock.
async function perform(text) {
  status('choosing a gesture...');
  const speak = $('speak').checked;
  let g, audio = null;
  try {
    g = await api.gesture(speak ? { text, timings: true, robot: state.robot } : { text });
    if (speak && g.timeline) audio = await api.speech({ text });
  } catch (e) {
    if (!(e instanceof ApiError) || e.status !== 503) throw e;
    $('explain').textContent = `(no speech on this service: ${e.message})`;
    g = await api.gesture({ text });
  }
  const why = g.rule || (g.timeline?.rule !== 'given' ? g.timeline?.rule : null);
  $('explain').textContent = `concept ${g.concept}, gesture ${g.gesture}` + (g.trigger_word ? `, trigger word "${g.trigger_word}"` : '')
    + (why ? `: ${typeof why === 'string' ? why : JSON.stringify(why)}` : '');
  state.performance = g.timeline && audio ? { text: g.score_lab, timeline: g.timeline, wav: audio.wav_base64 } : null;
  await open({ id: 'sentence', kind: 'sentence', label: `sentence: ${g.gesture}` }, g.score_lab);
}
function attachPerformance(perf) {
  const tl = perf.timeline, sc = tl.schedule;
  showTrajectory(tl.trajectory, { offset: sc.motion_start });
  player.duration = Math.max(player.duration, sc.speech_start + sc.speech_duration);
  player.audio = { el: $('audio'), start: sc.speech_start, started: false };
  player.audio.el.src = `data:audio/wav;base64,${perf.wav}`;
  player.seek(0);
  player.playing = true;
  const words = (tl.words || []).map((w) => w.word).join(' ');
  status(`${tl.gesture} on ${tl.robot} with speech: "${words}", stroke on "${tl.trigger_word ?? '-'}"`);
}
function syncAudio() {
  const a = player.audio;
  if (!a) return;
  if (!player.playing) { if (!a.el.paused) a.el.pause(); a.started = false; return; }
  if (!a.started && player.t >= a.start) {
    a.el.currentTime = Math.max(player.t - a.start, 0);
    a.el.play().catch(() => {});
    a.started = true;
  }
}

// -- the page -----------------------------------------------------------------------------------
const editor = new Editor({ source: $('source'), backdrop: $('backdrop'), gutter: $('gutter'), list: $('lint-list'),
                            count: $('lint-count'), onChange: changed });
const player = new Player();
const view = new RobotView($('viewport'));
let last = performance.now(), frames = 0, fpsAt = last, lastQ = [], skipped = false;
const jointsShown = () => $('joints').parentElement.open;
// What the loop last wrote to the page: an unchanged value is not written again (every write
// is a style, layout and paint of the page, and with a software GL each painted frame counts).
const shownText = new Map();
function show(id, text, prop = 'textContent') {
  if (shownText.get(id + prop) === text) return;
  shownText.set(id + prop, text);
  $(id)[prop] = text;
}
function loop(now) {
  const dt = Math.min((now - last) / 1000, 0.25);  // a tab in the background: no big jump
  last = now;
  player.tick(dt);
  syncAudio();
  if (player.traj) {
    lastQ = player.sample(player.t);
    view.setJoints(player.traj.joints, lastQ);
    show('scrub', String(Math.round(1000 * player.t / Math.max(player.duration, 1e-6))), 'value');
    show('clock', `${player.t.toFixed(2)} / ${player.duration.toFixed(2)} s`);
    cursorAt(player.t - player.offset);
    if (jointsShown()) show('joints', player.traj.joints.map((j, i) => `${j.padEnd(16)} ${lastQ[i].toFixed(4)}`).join('\n'));
  }
  show('play', player.playing ? '\u275A\u275A' : '\u25B6');
  // While playing every frame is drawn (the frame rate counts draws), but every other one while
  // the service is analysing an edit: `laban studio` runs it on this machine, and a software GL
  // drawing at the display's rate would take the CPU the compile of the edit needs.
  const yieldFrame = inFlight > 0 && (skipped = !skipped);
  if (!yieldFrame && view.render(player.playing)) {
    frames++;
    state.frames += 1;
    if (player.traj && state.drawnTraj !== player.traj) {  // the first frame posed from a new trajectory
      state.drawnTraj = player.traj;
      state.firstFrameAt = performance.now();
      document.body.dataset.drawn = String(state.compiles);
    }
  }
  if (now - fpsAt >= 1000) {
    state.fps = frames * 1000 / (now - fpsAt); frames = 0; fpsAt = now;
    show('fps', player.playing ? `${state.fps.toFixed(0)} fps` : '');
  }
  requestAnimationFrame(loop);
}

$('play').addEventListener('click', () => { player.playing = !player.playing; });
$('scrub').addEventListener('input', (e) => { player.seek(+e.target.value / 1000 * player.duration); });
$('loop').addEventListener('change', (e) => { player.loop = e.target.checked; });
$('speed').addEventListener('change', (e) => { player.speed = +e.target.value; });
$('save').addEventListener('click', async () => {
  if (state.doc?.kind !== 'file') return;
  try {
    await api.saveFile(state.doc.path, editor.text);
    state.doc.base = editor.text;
    keepDraft();
    status(`saved ${state.doc.path}`);
    $('notice').textContent = '';
  } catch (e) { status(`save: ${e.message}`, true); }
});
$('format').addEventListener('click', async () => {
  try {
    const r = await api.format(editor.text);
    if (r.built === false) { status(`format: ${r.error.message} (line ${r.error.line ?? '?'})`, true); return; }
    if (r.changed) { editor.text = r.text; changed(); }
    status(r.changed ? 'formatted' : 'already formatted');
  }
  catch (e) { status(`format: ${e.message}`, true); }
});
$('robot-select').addEventListener('change', async (e) => { await setRobot(e.target.value); build(); });
$('file-select').addEventListener('change', (e) => openId(e.target.value).catch((err) => status(err.message, true)));
$('say-form').addEventListener('submit', (e) => { e.preventDefault(); perform($('sentence').value).catch((err) => status(err.message, true)); });
window.addEventListener('keydown', (e) => { if (e.key === ' ' && e.target === document.body) { e.preventDefault(); player.playing = !player.playing; } });

async function setRobot(name) {
  state.robot = name;
  $('robot-select').value = name;
  status(`loading ${name}...`);
  await view.load(name);
  document.body.dataset.robot = name;
}

async function start() {
  const [robots, gestures, ws] = await Promise.all([api.robots(), api.gestures(), api.workspace().catch(() => null)]);
  const rs = $('robot-select');
  rs.replaceChildren(...robots.robots.map((r) => new Option(`${r.name} (${r.dof ?? '?'} DOF)`, r.name)));
  const fs = $('file-select');
  const opts = [];
  if (ws) opts.push(...ws.files.map((f) => new Option(f, `file:${f}`)));
  opts.push(new Option('scratch', 'scratch'));
  opts.push(...gestures.gestures.map((g) => new Option(`library: ${g.name}`, `library:${g.name}`)));
  fs.replaceChildren(...opts);
  await setRobot(robots.robots.some((r) => r.name === state.robot) ? state.robot : robots.robots[0].name);
  const first = params.get('file') ? `file:${params.get('file')}` : ws && ws.files.length ? `file:${ws.files[0]}` : `library:${params.get('gesture') || 'hello'}`;
  await openId(first).catch(() => openId('scratch'));
  requestAnimationFrame(loop);
}

window.studio = {
  state, player, editor, view,
  ready: start().catch((e) => { status(`start: ${e.message}`, true); throw e; }),
  jointValues: () => lastQ.slice(),
  get fps() { return state.fps; },
};
