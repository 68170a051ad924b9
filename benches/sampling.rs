//! Sampling throughput: one batched `LevelSetGrid::sample` call (one FFI crossing, TBB inside)
//! against one call per point, on a sphere's narrow band.

use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::DVec3;
use levelset_grid::LevelSetGrid;

/// `n` points scattered through the band of a sphere of radius 20 (fixed xorshift sequence).
fn points(n: usize) -> Vec<DVec3> {
    let mut x = 0x2545_F491_4F6C_DD1Du64;
    let mut next = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let d = DVec3::new(next() - 0.5, next() - 0.5, next() - 0.5).normalize_or(DVec3::X);
            d * (19.5 + next())
        })
        .collect()
}

fn sampling(c: &mut Criterion) {
    let grid = LevelSetGrid::sphere(DVec3::ZERO, 20.0, 0.2, 3.0).unwrap();
    let mut group = c.benchmark_group("sample");
    group
        .sample_size(20)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5));

    let batch = points(100_000);
    group.throughput(Throughput::Elements(batch.len() as u64));
    group.bench_with_input(BenchmarkId::new("batch", batch.len()), &batch, |b, p| {
        b.iter(|| grid.sample(p).unwrap())
    });

    let single = points(10_000);
    group.throughput(Throughput::Elements(single.len() as u64));
    group.bench_with_input(
        BenchmarkId::new("per_point", single.len()),
        &single,
        |b, p| {
            b.iter(|| {
                p.iter()
                    .map(|q| grid.sample(std::slice::from_ref(q)).unwrap()[0])
                    .sum::<f64>()
            })
        },
    );
    group.finish();
}

criterion_group!(benches, sampling);
criterion_main!(benches);
