// Which of the two wasm builds to load (scripts/build-web makes both from the same code, with
// one JS glue): the relaxed-SIMD one, whose hot loops use fused multiply-adds, where this
// browser validates relaxed SIMD, else the simd128 one. `?simd=simd128` or `?simd=relaxed`
// in the page's address chooses by hand (the tests check both).

// A module with one function, f32x4.relaxed_madd of its three v128 parameters (assembled by
// binaryen's wasm-as from the text format).
const RELAXED_SIMD_PROBE = new Uint8Array([
  0, 97, 115, 109, 1, 0, 0, 0, 1, 8, 1, 96, 3, 123, 123, 123, 1, 123, 3, 2, 1, 0, 10, 13, 1, 11, 0,
  32, 0, 32, 1, 32, 2, 253, 133, 2, 11,
]);

export function wasmBuild() {
  const chosen = new URLSearchParams(globalThis.location?.search ?? '').get('simd');
  if (chosen === 'simd128' || chosen === 'relaxed') return chosen;
  return WebAssembly.validate(RELAXED_SIMD_PROBE) ? 'relaxed' : 'simd128';
}

export function wasmUrl(build = wasmBuild()) {
  const file = build === 'relaxed' ? 'glidewright_web_relaxed_bg.wasm' : 'glidewright_web_bg.wasm';
  return new URL(`./pkg/${file}`, import.meta.url);
}
