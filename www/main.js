// Page glue only: events in, frames out. All state and geometry live in the wasm module.
import init, { Designer } from './pkg/glidewright_web.js';

const canvas = document.getElementById('view');
const picker = document.getElementById('shape');
const status = document.getElementById('status');
const measures = document.getElementById('measures');

function fail(message) {
  status.textContent = message;
  status.classList.add('error');
}

function showMeasures(designer) {
  const m = JSON.parse(designer.measures_json());
  const rows = [
    ['Length', `${m.length.toFixed(3)} m`],
    ['Span', `${m.span.toFixed(3)} m`],
    ['Height', `${m.height.toFixed(3)} m`],
    ['Volume', `${(1000 * m.volume).toFixed(2)} L`],
    ['Wetted area', `${m.wetted_area.toFixed(3)} m²`],
    ['Frontal area', `${m.frontal_area.toFixed(4)} m²`],
  ];
  measures.replaceChildren(...rows.flatMap(([k, v]) => {
    const dt = document.createElement('dt'); dt.textContent = k;
    const dd = document.createElement('dd'); dd.textContent = v;
    return [dt, dd];
  }));
}

async function main() {
  await init();
  const fit = () => {
    const dpr = window.devicePixelRatio || 1;
    canvas.width = Math.max(1, Math.round(canvas.clientWidth * dpr));
    canvas.height = Math.max(1, Math.round(canvas.clientHeight * dpr));
  };
  fit();
  const designer = new Designer(canvas);
  let dirty = true;
  const frame = () => {
    if (dirty) { designer.render(); dirty = false; window.glidewrightFrames = (window.glidewrightFrames || 0) + 1; }
    requestAnimationFrame(frame);
  };

  for (const name of designer.shape_names()) {
    const o = document.createElement('option');
    o.value = name; o.textContent = name.replaceAll('_', ' ');
    picker.append(o);
  }
  picker.value = designer.selected();
  picker.disabled = false;
  picker.addEventListener('change', () => {
    try { designer.select_shape(picker.value); showMeasures(designer); status.textContent = picker.value.replaceAll('_', ' '); }
    catch (e) { fail(String(e)); }
    dirty = true;
  });

  new ResizeObserver(() => { fit(); designer.resize(canvas.width, canvas.height); dirty = true; }).observe(canvas);
  let drag = null;
  canvas.addEventListener('pointerdown', (e) => { drag = { x: e.clientX, y: e.clientY, pan: e.button !== 0 || e.shiftKey }; canvas.setPointerCapture(e.pointerId); });
  canvas.addEventListener('pointermove', (e) => {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    if (drag.pan) designer.pan(dx, dy); else designer.orbit(dx, dy);
    drag.x = e.clientX; drag.y = e.clientY; dirty = true;
  });
  canvas.addEventListener('pointerup', () => { drag = null; });
  canvas.addEventListener('contextmenu', (e) => e.preventDefault());
  canvas.addEventListener('wheel', (e) => { e.preventDefault(); designer.zoom(-e.deltaY); dirty = true; }, { passive: false });
  canvas.addEventListener('keydown', (e) => {
    const step = 20;
    const keys = { ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, -step], ArrowDown: [0, step] };
    if (keys[e.key]) { designer.orbit(...keys[e.key]); }
    else if (e.key === '+' || e.key === '=') { designer.zoom(100); }
    else if (e.key === '-') { designer.zoom(-100); }
    else return;
    e.preventDefault(); dirty = true;
  });

  showMeasures(designer);
  status.textContent = designer.selected().replaceAll('_', ' ');
  window.glidewright = designer;
  requestAnimationFrame(frame);
  window.glidewrightReady = true;
}

main().catch((e) => { console.error(e); fail(`Could not start the designer: ${e}`); });
