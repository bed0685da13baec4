// What the browser tests share: waiting for `glidewright serve` to answer.

/** Resolves once `url` answers 200, polling every 100 ms for 10 s. */
export async function waitForServer(url) {
  for (let i = 0; i < 100; i++) {
    try { if ((await fetch(url)).ok) return; } catch { /* not up yet */ }
    await new Promise((r) => setTimeout(r, 100));
  }
  throw new Error(`server did not come up on ${url}`);
}
