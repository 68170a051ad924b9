//! Hybrid-cell benchmarks: pose checks (cutter + holder) near contact, drop-cutter rasters with
//! and without the holder, and one-voxel layer deposits of a build state. Models from
//! LSG_MODELS, else ../shared/models.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use glam::{DVec2, DVec3};
use levelset_grid::levelset_cam::CheckSettings;
use levelset_grid::{
    Axis, BuildSettings, BuildState, CollisionModel, CollisionSettings, CuttingTool, LevelSetGrid,
    Pose, TriangleMesh,
};
use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};

fn models_dir() -> PathBuf {
    std::env::var_os("LSG_MODELS")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/models"))
}

fn mesh(file: &str, scale: f32) -> Option<TriangleMesh> {
    let m = TriangleMesh::from_path(models_dir().join(file)).ok()?;
    Some(if scale == 1.0 {
        m
    } else {
        m.scaled(scale).unwrap()
    })
}

/// Poses like the checker's (`check.py poses`): random xy over the part, the cutter (not the
/// holder) dropped to contact, then moved ±0.05 mm along the axis; half with axes tilted up to
/// 30°.
fn near_contact_poses(
    model: &CollisionModel,
    cutter: &CuttingTool,
    m: &TriangleMesh,
    n: usize,
) -> Vec<Pose> {
    let (lo, hi) = m.bbox();
    let (lo, hi) = (lo.as_dvec3(), hi.as_dvec3());
    let mut rng = SmallRng::seed_from_u64(7);
    let xy: Vec<DVec2> = (0..n)
        .map(|_| DVec2::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y)))
        .collect();
    let s = CheckSettings::default();
    let drops = model.drop(cutter, &xy, hi.z + 1.0, lo.z, &s).unwrap();
    drops
        .iter()
        .map(|d| {
            let th: f64 = rng.random_range(0.0..30f64.to_radians());
            let ph: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            let axis = if rng.random_bool(0.5) {
                DVec3::Z
            } else {
                DVec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos())
            };
            let off = if rng.random_bool(0.5) { 0.05 } else { -0.05 };
            Pose::new(d.tip + axis * off, axis).unwrap()
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let tool = CuttingTool::new("ball:6:30".parse().unwrap(), Some("20:40".parse().unwrap()));
    let cutter = CuttingTool::new(tool.cutter, None);
    let s = CheckSettings::default();
    for (file, scale) in [("featuretype.stl", 25.4f32), ("spot.obj", 50.0)] {
        let Some(m) = mesh(file, scale) else {
            eprintln!("{file} not found in {}: skipped", models_dir().display());
            continue;
        };
        let model = CollisionModel::for_tool(&m, &tool, &CollisionSettings::new(0.2)).unwrap();
        let poses = near_contact_poses(&model, &cutter, &m, 100_000);
        let mut g = c.benchmark_group(format!("hybrid/{file}"));
        g.sample_size(10).measurement_time(Duration::from_secs(4));
        g.throughput(Throughput::Elements(poses.len() as u64));
        g.bench_function("check tool+holder near contact", |b| {
            b.iter(|| black_box(model.check(&tool, &poses, &s).unwrap()))
        });
        let (lo, hi) = m.bbox();
        let (lo, hi) = (lo.as_dvec3(), hi.as_dvec3());
        let raster: Vec<DVec2> = (0..)
            .map(|j| lo.y + 0.5 * f64::from(j))
            .take_while(|&y| y <= hi.y)
            .flat_map(|y| {
                (0..)
                    .map(move |i| lo.x + 0.5 * f64::from(i))
                    .take_while(move |&x| x <= hi.x)
                    .map(move |x| DVec2::new(x, y))
            })
            .collect();
        g.throughput(Throughput::Elements(raster.len() as u64));
        g.bench_function("drop raster 0.5 mm", |b| {
            b.iter(|| black_box(model.drop(&cutter, &raster, hi.z + 1.0, lo.z, &s).unwrap()))
        });
        g.bench_function("drop raster 0.5 mm with holder", |b| {
            b.iter(|| black_box(model.drop(&tool, &raster, hi.z + 1.0, lo.z, &s).unwrap()))
        });
        g.finish();
    }
    for (file, scale) in [("tolerance_test.stl", 1.0f32), ("spot.obj", 50.0)] {
        let Some(m) = mesh(file, scale) else { continue };
        let part = LevelSetGrid::from_mesh(&m, &BuildSettings::new(0.2)).unwrap();
        let (z0, z1) = part.surface_extent(Axis::Z).unwrap().unwrap();
        let mut g = c.benchmark_group(format!("build_state/{file}"));
        g.sample_size(10);
        g.bench_function("deposit one voxel layer (mid-height)", |b| {
            let mut state = BuildState::new(&part, Axis::Z).unwrap();
            state.deposit_to(0.5 * (z0 + z1)).unwrap();
            b.iter(|| {
                if state.front() > z1 {
                    state = BuildState::new(&part, Axis::Z).unwrap();
                    state.deposit_to(0.5 * (z0 + z1)).unwrap();
                }
                state.deposit_layer(0.2).unwrap();
            })
        });
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
