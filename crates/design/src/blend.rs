//! The optimiser's hot loop: blending the base shapes' vertices for a batch of candidates and
//! measuring how far each reaches into the tube ([`BlendKernel::tube_violations`]).
//!
//! Done one candidate at a time (`sum_k w_k * base_k` over the flat xyz of 5122 vertices,
//! then [`crate::tube_violation`]), this was ~95 % of an optimisation's time: 35 us to blend
//! (the 20 base meshes, 1.2 MB, streamed from L2 for every candidate, the output rewritten
//! 20 times) and 19 us to check, against ~2 us for the surrogate. Here a group of [`GROUP`]
//! candidates is blended in one pass: the base vertices are packed `[axis][chunk][shape][W]`
//! (`W` the vector width), so each chunk of base vertices is loaded once for the whole group
//! and the group's sums stay in registers until stored, and the check runs over the
//! structure-of-arrays result, branch-free, in vector lanes.
//!
//! Like the surrogate's fused kernel it is plain safe Rust over fixed-size arrays that LLVM
//! vectorises (SSE2 natively, simd128 in wasm), compiled again with AVX2+FMA on x86-64 and
//! chosen at run time, the only `unsafe` here; its multiply-add is the surrogate's
//! [`glidewright_surrogate::lanes::madd`], relaxed SIMD in that wasm build. No crate does
//! this: it is a 20-term weighted sum, not a GEMM worth one, and `multiversion`'s dispatch
//! would add a proc-macro dependency for the four functions below. Packing, with the search
//! for the extreme vertices, takes ~19 ms natively, once per design space.

use crate::Tube;

/// Candidates blended together: with a vector of `W` lanes per chunk, 8 accumulators leave
/// room in the 16 registers of SSE2, AVX2 and wasm engines.
const GROUP: usize = 8;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Isa {
    /// The build's own target: SSE2 on x86-64, simd128 in wasm.
    Baseline,
    /// AVX2 and FMA, detected at run time. No AVX-512 build: LLVM compiled this loop for
    /// it with gathers, at 110 us per candidate against AVX2's 7.
    #[cfg(target_arch = "x86_64")]
    Avx2Fma,
}

impl Isa {
    fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                return Isa::Avx2Fma;
            }
        }
        Isa::Baseline
    }

    /// Lanes of a chunk: the vector width in f32.
    fn width(self) -> usize {
        match self {
            Isa::Baseline => 4,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2Fma => 8,
        }
    }
}

/// The base shapes' vertices, packed for blending groups of candidates.
#[derive(Clone, Debug)]
pub(crate) struct BlendKernel {
    isa: Isa,
    shapes: usize,
    vertices: usize,
    /// `vertices` rounded up to a multiple of the width; the padding repeats vertex 0, so it
    /// moves no bounding box.
    padded: usize,
    /// `[axis][chunk][shape][width]`.
    packed: Vec<f32>,
    /// Per axis, the vertices that can be lowest and highest in some blend ([`extremes`]).
    extremes: [[Vec<usize>; 2]; 3],
}

impl BlendKernel {
    /// Packs `bases` (each shape's vertices) for this CPU.
    pub(crate) fn new(bases: &[Vec<[f32; 3]>]) -> BlendKernel {
        BlendKernel::with_isa(bases, Isa::detect())
    }

    fn with_isa(bases: &[Vec<[f32; 3]>], isa: Isa) -> BlendKernel {
        let width = isa.width();
        let vertices = bases[0].len();
        let padded = vertices.div_ceil(width) * width;
        let mut packed = Vec::with_capacity(3 * padded * bases.len());
        for axis in 0..3 {
            for chunk in 0..padded / width {
                for base in bases {
                    packed.extend(
                        (chunk * width..(chunk + 1) * width).map(|i| base[if i < vertices { i } else { 0 }][axis]),
                    );
                }
            }
        }
        let extremes = [0, 1, 2].map(|axis| [extremes(bases, axis, 1.0), extremes(bases, axis, -1.0)]);
        BlendKernel { isa, shapes: bases.len(), vertices, padded, packed, extremes }
    }

    /// For each candidate (barycentric weights over the base shapes), the summed depth (m)
    /// to which its hull's vertices reach into `tube`, as [`crate::tube_violation`] of its
    /// blended mesh measures it (to f32 rounding, summed in another order). `scratch` holds
    /// the blended vertices: kept by the caller, because a fresh 0.5 MB buffer per call is
    /// mapped and faulted in by the allocator each time, which cost more than the blend.
    pub(crate) fn tube_violations(&self, weights: &[&[f64]], tube: &Tube, scratch: &mut Vec<f32>) -> Vec<f64> {
        let half = (0.5 * tube.length + tube.clearance) as f32;
        let radius = (0.5 * tube.diameter + tube.clearance) as f32;
        scratch.resize(GROUP * 3 * self.padded, 0.0);
        let out = scratch.as_mut_slice();
        let mut depths = Vec::with_capacity(weights.len());
        let mut w = vec![0.0f32; self.shapes * GROUP];
        for group in weights.chunks(GROUP) {
            // Shape-major, so the kernel reads one shape's GROUP weights at a time; missing
            // candidates are zero weights whose results are dropped.
            w.fill(0.0);
            for (g, wg) in group.iter().enumerate() {
                debug_assert_eq!(wg.len(), self.shapes);
                for (k, v) in wg.iter().enumerate() {
                    w[k * GROUP + g] = *v as f32;
                }
            }
            self.isa.blend_and_check(self, &w, out, half, radius, &mut depths, group.len());
        }
        depths
    }
}

/// The vertices that can be the lowest along `axis` (the highest for `sign` -1) in some
/// blend of `bases`: those no other vertex dominates, i.e. lies at least as low in every base
/// shape (then it lies as low in every blend). Of 5122 vertices, 37 to 456 per side are left
/// on the shipped shapes, so the bounding box costs a few hundred loads instead of a pass
/// over the mesh (that pass, a min/max reduction, LLVM would not vectorise cleanly).
fn extremes(bases: &[Vec<[f32; 3]>], axis: usize, sign: f32) -> Vec<usize> {
    let at = |v: usize, k: usize| sign * bases[k][v][axis];
    let mean = |v: usize| (0..bases.len()).map(|k| at(v, k)).sum::<f32>();
    // Lowest mean first: a dominating vertex has the lower mean, so it is met first.
    let mut order: Vec<usize> = (0..bases[0].len()).collect();
    order.sort_by(|&a, &b| mean(a).total_cmp(&mean(b)).then(a.cmp(&b)));
    let mut front: Vec<usize> = Vec::new();
    for v in order {
        if !front.iter().any(|&u| (0..bases.len()).all(|k| at(u, k) <= at(v, k))) {
            front.push(v);
        }
    }
    front
}

impl Isa {
    /// [`blend`] in this build.
    fn blend(self, k: &BlendKernel, w: &[f32], out: &mut [f32]) {
        match self {
            Isa::Baseline => blend_baseline(k, w, out),
            // SAFETY: `Isa::Avx2Fma` exists only where `detect` found AVX2 and FMA on this
            // CPU, the target features `blend_avx2_fma` is compiled with.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2Fma => unsafe { blend_avx2_fma(k, w, out) },
        }
    }

    /// [`depth`] in this build. Its own function, not inlined into the blend's: there LLVM
    /// lost that `x` does not alias `y` and `z`, and a run-time overlap check sent every
    /// call down the scalar loop.
    #[allow(clippy::too_many_arguments)]
    fn depth(
        self,
        x: &mut [f32],
        y: &[f32],
        z: &[f32],
        extremes: &[[Vec<usize>; 2]; 3],
        vertices: usize,
        half: f32,
        radius: f32,
    ) -> f64 {
        match self {
            Isa::Baseline => depth_baseline(x, y, z, extremes, vertices, half, radius),
            // SAFETY: as for `blend`.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2Fma => unsafe { depth_avx2_fma(x, y, z, extremes, vertices, half, radius) },
        }
    }

    /// Blends one group into `out` (`[candidate][axis][padded]`) and pushes the depths of
    /// its first `used` candidates.
    #[allow(clippy::too_many_arguments)]
    fn blend_and_check(
        self,
        k: &BlendKernel,
        w: &[f32],
        out: &mut [f32],
        half: f32,
        radius: f32,
        depths: &mut Vec<f64>,
        used: usize,
    ) {
        self.blend(k, w, out);
        for xyz in out.chunks_exact_mut(3 * k.padded).take(used) {
            let (x, yz) = xyz.split_at_mut(k.padded);
            let (y, z) = yz.split_at(k.padded);
            depths.push(self.depth(x, y, z, &k.extremes, k.vertices, half, radius));
        }
    }
}

#[inline(never)]
fn blend_baseline(k: &BlendKernel, w: &[f32], out: &mut [f32]) {
    blend::<4, false>(k, w, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline(never)]
unsafe fn blend_avx2_fma(k: &BlendKernel, w: &[f32], out: &mut [f32]) {
    blend::<8, true>(k, w, out)
}

#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn depth_baseline(
    x: &mut [f32],
    y: &[f32],
    z: &[f32],
    extremes: &[[Vec<usize>; 2]; 3],
    vertices: usize,
    half: f32,
    radius: f32,
) -> f64 {
    depth::<4>(x, y, z, extremes, vertices, half, radius)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline(never)]
#[allow(clippy::too_many_arguments)]
unsafe fn depth_avx2_fma(
    x: &mut [f32],
    y: &[f32],
    z: &[f32],
    extremes: &[[Vec<usize>; 2]; 3],
    vertices: usize,
    half: f32,
    radius: f32,
) -> f64 {
    depth::<8>(x, y, z, extremes, vertices, half, radius)
}

/// `out[g][axis] = sum_k w[k][g] * base_k[axis]` for the group's candidates, chunk by chunk:
/// the chunk's base vertices (all shapes, contiguous) are loaded once for the group, and the
/// group's sums stay in registers until stored.
#[inline(always)]
fn blend<const W: usize, const FMA: bool>(k: &BlendKernel, w: &[f32], out: &mut [f32]) {
    let chunks = k.padded / W;
    let block = k.shapes * W;
    for axis in 0..3 {
        for chunk in 0..chunks {
            let bases = &k.packed[(axis * chunks + chunk) * block..][..block];
            let mut acc = [[0.0f32; W]; GROUP];
            for (base, wk) in bases.chunks_exact(W).zip(w.chunks_exact(GROUP)) {
                let base: &[f32; W] = base.try_into().expect("W lanes");
                for (a, &wg) in acc.iter_mut().zip(wk) {
                    glidewright_surrogate::lanes::madd::<W, FMA>(wg, base, a);
                }
            }
            for (g, a) in acc.iter().enumerate() {
                out[(g * 3 + axis) * k.padded + chunk * W..][..W].copy_from_slice(a);
            }
        }
    }
}

/// The lowest of `axis[i]` over `indices` (of `-axis[i]` if `NEGATE`), in `W` lanes: one
/// running minimum was a chain of dependent `minss`, half the check's time.
#[inline(always)]
fn lowest<const W: usize, const NEGATE: bool>(axis: &[f32], indices: &[usize]) -> f32 {
    let mut low = [f32::MAX; W];
    let mut chunks = indices.chunks_exact(W);
    for c in &mut chunks {
        for (m, &i) in low.iter_mut().zip(c) {
            let v = if NEGATE { -axis[i] } else { axis[i] };
            *m = if v < *m { v } else { *m };
        }
    }
    let rest = chunks.remainder().iter().map(|&i| if NEGATE { -axis[i] } else { axis[i] });
    low.into_iter().chain(rest).fold(f32::MAX, f32::min)
}

/// [`crate::tube_violation`] over structure-of-arrays vertices (`x`, `y`, `z` padded to a
/// multiple of `W` by repeats of vertex 0; the first `vertices` count), the bounding box from
/// the `extremes` alone. Overwrites `x`.
#[inline(always)]
fn depth<const W: usize>(
    x: &mut [f32],
    y: &[f32],
    z: &[f32],
    extremes: &[[Vec<usize>; 2]; 3],
    vertices: usize,
    half: f32,
    radius: f32,
) -> f64 {
    let mut centre = [0.0f32; 3];
    for ((c, axis), [low, high]) in centre.iter_mut().zip([x, y, z]).zip(extremes) {
        *c = 0.5 * (lowest::<W, false>(axis, low) - lowest::<W, true>(axis, high));
    }
    let r2_max = radius * radius;
    // Branch-free (`&`, selects), so the lanes vectorise.
    let lane = |x: f32, y: f32, z: f32| {
        let axial = half - (x - centre[0]).abs();
        let (dy, dz) = (y - centre[1], z - centre[2]);
        let r2 = dy * dy + dz * dz;
        let radial = radius - r2.sqrt();
        let d = if axial < radial { axial } else { radial };
        if (axial > 0.0) & (r2 < r2_max) {
            d
        } else {
            0.0
        }
    };
    // Each vertex's depth in place of its x, as a plain elementwise loop: LLVM's loop
    // vectoriser takes it whole (its SLP pass, given the same body over W-lane arrays, split
    // the lanes 4 + 2 + 1 + 1).
    let (x, y, z) = (&mut x[..vertices], &y[..vertices], &z[..vertices]);
    for ((x, &y), &z) in x.iter_mut().zip(y).zip(z) {
        *x = lane(*x, y, z);
    }
    let mut sum = [0.0f32; W];
    let mut chunks = x.chunks_exact(W);
    for c in &mut chunks {
        for (s, d) in sum.iter_mut().zip(c) {
            *s += d;
        }
    }
    let tail: f32 = chunks.remainder().iter().sum();
    sum.iter().map(|&s| s as f64).sum::<f64>() + tail as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tube_violation;

    /// Three little meshes whose blends straddle the tube, in a space small enough to check
    /// by hand: 10 vertices (not a multiple of any width, so the padding is exercised).
    fn bases() -> Vec<Vec<[f32; 3]>> {
        (0..3)
            .map(|k| {
                (0..10)
                    .map(|i| {
                        let t = i as f32 / 9.0;
                        let r = 0.015 * (1 + i % 4) as f32 * (0.6 + 1.2 * k as f32);
                        let a = 2.4 * i as f32;
                        [-0.6 + 1.2 * t + 0.1 * k as f32, r * a.cos(), r * a.sin() + 0.01 * k as f32]
                    })
                    .collect()
            })
            .collect()
    }

    fn isas() -> Vec<Isa> {
        let mut isas = vec![Isa::Baseline];
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                isas.push(Isa::Avx2Fma);
            }
        }
        isas
    }

    #[test]
    fn every_isa_matches_the_one_mesh_check() {
        let bases = bases();
        let tube = Tube { length: 0.8, diameter: 0.06, clearance: 0.0 };
        // Eleven candidates: a full group and a partial one.
        let weights: Vec<Vec<f64>> = (0..11)
            .map(|c| {
                let raw = [1.0 + c as f64, 0.3 * c as f64, (11 - c) as f64];
                let total: f64 = raw.iter().sum();
                raw.iter().map(|v| v / total).collect()
            })
            .collect();
        let refs: Vec<&[f64]> = weights.iter().map(|w| w.as_slice()).collect();
        let expected: Vec<f64> = weights
            .iter()
            .map(|w| {
                // The blended mesh, vertex by vertex, as the optimiser once built it.
                let xyz: Vec<f32> = (0..10 * 3)
                    .map(|j| w.iter().zip(&bases).map(|(&wk, b)| wk as f32 * b[j / 3][j % 3]).sum())
                    .collect();
                tube_violation(&xyz, &tube)
            })
            .collect();
        assert!(
            expected.contains(&0.0) && expected.iter().any(|&d| d > 0.0),
            "the test needs both kinds: {expected:?}"
        );
        for isa in isas() {
            let got = BlendKernel::with_isa(&bases, isa).tube_violations(&refs, &tube, &mut Vec::new());
            assert_eq!(got.len(), expected.len());
            for (g, e) in got.iter().zip(&expected) {
                assert_eq!(*g == 0.0, *e == 0.0, "{isa:?}: {got:?} vs {expected:?}");
                assert!((g - e).abs() <= 1e-5 * e.max(1e-3), "{isa:?}: {got:?} vs {expected:?}");
            }
        }
    }
}
