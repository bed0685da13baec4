//! Lane arithmetic of the hot loops: `acc += x * w` over a fixed number of f32 lanes (the
//! fused kernel's tiles and the design crate's blend of base meshes) and the tiles' tanh.
//!
//! Plain lane-by-lane Rust that LLVM vectorises, a fused multiply-add where the build has FMA
//! (`FMA`, the x86-64 builds chosen at run time). The wasm build with relaxed SIMD
//! (`scripts/build-web` makes it beside the simd128 one; the page loads it where the browser
//! validates relaxed SIMD) uses `f32x4.relaxed_madd`, which engines with FMA run as one
//! instruction: LLVM will not contract `a * b + c` into it by itself (relaxed madd may round
//! once or twice, so it is no exact `fma`), hence the intrinsic here.

/// `acc[i] += x * w[i]` for every lane. `N` must be a multiple of 4.
#[inline(always)]
pub fn madd<const N: usize, const FMA: bool>(x: f32, w: &[f32; N], acc: &mut [f32; N]) {
    debug_assert!(N % 4 == 0, "madd lanes come in fours");
    #[cfg(all(target_arch = "wasm32", target_feature = "relaxed-simd"))]
    {
        use core::arch::wasm32::{f32x4, f32x4_extract_lane, f32x4_relaxed_madd, f32x4_splat};
        let xv = f32x4_splat(x);
        for (a, w) in acc.chunks_exact_mut(4).zip(w.chunks_exact(4)) {
            // Lane constructors and extracts: LLVM folds them into v128 loads and stores.
            let r = f32x4_relaxed_madd(xv, f32x4(w[0], w[1], w[2], w[3]), f32x4(a[0], a[1], a[2], a[3]));
            a[0] = f32x4_extract_lane::<0>(r);
            a[1] = f32x4_extract_lane::<1>(r);
            a[2] = f32x4_extract_lane::<2>(r);
            a[3] = f32x4_extract_lane::<3>(r);
        }
    }
    #[cfg(not(all(target_arch = "wasm32", target_feature = "relaxed-simd")))]
    for (a, &wi) in acc.iter_mut().zip(w) {
        *a = if FMA { x.mul_add(wi, *a) } else { *a + x * wi };
    }
}

/// [`crate::fused::tanh`] of every lane, in place. In the relaxed-SIMD wasm build the same
/// steps run on v128 with relaxed multiply-adds in the Horner steps; elsewhere lane by lane,
/// which LLVM vectorises.
#[inline(always)]
pub(crate) fn tanh<const N: usize, const FMA: bool>(v: &mut [f32; N]) {
    debug_assert!(N % 4 == 0, "tanh lanes come in fours");
    #[cfg(all(target_arch = "wasm32", target_feature = "relaxed-simd"))]
    for c in v.chunks_exact_mut(4) {
        use crate::fused::{TANH_CLAMP, TANH_P, TANH_Q};
        use core::arch::wasm32::*;
        let k = f32x4_splat;
        let x = f32x4_pmax(f32x4_pmin(f32x4(c[0], c[1], c[2], c[3]), k(TANH_CLAMP)), k(-TANH_CLAMP));
        let s = f32x4_mul(x, x);
        let horner = |c: &[f32]| c[1..].iter().fold(k(c[0]), |p, &c| f32x4_relaxed_madd(p, s, k(c)));
        let out = f32x4_div(f32x4_mul(x, horner(&TANH_P)), horner(&TANH_Q));
        c[0] = f32x4_extract_lane::<0>(out);
        c[1] = f32x4_extract_lane::<1>(out);
        c[2] = f32x4_extract_lane::<2>(out);
        c[3] = f32x4_extract_lane::<3>(out);
    }
    #[cfg(not(all(target_arch = "wasm32", target_feature = "relaxed-simd")))]
    for x in v.iter_mut() {
        *x = crate::fused::tanh::<FMA>(*x);
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn adds_the_products_lane_by_lane() {
        let w: [f32; 8] = std::array::from_fn(|i| i as f32 - 3.0);
        for fma in [false, true] {
            let mut acc = [0.5f32; 8];
            if fma {
                super::madd::<8, true>(2.0, &w, &mut acc);
            } else {
                super::madd::<8, false>(2.0, &w, &mut acc);
            }
            let expected: [f32; 8] = std::array::from_fn(|i| 0.5 + 2.0 * (i as f32 - 3.0));
            assert_eq!(acc, expected);
        }
    }
}
