//! The real meshes of $LSG_MODELS through the grid builder.

use levelset_grid::{reference, BuildSettings, LevelSetGrid};

use crate::common::{load, models_dir, MODELS};

#[test]
fn watertight_models_match_openvdb_mesh_to_level_set_exactly() {
    let Some(dir) = models_dir() else {
        eprintln!("LSG_MODELS not set: skipping");
        return;
    };
    for m in MODELS.iter().filter(|m| m.watertight) {
        let mesh = load(&dir, m);
        let ours = LevelSetGrid::from_mesh(&mesh, &BuildSettings::new(0.2)).unwrap();
        let theirs = reference::mesh_to_level_set(&mesh, 0.2, 3.0).unwrap();
        assert!(ours.identical(&theirs), "{}: grid differs from meshToLevelSet", m.file);
        eprintln!("{}: {} active voxels, {} MiB", m.file, ours.active_voxel_count(), ours.memory_usage() >> 20);
    }
}
