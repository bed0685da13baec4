//! Deforming the rest mesh: the per-frame cost of a handle drag and of a full design change;
//! and the surrogate's hull features.
#![allow(missing_docs)] // criterion_group! generates an undocumented function
use criterion::{criterion_group, criterion_main, Criterion};
use glidewright_hull::{validity, Ellipsoid, FeatureSpace, Library, ShapeSpace, PARAMS};

fn deform(c: &mut Criterion) {
    // resolution 11: 110 stations x 88 points + 2 poles = 9682 vertices (~10k).
    let space = ShapeSpace::new(Ellipsoid { resolution: 11, ..Ellipsoid::default() });
    let n = space.rest.positions.len();
    let all: Vec<f64> = (0..PARAMS).map(|i| 0.001 * (i % 7) as f64 + 0.001).collect();
    let mut one = vec![0.0; PARAMS];
    one[20] = 0.01;
    let (mut scratch, mut out) = (Vec::new(), Vec::new());
    c.bench_function(&format!("deform all handles, {n} vertices"), |b| {
        b.iter(|| space.deform_into(std::hint::black_box(&all), &mut scratch, &mut out))
    });
    c.bench_function(&format!("deform one dragged handle, {n} vertices"), |b| {
        b.iter(|| space.deform_into(std::hint::black_box(&one), &mut scratch, &mut out))
    });
}

/// The validity check of a designer hull (5122 vertices), in full and geometry-only (what a
/// handle drag runs every frame).
fn validity(c: &mut Criterion) {
    let space = ShapeSpace::default();
    let library = Library::shipped().expect("shipped library");
    let mesh = space.deform_unchecked(&library.get("seaglider").expect("seaglider").params);
    let n = mesh.positions.len();
    c.bench_function(&format!("validity check, seaglider, {n} vertices"), |b| {
        b.iter(|| validity::check(std::hint::black_box(&mesh)))
    });
    c.bench_function(&format!("validity check_moved (geometry only), {n} vertices"), |b| {
        b.iter(|| validity::check_moved(std::hint::black_box(&mesh)))
    });
}

/// The surrogate's hull features of 64 base-shape rows (`FeatureSpace::features_of`), per row:
/// the share of them in a model that takes them (`cargo bench -p glidewright-surrogate`).
fn features(c: &mut Criterion) {
    let library = Library::shipped().expect("shipped library");
    let space = FeatureSpace::default();
    let rows: Vec<(&[f64], f64)> =
        (0..64).map(|i| (library.shapes[i % 20].params.as_slice(), -30.0 + (i % 61) as f64)).collect();
    let (mut scratch, mut out) = (Vec::new(), Vec::new());
    let mut group = c.benchmark_group("hull features");
    group.throughput(criterion::Throughput::Elements(rows.len() as u64));
    group.bench_function(format!("batch 64, {} vertices", space.vertices()), |b| {
        b.iter(|| {
            out.clear();
            space.features_of(std::hint::black_box(&rows), &mut scratch, &mut out)
        })
    });
    group.finish();
}

criterion_group!(benches, deform, validity, features);
criterion_main!(benches);
