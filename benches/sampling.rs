//! Sampling throughput: one batched `LevelSetGrid::sample` call (one FFI crossing, TBB inside)
//! against one call per point, on a sphere's narrow band.

use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::DVec3;
use levelset_grid::LevelSetGrid;
use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};

/// `n` points scattered through the band of a sphere of radius 20 (fixed seed).
fn points(n: usize) -> Vec<DVec3> {
    let mut rng = SmallRng::seed_from_u64(1);
    (0..n)
        .map(|_| {
            let d = (DVec3::from_array(rng.random()) - 0.5).normalize_or(DVec3::X);
            d * (19.5 + rng.random::<f64>())
        })
        .collect()
}

fn sampling(c: &mut Criterion) {
    let grid = LevelSetGrid::sphere(DVec3::ZERO, 20.0, 0.2, 3.0).unwrap();
    let kernels = if LevelSetGrid::vector_kernels_active() {
        "AVX-512"
    } else {
        "scalar (LEVELSET_GRID_SCALAR, or no AVX-512)"
    };
    eprintln!("point kernels: {kernels}");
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
