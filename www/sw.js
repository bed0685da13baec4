// The service worker: the designer works offline once it has loaded. Network first, so an
// online page always gets the current files (a retrained model, a new build); the cache
// answers when the network fails, or when it has not answered within NETWORK_WAIT_MS (a weak
// connection at a lake, where a request may hang rather than fail). The network's answer
// still lands in the cache for the next load. The Print parts module is not in the shell: it
// is fetched on its first use only, and cached from then on like any answer.
const CACHE = 'glidewright-5';
const NETWORK_WAIT_MS = 3000;
const SHELL = [
  './', 'index.html', 'main.js', 'plot.js', 'simd.js', 'worker.js', 'serial.js', 'style.css',
  'manifest.webmanifest', 'icon.svg',
  'pkg/glidewright_web.js', 'pkg/glidewright_web_bg.wasm', 'pkg/glidewright_web_relaxed_bg.wasm',
  'models/surrogate.json', 'models/surrogate.safetensors', 'models/optima.json',
];

self.addEventListener('install', (e) => {
  // A file missing from this deployment must not keep the rest from being cached.
  e.waitUntil(caches.open(CACHE).then((c) => Promise.all(SHELL.map((u) => c.add(u).catch(() => undefined)))));
  self.skipWaiting();
});

self.addEventListener('activate', (e) => {
  e.waitUntil(caches.keys()
    .then((keys) => Promise.all(keys.filter((k) => k !== CACHE).map((k) => caches.delete(k))))
    .then(() => self.clients.claim()));
});

self.addEventListener('fetch', (e) => {
  const url = new URL(e.request.url);
  if (e.request.method !== 'GET' || url.origin !== location.origin) return;
  const network = fetch(e.request).then((response) => {
    if (response.ok) {
      const copy = response.clone();
      return caches.open(CACHE).then((c) => c.put(e.request, copy)).then(() => response, () => response);
    }
    return response;
  });
  // However the race goes, the network's answer is waited for (it refreshes the cache).
  e.waitUntil(network.catch(() => undefined));
  const cached = () => caches.match(e.request, { ignoreSearch: true })
    .then((hit) => hit || caches.match(url.pathname.endsWith('/') ? 'index.html' : e.request));
  const late = new Promise((resolve) => { setTimeout(resolve, NETWORK_WAIT_MS, 'late'); });
  e.respondWith(Promise.race([network, late])
    .then((first) => (first !== 'late' ? first : cached().then((hit) => hit || network)))
    .catch(() => cached().then((hit) => hit || Response.error())));
});
