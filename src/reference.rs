//! Direct OpenVDB calls without this crate's checks, kept as references that tests and
//! benchmarks compare the wrapper against. Not for production use: they do no validation.

use crate::ffi::NativeGrid;
use crate::{DVec3, LevelSetGrid, Result, TriangleMesh};

/// `openvdb::tools::meshToLevelSet<FloatGrid>(transform(h), points, triangles, half_width)`,
/// exactly as a C++ user would call it (points and triangles copied into std::vectors).
pub fn mesh_to_level_set(
    mesh: &TriangleMesh,
    voxel_size: f64,
    half_width: f64,
) -> Result<LevelSetGrid> {
    LevelSetGrid::wrap(NativeGrid::reference_from_mesh(
        mesh.vertices(),
        mesh.triangles(),
        voxel_size,
        half_width,
    ))
}

/// OpenVDB's particle route to removal, for comparison with
/// [`LevelSetGrid::remove_swept`]: spheres of `radius` at `centres` (world units) rasterized by
/// `tools::particlesToSdf`, then `tools::csgDifference` from `grid`. A ball end's pass is spheres along its centre's path, a voxel or less
/// apart; the shank is not modelled.
pub fn remove_by_particles(grid: &mut LevelSetGrid, radius: f64, centres: &[DVec3]) -> Result<()> {
    grid.inner.particle_difference(radius, centres)
}
