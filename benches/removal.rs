//! Material removal: a 6 mm ball pass 1.5 mm deep through a 40 mm box (0.2 mm voxels), swept
//! move by move, as one batch of 1 mm moves, as one long move, and by OpenVDB's particle
//! route (particlesToSdf + csgDifference) side by side; and 10 passes 2 mm below
//! the top of featuretype when the models are present.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use glam::DVec3;
use levelset_grid::{reference, BuildSettings, Cutter, LevelSetGrid, Pose, TriangleMesh};

fn pass(y: f64, z: f64, x0: f64, x1: f64, pieces: usize) -> Vec<(Pose, DVec3)> {
    let x = |i: usize| x0 + (x1 - x0) * i as f64 / pieces as f64;
    (0..pieces)
        .map(|i| {
            let p = Pose::new(DVec3::new(x(i), y, z), DVec3::Z).unwrap();
            (p, DVec3::new(x(i + 1), y, z))
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let ball: Cutter = "ball:6:30".parse().unwrap();
    let stock = LevelSetGrid::cuboid(DVec3::splat(-20.0), DVec3::splat(20.0), 0.2, 3.0).unwrap();
    let mut g = c.benchmark_group("removal/box");
    g.sample_size(20);
    g.throughput(Throughput::Elements(50)); // mm of pass
    let moves = pass(0.0, 18.5, -25.0, 25.0, 50);
    g.bench_function("50 x 1 mm moves, one call each", |b| {
        b.iter_batched_ref(
            || stock.try_clone().unwrap(),
            |grid| {
                for m in &moves {
                    black_box(grid.remove_swept(&ball, std::slice::from_ref(m)).unwrap());
                }
            },
            BatchSize::LargeInput,
        )
    });
    g.bench_function("50 x 1 mm moves, one call", |b| {
        b.iter_batched_ref(
            || stock.try_clone().unwrap(),
            |grid| black_box(grid.remove_swept(&ball, &moves).unwrap()),
            BatchSize::LargeInput,
        )
    });
    let long = pass(0.0, 18.5, -25.0, 25.0, 1);
    g.bench_function("one 50 mm move", |b| {
        b.iter_batched_ref(
            || stock.try_clone().unwrap(),
            |grid| black_box(grid.remove_swept(&ball, &long).unwrap()),
            BatchSize::LargeInput,
        )
    });
    // OpenVDB's particle route: spheres along the ball's centre every half voxel, rasterized
    // and subtracted (the ball only; the shank stays above the box here).
    let centres: Vec<DVec3> = (0..=500)
        .map(|i| DVec3::new(-25.0 + 0.1 * f64::from(i), 0.0, 21.5))
        .collect();
    g.bench_function("particle sweep (particlesToSdf + csgDifference)", |b| {
        b.iter_batched_ref(
            || stock.try_clone().unwrap(),
            |grid| reference::remove_by_particles(grid, 3.0, &centres).unwrap(),
            BatchSize::LargeInput,
        )
    });
    g.finish();

    let dir = std::env::var_os("LSG_MODELS").map(PathBuf::from);
    let Some(path) = dir
        .map(|d| d.join("featuretype.stl"))
        .filter(|p| p.exists())
    else {
        eprintln!("LSG_MODELS not set: the featuretype removal bench is skipped");
        return;
    };
    let mesh = TriangleMesh::from_path(&path)
        .unwrap()
        .scaled(25.4)
        .unwrap();
    let part = LevelSetGrid::from_mesh(&mesh, &BuildSettings::new(0.2)).unwrap();
    let passes: Vec<_> = (0..10)
        .flat_map(|i| pass(-31.75 + 6.35 * (i as f64 + 0.5), 32.925, -68.5, 68.5, 1))
        .collect();
    let mut g = c.benchmark_group("removal/featuretype");
    g.sample_size(10);
    g.throughput(Throughput::Elements(1370)); // mm of passes
    g.bench_function("10 passes 2 mm below the top", |b| {
        b.iter_batched_ref(
            || part.try_clone().unwrap(),
            |grid| black_box(grid.remove_swept(&ball, &passes).unwrap()),
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
