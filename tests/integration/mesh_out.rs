//! Issue 12, grid → mesh: closed, outward-wound meshes whose volume is the grid's.

use std::collections::HashSet;
use std::f64::consts::PI;
use std::time::Instant;

use glam::DVec3;
use levelset_grid::{BuildSettings, Error, LevelSetGrid, MeshSettings, TriangleMesh};

use crate::common::{load, models_dir, scratch, MODELS};

/// Every edge is shared by exactly two triangles, with opposite orientations: each directed
/// edge occurs once and so does its reverse.
fn assert_closed_and_oriented(mesh: &TriangleMesh, what: &str) {
    let mut edges = HashSet::with_capacity(3 * mesh.triangle_count());
    for t in mesh.triangles() {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            assert!(
                edges.insert((a, b)),
                "{what}: edge {a}-{b} occurs twice in one direction"
            );
        }
    }
    let open = edges
        .iter()
        .filter(|(a, b)| !edges.contains(&(*b, *a)))
        .count();
    assert_eq!(open, 0, "{what}: {open} edges without an opposite twin");
    assert!(mesh.is_closed(), "{what}");
}

fn assert_within(x: f64, reference: f64, tolerance: f64, what: &str) {
    let err = (x - reference).abs() / reference.abs();
    assert!(
        err <= tolerance,
        "{what}: {x} vs {reference} ({:.3} %)",
        100.0 * err
    );
}

/// Meshes `grid`, checks closure and the volume against the grid's (within `tolerance`, a
/// fraction), and returns the mesh.
fn meshed(grid: &LevelSetGrid, adaptivity: f64, tolerance: f64, what: &str) -> TriangleMesh {
    let t = Instant::now();
    let settings = MeshSettings {
        adaptivity,
        ..MeshSettings::default()
    };
    let mesh = grid.to_mesh(&settings).unwrap();
    let ms = t.elapsed().as_secs_f64() * 1e3;
    assert_closed_and_oriented(&mesh, what);
    let grid_volume = grid.measure().unwrap().volume;
    eprintln!(
        "{what}, adaptivity {adaptivity}: {} triangles, {} vertices in {ms:.0} ms; volume {:.2} \
         (grid {grid_volume:.2})",
        mesh.triangle_count(),
        mesh.vertices().len(),
        mesh.volume()
    );
    assert_within(mesh.volume(), grid_volume, tolerance, what);
    mesh
}

#[test]
fn mesh_out_sphere_is_closed_outward_and_holds_its_volume() {
    let r = 10.0;
    let grid = LevelSetGrid::sphere(DVec3::ZERO, r, 0.2, 3.0).unwrap();
    let exact = 4.0 / 3.0 * PI * r.powi(3);
    let fine = meshed(&grid, 0.0, 0.005, "sphere");
    // Outward winding gives a positive volume; the vertices lie on the sphere.
    assert_within(fine.volume(), exact, 0.005, "sphere vs 4/3 pi r^3");
    let worst = fine
        .vertices()
        .iter()
        .map(|v| (v.as_dvec3().length() - r).abs())
        .fold(0.0, f64::max);
    assert!(worst < 0.02, "a vertex {worst} off the sphere");
    let (lo, hi) = fine.bbox();
    assert!(
        (lo.x + 10.0).abs() < 0.02 && (hi.z - 10.0).abs() < 0.02,
        "{lo} {hi}"
    );

    // Adaptive meshing merges voxels within a leaf (8 voxels) at most, and every adaptivity
    // above 0 merges whole leaves on this sphere: facets about 1.4 mm wide on a radius of
    // 10 mm, whose chords alone cut off 0.75 % of the volume (3 r^2 / 8 R deep on average
    // for a triangle of circumradius r), and OpenVDB places a merged region's vertex at the
    // mean of its edge crossings, inside a convex surface: 1.45 % is measured.
    let coarse = meshed(&grid, 0.5, 0.02, "sphere");
    assert!(
        coarse.triangle_count() < fine.triangle_count() * 3 / 4,
        "adaptivity 0.5: {} vs {} triangles",
        coarse.triangle_count(),
        fine.triangle_count()
    );
    assert_within(
        coarse.volume(),
        exact,
        0.02,
        "adaptive sphere vs 4/3 pi r^3",
    );
}

#[test]
fn mesh_out_demo_part_is_closed_and_holds_its_volume() {
    let grid = LevelSetGrid::demo_part(0.2).unwrap();
    // Plate, minus four 96-gon holes, plus the dome's cap above the plate (height 10 of a
    // sphere of radius 14).
    let hole = 0.5 * 96.0 * 16.0 * (2.0 * PI / 96.0).sin();
    let exact = 60.0 * 40.0 * 8.0 - 4.0 * hole * 8.0 + PI * 100.0 * (3.0 * 14.0 - 10.0) / 3.0;
    let fine = meshed(&grid, 0.0, 0.005, "demo part");
    assert_within(fine.volume(), exact, 0.005, "demo part vs analytic");
    let coarse = meshed(&grid, 0.5, 0.005, "demo part");
    assert!(coarse.triangle_count() < fine.triangle_count() * 3 / 4);
    assert_within(
        coarse.volume(),
        exact,
        0.005,
        "adaptive demo part vs analytic",
    );
}

#[test]
fn mesh_out_round_trip_through_a_grid_and_files() {
    let grid = LevelSetGrid::sphere(DVec3::new(1.0, -2.0, 3.0), 6.0, 0.2, 3.0).unwrap();
    let mesh = meshed(&grid, 0.0, 0.005, "sphere");
    let again = LevelSetGrid::from_mesh(&mesh, &BuildSettings::new(0.2)).unwrap();
    let remeshed = meshed(&again, 0.0, 0.005, "sphere, remeshed");
    assert_within(
        remeshed.volume(),
        mesh.volume(),
        0.005,
        "mesh -> grid -> mesh",
    );

    let dir = scratch("mesh-out");
    for name in ["sphere.stl", "sphere.obj"] {
        let path = dir.join(name);
        mesh.write_to_path(&path).unwrap();
        let read = TriangleMesh::from_path(&path).unwrap();
        assert_eq!(read.triangle_count(), mesh.triangle_count(), "{name}");
        assert_eq!(
            read.vertices().len(),
            mesh.vertices().len(),
            "{name}: welding merged vertices"
        );
        assert_closed_and_oriented(&read, name);
        assert_within(read.volume(), mesh.volume(), 1e-6, name);
    }
    let stl = std::fs::metadata(dir.join("sphere.stl")).unwrap().len();
    assert_eq!(stl, 84 + 50 * mesh.triangle_count() as u64);
    let e = mesh.write_to_path(dir.join("sphere.ply")).unwrap_err();
    assert!(matches!(e, Error::Format { .. }), "{e:?}");
    assert!(!dir.join("sphere.ply").exists());
    let missing = dir.join("no-such-dir").join("sphere.stl");
    let e = mesh.write_to_path(&missing).unwrap_err();
    assert!(e.to_string().contains("no-such-dir"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Faces on voxel planes put voxel values within 1e-7 of zero, and volumeToMesh then places
/// points of neighbouring cells within float noise of each other; welded, the mesh stays
/// closed, and reads back from STL with the same connectivity.
#[test]
fn mesh_out_faces_on_voxel_planes_stay_closed() {
    let cylinder = TriangleMesh::cylinder(glam::Vec3::ZERO, 5.0, 10.0, 64).unwrap();
    let grid = LevelSetGrid::from_mesh(&cylinder, &BuildSettings::new(0.2)).unwrap();
    let mesh = meshed(&grid, 0.0, 0.005, "cylinder on voxel planes");
    assert_within(mesh.volume(), cylinder.volume(), 0.005, "cylinder");
    let path = scratch("mesh-planes").join("cylinder.stl");
    mesh.write_to_path(&path).unwrap();
    let read = TriangleMesh::from_path(&path).unwrap();
    assert_eq!(read.vertices().len(), mesh.vertices().len());
    assert_closed_and_oriented(&read, "cylinder read back");
    std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
}

#[test]
fn mesh_out_refuses_empty_grids_and_bad_settings() {
    let grid = LevelSetGrid::sphere(DVec3::ZERO, 2.0, 0.2, 3.0).unwrap();
    let far = grid.clip(DVec3::splat(50.0), DVec3::splat(60.0)).unwrap();
    let e = far.to_mesh(&MeshSettings::default()).unwrap_err();
    assert!(e.to_string().contains("empty"), "{e}");
    for (adaptivity, isovalue) in [
        (-0.1, 0.0),
        (1.5, 0.0),
        (f64::NAN, 0.0),
        (0.0, 0.7),
        (0.0, f64::NAN),
    ] {
        let Err(e) = grid.to_mesh(&MeshSettings {
            adaptivity,
            isovalue,
        }) else {
            panic!("adaptivity {adaptivity}, isovalue {isovalue}: meshed");
        };
        assert!(matches!(e, Error::InvalidParameter { .. }), "{e:?}");
    }
    // An inner level gives a smaller closed surface: radius 5 - 0.3.
    let grid = LevelSetGrid::sphere(DVec3::ZERO, 5.0, 0.2, 3.0).unwrap();
    let inner = grid
        .to_mesh(&MeshSettings {
            adaptivity: 0.0,
            isovalue: -0.3,
        })
        .unwrap();
    assert_closed_and_oriented(&inner, "inner level");
    let exact = 4.0 / 3.0 * PI * 4.7f64.powi(3);
    assert_within(inner.volume(), exact, 0.005, "inner level");
}

#[test]
fn mesh_out_real_model_is_closed_and_holds_its_volume() {
    let Some(dir) = models_dir() else {
        return;
    };
    for file in ["spot.obj", "featuretype.stl"] {
        let m = MODELS.iter().find(|m| m.file == file).unwrap();
        let mesh = load(&dir, m);
        let grid = LevelSetGrid::from_mesh(&mesh, &BuildSettings::new(0.2)).unwrap();
        let out = meshed(&grid, 0.0, 0.005, file);
        assert_within(out.volume(), mesh.volume(), 0.005, "against the input mesh");
        meshed(&grid, 0.5, 0.005, file);
    }
}
