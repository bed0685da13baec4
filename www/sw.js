// The service worker: the designer works offline once it has loaded. Network first, so an
// online page always gets the current files (a retrained model, a new build); the cache
// answers only when the network does not.
const CACHE = 'glidewright-4';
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
  e.respondWith(fetch(e.request)
    .then((response) => {
      if (response.ok) {
        const copy = response.clone();
        caches.open(CACHE).then((c) => c.put(e.request, copy));
      }
      return response;
    })
    .catch(() => caches.match(e.request, { ignoreSearch: true })
      .then((hit) => hit || caches.match(url.pathname.endsWith('/') ? 'index.html' : e.request))
      .then((hit) => hit || Response.error())));
});
