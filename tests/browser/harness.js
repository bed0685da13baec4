// What the browser tests share: waiting for `glidewright serve` to answer, and a fake Web Serial
// whose port is a WebSocket (to `glidewright glider-sim --ws` or `glidewright link bridge`).

/**
 * Headless Chromium as every test here runs it (Debian's, with the flags measured in
 * ../shared notes: toolchain.md; playwright gives each launch a fresh, empty profile).
 */
export async function launchChromium(chromium) {
  return chromium.launch({
    executablePath: '/usr/bin/chromium',
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
}

/** A new page of `browser` whose console errors and page errors are pushed to `errors`. */
export async function pageCollectingErrors(browser, options, errors) {
  const page = await browser.newPage(options);
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  return page;
}

/** Resolves once `url` answers 200, polling every 100 ms for 10 s. */
export async function waitForServer(url) {
  for (let i = 0; i < 100; i++) {
    try { if ((await fetch(url)).ok) return; } catch { /* not up yet */ }
    await new Promise((r) => setTimeout(r, 100));
  }
  throw new Error(`server did not come up on ${url}`);
}

/**
 * The fake Web Serial, run in the page before its scripts: one port whose open() dials the
 * WebSocket (the simulator's, or a bridge to a serial port); bytes the page writes go out as binary messages, messages in come out
 * of the readable stream. `window.fakeSerial` lets the test count what was written, inject
 * garbage, and pull the plug.
 */
export function fakeSerial(wsUrl) {
  const state = { written: 0, writes: 0, baudRate: null, unplug: null, inject: null, requests: 0, requestOptions: null, replug: null };
  class FakeSerialPort extends EventTarget {
    constructor() { super(); this.readable = null; this.writable = null; }
    getInfo() { return { usbVendorId: 0x16c0, usbProductId: 0x0483 }; } // a Teensy
    async open({ baudRate } = {}) {
      if (!baudRate) throw new TypeError("Failed to execute 'open' on 'SerialPort': required member baudRate is undefined.");
      if (this.readable) throw new DOMException('The port is already open.', 'InvalidStateError');
      state.baudRate = baudRate;
      const ws = new WebSocket(wsUrl);
      ws.binaryType = 'arraybuffer';
      await new Promise((resolve, reject) => {
        ws.onopen = resolve;
        ws.onerror = () => reject(new DOMException('Failed to open serial port.', 'NetworkError'));
      });
      let controller;
      this.readable = new ReadableStream({
        start(c) {
          controller = c;
          ws.onmessage = (e) => c.enqueue(new Uint8Array(e.data));
          ws.onclose = () => { try { c.error(new DOMException('The device has been lost.', 'NetworkError')); } catch { /* closed */ } };
        },
        cancel() { ws.onclose = null; ws.close(); },
      });
      this.writable = new WritableStream({
        write(chunk) {
          state.written += chunk.byteLength; state.writes++;
          if (ws.readyState === WebSocket.OPEN) ws.send(chunk);
          else throw new DOMException('The device has been lost.', 'NetworkError');
        },
      });
      state.inject = (bytes) => controller.enqueue(new Uint8Array(bytes));
      state.unplug = () => { state.unplugged = true; ws.close(); };
    }
    async close() { this.readable = null; this.writable = null; }
  }
  const port = new FakeSerialPort();
  const serial = new EventTarget();
  serial.requestPort = async (options) => { state.requests++; state.requestOptions = options; return port; };
  // An unplugged port is not among the granted ones until it is back.
  serial.getPorts = async () => (state.unplugged ? [] : [port]);
  // The port plugged back in: Web Serial fires `connect` at the port, bubbling to navigator.serial.
  state.replug = () => {
    state.unplugged = false;
    const e = new Event('connect');
    Object.defineProperty(e, 'target', { value: port });
    serial.dispatchEvent(e);
  };
  Object.defineProperty(Navigator.prototype, 'serial', { configurable: true, get: () => serial });
  window.fakeSerial = state;
}
