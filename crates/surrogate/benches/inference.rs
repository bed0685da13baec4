//! Surrogate inference on the shipped model, one thread: criterion's timings of the fused
//! kernel (`predict`) and of the candle tensor path (`predict_candle`) at batch 1, 12 (one
//! CMA-ES generation) and 64, then a summary in evaluations per second with the ratio
//! fused / candle (best of interleaved rounds, so the two see the same machine load), and the
//! `gemm` crate doing only the matrix products, for comparison with the hand-written kernel.
//! Run: `cargo bench -p glidewright-surrogate`.
#![allow(missing_docs)] // criterion_group! generates an undocumented function
use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use glidewright_surrogate::Surrogate;

const BATCHES: [usize; 3] = [1, 12, 64];

fn model() -> Surrogate {
    // GLIDEWRIGHT_MODELS=DIR/ measures another model (a candidate before it ships).
    let models = std::env::var("GLIDEWRIGHT_MODELS")
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/").to_string());
    let json = std::fs::read_to_string(format!("{models}surrogate.json")).expect("a shipped model");
    let weights = std::fs::read(format!("{models}surrogate.safetensors")).expect("a shipped model");
    Surrogate::from_bytes(&json, &weights).expect("the shipped model loads")
}

fn inputs(library: &glidewright_hull::Library, batch: usize) -> Vec<(&[f64], f64)> {
    (0..batch).map(|i| (library.shapes[i % 20].params.as_slice(), -30.0 + (i % 61) as f64)).collect()
}

/// Seconds per call of `f`, over calls filling about `round`.
fn per_call<F: FnMut()>(mut f: F, round: Duration) -> f64 {
    let t0 = Instant::now();
    let mut calls = 0u32;
    while t0.elapsed() < round / 4 {
        f();
        calls += 1;
    }
    let calls = (calls * 4).max(1);
    let t = Instant::now();
    for _ in 0..calls {
        f();
    }
    t.elapsed().as_secs_f64() / calls as f64
}

/// The matrix products of one forward pass through every member, by the `gemm` crate
/// (row-major, no bias or tanh: a lower bound on a gemm-based path).
fn gemm_products(s: &Surrogate, batch: usize, weights: &[Vec<Vec<f32>>], x: &[f32], h: &mut [Vec<f32>; 2]) {
    let widths: Vec<usize> =
        std::iter::once(glidewright_surrogate::INPUTS).chain(s.meta.hidden.iter().copied()).chain([3]).collect();
    for member in weights {
        for (l, w) in member.iter().enumerate() {
            let (k, n) = (widths[l], widths[l + 1]);
            let [a, b] = h;
            let (src, dst) = if l % 2 == 0 { (a, b) } else { (b, a) };
            let lhs = if l == 0 { x.as_ptr() } else { src.as_ptr() };
            // SAFETY: lhs is batch x k row-major, w is n x k row-major read as its transpose
            // (k x n), dst holds batch x n; all were sized for that.
            unsafe {
                gemm::gemm(
                    batch,
                    n,
                    k,
                    dst.as_mut_ptr(),
                    1,
                    n as isize,
                    false,
                    lhs,
                    1,
                    k as isize,
                    w.as_ptr(),
                    k as isize,
                    1,
                    0.0,
                    1.0,
                    false,
                    false,
                    false,
                    gemm::Parallelism::None,
                );
            }
        }
    }
}

fn inference(c: &mut Criterion) {
    // One thread: the figure the issue asks for, and what a browser tab gets.
    std::env::set_var("RAYON_NUM_THREADS", "1");
    let s = model();
    let library = glidewright_hull::Library::shipped().unwrap();
    let mut group = c.benchmark_group(format!("surrogate, {} members, hidden {:?}", s.meta.members, s.meta.hidden));
    group.measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_secs(1));
    for batch in BATCHES {
        let inputs = inputs(&library, batch);
        group.throughput(Throughput::Elements(batch as u64));
        group.bench_function(format!("fused, batch {batch}"), |b| b.iter(|| s.predict(black_box(&inputs)).unwrap()));
        group.bench_function(format!("candle, batch {batch}"), |b| {
            b.iter(|| s.predict_candle(black_box(&inputs)).unwrap())
        });
    }
    group.finish();

    // Random weights of the shipped shape for the gemm comparison (speed does not depend on
    // the values).
    let widths: Vec<usize> =
        std::iter::once(glidewright_surrogate::INPUTS).chain(s.meta.hidden.iter().copied()).chain([3]).collect();
    let weights: Vec<Vec<Vec<f32>>> = (0..s.meta.members)
        .map(|m| {
            widths
                .windows(2)
                .map(|p| (0..p[0] * p[1]).map(|i| ((i * 7 + m) % 13) as f32 * 0.01 - 0.06).collect())
                .collect()
        })
        .collect();
    let widest = *widths.iter().max().unwrap();

    let mut unfolded = s.clone();
    unfolded.set_span_fold(false);
    println!("\nevaluations per second, one thread (best of 7 interleaved rounds; the base shapes, in the span):");
    println!(
        "{:>6} {:>12} {:>12} {:>8} {:>14} {:>16}",
        "batch", "candle", "fused", "ratio", "gemm products", "fused, unfolded"
    );
    for batch in BATCHES {
        let inputs = inputs(&library, batch);
        let x: Vec<f32> = (0..batch * widths[0]).map(|i| (i % 17) as f32 * 0.1).collect();
        let mut h = [vec![0f32; batch * widest], vec![0f32; batch * widest]];
        let round = Duration::from_millis(150);
        let (mut candle, mut fused, mut products, mut plain) = (f64::MAX, f64::MAX, f64::MAX, f64::MAX);
        for _ in 0..7 {
            candle = candle.min(per_call(|| drop(black_box(s.predict_candle(black_box(&inputs)).unwrap())), round));
            fused = fused.min(per_call(|| drop(black_box(s.predict(black_box(&inputs)).unwrap())), round));
            products = products.min(per_call(|| gemm_products(&s, batch, &weights, black_box(&x), &mut h), round));
            plain = plain.min(per_call(|| drop(black_box(unfolded.predict(black_box(&inputs)).unwrap())), round));
        }
        let per_s = |t: f64| batch as f64 / t;
        println!(
            "{batch:>6} {:>12.0} {:>12.0} {:>7.1}x {:>14.0} {:>16.0}",
            per_s(candle),
            per_s(fused),
            candle / fused,
            per_s(products),
            per_s(plain)
        );
    }
}

criterion_group!(benches, inference);
criterion_main!(benches);
