// Benchmark (not a test): surrogate inference in headless Chromium, both wasm builds, each model
// given (default: models/) with the span fold on and off, every variant timed in interleaved
// rounds in one page (best of ROUNDS), so a busy machine's swings reach all of them alike.
// Run with nothing else on the machine (the CFD paused):
//   node tests/browser/bench-surrogate.js [MODEL_DIR ...]
import { spawn } from 'node:child_process';
import { cpSync, mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, dirname, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';
import { waitForServer, launchChromium } from './harness.js';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const dirs = process.argv.slice(2).length ? process.argv.slice(2) : [join(root, 'models')];
const ROUNDS = 7;
// The models side by side under one served folder: m0/, m1/, ...
const served = mkdtempSync(join(tmpdir(), 'glidewright-bench-'));
dirs.forEach((d, i) => {
  for (const f of ['surrogate.json', 'surrogate.safetensors']) cpSync(join(resolve(d), f), join(served, `m${i}`, f));
});
const port = 20000 + Math.floor(Math.random() * 1000);
const url = `http://127.0.0.1:${port}/`;
const bin = process.env.GLIDEWRIGHT_BIN || join(root, 'target', 'release', 'glidewright');
const server = spawn(bin, ['serve', '--dir', join(root, 'www'), '--models', served, '--port', String(port)], { stdio: 'ignore' });
const browser = await launchChromium(chromium);
try {
  await waitForServer(url);
  const page = await browser.newPage();
  await page.goto(`${url}simd.js`);
  const rows = await page.evaluate(async ({ models, rounds }) => {
    const { wasmUrl } = await import('/simd.js');
    const variants = [];
    for (const build of ['simd128', 'relaxed']) {
      const wasm = await import(`/pkg/glidewright_web.js?build=${build}`);
      await wasm.default({ module_or_path: wasmUrl(build) });
      for (let m = 0; m < models; m++) {
        const [json, weights] = await Promise.all([fetch(`/models/m${m}/surrogate.json`).then((r) => r.text()), fetch(`/models/m${m}/surrogate.safetensors`).then((r) => r.arrayBuffer())]);
        for (const fold of [false, true]) {
          const model = new wasm.Model(json, new Uint8Array(weights));
          model.set_span_fold(fold);
          variants.push({ build, model: m, fold, run: model, best: { 1: 0, 64: 0 } });
        }
      }
      // The hull features alone, the share of them in a model that takes them.
      variants.push({ build, model: -1, fold: false, run: { run_batches: wasm.bench_hull_features }, best: { 1: 0, 64: 0 } });
    }
    const speed = (v, batch, repeats) => {
      const t0 = performance.now();
      v.run.run_batches(batch, repeats);
      return batch * repeats / ((performance.now() - t0) / 1000);
    };
    for (const v of variants) { speed(v, 1, 500); speed(v, 64, 40); } // tier the code up first
    for (let round = 0; round < rounds; round++) {
      for (const v of variants) {
        v.best[1] = Math.max(v.best[1], speed(v, 1, 2000));
        v.best[64] = Math.max(v.best[64], speed(v, 64, 160));
      }
    }
    return variants.map(({ build, model, fold, best }) => ({ build, model, fold, batch1: best[1], batch64: best[64] }));
  }, { models: dirs.length, rounds: ROUNDS });
  console.log(`evaluations per second in wasm, best of ${ROUNDS} interleaved rounds (the base shapes, in the span):`);
  for (const r of rows) {
    const what = r.model < 0 ? 'the hull features alone' : `${dirs[r.model]}  fold ${r.fold ? 'on ' : 'off'}`;
    console.log(`${r.build.padEnd(8)} ${what}  batch 1 ${r.batch1.toFixed(0).padStart(7)}  batch 64 ${r.batch64.toFixed(0).padStart(7)}`);
  }
} finally {
  await browser.close();
  server.kill();
  rmSync(served, { recursive: true, force: true });
}
