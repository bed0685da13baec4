// The Print parts worker: the fab module (crates/fab-web, a wasm module of its own, fetched on
// the first click only) makes the parts of one design and posts its zip, its parts.json and
// each part's mesh for the exploded view (typed arrays, transferred, not copied).
import init, { Print, default_options } from './pkg/glidewright_fab_web.js';

const ready = init({ module_or_path: new URL('./pkg/glidewright_fab_web_bg.wasm', import.meta.url) });

self.onmessage = async ({ data }) => {
  try {
    await ready;
    const t0 = performance.now();
    const defaults = default_options();
    const options = { ...defaults, ...(data.options ?? {}) };
    if (data.clearance !== undefined) options.tube = { ...defaults.tube, clearance: data.clearance };
    const print = new Print(data.params, options);
    const ms = performance.now() - t0;
    const parts = [];
    for (let i = 0; i < print.part_count(); i++) {
      parts.push({ positions: print.positions(i), triangles: print.triangles(i), offset: print.explode_offset(i), top: print.is_top(i) });
    }
    const zip = print.zip();
    const report = print.report();
    print.free();
    const buffers = [zip.buffer, ...parts.flatMap((p) => [p.positions.buffer, p.triangles.buffer])];
    self.postMessage({ type: 'done', zip, report, parts, ms }, buffers);
  } catch (e) {
    self.postMessage({ type: 'error', message: String(e?.message ?? e) });
  }
};
