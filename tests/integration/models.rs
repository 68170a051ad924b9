//! The real meshes of $LSG_MODELS through the grid builder.

use levelset_grid::{reference, BuildSettings, Error, LevelSetGrid, SignMode};

use crate::common::{load, models_dir, MODELS};

#[test]
fn watertight_models_match_openvdb_mesh_to_level_set_exactly_by_flood() {
    let Some(dir) = models_dir() else {
        return;
    };
    for m in MODELS.iter().filter(|m| m.watertight) {
        let mesh = load(&dir, m);
        let settings = BuildSettings::new(0.2).sign(SignMode::Flood);
        let ours = LevelSetGrid::from_mesh(&mesh, &settings).unwrap();
        let theirs = reference::mesh_to_level_set(&mesh, 0.2, 3.0).unwrap();
        assert!(
            ours.identical(&theirs).unwrap(),
            "{}: grid differs from meshToLevelSet",
            m.file
        );
        eprintln!(
            "{}: {} active voxels, {} MiB",
            m.file,
            ours.active_voxel_count(),
            ours.memory_usage() >> 20
        );
    }
}

#[test]
fn non_watertight_models_build_with_an_interior_or_fail_cleanly() {
    let Some(dir) = models_dir() else {
        return;
    };
    for m in MODELS.iter().filter(|m| !m.watertight) {
        let mesh = load(&dir, m);
        assert!(!mesh.is_closed(), "{} is listed as not watertight", m.file);
        let result =
            std::panic::catch_unwind(|| LevelSetGrid::from_mesh(&mesh, &BuildSettings::new(0.2)));
        match result {
            Err(_) => panic!("{}: building panicked", m.file),
            Ok(Ok(grid)) => {
                let mut negative = 0u64;
                grid.for_each_active_batch(64, |_, v| {
                    negative += v
                        .iter()
                        .filter(|&&x| f64::from(x) < -0.01 * grid.voxel_size())
                        .count() as u64
                })
                .unwrap();
                assert!(negative > 0, "{}: built without any voxel inside", m.file);
                eprintln!(
                    "{}: built, {} active voxels, {negative} inside",
                    m.file,
                    grid.active_voxel_count()
                );
            }
            Ok(Err(e)) => {
                assert!(
                    matches!(e, Error::InvalidMesh { .. }),
                    "{}: unexpected error {e:?}",
                    m.file
                );
                assert!(e.to_string().contains("interior"), "{}: {e}", m.file);
                eprintln!("{}: refused: {e}", m.file);
            }
        }
    }
}

/// Welding finds the shared edges MODELS.md counts: the watertight files are closed, the
/// others are not.
#[test]
fn closedness_matches_models_md() {
    let Some(dir) = models_dir() else {
        return;
    };
    for m in MODELS {
        let mesh = load(&dir, m);
        assert_eq!(mesh.is_closed(), m.watertight, "{}", m.file);
    }
    let feature = load(&dir, &MODELS[0]);
    assert_eq!(
        feature.vertices().len(),
        1722,
        "featuretype.stl welds to 1,722 vertices"
    );
}
