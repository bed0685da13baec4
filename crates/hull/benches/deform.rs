//! Deforming the rest mesh: the per-frame cost of a handle drag and of a full design change.
#![allow(missing_docs)] // criterion_group! generates an undocumented function
use criterion::{criterion_group, criterion_main, Criterion};
use glidewright_hull::{validity, Ellipsoid, Library, ShapeSpace, PARAMS};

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

criterion_group!(benches, deform, validity);
criterion_main!(benches);
