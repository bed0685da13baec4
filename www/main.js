// Page glue only: events in, frames and plots out. State, geometry, the surrogate and the
// glide dynamics live in the wasm module; this file draws what it returns.
import init, { Designer, aoa_min as aoaMin, aoa_max as aoaMax } from './pkg/glidewright_web.js';
import { canvas2d, plotPanel } from './plot.js';
import { wasmBuild, wasmUrl } from './simd.js';

const $ = (id) => document.getElementById(id);
const canvas = $('view');
const picker = $('shape');
const status = $('status');
const banner = $('error-banner');
const aoaInput = $('aoa');
const aoaRange = $('aoa-range');
const netWeight = $('net-weight');
const glideCanvas = $('glide');

function showError(message) {
  banner.textContent = message;
  banner.hidden = !message;
}

function fail(message) {
  status.textContent = message;
  status.classList.add('error');
  showError(message);
}

function fillList(dl, rows) {
  dl.replaceChildren(...rows.flatMap(([k, v]) => {
    const dt = document.createElement('dt'); dt.textContent = k;
    const dd = document.createElement('dd'); dd.textContent = v;
    return [dt, dd];
  }));
}

function showMeasures(m) {
  fillList($('measures'), [
    ['Length', `${m.length.toFixed(3)} m`],
    ['Span', `${m.span.toFixed(3)} m`],
    ['Height', `${m.height.toFixed(3)} m`],
    ['Volume', `${(1000 * m.volume).toFixed(2)} L`],
    ['Wetted area', `${m.wetted_area.toFixed(3)} m²`],
    ['Frontal area', `${m.frontal_area.toFixed(4)} m²`],
  ]);
}

// `v` is the design's `PredictionSnapshot` (crates/web/src/app.rs): one call, one prediction.
function showPrediction(v) {
  const validity = $('validity');
  validity.hidden = !v.invalid;
  validity.textContent = v.invalid ? `${v.invalid}. It is drawn in red: Undo, or drag the handle back.` : '';
  const p = v.prediction;
  if (!p) {
    for (const id of ['ld', 'cd', 'cl', 'cm']) $(id).textContent = '–';
    $('references').textContent = '';
    $('ld-std').textContent = '';
    $('confidence').textContent = v.prediction_error
      ? `The model cannot predict for this design: ${v.prediction_error}.`
      : v.stl
        ? `${v.stl} is an STL, not a design: it has no design vector to predict from. Pick a base shape or open a design file.`
        : 'No surrogate model is loaded: predictions are off.';
    return;
  }
  // Coefficients mean nothing without what they are relative to (a Cl of 2.7 on a small area).
  $('references').textContent = `Coefficients on the reference area ${v.reference_area.toFixed(4)} m² (the hull's volume to the power 2/3, as in the CFD rows); the moment about the centre of its bounding box, nose up positive.`;
  $('ld').textContent = p.ld.toFixed(2);
  $('ld-std').textContent = `± ${p.ld_std.toFixed(2)}`;
  $('cd').textContent = p.cd.toFixed(4);
  $('cl').textContent = p.cl.toFixed(4);
  $('cm').textContent = p.cm.toFixed(4);
  const c = $('confidence');
  c.textContent = !p.in_range
    ? `Outside what the model covers (a valid hull at ${aoaMin()} to ${aoaMax()} degrees): these numbers are an extrapolation.`
    : p.confident
      ? 'The five networks of the ensemble agree here.'
      : 'The ensemble disagrees here: its L/D may be off by more than a tenth; trust CFD over it.';
  c.classList.toggle('warn', !p.confident || !p.in_range);
}

// How far the ensemble's warning can be trusted: the model's own calibration, in its figures.
function describeFlag(designer) {
  const f = designer.has_model() ? designer.flag_calibration() : null;
  const pc = (x) => `${Math.round(100 * x)} %`;
  $('flag-calibration').textContent = !designer.has_model()
    ? ''
    : f
      ? `How the warning is set: it shows where the networks' spread of L/D, times ${f.spread_scale}, is more than a tenth of L/D; the factor was chosen on ${f.chosen_on_rows} OpenFOAM rows of shapes held out in cross-validation. On ${f.lockbox_rows} rows of shapes this model never saw (its lockbox), ${pc(f.lockbox_precision)} of the predictions it warns about are more than a tenth off OpenFOAM's L/D, and it warns about ${pc(f.lockbox_recall)} of those that are; it shows on ${pc(f.base_flagged)} of the base shapes' rows, which the model trained on (${pc(f.base_far_off)} of them are more than a tenth off).`
      : 'This model was trained without cross-validation, so its warning is the unscaled spread, not calibrated.';
}

// --- The efficiency curve: L/D against AoA, the optima and the design on show ---------------

let optima = []; // the loop's CFD-verified optima (models/optima.json), each with `now`: its prediction by the loaded model
// This model's optima without the hardware tube, found in a worker once the curve is in view:
// { aoa_deg, params, ld, confident }. The verified optima all hold the tube.
let freeOptima = [];
let freeOptimaState = 'not started'; // 'running', 'done' or the error
let curveDots = []; // where the points were drawn, for clicks: { x, y, point }
let curveFocus = -1; // the point picked with the keyboard
// The curve's points, in order: the verified optima (tube inside), then the tube-free ones.
const curvePoints = () => [
  ...optima.map((o) => ({ free: false, aoa_deg: o.aoa_deg, ld: o.now.ld, confident: o.now.confident, o })),
  ...freeOptima.map((o) => ({ free: true, aoa_deg: o.aoa_deg, ld: o.ld, confident: o.confident, o })),
];

async function loadOptima(designer) {
  try {
    const r = await fetch('models/optima.json');
    if (!r.ok) throw new Error(`HTTP ${r.status}`);
    const doc = await r.json();
    const now = designer.predict_designs(doc.optima.map((o) => ({ params: o.params, aoa_deg: o.aoa_deg })));
    optima = doc.optima.map((o, i) => ({ ...o, now: now[i] }));
  } catch (e) {
    optima = [];
    $('curve-status').textContent = `No optimal designs to plot (models/optima.json: ${e.message}).`;
  }
}

// The angles of the tube-free family: the verified optima's, for the tube's cost there, and a
// few beyond them for the curve's shape.
const freeAngles = () => [...new Set([0, ...optima.map((o) => o.aoa_deg), 2, 12, 15])].sort((a, b) => a - b);

// Runs the optimiser without the tube at each of freeAngles() in a worker of its own, one
// angle after another, redrawing the curve as each lands.
function findFreeOptima(designer) {
  if (freeOptimaState !== 'not started' || !model) return;
  freeOptimaState = 'running';
  const angles = freeAngles();
  const note = $('curve-free');
  const worker = new Worker(new URL(`worker.js${location.search}`, import.meta.url), { type: 'module' });
  const ask = () => {
    note.textContent = `Finding this model's optima without the tube: ${freeOptima.length} of ${angles.length} angles…`;
    worker.postMessage({ json: model.json, weights: model.weights, aoa: angles[freeOptima.length], seed: 1, withTube: false });
  };
  const fail = (message) => { worker.terminate(); freeOptimaState = message; note.textContent = `The optima without the tube could not be found: ${message}`; };
  worker.onmessage = ({ data }) => {
    if (data.type === 'error') return fail(data.message);
    if (data.type !== 'done') return;
    const r = data.result;
    freeOptima.push({ aoa_deg: r.aoa_deg, params: r.params, ld: r.prediction.ld, confident: r.confident });
    drawCurve(designer);
    if (freeOptima.length < angles.length) return ask();
    worker.terminate();
    freeOptimaState = 'done';
    note.textContent = tubeCostNote();
  };
  worker.onerror = (e) => fail(e.message || 'the worker did not load');
  ask();
}

// What the tube costs, by this model, at each angle that has a verified optimum.
function tubeCostNote() {
  const costs = optima.map((o) => {
    const f = freeOptima.find((p) => p.aoa_deg === o.aoa_deg);
    return f ? `${o.aoa_deg}°: ${f.ld.toFixed(2)} without, ${o.now.ld.toFixed(2)} with` : null;
  }).filter(Boolean);
  return `Rings: this model's optima without the hardware tube (not checked in OpenFOAM). L/D by this model, the best without the tube against the verified optimum that holds it: ${costs.join('; ')}.`;
}

// What OpenFOAM said of an optimum, where the file has it: fully turbulent k-omega SST, and
// where the transition study ran the design at its angle, the transition model beside it (at
// the glider's Reynolds number a transitional flow can differ by tens of percent: docs/cfd.md,
// "Transition study").
const cfdNote = (o) => {
  if (!Number.isFinite(o.cfd_ld)) return '';
  const sst = `, ${o.cfd_ld.toFixed(2)} in OpenFOAM (refine round ${o.round}) with fully turbulent k-omega SST`;
  const t = o.transitional;
  if (!t || !Number.isFinite(t.ld)) return `${sst}; a transitional boundary layer can change that by tens of percent (not run for this design yet)`;
  const change = Math.round(100 * (t.ld - o.cfd_ld) / Math.abs(o.cfd_ld));
  return `${sst}, ${t.ld.toFixed(2)} with a transitional boundary layer (the k-omega SST-LM transition model on a wall-resolved mesh, ${change > 0 ? '+' : ''}${change} %${t.converged ? '' : ', not settled'})`;
};
// A curve point in words.
const pointNote = (p) => (p.free
  ? `this model's optimum without the tube for ${p.aoa_deg}°: L/D ${p.ld.toFixed(2)} (not checked in OpenFOAM)`
  : `the verified optimum for ${p.aoa_deg}° (tube inside): L/D ${p.ld.toFixed(2)} by this model${cfdNote(p.o)}`);

function drawCurve(designer) {
  const c = $('curve');
  const { ctx, w, h } = canvas2d(c);
  curveDots = [];
  if (!designer.has_model()) return;
  const [lo, hi] = [aoaMin(), aoaMax()];
  const mine = designer.stl_on_show() ? [] : designer.curve(lo, hi, 1);
  const points = curvePoints();
  const values = [...mine.map((p) => p.ld), ...points.map((p) => p.ld)].filter(Number.isFinite);
  // Extrapolating members can send L/D far off: the axis stops at +-60 and dots beyond sit on its edge.
  const ymax = Math.min(60, Math.max(5, ...values.map(Math.abs)) * 1.1);
  // The axis title sits above the top tick's label, clear of it.
  const pad = { l: 44, r: 12, t: 30, b: 28 };
  const px = (a) => pad.l + (a - lo) / (hi - lo) * (w - pad.l - pad.r);
  const py = (ld) => pad.t + (1 - (Math.max(-ymax, Math.min(ymax, ld)) + ymax) / (2 * ymax)) * (h - pad.t - pad.b);
  ctx.strokeStyle = '#35506a'; ctx.lineWidth = 1; ctx.fillStyle = '#c9d6e2'; ctx.font = '12px system-ui, sans-serif';
  ctx.strokeRect(pad.l, pad.t, w - pad.l - pad.r, h - pad.t - pad.b);
  for (const a of [lo, lo / 2, 0, hi / 2, hi]) { ctx.fillText(`${a}°`, px(a) - 10, h - 10); }
  for (const v of [-ymax, 0, ymax]) { ctx.fillText(v.toFixed(0), 4, py(v) + 4); }
  ctx.beginPath(); ctx.moveTo(pad.l, py(0)); ctx.lineTo(w - pad.r, py(0)); ctx.stroke();
  ctx.fillText('L/D', 4, 12);
  // The design on show: a line over all angles, and a dot at its AoA.
  ctx.strokeStyle = '#f0aa28'; ctx.lineWidth = 2; ctx.beginPath();
  mine.forEach((p, i) => (i ? ctx.lineTo(px(p.aoa_deg), py(p.ld)) : ctx.moveTo(px(p.aoa_deg), py(p.ld))));
  ctx.stroke();
  const at = mine.find((p) => Math.abs(p.aoa_deg - designer.aoa()) < 0.5);
  ctx.setLineDash([4, 4]); ctx.strokeStyle = '#8fb3d0'; ctx.lineWidth = 1;
  ctx.beginPath(); ctx.moveTo(px(designer.aoa()), pad.t); ctx.lineTo(px(designer.aoa()), h - pad.b); ctx.stroke();
  ctx.setLineDash([]);
  if (at) { ctx.fillStyle = '#f0aa28'; ctx.beginPath(); ctx.arc(px(designer.aoa()), py(designer.prediction()?.ld ?? at.ld), 5, 0, 2 * Math.PI); ctx.fill(); }
  // The optima: a dot per verified one, a ring per tube-free one.
  points.forEach((p, i) => {
    const [x, y] = [px(p.aoa_deg), py(p.ld)];
    curveDots.push({ x, y, point: p });
    const colour = p.confident ? '#5ec8ff' : '#2f7fb0';
    ctx.beginPath(); ctx.arc(x, y, 5, 0, 2 * Math.PI);
    if (p.free) { ctx.strokeStyle = p.confident ? '#9be58a' : '#4f8a45'; ctx.lineWidth = 2; ctx.stroke(); }
    else { ctx.fillStyle = colour; ctx.fill(); }
    if (i === curveFocus) { ctx.strokeStyle = '#ffffff'; ctx.lineWidth = 2; ctx.beginPath(); ctx.arc(x, y, 8, 0, 2 * Math.PI); ctx.stroke(); }
  });
  ctx.fillStyle = '#c9d6e2';
  ctx.fillText('— design on show   ● verified optimum, tube inside   ○ optimum without the tube (darker: the ensemble disagrees)', pad.l + 8, pad.t + 14);
  window.glidewrightCurveDots = curveDots.map(({ x, y, point }) => ({ x, y, free: point.free, aoa_deg: point.aoa_deg, ld: point.ld }));
}

// --- The gallery: each base shape's planform (top) and side view, drawn from the wasm's outlines

function drawSilhouette(c, o) {
  const dpr = window.devicePixelRatio || 1;
  const [w, h] = [88, 52];
  c.width = w * dpr; c.height = h * dpr;
  const ctx = c.getContext('2d');
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  const n = o.half_span.length;
  const x = (k) => 4 + k / (n - 1) * (w - 8);
  const s = (w - 8) * 0.5; // outlines are over the length; planforms wider than long are clipped
  const outline = (cy, upper, lower) => {
    ctx.beginPath();
    for (let k = 0; k < n; k++) ctx.lineTo(x(k), cy - Math.min(12, upper[k] * s));
    for (let k = n - 1; k >= 0; k--) ctx.lineTo(x(k), cy - Math.max(-12, lower[k] * s));
    ctx.closePath(); ctx.fill();
  };
  ctx.fillStyle = '#f0aa28';
  outline(14, o.half_span, o.half_span.map((v) => -v));
  ctx.fillStyle = '#8fb3d0';
  outline(39, o.top, o.bottom);
}

// --- The glide plots -----------------------------------------------------------------------

let glide = null;
let glideFailure = ''; // why the last glide could not be flown
let glideStart = 0;

function drawGlide() {
  const { ctx, w, h } = canvas2d(glideCanvas);
  if (!glide) return false;
  const n = glide.t.length;
  // The whole run replays in 6 s of wall time.
  const upto = Math.min(n - 1, Math.floor((performance.now() - glideStart) / 6000 * (n - 1)));
  const narrow = w < 640;
  const left = narrow ? [0, 0, w, h / 2] : [0, 0, w / 2, h];
  const rightTop = narrow ? [0, h / 2, w / 2, h / 2] : [w / 2, 0, w / 2, h / 2];
  const rightBottom = narrow ? [w / 2, h / 2, w / 2, h / 2] : [w / 2, h / 2, w / 2, h / 2];
  // Drawn to scale (a metre across is a metre down), so the glide angle is the one on screen.
  const font = document.body.classList.contains('classroom') ? 28 : 12;
  const traj = plotPanel(ctx, left, glide.x, glide.depth, { title: 'Trajectory (depth down, to scale)', xlabel: 'x (m)', ylabel: 'm deep', invertY: true, upto, equalScale: true, font });
  window.glidewrightTrajectoryScale = traj?.unitsPerPixel;
  plotPanel(ctx, rightTop, glide.t, glide.depth, { title: 'Depth', xlabel: 't (s)', ylabel: 'm', invertY: true, upto, font });
  plotPanel(ctx, rightBottom, glide.t, glide.pitch_deg, { title: 'Pitch', xlabel: 't (s)', ylabel: 'deg', upto, font });
  // The glider itself: a short stroke at its pitch, at its place on the trajectory.
  const [gx, gy] = [traj.px(glide.x[upto]), traj.py(glide.depth[upto])];
  const a = glide.pitch_deg[upto] * Math.PI / 180;
  ctx.strokeStyle = '#ffffff'; ctx.lineWidth = 4; ctx.beginPath();
  ctx.moveTo(gx - 12 * Math.cos(a), gy + 12 * Math.sin(a)); ctx.lineTo(gx + 12 * Math.cos(a), gy - 12 * Math.sin(a));
  ctx.stroke();
  return upto < n - 1;
}

// --- Classroom mode: the steady glide's forces, drawn and said in plain words -------------------

// An arrow from (x, y) by (dx, dy), its label `px` high beyond its tip and at least `clear` px
// from (x, y) (clear of the hull drawn there).
function arrow(ctx, x, y, dx, dy, colour, label, px = 16, clear = 0) {
  const len = Math.hypot(dx, dy);
  if (len < 1) return;
  ctx.strokeStyle = ctx.fillStyle = colour; ctx.lineWidth = 4;
  ctx.beginPath(); ctx.moveTo(x, y); ctx.lineTo(x + dx, y + dy); ctx.stroke();
  const [ux, uy] = [dx / len, dy / len];
  ctx.beginPath();
  ctx.moveTo(x + dx, y + dy);
  ctx.lineTo(x + dx - 14 * ux + 7 * uy, y + dy - 14 * uy - 7 * ux);
  ctx.lineTo(x + dx - 14 * ux - 7 * uy, y + dy - 14 * uy + 7 * ux);
  ctx.fill();
  ctx.font = `${px}px system-ui, sans-serif`;
  const at = Math.max(len, clear) + 0.5 * px;
  const tx = x + ux * at, ty = y + uy * at;
  // Left of the point when the arrow points left, so the text runs away from the hull.
  ctx.fillText(label, ux < -0.3 ? tx - ctx.measureText(label).width : tx + 4, ty + 0.35 * px);
}

// Says in the force diagram's place why there is none, in plain words.
function noDiagram(c, captions, why) {
  const { ctx, w, h } = canvas2d(c);
  ctx.fillStyle = '#c9d6e2'; ctx.font = '20px system-ui, sans-serif';
  ctx.fillText('No steady glide to draw', 16, h / 2);
  captions.replaceChildren(Object.assign(document.createElement('li'), { textContent: why }));
  window.glidewrightForces = null;
}

function drawForces(designer) {
  const c = $('forces');
  const captions = $('captions');
  const p = designer.prediction();
  if (!p) { noDiagram(c, captions, 'The design on show has no prediction (an STL, or no model): pick a base shape or open a design.'); return; }
  if (!glide) { noDiagram(c, captions, `No steady glide at this angle and net weight: ${glideFailure || 'the trim has no solution'}.`); return; }
  // The balance is the dynamics crate's (`Trim::forces`); this only draws and words it.
  const t = glide.trim, f = glide.forces;
  const sink = f.sinks ? 1 : -1;
  if (f.tail_first) {
    noDiagram(c, captions, f.sinks
      ? `A glider heavier than the water sinks, and at ${t.aoa_deg}° it would do so tail first. Sinking glides take a positive angle of attack: try ${Math.abs(t.aoa_deg)}°.`
      : `A glider lighter than the water rises, and at ${t.aoa_deg}° it would do so tail first. Rising glides take a negative angle of attack: try ${-Math.abs(t.aoa_deg)}°.`);
    return;
  }
  const { ctx, w, h } = canvas2d(c);
  // On a projector the labels are 28 px.
  const px = document.body.classList.contains('classroom') ? 28 : 16;
  const k = Math.min(px / 16, (h - 40) / 320); // the drawing grows with its labels, within the canvas
  const path = t.glide_angle_deg * Math.PI / 180; // below zero: descending
  const pitch = t.pitch_deg * Math.PI / 180;
  const [cx, cy] = [w / 2, h / 2];
  // The hull, pitched; screen y grows downward, so angles flip sign.
  ctx.save(); ctx.translate(cx, cy); ctx.rotate(-pitch);
  ctx.fillStyle = 'rgba(240, 170, 40, 0.45)'; ctx.beginPath(); ctx.ellipse(0, 0, 70 * k, 14 * k, 0, 0, 2 * Math.PI); ctx.fill();
  ctx.restore();
  // The path it glides along, and the glide angle from the horizontal.
  ctx.setLineDash([6, 6]); ctx.strokeStyle = '#8fb3d0'; ctx.lineWidth = 2;
  const L = 200 * k;
  ctx.beginPath(); ctx.moveTo(cx - L * Math.cos(path), cy + L * Math.sin(path)); ctx.lineTo(cx + L * Math.cos(path), cy - L * Math.sin(path)); ctx.stroke();
  ctx.beginPath(); ctx.moveTo(cx, cy); ctx.lineTo(cx + L, cy); ctx.stroke();
  ctx.setLineDash([]);
  ctx.beginPath(); ctx.arc(cx, cy, 120 * k, 0, -path, path > 0); ctx.stroke();
  const theta = f.glide_angle_deg;
  const side = f.descends ? 'below' : 'above';
  ctx.fillStyle = '#8fb3d0'; ctx.font = `${px}px system-ui, sans-serif`;
  // At the middle of its arc, between the horizontal and the path, clear of both lines.
  const mid = path / 2, r = 120 * k + 0.6 * px;
  ctx.fillText(`θ = ${theta.toFixed(1)}°`, cx + r * Math.cos(mid), cy - r * Math.sin(mid) + 0.35 * px);
  // Forces in newtons, scaled so the net weight is 110 px. Lift is normal to the path, drag
  // against it, net weight straight down (up when lighter); in the steady glide they cancel.
  const weight = f.net_weight_n, lift = f.lift_n, drag = f.drag_n;
  const scale = 110 * k / weight;
  const [vx, vy] = [Math.cos(path), -Math.sin(path)]; // along the motion, screen axes
  // Lift is the motion turned a right angle upward when sinking (downward when rising).
  // The hull drawn is 70 k px long each way: labels start beyond it.
  arrow(ctx, cx, cy, sink * vy * lift * scale, -sink * vx * lift * scale, '#7ee081', `lift ${lift.toFixed(2)} N`, px, 40 * k);
  arrow(ctx, cx, cy, -vx * drag * scale, -vy * drag * scale, '#ff8a80', `drag ${drag.toFixed(2)} N`, px, 90 * k);
  arrow(ctx, cx, cy, 0, sink * weight * scale, '#c9a0ff', `${sink > 0 ? 'extra weight' : 'extra buoyancy'} ${weight.toFixed(2)} N`, px, 40 * k);
  window.glidewrightForces = { lift, drag, weight, theta, side, px };
  const ld = f.lift_over_drag;
  const km = glide.steady.energy_per_km_j;
  const lines = [
    `The glider is ${(1000 * Math.abs(t.net_weight)).toFixed(0)} g ${sink > 0 ? 'heavier' : 'lighter'} than the water it pushes aside: that difference (purple) is the only thing that drives it. It has no propeller.`,
    'Lift (green) pushes at right angles to the way it moves; drag (red) pushes straight against it. In a steady glide the three arrows cancel out.',
    `It glides ${theta.toFixed(1)}° ${side} the horizontal. How steep is drag divided by lift: here ${f.drag_over_lift.toFixed(3)}, so it travels ${ld.toFixed(1)} m forward for every metre it ${sink > 0 ? 'sinks' : 'rises'}. A hull with more lift for its drag glides flatter and goes farther on each dive.`,
    `At the bottom of each dive it pumps water out to become lighter and rise again. That costs energy: about ${km.toFixed(0)} J for every kilometre it travels here, less for a hull that glides flatter.`,
  ];
  captions.replaceChildren(...lines.map((l) => { const li = document.createElement('li'); li.textContent = l; return li; }));
}

function animateGlide() {
  if (drawGlide()) requestAnimationFrame(animateGlide);
}

function updateGlide(designer) {
  const summary = $('glide-summary');
  if (!designer.has_model()) { glide = null; summary.textContent = ''; drawGlide(); return; }
  try {
    glide = designer.glide(Number(netWeight.value), 300);
    const s = glide.steady, t = glide.trim;
    // One shifter, two scales: the model's (from the centre of the stroke) and the glider's own
    // (mm from the aft end stop, what the serial panel sends), mapped by the sim crate.
    const glider = ` (${glide.glider.shifter_mm.toFixed(1)} mm on the glider's 0–160 mm scale)`;
    summary.textContent = `Trim: shifter ${(1000 * t.shifter).toFixed(1)} mm ${t.shifter < 0 ? 'aft of' : 'forward of'} the stroke's centre${glider}, net weight ${t.net_weight.toFixed(3)} kg. `
      + `After 300 s: glide ${s.glide_angle_deg.toFixed(1)}° at ${s.speed.toFixed(3)} m/s, AoA ${s.aoa_deg.toFixed(1)}°, `
      + `${s.energy_per_km_j.toFixed(0)} J per km${s.settled ? '' : ' (still settling)'}.`;
    summary.classList.toggle('warn', Math.abs(s.aoa_deg - t.aoa_deg) > 0.5);
    if (Math.abs(s.aoa_deg - t.aoa_deg) > 0.5) summary.textContent += ' This trim is not stable: the glider left it.';
    if (!$('classroom-panel').hidden) drawForces(designer);
  } catch (e) {
    glide = null;
    glideFailure = String(e);
    summary.textContent = `No steady glide at this angle: ${e}`;
    summary.classList.add('warn');
    // The diagram of the glide before would stand for this one.
    if (!$('classroom-panel').hidden) drawForces(designer);
  }
  glideStart = performance.now();
  requestAnimationFrame(animateGlide);
}

let model = null; // { json, weights } as fetched, handed to the optimiser's worker

async function loadModel(designer) {
  try {
    const [json, weights] = await Promise.all([
      fetch('models/surrogate.json').then((r) => { if (!r.ok) throw new Error(`models/surrogate.json: HTTP ${r.status}`); return r.text(); }),
      fetch('models/surrogate.safetensors').then((r) => { if (!r.ok) throw new Error(`models/surrogate.safetensors: HTTP ${r.status}`); return r.arrayBuffer(); }),
    ]);
    designer.load_model(json, new Uint8Array(weights));
    model = { json, weights: new Uint8Array(weights) };
  } catch (e) {
    showError(`The surrogate model could not be loaded (${e}); the viewer works without it.`);
  }
}

async function main() {
  // Where the first frame's time goes (the browser test prints these marks).
  performance.mark('glidewright-start');
  await init({ module_or_path: wasmUrl() });
  performance.mark('glidewright-wasm');
  window.glidewrightWasmBuild = wasmBuild();
  // The angles the model covers, from the one place that knows them.
  for (const input of [aoaInput, aoaRange]) { input.min = aoaMin(); input.max = aoaMax(); }
  const fit = () => {
    const dpr = window.devicePixelRatio || 1;
    canvas.width = Math.max(1, Math.round(canvas.clientWidth * dpr));
    canvas.height = Math.max(1, Math.round(canvas.clientHeight * dpr));
  };
  fit();
  const designer = new Designer(canvas);
  performance.mark('glidewright-designer');
  let dirty = true;
  // A handle drag moves the hull once per frame, to the pointer's latest position: the frame's
  // work (deform, prediction, draw calls) is timed for the drag-frame benchmark.
  let dragTo = null;
  // The optimiser's latest generation, drawn at the next frame: the worker posts generations
  // faster than a slow machine can upload a hull to the GPU, and a backlog of uploads would
  // freeze the page until it is worked off.
  let previewParams = null;
  const drawPreview = () => {
    if (!previewParams) return false;
    try { designer.preview_params(previewParams); } catch (e) { showError(String(e)); }
    previewParams = null;
    return true;
  };
  window.glidewrightDragFrames = [];
  const frame = () => {
    if (dragTo) {
      const t0 = performance.now();
      try { designer.drag_to(...dragTo); } catch (e) { showError(String(e)); }
      dragTo = null;
      showPrediction(designer.prediction_snapshot());
      designer.render();
      const times = window.glidewrightDragFrames;
      times.push(performance.now() - t0);
      if (times.length > 1000) times.shift();
      dirty = false; window.glidewrightFrames = (window.glidewrightFrames || 0) + 1;
    } else if (drawPreview() || dirty) {
      designer.render(); dirty = false;
      if (!window.glidewrightFrames) performance.mark('glidewright-first-frame');
      window.glidewrightFrames = (window.glidewrightFrames || 0) + 1;
    }
    requestAnimationFrame(frame);
  };
  let glideTimer = 0;
  const shareLink = $('share-link');
  // Where links point: this page, or the public address it was told (a page on localhost
  // copies links that work elsewhere). Kept in this browser.
  const publicAddress = $('public-address');
  try { publicAddress.value = localStorage.getItem('glidewright-public-address') ?? ''; } catch { /* not kept */ }
  const shareAddress = (fragment) => {
    const base = publicAddress.value.trim();
    if (!base) return null;
    try { const u = new URL(base); u.hash = fragment; return u.href; } catch { return null; }
  };
  publicAddress.addEventListener('change', () => {
    const ok = !publicAddress.value.trim() || shareAddress('x') !== null;
    showError(ok ? '' : `"${publicAddress.value}" is not an address (https://...): links keep this page's.`);
    try { localStorage.setItem('glidewright-public-address', ok ? publicAddress.value.trim() : ''); } catch { /* not kept */ }
    designChanged();
  });
  let optimiserSpoke = false; // the next designChanged follows the optimiser's own message
  // A link that could not be opened keeps its address until the design changes, so its
  // recipient can see (and send back) what arrived.
  let keepAddress = false;
  // The parts view's controls, shown while print parts replace the hull (a declaration, so
  // designChanged, which drops them with a changed design, can call it from the start).
  function showingParts(on) {
    $('parts-back').hidden = !on;
    $('explode-row').hidden = !on;
    $('flow-legend').hidden = on; // no flow arrows among the parts
  }
  const designChanged = () => {
    const snap = designer.snapshot();
    showPrediction(snap.predicted);
    showMeasures(snap.measures);
    const fragment = snap.share_fragment;
    const address = `${location.origin}${location.pathname}${location.search}#${fragment}`;
    if (keepAddress) keepAddress = false; else history.replaceState(null, '', address);
    shareLink.value = shareAddress(fragment) ?? address;
    aoaInput.value = aoaRange.value = snap.aoa_deg;
    // Every label reads the one answer to "what is on show".
    const show = snap.show;
    picker.value = show.base ?? '';
    status.textContent = show.label;
    morph.disabled = !show.base;
    morph.title = show.base ? '' : 'Pick a base shape to morph from';
    if (show.origin.kind === 'morph') { morphTo.value = show.origin.to; morph.value = show.origin.t; } else morph.value = 0;
    $('undo').disabled = !show.can_undo;
    $('tube-status').textContent = show.holds_tube
      ? 'The tube fits inside the design on show.'
      : 'The tube does not fit inside the design on show (drawn red): a glider built from it needs a fuller hull.';
    $('tube-status').classList.toggle('warn', !show.holds_tube);
    // Downloads named after what is on show and its angle, so two of them do not collide.
    const slug = show.label.toLowerCase().replace(/[^a-z0-9]+/g, '-').replace(/^-|-$/g, '').slice(0, 48) || 'design';
    $('download-stl').download = `glidewright-${slug}-${snap.aoa_deg}deg.stl`;
    $('download-design').download = `glidewright-${slug}-${snap.aoa_deg}deg.json`;
    // A changed design takes its parts off the view (the designer drops them).
    if (designer.part_count() === 0 && !$('parts-back').hidden) showingParts(false);
    // The optimiser's last word stands until the design changes for another reason.
    if (optimiserSpoke) optimiserSpoke = false;
    else { optimizeStatus.textContent = ''; resultButton.hidden = true; lastResult = null; }
    drawCurve(designer);
    for (const b of gallery.children) b.setAttribute('aria-pressed', String(b.dataset.shape === picker.value));
    dirty = true;
    clearTimeout(glideTimer);
    glideTimer = setTimeout(() => updateGlide(designer), 150);
  };

  // Opens a share link's fragment, framed. A damaged one says what was wrong and what is shown
  // (`otherwise`), and its address stays as it came.
  const openLink = (fragment, otherwise) => {
    try { designer.open_link(fragment); designer.reframe(); showError(''); }
    catch (e) { showError(`${e} ${otherwise}; the address above is the link as it came.`); keepAddress = true; }
  };
  // The first steps stay up until one is taken (once per browser).
  const firstSteps = $('first-steps');
  const stepTaken = () => {
    firstSteps.hidden = true;
    try { localStorage.setItem('glidewright-first-steps', 'taken'); } catch { /* storage off: it shows again next time */ }
  };
  try { firstSteps.hidden = localStorage.getItem('glidewright-first-steps') === 'taken'; } catch { /* shown */ }

  for (const name of designer.shape_names()) {
    const o = document.createElement('option');
    o.value = name; o.textContent = name.replaceAll('_', ' ');
    picker.append(o);
  }
  const gallery = $('gallery');
  for (const o of designer.silhouettes(32)) {
    const b = document.createElement('button');
    b.type = 'button'; b.dataset.shape = o.name; b.title = o.name.replaceAll('_', ' ');
    const c = document.createElement('canvas');
    c.setAttribute('aria-hidden', 'true');
    const label = document.createElement('span');
    label.textContent = o.name.replaceAll('_', ' ');
    b.append(c, label);
    gallery.append(b);
    drawSilhouette(c, o);
    b.addEventListener('click', () => { picker.value = o.name; picker.dispatchEvent(new Event('change')); });
  }
  picker.disabled = false;
  const morphTo = $('morph-to'), morph = $('morph');
  for (const name of designer.shape_names()) {
    const o = document.createElement('option');
    o.value = name; o.textContent = name.replaceAll('_', ' ');
    morphTo.append(o);
  }
  morphTo.value = designer.shape_names()[1];
  const applyMorph = () => {
    if (!picker.value) return; // a shared or optimised design: pick a base shape first
    try { designer.morph(picker.value, morphTo.value, Number(morph.value)); showError(''); }
    catch (e) { showError(String(e)); }
    designChanged();
  };
  morph.addEventListener('input', () => { stepTaken(); applyMorph(); });
  morphTo.addEventListener('change', applyMorph);
  picker.addEventListener('change', () => {
    stepTaken();
    try { designer.select_shape(picker.value); } catch (e) { fail(String(e)); }
    dirty = true;
    designChanged();
  });

  const setAoa = (value, from) => {
    try {
      // An empty box is no angle, not 0.
      designer.set_aoa(String(value).trim() === '' ? NaN : Number(value));
      showError('');
    } catch (e) {
      showError(`${e}; it stays at ${designer.aoa()}°.`);
      aoaInput.value = aoaRange.value = designer.aoa();
      return;
    }
    if (from !== aoaInput) aoaInput.value = value;
    if (from !== aoaRange) aoaRange.value = value;
    designChanged();
  };
  aoaInput.addEventListener('change', () => setAoa(aoaInput.value, aoaInput));
  aoaRange.addEventListener('input', () => setAoa(aoaRange.value, aoaRange));
  netWeight.addEventListener('change', () => updateGlide(designer));
  $('replay').addEventListener('click', () => { glideStart = performance.now(); requestAnimationFrame(animateGlide); });

  // --- Optimise in a Web Worker ------------------------------------------------------------
  const optimizeButton = $('optimize'), cancelButton = $('cancel'), optimizeStatus = $('optimize-status');
  const resultButton = $('show-result');
  let worker = null;
  let lastResult = null; // an optimum worse than the design on show, kept back
  resultButton.addEventListener('click', () => {
    if (!lastResult) return;
    try { designer.set_optimised(lastResult.weights); designer.reframe(); } catch (e) { showError(String(e)); }
    resultButton.hidden = true; lastResult = null;
    designChanged();
  });
  // A generation not drawn yet goes with its worker; the designs it previewed become one undo step.
  const stopWorker = () => {
    worker?.terminate(); worker = null; previewParams = null;
    designer.end_preview();
    optimizeButton.disabled = !model; cancelButton.hidden = true;
  };
  const failRun = (message) => { showError(message); optimizeStatus.textContent = 'failed'; stopWorker(); };
  optimizeButton.addEventListener('click', () => {
    if (!model || worker) return;
    stepTaken();
    // The address's query goes along, so the worker loads the page's wasm build.
    worker = new Worker(new URL(`worker.js${location.search}`, import.meta.url), { type: 'module' });
    optimizeButton.disabled = true; cancelButton.hidden = false;
    optimizeStatus.textContent = `optimising at ${designer.aoa()}°…`;
    resultButton.hidden = true;
    const startLd = designer.prediction()?.ld;
    const withTube = $('with-tube').checked;
    const startHoldsTube = designer.on_show().holds_tube;
    const startParams = JSON.stringify(designer.params());
    worker.onmessage = ({ data }) => {
      if (data.type === 'generation') {
        const g = data.generation;
        if (g.best_params.length) previewParams = g.best_params;
        optimizeStatus.textContent = `run ${g.run + 1}, generation ${g.generation}: best cautious L/D ${g.best_ld.toFixed(3)} after ${g.evals} evaluations`;
      } else if (data.type === 'done') {
        const r = data.result;
        const took = `${r.evals} evaluations, ${(data.ms / 1000).toFixed(2)} s`;
        window.glidewrightLastOptimisation = { ms: data.ms, ld: r.prediction.ld, start: startLd, evals: r.evals, kept: false };
        // Below zero AoA a rising glide's L/D is negative: the better design is the more negative.
        const sign = designer.aoa() < 0 ? -1 : 1;
        if (Number.isFinite(startLd) && sign * r.prediction.ld < sign * startLd) {
          // Never silently worse: keep the design on show, and say what the constraint cost.
          // Back to the design before the run's previews (one undo step), if any were drawn.
          previewParams = null;
          designer.end_preview();
          if (JSON.stringify(designer.params()) !== startParams) designer.undo();
          optimiserSpoke = true;
          designChanged();
          const why = withTube && !startHoldsTube
            ? ` The design on show cannot hold the tube; keeping the tube inside costs ${Math.abs(startLd - r.prediction.ld).toFixed(2)} of L/D here (untick "Optimise around the hardware tube" to optimise without it).`
            : '';
          optimizeStatus.textContent = `The best design found has L/D ${r.prediction.ld.toFixed(3)}, ${sign > 0 ? 'below' : 'above'} the ${startLd.toFixed(3)} of the design on show, which is kept.${why} (${took})`;
          resultButton.hidden = false;
          lastResult = r;
          window.glidewrightLastOptimisation.kept = true;
          stopWorker();
          return;
        }
        designer.set_optimised(r.weights);
        designer.reframe();
        optimiserSpoke = true;
        designChanged();
        // An STL on show had no prediction to start from.
        const from = Number.isFinite(startLd) ? ` (from ${startLd.toFixed(3)})` : '';
        optimizeStatus.textContent = `done: L/D ${r.prediction.ld.toFixed(3)}${from}${withTube ? ', the tube inside' : ', without the tube'} in ${took}`;
        stopWorker();
      } else {
        failRun(`The optimisation failed: ${data.message}`);
      }
    };
    // A worker that fails to load or crashes mid-run.
    worker.onerror = (e) => failRun(`The optimiser stopped: ${e.message}`);
    worker.postMessage({ json: model.json, weights: model.weights, aoa: designer.aoa(), seed: 1, withTube });
  });
  cancelButton.addEventListener('click', () => {
    // The best design so far is kept, drawn or not.
    drawPreview();
    stopWorker();
    optimiserSpoke = true;
    designChanged();
    optimizeStatus.textContent = 'cancelled: the best design so far is kept (Undo goes back)';
  });
  $('undo').addEventListener('click', () => { if (designer.undo()) designChanged(); });
  // The classroom view is in the address (?classroom), so a teacher can hand it out.
  const setClassroom = (on) => {
    $('classroom').checked = on;
    document.body.classList.toggle('classroom', on);
    $('classroom-panel').hidden = !on;
    const u = new URL(location.href);
    if (on) u.searchParams.set('classroom', ''); else u.searchParams.delete('classroom');
    history.replaceState(null, '', u.href.replace('classroom=&', 'classroom&').replace(/classroom=(#|$)/, 'classroom$1'));
    shareLink.value = shareAddress(designer.share_fragment()) ?? location.href;
    drawGlide();
    if (on) { drawForces(designer); document.querySelector('.glide').scrollIntoView(); }
  };
  $('classroom').addEventListener('change', (e) => setClassroom(e.target.checked));
  if (new URLSearchParams(location.search).has('classroom')) setClassroom(true);

  // --- Share and build -----------------------------------------------------------------------
  const download = (anchor, bytes, type) => {
    URL.revokeObjectURL(anchor.href);
    anchor.href = URL.createObjectURL(new Blob([bytes], { type }));
  };
  $('download-stl').addEventListener('click', (e) => download(e.currentTarget, designer.stl(), 'model/stl'));
  $('download-design').addEventListener('click', (e) => download(e.currentTarget, designer.design_file(), 'application/json'));
  // Print parts: the fab module in a worker of its own, fetched on the first click (the
  // designer's module does not carry Manifold). The parts replace the hull in the viewer,
  // exploded around the tube, and their zip downloads.
  let fabWorker = null;
  const printButton = $('print-parts');
  const printStatus = $('print-status');
  const explode = $('explode');
  printButton.addEventListener('click', () => {
    if (fabWorker) return;
    if (designer.stl_on_show()) {
      printStatus.textContent = 'Print parts works on a design, not on an opened STL: pick or open a design first.';
      return;
    }
    stepTaken();
    const params = designer.params();
    const fragment = designer.share_fragment();
    printButton.disabled = true;
    printStatus.textContent = 'Making the parts (the shell, its halves and segments, saddles, bosses, holes): from a few seconds for a slim hull to about 20 for a wide wing…';
    fabWorker = new Worker(new URL('fab-worker.js', import.meta.url), { type: 'module' });
    const finish = () => { fabWorker.terminate(); fabWorker = null; printButton.disabled = false; };
    fabWorker.onmessage = ({ data }) => {
      finish();
      if (data.type === 'error') { printStatus.textContent = `No parts: ${data.message}`; return; }
      if (designer.share_fragment() !== fragment) {
        printStatus.textContent = 'The design changed while its parts were made: press Print parts again for this one.';
        return;
      }
      designer.clear_parts();
      for (const p of data.parts) designer.add_part(p.positions, p.triangles, p.offset, p.top);
      const [from, to] = data.report.tube_axis;
      designer.set_parts_tube(new Float32Array(from), new Float32Array(to), data.report.options.tube.diameter);
      designer.set_explode(Number(explode.value));
      showingParts(true);
      const r = data.report;
      const link = $('download-parts');
      link.download = $('download-stl').download.replace(/\.stl$/, '-parts.zip');
      download(link, data.zip, 'application/zip');
      link.hidden = false;
      link.click();
      window.glidewrightLastPrint = { ms: data.ms, parts: r.parts.length, bytes: data.zip.byteLength };
      const holes = `${r.shell_holes[0]} flood and ${r.shell_holes[1]} vent holes`;
      printStatus.textContent = `${r.parts.length} parts, ${r.total_mass_g[0].toFixed(0)} g in PLA (${r.total_mass_g[1].toFixed(0)} g in PETG): `
        + `${r.saddles.length} saddles, ${r.screws[0]} screws ${r.screws[1]}, ${r.dowels} dowels, ${holes}; made in ${(data.ms / 1000).toFixed(1)} s. `
        + 'The zip holds an STL per part (mm, as it lies on the bed), parts.json and the assembly order.';
      dirty = true;
    };
    fabWorker.onerror = (e) => { finish(); printStatus.textContent = `The parts module stopped: ${e.message || 'it did not load'}`; };
    // The form's options over the module's defaults (the worker merges them).
    const number = (id) => Number($(id).value);
    const bed = number('print-bed');
    const options = { wall: number('print-wall'), bed: [bed, bed, bed], screw: $('print-screw').value };
    fabWorker.postMessage({ params, options, clearance: number('print-clearance') });
  });
  $('parts-back').addEventListener('click', () => { designer.clear_parts(); designer.reframe(); showingParts(false); dirty = true; });
  explode.addEventListener('input', () => { designer.set_explode(Number(explode.value)); dirty = true; });
  $('copy-link').addEventListener('click', async () => {
    try { await navigator.clipboard.writeText(shareLink.value); optimizeStatus.textContent = 'link copied'; }
    catch { shareLink.select(); optimizeStatus.textContent = 'select the link below and copy it'; }
  });
  window.addEventListener('hashchange', () => {
    if (location.hash.slice(1) === designer.share_fragment()) return;
    openLink(location.hash, 'The design on show stays');
    designChanged();
  });

  new ResizeObserver(() => { fit(); designer.resize(canvas.width, canvas.height); dirty = true; }).observe(canvas);
  new ResizeObserver(() => drawGlide()).observe(glideCanvas);
  // Pointer: on a cage handle, drag it (the hull follows); elsewhere, orbit (pan with the right
  // button or Shift). Positions go to the wasm in device pixels from the canvas's top left.
  let drag = null;
  const devicePoint = (e) => {
    const r = canvas.getBoundingClientRect();
    return [(e.clientX - r.left) * canvas.width / r.width, (e.clientY - r.top) * canvas.height / r.height];
  };
  const handleAt = (e) => designer.pick_handle(...devicePoint(e), 14 * canvas.width / canvas.getBoundingClientRect().width);
  canvas.addEventListener('pointerdown', (e) => {
    const handle = e.button === 0 && !e.shiftKey ? handleAt(e) : -1;
    if (handle >= 0) {
      designer.begin_drag(handle);
      drag = { handle };
      dirty = true;
    } else {
      drag = { x: e.clientX, y: e.clientY, pan: e.button !== 0 || e.shiftKey };
    }
    canvas.setPointerCapture(e.pointerId);
  });
  canvas.addEventListener('pointermove', (e) => {
    if (!drag) { canvas.style.cursor = handleAt(e) >= 0 ? 'grab' : ''; return; }
    if (drag.handle !== undefined) { dragTo = devicePoint(e); return; }
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    if (drag.pan) designer.pan(dx, dy); else designer.orbit(dx, dy);
    drag.x = e.clientX; drag.y = e.clientY; dirty = true;
  });
  const endDrag = () => {
    if (drag?.handle !== undefined) {
      stepTaken();
      if (dragTo) { try { designer.drag_to(...dragTo); } catch (err) { showError(String(err)); } dragTo = null; }
      designer.end_drag();
      designChanged();
    }
    drag = null;
  };
  canvas.addEventListener('pointerup', endDrag);
  canvas.addEventListener('pointercancel', endDrag);
  $('show-cage').addEventListener('change', (e) => { designer.set_show_cage(e.target.checked); dirty = true; });
  $('show-tube').addEventListener('change', (e) => { designer.set_show_tube(e.target.checked); dirty = true; });

  // --- Open a design file or an STL: the file picker, or a drop on the viewer -----------------
  const openFile = async (file) => {
    try {
      if (/\.stl$/i.test(file.name)) designer.view_stl(file.name, new Uint8Array(await file.arrayBuffer()));
      else designer.open_design_file(file.name, await file.text());
      showError('');
    } catch (e) {
      showError(String(e));
    }
    designChanged();
  };
  $('open-file').addEventListener('change', (e) => { if (e.target.files[0]) openFile(e.target.files[0]); e.target.value = ''; });
  canvas.addEventListener('dragover', (e) => { e.preventDefault(); e.dataTransfer.dropEffect = 'copy'; });
  canvas.addEventListener('drop', (e) => { e.preventDefault(); if (e.dataTransfer.files[0]) openFile(e.dataTransfer.files[0]); });

  // --- The efficiency curve: click an optimum (or pick it with the keyboard) to load it -------
  const curve = $('curve');
  const loadPoint = (i) => {
    const p = curvePoints()[i];
    if (!p) return;
    try {
      // A verified optimum is its design vector (the refine round's design file has no weights).
      designer.set_params(p.o.params, p.free ? `optimum without the tube for ${p.aoa_deg}°` : `optimum for ${p.aoa_deg}° (refine round ${p.o.round})`);
      designer.set_aoa(p.aoa_deg);
      showError('');
    } catch (e) { showError(String(e)); return; }
    curveFocus = i;
    designer.reframe();
    $('curve-status').textContent = `Loaded ${pointNote(p)}.`;
    designChanged();
  };
  curve.addEventListener('click', (e) => {
    const r = curve.getBoundingClientRect();
    const [x, y] = [e.clientX - r.left, e.clientY - r.top];
    let best = -1, bestD = 14;
    curveDots.forEach((d, i) => { const dist = Math.hypot(d.x - x, d.y - y); if (dist < bestD) { best = i; bestD = dist; } });
    if (best >= 0) loadPoint(best);
  });
  curve.addEventListener('keydown', (e) => {
    const points = curvePoints();
    if (!points.length) return;
    if (e.key === 'ArrowRight' || e.key === 'ArrowLeft') {
      curveFocus = Math.max(0, Math.min(points.length - 1, curveFocus + (e.key === 'ArrowRight' ? 1 : -1)));
      const p = points[curveFocus];
      $('curve-status').textContent = `${pointNote(p)}; Enter loads it.`.replace(/^./, (c) => c.toUpperCase());
      drawCurve(designer);
    } else if (e.key === 'Enter' && curveFocus >= 0) {
      loadPoint(curveFocus);
    } else return;
    e.preventDefault();
  });
  // The tube-free family costs a few seconds of a core: found once the curve comes into view.
  new IntersectionObserver((entries, observer) => {
    if (entries.some((e) => e.isIntersecting) && model) { observer.disconnect(); findFreeOptima(designer); }
  }).observe(curve);
  new ResizeObserver(() => drawCurve(designer)).observe(curve);
  canvas.addEventListener('contextmenu', (e) => e.preventDefault());
  // The wheel zooms only once the viewer is engaged (a click into it, until the pointer
  // leaves) or with Ctrl; otherwise it scrolls the page past the viewer as everywhere else.
  let viewerEngaged = false;
  canvas.addEventListener('pointerdown', () => { viewerEngaged = true; });
  canvas.addEventListener('pointerleave', () => { viewerEngaged = false; });
  canvas.addEventListener('wheel', (e) => {
    if (!viewerEngaged && !e.ctrlKey) return;
    e.preventDefault(); designer.zoom(-e.deltaY); dirty = true;
  }, { passive: false });
  canvas.addEventListener('keydown', (e) => {
    const step = 20;
    const keys = { ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, -step], ArrowDown: [0, step] };
    if (keys[e.key]) { designer.orbit(...keys[e.key]); }
    else if (e.key === '+' || e.key === '=') { designer.zoom(100); }
    else if (e.key === '-') { designer.zoom(-100); }
    else return;
    e.preventDefault(); dirty = true;
  });

  showMeasures(designer.measures());
  window.glidewright = designer;
  requestAnimationFrame(frame);
  // The legend describes arrows that exist from the first frame on.
  $('flow-legend').hidden = false;
  window.glidewrightReady = true;
  await loadModel(designer);
  if (designer.has_model()) await loadOptima(designer);
  describeFlag(designer);
  optimizeButton.disabled = !model;
  // A shared design: open it, or say why not and keep the default design.
  if (location.hash.length > 1) openLink(location.hash, 'The default design is shown instead');
  designChanged();
  window.glidewrightModelReady = designer.has_model();
  // Offline once loaded: a service worker keeps the page, the wasm and the model.
  if ('serviceWorker' in navigator) {
    navigator.serviceWorker.register('sw.js').catch((e) => console.warn(`offline use is off: ${e}`));
  }
  const { initSerialPanel } = await import('./serial.js');
  initSerialPanel(designer, await import('./pkg/glidewright_web.js'));
}

main().catch((e) => { console.error(e); fail(`Could not start the designer: ${e}`); });
