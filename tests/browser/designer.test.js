// Loads the designer in headless Chromium (Debian's, via playwright-core) and checks that the
// canvas shows a lit hull, that the picker changes it, and that the console stays clean.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn, spawnSync } from 'node:child_process';
import { mkdirSync, readFileSync } from 'node:fs';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';
import { waitForServer, launchChromium, pageCollectingErrors } from './harness.js';
import { PNG } from 'pngjs';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const port = 18000 + Math.floor(Math.random() * 1000);
const url = `http://127.0.0.1:${port}/`;
// Screenshots of the main states, kept as test artefacts.
const shots = join(root, 'target', 'screenshots');
let server, browser, page;
const consoleErrors = [];


function startServer() {
  const bin = process.env.GLIDEWRIGHT_BIN || join(root, 'target', 'release', 'glidewright');
  server = spawn(bin, ['serve', '--dir', join(root, 'www'), '--models', join(root, 'models'), '--port', String(port)], { stdio: 'inherit' });
}

before(async () => {
  startServer();
  await waitForServer(url);
  browser = await launchChromium(chromium);
  page = await pageCollectingErrors(browser, { viewport: { width: 1280, height: 720 }, acceptDownloads: true }, consoleErrors);
});

after(async () => {
  await browser?.close();
  server?.kill();
});

/** Fraction of canvas pixels that differ from the background, and the number of distinct shades. */
/// A second page beside the first, loaded until its model is ready (and it draws frames). On a
/// busy machine it loads slowly (the share-link test's took 25 s in a fresh-clone run beside the
/// CFD workers), and a fresh-clone run has twice timed out with nothing loaded, then passed on its
/// rerun: wait for the page's own signals, not the load event, and on a timeout say how far it got.
async function secondPage(address, init) {
  const other = await browser.newPage();
  other.on('pageerror', (e) => consoleErrors.push(String(e)));
  if (init) await other.addInitScript(init);
  const pending = new Set();
  const said = [];
  other.on('request', (r) => pending.add(r.url()));
  other.on('requestfinished', (r) => pending.delete(r.url()));
  other.on('requestfailed', (r) => { pending.delete(r.url()); said.push(`failed ${r.url()}: ${r.failure()?.errorText}`); });
  other.on('console', (m) => said.push(`${m.type()}: ${m.text()}`));
  await other.goto(address, { waitUntil: 'commit' });
  // Frames come from requestAnimationFrame, which Chromium may throttle in a page behind another.
  await other.bringToFront();
  await other.waitForFunction(() => window.glidewrightModelReady === true && window.glidewrightFrames > 0, null, { timeout: 90000 }).catch(async (e) => {
    const state = await other.evaluate(() => ({ ready: window.glidewrightModelReady, frames: window.glidewrightFrames, build: window.glidewrightWasmBuild, visibility: document.visibilityState, controlled: navigator.serviceWorker.controller !== null, readyState: document.readyState }));
    throw new Error(`${e.message}; page state ${JSON.stringify(state)}; requests still open: ${JSON.stringify([...pending])}; console: ${JSON.stringify(said)}`);
  });
  return other;
}

async function canvasStats() {
  const png = PNG.sync.read(await page.locator('#view').screenshot());
  // The background is the most common colour (corners are rounded off, so not pixel 0).
  const counts = new Map();
  for (let i = 0; i < png.data.length; i += 4) {
    const key = png.data[i] << 16 | png.data[i + 1] << 8 | png.data[i + 2];
    counts.set(key, (counts.get(key) || 0) + 1);
  }
  const key = [...counts.entries()].sort((a, b) => b[1] - a[1])[0][0];
  const bg = [key >> 16 & 255, key >> 8 & 255, key & 255];
  let differ = 0;
  const shades = new Set();
  for (let i = 0; i < png.data.length; i += 4) {
    const [r, g, b] = [png.data[i], png.data[i + 1], png.data[i + 2]];
    if (Math.abs(r - bg[0]) + Math.abs(g - bg[1]) + Math.abs(b - bg[2]) > 30) {
      differ++;
      shades.add((r >> 3) << 10 | (g >> 3) << 5 | (b >> 3));
    }
  }
  return { covered: differ / (png.width * png.height), shades: shades.size, png };
}

async function frameAfter(action) {
  const before = await page.evaluate(() => window.glidewrightFrames || 0);
  await action();
  await page.waitForFunction((n) => (window.glidewrightFrames || 0) > n, before, { timeout: 10000 });
}

test('the page loads and the canvas shows a shaded hull', async () => {
  const t0 = Date.now();
  await page.goto(url);
  await page.waitForFunction(() => window.glidewrightReady && window.glidewrightFrames > 0, null, { timeout: 30000 });
  console.log(`first frame after ${Date.now() - t0} ms`);
  const marks = await page.evaluate(() => Object.fromEntries(performance.getEntriesByType('mark').filter((m) => m.name.startsWith('glidewright-')).map((m) => [m.name.slice(12), Math.round(m.startTime)])));
  console.log(`  of which (ms since navigation): ${JSON.stringify(marks)}`);
  const s = await canvasStats();
  console.log(`hull covers ${(100 * s.covered).toFixed(1)}% of the canvas in ${s.shades} shades`);
  assert.ok(s.covered > 0.02, `canvas is blank: ${s.covered}`);
  assert.ok(s.shades > 20, `hull is not shaded: ${s.shades} shades`);
  assert.equal(await page.locator('#shape option').count(), 20);
});

test('the first screen is a glider that glides, says what to do first, and has nothing to undo', async () => {
  await page.waitForFunction(() => window.glidewrightModelReady === true, null, { timeout: 30000 });
  assert.equal(await page.getByTestId('shape-picker').inputValue(), 'seaglider');
  assert.equal(await page.getByTestId('on-show').innerText(), 'seaglider');
  assert.equal(await page.getByTestId('undo').isDisabled(), true, 'Undo with nothing to undo');
  assert.match(await page.getByTestId('first-steps').innerText(), /Pick a shape, drag one of its handles, then press Optimise/);
  await page.waitForFunction(() => /^Trim:/.test(document.querySelector('[data-testid=glide-summary]').textContent), null, { timeout: 10000 });
  const ld = Number(await page.getByTestId('ld-value').innerText());
  assert.ok(ld > 2, `the first design's L/D is ${ld}`);  mkdirSync(shots, { recursive: true });
  await page.screenshot({ path: join(shots, 'first-screen.png') });
});

test('picking another base shape redraws a different hull', async () => {
  const a = await canvasStats();
  await frameAfter(() => page.selectOption('#shape', 'manta_ray'));
  assert.equal(await page.getByTestId('first-steps').isHidden(), true, 'the first steps stay after one was taken');
  assert.equal(await page.getByTestId('undo').isDisabled(), false);
  const b = await canvasStats();
  assert.notEqual(Math.round(a.covered * 1000), Math.round(b.covered * 1000), 'the canvas did not change');
  assert.match(await page.locator('#measures').innerText(), /Span\s+2\.\d+ m/, 'the manta ray spans over 2 m');
});

test('the morph slider blends two base shapes', async () => {
  await page.selectOption('#shape', 'myring_torpedo');
  await page.selectOption('#morph-to', 'manta_ray');
  const span = async () => Number((await page.locator('#measures').innerText()).match(/Span\s+([\d.]+) m/)[1]);
  const torpedo = await span();
  await page.getByTestId('morph-slider').fill('0.5');
  const half = await span();
  await page.getByTestId('morph-slider').fill('1');
  const manta = await span();
  console.log(`span torpedo ${torpedo} m, half-way ${half} m, manta ${manta} m`);
  assert.ok(torpedo < half && half < manta, `${torpedo} ${half} ${manta}`);
});

test('dragging orbits the view', async () => {
  const a = await canvasStats();
  const box = await page.locator('#view').boundingBox();
  await frameAfter(async () => {
    await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
    await page.mouse.down();
    await page.mouse.move(box.x + box.width / 2 + 150, box.y + box.height / 2 + 40, { steps: 5 });
    await page.mouse.up();
  });
  const b = await canvasStats();
  assert.ok(!a.png.data.equals(b.png.data), 'orbiting did not change the picture');
});

test('the wheel scrolls the page over the viewer until the viewer is clicked, then zooms', async () => {
  await page.evaluate(() => window.scrollTo(0, 0));
  const box = await page.locator('#view').boundingBox();
  // The pointer leaves the view (the orbit test left it engaged), then comes back over it.
  await page.mouse.move(box.x + box.width / 2, box.y + box.height + 40);
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2, { steps: 4 });
  await page.mouse.wheel(0, 400);
  await page.waitForFunction(() => window.scrollY > 0, null, { timeout: 5000 });
  await page.evaluate(() => window.scrollTo(0, 0));
  const view = await page.locator('#view').boundingBox();
  // A click into a corner of the view (no handle there) engages it.
  await page.mouse.click(view.x + 8, view.y + 8);
  await frameAfter(() => page.mouse.wheel(0, -200));
  assert.equal(await page.evaluate(() => window.scrollY), 0, 'the engaged viewer let the page scroll');
  await page.mouse.move(view.x + view.width / 2, view.y + view.height + 40);
  await page.mouse.wheel(0, 200);
  await page.waitForFunction(() => window.scrollY > 0, null, { timeout: 5000 });
  await page.evaluate(() => window.scrollTo(0, 0));
});

test('every label says what is on show, after Undo too', async () => {
  await page.selectOption('#shape', 'manta_ray');
  await page.selectOption('#shape', 'myring_torpedo');
  await page.getByTestId('undo').click();
  assert.equal(await page.getByTestId('shape-picker').inputValue(), 'manta_ray');
  assert.equal(await page.getByTestId('on-show').innerText(), 'manta ray');
  await page.selectOption('#morph-to', 'seaglider');
  await page.getByTestId('morph-slider').fill('0.25');
  assert.equal(await page.getByTestId('on-show').innerText(), 'manta ray 25 % of the way to seaglider');
  await page.selectOption('#shape', 'dolphin');
  await page.getByTestId('undo').click();
  assert.equal(await page.getByTestId('morph-slider').inputValue(), '0.25', 'undo brings the morph back');
  assert.equal(await page.locator('#morph-to').inputValue(), 'seaglider');
});

test('the shipped model predicts, and a new angle of attack changes the prediction', async () => {
  await page.waitForFunction(() => window.glidewrightModelReady === true, null, { timeout: 30000 });
  const ld = page.getByTestId('ld-value');
  await page.getByTestId('aoa-input').fill('0');
  await page.getByTestId('aoa-input').dispatchEvent('change');
  const at0 = await ld.innerText();
  await page.getByTestId('aoa-input').fill('12');
  await page.getByTestId('aoa-input').dispatchEvent('change');
  const at12 = await ld.innerText();
  console.log(`L/D at 0 deg ${at0}, at 12 deg ${at12}`);
  assert.match(at0, /^-?\d+\.\d\d$/);
  assert.match(await page.getByTestId('references').innerText(), /reference area 0\.\d{4} m² \(the hull's volume to the power 2\/3/);
  assert.notEqual(at0, at12);
  assert.equal(await page.getByTestId('error-banner').isHidden(), true);
});

test('the page says how its "ensemble disagrees" warning was calibrated, in the model\'s own figures', async () => {
  const flag = JSON.parse(readFileSync(join(root, 'models', 'surrogate.json'), 'utf8')).flag;
  assert.ok(flag, 'the shipped model carries no flag calibration');
  const text = await page.getByTestId('flag-calibration').innerText();
  const pc = (a, b) => `${Math.round(100 * a / b)} %`;
  assert.match(text, new RegExp(`times ${flag.spread_scale}\\b`));
  assert.match(text, new RegExp(`chosen on ${flag.cross_validation.rows} OpenFOAM rows of shapes held out in cross-validation`));
  assert.match(text, new RegExp(`On ${flag.lockbox.rows} rows of shapes this model never saw`));
  assert.ok(text.includes(`${pc(flag.lockbox.flagged_far_off, flag.lockbox.flagged)} of the predictions it warns about`), text);
  assert.ok(text.includes(`${pc(flag.lockbox.flagged_far_off, flag.lockbox.far_off)} of those that are`), text);
  assert.ok(text.includes(`${pc(flag.base_shapes.flagged, flag.base_shapes.rows)} of the base shapes' rows`), text);
});

test('an angle outside the trained range is refused with a message and changes nothing', async () => {
  const before = await page.getByTestId('ld-value').innerText();
  await page.getByTestId('aoa-input').fill('75');
  await page.getByTestId('aoa-input').dispatchEvent('change');
  assert.match(await page.getByTestId('error-banner').innerText(), /from -30 to 30 degrees; it stays at 12°/);
  assert.equal(await page.getByTestId('ld-value').innerText(), before);
  assert.equal(await page.evaluate(() => window.glidewright.aoa()), 12);
  assert.equal(await page.getByTestId('aoa-input').inputValue(), '12', 'the refused angle stayed in the box');
  // An empty box is no angle, not 0.
  await page.getByTestId('aoa-input').fill('');
  await page.getByTestId('aoa-input').dispatchEvent('change');
  assert.equal(await page.evaluate(() => window.glidewright.aoa()), 12);
  assert.equal(await page.getByTestId('aoa-input').inputValue(), '12');
  assert.match(await page.getByTestId('error-banner').innerText(), /must be a number/);
});

test('the glide from rest is simulated and plotted', async () => {
  await page.selectOption('#shape', 'seaglider');
  await page.getByTestId('aoa-input').fill('10');
  await page.getByTestId('aoa-input').dispatchEvent('change');
  await page.waitForFunction(() => /^Trim:/.test(document.querySelector('[data-testid=glide-summary]').textContent), null, { timeout: 10000 });
  const summary = await page.getByTestId('glide-summary').innerText();
  console.log(summary);
  assert.match(summary, /Trim: shifter -?\d+\.\d mm/);
  // The designer's shifter and the glider's are one, on two scales, both shown.
  const [, fromCentre, onGlider] = summary.match(/shifter (-?\d+\.\d) mm (?:aft of|forward of) the stroke's centre \((\d+\.\d) mm on the glider's 0–160 mm scale\)/);
  assert.ok(Math.abs(Number(onGlider) - (80 + Number(fromCentre))) <= 0.11, `${fromCentre} from the centre is not ${onGlider} on the glider`);
  await page.waitForTimeout(6500); // the replay runs 6 s
  const png = PNG.sync.read(await page.getByTestId('glide-plot').screenshot());
  let orange = 0;
  for (let i = 0; i < png.data.length; i += 4) {
    if (png.data[i] > 200 && png.data[i + 1] > 140 && png.data[i + 1] < 200 && png.data[i + 2] < 90) orange++;
  }
  assert.ok(orange > 300, `the plot has ${orange} curve pixels`);
  const [mx, my] = await page.evaluate(() => window.glidewrightTrajectoryScale);
  assert.ok(Math.abs(mx - my) < 1e-9 * mx, `the trajectory is not to scale: ${mx} m a pixel across, ${my} down`);
});

test('classroom mode draws the forces and explains them in plain words', async () => {
  await page.getByTestId('classroom-toggle').check();
  await page.waitForFunction(() => document.querySelectorAll('[data-testid=classroom-captions] li').length === 4, null, { timeout: 10000 });
  const text = await page.getByTestId('classroom-captions').innerText();
  assert.match(text, /How steep is drag divided by lift: here 0\.\d{3}, so it travels \d+\.\d m forward for every metre it sinks/);
  assert.match(text, /J for every kilometre it travels here/);
  assert.doesNotMatch(text, /tan θ|Cd \/ Cl|appendix/, 'the classroom speaks plain words');
  assert.match(page.url(), /[?&]classroom(#|&|$)/, 'the classroom view is not in the address');
  const png = PNG.sync.read(await page.getByTestId('force-diagram').screenshot());
  const colours = { lift: 0, drag: 0 };
  for (let i = 0; i < png.data.length; i += 4) {
    const [r, g, b] = [png.data[i], png.data[i + 1], png.data[i + 2]];
    if (g > 200 && r < 150 && b < 150) colours.lift++;
    if (r > 240 && g < 160 && b < 150) colours.drag++;
  }
  assert.ok(colours.lift > 100 && colours.drag > 20, JSON.stringify(colours));
  assert.ok(await page.evaluate(() => document.body.classList.contains('classroom')));
  mkdirSync(shots, { recursive: true });
  await page.screenshot({ path: join(shots, 'classroom.png'), fullPage: true });
  const captions = () => page.getByTestId('classroom-captions').innerText();
  const setWeight = async (kg) => { await page.locator('#net-weight').fill(String(kg)); await page.locator('#net-weight').dispatchEvent('change'); };
  const setAoa = async (deg) => { await page.getByTestId('aoa-input').fill(String(deg)); await page.getByTestId('aoa-input').dispatchEvent('change'); };
  // No glide: the diagram before does not stand for it.
  await setWeight(0);
  await page.waitForFunction(() => /No steady glide/.test(document.querySelector('[data-testid=classroom-captions]').textContent), null, { timeout: 10000 });
  assert.equal(await page.evaluate(() => window.glidewrightForces), null);
  // Lighter than water at a positive angle: it would rise tail first, and the page says so.
  await setWeight(-0.05);
  await page.waitForFunction(() => /tail first/.test(document.querySelector('[data-testid=classroom-captions]').textContent), null, { timeout: 10000 });
  assert.match(await captions(), /Rising glides take a negative angle of attack: try -10°/);
  await setAoa(-10);
  await page.waitForFunction(() => window.glidewrightForces?.side === 'above', null, { timeout: 10000 });
  const f = await page.evaluate(() => window.glidewrightForces);
  assert.ok(f.lift > 0 && f.theta < 90, JSON.stringify(f));
  assert.match(await captions(), /lighter than the water[\s\S]*above the horizontal/);
  await setWeight(0.05);
  await setAoa(10);
  await page.waitForFunction(() => window.glidewrightForces?.side === 'below', null, { timeout: 10000 });
  await page.getByTestId('classroom-toggle').uncheck();
  assert.doesNotMatch(page.url(), /classroom/);
});

test('the classroom view opens from its address, large enough to project, at 1280 and 1024 wide', async () => {
  for (const [width, height] of [[1280, 800], [1024, 768]]) {
    const room = await secondPage(`${url}?classroom#`, null);
    await room.setViewportSize({ width, height });
    assert.equal(await room.getByTestId('classroom-toggle').isChecked(), true);
    await room.waitForFunction(() => window.glidewrightForces?.lift > 0, null, { timeout: 20000 });
    const sizes = await room.evaluate(() => ({
      captions: parseFloat(getComputedStyle(document.querySelector('[data-testid=classroom-captions]')).fontSize),
      labels: window.glidewrightForces.px,
      workbench: getComputedStyle(document.querySelector('.workbench')).display,
    }));
    assert.ok(sizes.captions >= 28 && sizes.labels >= 28, JSON.stringify(sizes));
    assert.equal(sizes.workbench, 'none', 'the workbench is not put away in the classroom');
    mkdirSync(shots, { recursive: true });
    await room.locator('.glide').scrollIntoViewIfNeeded();
    await room.waitForTimeout(6500); // the glide replays in 6 s
    await room.screenshot({ path: join(shots, `classroom-${width}.png`) });
    await room.close();
  }
});

test('Optimise runs in a worker, its latest generation drawn every frame, and raises L/D', async () => {
  await page.getByTestId('aoa-input').fill('9');
  await page.getByTestId('aoa-input').dispatchEvent('change');
  await page.getByTestId('optimize-button').click();
  // The page stays responsive while it runs: the AoA field still answers.
  await page.waitForFunction(() => /generation/.test(document.querySelector('[data-testid=optimize-status]').textContent), null, { timeout: 20000 });
  assert.equal(await page.evaluate(() => window.glidewright.aoa()), 9);
  // The slowest answer of the page's main thread while the worker runs: generations arrive
  // faster than a loaded machine draws them, and drawing each one froze the page for minutes.
  let slowest = 0;
  const t0 = Date.now();
  for (;;) {
    const t = Date.now();
    const s = await page.evaluate(() => document.querySelector('[data-testid=optimize-status]').textContent);
    slowest = Math.max(slowest, Date.now() - t);
    if (/done/.test(s)) break;
    assert.ok(Date.now() - t0 < 60000, `the optimisation did not finish in 60 s: ${s}`);
    await new Promise((resolve) => setTimeout(resolve, 50));
  }
  assert.equal(await page.getByTestId('on-show').innerText(), 'optimised at 9°');
  assert.equal(await page.getByTestId('shape-picker').inputValue(), '', 'the picker still names the shape optimised from');
  assert.doesNotMatch(await page.getByTestId('optimize-status').innerText(), /undefined/);
  const r = await page.evaluate(() => window.glidewrightLastOptimisation);
  console.log(`optimisation in the browser: ${r.ms.toFixed(0)} ms, ${r.evals} evaluations, L/D ${r.start.toFixed(3)} -> ${r.ld.toFixed(3)}; slowest main-thread answer meanwhile ${slowest} ms`);
  assert.ok(r.ld > r.start, `L/D did not rise: ${r.start} -> ${r.ld}`);
});

test('the share link reproduces the design exactly; a damaged one says so and shows the default', async () => {
  const link = await page.getByTestId('share-link').inputValue();
  const params = await page.evaluate(() => window.glidewright.params());
  const other = await browser.newPage();
  other.on('pageerror', (e) => consoleErrors.push(String(e)));
  await other.goto(link);
  await other.waitForFunction(() => window.glidewrightModelReady !== undefined, null, { timeout: 30000 });
  assert.deepEqual(await other.evaluate(() => window.glidewright.params()), params);
  assert.equal(await other.evaluate(() => window.glidewright.aoa()), 9);
  assert.equal(await other.getByTestId('on-show').innerText(), 'a shared design');
  assert.equal(await other.getByTestId('shape-picker').inputValue(), '');
  // Opened framed: framing it again changes nothing on screen.
  const shot = async () => PNG.sync.read(await other.locator('#view').screenshot()).data;
  await other.waitForFunction(() => window.glidewrightFrames > 0, null, { timeout: 10000 });
  const opened = await shot();
  await other.evaluate(() => { window.glidewright.reframe(); window.glidewright.render(); });
  assert.ok(opened.equals(await shot()), 'the shared design opened cropped: reframing it changed the view');
  await other.screenshot({ path: join(shots, 'shared-link.png') });
  const damaged = link.slice(0, -6) + (link.at(-6) === 'A' ? 'B' : 'A') + link.slice(-5);
  await other.goto('about:blank');
  await other.goto(damaged);
  await other.waitForFunction(() => window.glidewrightModelReady !== undefined, null, { timeout: 30000 });
  assert.match(await other.getByTestId('error-banner').innerText(), /damaged.*default design.*the link as it came/s);
  assert.equal(other.url(), damaged, 'the damaged link\'s address was overwritten');
  assert.notDeepEqual(await other.evaluate(() => window.glidewright.params()), params);
  await other.close();
});

test('Undo returns to the design before the optimisation', async () => {
  const optimised = await page.evaluate(() => window.glidewright.params());
  await page.locator('#undo').click();
  assert.notDeepEqual(await page.evaluate(() => window.glidewright.params()), optimised);
});

test('the tube is drawn through the hull, and Optimise never silently makes the design worse', async () => {
  await page.selectOption('#shape', 'flying_wing');
  await page.getByTestId('aoa-input').fill('9');
  await page.getByTestId('aoa-input').dispatchEvent('change');
  assert.match(await page.getByTestId('tube-status').innerText(), /does not fit inside the design on show/);
  // Drawn red where the wing cuts into it: the pixels the tube changes are red.
  const shown = await canvasStats();
  await frameAfter(() => page.getByTestId('show-tube').uncheck());
  const hidden = await canvasStats();
  await frameAfter(() => page.getByTestId('show-tube').check());
  let differ = 0, redder = 0;
  for (let i = 0; i < shown.png.data.length; i += 4) {
    const [r, g] = [shown.png.data[i], shown.png.data[i + 1]];
    if (Math.abs(r - hidden.png.data[i]) + Math.abs(g - hidden.png.data[i + 1]) > 20) { differ++; redder += r - g; }
  }
  assert.ok(differ > 300 && redder / differ > 60, `the tube changed ${differ} pixels, red by ${redder / differ}`);
  // The flying wing out-glides every design that holds the tube: Optimise keeps it and says why.
  const params = await page.evaluate(() => window.glidewright.params());
  await page.getByTestId('optimize-button').click();
  await page.waitForFunction(() => /which is kept/.test(document.querySelector('[data-testid=optimize-status]').textContent), null, { timeout: 90000 });
  const said = await page.getByTestId('optimize-status').innerText();
  console.log(said);
  assert.match(said, /cannot hold the tube; keeping the tube inside costs \d+\.\d\d of L\/D/);
  assert.deepEqual(await page.evaluate(() => window.glidewright.params()), params, 'the better design was replaced');
  assert.equal(await page.getByTestId('on-show').innerText(), 'flying wing');
  await page.getByTestId('show-result').click();
  assert.equal(await page.getByTestId('on-show').innerText(), 'optimised at 9°');
  assert.match(await page.getByTestId('tube-status').innerText(), /The tube fits/);
  // The optimiser's word does not outlive the design it was about.
  await page.selectOption('#shape', 'seaglider');
  assert.equal(await page.getByTestId('optimize-status').innerText(), '');
  assert.equal(await page.getByTestId('show-result').isHidden(), true);
});

test('a worker that crashes mid-run says so, and the design it previewed stays one undo step', async () => {
  // A stand-in Worker that previews one design and then crashes when the test says.
  const other = await secondPage(url, () => {
    window.Worker = class {
      constructor() { window.glidewrightFakeWorker = this; }
      postMessage() {
        const g = { run: 0, generation: 1, best_ld: 1, evals: 10, best_params: window.glidewrightFakeBest };
        setTimeout(() => this.onmessage({ data: { type: 'generation', generation: g } }), 0);
      }
      terminate() {}
    };
  });
  await other.selectOption('#shape', 'manta_ray');
  const previewed = await other.evaluate(() => window.glidewright.params());
  await other.selectOption('#shape', 'sea_turtle');
  const start = await other.evaluate(() => window.glidewright.params());
  await other.evaluate((p) => { window.glidewrightFakeBest = p; }, previewed);
  await other.getByTestId('optimize-button').click();
  await other.waitForFunction((p) => JSON.stringify(window.glidewright.params()) === JSON.stringify(p), previewed, { timeout: 20000 });
  await other.evaluate(() => window.glidewrightFakeWorker.onerror(new ErrorEvent('error', { message: 'out of memory' })));
  assert.match(await other.getByTestId('error-banner').innerText(), /optimiser stopped: out of memory/);
  assert.equal(await other.getByTestId('optimize-button').isDisabled(), false);
  // An edit after the crash, then undo: back to the previewed design, then to the one before.
  await other.selectOption('#shape', 'penguin');
  await other.locator('#undo').click();
  assert.deepEqual(await other.evaluate(() => window.glidewright.params()), previewed);
  await other.locator('#undo').click();
  assert.deepEqual(await other.evaluate(() => window.glidewright.params()), start);
  await other.close();
  await page.bringToFront();
});

test('the STL download is a binary STL of the hull in millimetres', async () => {
  const [download] = await Promise.all([page.waitForEvent('download'), page.getByTestId('download-stl').click()]);
  // Named after what is on show and its angle.
  const label = (await page.getByTestId('on-show').innerText()).toLowerCase().replace(/[^a-z0-9]+/g, '-').replace(/^-|-$/g, '');
  assert.equal(download.suggestedFilename(), `glidewright-${label.slice(0, 48)}-${await page.evaluate(() => window.glidewright.aoa())}deg.stl`);
  const chunks = [];
  for await (const c of await download.createReadStream()) chunks.push(c);
  const stl = Buffer.concat(chunks);
  const triangles = stl.readUInt32LE(80);
  assert.equal(stl.length, 84 + 50 * triangles);
  assert.match(stl.subarray(0, 80).toString(), /units mm/);
  const x = stl.readFloatLE(84 + 12);
  assert.ok(Math.abs(x) > 1 && Math.abs(x) < 1000, `vertex x ${x} is not millimetres`);
});

test('dragging a cage handle reshapes the hull (mirrored), the prediction follows, and the frame cost', async () => {
  // The dolphin: a thin wing (the Seaglider's) folds within a centimetre of a tip handle's travel.
  await page.selectOption('#shape', 'dolphin');
  await page.getByTestId('aoa-input').fill('9');
  await page.getByTestId('aoa-input').dispatchEvent('change');
  const before = await page.evaluate(() => ({ params: window.glidewright.params(), ld: document.querySelector('[data-testid=ld-value]').textContent, span: JSON.stringify(window.glidewright.measures()) }));
  // Handle 30: the middle ring's port-side handle (ring vertex 6 of station 3), facing the camera.
  const [hx, hy] = await page.evaluate(() => { const p = window.glidewright.handle_pixels(); return [p[60], p[61]]; });
  const box = await page.locator('#view').boundingBox();
  const dpr = await page.evaluate(() => document.querySelector('#view').width / document.querySelector('#view').getBoundingClientRect().width);
  const [x, y] = [box.x + hx / dpr, box.y + hy / dpr];
  await page.evaluate(() => { window.glidewrightDragFrames = []; });
  await page.mouse.move(x, y);
  await page.mouse.down();
  const lds = new Set();
  for (let k = 1; k <= 30; k++) {
    await page.mouse.move(x - 0.5 * k, y - k);
    // The model's L/D at full precision: the page shows two decimals, which a 10-pixel step of
    // this handle need not change.
    if (k % 10 === 0) { await page.waitForTimeout(50); lds.add((await page.evaluate(() => window.glidewright.prediction())).ld); }
  }
  await page.mouse.up();
  const after = await page.evaluate(() => ({ params: window.glidewright.params(), ld: document.querySelector('[data-testid=ld-value]').textContent, span: JSON.stringify(window.glidewright.measures()), frames: window.glidewrightDragFrames }));
  const changed = after.params.filter((v, i) => v !== before.params[i]).length;
  const f = [...after.frames].sort((a, b) => a - b);
  const q = (p) => f[Math.min(f.length - 1, Math.floor(p * f.length))];
  console.log(`handle drag: ${f.length} frames, median ${q(0.5).toFixed(2)} ms, p95 ${q(0.95).toFixed(2)} ms, max ${f.at(-1).toFixed(2)} ms (deform, prediction, draw calls; target 16 ms)`);
  assert.ok(changed >= 1 && changed <= 3, `the drag moved ${changed} design entries (one handle: at most 3)`);
  assert.notEqual(after.ld, before.ld, 'the prediction did not follow the drag');
  assert.ok(lds.size >= 2, `the prediction did not update during the drag: ${[...lds]}`);
  assert.ok(f.length >= 5, `only ${f.length} drag frames`);
  assert.equal(await page.getByTestId('validity').isHidden(), true, await page.getByTestId('validity').innerText());
  assert.equal(await page.getByTestId('on-show').innerText(), 'your design (handles dragged)');
  assert.equal(await page.getByTestId('morph-slider').isDisabled(), true, 'the morph slider offered to morph a dragged design');
  await page.locator('#undo').click();
  assert.equal(await page.getByTestId('on-show').innerText(), 'dolphin');
  assert.deepEqual(await page.evaluate(() => window.glidewright.params()), before.params, 'undo did not return to before the drag');
});

test('the efficiency curve plots both families of optima; clicking one loads that design', async () => {
  const optima = JSON.parse(readFileSync(join(root, 'models', 'optima.json'), 'utf8')).optima;
  await page.locator('#curve').scrollIntoViewIfNeeded();
  // The verified optima (the tube inside) at once, the tube-free family once the worker is done.
  await page.waitForFunction(() => /^Rings:/.test(document.querySelector('[data-testid=curve-free]').textContent), null, { timeout: 120000 });
  const dots = await page.evaluate(() => window.glidewrightCurveDots);
  const verified = dots.filter((d) => !d.free), free = dots.filter((d) => d.free);
  assert.deepEqual(verified.map((d) => d.aoa_deg), optima.map((o) => o.aoa_deg), 'the verified optima come first, in the file\'s order');
  for (const o of optima) assert.ok(free.some((f) => f.aoa_deg === o.aoa_deg), `no tube-free optimum at ${o.aoa_deg}°`);
  assert.ok(free.every((f) => Number.isFinite(f.ld)), JSON.stringify(free));
  // The note sets the two families side by side at each verified angle.
  const note = await page.getByTestId('curve-free').innerText();
  for (const o of optima) assert.match(note, new RegExp(`${o.aoa_deg}°: [-0-9.]+ without, [-0-9.]+ with`));
  const png = PNG.sync.read(await page.getByTestId('efficiency-curve').screenshot());
  let blue = 0, orange = 0, green = 0;
  for (let i = 0; i < png.data.length; i += 4) {
    const [r, g, b] = [png.data[i], png.data[i + 1], png.data[i + 2]];
    if (b > 150 && r < 120 && g < 210) blue++;
    if (r > 200 && g > 140 && g < 200 && b < 90) orange++;
    if (g > 120 && r < 170 && b < 150 && g > r + 30 && g > b + 30) green++;
  }
  assert.ok(blue > 100 && orange > 100 && green > 50, `optima ${blue} px, tube-free ${green} px, current design ${orange} px`);
  const box = await page.locator('#curve').boundingBox();
  // A ring loads the tube-free design, and says so.
  const ring = free.find((f) => f.aoa_deg === 9);
  await page.mouse.click(box.x + ring.x, box.y + ring.y);
  assert.equal(await page.evaluate(() => window.glidewright.aoa()), 9);
  assert.match(await page.getByTestId('curve-status').innerText(), /optimum without the tube for 9°.*not checked in OpenFOAM/);
  assert.equal(await page.getByTestId('on-show').innerText(), 'optimum without the tube for 9°');
  const i = optima.findIndex((o) => o.aoa_deg === 9);
  await page.mouse.click(box.x + verified[i].x, box.y + verified[i].y);
  assert.equal(await page.evaluate(() => window.glidewright.aoa()), 9);
  const loaded = await page.evaluate(() => window.glidewright.params());
  const worst = Math.max(...loaded.map((v, k) => Math.abs(v - optima[i].params[k])));
  assert.ok(worst < 1e-12, `the loaded design differs from the optimum by ${worst}`);
  assert.match(await page.getByTestId('curve-status').innerText(), /optimum for 9°/);
  // Every optimum on the curve is one OpenFOAM verified, and the page says what it measured.
  assert.ok(optima.every((o) => Number.isFinite(o.cfd_ld)), 'an unverified optimum in optima.json');
  assert.match(await page.getByTestId('curve-status').innerText(), new RegExp(`${optima[i].cfd_ld.toFixed(2)} in OpenFOAM \\(refine round ${optima[i].round}\\)`));
  // Where the transition model ran the design, its L/D stands beside the fully turbulent one.
  const t = optima[i].transitional;
  assert.ok(t, 'the 9-degree optimum carries no transition-model figure');
  assert.match(await page.getByTestId('curve-status').innerText(), new RegExp(`${t.ld.toFixed(2)} with a transitional boundary layer`));
  mkdirSync(shots, { recursive: true });
  await page.getByTestId('efficiency-curve').screenshot({ path: join(shots, 'curve.png') });
  await page.evaluate(() => window.scrollTo(0, 0));
  await page.waitForTimeout(200);
  await page.screenshot({ path: join(shots, 'designer.png') });
});

test('a design file and an STL open (picked or dropped); broken ones say why and change nothing', async () => {
  await page.selectOption('#shape', 'manta_ray');
  const file = await page.evaluate(() => window.glidewright.design_file());
  const params = await page.evaluate(() => window.glidewright.params());
  const stl = Buffer.from(await page.evaluate(() => Array.from(window.glidewright.stl())));
  await page.selectOption('#shape', 'dolphin');
  // Files are read asynchronously: wait for what each one does, then check it.
  await page.setInputFiles('#open-file', { name: 'manta.json', mimeType: 'application/json', buffer: Buffer.from(file) });
  await page.waitForFunction((p) => JSON.stringify(window.glidewright.params()) === p, JSON.stringify(params), { timeout: 10000 });
  await page.setInputFiles('#open-file', { name: 'broken.json', mimeType: 'application/json', buffer: Buffer.from(file.slice(0, 200)) });
  await page.waitForFunction(() => /cannot be opened/.test(document.querySelector('[data-testid=error-banner]').textContent), null, { timeout: 10000 });
  assert.deepEqual(await page.evaluate(() => window.glidewright.params()), params);
  // An STL dropped on the viewer: shown, measured, no prediction.
  const drop = async (name, bytes) => {
    const dt = await page.evaluateHandle(({ name, bytes }) => {
      const d = new DataTransfer();
      d.items.add(new File([new Uint8Array(bytes)], name));
      return d;
    }, { name, bytes: [...bytes] });
    await page.locator('#view').dispatchEvent('drop', { dataTransfer: dt });
  };
  await drop('manta.stl', stl);
  await page.waitForFunction(() => /manta\.stl: \d+ triangles/.test(document.querySelector('#status').textContent), null, { timeout: 10000 });
  assert.match(await page.locator('#status').innerText(), /valid hull/);
  assert.match(await page.locator('#confidence').innerText(), /STL, not a design/);
  assert.equal(await page.getByTestId('ld-value').innerText(), '–');
  await drop('junk.stl', Buffer.from('solid junk\nfacet normal 0 0 1\n'));
  await page.waitForFunction(() => /not a readable STL/.test(document.querySelector('[data-testid=error-banner]').textContent), null, { timeout: 10000 });
  assert.equal(await page.evaluate(() => window.glidewright.stl_on_show()), 'manta.stl');
  await page.selectOption('#shape', 'seaglider');
  assert.equal(await page.evaluate(() => window.glidewright.stl_on_show()), undefined);
});

test('the gallery shows every base shape and picks one', async () => {
  const buttons = page.getByTestId('gallery').locator('button');
  assert.equal(await buttons.count(), 20);
  await page.getByTestId('gallery').locator('button[data-shape=manta_ray]').click();
  assert.equal(await page.getByTestId('shape-picker').inputValue(), 'manta_ray');
  assert.equal(await page.getByTestId('gallery').locator('button[data-shape=manta_ray]').getAttribute('aria-pressed'), 'true');
});

test('at phone width the layout fits, one column, controls in reach', async () => {
  const phone = await browser.newPage({ viewport: { width: 390, height: 844 } });
  phone.on('pageerror', (e) => consoleErrors.push(String(e)));
  phone.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  await phone.goto(url);
  await phone.waitForFunction(() => window.glidewrightModelReady !== undefined, null, { timeout: 30000 });
  const overflow = await phone.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  assert.ok(overflow <= 0, `the page is ${overflow} px wider than the phone`);
  for (const id of ['viewer', 'aoa-input', 'optimize-button', 'ld-value']) {
    const b = await phone.getByTestId(id).boundingBox();
    assert.ok(b && b.x >= 0 && b.x + b.width <= 391, `${id} is off screen: ${JSON.stringify(b)}`);
  }
  await phone.screenshot({ path: join(shots, 'phone.png'), fullPage: true });
  await phone.close();
});

test('both wasm builds agree with native (1e-6, simd128 2e-6), and their speed', async () => {
  const bin = process.env.GLIDEWRIGHT_BIN || join(root, 'target', 'release', 'glidewright');
  const shapes = JSON.parse(spawnSync(bin, ['shapes', 'list', '--json'], { encoding: 'utf8' }).stdout);
  const inputs = shapes.flatMap((s) => [-30, -7.5, 0, 9, 30].map((aoa_deg) => ({ params: s.params, aoa_deg })));
  const native = spawnSync(bin, ['eval', '--model', join(root, 'models')], { input: inputs.map((i) => JSON.stringify(i)).join('\n'), encoding: 'utf8' })
    .stdout.trim().split('\n').map((l) => JSON.parse(l));
  const result = await page.evaluate(async (inputs) => {
    const { wasmUrl } = await import('./simd.js');
    const [json, weights] = await Promise.all([fetch('models/surrogate.json').then((r) => r.text()), fetch('models/surrogate.safetensors').then((r) => r.arrayBuffer())]);
    const builds = {};
    for (const build of ['simd128', 'relaxed']) {
      // A query makes a module instance of the glue of its own, with this build loaded into it.
      const wasm = await import(`./pkg/glidewright_web.js?build=${build}`);
      await wasm.default({ module_or_path: wasmUrl(build) });
      const model = new wasm.Model(json, new Uint8Array(weights));
      const predictions = model.predict(inputs);
      // Best of five rounds, as the native benchmark does, so a busy machine's pauses count less.
      const speed = (batch, repeats) => {
        // A whole round first, so the engine has tiered the module up before the timing.
        model.run_batches(batch, repeats);
        let best = 0;
        for (let round = 0; round < 5; round++) {
          const t0 = performance.now();
          model.run_batches(batch, repeats);
          best = Math.max(best, batch * repeats / ((performance.now() - t0) / 1000));
        }
        return best;
      };
      builds[build] = { predictions, batch1: speed(1, 2000), batch64: speed(64, 160) };
    }
    return { builds, loaded: window.glidewrightWasmBuild };
  }, inputs);
  for (const [build, r] of Object.entries(result.builds)) {
    let worst = 0;
    for (let i = 0; i < inputs.length; i++) {
      for (const k of ['cd', 'cl', 'cm']) {
        const [a, b] = [native[i][k], r.predictions[i][k]];
        worst = Math.max(worst, Math.abs(a - b) / Math.max(1, Math.abs(a)));
      }
    }
    console.log(`wasm (${build}) vs native: worst difference ${worst.toExponential(2)} over ${inputs.length} inputs; ${r.batch1.toFixed(0)} evaluations/s at batch 1, ${r.batch64.toFixed(0)} at batch 64`);
    // The relaxed build fuses each multiply-add as native does (bit for bit so far); simd128 has
    // no fused multiply-add, so every product rounds once more: 4.4e-7 on the 64-wide model
    // without the hull features, 1.04e-6 on the 48-wide one with them (whose centroid inputs
    // run to 5 spreads from their mean).
    const bound = build === 'relaxed' ? 1e-6 : 2e-6;
    assert.ok(worst <= bound, `wasm (${build}) and native differ by ${worst} (bound ${bound})`);
  }
  // Chromium has run relaxed SIMD since version 114: the page must have seen it (else the
  // probe module in www/simd.js is wrong and every browser gets the slower build).
  assert.equal(result.loaded, 'relaxed');
});

test('the hull features a model may take come out the same in wasm as natively', async () => {
  const bin = process.env.GLIDEWRIGHT_BIN || join(root, 'target', 'release', 'glidewright');
  const shapes = JSON.parse(spawnSync(bin, ['shapes', 'list', '--json'], { encoding: 'utf8' }).stdout);
  const inputs = shapes.flatMap((s) => [-20, 0, 7.5].map((aoa_deg) => ({ params: s.params, aoa_deg })));
  const native = spawnSync(bin, ['eval', '--hull-features', '--model', join(root, 'models')], { input: inputs.map((i) => JSON.stringify(i)).join('\n'), encoding: 'utf8' })
    .stdout.trim().split('\n').map((l) => JSON.parse(l).hull_features);
  const wasm = await page.evaluate(async (inputs) => {
    const { wasmUrl } = await import('./simd.js');
    const glue = await import('./pkg/glidewright_web.js?build=features');
    await glue.default({ module_or_path: wasmUrl(window.glidewrightWasmBuild || 'relaxed') });
    return glue.hull_features(inputs);
  }, inputs);
  assert.equal(wasm.length, inputs.length);
  let worst = 0;
  for (let i = 0; i < inputs.length; i++) {
    assert.equal(wasm[i].length, native[i].length, `row ${i}`);
    for (let k = 0; k < native[i].length; k++) {
      worst = Math.max(worst, Math.abs(wasm[i][k] - native[i][k]) / Math.max(1, Math.abs(native[i][k])));
    }
  }
  // The same f32 kernel on both sides (its last steps in f64, rounded back to f32).
  assert.ok(worst < 1e-9, `hull features differ by ${worst}`);
  // And every base shape has them all, finite.
  assert.ok(native.every((f) => f.every(Number.isFinite)));
});

test('with ?simd=simd128 the page runs the simd128 build', async () => {
  const other = await secondPage(`${url}?simd=simd128`);
  assert.equal(await other.evaluate(() => window.glidewrightWasmBuild), 'simd128');
  assert.match(await other.getByTestId('ld-value').innerText(), /^-?\d+\.\d\d$/);
  await other.close();
});

test('once loaded, the designer works offline (server stopped)', async () => {
  await page.evaluate(() => navigator.serviceWorker.ready);
  await page.waitForFunction(() => navigator.serviceWorker.controller !== null, null, { timeout: 10000 });
  server.kill();
  await new Promise((r) => server.once('exit', r));
  await page.reload();
  await page.waitForFunction(() => window.glidewrightModelReady === true && window.glidewrightFrames > 0, null, { timeout: 30000 });
  const s = await canvasStats();
  assert.ok(s.covered > 0.02, 'offline, the canvas is blank');
  assert.match(await page.getByTestId('ld-value').innerText(), /^-?\d+\.\d\d$/);
  startServer();
  await waitForServer(url);
});

test('no errors in the console', () => {
  assert.deepEqual(consoleErrors, []);
});
