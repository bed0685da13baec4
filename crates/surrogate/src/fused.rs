//! The fused f32 inference kernel behind [`crate::Surrogate::predict`]: the ensemble's weights
//! copied at load into plain `Vec<f32>` in the order the kernel reads them, and one pass per
//! block of rows through every member with two reusable scratch buffers (no tensor, no
//! allocation per layer).
//!
//! **Layout.** Each layer's output width is padded to a multiple of [`NR`] (the last layer's
//! three outputs to [`NR_LAST`]) with zero weights and biases, so a padded hidden unit is
//! `tanh(0) = 0` and the next layer's padded input rows are zero too: the padding changes no
//! result. A layer's weights are stored as `[member][output block of NR][input k][NR]`, the
//! "packed B" of a GEMM micro-kernel: the kernel walks them contiguously.
//!
//! **Kernel.** A register tile of `MR` rows x `NR` outputs is accumulated over the inputs
//! (one broadcast of an activation, one contiguous load of NR weights, MR x NR multiply-adds),
//! then bias and tanh are applied to the tile in registers before it is stored. It is plain
//! safe Rust over fixed-size arrays that LLVM vectorises (SSE2/AVX2/AVX-512 natively, simd128
//! in wasm); on x86-64 the same code is compiled a second time with AVX2+FMA enabled and
//! chosen at run time (`Isa`), the only `unsafe` here.
//!
//! **Numerics.** The input normalisation and output denormalisation are the candle path's f32
//! operations, done at the same points (not folded into the weights, which would change the
//! rounding; the span fold below is the one exception, within 1e-6 too, 7e-7 at worst on
//! Dirichlet samples of the hull); sums run in a different order and, with FMA, round once
//! per multiply-add, and [`tanh`] is a vectorisable rational approximation within 5-7 ulp of
//! the correctly rounded value: the results agree with the candle forward pass within 1e-6 of the output scale
//! (tests/fused.rs).
//!
//! **The span fold.** Every design the data set, the morphs and the optimiser make lies in the
//! 19-dimensional affine span of the 20 base shapes (all 2112 rows of the data set within
//! 7e-8 m of it), so a block of such rows multiplies each member's first layer by the span's
//! coordinates instead of the 95 entries ([`Fused::new`]): 8 % more rows a second with
//! AVX-512, 19 % with SSE2, 10-11 % in wasm. A block with a row off the span runs the layer as
//! trained. For a model with the hull features, a folded block measures them by the same
//! coordinates ([`FeatureSpace::on_span`]: 19 multiply-adds a vertex and axis instead of ~32,
//! the features' largest cost), within 1.8e-6 relative of the design vector's (the outputs
//! within 2e-6 of candle's then); the 48-wide features model runs 1.25x faster folded than
//! not in wasm (relaxed SIMD, interleaved: 229k against 183k rows/s at batch 64).

use glidewright_hull::{FeatureSpace, FEATURES};

/// Outputs per register tile in a hidden layer (the padding unit of hidden widths).
pub(crate) const NR: usize = 16;
/// Outputs per register tile in the last layer (3 outputs, padded to 4).
pub(crate) const NR_LAST: usize = 4;
/// Rows per register tile: AVX2's 16 registers hold 4 x 16 accumulators (8 registers) with
/// room for the weights; wasm engines map v128 onto the host's 16 SSE/AVX registers, so the
/// same tile fits there.
const MR: usize = 4;
/// Rows run through all members at a time: their activations stay in L1/L2 between layers.
const BLOCK: usize = 64;

/// One layer of every member, packed.
#[derive(Clone, Debug)]
struct PackedLayer {
    /// Input width as stored (the previous layer's padded width).
    k: usize,
    /// Output width, padded.
    n: usize,
    /// `[member][n / nr][k][nr]`.
    w: Vec<f32>,
    /// `[member][n]`.
    b: Vec<f32>,
}

/// The first layer folded onto the base shapes' span (see [`Fused::new`]).
#[derive(Clone, Debug)]
struct SpanFold {
    /// Entries of the design vector (the first inputs).
    params: usize,
    /// The span's centre, f32.
    centre: Vec<f32>,
    /// `y = Q^T (p - centre)`: `params -> dims` padded to [`NR_LAST`], members 1, no bias.
    project: PackedLayer,
    /// `Q y`: back to `params` (padded), to measure how far off the span a row is.
    rebuild: PackedLayer,
    /// Every member's first layer on `[y, the normalised inputs after the design vector]`.
    first: PackedLayer,
}

/// How far (m, any entry) a design may be off the span and still take the folded layer:
/// above the f32 rounding of `Q y` (1e-7 m for entries of 1 m), a thousandth of a millimetre,
/// far below any change a designer makes (what the fold leaves out is the first layer's
/// response to that much).
const OFF_SPAN_M: f32 = 1e-6;

/// Whether the fold is on unless [`Fused::set_span_fold`] says otherwise: it pays on every
/// build measured (the shipped model's shape natively: SSE2 184k against 155k rows/s, AVX-512
/// 915k against 846k; in Chromium, interleaved in one page by tests/browser/bench-surrogate.js:
/// relaxed SIMD 169k against 153k, simd128 148k against 133k at batch 64).
const FOLD_BY_DEFAULT: bool = true;

/// The ensemble, packed for the kernel.
#[derive(Clone, Debug)]
pub(crate) struct Fused {
    members: usize,
    inputs: usize,
    layers: Vec<PackedLayer>,
    span: Option<SpanFold>,
    /// Whether blocks in the span take the fold ([`Fused::set_span_fold`]).
    fold: bool,
    /// The hull features measured by the span's coordinates, for a model that takes them
    /// ([`FeatureSpace::on_span`]): a folded block has those coordinates already.
    span_features: Option<FeatureSpace>,
    input_mean: Vec<f32>,
    input_std: Vec<f32>,
    output_mean: [f32; 3],
    output_std: [f32; 3],
}

fn round_up(n: usize, to: usize) -> usize {
    n.div_ceil(to) * to
}

/// Packs one layer of every member (`(w, b)`, `w` row-major `(out, in)`) for inputs stored `k`
/// wide, outputs padded to a multiple of `nr`.
fn pack(members: &[(&[f32], &[f32])], k: usize, nr: usize) -> PackedLayer {
    let n_real = members[0].1.len();
    let k_real = members[0].0.len() / n_real;
    let n = round_up(n_real, nr);
    let mut w = vec![0f32; members.len() * n * k];
    let mut b = vec![0f32; members.len() * n];
    for (m, (wm, bm)) in members.iter().enumerate() {
        for j in 0..n_real {
            let (blk, c) = (j / nr, j % nr);
            for i in 0..k_real {
                w[m * n * k + blk * k * nr + i * nr + c] = wm[j * k_real + i];
            }
            b[m * n + j] = bm[j];
        }
    }
    PackedLayer { k, n, w, b }
}

impl Fused {
    /// Packs the weights: `layers[m][l] = (w, b)` with `w` row-major `(out, in)` as in the
    /// safetensors file (y = x W^T + b), the last layer with 3 outputs.
    ///
    /// With `span` (the base shapes' centre and an orthonormal basis of their span, whose
    /// first `centre.len()` inputs are the design vector), rows whose design lies in the span
    /// take a folded first layer: for `p = c + Q y`, `W D (p - mu) = W D (c - mu) + (W D Q) y`
    /// (`D` the inverse spreads), so each member multiplies the span's 19 coordinates instead
    /// of the 95 entries, the same function up to rounding. Every design the optimiser, the
    /// morphs and the data set make lies there; a block with a row off it (a dragged handle)
    /// runs the layer as trained.
    pub(crate) fn new(
        layers: &[Vec<(Vec<f32>, Vec<f32>)>],
        input_mean: &[f64],
        input_std: &[f64],
        output_mean: &[f64],
        output_std: &[f64],
        span: Option<(&[f64], &[Vec<f64>])>,
        features: Option<&FeatureSpace>,
    ) -> Fused {
        let members = layers.len();
        let depth = layers[0].len();
        let inputs = input_mean.len();
        let mut packed = Vec::with_capacity(depth);
        let mut k = inputs; // stored input width of this layer
        for l in 0..depth {
            let nr = if l + 1 == depth { NR_LAST } else { NR };
            let layer: Vec<(&[f32], &[f32])> = layers.iter().map(|m| (m[l].0.as_slice(), m[l].1.as_slice())).collect();
            let packed_layer = pack(&layer, k, nr);
            k = packed_layer.n;
            packed.push(packed_layer);
        }
        let span_features = span.zip(features).map(|((centre, basis), f)| f.on_span(centre, basis));
        let span = span.map(|(centre, basis)| {
            let (params, dims) = (centre.len(), basis.len());
            // The coordinates padded only to the narrow tile: every padded one is a zero input
            // to the folded layer and a wasted column of the projection.
            let y = round_up(dims, NR_LAST);
            let transposed: Vec<f32> = basis.iter().flat_map(|q| q.iter().map(|&v| v as f32)).collect();
            let project = pack(&[(&transposed, &vec![0.0; dims])], params, NR_LAST);
            let columns: Vec<f32> = (0..params)
                .flat_map(|i| (0..y).map(move |d| (d, i)))
                .map(|(d, i)| basis.get(d).map_or(0.0, |q| q[i] as f32))
                .collect();
            let rebuild = pack(&[(&columns, &vec![0.0; params])], y, NR);
            // Each member's first layer on [y (padded), the inputs after the design vector].
            let (hidden, rest) = (layers[0][0].1.len(), inputs - params);
            let folded: Vec<(Vec<f32>, Vec<f32>)> = layers
                .iter()
                .map(|member| {
                    let (w, b) = &member[0];
                    let mut wf = vec![0f32; hidden * (y + rest)];
                    let mut bf = vec![0f32; hidden];
                    for j in 0..hidden {
                        let row = &w[j * inputs..(j + 1) * inputs];
                        let scaled = |i: usize| row[i] as f64 / input_std[i];
                        for (d, q) in basis.iter().enumerate() {
                            wf[j * (y + rest) + d] = (0..params).map(|i| scaled(i) * q[i]).sum::<f64>() as f32;
                        }
                        wf[j * (y + rest) + y..(j + 1) * (y + rest)].copy_from_slice(&row[params..]);
                        bf[j] = (b[j] as f64
                            + (0..params).map(|i| scaled(i) * (centre[i] - input_mean[i])).sum::<f64>())
                            as f32;
                    }
                    (wf, bf)
                })
                .collect();
            let folded: Vec<(&[f32], &[f32])> = folded.iter().map(|(w, b)| (w.as_slice(), b.as_slice())).collect();
            let first = pack(&folded, y + rest, NR);
            SpanFold { params, centre: centre.iter().map(|&c| c as f32).collect(), project, rebuild, first }
        });
        let f32s = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<_>>();
        let three = |v: &[f64]| [v[0] as f32, v[1] as f32, v[2] as f32];
        Fused {
            members,
            inputs,
            layers: packed,
            span,
            fold: FOLD_BY_DEFAULT,
            span_features,
            input_mean: f32s(input_mean),
            input_std: f32s(input_std),
            output_mean: three(output_mean),
            output_std: three(output_std),
        }
    }

    /// Whether blocks of designs in the span take the folded first layer (the same function;
    /// the benchmarks time both).
    pub(crate) fn set_span_fold(&mut self, on: bool) {
        self.fold = on;
    }

    /// Raw inputs (`rows x inputs`, row-major, already checked finite, the hull features
    /// among them if the model takes them) -> each member's denormalised outputs,
    /// `[member][row][3]`. For the tests: predictions run [`Fused::run_designs`].
    #[cfg(test)]
    pub(crate) fn run(&self, x: &[f32], rows: usize) -> Vec<f32> {
        self.run_with(x, rows, Isa::detect())
    }

    #[cfg(test)]
    fn run_with(&self, x: &[f32], rows: usize, isa: Isa) -> Vec<f32> {
        let result = self.run_blocks(rows, isa, |r0, nrows, input| {
            let xb = &x[r0 * self.inputs..(r0 + nrows) * self.inputs];
            let coordinates = self.coordinates(xb, self.inputs, isa);
            Ok::<_, std::convert::Infallible>(self.first_input(xb, self.inputs, coordinates.as_deref(), &[], input))
        });
        match result {
            Ok(out) => out,
            Err(never) => match never {},
        }
    }

    /// Each member's denormalised outputs, `[member][row][3]`, for a checked batch of (design
    /// vector, AoA), the hull features measured here if the model takes them (`direct`, the
    /// space it was trained with): by the span's coordinates for a folded block, which the
    /// fold has computed anyway (19 multiply-adds a vertex and axis instead of ~32). `Err`
    /// holds the index of a row whose hull has no volume.
    pub(crate) fn run_designs(
        &self,
        batch: &[(&[f64], f64)],
        direct: Option<&FeatureSpace>,
    ) -> Result<Vec<f32>, usize> {
        let raw = match direct {
            Some(_) => self.inputs - FEATURES,
            None => self.inputs,
        };
        let isa = Isa::detect();
        let (mut xb, mut scratch, mut hull) = (Vec::new(), Vec::new(), Vec::new());
        self.run_blocks(batch.len(), isa, |r0, nrows, input| {
            let rows = &batch[r0..r0 + nrows];
            xb.clear();
            for (params, aoa) in rows {
                xb.extend(params.iter().map(|&p| p as f32));
                xb.push(*aoa as f32);
            }
            let coordinates = self.coordinates(&xb, raw, isa);
            hull.clear();
            if let Some(direct) = direct {
                match (&coordinates, &self.span_features) {
                    (Some(y), Some(on_span)) => {
                        let dims = y.len() / nrows;
                        let by_span: Vec<(&[f32], f64)> =
                            y.chunks_exact(dims).zip(rows).map(|(y, (_, aoa))| (y, *aoa)).collect();
                        on_span.features_of(&by_span, &mut scratch, &mut hull);
                    }
                    _ => direct.features_of(rows, &mut scratch, &mut hull),
                }
            }
            let mut measured = Vec::with_capacity(hull.len() * FEATURES);
            for (i, f) in hull.iter().enumerate() {
                measured.extend(f.ok_or(r0 + i)?);
            }
            Ok(self.first_input(&xb, raw, coordinates.as_deref(), &measured, input))
        })
    }

    /// The span's coordinates of a block of raw rows (`stride` wide, the design vector first),
    /// `dims` per row, where the fold is on and every row is in the span.
    fn coordinates(&self, x: &[f32], stride: usize, isa: Isa) -> Option<Vec<f32>> {
        self.span.as_ref().filter(|_| self.fold).and_then(|span| span.coordinates(x, stride, isa))
    }

    /// Writes a block's first-layer input to `input`: each raw row (`stride` wide) followed by
    /// its `features` (`FEATURES` a row, or none), normalised, or, with the span's
    /// `coordinates`, those followed by the normalised entries after the design vector (the
    /// folded layer's input). Returns whether the block is folded.
    fn first_input(
        &self,
        x: &[f32],
        stride: usize,
        coordinates: Option<&[f32]>,
        features: &[f32],
        input: &mut Vec<f32>,
    ) -> bool {
        let rows = x.len() / stride;
        let per_row = features.len() / rows.max(1);
        input.clear();
        let skip = match (coordinates, &self.span) {
            (Some(_), Some(span)) => span.params,
            _ => 0,
        };
        for r in 0..rows {
            if let Some(y) = coordinates {
                let dims = y.len() / rows;
                input.extend_from_slice(&y[r * dims..(r + 1) * dims]);
            }
            let raw = x[r * stride..(r + 1) * stride].iter().chain(&features[r * per_row..(r + 1) * per_row]);
            input.extend(normalised_from(raw.skip(skip), &self.input_mean[skip..], &self.input_std[skip..]));
        }
        coordinates.is_some()
    }

    /// Runs every member over blocks of [`BLOCK`] rows, `prepare(first_row, rows, input)`
    /// writing each block's first-layer input ([`Fused::first_input`]) and saying whether it
    /// is folded.
    fn run_blocks<E>(
        &self,
        rows: usize,
        isa: Isa,
        mut prepare: impl FnMut(usize, usize, &mut Vec<f32>) -> Result<bool, E>,
    ) -> Result<Vec<f32>, E> {
        let widest = self.layers.iter().map(|l| l.n).max().unwrap_or(0).max(self.inputs);
        let block = rows.min(BLOCK);
        let mut input = Vec::with_capacity(block * self.inputs);
        let mut a = vec![0f32; block * widest];
        let mut b = vec![0f32; block * widest];
        let mut out = vec![0f32; self.members * rows * 3];
        let last = self.layers.len() - 1;
        for r0 in (0..rows).step_by(BLOCK) {
            let nrows = (rows - r0).min(BLOCK);
            let folded = prepare(r0, nrows, &mut input)?;
            let first = match (&self.span, folded) {
                (Some(span), true) => &span.first,
                _ => &self.layers[0],
            };
            for m in 0..self.members {
                let (mut src, mut dst): (&mut [f32], &mut [f32]) = (&mut a, &mut b);
                for (l, layer) in self.layers.iter().enumerate() {
                    let (layer, x): (&PackedLayer, &[f32]) = match l {
                        0 => (first, &input[..nrows * first.k]),
                        _ => (layer, &src[..nrows * layer.k]),
                    };
                    let w = &layer.w[m * layer.n * layer.k..][..layer.n * layer.k];
                    let bias = &layer.b[m * layer.n..][..layer.n];
                    let output = &mut dst[..nrows * layer.n];
                    if l == last {
                        isa.dense::<NR_LAST, false>(x, layer.k, w, bias, layer.n, output);
                    } else {
                        isa.dense::<NR, true>(x, layer.k, w, bias, layer.n, output);
                    }
                    std::mem::swap(&mut src, &mut dst);
                }
                // `src` now holds the last layer's (normalised) outputs, padded to NR_LAST.
                let n = self.layers[last].n;
                let o = &mut out[(m * rows + r0) * 3..][..nrows * 3];
                for (orow, y) in o.chunks_exact_mut(3).zip(src.chunks_exact(n)) {
                    for k in 0..3 {
                        orow[k] = y[k] * self.output_std[k] + self.output_mean[k];
                    }
                }
            }
        }
        Ok(out)
    }
}

/// The candle path's normalisation, in f32: `(x - mean) / std`, entry by entry.
fn normalised_from<'a>(
    x: impl Iterator<Item = &'a f32> + 'a,
    mean: &'a [f32],
    std: &'a [f32],
) -> impl Iterator<Item = f32> + 'a {
    x.zip(mean.iter().zip(std)).map(|(&v, (&mu, &sd))| (v - mu) / sd)
}

impl SpanFold {
    /// For a block of raw rows `x` (`stride` wide, the design vector first): each row's
    /// coordinates in the span (`project.n` a row), or `None` where a row's design is off
    /// the span (by more than [`OFF_SPAN_M`]).
    fn coordinates(&self, x: &[f32], stride: usize, isa: Isa) -> Option<Vec<f32>> {
        let rows = x.len() / stride;
        let (params, dims) = (self.params, self.project.n);
        let mut d = vec![0f32; rows * params];
        for (dr, xr) in d.chunks_exact_mut(params).zip(x.chunks_exact(stride)) {
            for ((dv, &xv), &c) in dr.iter_mut().zip(xr).zip(&self.centre) {
                *dv = xv - c;
            }
        }
        let mut y = vec![0f32; rows * dims];
        isa.dense::<NR_LAST, false>(&d, params, &self.project.w, &self.project.b, dims, &mut y);
        let mut back = vec![0f32; rows * self.rebuild.n];
        isa.dense::<NR, false>(&y, dims, &self.rebuild.w, &self.rebuild.b, self.rebuild.n, &mut back);
        let off = d
            .chunks_exact(params)
            .zip(back.chunks_exact(self.rebuild.n))
            .any(|(dr, br)| dr.iter().zip(br).any(|(a, b)| (a - b).abs() > OFF_SPAN_M));
        (!off).then_some(y)
    }
}

/// Which build of the kernel runs.
#[derive(Clone, Copy, Debug)]
enum Isa {
    /// The target's baseline (SSE2 on x86-64, simd128 in the browser build).
    Baseline,
    /// x86-64 with AVX2 and FMA, detected at run time: only [`Isa::detect`] makes it.
    #[cfg(target_arch = "x86_64")]
    Avx2Fma,
    /// x86-64 with AVX-512F, detected at run time: a 16-wide register per tile row, so the
    /// tile is 8 rows high to keep as many multiply-adds in flight as the AVX2 tile.
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl Isa {
    fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("fma") {
                return Isa::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                return Isa::Avx2Fma;
            }
        }
        Isa::Baseline
    }

    /// [`dense`] in this build. Each instantiation is its own function (not inlined into the
    /// caller): inlined together, LLVM kept the accumulator tiles on the stack as scalars.
    #[inline]
    fn dense<const NR: usize, const TANH: bool>(
        self,
        x: &[f32],
        k: usize,
        w: &[f32],
        b: &[f32],
        n: usize,
        out: &mut [f32],
    ) {
        match self {
            Isa::Baseline => dense_baseline::<NR, TANH>(x, k, w, b, n, out),
            // SAFETY: `Isa::Avx2Fma` exists only where `detect` found AVX2 and FMA on this CPU,
            // the target features `dense_avx2_fma` is compiled with.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2Fma => unsafe { dense_avx2_fma::<NR, TANH>(x, k, w, b, n, out) },
            // SAFETY: as above, for AVX-512F and FMA.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => unsafe { dense_avx512::<NR, TANH>(x, k, w, b, n, out) },
        }
    }
}

#[inline(never)]
fn dense_baseline<const NR: usize, const TANH: bool>(
    x: &[f32],
    k: usize,
    w: &[f32],
    b: &[f32],
    n: usize,
    out: &mut [f32],
) {
    dense::<BASELINE_TR, NR, TANH, false>(x, k, w, b, n, out)
}

/// Tile height of the baseline build. In wasm a 4 x 16 tile is 16 v128 accumulators, every
/// register the engine has on x86-64, so it spills; 2 rows leave room for the weights.
#[cfg(target_arch = "wasm32")]
const BASELINE_TR: usize = 2;
#[cfg(not(target_arch = "wasm32"))]
const BASELINE_TR: usize = MR;

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline(never)]
unsafe fn dense_avx2_fma<const NR: usize, const TANH: bool>(
    x: &[f32],
    k: usize,
    w: &[f32],
    b: &[f32],
    n: usize,
    out: &mut [f32],
) {
    dense::<MR, NR, TANH, true>(x, k, w, b, n, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,fma")]
#[inline(never)]
unsafe fn dense_avx512<const NR: usize, const TANH: bool>(
    x: &[f32],
    k: usize,
    w: &[f32],
    b: &[f32],
    n: usize,
    out: &mut [f32],
) {
    dense::<{ 2 * MR }, NR, TANH, true>(x, k, w, b, n, out)
}

/// `out = act(x W^T + b)` for `rows = x.len() / k` rows, in tiles of `TR` rows: `w` packed
/// `[n / NR][k][NR]`, `out` row-major `rows x n`.
#[inline(always)]
fn dense<const TR: usize, const NR: usize, const TANH: bool, const FMA: bool>(
    x: &[f32],
    k: usize,
    w: &[f32],
    b: &[f32],
    n: usize,
    out: &mut [f32],
) {
    let rows = x.len() / k;
    for (blk, (wb, bb)) in w.chunks_exact(k * NR).zip(b.chunks_exact(NR)).enumerate() {
        let bb: &[f32; NR] = bb.try_into().expect("NR biases");
        let mut r = 0;
        while r + TR <= rows {
            tile::<TR, NR, TANH, FMA>(&x[r * k..(r + TR) * k], k, wb, bb, &mut out[r * n..(r + TR) * n], n, blk * NR);
            r += TR;
        }
        // The rest in tiles of MR rows where the main tile is taller (AVX-512), then singly.
        while TR > MR && r + MR <= rows {
            tile::<MR, NR, TANH, FMA>(&x[r * k..(r + MR) * k], k, wb, bb, &mut out[r * n..(r + MR) * n], n, blk * NR);
            r += MR;
        }
        while r < rows {
            tile::<1, NR, TANH, FMA>(&x[r * k..(r + 1) * k], k, wb, bb, &mut out[r * n..(r + 1) * n], n, blk * NR);
            r += 1;
        }
    }
}

/// One register tile: `R` rows of `x` (stride `k`) times the packed block `w` (`k x NR`), into
/// columns `col..col + NR` of `R` rows of `out` (stride `n`).
#[inline(always)]
fn tile<const R: usize, const NR: usize, const TANH: bool, const FMA: bool>(
    x: &[f32],
    k: usize,
    w: &[f32],
    b: &[f32; NR],
    out: &mut [f32],
    n: usize,
    col: usize,
) {
    let xs: [&[f32]; R] = std::array::from_fn(|r| &x[r * k..(r + 1) * k]);
    let mut acc = [[0f32; NR]; R];
    for (i, wr) in w.chunks_exact(NR).enumerate() {
        let wr: &[f32; NR] = wr.try_into().expect("NR weights");
        for (a, x) in acc.iter_mut().zip(&xs) {
            crate::lanes::madd::<NR, FMA>(x[i], wr, a);
        }
    }
    for r in 0..R {
        let o: &mut [f32; NR] = (&mut out[r * n + col..r * n + col + NR]).try_into().expect("NR outputs");
        for c in 0..NR {
            o[c] = acc[r][c] + b[c];
        }
        if TANH {
            crate::lanes::tanh::<NR, FMA>(o);
        }
    }
}

/// tanh(x) = x P(x^2) / Q(x^2) on |x| <= [`TANH_CLAMP`]: Eigen's rational approximation
/// (`generic_fast_tanh_float`, MathFunctionsImpl.h), numerator coefficients highest power
/// first, x^13 down to x.
#[allow(clippy::excessive_precision)] // Eigen's literals, as published
pub(crate) const TANH_P: [f32; 7] = [
    -2.76076847742355e-16,
    2.00018790482477e-13,
    -8.60467152213735e-11,
    5.12229709037114e-08,
    1.48572235717979e-05,
    6.37261928875436e-04,
    4.89352455891786e-03,
];
/// The denominator's coefficients, x^6 down to 1.
#[allow(clippy::excessive_precision)]
pub(crate) const TANH_Q: [f32; 4] =
    [1.19825839466702e-06, 1.18534705686654e-04, 2.26843463243900e-03, 4.89352518554385e-03];
/// Where the rational is clamped: beyond it, it holds 1 - 2.4e-7 (tanh is 1.0 in f32 from 9.01).
#[allow(clippy::excessive_precision)]
pub(crate) const TANH_CLAMP: f32 = 7.99881172180175781;
/// 1.5 * 2^23: adding it rounds an f32 to an integer, held in the low bits.
const ROUND: f32 = 12_582_912.0;
/// ln 2 split in two (Cephes' C1 = 0.693359375 exactly, and the rest), so that n * LN2_HI is
/// exact: ln 2 = LN2_HI - LN2_LO.
const LN2_HI: f32 = 0.693_359_4;
const LN2_LO: f32 = 2.121_944_4e-4;
/// Cephes' expf polynomial, highest power first.
const EXP_P: [f32; 6] = [1.987_569_1e-4, 1.398_199_9e-3, 8.333_452e-3, 4.166_579_6e-2, 0.166_666_65, 0.5];

/// tanh in f32 without branches or calls, so that it vectorises: a clamp, two Horner
/// polynomials and one division. Within 5 ulp of the correctly rounded tanh with FMA, 7
/// without (tested against f64), i.e. 3e-7 / 4e-7 absolute at most. It replaced a 2-ulp tanh
/// (an odd polynomial below 0.55, `1 - 2 / (e^{2|x|} + 1)` above, both computed and one
/// picked) that took a quarter of a batched prediction: with this one a batch of 64 runs ~20 %
/// faster natively and ~10 % in wasm, and the fused outputs still agree with candle's (std
/// tanh) within the tests' 1e-6.
/// [`crate::lanes::tanh`] runs the same steps on v128 in the relaxed-SIMD wasm build.
#[inline(always)]
pub(crate) fn tanh<const FMA: bool>(x: f32) -> f32 {
    let x = x.clamp(-TANH_CLAMP, TANH_CLAMP);
    let s = x * x;
    let horner = |c: &[f32]| c[1..].iter().fold(c[0], |p, &c| if FMA { p.mul_add(s, c) } else { p * s + c });
    x * horner(&TANH_P) / horner(&TANH_Q)
}

/// e^y for y in [-20, 20] (no overflow or denormal handling needed there): y = n ln 2 + r,
/// |r| <= ln 2 / 2, Cephes' degree-7 expf polynomial, times 2^n built in the exponent bits.
/// It turns a network's ln Cd into Cd: in wasm, libm's f64 `exp` for five members cost ~3 %
/// of a batched prediction.
#[inline(always)]
pub(crate) fn exp_small(y: f32) -> f32 {
    let t = y * std::f32::consts::LOG2_E + ROUND;
    let n = t - ROUND;
    let r = y - n * LN2_HI + n * LN2_LO;
    let z = r * r;
    let p = EXP_P[1..].iter().fold(EXP_P[0], |p, &c| p * r + c);
    let e = p * z + r + 1.0;
    // The low bits of t hold n; shifted into the exponent field and biased they make 2^n.
    let scale = f32::from_bits((t.to_bits() << 23).wrapping_add(0x3f80_0000));
    e * scale
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Units in the last place between a and the f64 reference, rounded to f32.
    fn ulps(a: f32, exact: f64) -> f64 {
        let e = exact as f32;
        let ulp = (f32::from_bits(e.abs().to_bits() + 1) - e.abs()) as f64;
        (a as f64 - exact).abs() / ulp
    }

    /// The worst ulp of `f` against f64's tanh, geometric steps from 1e-30 to 12 (denser than
    /// 1e-5 relative), both signs.
    fn worst_ulp(f: impl Fn(f32) -> f32) -> (f64, f32) {
        let mut worst: (f64, f32) = (0.0, 0.0);
        let mut x = 1e-30f32;
        while x < 12.0 {
            for v in [x, -x] {
                let u = ulps(f(v), (v as f64).tanh());
                if u > worst.0 {
                    worst = (u, v);
                }
            }
            x *= 1.000_01;
        }
        worst
    }

    #[test]
    fn tanh_is_within_five_ulp_with_fma_and_seven_without() {
        for (fma, bound) in [(true, 5.0), (false, 7.0)] {
            let f = if fma { tanh::<true> } else { tanh::<false> };
            let worst = worst_ulp(f);
            eprintln!("fma {fma}: worst {:.2} ulp at {}", worst.0, worst.1);
            assert!(worst.0 <= bound, "fma {fma}: worst {} ulp at {}", worst.0, worst.1);
            assert_eq!(f(0.0), 0.0);
            // Past the clamp it stays where it was, 2.4e-7 short of 1 (tanh reaches 1.0 in f32
            // at 9.01), and never above 1.
            assert_eq!((f(30.0), f(-1e6)), (f(TANH_CLAMP), -f(TANH_CLAMP)));
            assert!(1.0 - f(30.0) < 3e-7);
            assert!((0..=100).all(|i| f(TANH_CLAMP * i as f32 / 100.0) <= 1.0), "a tanh above 1");
        }
    }

    /// `members` stacks of layers of `widths`, weights and biases drawn from `next`.
    fn random_layers(
        widths: &[usize],
        members: usize,
        next: &mut impl FnMut() -> f32,
    ) -> Vec<Vec<(Vec<f32>, Vec<f32>)>> {
        (0..members)
            .map(|_| {
                widths
                    .windows(2)
                    .map(|d| ((0..d[0] * d[1]).map(|_| next()).collect(), (0..d[1]).map(|_| next()).collect()))
                    .collect()
            })
            .collect()
    }

    /// Every build this CPU can run gives the baseline build's outputs, for row counts that
    /// use every tile height and the single-row rest.
    #[test]
    fn every_isa_matches_the_baseline() {
        let (inputs, hidden, members) = (7, 20, 2);
        let mut v = 0.37f32;
        let mut next = || {
            v = (v * 3.7 + 0.13).fract();
            v - 0.5
        };
        let widths = [inputs, hidden, hidden, 3];
        let layers = random_layers(&widths, members, &mut next);
        let f = Fused::new(&layers, &[0.1; 7], &[1.5; 7], &[0.2, 0.3, 0.4], &[2.0, 3.0, 4.0], None, None);
        #[allow(unused_mut)]
        let mut isas = vec![Isa::Baseline];
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                isas.push(Isa::Avx2Fma);
            }
            if std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("fma") {
                isas.push(Isa::Avx512);
            }
        }
        for rows in [1, 3, 4, 8, 12, 13, 64, 77] {
            let x: Vec<f32> = (0..rows * inputs).map(|_| 4.0 * next()).collect();
            let base = f.run_with(&x, rows, Isa::Baseline);
            for &isa in &isas[1..] {
                let y = f.run_with(&x, rows, isa);
                let worst = base.iter().zip(&y).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
                assert!(worst < 1e-5, "{isa:?} at {rows} rows differs by {worst}");
            }
        }
    }

    /// The folded first layer is taken for designs in the base shapes' span, not for a design
    /// a handle's millimetre off it, and gives the unfolded outputs.
    #[test]
    fn designs_in_the_span_take_the_folded_layer() {
        let library = glidewright_hull::Library::shipped().unwrap();
        let (centre, basis) = library.hull().span();
        assert_eq!(basis.len(), 19);
        let (inputs, hidden) = (centre.len() + 1, 24);
        let mut v = 0.37f32;
        let mut next = || {
            v = (v * 3.7 + 0.13).fract();
            (v - 0.5) * 0.3
        };
        let widths = [inputs, hidden, hidden, 3];
        let layers = random_layers(&widths, 2, &mut next);
        let (mean, sd) = (vec![0.01; inputs], vec![0.1; inputs]);
        let plain = Fused::new(&layers, &mean, &sd, &[0.0; 3], &[1.0; 3], None, None);
        let mut folded = Fused::new(&layers, &mean, &sd, &[0.0; 3], &[1.0; 3], Some((&centre, &basis)), None);
        folded.set_span_fold(true);
        let span = folded.span.as_ref().unwrap();
        let row = |p: &[f64], aoa: f32| p.iter().map(|&v| v as f32).chain([aoa]).collect::<Vec<f32>>();
        let mut x: Vec<f32> =
            library.shapes.iter().enumerate().flat_map(|(i, s)| row(&s.params, i as f32 - 10.0)).collect();
        let rows = library.shapes.len();
        assert!(span.coordinates(&x, inputs, Isa::detect()).is_some(), "the base shapes are in the span");
        let (a, b) = (plain.run(&x, rows), folded.run(&x, rows));
        let worst = a.iter().zip(&b).map(|(p, q)| (p - q).abs()).fold(0.0, f32::max);
        assert!(worst < 1e-5, "folded and plain differ by {worst}");
        x[3 * inputs + 40] += 1e-3; // one handle of one row, a millimetre off the span
        assert!(span.coordinates(&x, inputs, Isa::detect()).is_none());
        let (a, b) = (plain.run(&x, rows), folded.run(&x, rows));
        assert_eq!(a, b, "a block with a row off the span runs the layer as trained");
    }

    #[test]
    fn exp_matches_std() {
        let mut y = -20.0f32;
        while y <= 20.0 {
            let (a, e) = (exp_small(y), (y as f64).exp());
            assert!(((a as f64 - e) / e).abs() < 2.5e-7, "exp({y}) = {a}, expected {e}");
            y += 0.001;
        }
    }
}
