// Canvas 2D plotting shared by the designer's glide plots (main.js) and the glider link's live
// plots (serial.js).

/** A 2D canvas sized to its box in device pixels, cleared: its context and CSS size. */
export function canvas2d(c) {
  const dpr = window.devicePixelRatio || 1;
  const w = c.clientWidth, h = c.clientHeight;
  c.width = Math.round(w * dpr); c.height = Math.round(h * dpr);
  const ctx = c.getContext('2d');
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, w, h);
  return { ctx, w, h };
}

/**
 * One framed line plot of ys against xs in box [x0, y0, w, h], the first `upto + 1` points
 * drawn (all by default); with `equalScale`, a unit is as long across as up (the wider range
 * fills its axis, the other is centred). Returns the data-to-pixel maps and the data units per
 * pixel on each axis, or null when there is no line yet.
 */
export function plotPanel(ctx, [x0, y0, w, h], xs, ys, { title, xlabel, ylabel, invertY = false, upto = xs.length - 1, equalScale = false, font = 12 }) {
  // `font`: the labels' size in px; the margins grow with it.
  const k = font / 12;
  const pad = { l: 46 * k, r: 10 * k, t: 18 * k, b: 30 * k };
  ctx.strokeStyle = '#35506a'; ctx.lineWidth = 1;
  ctx.strokeRect(x0 + pad.l, y0 + pad.t, w - pad.l - pad.r, h - pad.t - pad.b);
  ctx.fillStyle = '#c9d6e2'; ctx.font = `${font}px system-ui, sans-serif`;
  ctx.fillText(title, x0 + pad.l, y0 + 13 * k);
  if (xs.length < 2) return null;
  let [xmin, xmax, ymin, ymax] = [Math.min(...xs), Math.max(...xs), Math.min(...ys), Math.max(...ys)];
  if (xmax - xmin < 1e-9) xmax = xmin + 1;
  if (ymax - ymin < 1e-9) { ymin -= 0.5; ymax += 0.5; }
  const [pw, ph] = [w - pad.l - pad.r, h - pad.t - pad.b];
  if (equalScale) {
    const perPixel = Math.max((xmax - xmin) / pw, (ymax - ymin) / ph);
    const grow = (lo, hi, pixels) => { const c = (lo + hi) / 2, half = perPixel * pixels / 2; return [c - half, c + half]; };
    [xmin, xmax] = grow(xmin, xmax, pw);
    [ymin, ymax] = grow(ymin, ymax, ph);
  }
  const px = (x) => x0 + pad.l + (x - xmin) / (xmax - xmin) * (w - pad.l - pad.r);
  const py = (y) => {
    const f = (y - ymin) / (ymax - ymin);
    return y0 + pad.t + (invertY ? f : 1 - f) * (h - pad.t - pad.b);
  };
  // Ticks at round steps (1, 2 or 5 times a power of ten), four or so to an axis.
  const ticks = (lo, hi) => {
    const raw = (hi - lo) / 4, p = 10 ** Math.floor(Math.log10(raw));
    const step = [1, 2, 5, 10].map((m) => m * p).find((s) => s >= raw);
    const out = [];
    for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-9 * step; v += step) out.push(Math.abs(v) < 1e-9 * step ? 0 : v);
    return { values: out, digits: Math.max(0, -Math.floor(Math.log10(step))) };
  };
  ctx.strokeStyle = '#35506a'; ctx.fillStyle = '#8fa5b8'; ctx.font = `${Math.round(10 * k)}px system-ui, sans-serif`;
  const xt = ticks(xmin, xmax), yt = ticks(ymin, ymax);
  for (const v of xt.values) {
    const x = px(v);
    ctx.beginPath(); ctx.moveTo(x, y0 + h - pad.b); ctx.lineTo(x, y0 + h - pad.b + 4 * k); ctx.stroke();
    ctx.fillText(v.toFixed(xt.digits), x - 6 * k, y0 + h - pad.b + 13 * k);
  }
  for (const v of yt.values) {
    const y = py(v);
    ctx.beginPath(); ctx.moveTo(x0 + pad.l - 4 * k, y); ctx.lineTo(x0 + pad.l, y); ctx.stroke();
    ctx.fillText(v.toFixed(yt.digits), x0 + 4, y + 3 * k);
  }
  ctx.fillStyle = '#c9d6e2'; ctx.font = `${font}px system-ui, sans-serif`;
  ctx.fillText(`${xlabel}`, x0 + w - pad.r - ctx.measureText(xlabel).width, y0 + h - 2);
  ctx.fillText(ylabel, x0 + pad.l + 4 * k, y0 + pad.t + 12 * k);
  ctx.strokeStyle = '#f0aa28'; ctx.lineWidth = 2; ctx.beginPath();
  for (let i = 0; i <= upto; i++) { if (i) ctx.lineTo(px(xs[i]), py(ys[i])); else ctx.moveTo(px(xs[i]), py(ys[i])); }
  ctx.stroke();
  return { px, py, unitsPerPixel: [(xmax - xmin) / pw, (ymax - ymin) / ph] };
}
