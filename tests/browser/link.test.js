// The glider link panel in headless Chromium against `glidewright glider-sim --ws`: a fake
// `navigator.serial`, injected with addInitScript, whose port's streams are bridged to the
// simulator's WebSocket (Chromium has no virtual serial device). The panel connects, reads the
// parameters, writes one (acked), refuses an out-of-range value without sending it, records a
// dive, plots it, downloads its CSV, measures its glide, shows the design's trim, and says so
// clearly when the line is garbled or the port goes away. The console stays clean throughout.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { spawn } from 'node:child_process';
import { createInterface } from 'node:readline';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';
import { waitForServer, fakeSerial, launchChromium, pageCollectingErrors } from './harness.js';
import { PNG } from 'pngjs';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const bin = process.env.GLIDEWRIGHT_BIN || join(root, 'target', 'release', 'glidewright');
const port = 19000 + Math.floor(Math.random() * 1000);
const url = `http://127.0.0.1:${port}/`;
// Simulated seconds per real second: a dive to 2 m takes a few seconds of the test.
const SPEEDUP = 10;
let server, sim, browser, page, wsUrl;
const consoleErrors = [];


/** Starts the simulator on a free WebSocket port and returns the `ws: URL` it prints. */
function startSimulator() {
  sim = spawn(bin, ['glider-sim', '--ws', '0', '--no-pty', '--speedup', String(SPEEDUP)], { stdio: ['ignore', 'pipe', 'inherit'] });
  return new Promise((resolve, reject) => {
    const lines = createInterface({ input: sim.stdout });
    lines.on('line', (line) => { if (line.startsWith('ws: ')) resolve(line.slice(4).trim()); });
    sim.on('exit', (code) => reject(new Error(`glider-sim exited (${code}) before printing its URL`)));
    setTimeout(() => reject(new Error('glider-sim printed no ws: URL in 10 s')), 10000);
  });
}

before(async () => {
  wsUrl = await startSimulator();
  server = spawn(bin, ['serve', '--dir', join(root, 'www'), '--models', join(root, 'models'), '--port', String(port)], { stdio: 'inherit' });
  await waitForServer(url);
  browser = await launchChromium(chromium);
  page = await pageCollectingErrors(browser, { viewport: { width: 1280, height: 900 }, acceptDownloads: true }, consoleErrors);
  await page.addInitScript(fakeSerial, wsUrl);
});

after(async () => {
  await browser?.close();
  server?.kill();
  sim?.kill();
});

const testid = (id) => page.getByTestId(id);
const text = (id) => testid(id).innerText();
const waitFor = (fn, arg, timeout = 15000) => page.waitForFunction(fn, arg, { timeout });

test('the panel connects at the chosen baud rate and reads every parameter', async () => {
  await page.goto(url);
  await waitFor(() => window.glidewrightSerialReady === true, null, 30000);
  assert.equal(await testid('serial-abort').isHidden(), true, 'no abort button before connecting');
  await page.selectOption('[data-testid=serial-baud]', '57600');
  await testid('serial-connect').click();
  await waitFor(() => /Connected to .*-sim \(a simulated glider\)/.test(document.querySelector('[data-testid=serial-status]').textContent));
  assert.equal(await page.evaluate(() => window.fakeSerial.baudRate), 57600);
  assert.equal(await testid('serial-abort').isVisible(), true, 'abort shows while connected');
  await waitFor(() => document.querySelector('[data-testid=serial-params]').dataset.complete === 'true');
  const rows = await page.locator('[data-testid=serial-params] tbody tr').count();
  assert.equal(rows, 16);
  assert.equal(await text('param-value-shifter_mm'), '80');
  assert.equal(await text('param-value-dive_depth_m'), '2');
  assert.match(await text('serial-device'), /Firmware\s+.*-sim \(simulated\)/);
  console.log(`device: ${(await text('serial-device')).replaceAll('\n', ' ')}`);
});

test('a parameter is written and acknowledged', async () => {
  await testid('param-input-dive_depth_m').fill('2.5');
  await testid('param-write-dive_depth_m').click();
  await waitFor(() => /acked: 2.5 m/.test(document.querySelector('[data-testid=param-status-dive_depth_m]').textContent));
  assert.equal(await text('param-value-dive_depth_m'), '2.5');
});

test('the parameters back up to a file and restore from one, the plan shown first, nothing refused sent', async () => {
  const [download] = await Promise.all([page.waitForEvent('download'), testid('serial-backup').click()]);
  const backup = JSON.parse(readFileSync(await download.path(), 'utf8'));
  assert.equal(backup.format, 'glidewright-params/1');
  assert.equal(backup.params.dive_depth_m, 2.5, 'the backup holds the value written before');
  assert.equal(backup.params.firmware_version, undefined, 'a read-only parameter in the backup');
  // An edited file: one change, one value out of range, one name of another firmware.
  const edited = { ...backup, params: { ...backup.params, dive_depth_m: 3.5, shifter_mm: 500, warp_drive: 1 } };
  const writes = await page.evaluate(() => window.fakeSerial.writes);
  await testid('serial-restore-file').setInputFiles({ name: 'edited.json', mimeType: 'application/json', buffer: Buffer.from(JSON.stringify(edited)) });
  await waitFor(() => !document.querySelector('[data-testid=serial-restore]').hidden);
  assert.match(await text('serial-restore-summary'), /edited\.json .*1 change to send; 2 lines the glider would refuse, not sent/);
  assert.match(await text('restore-dive_depth_m'), /2\.5 m\s+3\.5 m\s+will be sent/);
  assert.match(await text('restore-shifter_mm'), /not sent: it must be from 0 to 160/);
  assert.match(await text('restore-warp_drive'), /no such parameter/);
  assert.match(await text('restore-roll_deg'), /no change/);
  await page.waitForTimeout(300);
  assert.equal(await page.evaluate(() => window.fakeSerial.writes), writes, 'something was sent before Send');
  await testid('serial-restore-send').click();
  await waitFor(() => /acked: 3.5 m/.test(document.querySelector('[data-testid=param-status-dive_depth_m]').textContent));
  assert.equal(await text('param-value-shifter_mm'), '80', 'the refused value reached the glider');
  // A file that is not a backup: said, nothing planned.
  await testid('serial-restore-file').setInputFiles({ name: 'notes.json', mimeType: 'application/json', buffer: Buffer.from('{"hello": 1}') });
  await waitFor(() => /notes\.json: this file is not a parameter backup/.test(document.querySelector('[data-testid=serial-message]').textContent));
  assert.equal(await testid('serial-restore').isHidden(), true);
});

test('an out-of-range value is refused with a message and nothing is sent', async () => {
  // Let every answer arrive, so that nothing is due to be resent.
  await page.waitForTimeout(800);
  const before = await page.evaluate(() => window.fakeSerial.written);
  await testid('param-input-shifter_mm').fill('500');
  assert.match(await text('param-status-shifter_mm'), /must be from 0 to 160/, 'flagged while typing');
  await testid('param-write-shifter_mm').click();
  assert.match(await text('param-status-shifter_mm'), /shifter_mm = 500 mm refused, nothing sent: it must be from 0 to 160/);
  assert.match(await text('serial-message'), /refused, nothing sent/);
  await page.waitForTimeout(800);
  assert.equal(await page.evaluate(() => window.fakeSerial.written), before, 'no byte went to the glider');
  assert.equal(await text('param-value-shifter_mm'), '80');
});

test('a recorded dive is plotted, downloads as CSV and gives its measured glide', async () => {
  await testid('serial-record').click();
  assert.equal(await text('serial-record'), 'Stop recording');
  // One click shows what is ready and sends nothing; the dive starts on the confirmation.
  const before = await page.evaluate(() => window.fakeSerial.written);
  await testid('serial-start-dive').click();
  assert.equal(await testid('serial-dive-check').isVisible(), true);
  const checklist = await text('serial-dive-checklist');
  assert.match(checklist, /every parameter read from the glider/);
  assert.match(checklist, /– depth zeroed at the surface/, 'depth was never zeroed here');
  await page.waitForTimeout(300);
  assert.equal(await page.evaluate(() => window.fakeSerial.written), before, 'a byte went to the glider before the confirmation');
  await testid('serial-dive-ok').click();
  await waitFor(() => /start-dive: accepted/.test(document.querySelector('[data-testid=serial-message]').textContent));
  // Down to 2.5 m and back at ten times real time.
  await waitFor(() => document.querySelector('[data-testid=serial-state]').textContent === 'descending');
  await waitFor(() => document.querySelector('[data-testid=serial-state]').textContent === 'ascending', null, 60000);
  await waitFor(() => /surfaced|idle/.test(document.querySelector('[data-testid=serial-state]').textContent), null, 60000);
  await testid('serial-record').click();
  const logged = await text('serial-log-status');
  console.log(`dive log: ${logged}`);
  assert.match(logged, /recorded \d+ samples/);

  // The plots: three panels of orange curves.
  const png = PNG.sync.read(await testid('serial-plots').screenshot());
  const third = Math.floor(png.width / 3);
  const orange = [0, 0, 0];
  for (let y = 0; y < png.height; y++) {
    for (let x = 0; x < png.width; x++) {
      const i = 4 * (y * png.width + x);
      if (png.data[i] > 200 && png.data[i + 1] > 140 && png.data[i + 1] < 200 && png.data[i + 2] < 90) orange[Math.min(2, Math.floor(x / third))]++;
    }
  }
  console.log(`plot curve pixels (depth, pitch, shifter): ${orange.join(', ')}`);
  assert.ok(orange.every((n) => n > 100), `every panel has a curve: ${orange}`);

  const [download] = await Promise.all([page.waitForEvent('download'), testid('serial-csv').click()]);
  const chunks = [];
  for await (const c of await download.createReadStream()) chunks.push(c);
  const csv = Buffer.concat(chunks).toString().trim().split('\n');
  assert.equal(csv[0], 'time_s,time_ms,depth_m,pitch_deg,roll_deg,heading_deg,shifter_mm,pump_ml,battery_v,state');
  assert.ok(csv.length > 100, `${csv.length - 1} rows`);
  const rows = csv.slice(1).map((l) => l.split(','));
  const deepest = Math.max(...rows.map((r) => Number(r[2])));
  console.log(`CSV: ${rows.length} rows, deepest ${deepest.toFixed(2)} m`);
  assert.ok(deepest > 2.4, `the dive reached its depth: ${deepest}`);
  assert.ok(rows.some((r) => r[9] === 'descending') && rows.some((r) => r[9] === 'ascending'));

  await testid('serial-hspeed').fill('0.25');
  await testid('serial-measure').click();
  await waitFor(() => document.querySelector('[data-testid=serial-glide-table]'));
  const glide = await text('serial-glide');
  console.log(`measured glide: ${glide.replaceAll('\n', ' | ')}`);
  assert.match(glide, /descent 1/);
  assert.match(glide, /by hand/);
  assert.match(await text('serial-ld-compare'), /Effective L\/D \d+\.\d\d measured/);
  // No trim was sent on this connection: the page says which design it holds the dive against.
  assert.match(await text('serial-ld-compare'), /for the design on show \(.+; no trim was sent\)/);
  // Without a speed by hand, the model's angle of attack turns pitch into the glide path.
  await testid('serial-hspeed').fill('');
  await testid('serial-measure').click();
  const model = await text('serial-glide');
  console.log(`measured glide, model speed: ${model.replaceAll('\n', ' | ')}`);
  assert.match(model, /m\/s \(model\)/);
});

test('trim from design shows the setpoints and sends them only after the confirmation', async () => {
  await waitFor(() => window.glidewrightModelReady === true, null, 30000);
  // A design the paper's shifter can trim (as the designer's own glide test flies it).
  await page.selectOption('#shape', 'seaglider');
  await testid('aoa-input').fill('10');
  await testid('aoa-input').dispatchEvent('change');
  await testid('serial-trim').click();
  const shown = await text('serial-trim-result');
  console.log(`trim: ${shown.replaceAll('\n', ' | ')}`);
  assert.match(shown, /shifter_mm\s+\d+\.\d mm/);
  assert.match(shown, /pump_ml\s+-48\.8 ml/);
  assert.match(shown, /descent_shift_mm/);
  const before = await page.evaluate(() => window.fakeSerial.written);
  await testid('serial-trim-send').click();
  assert.equal(await testid('serial-trim-confirm').isVisible(), true);
  await page.waitForTimeout(300);
  assert.equal(await page.evaluate(() => window.fakeSerial.written), before, 'nothing sent before the confirmation');
  await testid('serial-trim-ok').click();
  await waitFor(() => /acked: -48.8 ml/.test(document.querySelector('[data-testid=param-status-descent_pump_ml]').textContent));
  assert.match(await text('param-status-pump_ml'), /acked/);
});

test('garbled bytes and a lost port are said plainly', async () => {
  await page.evaluate(() => window.fakeSerial.inject([0x05, 0xde, 0xad, 0xbe, 0xef, 0x00, 0x33, 0x00]));
  await waitFor(() => /damaged frame/.test(document.querySelector('[data-testid=serial-message]').textContent));
  await page.evaluate(() => window.fakeSerial.unplug());
  await waitFor(() => /Disconnected: the port failed/.test(document.querySelector('[data-testid=serial-status]').textContent));
  assert.match(await text('serial-message'), /The glider is disconnected/);
  assert.equal(await testid('serial-abort').isHidden(), true);
  assert.equal(await testid('serial-connect').isVisible(), true);
});

test('the chooser lists Teensy boards; a granted port comes back after a replug and a reload, without the chooser', async () => {
  const connected = () => /Connected to .*-sim/.test(document.querySelector('[data-testid=serial-status]').textContent);
  assert.deepEqual(await page.evaluate(() => window.fakeSerial.requestOptions), { filters: [{ usbVendorId: 0x16c0 }] });
  // The glider unplugged mid-session (the test before) is taken back when it returns.
  await page.evaluate(() => window.fakeSerial.replug());
  await waitFor(connected);
  assert.equal(await page.evaluate(() => window.fakeSerial.requests), 1, 'the replug opened the chooser');
  // After a reload the granted port is offered again, at the rate that last connected.
  await page.reload();
  await waitFor(() => window.glidewrightSerialReady === true, null, 30000);
  await waitFor(() => !document.querySelector('[data-testid=serial-reconnect]').hidden);
  assert.equal(await page.inputValue('[data-testid=serial-baud]'), '57600');
  assert.match(await text('serial-status'), /allowed before is plugged in/);
  await testid('serial-reconnect').click();
  await waitFor(connected);
  assert.equal(await page.evaluate(() => window.fakeSerial.requests), 0, 'the reconnect opened the chooser');
  assert.equal(await page.evaluate(() => window.fakeSerial.baudRate), 57600);
  // "show all ports" asks the chooser without the filter.
  await testid('serial-disconnect').click();
  await waitFor(() => !document.querySelector('[data-testid=serial-reconnect]').hidden);
  await testid('serial-all-ports').check();
  await testid('serial-connect').click();
  await waitFor(connected);
  assert.deepEqual(await page.evaluate(() => window.fakeSerial.requestOptions), {});
});

test('the glider says what a power cycle would lose, and Save to glider keeps it', async () => {
  await testid('param-input-surface_wait_s').fill('12');
  await testid('param-write-surface_wait_s').click();
  await waitFor(() => /acked: 12 s/.test(document.querySelector('[data-testid=param-status-surface_wait_s]').textContent));
  await waitFor(() => /not saved to the glider \(surface_wait_s\)/.test(document.querySelector('[data-testid=serial-unsaved]').textContent));
  assert.equal(await testid('serial-save').isEnabled(), true);
  await testid('serial-save').click();
  await waitFor(() => /save: accepted/.test(document.querySelector('[data-testid=serial-message]').textContent));
  await waitFor(() => /Every value set here is saved/.test(document.querySelector('[data-testid=serial-unsaved]').textContent));
});

test('the simulated glider in the page flies a whole dive with no native process', async () => {
  const state = () => document.querySelector('[data-testid=serial-state]').textContent;
  await testid('serial-disconnect').click();
  // No native process from here on: the simulator the other tests talk to is stopped.
  const exited = new Promise((resolve) => sim.once('exit', resolve));
  sim.kill();
  await exited;
  const written = await page.evaluate(() => window.fakeSerial.written);
  await page.selectOption('[data-testid=serial-sim-speed]', '30');
  await testid('serial-simulated').click();
  await waitFor(() => /Connected to .*-sim \(a simulated glider\)/.test(document.querySelector('[data-testid=serial-status]').textContent));
  await waitFor(() => document.querySelector('[data-testid=serial-params]').dataset.complete === 'true');
  await testid('param-input-dive_depth_m').fill('2');
  await testid('param-write-dive_depth_m').click();
  await waitFor(() => /acked: 2 m/.test(document.querySelector('[data-testid=param-status-dive_depth_m]').textContent));
  // Zeroed at the surface; not homed, which the simulator does not need (and a dive asked for
  // while homing would be refused).
  await testid('serial-zero-depth').click();
  await waitFor(() => /zero-depth: accepted/.test(document.querySelector('[data-testid=serial-message]').textContent));
  await testid('serial-start-dive').click();
  await testid('serial-dive-ok').click();
  await waitFor(() => /start-dive: accepted/.test(document.querySelector('[data-testid=serial-message]').textContent));
  const seen = [];
  const deadline = Date.now() + 60000;
  while (Date.now() < deadline && !(seen.includes('ascending') && seen.at(-1) === 'idle')) {
    const s = await page.evaluate(state);
    if (s && seen.at(-1) !== s) seen.push(s);
    await page.waitForTimeout(50);
  }
  console.log(`simulated dive in the page: ${seen.join(' -> ')}`);
  assert.deepEqual(seen.slice(-4), ['pumping', 'ascending', 'surfaced', 'idle'].slice(seen.includes('surfaced') ? 0 : 1));
  assert.ok(seen.includes('descending'), seen.join(', '));
  assert.equal(await page.evaluate(() => window.fakeSerial.written), written, 'no byte went to the (stopped) native simulator');
});

test('a power cycle of the simulated glider keeps what was saved and loses what was not', async () => {
  const value = (name) => page.evaluate((n) => document.querySelector(`[data-testid=param-value-${n}]`).textContent, name);
  await testid('serial-save').click();
  await waitFor(() => /save: accepted/.test(document.querySelector('[data-testid=serial-message]').textContent));
  await testid('param-input-surface_wait_s').fill('30');
  await testid('param-write-surface_wait_s').click();
  await waitFor(() => /acked: 30 s/.test(document.querySelector('[data-testid=param-status-surface_wait_s]').textContent));
  await testid('serial-power-cycle').click();
  await waitFor(() => /saved parameters loaded from its store/.test(document.querySelector('[data-testid=serial-message]').textContent));
  await waitFor(() => /Connected to .*\(a simulated glider\)/.test(document.querySelector('[data-testid=serial-status]').textContent));
  await waitFor(() => document.querySelector('[data-testid=serial-params]').dataset.complete === 'true');
  assert.equal(await value('dive_depth_m'), '2', 'saved before the power cycle');
  assert.equal(await value('surface_wait_s'), '10', 'set after the save: back to the default');
  await testid('serial-disconnect').click();
});

test('no errors in the console', () => {
  assert.deepEqual(consoleErrors, []);
});
