// Benchmark (not a test): Print parts in the page on the 9-degree optimum (models/optima.json),
// opened by its share link, by the worker's own clock (the parts made, module load excluded),
// over ROUNDS clicks in headless Chromium; the last round's exploded view is saved to
// target/screenshots/print-parts-optimum-9.png (the README's picture). Run with nothing else on
// the machine (the CFD paused): node tests/browser/bench-print.js [ROUNDS]
import { spawn } from 'node:child_process';
import { mkdirSync, readFileSync } from 'node:fs';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';
import { waitForServer, launchChromium } from './harness.js';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const rounds = Number(process.argv[2] || 2);
const port = 20000 + Math.floor(Math.random() * 1000);
const url = `http://127.0.0.1:${port}/`;
const bin = process.env.GLIDEWRIGHT_BIN || join(root, 'target', 'release', 'glidewright');
const server = spawn(bin, ['serve', '--dir', join(root, 'www'), '--models', join(root, 'models'), '--port', String(port)], { stdio: 'ignore' });
const browser = await launchChromium(chromium);
try {
  await waitForServer(url);
  const page = await browser.newPage({ viewport: { width: 1280, height: 720 }, acceptDownloads: true });
  const ready = () => page.waitForFunction(() => window.glidewrightModelReady === true && window.glidewrightFrames > 0, null, { timeout: 90000 });
  await page.goto(url);
  await ready();
  const optimum = JSON.parse(readFileSync(join(root, 'models', 'optima.json'), 'utf8')).optima.find((o) => o.aoa_deg === 9);
  const fragment = await page.evaluate((p) => { window.glidewright.set_params(p, ''); return window.glidewright.share_fragment(); }, optimum.params);
  await page.goto(`${url}#${fragment}`);
  await page.reload();
  await ready();
  for (let round = 0; round < rounds; round++) {
    await page.evaluate(() => { window.glidewrightLastPrint = undefined; });
    await page.getByTestId('print-parts').click();
    await page.waitForFunction(() => window.glidewrightLastPrint !== undefined || /^No parts/.test(document.querySelector('[data-testid=print-status]').textContent), null, { timeout: 600000 });
    const made = await page.evaluate(() => window.glidewrightLastPrint);
    if (!made) throw new Error(await page.getByTestId('print-status').innerText());
    console.log(`round ${round + 1}: ${made.parts} parts, a ${(made.bytes / 1e6).toFixed(1)} MB zip, made in ${(made.ms / 1000).toFixed(1)} s (target 5 s)`);
  }
  // Closer in, for the picture.
  const box = await page.locator('#view').boundingBox();
  await page.mouse.click(box.x + box.width / 2, box.y + box.height / 2);
  for (let i = 0; i < 6; i++) { await page.mouse.wheel(0, -120); await page.waitForTimeout(50); }
  await page.waitForTimeout(500);
  mkdirSync(join(root, 'target', 'screenshots'), { recursive: true });
  await page.locator('#view').screenshot({ path: join(root, 'target', 'screenshots', 'print-parts-optimum-9.png') });
} finally {
  await browser.close();
  server.kill();
}
