// Bridge declarations of cpp/query.cc (see src/ffi.rs): batched point queries and scans of the
// active voxels. Never includes OpenVDB.
#pragma once

#include "levelset-grid/cpp/levelset_grid.h"
#include "levelset-grid/cpp/stencil_avx512.h"  // has_avx512, bridged

namespace levelset_grid {

struct Ijk;
struct Point3;
struct Extent;
enum class GridAxis : uint8_t;
enum class PointKernel : uint8_t;

// The active voxels of a run of leaves. Rust reads them through slices (filling a rust::Vec
// element by element would cost several FFI calls per element); the vectors of shared structs
// live in the private implementation, where those structs are complete.
class ActiveVoxels {
public:
    struct Impl;
    explicit ActiveVoxels(std::unique_ptr<Impl> impl);
    ~ActiveVoxels();
    const Impl &impl() const { return *impl_; }

private:
    std::unique_ptr<Impl> impl_;
};

// Batched reads (one FFI crossing per batch). The point queries return how many points the
// AVX-512 kernel computed (0 with PointKernel::Scalar, or where the CPU lacks it).
void values_at(const Grid &g, rust::Slice<const Ijk> ijk, rust::Slice<float> out);
size_t sample_world(const Grid &g, rust::Slice<const Point3> points, rust::Slice<double> out,
                    PointKernel kernel);
size_t gradient_world(const Grid &g, rust::Slice<const Point3> points, rust::Slice<Point3> out,
                      PointKernel kernel);
// Unit gradients (zero where the gradient is zero) and gradient magnitudes per unit length.
size_t normal_world(const Grid &g, rust::Slice<const Point3> points, rust::Slice<Point3> normals,
                    rust::Slice<double> magnitudes, PointKernel kernel);

// Along axis: min of x + phi and max of x - phi (world units) over the active voxels inside
// (phi < 0); not found when no active voxel is inside.
Extent surface_extent(const Grid &g, GridAxis axis);

// The active voxels of leaves [first_leaf, first_leaf + max_leaves).
std::unique_ptr<ActiveVoxels> active_voxels(const Grid &g, size_t first_leaf, size_t max_leaves);
rust::Slice<const Ijk> active_ijk(const ActiveVoxels &a);
rust::Slice<const float> active_values(const ActiveVoxels &a);
// The index of the first leaf after the run.
size_t active_next_leaf(const ActiveVoxels &a);

}  // namespace levelset_grid
