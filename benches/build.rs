//! Building a level set from a mesh: `LevelSetGrid::from_mesh` (validation, memory estimate,
//! zero-copy triangles, progress/cancel interrupter, interior check) against
//! `reference::mesh_to_level_set`, the plain `tools::meshToLevelSet` call made directly in C++.
//!
//! Models come from $LSG_MODELS (default ../shared/models); missing models are skipped.

mod common;

use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use levelset_grid::{reference, BuildSettings, LevelSetGrid, TriangleMesh};

const H: f64 = 0.2;

fn build(c: &mut Criterion) {
    let mut group = c.benchmark_group("build_0.2mm");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(2))
        .measurement_time(Duration::from_secs(12));
    for (name, file, scale) in [
        ("spot", "spot.obj", 50.0),
        ("tolerance_test", "tolerance_test.stl", 1.0),
    ] {
        let mesh = match TriangleMesh::from_path(common::models_dir().join(file)) {
            Ok(m) if scale == 1.0 => m,
            Ok(m) => m.scaled(scale).unwrap(),
            Err(e) => {
                eprintln!("{file}: {e}: skipped");
                continue;
            }
        };
        let settings = BuildSettings::new(H);
        // Same grid both ways, or the comparison means nothing.
        let ours = LevelSetGrid::from_mesh(&mesh, &settings).unwrap();
        assert!(ours
            .identical(&reference::mesh_to_level_set(&mesh, H, 3.0).unwrap())
            .unwrap());
        eprintln!(
            "{name}: {} triangles, {} active voxels",
            mesh.triangle_count(),
            ours.active_voxel_count()
        );
        drop(ours);
        group.bench_with_input(
            BenchmarkId::new("LevelSetGrid::from_mesh", name),
            &mesh,
            |b, m| b.iter(|| LevelSetGrid::from_mesh(m, &settings).unwrap()),
        );
        group.bench_with_input(
            BenchmarkId::new("cpp_meshToLevelSet", name),
            &mesh,
            |b, m| b.iter(|| reference::mesh_to_level_set(m, H, 3.0).unwrap()),
        );
    }
    group.finish();
}

criterion_group!(benches, build);
criterion_main!(benches);
