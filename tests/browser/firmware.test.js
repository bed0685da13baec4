// The Web Serial panel against the glider's own firmware: the qemu board in the emulator
// (`scripts/firmware qemu`), its serial pty served on a WebSocket by `glidewright link bridge`,
// and the page's fake `navigator.serial` dialling that. The panel connects, reads every
// parameter from the firmware, and writes one, acknowledged by the firmware.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync, mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { spawn } from 'node:child_process';
import { createInterface } from 'node:readline';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';
import { waitForServer, fakeSerial, launchChromium, pageCollectingErrors } from './harness.js';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const bin = process.env.GLIDEWRIGHT_BIN || join(root, 'target', 'release', 'glidewright');
const elf = join(root, 'target', 'firmware', 'thumbv7em-none-eabihf', 'release', 'glidewright-qemu');
const port = 20000 + Math.floor(Math.random() * 1000);
const url = `http://127.0.0.1:${port}/`;
const state = mkdtempSync(join(tmpdir(), 'glidewright-qemu-browser-'));
let emulator, bridge, server, browser, page;
const consoleErrors = [];

/** Starts `command args`, resolving with the text after `prefix` on the first line that has it. */
function startPrinting(command, args, prefix, what) {
  const child = spawn(command, args, { stdio: ['ignore', 'pipe', 'inherit'] });
  const line = new Promise((resolve, reject) => {
    createInterface({ input: child.stdout }).on('line', (l) => { if (l.startsWith(prefix)) resolve(l.slice(prefix.length).trim()); });
    child.on('exit', (code) => reject(new Error(`${what} exited (${code}) before printing ${prefix}`)));
    setTimeout(() => reject(new Error(`${what} printed no ${prefix} in 20 s`)), 20000);
  });
  return [child, line];
}

before(async () => {
  assert.ok(existsSync(elf), `no qemu board at ${elf}: run scripts/firmware build`);
  let pty, wsUrl;
  [emulator, pty] = startPrinting(join(root, 'scripts', 'firmware'), ['qemu', '--state', state], 'pty: ', 'scripts/firmware qemu');
  pty = await pty;
  [bridge, wsUrl] = startPrinting(bin, ['link', '--port', pty, 'bridge', '--ws', '0'], 'ws: ', 'glidewright link bridge');
  wsUrl = await wsUrl;
  server = spawn(bin, ['serve', '--dir', join(root, 'www'), '--models', join(root, 'models'), '--port', String(port)], { stdio: 'inherit' });
  await waitForServer(url);
  browser = await launchChromium(chromium);
  page = await pageCollectingErrors(browser, { viewport: { width: 1280, height: 900 } }, consoleErrors);
  await page.addInitScript(fakeSerial, wsUrl);
});

after(async () => {
  await browser?.close();
  server?.kill();
  bridge?.kill();
  emulator?.kill();
  rmSync(state, { recursive: true, force: true });
});

const testid = (id) => page.getByTestId(id);
const text = (id) => testid(id).innerText();
const waitFor = (fn, arg, timeout = 15000) => page.waitForFunction(fn, arg, { timeout });

test('the panel connects to the emulated firmware and reads and writes its parameters', async () => {
  await page.goto(url);
  await waitFor(() => window.glidewrightSerialReady === true, null, 30000);
  await testid('serial-connect').click();
  await waitFor(() => /Connected to 0\.1\.0-qemu, protocol/.test(document.querySelector('[data-testid=serial-status]').textContent));
  assert.doesNotMatch(await text('serial-status'), /simulated/, 'the firmware does not say it is a simulator');
  await waitFor(() => document.querySelector('[data-testid=serial-params]').dataset.complete === 'true');
  assert.equal(await page.locator('[data-testid=serial-params] tbody tr').count(), 16);
  assert.equal(await text('param-value-shifter_mm'), '80');
  assert.equal(await text('param-value-link_timeout_s'), '0');
  await testid('param-input-dive_depth_m').fill('2.5');
  await testid('param-write-dive_depth_m').click();
  await waitFor(() => /acked: 2.5 m/.test(document.querySelector('[data-testid=param-status-dive_depth_m]').textContent));
  assert.deepEqual(consoleErrors, []);
});
