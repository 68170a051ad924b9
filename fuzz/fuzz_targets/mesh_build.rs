//! What the mesh targets do with a mesh that reads: build it (every sign mode's code runs
//! under Auto: exact for closed meshes, winding otherwise) under a small memory guard, then
//! slice the middle layer. Errors are answers; only panics, aborts and ASan reports are
//! findings.

use levelset_grid::{Axis, BuildSettings, CrossSection, LevelSetGrid, TriangleMesh};

/// Meshes above this stay readers' inputs only: a build per input would slow the search.
const MAX_BUILD_TRIANGLES: usize = 64;

pub fn build_and_slice(mesh: &TriangleMesh) {
    if mesh.triangle_count() > MAX_BUILD_TRIANGLES {
        return;
    }
    let (lo, hi) = mesh.bbox();
    let extent = f64::from((hi - lo).max_element());
    // About 16 voxels across the part, whatever its size (the f32 index limit is the
    // library's to report).
    let voxel = extent / 16.0;
    if !(voxel.is_finite() && voxel > 0.0) {
        return;
    }
    let settings = BuildSettings::new(voxel).memory_limit(16 << 20);
    let Ok(grid) = LevelSetGrid::from_mesh(mesh, &settings) else {
        return;
    };
    let z = 0.5 * (f64::from(lo.z) + f64::from(hi.z));
    if let Ok(section) = CrossSection::new(&grid, Axis::Z, z) {
        let _ = section.polygons(0.0);
    }
}
