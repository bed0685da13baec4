//! Surrogate inference on the shipped model: evaluations per second at batch 1, 12 (one
//! CMA-ES generation) and 64, on one thread. Run: `cargo bench -p glidewright-surrogate`.
#![allow(missing_docs)] // criterion_group! generates an undocumented function
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use glidewright_surrogate::Surrogate;

fn inference(c: &mut Criterion) {
    // One thread: the figure the issue asks for, and what a browser tab gets.
    std::env::set_var("RAYON_NUM_THREADS", "1");
    let models = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/");
    let json = std::fs::read_to_string(format!("{models}surrogate.json")).expect("a shipped model");
    let weights = std::fs::read(format!("{models}surrogate.safetensors")).expect("a shipped model");
    let s = Surrogate::from_bytes(&json, &weights).expect("the shipped model loads");
    let library = glidewright_hull::Library::shipped().unwrap();
    let mut group = c.benchmark_group(format!("surrogate, {} members, hidden {:?}", s.meta.members, s.meta.hidden));
    for batch in [1usize, 12, 64] {
        let inputs: Vec<(&[f64], f64)> =
            (0..batch).map(|i| (library.shapes[i % 20].params.as_slice(), -30.0 + (i % 61) as f64)).collect();
        group.throughput(Throughput::Elements(batch as u64));
        group.bench_function(format!("batch {batch}"), |b| b.iter(|| s.predict(std::hint::black_box(&inputs)).unwrap()));
    }
    group.finish();
}

criterion_group!(benches, inference);
criterion_main!(benches);
