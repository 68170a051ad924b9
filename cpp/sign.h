// Bridge declarations of cpp/sign.cc (see src/ffi.rs): builds whose band signs are decided
// from the mesh (pseudonormals, fast winding numbers) rather than by OpenVDB's flood fill.
// Never includes OpenVDB.
#pragma once

#include "levelset-grid/cpp/levelset_grid.h"

namespace levelset_grid {

struct SignTriangle;
struct SignParams;
struct SignStats;

// meshToVolume (as mesh_to_level_set) with its closest-polygon index grid, then the sign of
// every active voxel decided from its closest triangle (and, for SignMethod::Winding, the
// generalized winding number), the interior made consistent by a signed flood fill.
std::unique_ptr<Grid> mesh_to_level_set_signed(rust::Slice<const MeshPoint> points,
                                               rust::Slice<const MeshTriangle> triangles,
                                               rust::Slice<const SignTriangle> features,
                                               rust::Slice<const Point3> vertex_normals,
                                               const SignParams &params,
                                               const ProgressSink &progress, SignStats &stats);

// Generalized winding numbers of the triangle soup at world points (fast hierarchical
// evaluation with dipole far fields), in parallel.
void winding_numbers(rust::Slice<const MeshPoint> points,
                     rust::Slice<const MeshTriangle> triangles,
                     rust::Slice<const Point3> queries, rust::Slice<double> out);

}  // namespace levelset_grid
