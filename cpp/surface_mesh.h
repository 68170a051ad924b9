// Bridge declarations of cpp/surface_mesh.cc (see src/ffi.rs). Never includes OpenVDB.
#pragma once

#include "levelset-grid/cpp/levelset_grid.h"

namespace levelset_grid {

struct MeshPoint;
struct MeshTriangle;

// A triangle mesh of a grid's iso surface. Rust reads it through slices (filling a rust::Vec
// element by element would cost several FFI calls per element); the vectors of shared structs
// live in the private implementation, where those structs are complete.
class SurfaceMesh {
public:
    struct Impl;
    explicit SurfaceMesh(std::unique_ptr<Impl> impl);
    ~SurfaceMesh();
    const Impl &impl() const { return *impl_; }

private:
    std::unique_ptr<Impl> impl_;
};

std::unique_ptr<SurfaceMesh> surface_mesh(const Grid &g, double isovalue, double adaptivity);
rust::Slice<const MeshPoint> mesh_points(const SurfaceMesh &m);
rust::Slice<const MeshTriangle> mesh_triangles(const SurfaceMesh &m);

}  // namespace levelset_grid
