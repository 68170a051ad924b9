//! Direct OpenVDB calls without this crate's checks, kept as references that tests and
//! benchmarks compare the wrapper against. Not for production use: they do no validation.

use crate::ffi::bridge;
use crate::{LevelSetGrid, Result, TriangleMesh};

/// `openvdb::tools::meshToLevelSet<FloatGrid>(transform(h), points, triangles, half_width)`,
/// exactly as a C++ user would call it (points and triangles copied into std::vectors).
pub fn mesh_to_level_set(
    mesh: &TriangleMesh,
    voxel_size: f64,
    half_width: f32,
) -> Result<LevelSetGrid> {
    LevelSetGrid::wrap(bridge::reference_mesh_to_level_set(
        bytemuck::cast_slice(mesh.vertices()),
        bytemuck::cast_slice(mesh.triangles()),
        voxel_size,
        half_width,
    ))
}
