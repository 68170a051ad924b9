//! Building a level set from a mesh: `LevelSetGrid::from_mesh` (validation, memory estimate,
//! zero-copy triangles, progress/cancel interrupter, interior check) against
//! `reference::mesh_to_level_set`, the plain `tools::meshToLevelSet` call made directly in C++,
//! in each sign mode the mesh allows (Auto, the default, among them), and beside them the
//! winding number evaluated at every band voxel (what the winding mode avoids).
//!
//! Models come from $LSG_MODELS (default ../shared/models); missing models are skipped.

mod common;

use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use levelset_grid::{reference, BuildSettings, LevelSetGrid, SignMode, TriangleMesh};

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
        ("teapot", "teapot.stl", 1.0),
        ("bridge_spiral_test", "bridge_spiral_test.stl", 1.0),
        ("extra_surface_broken", "extra_surface_broken.stl", 1.0),
    ] {
        let mesh = match TriangleMesh::from_path(common::models_dir().join(file)) {
            Ok(m) if scale == 1.0 => m,
            Ok(m) => m.scaled(scale).unwrap(),
            Err(e) => {
                eprintln!("{file}: {e}: skipped");
                continue;
            }
        };
        let settings = BuildSettings::new(H).sign(SignMode::Flood);
        // Same grid both ways, or the comparison means nothing.
        let ours = LevelSetGrid::from_mesh(&mesh, &settings).unwrap();
        assert!(ours
            .identical(&reference::mesh_to_level_set(&mesh, H, 3.0).unwrap())
            .unwrap());
        let mut centres = Vec::new();
        ours.for_each_active_batch(4096, |ijk, _| {
            centres.extend(ijk.iter().map(|k| k.as_dvec3() * H))
        })
        .unwrap();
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
        // Auto (the default) picks Exact or Winding by the mesh; both are timed beside it.
        let modes: &[SignMode] = if mesh.is_closed() {
            &[SignMode::Auto, SignMode::Exact, SignMode::Winding]
        } else {
            &[SignMode::Auto, SignMode::Winding]
        };
        for &mode in modes {
            let settings = BuildSettings::new(H).sign(mode);
            group.bench_with_input(
                BenchmarkId::new(format!("from_mesh_{mode}"), name),
                &mesh,
                |b, m| b.iter(|| LevelSetGrid::from_mesh(m, &settings).unwrap()),
            );
        }
        group.bench_with_input(
            BenchmarkId::new("winding_at_every_band_voxel", name),
            &mesh,
            |b, m| b.iter(|| m.winding_numbers(&centres).unwrap()),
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
