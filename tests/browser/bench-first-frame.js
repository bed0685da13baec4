// Benchmark (not a test): the designer's first frame, by the page's own performance mark
// ('glidewright-first-frame', ms since navigation), over five fresh loads in headless Chromium,
// each in a new browser context (nothing cached). Run with nothing else on the machine:
//   node tests/browser/bench-first-frame.js [LOADS]
// GLIDEWRIGHT_WWW serves another page folder (an earlier commit's: scripts/first-frame-against).
import { spawn } from 'node:child_process';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';
import { waitForServer } from './harness.js';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const loads = Number(process.argv[2] || 5);
const port = 20000 + Math.floor(Math.random() * 1000);
const url = `http://127.0.0.1:${port}/`;
const bin = process.env.GLIDEWRIGHT_BIN || join(root, 'target', 'release', 'glidewright');
const www = process.env.GLIDEWRIGHT_WWW || join(root, 'www');
const server = spawn(bin, ['serve', '--dir', www, '--models', join(root, 'models'), '--port', String(port)], { stdio: 'ignore' });
try {
  await waitForServer(url);
  const browser = await chromium.launch({ executablePath: '/usr/bin/chromium', args: ['--headless', '--no-sandbox', '--disable-gpu', '--no-first-run'] });
  const runs = [];
  for (let i = 0; i < loads; i++) {
    const page = await browser.newPage({ viewport: { width: 1280, height: 720 } });
    await page.goto(url);
    await page.waitForFunction(() => performance.getEntriesByName('glidewright-first-frame').length > 0, null, { timeout: 60000 });
    runs.push(await page.evaluate(() => Object.fromEntries(performance.getEntriesByType('mark').map((m) => [m.name.replace('glidewright-', ''), m.startTime]))));
    await page.close();
  }
  await browser.close();
  const median = (key) => { const v = runs.map((r) => r[key]).sort((a, b) => a - b); return v[Math.floor(v.length / 2)]; };
  console.log(`first frame over ${loads} loads (ms since navigation): ${runs.map((r) => r['first-frame'].toFixed(0)).join(', ')}`);
  console.log(`median: main starts ${median('start').toFixed(0)}, wasm ready ${median('wasm').toFixed(0)}, designer ${median('designer').toFixed(0)}, first frame ${median('first-frame').toFixed(0)} (target 1500)`);
} finally {
  server.kill();
}
