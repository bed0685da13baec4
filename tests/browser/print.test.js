// "Print parts" in the page: the fab module (its own wasm, in a worker) makes a design's parts;
// the zip it downloads holds STLs that are closed, oriented manifolds inside the bed, clear of
// the tube's room, with the volumes parts.json states, and the same parts the CLI makes from
// the same design; a hull that cannot hold the tube says so and downloads nothing.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn, spawnSync } from 'node:child_process';
import { mkdirSync, mkdtempSync, readFileSync, readdirSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { inflateRawSync } from 'node:zlib';
import { chromium } from 'playwright-core';
import { waitForServer, launchChromium, pageCollectingErrors } from './harness.js';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const bin = process.env.GLIDEWRIGHT_BIN || join(root, 'target', 'release', 'glidewright');
const port = 19000 + Math.floor(Math.random() * 1000);
const url = `http://127.0.0.1:${port}/`;
const shots = join(root, 'target', 'screenshots');
let server, browser, page;
const consoleErrors = [];

before(async () => {
  server = spawn(bin, ['serve', '--dir', join(root, 'www'), '--models', join(root, 'models'), '--port', String(port)], { stdio: 'inherit' });
  await waitForServer(url);
  browser = await launchChromium(chromium);
  page = await pageCollectingErrors(browser, { viewport: { width: 1280, height: 720 }, acceptDownloads: true }, consoleErrors);
  await page.goto(url);
  await page.waitForFunction(() => window.glidewrightModelReady === true && window.glidewrightFrames > 0, null, { timeout: 90000 });
});

after(async () => {
  await browser?.close();
  server?.kill();
});

/** The files of a zip (stored or deflated), by name, read from its central directory. */
function unzip(buf) {
  let end = buf.length - 22;
  while (end >= 0 && buf.readUInt32LE(end) !== 0x06054b50) end--;
  assert.ok(end >= 0, 'no end of central directory: not a zip');
  const count = buf.readUInt16LE(end + 10);
  let at = buf.readUInt32LE(end + 16);
  const files = new Map();
  for (let i = 0; i < count; i++) {
    assert.equal(buf.readUInt32LE(at), 0x02014b50, 'a broken central directory entry');
    const method = buf.readUInt16LE(at + 10);
    const packedSize = buf.readUInt32LE(at + 20), size = buf.readUInt32LE(at + 24);
    const nameLen = buf.readUInt16LE(at + 28), extraLen = buf.readUInt16LE(at + 30), commentLen = buf.readUInt16LE(at + 32);
    const local = buf.readUInt32LE(at + 42);
    const name = buf.toString('utf8', at + 46, at + 46 + nameLen);
    const dataAt = local + 30 + buf.readUInt16LE(local + 26) + buf.readUInt16LE(local + 28);
    const packed = buf.subarray(dataAt, dataAt + packedSize);
    const data = method === 0 ? packed : inflateRawSync(packed);
    assert.equal(data.length, size, `${name}: ${data.length} bytes unpacked, the directory says ${size}`);
    files.set(name, data);
    at += 46 + nameLen + extraLen + commentLen;
  }
  return files;
}

/** A binary STL's triangles, corners welded by their exact coordinates. */
function readStl(bytes) {
  const n = bytes.readUInt32LE(80);
  assert.equal(bytes.length, 84 + 50 * n, 'the STL is not n triangles long');
  const ids = new Map(), points = [], tris = [];
  for (let t = 0; t < n; t++) {
    const tri = [];
    for (let c = 0; c < 3; c++) {
      const at = 84 + 50 * t + 12 + 12 * c;
      const p = [bytes.readFloatLE(at), bytes.readFloatLE(at + 4), bytes.readFloatLE(at + 8)];
      const key = p.join(',');
      if (!ids.has(key)) { ids.set(key, points.length); points.push(p); }
      tri.push(ids.get(key));
    }
    tris.push(tri);
  }
  return { points, tris };
}

/** Every directed edge once, with its reverse present: closed, oriented, manifold. */
function closedManifold({ tris }) {
  const edges = new Map();
  for (const t of tris) for (let k = 0; k < 3; k++) {
    const e = `${t[k]}>${t[(k + 1) % 3]}`;
    edges.set(e, (edges.get(e) ?? 0) + 1);
  }
  for (const [e, n] of edges) {
    const [a, b] = e.split('>');
    if (n !== 1 || edges.get(`${b}>${a}`) !== 1) return false;
  }
  return tris.length > 0;
}

function volume({ points, tris }) {
  let v = 0;
  for (const [i, j, k] of tris) {
    const [a, b, c] = [points[i], points[j], points[k]];
    v += (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0])) / 6;
  }
  return v;
}

test('a hull that cannot hold the tube says so and downloads nothing', async () => {
  // The page opens on the seaglider, whose tail is too slim for the 110 mm tube.
  let downloads = 0;
  page.on('download', () => downloads++);
  await page.getByTestId('print-parts').click();
  await page.waitForFunction(() => /^No parts:/.test(document.querySelector('[data-testid=print-status]').textContent), null, { timeout: 120000 });
  const said = await page.getByTestId('print-status').innerText();
  assert.match(said, /tube/, said);
  assert.match(said, /mm/, `the refusal does not say by how much: ${said}`);
  assert.equal(downloads, 0);
  assert.equal(await page.evaluate(() => window.glidewright.part_count()), 0);
  assert.equal(await page.getByTestId('print-parts').isDisabled(), false);
});

test('Print parts downloads a zip of checked parts, the CLI\'s own, and shows them exploded around the tube', async () => {
  await page.selectOption('#shape', 'myring_torpedo');
  const link = await page.evaluate(() => window.glidewright.share_fragment());
  const frames = await page.evaluate(() => window.glidewrightFrames);
  const downloading = page.waitForEvent('download', { timeout: 400000 });
  await page.getByTestId('print-parts').click();
  // The page answers while the worker makes them: an arrow key orbits the view, a frame is drawn.
  await page.locator('#view').focus();
  await page.keyboard.press('ArrowLeft');
  await page.waitForFunction((f) => window.glidewrightFrames > f, frames, { timeout: 10000 });
  assert.equal(await page.getByTestId('print-parts').isDisabled(), true, 'the parts were made before the check of the page\'s frames');
  const download = await downloading;
  const made = await page.evaluate(() => window.glidewrightLastPrint);
  console.log(`print parts in the page: ${made.parts} parts, ${(made.bytes / 1e6).toFixed(2)} MB zip, ${(made.ms / 1000).toFixed(1)} s (target 5 s)`);
  const zip = unzip(readFileSync(await download.path()));
  const report = JSON.parse(zip.get('parts.json').toString('utf8'));
  assert.match(zip.get('README.txt').toString('utf8'), /assembly/);
  assert.equal(report.parts.length, made.parts);
  assert.equal(zip.size, report.parts.length + 3, `${[...zip.keys()]}`);
  // parts.3mf: a 3MF package (itself a zip) with one named object per part.
  const model = unzip(zip.get('parts.3mf')).get('3D/model.model').toString('utf8');
  const names = [...model.matchAll(/<object id="\d+" name="([^"]+)"/g)].map((m) => `${m[1]}.stl`);
  assert.deepEqual(names, report.parts.map((p) => p.file));
  const [bx, by, bz] = report.options.bed;
  const tubeRoom = report.options.tube.diameter / 2 + report.options.tube.clearance;
  const [[ax, ay, az], [ex]] = report.tube_axis;
  for (const p of report.parts) {
    const mesh = readStl(zip.get(p.file));
    assert.ok(closedManifold(mesh), `${p.file} is not a closed, oriented manifold`);
    // On the bed in its orientation (the STL is in millimetres, its lowest corner at the origin).
    for (const q of mesh.points) {
      assert.ok(q[0] >= -1e-3 && q[1] >= -1e-3 && q[2] >= -1e-3 && q[0] <= bx + 1e-3 && q[1] <= by + 1e-3 && q[2] <= bz + 1e-3, `${p.file}: (${q}) off the ${bx} x ${by} x ${bz} bed`);
    }
    const v = volume(mesh) / 1000;
    assert.ok(Math.abs(v - p.volume_cm3) <= 1e-3 * p.volume_cm3 + 1e-3, `${p.file}: ${v} cm^3, parts.json says ${p.volume_cm3}`);
    // Back in the glider (the placement undone): no vertex inside the tube's room.
    const { rotation: r, offset: o } = p.placement;
    for (const q of mesh.points) {
      const d = [q[0] - o[0], q[1] - o[1], q[2] - o[2]];
      const g = [0, 1, 2].map((c) => r[0][c] * d[0] + r[1][c] * d[1] + r[2][c] * d[2]);
      if (g[0] > ax + 0.01 && g[0] < ex - 0.01) {
        assert.ok(Math.hypot(g[1] - ay, g[2] - az) >= tubeRoom - 0.05, `${p.file}: a vertex inside the tube's room`);
      }
    }
    assert.ok(p.checks.closed_manifold && p.checks.fits_bed, `${p.file}: ${JSON.stringify(p.checks)}`);
  }
  assert.equal(report.sealed_voids, 0);
  // The CLI makes the same parts from the same design.
  const out = join(mkdtempSync(join(tmpdir(), 'glidewright-print-')), 'parts');
  const cli = spawnSync(bin, ['fabricate', '--link', `#${link}`, '--out', out], { encoding: 'utf8' });
  assert.equal(cli.status, 0, cli.stderr);
  const native = JSON.parse(readFileSync(join(out, 'parts.json'), 'utf8'));
  assert.deepEqual(native.parts.map((p) => p.name), report.parts.map((p) => p.name));
  for (const [i, p] of native.parts.entries()) {
    const w = report.parts[i];
    assert.ok(Math.abs(p.volume_cm3 - w.volume_cm3) <= 1e-6 * p.volume_cm3, `${p.name}: ${w.volume_cm3} cm^3 in the page, ${p.volume_cm3} native`);
  }
  assert.deepEqual(readdirSync(out).sort(), [...zip.keys()].sort());
  rmSync(dirname(out), { recursive: true, force: true });
  // The viewer shows them, exploded, until the design changes.
  assert.equal(await page.evaluate(() => window.glidewright.part_count()), report.parts.length);
  assert.equal(await page.getByTestId('parts-back').isVisible(), true);
  mkdirSync(shots, { recursive: true });
  await page.waitForTimeout(300);
  await page.locator('#view').screenshot({ path: join(shots, 'print-parts.png') });
  await page.selectOption('#shape', 'seal');
  assert.equal(await page.evaluate(() => window.glidewright.part_count()), 0, 'the parts of another design stayed on show');
  assert.equal(await page.getByTestId('parts-back').isHidden(), true);
  assert.deepEqual(consoleErrors, []);
});
