// The static site (`scripts/build-web --site target/site`) as a web host serves it: under a
// sub-path of another site, with nothing beside it. The page, its model, its manifest and its
// service worker must all be found relative to where it lives.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { cpSync, existsSync, mkdtempSync, mkdirSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';
import { waitForServer } from './harness.js';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const site = join(root, 'target', 'site');
const port = 19000 + Math.floor(Math.random() * 1000);
const url = `http://127.0.0.1:${port}/teaching/glider-lab/`;
let host, server, browser;

before(async () => {
  assert.ok(existsSync(join(site, 'index.html')), `no site in ${site}: run scripts/build-web --site target/site`);
  // A host with a page of its own at its root and the designer two folders down.
  host = mkdtempSync(join(tmpdir(), 'glidewright-host-'));
  writeFileSync(join(host, 'index.html'), '<p>the school</p>');
  mkdirSync(join(host, 'teaching'));
  cpSync(site, join(host, 'teaching', 'glider-lab'), { recursive: true });
  const bin = process.env.GLIDEWRIGHT_BIN || join(root, 'target', 'release', 'glidewright');
  // --models points nowhere the page could find by accident: everything comes from the site.
  server = spawn(bin, ['serve', '--dir', host, '--models', join(host, 'no-models-here'), '--port', String(port)], { stdio: 'inherit' });
  await waitForServer(url);
  browser = await chromium.launch({ executablePath: '/usr/bin/chromium', args: ['--headless', '--no-sandbox', '--disable-gpu', '--no-first-run'] });
});

after(async () => {
  await browser?.close();
  server?.kill();
  if (host) rmSync(host, { recursive: true, force: true });
});

test('the site works at a sub-path: model, optima, manifest, service worker and links', async () => {
  const page = await browser.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  await page.goto(url);
  await page.waitForFunction(() => window.glidewrightModelReady === true && window.glidewrightFrames > 0, null, { timeout: 60000 });
  await page.waitForFunction(() => (window.glidewrightCurveDots || []).length > 0, null, { timeout: 10000 });
  const manifest = await page.evaluate(async () => {
    const link = document.querySelector('link[rel=manifest]').href;
    return { link, body: await (await fetch(link)).json() };
  });
  assert.equal(manifest.link, `${url}manifest.webmanifest`);
  assert.equal(manifest.body.short_name, 'Glidewright');
  assert.ok(manifest.body.icons.length > 0 && manifest.body.start_url === '.');
  const scope = await page.evaluate(async () => (await navigator.serviceWorker.ready).scope);
  assert.equal(scope, url);
  assert.ok((await page.getByTestId('share-link').inputValue()).startsWith(`${url}#`));
  // Told its public address, the page hands out links to it; a wrong one is refused.
  await page.getByTestId('public-address').fill('https://school.example.org/teaching/glider-lab/');
  await page.getByTestId('public-address').dispatchEvent('change');
  const link = await page.getByTestId('share-link').inputValue();
  assert.match(link, /^https:\/\/school\.example\.org\/teaching\/glider-lab\/#g/);
  await page.getByTestId('public-address').fill('not an address');
  await page.getByTestId('public-address').dispatchEvent('change');
  assert.match(await page.getByTestId('error-banner').innerText(), /is not an address/);
  assert.ok((await page.getByTestId('share-link').inputValue()).startsWith(`${url}#`));
  assert.deepEqual(errors, []);
  await page.close();
});

test('on a network that does not answer, the service worker answers from its cache after a short wait', async () => {
  const page = await browser.newPage();
  await page.goto(url);
  await page.waitForFunction(() => window.glidewrightModelReady === true && window.glidewrightFrames > 0, null, { timeout: 60000 });
  await page.evaluate(() => navigator.serviceWorker.ready);
  await page.waitForFunction(() => navigator.serviceWorker.controller !== null, null, { timeout: 10000 });
  // A stopped server still accepts connections (the kernel does) but never answers: a request
  // hangs instead of failing, as on a weak connection.
  server.kill('SIGSTOP');
  try {
    await page.reload({ waitUntil: 'commit', timeout: 30000 });
    await page.waitForFunction(() => window.glidewrightModelReady === true && window.glidewrightFrames > 0, null, { timeout: 60000 });
    assert.match(await page.getByTestId('ld-value').innerText(), /^-?\d+\.\d\d$/);
  } finally {
    server.kill('SIGCONT');
  }
  await page.close();
});
