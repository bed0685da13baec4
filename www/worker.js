// The optimiser's Web Worker: its own wasm instance runs CMA-ES a generation at a time and
// posts each one, so the page never freezes. Cancel = the page terminates this worker.
import init, { OptimizeJob } from './pkg/glidewright_web.js';
import { wasmUrl } from './simd.js';

const ready = init({ module_or_path: wasmUrl() });

self.onmessage = async ({ data }) => {
  await ready;
  try {
    const t0 = performance.now();
    const job = new OptimizeJob(data.json, data.weights, data.aoa, BigInt(data.seed), data.withTube);
    for (;;) {
      const g = job.step();
      if (g === undefined) break;
      self.postMessage({ type: 'generation', generation: g });
    }
    const result = job.finish();
    self.postMessage({ type: 'done', result, ms: performance.now() - t0 });
  } catch (e) {
    self.postMessage({ type: 'error', message: String(e) });
  }
};
