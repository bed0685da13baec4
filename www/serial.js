// The glider link panel: Web Serial in and out, drawing only. The protocol (frames, checksums,
// the parameter table's checks, acks and resends), the dive log, the trim-to-parameter mapping
// and the measured glide run in the wasm module's `Link` (crates/web/src/link.rs); this file
// moves bytes between the port's streams and that object, and shows what it reports.

import { canvas2d, plotPanel } from './plot.js';

const BAUDS = [115200, 9600, 57600, 230400, 460800, 921600];
// The boards the firmware runs on, as the port chooser's USB filters: PJRC's vendor id (every
// Teensy, whose USB serial is the glider's link). "show all ports" drops them, for an adapter
// or a board of another maker.
const BOARDS = [{ usbVendorId: 0x16c0 }];
const BAUD_KEY = 'glidewright-serial-baud';
const TICK_MS = 20;

const $ = (id) => document.getElementById(id);

function el(tag, props = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(props)) {
    if (k === 'dataset') Object.assign(e.dataset, v);
    else if (k in e) e[k] = v;
    else e.setAttribute(k, v);
  }
  e.append(...children);
  return e;
}

const fmt = (x, digits = 2) => (x === null || x === undefined || Number.isNaN(x) ? '–' : Number(x).toFixed(digits));

// --- Plots ------------------------------------------------------------------------------------

function drawPlots(canvas, series) {
  if (!canvas.clientWidth || !canvas.clientHeight) return;
  const { ctx, w, h } = canvas2d(canvas);
  const third = w / 3;
  const t = series?.t ?? [];
  const span = t.length > 1 ? `${(t[t.length - 1] - t[0]).toFixed(0)} s` : '';
  plotPanel(ctx, [0, 0, third, h], t, series?.depth_m ?? [], { title: 'Depth (down)', xlabel: span, ylabel: 'm', invertY: true });
  plotPanel(ctx, [third, 0, third, h], t, series?.pitch_deg ?? [], { title: 'Pitch', xlabel: span, ylabel: 'deg' });
  plotPanel(ctx, [2 * third, 0, third, h], t, series?.shifter_mm ?? [], { title: 'Shifter position', xlabel: span, ylabel: 'mm' });
}

// --- The simulated glider ----------------------------------------------------------------------

// `glider` (the wasm module's SimulatedGlider) as a Web Serial port: the same open, readable,
// writable and close, so the panel treats it as any port. It is read every TICK_MS.
function simulatedPort(glider) {
  let timer = 0;
  const port = {
    glider,
    getInfo: () => ({}),
    readable: null,
    writable: null,
    async open() {
      port.readable = new ReadableStream({
        start(controller) {
          timer = setInterval(() => {
            const bytes = glider.read(performance.now());
            if (bytes.length) controller.enqueue(bytes);
          }, TICK_MS);
        },
        cancel() { clearInterval(timer); },
      });
      port.writable = new WritableStream({ write(chunk) { glider.write(chunk); } });
    },
    async close() { clearInterval(timer); glider.disconnected(); },
  };
  return port;
}

// --- The panel -------------------------------------------------------------------------------

/**
 * Wires the panel in `section.link` of index.html. `designer` is the page's wasm `Designer`
 * (for the design's trim, AoA and predicted L/D); `wasm` the initialised wasm module (for
 * `Link`). Never throws: what goes wrong is shown in the panel.
 */
export function initSerialPanel(designer, wasm) {
  try {
    setUp(designer, wasm);
  } catch (e) {
    const message = $('serial-message');
    if (message) { message.textContent = `The glider link could not start: ${e}`; message.hidden = false; }
  }
}

function setUp(designer, wasm) {
  const { Link, SimulatedGlider } = wasm;
  const status = $('serial-status'), message = $('serial-message');
  const connectButton = $('serial-connect'), disconnectButton = $('serial-disconnect'), abortButton = $('serial-abort');
  const baud = $('serial-baud'), connected = $('serial-connected');
  const paramsBody = $('serial-params').querySelector('tbody');
  const plots = $('serial-plots'), recordButton = $('serial-record'), csvLink = $('serial-csv'), logStatus = $('serial-log-status');

  let link = null; // the current (or last) session: the recorded log outlives the port
  let port = null, reader = null, writer = null, timer = 0;
  let writing = Promise.resolve();
  let plotDirty = false;
  let lastTrim = null;
  // What this connection has done that a dive wants first (commands accepted: zero-depth,
  // home-shifter), and the design whose trim went to the glider (the measured glide is held
  // against it, not against whatever the designer shows by then).
  const done = new Set();
  let sentDesign = null;
  let bootNote = ''; // what the simulated glider loaded at its boot, said once it answers
  let spare = null; // a Link that never connects: the table and its checks before any session
  const table = () => link ?? (spare ??= new Link());

  // The Link's refusals are Errors (JsError); their message is the sentence to show.
  const why = (e) => e?.message ?? String(e);
  const say = (text, kind = 'info') => {
    message.textContent = text;
    message.hidden = !text;
    message.className = `note ${kind}`;
  };

  for (const b of BAUDS) baud.append(el('option', { value: String(b), textContent: `${b} baud` }));
  // The rate that last connected, remembered with the browser's grant of the port.
  const remembered = (() => { try { return localStorage.getItem(BAUD_KEY); } catch { return null; } })();
  baud.value = BAUDS.map(String).includes(remembered) ? remembered : '115200';
  const reconnectButton = $('serial-reconnect');
  // A port this page was allowed before (`getPorts`), of a board it knows: offered again
  // without the chooser, and taken back at once when it returns after an unplug mid-session.
  let granted = null;
  let unplugged = null; // the port lost by an unplug while connected
  const isBoard = (p) => BOARDS.some((f) => p.getInfo?.().usbVendorId === f.usbVendorId);
  const offerGranted = async () => {
    if (!('serial' in navigator) || port) return;
    let ports = [];
    try { ports = await navigator.serial.getPorts(); } catch { return; }
    granted = ports.find(isBoard) ?? null;
    reconnectButton.hidden = !granted || !!port;
    // Said after what the status says already (why the last session ended, say).
    const offer = `The glider's port this page was allowed before is plugged in: Reconnect opens it at ${baud.value} baud.`;
    if (granted && !port && !status.textContent.includes(offer)) status.textContent = `${status.textContent.replace(/Not connected:.*$/, '')} ${offer}`.trim();
  };

  if (!('serial' in navigator)) {
    connectButton.disabled = true;
    status.textContent = 'This browser has no Web Serial: use Chromium or Edge, over https or on localhost, for a glider. Simulated glider works here too.';
  }

  // The parameter table, one row a parameter, from the protocol's table.
  const rows = new Map();
  const fillTable = () => {
    const params = table().params();
    paramsBody.replaceChildren(...params.map((p) => {
      const input = el('input', { type: 'number', step: p.integer ? '1' : 'any', disabled: p.read_only, 'aria-label': `New value of ${p.name}`, dataset: { testid: `param-input-${p.name}` } });
      const write = el('button', { type: 'button', textContent: 'Write', disabled: p.read_only, dataset: { testid: `param-write-${p.name}` } });
      const value = el('td', { className: 'num', dataset: { testid: `param-value-${p.name}` } }, p.value === null ? '–' : String(p.value));
      const state = el('td', { className: 'state', dataset: { testid: `param-status-${p.name}` } });
      const row = el('tr', { title: p.description },
        el('td', {}, el('code', {}, p.name)), value, el('td', {}, input, write),
        el('td', {}, p.unit), el('td', { className: 'num' }, `${p.min} … ${p.max}`), state);
      rows.set(p.name, { value, input, state, write });
      const check = () => {
        if (input.value === '') { input.setCustomValidity(''); state.textContent = ''; state.className = 'state'; return true; }
        try { table().check_param(p.name, Number(input.value)); input.setCustomValidity(''); state.textContent = ''; state.className = 'state'; return true; }
        catch (e) { input.setCustomValidity(why(e)); state.textContent = why(e); state.className = 'state error'; return false; }
      };
      input.addEventListener('input', check);
      const send = () => {
        if (!link || !port || input.value === '') return;
        setParam(p.name, Number(input.value));
      };
      write.addEventListener('click', send);
      input.addEventListener('keydown', (e) => { if (e.key === 'Enter') send(); });
      return row;
    }));
  };

  const setState = (name, text, kind) => {
    const row = rows.get(name);
    if (!row) return;
    row.state.textContent = text;
    row.state.className = `state ${kind}`;
  };

  // A set goes through the Link, which refuses what the table does not allow; nothing is sent then.
  const setParam = (name, value) => {
    try {
      link.set_param(name, value);
      setState(name, 'pending…', 'pending');
      return true;
    } catch (e) {
      setState(name, why(e), 'error');
      say(why(e), 'error');
      return false;
    }
  };

  const showDevice = (d) => {
    const s = link.status();
    const t = s.telemetry;
    const rowsOf = [
      ['Firmware', s.device ? `${s.device.firmware}${s.device.simulated ? ' (simulated)' : ''}` : '–'],
      ['Protocol', s.device ? `version ${s.device.protocol_version}` : '–'],
      ['Hardware', s.device ? s.device.capabilities.filter((c) => c !== 'simulated').join(', ') || 'none' : '–'],
      ['State', t ? t.state : '–'],
      ['Depth', t ? `${fmt(t.depth_m)} m` : '–'],
      ['Pitch / roll', t ? `${fmt(t.pitch_deg, 1)}° / ${fmt(t.roll_deg, 1)}°` : '–'],
      ['Shifter / engine', t ? `${fmt(t.shifter_mm, 1)} mm / ${fmt(t.pump_ml, 1)} ml` : '–'],
      ['Battery', t ? `${fmt(t.battery_v)} V` : '–'],
      ['Link', `${s.frames_received} frames, ${s.frame_errors} damaged, ${s.resends} resent${s.silent_ms > 2000 && port ? `; silent for ${(s.silent_ms / 1000).toFixed(0)} s` : ''}`],
    ];
    d.replaceChildren(...rowsOf.flatMap(([k, v]) => [el('dt', {}, k), el('dd', {}, v)]));
    $('serial-state').textContent = t ? t.state : '';
    showUnsaved(s);
  };

  // What a power cycle would lose, from the Link's count of sets since the last save.
  const showUnsaved = (s) => {
    const save = $('serial-save'), note = $('serial-unsaved');
    save.disabled = !port || !s.can_save;
    const n = s.unsaved.length;
    if (!s.device) note.textContent = '';
    else if (!s.can_save) note.textContent = 'This glider keeps no parameters across a power cycle: what is set here lasts until it is switched off.';
    else if (n) note.textContent = `${n} change${n === 1 ? '' : 's'} not saved to the glider (${s.unsaved.join(', ')}): switching it off loses ${n === 1 ? 'it' : 'them'}. Save to glider keeps ${n === 1 ? 'it' : 'them'}.`;
    else note.textContent = 'Every value set here is saved: the glider loads them when it powers up.';
    note.className = `note${n && s.can_save ? ' warn' : ''}`;
  };

  const showLog = () => {
    if (!link) { logStatus.textContent = ''; return; }
    const n = link.log_len();
    logStatus.textContent = link.recording() ? `recording: ${n} samples` : n ? `recorded ${n} samples` : '';
    recordButton.textContent = link.recording() ? 'Stop recording' : 'Record dive';
    recordButton.classList.toggle('recording', link.recording());
    csvLink.classList.toggle('disabled', n === 0);
    $('serial-measure').disabled = n === 0;
  };

  // --- Events from the Link ------------------------------------------------------------------
  const handle = (event) => {
    switch (event.type) {
      case 'connected':
        status.textContent = `Connected to ${event.firmware}${event.simulated ? ' (a simulated glider)' : ''}, protocol ${event.protocol_version}.`;
        status.className = 'ok';
        plotDirty = true;
        say(bootNote);
        bootNote = '';
        try { link.request_all_params(); } catch (e) { say(why(e), 'error'); }
        break;
      case 'incompatible': case 'connect-timeout': case 'table-mismatch': case 'params-incomplete':
        say(event.message, 'error');
        break;
      case 'param': {
        const row = rows.get(event.name);
        if (row) row.value.textContent = String(event.value);
        break;
      }
      case 'params-complete':
        $('serial-params').dataset.complete = 'true';
        break;
      case 'set-acked': {
        const row = rows.get(event.name);
        if (row) { row.value.textContent = String(event.value); row.input.value = ''; }
        setState(event.name, `acked: ${event.value} ${event.unit}`, 'ok');
        plotDirty = true; // the unsaved note
        break;
      }
      case 'set-failed':
        setState(event.name, event.superseded ? 'replaced by a newer value' : `failed: ${event.message}`, event.superseded ? 'pending' : 'error');
        if (!event.superseded) say(event.message, 'error');
        break;
      case 'command-acked':
        say(event.message, event.result === 'accepted' ? 'ok' : 'warn');
        if (event.result === 'accepted') done.add(event.command);
        plotDirty = true; // the unsaved note, after a save
        break;
      case 'command-failed':
        say(event.message, 'error');
        break;
      case 'telemetry':
        plotDirty = true;
        break;
      case 'garbled':
        say(event.message, 'warn');
        break;
      case 'disconnected':
        say(event.message, 'error');
        break;
      default:
        break;
    }
  };

  const drain = () => {
    if (!link) return;
    let events;
    try { events = link.events(); } catch { return; }
    for (const e of events) handle(e);
    showLog();
  };

  // --- Port in and out -----------------------------------------------------------------------
  const flush = () => {
    if (!link || !writer) return;
    const bytes = link.take_outgoing();
    if (!bytes.length) return;
    const w = writer;
    writing = writing.then(() => w.write(bytes)).catch((e) => lost(`writing to the port failed (${e?.message ?? e})`));
  };

  const tick = () => {
    if (!link) return;
    link.poll(performance.now());
    flush();
    drain();
  };

  const readLoop = async (r) => {
    try {
      for (;;) {
        const { value, done } = await r.read();
        if (done) break;
        if (value?.length) { link.push_bytes(value, performance.now()); drain(); }
      }
      if (port) lost('the port closed');
    } catch (e) {
      if (port) lost(`the port failed (${e?.message ?? e})`);
    }
  };

  const showConnected = (on) => {
    connectButton.hidden = on;
    disconnectButton.hidden = !on;
    abortButton.hidden = !on;
    baud.disabled = on;
    connected.hidden = false;
    $('serial-trim-send').disabled = !on || !lastTrim?.sendable;
    for (const b of document.querySelectorAll('[data-command]')) b.disabled = !on;
    $('serial-save').disabled = true; // until the glider says it has a parameter store
    $('serial-start-dive').disabled = !on;
    $('serial-simulated').hidden = on;
    $('serial-sim-speed').hidden = on;
    $('serial-power-cycle').hidden = !on || !port?.glider;
    // A new connection may be another glider: what was done and sent was done to this one.
    if (!on) { done.clear(); sentDesign = null; $('serial-dive-check').hidden = true; }
    for (const { write, input } of rows.values()) write.disabled = !on || input.disabled;
  };

  // Tears the session down; `why` says what happened (null: the user disconnected).
  const close = async (why) => {
    const [p, r, w] = [port, reader, writer];
    port = reader = writer = null;
    clearInterval(timer);
    if (link) { link.disconnected(why ?? 'disconnected by you'); drain(); }
    showConnected(false);
    status.textContent = why ? `Disconnected: ${why}.` : 'Disconnected.';
    status.className = why ? 'error' : '';
    try { await r?.cancel(); } catch { /* already gone */ }
    try { r?.releaseLock(); } catch { /* already gone */ }
    try { await w?.close(); } catch { /* already gone */ }
    try { w?.releaseLock(); } catch { /* already gone */ }
    try { await p?.close(); } catch { /* already gone */ }
  };
  const lost = (why) => { if (port) { unplugged = port; close(why).then(offerGranted); } };

  // Opens `chosen` at the chosen rate and starts a session on it.
  const openPort = async (chosen) => {
    const baudRate = Number(baud.value);
    status.textContent = `Opening the port at ${baudRate} baud…`;
    try {
      await chosen.open({ baudRate });
    } catch (e) {
      status.textContent = 'Not connected.';
      say(`The port would not open at ${baudRate} baud: ${e?.message ?? e} (is another program using it?)`, 'error');
      return;
    }
    if (!chosen.glider) try { localStorage.setItem(BAUD_KEY, String(baudRate)); } catch { /* private mode: not remembered */ }
    port = chosen;
    unplugged = null;
    reconnectButton.hidden = true;
    link = new Link();
    fillTable();
    delete $('serial-params').dataset.complete;
    try {
      writer = port.writable.getWriter();
      reader = port.readable.getReader();
    } catch (e) {
      close(`the port's streams are unusable (${e?.message ?? e})`);
      return;
    }
    link.connect();
    status.textContent = `Port open at ${baudRate} baud; waiting for the glider to say hello…`;
    status.className = '';
    showConnected(true);
    readLoop(reader);
    timer = setInterval(tick, TICK_MS);
    tick();
  };

  connectButton.addEventListener('click', async () => {
    say('');
    let chosen;
    const all = $('serial-all-ports').checked;
    try {
      chosen = await navigator.serial.requestPort(all ? {} : { filters: BOARDS });
    } catch (e) {
      const none = e?.name === 'NotFoundError';
      say(none ? `No port was chosen.${all ? '' : ' The chooser lists Teensy boards only: tick "show all ports" for another adapter.'}` : `No port: ${e?.message ?? e}`, none ? 'info' : 'error');
      return;
    }
    await openPort(chosen);
  });
  reconnectButton.addEventListener('click', () => { say(''); if (granted && !port) openPort(granted); });
  // The simulated glider: a new one at rest on each click, at the chosen speed.
  const simSpeed = $('serial-sim-speed');
  $('serial-simulated').addEventListener('click', () => {
    say('');
    if (port) return;
    openPort(simulatedPort(new SimulatedGlider(Number(simSpeed.value))));
  });
  // Off and on: the port goes (as a glider's USB does), the glider boots on what it saved.
  $('serial-power-cycle').addEventListener('click', async () => {
    const glider = port?.glider;
    if (!glider) return;
    await close('the simulated glider was switched off');
    bootNote = `${glider.power_cycle()} The table shows what it holds now.`;
    await openPort(simulatedPort(glider));
  });
  disconnectButton.addEventListener('click', () => close(null).then(offerGranted));
  if ('serial' in navigator) {
    navigator.serial.addEventListener('disconnect', (e) => {
      if (port && e.target === port) { unplugged = port; lost('the glider was unplugged'); }
    });
    // A replug: the port lost mid-session is taken back; any other granted board is offered.
    navigator.serial.addEventListener('connect', (e) => {
      if (port) return;
      if (unplugged && e.target === unplugged) { say('The glider is back: reconnecting…'); openPort(unplugged); } else offerGranted();
    });
  }

  $('serial-read').addEventListener('click', () => {
    if (!link) return;
    delete $('serial-params').dataset.complete;
    try { link.request_all_params(); say('Reading every parameter…'); } catch (e) { say(why(e), 'error'); }
  });
  // --- Backup and restore ------------------------------------------------------------------
  // The file is the Link's; a restore shows its plan (every line, what is sent and what is not,
  // and why) and sends only the changes, only after Send.
  const backup = $('serial-backup');
  backup.addEventListener('click', (e) => {
    let text;
    try { text = (link ?? table()).backup_file(); } catch (err) { e.preventDefault(); say(why(err), 'warn'); return; }
    URL.revokeObjectURL(backup.href);
    backup.href = URL.createObjectURL(new Blob([text], { type: 'application/json' }));
  });
  const restore = $('serial-restore');
  let restoreSends = [];
  $('serial-restore-file').addEventListener('change', async (e) => {
    const file = e.target.files[0];
    e.target.value = '';
    if (!file) return;
    restore.hidden = true;
    restoreSends = [];
    let plan;
    try { plan = (link ?? table()).restore_plan(await file.text()); } catch (err) { say(`${file.name}: ${why(err)}`, 'error'); return; }
    const value = (v, unit) => (v === null || v === undefined ? '–' : `${v} ${unit}`.trim());
    $('serial-restore-plan').replaceChildren(
      el('thead', {}, el('tr', {}, ...['Parameter', 'On the glider', 'In the file', ''].map((h) => el('th', {}, h)))),
      el('tbody', {}, ...plan.lines.map((l) => el('tr', { className: `restore-${l.status.kind}`, dataset: { testid: `restore-${l.name}` } },
        el('td', {}, el('code', {}, l.name)), el('td', { className: 'num' }, value(l.current, l.unit)),
        el('td', { className: 'num' }, value(l.restored, l.unit)),
        el('td', { className: l.reason && l.status.kind !== 'not-in-file' ? 'error' : 'note' },
          l.status.kind === 'change' ? 'will be sent' : l.status.kind === 'same' ? 'no change' : l.reason)))),
    );
    restoreSends = plan.sends;
    const problems = plan.problems;
    $('serial-restore-summary').textContent = `${file.name} (from ${plan.firmware}): ${restoreSends.length} change${restoreSends.length === 1 ? '' : 's'} to send`
      + `${problems ? `; ${problems} line${problems === 1 ? '' : 's'} the glider would refuse, not sent` : ''}.`;
    const send = $('serial-restore-send');
    send.textContent = `Send ${restoreSends.length} change${restoreSends.length === 1 ? '' : 's'}`;
    send.disabled = !restoreSends.length || !port;
    restore.hidden = false;
  });
  $('serial-restore-cancel').addEventListener('click', () => { restore.hidden = true; restoreSends = []; });
  $('serial-restore-send').addEventListener('click', () => {
    restore.hidden = true;
    if (!link || !port) { say('Connect to a glider first.', 'warn'); return; }
    const sent = restoreSends.filter(([name, value]) => setParam(name, value)).length;
    restoreSends = [];
    tick();
    say(`${sent} parameter${sent === 1 ? '' : 's'} of the backup sent; the table shows their acks.`);
  });

  const command = (kind) => {
    if (!link || !port) return;
    try { link.command(kind); tick(); say(`${kind} sent…`); } catch (e) { say(why(e), 'error'); }
  };
  for (const b of document.querySelectorAll('[data-command]')) b.addEventListener('click', () => command(b.dataset.command));
  abortButton.addEventListener('click', () => command('abort'));
  // A dive starts after a look at what is ready: one click never sends the glider down.
  const diveCheck = $('serial-dive-check');
  $('serial-start-dive').addEventListener('click', () => {
    if (!link || !port) return;
    const checks = [
      [$('serial-params').dataset.complete === 'true', 'every parameter read from the glider (Read all parameters)'],
      [done.has('zero-depth'), 'depth zeroed at the surface (Zero depth)'],
      [done.has('home-shifter'), 'the shifter homed (Home shifter)'],
      [sentDesign !== null, sentDesign ? `the trim of ${sentDesign.label} at ${sentDesign.aoa}° sent` : 'a design\'s trim sent (Trim, below)'],
      [true, 'Abort is at the top of this panel, and surfaces the glider'],
    ];
    $('serial-dive-checklist').replaceChildren(...checks.map(([ok, what]) => el('li', { className: ok ? 'ok' : 'pending' }, `${ok ? '✓' : '–'} ${what}`)));
    diveCheck.hidden = false;
  });
  $('serial-dive-cancel').addEventListener('click', () => { diveCheck.hidden = true; });
  $('serial-dive-ok').addEventListener('click', () => { diveCheck.hidden = true; command('start-dive'); });

  // --- Recording -----------------------------------------------------------------------------
  recordButton.addEventListener('click', () => {
    if (!link) { say('Connect to a glider to record a dive.', 'warn'); return; }
    if (link.recording()) link.stop_recording(); else link.start_recording();
    showLog();
  });
  csvLink.addEventListener('click', (e) => {
    if (!link || link.log_len() === 0) { e.preventDefault(); say('Nothing is recorded yet.', 'warn'); return; }
    URL.revokeObjectURL(csvLink.href);
    csvLink.href = URL.createObjectURL(new Blob([link.log_csv()], { type: 'text/csv' }));
  });

  const frame = () => {
    if (plotDirty && link) {
      plotDirty = false;
      drawPlots(plots, link.plot());
      showDevice($('serial-device'));
      plots.dataset.samples = String(link.status().frames_received);
    }
    requestAnimationFrame(frame);
  };
  requestAnimationFrame(frame);
  new ResizeObserver(() => { if (link) drawPlots(plots, link.plot()); else drawPlots(plots, null); }).observe(plots);

  // --- Trim from design ----------------------------------------------------------------------
  const trimResult = $('serial-trim-result'), trimSend = $('serial-trim-send'), trimConfirm = $('serial-trim-confirm');
  $('serial-trim').addEventListener('click', () => {
    trimConfirm.hidden = true;
    lastTrim = null;
    trimSend.disabled = true;
    let s;
    try {
      const net = Number($('serial-trim-net').value);
      s = designer.glide(net, 30).glider;
    } catch (e) {
      trimResult.replaceChildren(el('p', { className: 'note error' }, `No trim for this design: ${e}`));
      return;
    }
    lastTrim = s;
    const t = s.trim;
    trimResult.replaceChildren(
      el('p', { className: 'note' }, `The design at ${fmt(t.aoa_deg, 1)}° AoA, ${fmt(t.net_weight, 3)} kg ${t.net_weight > 0 ? 'heavy' : 'light'}: pitch ${fmt(t.pitch_deg, 1)}°, glide ${fmt(t.glide_angle_deg, 1)}° at ${fmt(t.speed, 3)} m/s (the ${s.leg}).`),
      el('table', { className: 'setpoints', dataset: { testid: 'serial-trim-setpoints' } },
        el('thead', {}, el('tr', {}, el('th', {}, 'Parameter'), el('th', {}, 'Setpoint'), el('th', {}, ''))),
        el('tbody', {}, ...s.setpoints.map((p) => el('tr', {},
          el('td', {}, el('code', {}, p.name)), el('td', { className: 'num' }, `${fmt(p.value, 1)} ${p.unit}`),
          el('td', { className: p.refused ? 'error' : '' }, p.refused ?? ''))))),
    );
    trimSend.disabled = !port || !s.sendable;
  });
  trimSend.addEventListener('click', () => {
    if (!lastTrim) return;
    $('serial-trim-confirm-text').textContent = `Send ${lastTrim.setpoints.map((p) => `${p.name} = ${fmt(p.value, 1)} ${p.unit}`).join(', ')} to the glider?`;
    trimConfirm.hidden = false;
  });
  $('serial-trim-cancel').addEventListener('click', () => { trimConfirm.hidden = true; });
  $('serial-trim-ok').addEventListener('click', () => {
    trimConfirm.hidden = true;
    if (!lastTrim || !link || !port) { say('Connect to a glider first.', 'warn'); return; }
    const sent = lastTrim.setpoints.filter((p) => setParam(p.name, p.value)).length;
    const show = designer.on_show();
    sentDesign = { label: show.label, aoa: designer.aoa(), ld: designer.prediction()?.ld };
    tick();
    say(`${sent} setpoint${sent === 1 ? '' : 's'} of the design's trim sent; the table shows their acks.`);
  });

  // --- Measured glide ------------------------------------------------------------------------
  $('serial-measure').addEventListener('click', () => {
    const out = $('serial-glide');
    if (!link) return;
    const byHand = $('serial-hspeed').value;
    // The design whose trim the glider flies, if one was sent; else the one on show, said so.
    const shown = (() => { try { return { label: designer.on_show().label, aoa: designer.aoa(), ld: designer.prediction()?.ld }; } catch { return null; } })();
    const against = sentDesign ?? shown;
    let m;
    try {
      m = link.measured_glide(against?.aoa ?? designer.aoa(), byHand === '' ? undefined : Number(byHand), against?.ld ?? undefined);
    } catch (e) {
      out.replaceChildren(el('p', { className: 'note error' }, why(e)));
      return;
    }
    const head = ['Leg', 'Window', 'Vertical speed', 'Pitch (IMU)', 'Horizontal speed', 'Glide angle', 'Effective L/D', ''];
    out.replaceChildren(
      el('table', { dataset: { testid: 'serial-glide-table' } },
        el('thead', {}, el('tr', {}, ...head.map((h) => el('th', {}, h)))),
        el('tbody', {}, ...m.legs.map((l) => el('tr', {},
          el('td', {}, `${l.leg} ${l.cycle}`),
          el('td', { className: 'num' }, `${fmt(l.from_s, 0)}–${fmt(l.to_s, 0)} s`),
          el('td', { className: 'num' }, `${fmt(l.vertical_speed, 3)} m/s`),
          el('td', { className: 'num' }, `${fmt(l.pitch_deg, 1)}° ± ${fmt(l.pitch_std_deg, 1)}`),
          el('td', { className: 'num' }, l.horizontal_speed === null ? '–' : `${fmt(l.horizontal_speed, 3)} m/s (${l.horizontal_from === 'hand' ? 'by hand' : 'model'})`),
          el('td', { className: 'num' }, l.glide_angle_deg === null ? '–' : `${fmt(l.glide_angle_deg, 1)}°`),
          el('td', { className: 'num', dataset: { testid: 'serial-effective-ld' } }, fmt(l.effective_ld)),
          el('td', { className: l.steady ? 'note' : 'note warn' }, l.note ?? ''))))),
      el('p', { className: 'note', dataset: { testid: 'serial-ld-compare' } },
        `Effective L/D ${fmt(m.mean_effective_ld)} measured; ${fmt(m.predicted_ld)} predicted by the surrogate for ${sentDesign ? `the design sent to the glider (${sentDesign.label})` : `the design on show (${shown?.label ?? 'none'}; no trim was sent)`} at ${fmt(against?.aoa ?? designer.aoa(), 1)}°.`),
    );
  });

  fillTable();
  showConnected(false);
  offerGranted();
  connected.hidden = false;
  drawPlots(plots, null);
  window.glidewrightSerialReady = true;
}
