// vfxmodal view: the spectrum, the shapes, and the object poked in real time (WebGL2).
// No build step and nothing from the internet: this file is served by the package.
//
// The simulation is the batch one (vfxmodal/math/simulate.py, run()): one step per shot frame, the
// exact discrete solution of each damped oscillator; pulls set the state (Eq. 15-17), impulses add
// velocity. A take is the list of what was applied at which frame, so `vfxmodal render` of its shot
// steps through the same states.
"use strict";

const $ = (id) => document.getElementById(id);
const MAX_MODES = 64;
let CONTACT_RADIUS = 6; // the server's (vfxmodal.math.synthesis.CONTACT_RADIUS), from /api/session
const DRAG_THRESHOLD = 2; // px of the image before a press becomes a pull

// ---------------------------------------------------------------------------------------------
// requests

async function getJSON(url, options) {
  const r = await fetch(url, options);
  let body;
  try { body = await r.json(); } catch (e) { body = { error: r.statusText }; }
  if (!r.ok) throw Object.assign(new Error(body.error || `${r.status} ${r.statusText}`), { body });
  return body;
}

function postJSON(url, body) {
  return getJSON(url, { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
}

const HALF = (() => {
  const t = new Float32Array(65536);
  for (let h = 0; h < 65536; h++) {
    const s = h & 0x8000 ? -1 : 1, e = (h >> 10) & 0x1f, f = h & 0x3ff;
    t[h] = e === 0 ? s * f * 2 ** -24 : e === 31 ? (f ? NaN : s * Infinity) : s * (1 + f / 1024) * 2 ** (e - 15);
  }
  return t;
})();

async function getField(id) {
  const r = await fetch(`/api/shape/${id}`);
  if (!r.ok) throw new Error((await r.json()).error);
  const half = new Uint16Array(await r.arrayBuffer());
  const f32 = new Float32Array(half.length);
  for (let i = 0; i < half.length; i++) f32[i] = HALF[half[i]];
  return { half, f32 };
}

function status(text, error = false) {
  const el = $("status");
  el.textContent = text;
  el.className = error ? "error" : "";
}

// ---------------------------------------------------------------------------------------------
// state

const V = {
  info: null, spectrum: null, W: 0, H: 0,
  modes: new Map(),     // id -> {rec, half, f32}
  selected: [],         // ids, in order of frequency
  preview: null,        // id shown in the shape view
  dirty: false,         // selection differs from the saved mode file
  support: null,        // Uint8Array W*H (1 on the object)
  gl: null,
};

async function mode(id, rec) {
  if (!V.modes.has(id)) {
    const field = await getField(id);
    V.modes.set(id, { rec, ...field });
  }
  return V.modes.get(id);
}

// ---------------------------------------------------------------------------------------------
// the spectrum

const spec = { canvas: null, x0: 46, y1: 20, drag: null };

function specGeometry() {
  const c = spec.canvas, w = c.width, h = c.height;
  const nyq = V.info.nyquist;
  const db = V.spectrum.powerDb.length ? V.spectrum.powerDb : V.selected.map((id) => 20 * Math.log10(V.modes.get(id).rec.amplitude + 1e-9));
  let lo = Math.min(...db.slice(1)), hi = Math.max(...db);
  if (!isFinite(lo)) { lo = -60; hi = 0; }
  lo = Math.max(lo, hi - 80) - 3; hi += 3;
  return {
    w, h, nyq, lo, hi,
    fx: (f) => spec.x0 + (f / nyq) * (w - spec.x0 - 10),
    xf: (x) => ((x - spec.x0) / (w - spec.x0 - 10)) * nyq,
    fy: (d) => h - 24 - ((d - lo) / (hi - lo)) * (h - 24 - spec.y1),
  };
}

function drawSpectrum() {
  const c = spec.canvas, g = c.getContext("2d"), G = specGeometry();
  g.clearRect(0, 0, G.w, G.h);
  g.font = "11px system-ui, sans-serif";
  g.fillStyle = "#8b9096";
  g.strokeStyle = "#33363b";
  for (let i = 0; i <= 10; i++) {
    const f = (G.nyq * i) / 10, x = G.fx(f);
    g.beginPath(); g.moveTo(x, spec.y1); g.lineTo(x, G.h - 24); g.stroke();
    if (i < 10) g.fillText(`${f.toPrecision(3)}`, x - 10, G.h - 8);
  }
  for (let d = Math.ceil(G.lo / 10) * 10; d <= G.hi; d += 10) {
    const y = G.fy(d);
    g.beginPath(); g.moveTo(spec.x0, y); g.lineTo(G.w - 10, y); g.stroke();
    g.fillText(`${d} dB`, 2, y + 4);
  }
  g.fillText("Hz", G.w - 24, G.h - 8);
  if (spec.drag && spec.drag.moved) {
    g.fillStyle = "rgba(240,160,48,0.18)";
    const a = G.fx(Math.min(spec.drag.f0, spec.drag.f1)), b = G.fx(Math.max(spec.drag.f0, spec.drag.f1));
    g.fillRect(a, spec.y1, b - a, G.h - 24 - spec.y1);
  }
  const S = V.spectrum;
  if (S.frequencies.length) {
    g.strokeStyle = "#7fb2e5"; g.lineWidth = 1.2; g.beginPath();
    S.frequencies.forEach((f, i) => { const x = G.fx(f), y = G.fy(S.powerDb[i]); i ? g.lineTo(x, y) : g.moveTo(x, y); });
    g.stroke();
    g.fillStyle = "#7fb2e5";
    for (const f of S.peaks) { const x = G.fx(f); g.beginPath(); g.moveTo(x, spec.y1 - 2); g.lineTo(x - 4, spec.y1 - 9); g.lineTo(x + 4, spec.y1 - 9); g.fill(); }
  }
  g.lineWidth = 1.5;
  for (const id of V.selected) {
    const m = V.modes.get(id).rec, x = G.fx(m.frequency);
    g.strokeStyle = "#f0a030"; g.beginPath(); g.moveTo(x, spec.y1); g.lineTo(x, G.h - 24); g.stroke();
    g.fillStyle = "#f0a030"; g.fillText(`${m.frequency.toPrecision(4)}`, x + 3, spec.y1 + 10);
  }
  if (V.preview !== null && !V.selected.includes(V.preview)) {
    const m = V.modes.get(V.preview).rec, x = G.fx(m.frequency);
    g.setLineDash([4, 3]); g.strokeStyle = "#ffffff"; g.beginPath(); g.moveTo(x, spec.y1); g.lineTo(x, G.h - 24); g.stroke(); g.setLineDash([]);
  }
}

function specEvents() {
  const c = spec.canvas;
  const freqAt = (e) => {
    const r = c.getBoundingClientRect();
    return specGeometry().xf(((e.clientX - r.left) / r.width) * c.width);
  };
  c.addEventListener("pointerdown", (e) => { spec.drag = { f0: freqAt(e), f1: freqAt(e), x: e.clientX, moved: false }; c.setPointerCapture(e.pointerId); });
  c.addEventListener("pointermove", (e) => {
    if (!spec.drag) return;
    spec.drag.f1 = freqAt(e);
    if (Math.abs(e.clientX - spec.drag.x) > 4) spec.drag.moved = true;
    drawSpectrum();
  });
  c.addEventListener("pointerup", async (e) => {
    const d = spec.drag; spec.drag = null;
    if (!d) return;
    const lo = Math.min(d.f0, d.f1), hi = Math.max(d.f0, d.f1);
    try {
      if (d.moved) await showFrequency(null, [lo, hi]);
      else await showFrequency(d.f1);
    } catch (err) { status(err.message, true); drawSpectrum(); }
  });
}

async function showFrequency(f, band) {
  status(band ? `reading the mode in ${band[0].toFixed(3)}-${band[1].toFixed(3)} Hz` : `reading the shape at ${f.toFixed(3)} Hz`);
  const t0 = performance.now();
  const url = band ? `/api/mode?range=${band[0]}-${band[1]}` : `/api/mode?frequency=${f}`;
  const rec = await getJSON(url);
  await mode(rec.id, rec);
  V.preview = rec.id;
  drawShape(rec.id);
  drawSpectrum();
  renderTable();
  status(`shape at ${rec.frequency.toFixed(4)} Hz in ${(performance.now() - t0).toFixed(0)} ms`);
  return rec;
}

// ---------------------------------------------------------------------------------------------
// shapes: phase as hue, magnitude as brightness (the paper's Fig. 2)

function hsv(h, s, v) {
  const i = Math.floor(h * 6) % 6, f = h * 6 - Math.floor(h * 6);
  const p = v * (1 - s), q = v * (1 - f * s), t = v * (1 - (1 - f) * s);
  return [[v, t, p], [q, v, p], [p, v, t], [p, q, v], [t, p, v], [v, p, q]][i];
}

function shapeImage(id) {
  // RGBA bytes: hue = phase of the dominant component, alpha = |phi| / max |phi|
  const m = V.modes.get(id), a = m.f32, n = V.W * V.H, sup = V.support;
  let ex = 0, ey = 0;
  for (let i = 0; i < n; i++) {
    if (!sup[i]) continue;
    ex += a[4 * i] ** 2 + a[4 * i + 2] ** 2;
    ey += a[4 * i + 1] ** 2 + a[4 * i + 3] ** 2;
  }
  const c = ey >= ex ? 1 : 0;
  const mag = new Float32Array(n);
  let top = 0;
  for (let i = 0; i < n; i++) {
    if (!sup[i]) continue;
    mag[i] = Math.sqrt(a[4 * i] ** 2 + a[4 * i + 1] ** 2 + a[4 * i + 2] ** 2 + a[4 * i + 3] ** 2);
    top = Math.max(top, mag[i]);
  }
  const out = new Uint8ClampedArray(4 * n);
  for (let i = 0; i < n; i++) {
    const phase = Math.atan2(a[4 * i + 2 + c], a[4 * i + c]);
    const [r, g, b] = hsv((phase / (2 * Math.PI) + 1) % 1, 1, 1);
    out[4 * i] = r * 255; out[4 * i + 1] = g * 255; out[4 * i + 2] = b * 255;
    out[4 * i + 3] = top > 0 ? (255 * mag[i]) / top : 0;
  }
  return out;
}

function drawShape(id) {
  const c = $("shape"), g = c.getContext("2d");
  const img = new ImageData(shapeImage(id), V.W, V.H);
  g.putImageData(img, 0, 0);
  const m = V.modes.get(id).rec;
  $("preview-line").textContent = `${m.frequency.toFixed(4)} Hz (${m.requested}${m.kind === "operating" ? ", an operating shape: its pixels move out of phase" : ""})  object ${m.object}  ξ ${fmtDamping(m)}  MPC ${fmt(m.mpc, 3)}  ${fmt(m.snrDb, 1)} dB over the floor` +
    (V.selected.includes(id) ? "  · selected" : twin(id) !== undefined ? "  · the selected mode's peak" : "  · press a or click + to add");
}

const fmt = (v, d) => (v === null || v === undefined ? "–" : v.toFixed(d));
const fmtDamping = (m) => (m.dampingResolved ? "" : "≤ ") + m.damping.toFixed(4) + (m.dampingError ? ` ± ${m.dampingError.toFixed(4)}` : "");

function twin(id) {
  // a selected mode within a quarter of a frequency bin of this one (the same peak clicked again)
  const f = V.modes.get(id).rec.frequency, bin = V.info.frames ? V.info.fps / V.info.frames : 0;
  return V.selected.find((s) => s !== id && Math.abs(V.modes.get(s).rec.frequency - f) < 0.25 * bin);
}

function renderTable() {
  const body = $("modes").querySelector("tbody");
  body.innerHTML = "";
  const rows = [...V.selected];
  if (V.preview !== null && !rows.includes(V.preview) && twin(V.preview) === undefined) rows.push(V.preview);
  rows.sort((a, b) => V.modes.get(a).rec.frequency - V.modes.get(b).rec.frequency);
  for (const id of rows) {
    const m = V.modes.get(id).rec, sel = V.selected.includes(id);
    const tr = document.createElement("tr");
    tr.dataset.id = id;
    if (id === V.preview) tr.className = "preview";
    tr.innerHTML = `<td>${sel ? "●" : "○"}</td><td>${m.frequency.toFixed(4)} Hz${m.frequencyError ? ` ± ${m.frequencyError.toPrecision(2)}` : ""}${m.kind === "operating" ? " <em>operating</em>" : ""}</td>` +
      `<td>${fmtDamping(m)}</td><td>${fmt(m.mpc, 3)}</td><td>${fmt(m.snrDb, 1)} dB</td><td>${m.amplitude.toPrecision(3)} px</td><td>${m.object}</td>` +
      `<td><button class="${sel ? "remove" : "add"}">${sel ? "×" : "+"}</button></td>`;
    tr.addEventListener("click", (e) => {
      if (e.target.tagName === "BUTTON") { sel ? removeMode(id) : addMode(id); return; }
      V.preview = id; drawShape(id); drawSpectrum(); renderTable();
    });
    body.appendChild(tr);
  }
}

function setSelection(ids) {
  V.selected = [...ids].sort((a, b) => V.modes.get(a).rec.frequency - V.modes.get(b).rec.frequency);
  V.dirty = true;
  $("saved").textContent = "unsaved selection";
  poke.upload();
  drawSpectrum(); renderTable();
  if (filmed.on) filmed.load().catch((e) => status(e.message, true));  // the new selection's motion
}

function addMode(id) {
  if (V.selected.includes(id)) return;
  if (twin(id) !== undefined) { status("that peak is selected already", true); return; }
  if (V.selected.length >= MAX_MODES) { status(`at most ${MAX_MODES} modes`, true); return; }
  setSelection([...V.selected, id]);
}

function removeMode(id) { setSelection(V.selected.filter((i) => i !== id)); }

async function saveModes() {
  let res;
  try {
    res = await postJSON("/api/save", { modes: V.selected });
  } catch (e) {
    // a file the user did not name with -o (the shot opened, a shipped example): ask first
    if (!(e.body && e.body.confirm)) throw e;
    if (!window.confirm(`Saving overwrites ${e.body.confirm.join(", ")}. Go on?`)) { status("not saved"); return null; }
    res = await postJSON("/api/save", { modes: V.selected, confirm: true });
  }
  for (const rec of res.modes) await mode(rec.id, rec);
  V.selected = res.modes.map((r) => r.id);
  V.dirty = false;
  $("saved").textContent = `wrote ${res.written.join(", ")}`;
  poke.upload();
  drawSpectrum(); renderTable();
  status("saved");
  return res;
}

// ---------------------------------------------------------------------------------------------
// the simulation: exact discrete solution of each oscillator (as vfxmodal.math.simulate)

function stepMatrix(f, xi, h) {
  // transition of [q, q'] for q'' + 2 xi w q' + w^2 q = 0 over h (f: undamped natural frequency, Hz)
  const w = 2 * Math.PI * f;
  if (xi < 1) {
    const wd = w * Math.sqrt(1 - xi * xi), e = Math.exp(-xi * w * h), c = Math.cos(wd * h), s = Math.sin(wd * h);
    const k = (xi * w) / wd;
    return [e * (c + k * s), (e * s) / wd, (-e * w * w * s) / wd, e * (c - k * s)];
  }
  const e = Math.exp(-w * h); // critical damping (xi is clipped below 1 as in the batch run)
  return [e * (1 + w * h), e * h, -e * w * w * h, e * (1 - w * h)];
}

class Simulation {
  constructor(recs, fps, timeScale, dampScale) {
    this.k = recs.length;
    this.h = timeScale / fps;
    this.dampings = recs.map((m) => Math.min(Math.max(m.damping * dampScale, 0), 0.999));
    this.omega = recs.map((m, i) => (2 * Math.PI * m.frequency) / Math.sqrt(1 - this.dampings[i] ** 2));
    this.a = recs.map((m, i) => stepMatrix(this.omega[i] / (2 * Math.PI), this.dampings[i], this.h));
    this.y = new Float64Array(2 * this.k);
  }
  step() {
    const y = this.y;
    for (let i = 0; i < this.k; i++) {
      const a = this.a[i], q = y[2 * i], v = y[2 * i + 1];
      y[2 * i] = a[0] * q + a[1] * v;
      y[2 * i + 1] = a[2] * q + a[3] * v;
    }
  }
  // coefficients of Re{phi q}: q = rho - i rho'/omega, so D = sum Re(phi) rho + Im(phi) rho'/omega
  coefficients(y = this.y) {
    const c = new Float32Array(2 * MAX_MODES);
    for (let i = 0; i < this.k; i++) { c[2 * i] = y[2 * i]; c[2 * i + 1] = y[2 * i + 1] / this.omega[i]; }
    return c;
  }
}

function shapeAt(x, y) {
  // complex (K, 2) shapes at a sub-pixel point: bilinear, and the nearest moving pixel within
  // CONTACT_RADIUS when the point is off the object (as ModalBasis.at)
  const W = V.W, H = V.H, sup = V.support, ids = V.selected, K = ids.length;
  const val = (i, yy, xx) => { const p = yy * W + xx, a = V.modes.get(ids[i]).f32, s = sup[p]; return [a[4 * p] * s, a[4 * p + 1] * s, a[4 * p + 2] * s, a[4 * p + 3] * s]; };
  const x0 = Math.min(Math.floor(x), W - 2), y0 = Math.min(Math.floor(y), H - 2), fx = x - x0, fy = y - y0;
  let out = [];
  for (let i = 0; i < K; i++) {
    const a = val(i, y0, x0), b = val(i, y0, x0 + 1), c = val(i, y0 + 1, x0), d = val(i, y0 + 1, x0 + 1);
    out.push(a.map((_, j) => (1 - fx) * (1 - fy) * a[j] + fx * (1 - fy) * b[j] + (1 - fx) * fy * c[j] + fx * fy * d[j]));
  }
  const r = CONTACT_RADIUS, ya = Math.max(0, y0 - r), yb = Math.min(H, y0 + r + 2), xa = Math.max(0, x0 - r), xb = Math.min(W, x0 + r + 2);
  let top = 0;
  const energy = [];
  for (let yy = ya; yy < yb; yy++) for (let xx = xa; xx < xb; xx++) {
    let e = 0;
    for (let i = 0; i < K; i++) for (const v of val(i, yy, xx)) e += v * v;
    energy.push([e, yy, xx]); top = Math.max(top, e);
  }
  let here = 0;
  for (const v of out) for (const c of v) here += c * c;
  if (top > 0 && here < 1e-3 * top) {
    let best = null, bd = Infinity;
    for (const [e, yy, xx] of energy) {
      if (e < 1e-3 * top) continue;
      const dd = (yy - y) ** 2 + (xx - x) ** 2;
      if (dd < bd) { bd = dd; best = [yy, xx]; }
    }
    out = ids.map((_, i) => val(i, best[0], best[1]));
  }
  return out; // per mode [Re x, Re y, Im x, Im y]
}

function contact(point, dir) {
  // d^T phi_i(p) for a unit direction: [re[], im[]]
  const n = Math.hypot(dir[0], dir[1]);
  const dx = dir[0] / n, dy = dir[1] / n, s = shapeAt(point[0], point[1]);
  return [s.map((v) => v[0] * dx + v[1] * dy), s.map((v) => v[2] * dx + v[3] * dy)];
}

function pulledState(c, amount, omega, maximize) {
  const [cr, ci] = c, k = cr.length, y = new Float64Array(2 * k);
  if (maximize === "velocity") {
    let den = 0; for (let i = 0; i < k; i++) den += omega[i] * (cr[i] ** 2 + ci[i] ** 2);
    const beta = amount / Math.max(den, 1e-30);
    for (let i = 0; i < k; i++) { y[2 * i] = -beta * ci[i]; y[2 * i + 1] = omega[i] * beta * cr[i]; }
  } else {
    let den = 0; for (let i = 0; i < k; i++) den += cr[i] ** 2 + ci[i] ** 2;
    const beta = amount / Math.max(den, 1e-30);
    for (let i = 0; i < k; i++) { y[2 * i] = beta * cr[i]; y[2 * i + 1] = omega[i] * beta * ci[i]; }
  }
  return y;
}

function applySources(sim, sources, n) {
  // what run() does at the start of frame n, before the state is shown and stepped
  for (const s of sources) {
    if (s.kind === "impulse" && s.at === n) {
      const c = contact(s.point, s.direction);
      for (let i = 0; i < sim.k; i++) sim.y[2 * i + 1] += s.strength * c[0][i];
    } else if (s.kind === "pull" && s.at <= n && (s.release === null || s.release === undefined || n < s.release)) {
      const d = s.direction[n], amount = s.strength[n];
      if (d === undefined || (d[0] === 0 && d[1] === 0)) continue;
      sim.y = pulledState(contact(s.point, d), amount, sim.omega, s.maximize);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// WebGL2: the displacement of the selected modes and the warp of the rest frame

const VS = `#version 300 es
in vec2 pos; void main() { gl_Position = vec4(pos, 0.0, 1.0); }`;

const DISP_FS = `#version 300 es
precision highp float; precision highp sampler2DArray;
uniform sampler2DArray modes; uniform int count; uniform vec2 coef[${MAX_MODES}];
out vec4 o;
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);   // texel (x, y) is image pixel (x, y), y down
  vec2 d = vec2(0.0);
  for (int k = 0; k < ${MAX_MODES}; k++) {
    if (k >= count) break;
    vec4 m = texelFetch(modes, ivec3(p, k), 0);
    d += m.xy * coef[k].x + m.zw * coef[k].y;
  }
  o = vec4(d, 0.0, 1.0);
}`;

const WARP_FS = `#version 300 es
precision highp float;
uniform sampler2D disp; uniform sampler2D rest; uniform sampler2D sup; uniform vec2 size; uniform vec4 box;
out vec4 o;
vec2 D(vec2 p) { return texture(disp, (p + 0.5) / size).xy; }
float T(ivec2 i) {  // the object at a pixel (0 outside the frame)
  return any(lessThan(i, ivec2(0))) || any(greaterThanEqual(i, ivec2(size))) ? 0.0 : texelFetch(sup, i, 0).r;
}
float S(vec2 p) { return T(ivec2(p)); }
// whether an object pixel landing at p covers its target: the batch forward warp splats each moving
// pixel onto the 2x2 pixels around where it lands, so any of the four pixels around p counts
float covered(vec2 p) {
  ivec2 i = ivec2(floor(p));
  return max(max(T(i), T(i + ivec2(1, 0))), max(T(i + ivec2(0, 1)), T(i + ivec2(1, 1))));
}
vec3 restAt(vec2 p, float lod) { p = clamp(p, vec2(0.0), size - 1.0); return textureLod(rest, (p + 0.5) / size, lod).rgb; }
vec3 encode(vec3 c) {  // linear -> sRGB, as vfxmodal.math.colour.linear_to_srgb
  c = clamp(c, 0.0, 1.0);
  return mix(c * 12.92, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(vec3(0.0031308), c));
}
void main() {
  vec2 x = vec2(gl_FragCoord.x - 0.5, size.y - 0.5 - gl_FragCoord.y);  // image pixel, y down
  if (any(lessThan(x, box.xy)) || any(greaterThanEqual(x, box.zw))) {  // nothing moves out here
    o = vec4(encode(restAt(x, 0.0)), 1.0);
    return;
  }
  // the object pixel that lands here: the fixed point of y = x - D(y) (the forward warp inverted)
  vec2 y = x;
  for (int i = 0; i < 16; i++) {
    vec2 next = x - D(y);
    if (dot(next - y, next - y) < 1e-6) { y = next; break; }
    y = next;
  }
  vec3 c;
  if (length(y + D(y) - x) < 0.25 && covered(y) > 0.5) {
    c = restAt(y, 0.0);
  } else {
    vec2 d = D(x);
    if (S(x) > 0.5 && length(d) >= 1e-3) {  // the object moved away from here: a hole
      // filled from both sides, as inpainting does: the background behind the rest object (a px back
      // along the motion) and the object's trailing edge (about |d| - a px ahead), nearer side weighing more
      vec2 dir = normalize(d), q = x;
      float a = 0.0;
      for (int i = 0; i < 96; i++) { if (S(q) < 0.5) break; q -= dir; a += 1.0; }
      float b = max(length(d) - a, 0.5);
      vec3 back = restAt(q - dir, 1.0), front = restAt(x + (b + 1.0) * dir - d, 1.0);
      c = (back / a + front / b) / (1.0 / a + 1.0 / b);
    } else {
      c = restAt(x, 0.0);
    }
  }
  o = vec4(encode(c), 1.0);
}`;

const poke = {
  canvas: null, gl: null, ok: false, renderer: "", frames: 0, drawn: 0, fpsT0: 0, fps: 0,
  init() {
    const c = (this.canvas = $("poke"));
    c.width = V.W; c.height = V.H;
    $("arrows").width = V.W; $("arrows").height = V.H;
    const gl = (this.gl = c.getContext("webgl2", { antialias: false, premultipliedAlpha: false }));
    if (!gl) { $("renderer").textContent = "WebGL2 is not available in this browser: the poke panel needs it"; return; }
    if (!gl.getExtension("EXT_color_buffer_float")) { $("renderer").textContent = "this GPU cannot render to float textures (EXT_color_buffer_float)"; return; }
    const dbg = gl.getExtension("WEBGL_debug_renderer_info");
    this.renderer = dbg ? gl.getParameter(dbg.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER);
    const prog = (fs) => {
      const p = gl.createProgram();
      for (const [type, src] of [[gl.VERTEX_SHADER, VS], [gl.FRAGMENT_SHADER, fs]]) {
        const s = gl.createShader(type); gl.shaderSource(s, src); gl.compileShader(s);
        if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
        gl.attachShader(p, s);
      }
      gl.bindAttribLocation(p, 0, "pos"); gl.linkProgram(p);
      if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(p));
      return p;
    };
    this.dispProg = prog(DISP_FS); this.warpProg = prog(WARP_FS);
    const buf = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, buf);
    gl.bufferData(gl.ARRAY_BUFFER, new Float32Array([-1, -1, 3, -1, -1, 3]), gl.STATIC_DRAW);
    gl.enableVertexAttribArray(0); gl.vertexAttribPointer(0, 2, gl.FLOAT, false, 0, 0);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
    gl.pixelStorei(gl.UNPACK_COLORSPACE_CONVERSION_WEBGL, gl.NONE);
    const tex = (filter) => {
      const t = gl.createTexture(); gl.bindTexture(gl.TEXTURE_2D, t);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, filter); gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE); gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
      return t;
    };
    this.restTex = tex(gl.LINEAR_MIPMAP_LINEAR);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.SRGB8_ALPHA8, gl.RGBA, gl.UNSIGNED_BYTE, V.restBitmap);
    gl.generateMipmap(gl.TEXTURE_2D);
    this.supTex = tex(gl.LINEAR);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.R8, V.W, V.H, 0, gl.RED, gl.UNSIGNED_BYTE, V.support.map((v) => v * 255));
    this.dispTex = tex(gl.LINEAR);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA16F, V.W, V.H, 0, gl.RGBA, gl.HALF_FLOAT, null);
    this.fbo = gl.createFramebuffer();
    gl.bindFramebuffer(gl.FRAMEBUFFER, this.fbo);
    gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, this.dispTex, 0);
    if (gl.checkFramebufferStatus(gl.FRAMEBUFFER) !== gl.FRAMEBUFFER_COMPLETE) throw new Error("cannot render the displacement field");
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    this.modesTex = gl.createTexture();
    // the region where shapes (carried past the object) are not zero: the only place anything moves
    let x0 = V.W, y0 = V.H, x1 = -1, y1 = -1;
    for (let y = 0; y < V.H; y++) for (let x = 0; x < V.W; x++) {
      if (V.support[y * V.W + x]) { x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y); }
    }
    const m = V.info.extend + 2;
    this.box = x1 < 0 ? [0, 0, 0, 0] : [Math.max(x0 - m, 0), Math.max(y0 - m, 0), Math.min(x1 + m + 1, V.W), Math.min(y1 + m + 1, V.H)];
    this.ok = true;
    this.upload();
  },
  upload() {
    // the selected modes, once, as half-float layers of a texture array
    if (!this.ok) return;
    const gl = this.gl, K = V.selected.length, n = V.W * V.H * 4;
    const data = new Uint16Array(Math.max(K, 1) * n);
    V.selected.forEach((id, i) => data.set(V.modes.get(id).half, i * n));
    gl.bindTexture(gl.TEXTURE_2D_ARRAY, this.modesTex);
    gl.texParameteri(gl.TEXTURE_2D_ARRAY, gl.TEXTURE_MIN_FILTER, gl.NEAREST); gl.texParameteri(gl.TEXTURE_2D_ARRAY, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
    gl.texImage3D(gl.TEXTURE_2D_ARRAY, 0, gl.RGBA16F, V.W, V.H, Math.max(K, 1), 0, gl.RGBA, gl.HALF_FLOAT, data);
    control.rebuild();
  },
  draw(coef) {
    if (!this.ok) return;
    const gl = this.gl;
    gl.viewport(0, 0, V.W, V.H);
    gl.bindFramebuffer(gl.FRAMEBUFFER, this.fbo);
    const [bx0, by0, bx1, by1] = this.box;
    gl.enable(gl.SCISSOR_TEST);
    gl.scissor(bx0, by0, bx1 - bx0, by1 - by0);  // texel rows are image rows
    gl.useProgram(this.dispProg);
    gl.activeTexture(gl.TEXTURE0); gl.bindTexture(gl.TEXTURE_2D_ARRAY, this.modesTex);
    gl.uniform1i(gl.getUniformLocation(this.dispProg, "modes"), 0);
    gl.uniform1i(gl.getUniformLocation(this.dispProg, "count"), V.selected.length);
    gl.uniform2fv(gl.getUniformLocation(this.dispProg, "coef"), coef);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
    gl.disable(gl.SCISSOR_TEST);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    gl.useProgram(this.warpProg);
    const bind = (unit, t, name) => { gl.activeTexture(gl.TEXTURE0 + unit); gl.bindTexture(gl.TEXTURE_2D, t); gl.uniform1i(gl.getUniformLocation(this.warpProg, name), unit); };
    bind(0, this.dispTex, "disp"); bind(1, this.restTex, "rest"); bind(2, this.supTex, "sup");
    gl.uniform2f(gl.getUniformLocation(this.warpProg, "size"), V.W, V.H);
    gl.uniform4f(gl.getUniformLocation(this.warpProg, "box"), bx0, by0, bx1, by1);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
    this.frames++;
    this.drawn++;
  },
  pixels(coef = control.shown) {
    // RGBA bytes of a frame (the one shown by default), image rows top to bottom
    this.draw(coef);
    const gl = this.gl, W = V.W, H = V.H, buf = new Uint8Array(W * H * 4), out = new Uint8Array(W * H * 4);
    gl.readPixels(0, 0, W, H, gl.RGBA, gl.UNSIGNED_BYTE, buf);
    for (let y = 0; y < H; y++) out.set(buf.subarray((H - 1 - y) * W * 4, (H - y) * W * 4), y * W * 4);
    return out;
  },
};

// ---------------------------------------------------------------------------------------------
// interaction, recording and playback

// the plate's own filmed motion (a plate or shot session): the selected modes' coefficients per
// analysed frame from /api/motion, looped, played at the simulation's time scale, times a gain
const filmed = {
  data: null, ids: [], frames: 0, on: false, gain: 1,
  async load() {
    const ids = [...V.selected];
    if (!ids.length) { this.data = null; this.ids = []; return; }
    const r = await fetch(`/api/motion?modes=${ids.join(",")}`);
    if (!r.ok) throw new Error((await r.json()).error);
    this.data = new Float32Array(await r.arrayBuffer());
    this.ids = ids; this.frames = this.data.length / (2 * ids.length);
  },
  async set(on, gain = this.gain) {
    this.on = on; this.gain = +gain;
    if (on && (!this.data || this.ids.join() !== V.selected.join())) await this.load();
  },
  at(n) {
    // coefficients of the filmed motion at live frame n (zeros when off or out of date)
    const c = new Float32Array(2 * MAX_MODES);
    if (!this.on || !this.data || this.ids.join() !== V.selected.join()) return c;
    const p = Math.floor((n * control.timeScale() * V.info.fps) / control.fps()) % this.frames, k = this.ids.length;
    for (let i = 0; i < k; i++) { c[2 * i] = this.gain * this.data[2 * (p * k + i)]; c[2 * i + 1] = this.gain * this.data[2 * (p * k + i) + 1]; }
    return c;
  },
  add(c, n) {
    if (!this.on) return c;
    const f = this.at(n);
    for (let i = 0; i < c.length; i++) c[i] += f[i];
    return c;
  },
};

const control = {
  sim: null, frame: 0, t0: 0, sources: [], events: [], recording: false, take: null, playing: null,
  active: null, pointer: null, shown: null,
  fps() { return V.info.fps <= 60 ? V.info.fps : 60; },
  timeScale() { return +(10 ** +$("timescale").value).toPrecision(3); },
  dampScale() { return +$("damping").value; },
  strength() { return +$("strength").value; },
  rebuild() {
    // a new simulation (new modes, damping or time scale): from rest
    const recs = V.selected.map((id) => V.modes.get(id).rec);
    this.sim = new Simulation(recs, this.fps(), this.timeScale(), this.dampScale());
    this.frame = 0; this.t0 = performance.now(); this.sources = []; this.events = []; this.active = null;
    this.shown = this.sim.coefficients();
  },
  toImage(e) {
    const r = poke.canvas.getBoundingClientRect();
    return [((e.clientX - r.left) / r.width) * V.W - 0.5, ((e.clientY - r.top) / r.height) * V.H - 0.5];
  },
  clamp(p) { return [Math.min(Math.max(p[0], 0), V.W - 1), Math.min(Math.max(p[1], 0), V.H - 1)]; },
  down(e) {
    if (this.playing || !V.selected.length) return;
    poke.canvas.setPointerCapture(e.pointerId);
    const p = this.clamp(this.toImage(e)).map((v) => +v.toFixed(2));
    this.pointer = { start: p, now: p, shift: e.shiftKey, down: performance.now(), pull: null };
    this.events.push({ t: this.now(), type: "down", x: p[0], y: p[1], shift: e.shiftKey });
  },
  move(e) {
    if (!this.pointer) return;
    this.pointer.now = this.toImage(e);
    this.events.push({ t: this.now(), type: "move", x: this.pointer.now[0], y: this.pointer.now[1] });
  },
  up(e) {
    const P = this.pointer;
    if (!P) return;
    this.pointer = null;
    this.events.push({ t: this.now(), type: "up" });
    if (P.pull) { P.pull.release = this.frame; return; }
    const dir = $("click-dir").value.split(",").map(Number);
    // a click: a kick of strength x 200 px/s at the next frame
    this.sources.push({ kind: "impulse", point: P.start, at: this.frame, direction: dir, strength: +(200 * this.strength()).toFixed(3) });
  },
  now() { return (performance.now() - this.t0) / 1000; },
  pointerFrame(n) {
    // the held pull's value at frame n, from where the pointer is now
    const P = this.pointer;
    if (!P) return;
    const v = [P.now[0] - P.start[0], P.now[1] - P.start[1]], len = Math.hypot(v[0], v[1]);
    if (!P.pull) {
      if (len < DRAG_THRESHOLD) return;
      P.pull = { kind: "pull", point: P.start, at: n, release: null, maximize: P.shift ? "velocity" : "displacement", direction: {}, strength: {} };
      this.sources.push(P.pull);
    }
    const last = P.pull.direction[n - 1] || [0, 1];
    const dir = len > 0 ? [+(v[0] / len).toFixed(5), +(v[1] / len).toFixed(5)] : last;
    let amount = len * this.strength();
    if (P.pull.maximize === "velocity") amount *= Math.min(...this.sim.omega); // px of swing of the lowest mode
    P.pull.direction[n] = dir;
    P.pull.strength[n] = +amount.toFixed(4);
  },
  advance(n, sources) {
    applySources(this.sim, sources, n);
    const c = this.sim.coefficients();
    this.sim.step();
    return c;
  },
  tick() {
    // live: as many steps as real time asks for, at the shot's frame rate
    if (this.playing) return;
    const due = Math.floor(this.now() * this.fps());
    let steps = 0;
    while (this.frame <= due && steps++ < 240) {
      this.pointerFrame(this.frame);
      this.shown = filmed.add(this.advance(this.frame, this.sources), this.frame);
      this.frame++;
    }
    if (steps >= 240) this.t0 = performance.now() - (this.frame / this.fps()) * 1000; // fell behind: resync
  },
  record() {
    const b = $("record");
    if (!this.recording) {
      const go = () => { this.rebuild(); this.recording = true; b.textContent = "■ Stop"; b.classList.add("on"); $("take-info").textContent = "recording from rest"; };
      if (V.dirty) saveModes().then((saved) => saved && go(), (e) => status(e.message, true)); else go();
      return;
    }
    this.recording = false;
    b.textContent = "● Record"; b.classList.remove("on");
    this.take = this.makeTake(this.frame);
    $("play").disabled = $("save-take").disabled = false;
    $("take-info").textContent = `take: ${this.take.frames} frames, ${this.take.sources.length} interaction(s)`;
  },
  makeTake(frames) {
    return {
      sources: JSON.parse(JSON.stringify(this.sources)).map((s) => (s.kind === "pull" && s.release !== null && s.release >= frames ? { ...s, release: null } : s)),
      events: this.events, frames, fps: this.fps(), timeScale: this.timeScale(),
      dampings: this.dampScale() === 1 ? null : this.sim.dampings,
    };
  },
  play(take = this.take) {
    // real-time playback of a take from rest (the same states as the render)
    this.rebuild();
    this.playing = { take, n: 0, t0: performance.now() };
  },
  playTick() {
    const P = this.playing;
    if (!P) return;
    const due = Math.min(Math.floor(((performance.now() - P.t0) / 1000) * this.fps()), P.take.frames - 1);
    while (P.n <= due) { this.shown = filmed.add(this.advance(P.n, P.take.sources), P.n); P.n++; }
    if (P.n >= P.take.frames) this.playing = null;
  },
  framesOf(take) {
    // the coefficients of every frame of a take (for tests and offline checks)
    this.rebuild();
    const out = [];
    for (let n = 0; n < take.frames; n++) out.push(this.advance(n, take.sources));
    return out;
  },
};

function drawArrows() {
  const c = $("arrows"), g = c.getContext("2d");
  g.clearRect(0, 0, c.width, c.height);
  let P = control.pointer;
  if (control.playing) {  // a take's pulls while they hold: from the point, by the keyed amount
    const n = control.playing.n - 1;
    const s = control.playing.take.sources.find((s) => s.kind === "pull" && s.direction[n] !== undefined && s.at <= n && (s.release === null || n < s.release));
    if (!s) return;
    const d = s.direction[n], k = s.maximize === "velocity" ? 0.1 : 1;
    P = { start: s.point, now: [s.point[0] + d[0] * s.strength[n] * k, s.point[1] + d[1] * s.strength[n] * k], shift: s.maximize === "velocity" };
  }
  if (!P) return;
  const [x0, y0] = P.start, [x1, y1] = P.now;
  g.strokeStyle = P.shift ? "#60d0ff" : "#f0a030"; g.fillStyle = g.strokeStyle; g.lineWidth = 2.5;
  g.beginPath(); g.arc(x0, y0, 4, 0, 2 * Math.PI); g.fill();
  if (Math.hypot(x1 - x0, y1 - y0) < DRAG_THRESHOLD) return;
  const a = Math.atan2(y1 - y0, x1 - x0);
  g.beginPath(); g.moveTo(x0, y0); g.lineTo(x1, y1); g.stroke();
  g.beginPath(); g.moveTo(x1, y1); g.lineTo(x1 - 10 * Math.cos(a - 0.4), y1 - 10 * Math.sin(a - 0.4)); g.lineTo(x1 - 10 * Math.cos(a + 0.4), y1 - 10 * Math.sin(a + 0.4)); g.fill();
}

function loop() {
  if (control.playing) control.playTick(); else control.tick();
  poke.draw(control.shown);
  drawArrows();
  const now = performance.now();
  if (now - poke.fpsT0 > 1000) {
    poke.fps = (poke.frames * 1000) / (now - poke.fpsT0);
    poke.frames = 0; poke.fpsT0 = now;
    $("renderer").textContent = `${poke.fps.toFixed(0)} frames/s · ${V.W}x${V.H} · ${V.selected.length} modes · ${poke.renderer}`;
  }
  requestAnimationFrame(loop);
}

// ---------------------------------------------------------------------------------------------
// start

async function start() {
  // a long clip's analysis runs after the page is served: show its progress until the session is ready
  for (;;) {
    try { V.info = await getJSON("/api/session"); break; } catch (e) {
      if (!(e.body && e.body.progress)) throw e;
      status(e.message);
      await new Promise((r) => setTimeout(r, 500));
    }
  }
  V.spectrum = await getJSON("/api/spectrum");
  V.W = V.info.width; V.H = V.info.height;
  CONTACT_RADIUS = V.info.contactRadius;
  $("source").textContent = `${V.info.source} · ${V.info.kind} · ${V.info.fps} fps${V.info.frames ? ` · ${V.info.frames} frames` : ""}`;
  if (!V.info.spectrum) $("spectrum-help").textContent = "a mode file: its modes only (open the plate or a shot for the spectrum)";
  const blob = await (await fetch("/api/rest.png")).blob();
  V.restBitmap = await createImageBitmap(blob, { colorSpaceConversion: "none", premultiplyAlpha: "none" });
  $("shape-rest").src = URL.createObjectURL(blob);
  const supBitmap = await createImageBitmap(await (await fetch("/api/support.png")).blob(), { colorSpaceConversion: "none" });
  const sc = new OffscreenCanvas(V.W, V.H), sg = sc.getContext("2d");
  sg.drawImage(supBitmap, 0, 0);
  const sd = sg.getImageData(0, 0, V.W, V.H).data;
  V.support = new Uint8Array(V.W * V.H);
  for (let i = 0; i < V.support.length; i++) V.support[i] = sd[4 * i] > 127 ? 1 : 0;
  $("shape").width = V.W; $("shape").height = V.H;
  for (const rec of V.info.modes) await mode(rec.id, rec);
  V.selected = V.info.modes.map((m) => m.id);
  V.preview = V.selected.length ? V.selected[0] : null;
  spec.canvas = $("spectrum");
  specEvents();
  try { poke.init(); } catch (e) { $("renderer").textContent = `WebGL: ${e.message}`; }
  if (!poke.ok) control.rebuild();
  V.dirty = V.info.kind === "plate" || V.info.kind === "shot";
  $("saved").textContent = V.dirty ? "not saved yet" : `from ${V.info.modesPath}`;
  drawSpectrum(); renderTable();
  if (V.preview !== null) drawShape(V.preview);
  const c = poke.canvas;
  c.addEventListener("pointerdown", (e) => control.down(e));
  c.addEventListener("pointermove", (e) => control.move(e));
  c.addEventListener("pointerup", (e) => control.up(e));
  c.addEventListener("pointercancel", (e) => control.up(e));
  $("save").addEventListener("click", () => saveModes().catch((e) => status(e.message, true)));
  $("record").addEventListener("click", () => control.record());
  $("play").addEventListener("click", () => control.play());
  $("reset").addEventListener("click", () => { control.playing = null; control.rebuild(); });
  $("save-take").addEventListener("click", async () => {
    try {
      const res = await postJSON("/api/take", control.take);
      $("take-info").textContent = `wrote ${res.relative}: vfxmodal render ${res.path}`;
    } catch (e) { status(e.message, true); }
  });
  $("filmed").disabled = $("filmed-gain").disabled = !V.info.spectrum;  // a mode file has no filmed motion
  const setFilmed = () => filmed.set($("filmed").checked, $("filmed-gain").value).catch((e) => status(e.message, true));
  $("filmed").addEventListener("change", setFilmed);
  $("filmed-gain").addEventListener("input", setFilmed);
  for (const id of ["strength", "damping", "timescale"]) {
    $(id).addEventListener("input", () => {
      $(`${id}-v`).textContent = id === "timescale" ? control.timeScale() : (+$(id).value).toFixed(2);
      if (id !== "strength") control.rebuild();
    });
  }
  document.addEventListener("keydown", (e) => {
    if (e.target.tagName === "INPUT" || V.preview === null) return;
    if (e.key === "a") addMode(V.preview);
    if (e.key === "Delete" || e.key === "Backspace") removeMode(V.preview);
  });
  const top = Math.max(0, ...V.selected.map((id) => V.modes.get(id).rec.frequency));
  if (top * control.timeScale() > control.fps() / 2) { // slow motion until nothing strobes
    $("timescale").value = Math.log10((0.8 * control.fps()) / 2 / top).toFixed(2);
    $("timescale-v").textContent = control.timeScale();
    control.rebuild();
  }
  status("ready");
  window.vfx.ready = true;
  requestAnimationFrame(loop);
}

// the page's own API, for scripts and tests
window.vfx = {
  ready: false, V, poke, control, filmed, stepMatrix, pulledState, shapeImage, showFrequency, saveModes, addMode, removeMode, contact,
  contactRadius: () => CONTACT_RADIUS,
  async loadTake(path) { return getJSON(`/api/take?path=${encodeURIComponent(path)}`); },
  async saveTake(take) { return postJSON("/api/take", take); },
  renderFrames(take, frames) {
    // pixels of the given frames of a take, rendered as the page renders them
    control.playing = { take, n: take.frames, t0: 0 };  // hold the live loop
    const coefs = control.framesOf(take), out = {};
    for (const n of frames) {
      const px = poke.pixels(coefs[n]);
      let bin = "";
      for (let i = 0; i < px.length; i += 8192) bin += String.fromCharCode.apply(null, px.subarray(i, i + 8192));
      out[n] = btoa(bin);
    }
    control.playing = null; control.rebuild();
    return out;
  },
};

start().catch((e) => { status(e.message, true); console.error(e); });
